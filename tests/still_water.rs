//! Still-water tank at reduced size against hydrostatics, and divergence detection.

mod common;
use common::temp_dir;
use sph_cases::still_water::{build, figures, study, StillWater};
use sph_engine::log::{LogReader, Recorder, RecorderOptions};
use sph_engine::prelude::*;

/// The built-in scene's parameters (the paper's tank), resized.
fn tank(n: usize) -> StillWater {
    let scene = sph_cases::load::<sph_cases::still_water::StillWater>("still-water", &[]).unwrap();
    let mut p = scene.case.clone();
    p.nx = n;
    p.ny = n;
    p
}

/// A variant of the study (see `sph_cases::still_water::study`) on an n x n tank.
fn variant(tag: &str, n: usize) -> StillWater {
    study(&tank(n))
        .into_iter()
        .find(|(t, _)| *t == tag)
        .unwrap()
        .1
}

fn run(p: &StillWater, t_end: f64) -> (Simulation, Result<RunEnd, SimError>) {
    let mut sim = build(p, 1e-4, 25).unwrap();
    let r = sim.run_until(t_end, |_| {});
    sim.finish().unwrap();
    (sim, r)
}

#[test]
fn the_paper_tank_has_2500_fluid_and_636_virtual_particles() {
    let sim = build(&tank(50), 1e-4, 25).unwrap();
    let n = sph_engine::components::count_kinds(&sim.world);
    assert_eq!(n[1], 2500, "fluid");
    assert_eq!(n[3], 636, "virtual type II");
    assert_eq!(n.iter().sum::<usize>(), 3136);
}

/// (a) The paper's modified pressure: the modified pressure is zero at every particle, so the
/// particles stay exactly at rest (the acceptance bound is 1e-12 m after 2 s).
#[test]
fn modified_pressure_keeps_the_tank_exactly_at_rest() {
    let (sim, r) = run(&tank(16), 0.5);
    assert_eq!(r.unwrap(), RunEnd::EndTime);
    let f = figures(&tank(16), &sim.world);
    assert!(f.max_displacement <= 1e-12, "{f:?}");
    assert!(f.max_speed <= 1e-12, "{f:?}");
    assert_eq!(sim.clock().step, 5000);
}

/// (c) Hydrostatic start, mirrored ghost pressures, delta-SPH, artificial viscosity, symplectic
/// time stepping. Bounds are the acceptance figures at t = 2 s (here t = 0.6 s at
/// 16 x 16): speed below 0.005 sqrt(gH), bottom pressure within 1 %, RMS pressure error below
/// 0.5 % of rho g H, drift below 0.1 dx.
#[test]
fn treatment_c_stays_hydrostatic() {
    let p = variant("c", 16);
    let (sim, r) = run(&p, 0.6);
    assert_eq!(r.unwrap(), RunEnd::EndTime);
    let f = figures(&p, &sim.world);
    let h = p.depth();
    assert!(f.max_speed < 0.005 * (p.g() * h).sqrt(), "{f:?}");
    assert!(f.p_bottom_rel_error.abs() < 0.01, "{f:?}");
    assert!(f.p_rms_error < 0.005 * p.fluid.rho0 * p.g() * h, "{f:?}");
    assert!(f.max_displacement < 0.1 * p.dx, "{f:?}");
}

/// (b) The ordinary formulation with the paper's Euler stepping drifts more than (c): in our
/// runs it does not merely drift, the acoustic modes grow until the run is stopped.
#[test]
fn ordinary_formulation_drifts_more_than_treatment_c() {
    let b = variant("b", 16);
    let (sim_b, r_b) = run(&b, 0.6);
    let drift_b = match r_b {
        Err(SimError::Diverged { .. }) => f64::INFINITY,
        Ok(_) => figures(&b, &sim_b.world).max_displacement,
        Err(e) => panic!("{e}"),
    };
    let c = variant("c", 16);
    let (sim_c, _) = run(&c, 0.6);
    let drift_c = figures(&c, &sim_c.world).max_displacement;
    assert!(drift_b > 10.0 * drift_c, "b {drift_b} vs c {drift_c}");
}

/// A fixed step above the CFL bound is refused before the first step, naming the field.
#[test]
fn a_step_above_the_cfl_bound_is_refused_at_the_start() {
    let mut sim = build(&tank(12), 1e-3, 1).unwrap();
    match sim.start() {
        Err(SimError::Config { field, message }) => {
            assert_eq!(field, "dt");
            assert!(message.contains("CFL bound"), "{message}");
        }
        other => panic!("expected a dt error, got {other:?}"),
    }
}

/// A step that becomes too large during the run (the paper's Euler stepping of the ordinary
/// formulation: the acoustic modes grow) stops the run with the step and the particle named, and
/// the log written so far is complete and readable.
#[test]
fn a_step_that_becomes_unstable_is_caught_and_the_log_stays_readable() {
    let p = variant("b", 12);
    let mut sim = build(&p, 1e-4, 1).unwrap();
    let dir = temp_dir("cfl");
    let path = dir.join("run.mcap");
    sim.add_system(
        Stage::Record,
        Recorder::create(RecorderOptions {
            path: path.clone(),
            frame_every: 50,
            stats_every: 50,
            scene_name: "still-water".into(),
            scene_ron: String::new(),
            point_cloud: None,
        })
        .unwrap(),
    );
    let err = sim.run_until(2.0, |_| {}).unwrap_err();
    sim.finish().unwrap();
    let SimError::Diverged { step, .. } = &err else {
        panic!("{err}")
    };
    assert!(err.to_string().contains("particle"), "{err}");
    let log = LogReader::open(&path).unwrap();
    assert!(log.truncated.is_none());
    // The frames every 50 steps, and the one at the stop.
    assert_eq!(log.frames().last().unwrap().step, *step);
    assert!(log.frames().len() >= 2);
}

/// A NaN appearing in the state is caught at the step it appears, naming the particle.
#[test]
fn a_nan_is_caught_and_names_the_particle() {
    let p = tank(12);
    let mut sim = build(&p, 1e-4, 25).unwrap();
    sim.start().unwrap();
    sim.step().unwrap();
    // Poison the 8th fluid particle (frame order: fluid first, by spawn order).
    let target = sim
        .world
        .query::<(hecs::Entity, &Fluid)>()
        .iter()
        .nth(7)
        .map(|(e, _)| e)
        .unwrap();
    sim.world.get::<&mut Velocity>(target).unwrap().0 = DVec2::new(f64::NAN, 0.0);
    let err = sim.step().unwrap_err();
    match err {
        SimError::Diverged { step, particle, .. } => {
            assert_eq!(step, 2);
            assert_eq!(particle, 7, "{err}");
        }
        e => panic!("{e}"),
    }
}
