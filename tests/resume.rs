//! Restoring a logged frame and continuing gives the same state, bit for bit, as the run that
//! never stopped: the logged state is the whole state, and neither the Verlet lists (sorted rows,
//! exact zeros beyond the support) nor any other cache changes the sums.

mod common;
use common::temp_dir;
use sph_cases::still_water::{build, study, StillWater};
use sph_engine::log::{LogReader, Recorder, RecorderOptions};
use sph_engine::prelude::*;

/// The study's treatment (c) on a 12 x 12 tank: every kind of state (mirrored ghosts, two-pass
/// stepping, Verlet lists, delta-SPH) takes part.
fn params() -> StillWater {
    let scene = sph_cases::load::<sph_cases::still_water::StillWater>("still-water", &[]).unwrap();
    let p = scene.case.clone();
    let tank = StillWater {
        nx: 12,
        ny: 12,
        ..p
    };
    study(&tank).into_iter().find(|(t, _)| *t == "c").unwrap().1
}

/// Run `build()` for `steps` steps, logging a frame every `every`; restore the frame of step
/// `at` into a fresh `build()` and run it to the same step: the two end states must be equal
/// bit for bit. Returns the uninterrupted run.
fn resumes_bit_for_bit(
    label: &str,
    build: impl Fn() -> Simulation,
    every: u64,
    steps: u64,
    at: u64,
) -> Simulation {
    let dir = temp_dir(&format!("resume-{label}"));
    let path = dir.join("run.mcap");
    let mut full = build();
    full.add_system(
        Stage::Record,
        Recorder::create(RecorderOptions {
            path: path.clone(),
            frame_every: every,
            stats_every: every,
            scene_name: label.into(),
            scene_ron: String::new(),
            point_cloud: None,
        })
        .unwrap(),
    );
    full.start().unwrap();
    for _ in 0..steps {
        full.step().unwrap();
    }
    full.finish().unwrap();
    let end = full.registry().snapshot(&full.world);
    let log = LogReader::open(&path).unwrap();
    let k = log.frames().iter().position(|f| f.step == at).unwrap();
    let mut resumed = build();
    let (world, clock) = log.load_world(resumed.registry(), k).unwrap();
    resumed.restore(world, clock);
    resumed.start().unwrap();
    for _ in at..steps {
        resumed.step().unwrap();
    }
    assert_eq!(resumed.clock(), full.clock(), "{label}");
    let again = resumed.registry().snapshot(&resumed.world);
    assert!(
        again.bit_equal(&end),
        "{label}: the resumed run differs from the uninterrupted one"
    );
    full
}

#[test]
fn a_run_resumed_from_a_frame_continues_bit_for_bit() {
    let p = params();
    let full = resumes_bit_for_bit("still-water", || build(&p, 1e-4, 25).unwrap(), 25, 100, 25);
    // And the particles did move (the test would be empty on a frozen tank).
    let moved = full
        .world
        .query::<(&Position, &Origin)>()
        .iter()
        .any(|(x, o)| x.0 != o.0);
    assert!(moved);
}

/// The same on the dam break with geometric walls (reflections, wall images, free-surface
/// marking, Verlet lists rebuilt as the surge moves) and with dynamic boundary particles
/// (their density evolves; symplectic steps; variable dt).
#[test]
fn a_dam_break_resumed_from_a_frame_continues_bit_for_bit() {
    use sph_cases::dam_break::{build, Boundary};
    let scene = sph_cases::load::<sph_cases::dam_break::DamBreak>("dam-break", &[]).unwrap();
    let base = scene.case.clone();
    use sph_systems::boundary::dynamic_boundary::BoundaryDensityModel as D;
    for (boundary, density) in [
        (Boundary::Geometric, D::Continuity),
        (Boundary::Dynamic, D::Continuity),
        (Boundary::Dynamic, D::GhostNode),
    ] {
        let mut p = base.with_walls(boundary);
        p.dx = 0.08;
        if let Some(d) = p.dynamic_mut() {
            d.density = density;
        }
        let label = format!("dam-{boundary:?}-{density:?}");
        resumes_bit_for_bit(&label, || build(&p, 2e-4, 50).unwrap(), 50, 1500, 500);
    }
}

/// The same with a moving wall (the piston-wavemaker example at dx = 2 cm): a restored run puts
/// the piston where its motion has it at the logged time, from the logged rest positions (and,
/// with ghost-node walls, the piston's ghost nodes from their logged rest positions; with
/// mirrored ghosts, their images).
#[test]
fn a_wavemaker_resumed_from_a_frame_continues_bit_for_bit() {
    use sph_cases::fluid_scene::build;
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../cases/examples/piston-wavemaker.ron"
    );
    let sets = [("dx".to_string(), "0.02".to_string())];
    let scene = sph_cases::load::<sph_cases::fluid_scene::FluidScene>(path, &sets).unwrap();
    let mut p = scene.case.clone();
    resumes_bit_for_bit(
        "wavemaker",
        || build(&p, scene.dt, 50).unwrap(),
        50,
        1500,
        500,
    );
    // With ghost-node walls, whose nodes move with the piston.
    if let sph_cases::treatment::Treatment::Dynamic(d) = &mut p.boundary {
        d.density = sph_systems::boundary::dynamic_boundary::BoundaryDensityModel::GhostNode;
    }
    resumes_bit_for_bit(
        "wavemaker-ghost-nodes",
        || build(&p, scene.dt, 50).unwrap(),
        50,
        1500,
        500,
    );
    // With mirrored ghosts, whose images move with the piston.
    p.boundary = sph_cases::matrix::treatments()
        .into_iter()
        .find(|t| t.label() == "virtual_type_ii(mirrored)")
        .expect("the matrix has mirrored ghosts");
    resumes_bit_for_bit(
        "wavemaker-mirrored-ghosts",
        || build(&p, scene.dt, 50).unwrap(),
        50,
        1500,
        500,
    );
}

/// The transport-velocity formulation keeps state from step to step (each particle's v~ - v,
/// which the next steps' momentum reads): logged, so the Taylor-Green vortex with it resumes
/// bit for bit (at 20 x 20; without the offset in the log its first step after the restore
/// would take A = 0).
#[test]
fn the_transport_velocity_resumes_bit_for_bit() {
    use sph_cases::case::Case;
    use sph_cases::taylor_green::TaylorGreen;
    let sets: Vec<(String, String)> = [
        ("n", "20"),
        ("shifting", "None"),
        ("transport_velocity", "Some(())"),
    ]
    .iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect();
    let scene = sph_cases::load::<TaylorGreen>("taylor-green", &sets).unwrap();
    let full = resumes_bit_for_bit("tvf", || TaylorGreen::build(&scene).unwrap(), 25, 200, 75);
    let carried = full
        .world
        .query::<&sph_systems::fluid::transport::TransportOffset>()
        .iter()
        .any(|o| o.0 != DVec2::ZERO);
    assert!(carried, "no particle was carried off its velocity");
}
