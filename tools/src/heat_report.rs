//! Heat-plate outputs: the field and error maps, errors.csv, and the sweep's charts.

use crate::plot::{self, Axes, FieldPlot, Series, SeriesStyle};
use crate::run::{build, execute, RunOutcome};
use crate::Failure;
use sph_cases::heat_plate::{errors_of, plate_field, HeatBoundary, HeatErrors, HeatPlateParams};
use sph_cases::{Case, Scene};
use sph_engine::prelude::*;
use sph_systems::heat::{HeatStepBound, SteadyAt};
use std::fmt::Write as _;
use std::path::Path;

const CSV_HEADER: &str = "n_p,kernel,boundary,particles,steps,t_steady_s,wall_s,particle_steps_per_s,dt_bound_s,err_max,err_rms,err_interior_max,err_corner_max";

fn csv_row(p: &HeatPlateParams, o: &RunOutcome, e: &HeatErrors) -> String {
    let steady = o.sim.resources.get::<SteadyAt>().map_or(f64::NAN, |s| s.0);
    let bound = o
        .sim
        .resources
        .get::<HeatStepBound>()
        .map_or(f64::NAN, |b| b.0);
    format!(
        "{},{},{},{},{},{:.5},{:.4},{:.4e},{:.4e},{:.5},{:.5},{:.5},{:.5}",
        p.n_p,
        p.kernel.name(),
        p.boundary.name(),
        o.active,
        o.steps,
        steady,
        o.wall_s,
        o.particle_steps_per_s(),
        bound,
        e.max,
        e.rms,
        e.interior_max,
        e.corner_max
    )
}

fn write_atomic(path: &Path, text: &str) -> Result<(), Failure> {
    let tmp = path.with_extension("csv.tmp");
    std::fs::write(&tmp, text)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|e| Failure::other(format!("{}: {e}", path.display())))
}

/// After `sph run heat-plate`: print the figures and write field.png, error.png, errors.csv.
pub fn report_run(
    _scene: &Scene,
    p: &HeatPlateParams,
    o: &RunOutcome,
    out: &Path,
) -> Result<(), Failure> {
    let field = plate_field(p, &o.sim.world);
    let e = errors_of(p, &field);
    if let Some(s) = o.sim.resources.get::<SteadyAt>() {
        println!(
            "  steady state   t = {:.4} s (max |dT/dt| < {} degC/s)",
            s.0, p.steady_tolerance
        );
    } else {
        println!(
            "  steady state   not reached (max |dT/dt| >= {} degC/s)",
            p.steady_tolerance
        );
    }
    if let Some(b) = o.sim.resources.get::<HeatStepBound>() {
        println!(
            "  dt bound       {:.3e} s (dt = {:.3e} s)",
            b.0,
            o.sim.clock().dt
        );
    }
    println!(
        "  error (degC)   max {:.4}, rms {:.4}, interior max {:.4} ({} particles); corner zones max {:.3} ({} particles)",
        e.max, e.rms, e.interior_max, e.body_count, e.corner_max, e.corner_count
    );
    let marker = 0.55 * p.dx(); // a little over half a spacing: squares overlap, no pixel gaps
    let t_pts: Vec<(f64, f64, f64)> = field.iter().map(|(x, t, _)| (x.x, x.y, *t)).collect();
    let err_pts: Vec<(f64, f64, f64)> = field.iter().map(|(x, t, te)| (x.x, x.y, t - te)).collect();
    plot::field_png(
        &out.join("field.png"),
        &FieldPlot {
            title: format!(
                "Temperature at t = {:.3} s, {} x {} particles, {}, {}",
                o.sim.clock().time,
                p.n_p,
                p.n_p,
                p.kernel.name(),
                p.boundary.name()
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
        &out.join("error.png"),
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
    write_atomic(
        &out.join("errors.csv"),
        &format!("{CSV_HEADER}\n{}\n", csv_row(p, o, &e)),
    )?;
    println!(
        "  outputs        {}/field.png, error.png, errors.csv",
        out.display()
    );
    Ok(())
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

/// `sph run heat-plate --sweep`: every n_p, kernel and boundary; errors.csv, convergence.png, pareto.png.
pub fn sweep(
    scene: &Scene,
    base: &HeatPlateParams,
    out: &Path,
    progress: bool,
) -> Result<(), Failure> {
    std::fs::create_dir_all(out).map_err(|e| Failure::other(format!("{}: {e}", out.display())))?;
    let mut csv = format!("{CSV_HEADER}\n");
    let mut lines: Vec<SweepLine> = Vec::new();
    for boundary in HeatBoundary::ALL {
        for kernel in KernelKind::ALL {
            let mut pts = Vec::new();
            for n_p in [50, 60, 70, 80, 90] {
                let p = HeatPlateParams {
                    n_p,
                    kernel,
                    boundary,
                    ..base.clone()
                };
                let sc = Scene {
                    case: Case::HeatPlate(p.clone()),
                    ..scene.clone()
                };
                let mut sim = build(&sc)?;
                sim.start()?;
                let o = execute(sim, &sc, false)?;
                let e = errors_of(&p, &plate_field(&p, &o.sim.world));
                let row = csv_row(&p, &o, &e);
                if progress {
                    println!("{row}");
                }
                let _ = writeln!(csv, "{row}");
                pts.push(SweepPoint {
                    n_p: n_p as f64,
                    err: e.rms,
                    wall: o.wall_s,
                });
            }
            lines.push(SweepLine {
                kernel,
                boundary,
                pts,
            });
        }
    }
    write_atomic(&out.join("errors.csv"), &csv)?;
    let series = |f: fn(&SweepPoint) -> (f64, f64)| -> Vec<Series> {
        lines
            .iter()
            .map(|l| Series {
                name: format!("{} / {}", l.kernel.name(), l.boundary.name()),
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
        &out.join("convergence.png"),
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
        &out.join("pareto.png"),
        &Axes {
            title: "Heat plate: accuracy against cost (each point one n_p)".into(),
            x_label: "wall time to steady state (s)".into(),
            y_label: "RMS of T - T_series (degC)".into(),
            log_x: true,
            log_y: true,
        },
        &series(|p| (p.wall, p.err)),
    )?;
    println!(
        "wrote {}/errors.csv, convergence.png, pareto.png",
        out.display()
    );
    Ok(())
}
