//! The `sph` command line: exit codes, messages and "nothing written" on bad input.

use std::path::PathBuf;
use std::process::Command;

fn sph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sph"))
}

/// The RON text of a built-in scene.
fn builtin_text(name: &str) -> &'static str {
    sph_cases::Registry::builtin()
        .get(name)
        .and_then(|e| e.default_scene)
        .unwrap()
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sph-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn list_names_every_builtin() {
    let out = sph().arg("list").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for e in sph_cases::Registry::builtin().entries() {
        assert!(text.contains(e.name), "{text}");
    }
}

#[test]
fn malformed_scene_gives_file_line_column_and_exit_2_and_writes_nothing() {
    let dir = temp_dir("malformed");
    let scene = dir.join("bad.ron");
    let good = builtin_text("heat-plate");
    // Break the value of one field on a known line.
    let line = good
        .lines()
        .position(|l| l.contains("diffusivity:"))
        .unwrap()
        + 1;
    let bad = good.replace("diffusivity: 1.0,", "diffusivity: one,");
    std::fs::write(&scene, bad).unwrap();
    let out_dir = dir.join("out");
    let out = sph()
        .args([
            "run",
            scene.to_str().unwrap(),
            "--quiet",
            "--out",
            out_dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("bad.ron:{line}:")), "{err}");
    assert!(err.contains("diffusivity"), "{err}");
    assert!(!out_dir.exists(), "nothing may be written on bad input");
}

#[test]
fn unknown_field_and_bad_override_are_named() {
    let dir = temp_dir("unknown");
    let scene = dir.join("extra.ron");
    let text = builtin_text("heat-plate").replace("n_p: 50,", "n_p: 50, speed: 3,");
    std::fs::write(&scene, text).unwrap();
    let out = sph()
        .args(["run", scene.to_str().unwrap(), "-q"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("speed"));

    // Each bad override exits 2 and its message holds the words given.
    let refused = |args: &[&str], words: &[&str], what: &str| {
        let out = sph().args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(words.iter().all(|w| err.contains(w)), "{what}: {err}");
    };
    refused(
        &["run", "heat-plate", "-q", "--set", "warp=9"],
        &["warp", "n_p"],
        "lists the valid fields",
    );
    refused(
        &["run", "heat-plate", "-q", "--set", "kernel=octic"],
        &["quintic"],
        "lists the valid kernels",
    );
    refused(
        &["run", "cavity", "-q", "--set", "boundary=sponge"],
        &["boundary", "virtual_type_ii"],
        "names the field and lists the valid treatments",
    );
}

#[test]
fn unstable_time_step_is_refused_before_anything_is_written() {
    let dir = temp_dir("dt");
    let out_dir = dir.join("out");
    let out = sph()
        .args([
            "run",
            "heat-plate",
            "-q",
            "--set",
            "dt=1e-3",
            "--out",
            out_dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("stability bound"));
    assert!(!out_dir.exists());
}

#[test]
fn a_fluid_block_outside_its_tank_and_bad_wall_settings_are_refused() {
    let dir = temp_dir("block");
    let out_dir = dir.join("out");
    for (set, field) in [
        ("column_width=5", "column_width"),
        ("restitution=1.5", "restitution"),
        ("boundary=dynamic(layers: 0)", "layers"),
        ("dx=-0.01", "dx"),
        (
            "free_surface=Some(threshold: 4, pressure: keep)",
            "free_surface",
        ),
        (
            "transport_velocity=Some(background: -1.0)",
            "transport_velocity.background",
        ),
    ] {
        let out = sph()
            .args(["run", "dam-break", "-q", "--set", set, "--out"])
            .arg(&out_dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{set}: {err}");
        assert!(
            err.contains(field),
            "{set}: the message does not name {field}: {err}"
        );
        assert!(!out_dir.exists(), "{set}: something was written");
    }
    // The Taylor-Green vortex shifts its particles: the transport velocity beside the shifting
    // is refused, by name.
    let out = sph()
        .args([
            "run",
            "taylor-green",
            "-q",
            "--set",
            "transport_velocity=Some(())",
        ])
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("transport_velocity") && err.contains("shifting"),
        "{err}"
    );
    assert!(!out_dir.exists());
}

#[test]
fn a_small_run_writes_its_outputs() {
    let dir = temp_dir("small");
    let out_dir = dir.join("out");
    let out = sph()
        .args([
            "run",
            "heat-plate",
            "-q",
            "--set",
            "n_p=12",
            "--out",
            out_dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in ["run.mcap", "field.png", "error.png", "errors.csv"] {
        assert!(out_dir.join(f).exists(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out_dir.join("errors.csv")).unwrap();
    assert!(csv.starts_with("n_p,kernel,boundary"));
    assert!(csv
        .lines()
        .nth(1)
        .unwrap()
        .starts_with("12,cubic,virtual_type_i,"));
}

/// The ordinary formulation with the paper's Euler stepping blows up (see the still-water study):
/// the run stops with exit code 3, names the step and the particle, and the log is complete.
#[test]
fn a_diverging_run_exits_3_and_leaves_a_readable_log() {
    let dir = temp_dir("diverge");
    let out_dir = dir.join("out");
    let out = sph()
        .args([
            "run",
            "still-water",
            "-q",
            "--set",
            "pressure=absolute",
            "--set",
            "nx=12",
            "--set",
            "ny=12",
            "--out",
            out_dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("diverged at step") && err.contains("particle"),
        "{err}"
    );
    let log = sph_engine::log::LogReader::open(&out_dir.join("run.mcap")).unwrap();
    assert!(log.truncated.is_none());
    assert!(
        log.frames().len() >= 2,
        "the initial frame and the last one"
    );
}

#[test]
fn an_earlier_log_is_not_replaced_without_force() {
    let dir = temp_dir("force");
    let out_dir = dir.join("out");
    let args = [
        "run",
        "heat-plate",
        "-q",
        "--set",
        "n_p=8",
        "--out",
        out_dir.to_str().unwrap(),
    ];
    assert!(sph().args(args).output().unwrap().status.success());
    let before = std::fs::read(out_dir.join("run.mcap")).unwrap();
    let again = sph().args(args).output().unwrap();
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    assert_eq!(
        std::fs::read(out_dir.join("run.mcap")).unwrap(),
        before,
        "the earlier log is untouched"
    );
    let forced = sph().args(args).arg("--force").output().unwrap();
    assert!(forced.status.success());

    // A sweep, which writes a log per run under fixed names, refuses the same way.
    let before = std::fs::read(out_dir.join("run.mcap")).unwrap();
    let sweep = sph()
        .args([
            "run",
            "dam-break",
            "--sweep",
            "-q",
            "--out",
            out_dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(sweep.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&sweep.stderr).contains("--force"));
    assert_eq!(std::fs::read(out_dir.join("run.mcap")).unwrap(), before);
}

#[test]
fn an_unwritable_output_directory_is_named() {
    let dir = temp_dir("unwritable");
    // A file where the output directory should be: creating it fails whatever the user's rights.
    let blocker = dir.join("blocker");
    std::fs::write(&blocker, b"not a directory").unwrap();
    let out = sph()
        .args([
            "run",
            "heat-plate",
            "-q",
            "--set",
            "n_p=8",
            "--out",
            blocker.join("out").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_ne!(out.status.code(), Some(0));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("blocker"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A free-form scene whose fluid overlaps a wall, or lies outside its domain, is refused with
/// exit code 2; the message names the file, the line where the block is written and the
/// field, and nothing is written.
#[test]
fn a_free_form_scene_with_fluid_in_a_wall_or_outside_its_domain_is_refused() {
    let dir = temp_dir("freeform");
    let good = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../cases/examples/dam-break-obstacle.ron"
    ))
    .unwrap();
    let block = "            (min: (0.0, 0.0), max: (0.146, 0.292)),";
    assert!(good.contains(block), "the example changed");
    let line = good.lines().position(|l| l == block).unwrap() + 1;
    for (name, extra, says) in [
        // Over the obstacle on the floor.
        (
            "overlap",
            "            (min: (0.28, 0.0), max: (0.33, 0.02)),",
            "far side of walls[0]",
        ),
        // Past the right wall and out of the domain.
        (
            "outside",
            "            (min: (0.5, 0.1), max: (0.7, 0.2)),",
            "not inside the domain",
        ),
    ] {
        let scene = dir.join(format!("{name}.ron"));
        std::fs::write(&scene, good.replace(block, &format!("{block}\n{extra}"))).unwrap();
        let out_dir = dir.join("out");
        let out = sph()
            .args(["run", scene.to_str().unwrap(), "-q", "--out"])
            .arg(&out_dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        // The second block's `min:` is on the line after the first block's.
        assert!(
            err.contains(&format!("{name}.ron:{}: field `blocks[1].min`", line + 1)),
            "{name}: {err}"
        );
        assert!(err.contains(says), "{name}: {err}");
        assert!(!out_dir.exists(), "{name}: something was written");
    }
}

/// `sph chart KIND FILES... --out OUT`.
fn chart(kind: &str, files: &[&std::path::PathBuf], out: &std::path::Path) -> std::process::Output {
    sph()
        .args(["chart", kind])
        .args(files)
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap()
}

/// `chart` on bad input: exit 2, nothing written; returns what it printed on stderr.
fn refused_chart(kind: &str, files: &[&std::path::PathBuf], out: &std::path::Path) -> String {
    let o = chart(kind, files, out);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!out.exists(), "nothing may be written on bad input");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `sph chart cavity` reads cavity.csv files by column name, keeps the steady Re = 100 runs
/// that did not diverge, carries their CFL factor into pareto.csv (files from before the `cfl`
/// column have none), and names the file, line and field of a bad value (exit 2, nothing
/// written).
#[test]
fn cavity_chart_combines_runs_and_names_bad_fields() {
    let dir = temp_dir("chart");
    let header = "n,boundary,re,h_dx,steady,wall_s,u_max_dev,v_max_dev,leaked_max,diverged";
    let a = dir.join("sweep.csv");
    std::fs::write(
        &a,
        format!(
            "{header}\n\
             40,no_slip_ghosts,100,1.5,true,36.8,0.013,0.012,0,false\n\
             40,lennard_jones,100,1.25,true,55.3,0.053,0.032,0,false\n\
             20,lennard_jones,100,1.25,false,1.3,,,0,true\n\
             40,no_slip_ghosts,10,1.5,true,30.0,0.2,0.2,0,false\n\
             30,no_slip_ghosts,100,1.5,false,99.0,0.05,0.05,0,false\n"
        ),
    )
    .unwrap();
    // Another file, its columns in another order, with the CFL factor.
    let b = dir.join("n80.csv");
    std::fs::write(
        &b,
        "boundary,n,h_dx,re,steady,diverged,wall_s,cfl,v_max_dev,u_max_dev\n\
         no_slip_ghosts,80,1.5,100,true,false,224.2,0.6,0.0067,0.0115\n",
    )
    .unwrap();
    let out_dir = dir.join("out");
    let out = chart("cavity", &[&a, &b], &out_dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out_dir.join("pareto.png").exists());
    let csv = std::fs::read_to_string(out_dir.join("pareto.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(
        rows,
        [
            "lennard_jones,1.25,,40,55.300,0.05300",
            "no_slip_ghosts,1.5,,40,36.800,0.01300",
            "no_slip_ghosts,1.5,0.6,80,224.200,0.01150",
        ],
        "{csv}"
    );

    std::fs::write(&b, "n,boundary,re,h_dx,steady,wall_s,u_max_dev,v_max_dev,diverged\n80,no_slip_ghosts,100,1.5,true,fast,0.01,0.01,false\n").unwrap();
    let bad_out = dir.join("bad-out");
    let err = refused_chart("cavity", &[&a, &b], &bad_out);
    assert!(err.contains("n80.csv:2: field `wall_s`"), "{err}");
}

/// `sph chart cylinder` draws the resolution study from cylinder.csv files run apart: a line per
/// fit order (files from before the `fit` column are the first-order fit's), diverged runs left
/// out, the points sorted; a bad value names the file, line and field (exit 2, nothing written).
#[test]
fn cylinder_chart_combines_runs_by_fit_and_names_bad_fields() {
    let dir = temp_dir("chart-cylinder");
    let old = "dx,d_over_dx,fluid,steps,t_end,steady_since,cd,cl,dp,recirculation,cd_ref,cl_ref,dp_ref,recirculation_ref,wall_s,diverged";
    let a = dir.join("old.csv");
    std::fs::write(
        &a,
        format!(
            "{old}\n\
             0.005,20,35748,3249,2.5,,5.78,0.0015,0.119,0.0878,5.58,0.0107,0.1174,0.0847,776.8,false\n\
             0.01,10,8932,2500,2.5,,5.589,0.04,0.1183,0.0794,5.58,0.0107,0.1174,0.0847,215.1,false\n\
             0.02,5,2000,100,0.1,,,,,,5.58,0.0107,0.1174,0.0847,1.0,true\n"
        ),
    )
    .unwrap();
    let b = dir.join("second.csv");
    std::fs::write(
        &b,
        format!(
            "{old},fit\n\
             0.01,10,8932,2500,2.5,,5.9235,-0.09,0.1357,0.0863,5.58,0.0107,0.1174,0.0847,126.3,false,second\n"
        ),
    )
    .unwrap();
    let out_dir = dir.join("out");
    let out = chart("cylinder", &[&a, &b], &out_dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out_dir.join("convergence.png").exists());
    let csv = std::fs::read_to_string(out_dir.join("convergence.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(
        rows,
        [
            "first,10,5.589000,0.118300,0.079400",
            "first,20,5.780000,0.119000,0.087800",
            "second,10,5.923500,0.135700,0.086300",
        ],
        "{csv}"
    );
    std::fs::write(
        &b,
        format!("{old},fit\n0.01,10,8932,2500,2.5,,high,-0.09,0.1357,0.0863,5.58,0.0107,0.1174,0.0847,126.3,false,second\n"),
    )
    .unwrap();
    let bad_out = dir.join("bad-out");
    let err = refused_chart("cylinder", &[&a, &b], &bad_out);
    assert!(err.contains("second.csv:2: field `cd`"), "{err}");
}

/// `sph chart dam-break` keeps the resolution study's rows of dam-break.csv files (the scene's
/// two runs and the `dx=` runs that reached 0.4 s; not the failure study's), writes their
/// differences from the finest geometric run, and names the file, line and field of a bad
/// value (exit 2, nothing written).
#[test]
fn dam_break_chart_keeps_the_resolution_study() {
    let dir = temp_dir("chart-dam-break");
    let header = "label,boundary,dx_m,diverged,fluid,wall_s,front_at_0.4_m";
    let a = dir.join("dam-break.csv");
    std::fs::write(
        &a,
        format!(
            "{header}\n\
             geometric,geometric,0.0286,,2450,7.7,2.34577\n\
             dynamic,dynamic,0.03,,2211,5.3,2.28781\n\
             geometric cr=0.5,geometric,0.0286,,2450,8.4,2.34602\n\
             paper recipe,geometric,0.0286,\"diverged at step 219\",2556,0.4,\n\
             geometric dx=0.01,geometric,0.01,,20000,266.3,2.36311\n\
             dynamic dx=0.01,dynamic,0.01,,20000,169.4,2.35960\n"
        ),
    )
    .unwrap();
    let out_dir = dir.join("out");
    let out = chart("dam-break", &[&a], &out_dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out_dir.join("convergence.png").exists());
    assert!(out_dir.join("cost.png").exists());
    let csv = std::fs::read_to_string(out_dir.join("convergence.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    // Advance differences from the geometric run at 1 cm (advance 1.36311 m).
    assert_eq!(
        rows,
        [
            "geometric,0.0286,2.34577,7.700,-0.01272",
            "geometric,0.01,2.36311,266.300,0.00000",
            "dynamic,0.03,2.28781,5.300,-0.05524",
            "dynamic,0.01,2.35960,169.400,-0.00257",
        ],
        "{csv}"
    );
    std::fs::write(
        &a,
        format!("{header}\ngeometric dx=0.01,geometric,0.01,,20000,slow,2.36\n"),
    )
    .unwrap();
    let bad_out = dir.join("bad-out");
    let err = refused_chart("dam-break", &[&a], &bad_out);
    assert!(err.contains("dam-break.csv:2: field `wall_s`"), "{err}");
    // Runs of two different scenes (files without the geometry columns are of the built-in
    // one) are not charted together.
    std::fs::write(
        &a,
        format!("{header}\ngeometric dx=0.01,geometric,0.01,,20000,266.3,2.36311\n"),
    )
    .unwrap();
    let b = dir.join("wide.csv");
    std::fs::write(
        &b,
        "label,boundary,dx_m,column_width_m,column_height_m,tank_width_m,tank_height_m,gravity,diverged,wall_s,front_at_0.4_m\n\
         dynamic,dynamic,0.03,2,2,4,4,9.81,,10.0,3.1\n",
    )
    .unwrap();
    let err = refused_chart("dam-break", &[&a, &b], &bad_out);
    assert!(err.contains("different dam breaks"), "{err}");
    assert!(
        err.contains("wide.csv:2"),
        "the file and line are named: {err}"
    );
    // Continuity and ghost-node dynamic walls are not charted as one line; a file without a
    // study's rows is refused.
    std::fs::write(
        &b,
        "label,boundary,dx_m,wall_density,diverged,wall_s,front_at_0.4_m\n\
         dynamic,dynamic,0.03,continuity,,5.3,2.288\n\
         dynamic dx=0.02,dynamic,0.02,ghost_node,,20.0,2.31\n",
    )
    .unwrap();
    std::fs::write(
        &a,
        format!("{header}\ngeometric cr=0.5,geometric,0.0286,,2450,8.4,2.346\n"),
    )
    .unwrap();
    for (file, says) in [
        (&b, "different densities"),
        (&a, "no run of a resolution study"),
    ] {
        let err = refused_chart("dam-break", &[file], &bad_out);
        assert!(err.contains(says), "{err}");
    }
}

/// Every case whose walls can be mirrored ghosts takes them entering continuity with their
/// wall's velocity (the continuity rates then computed apart: the dam break's fused rates
/// refused it at the start, before its context knew); the cavity, whose ghost walls have no
/// wall velocity for continuity, refuses it by field rather than ignoring it.
#[test]
fn ghosts_with_their_walls_velocity_in_continuity_run_in_every_case_that_has_them() {
    let dir = temp_dir("wall-continuity");
    let wall = "boundary=virtual_type_ii(values: mirrored, continuity: wall)";
    let run = |case: &str| {
        let out = dir.join(case);
        sph()
            .args(["run", case, "-q", "--set", wall, "--set", "t_end=0.004"])
            .args(["--out", out.to_str().unwrap()])
            .output()
            .unwrap()
    };
    for case in ["still-water", "dam-break", "beach-wave", "cylinder"] {
        let out = run(case);
        assert!(
            out.status.success(),
            "{case}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let out = run("cavity");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("boundary.virtual_type_ii.continuity"), "{err}");
    assert!(!dir.join("cavity").exists(), "nothing written");
}
