//! Dam-break outputs: the figures, front.csv/front.png (the surge front against Martin & Moyce),
//! runup.png (the height at the right wall), snapshots.png (particles coloured by pressure at the
//! snapshot times, as the paper's Fig. 14), dam-break.csv; and the study of both wall
//! treatments and of where they fail (`--sweep`).

use super::{
    front_against_martin_moyce, interpolate, martin_moyce_variables, ritter_front, Boundary,
    DamBreak, Lattice, Snapshot,
};
use crate::case::{Check, Scene};
use crate::csv_table::Table;
use crate::failure::Failure;
use crate::plot::{self, Axes, FieldPlot, Series, SeriesStyle};
use crate::report::{Outputs, RunLog};
use crate::settings::{DensityModel, FreeSurfaceSettings, TimeStep};
use crate::study::Study;
use crate::treatment::{Dynamic, Geometric, Treatment};
use sph_engine::components::count_kinds;
use sph_engine::prelude::*;
use sph_systems::boundary::dynamic_boundary::BoundaryDensityModel;
use sph_systems::fluid::PressureGradient;
use sph_systems::free_surface::SurfacePressure;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The window of the front comparison, in T (before the front reaches the right wall).
const T_WINDOW: (f64, f64) = (0.5, 2.5);

/// The stats a report reads back from a log, one row per logged step.
#[derive(Clone, Copy, Debug, Default)]
struct Row {
    t: f64,
    front: f64,
    runup: f64,
    kinetic: f64,
    potential: f64,
    mass: f64,
}

struct Finished<'a> {
    label: String,
    params: DamBreak,
    run: &'a RunLog<DamBreak>,
    history: Vec<Row>,
}

impl<'a> Finished<'a> {
    fn new(label: String, run: &'a RunLog<DamBreak>) -> Self {
        Finished {
            label,
            params: run.params().clone(),
            history: history(run),
            run,
        }
    }
}

fn history(run: &RunLog<DamBreak>) -> Vec<Row> {
    run.stats()
        .iter()
        .filter_map(|s| {
            Some(Row {
                t: s["time"].as_f64()?,
                front: s["front"].as_f64()?,
                runup: s["runup"].as_f64()?,
                kinetic: s["kinetic_energy"].as_f64()?,
                potential: s["potential_energy"].as_f64()?,
                mass: s["mass"].as_f64()?,
            })
        })
        .collect()
}

/// The figures of one run.
struct Figures {
    front_04: Option<f64>,
    runup_08: Option<f64>,
    /// Largest |Z_sim - Z_mm| / Z_mm over the Martin & Moyce points in the window.
    mm_max_rel: Option<f64>,
    mm_points: usize,
    mass_rel_change: f64,
    outside_max: f64,
    energy_loss: f64,
}

fn figures(f: &Finished) -> Figures {
    let h = &f.history;
    let front: Vec<(f64, f64)> = h.iter().map(|r| (r.t, r.front)).collect();
    let runup: Vec<(f64, f64)> = h.iter().map(|r| (r.t, r.runup)).collect();
    let cmp = front_against_martin_moyce(&f.params, &front, T_WINDOW.0, T_WINDOW.1);
    let e0 = h.first().map_or(0.0, |r| r.kinetic + r.potential);
    let e1 = h.last().map_or(0.0, |r| r.kinetic + r.potential);
    let (m0, m1) = (
        h.first().map_or(0.0, |r| r.mass),
        h.last().map_or(0.0, |r| r.mass),
    );
    Figures {
        front_04: interpolate(&front, 0.4),
        runup_08: interpolate(&runup, 0.8),
        mm_max_rel: cmp
            .iter()
            .map(|c| c.3.abs())
            .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x)))),
        mm_points: cmp.len(),
        mass_rel_change: (m1 - m0) / m0,
        outside_max: f.run.last_stat("outside_max").unwrap_or(f64::NAN),
        energy_loss: (e0 - e1) / (e0 - potential_floor(&f.params)),
    }
}

/// The potential energy of the column spread flat over the tank floor (the lowest it can
/// reach): the energy available to the flow is E0 minus this.
fn potential_floor(p: &DamBreak) -> f64 {
    let area = p.column_width * p.column_height;
    let depth = area / p.tank_width;
    p.fluid.rho0 * area * p.g() * 0.5 * depth
}

fn print_figures(f: &Finished) {
    let fig = figures(f);
    let opt = |v: Option<f64>, unit: &str| v.map_or("n/a".into(), |v| format!("{v:.3} {unit}"));
    println!(
        "  [{}] front at 0.4 s {} (advance {}); height at the right wall at 0.8 s {}",
        f.label,
        opt(fig.front_04, "m"),
        opt(fig.front_04.map(|x| x - f.params.column_width), "m"),
        opt(fig.runup_08, "m")
    );
    println!(
        "  [{}] front vs Martin & Moyce over {} <= T <= {}: max |dZ|/Z = {} at {} points; mass change {:.1e}; particles outside the tank (most at once) {}; energy lost {:.1} % of the available",
        f.label,
        T_WINDOW.0,
        T_WINDOW.1,
        fig.mm_max_rel.map_or("n/a".into(), |v| format!("{:.2} %", 100.0 * v)),
        fig.mm_points,
        fig.mass_rel_change,
        fig.outside_max,
        100.0 * fig.energy_loss
    );
}

const CSV_HEADER: &str = "label,boundary,dx_m,column_width_m,column_height_m,tank_width_m,tank_height_m,gravity,wall_density,diverged,fluid,boundary_particles,steps,t_end_s,wall_s,particle_steps_per_s,front_at_0.4_m,runup_at_0.8_m,mm_max_rel_diff,mm_points,mass_rel_change,outside_max,energy_lost_fraction";

fn csv_row(f: &Finished) -> String {
    let fig = figures(f);
    let kinds = count_kinds(&f.run.world);
    let r = &f.run.record;
    let o = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.5}"));
    format!(
        "{},{:?},{},{},{},{},{},{},{},{},{},{},{},{:.4},{:.3},{:.4e},{},{},{},{},{:.3e},{},{:.4}",
        f.label,
        f.params.walls(),
        f.params.dx(),
        f.params.column_width,
        f.params.column_height,
        f.params.tank_width,
        f.params.tank_height,
        f.params.g(),
        density_name(wall_density(&f.params)),
        r.error
            .as_ref()
            .map_or(String::new(), |e| format!("\"{e}\"").replace(',', ";")),
        kinds[1],
        kinds[4],
        r.steps,
        f.run.clock.time,
        r.wall_s,
        r.particle_steps_per_s(),
        o(fig.front_04),
        o(fig.runup_08),
        o(fig.mm_max_rel),
        fig.mm_points,
        fig.mass_rel_change,
        fig.outside_max,
        fig.energy_loss
    )
    .to_lowercase()
}

fn front_csv(runs: &[Finished]) -> String {
    let mut s = String::from("label,t_s,T,x_front_m,Z,Z_martin_moyce,runup_m\n");
    for r in runs {
        let mm: Vec<(f64, f64)> = {
            let n2 =
                crate::reference::martin_moyce_n2(r.params.column_height / r.params.column_width);
            let mut v: Vec<(f64, f64)> = n2
                .map(crate::reference::martin_moyce_front)
                .unwrap_or_default()
                .iter()
                .map(|m| (m.t, m.z))
                .collect();
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            v
        };
        for row in &r.history {
            let (tt, z) = martin_moyce_variables(&r.params, row.t, row.front);
            let zm = interpolate(&mm, tt).map_or(String::new(), |z| format!("{z:.4}"));
            let _ = writeln!(
                s,
                "{},{:.5},{:.4},{:.5},{:.4},{},{:.5}",
                r.label, row.t, tt, row.front, z, zm, row.runup
            );
        }
    }
    s
}

fn plots(runs: &[Finished], out: &mut Outputs) -> Result<(), Failure> {
    let p0 = &runs[0].params;
    let mut series = Vec::new();
    for r in runs {
        series.push(Series {
            name: r.label.clone(),
            points: r
                .history
                .iter()
                .map(|row| martin_moyce_variables(&r.params, row.t, row.front))
                .collect(),
            style: SeriesStyle::Line,
        });
    }
    // The experiments ran on a longer floor: their points beyond this tank's right wall are
    // left out, and the shallow-water front is drawn until it reaches the wall.
    // Only the series of the column's own aspect ratio n^2 (none if the data have no such).
    let z_wall = p0.tank_width / p0.column_width;
    let data = crate::reference::martin_moyce_n2(p0.column_height / p0.column_width)
        .map(crate::reference::martin_moyce_front)
        .unwrap_or_default();
    let mut names: Vec<&str> = data.iter().map(|x| x.series.as_str()).collect();
    names.dedup();
    for m in names {
        series.push(Series {
            name: format!("Martin & Moyce 1952, {m}"),
            points: data
                .iter()
                .filter(|x| x.series == m && x.z <= z_wall)
                .map(|x| (x.t, x.z))
                .collect(),
            style: SeriesStyle::Markers,
        });
    }
    let t_wall = (p0.tank_width - p0.column_width) / (2.0 * (p0.g() * p0.column_height).sqrt());
    let ritter: Vec<(f64, f64)> = [0.0, t_wall]
        .iter()
        .map(|&t| martin_moyce_variables(p0, t, ritter_front(p0, t)))
        .collect();
    series.push(Series {
        name: "shallow water (Ritter): Z = 1 + 2T".into(),
        points: ritter,
        style: SeriesStyle::Dashed,
    });
    plot::line_chart(
        &out.path("front.png"),
        &Axes {
            title: {
                let n2 = p0.column_height / p0.column_width;
                let t = if (n2 - 2.0).abs() < 1e-6 {
                    "t sqrt(2g/a)".to_string()
                } else if (n2 - 1.0).abs() < 1e-6 {
                    "t sqrt(g/a)".to_string()
                } else {
                    format!("n t sqrt(g/a), n^2 = {n2:.3}")
                };
                format!("Dam break: surge front, Z = x/a against T = {t}")
            },
            x_label: "T, time scaled by sqrt(a / (n^2 g)) (dimensionless)".into(),
            y_label: "Z = x / a, front over the column's width".into(),
            log_x: false,
            log_y: false,
        },
        &series,
    )?;
    let runup: Vec<Series> = runs
        .iter()
        .map(|r| Series {
            name: r.label.clone(),
            points: r.history.iter().map(|row| (row.t, row.runup)).collect(),
            style: SeriesStyle::Line,
        })
        .collect();
    plot::line_chart(
        &out.path("runup.png"),
        &Axes {
            title: format!(
                "Dam break: height at the right wall (highest fluid particle within {} m of it)",
                crate::dam_break::WALL_BAND
            ),
            x_label: "t (s)".into(),
            y_label: "height (m)".into(),
            log_x: false,
            log_y: false,
        },
        &runup,
    )?;
    snapshots(runs, out)
}

/// snapshots.png: one panel per snapshot time and run (a row per run), coloured by pressure,
/// from the frames logged at the snapshot times.
fn snapshots(runs: &[Finished], out: &mut Outputs) -> Result<(), Failure> {
    // (panel title, (x, y, pressure) per particle)
    type Panel = (String, Vec<(f64, f64, f64)>);
    let mut data: Vec<Panel> = Vec::new();
    for r in runs {
        let snaps: Vec<Snapshot> = r.run.result("snapshots").unwrap_or_default();
        for snap in snaps {
            let Some((world, _)) = r.run.frame_at_step(snap.step)? else {
                continue;
            };
            let points = world
                .query::<(&Position, &Pressure, &Fluid)>()
                .iter()
                .map(|(x, p, _)| (x.0.x, x.0.y, p.0))
                .collect();
            data.push((format!("{}: t = {:.2} s", r.label, snap.time), points));
        }
    }
    if data.is_empty() {
        return Ok(());
    }
    let p = &runs[0].params;
    let (w, h) = (p.tank_width, p.tank_height);
    let walls = [
        ((0.0, h), (0.0, 0.0)),
        ((0.0, 0.0), (w, 0.0)),
        ((w, 0.0), (w, h)),
    ];
    let marker = 0.5 * p.dx();
    let panels: Vec<FieldPlot> = data
        .iter()
        .map(|(title, pts)| FieldPlot {
            title: title.clone(),
            points: pts,
            range: Some((0.0, p.fluid.rho0 * p.g() * p.column_height)),
            marker_size: marker,
            diverging: false,
            colorbar_label: "pressure (Pa)".into(),
            lines: &walls,
        })
        .collect();
    plot::field_panels_png(&out.path("snapshots.png"), &panels)?;
    Ok(())
}

/// After a run: figures, front.csv, front.png, runup.png, snapshots.png, dam-break.csv.
pub(super) fn report_run(run: &RunLog<DamBreak>, out: &mut Outputs) -> Result<(), Failure> {
    let f = Finished::new(label_of(run.params()), run);
    print_figures(&f);
    let runs = std::slice::from_ref(&f);
    out.text("front.csv", &front_csv(runs))?;
    out.text("dam-break.csv", &format!("{CSV_HEADER}\n{}\n", csv_row(&f)))?;
    plots(runs, out)
}

/// One run of `--sweep`: its label, settings and scene; `resolution`: part of the resolution
/// study (with the two runs at the scene's dx, first in the list).
type Planned = (String, DamBreak, Scene<DamBreak>, bool);

fn geometric_of(p: &mut DamBreak) -> &mut Geometric {
    p.geometric_mut().expect("a scene with geometric walls")
}

fn dynamic_of(p: &mut DamBreak) -> &mut Dynamic {
    p.dynamic_mut().expect("a scene with dynamic walls")
}

/// The runs of `--sweep`: both treatments as the scene gives them, then where they fail, then
/// the resolution study.
fn study(base: &DamBreak, scene: &Scene<DamBreak>) -> Vec<Planned> {
    let geometric = base.with_walls(Boundary::Geometric);
    let dynamic = base.with_walls(Boundary::Dynamic);
    let mut v: Vec<Planned> = vec![
        ("geometric".into(), geometric.clone(), scene.clone(), true),
        ("dynamic".into(), dynamic.clone(), scene.clone(), true),
    ];
    let mut cr = geometric.clone();
    geometric_of(&mut cr).restitution = 0.5;
    v.push(("geometric CR=0.5".into(), cr, scene.clone(), false));
    // The paper's own recipe: CSPM density and pressure gradient, P = 0 on the free surface,
    // the support cut at every wall, the particles from wall to wall.
    let mut paper = geometric.clone();
    paper.fluid.density = DensityModel::Cspm;
    paper.fluid.pressure_gradient = PressureGradient::Cspm;
    paper.fluid.density_diffusion = 0.0;
    paper.fluid.free_surface = Some(FreeSurfaceSettings {
        threshold: base.fluid.free_surface.map_or(1.5, |f| f.threshold),
        pressure: SurfacePressure::Zero,
    });
    geometric_of(&mut paper).images = false;
    paper.lattice = Lattice::Paper;
    v.push(("paper recipe".into(), paper.clone(), scene.clone(), false));
    let mut paper_images = paper;
    geometric_of(&mut paper_images).images = true;
    paper_images.lattice = Lattice::Centred;
    v.push((
        "paper recipe + images".into(),
        paper_images,
        scene.clone(),
        false,
    ));
    // dt = 5e-4 s is above cfl x bound for the default CFL number; CFL 1 lets it run.
    let mut big = geometric.clone();
    big.fluid.time_step = TimeStep::Fixed { cfl: 1.0 };
    v.push((
        "geometric dt=5e-4".into(),
        big,
        Scene {
            dt: 5e-4,
            frame_every: scene.frame_every / 5,
            stats_every: (scene.stats_every / 5).max(1),
            ..scene.clone()
        },
        false,
    ));
    let mut one = dynamic.clone();
    dynamic_of(&mut one).layers = 1;
    v.push(("dynamic 1 layer".into(), one, scene.clone(), false));
    let mut no_av = geometric.clone();
    no_av.fluid.artificial_viscosity = 0.0;
    v.push(("geometric no AV".into(), no_av, scene.clone(), false));
    let mut no_av = dynamic.clone();
    no_av.fluid.artificial_viscosity = 0.0;
    v.push(("dynamic no AV".into(), no_av, scene.clone(), false));
    // The modified dynamic walls (mDBC): density from the ghost nodes, with and without the
    // walls' viscosity (without it they are free-slip, as the geometric walls).
    let mut mdbc = dynamic.clone();
    dynamic_of(&mut mdbc).density = BoundaryDensityModel::GhostNode;
    v.push(("dynamic mDBC".into(), mdbc.clone(), scene.clone(), false));
    dynamic_of(&mut mdbc).wall_viscosity = 0.0;
    v.push(("dynamic mDBC W=0".into(), mdbc, scene.clone(), false));
    // The resolution study: both treatments at each of `sweep_dx`. The geometric walls' fixed
    // step is divided by the whole number k that keeps its CFL margin (dt / dx no larger than
    // at the scene's dx), and frames and stats every k times as many steps, so that they fall
    // at the same times as the scene's.
    for &dx in &base.sweep_dx {
        // (A spacing the scene already runs is not run twice.)
        if dx == base.dx {
            continue;
        }
        let g = DamBreak {
            dx,
            ..geometric.clone()
        };
        let k = ((base.dx / dx) * (1.0 - 1e-9)).ceil().max(1.0) as u64;
        let finer = Scene {
            dt: scene.dt / k as f64,
            frame_every: scene.frame_every * k,
            stats_every: scene.stats_every * k,
            ..scene.clone()
        };
        v.push((format!("geometric dx={dx}"), g, finer, true));
        let d = DamBreak {
            dx,
            ..dynamic.clone()
        };
        v.push((format!("dynamic dx={dx}"), d, scene.clone(), true));
    }
    v
}

/// `sph run dam-break --sweep`: both treatments, where they fail, the resolution study; a log
/// per run (`run-N.mcap`).
pub(super) fn sweep(scene: &Scene<DamBreak>, study: &Study) -> Result<(), Failure> {
    let mut logs = Vec::new();
    for (i, (label, p, sc, in_study)) in self::study(&scene.case, scene).into_iter().enumerate() {
        let run = match study.run(&sc.with(p), &i.to_string()) {
            Ok(r) => r,
            Err(e) if e.code == 2 => {
                // Refused at the start (a setting that cannot work): reported, the study goes on.
                println!("  [{label}] refused: {}", e.message);
                continue;
            }
            Err(e) => return Err(e),
        };
        if let Some(e) = run.log.diverged() {
            println!("  [{label}] {e}");
        }
        println!(
            "  [{label}] {} steps, wall {:.2} s, log {}",
            run.log.record.steps,
            run.log.record.wall_s,
            run.path.display()
        );
        logs.push((label, run, in_study));
    }
    if logs.is_empty() {
        return Err(Failure::other(
            "no run of the study could start".to_string(),
        ));
    }
    let runs: Vec<Finished> = logs
        .iter()
        .map(|(label, r, _)| Finished::new(label.clone(), &r.log))
        .collect();
    for f in &runs {
        print_figures(f);
    }
    let mut csv = format!("{CSV_HEADER}\n");
    for r in &runs {
        csv.push_str(&csv_row(r));
        csv.push('\n');
    }
    let mut out = study.outputs()?;
    out.text("dam-break.csv", &csv)?;
    out.text("front.csv", &front_csv(&runs))?;
    let points: Vec<ResolutionPoint> = runs
        .iter()
        .zip(&logs)
        .filter(|(r, l)| l.2 && r.run.diverged().is_none())
        .filter_map(|(r, _)| {
            Some(ResolutionPoint {
                boundary: r.params.walls(),
                dx: r.params.dx(),
                front_04: figures(r).front_04?,
                wall_s: r.run.record.wall_s,
                geometry: Geometry::of(&r.params),
                wall_density: wall_density(&r.params),
                source: format!("run `{}`", r.label),
            })
        })
        .collect();
    if !points.is_empty() {
        resolution_charts(&points, &mut out)?;
    }
    // The figures compare the two treatments at the scene's settings (the first two runs, or
    // whichever of them ran); the other runs are in the CSV and the logs.
    let main: Vec<&Finished> = runs
        .iter()
        .filter(|r| r.label == "geometric" || r.label == "dynamic")
        .collect();
    if !main.is_empty() {
        let main: Vec<Finished> = main
            .into_iter()
            .map(|f| Finished::new(f.label.clone(), f.run))
            .collect();
        plots(&main, &mut out)?;
    }
    let names = out.commit()?;
    println!(
        "wrote {}/{}, run-N.mcap",
        study.out.display(),
        names.join(", ")
    );
    Ok(())
}

/// `sph bench dam-break`: the scene's treatment at dx, dx/2, dx/4: 1x, 4x, 16x the particles;
/// dt (and the dynamic treatment's largest step, which it then takes) shrink with dx. Each size
/// runs `steps` steps from the release.
pub(super) fn bench(scene: &Scene<DamBreak>, steps: u64) -> Vec<Scene<DamBreak>> {
    [1usize, 2, 4]
        .into_iter()
        .map(|refine| {
            let mut p = scene.case.clone();
            p.dx /= refine as f64;
            let mut sc = scene.clone();
            sc.dt = scene.dt / refine as f64;
            // The dynamic walls' adaptive step: at most the scene's step at this size, which
            // it then takes.
            if p.walls() == Boundary::Dynamic {
                p.fluid.time_step = TimeStep::Adaptive {
                    cfl: 0.2,
                    dt_max: None,
                };
            }
            sc.case = p;
            sc.t_end = sc.dt * steps as f64;
            sc
        })
        .collect()
}

/// `sph validate`: the built-in dam break at a coarse spacing to 0.4 s: the front against the
/// finest run of the resolution study (docs/validation/dam-break.md: 2.370 m at dx = 1 cm,
/// geometric walls, since their images continue the pressure hydrostatically, 8289bfe; 2.363 m
/// before) and below the shallow-water bound; the mass kept. Measured (`sph validate
/// [--quick]`): 2.289 m at 8 cm (-3.4 %), 2.328 m at 4 cm (-1.8 %), converging on the finest run (2.352 m at 2.86 cm,
/// -0.8 %); tolerances 5 % and 3 %. Martin & Moyce's front is 12-20 % behind every SPH code's
/// (the experiment's gate and friction; the peers' too), so it is not the reference checked
/// here.
pub(super) fn validation(quick: bool, study: &Study) -> Result<Vec<Check>, Failure> {
    let mut base = crate::builtin::<DamBreak>();
    let dx = if quick { 0.08 } else { 0.04 };
    let mut p = base.case.clone();
    p.dx = dx;
    base.t_end = 0.42;
    let run = study
        .run(&base.with(p), &format!("validate-dam-break-{dx}"))?
        .log;
    let f = Finished::new(label_of(run.params()), &run);
    let fig = figures(&f);
    let front = fig.front_04.unwrap_or(f64::NAN);
    let converged = 2.370;
    let ritter = ritter_front(run.params(), 0.4);
    let tol = if quick { 0.05 } else { 0.03 };
    Ok(vec![
        Check {
            case: "dam-break".into(),
            figure: format!("surge front at 0.4 s, dx = {dx} m, geometric walls (m)"),
            reference: format!("{converged} (geometric, dx = 1 cm)"),
            value: front,
            tolerance: format!("within {:.0} %", 100.0 * tol),
            pass: ((front - converged) / converged).abs() <= tol,
        },
        Check {
            case: "dam-break".into(),
            figure: "surge front at 0.4 s below the shallow-water front (m)".into(),
            reference: format!("{ritter:.3} (Ritter 1892, an upper bound)"),
            value: front,
            tolerance: "< reference".into(),
            pass: front < ritter,
        },
        Check {
            case: "dam-break".into(),
            figure: "relative change of the fluid mass".into(),
            reference: "0".into(),
            value: fig.mass_rel_change,
            tolerance: "|value| <= 1e-12".into(),
            pass: fig.mass_rel_change.abs() <= 1e-12,
        },
    ])
}

/// `sph chart dam-break A.csv ...`: the resolution study (convergence.png, convergence.csv,
/// cost.png) from the dam-break.csv files of sweeps.
pub(super) fn chart(csv: &[PathBuf], out: &Path) -> Result<Vec<String>, Failure> {
    let mut points = Vec::new();
    for path in csv {
        points.extend(read_dam_break_csv(path)?);
    }
    let mut outputs = Outputs::new(out, true)?;
    resolution_charts(&points, &mut outputs)?;
    println!("({} points)", points.len());
    outputs.commit()
}

/// Figures reported by the peers at dx = 3 cm, front at 0.4 s (m): drawn beside the
/// resolution study for scale.
const PEER_FRONTS: [(&str, f64); 3] = [
    ("DualSPHysics 5 (DBC), dx = 3 cm", 2.305),
    ("PySPH 1.0b2 WCSPH, dx = 3 cm", 2.32),
    ("SPHysics 2D Case1 (DBC), dx = 3 cm", 2.147),
];

/// One run of the resolution study: its treatment, spacing, front at 0.4 s, wall time, the
/// scene it was a run of, and where it was read from (for messages).
#[derive(Clone, Debug)]
pub struct ResolutionPoint {
    pub boundary: Boundary,
    pub dx: f64,
    pub front_04: f64,
    pub wall_s: f64,
    pub geometry: Geometry,
    /// The dynamic walls' density model (that of the scene for geometric runs).
    pub wall_density: BoundaryDensityModel,
    pub source: String,
}

/// What the references drawn beside a study depend on: the column (width a, height), the tank
/// and gravity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    pub column: (f64, f64),
    pub tank: (f64, f64),
    pub gravity: f64,
}

impl Geometry {
    /// The built-in dam break's (SPHysics' Case1), the one the peers' figures are for.
    pub const BUILT_IN: Geometry = Geometry {
        column: (1.0, 2.0),
        tank: (4.0, 4.0),
        gravity: 9.81,
    };

    pub fn of(p: &DamBreak) -> Geometry {
        Geometry {
            column: (p.column_width, p.column_height),
            tank: (p.tank_width, p.tank_height),
            gravity: p.g(),
        }
    }
}

/// The resolution study's charts: convergence.png (front at 0.4 s against dx, per treatment,
/// with Martin & Moyce and the peers), convergence.csv (the points) and cost.png (wall time
/// against the difference in front advance from the finest geometric run: speed against
/// accuracy). Martin & Moyce's front is drawn for the aspect ratios their data cover, the
/// peers' for the built-in scene only. Every point must be of the same scene (else nothing is written).
/// Returns the files written.
pub fn resolution_charts(
    points: &[ResolutionPoint],
    out: &mut Outputs,
) -> Result<Vec<&'static str>, Failure> {
    let Some(first) = points.first() else {
        return Err(Failure::input(
            "no run of a resolution study (rows `geometric`, `dynamic`, `... dx=...` that reached 0.4 s)".to_string(),
        ));
    };
    let geometry = first.geometry;
    if let Some(p) = points.iter().find(|p| p.geometry != geometry) {
        return Err(Failure::input(format!(
            "{} and {} are runs of different dam breaks ({:?} and {:?}): chart one scene at a time",
            first.source, p.source, geometry, p.geometry
        )));
    }
    let mut dynamic = points.iter().filter(|p| p.boundary == Boundary::Dynamic);
    let wall_density = dynamic.next().map(|p| (p.wall_density, &p.source));
    if let (Some((model, from)), Some(p)) = (
        wall_density,
        dynamic.find(|p| Some(p.wall_density) != wall_density.map(|w| w.0)),
    ) {
        return Err(Failure::input(format!(
            "{from} and {} have dynamic walls of different densities ({model:?} and {:?}): chart one kind at a time",
            p.source, p.wall_density
        )));
    }
    let (column_width, column_height) = geometry.column;
    // (dx, front at 0.4 s, wall time) per treatment, coarse to fine.
    let line = |b: Boundary| -> Vec<(f64, f64, f64)> {
        let mut v: Vec<(f64, f64, f64)> = points
            .iter()
            .filter(|r| r.boundary == b)
            .map(|r| (r.dx, r.front_04, r.wall_s))
            .collect();
        v.sort_by(|a, b| b.0.total_cmp(&a.0));
        v
    };
    let (geo, dyn_) = (line(Boundary::Geometric), line(Boundary::Dynamic));
    let name = |b: Boundary| match (b, wall_density.map(|w| w.0)) {
        (Boundary::Geometric, _) => "geometric walls",
        (Boundary::Dynamic, Some(BoundaryDensityModel::GhostNode)) => {
            "dynamic boundary particles (mDBC)"
        }
        (Boundary::Dynamic, _) => "dynamic boundary particles",
    };
    let mut series: Vec<Series> = [(Boundary::Geometric, &geo), (Boundary::Dynamic, &dyn_)]
        .iter()
        .map(|(b, l)| Series {
            name: name(*b).into(),
            points: l.iter().map(|&(dx, x, _)| (100.0 * dx, x)).collect(),
            style: SeriesStyle::LineMarkers,
        })
        .collect();
    let (lo, hi) = geo
        .iter()
        .chain(&dyn_)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
            (a.min(100.0 * r.0), b.max(100.0 * r.0))
        });
    let n2 = crate::reference::martin_moyce_n2(column_height / column_width);
    let mm_t = 0.4 * (column_height / column_width * geometry.gravity / column_width).sqrt();
    let mm_z = n2.and_then(|n2| crate::reference::martin_moyce_z_for(n2, mm_t));
    if let (Some(z), true) = (mm_z, lo <= hi) {
        series.push(Series {
            name: format!("Martin & Moyce 1952 at T = {mm_t:.2}"),
            points: vec![(lo, z * column_width), (hi, z * column_width)],
            style: SeriesStyle::Dashed,
        });
    }
    let peers = if geometry == Geometry::BUILT_IN {
        &PEER_FRONTS[..]
    } else {
        &[]
    };
    for &(peer, x) in peers {
        series.push(Series {
            name: peer.into(),
            points: vec![(3.0, x)],
            style: SeriesStyle::Markers,
        });
    }
    plot::line_chart(
        &out.path("convergence.png"),
        &Axes {
            title: "Dam break: front at 0.4 s against the particle spacing".into(),
            x_label: "dx (cm)".into(),
            y_label: "front at 0.4 s (m)".into(),
            log_x: false,
            log_y: false,
        },
        &series,
    )?;
    let mut written = vec!["convergence.png"];
    // Speed against accuracy, measured from the finest geometric run (whose own point is left
    // out: its difference is zero by definition); none without a geometric run whose front
    // advanced.
    let reference = geo
        .last()
        .map(|&(dx, x, _)| (dx, x, x - column_width))
        .filter(|r| r.2 > 0.0 && r.2.is_finite());
    let diff = |x: f64| reference.map(|(_, x_ref, adv)| (x - x_ref) / adv);
    let mut csv =
        String::from("boundary,dx_m,front_at_0.4_m,wall_s,advance_diff_from_finest_geometric\n");
    for (b, l) in [("geometric", &geo), ("dynamic", &dyn_)] {
        for &(dx, x, wall) in l.iter() {
            let d = diff(x).map_or(String::new(), |d| format!("{d:.5}"));
            let _ = writeln!(csv, "{b},{dx},{x:.5},{wall:.3},{d}");
        }
    }
    out.text("convergence.csv", &csv)?;
    written.push("convergence.csv");
    let Some((dx_ref, _, _)) = reference else {
        return Ok(written);
    };
    let cost: Vec<Series> = [(Boundary::Geometric, &geo), (Boundary::Dynamic, &dyn_)]
        .iter()
        .map(|(b, l)| Series {
            name: name(*b).into(),
            points: l
                .iter()
                .filter(|r| !(*b == Boundary::Geometric && r.0 == dx_ref))
                .filter_map(|&(_, x, wall)| Some((wall, 100.0 * diff(x)?.abs())))
                .collect(),
            style: SeriesStyle::LineMarkers,
        })
        .collect();
    plot::line_chart(
        &out.path("cost.png"),
        &Axes {
            title: "Dam break: cost against accuracy, front at 0.4 s".into(),
            x_label: "wall time to 1 s (s)".into(),
            y_label: format!("advance, % from geometric at dx = {} cm", 100.0 * dx_ref),
            log_x: true,
            log_y: true,
        },
        &cost,
    )?;
    written.push("cost.png");
    Ok(written)
}

/// The scene-file name of a density model (as `dynamic.density` is written).
pub fn density_name(d: BoundaryDensityModel) -> &'static str {
    match d {
        BoundaryDensityModel::Continuity => "continuity",
        BoundaryDensityModel::GhostNode => "ghost_node",
    }
}

/// A run in words, for legends and the CSV's label column (no commas).
fn label_of(p: &DamBreak) -> String {
    match &p.boundary {
        Treatment::Geometric(g) => format!("geometric walls (restitution {})", g.restitution),
        Treatment::Dynamic(d) => match d.density {
            BoundaryDensityModel::Continuity => format!("dynamic walls ({} rows)", d.layers),
            BoundaryDensityModel::GhostNode => format!("dynamic walls (mDBC; {} rows)", d.layers),
        },
        t => t.describe().replace(',', ";"),
    }
}

/// The dynamic walls' density model (continuity for geometric walls: the column's default).
fn wall_density(p: &DamBreak) -> BoundaryDensityModel {
    match &p.boundary {
        Treatment::Dynamic(d) => d.density,
        _ => BoundaryDensityModel::Continuity,
    }
}

/// The rows of one dam-break.csv (from `sph run dam-break --sweep`) that belong to its
/// resolution study: the two runs at the scene's spacings ("geometric", "dynamic") and those
/// of `sweep_dx` ("geometric dx=...", "dynamic dx=..."), when they reached 0.4 s.
fn read_dam_break_csv(path: &Path) -> Result<Vec<ResolutionPoint>, Failure> {
    let t = Table::read(path)?;
    let col = |name| {
        t.col(
            name,
            "a dam-break.csv written by `sph run dam-break --sweep`",
        )
    };
    let (label, boundary, dx, wall_s, front, diverged) = (
        col("label")?,
        col("boundary")?,
        col("dx_m")?,
        col("wall_s")?,
        col("front_at_0.4_m")?,
        col("diverged")?,
    );
    // Optional: files from before these columns are of the built-in scene, with continuity
    // walls.
    let geometry_cols = [
        "column_width_m",
        "column_height_m",
        "tank_width_m",
        "tank_height_m",
        "gravity",
    ]
    .map(|n| t.names.iter().position(|c| c == n));
    let density = t.names.iter().position(|c| c == "wall_density");
    let mut points = Vec::new();
    for r in &t.rows {
        let l = t.text(r, label)?;
        let in_study = ["geometric", "dynamic"]
            .iter()
            .any(|b| l == *b || l.starts_with(&format!("{b} dx=")));
        if !in_study || !t.text(r, diverged)?.is_empty() || t.text(r, front)?.is_empty() {
            continue;
        }
        let boundary = match t.text(r, boundary)? {
            "geometric" => Boundary::Geometric,
            "dynamic" => Boundary::Dynamic,
            other => {
                return Err(Failure::input(format!(
                    "{}:{}: field `boundary`: `{other}` is not geometric or dynamic",
                    path.display(),
                    r.0
                )))
            }
        };
        let mut geometry = Geometry::BUILT_IN;
        for (c, v) in [
            (geometry_cols[0], &mut geometry.column.0),
            (geometry_cols[1], &mut geometry.column.1),
            (geometry_cols[2], &mut geometry.tank.0),
            (geometry_cols[3], &mut geometry.tank.1),
            (geometry_cols[4], &mut geometry.gravity),
        ] {
            if let Some(c) = c {
                *v = t.num(r, c)?;
            }
        }
        let wall_density = match density.map(|c| t.text(r, c)).transpose()? {
            None | Some("continuity") => BoundaryDensityModel::Continuity,
            Some("ghost_node") => BoundaryDensityModel::GhostNode,
            Some(other) => {
                return Err(Failure::input(format!(
                    "{}:{}: field `wall_density`: `{other}` is not continuity or ghost_node",
                    path.display(),
                    r.0
                )))
            }
        };
        points.push(ResolutionPoint {
            boundary,
            dx: t.num(r, dx)?,
            front_04: t.num(r, front)?,
            wall_s: t.num(r, wall_s)?,
            geometry,
            wall_density,
            source: format!("{}:{}", path.display(), r.0),
        });
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn builtin() -> (Scene<DamBreak>, DamBreak) {
        let scene = crate::builtin::<DamBreak>();
        let p = scene.case.clone();
        (scene, p)
    }

    /// The resolution study runs both treatments at every `sweep_dx`; the geometric walls'
    /// fixed step shrinks at least as the spacing does (the CFL margin of the scene's run is
    /// kept) by a whole factor, so that frames and stats fall at the scene's times.
    #[test]
    fn resolution_runs_keep_the_cfl_margin_and_the_output_times() {
        let (scene, mut p) = builtin();
        p.sweep_dx = vec![0.02, 0.0143, 0.01, p.dx];
        let plan = study(&p, &scene);
        let res: Vec<&Planned> = plan.iter().filter(|r| r.3).collect();
        // The scene's two runs, then each spacing with both treatments, less the scene's own
        // spacing (already the first two runs).
        assert_eq!(res.len(), 2 + 2 * 3);
        assert_eq!(
            (res[0].0.as_str(), res[1].0.as_str()),
            ("geometric", "dynamic")
        );
        for (label, q, sc, _) in &res[2..] {
            assert_eq!(
                q.walls() == Boundary::Geometric,
                label.starts_with("geometric")
            );
            assert!(p.sweep_dx.contains(&q.dx()), "{label}");
            if q.walls() == Boundary::Geometric {
                let k = scene.dt / sc.dt;
                assert_eq!(k, k.round(), "{label}: a whole refinement of dt");
                assert!(sc.dt / q.dx() <= scene.dt / p.dx * (1.0 + 1e-12), "{label}");
                assert_eq!(
                    sc.frame_every as f64 * sc.dt,
                    scene.frame_every as f64 * scene.dt
                );
                assert_eq!(
                    sc.stats_every as f64 * sc.dt,
                    scene.stats_every as f64 * scene.dt
                );
            } else {
                assert_eq!((sc.dt, sc.frame_every), (scene.dt, scene.frame_every));
            }
        }
    }
}
