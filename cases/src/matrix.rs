//! The treatment x case matrix: every boundary treatment on every fluid case at two or three
//! resolutions, with the absolute pressure formulation (the modified pressure is exact at rest
//! by construction) and, for the fluid cases other than the cavity, one integrator for all (the
//! symplectic scheme at 0.2 of the stability bound), so that rows differ by their walls only;
//! the two cases at rest alike damped (artificial viscosity 0.1, delta-SPH 0.1).
//! A treatment a case cannot build is a row with outcome `n/a` and the case's reason.
//!
//! Figures, per case: still water and the sloped tank, the RMS pressure error over rho0 g H at
//! the end (and the largest drift over dx); the cavity, the largest centreline deviation from
//! Ghia et al. over U; the dam break, the front at 0.4 s less the finest geometric run's.

use crate::case::{Case, Scene};
use crate::cavity::{with_treatment, Cavity};
use crate::dam_break::DamBreak;
use crate::failure::Failure;
use crate::fluid_scene::FluidScene;
use crate::plot;
use crate::runner::{run_recorded, Quiet, RunOutcome};
use crate::settings::{IntegratorChoice, TimeStep};
use crate::still_water::StillWater;
use crate::treatment::{
    Dynamic, Geometric, GhostValues, LennardJonesWall, Repulsive, RepulsiveLaw, Treatment,
    VirtualTypeI, VirtualTypeII,
};
use sph_engine::log::LogReader;
use sph_engine::prelude::*;
use sph_systems::boundary::dynamic_boundary::BoundaryDensityModel;
use sph_systems::fluid::{FluidParams, Integrator, PressureModel};
use std::path::{Path, PathBuf};

/// The cases of the matrix, in its order.
pub const CASES: [&str; 4] = ["still-water", "cavity", "dam-break", "sloped-tank"];

/// The sloped tank's scene (cases/examples/sloped-tank.ron), built in so the matrix runs from
/// anywhere.
const SLOPED_TANK: &str = include_str!("../examples/sloped-tank.ron");

/// Every treatment of the matrix, by its label.
pub fn treatments() -> Vec<Treatment> {
    vec![
        Treatment::Geometric(Geometric::default()),
        Treatment::Dynamic(Dynamic::default()),
        Treatment::Dynamic(Dynamic {
            density: BoundaryDensityModel::GhostNode,
            ..Dynamic::default()
        }),
        Treatment::VirtualTypeI(VirtualTypeI {
            lennard_jones: Some(LennardJonesWall {
                r0_dx: 0.5,
                strength: None,
            }),
            ..VirtualTypeI::default()
        }),
        Treatment::VirtualTypeII(VirtualTypeII {
            values: GhostValues::Mirrored,
            ..VirtualTypeII::default()
        }),
        Treatment::Repulsive(Repulsive::default()),
        Treatment::Repulsive(Repulsive {
            law: RepulsiveLaw::MonaghanKos,
            ..Repulsive::default()
        }),
    ]
}

/// What to run.
#[derive(Clone, Debug)]
pub struct MatrixOptions {
    pub cases: Vec<String>,
    /// Treatment labels ([`Treatment::label`]); empty: all.
    pub treatments: Vec<String>,
    /// Resolutions per case (at most those the case lists: 2 quick, 3 full).
    pub levels: usize,
    pub quick: bool,
    pub out: PathBuf,
}

/// One run of the matrix (a row of matrix.csv).
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub case: String,
    pub treatment: String,
    pub dx: f64,
    pub particles: usize,
    pub steps: u64,
    pub wall_s: f64,
    pub particle_steps_per_s: f64,
    pub metric: String,
    pub value: Option<f64>,
    /// The largest drift of a fluid particle from where it started / dx (the cases at rest).
    pub drift_dx: Option<f64>,
    /// The cases at rest: the median of the figure over the logged frames of the last second
    /// (the end's value is one sample of a tank still ringing acoustically: in the sloped tank
    /// at 1.4 cm under dynamic walls, 0.9 % to 6.5 % of rho0 g H from frame to frame).
    pub value_median_last_s: Option<f64>,
    /// `ran`, `leaked`, `diverged` or `n/a`.
    pub outcome: String,
    pub reason: String,
    pub leaks: Option<usize>,
    pub stable_dt_ratio: Option<f64>,
}

/// The resolutions (the case's own resolution parameter) and end time of a case.
fn plan(case: &str, quick: bool) -> (Vec<f64>, f64) {
    match (case, quick) {
        ("still-water", true) => (vec![20.0, 30.0], 1.0),
        ("still-water", false) => (vec![20.0, 30.0, 45.0], 2.0),
        ("cavity", true) => (vec![20.0, 30.0], 2.0),
        ("cavity", false) => (vec![20.0, 30.0, 40.0], 2.0),
        ("dam-break", true) => (vec![0.08, 0.057], 0.5),
        ("dam-break", false) => (vec![0.057, 0.04, 0.0286], 0.5),
        ("sloped-tank", true) => (vec![0.04, 0.03], 1.0),
        // The sloped tank converges slowly (its lattice is clipped along the slope and the
        // bump): a finer third level than the other cases.
        ("sloped-tank", false) => (vec![0.03, 0.02, 0.014], 2.0),
        (_, _) => (vec![0.04, 0.03, 0.02], 2.0),
    }
}

/// The metric's name in matrix.csv.
fn metric_of(case: &str) -> &'static str {
    match case {
        "still-water" | "sloped-tank" => "p_rms_over_rho_g_h",
        "cavity" => "ghia_max_dev_over_u",
        // As run; [`relative_fronts`] makes it a difference once the finest geometric run is in.
        _ => "front_0.4s_m",
    }
}

/// One integrator and the absolute pressure for the fluid cases, as the module says.
fn common_fluid(f: &mut crate::settings::FluidSettings, same_integrator: bool) {
    f.pressure = PressureModel::Absolute;
    if same_integrator {
        f.integrator = IntegratorChoice::from(Integrator::Symplectic);
        f.time_step = TimeStep::Adaptive {
            cfl: MATRIX_CFL,
            dt_max: None,
        };
    }
}

/// A scene of `case` with `t` at resolution `level`, or why it cannot be built.
enum Built {
    Scene(Box<dyn crate::registry::AnyScene>, f64),
    Refused(String),
}

fn refused<C: Case>(scene: &Scene<C>) -> Option<String> {
    scene
        .case
        .validate()
        .err()
        .map(|(field, why)| format!("{field}: {why}"))
}

/// `step`: a fixed step, not checked against the bound (the stability study), instead of the
/// matrix's adaptive one (still water, the dam break and the sloped tank).
fn build(
    case: &str,
    t: &Treatment,
    level: f64,
    t_end: f64,
    step: Option<f64>,
) -> Result<Built, Failure> {
    fn fixed(dt: &mut f64, f: &mut crate::settings::FluidSettings, step: Option<f64>) {
        if let Some(s) = step {
            *dt = s;
            f.time_step = TimeStep::Unchecked;
        }
    }
    fn boxed<C: Case>(mut s: Scene<C>, t_end: f64, dx: f64) -> Built {
        s.t_end = t_end;
        match refused(&s) {
            Some(why) => Built::Refused(why),
            None => Built::Scene(Box::new(s), dx),
        }
    }
    Ok(match case {
        "still-water" => {
            let mut s = crate::builtin::<StillWater>();
            let side = s.case.nx as f64 * s.case.dx;
            let n = level as usize;
            (s.case.nx, s.case.ny, s.case.dx) = (n, n, side / n as f64);
            s.case.boundary = t.clone();
            common_fluid(&mut s.case.fluid, true);
            // The sloped tank's damping (artificial viscosity 0.1, delta-SPH 0.1): the paper's
            // tank has none, which its type II ghosts hold at rest, but under it the other walls
            // stir the water (measured at 20 x 20 over 2 s: dynamic 10.9 % RMS, mDBC 307 %;
            // with the damping 0.80 % and 0.09 %, the mirrored ghosts 0.07 % either way).
            s.case.fluid.artificial_viscosity = 0.1;
            s.case.fluid.density_diffusion = 0.1;
            fixed(&mut s.dt, &mut s.case.fluid, step);
            let dx = s.case.dx;
            boxed(s, t_end, dx)
        }
        "cavity" => {
            let mut s = crate::builtin::<Cavity>();
            s.case.n = level as usize;
            s.case.boundary = t.clone();
            // Each kind of wall with the fluid settings the cavity runs it with (the sweep's
            // and the tests'): no-slip ghosts need summation density and h = 1.5 dx, under
            // the paper's continuity density they diverge within 150 steps at 20 x 20.
            if let Some(kind) = s.case.walls_checked() {
                let builtin = crate::builtin::<Cavity>().case;
                s.case.fluid = with_treatment(&builtin, kind).fluid;
            }
            let dx = s.case.side / s.case.n as f64;
            boxed(s, t_end, dx)
        }
        "dam-break" => {
            let mut s = crate::builtin::<DamBreak>();
            s.case.dx = level;
            s.case.boundary = t.clone();
            common_fluid(&mut s.case.fluid, true);
            fixed(&mut s.dt, &mut s.case.fluid, step);
            boxed(s, t_end, level)
        }
        "sloped-tank" => {
            let mut s = Scene::<FluidScene>::from_ron("sloped-tank.ron", SLOPED_TANK)
                .map_err(|e| Failure::other(format!("the built-in sloped tank: {e}")))?;
            s.case.dx = level;
            s.case.boundary = t.clone();
            common_fluid(&mut s.case.fluid, true);
            // The scene's damped start, over the first half of the run (the quick matrix's
            // second included): the figures are the undamped second half's.
            if let Some(settling) = s.case.fluid.settling.as_mut() {
                settling.until = 0.5 * t_end;
            }
            fixed(&mut s.dt, &mut s.case.fluid, step);
            boxed(s, t_end, level)
        }
        other => {
            return Err(Failure::input(format!(
                "--cases: no case `{other}` in the matrix (it has {})",
                CASES.join(", ")
            )))
        }
    })
}

/// RMS of the pressure's difference from rho0 g (H - y) over the fluid below its top row,
/// over rho0 g H, and the largest drift from the start over dx.
fn at_rest_figures(world: &World, rho0: f64, g: f64, top: f64, dx: f64) -> (f64, f64) {
    let (mut sum, mut n, mut drift) = (0.0, 0usize, 0.0f64);
    for (x, p, o, _) in world
        .query::<(&Position, &Pressure, &Origin, &Fluid)>()
        .iter()
    {
        drift = drift.max((x.0 - o.0).length());
        // The top row's pressure is set by the surface's truncated support: left out.
        if x.0.y < top - dx {
            let e = (p.0 - rho0 * g * (top - x.0.y)) / (rho0 * g * top);
            sum += e * e;
            n += 1;
        }
    }
    ((sum / n.max(1) as f64).sqrt(), drift / dx)
}

/// The last value of a stats key in the log, and its value at the stats record nearest `time`.
fn stat(log: &LogReader, key: &str, time: Option<f64>) -> Option<f64> {
    let mut values = log.stats().iter().filter_map(|s| {
        let v = s.get(key)?.as_f64()?;
        Some((s.get("time")?.as_f64()?, v))
    });
    match time {
        None => values.next_back().map(|(_, v)| v),
        Some(t) => values
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .map(|(_, v)| v),
    }
}

/// Run one cell; the figures of the run.
fn run_cell(
    case: &str,
    t: &Treatment,
    level: f64,
    t_end: f64,
    logs: &Path,
) -> Result<Row, Failure> {
    let mut row = Row {
        case: case.into(),
        treatment: t.label(),
        dx: f64::NAN,
        particles: 0,
        steps: 0,
        wall_s: 0.0,
        particle_steps_per_s: 0.0,
        metric: metric_of(case).into(),
        value: None,
        drift_dx: None,
        value_median_last_s: None,
        outcome: "n/a".into(),
        reason: String::new(),
        leaks: None,
        stable_dt_ratio: None,
    };
    let (scene, dx) = match build(case, t, level, t_end, None)? {
        Built::Refused(why) => {
            row.reason = why;
            return Ok(row);
        }
        Built::Scene(s, dx) => (s, dx),
    };
    row.dx = dx;
    let path = logs.join(format!("{}.mcap", file_name(case, t, level)));
    let outcome: RunOutcome = match run_recorded(scene.as_ref(), &path, false, &Quiet) {
        Ok(o) => o,
        // Refused at its start (a step above the bound, a missing requirement).
        Err(f) if f.code == 2 => {
            row.reason = f.message;
            return Ok(row);
        }
        Err(f) => return Err(f),
    };
    let r = &outcome.record;
    row.particles = r.active;
    row.steps = r.steps;
    row.wall_s = r.wall_s;
    row.particle_steps_per_s = r.particle_steps_per_s();
    let log = LogReader::open(&path)?;
    let leaks = match case {
        "cavity" => stat(&log, "leaked_max", None),
        "sloped-tank" => stat(&log, "crossed_max", None),
        "dam-break" => stat(&log, "outside_max", None),
        _ => None,
    };
    row.leaks = leaks.map(|v| v as usize);
    let world = &outcome.sim.world;
    match case {
        "still-water" | "sloped-tank" => {
            let fluid = outcome.sim.resources.expect::<FluidParams>();
            let top = match case {
                "still-water" => level * dx,
                _ => 0.5,
            };
            let (rho0, g) = (fluid.rho0, fluid.gravity.length());
            let (rms, drift) = at_rest_figures(world, rho0, g, top, dx);
            row.value = Some(rms);
            row.drift_dx = Some(drift);
            let end = outcome.sim.clock().time;
            let mut late = Vec::new();
            for (k, f) in log.frames().iter().enumerate() {
                if f.time >= end - 1.0 {
                    let (w, _) = log.load_world(outcome.sim.registry(), k)?;
                    late.push(at_rest_figures(&w, rho0, g, top, dx).0);
                }
            }
            late.sort_by(f64::total_cmp);
            row.value_median_last_s = late.get(late.len() / 2).copied();
        }
        "cavity" => {
            let u = stat(&log, "ghia_u_max_dev", None);
            let v = stat(&log, "ghia_v_max_dev", None);
            row.value = u.zip(v).map(|(u, v)| u.max(v));
        }
        _ => row.value = stat(&log, "front", Some(0.4)),
    }
    row.outcome = if let Some(e) = &outcome.error {
        row.reason = e.to_string();
        "diverged".into()
    } else if row.leaks.is_some_and(|n| n > 0) {
        row.reason = format!(
            "{} fluid particles beyond the walls at most",
            row.leaks.unwrap_or(0)
        );
        "leaked".into()
    } else {
        "ran".into()
    };
    Ok(row)
}

/// A run's log file name (without extension): case, treatment and level, in characters any
/// file system takes.
fn file_name(case: &str, t: &Treatment, level: f64) -> String {
    format!("{case}-{}-{level}", t.label())
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The CFL factor of the matrix's runs: the stability study's ratios are multiples of it times
/// the bound at t = 0.
const MATRIX_CFL: f64 = 0.2;

/// How many runs the stability study makes per treatment and case.
const STABILITY_RUNS: usize = 5;

/// Where each method fails (the full matrix, still water for 1 s and the dam break to 0.5 s,
/// at the coarsest level): the largest fixed step that runs without the divergence checks
/// firing, as a multiple of 0.2 x the stability bound at t = 0, with the refusal of a step
/// above the bound switched off. Doubling from 1 until a step fails (up to 32), then
/// bisection between the largest that held and the smallest that failed, five runs in all.
/// None where even the smallest step tried failed or the scene cannot be built.
fn stable_step(case: &str, t: &Treatment, level: f64, logs: &Path) -> Result<Option<f64>, Failure> {
    let t_end = if case == "still-water" { 1.0 } else { 0.5 };
    let Built::Scene(scene, _) = build(case, t, level, t_end, None)? else {
        return Ok(None);
    };
    let mut sim = scene.build()?;
    if sim.start().is_err() {
        return Ok(None);
    }
    let Some(bound) = sim
        .resources
        .get::<sph_systems::fluid::timestep::StartBound>()
        .map(|b| b.0)
    else {
        return Ok(None);
    };
    let dir = logs.join("stability");
    std::fs::create_dir_all(&dir).map_err(|e| Failure::other(format!("{}: {e}", dir.display())))?;
    let holds = |ratio: f64| -> Result<bool, Failure> {
        let step = Some(ratio * MATRIX_CFL * bound);
        let Built::Scene(scene, _) = build(case, t, level, t_end, step)? else {
            return Ok(false);
        };
        let path = dir.join(format!("{}-dt{ratio:.4}.mcap", file_name(case, t, level)));
        match run_recorded(scene.as_ref(), &path, false, &Quiet) {
            Ok(o) => Ok(o.error.is_none()),
            Err(f) if f.code == 2 => Ok(false),
            Err(f) => Err(f),
        }
    };
    largest_holding(STABILITY_RUNS, holds)
}

/// The search of [`stable_step`]: from 1, doubling while `holds` (up to 32), halving while
/// not, then the geometric mean of the largest ratio that held and the smallest that failed;
/// `runs` calls in all (fewer where 32 holds). The largest ratio that held.
fn largest_holding(
    runs: usize,
    mut holds: impl FnMut(f64) -> Result<bool, Failure>,
) -> Result<Option<f64>, Failure> {
    let (mut held, mut failed): (Option<f64>, Option<f64>) = (None, None);
    let mut ratio = 1.0;
    for _ in 0..runs {
        if holds(ratio)? {
            held = Some(ratio);
        } else {
            failed = Some(ratio);
        }
        ratio = match (held, failed) {
            (Some(h), Some(f)) => (h * f).sqrt(),
            (Some(h), None) if h >= 32.0 => break,
            (Some(h), None) => 2.0 * h,
            (None, Some(f)) => 0.5 * f,
            (None, None) => unreachable!("a run either held or failed"),
        };
    }
    Ok(held)
}

/// Run the matrix: every chosen treatment on every chosen case, coarse to fine; writes the logs
/// into `out/runs/` and returns the rows (the dam break's front as a difference from its finest
/// geometric run).
pub fn run(opts: &MatrixOptions, on_row: &dyn Fn(&Row)) -> Result<Vec<Row>, Failure> {
    let all = treatments();
    for name in &opts.treatments {
        if !all.iter().any(|t| &t.label() == name) {
            let known: Vec<String> = all.iter().map(|t| t.label()).collect();
            return Err(Failure::input(format!(
                "--treatments: no treatment `{name}` (the matrix has {})",
                known.join(", ")
            )));
        }
    }
    let chosen: Vec<&Treatment> = all
        .iter()
        .filter(|t| opts.treatments.is_empty() || opts.treatments.contains(&t.label()))
        .collect();
    let logs = opts.out.join("runs");
    std::fs::create_dir_all(&logs)
        .map_err(|e| Failure::other(format!("{}: {e}", logs.display())))?;
    let mut rows = Vec::new();
    for case in &opts.cases {
        let (levels, t_end) = plan(case, opts.quick);
        let levels = &levels[..opts.levels.clamp(1, levels.len())];
        let first = rows.len();
        for t in &chosen {
            for &level in levels {
                let row = run_cell(case, t, level, t_end, &logs)?;
                on_row(&row);
                let refused = row.outcome == "n/a";
                rows.push(row);
                if refused {
                    break; // one row says why; the finer levels would say the same
                }
            }
        }
        if case == "dam-break" {
            relative_fronts(&mut rows[first..]);
        }
        if !opts.quick && (case == "still-water" || case == "dam-break") {
            for t in &chosen {
                let label = t.label();
                let Some(k) = (first..rows.len())
                    .find(|&k| rows[k].treatment == label && rows[k].outcome != "n/a")
                else {
                    continue;
                };
                rows[k].stable_dt_ratio = stable_step(case, t, levels[0], &logs)?;
                on_row(&rows[k]);
            }
        }
    }
    Ok(rows)
}

/// The dam break's fronts as differences from the finest geometric run's (left as they are,
/// with the metric renamed, where there is none).
fn relative_fronts(rows: &mut [Row]) {
    let reference = rows
        .iter()
        .filter(|r| r.treatment == "geometric" && r.outcome == "ran" && r.value.is_some())
        .min_by(|a, b| a.dx.total_cmp(&b.dx))
        .and_then(|r| r.value);
    if let Some(f0) = reference {
        for r in rows.iter_mut() {
            r.value = r.value.map(|v| v - f0);
            r.metric = "front_0.4s_minus_finest_geometric_m".into();
        }
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(|v| format!("{v}")).unwrap_or_default()
}

/// matrix.csv: one row per run.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "case,treatment,dx,particles,steps,wall_s,particle_steps_per_s,metric,value,drift_dx,value_median_last_s,outcome,reason,leaks,stable_dt_ratio\n",
    );
    for r in rows {
        let dx = if r.dx.is_finite() {
            format!("{}", r.dx)
        } else {
            String::new()
        };
        s.push_str(&format!(
            "{},{},{dx},{},{},{:.3},{:.4e},{},{},{},{},{},\"{}\",{},{}\n",
            r.case,
            r.treatment,
            r.particles,
            r.steps,
            r.wall_s,
            r.particle_steps_per_s,
            r.metric,
            opt(r.value),
            opt(r.drift_dx),
            opt(r.value_median_last_s),
            r.outcome,
            r.reason.replace('"', "'"),
            r.leaks.map(|n| n.to_string()).unwrap_or_default(),
            opt(r.stable_dt_ratio),
        ));
    }
    s
}

/// matrix.png: a panel per case, |figure| against wall time, a line per treatment across its
/// resolutions; stability.png: the case x treatment grid of outcomes.
pub fn charts(
    rows: &[Row],
    cases: &[String],
    matrix_png: &Path,
    stability_png: &Path,
) -> Result<(), Failure> {
    let panels: Vec<(plot::Axes, Vec<plot::Series>)> = cases
        .iter()
        .map(|case| {
            let mine: Vec<&Row> = rows.iter().filter(|r| &r.case == case).collect();
            let mut labels: Vec<&str> = mine.iter().map(|r| r.treatment.as_str()).collect();
            labels.dedup();
            let series = labels
                .iter()
                .filter_map(|l| {
                    let points: Vec<(f64, f64)> = mine
                        .iter()
                        .filter(|r| r.treatment == *l && r.outcome != "n/a")
                        .filter_map(|r| r.value.map(|v| (r.wall_s, v.abs())))
                        .collect();
                    let diverged = mine
                        .iter()
                        .any(|r| r.treatment == *l && r.outcome == "diverged");
                    (!points.is_empty()).then(|| plot::Series {
                        name: if diverged {
                            format!("{l} (diverged)")
                        } else {
                            l.to_string()
                        },
                        points,
                        style: plot::SeriesStyle::LineMarkers,
                    })
                })
                .collect();
            let metric = mine.first().map_or("", |r| r.metric.as_str());
            (
                plot::Axes {
                    title: format!("{case}: accuracy against cost"),
                    x_label: "wall time (s)".into(),
                    y_label: format!("|{metric}|"),
                    log_x: true,
                    log_y: true,
                },
                series,
            )
        })
        .collect();
    plot::line_chart_panels(matrix_png, &panels)
        .map_err(|e| Failure::other(format!("matrix.png: {e}")))?;
    let mut labels: Vec<String> = Vec::new();
    for r in rows {
        if !labels.contains(&r.treatment) {
            labels.push(r.treatment.clone());
        }
    }
    let cells: Vec<Vec<(String, String)>> = labels
        .iter()
        .map(|l| {
            cases
                .iter()
                .map(|c| {
                    let mine: Vec<&Row> = rows
                        .iter()
                        .filter(|r| &r.case == c && &r.treatment == l)
                        .collect();
                    // The worst outcome over the resolutions, and the largest stable step.
                    let rank = |o: &str| {
                        ["ran", "leaked", "diverged", "n/a"]
                            .iter()
                            .position(|x| *x == o)
                    };
                    let worst = mine
                        .iter()
                        .max_by_key(|r| rank(&r.outcome))
                        .map_or("n/a".to_string(), |r| r.outcome.clone());
                    let dt = mine
                        .iter()
                        .filter_map(|r| r.stable_dt_ratio)
                        .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.min(v))));
                    let note = dt
                        .map(|d| format!("dt <= {d:.2} x bound"))
                        .unwrap_or_default();
                    (worst, note)
                })
                .collect()
        })
        .collect();
    plot::outcome_grid(
        stability_png,
        "Outcome of each treatment on each case (worst over the resolutions)",
        cases,
        &labels,
        &cells,
    )
    .map_err(|e| Failure::other(format!("stability.png: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The search brackets a threshold from either side: the ratio it returns held, and the
    /// next one tried (a factor sqrt(2) to 2 above it) failed.
    #[test]
    fn the_stability_search_brackets_the_threshold() {
        for (threshold, expected) in [
            (3.1, Some(2.0f64.powf(1.5))),
            (0.3, Some(0.5f64.powf(1.75))),
        ] {
            let mut tried = Vec::new();
            let found = largest_holding(5, |r| {
                tried.push(r);
                Ok(r <= threshold)
            })
            .unwrap();
            assert_eq!(tried.len(), 5);
            let (got, want) = (found.unwrap(), expected.unwrap());
            assert!((got - want).abs() < 1e-12 && got <= threshold, "{tried:?}");
        }
        // Stable at every step tried: it stops at 32; unstable at all: none.
        let mut n = 0;
        let found = largest_holding(8, |_| {
            n += 1;
            Ok(true)
        });
        assert_eq!((found.unwrap(), n), (Some(32.0), 6));
        assert_eq!(largest_holding(5, |_| Ok(false)).unwrap(), None);
    }

    /// The study's fixed step is not refused above the bound, where the same step checked
    /// against it is: still water at 20 x 20 at 1.2 times its bound at t = 0 (six times the
    /// matrix's 0.2), for 10 steps.
    #[test]
    fn an_unchecked_step_above_the_bound_is_not_refused() {
        let t = Treatment::Dynamic(Dynamic::default());
        let Built::Scene(scene, _) = build("still-water", &t, 20.0, 0.01, None).unwrap() else {
            panic!("still water takes dynamic walls")
        };
        let mut sim = scene.build().unwrap();
        sim.start().unwrap();
        let bound = sim
            .resources
            .get::<sph_systems::fluid::timestep::StartBound>()
            .unwrap()
            .0;
        let step = 6.0 * MATRIX_CFL * bound;
        let Built::Scene(scene, _) = build("still-water", &t, 20.0, 0.01, Some(step)).unwrap()
        else {
            panic!("still water takes dynamic walls")
        };
        let mut sim = scene.build().unwrap();
        sim.start().unwrap();
        for _ in 0..10 {
            sim.step().unwrap();
        }
        assert_eq!(sim.clock().dt, step);
        // Checked, the same step is refused at the start.
        let mut s = crate::builtin::<StillWater>();
        let side = s.case.nx as f64 * s.case.dx;
        (s.case.nx, s.case.ny, s.case.dx) = (20, 20, side / 20.0);
        s.case.boundary = t.clone();
        common_fluid(&mut s.case.fluid, true);
        s.case.fluid.time_step = TimeStep::Fixed { cfl: MATRIX_CFL };
        let mut sim = crate::still_water::build(&s.case, step, 100).unwrap();
        assert!(sim.start().is_err(), "a step above the bound is refused");
    }
}
