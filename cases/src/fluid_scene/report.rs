//! Outputs of a free-form fluid scene (`case: fluid(...)`): the figures, energy.csv (the logged
//! energies, fastest particle and fluid outside the domain against time) and final.png (the
//! particles at the end, coloured by pressure, with the walls).

use super::{figures, gauge_key, FluidScene};
use crate::case::Scene;
use crate::failure::Failure;
use crate::plot::{self, Axes, FieldPlot, Series, SeriesStyle};
use crate::report::{Outputs, RunLog};
use sph_engine::prelude::*;
use std::fmt::Write as _;

/// The stats keys of the scene's probes.
fn probe_columns(p: &FluidScene) -> Vec<String> {
    (0..p.probes.len())
        .flat_map(sph_systems::probes::probe_keys)
        .collect()
}

/// The stats keys of the forces on the scene's named walls.
fn force_columns(p: &FluidScene) -> Vec<String> {
    let mut out = Vec::new();
    for name in p.walls.iter().filter_map(|w| w.name.as_ref()) {
        for part in ["", "_pressure", "_viscous"] {
            for axis in ["x", "y"] {
                out.push(format!("force_{name}{part}_{axis}"));
            }
        }
    }
    out
}

/// `name`: time and the stats `keys` at every logged step (nothing when there are no keys).
fn stat_columns(
    run: &RunLog<FluidScene>,
    keys: &[String],
    name: &str,
    out: &mut Outputs,
) -> Result<(), Failure> {
    if keys.is_empty() {
        return Ok(());
    }
    let mut csv = format!("time,{}\n", keys.join(","));
    for s in run.stats() {
        let row: Vec<String> = std::iter::once("time")
            .chain(keys.iter().map(|k| k.as_str()))
            .map(|k| s[k].as_f64().map_or(String::new(), |v| v.to_string()))
            .collect();
        csv.push_str(&row.join(","));
        csv.push('\n');
    }
    out.text(name, &csv)
}

/// After a run: the figures, energy.csv, final.png, gauges.csv and gauges.png if the scene
/// has gauges, probes.csv if it has probes, forces.csv if it names walls.
pub(super) fn report_run(run: &RunLog<FluidScene>, out: &mut Outputs) -> Result<(), Failure> {
    let p = run.params();
    let stats = run.stats();
    let get = |s: &serde_json::Value, k: &str| s[k].as_f64().unwrap_or(f64::NAN);
    let mut csv =
        String::from("time,kinetic_energy,potential_energy,total_energy,max_speed,outside\n");
    for s in stats.iter() {
        let (k, u) = (get(s, "kinetic_energy"), get(s, "potential_energy"));
        writeln!(
            csv,
            "{},{k},{u},{},{},{}",
            get(s, "time"),
            k + u,
            get(s, "max_speed"),
            get(s, "outside")
        )
        .expect("writing to a String");
    }
    out.text("energy.csv", &csv)?;
    stat_columns(run, &probe_columns(p), "probes.csv", out)?;
    stat_columns(run, &force_columns(p), "forces.csv", out)?;
    let fluid = p.fluid_params();
    let end = figures(&run.world, p.domain(), fluid.gravity);
    let start_energy = stats
        .first()
        .map(|s| get(s, "kinetic_energy") + get(s, "potential_energy"))
        .unwrap_or(f64::NAN);
    let start_mass = stats.first().map(|s| get(s, "mass")).unwrap_or(f64::NAN);
    let outside_max = stats
        .iter()
        .map(|s| get(s, "outside_max"))
        .fold(0.0f64, f64::max);
    println!(
        "  figures        mass change {:.1e} (relative); energy {:.4e} -> {:.4e} J/m; max speed {:.3} m/s; fluid outside the domain now {}, most at once {}",
        (end.mass - start_mass) / start_mass,
        start_energy,
        end.kinetic + end.potential,
        end.max_speed,
        end.outside,
        outside_max
    );
    let points: Vec<(f64, f64, f64)> = run
        .world
        .query::<(&Position, &Pressure, &Fluid)>()
        .iter()
        .map(|(x, pr, _)| (x.0.x, x.0.y, pr.0))
        .collect();
    // Moving walls where their motion has them at the end.
    let t = run.clock.time;
    let walls: Vec<plot::Segment> = p
        .segments()
        .iter()
        .map(|(i, s)| {
            let motion = &p.walls[*i].motion;
            let (a, b) = (motion.at(s.a, t).0, motion.at(s.b, t).0);
            ((a.x, a.y), (b.x, b.y))
        })
        .collect();
    plot::field_png(
        &out.path("final.png"),
        &FieldPlot {
            title: format!("the fluid at t = {t:.3} s, coloured by pressure, and the walls"),
            points: &points,
            range: None,
            marker_size: 0.5 * p.dx,
            diverging: false,
            colorbar_label: "pressure (Pa)".into(),
            lines: &walls,
        },
    )?;
    if !p.gauges.is_empty() {
        write_gauges(p, stats, out)?;
    }
    Ok(())
}

/// `sph bench` of a scene: at dx, dx/2, dx/4 (1x, 4x, 16x the particles), dt scaled with dx,
/// `steps` steps each from the start.
pub(super) fn bench(scene: &Scene<FluidScene>, steps: u64) -> Vec<Scene<FluidScene>> {
    [1usize, 2, 4]
        .into_iter()
        .map(|refine| {
            let mut p = scene.case.clone();
            p.dx /= refine as f64;
            let mut sc = scene.with(p);
            sc.dt = scene.dt / refine as f64;
            sc.t_end = sc.dt * steps as f64;
            sc
        })
        .collect()
}

/// gauges.csv: the depth of water at each gauge and its change since the start (eta) against
/// time; gauges.png: eta against time.
fn write_gauges(
    p: &FluidScene,
    stats: &[serde_json::Value],
    out: &mut Outputs,
) -> Result<(), Failure> {
    let n = p.gauges.len();
    let series: Vec<Vec<(f64, f64)>> = (0..n)
        .map(|i| {
            let key = gauge_key(i);
            stats
                .iter()
                .filter_map(|s| Some((s["time"].as_f64()?, s[&key].as_f64()?)))
                .collect()
        })
        .collect();
    let mut csv = String::from("time");
    for g in &p.gauges {
        write!(csv, ",depth_at_{x},eta_at_{x}", x = g.x).expect("writing to a String");
    }
    csv.push('\n');
    let rows = series.iter().map(Vec::len).min().unwrap_or(0);
    for r in 0..rows {
        write!(csv, "{}", series[0][r].0).expect("writing to a String");
        for s in &series {
            write!(csv, ",{},{}", s[r].1, s[r].1 - s[0].1).expect("writing to a String");
        }
        csv.push('\n');
    }
    out.text("gauges.csv", &csv)?;
    let curves: Vec<Series> = series
        .iter()
        .zip(&p.gauges)
        .map(|(s, g)| Series {
            name: format!("x = {} m", g.x),
            points: s.iter().map(|&(t, d)| (t, d - s[0].1)).collect(),
            style: SeriesStyle::Line,
        })
        .collect();
    plot::line_chart(
        &out.path("gauges.png"),
        &Axes {
            title: "wave gauges: the water level's change since the start".into(),
            x_label: "t (s)".into(),
            y_label: "eta (m)".into(),
            log_x: false,
            log_y: false,
        },
        &curves,
    )?;
    Ok(())
}
