//! Logs users can replay, resume and look at: `sph inspect`, `sph replay`, `sph resume`, and
//! nothing lost on Ctrl-C or a kill.

use sph_engine::log::LogReader;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn sph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sph"))
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sph-logs-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run_ok(args: &[&str]) -> String {
    let out = sph().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "sph {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Run a case, resume it from frame `k` of its log, and compare every later frame byte for byte.
/// (Frame k itself may differ in derived fields, such as a pressure the equation of state
/// recomputes when the run starts; they are recomputed before any use.)
fn resume_matches(case: &str, sets: &[&str], k: usize) -> PathBuf {
    let dir = temp_dir(&format!("resume-{case}"));
    let out = dir.join("out");
    let mut args = vec!["run", case, "-q", "--out", out.to_str().unwrap()];
    for s in sets {
        args.extend(["--set", s]);
    }
    // A run that ends in a divergence or at steady state still leaves its log; only the log matters.
    let _ = sph().args(&args).output().unwrap();
    let full = out.join("run.mcap");
    let resumed = dir.join("resumed.mcap");
    run_ok(&[
        "resume",
        full.to_str().unwrap(),
        "--frame",
        &k.to_string(),
        "-q",
        "--out",
        resumed.to_str().unwrap(),
    ]);
    let a = LogReader::open(&full).unwrap();
    let b = LogReader::open(&resumed).unwrap();
    let (fa, fb) = (a.frames(), b.frames());
    assert_eq!(
        fb[0].step, fa[k].step,
        "the resumed log starts at the restored frame"
    );
    assert_eq!(fa.len() - k, fb.len(), "same frames from K on");
    for j in 1..fb.len() {
        // Compared as bools: a failing assert_eq would print megabytes of JSON.
        assert!(
            a.frame_bytes(k + j) == b.frame_bytes(j),
            "{case}: frame {} differs after resuming from frame {k}",
            k + j
        );
    }
    assert!(fb.len() > 2, "the resumed run logged frames");
    dir
}

#[test]
fn resumed_heat_plate_is_bit_identical() {
    resume_matches("heat-plate", &["n_p=12", "frame_every=500"], 3);
}

#[test]
fn resumed_still_water_is_bit_identical() {
    // Treatment (c) pieces: mirrored ghosts, symplectic two-pass stepping, delta-SPH.
    resume_matches(
        "still-water",
        &[
            "nx=10",
            "ny=10",
            "t_end=0.05",
            "frame_every=50",
            "pressure=absolute",
            "boundary=virtual_type_ii(values: mirrored, layers: Some(3))",
            "density_diffusion=0.1",
            "artificial_viscosity=0.1",
            "integrator=symplectic",
        ],
        4,
    );
}

/// The cylinder: summation density under particle shifting, inlet and outlet. The density is
/// summed before the step's last shift; summed again at the shifted positions when the resumed
/// run started, the run parted from the uninterrupted one at its first step (positions 6e-9 m
/// apart 20 steps on), until summation density kept a restored frame's.
#[test]
fn resumed_cylinder_is_bit_identical() {
    resume_matches("cylinder", &["t_end=0.12", "frame_every=20"], 3);
}

#[test]
fn resumed_dam_breaks_are_bit_identical() {
    // Geometric walls (reflections, wall images, free-surface marks) and dynamic boundary
    // particles (variable dt, symplectic), at 8 cm.
    // (The dynamic treatment steps by about 1e-3 s at this spacing, the geometric by 1e-4 s.)
    for (boundary, every) in [("geometric", 200), ("dynamic", 20)] {
        let b = format!("boundary={boundary}");
        let e = format!("frame_every={every}");
        resume_matches("dam-break", &["dx=0.08", &b, "t_end=0.3", &e], 3);
    }
}

#[test]
fn inspect_and_replay_read_a_dam_break_log() {
    let dir = temp_dir("inspect-dam");
    let out = dir.join("out");
    run_ok(&[
        "run",
        "dam-break",
        "-q",
        "--set",
        "dx=0.08",
        "--set",
        "t_end=0.1",
        "--out",
        out.to_str().unwrap(),
    ]);
    let log = out.join("run.mcap");
    let text = run_ok(&["inspect", log.to_str().unwrap()]);
    // 1 m / 8 cm = 12.5 -> 13 columns (rounded half away from zero); 2 m / 8 cm = 25 rows.
    for want in [
        "complete",
        "/particles",
        "325 fluid",
        "front",
        "outside_max",
    ] {
        assert!(text.contains(want), "inspect lacks {want}: {text}");
    }
    for field in ["pressure", "speed", "density"] {
        let png = dir.join(format!("{field}.png"));
        run_ok(&[
            "replay",
            log.to_str().unwrap(),
            "--time",
            "0.1",
            "--field",
            field,
            "--out",
            png.to_str().unwrap(),
        ]);
        assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    }
    for f in ["front.png", "front.csv", "runup.png", "dam-break.csv"] {
        assert!(out.join(f).exists(), "{f} not written");
    }
}

#[test]
fn inspect_and_replay_read_a_log() {
    let dir = temp_dir("inspect");
    let out = dir.join("out");
    run_ok(&[
        "run",
        "heat-plate",
        "-q",
        "--set",
        "n_p=10",
        "--out",
        out.to_str().unwrap(),
    ]);
    let log = out.join("run.mcap");
    let text = run_ok(&["inspect", log.to_str().unwrap()]);
    for want in [
        "complete",
        "/sph/frame",
        "/sph/stats",
        "/particles",
        "foxglove.PointCloud",
        "100 thermal",
        "80 virtual_type_i",
    ] {
        assert!(text.contains(want), "inspect lacks {want}: {text}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&run_ok(&["inspect", "--json", log.to_str().unwrap()])).unwrap();
    assert_eq!(json["first_frame_particles"], 180);
    let png = dir.join("f.png");
    run_ok(&[
        "replay",
        log.to_str().unwrap(),
        "--time",
        "0.0",
        "--field",
        "temperature",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    let gif = dir.join("a.gif");
    run_ok(&[
        "replay",
        log.to_str().unwrap(),
        "--gif",
        "--out",
        gif.to_str().unwrap(),
    ]);
    assert!(std::fs::read(&gif).unwrap().starts_with(b"GIF8"));
}

/// Start a long run and wait until its log has a frame or two on disk.
fn start_long_run(out: &Path) -> std::process::Child {
    let child = sph()
        .args([
            "run",
            "still-water",
            "-q",
            "--set",
            "frame_every=20",
            "--set",
            "t_end=100",
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let part = out.join("run.mcap.part");
    let t0 = Instant::now();
    while !(part.exists() && std::fs::metadata(&part).map(|m| m.len()).unwrap_or(0) > 200_000) {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the run wrote no log"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    child
}

#[test]
fn ctrl_c_finishes_the_log() {
    let dir = temp_dir("sigint");
    let out = dir.join("out");
    let mut child = start_long_run(&out);
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    let log = LogReader::open(&out.join("run.mcap")).unwrap();
    assert!(
        log.truncated.is_none(),
        "the log was closed properly: {:?}",
        log.truncated
    );
    assert!(log.frames().len() >= 2);
    assert!(!out.join("run.mcap.part").exists());
}

#[test]
fn a_killed_run_leaves_a_readable_part_file() {
    let dir = temp_dir("sigkill");
    let out = dir.join("out");
    let mut child = start_long_run(&out);
    child.kill().unwrap(); // SIGKILL: no handler runs
    child.wait().unwrap();
    let log = LogReader::open(&out.join("run.mcap.part")).unwrap();
    assert!(log.truncated.is_some(), "a killed log has no footer");
    assert!(!log.frames().is_empty());
    let k = log.frames().len() - 1;
    // The last complete frame loads (the scene's own plugins register its components).
    let text = run_ok(&["inspect", out.join("run.mcap.part").to_str().unwrap()]);
    assert!(text.contains("cut short"), "{text}");
    let png = dir.join("last.png");
    run_ok(&[
        "replay",
        out.join("run.mcap.part").to_str().unwrap(),
        "--frame",
        &k.to_string(),
        "--out",
        png.to_str().unwrap(),
    ]);
    // And the run goes on from it: 40 steps past the last complete frame.
    let frame = &log.frames()[k];
    let dt = (log.frames()[1].time - log.frames()[0].time) / 20.0;
    let resumed = dir.join("resumed.mcap");
    run_ok(&[
        "resume",
        out.join("run.mcap.part").to_str().unwrap(),
        "--until",
        &(frame.time + 40.0 * dt).to_string(),
        "--out",
        resumed.to_str().unwrap(),
        "-q",
    ]);
    let again = LogReader::open(&resumed).unwrap();
    assert!(again.truncated.is_none());
    assert_eq!(
        again.frames()[0].step,
        frame.step,
        "starts at the frame resumed"
    );
    assert!(again.frames().last().unwrap().step >= frame.step + 40);
}

/// A cavity resumed before its steady state stops at the same step as the uninterrupted run:
/// the steady-state test's windows reach back before the restored frame, and the resumed run
/// rebuilds them from the log's stats (the frames after K, the last included, then match).
#[test]
fn resumed_cavity_stops_at_the_same_step() {
    let dir = resume_matches(
        "cavity",
        &[
            "n=16",
            "re=10",
            "boundary=virtual_type_ii(values: adami, lennard_jones: Some(r0_dx: 1.0))",
            "density=summation",
            "shepard_every=0",
            "support_dx=4.5",
            "steady_window=3",
            "dt=2e-4",
            "frame_every=400",
        ],
        5,
    );
    // The case's outputs, as `sph run` writes them, beside the resumed log.
    let csv = std::fs::read_to_string(dir.join("cavity.csv")).unwrap();
    let field = |name: &str| {
        let col = csv
            .lines()
            .next()
            .unwrap()
            .split(',')
            .position(|c| c == name);
        csv.lines().nth(1).unwrap().split(',').nth(col.unwrap())
    };
    assert_eq!(field("steady"), Some("true"), "steady: {csv}");
    assert!(dir.join("profiles.png").exists());
}

/// `sph compare`: the same run at 1 and 2 threads is the same log, bit for bit (exit 0); a run
/// with another viscosity differs, and the report names the fields (exit 1); a missing log is
/// bad input (exit 2).
#[test]
fn compare_tells_the_same_run_from_another() {
    let dir = temp_dir("compare");
    let run = |threads: &str, out: &str, sets: &[&str]| {
        let out = dir.join(out);
        let mut args = vec![
            "--threads",
            threads,
            "run",
            "dam-break",
            "-q",
            "--set",
            "dx=0.08",
            "--set",
            "t_end=0.05",
            "--out",
            out.to_str().unwrap(),
        ];
        for s in sets {
            args.extend(["--set", s]);
        }
        run_ok(&args);
        out.join("run.mcap").to_str().unwrap().to_string()
    };
    let one = run("1", "one", &[]);
    let two = run("2", "two", &[]);
    let other = run("2", "other", &["artificial_viscosity=0.3"]);
    let same = sph().args(["compare", &one, &two]).output().unwrap();
    let text = String::from_utf8_lossy(&same.stdout);
    assert!(same.status.success(), "{text}");
    assert!(
        text.contains("same:") && text.contains("bit for bit"),
        "{text}"
    );
    assert!(!text.contains("scenes differ"), "{text}");
    let differ = sph().args(["compare", &one, &other]).output().unwrap();
    let text = String::from_utf8_lossy(&differ.stdout);
    assert_eq!(differ.status.code(), Some(1), "{text}");
    assert!(text.contains("scenes differ"), "{text}");
    assert!(text.contains("artificial_viscosity: 0.3"), "{text}");
    assert!(text.contains("first difference: frame 1"), "{text}");
    assert!(text.contains("velocity.x"), "{text}");
    let missing = dir.join("missing.mcap");
    let bad = sph()
        .args(["compare", &one, missing.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}
