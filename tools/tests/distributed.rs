//! Distributed runs (the `mpi` feature): `mpirun -n N sph run` writes the single-process log,
//! bit for bit (`sph compare` exits 0), at 2, 3 and 4 processes (oversubscribed on a small
//! machine), for the dam break under every wall treatment, the cavity, the heat plate,
//! periodic axes (the Taylor-Green vortex, a periodic channel), probes and wall forces, with
//! the cuts moving,
//! and `sph resume` at another process count; and its faults: a
//! divergence ends every process with exit code 3 and a complete log, Ctrl-C closes the log,
//! a process that dies takes the job down without a hang. Skipped (with a note) where
//! `mpirun` is not installed: `.ci/run` installs Open MPI first.
#![cfg(feature = "mpi")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn sph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sph"))
}

fn have_mpirun() -> bool {
    let ok = Command::new("mpirun")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        eprintln!("mpirun not found: the distributed tests are skipped (install openmpi-bin)");
    }
    ok
}

fn mpirun(n: usize) -> Command {
    mpirun_with(n, &[])
}

fn mpirun_with(n: usize, options: &[&str]) -> Command {
    let mut c = Command::new("mpirun");
    c.args([
        "--allow-run-as-root",
        "--oversubscribe",
        "-n",
        &n.to_string(),
    ])
    .args(options)
    .arg(env!("CARGO_BIN_EXE_sph"));
    c
}

fn dir(name: &str) -> PathBuf {
    // A scene file's path names its case: one folder, not a tree.
    let name = name.replace('/', "_");
    let d = std::env::temp_dir().join(format!("sph-distributed-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run_args(case: &str, sets: &[&str], out: &Path) -> Vec<String> {
    let mut a = vec!["run".to_string(), case.to_string()];
    for s in sets {
        a.push("--set".into());
        a.push(s.to_string());
    }
    a.extend(["--out".into(), out.display().to_string(), "-q".into()]);
    a
}

fn show(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `sph compare` finds the logs at `a` and `b` the same, bit for bit.
fn assert_same(a: &Path, b: &Path, what: &str) {
    let c = sph().arg("compare").arg(a).arg(b).output().unwrap();
    assert!(c.status.success(), "{what}: {}", show(&c));
}

/// The single-process log of `case`, then the same at each of `ranks` processes compared with it;
/// returns what each distributed run printed.
fn same_at(case: &str, sets: &[&str], ranks: &[usize]) -> Vec<String> {
    let mut printed = Vec::new();
    let one = dir(&format!("{case}-1"));
    let o = sph()
        .args(run_args(case, sets, &one))
        .args(["--threads", "1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", show(&o));
    for &n in ranks {
        let many = dir(&format!("{case}-{n}"));
        let o = mpirun(n)
            .args(run_args(case, sets, &many))
            .output()
            .unwrap();
        assert!(o.status.success(), "{n} processes: {}", show(&o));
        assert_same(
            &one.join("run.mcap"),
            &many.join("run.mcap"),
            &format!("{case} {sets:?} at {n} processes against one"),
        );
        printed.push(show(&o));
        let _ = std::fs::remove_dir_all(&many);
    }
    let _ = std::fs::remove_dir_all(&one);
    printed
}

/// The dam break at a coarse spacing at 2, 3 and 4 processes (each one's halo reaches across
/// the tank: the exchange, the mirror and the combined stats are what is tested), and at a fine
/// one at 4 processes, where the outer slabs hold only part of the water (the halo's depth is
/// what is tested).
#[test]
fn the_dam_break_logs_the_same_at_any_process_count() {
    if !have_mpirun() {
        return;
    }
    same_at("dam-break", &["dx=0.08", "t_end=0.3"], &[2, 3, 4]);
    same_at("dam-break", &["dx=0.02", "t_end=0.005"], &[4]);
    // Treatments whose step runs pair loops on values of the same step (ghost fits, two
    // passes): without the copies refreshed between such loops within the step these differ
    // (checked).
    for b in [
        "boundary=dynamic",
        "boundary=virtual_type_ii(values: mirrored)",
    ] {
        same_at("dam-break", &["dx=0.02", "t_end=0.005", b], &[4]);
    }
}

/// The dam break to 1 s at 2 processes: the water runs from the left slab into the right one,
/// the cuts move (the run says at which steps), and the log is still the one-process log.
/// (Before the mirror rebuilt its own neighbour lists, the front, which skips lone droplets by
/// counting neighbours, differed from 0.7 s on: this test caught it.)
#[test]
fn moving_the_cuts_keeps_the_log() {
    if !have_mpirun() {
        return;
    }
    let sets = ["dx=0.08", "t_end=1.0"];
    let (one, many) = (dir("rebalance-1"), dir("rebalance-2"));
    let o = sph()
        .args(run_args("dam-break", &sets, &one))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", show(&o));
    let o = mpirun(2)
        .args(run_args("dam-break", &sets, &many))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", show(&o));
    assert!(show(&o).contains("rebalanced     at steps"), "{}", show(&o));
    // Process 0 gathers the scene only where a diagnostic or the log needs it: the stats steps
    // (every 20th), the snapshots and the end; the checks and the step size are agreed without.
    let text = show(&o);
    let (gathered, steps) = text
        .split_once(" steps gathered)")
        .and_then(|(head, _)| head.rsplit_once('(')?.1.split_once(" of "))
        .map(|(g, n)| (g.parse::<u64>().unwrap(), n.parse::<u64>().unwrap()))
        .expect("the run prints how many steps it gathered");
    assert!(
        gathered * 10 < steps,
        "{gathered} of {steps} steps gathered: {text}"
    );
    assert_same(
        &one.join("run.mcap"),
        &many.join("run.mcap"),
        "one process against many",
    );
}

/// Wall segments are held where they are needed: the sloped tank (20 wall segments: its bump
/// is a polyline) with reflection planes and with repulsive walls at 3 processes, where the
/// last slab holds only the segments near it, logs the same as one process. (With only the
/// segments within 1 mm of each slab held, 10 of the 11 frames differed with reflection
/// planes; the repulsive walls' short range, r0 = dx/2, left their log the same under that
/// change, and with no segment held 10 of 11 frames differed.)
#[test]
fn wall_segments_are_held_where_they_are_needed() {
    if !have_mpirun() {
        return;
    }
    let case = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../cases/examples/sloped-tank.ron"
    );
    for boundary in ["geometric", "repulsive(law: lennard_jones)"] {
        let b = format!("boundary={boundary}");
        let out = same_at(case, &[b.as_str(), "t_end=0.3"], &[3]).remove(0);
        let line = out
            .lines()
            .find(|l| l.trim_start().starts_with("walls "))
            .unwrap_or_else(|| panic!("{boundary}: no walls line: {out}"));
        // "walls          19, 19, 5 of 20 segments held by each process"
        let words: Vec<&str> = line.split_whitespace().collect();
        let of = words.iter().position(|w| *w == "of").expect("of");
        let whole: usize = words[of + 1].parse().unwrap();
        let held: Vec<usize> = words[1..of]
            .iter()
            .map(|w| w.trim_end_matches(',').parse().unwrap())
            .collect();
        assert_eq!(held.len(), 3, "{line}");
        assert!(
            held.iter().any(|&h| h < whole) && held.iter().all(|&h| h > 0),
            "{boundary}: {line}"
        );
    }
}

/// A one-process log resumed at 2 processes from one of its frames gives the log a one-process
/// resume gives.
#[test]
fn a_log_resumes_at_another_process_count() {
    if !have_mpirun() {
        return;
    }
    let one = dir("resume-1");
    let o = sph()
        .args(run_args("dam-break", &["dx=0.08", "t_end=0.3"], &one))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", show(&o));
    resumes_the_same(&one, ("4", "0.4"), "resumed at one process against two");
}

/// The log in `folder` resumed from `frame` until `until` on one process and at 2 processes:
/// the same log.
fn resumes_the_same(folder: &Path, (frame, until): (&str, &str), what: &str) {
    let log = folder.join("run.mcap");
    let resumed = |cmd: &mut Command, name: &str| {
        let path = folder.join(name);
        let o = cmd
            .arg("resume")
            .arg(&log)
            .args(["--frame", frame, "--until", until, "-q", "--out"])
            .arg(&path)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", show(&o));
        path
    };
    let a = resumed(&mut sph(), "one.mcap");
    let b = resumed(&mut mpirun(2), "two.mcap");
    assert_same(&a, &b, what);
}

/// Every wall treatment of the dam break at 3 processes.
#[test]
fn every_treatment_logs_the_same_distributed() {
    if !have_mpirun() {
        return;
    }
    for b in [
        "boundary=dynamic",
        "boundary=dynamic(density: ghost_node)",
        "boundary=virtual_type_i(lennard_jones: Some(r0_dx: 0.5))",
        "boundary=virtual_type_ii(values: mirrored)",
        "boundary=repulsive",
        "boundary=repulsive(law: monaghan_kos)",
    ] {
        same_at("dam-break", &["dx=0.08", "t_end=0.1", b], &[3]);
    }
}

/// The cavity (contour particles with Lennard-Jones, summation density) at 2, 3 and 4 processes.
#[test]
fn the_cavity_logs_the_same_at_any_process_count() {
    if !have_mpirun() {
        return;
    }
    same_at("cavity", &["t_end=0.003"], &[2, 3, 4]);
}

/// The heat plate to its steady state at 2 and 3 processes: the largest temperature rate is
/// over every process's own particles (before, the run never saw its steady state and went on
/// to t_end, and the rebuild count of its fixed particles was logged: both caught here).
#[test]
fn the_heat_plate_stops_at_the_same_step_at_any_process_count() {
    if !have_mpirun() {
        return;
    }
    same_at("heat-plate", &["n_p=20", "steady_tolerance=1.0"], &[2, 3]);
}

/// Periodic axes: the Taylor-Green vortex (periodic in x and y, particle shifting) at 2, 3 and
/// 4 processes, and a channel periodic along x, driven along it by a body force, at 2 and 3:
/// its fluid crosses the seam from the last slab into the first (1.2 m/s at the end, over a
/// 1 m period). Checked to fail with the halos not wrapped round the seam (19 of 20 frames
/// differed at 2 processes).
#[test]
fn periodic_axes_log_the_same_at_any_process_count() {
    if !have_mpirun() {
        return;
    }
    same_at(
        "taylor-green",
        &["n=30", "t_end=0.3", "frame_every=20"],
        &[2, 3, 4],
    );
    let scene = dir("periodic-channel-scene");
    std::fs::create_dir_all(&scene).unwrap();
    let file = scene.join("channel.ron");
    std::fs::write(&file, PERIODIC_CHANNEL).unwrap();
    same_at(&file.display().to_string(), &[], &[2, 3]);
    let _ = std::fs::remove_dir_all(&scene);
}

/// Probes and the forces on named walls (the example tank: four probes, three walls) at 2 and 3
/// processes: process 0 fits them in its gathered scene at the particles' positions after the
/// step, as one process does (before, one process fitted at the positions of the step's last
/// pass, which no gathered scene holds: every probe and force differed, in the 7th or 8th
/// digit).
#[test]
fn probes_and_wall_forces_log_the_same_at_any_process_count() {
    if !have_mpirun() {
        return;
    }
    let scene = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../cases/examples/tank-probes.ron"
    );
    same_at(scene, &["t_end=0.2"], &[2, 3]);
}

/// Open boundaries: particles enter at an inlet and leave at an outlet at every step, the same
/// ones with the same ids at any process count. The example channel (a uniform inflow, an outlet
/// at p = 0) at 2 and 4 processes and the DFG cylinder at 3 (its parabolic inlet and
/// non-reflecting outlet, no-slip ghosts round the cylinder and the walls); then the cylinder's
/// log, whose particles are no longer stored in the order of their ids, resumed at 2 processes
/// against a one-process resume.
#[test]
fn open_boundaries_log_the_same_at_any_process_count() {
    if !have_mpirun() {
        return;
    }
    let channel = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../cases/examples/channel-inflow.ron"
    );
    same_at(channel, &["t_end=0.5", "frame_every=50"], &[2, 4]);
    let one = dir("cylinder-resume");
    let o = sph()
        .args(run_args(
            "cylinder",
            &["t_end=0.15", "frame_every=25"],
            &one,
        ))
        .args(["--threads", "1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", show(&o));
    let three = dir("cylinder-3");
    let o = mpirun(3)
        .args(run_args(
            "cylinder",
            &["t_end=0.15", "frame_every=25"],
            &three,
        ))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", show(&o));
    assert_same(
        &one.join("run.mcap"),
        &three.join("run.mcap"),
        "the cylinder at 3 processes against one",
    );
    resumes_the_same(
        &one,
        ("3", "0.2"),
        "the cylinder resumed at one process against two",
    );
    let _ = std::fs::remove_dir_all(&one);
    let _ = std::fs::remove_dir_all(&three);
}

/// A channel periodic along x between two dynamic walls, pushed along x by a body force.
const PERIODIC_CHANNEL: &str = r#"Scene(
    case: fluid(
        dx: 0.05,
        blocks: [(min: (0.0, 0.0), max: (1.0, 0.5))],
        walls: [
            (points: [(0.0, 0.0), (1.0, 0.0)]),
            (points: [(1.0, 0.5), (0.0, 0.5)]),
        ],
        periodic: (x: Some(0.0, 1.0)),
        boundary: dynamic(layers: 2),
        domain: Some((0.0, -0.2), (1.0, 0.7)),
        fluid: (
            rho0: 1000.0,
            stiffness: sound_speed(20.0),
            nu: 1e-2,
            gravity: (2.0, 0.0),
            kernel: cubic,
            support_dx: 2.6,
            initial_density: uniform,
            time_step: adaptive(cfl: 0.2),
        ),
    ),
    dt: 1e-3,
    t_end: 0.6,
    frame_every: 50,
    stats_every: 10,
)
"#;

/// A run that diverges stops every process with exit code 3, names the step and the particle
/// as one process does, and leaves the same complete log.
#[test]
fn a_divergence_stops_every_process_with_a_readable_log() {
    if !have_mpirun() {
        return;
    }
    let sets = ["dx=0.08", "t_end=0.5", "time_step=unchecked", "dt=0.004"];
    let (one, many) = (dir("diverge-1"), dir("diverge-2"));
    let o1 = sph()
        .args(run_args("dam-break", &sets, &one))
        .output()
        .unwrap();
    assert_eq!(o1.status.code(), Some(3), "{}", show(&o1));
    let o2 = mpirun(2)
        .args(run_args("dam-break", &sets, &many))
        .output()
        .unwrap();
    assert_eq!(o2.status.code(), Some(3), "{}", show(&o2));
    let line = |o: &Output| {
        String::from_utf8_lossy(&o.stderr)
            .lines()
            .find(|l| l.starts_with("error: diverged"))
            .map(str::to_string)
    };
    assert!(line(&o1).is_some(), "{}", show(&o1));
    assert_eq!(line(&o1), line(&o2));
    assert_same(
        &one.join("run.mcap"),
        &many.join("run.mcap"),
        "one process against many",
    );
}

/// Ctrl-C (SIGINT to mpirun, which passes it on) ends the run at a step all processes agree
/// on, and the log is complete up to there.
#[test]
fn ctrl_c_closes_the_log() {
    if !have_mpirun() {
        return;
    }
    let out = dir("interrupt");
    let mut child = mpirun(2)
        .args(run_args("dam-break", &["dx=0.04", "t_end=5"], &out))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(4));
    let pid = child.id().to_string();
    Command::new("kill").args(["-INT", &pid]).status().unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "still running 60 s after Ctrl-C"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let i = sph()
        .arg("inspect")
        .arg(out.join("run.mcap"))
        .output()
        .unwrap();
    assert!(i.status.success(), "{}", show(&i));
    assert!(show(&i).contains("complete"), "{}", show(&i));
}

/// A process that dies (aborts) takes the whole job down: mpirun returns, non-zero, well
/// within a minute, where a process left waiting for the dead one would hang.
#[test]
fn a_process_that_dies_takes_the_job_down() {
    if !have_mpirun() {
        return;
    }
    let out = dir("abort");
    let mut child = mpirun_with(3, &["-x", "SPH_TEST_ABORT_AT_STEP"])
        .env("SPH_TEST_ABORT_AT_STEP", "20")
        .args(run_args("dam-break", &["dx=0.08", "t_end=2"], &out))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("the job hangs after a process died");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    assert!(!status.success());
}
