//! Still-water outputs: the figures, drift.png (max displacement and speed against time),
//! pressure.png (the profile against rho g (H - y)), still-water.csv; and the three-way study.

use crate::plot::{self, Axes, Series, SeriesStyle};
use crate::run::{run_recorded, RunOutcome};
use crate::{write_text, Failure};
use sph_cases::still_water::{figures, pressure_profile, InitialDensity, StillWaterParams};
use sph_cases::{Case, Scene};
use sph_engine::components::count_kinds;
use sph_engine::log::LogReader;
use sph_systems::fluid::timestep::StepBound;
use sph_systems::fluid::PressureModel;
use sph_systems::virtual_type_ii::GhostValues;
use std::path::Path;

const CSV_HEADER: &str = "label,diverged_at_step,pressure,initial_density,walls,density_diffusion,fluid,virtual,steps,t_end_s,wall_s,particle_steps_per_s,max_displacement_m,max_displacement_dx,max_speed_m_s,max_speed_over_sqrt_gH,p_bottom_rel_error,p_rms_error_pa,p_rms_error_rel,kinetic_energy";

/// One finished run, with its time histories read back from its log.
struct Finished {
    label: String,
    params: StillWaterParams,
    outcome: RunOutcome,
    /// (t, max displacement, max speed)
    history: Vec<(f64, f64, f64)>,
}

fn history(log: &Path) -> Result<Vec<(f64, f64, f64)>, Failure> {
    let r = LogReader::open(log)?;
    Ok(r.stats()
        .iter()
        .filter_map(|s| {
            Some((
                s["time"].as_f64()?,
                s["max_displacement"].as_f64()?,
                s["max_speed"].as_f64()?,
            ))
        })
        .collect())
}

fn csv_row(f: &Finished) -> String {
    let p = &f.params;
    let fig = figures(p, &f.outcome.sim.world);
    let kinds = count_kinds(&f.outcome.sim.world);
    let rho_g_h = p.rho0 * p.gravity * p.depth();
    format!(
        "{},{},{:?},{:?},{:?},{},{},{},{},{:.4},{:.3},{:.4e},{:.4e},{:.4e},{:.4e},{:.4e},{:.4e},{:.4e},{:.4e},{:.4e}",
        f.label,
        match &f.outcome.error {
            Some(sph_engine::error::SimError::Diverged { step, .. }) => step.to_string(),
            _ => String::new(),
        },
        p.pressure,
        p.initial_density,
        p.walls,
        p.density_diffusion,
        kinds[1],
        kinds[3],
        f.outcome.steps,
        f.outcome.sim.clock().time,
        f.outcome.wall_s,
        f.outcome.particle_steps_per_s(),
        fig.max_displacement,
        fig.max_displacement / p.dx,
        fig.max_speed,
        fig.max_speed / (p.gravity * p.depth()).sqrt(),
        fig.p_bottom_rel_error,
        fig.p_rms_error,
        fig.p_rms_error / rho_g_h,
        fig.kinetic_energy
    )
    .to_lowercase()
}

fn print_figures(f: &Finished) {
    let p = &f.params;
    let fig = figures(p, &f.outcome.sim.world);
    let rho_g_h = p.rho0 * p.gravity * p.depth();
    println!(
        "  [{}] max displacement {:.3e} m ({:.3e} dx), max speed {:.3e} m/s ({:.3e} sqrt(gH)), bottom pressure {:+.3} %, RMS pressure error {:.3e} Pa ({:.3} % of rho g H)",
        f.label,
        fig.max_displacement,
        fig.max_displacement / p.dx,
        fig.max_speed,
        fig.max_speed / (p.gravity * p.depth()).sqrt(),
        100.0 * fig.p_bottom_rel_error,
        fig.p_rms_error,
        100.0 * fig.p_rms_error / rho_g_h
    );
    if let Some(b) = f.outcome.sim.resources.get::<StepBound>() {
        println!(
            "  [{}] dt = {:.3e} s; smallest CFL bound met {:.3e} s",
            f.label,
            f.outcome.sim.clock().dt,
            b.min_bound
        );
    }
}

fn plots(runs: &[Finished], out: &Path) -> Result<(), Failure> {
    let dx = runs[0].params.dx;
    let mut drift = Vec::new();
    for r in runs {
        drift.push(Series {
            name: format!("{}: max displacement / dx", r.label),
            points: r.history.iter().map(|&(t, d, _)| (t, d / dx)).collect(),
            style: SeriesStyle::Line,
        });
        let sgh = (r.params.gravity * r.params.depth()).sqrt();
        drift.push(Series {
            name: format!("{}: max speed / sqrt(gH)", r.label),
            points: r.history.iter().map(|&(t, _, s)| (t, s / sgh)).collect(),
            style: SeriesStyle::Dashed,
        });
    }
    plot::line_chart(
        &out.join("drift.png"),
        &Axes {
            title:
                "Still water: drift of the particles (zero values are not drawn on the log axis)"
                    .into(),
            x_label: "t (s)".into(),
            y_label: "max |x - x0| / dx, max |v| / sqrt(gH)".into(),
            log_x: false,
            log_y: true,
        },
        &drift,
    )?;
    let p0 = &runs[0].params;
    let mut series = vec![Series {
        name: "rho g (H - y)".into(),
        points: vec![(0.0, p0.rho0 * p0.gravity * p0.depth()), (p0.depth(), 0.0)],
        style: SeriesStyle::Line,
    }];
    // A diverged run's pressures span orders of magnitude and would hide the others.
    for r in runs.iter().filter(|r| r.outcome.error.is_none()) {
        let mut pts: Vec<(f64, f64)> = pressure_profile(&r.params, &r.outcome.sim.world)
            .into_iter()
            .map(|(y, p)| (p, y))
            .collect();
        pts.sort_by(|a, b| a.1.total_cmp(&b.1));
        series.push(Series {
            name: format!("{} at t = {:.2} s", r.label, r.outcome.sim.clock().time),
            points: pts,
            style: SeriesStyle::Markers,
        });
    }
    // Pressure on x, height on y, as a tank profile is usually drawn.
    for s in series.iter_mut().take(1) {
        s.points = s.points.iter().map(|&(y, p)| (p, y)).collect();
    }
    plot::line_chart(
        &out.join("pressure.png"),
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

/// After `sph run still-water`: figures, drift.png, pressure.png, still-water.csv.
pub fn report_run(
    p: &StillWaterParams,
    outcome: RunOutcome,
    out: &Path,
    log: &Path,
) -> Result<(), Failure> {
    let f = Finished {
        label: label_of(p),
        params: p.clone(),
        outcome,
        history: history(log)?,
    };
    print_figures(&f);
    plots(std::slice::from_ref(&f), out)?;
    write_text(
        &out.join("still-water.csv"),
        &format!("{CSV_HEADER}\n{}\n", csv_row(&f)),
    )?;
    println!(
        "  outputs        {}/drift.png, pressure.png, still-water.csv",
        out.display()
    );
    Ok(())
}

/// `sph run still-water --sweep`: the study of (a) the paper's modified pressure, (b) the ordinary
/// formulation with the paper's Euler stepping, (b2) the same with symplectic stepping, (c) the
/// ordinary formulation kept stable: hydrostatic start, mirrored (MLS) ghost pressures, delta-SPH
/// diffusion, artificial viscosity alpha = 0.1, symplectic stepping.
pub fn study(
    scene: &Scene,
    base: &StillWaterParams,
    out: &Path,
    progress: bool,
) -> Result<(), Failure> {
    std::fs::create_dir_all(out).map_err(|e| Failure::other(format!("{}: {e}", out.display())))?;
    let variants = sph_cases::still_water::study(base);
    let mut runs = Vec::new();
    for (tag, p) in variants {
        let sc = Scene {
            case: Case::StillWater(p.clone()),
            ..scene.clone()
        };
        let log = out.join(format!("run-{tag}.mcap"));
        let outcome = run_recorded(&sc, &log, false, progress)?;
        if let Some(e) = &outcome.error {
            println!("  [{tag}] {e}");
        }
        let f = Finished {
            label: format!("({tag}) {}", label_of(&p)),
            params: p,
            outcome,
            history: history(&log)?,
        };
        print_figures(&f);
        runs.push(f);
    }
    let mut csv = format!("{CSV_HEADER}\n");
    for r in &runs {
        csv.push_str(&csv_row(r));
        csv.push('\n');
    }
    write_text(&out.join("still-water.csv"), &csv)?;
    plots(&runs, out)?;
    println!(
        "wrote {}/still-water.csv, drift.png, pressure.png, run-a/b/c.mcap",
        out.display()
    );
    Ok(())
}

fn label_of(p: &StillWaterParams) -> String {
    let pressure = match p.pressure {
        PressureModel::Modified => "modified",
        PressureModel::Absolute => "absolute",
    };
    let init = match p.initial_density {
        InitialDensity::Uniform => "uniform",
        InitialDensity::Hydrostatic => "hydrostatic",
    };
    let walls = match p.walls {
        GhostValues::Imposed => "imposed",
        GhostValues::Mirrored => "mirrored",
    };
    let integrator = p.integrator.name();
    format!(
        "{pressure}/{init}/{walls}/delta={}/{integrator}",
        p.density_diffusion
    )
}
