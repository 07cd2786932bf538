//! Outputs of the cylinder, from its log: cylinder.csv (one row per run: the coefficients'
//! means over the last second beside the benchmark's bounds), forces.png (C_D, C_L and the
//! pressure difference against time), cylinder.png (the speed field at the last frame with
//! stream lines), and the sweep's convergence chart.

use super::{Cylinder, HEIGHT, WAKE_PROBES, WAKE_STEP};
use crate::case::{Case, Check, Scene};
use crate::csv_table::Table;
use crate::failure::Failure;
use crate::plot::{self, Axes, FieldPlot, Series, SeriesStyle};
use crate::reference::dfg_2d1;
use crate::report::{Outputs, RunLog};
use crate::study::Study;
use sph_engine::prelude::*;
use sph_systems::probes::probe_keys;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A line piece of a chart, (from, to).
type Line = ((f64, f64), (f64, f64));

/// The coefficients at one logged step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Coefficients {
    pub time: f64,
    pub cd: f64,
    pub cl: f64,
    /// p(0.15, 0.2) - p(0.25, 0.2), Pa.
    pub dp: f64,
    /// x_r - 0.25 m (0 where u > 0 all along the centreline behind the cylinder), m.
    pub recirculation: f64,
}

/// Where the centreline velocity first turns positive behind the cylinder (between probes, by
/// linear interpolation), as a length from the cylinder's back; 0 without a reversed flow.
fn recirculation(u: &[f64]) -> f64 {
    // Probe k (0-based) sits (k + 1) WAKE_STEP behind the cylinder; the cylinder's back has u = 0.
    let mut prev = (0.0, 0.0);
    let mut reversed = false;
    for (k, &v) in u.iter().enumerate() {
        let x = WAKE_STEP * (k + 1) as f64;
        if v < 0.0 {
            reversed = true;
        } else if reversed {
            let (x0, u0) = prev;
            return x0 + (x - x0) * (-u0) / (v - u0);
        }
        prev = (x, v);
    }
    0.0
}

/// The coefficients at every logged step of a run.
pub fn coefficients(run: &RunLog<Cylinder>) -> Vec<Coefficients> {
    let p = run.params();
    let fx = run.series("force_cylinder_x");
    let fy = run.series("force_cylinder_y");
    let [front, ..] = probe_keys(0);
    let [back, ..] = probe_keys(1);
    let (front, back) = (run.series(&front), run.series(&back));
    let wake: Vec<Vec<(f64, f64)>> = (0..WAKE_PROBES)
        .map(|k| run.series(&probe_keys(k + 2)[1]))
        .collect();
    fx.iter()
        .enumerate()
        .filter_map(|(i, &(t, x))| {
            let u: Vec<f64> = wake
                .iter()
                .map(|s| s.get(i).map_or(f64::NAN, |q| q.1))
                .collect();
            Some(Coefficients {
                time: t,
                cd: p.coefficient(x),
                cl: p.coefficient(fy.get(i)?.1),
                dp: front.get(i)?.1 - back.get(i)?.1,
                recirculation: recirculation(&u),
            })
        })
        .collect()
}

/// The least-squares slope of (t, f) over the points, per second.
fn slope(pts: &[(f64, f64)]) -> f64 {
    let n = pts.len() as f64;
    let mt = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let mf = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mt).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - mf)).sum();
    if sxx > 0.0 {
        sxy / sxx
    } else {
        f64::NAN
    }
}

/// The mean of `f` over the steps with t in (from, to].
fn mean(c: &[Coefficients], from: f64, to: f64, f: impl Fn(&Coefficients) -> f64) -> f64 {
    let v: Vec<f64> = c
        .iter()
        .filter(|k| k.time > from && k.time <= to + 1e-9)
        .map(f)
        .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// Whether C_D and the pressure difference change by less than `rate` of their mean per
/// second (the least-squares slope) over the window (t - window, t].
fn steady_at(c: &[Coefficients], t: f64, window: f64, rate: f64) -> bool {
    let pts = |f: &dyn Fn(&Coefficients) -> f64| -> Vec<(f64, f64)> {
        c.iter()
            .filter(|k| k.time > t - window && k.time <= t + 1e-9)
            .map(|k| (k.time, f(k)))
            .collect()
    };
    [
        &(|k: &Coefficients| k.cd) as &dyn Fn(&Coefficients) -> f64,
        &|k| k.dp,
    ]
    .iter()
    .all(|f| {
        let p = pts(*f);
        let m = p.iter().map(|q| q.1).sum::<f64>() / p.len() as f64;
        p.len() >= 3 && (slope(&p) / m).abs() < rate
    })
}

/// The first logged time from which the run stays steady to its end (None: not steady at the
/// end); each test looks back `window` s.
pub fn steady_since(c: &[Coefficients], window: f64, rate: f64) -> Option<f64> {
    let t0 = c.first()?.time + window;
    let mut since = None;
    for k in c.iter().filter(|k| k.time >= t0) {
        if steady_at(c, k.time, window, rate) {
            since.get_or_insert(k.time);
        } else {
            since = None;
        }
    }
    since
}

/// The figures of a run: the means over its last second, and when it became steady.
pub struct Figures {
    pub params: Cylinder,
    pub fluid: usize,
    pub t_end: f64,
    pub steady_since: Option<f64>,
    pub cd: f64,
    pub cl: f64,
    pub dp: f64,
    pub recirculation: f64,
    pub wall_s: f64,
    pub steps: u64,
    pub diverged: Option<String>,
}

impl Figures {
    pub fn of(run: &RunLog<Cylinder>) -> Figures {
        let p = run.params().clone();
        let c = coefficients(run);
        let t_end = c.last().map_or(0.0, |k| k.time);
        let last = |f: fn(&Coefficients) -> f64| mean(&c, t_end - 1.0, t_end, f);
        Figures {
            fluid: run.counts().0,
            t_end,
            steady_since: steady_since(&c, p.steady_window, p.steady_rate),
            cd: last(|k| k.cd),
            cl: last(|k| k.cl),
            dp: last(|k| k.dp),
            recirculation: last(|k| k.recirculation),
            wall_s: run.record.wall_s,
            steps: run.record.steps,
            diverged: run.diverged().map(str::to_string),
            params: p,
        }
    }

    /// The seconds the run went on after it became steady.
    pub fn steady_for(&self) -> Option<f64> {
        self.steady_since.map(|t| self.t_end - t)
    }
}

const CSV_HEADER: &str = "dx,d_over_dx,fluid,steps,t_end,steady_since,cd,cl,dp,recirculation,cd_ref,cl_ref,dp_ref,recirculation_ref,wall_s,diverged,fit";

/// The middle of the benchmark's bounds of a quantity.
fn mid(name: &str) -> f64 {
    dfg_2d1(name).map_or(f64::NAN, |(a, b)| 0.5 * (a + b))
}

fn csv_row(f: &Figures) -> String {
    format!(
        "{},{},{},{},{:.4},{},{:.6},{:.6},{:.6},{:.6},{},{},{},{},{:.1},{},{}",
        f.params.dx(),
        f.params.d_over_dx,
        f.fluid,
        f.steps,
        f.t_end,
        f.steady_since.map_or("".into(), |t| format!("{t:.3}")),
        f.cd,
        f.cl,
        f.dp,
        f.recirculation,
        mid("c_d"),
        mid("c_l"),
        mid("dp"),
        mid("l_a"),
        f.wall_s,
        f.diverged.is_some(),
        f.params.fit.name()
    )
}

fn print_figures(f: &Figures) {
    let rel = |v: f64, name: &str| 100.0 * (v / mid(name) - 1.0);
    println!(
        "DFG 2D-1 cylinder, Re = {:.0}, D/dx = {}, {} fluid particles, {} steps to t = {:.2} s",
        f.params.reynolds(),
        f.params.d_over_dx,
        f.fluid,
        f.steps,
        f.t_end
    );
    match f.steady_for() {
        Some(s) => println!(
            "steady from t = {:.2} s ({:.2} s to the end): C_D and dp change by < {} % per s over {} s",
            f.t_end - s,
            s,
            100.0 * f.params.steady_rate,
            f.params.steady_window
        ),
        None => println!("not steady at the end of the run"),
    }
    println!("means over the last second (benchmark):");
    println!("  C_D {:.4} (5.57-5.59; {:+.2} %)", f.cd, rel(f.cd, "c_d"));
    println!("  C_L {:+.4} (0.0104-0.0110)", f.cl);
    println!(
        "  dp  {:.4} Pa (0.1172-0.1176; {:+.2} %)",
        f.dp,
        rel(f.dp, "dp")
    );
    println!(
        "  recirculation {:.4} m (0.0842-0.0852; {:+.1} %)",
        f.recirculation,
        rel(f.recirculation, "l_a")
    );
    if let Some(why) = &f.diverged {
        println!("the run diverged: {why}");
    }
}

pub(super) fn report_run(run: &RunLog<Cylinder>, out: &mut Outputs) -> Result<(), Failure> {
    let f = Figures::of(run);
    print_figures(&f);
    out.text("cylinder.csv", &format!("{CSV_HEADER}\n{}\n", csv_row(&f)))?;
    forces_chart(&coefficients(run), &out.path("forces.png"))?;
    field_chart(run, &out.path("cylinder.png"))?;
    Ok(())
}

fn forces_chart(c: &[Coefficients], path: &std::path::Path) -> Result<(), Failure> {
    let t_end = c.last().map_or(1.0, |k| k.time);
    // The start's transient (C_D about 80 at the first steps, the cylinder set into the moving
    // channel) would set the scale: the chart begins after it, where the run is long enough.
    let from = if t_end > 2.0 { 0.5 } else { 0.0 };
    let line = |name: &str, f: fn(&Coefficients) -> f64| Series {
        name: name.into(),
        points: c
            .iter()
            .filter(|k| k.time >= from)
            .map(|k| (k.time, f(k)))
            .collect(),
        style: SeriesStyle::Line,
    };
    let flat = |name: &str, v: f64| Series {
        name: name.into(),
        points: vec![(from, v), (t_end, v)],
        style: SeriesStyle::Dashed,
    };
    let x_label = if from > 0.0 {
        format!("t (s), from {from} s")
    } else {
        "t (s)".into()
    };
    let axes = |title: &str, y: &str| Axes {
        title: title.into(),
        x_label: x_label.clone(),
        y_label: y.into(),
        log_x: false,
        log_y: false,
    };
    let panels = vec![
        (
            axes("drag", "C_D"),
            vec![line("C_D", |k| k.cd), flat("benchmark 5.58", mid("c_d"))],
        ),
        (
            axes("lift", "C_L"),
            vec![line("C_L", |k| k.cl), flat("benchmark 0.0107", mid("c_l"))],
        ),
        (
            axes("pressure difference", "p(0.15, 0.2) - p(0.25, 0.2) (Pa)"),
            vec![line("dp", |k| k.dp), flat("benchmark 0.1174", mid("dp"))],
        ),
    ];
    plot::line_chart_panels(path, &panels).map_err(|e| Failure::other(format!("forces.png: {e}")))
}

/// The fluid's velocity on a grid (Shepard's average of the particles within 1.5 dx of each
/// node; NaN where there are none), for the stream lines.
struct Grid {
    lo: DVec2,
    step: f64,
    n: (usize, usize),
    v: Vec<DVec2>,
}

impl Grid {
    fn of(points: &[(DVec2, DVec2)], lo: DVec2, hi: DVec2, step: f64) -> Grid {
        let n = (
            ((hi.x - lo.x) / step).ceil() as usize + 1,
            ((hi.y - lo.y) / step).ceil() as usize + 1,
        );
        let mut sum = vec![(DVec2::ZERO, 0.0); n.0 * n.1];
        let r = 1.5 * step;
        for &(x, v) in points {
            let (i0, j0) = (
                ((x.x - r - lo.x) / step).ceil(),
                ((x.y - r - lo.y) / step).ceil(),
            );
            let (i1, j1) = (
                ((x.x + r - lo.x) / step).floor(),
                ((x.y + r - lo.y) / step).floor(),
            );
            for j in j0.max(0.0) as usize..=(j1.max(-1.0) as usize).min(n.1 - 1) {
                for i in i0.max(0.0) as usize..=(i1.max(-1.0) as usize).min(n.0 - 1) {
                    let node = lo + DVec2::new(i as f64, j as f64) * step;
                    let w = (1.0 - (node - x).length() / r).max(0.0);
                    let s = &mut sum[j * n.0 + i];
                    s.0 += w * v;
                    s.1 += w;
                }
            }
        }
        let v = sum
            .iter()
            .map(|&(s, w)| if w > 0.0 { s / w } else { DVec2::NAN })
            .collect();
        Grid { lo, step, n, v }
    }

    /// Bilinear velocity at x (NaN outside or next to a dry node).
    fn at(&self, x: DVec2) -> DVec2 {
        let g = (x - self.lo) / self.step;
        let (i, j) = (g.x.floor(), g.y.floor());
        if i < 0.0 || j < 0.0 || i as usize + 1 >= self.n.0 || j as usize + 1 >= self.n.1 {
            return DVec2::NAN;
        }
        let (i, j, fx, fy) = (i as usize, j as usize, g.x - i, g.y - j);
        let v = |a: usize, b: usize| self.v[b * self.n.0 + a];
        (v(i, j) * (1.0 - fx) + v(i + 1, j) * fx) * (1.0 - fy)
            + (v(i, j + 1) * (1.0 - fx) + v(i + 1, j + 1) * fx) * fy
    }

    /// A stream line from x downstream (midpoint steps of `ds` m), as segments.
    fn stream_line(&self, mut x: DVec2, ds: f64, max_len: f64, out: &mut Vec<Line>) {
        let mut len = 0.0;
        while len < max_len {
            let dir = |v: DVec2| v / v.length().max(1e-12);
            let v0 = self.at(x);
            if !v0.is_finite() || v0.length() < 1e-6 {
                return;
            }
            let mid = x + 0.5 * ds * dir(v0);
            let v1 = self.at(mid);
            if !v1.is_finite() {
                return;
            }
            let next = x + ds * dir(v1);
            out.push(((x.x, x.y), (next.x, next.y)));
            x = next;
            len += ds;
        }
    }
}

/// The speed at the last frame, the walls and stream lines (from the inlet, and from just
/// behind the cylinder through the recirculation).
fn field_chart(run: &RunLog<Cylinder>, path: &std::path::Path) -> Result<(), Failure> {
    let p = run.params();
    let dx = p.dx();
    let mut pts = Vec::new();
    let mut flow = Vec::new();
    for (x, v, _) in run.world.query::<(&Position, &Velocity, &Fluid)>().iter() {
        pts.push((x.0.x, x.0.y, v.0.length()));
        flow.push((x.0, v.0));
    }
    let hi = DVec2::new(p.length, HEIGHT);
    let grid = Grid::of(&flow, DVec2::ZERO, hi, dx);
    let mut lines: Vec<Line> = Vec::new();
    let scene = p.scene();
    lines.extend(
        scene
            .segments()
            .into_iter()
            .map(|(_, s)| ((s.a.x, s.a.y), (s.b.x, s.b.y))),
    );
    let seeds = 16;
    for k in 0..seeds {
        let y = HEIGHT * (k as f64 + 0.5) / seeds as f64;
        grid.stream_line(
            DVec2::new(0.5 * dx, y),
            0.5 * dx,
            2.0 * p.length,
            &mut lines,
        );
    }
    // Through the recirculation, seeded on the centreline just behind the cylinder.
    for k in 0..4 {
        let seed = DVec2::new(
            super::BACK.0 + 0.005 + 0.01 * k as f64,
            super::CENTRE.1 + 0.01,
        );
        grid.stream_line(seed, 0.25 * dx, 0.6, &mut lines);
    }
    plot::field_png(
        path,
        &FieldPlot {
            title: format!(
                "DFG 2D-1, D/dx = {}, t = {:.2} s: speed and stream lines",
                p.d_over_dx, run.clock.time
            ),
            points: &pts,
            range: Some((0.0, 1.5 * p.peak)),
            marker_size: 0.5 * dx,
            diverging: false,
            colorbar_label: "|v| (m/s)".into(),
            lines: &lines,
        },
    )
    .map_err(|e| Failure::other(format!("cylinder.png: {e}")))
}

/// `sph run cylinder --sweep`: each D / dx of `sweep`, cylinder.csv with a row per run, and
/// convergence.png (each figure against D / dx beside the benchmark).
pub(super) fn sweep(scene: &Scene<Cylinder>, study: &Study) -> Result<(), Failure> {
    let mut figures = Vec::new();
    for &n in &scene.case.sweep {
        let mut s = scene.clone();
        s.case.d_over_dx = n;
        let run = study.run(&s, &format!("d{n}"))?;
        let f = Figures::of(&run.log);
        print_figures(&f);
        figures.push(f);
    }
    let mut out = study.outputs()?;
    let mut csv = format!("{CSV_HEADER}\n");
    for f in &figures {
        let _ = writeln!(csv, "{}", csv_row(f));
    }
    out.text("cylinder.csv", &csv)?;
    let points: Vec<Point> = figures
        .iter()
        .map(|f| Point {
            fit: f.params.fit.name().to_string(),
            d_over_dx: f.params.d_over_dx,
            cd: f.cd,
            dp: f.dp,
            recirculation: f.recirculation,
        })
        .collect();
    convergence_png(&out.path("convergence.png"), &points)?;
    let names = out.commit()?;
    println!("  outputs        {}", names.join(", "));
    Ok(())
}

/// One run's figures in the convergence chart.
struct Point {
    fit: String,
    d_over_dx: f64,
    cd: f64,
    dp: f64,
    recirculation: f64,
}

/// convergence.png: C_D, dp and the recirculation against D / dx beside the benchmark, a line
/// per fit order.
fn convergence_png(path: &Path, points: &[Point]) -> Result<(), Failure> {
    let axes = |y: &str| Axes {
        title: String::new(),
        x_label: "D / dx".into(),
        y_label: y.into(),
        log_x: true,
        log_y: false,
    };
    let mut fits: Vec<&str> = points.iter().map(|p| p.fit.as_str()).collect();
    fits.sort_unstable();
    fits.dedup();
    let series = |f: fn(&Point) -> f64| -> Vec<Series> {
        fits.iter()
            .map(|&fit| {
                let mut pts: Vec<(f64, f64)> = points
                    .iter()
                    .filter(|p| p.fit == fit)
                    .map(|p| (p.d_over_dx, f(p)))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                Series {
                    name: format!("SPH, {fit}-order fit"),
                    points: pts,
                    style: SeriesStyle::LineMarkers,
                }
            })
            .collect()
    };
    let (lo, hi) = points.iter().fold((f64::INFINITY, 0.0f64), |(a, b), k| {
        (a.min(k.d_over_dx), b.max(k.d_over_dx))
    });
    let bench = |name: &str| Series {
        name: "benchmark".into(),
        points: vec![(lo, mid(name)), (hi, mid(name))],
        style: SeriesStyle::Dashed,
    };
    let panel = |y: &str, f: fn(&Point) -> f64, name: &str| {
        let mut s = series(f);
        s.push(bench(name));
        (axes(y), s)
    };
    let panels = vec![
        panel("C_D", |k| k.cd, "c_d"),
        panel("dp (Pa)", |k| k.dp, "dp"),
        panel("recirculation (m)", |k| k.recirculation, "l_a"),
    ];
    plot::line_chart_panels(path, &panels)
        .map_err(|e| Failure::other(format!("convergence.png: {e}")))
}

/// `sph chart cylinder A.csv B.csv ...`: the sweep's convergence chart (convergence.png, and
/// convergence.csv of the points) from the rows of any number of runs' cylinder.csv files, so
/// that a resolution study can be run in pieces (D/dx = 40 takes an hour on two cores); rows
/// of diverged runs are left out; files from before the `fit` column read as the first-order
/// fit. Prints the table.
pub(super) fn chart(csv: &[PathBuf], out: &Path) -> Result<Vec<String>, Failure> {
    let mut points = Vec::new();
    for path in csv {
        let t = Table::read(path)?;
        let col = |name| t.col(name, "a cylinder.csv");
        let (d, cd, dp, rec, diverged) = (
            col("d_over_dx")?,
            col("cd")?,
            col("dp")?,
            col("recirculation")?,
            col("diverged")?,
        );
        let fit = t.names.iter().position(|n| n == "fit");
        for r in &t.rows {
            if t.flag(r, diverged)? {
                continue;
            }
            points.push(Point {
                fit: match fit {
                    Some(c) => t.text(r, c)?.to_string(),
                    None => "first".into(),
                },
                d_over_dx: t.num(r, d)?,
                cd: t.num(r, cd)?,
                dp: t.num(r, dp)?,
                recirculation: t.num(r, rec)?,
            });
        }
    }
    if points.is_empty() {
        return Err(Failure::input(
            "no row of a run that did not diverge".to_string(),
        ));
    }
    points.sort_by(|a, b| {
        (&a.fit, a.d_over_dx)
            .partial_cmp(&(&b.fit, b.d_over_dx))
            .unwrap()
    });
    let rel = |v: f64, name: &str| 100.0 * (v / mid(name) - 1.0);
    let mut table = String::from("fit,d_over_dx,cd,dp,recirculation\n");
    println!("| fit | D/dx | C_D | dp (Pa) | recirculation (m) |");
    println!("|---|---|---|---|---|");
    for p in &points {
        let _ = writeln!(
            table,
            "{},{},{:.6},{:.6},{:.6}",
            p.fit, p.d_over_dx, p.cd, p.dp, p.recirculation
        );
        println!(
            "| {} | {} | {:.4} ({:+.1} %) | {:.4} ({:+.1} %) | {:.4} ({:+.1} %) |",
            p.fit,
            p.d_over_dx,
            p.cd,
            rel(p.cd, "c_d"),
            p.dp,
            rel(p.dp, "dp"),
            p.recirculation,
            rel(p.recirculation, "l_a")
        );
    }
    let mut outputs = Outputs::new(out, true)?;
    outputs.text("convergence.csv", &table)?;
    convergence_png(&outputs.path("convergence.png"), &points)?;
    outputs.commit()
}

/// `sph validate`: C_D, dp and the recirculation, means over the last second, against the
/// middle of the benchmark's bounds. Full: the built-in 10 s at D/dx = 10 against the issue's
/// bounds (C_D 3 %, dp 5 %, the recirculation 5 %): measured -0.1 %, +3.5 % and -3.7 %. Quick:
/// the same channel to 2.5 s (the means over 1.5-2.5 s, the developed start's transient gone by
/// 0.5 s, the recirculation still growing) within 10 %: measured +0.06 %, +0.8 % and -6.3 % (2 minutes at 2 threads). A background
/// pressure of 0.1 rho0 c0^2 fails it (the recirculation -23 % at 2.5 s, the channel's profile
/// flattening; its C_D and dp are still right then).
pub(super) fn validation(quick: bool, study: &Study) -> Result<Vec<Check>, Failure> {
    let mut scene = crate::builtin::<Cylinder>();
    if quick {
        scene.t_end = 2.5;
    }
    let run = study.run(&scene, "validate-cylinder")?.log;
    let f = Figures::of(&run);
    let ok = f.diverged.is_none();
    let check = |figure: &str, name: &str, value: f64, bound: f64| {
        let reference = mid(name);
        let err = value / reference - 1.0;
        Check {
            case: Cylinder::NAME.into(),
            figure: format!(
                "{figure}, D/dx = {}, mean over {:.1}-{:.1} s, relative",
                f.params.d_over_dx,
                f.t_end - 1.0,
                f.t_end
            ),
            reference: format!("{reference} (Schafer & Turek 1996)"),
            value: err,
            tolerance: format!("|value| <= {bound}"),
            pass: ok && err.abs() <= bound,
        }
    };
    let bounds = if quick {
        [0.10, 0.10, 0.10]
    } else {
        [0.03, 0.05, 0.05]
    };
    let checks = vec![
        check("C_D", "c_d", f.cd, bounds[0]),
        check("p(0.15, 0.2) - p(0.25, 0.2)", "dp", f.dp, bounds[1]),
        check("recirculation length", "l_a", f.recirculation, bounds[2]),
    ];
    Ok(checks)
}
