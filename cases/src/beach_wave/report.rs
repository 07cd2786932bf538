//! Outputs of the beach-wave case, from its log: beach-wave.csv (per gauge: x, still-water
//! depth, wave height, incident height, linear-shoaling height), envelope.png (the wave height
//! along the flume against linear shoaling), gauges.png (the water level against time),
//! surface.png (the particles at the snapshot time with the still-water line, as the paper's
//! Fig. 11), and the figures: incident and reflected heights (Goda & Suzuki), the breaking
//! point beside McCowan's and Weggel's breaker indices, the run-up.

use super::BeachWave;
use crate::case::{Case, Check};
use crate::failure::Failure;
use crate::fluid_scene::gauge_key;
use crate::plot::{self, Axes, FieldPlot, Series, SeriesStyle};
use crate::report::{Outputs, RunLog};
use crate::study::Study;
use crate::waves;
use sph_engine::prelude::*;
use std::fmt::Write as _;

/// McCowan's (1894) solitary-wave breaker index H_b / h_b.
const MCCOWAN: f64 = 0.78;

/// One gauge's figures.
#[derive(Clone, Copy, Debug)]
pub(super) struct GaugeFigures {
    pub x: f64,
    pub depth: f64,
    /// Mean crest-to-trough height per period over the window, m.
    pub height: f64,
    /// The incident height from this gauge and the one `PAIR` m on (Goda & Suzuki), m.
    pub incident: Option<f64>,
    pub reflected: Option<f64>,
    /// Linear shoaling of the incident height on the flat bed, m.
    pub shoaling: f64,
}

/// Gauge pairs for Goda & Suzuki are this far apart, m (0.11 wavelengths on the flat bed).
const PAIR: f64 = 0.2;

/// The water level's change at gauge i against time.
fn elevation(run: &RunLog<BeachWave>, i: usize) -> Vec<(f64, f64)> {
    let s = run.series(&gauge_key(i));
    let start = s.first().map_or(0.0, |p| p.1);
    s.into_iter().map(|(t, d)| (t, d - start)).collect()
}

/// The mean over the periods in `window` of the level's range in each period.
fn mean_height(eta: &[(f64, f64)], period: f64, window: (f64, f64)) -> f64 {
    let (first, last) = (window.0.ceil() as usize, window.1.floor() as usize);
    let mut heights = Vec::new();
    for k in first..last {
        let (t0, t1) = (k as f64 * period, (k + 1) as f64 * period);
        let inside = eta.iter().filter(|(t, _)| *t >= t0 && *t < t1).map(|p| p.1);
        let (lo, hi) = inside.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), e| {
            (lo.min(e), hi.max(e))
        });
        if hi >= lo {
            heights.push(hi - lo);
        }
    }
    if heights.is_empty() {
        f64::NAN
    } else {
        heights.iter().sum::<f64>() / heights.len() as f64
    }
}

pub(super) fn gauge_figures(run: &RunLog<BeachWave>) -> Vec<GaugeFigures> {
    let p = run.params();
    let g = p.g();
    let xs = p.gauges();
    let (t0, t1) = (p.periods.0 * p.period, p.periods.1 * p.period);
    let series: Vec<Vec<(f64, f64)>> = (0..xs.len()).map(|i| elevation(run, i)).collect();
    let windowed = |i: usize| -> Vec<(f64, f64)> {
        series[i]
            .iter()
            .copied()
            .filter(|(t, _)| *t >= t0 && *t <= t1)
            .collect()
    };
    let pair = |i: usize| -> Option<(f64, f64)> {
        let j = xs
            .iter()
            .position(|&x| (x - xs[i] - PAIR).abs() < 0.25 * p.gauge_spacing)?;
        let (w1, w2) = (windowed(i), windowed(j));
        if w1.len() < 8 || w2.len() < 8 {
            return None;
        }
        // The wavenumber at the pair's mean depth (exact on the flat bed).
        let depth = p.depth_at(0.5 * (xs[i] + xs[j]));
        if depth <= 0.0 {
            return None;
        }
        let k = waves::wavenumber(p.period, depth, g);
        waves::goda_suzuki(
            waves::fit_harmonic(&w1, p.period),
            waves::fit_harmonic(&w2, p.period),
            k,
            xs[j] - xs[i],
        )
    };
    let mut out: Vec<GaugeFigures> = xs
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let sep = pair(i);
            GaugeFigures {
                x,
                depth: p.depth_at(x),
                height: mean_height(&series[i], p.period, p.periods),
                incident: sep.map(|s| s.0),
                reflected: sep.map(|s| s.1),
                shoaling: f64::NAN,
            }
        })
        .collect();
    // Shoaling from the incident height at the first gauge (on the flat bed).
    let h0 = out.first().and_then(|f| f.incident).unwrap_or(f64::NAN);
    for f in &mut out {
        if f.depth > 0.0 {
            f.shoaling = waves::shoaled_height(h0, p.depth, f.depth, p.period, g);
        }
    }
    out
}

/// The breaking point: the gauge on the beach where the wave height peaks.
fn breaking(p: &BeachWave, gauges: &[GaugeFigures]) -> Option<GaugeFigures> {
    gauges
        .iter()
        .filter(|f| f.x > p.toe && f.height.is_finite())
        .max_by(|a, b| a.height.total_cmp(&b.height))
        .copied()
}

fn csv_number(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x}"),
        _ => String::new(),
    }
}

pub(super) fn report_run(run: &RunLog<BeachWave>, out: &mut Outputs) -> Result<(), Failure> {
    let p = run.params();
    let gauges = gauge_figures(run);
    let mut csv =
        String::from("x,depth,wave_height,incident_height,reflected_height,shoaling_height\n");
    for f in &gauges {
        writeln!(
            csv,
            "{},{},{},{},{},{}",
            f.x,
            f.depth,
            csv_number(Some(f.height)),
            csv_number(f.incident),
            csv_number(f.reflected),
            csv_number(Some(f.shoaling))
        )
        .expect("writing to a String");
    }
    out.text("beach-wave.csv", &csv)?;
    let first = gauges.first();
    let (hi, hr) = (
        first.and_then(|f| f.incident).unwrap_or(f64::NAN),
        first.and_then(|f| f.reflected).unwrap_or(f64::NAN),
    );
    println!(
        "  flap           {:.2} degrees ({:.4} m stroke at the still-water level) for H = {} m (Biesel)",
        p.flap_angle().to_degrees(),
        2.0 * p.depth * p.flap_angle().tan(),
        p.wave_height
    );
    println!(
        "  incident       H_I = {hi:.4} m, reflected H_R = {hr:.4} m (K_r = {:.3}) at x = {:.2}-{:.2} m, periods {}-{}",
        hr / hi,
        first.map_or(f64::NAN, |f| f.x),
        first.map_or(f64::NAN, |f| f.x + PAIR),
        p.periods.0,
        p.periods.1
    );
    let g = p.g();
    if let Some(b) = breaking(p, &gauges) {
        let slope = 1.0 / p.beach;
        println!(
            "  breaking       x_b = {:.2} m, h_b = {:.4} m, H_b = {:.4} m, H_b / h_b = {:.2} (McCowan {MCCOWAN}, Weggel {:.2}; the wave breaks a few particles deep)",
            b.x,
            b.depth,
            b.height,
            b.height / b.depth,
            waves::weggel_breaker_index(slope, b.height, p.period, g)
        );
    }
    let (t0, t1) = (p.periods.0 * p.period, p.periods.1 * p.period);
    let runup = run
        .series("runup")
        .into_iter()
        .filter(|(t, _)| *t >= t0 && *t <= t1)
        .map(|(_, r)| r)
        .fold(f64::NEG_INFINITY, f64::max);
    println!("  run-up         R = {runup:.4} m above the still water (highest over the periods)");
    envelope(p, &gauges, out)?;
    gauge_chart(run, out)?;
    surface(run, out)?;
    Ok(())
}

/// envelope.png: the wave height along the flume, measured and from linear shoaling.
fn envelope(p: &BeachWave, gauges: &[GaugeFigures], out: &mut Outputs) -> Result<(), Failure> {
    let pick = |f: &dyn Fn(&GaugeFigures) -> Option<f64>| -> Vec<(f64, f64)> {
        gauges
            .iter()
            .filter_map(|g| f(g).filter(|v| v.is_finite()).map(|v| (g.x, v)))
            .collect()
    };
    let series = vec![
        Series {
            name: "SPH: mean crest-to-trough height".into(),
            points: pick(&|g| Some(g.height)),
            style: SeriesStyle::LineMarkers,
        },
        Series {
            name: "SPH: incident height (Goda & Suzuki)".into(),
            points: pick(&|g| g.incident),
            style: SeriesStyle::Markers,
        },
        Series {
            name: "linear shoaling of the incident height".into(),
            points: pick(&|g| Some(g.shoaling)),
            style: SeriesStyle::Dashed,
        },
        Series {
            name: format!("bed / 10 (toe at {} m, 1:{})", p.toe, p.beach),
            points: gauges.iter().map(|g| (g.x, p.bed(g.x) / 10.0)).collect(),
            style: SeriesStyle::Line,
        },
    ];
    plot::line_chart(
        &out.path("envelope.png"),
        &Axes {
            title: format!(
                "wave height along the flume, periods {}-{} (T = {} s)",
                p.periods.0, p.periods.1, p.period
            ),
            x_label: "x (m)".into(),
            y_label: "H (m)".into(),
            log_x: false,
            log_y: false,
        },
        &series,
    )?;
    Ok(())
}

/// gauges.png: the water level against time on the flat bed and every 0.25 m up the beach.
fn gauge_chart(run: &RunLog<BeachWave>, out: &mut Outputs) -> Result<(), Failure> {
    let p = run.params();
    let xs = p.gauges();
    let nearest =
        |x: f64| (0..xs.len()).min_by(|&a, &b| (xs[a] - x).abs().total_cmp(&(xs[b] - x).abs()));
    let mut slope = Vec::new();
    let mut x = p.toe;
    while x < p.shoreline() {
        slope.push(x);
        x += 0.25;
    }
    let groups: Vec<(String, Vec<f64>)> = vec![
        ("on the flat bed".into(), vec![0.6, 0.8]),
        (
            "up the beach".into(),
            slope[..slope.len().div_ceil(2)].to_vec(),
        ),
        (
            "up the beach".into(),
            slope[slope.len().div_ceil(2)..].to_vec(),
        ),
    ];
    let panels: Vec<(Axes, Vec<Series>)> = groups
        .into_iter()
        .map(|(title, at)| {
            let mut seen = Vec::new();
            let series = at
                .iter()
                .filter_map(|&x| nearest(x))
                .filter(|i| {
                    let new = !seen.contains(i);
                    seen.push(*i);
                    new
                })
                .map(|i| Series {
                    name: format!("x = {:.2} m (depth {:.3} m)", xs[i], p.depth_at(xs[i])),
                    points: elevation(run, i),
                    style: SeriesStyle::Line,
                })
                .collect();
            (
                Axes {
                    title: format!("wave gauges {title}"),
                    x_label: "t (s)".into(),
                    y_label: "eta (m)".into(),
                    log_x: false,
                    log_y: false,
                },
                series,
            )
        })
        .collect();
    plot::line_chart_panels(&out.path("gauges.png"), &panels)?;
    Ok(())
}

/// surface.png: the particles at the snapshot time (the last frame if the run ended before),
/// coloured by speed, with the walls and the still-water line.
fn surface(run: &RunLog<BeachWave>, out: &mut Outputs) -> Result<(), Failure> {
    let p = run.params();
    let snapshot = match run.result::<u64>("snapshot_step") {
        Some(step) => run.frame_at_step(step)?,
        None => None,
    };
    let (world, clock) = match &snapshot {
        Some((w, c)) => (w, *c),
        None => (&run.world, run.clock),
    };
    let points: Vec<(f64, f64, f64)> = world
        .query::<(&Position, &Velocity, &Fluid)>()
        .iter()
        .map(|(x, v, _)| (x.0.x, x.0.y, v.0.length()))
        .collect();
    let scene = p.scene();
    let t = clock.time;
    let mut lines: Vec<plot::Segment> = scene
        .segments()
        .iter()
        .map(|(i, s)| {
            let motion = &scene.walls[*i].motion;
            let (a, b) = (motion.at(s.a, t).0, motion.at(s.b, t).0);
            ((a.x, a.y), (b.x, b.y))
        })
        .collect();
    lines.push(((0.0, p.depth), (p.shoreline(), p.depth)));
    plot::field_png(
        &out.path("surface.png"),
        &FieldPlot {
            title: format!(
                "the particles at t = {t:.2} s, coloured by speed, and the still-water line"
            ),
            points: &points,
            range: None,
            marker_size: 0.5 * p.dx,
            diverging: false,
            colorbar_label: "speed (m/s)".into(),
            lines: &lines,
        },
    )?;
    Ok(())
}

/// `sph validate`: the incident wave on the flat bed (Goda & Suzuki, the first pair of gauges,
/// 0.55-0.75 m) against the 2 cm asked of the flap, within 10 % (the bound); quick:
/// dx = 2 cm with a one-period ramp to 5 s, periods 2-3.5 (before the beach's reflection has
/// crossed the flume twice), within 15 % (measured 0.95 there, 9 particles per depth; the
/// paper's cubic spline reads 0.82); full: the built-in 30 s (measured 0.965).
pub(super) fn validation(quick: bool, study: &Study) -> Result<Vec<Check>, Failure> {
    let mut scene = crate::builtin::<BeachWave>();
    if quick {
        scene.case.dx = 0.02;
        scene.case.ramp_periods = 1.0;
        scene.case.periods = (2.0, 3.5);
        scene.case.snapshot_time = 4.9;
        scene.t_end = 5.0;
    }
    let bound = if quick { 0.15 } else { 0.10 };
    let run = study.run(&scene, "validate-beach-wave")?.log;
    let p = run.params();
    let incident = gauge_figures(&run)
        .first()
        .and_then(|g| g.incident)
        .unwrap_or(f64::NAN);
    let err = incident / p.wave_height - 1.0;
    Ok(vec![Check {
        case: BeachWave::NAME.into(),
        figure: format!(
            "incident wave height at {:.2}-{:.2} m, dx = {} m, periods {}-{}, relative",
            p.first_gauge,
            p.first_gauge + PAIR,
            p.dx,
            p.periods.0,
            p.periods.1
        ),
        reference: format!("H = {} m (Biesel's flap stroke)", p.wave_height),
        value: err,
        tolerance: format!("|value| <= {bound}"),
        pass: err.abs() <= bound && run.diverged().is_none(),
    }])
}
