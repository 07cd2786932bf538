//! Still water against ghost layers along walls of any shape (`boundary::ghost_layers`): an
//! open tank whose right wall leans outward, mirrored ghost values, the absolute pressure
//! model; and the same tank with upright walls against the rectangle's type II ghosts.

use sph_cases::settings::{
    DensityModel, FluidContext, FluidSettings, InitialDensity, IntegratorChoice, Stiffness,
    TimeStep,
};
use sph_engine::prelude::*;
use sph_systems::boundary::ghost_layers::{GhostLayersPlugin, Slip};
use sph_systems::boundary::virtual_type_ii::{
    GhostContinuity, GhostValues, Side, VirtualTypeIIPlugin,
};
use sph_systems::boundary::walls::Segment;
use sph_systems::fluid::{FluidParams, Integrator, PressureGradient, PressureModel};

const DX: f64 = 0.025;
/// Water depth and floor width, m; the walls rise to `TOP`.
const H: f64 = 0.4;
const W: f64 = 0.4;
const TOP: f64 = 0.6;
const G: f64 = 9.81;
/// How close to a wall the water is filled, in spacings (see `build`).
const CLEAR: f64 = 0.07;

fn settings() -> FluidSettings {
    FluidSettings {
        rho0: 1000.0,
        stiffness: Stiffness::TenTimesMaxSpeed,
        nu: 1e-6,
        artificial_viscosity: 0.1,
        density_diffusion: 0.1,
        gravity: (0.0, -G),
        kernel: KernelKind::Cubic,
        support_dx: 2.6,
        pressure: PressureModel::Absolute,
        pressure_gradient: PressureGradient::Symmetric,
        density: DensityModel::Continuity,
        shepard_every: 0,
        background_pressure: 0.0,
        initial_density: InitialDensity::Hydrostatic,
        integrator: IntegratorChoice::Symplectic,
        time_step: TimeStep::Adaptive {
            cfl: 0.2,
            dt_max: None,
        },
        free_surface: None,
        turbulence: None,
        shifting: None,
        settling: None,
        transport_velocity: None,
    }
}

/// The open tank's walls (left down, floor, right up), the right one leaning out by `lean`
/// degrees from the vertical.
fn tank(lean: f64) -> Vec<Segment> {
    let top_right = DVec2::new(W + TOP * lean.to_radians().tan(), TOP);
    let c = [
        DVec2::new(0.0, TOP),
        DVec2::ZERO,
        DVec2::new(W, 0.0),
        top_right,
    ];
    c.windows(2).map(|w| Segment::new(w[0], w[1])).collect()
}

enum Walls {
    Layers { lean: f64, slip: Slip },
    Rectangle,
}

/// Water on the lattice ((i + 1/2) dx, (j + 1/2) dx) below H, at least `CLEAR` dx inside every
/// wall: dx/2 from the upright walls and the floor; from the leaning wall the last particle of
/// a row is CLEAR dx + [0, cos 30 deg) dx away, on average dx/2 for CLEAR = 0.07, as the
/// lattice is from a wall it is aligned with (its ghosts' first row lies dx/2 outside).
fn build(walls: &Walls) -> Simulation {
    build_with(walls, GhostContinuity::Ghost)
}

/// As [`build`], the mirrored ghosts entering continuity as `continuity` says.
fn build_with(walls: &Walls, continuity: GhostContinuity) -> Simulation {
    let s = settings();
    let lean = match walls {
        Walls::Layers { lean, .. } => *lean,
        Walls::Rectangle => 0.0,
    };
    let segs = tank(lean);
    let ctx = FluidContext {
        dx: DX,
        domain: (DVec2::splat(-0.5), DVec2::new(W + TOP + 0.5, TOP + 0.5)),
        height: H,
        surface: H,
        flow_speed: 0.0,
        dt: 1e-3,
        auto_integrator: Integrator::Symplectic,
        auto_time_step: TimeStep::Auto,
        stats_every: 100,
        fused_continuity: continuity == GhostContinuity::Ghost,
    };
    let plugin = s.plugin(&ctx, 1.0);
    let mut sim = Simulation::new();
    let ny = (H / DX).round() as usize;
    for j in 0..ny {
        for i in 0..2 * (W / DX) as usize {
            let x = DVec2::new(i as f64 + 0.5, j as f64 + 0.5) * DX;
            if segs.iter().any(|w| w.side(x) < CLEAR * DX - 1e-9) {
                continue;
            }
            let rho = s.initial_density(&plugin.params, H - x.y);
            let e = plugin.spawn(&mut sim.world, x, DVec2::ZERO, rho, rho * DX * DX);
            sim.world.insert_one(e, Origin(x)).unwrap();
        }
    }
    match walls {
        Walls::Layers { slip, .. } => sim
            .add_plugin(&GhostLayersPlugin {
                walls: segs,
                dx: DX,
                layers: 3,
                values: GhostValues::Mirrored,
                slip: *slip,
                continuity,
                fluid: plugin.params,
                motion: Default::default(),
            })
            .unwrap(),
        Walls::Rectangle => sim
            .add_plugin(&VirtualTypeIIPlugin {
                lo: DVec2::ZERO,
                hi: DVec2::new(W, TOP),
                dx: DX,
                layers: 3,
                sides: [Side::Wall, Side::Wall, Side::Open, Side::Wall],
                values: GhostValues::Mirrored,
                continuity,
                fluid: plugin.params,
            })
            .unwrap(),
    }
    s.add_to(&mut sim, &plugin, &ctx).unwrap();
    sim
}

#[derive(Debug)]
struct Figures {
    particles: usize,
    max_speed: f64,
    /// Mean pressure of the fluid below 1.5 dx, and rho0 g (H - y) there, Pa.
    p_floor: f64,
    p_floor_ref: f64,
    /// RMS of p - rho0 g (H - y) over the fluid, Pa.
    p_rms_error: f64,
    max_displacement: f64,
    /// The least signed distance of a fluid particle to a wall, m.
    least_clearance: f64,
}

fn run(walls: &Walls, t_end: f64) -> Figures {
    let mut sim = build(walls);
    assert_eq!(sim.run_until(t_end, |_| {}).unwrap(), RunEnd::EndTime);
    sim.finish().unwrap();
    let segs = match walls {
        Walls::Layers { lean, .. } => tank(*lean),
        Walls::Rectangle => tank(0.0),
    };
    let rho_g = 1000.0 * G;
    let mut f = Figures {
        particles: 0,
        max_speed: 0.0,
        p_floor: 0.0,
        p_floor_ref: 0.0,
        p_rms_error: 0.0,
        max_displacement: 0.0,
        least_clearance: f64::INFINITY,
    };
    let mut n_floor = 0;
    for (x, o, v, p, _) in sim
        .world
        .query::<(&Position, &Origin, &Velocity, &Pressure, &Fluid)>()
        .iter()
    {
        f.particles += 1;
        f.max_speed = f.max_speed.max(v.0.length());
        f.max_displacement = f.max_displacement.max((x.0 - o.0).length());
        let pref = rho_g * (H - x.0.y);
        f.p_rms_error += (p.0 - pref).powi(2);
        if x.0.y < 1.5 * DX {
            f.p_floor += p.0;
            f.p_floor_ref += pref;
            n_floor += 1;
        }
        for s in &segs {
            // Beside the segment only (the open top has no wall beyond its ends).
            if (0.0..=1.0).contains(&s.along(x.0)) {
                f.least_clearance = f.least_clearance.min(s.side(x.0));
            }
        }
    }
    f.p_rms_error = (f.p_rms_error / f.particles as f64).sqrt();
    f.p_floor /= n_floor as f64;
    f.p_floor_ref /= n_floor as f64;
    eprintln!("{f:?}");
    f
}

/// A tank whose right wall leans out by 30 degrees (the corner at its foot turns by 60
/// degrees): after 1 s the water is still and hydrostatic near the floor. Measured at 1 s
/// (no slip / free slip): max speed 0.0129 / 0.0137 m/s (0.0065 / 0.0069 sqrt(g H), the bound
/// 0.05); mean pressure of the fluid below 1.5 dx 0.40 % / 0.35 % above rho0 g (H - y), within
/// the 1 % the still-water treatment (c) is held to; RMS pressure error 36.5 / 43.0 Pa.
/// Checked to fail: with the fluid filled only to dx/2 from the leaning wall (gaps of up to
/// 0.87 dx against its ghosts) the water flows, 0.128 m/s at 1 s.
#[test]
fn still_water_in_a_tank_with_a_leaning_wall() {
    for slip in [Slip::NoSlip, Slip::FreeSlip] {
        let f = run(&Walls::Layers { lean: 30.0, slip }, 1.0);
        let scale = (G * H).sqrt();
        assert!(f.max_speed < 0.05 * scale, "{slip:?}: {f:?}");
        let rel = (f.p_floor - f.p_floor_ref) / f.p_floor_ref;
        assert!(
            rel.abs() < 0.01,
            "{slip:?}: floor pressure off by {rel}: {f:?}"
        );
        assert!(f.least_clearance > 0.0, "{slip:?}: {f:?}");
    }
}

/// The rectangle's type II ghosts (open at the top) and ghost layers along its three walls are
/// the same points with the same images (see the unit tests): the runs agree but for the
/// rounding of sums over ghosts spawned in another order. Measured: max speed 1.2013819032e-3
/// m/s in both, differing by 4e-15 m/s; floor pressure 3774.0455684641 Pa in both.
#[test]
fn an_upright_tank_runs_as_the_rectangles_type_ii() {
    let a = run(&Walls::Rectangle, 1.0);
    let b = run(
        &Walls::Layers {
            lean: 0.0,
            slip: Slip::NoSlip,
        },
        1.0,
    );
    assert_eq!(a.particles, b.particles);
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(y.abs());
    assert!(close(a.max_speed, b.max_speed), "{a:?} vs {b:?}");
    assert!(close(a.p_floor, b.p_floor), "{a:?} vs {b:?}");
    assert!(close(a.p_rms_error, b.p_rms_error), "{a:?} vs {b:?}");
    assert!(
        close(a.max_displacement, b.max_displacement),
        "{a:?} vs {b:?}"
    );
}

/// The mirrored velocities of a uniform flow along the floor, (u, 0), which the fit at every
/// image reproduces exactly: no slip reverses it at the floor's ghosts (and keeps it at the
/// corners' point reflections); free slip keeps it at the floor's and reverses it at the
/// upright wall's (its normal component), and gives -v at the corners.
#[test]
fn free_slip_reflects_only_the_normal_velocity() {
    let u = DVec2::new(0.1, 0.0);
    for slip in [Slip::NoSlip, Slip::FreeSlip] {
        let mut sim = build(&Walls::Layers { lean: 0.0, slip });
        for (v, _) in sim.world.query_mut::<(&mut Velocity, &Fluid)>() {
            v.0 = u;
        }
        sim.start().unwrap();
        let (mut floor, mut wall, mut corner) = (0, 0, 0);
        for (x, v, _) in sim
            .world
            .query::<(&Position, &Velocity, &VirtualTypeII)>()
            .iter()
        {
            let (x, v) = (x.0, v.0);
            let expected = if x.y < 0.0 && x.x > 0.0 && x.x < W {
                floor += 1;
                match slip {
                    Slip::NoSlip => -u,
                    Slip::FreeSlip => u,
                }
            } else if x.x < 0.0 && x.y > 0.0 && x.y < H - 3.0 * DX {
                wall += 1;
                -u
            } else if x.x < 0.0 && x.y < 0.0 {
                corner += 1;
                match slip {
                    Slip::NoSlip => u,
                    Slip::FreeSlip => -u,
                }
            } else {
                continue;
            };
            assert!((v - expected).length() < 1e-9, "{slip:?}: {v:?} at {x:?}");
        }
        assert_eq!((floor, wall, corner), (3 * 16, 3 * 13, 9), "{slip:?}");
    }
}

/// Mirrored no-slip ghosts reverse the whole velocity, but the analytic continuation of a
/// no-slip flow reverses only its tangential part: where the velocity varies along the wall,
/// continuity reads the reversed normal part as a divergence the flow does not have. Under
/// the divergence-free u = a ((x - W/2) y, -y^2 / 2), zero on the floor, the first row's
/// drho/dt / (rho a y) (the size of each of its two cancelling derivatives) measured 0.418
/// (mean of |.| over the middle of the floor) with the ghosts' own velocity, and 0.054 with the
/// wall's (`continuity: wall`, Adami et al. 2012; what is left is the lattice sum's error of a
/// cubic spline at 2.6 dx). Asserted: above 0.25 with the former (the defect is there to
/// remove), below 0.1 and a quarter of it with the latter.
#[test]
fn ghosts_enter_continuity_with_their_walls_velocity() {
    let a = 0.5;
    let walls = Walls::Layers {
        lean: 0.0,
        slip: Slip::NoSlip,
    };
    let defect = |continuity| {
        let mut sim = build_with(&walls, continuity);
        sim.resources.insert(FluidParams {
            density_diffusion: 0.0,
            ..*sim.resources.expect::<FluidParams>()
        });
        for (x, v, _) in sim.world.query_mut::<(&Position, &mut Velocity, &Fluid)>() {
            let (dx, y) = (x.0.x - W / 2.0, x.0.y);
            v.0 = a * DVec2::new(dx * y, -y * y / 2.0);
        }
        sim.start().unwrap();
        sim.step().unwrap();
        let (mut sum, mut n) = (0.0, 0);
        for (x, rho, rate, _) in sim
            .world
            .query::<(&Position, &Density, &DensityRate, &Fluid)>()
            .iter()
        {
            if x.0.y < DX && (x.0.x - W / 2.0).abs() < W / 4.0 {
                sum += (rate.0 / (rho.0 * a * x.0.y)).abs();
                n += 1;
            }
        }
        assert!(n >= 6, "{n} particles in the first row's middle");
        sum / n as f64
    };
    let (ghost, wall) = (
        defect(GhostContinuity::Ghost),
        defect(GhostContinuity::Wall),
    );
    eprintln!("first row's |drho/dt| / (rho a y): ghost {ghost:.4}, wall {wall:.4}");
    assert!(ghost > 0.25, "{ghost}");
    assert!(wall < 0.1 && wall < ghost / 4.0, "{wall} against {ghost}");
}
