//! Still-water outputs: the figures, drift.png (max displacement and speed against time),
//! pressure.png (the profile against rho g (H - y)), still-water.csv; the study of the paper's
//! modified pressure against the ordinary formulation; the benchmark series; the validation run.

use super::{figures, pressure_profile, InitialDensity, StillWater};
use crate::case::{Check, Scene};
use crate::failure::Failure;
use crate::plot::{self, Axes, Series, SeriesStyle};
use crate::report::{Outputs, RunLog};
use crate::study::Study;
use sph_engine::components::count_kinds;
use sph_systems::boundary::virtual_type_ii::GhostValues;
use sph_systems::fluid::PressureModel;

const CSV_HEADER: &str = "label,diverged_at_step,pressure,initial_density,walls,density_diffusion,fluid,virtual,steps,t_end_s,wall_s,particle_steps_per_s,max_displacement_m,max_displacement_dx,max_speed_m_s,max_speed_over_sqrt_gH,p_bottom_rel_error,p_rms_error_pa,p_rms_error_rel,kinetic_energy";

/// One finished run and its label in the study.
struct Finished<'a> {
    label: String,
    run: &'a RunLog<StillWater>,
}

/// (t, max displacement, max speed) at every logged step.
fn history(run: &RunLog<StillWater>) -> Vec<(f64, f64, f64)> {
    run.stats()
        .iter()
        .filter_map(|s| {
            Some((
                s["time"].as_f64()?,
                s["max_displacement"].as_f64()?,
                s["max_speed"].as_f64()?,
            ))
        })
        .collect()
}

fn csv_row(f: &Finished) -> String {
    let p = f.run.params();
    let r = &f.run.record;
    let fig = figures(p, &f.run.world);
    let kinds = count_kinds(&f.run.world);
    let rho_g_h = p.fluid.rho0 * p.g() * p.depth();
    format!(
        "{},{},{:?},{:?},{:?},{},{},{},{},{:.4},{:.3},{:.4e},{:.4e},{:.4e},{:.4e},{:.4e},{:.4e},{:.4e},{:.4e},{:.4e}",
        f.label,
        r.diverged_at_step.map_or(String::new(), |s| s.to_string()),
        p.fluid.pressure,
        p.fluid.initial_density,
        p.ghost_values(),
        p.fluid.density_diffusion,
        kinds[1],
        kinds[3],
        r.steps,
        f.run.clock.time,
        r.wall_s,
        r.particle_steps_per_s(),
        fig.max_displacement,
        fig.max_displacement / p.dx,
        fig.max_speed,
        fig.max_speed / (p.g() * p.depth()).sqrt(),
        fig.p_bottom_rel_error,
        fig.p_rms_error,
        fig.p_rms_error / rho_g_h,
        fig.kinetic_energy
    )
    .to_lowercase()
}

fn print_figures(f: &Finished) {
    let p = f.run.params();
    let fig = figures(p, &f.run.world);
    let rho_g_h = p.fluid.rho0 * p.g() * p.depth();
    println!(
        "  [{}] max displacement {:.3e} m ({:.3e} dx), max speed {:.3e} m/s ({:.3e} sqrt(gH)), bottom pressure {:+.3} %, RMS pressure error {:.3e} Pa ({:.3} % of rho g H)",
        f.label,
        fig.max_displacement,
        fig.max_displacement / p.dx,
        fig.max_speed,
        fig.max_speed / (p.g() * p.depth()).sqrt(),
        100.0 * fig.p_bottom_rel_error,
        fig.p_rms_error,
        100.0 * fig.p_rms_error / rho_g_h
    );
    if let Some(b) = f.run.result::<f64>("dt_bound_min") {
        println!(
            "  [{}] dt = {:.3e} s; smallest CFL bound met {b:.3e} s",
            f.label, f.run.clock.dt
        );
    }
}

fn plots(runs: &[Finished], out: &mut Outputs) -> Result<(), Failure> {
    let dx = runs[0].run.params().dx;
    let mut drift = Vec::new();
    for f in runs {
        let p = f.run.params();
        let h = history(f.run);
        drift.push(Series {
            name: format!("{}: largest displacement / dx", f.label),
            points: h.iter().map(|&(t, d, _)| (t, d / dx)).collect(),
            style: SeriesStyle::Line,
        });
        let sgh = (p.g() * p.depth()).sqrt();
        drift.push(Series {
            name: format!("{}: largest speed / sqrt(gH)", f.label),
            points: h.iter().map(|&(t, _, s)| (t, s / sgh)).collect(),
            style: SeriesStyle::Dashed,
        });
    }
    // A log axis cannot show zero: the paper's modified pressure keeps every particle exactly
    // at rest, so its run is drawn on a linear axis (the lines then lie on zero).
    let positive = drift
        .iter()
        .any(|s| s.points.iter().any(|p| p.1 > 0.0 && p.1.is_finite()));
    let title = if positive {
        "Still water: drift of the particles (zero values are not drawn on the log axis)"
    } else {
        "Still water: drift of the particles (every particle stays exactly at rest: all values 0)"
    };
    plot::line_chart(
        &out.path("drift.png"),
        &Axes {
            title: title.into(),
            x_label: "t (s)".into(),
            y_label: "largest |x - x0| / dx, largest |v| / sqrt(gH) (dimensionless)".into(),
            log_x: false,
            log_y: positive,
        },
        &drift,
    )?;
    let p0 = runs[0].run.params();
    let mut series = vec![Series {
        name: "hydrostatics, rho g (H - y)".into(),
        points: vec![
            (p0.fluid.rho0 * p0.g() * p0.depth(), 0.0),
            (0.0, p0.depth()),
        ],
        style: SeriesStyle::Line,
    }];
    // A diverged run's pressures span orders of magnitude and would hide the others.
    for f in runs.iter().filter(|f| f.run.diverged().is_none()) {
        // Pressure on x, height on y, as a tank profile is usually drawn.
        let mut pts: Vec<(f64, f64)> = pressure_profile(f.run.params(), &f.run.world)
            .into_iter()
            .map(|(y, p)| (p, y))
            .collect();
        pts.sort_by(|a, b| a.1.total_cmp(&b.1));
        series.push(Series {
            name: format!("{} at t = {:.2} s", f.label, f.run.clock.time),
            points: pts,
            style: SeriesStyle::Markers,
        });
    }
    plot::line_chart(
        &out.path("pressure.png"),
        &Axes {
            title:
                "Still water: pressure of every fluid particle at the end (diverged runs left out)"
                    .into(),
            x_label: "p (Pa)".into(),
            y_label: "y (m)".into(),
            log_x: false,
            log_y: false,
        },
        &series,
    )?;
    Ok(())
}

/// After a run: figures, drift.png, pressure.png, still-water.csv.
pub(super) fn report_run(run: &RunLog<StillWater>, out: &mut Outputs) -> Result<(), Failure> {
    let f = Finished {
        label: label_of(run.params()),
        run,
    };
    print_figures(&f);
    plots(std::slice::from_ref(&f), out)?;
    out.text(
        "still-water.csv",
        &format!("{CSV_HEADER}\n{}\n", csv_row(&f)),
    )
}

/// `sph run still-water --sweep`: the study of (a) the paper's modified pressure, (b) the
/// ordinary formulation with the paper's Euler stepping, (b2) the same with symplectic stepping,
/// (c) the ordinary formulation kept stable: hydrostatic start, mirrored (MLS) ghost pressures,
/// delta-SPH diffusion, artificial viscosity alpha = 0.1, symplectic stepping.
pub(super) fn study(scene: &Scene<StillWater>, study: &Study) -> Result<(), Failure> {
    let mut logs = Vec::new();
    for (tag, p) in super::study(&scene.case) {
        let run = study.run(&scene.with(p), tag)?;
        if let Some(e) = run.log.diverged() {
            println!("  [{tag}] {e}");
        }
        logs.push((tag, run));
    }
    let runs: Vec<Finished> = logs
        .iter()
        .map(|(tag, r)| Finished {
            label: format!("({tag}) {}", label_of(r.log.params())),
            run: &r.log,
        })
        .collect();
    for f in &runs {
        print_figures(f);
    }
    let mut csv = format!("{CSV_HEADER}\n");
    for f in &runs {
        csv.push_str(&csv_row(f));
        csv.push('\n');
    }
    let mut out = study.outputs()?;
    out.text("still-water.csv", &csv)?;
    plots(&runs, &mut out)?;
    let names = out.commit()?;
    println!(
        "wrote {}/{}, and a log per run (run-a.mcap, ...)",
        study.out.display(),
        names.join(", ")
    );
    Ok(())
}

/// `sph bench still-water`: the scene as given (the built-in: modified pressure; `--set
/// pressure=absolute` for the ordinary formulation), at dx, dx/2, dx/4 over the same tank: 1x,
/// 4x, 16x the particles. dt shrinks with dx (the CFL bound does); a step's cost does not
/// depend on it. Each size runs `steps` steps.
pub(super) fn bench(scene: &Scene<StillWater>, steps: u64) -> Vec<Scene<StillWater>> {
    [1usize, 2, 4]
        .into_iter()
        .map(|refine| {
            let mut p = scene.case.clone();
            p.nx *= refine;
            p.ny *= refine;
            p.dx /= refine as f64;
            let mut sc = scene.with(p);
            sc.dt = scene.dt / refine as f64;
            sc.t_end = sc.dt * steps as f64;
            sc
        })
        .collect()
}

/// `sph validate`: the tank with the ordinary formulation made stable (the study's run (c)),
/// against hydrostatics: the particles must stay at rest and the pressure must be rho0 g (H -
/// y). Measured (`sph validate [--quick]`): 20 x 20 to 0.5 s: bottom pressure +0.21 %, RMS error
/// 0.083 % of rho0 g H, largest displacement 4e-4 dx; 50 x 50 to 2 s: +0.22 %, 0.062 %, 1.7e-3
/// dx. The tolerances (1 %, 0.5 %, 0.05 dx) leave a margin of 5 to 30 times; the same tank
/// without the stabilisation (runs (b), (b2)) leaves hydrostatics by far more
/// (docs/validation/still-water.md).
pub(super) fn validation(quick: bool, study: &Study) -> Result<Vec<Check>, Failure> {
    let mut base = crate::builtin::<StillWater>();
    // The ordinary formulation made stable (the study's run (c)): it moves, so its figures
    // say something; the modified pressure holds every particle at rest to the last bit.
    let mut p = super::study(&base.case)
        .into_iter()
        .find(|(tag, _)| *tag == "c")
        .expect("the study's run (c)")
        .1;
    if quick {
        p.nx = 20;
        p.ny = 20;
        p.dx = 0.05;
        base.dt = 2.5e-4;
    }
    base.t_end = if quick { 0.5 } else { 2.0 };
    let run = study.run(&base.with(p), "validate-still-water")?.log;
    let fig = figures(run.params(), &run.world);
    let p = run.params();
    let rho_g_h = p.fluid.rho0 * p.g() * p.depth();
    Ok(vec![
        Check {
            case: "still-water".into(),
            figure: "bottom-row pressure against rho0 g (H - y), relative".into(),
            reference: "0 (hydrostatics)".into(),
            value: fig.p_bottom_rel_error,
            tolerance: "|value| <= 0.01".into(),
            pass: fig.p_bottom_rel_error.abs() <= 0.01,
        },
        Check {
            case: "still-water".into(),
            figure: "RMS pressure error / (rho0 g H)".into(),
            reference: "0 (hydrostatics)".into(),
            value: fig.p_rms_error / rho_g_h,
            tolerance: "<= 0.005".into(),
            pass: fig.p_rms_error / rho_g_h <= 0.005,
        },
        Check {
            case: "still-water".into(),
            figure: "largest displacement / dx".into(),
            reference: "0 (at rest)".into(),
            value: fig.max_displacement / p.dx,
            tolerance: "<= 0.05".into(),
            pass: fig.max_displacement / p.dx <= 0.05,
        },
    ])
}

/// The run in words, for legends and the CSV's label column.
fn label_of(p: &StillWater) -> String {
    let pressure = match p.fluid.pressure {
        PressureModel::Modified => "modified pressure",
        PressureModel::Absolute => "absolute pressure",
    };
    let init = match p.fluid.initial_density {
        InitialDensity::Uniform => "uniform start",
        InitialDensity::Hydrostatic => "hydrostatic start",
    };
    let walls = match p.ghost_values() {
        _ if !p.ghost_layers() => p.boundary.label().replace(',', " "),
        GhostValues::Imposed => "imposed ghosts".into(),
        GhostValues::Mirrored => "mirrored ghosts".into(),
    };
    let diffusion = if p.fluid.density_diffusion > 0.0 {
        format!("delta-SPH {}", p.fluid.density_diffusion)
    } else {
        "no density diffusion".into()
    };
    // No commas: the label is a CSV column.
    format!(
        "{pressure} / {init} / {walls} / {diffusion} / {}",
        p.fluid
            .integrator
            .resolve(sph_systems::fluid::Integrator::Euler)
            .name()
            .replace('_', " ")
    )
}
