//! Cavity outputs: the figures (vortex centre, centreline deviations from Ghia, leaks, cost),
//! cavity.csv, profiles.png and streamlines.png; and the sweep (Re list, both treatments, the
//! resolution study, the Pareto chart).

use crate::plot::{self, Axes, FieldPlot, Segment, Series, SeriesStyle};
use crate::run::{build, execute, RunOutcome};
use crate::{write_text, Failure};
use sph_cases::cavity::{
    figures, ghia_u, ghia_v, ghia_vortex, with_treatment, CavityBoundary, CavityFigures,
    CavityParams, Leaks, SteadyAt, StreamFunction, WindowMean, STOKES_VORTEX,
};
use sph_cases::{Case, Scene};
use sph_engine::prelude::*;
use sph_systems::fluid::timestep::StepBound;
use std::fmt::Write as _;
use std::path::Path;

pub const CSV_HEADER: &str = "n,boundary,re,kernel,h_dx,integrator,cfl,lj_r0_dx,lj_strength,steady,t_end_s,t_over_t_ref,steps,dt_last_s,dt_bound_min_s,wall_s,particle_steps_per_s,vortex_x,vortex_y,psi_min,u_max_dev,u_rms_dev,v_max_dev,v_rms_dev,leaked_max,diverged";

pub fn csv_row(p: &CavityParams, o: &RunOutcome, f: &CavityFigures) -> String {
    let steady = o.sim.resources.get::<SteadyAt>().is_some();
    let leaks = o.sim.resources.get::<Leaks>().copied().unwrap_or_default();
    let bound = o
        .sim
        .resources
        .get::<StepBound>()
        .map_or(f64::NAN, |b| b.min_bound);
    let t = o.sim.clock().time;
    format!(
        "{},{},{},{},{},{},{},{},{},{},{:.5},{:.3},{},{:.4e},{:.4e},{:.3},{:.4e},{:.4},{:.4},{:.5},{:.4},{:.4},{:.4},{:.4},{},{}",
        p.n,
        p.boundary.name(),
        p.re,
        p.kernel.name(),
        p.h_over_dx(),
        p.integrator.resolve(p.boundary).name(),
        p.step_cfl(),
        p.lj_r0_dx,
        p.lj_strength,
        steady,
        t,
        t / p.reference_time(),
        o.steps,
        o.sim.clock().dt,
        bound,
        o.wall_s,
        o.particle_steps_per_s(),
        f.vortex.x,
        f.vortex.y,
        f.psi_min,
        f.errors.u_max,
        f.errors.u_rms,
        f.errors.v_max,
        f.errors.v_rms,
        leaks.max,
        o.error.is_some()
    )
}

/// The figures a run is judged by: those of the fields averaged over the last steady-state
/// window when there is one (see `WindowMean`), else those of the final state; and which.
pub fn final_figures(p: &CavityParams, o: &RunOutcome) -> (CavityFigures, String) {
    match o.sim.resources.get::<WindowMean>() {
        Some(w) => (
            w.figures.clone(),
            format!(
                "mean of {} logged steps over t = {:.4}..{:.4} s",
                w.samples, w.from, w.to
            ),
        ),
        None => (figures(p, &o.sim.world), "final state".into()),
    }
}

pub fn print_figures(p: &CavityParams, o: &RunOutcome, f: &CavityFigures, what: &str) {
    println!("  figures of     {what}");
    let leaks = o.sim.resources.get::<Leaks>().copied().unwrap_or_default();
    match o.sim.resources.get::<SteadyAt>() {
        Some(s) => println!(
            "  steady state   t = {:.4} s = {:.2} T (T = {:.3e} s), wall time {:.2} s",
            s.0,
            s.0 / p.reference_time(),
            p.reference_time(),
            o.wall_s
        ),
        None => println!(
            "  steady state   not reached by t = {:.4} s ({:.2} T)",
            o.sim.clock().time,
            o.sim.clock().time / p.reference_time()
        ),
    }
    if let Some(b) = o.sim.resources.get::<StepBound>() {
        println!(
            "  time step      {}, dt = {:.3e} s at the end; smallest bound met {:.3e} s (c0 = {:.4e} m/s, U = {:.4e} m/s)",
            p.integrator.resolve(p.boundary).name(),
            o.sim.clock().dt,
            b.min_bound,
            p.sound_speed(),
            p.lid_speed()
        );
    }
    println!(
        "  vortex centre  ({:.4}, {:.4}) L, psi_min = {:.5} U L",
        f.vortex.x, f.vortex.y, f.psi_min
    );
    let g = sph_cases::cavity::ghia_vortex();
    let s = sph_cases::cavity::STOKES_VORTEX;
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
        leaks.now, leaks.max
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
fn stream_lines(p: &CavityParams, f: &CavityFigures) -> Vec<Segment> {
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

fn label(p: &CavityParams) -> String {
    format!("{} {}x{} Re={}", p.boundary.name(), p.n, p.n, p.re)
}

/// streamlines.png: the fluid particles coloured by speed / U, with the stream lines.
fn streamlines_png(
    path: &Path,
    p: &CavityParams,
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
fn profiles_png(path: &Path, runs: &[(&CavityParams, &CavityFigures)]) -> Result<(), Failure> {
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

/// After `sph run cavity`: figures, cavity.csv, profiles.png, streamlines.png.
pub fn report_run(p: &CavityParams, o: &RunOutcome, out: &Path) -> Result<(), Failure> {
    let (f, what) = final_figures(p, o);
    print_figures(p, o, &f, &what);
    write_text(
        &out.join("cavity.csv"),
        &format!("{CSV_HEADER}\n{}\n", csv_row(p, o, &f)),
    )?;
    profiles_png(&out.join("profiles.png"), &[(p, &f)])?;
    streamlines_png(&out.join("streamlines.png"), p, &o.sim.world, &f)?;
    println!(
        "  outputs        {}/cavity.csv, profiles.png, streamlines.png",
        out.display()
    );
    Ok(())
}

/// One finished run of the sweep.
struct Done {
    params: CavityParams,
    figures: CavityFigures,
    wall_s: f64,
    steady: bool,
    leaked: usize,
    diverged: Option<String>,
}

fn run_one(
    scene: &Scene,
    p: &CavityParams,
    csv: &mut String,
    progress: bool,
) -> Result<Done, Failure> {
    let sc = Scene {
        case: Case::Cavity(p.clone()),
        ..scene.clone()
    };
    let mut sim = build(&sc)?;
    sim.start()?;
    let o = execute(sim, &sc, false)?;
    let (f, _) = final_figures(p, &o);
    let row = csv_row(p, &o, &f);
    if progress {
        println!("{row}");
        if let Some(e) = &o.error {
            println!("  ({e})");
        }
    }
    let _ = writeln!(csv, "{row}");
    Ok(Done {
        steady: o.sim.resources.get::<SteadyAt>().is_some(),
        leaked: o.sim.resources.get::<Leaks>().map_or(0, |l| l.max),
        diverged: o.error.as_ref().map(|e| e.to_string()),
        params: p.clone(),
        figures: f,
        wall_s: o.wall_s,
    })
}

/// `sph run cavity --sweep`: (1) every Re of `sweep_re` with both wall treatments at the
/// scene's resolution; (2) at Re = 100, every resolution of `sweep_n` with both treatments.
/// cavity.csv (one row per run), vortex.png (centre against Re), profiles.png (Re = 100),
/// pareto.png (centreline error against wall time to steady state).
pub fn sweep(
    scene: &Scene,
    base: &CavityParams,
    out: &Path,
    progress: bool,
) -> Result<(), Failure> {
    std::fs::create_dir_all(out).map_err(|e| Failure::other(format!("{}: {e}", out.display())))?;
    let mut csv = format!("{CSV_HEADER}\n");
    let mut by_re: Vec<Done> = Vec::new();
    for boundary in CavityBoundary::ALL {
        for &re in &base.sweep_re {
            let p = CavityParams {
                re,
                ..with_treatment(base, boundary)
            };
            by_re.push(run_one(scene, &p, &mut csv, progress)?);
            write_text(&out.join("cavity.csv"), &csv)?;
        }
    }
    let mut by_n: Vec<Done> = Vec::new();
    for boundary in CavityBoundary::ALL {
        for &n in &base.sweep_n {
            let p = CavityParams {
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
            by_n.push(run_one(scene, &p, &mut csv, progress)?);
            write_text(&out.join("cavity.csv"), &csv)?;
        }
    }
    // Vortex centre against Re, with Ghia's (Re = 100) and the Stokes value (drawn at the
    // smallest Re of the sweep).
    let mut series = Vec::new();
    for boundary in CavityBoundary::ALL {
        let runs: Vec<&Done> = by_re
            .iter()
            .filter(|d| d.params.boundary == boundary)
            .collect();
        series.push(Series {
            name: format!("{}: x / L", boundary.name()),
            points: runs
                .iter()
                .map(|d| (d.params.re, d.figures.vortex.x))
                .collect(),
            style: SeriesStyle::LineMarkers,
        });
        series.push(Series {
            name: format!("{}: y / L", boundary.name()),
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
        &out.join("vortex.png"),
        &Axes {
            title: format!(
                "Cavity {}x{}: primary vortex centre against Re",
                base.n, base.n
            ),
            x_label: "Re".into(),
            y_label: "vortex centre x / L, y / L".into(),
            log_x: true,
            log_y: false,
        },
        &series,
    )?;
    let re100: Vec<(&CavityParams, &CavityFigures)> =
        by_n.iter().map(|d| (&d.params, &d.figures)).collect();
    profiles_png(&out.join("profiles.png"), &re100)?;
    // Only runs that reached steady state are points: a diverged run's cost and error say
    // nothing of the method's (the notes below list it).
    let points: Vec<ParetoPoint> = by_n
        .iter()
        .filter(|d| d.steady && d.diverged.is_none())
        .map(|d| ParetoPoint {
            boundary: d.params.boundary.name().to_string(),
            h_dx: d.params.h_over_dx(),
            cfl: Some(d.params.step_cfl()),
            n: d.params.n,
            wall_s: d.wall_s,
            error: d.figures.errors.u_max.max(d.figures.errors.v_max),
        })
        .collect();
    pareto_png(&out.join("pareto.png"), &points)?;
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
    println!(
        "wrote {}/cavity.csv, vortex.png, profiles.png, pareto.png",
        out.display()
    );
    Ok(())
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
                    g.boundary, g.h_dx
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
