//! MCAP logs: a run read back equals the run bit for bit, and logs do not depend on threads.

mod common;
use common::{plate, run_steps, temp_dir};
use sph_cases::heat_plate::HeatPlate;
use sph_cases::heat_plate::{build, HeatBoundary};
use sph_cases::Scene;
use sph_engine::log::{LogReader, Recorder, RecorderOptions};
use sph_engine::prelude::*;
use std::path::Path;

fn scene(boundary: HeatBoundary) -> Scene<HeatPlate> {
    Scene {
        case: plate(12, boundary),
        dt: 1e-5,
        t_end: 1.0,
        frame_every: 50,
        stats_every: 10,
    }
}

/// Run 220 steps of a small plate with a recorder writing to `path`; returns the final world's snapshot.
fn recorded_run(path: &Path, boundary: HeatBoundary) -> Snapshot {
    let sc = scene(boundary);
    let p = &sc.case;
    let mut sim = build(p, sc.dt, sc.stats_every).unwrap();
    let rec = Recorder::create(RecorderOptions {
        path: path.to_path_buf(),
        frame_every: sc.frame_every,
        stats_every: sc.stats_every,
        scene_name: "heat-plate".into(),
        scene_ron: sc.to_ron(),
        point_cloud: None,
    })
    .unwrap();
    sim.add_system(Stage::Record, rec);
    run_steps(&mut sim, 220);
    sim.registry().snapshot(&sim.world)
}

#[test]
fn round_trip_is_bit_for_bit() {
    let dir = temp_dir("roundtrip");
    let path = dir.join("run.mcap");
    let last = recorded_run(&path, HeatBoundary::MirroredTypeII);
    assert!(
        !dir.join("run.mcap.part").exists(),
        "the .part file is renamed when the run ends"
    );
    let log = LogReader::open(&path).unwrap();
    assert!(log.truncated.is_none(), "{:?}", log.truncated);
    let frames = log.frames();
    // Steps 0, 50, 100, 150, 200 and the last one, 220.
    assert_eq!(
        frames.iter().map(|f| f.step).collect::<Vec<_>>(),
        vec![0, 50, 100, 150, 200, 220]
    );
    // The last frame, loaded into a world, equals the final state (plugin components included).
    let mut registry = ComponentRegistry::default();
    registry.register::<sph_systems::boundary::mirrored_thermal::TemperatureMirror>();
    let (world, clock) = log.load_world(&registry, frames.len() - 1).unwrap();
    assert_eq!(clock.step, 220);
    assert!(registry.snapshot(&world).bit_equal(&last));
    // Without the plugin's component registered, loading says which component is missing.
    let err = match log.load_world(&ComponentRegistry::default(), 0) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("loading without the plugin's component must fail"),
    };
    assert!(err.contains("temperature_mirror"), "{err}");
    // The scene is in the log and parses back to the same scene.
    let back = Scene::<HeatPlate>::from_ron("log", log.scene_ron().unwrap()).unwrap();
    assert_eq!(back, scene(HeatBoundary::MirroredTypeII));
    // Stats every 10 steps, plus the initial ones; each has the error figures.
    assert_eq!(log.stats().len(), 23);
    assert!(log.stats()[5]["err_max"].as_f64().unwrap() > 0.0);
    assert_eq!(log.stats()[5]["step"].as_u64().unwrap(), 50);
}

#[test]
fn logs_are_identical_at_one_and_two_threads() {
    let dir = temp_dir("threads");
    let mut bytes = Vec::new();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let path = dir.join(format!("run-{threads}.mcap"));
        pool.install(|| recorded_run(&path, HeatBoundary::VirtualTypeI));
        bytes.push(std::fs::read(&path).unwrap());
    }
    assert!(
        bytes[0] == bytes[1],
        "the MCAP files differ between 1 and 2 threads"
    );
    // And the frames inside are equal message by message (a weaker check that names the frame).
    let a = LogReader::from_bytes(Path::new("1"), &bytes[0]).unwrap();
    let b = LogReader::from_bytes(Path::new("2"), &bytes[1]).unwrap();
    for k in 0..a.frames().len() {
        assert_eq!(a.frame_bytes(k), b.frame_bytes(k), "frame {k}");
    }
}

#[test]
fn a_truncated_log_reads_up_to_its_last_complete_chunk() {
    let dir = temp_dir("truncated");
    let path = dir.join("run.mcap");
    recorded_run(&path, HeatBoundary::VirtualTypeI);
    let full = std::fs::read(&path).unwrap();
    let all = LogReader::from_bytes(&path, &full).unwrap().frames().len();
    // Cut the file in the middle: reading must not fail, and yields a prefix of the frames.
    let cut = &full[..full.len() / 2];
    let part = LogReader::from_bytes(&path, cut).unwrap();
    assert!(part.frames().len() < all);
    // Each frame closes its chunk, so the first half of the file holds some whole frames.
    assert!(!part.frames().is_empty());
    let registry = ComponentRegistry::default();
    let k = part.frames().len() - 1;
    assert!(part.load_world(&registry, k).is_ok());
    assert!(part.truncated.is_some());
    assert!(part.scene_ron().is_some());
}
