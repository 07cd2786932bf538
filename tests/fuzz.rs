//! Bounded fuzzing that runs in CI: mutated scene files and mutated logs must give errors, never a
//! panic or a hang. (Deterministic: a fixed seed and a fixed number of cases, a few seconds.)

mod common;
use common::{run_steps, temp_dir};
use sph_cases::heat_plate::{build, HeatBoundary};
use sph_cases::Scene;
use sph_engine::log::{LogReader, Recorder, RecorderOptions};
use sph_engine::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

/// How long to fuzz: `SPH_FUZZ_CASES` mutations per target (default 20,000, a second or two), or
/// until `SPH_FUZZ_SECONDS` have passed when that is set (for long local runs).
fn budget() -> (usize, Option<std::time::Duration>) {
    let cases = std::env::var("SPH_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20_000);
    let secs = std::env::var("SPH_FUZZ_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .map(std::time::Duration::from_secs);
    (if secs.is_some() { usize::MAX } else { cases }, secs)
}

/// SplitMix64.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// One random edit: replace, insert or delete a byte, or cut the tail.
fn mutate(rng: &mut Rng, data: &mut Vec<u8>, alphabet: &[u8]) {
    if data.is_empty() {
        data.push(alphabet[rng.below(alphabet.len())]);
        return;
    }
    let at = rng.below(data.len());
    match rng.below(5) {
        0 => data[at] = alphabet[rng.below(alphabet.len())],
        1 => data.insert(at, alphabet[rng.below(alphabet.len())]),
        2 => {
            data.remove(at);
        }
        3 => data.truncate(at),
        _ => data[at] ^= 1 << rng.below(8),
    }
}

#[test]
fn mutated_scene_files_never_panic() {
    let alphabet = b"()[]{},:.-+0123456789eE_ \n\"'/abcdefghijklmnopqrstuvwxyz#!&";
    let mut rng = Rng(2024);
    let mut errors = 0;
    let (cases, secs) = budget();
    let t0 = std::time::Instant::now();
    let mut done = 0usize;
    // The built-in scenes and the free-form examples.
    let mut bases: Vec<Vec<u8>> = sph_cases::Registry::builtin()
        .entries()
        .iter()
        .filter_map(|e| e.default_scene)
        .map(|text| text.as_bytes().to_vec())
        .collect();
    for example in ["dam-break.ron", "dam-break-obstacle.ron"] {
        let path = format!("{}/../cases/examples/{example}", env!("CARGO_MANIFEST_DIR"));
        bases.push(std::fs::read(path).unwrap());
    }
    let share = bases.len().max(1) as u32;
    for (k, base) in bases.iter().enumerate() {
        for _ in 0..cases / share as usize {
            // Each built-in scene gets its share of the time budget.
            if secs.is_some_and(|s| t0.elapsed() > s * (k as u32 + 1) / share) {
                break;
            }
            done += 1;
            let mut text = base.clone();
            for _ in 0..1 + rng.below(4) {
                mutate(&mut rng, &mut text, alphabet);
            }
            let text = String::from_utf8_lossy(&text).into_owned();
            let registry = sph_cases::Registry::builtin();
            let r = catch_unwind(AssertUnwindSafe(|| {
                registry.parse("fuzz.ron", &text, &[]).map(|_| ())
            }));
            match r {
                Ok(Err(e)) => {
                    errors += 1;
                    // An error always names the file.
                    assert!(e.to_string().contains("fuzz.ron"), "{e}");
                }
                Ok(Ok(())) => {}
                Err(_) => panic!("the scene parser panicked on:\n{text}"),
            }
        }
    }
    eprintln!("scene fuzz: {done} mutated scenes, {errors} rejected with an error, no panic");
    assert!(
        errors > done / 2,
        "most mutations should be rejected ({errors} of {done})"
    );
}

#[test]
fn random_overrides_never_panic() {
    let scene = sph_cases::builtin::<sph_cases::still_water::StillWater>();
    let keys = [
        "nx",
        "dx",
        "kernel",
        "case.still_water.nu",
        "dt",
        "walls",
        "x.y.z",
        "",
        "cfl",
        "layers",
    ];
    let values = [
        "0",
        "-1",
        "1e308",
        "nan",
        "\"cubic\"",
        "cubic",
        "[]",
        "{}",
        "true",
        "3.5",
        "999999999999",
    ];
    for k in keys {
        for v in values {
            let r = catch_unwind(|| {
                sph_engine::scene::apply_overrides(
                    "fuzz",
                    &scene,
                    &[(k.to_string(), v.to_string())],
                )
                .map(|s: Scene<sph_cases::still_water::StillWater>| s.validate())
            });
            assert!(r.is_ok(), "--set {k}={v} panicked");
        }
    }
}

fn small_log(path: &Path) -> Vec<u8> {
    let p = sph_cases::heat_plate::HeatPlate {
        n_p: 6,
        ..common::plate(6, HeatBoundary::MirroredTypeII)
    };
    let scene = Scene {
        case: p.clone(),
        dt: 1e-5,
        t_end: 1.0,
        frame_every: 10,
        stats_every: 5,
    };
    let mut sim = build(&p, 1e-5, 5).unwrap();
    sim.add_system(
        Stage::Record,
        Recorder::create(RecorderOptions {
            path: path.to_path_buf(),
            frame_every: 10,
            stats_every: 5,
            scene_name: "heat-plate".into(),
            scene_ron: scene.to_ron(),
            point_cloud: Some(sph_engine::log::CloudField::Temperature),
        })
        .unwrap(),
    );
    run_steps(&mut sim, 40);
    std::fs::read(path).unwrap()
}

#[test]
fn mutated_logs_never_panic() {
    let dir = temp_dir("fuzz-log");
    let base = small_log(&dir.join("run.mcap"));
    let mut registry = ComponentRegistry::default();
    registry.register::<sph_systems::boundary::mirrored_thermal::TemperatureMirror>();
    let alphabet: Vec<u8> = (0..=255).collect();
    let mut rng = Rng(7);
    let (cases, secs) = budget();
    let t0 = std::time::Instant::now();
    let mut done = 0usize;
    for i in 0..cases {
        if secs.is_some_and(|s| t0.elapsed() > s) {
            break;
        }
        done += 1;
        let mut data = base.clone();
        for _ in 0..1 + rng.below(6) {
            mutate(&mut rng, &mut data, &alphabet);
        }
        let r = catch_unwind(AssertUnwindSafe(|| {
            if let Ok(log) = LogReader::from_bytes(Path::new("fuzz.mcap"), &data) {
                for f in log.frames() {
                    let _ = log.load_world(&registry, f.index);
                }
                let _ = log
                    .scene_ron()
                    .map(|r| sph_cases::Registry::builtin().parse("log", r, &[]));
            }
        }));
        assert!(r.is_ok(), "the log reader panicked on mutation {i}");
    }
    eprintln!("log fuzz: {done} mutated logs read without a panic");
}
