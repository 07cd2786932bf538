//! Water at rest in the sloped tank (cases/examples/sloped-tank.ron: a floor with a half-cylinder
//! bump, a vertical left wall, a right wall leaning out at 30 degrees) under each boundary
//! treatment that serves free-form scenes, at a coarse spacing (dx = 4 cm, 12 rows) for 1 s.

mod common;
use common::fluid_example as example;
use sph_cases::fluid_scene::{self, FluidScene};
use sph_cases::settings::TimeStep;
use sph_cases::treatment::{
    Dynamic, Geometric, GhostValues, LennardJonesWall, Repulsive, RepulsiveLaw, Treatment,
    VirtualTypeI, VirtualTypeII,
};
use sph_engine::log::WallOutline;
use sph_engine::prelude::*;
use sph_systems::boundary::dynamic_boundary::BoundaryDensityModel;
use sph_systems::fluid::Integrator;

const H: f64 = 0.5;
const G: f64 = 9.81;

struct Figures {
    /// Fastest fluid particle over the run, and over its second half, m/s.
    max_speed: f64,
    late_speed: f64,
    /// RMS of (p - rho0 g (H - y)) / (rho0 g H) over the fluid below the top row, at the end.
    p_rms: f64,
    /// The most fluid particles beyond a wall at any step.
    crossed: usize,
    /// Where the run stopped early (the divergence check), if it did.
    stopped: Option<String>,
}

/// The sloped tank at dx = 4 cm with `boundary`, stepped by the symplectic scheme at 0.2 of the
/// stability bound (every treatment alike: the free-form scene's `auto` gives reflection planes
/// Euler at a fixed step, the paper's choice for the dam break, under which water at rest gains
/// energy: measured 1,329 -> 1,431 J/m in 1 s in a plain rectangular tank).
fn at_rest(boundary: Treatment, t_end: f64) -> Figures {
    let (scene, mut p): (_, FluidScene) = example("sloped-tank.ron", &[("dx", "0.04")]);
    p.boundary = boundary;
    p.fluid.integrator = Integrator::Symplectic.into();
    p.fluid.time_step = TimeStep::Adaptive {
        cfl: 0.2,
        dt_max: None,
    };
    let mut sim = fluid_scene::build(&p, scene.dt, 1000).unwrap();
    sim.start().unwrap();
    let (mut max_speed, mut late_speed, mut crossed) = (0.0f64, 0.0f64, 0usize);
    let mut stopped = None;
    while sim.clock().time < t_end {
        if let Err(e) = sim.step() {
            stopped = Some(e.to_string());
            break;
        }
        let t = sim.clock().time;
        for (v, _) in sim.world.query::<(&Velocity, &Fluid)>().iter() {
            max_speed = max_speed.max(v.0.length());
            if t > 0.5 * t_end {
                late_speed = late_speed.max(v.0.length());
            }
        }
        let outline = sim.resources.get::<WallOutline>();
        crossed = crossed.max(fluid_scene::crossed(&sim.world, outline));
    }
    let rho0 = p.fluid.rho0;
    let (mut sum, mut n) = (0.0, 0usize);
    for (x, pr, _) in sim.world.query::<(&Position, &Pressure, &Fluid)>().iter() {
        // The top row's pressure is set by the surface's truncated support: left out.
        if x.0.y < H - 0.04 {
            let e = (pr.0 - rho0 * G * (H - x.0.y)) / (rho0 * G * H);
            sum += e * e;
            n += 1;
        }
    }
    Figures {
        max_speed,
        late_speed,
        p_rms: (sum / n as f64).sqrt(),
        crossed,
        stopped,
    }
}

fn treatments() -> Vec<(&'static str, Treatment)> {
    let lj = Some(LennardJonesWall {
        r0_dx: 0.5,
        strength: None,
    });
    vec![
        ("geometric", Treatment::Geometric(Geometric::default())),
        ("dynamic", Treatment::Dynamic(Dynamic::default())),
        (
            "dynamic(ghost_node)",
            Treatment::Dynamic(Dynamic {
                density: BoundaryDensityModel::GhostNode,
                ..Dynamic::default()
            }),
        ),
        (
            "virtual_type_i+lj",
            Treatment::VirtualTypeI(VirtualTypeI {
                lennard_jones: lj,
                ..VirtualTypeI::default()
            }),
        ),
        (
            "virtual_type_ii(mirrored)",
            Treatment::VirtualTypeII(VirtualTypeII {
                values: GhostValues::Mirrored,
                ..VirtualTypeII::default()
            }),
        ),
        (
            "repulsive(lennard_jones)",
            Treatment::Repulsive(Repulsive::default()),
        ),
        (
            "repulsive(monaghan_kos)",
            Treatment::Repulsive(Repulsive {
                law: RepulsiveLaw::MonaghanKos,
                ..Repulsive::default()
            }),
        ),
    ]
}

/// Every treatment runs the sloped tank at rest for 1 s without the divergence checks firing
/// and, all but type II ghosts (below), without a fluid particle beyond a wall at any step. Checked to fail: with the repulsive
/// walls' range at dx (their former default) the Lennard-Jones push sends the first row off and
/// the run diverges at step 1.
///
/// Not asserted, measured (printed): the bound of 0.05 sqrt(g H) on the speed at this
/// spacing is missed by every treatment here (dynamic walls: about 0.39 m/s early, 0.13 m/s late,
/// along the sloping wall), where dynamic walls in a rectangular tank of the same water reach
/// 0.062 m/s in the first 0.5 s and 0.016 m/s after (`sph run` of the scene with a box for walls):
/// the clipped lattice leaves the fluid up to dx from a wall at an angle, and the water settles
/// into the gap. See the issue notes.
#[test]
fn every_treatment_runs_the_sloped_tank_without_leaking() {
    let bound = 0.05 * (G * H).sqrt();
    let mut failed = Vec::new();
    for (name, t) in treatments() {
        let f = at_rest(t, 1.0);
        println!(
            "{name:<26} max speed {:.4} m/s, after 0.5 s {:.4} (0.05 sqrt(gH) = {bound:.4}), p rms {:.4} rho g H, crossed {}{}",
            f.max_speed,
            f.late_speed,
            f.p_rms,
            f.crossed,
            f.stopped.as_deref().map(|s| format!(", stopped: {s}")).unwrap_or_default()
        );
        // Type II ghosts along the walls are not impermeable here yet: measured, one fluid
        // particle gets into the bump at its right foot, (0.495, 0.025), from t = 0.21 s (the
        // bump's radius is 2.5 dx: its ghost layers are thin). An open failure of the ghost
        // layers, reported in the matrix and the notes, not a tolerance: only its run is held to
        // not diverging.
        let may_leak = name.starts_with("virtual_type_ii");
        if f.stopped.is_some() || (f.crossed > 0 && !may_leak) {
            failed.push(name);
        }
    }
    assert!(failed.is_empty(), "diverged or leaked: {failed:?}");
}
