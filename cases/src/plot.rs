//! PNG plots for the `sph` command line: line charts (convergence curves, time series)
//! and particle field scatters with a colour bar.
//!
//! Everything is drawn with `plotters`' bitmap backend and the embedded DejaVu Sans font
//! (`ab_glyph`), so no system fonts are needed. Every PNG is written atomically: it is
//! rendered into a temporary `*.tmp.png` file in the target directory and renamed over
//! the final path.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

use anyhow::{anyhow, bail, Context, Result};
use plotters::coord::combinators::{LogCoord, WithKeyPoints};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::register_font;
use plotters::style::text_anchor::{HPos, Pos, VPos};

const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// Colour of particles whose value is not finite.
const NAN_COLOR: RGBColor = RGBColor(150, 150, 150);

/// Distinct series colours (matplotlib's "tab10").
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Viridis sampled at 9 evenly spaced points.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (72, 40, 120),
    (62, 73, 137),
    (49, 104, 142),
    (38, 130, 142),
    (31, 158, 137),
    (53, 183, 121),
    (110, 206, 88),
    (253, 231, 37),
];

/// Blue-white-red diverging map (ColorBrewer RdBu, reversed), 7 evenly spaced points.
const DIVERGING: [(u8, u8, u8); 7] = [
    (33, 102, 172),
    (103, 169, 207),
    (209, 229, 240),
    (247, 247, 247),
    (253, 219, 199),
    (239, 138, 98),
    (178, 24, 43),
];

// Field plot layout, in pixels.
const TITLE_H: u32 = 50;
const MARGIN: u32 = 15;
const X_LABEL_AREA: u32 = 45;
const Y_LABEL_AREA: u32 = 75;
const BAR_W: u32 = 170;

/// One curve of a [`line_chart`].
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub style: SeriesStyle,
}

/// How a [`Series`] is drawn. (Markers suit reference data points, e.g. Ghia's profiles.)
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(dead_code)] // not every style is used by every case yet
pub enum SeriesStyle {
    Line,
    Markers,
    LineMarkers,
    Dashed,
}

/// Title, axis labels and axis scales of a [`line_chart`].
pub struct Axes {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
}

/// A straight segment `(from, to)` in world coordinates.
pub type Segment = ((f64, f64), (f64, f64));

/// One particle scatter coloured by a scalar, for [`field_png`] and [`field_panels_png`].
pub struct FieldPlot<'a> {
    pub title: String,
    /// `(x, y, value)` per particle. Points with a non-finite position are skipped; points
    /// with a non-finite value are drawn grey.
    pub points: &'a [(f64, f64, f64)],
    /// Colour range; `None` = min..max of the finite values (symmetric around 0 when
    /// `diverging`).
    pub range: Option<(f64, f64)>,
    /// Half-width of a particle's square, in world units (drawn at least 1 px wide).
    pub marker_size: f64,
    /// Blue-white-red map (for signed quantities) instead of viridis.
    pub diverging: bool,
    pub colorbar_label: String,
    /// Wall segments, drawn as black lines.
    pub lines: &'a [Segment],
}

fn ensure_font() -> Result<()> {
    static LOADED: OnceLock<bool> = OnceLock::new();
    if *LOADED.get_or_init(|| register_font(FAMILY, FontStyle::Normal, FONT).is_ok()) {
        Ok(())
    } else {
        bail!("the embedded font DejaVuSans.ttf could not be loaded")
    }
}

fn font(size: u32) -> FontDesc<'static> {
    (FAMILY, size).into_font()
}

/// Maps `t` in [0, 1] (clamped; NaN = 0.5) to viridis, or to blue-white-red when `diverging`.
pub fn colormap(t: f64, diverging: bool) -> RGBColor {
    let table: &[(u8, u8, u8)] = if diverging { &DIVERGING } else { &VIRIDIS };
    let t = if t.is_nan() { 0.5 } else { t.clamp(0.0, 1.0) };
    let s = t * (table.len() - 1) as f64;
    let i = (s.floor() as usize).min(table.len() - 2);
    let f = s - i as f64;
    let lerp = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * f).round() as u8;
    let (a, b) = (table[i], table[i + 1]);
    RGBColor(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

/// Renders into a temporary PNG next to `path`, then renames it over `path`.
fn write_png<F>(path: &Path, size: (u32, u32), draw: F) -> Result<()>
where
    F: FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>,
{
    ensure_font()?;
    let tmp = temp_path(path);
    write_atomically(path, &tmp, "plot", || {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        draw(&root)?;
        root.present().map_err(plot_err)
    })
}

/// Run `write` (which writes `tmp`), then rename `tmp` over `path`; on any failure remove `tmp`,
/// so that `path` is either the old file or the complete new one.
fn write_atomically(
    path: &Path,
    tmp: &Path,
    what: &str,
    write: impl FnOnce() -> Result<()>,
) -> Result<()> {
    let result = write().and_then(|()| {
        std::fs::rename(tmp, path)
            .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    result.with_context(|| format!("writing {what} {}", path.display()))
}

fn temp_path(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "plot".to_string());
    path.with_file_name(format!("{stem}.{}-{n}.tmp.png", std::process::id()))
}

fn plot_err<E: std::error::Error>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

// ---------------------------------------------------------------------------------------
// Number formatting and ranges

/// Formats `v` with a precision suited to tick spacing `step`.
fn fmt_tick(v: f64, step: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let step = step.abs();
    let step = if step > 0.0 && step.is_finite() {
        step
    } else if v != 0.0 {
        v.abs() * 1e-3
    } else {
        1.0
    };
    if v.abs() < step * 1e-6 {
        return "0".to_string();
    }
    let mag = v.abs().max(step);
    if !(1e-3..1e5).contains(&mag) {
        let sig = (mag.log10().floor() - step.log10().floor()).clamp(0.0, 5.0) as usize;
        format!("{v:.sig$e}")
    } else {
        let dec = (-step.log10().floor()).clamp(0.0, 8.0) as usize;
        format!("{v:.dec$}")
    }
}

/// Tick label on a logarithmic axis: shortest form, trailing zeros dropped.
fn fmt_log(v: &f64) -> String {
    let s = fmt_tick(*v, v.abs() * 0.01);
    trim_zeros(&s)
}

fn trim_zeros(s: &str) -> String {
    let (mantissa, exp) = match s.find('e') {
        Some(i) => (&s[..i], &s[i..]),
        None => (s, ""),
    };
    let mantissa = if mantissa.contains('.') {
        mantissa.trim_end_matches('0').trim_end_matches('.')
    } else {
        mantissa
    };
    format!("{mantissa}{exp}")
}

/// Min and max of the finite values, if any.
fn finite_min_max(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// A linear axis range around `[lo, hi]` with 5% margins; never empty.
fn linear_range(bounds: Option<(f64, f64)>) -> Range<f64> {
    match bounds {
        None => 0.0..1.0,
        Some((lo, hi)) if hi > lo => {
            let m = 0.05 * (hi - lo);
            (lo - m)..(hi + m)
        }
        Some((v, _)) => {
            let h = if v == 0.0 { 1.0 } else { 0.05 * v.abs() };
            (v - h)..(v + h)
        }
    }
}

/// A logarithmic axis range around the positive `[lo, hi]`: 5% margins in log space; when
/// that spans less than a decade, widened to the nearest `m * 10^k` (m = 1..9) on both
/// sides, so that at least two labelled ticks exist.
fn log_range(bounds: Option<(f64, f64)>) -> Range<f64> {
    let Some((lo, hi)) = bounds else {
        return 1.0..10.0;
    };
    let (a, b) = (lo.log10(), hi.log10());
    let m = 0.05 * (b - a);
    let (lo, hi) = (10f64.powf(a - m), 10f64.powf(b + m));
    if b - a + 2.0 * m >= 1.0 {
        return lo..hi;
    }
    let (mut lo2, mut hi2) = (log_step_down(lo), log_step_up(hi));
    if hi2 <= lo2 {
        lo2 = log_step_down(lo * 0.999);
        hi2 = log_step_up(hi * 1.001);
    }
    lo2..hi2
}

/// The largest `m * 10^k` (m = 1..9) not above `v > 0`.
fn log_step_down(v: f64) -> f64 {
    let p = 10f64.powf(v.log10().floor());
    (v / p * (1.0 + 1e-12)).floor().clamp(1.0, 9.0) * p
}

/// The smallest `m * 10^k` (m = 1..10) not below `v > 0`.
fn log_step_up(v: f64) -> f64 {
    let p = 10f64.powf(v.log10().floor());
    (v / p * (1.0 - 1e-12)).ceil().clamp(1.0, 10.0) * p
}

/// Ticks of a logarithmic axis over `r`: (labelled, grid-only). Decades are labelled (every
/// n-th when there are many); over less than 2.5 decades also 2 and 5 times them, and over
/// less than 1.2 decades every `m * 10^k`.
fn log_ticks(r: &Range<f64>) -> (Vec<f64>, Vec<f64>) {
    let (lo, hi) = (r.start * (1.0 - 1e-9), r.end * (1.0 + 1e-9));
    let decades = (r.end / r.start).log10();
    let every = (decades / 10.0).ceil().max(1.0) as i32;
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let (mut bold, mut light) = (vec![], vec![]);
    for k in k0..=k1 {
        let p = 10f64.powi(k);
        for m in 1..=9 {
            let v = f64::from(m) * p;
            if v < lo || v > hi {
                continue;
            }
            let labelled = if m == 1 {
                k.rem_euclid(every) == 0
            } else {
                decades < 1.2 || (decades < 2.5 && (m == 2 || m == 5))
            };
            if labelled {
                bold.push(v);
            } else if decades <= 8.0 || m == 1 {
                light.push(v);
            }
        }
    }
    (bold, light)
}

/// The colour range: the given one (ordered, widened if empty) or that of the finite values.
fn color_range(given: Option<(f64, f64)>, values: &[f64], diverging: bool) -> (f64, f64) {
    let (lo, hi) = match given.filter(|(a, b)| a.is_finite() && b.is_finite()) {
        Some((a, b)) => (a.min(b), a.max(b)),
        None => match finite_min_max(values.iter().copied()) {
            None => (0.0, 1.0),
            Some((lo, hi)) if diverging => {
                let m = lo.abs().max(hi.abs());
                (-m, m)
            }
            Some(b) => b,
        },
    };
    if hi > lo {
        (lo, hi)
    } else {
        let h = if lo == 0.0 { 1.0 } else { 0.05 * lo.abs() };
        (lo - h, hi + h)
    }
}

/// "Nice" tick values (steps of 1, 2 or 5 times a power of ten) inside `[lo, hi]`.
fn nice_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, f64) {
    let raw = (hi - lo) / target.max(1) as f64;
    if !(raw > 0.0 && raw.is_finite()) {
        return (vec![], 0.0);
    }
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let step = p * if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    };
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    let ticks = (first..=last).map(|k| k as f64 * step).collect();
    (ticks, step)
}

// ---------------------------------------------------------------------------------------
// Line charts

/// Line chart of several series with a legend. Each series gets a palette colour by index;
/// the axes fit all finite points (positive ones on a log axis) with 5% margins. Non-finite
/// points are skipped (a line is broken there). Writes a 1000x800 PNG.
pub fn line_chart(path: &Path, axes: &Axes, series: &[Series]) -> Result<()> {
    write_png(path, (1000, 800), |root| {
        draw_line_chart(root, axes, series)
    })
}

/// Several line charts in one picture, two panels a row; a panel without data says so.
pub fn line_chart_panels(path: &Path, panels: &[(Axes, Vec<Series>)]) -> Result<()> {
    let cols = if panels.len() > 1 { 2 } else { 1 };
    let rows = panels.len().div_ceil(cols).max(1);
    write_png(path, (900 * cols as u32, 720 * rows as u32), |root| {
        for (area, (axes, series)) in root.split_evenly((rows, cols)).iter().zip(panels) {
            if series.iter().all(|s| s.points.is_empty()) {
                area.draw(&Text::new(
                    format!("{}: no run gave a figure", axes.title),
                    (40, 340),
                    font(24),
                ))
                .map_err(plot_err)?;
            } else {
                draw_line_chart(area, axes, series)?;
            }
        }
        Ok(())
    })
}

/// A grid of labelled cells (rows x columns), each coloured by its outcome (`ran` green,
/// `leaked` orange, `diverged` red, anything else grey) with a note under the outcome.
pub fn outcome_grid(
    path: &Path,
    title: &str,
    columns: &[String],
    rows: &[String],
    cells: &[Vec<(String, String)>],
) -> Result<()> {
    let (left, top, cw, ch) = (260i32, 90i32, 230i32, 64i32);
    let size = (
        (left + cw * columns.len() as i32 + 20) as u32,
        (top + ch * rows.len() as i32 + 20) as u32,
    );
    write_png(path, size, |root| {
        root.draw(&Text::new(title.to_string(), (20, 15), font(26)))
            .map_err(plot_err)?;
        for (j, c) in columns.iter().enumerate() {
            let x = left + cw * j as i32 + 10;
            root.draw(&Text::new(c.clone(), (x, top - 30), font(20)))
                .map_err(plot_err)?;
        }
        for (i, r) in rows.iter().enumerate() {
            let y = top + ch * i as i32;
            root.draw(&Text::new(r.clone(), (10, y + ch / 2 - 10), font(18)))
                .map_err(plot_err)?;
            for (j, (outcome, note)) in cells.get(i).into_iter().flatten().enumerate() {
                let x = left + cw * j as i32;
                let colour = match outcome.as_str() {
                    "ran" => RGBColor(161, 217, 155),
                    "leaked" => RGBColor(253, 174, 97),
                    "diverged" => RGBColor(239, 101, 72),
                    _ => RGBColor(217, 217, 217),
                };
                root.draw(&Rectangle::new(
                    [(x + 2, y + 2), (x + cw - 2, y + ch - 2)],
                    colour.filled(),
                ))
                .map_err(plot_err)?;
                root.draw(&Text::new(outcome.clone(), (x + 10, y + 8), font(20)))
                    .map_err(plot_err)?;
                root.draw(&Text::new(note.clone(), (x + 10, y + 36), font(15)))
                    .map_err(plot_err)?;
            }
        }
        Ok(())
    })
}

/// One line chart drawn into `root`.
fn draw_line_chart(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    axes: &Axes,
    series: &[Series],
) -> Result<()> {
    let keep = |&(x, y): &(f64, f64)| {
        x.is_finite() && y.is_finite() && (!axes.log_x || x > 0.0) && (!axes.log_y || y > 0.0)
    };
    let all = || {
        series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(keep)
    };
    let xb = finite_min_max(all().map(|p| p.0));
    let yb = finite_min_max(all().map(|p| p.1));
    let (xr, yr) = (
        if axes.log_x {
            log_range(xb)
        } else {
            linear_range(xb)
        },
        if axes.log_y {
            log_range(yb)
        } else {
            linear_range(yb)
        },
    );
    // Split every series into runs of kept points.
    let runs: Vec<Vec<Vec<(f64, f64)>>> = series
        .iter()
        .map(|s| {
            let mut runs = vec![vec![]];
            for p in &s.points {
                if keep(p) {
                    if let Some(r) = runs.last_mut() {
                        r.push(*p);
                    }
                } else if !runs.last().is_some_and(|r| r.is_empty()) {
                    runs.push(vec![]);
                }
            }
            runs
        })
        .collect();
    let ctx = LineCtx {
        axes,
        series,
        legend: legend_corner(&runs, (&xr, axes.log_x), (&yr, axes.log_y)),
        runs: &runs,
        x_fmt: axis_formatter(&xr, axes.log_x),
        y_fmt: axis_formatter(&yr, axes.log_y),
    };
    match (axes.log_x, axes.log_y) {
        (false, false) => ctx.draw(root, xr, yr),
        (true, false) => ctx.draw(root, log_coord(xr), yr),
        (false, true) => ctx.draw(root, xr, log_coord(yr)),
        (true, true) => ctx.draw(root, log_coord(xr), log_coord(yr)),
    }
}

type TickFormatter = Box<dyn Fn(&f64) -> String>;

/// Tick labels for an axis over `r`: [`fmt_log`] on a log axis, else a precision that
/// suits plotters' linear ticks (and no "-0.0").
fn axis_formatter(r: &Range<f64>, log: bool) -> TickFormatter {
    if log {
        return Box::new(fmt_log);
    }
    let step = nice_ticks(r.start, r.end, 10).1 / 10.0;
    Box::new(move |v: &f64| trim_zeros(&fmt_tick(*v, step)))
}

/// A log axis over `r` with the ticks of [`log_ticks`].
fn log_coord(r: Range<f64>) -> WithKeyPoints<LogCoord<f64>> {
    let (bold, light) = log_ticks(&r);
    r.log_scale().with_key_points(bold).with_light_points(light)
}

/// The corner of the plot the legend covers least data in: the curves are sampled along their
/// segments (in the axes' own scales) and counted in a box at each corner, about the size of a
/// legend of a few lines; ties go to the upper right.
fn legend_corner(
    runs: &[Vec<Vec<(f64, f64)>>],
    (xr, log_x): (&Range<f64>, bool),
    (yr, log_y): (&Range<f64>, bool),
) -> SeriesLabelPosition {
    let unit = |v: f64, r: &Range<f64>, log: bool| {
        if log {
            (v.ln() - r.start.ln()) / (r.end.ln() - r.start.ln())
        } else {
            (v - r.start) / (r.end - r.start)
        }
    };
    let mut counts = [0usize; 4];
    let mut count = |(x, y): (f64, f64)| {
        let (u, v) = (unit(x, xr, log_x), unit(y, yr, log_y));
        let (right, left) = (u >= 0.5, u <= 0.5);
        let (upper, lower) = (v >= 0.65, v <= 0.35);
        for (i, inside) in [upper && right, upper && left, lower && right, lower && left]
            .into_iter()
            .enumerate()
        {
            counts[i] += inside as usize;
        }
    };
    for run in runs.iter().flatten() {
        if let [p] = run.as_slice() {
            count(*p);
        }
        for w in run.windows(2) {
            for k in 0..16 {
                let t = k as f64 / 16.0;
                count((
                    w[0].0 + t * (w[1].0 - w[0].0),
                    w[0].1 + t * (w[1].1 - w[0].1),
                ));
            }
        }
        if let (true, Some(p)) = (run.len() > 1, run.last()) {
            count(*p);
        }
    }
    let corners = [
        SeriesLabelPosition::UpperRight,
        SeriesLabelPosition::UpperLeft,
        SeriesLabelPosition::LowerRight,
        SeriesLabelPosition::LowerLeft,
    ];
    let best = (0..4).min_by_key(|&i| (counts[i], i)).unwrap_or(0);
    corners[best].clone()
}

struct LineCtx<'s> {
    axes: &'s Axes,
    series: &'s [Series],
    legend: SeriesLabelPosition,
    runs: &'s [Vec<Vec<(f64, f64)>>],
    x_fmt: TickFormatter,
    y_fmt: TickFormatter,
}

impl LineCtx<'_> {
    fn draw<X, Y>(&self, root: &DrawingArea<BitMapBackend<'_>, Shift>, x: X, y: Y) -> Result<()>
    where
        X: AsRangedCoord<Value = f64>,
        Y: AsRangedCoord<Value = f64>,
        X::CoordDescType: ValueFormatter<f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let axes = self.axes;
        let mut builder = ChartBuilder::on(root);
        builder
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(90);
        if !axes.title.is_empty() {
            builder.caption(&axes.title, font(30));
        }
        let mut chart = builder.build_cartesian_2d(x, y).map_err(plot_err)?;
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(axes.x_label.as_str())
            .y_desc(axes.y_label.as_str())
            .label_style(font(18))
            .axis_desc_style(font(22))
            .light_line_style(BLACK.mix(0.05))
            .bold_line_style(BLACK.mix(0.15));
        mesh.x_label_formatter(&self.x_fmt)
            .y_label_formatter(&self.y_fmt);
        mesh.draw().map_err(plot_err)?;

        let mut labelled = false;
        for (i, (s, runs)) in self.series.iter().zip(self.runs).enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let line = color.stroke_width(2);
            let mut label: Option<&str> = (!s.name.is_empty()).then_some(s.name.as_str());
            for run in runs {
                let pts = run.iter().copied();
                let anno = match s.style {
                    SeriesStyle::Line => chart.draw_series(LineSeries::new(pts, line)),
                    SeriesStyle::Dashed => {
                        chart.draw_series(DashedLineSeries::new(pts, 10, 6, line))
                    }
                    SeriesStyle::Markers => {
                        chart.draw_series(pts.map(|p| Circle::new(p, 4, color.filled())))
                    }
                    SeriesStyle::LineMarkers => {
                        chart.draw_series(LineSeries::new(pts.clone(), line))?;
                        chart.draw_series(pts.map(|p| Circle::new(p, 4, color.filled())))
                    }
                }
                .map_err(plot_err)?;
                if let Some(name) = label.take() {
                    labelled = true;
                    let anno = anno.label(name);
                    let ln = move |a: i32, b: i32| {
                        PathElement::new(vec![(a, 0), (b, 0)], color.stroke_width(2))
                    };
                    let dot = move || Circle::new((10, 0), 4, color.filled());
                    match s.style {
                        SeriesStyle::Line => anno.legend(move |p| EmptyElement::at(p) + ln(0, 20)),
                        SeriesStyle::Dashed => {
                            anno.legend(move |p| EmptyElement::at(p) + ln(0, 7) + ln(13, 20))
                        }
                        SeriesStyle::Markers => anno.legend(move |p| EmptyElement::at(p) + dot()),
                        SeriesStyle::LineMarkers => {
                            anno.legend(move |p| EmptyElement::at(p) + ln(0, 20) + dot())
                        }
                    };
                }
            }
        }
        if labelled {
            chart
                .configure_series_labels()
                .label_font(font(18))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.5))
                .position(self.legend.clone())
                .draw()
                .map_err(plot_err)?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------
// Field plots

/// Scatter of particles coloured by their value, with equal x/y scaling and a colour bar
/// on the right. The image is about 1000 px wide; its height follows the domain's aspect
/// ratio (between roughly 360 and 1000 px).
pub fn field_png(path: &Path, plot: &FieldPlot) -> Result<()> {
    field_panels_png(path, std::slice::from_ref(plot))
}

/// Several field plots side by side in one PNG, with one shared colour bar and the same
/// world extent in every panel. The colour range is the union of the panels' given ranges,
/// or, when none is given, the range of all panels' finite values. The colour map
/// (`diverging`) and the colour bar label are the first panel's.
pub fn field_panels_png(path: &Path, panels: &[FieldPlot]) -> Result<()> {
    let Some(first) = panels.first() else {
        bail!("no field panels to plot in {}", path.display());
    };
    let diverging = first.diverging;
    let n = panels.len() as u32;
    let Layout {
        crange,
        world,
        panel_w,
        size: (width, height),
    } = layout(first, panels, n);
    write_png(path, (width, height), |root| {
        let (left, bar) = root.split_horizontally(n * panel_w);
        let mut rows = None;
        for (panel, col) in panels.iter().zip(left.split_evenly((1, panels.len()))) {
            let r = draw_panel(&col, panel, world, crange, diverging)?;
            rows.get_or_insert(r);
        }
        let rows = rows.context("no panel was drawn")?;
        draw_colorbar(&bar, rows, crange, diverging, &first.colorbar_label)
    })
}

/// Colour range, world extent, panel width and image size shared by `panels`.
struct Layout {
    crange: (f64, f64),
    world: (f64, f64, f64, f64),
    panel_w: u32,
    size: (u32, u32),
}

fn layout(first: &FieldPlot, panels: &[FieldPlot], n: u32) -> Layout {
    let diverging = first.diverging;
    let given = panels
        .iter()
        .filter_map(|p| p.range)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (a.min(b), a.max(b)))
        .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)));
    let values: Vec<f64> = match given {
        Some(_) => vec![],
        None => panels
            .iter()
            .flat_map(|p| p.points.iter().map(|q| q.2))
            .collect(),
    };
    let crange = color_range(given, &values, diverging);
    let world = world_bounds(panels);

    // Size the plotting areas after the domain's aspect ratio.
    let aspect = (world.3 - world.2) / (world.1 - world.0);
    let target_w = if n == 1 {
        820.0
    } else {
        f64::from((1600 / n).clamp(300, 700))
    };
    let (mut pw, mut ph) = (target_w, target_w * aspect);
    if ph > 900.0 {
        ph = 900.0;
        pw = (ph / aspect).max(250.0);
    }
    let ph = ph.max(250.0);
    let panel_w = pw.round() as u32 + Y_LABEL_AREA + 2 * MARGIN;
    let height = ph.round() as u32 + TITLE_H + X_LABEL_AREA + 2 * MARGIN;
    let width = n * panel_w + BAR_W;

    Layout {
        crange,
        world,
        panel_w,
        size: (width, height),
    }
}

/// An animated GIF, one frame per plot, all with the colour range and world extent of the
/// whole sequence (so colours mean the same in every frame); `delay_ms` between frames.
pub fn field_gif(path: &Path, frames: &[FieldPlot], delay_ms: u32) -> Result<()> {
    let Some(first) = frames.first() else {
        bail!("no frames to animate in {}", path.display());
    };
    ensure_font()?;
    let diverging = first.diverging;
    let lay = layout(first, frames, 1);
    let tmp = path.with_extension("tmp.gif");
    write_atomically(path, &tmp, "animation", || {
        let root = BitMapBackend::gif(&tmp, lay.size, delay_ms)
            .map_err(plot_err)?
            .into_drawing_area();
        for f in frames {
            root.fill(&WHITE).map_err(plot_err)?;
            let (left, bar) = root.split_horizontally(lay.panel_w);
            let rows = draw_panel(&left, f, lay.world, lay.crange, diverging)?;
            draw_colorbar(&bar, rows, lay.crange, diverging, &first.colorbar_label)?;
            root.present().map_err(plot_err)?;
        }
        Ok(())
    })
}

/// `(x0, x1, y0, y1)` around every finite position and wall of every panel, widened by the
/// marker size and a small margin; never empty.
fn world_bounds(panels: &[FieldPlot]) -> (f64, f64, f64, f64) {
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let pts: Vec<(f64, f64)> = panels
        .iter()
        .flat_map(|p| {
            let particles = p.points.iter().map(|q| (q.0, q.1));
            let walls = p.lines.iter().flat_map(|&(a, b)| [a, b]);
            particles.chain(walls)
        })
        .filter(finite)
        .collect();
    let (mut x0, mut x1) = finite_min_max(pts.iter().map(|p| p.0)).unwrap_or((0.0, 1.0));
    let (mut y0, mut y1) = finite_min_max(pts.iter().map(|p| p.1)).unwrap_or((0.0, 1.0));
    let marker = panels
        .iter()
        .map(|p| p.marker_size)
        .filter(|m| m.is_finite() && *m > 0.0)
        .fold(0.0, f64::max);
    x0 -= marker;
    x1 += marker;
    y0 -= marker;
    y1 += marker;
    let mut big = (x1 - x0).max(y1 - y0);
    if big <= 0.0 {
        let c = x0.abs().max(y0.abs());
        big = if c > 0.0 { 0.1 * c } else { 1.0 };
    }
    if x1 <= x0 {
        x0 -= big / 2.0;
        x1 += big / 2.0;
    }
    if y1 <= y0 {
        y0 -= big / 2.0;
        y1 += big / 2.0;
    }
    let m = 0.03 * (x1 - x0).max(y1 - y0);
    (x0 - m, x1 + m, y0 - m, y1 + m)
}

type FieldChart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn field_chart<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    x: Range<f64>,
    y: Range<f64>,
) -> Result<FieldChart<'a, 'b>> {
    ChartBuilder::on(area)
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x, y)
        .map_err(plot_err)
}

/// Draws one panel into `area`; returns the pixel rows (absolute) of its plotting area.
fn draw_panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    plot: &FieldPlot,
    (x0, x1, y0, y1): (f64, f64, f64, f64),
    (lo, hi): (f64, f64),
    diverging: bool,
) -> Result<Range<i32>> {
    let (band, body) = area.split_vertically(TITLE_H);
    if !plot.title.is_empty() {
        let (w, h) = band.dim_in_pixel();
        let style = TextStyle::from(font(24)).pos(Pos::new(HPos::Center, VPos::Center));
        band.draw_text(&plot.title, &style, (w as i32 / 2, h as i32 / 2 + 5))
            .map_err(plot_err)?;
    }

    // Equal scaling: measure the plotting area, then widen the short side of the domain.
    let (pw, ph) = field_chart(&body, 0.0..1.0, 0.0..1.0)?
        .plotting_area()
        .dim_in_pixel();
    let (pw, ph) = (f64::from(pw.max(1)), f64::from(ph.max(1)));
    let scale = ((x1 - x0) / pw).max((y1 - y0) / ph); // world units per pixel
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (hx, hy) = (scale * pw / 2.0, scale * ph / 2.0);
    let (xr, yr) = ((cx - hx)..(cx + hx), (cy - hy)..(cy + hy));
    let (x_fmt, y_fmt) = (axis_formatter(&xr, false), axis_formatter(&yr, false));
    let mut chart = field_chart(&body, xr, yr)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .x_desc("x (m)")
        .y_desc("y (m)")
        .axis_desc_style(font(16))
        .label_style(font(16))
        .x_labels(8)
        .y_labels(8)
        .draw()
        .map_err(plot_err)?;

    // Particles, as filled squares drawn straight in pixels (fast, and at least 1 px).
    let r_px = if plot.marker_size.is_finite() && plot.marker_size > 0.0 {
        plot.marker_size / scale
    } else {
        0.0
    };
    let side = ((2.0 * r_px).round() as i32).max(1);
    let pa = chart.plotting_area().strip_coord_spec();
    let base = pa.get_base_pixel();
    let span = hi - lo;
    for &(x, y, v) in plot.points {
        if !(x.is_finite() && y.is_finite()) {
            continue;
        }
        let color = if v.is_finite() {
            colormap((v - lo) / span, diverging)
        } else {
            NAN_COLOR
        };
        let (px, py) = chart.backend_coord(&(x, y));
        let (qx, qy) = (px - base.0 - side / 2, py - base.1 - side / 2);
        pa.draw(&Rectangle::new(
            [(qx, qy), (qx + side, qy + side)],
            color.filled(),
        ))
        .map_err(plot_err)?;
    }

    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    chart
        .draw_series(
            plot.lines
                .iter()
                .filter(|(a, b)| finite(a) && finite(b))
                .map(|&(a, b)| PathElement::new(vec![a, b], BLACK.stroke_width(2))),
        )
        .map_err(plot_err)?;
    Ok(chart.plotting_area().get_pixel_range().1)
}

/// A vertical colour bar in `area`, spanning the absolute pixel `rows`, labelled with the
/// range's ends and a few round values in between.
fn draw_colorbar(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    rows: Range<i32>,
    (lo, hi): (f64, f64),
    diverging: bool,
    label: &str,
) -> Result<()> {
    const BX0: i32 = 15;
    const BX1: i32 = 45;
    let by = area.get_base_pixel().1;
    let (y0, y1) = (rows.start - by, rows.end - by - 1);
    let rows_h = f64::from((y1 - y0).max(1));
    for y in y0..=y1 {
        let t = f64::from(y1 - y) / rows_h;
        area.draw(&Rectangle::new(
            [(BX0, y), (BX1, y + 1)],
            colormap(t, diverging).filled(),
        ))
        .map_err(plot_err)?;
    }
    area.draw(&Rectangle::new(
        [(BX0, y0), (BX1, y1)],
        BLACK.stroke_width(1),
    ))
    .map_err(plot_err)?;

    let ypix = |v: f64| y1 - ((v - lo) / (hi - lo) * rows_h).round() as i32;
    let (ticks, step) = nice_ticks(lo, hi, 5);
    let min_gap = 0.06 * rows_h;
    let mut labels = vec![(lo, trim_zeros(&fmt_tick(lo, step / 10.0)))];
    for t in ticks {
        let y = f64::from(ypix(t));
        if (y - f64::from(y0)).abs() > min_gap && (y - f64::from(y1)).abs() > min_gap {
            labels.push((t, trim_zeros(&fmt_tick(t, step))));
        }
    }
    labels.push((hi, trim_zeros(&fmt_tick(hi, step / 10.0))));
    let style = TextStyle::from(font(16)).pos(Pos::new(HPos::Left, VPos::Center));
    for (v, text) in labels {
        let y = ypix(v);
        area.draw(&PathElement::new(vec![(BX1, y), (BX1 + 6, y)], BLACK))
            .map_err(plot_err)?;
        area.draw_text(&text, &style, (BX1 + 9, y))
            .map_err(plot_err)?;
    }

    if !label.is_empty() {
        let (w, _) = area.dim_in_pixel();
        let style = TextStyle::from(font(20).transform(FontTransform::Rotate270))
            .pos(Pos::new(HPos::Center, VPos::Center));
        area.draw_text(label, &style, (w as i32 - 18, (y0 + y1) / 2))
            .map_err(plot_err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Name, points, range, marker size.
    type FieldCase<'a> = (&'a str, &'a [(f64, f64, f64)], Option<(f64, f64)>, f64);

    const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];

    fn out_dir(test: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("sph-plot-{}-{test}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn assert_png(path: &Path) {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            bytes.len() > 8 && bytes[..8] == PNG_SIGNATURE,
            "{} is not a PNG",
            path.display()
        );
        // No temporary file is left behind.
        let leftovers: Vec<_> = std::fs::read_dir(path.parent().unwrap())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp."))
            .collect();
        assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    }

    fn axes(log_x: bool, log_y: bool) -> Axes {
        Axes {
            title: "Convergence".into(),
            x_label: "h".into(),
            y_label: "L2 error".into(),
            log_x,
            log_y,
        }
    }

    fn series(name: &str, points: Vec<(f64, f64)>, style: SeriesStyle) -> Series {
        Series {
            name: name.into(),
            points,
            style,
        }
    }

    fn field<'a>(points: &'a [(f64, f64, f64)], lines: &'a [Segment]) -> FieldPlot<'a> {
        FieldPlot {
            title: "pressure".into(),
            points,
            range: None,
            marker_size: 0.005,
            diverging: false,
            colorbar_label: "p [Pa]".into(),
            lines,
        }
    }

    #[test]
    fn plot_colormap_ends_and_clamping() {
        assert_eq!(colormap(0.0, false), RGBColor(68, 1, 84));
        assert_eq!(colormap(1.0, false), RGBColor(253, 231, 37));
        assert_eq!(colormap(-3.0, false), colormap(0.0, false));
        assert_eq!(colormap(7.0, true), colormap(1.0, true));
        assert_eq!(colormap(0.5, true), RGBColor(247, 247, 247));
        let _ = colormap(f64::NAN, true);
    }

    #[test]
    fn plot_line_chart_cases() {
        let dir = out_dir("lines");
        let h: Vec<f64> = (0..6).map(|k| 0.1 / 2f64.powi(k)).collect();
        let all = vec![
            series(
                "SPH",
                h.iter().map(|&h| (h, 3.0 * h * h)).collect(),
                SeriesStyle::LineMarkers,
            ),
            series(
                "O(h^2)",
                h.iter().map(|&h| (h, h * h)).collect(),
                SeriesStyle::Dashed,
            ),
            series(
                "with gaps",
                vec![
                    (0.1, 1e-3),
                    (f64::NAN, 1.0),
                    (0.05, f64::INFINITY),
                    (0.02, 5e-4),
                    (0.01, -1.0),
                ],
                SeriesStyle::Line,
            ),
            series(
                "dots",
                vec![(0.03, 2e-3), (0.004, 1e-5)],
                SeriesStyle::Markers,
            ),
        ];
        for (lx, ly) in [(false, false), (true, false), (false, true), (true, true)] {
            let path = dir.join(format!("lines_{lx}_{ly}.png"));
            line_chart(&path, &axes(lx, ly), &all).unwrap();
            assert_png(&path);
        }
        let cases: Vec<(&str, Vec<Series>)> = vec![
            ("none", vec![]),
            ("empty", vec![series("empty", vec![], SeriesStyle::Line)]),
            (
                "single",
                vec![series("one", vec![(2.0, 3.0)], SeriesStyle::Markers)],
            ),
            (
                "zero",
                vec![series(
                    "zero",
                    vec![(0.0, 0.0), (0.0, 0.0)],
                    SeriesStyle::Line,
                )],
            ),
            (
                "flat",
                vec![series("", vec![(1.0, 5.0), (2.0, 5.0)], SeriesStyle::Line)],
            ),
            (
                "nan",
                vec![series(
                    "nan",
                    vec![(f64::NAN, f64::NAN)],
                    SeriesStyle::LineMarkers,
                )],
            ),
            (
                "narrow",
                vec![series("n", vec![(1.0, 2.0), (2.0, 3.0)], SeriesStyle::Line)],
            ),
        ];
        for (name, s) in &cases {
            for (lx, ly) in [(false, false), (true, true)] {
                let path = dir.join(format!("{name}_{lx}_{ly}.png"));
                line_chart(&path, &axes(lx, ly), s).unwrap();
                assert_png(&path);
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A 100 x 50 block of particles (5,000) in a 2 x 1 tank.
    fn block() -> Vec<(f64, f64, f64)> {
        let dx = 0.01;
        (0..100)
            .flat_map(|i| (0..50).map(move |j| (i, j)))
            .map(|(i, j)| {
                let (x, y) = ((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                (x, y, 1000.0 * 9.81 * (0.5 - y) + 30.0 * (10.0 * x).sin())
            })
            .collect()
    }

    const TANK: [Segment; 3] = [
        ((0.0, 0.0), (2.0, 0.0)),
        ((0.0, 0.0), (0.0, 1.0)),
        ((2.0, 0.0), (2.0, 1.0)),
    ];

    #[test]
    fn plot_field_cases() {
        let dir = out_dir("field");
        let pts = block();
        let path = dir.join("field.png");
        field_png(&path, &field(&pts, &TANK)).unwrap();
        assert_png(&path);

        let signed: Vec<_> = pts.iter().map(|&(x, y, _)| (x, y, x - 0.4 * y)).collect();
        let plot = FieldPlot {
            diverging: true,
            colorbar_label: "error".into(),
            ..field(&signed, &[])
        };
        let path = dir.join("diverging.png");
        field_png(&path, &plot).unwrap();
        assert_png(&path);

        let equal = [(0.0, 0.0, 2.0), (1.0, 0.5, 2.0)];
        let nan = [
            (0.0, 0.0, f64::NAN),
            (f64::NAN, 1.0, 1.0),
            (0.5, 0.5, f64::INFINITY),
        ];
        let single = [(0.3, 0.4, 1.0)];
        let cases: [FieldCase; 7] = [
            ("empty", &[], None, 0.01),
            ("single", &single, None, 0.0),
            ("single_marker", &single, None, 0.05),
            ("equal", &equal, None, 0.01),
            ("nan", &nan, None, f64::NAN),
            ("range_reversed", &equal, Some((3.0, 1.0)), 0.01),
            ("range_empty", &equal, Some((2.0, 2.0)), 0.01),
        ];
        for (name, points, range, marker_size) in cases {
            for diverging in [false, true] {
                let plot = FieldPlot {
                    range,
                    marker_size,
                    diverging,
                    ..field(points, &[])
                };
                let path = dir.join(format!("{name}_{diverging}.png"));
                field_png(&path, &plot).unwrap();
                assert_png(&path);
            }
        }
        // Lines only, and a tall domain.
        let path = dir.join("walls.png");
        field_png(&path, &field(&[], &TANK)).unwrap();
        assert_png(&path);
        let tall: Vec<_> = pts.iter().map(|&(x, y, v)| (y, 4.0 * x, v)).collect();
        let path = dir.join("tall.png");
        field_png(&path, &field(&tall, &[])).unwrap();
        assert_png(&path);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn plot_field_panels_cases() {
        let dir = out_dir("panels");
        let a = block();
        let b: Vec<_> = a
            .iter()
            .map(|&(x, y, v)| (x + 0.5 * y, y * 0.6, 0.5 * v))
            .collect();
        let panels = [
            FieldPlot {
                title: "t = 0 s".into(),
                ..field(&a, &TANK)
            },
            FieldPlot {
                title: "t = 1 s".into(),
                ..field(&b, &TANK)
            },
        ];
        let path = dir.join("panels.png");
        field_panels_png(&path, &panels).unwrap();
        assert_png(&path);

        let nan = [(0.0, 0.0, f64::NAN)];
        let mixed = [
            field(&[], &[]),
            FieldPlot {
                range: Some((-1.0, 1.0)),
                ..field(&nan, &[])
            },
            field(&a, &[]),
        ];
        let path = dir.join("mixed.png");
        field_panels_png(&path, &mixed).unwrap();
        assert_png(&path);

        assert!(field_panels_png(&dir.join("none.png"), &[]).is_err());
        assert!(!dir.join("none.png").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn plot_error_names_the_path() {
        let path = std::env::temp_dir()
            .join(format!("sph-plot-{}-missing-dir", std::process::id()))
            .join("x.png");
        let err = line_chart(&path, &axes(false, false), &[]).unwrap_err();
        assert!(format!("{err:#}").contains("x.png"), "{err:#}");
    }

    #[test]
    fn plot_tick_formatting() {
        assert_eq!(fmt_log(&1e-5), "1e-5");
        assert_eq!(fmt_log(&0.002), "0.002");
        assert_eq!(fmt_log(&100.0), "100");
        assert_eq!(trim_zeros(&fmt_tick(0.25, 0.02)), "0.25");
        assert_eq!(fmt_tick(1e-17, 0.5), "0");
        let (ticks, step) = nice_ticks(0.0, 1.0, 5);
        assert_eq!(step, 0.2);
        assert_eq!(ticks.len(), 6);
    }
}
