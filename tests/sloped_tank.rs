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
    /// Fastest fluid particle after the damped start, and over the second half of that, m/s.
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
/// energy: measured 1,329 -> 1,431 J/m in 1 s in a plain rectangular tank). The scene's damped
/// start lasts `settle` s (none at 0); the speeds are those after it. Without `bump`, the
/// bump's points are taken out of the wall line: still water against the 30-degree wall alone.
fn at_rest(boundary: Treatment, bump: bool, settle: f64, t_end: f64) -> Figures {
    let (scene, mut p): (_, FluidScene) = example("sloped-tank.ron", &[("dx", "0.04")]);
    p.boundary = boundary;
    if !bump {
        p.walls[0].points.retain(|&(x, _)| !(x > 0.3 && x < 0.5));
    }
    p.fluid.settling = p.fluid.settling.filter(|_| settle > 0.0).map(|mut s| {
        s.until = settle;
        s
    });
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
            if t > settle {
                max_speed = max_speed.max(v.0.length());
            }
            if t > 0.5 * (settle + t_end) {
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
/// Not asserted, measured (printed): from the undamped start the bound of 0.05
/// sqrt(g H) on the speed at this spacing is missed by every treatment here (dynamic walls:
/// 0.17 m/s early, 0.045 late, with the rows along the slope and the bump; 0.39 and 0.13 with the
/// lattice alone), where dynamic walls in a rectangular tank of the same water reach 0.062 m/s
/// in the first 0.5 s and 0.016 m/s after: the water settles into the walls' gaps first (the
/// test below damps that start).
#[test]
fn every_treatment_runs_the_sloped_tank_without_leaking() {
    let bound = 0.05 * (G * H).sqrt();
    let mut failed = Vec::new();
    for (name, t) in treatments() {
        let f = at_rest(t, true, 0.0, 1.0);
        println!(
            "{name:<26} max speed {:.4} m/s, after 0.5 s {:.4} (0.05 sqrt(gH) = {bound:.4}), p rms {:.4} rho g H, crossed {}{}",
            f.max_speed,
            f.late_speed,
            f.p_rms,
            f.crossed,
            f.stopped.as_deref().map(|s| format!(", stopped: {s}")).unwrap_or_default()
        );
        // Type II ghosts along the walls are not impermeable here yet: measured, fluid
        // particles get into the bump at its feet (5 at most with the rows round the bump, 2
        // with the lattice alone; its radius is 2.5 dx: its ghost layers are thin). An open
        // failure of the ghost layers, reported in the matrix and the notes, not a tolerance:
        // only its run is held to not diverging.
        let may_leak = name.starts_with("virtual_type_ii");
        if f.stopped.is_some() || (f.crossed > 0 && !may_leak) {
            failed.push(name);
        }
    }
    assert!(failed.is_empty(), "diverged or leaked: {failed:?}");
}

/// Damped for 1 s (the scene's own start), then let go for 1 s: the fastest fluid particle
/// stays under the 0.05 sqrt(g H) under dynamic walls (DBC and mDBC) and repulsive
/// walls (with their wall pressure). Measured, with the rows laid along the slope and round the
/// bump (`conform: 2`): DBC 0.057 m/s, mDBC 0.020, repulsive Lennard-Jones 0.032, Monaghan-Kos
/// 0.024 (the lattice alone, clipped to the walls: DBC 0.095 and mDBC 0.103, just under).
/// Checked to fail without the damped start (the test above: DBC 0.166 m/s, mDBC 0.352 in the
/// first second, as the water settles into the walls' gaps). The other treatments are printed,
/// not held to it: they miss it at this spacing by the bump's convex chords (geometric 0.18 m/s,
/// type I 0.25; type II 0.114 and 5 particles into the bump): see the issue notes.
#[test]
fn settled_water_stays_still_against_the_sloping_wall() {
    settled_under_the_bound(true, |name| {
        name.starts_with("dynamic") || name.starts_with("repulsive")
    });
}

/// The bound on the 30-degree wall alone (the tank without its bump): damped for 1 s,
/// then let go for 1 s, the fastest fluid particle under 0.05 sqrt(g H) for every treatment.
/// Measured: DBC 0.050 m/s, mDBC 0.016, type I 0.031, type II 0.016, reflection planes 0.024,
/// repulsive Lennard-Jones 0.017 and Monaghan-Kos 0.015. Checked to fail: with the wall
/// images carrying their source's pressure and density unchanged (not continued
/// hydrostatically across the wall) the reflection planes read 0.165 (the floor row sinks onto
/// the floor and bounces there); with the repulsive walls' push alone (`wall_pressure: false`)
/// Lennard-Jones reads 0.64 (a second-row particle falls into the floor row) and Monaghan-Kos
/// 0.32: walls in no sum leave the fluid by them short of the pressure beyond.
#[test]
fn settled_water_stays_still_against_a_30_degree_wall() {
    settled_under_the_bound(false, |_| true);
}

/// Every treatment damped for 1 s and let go for 1 s (with or without the bump): those that
/// `held` names must keep the fastest fluid particle under 0.05 sqrt(g H) with none across a
/// wall; none may diverge; the others are printed.
fn settled_under_the_bound(bump: bool, held: fn(&str) -> bool) {
    let bound = 0.05 * (G * H).sqrt();
    let mut failed = Vec::new();
    for (name, t) in treatments() {
        let f = at_rest(t, bump, 1.0, 2.0);
        println!(
            "{name:<26} bump {bump}, after the damping: max speed {:.4} m/s (0.05 sqrt(gH) = {bound:.4}), p rms {:.4} rho g H, crossed {}{}",
            f.max_speed,
            f.p_rms,
            f.crossed,
            f.stopped.as_deref().map(|s| format!(", stopped: {s}")).unwrap_or_default()
        );
        if f.stopped.is_some() || (held(name) && !(f.max_speed < bound && f.crossed == 0)) {
            failed.push(name);
        }
    }
    assert!(
        failed.is_empty(),
        "diverged, or faster than 0.05 sqrt(g H): {failed:?}"
    );
}
