//! Outputs of the elliptical drop, from its log: drop.csv (per logged step: the exact semi-axes,
//! the measured ones both ways, the area ratio and the closest pair over dx), drop.png (the
//! particles over the exact ellipse at a few times), and the figures at t = 0.0076 s (the time
//! of the published semi-axes) or the run's end if sooner.

use super::{exact_axes, EllipticalDrop};
use crate::case::{Case, Check};
use crate::failure::Failure;
use crate::plot::{self, FieldPlot};
use crate::report::{Outputs, RunLog};
use crate::study::Study;
use sph_engine::prelude::*;
use std::fmt::Write as _;

/// The time of the published semi-axes (b = 1.9445 m, a = 0.5143 m for R = 1 m, A0 = 100 1/s).
pub const CHECK_TIME: f64 = 0.0076;

/// One logged step's figures.
#[derive(Clone, Copy, Debug)]
pub struct DropRow {
    pub time: f64,
    pub exact: (f64, f64),
    pub moments: (f64, f64),
    pub extremes: (f64, f64),
    /// Particles times dx^2 over pi a b (the moments' a and b).
    pub area_ratio: f64,
    pub min_spacing_dx: f64,
}

pub fn rows(run: &RunLog<EllipticalDrop>) -> Vec<DropRow> {
    let p = run.params();
    let (n, _) = run.counts();
    let area = n as f64 * p.dx() * p.dx();
    run.stats()
        .iter()
        .filter_map(|s| {
            let g = |k: &str| s[k].as_f64();
            let t = g("time")?;
            let moments = (g("a_moments")?, g("b_moments")?);
            Some(DropRow {
                time: t,
                exact: exact_axes(p.radius, p.rate, t),
                moments,
                extremes: (g("a_extremes")?, g("b_extremes")?),
                area_ratio: area / (std::f64::consts::PI * moments.0 * moments.1),
                min_spacing_dx: g("min_spacing_dx").unwrap_or(f64::NAN),
            })
        })
        .collect()
}

/// The row nearest time t.
pub fn at(rows: &[DropRow], t: f64) -> Option<DropRow> {
    rows.iter()
        .copied()
        .min_by(|a, b| (a.time - t).abs().total_cmp(&(b.time - t).abs()))
}

pub(super) fn report_run(run: &RunLog<EllipticalDrop>, out: &mut Outputs) -> Result<(), Failure> {
    let p = run.params();
    let rows = rows(run);
    let mut csv = String::from(
        "time,a_exact,b_exact,a_moments,b_moments,a_extremes,b_extremes,area_ratio,min_spacing_dx\n",
    );
    for r in &rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{}",
            r.time,
            r.exact.0,
            r.exact.1,
            r.moments.0,
            r.moments.1,
            r.extremes.0,
            r.extremes.1,
            r.area_ratio,
            r.min_spacing_dx
        );
    }
    out.text("drop.csv", &csv)?;
    let t_last = rows.last().map_or(0.0, |r| r.time);
    if let Some(r) = at(&rows, CHECK_TIME.min(t_last)) {
        let pct = |got: f64, exact: f64| 100.0 * (got / exact - 1.0);
        println!(
            "elliptical drop, {} particles across R = {} m, at t = {:.5} s:",
            p.n, p.radius, r.time
        );
        println!(
            "  semi-major axis b: exact {:.4} m, moments {:.4} ({:+.2} %), extremes {:.4} ({:+.2} %)",
            r.exact.1,
            r.moments.1,
            pct(r.moments.1, r.exact.1),
            r.extremes.1,
            pct(r.extremes.1, r.exact.1)
        );
        println!(
            "  semi-minor axis a: exact {:.4} m, moments {:.4} ({:+.2} %), extremes {:.4} ({:+.2} %)",
            r.exact.0,
            r.moments.0,
            pct(r.moments.0, r.exact.0),
            r.extremes.0,
            pct(r.extremes.0, r.exact.0)
        );
        println!(
            "  area N dx^2 / (pi a b): {:.4} ({:+.2} %)",
            r.area_ratio,
            100.0 * (r.area_ratio - 1.0)
        );
    }
    let closest = rows
        .iter()
        .map(|r| r.min_spacing_dx)
        .fold(f64::INFINITY, f64::min);
    println!("  closest two particles over the logged steps: {closest:.3} dx");
    if let Some(why) = run.diverged() {
        println!("the run diverged: {why}");
    }
    drop_png(run, out)
}

/// `sph validate`: at 0.0076 s the semi-major axis (second moments) within 1 % of the ODE's and
/// the area within 1 %; two particles never closer than 0.5 dx at a logged step; the run to
/// 0.015 s without diverging. Quick: 25 across the radius (measured +0.3 %, -0.1 %, 0.56 dx);
/// full: the built-in 40 (+0.04 %, -0.27 %, 0.545 dx).
pub(super) fn validation(quick: bool, study: &Study) -> Result<Vec<Check>, Failure> {
    let mut scene = crate::builtin::<EllipticalDrop>();
    if quick {
        scene.case.n = 25;
    }
    let run = study.run(&scene, "validate-elliptical-drop")?.log;
    let rows = rows(&run);
    let r = at(&rows, CHECK_TIME).ok_or_else(|| Failure::other("the drop logged no stats"))?;
    let ran = run.diverged().is_none();
    let closest = rows
        .iter()
        .map(|r| r.min_spacing_dx)
        .fold(f64::INFINITY, f64::min);
    let b_err = r.moments.1 / r.exact.1 - 1.0;
    let area_err = r.area_ratio - 1.0;
    let case = EllipticalDrop::NAME.to_string();
    let n = run.params().n;
    Ok(vec![
        Check {
            case: case.clone(),
            figure: format!("semi-major axis at 0.0076 s, {n} across R, relative"),
            reference: format!("the ODE: {:.4} m", r.exact.1),
            value: b_err,
            tolerance: "|value| <= 0.01".into(),
            pass: b_err.abs() <= 0.01 && ran,
        },
        Check {
            case: case.clone(),
            figure: "area N dx^2 / (pi a b) - 1 at 0.0076 s".into(),
            reference: "0 (incompressible)".into(),
            value: area_err,
            tolerance: "|value| <= 0.01".into(),
            pass: area_err.abs() <= 0.01 && ran,
        },
        Check {
            case,
            figure: "closest two particles over the logged steps / dx".into(),
            reference: "no clumping".into(),
            value: closest,
            tolerance: ">= 0.5".into(),
            pass: closest >= 0.5 && ran,
        },
    ])
}

/// drop.png: the particles at the frames nearest 0, half the check time, the check time and
/// the end, coloured by pressure, each over its exact ellipse.
fn drop_png(run: &RunLog<EllipticalDrop>, out: &mut Outputs) -> Result<(), Failure> {
    let p = run.params();
    let frames = run.reader.frames();
    let t_end = frames.last().map_or(0.0, |f| f.time);
    let mut picked: Vec<usize> = Vec::new();
    for t in [0.0, 0.5 * CHECK_TIME, CHECK_TIME, t_end] {
        if let Some(f) = frames
            .iter()
            .min_by(|a, b| (a.time - t).abs().total_cmp(&(b.time - t).abs()))
        {
            if !picked.contains(&f.index) {
                picked.push(f.index);
            }
        }
    }
    let mut data = Vec::new();
    for &k in &picked {
        let (world, clock) = run.reader.load_world(run.sim_registry(), k)?;
        let points: Vec<(f64, f64, f64)> = world
            .query::<(&Position, &Pressure, &Fluid)>()
            .iter()
            .map(|(x, pr, _)| (x.0.x, x.0.y, pr.0 / 1e6))
            .collect();
        let (a, b) = exact_axes(p.radius, p.rate, clock.time);
        let ellipse: Vec<plot::Segment> = (0..180)
            .map(|i| {
                let t0 = std::f64::consts::TAU * i as f64 / 180.0;
                let t1 = std::f64::consts::TAU * (i + 1) as f64 / 180.0;
                ((a * t0.cos(), b * t0.sin()), (a * t1.cos(), b * t1.sin()))
            })
            .collect();
        data.push((clock.time, points, ellipse));
    }
    let panels: Vec<FieldPlot> = data
        .iter()
        .map(|(t, points, ellipse)| FieldPlot {
            title: format!("t = {:.4} s", t),
            points,
            range: None,
            marker_size: 0.4 * p.dx(),
            diverging: false,
            colorbar_label: "pressure (MPa)".into(),
            lines: ellipse,
        })
        .collect();
    plot::field_panels_png(&out.path("drop.png"), &panels)?;
    Ok(())
}
