//! The shear-driven cavity at reduced size: a steady primary vortex in the right place, no
//! leaks, leaks where the repulsion is too weak, bit-identical logs at 1 and 2 threads, and
//! refused settings that name their field.

mod common;
use common::temp_dir;
use sph_cases::cavity::{
    build, figures, with_treatment, Cavity, CavityBoundary, Leaks, SteadyAt, WindowMean,
};
use sph_cases::settings::TimeStep;
use sph_cases::treatment::{GhostValues, Treatment};
use sph_cases::Scene;
use sph_engine::log::{Recorder, RecorderOptions};
use sph_engine::prelude::*;
use sph_systems::boundary::no_slip_walls::WallVelocity;

/// The built-in scene's cavity, resized, at another Re, with one of the two treatments.
fn cavity(n: usize, re: f64, boundary: CavityBoundary) -> Cavity {
    let scene = sph_cases::load::<sph_cases::cavity::Cavity>("cavity", &[]).unwrap();
    let mut p = scene.case.clone();
    p.n = n;
    p.re = re;
    with_treatment(&p, boundary)
}

#[test]
fn the_paper_cavity_has_1600_fluid_and_320_wall_particles() {
    let sim = build(&cavity(40, 100.0, CavityBoundary::LennardJones), 5e-5, 1).unwrap();
    let n = sph_engine::components::count_kinds(&sim.world);
    assert_eq!(n[1], 1600, "fluid");
    assert_eq!(n[2], 320, "virtual type I: 80 per wall");
}

/// The better treatment (no-slip ghost layers, summation density) at 20 x 20 and Re = 10: the
/// run reaches the steady-state stop, the primary vortex (the stream function's minimum, from
/// the fields averaged over the last 5 T window) lies in the upper half, right of centre, and no
/// particle leaves the cavity. Bounds: the Stokes centre is (0.5, 0.765) and inertia moves it
/// downstream (+x) as Re grows, so x > 0.5 and y > 0.5 are what any correct solution at Re = 10
/// gives. -psi_min / (U L) within 20 % of the Stokes value 0.100 (Burggraf 1966; at Re = 10 it
/// has hardly changed): a weak or doubled vortex fails it, the 20 x 20 resolution (measured
/// about 7 % low) does not.
#[test]
fn re10_20x20_reaches_a_steady_vortex_in_the_upper_right_without_leaks() {
    let mut p = cavity(20, 10.0, CavityBoundary::NoSlipGhosts);
    // Windows of 3 T (the scene's 5 T would double the run): a window that starts from rest
    // fails, so the run stops at the first logged step after 6 T (0.6 s) whose two windows
    // before it pass.
    p.steady_window = 3.0;
    let mut sim = build(&p, 2e-4, 200).unwrap();
    let end = sim.run_until(2.0, |_| {}).unwrap();
    sim.finish().unwrap();
    assert!(
        matches!(end, RunEnd::Stopped(ref why) if why.contains("steady")),
        "{end:?}"
    );
    let steady = sim.resources.get::<SteadyAt>().unwrap().0;
    assert!(steady > 0.6 && steady < 2.0, "steady at {steady} s");
    let mean = sim.resources.get::<WindowMean>().expect("a window mean");
    let c = mean.figures.vortex;
    assert!(c.x > 0.5 && c.x < 0.6, "vortex centre {c:?}");
    assert!(c.y > 0.5 && c.y < 0.85, "vortex centre {c:?}");
    let psi = -mean.figures.psi_min;
    assert!(psi > 0.08 && psi < 0.12, "psi_min {psi}");
    assert_eq!(sim.resources.get::<Leaks>().unwrap().max, 0);
    assert_eq!(sim.stats().get("leaked_max"), Some(0.0));
}

/// The ghost walls step at the scene's CFL factor x the stability bound (`auto`: 0.8): from
/// the same state, the first step at 1.0 is twice that at 0.5, and `auto` steps at 0.8. Their
/// scheme (semi-implicit Euler, h = 1.5 dx) stays stable at 1.0, the largest factor the scene
/// accepts, where the default of 0.8 leaves a margin: 20 x 20 at Re = 100 through 3 T from
/// rest, with the cap on dt lifted so that the bound rules. (By hand: explicit Euler in its
/// place, `--set integrator=euler` with the ghost walls at `--set 'time_step=adaptive(cfl:
/// 1.0)' --set dt=1`, diverges at step 50.)
#[test]
fn the_ghost_walls_step_is_stable_at_the_largest_cfl_factor() {
    let mut p = cavity(20, 100.0, CavityBoundary::NoSlipGhosts);
    let first_dt = |time_step: TimeStep| {
        let mut q = p.clone();
        q.fluid.time_step = time_step;
        let mut sim = build(&q, 1.0, 50).unwrap();
        sim.start().unwrap();
        sim.clock().dt
    };
    let adaptive = |cfl| TimeStep::Adaptive { cfl, dt_max: None };
    let half = first_dt(adaptive(0.5));
    let full = first_dt(adaptive(1.0));
    assert!(
        (full - 2.0 * half).abs() <= 1e-12 * full,
        "{full} against 2 x {half}"
    );
    let auto = first_dt(TimeStep::Auto);
    assert!(
        (auto - 1.6 * half).abs() <= 1e-12 * auto,
        "auto {auto} against 0.8 / 0.5 x {half}"
    );

    p.fluid.time_step = adaptive(1.0);
    let mut sim = build(&p, 1.0, 50).unwrap();
    let end = sim.run_until(3.0 * p.reference_time(), |_| {}).unwrap();
    sim.finish().unwrap();
    assert!(matches!(end, RunEnd::EndTime), "{end:?}");
    assert_eq!(sim.resources.get::<Leaks>().unwrap().max, 0);
}

/// The paper's repulsion with D a million times too weak (1e-8 m^2/s^2 against U^2 = 1e-2 at
/// Re = 100) lets particles through the walls, and the counter in the stats says so, before
/// the divergence check stops the run.
#[test]
fn too_weak_a_repulsion_lets_particles_leak_and_the_counter_says_so() {
    let mut p = cavity(20, 100.0, CavityBoundary::LennardJones);
    if let Treatment::VirtualTypeI(t) = &mut p.boundary {
        t.lennard_jones.as_mut().unwrap().strength = Some(1e-8);
    }
    let mut sim = build(&p, 5e-5, 50).unwrap();
    let r = sim.run_until(0.01, |_| {});
    sim.finish().unwrap();
    let leaks = *sim.resources.get::<Leaks>().unwrap();
    assert!(leaks.max > 0, "{leaks:?} ({r:?})");
    assert_eq!(sim.stats().get("leaked_max"), Some(leaks.max as f64));
    // The paper's D = 1e-2 keeps them in over the same time.
    let p = cavity(20, 100.0, CavityBoundary::LennardJones);
    let mut sim = build(&p, 5e-5, 50).unwrap();
    assert_eq!(sim.run_until(0.01, |_| {}).unwrap(), RunEnd::EndTime);
    sim.finish().unwrap();
    assert_eq!(sim.resources.get::<Leaks>().unwrap().max, 0);
}

/// Logs of both treatments are bit-identical at 1 and 2 threads.
#[test]
fn logs_are_identical_at_one_and_two_threads() {
    let dir = temp_dir("cavity-threads");
    for boundary in CavityBoundary::ALL {
        let p = cavity(16, 100.0, boundary);
        let scene = Scene {
            case: p.clone(),
            dt: 5e-5,
            t_end: 1.0,
            frame_every: 100,
            stats_every: 50,
        };
        let mut bytes = Vec::new();
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let path = dir.join(format!("{}-{threads}.mcap", boundary.name()));
            pool.install(|| {
                let mut sim = build(&p, scene.dt, scene.stats_every).unwrap();
                sim.add_system(
                    Stage::Record,
                    Recorder::create(RecorderOptions {
                        path: path.clone(),
                        frame_every: scene.frame_every,
                        stats_every: scene.stats_every,
                        scene_name: "cavity".into(),
                        scene_ron: scene.to_ron(),
                        point_cloud: None,
                    })
                    .unwrap(),
                );
                common::run_steps(&mut sim, 300);
            });
            bytes.push(std::fs::read(&path).unwrap());
        }
        assert!(
            bytes[0] == bytes[1],
            "{}: the MCAP files differ between 1 and 2 threads",
            boundary.name()
        );
    }
}

/// The ghost walls' velocities for a fluid in plain shear, u = gamma y, after the first pass:
/// with the mirror extrapolation every ghost (bottom, lid, side walls and corners, all four
/// layers) holds 2 v_wall - u(its mirror image), the linear continuation of the flow through its
/// wall (moving least squares is exact for a linear field; tolerance 1e-9 of the lid speed, for
/// rounding). Adami's average around the ghost does not continue it: its deepest bottom ghosts,
/// 3.5 dx below the wall, see no fluid and keep v_wall = 0 instead of 3.5 gamma dx (0.09 U
/// here), so the test would catch an extrapolation that fell back to it.
#[test]
fn mirror_ghosts_continue_a_shear_flow_through_the_walls() {
    let worst = |extrapolation| {
        let mut p = cavity(20, 100.0, CavityBoundary::NoSlipGhosts);
        if let Treatment::VirtualTypeII(t) = &mut p.boundary {
            t.values = extrapolation;
        }
        let (l, u) = (p.side, p.lid_speed());
        let gamma = 0.5 * u / l;
        let mut sim = build(&p, 1e-6, 1).unwrap();
        for (x, v, _) in sim.world.query_mut::<(&Position, &mut Velocity, &Fluid)>() {
            v.0 = glam::DVec2::new(gamma * x.0.y, 0.0);
        }
        sim.start().unwrap();
        // The image's y (u depends on y alone).
        let mirror = |y: f64| {
            if y < 0.0 {
                -y
            } else if y > l {
                2.0 * l - y
            } else {
                y
            }
        };
        let mut worst = 0.0f64;
        for (x, v, w) in sim
            .world
            .query::<(&Position, &Velocity, &WallVelocity)>()
            .iter()
        {
            let image_y = mirror(x.0.y);
            let expected = 2.0 * w.0 - glam::DVec2::new(gamma * image_y, 0.0);
            worst = worst.max((v.0 - expected).length() / u);
        }
        worst
    };
    let mirror = worst(GhostValues::Mirrored);
    assert!(mirror < 1e-9, "mirror extrapolation off by {mirror} U");
    let adami = worst(GhostValues::Adami);
    assert!(adami > 1e-2, "Adami's extrapolation off by only {adami} U");
}

/// Settings that cannot work are refused, naming the field.
#[test]
fn bad_settings_name_their_field() {
    for (key, value, field) in [
        ("support_dx", "0.1", "support_dx"),
        ("time_step", "adaptive(cfl: 1.5)", "time_step"),
        ("re", "-1", "re"),
        ("r0_dx", "9", "r0_dx"),
        ("stiffness", "mach(0.9)", "stiffness"),
        ("n", "2", "n"),
        ("density", "summation", "density"), // with the paper's single line of wall particles
        ("boundary", "geometric", "boundary"), // free slip: a sliding lid would drive nothing
    ] {
        let e = sph_cases::load::<Cavity>("cavity", &[(key.into(), value.into())]).unwrap_err();
        assert!(e.to_string().contains(field), "{key}={value}: {e}");
    }
}

/// The vortex finder on a prescribed field: psi = -sin(pi x^a) sin(pi y^b) (in units of L and
/// U L) vanishes on the walls and has its minimum where x^a = y^b = 1/2; a and b put it at
/// (0.6, 0.7). Set the particle velocities to u = dpsi/dy, v = -dpsi/dx and find it again. The
/// bound, 0.01 L, is the stream-function grid's spacing (the parabola fit refines further; the
/// MLS interpolation of this curved field errs by O(h^2)).
#[test]
fn the_vortex_finder_locates_a_prescribed_vortex() {
    use std::f64::consts::PI;
    let p = cavity(40, 100.0, CavityBoundary::LennardJones);
    let mut sim = build(&p, 5e-5, 1).unwrap();
    let (l, u) = (p.side, p.lid_speed());
    let a = 0.5f64.ln() / 0.6f64.ln();
    let b = 0.5f64.ln() / 0.7f64.ln();
    for (x, v, _) in sim.world.query_mut::<(&Position, &mut Velocity, &Fluid)>() {
        let (xs, ys) = (x.0.x / l, x.0.y / l);
        let (f, df) = (
            (PI * xs.powf(a)).sin(),
            PI * a * xs.powf(a - 1.0) * (PI * xs.powf(a)).cos(),
        );
        let (g, dg) = (
            (PI * ys.powf(b)).sin(),
            PI * b * ys.powf(b - 1.0) * (PI * ys.powf(b)).cos(),
        );
        v.0 = DVec2::new(-f * dg, df * g) * u;
    }
    let f = figures(&p, &sim.world);
    assert!(
        (f.vortex - DVec2::new(0.6, 0.7)).abs().max_element() < 0.01,
        "{:?}",
        f.vortex
    );
    assert!((f.psi_min + 1.0).abs() < 0.02, "{}", f.psi_min);
}

/// The cavity takes dynamic walls too (DBC and mDBC): the side walls and floor as one row set,
/// the lid as its own rows sliding at U (their particles carry U, placed in no corner: the side
/// walls run on two spacings above it). Walls that cannot drag the fluid are refused by name,
/// with the reason: reflection planes and repulsive walls are free-slip, a sliding lid would
/// drive nothing.
#[test]
fn the_cavity_takes_dynamic_walls_and_refuses_walls_that_cannot_drag() {
    let mut p = cavity(20, 100.0, CavityBoundary::Dynamic);
    let (l, u) = (p.side, p.lid_speed());
    let mut sim = build(&p, 5e-5, 1).unwrap();
    sim.start().unwrap();
    sim.step().unwrap();
    let (mut lid, mut sides) = (0, 0);
    for (x, v, _) in sim
        .world
        .query::<(&Position, &Velocity, &DynamicBoundary)>()
        .iter()
    {
        if x.0.y > l && x.0.x >= 0.0 && x.0.x <= l {
            lid += 1;
            assert_eq!(v.0, DVec2::new(u, 0.0), "lid particle at {:?}", x.0);
        } else {
            sides += 1;
            assert_eq!(v.0, DVec2::ZERO, "wall particle at {:?}", x.0);
        }
    }
    // Two rows of 20 and 21 on the lid; the side walls' and floor's rows below and beside.
    assert_eq!(lid, 41);
    assert!(sides > 4 * 20, "{sides}");
    for t in ["geometric()", "repulsive()"] {
        p.boundary = sph_engine::scene::parse_ron::<Treatment>("boundary", t).unwrap();
        let (field, why) = p.check().unwrap_err();
        assert_eq!(field, "boundary");
        assert!(why.contains("drive nothing"), "{why}");
    }
}

/// A dynamic lid drives the cavity: its particles stay in place, so the continuity equation sees
/// them at rest and only the viscous drag sees the slide. At 20 x 20 and Re = 100, DBC to
/// t = 0.12 s: no divergence and every lid particle's density within 2 % of rho0. Checked to
/// fail: with the slide in the continuity equation the lid's particle by the top-left corner
/// compressed itself to 2 rho0 and the run diverged at t = 0.096 s. (Measured, not asserted:
/// run on to steady state, the centrelines are within 0.29 U of Ghia's at 20 x 20 and 0.16 U at
/// 40 x 40, the vortex centre within 2 %; mDBC at 20 x 20 0.24 U: docs/validation/cavity.md.)
#[test]
fn a_dynamic_lid_drives_the_cavity() {
    let p = cavity(20, 100.0, CavityBoundary::Dynamic);
    let (l, rho0) = (p.side, p.fluid.rho0);
    let mut sim = build(&p, 5e-5, 100).unwrap();
    sim.start().unwrap();
    while sim.clock().time < 0.12 {
        sim.step().unwrap();
    }
    for (x, rho, _) in sim
        .world
        .query::<(&Position, &Density, &DynamicBoundary)>()
        .iter()
    {
        if x.0.y > l {
            assert!(
                (rho.0 / rho0 - 1.0).abs() < 0.02,
                "lid particle at {:?}: {} rho0",
                x.0,
                rho.0 / rho0
            );
        }
    }
}
