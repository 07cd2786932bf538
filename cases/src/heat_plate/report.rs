//! Heat-plate outputs: the field and error maps, errors.csv, the sweep's charts, the benchmark
//! series and the validation runs.

use super::{errors_of, plate_field, HeatBoundary, HeatErrors, HeatPlate};
use crate::case::{Check, Scene};
use crate::failure::Failure;
use crate::plot::{self, Axes, FieldPlot, Series, SeriesStyle};
use crate::report::{Outputs, RunLog};
use crate::study::Study;
use sph_engine::prelude::*;
use std::fmt::Write as _;

const CSV_HEADER: &str = "n_p,kernel,boundary,particles,steps,t_steady_s,wall_s,particle_steps_per_s,dt_bound_s,err_max,err_rms,err_interior_max,err_corner_max";

/// The figures of one run, from its log.
struct Figures {
    errors: HeatErrors,
    steady_at: Option<f64>,
    dt_bound: Option<f64>,
}

fn figures(run: &RunLog<HeatPlate>) -> Figures {
    Figures {
        errors: errors_of(run.params(), &plate_field(run.params(), &run.world)),
        steady_at: run.result("steady_at"),
        dt_bound: run.result("dt_bound"),
    }
}

fn csv_row(run: &RunLog<HeatPlate>, f: &Figures) -> String {
    let (p, r, e) = (run.params(), &run.record, &f.errors);
    format!(
        "{},{},{},{},{},{:.5},{:.4},{:.4e},{:.4e},{:.5},{:.5},{:.5},{:.5}",
        p.n_p,
        p.kernel.name(),
        p.walls().name(),
        run.counts().0,
        r.steps,
        f.steady_at.unwrap_or(f64::NAN),
        r.wall_s,
        r.particle_steps_per_s(),
        f.dt_bound.unwrap_or(f64::NAN),
        e.max,
        e.rms,
        e.interior_max,
        e.corner_max
    )
}

/// After a run: print the figures and write field.png, error.png, errors.csv.
pub(super) fn report_run(run: &RunLog<HeatPlate>, out: &mut Outputs) -> Result<(), Failure> {
    let p = run.params();
    let field = plate_field(p, &run.world);
    let f = figures(run);
    let e = &f.errors;
    match f.steady_at {
        Some(t) => println!(
            "  steady state   t = {t:.4} s (max |dT/dt| < {} degC/s)",
            p.steady_tolerance
        ),
        None => println!(
            "  steady state   not reached (max |dT/dt| >= {} degC/s)",
            p.steady_tolerance
        ),
    }
    if let Some(b) = f.dt_bound {
        println!("  dt bound       {b:.3e} s (dt = {:.3e} s)", run.clock.dt);
    }
    println!(
        "  error (degC)   max {:.4}, rms {:.4}, interior max {:.4} ({} particles); corner zones max {:.3} ({} particles)",
        e.max, e.rms, e.interior_max, e.body_count, e.corner_max, e.corner_count
    );
    let marker = 0.55 * p.dx(); // a little over half a spacing: squares overlap, no pixel gaps
    let t_pts: Vec<(f64, f64, f64)> = field.iter().map(|(x, t, _)| (x.x, x.y, *t)).collect();
    let err_pts: Vec<(f64, f64, f64)> = field.iter().map(|(x, t, te)| (x.x, x.y, t - te)).collect();
    plot::field_png(
        &out.path("field.png"),
        &FieldPlot {
            title: format!(
                "Temperature at t = {:.3} s, {} x {} particles, {}, {}",
                run.clock.time,
                p.n_p,
                p.n_p,
                p.kernel.name(),
                p.walls().name()
            ),
            points: &t_pts,
            range: Some((p.t_walls.min(p.t_bottom), p.t_walls.max(p.t_bottom))),
            marker_size: marker,
            diverging: false,
            colorbar_label: "T (degC)".into(),
            lines: &[],
        },
    )?;
    // Clip the colour range to the body error so that the corner zones do not wash it out.
    let lim = (e.max * 1.2).max(1e-6);
    plot::field_png(
        &out.path("error.png"),
        &FieldPlot {
            title: format!(
                "T - T_series (corner zones saturate: max {:.2} degC there), max {:.3} degC elsewhere",
                e.corner_max, e.max
            ),
            points: &err_pts,
            range: Some((-lim, lim)),
            marker_size: marker,
            diverging: true,
            colorbar_label: "error (degC)".into(),
            lines: &[],
        },
    )?;
    out.text(
        "errors.csv",
        &format!("{CSV_HEADER}\n{}\n", csv_row(run, &f)),
    )
}

/// One run of the sweep. The charts use the RMS error: the max error sits next to the corner
/// zones, where the corner singularity makes it the same at every n_p (errors.csv has both).
struct SweepPoint {
    n_p: f64,
    err: f64,
    wall: f64,
}

/// The runs of one kernel and boundary, by n_p.
struct SweepLine {
    kernel: KernelKind,
    boundary: HeatBoundary,
    pts: Vec<SweepPoint>,
}

/// `sph run heat-plate --sweep`: every n_p, kernel and boundary; errors.csv, convergence.png,
/// pareto.png; a log per run.
pub(super) fn sweep(scene: &Scene<HeatPlate>, study: &Study) -> Result<(), Failure> {
    let mut csv = format!("{CSV_HEADER}\n");
    let mut lines: Vec<SweepLine> = Vec::new();
    for boundary in HeatBoundary::ALL {
        for kernel in KernelKind::ALL {
            let mut pts = Vec::new();
            for n_p in [50, 60, 70, 80, 90] {
                let p = HeatPlate {
                    n_p,
                    kernel,
                    boundary: boundary.treatment(),
                    ..scene.case.clone()
                };
                let name = format!("{}-{}-{n_p}", boundary.name(), kernel.name());
                let run = study.run(&scene.with(p), &name)?.log;
                let f = figures(&run);
                let row = csv_row(&run, &f);
                if study.verbose {
                    println!("{row}");
                }
                let _ = writeln!(csv, "{row}");
                pts.push(SweepPoint {
                    n_p: n_p as f64,
                    err: f.errors.rms,
                    wall: run.record.wall_s,
                });
            }
            lines.push(SweepLine {
                kernel,
                boundary,
                pts,
            });
        }
    }
    let mut out = study.outputs()?;
    out.text("errors.csv", &csv)?;
    let series = |f: fn(&SweepPoint) -> (f64, f64)| -> Vec<Series> {
        lines
            .iter()
            .map(|l| Series {
                name: format!("{} kernel, {}", l.kernel.name(), l.boundary.describe()),
                points: l.pts.iter().map(f).collect(),
                style: if l.boundary == HeatBoundary::VirtualTypeI {
                    SeriesStyle::LineMarkers
                } else {
                    SeriesStyle::Dashed
                },
            })
            .collect()
    };
    plot::line_chart(
        &out.path("convergence.png"),
        &Axes {
            title: "Heat plate: RMS error (corner zones excluded) against resolution".into(),
            x_label: "particles per side n_p".into(),
            y_label: "RMS of T - T_series (degC)".into(),
            log_x: true,
            log_y: true,
        },
        &series(|p| (p.n_p, p.err)),
    )?;
    plot::line_chart(
        &out.path("pareto.png"),
        &Axes {
            title: "Heat plate: accuracy against cost (each point one n_p)".into(),
            x_label: "wall time to steady state (s)".into(),
            y_label: "RMS of T - T_series (degC)".into(),
            log_x: true,
            log_y: true,
        },
        &series(|p| (p.wall, p.err)),
    )?;
    let names = out.commit()?;
    println!("wrote {}/{}", study.out.display(), names.join(", "));
    Ok(())
}

/// `sph bench heat-plate`: the plate at 25, 50, 100 and 200 particles a side, for the scene's
/// time (the steady-state stop off, so each runs every step).
pub(super) fn bench(scene: &Scene<HeatPlate>) -> Vec<Scene<HeatPlate>> {
    [25, 50, 100, 200]
        .into_iter()
        .map(|n_p| {
            let p = HeatPlate {
                n_p,
                steady_tolerance: 1e-300,
                ..scene.case.clone()
            };
            let mut sc = scene.with(p);
            // The Euler bound of the heat stencil scales as dx^2: shrink dt past n_p = 50. The
            // cost of a step does not depend on dt.
            sc.dt = scene.dt * (50.0 / n_p as f64).powi(2).min(1.0);
            sc.t_end = 0.05;
            sc
        })
        .collect()
}

/// `sph validate`: the plate with mirrored ghost layers to steady state, against the series
/// solution. Measured (`sph validate [--quick]`): 20 x 20: RMS 0.0143 degC, interior max
/// 0.0093 degC, steady at 0.457 s; 50 x 50: 0.0061, 0.0068 degC, 0.455 s. The tolerances keep
/// a margin of about 40 % over those (the runs are deterministic); the paper's type I line at
/// 50 x 50 errs by 1.34 degC RMS and 3.11 degC inside, a hundred times more, so a treatment
/// that lost its mirrored values could not pass. The steady-state time is the paper's 0.431 s
/// within 0.05 s: this stopping rule (max |dT/dt| < 0.1 degC/s) reaches it at 0.455 s at every
/// size, 6 % later than the paper's run.
pub(super) fn validation(quick: bool, study: &Study) -> Result<Vec<Check>, Failure> {
    let base = crate::builtin::<HeatPlate>();
    let n_p = if quick { 20 } else { 50 };
    let p = HeatPlate {
        n_p,
        boundary: HeatBoundary::MirroredTypeII.treatment(),
        ..base.case.clone()
    };
    let run = study
        .run(&base.with(p), &format!("validate-heat-plate-{n_p}"))?
        .log;
    let f = figures(&run);
    let (rms_tol, interior_tol) = if quick { (0.02, 0.015) } else { (0.01, 0.01) };
    let steady = f.steady_at.unwrap_or(f64::NAN);
    Ok(vec![
        Check {
            case: "heat-plate".into(),
            figure: format!("RMS of T - T_series, {n_p} x {n_p}, mirrored ghosts (degC)"),
            reference: "0 (series solution)".into(),
            value: f.errors.rms,
            tolerance: format!("<= {rms_tol}"),
            pass: f.errors.rms <= rms_tol,
        },
        Check {
            case: "heat-plate".into(),
            figure: "max |T - T_series| at least k h from the edges (degC)".into(),
            reference: "0 (series solution)".into(),
            value: f.errors.interior_max,
            tolerance: format!("<= {interior_tol}"),
            pass: f.errors.interior_max <= interior_tol,
        },
        Check {
            case: "heat-plate".into(),
            figure: "time to steady state (s)".into(),
            reference: "0.431 (the paper)".into(),
            value: steady,
            tolerance: "within 0.05".into(),
            pass: (steady - 0.431).abs() <= 0.05,
        },
    ])
}
