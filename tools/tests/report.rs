//! `sph report LOG`: every built-in case's outputs rebuilt from its log alone are the files `sph
//! run` wrote (CSV byte for byte, the pictures too); earlier outputs are not replaced without
//! `--force`; logs of the earlier format are refused, as the README says.

use std::path::{Path, PathBuf};
use std::process::Command;

fn sph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sph"))
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sph-report-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(args: &[&str]) -> String {
    let out = sph().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The output files of a folder (the log left out), sorted.
fn outputs(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.ends_with(".mcap"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_builtin_case_reports_the_same_outputs_from_its_log() {
    let dir = temp_dir("builtins");
    let cases: [(&str, &[&str]); 6] = [
        ("heat-plate", &["n_p=12"]),
        (
            "still-water",
            &["nx=10", "ny=10", "dx=0.1", "dt=5e-4", "t_end=0.05"],
        ),
        ("cavity", &["n=12", "t_end=0.002"]),
        (
            "dam-break",
            &["dx=0.1", "t_end=0.45", "snapshot_times=[0.2, 0.4]"],
        ),
        (
            "../cases/examples/piston-wavemaker.ron",
            &["dx=0.05", "t_end=0.05"],
        ),
        (
            "beach-wave",
            &[
                "dx=0.04",
                "t_end=0.3",
                "snapshot_time=0.2",
                "periods=(0.05, 0.2)",
            ],
        ),
    ];
    for (case, sets) in cases {
        let name = Path::new(case)
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let run = dir.join(format!("{name}-run"));
        let scene = if case.ends_with(".ron") {
            format!("{}/{case}", env!("CARGO_MANIFEST_DIR"))
        } else {
            case.to_string()
        };
        let mut args = vec!["run", scene.as_str(), "-q", "--out", run.to_str().unwrap()];
        for s in sets {
            args.extend(["--set", s]);
        }
        ok(&args);
        let log = run.join("run.mcap");
        let rebuilt = dir.join(format!("{name}-report"));
        ok(&[
            "report",
            log.to_str().unwrap(),
            "--out",
            rebuilt.to_str().unwrap(),
        ]);
        let files = outputs(&run);
        assert!(
            files.iter().any(|f| f.ends_with(".csv")),
            "{name}: {files:?}"
        );
        assert_eq!(files, outputs(&rebuilt), "{name}: the same files");
        for f in &files {
            let (a, b) = (
                std::fs::read(run.join(f)).unwrap(),
                std::fs::read(rebuilt.join(f)).unwrap(),
            );
            assert!(a == b, "{name}: {f} rebuilt from the log differs");
        }
        // Into the run's own folder (the default): refused without --force, nothing changed.
        let out = sph()
            .args(["report", log.to_str().unwrap()])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{name}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("--force"));
        ok(&["report", log.to_str().unwrap(), "--force"]);
    }
}

/// A log of format 1 (before particle ids and the run record): inspected and replayed, not
/// resumed or reported; the message says why.
#[test]
fn a_log_of_the_earlier_format_is_read_but_not_resumed_or_reported() {
    let dir = temp_dir("format1");
    let log = format!(
        "{}/../tests/fixtures/format1-heat-plate.mcap",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = ok(&["inspect", &log]);
    assert!(text.contains("format    1"), "{text}");
    let png = dir.join("f.png");
    ok(&["replay", &log, "--out", png.to_str().unwrap()]);
    assert!(png.exists());
    for args in [
        vec![
            "resume",
            log.as_str(),
            "--out",
            dir.join("r.mcap").to_str().unwrap(),
        ],
        vec![
            "report",
            log.as_str(),
            "--out",
            dir.join("rep").to_str().unwrap(),
        ],
    ] {
        let out = sph().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("format 1") && err.contains("not resumed or reported"),
            "{err}"
        );
    }
    assert!(!dir.join("r.mcap").exists() && !dir.join("rep").exists());
}
