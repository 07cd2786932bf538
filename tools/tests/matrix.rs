//! `sph matrix`: the treatment x case table, its charts, its refusals. A reduced matrix (two
//! cases, two treatments, the coarsest quick resolution) so that it runs in seconds.

use std::path::PathBuf;
use std::process::Command;

fn sph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sph"))
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sph-matrix-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

const COLUMNS: &str = "case,treatment,dx,particles,steps,wall_s,particle_steps_per_s,metric,value,drift_dx,value_median_last_s,outcome,reason,leaks,stable_dt_ratio";

/// Still water, the dam break and the sloped tank take any treatment (type II ghosts round the
/// tank, or the others along its walls). The mirrored ghosts' RMS pressure error at 20 x 20
/// after 1 s, and its median over the frames, must stay under 2 % of rho g H (measured
/// 0.05 %; the imposed ghosts of the paper, 1.2 %, would pass too: the bound is there to catch
/// a broken figure, not to rank treatments); the dynamic walls' figure is only checked to be
/// there (measured 0.80 % at 20 x 20 over 2 s in the full matrix, damped as the sloped tank).
#[test]
fn a_reduced_matrix_writes_its_table_and_charts() {
    let out = temp_dir("reduced");
    let o = out.to_str().unwrap();
    let args = [
        "matrix",
        "--quick",
        "--levels",
        "1",
        "--cases",
        "still-water,dam-break,sloped-tank",
        "--treatments",
        "dynamic,virtual_type_ii(mirrored)",
        "--out",
        o,
    ];
    let run = sph().args(args).output().unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let csv = std::fs::read_to_string(out.join("matrix.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(COLUMNS));
    let rows: Vec<Vec<String>> = lines
        .map(|l| {
            // The reason is quoted and may hold commas: split it off first.
            let (head, tail) = l.split_once(",\"").expect("a quoted reason");
            let (reason, rest) = tail.split_once("\",").expect("the reason's end");
            let mut cells: Vec<String> = head.split(',').map(String::from).collect();
            cells.push(reason.into());
            cells.extend(rest.split(',').map(String::from));
            cells
        })
        .collect();
    assert_eq!(rows.len(), 6, "{csv}");
    let find = |case: &str, t: &str| {
        rows.iter()
            .find(|r| r[0] == case && r[1] == t)
            .unwrap_or_else(|| panic!("no row {case} {t}: {csv}"))
    };
    for t in ["dynamic", "virtual_type_ii(mirrored)"] {
        let r = find("still-water", t);
        assert_eq!(r[11], "ran", "{r:?}");
        let rms: f64 = r[8].parse().unwrap();
        assert!(rms > 0.0 && rms.is_finite(), "{r:?}");
        // The median over the frames of the last second (here the whole 1 s run): read back
        // from the log's frames, so it is there and a figure of the same kind.
        let median: f64 = r[10].parse().unwrap();
        assert!(median > 0.0 && median.is_finite(), "{r:?}");
    }
    let mirrored = find("still-water", "virtual_type_ii(mirrored)");
    for (what, k) in [("at the end", 8), ("median over the last second", 10)] {
        let rms: f64 = mirrored[k].parse().unwrap();
        assert!(rms < 0.02, "still water, mirrored ghosts: RMS {what} {rms}");
    }
    // Type II ghosts are fixed: the sloped tank runs them (it has no moving wall).
    let r = find("sloped-tank", "virtual_type_ii(mirrored)");
    assert!(
        ["ran", "leaked", "diverged"].contains(&r[11].as_str()),
        "{r:?}"
    );
    // Type II ghosts in the dam break: run, with a figure or where it failed.
    let r = find("dam-break", "virtual_type_ii(mirrored)");
    assert!(
        ["ran", "leaked", "diverged"].contains(&r[11].as_str()),
        "{r:?}"
    );
    assert!(!r[8].is_empty() || !r[12].is_empty(), "{r:?}");
    let r = find("dam-break", "dynamic");
    assert_eq!(r[11], "ran");
    // No geometric run to measure the front against: the front itself.
    assert_eq!(r[7], "front_0.4s_m");
    // A treatment a case cannot build: a row with `n/a` and the case's reason, and nothing run.
    let na = temp_dir("na");
    let refused = sph()
        .args([
            "matrix",
            "--quick",
            "--levels",
            "1",
            "--cases",
            "cavity",
            "--treatments",
            "geometric",
            "--out",
            na.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(refused.status.success());
    let table = std::fs::read_to_string(na.join("matrix.csv")).unwrap();
    let row = table.lines().nth(1).unwrap();
    assert!(
        row.starts_with("cavity,geometric,") && row.contains(",n/a,"),
        "{row}"
    );
    assert!(row.contains("drive nothing"), "{row}");
    let _ = std::fs::remove_dir_all(&na);
    for f in ["matrix.png", "stability.png"] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 1000, "{f}");
    }
    // Again without --force: refused before anything runs (exit 2), the table kept.
    let again = sph().args(args).output().unwrap();
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    assert_eq!(
        std::fs::read_to_string(out.join("matrix.csv")).unwrap(),
        csv
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn unknown_cases_and_treatments_are_named() {
    let out = temp_dir("bad");
    let o = out.to_str().unwrap();
    for (flag, value) in [("--cases", "heat-plate"), ("--treatments", "ghosts")] {
        let run = sph()
            .args(["matrix", "--quick", flag, value, "--out", o])
            .output()
            .unwrap();
        assert_eq!(run.status.code(), Some(2), "{flag}");
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(err.contains(flag) && err.contains(value), "{err}");
    }
    let _ = std::fs::remove_dir_all(&out);
}
