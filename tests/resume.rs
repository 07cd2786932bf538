//! Restoring a logged frame and continuing gives the same state, bit for bit, as the run that
//! never stopped: the logged state is the whole state, and neither the Verlet lists (sorted rows,
//! exact zeros beyond the support) nor any other cache changes the sums.

mod common;
use common::temp_dir;
use sph_cases::still_water::{build, study, StillWaterParams};
use sph_engine::log::{LogReader, Recorder, RecorderOptions};
use sph_engine::prelude::*;

/// The study's treatment (c) on a 12 x 12 tank: every kind of state (mirrored ghosts, two-pass
/// stepping, Verlet lists, delta-SPH) takes part.
fn params() -> StillWaterParams {
    let (scene, _) = sph_cases::load_scene("still-water", &[]).unwrap();
    let sph_cases::Case::StillWater(p) = scene.case else {
        unreachable!()
    };
    let tank = StillWaterParams {
        nx: 12,
        ny: 12,
        ..p
    };
    study(&tank).into_iter().find(|(t, _)| *t == "c").unwrap().1
}

#[test]
fn a_run_resumed_from_a_frame_continues_bit_for_bit() {
    let p = params();
    let dir = temp_dir("resume");
    let path = dir.join("run.mcap");
    let mut full = build(&p, 1e-4, 25).unwrap();
    full.add_system(
        Stage::Record,
        Recorder::create(RecorderOptions {
            path: path.clone(),
            frame_every: 25,
            stats_every: 25,
            scene_name: "still-water".into(),
            scene_ron: String::new(),
            point_cloud: None,
        })
        .unwrap(),
    );
    full.start().unwrap();
    for _ in 0..100 {
        full.step().unwrap();
    }
    full.finish().unwrap();
    let end = full.registry().snapshot(&full.world);

    // Restore step 25 into a freshly built scene and run the remaining 75 steps.
    let log = LogReader::open(&path).unwrap();
    let k = log.frames().iter().position(|f| f.step == 25).unwrap();
    let mut resumed = build(&p, 1e-4, 25).unwrap();
    let (world, clock) = log.load_world(resumed.registry(), k).unwrap();
    resumed.restore(world, clock);
    resumed.start().unwrap();
    for _ in 0..75 {
        resumed.step().unwrap();
    }
    assert_eq!(resumed.clock(), full.clock());
    let again = resumed.registry().snapshot(&resumed.world);
    assert!(
        again.bit_equal(&end),
        "the resumed run differs from the uninterrupted one"
    );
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
    let (scene, _) = sph_cases::load_scene("dam-break", &[]).unwrap();
    let sph_cases::Case::DamBreak(base) = scene.case else {
        unreachable!()
    };
    for boundary in [Boundary::Geometric, Boundary::Dynamic] {
        let mut p = base.clone();
        p.boundary = boundary;
        p.geometric.dx = 0.08;
        p.dynamic.dx = 0.08;
        let dir = temp_dir(&format!("resume-dam-{boundary:?}"));
        let path = dir.join("run.mcap");
        let mut full = build(&p, 2e-4, 50).unwrap();
        full.add_system(
            Stage::Record,
            Recorder::create(RecorderOptions {
                path: path.clone(),
                frame_every: 50,
                stats_every: 50,
                scene_name: "dam-break".into(),
                scene_ron: String::new(),
                point_cloud: None,
            })
            .unwrap(),
        );
        full.start().unwrap();
        for _ in 0..1500 {
            full.step().unwrap();
        }
        full.finish().unwrap();
        let end = full.registry().snapshot(&full.world);

        let log = LogReader::open(&path).unwrap();
        let k = log.frames().iter().position(|f| f.step == 500).unwrap();
        let mut resumed = build(&p, 2e-4, 50).unwrap();
        let (world, clock) = log.load_world(resumed.registry(), k).unwrap();
        resumed.restore(world, clock);
        resumed.start().unwrap();
        for _ in 0..1000 {
            resumed.step().unwrap();
        }
        assert_eq!(resumed.clock(), full.clock(), "{boundary:?}");
        let again = resumed.registry().snapshot(&resumed.world);
        assert!(
            again.bit_equal(&end),
            "{boundary:?}: the resumed run differs from the uninterrupted one"
        );
    }
}
