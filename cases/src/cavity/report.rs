//! Cavity outputs: the figures (vortex centre, centreline deviations from Ghia, leaks, cost),
//! cavity.csv, profiles.png and streamlines.png; the sweep (Re list, both treatments, the
//! resolution study, the Pareto chart); the Pareto chart of several runs' cavity.csv files; the
//! benchmark series; the validation run.

use super::{
    figures, ghia_u, ghia_v, ghia_vortex, with_treatment, Cavity, CavityBoundary, CavityFigures,
    StreamFunction, WindowMean, STOKES_VORTEX,
};
use crate::case::{Check, Scene};
use crate::csv_table::Table;
use crate::failure::Failure;
use crate::plot::{self, Axes, FieldPlot, Segment, Series, SeriesStyle};
use crate::report::{Outputs, RunLog};
use crate::study::Study;
use sph_engine::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub const CSV_HEADER: &str = "n,boundary,re,kernel,h_dx,integrator,cfl,lj_r0_dx,lj_strength,steady,t_end_s,t_over_t_ref,steps,dt_last_s,dt_bound_min_s,wall_s,particle_steps_per_s,vortex_x,vortex_y,psi_min,u_max_dev,u_rms_dev,v_max_dev,v_rms_dev,leaked_max,diverged";

/// What a cavity run is judged by, read back from its log.
struct Judged {
    /// The figures of the fields averaged over the last steady-state window when there is one
    /// (see `WindowMean`), else those of the final state; and which.
    figures: CavityFigures,
    what: String,
    steady_at: Option<f64>,
    leaked_now: usize,
    leaked_max: usize,
    dt_bound_min: Option<f64>,
}

fn judge(run: &RunLog<Cavity>) -> Judged {
    let (figures, what) = match run.result::<WindowMean>("window_mean") {
        Some(w) => (
            w.figures,
            format!(
                "mean of {} logged steps over t = {:.4}..{:.4} s",
                w.samples, w.from, w.to
            ),
        ),
        None => (figures(run.params(), &run.world), "final state".into()),
    };
    Judged {
        figures,
        what,
        steady_at: run.result("steady_at"),
        leaked_now: run.result("leaked_now").unwrap_or(0),
        leaked_max: run.result("leaked_max").unwrap_or(0),
        dt_bound_min: run.result("dt_bound_min"),
    }
}

fn csv_row(run: &RunLog<Cavity>, j: &Judged) -> String {
    let (p, r, f) = (run.params(), &run.record, &j.figures);
    let t = run.clock.time;
    format!(
        "{},{},{},{},{},{},{},{},{},{},{:.5},{:.3},{},{:.4e},{:.4e},{:.3},{:.4e},{:.4},{:.4},{:.5},{:.4},{:.4},{:.4},{:.4},{},{}",
        p.n,
        p.walls().name(),
        p.re,
        p.fluid.kernel.name(),
        p.h_over_dx(),
        p.integrator().name(),
        p.step_cfl(),
        p.lennard_jones_wall().map_or(0.0, |l| l.r0_dx),
        p.lennard_jones().map_or(0.0, |l| l.strength),
        j.steady_at.is_some(),
        t,
        t / p.reference_time(),
        r.steps,
        run.clock.dt,
        j.dt_bound_min.unwrap_or(f64::NAN),
        r.wall_s,
        r.particle_steps_per_s(),
        f.vortex.x,
        f.vortex.y,
        f.psi_min,
        f.errors.u_max,
        f.errors.u_rms,
        f.errors.v_max,
        f.errors.v_rms,
        j.leaked_max,
        run.diverged().is_some()
    )
}

fn print_figures(run: &RunLog<Cavity>, j: &Judged) {
    let (p, f) = (run.params(), &j.figures);
    println!("  figures of     {}", j.what);
    match j.steady_at {
        Some(s) => println!(
            "  steady state   t = {:.4} s = {:.2} T (T = {:.3e} s), wall time {:.2} s",
            s,
            s / p.reference_time(),
            p.reference_time(),
            run.record.wall_s
        ),
        None => println!(
            "  steady state   not reached by t = {:.4} s ({:.2} T)",
            run.clock.time,
            run.clock.time / p.reference_time()
        ),
    }
    if let Some(b) = j.dt_bound_min {
        println!(
            "  time step      {}, dt = {:.3e} s at the end; smallest bound met {:.3e} s (c0 = {:.4e} m/s, U = {:.4e} m/s)",
            p.integrator().name(),
            run.clock.dt,
            b,
            p.sound_speed(),
            p.lid_speed()
        );
    }
    println!(
        "  vortex centre  ({:.4}, {:.4}) L, psi_min = {:.5} U L",
        f.vortex.x, f.vortex.y, f.psi_min
    );
    let g = ghia_vortex();
    let s = STOKES_VORTEX;
    println!(
        "                 vs Ghia Re=100 ({:.4}, {:.4}): {:+.2} %, {:+.2} %; vs Stokes ({:.3}, {:.3}): {:+.2} %, {:+.2} %",
        g.x,
        g.y,
        100.0 * (f.vortex.x - g.x) / g.x,
        100.0 * (f.vortex.y - g.y) / g.y,
        s.x,
        s.y,
        100.0 * (f.vortex.x - s.x) / s.x,
        100.0 * (f.vortex.y - s.y) / s.y
    );
    println!(
        "  centrelines    vs Ghia Re=100 (15 interior points each): u max {:.4} U, rms {:.4} U; v max {:.4} U, rms {:.4} U",
        f.errors.u_max, f.errors.u_rms, f.errors.v_max, f.errors.v_rms
    );
    println!(
        "  leaks          {} fluid particles outside the cavity now, {} at most",
        j.leaked_now, j.leaked_max
    );
}

/// Contour segments of the stream function at `level` (marching squares on the node grid), in
/// world coordinates (m).
fn contour(s: &StreamFunction, level: f64, side: f64) -> Vec<Segment> {
    let m = s.m;
    let h = side / (m - 1) as f64;
    let mut out = Vec::new();
    for j in 0..m - 1 {
        for i in 0..m - 1 {
            // Corners counter-clockwise from the bottom left, and the edges between them.
            let c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let val = |k: usize| s.psi[c[k].1][c[k].0];
            let mut pts = Vec::with_capacity(4);
            for k in 0..4 {
                let (a, b) = (val(k), val((k + 1) % 4));
                if (a < level) != (b < level) {
                    let t = (level - a) / (b - a);
                    let (pa, pb) = (c[k], c[(k + 1) % 4]);
                    let x = (pa.0 as f64 + t * (pb.0 as f64 - pa.0 as f64)) * h;
                    let y = (pa.1 as f64 + t * (pb.1 as f64 - pa.1 as f64)) * h;
                    pts.push((x, y));
                }
            }
            // Two crossings: one segment; four (a saddle): pair them in order.
            for pair in pts.chunks(2) {
                if pair.len() == 2 {
                    out.push((pair[0], pair[1]));
                }
            }
        }
    }
    out
}

/// The stream lines: psi contours at fractions of psi_min (the primary vortex), a cross at
/// its centre, and the cavity's walls.
fn stream_lines(p: &Cavity, f: &CavityFigures) -> Vec<Segment> {
    let l = p.side;
    let mut lines = Vec::new();
    for frac in [
        0.01, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.97,
    ] {
        lines.extend(contour(&f.stream, frac * f.psi_min, l));
    }
    let (cx, cy) = (f.vortex.x * l, f.vortex.y * l);
    let d = 0.02 * l;
    lines.push(((cx - d, cy), (cx + d, cy)));
    lines.push(((cx, cy - d), (cx, cy + d)));
    lines.extend([
        ((0.0, 0.0), (l, 0.0)),
        ((l, 0.0), (l, l)),
        ((l, l), (0.0, l)),
        ((0.0, l), (0.0, 0.0)),
    ]);
    lines
}

/// A run in words, for titles and legends.
fn label(p: &Cavity) -> String {
    format!("{}, {} x {}, Re = {}", p.walls().describe(), p.n, p.n, p.re)
}

/// streamlines.png: the fluid particles coloured by speed / U, with the stream lines.
fn streamlines_png(
    path: &Path,
    p: &Cavity,
    world: &World,
    f: &CavityFigures,
) -> Result<(), Failure> {
    let u = p.lid_speed();
    let pts: Vec<(f64, f64, f64)> = world
        .query::<(&Position, &Velocity, &Fluid)>()
        .iter()
        .map(|(x, v, _)| (x.0.x, x.0.y, v.0.length() / u))
        .collect();
    let lines = stream_lines(p, f);
    plot::field_png(
        path,
        &FieldPlot {
            title: format!(
                "{}: |v|/U, stream lines; centre ({:.3}, {:.3}) L",
                label(p),
                f.vortex.x,
                f.vortex.y
            ),
            points: &pts,
            range: Some((0.0, 1.0)),
            marker_size: 0.45 * p.dx(),
            diverging: false,
            colorbar_label: "|v| / U".into(),
            lines: &lines,
        },
    )?;
    Ok(())
}

/// profiles.png: u(y)/U on x = L/2 and v(x)/U on y = L/2 of each run, with Ghia's points.
fn profiles_png(path: &Path, runs: &[(&Cavity, &CavityFigures)]) -> Result<(), Failure> {
    let mut series = Vec::new();
    for (p, f) in runs {
        series.push(Series {
            name: format!("{}: u/U on x = L/2 (against y/L)", label(p)),
            points: f.u_profile.clone(),
            style: SeriesStyle::Line,
        });
        series.push(Series {
            name: format!("{}: v/U on y = L/2 (against x/L)", label(p)),
            points: f.v_profile.clone(),
            style: SeriesStyle::Dashed,
        });
    }
    series.push(Series {
        name: "Ghia et al. 1982, Re = 100: u/U".into(),
        points: ghia_u(),
        style: SeriesStyle::Markers,
    });
    series.push(Series {
        name: "Ghia et al. 1982, Re = 100: v/U".into(),
        points: ghia_v(),
        style: SeriesStyle::Markers,
    });
    plot::line_chart(
        path,
        &Axes {
            title: "Cavity centrelines: u(y) at x = L/2 and v(x) at y = L/2".into(),
            x_label: "y / L (for u), x / L (for v)".into(),
            y_label: "velocity / U".into(),
            log_x: false,
            log_y: false,
        },
        &series,
    )?;
    Ok(())
}

/// After a run: figures, cavity.csv, profiles.png, streamlines.png.
pub(super) fn report_run(run: &RunLog<Cavity>, out: &mut Outputs) -> Result<(), Failure> {
    let j = judge(run);
    print_figures(run, &j);
    out.text(
        "cavity.csv",
        &format!("{CSV_HEADER}\n{}\n", csv_row(run, &j)),
    )?;
    profiles_png(&out.path("profiles.png"), &[(run.params(), &j.figures)])?;
    streamlines_png(
        &out.path("streamlines.png"),
        run.params(),
        &run.world,
        &j.figures,
    )
}

/// One finished run of the sweep.
struct Done {
    params: Cavity,
    figures: CavityFigures,
    wall_s: f64,
    steady: bool,
    leaked: usize,
    diverged: Option<String>,
}

fn run_one(
    scene: &Scene<Cavity>,
    p: &Cavity,
    csv: &mut String,
    study: &Study,
) -> Result<Done, Failure> {
    let name = format!("{}-{}-re{}", p.walls().name(), p.n, p.re);
    let run = study.run(&scene.with(p.clone()), &name)?.log;
    let j = judge(&run);
    let row = csv_row(&run, &j);
    if study.verbose {
        println!("{row}");
        if let Some(e) = run.diverged() {
            println!("  ({e})");
        }
    }
    let _ = writeln!(csv, "{row}");
    Ok(Done {
        steady: j.steady_at.is_some(),
        leaked: j.leaked_max,
        diverged: run.diverged().map(str::to_string),
        params: p.clone(),
        figures: j.figures,
        wall_s: run.record.wall_s,
    })
}

/// `sph run cavity --sweep`: (1) every Re of `sweep_re` with both wall treatments at the
/// scene's resolution; (2) at Re = 100, every resolution of `sweep_n` with both treatments.
/// cavity.csv (one row per run), vortex.png (centre against Re), profiles.png (Re = 100),
/// pareto.png (centreline error against wall time to steady state); a log per run.
pub(super) fn sweep(scene: &Scene<Cavity>, study: &Study) -> Result<(), Failure> {
    let base = &scene.case;
    let mut csv = format!("{CSV_HEADER}\n");
    let mut by_re: Vec<Done> = Vec::new();
    for boundary in CavityBoundary::ALL {
        for &re in &base.sweep_re {
            let p = Cavity {
                re,
                ..with_treatment(base, boundary)
            };
            by_re.push(run_one(scene, &p, &mut csv, study)?);
        }
    }
    let mut by_n: Vec<Done> = Vec::new();
    for boundary in CavityBoundary::ALL {
        for &n in &base.sweep_n {
            let p = Cavity {
                re: 100.0,
                n,
                ..with_treatment(base, boundary)
            };
            // The Re = 100 run at the scene's resolution is already done.
            if let Some(d) = by_re.iter().find(|d| d.params == p) {
                by_n.push(Done {
                    params: d.params.clone(),
                    figures: d.figures.clone(),
                    wall_s: d.wall_s,
                    steady: d.steady,
                    leaked: d.leaked,
                    diverged: d.diverged.clone(),
                });
                continue;
            }
            by_n.push(run_one(scene, &p, &mut csv, study)?);
        }
    }
    let mut out = study.outputs()?;
    out.text("cavity.csv", &csv)?;
    // Vortex centre against Re, with Ghia's (Re = 100) and the Stokes value (drawn at the
    // smallest Re of the sweep).
    let mut series = Vec::new();
    for boundary in CavityBoundary::ALL {
        let runs: Vec<&Done> = by_re
            .iter()
            .filter(|d| d.params.walls() == boundary)
            .collect();
        series.push(Series {
            name: format!("{}: x / L", boundary.describe()),
            points: runs
                .iter()
                .map(|d| (d.params.re, d.figures.vortex.x))
                .collect(),
            style: SeriesStyle::LineMarkers,
        });
        series.push(Series {
            name: format!("{}: y / L", boundary.describe()),
            points: runs
                .iter()
                .map(|d| (d.params.re, d.figures.vortex.y))
                .collect(),
            style: SeriesStyle::Dashed,
        });
    }
    let re_min = base.sweep_re.iter().copied().fold(f64::INFINITY, f64::min);
    let g = ghia_vortex();
    series.push(Series {
        name: "Ghia et al. 1982 (Re = 100) and Stokes flow (Burggraf 1966): x / L, y / L".into(),
        points: vec![
            (100.0, g.x),
            (100.0, g.y),
            (re_min, STOKES_VORTEX.x),
            (re_min, STOKES_VORTEX.y),
        ],
        style: SeriesStyle::Markers,
    });
    plot::line_chart(
        &out.path("vortex.png"),
        &Axes {
            title: format!(
                "Cavity {}x{}: primary vortex centre against Re",
                base.n, base.n
            ),
            x_label: "Reynolds number U L / nu".into(),
            y_label: "vortex centre x / L, y / L".into(),
            log_x: true,
            log_y: false,
        },
        &series,
    )?;
    let re100: Vec<(&Cavity, &CavityFigures)> =
        by_n.iter().map(|d| (&d.params, &d.figures)).collect();
    profiles_png(&out.path("profiles.png"), &re100)?;
    // Only runs that reached steady state are points: a diverged run's cost and error say
    // nothing of the method's (the notes below list it).
    let points: Vec<ParetoPoint> = by_n
        .iter()
        .filter(|d| d.steady && d.diverged.is_none())
        .map(|d| ParetoPoint {
            boundary: d.params.walls().name().to_string(),
            h_dx: d.params.h_over_dx(),
            cfl: Some(d.params.step_cfl()),
            n: d.params.n,
            wall_s: d.wall_s,
            error: d.figures.errors.u_max.max(d.figures.errors.v_max),
        })
        .collect();
    pareto_png(&out.path("pareto.png"), &points)?;
    for d in by_re.iter().chain(&by_n) {
        let mut why = Vec::new();
        if let Some(e) = &d.diverged {
            why.push(e.clone());
        } else if !d.steady {
            why.push("steady state not reached".to_string());
        }
        if d.leaked > 0 {
            why.push(format!("{} particles leaked", d.leaked));
        }
        if !why.is_empty() {
            println!("  note: {}: {}", label(&d.params), why.join("; "));
        }
    }
    let names = out.commit()?;
    println!("wrote {}/{}", study.out.display(), names.join(", "));
    Ok(())
}

/// `sph bench cavity`: the scene's cavity at n and 2n particles a side, about `steps` steps
/// each (the adaptive step is taken from the start; the steady-state stop off).
pub(super) fn bench(scene: &Scene<Cavity>, steps: u64) -> Vec<Scene<Cavity>> {
    [1usize, 2]
        .into_iter()
        .map(|refine| {
            let mut p = scene.case.clone();
            p.n *= refine;
            p.steady_tolerance = 1e-300;
            let mut sc = scene.with(p);
            // The adaptive step is about the CFL bound, which shrinks with dx.
            sc.t_end = scene.dt / refine as f64 * steps as f64;
            sc
        })
        .collect()
}

/// `sph validate`: the no-slip ghost walls at Re = 100 against Ghia et al. (the better
/// treatment: the paper's Lennard-Jones walls are not within a tolerance worth checking at a
/// reduced size), to steady state. Measured (`sph validate [--quick]`): 20 x 20: largest
/// centreline deviation 0.085 U, vortex centre 0.025 L from Ghia's; 40 x 40: 0.014 U, 0.011 L
/// (the Lennard-Jones walls at 40 x 40: 0.053 U, docs/validation/cavity.md). The tolerances
/// keep a margin of 20 to 80 % over those at each size; the error halves and more from 20 to
/// 40 particles a side, so a broken treatment shows.
pub(super) fn validation(quick: bool, study: &Study) -> Result<Vec<Check>, Failure> {
    let base = crate::builtin::<Cavity>();
    let n = if quick { 20 } else { 40 };
    let p = Cavity {
        n,
        re: 100.0,
        ..with_treatment(&base.case, CavityBoundary::NoSlipGhosts)
    };
    let run = study
        .run(&base.with(p), &format!("validate-cavity-{n}"))?
        .log;
    let j = judge(&run);
    let f = &j.figures;
    let g = ghia_vortex();
    let err = f.errors.u_max.max(f.errors.v_max);
    let (tol, centre_tol) = if quick { (0.1, 0.035) } else { (0.025, 0.02) };
    let centre = (f.vortex - g).length();
    Ok(vec![
        Check {
            case: "cavity".into(),
            figure: format!("largest centreline deviation from Ghia, {n} x {n}, Re = 100 (/ U)"),
            reference: "0 (Ghia et al. 1982)".into(),
            value: err,
            tolerance: format!("<= {tol}"),
            pass: err <= tol,
        },
        Check {
            case: "cavity".into(),
            figure: "primary vortex centre, distance from Ghia's (/ L)".into(),
            reference: format!("({:.4}, {:.4})", g.x, g.y),
            value: centre,
            tolerance: format!("<= {centre_tol}"),
            pass: centre <= centre_tol,
        },
        Check {
            case: "cavity".into(),
            figure: "steady state reached".into(),
            reference: "yes".into(),
            value: if j.steady_at.is_some() { 1.0 } else { 0.0 },
            tolerance: "= 1".into(),
            pass: j.steady_at.is_some(),
        },
    ])
}

/// `sph chart cavity A.csv B.csv ...`: the Pareto chart (pareto.png, pareto.csv) from the
/// Re = 100 rows of any number of runs' and sweeps' cavity.csv files, so that a resolution study
/// can be run in pieces and charted as one; prints the table.
pub(super) fn chart(csv: &[PathBuf], out: &Path) -> Result<Vec<String>, Failure> {
    let mut points = Vec::new();
    for path in csv {
        points.extend(read_cavity_csv(path)?);
    }
    let mut sorted = points.to_vec();
    sorted.sort_by(|a, b| {
        let key = |p: &ParetoPoint| {
            (
                p.boundary.clone(),
                p.h_dx.to_bits(),
                p.cfl.map(f64::to_bits),
                p.n,
                p.wall_s.to_bits(),
            )
        };
        key(a).cmp(&key(b))
    });
    let mut table = String::from("boundary,h_dx,cfl,n,wall_s,centreline_error\n");
    println!("| treatment | h / dx | cfl | n | wall time (s) | centreline error (/ U) |");
    println!("|---|---|---|---|---|---|");
    for p in &sorted {
        let cfl = p.cfl.map(|c| c.to_string()).unwrap_or_default();
        table.push_str(&format!(
            "{},{},{cfl},{},{:.3},{:.5}\n",
            p.boundary, p.h_dx, p.n, p.wall_s, p.error
        ));
        println!(
            "| {} | {} | {cfl} | {} | {:.1} | {:.4} |",
            p.boundary, p.h_dx, p.n, p.wall_s, p.error
        );
    }
    let mut outputs = Outputs::new(out, true)?;
    outputs.text("pareto.csv", &table)?;
    pareto_png(&outputs.path("pareto.png"), &sorted)?;
    outputs.commit()
}

/// The rows of one cavity.csv that can be points: Re = 100, steady, not diverged.
fn read_cavity_csv(path: &Path) -> Result<Vec<ParetoPoint>, Failure> {
    let t = Table::read(path)?;
    let col = |name| t.col(name, "a cavity.csv");
    let (n, boundary, re, h_dx, steady) = (
        col("n")?,
        col("boundary")?,
        col("re")?,
        col("h_dx")?,
        col("steady")?,
    );
    let (wall_s, u_max, v_max, diverged) = (
        col("wall_s")?,
        col("u_max_dev")?,
        col("v_max_dev")?,
        col("diverged")?,
    );
    // Optional: files from before the column have no CFL factor.
    let cfl = t.names.iter().position(|n| n == "cfl");
    let mut points = Vec::new();
    for r in &t.rows {
        // Rows that are not points are skipped before their figures are read (a diverged
        // run's may be empty).
        if t.num(r, re)? == 100.0 && t.flag(r, steady)? && !t.flag(r, diverged)? {
            points.push(ParetoPoint {
                boundary: t.text(r, boundary)?.to_string(),
                h_dx: t.num(r, h_dx)?,
                cfl: cfl.map(|c| t.num(r, c)).transpose()?,
                n: t.num(r, n)? as usize,
                wall_s: t.num(r, wall_s)?,
                error: t.num(r, u_max)?.max(t.num(r, v_max)?),
            });
        }
    }
    Ok(points)
}

/// One run of the resolution study, as the Pareto chart shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct ParetoPoint {
    pub boundary: String,
    /// h / dx of the run's kernel.
    pub h_dx: f64,
    /// The time step's CFL factor (None: a cavity.csv from before the column).
    pub cfl: Option<f64>,
    pub n: usize,
    pub wall_s: f64,
    /// The larger of the u and v max deviations from Ghia's interior points, / U.
    pub error: f64,
}

/// pareto.png: centreline error against wall time to steady state, one line per treatment,
/// h / dx and CFL factor, in the order of the points given.
pub fn pareto_png(path: &Path, points: &[ParetoPoint]) -> Result<(), Failure> {
    let same = |a: &ParetoPoint, b: &ParetoPoint| {
        a.boundary == b.boundary && a.h_dx == b.h_dx && a.cfl == b.cfl
    };
    let mut groups: Vec<&ParetoPoint> = Vec::new();
    for p in points {
        if !groups.iter().any(|g| same(g, p)) {
            groups.push(p);
        }
    }
    let series: Vec<Series> = groups
        .iter()
        .map(|g| {
            let runs: Vec<&ParetoPoint> = points.iter().filter(|p| same(g, p)).collect();
            let ns: Vec<usize> = runs.iter().map(|p| p.n).collect();
            let cfl = g.cfl.map(|c| format!(", cfl {c}")).unwrap_or_default();
            Series {
                name: format!(
                    "{}, h = {} dx{cfl} (points: n = {ns:?})",
                    CavityBoundary::from_name(&g.boundary)
                        .map_or(g.boundary.as_str(), |b| b.describe()),
                    g.h_dx
                ),
                points: runs.iter().map(|p| (p.wall_s, p.error)).collect(),
                style: SeriesStyle::LineMarkers,
            }
        })
        .collect();
    plot::line_chart(
        path,
        &Axes {
            title: "Cavity, Re = 100: centreline error against cost".into(),
            x_label: "wall time to steady state (s)".into(),
            y_label: "max |u - u_Ghia|, |v - v_Ghia| over the interior points (/ U)".into(),
            log_x: true,
            log_y: true,
        },
        &series,
    )?;
    Ok(())
}
