//! `sph replay run.mcap`: frames of a log as pictures: one frame to PNG, or all to a GIF.

use clap::Args;
use sph_cases::plot::{self, FieldPlot};
use sph_cases::{Failure, Registry};
use sph_engine::log::{decode_raw_frame, CloudField, LogReader, RawFrame};
use std::path::PathBuf;

#[derive(Args, Clone)]
pub struct ReplayArgs {
    /// The log.
    pub log: PathBuf,
    /// The frame to draw (default: the last).
    #[arg(long)]
    pub frame: Option<usize>,
    /// Draw the frame nearest this simulated time, s.
    #[arg(long)]
    pub time: Option<f64>,
    /// The field to colour by (default: the case's: temperature or pressure).
    #[arg(long, value_enum)]
    pub field: Option<Field>,
    /// Animate every frame into a GIF instead of drawing one PNG.
    #[arg(long)]
    pub gif: bool,
    /// Output file (default: frame-K.png or replay.gif beside the log).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Field {
    Temperature,
    Pressure,
    Speed,
    Density,
}

impl From<Field> for CloudField {
    fn from(f: Field) -> Self {
        match f {
            Field::Temperature => CloudField::Temperature,
            Field::Pressure => CloudField::Pressure,
            Field::Speed => CloudField::Speed,
            Field::Density => CloudField::Density,
        }
    }
}

/// (x, y, value) of every particle of a frame that has the field, read from the frame's columns
/// by name (no scene needed: any log replays, of any format).
fn points(frame: &RawFrame, field: CloudField) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::new();
    for g in &frame.groups {
        let Some(pos) = g.columns.get("position") else {
            continue;
        };
        let values: Vec<f64> = match field {
            CloudField::Speed => match g.columns.get("velocity") {
                Some(v) => v
                    .chunks_exact(2)
                    .map(|c| (c[0] * c[0] + c[1] * c[1]).sqrt())
                    .collect(),
                None => continue,
            },
            f => match g.columns.get(f.name()) {
                Some(v) => v.clone(),
                None => continue,
            },
        };
        for (p, v) in pos.chunks_exact(2).zip(values) {
            if v.is_finite() {
                out.push((p[0], p[1], v));
            }
        }
    }
    out
}

/// The field of a frame by default: the case's own (when the log's scene reads), else the
/// temperature where the particles have one, else the pressure.
fn default_field(registry: &Registry, log: &LogReader, first: &RawFrame) -> CloudField {
    if let Ok(scene) = sph_cases::registry::scene_of_log(registry, log) {
        return scene.cloud_field();
    }
    let has = |name: &str| first.groups.iter().any(|g| g.columns.contains_key(name));
    if has("temperature") {
        CloudField::Temperature
    } else {
        CloudField::Pressure
    }
}

pub fn replay(registry: &Registry, args: ReplayArgs) -> Result<(), Failure> {
    let log = LogReader::open(&args.log)?;
    let frames = log.frames();
    if frames.is_empty() {
        return Err(Failure::input(format!("{}: no frames", args.log.display())));
    }
    let frame = |k: usize| {
        decode_raw_frame(log.frame_bytes(k).unwrap_or_default())
            .map_err(|m| Failure::input(format!("{}: frame {k}: {m}", args.log.display())))
    };
    let field: CloudField = match args.field {
        Some(f) => f.into(),
        None => default_field(registry, &log, &frame(0)?),
    };
    let case = log.scene_name().unwrap_or("log").to_string();
    // Marker size: half the smallest spacing found between the first particles.
    let marker = |pts: &[(f64, f64, f64)]| -> f64 {
        let mut d = f64::INFINITY;
        for (i, a) in pts.iter().enumerate().take(200) {
            for b in pts.iter().skip(i + 1).take(200) {
                let r = ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
                if r > 0.0 {
                    d = d.min(r);
                }
            }
        }
        if d.is_finite() {
            0.55 * d
        } else {
            0.01
        }
    };
    let title = |t: f64| format!("{case}: {} at t = {t:.4} s", field.name());
    if args.gif {
        let mut all = Vec::new();
        for f in &frames {
            all.push((points(&frame(f.index)?, field), f.time));
        }
        let m = marker(&all[0].0);
        let titles: Vec<String> = all.iter().map(|(_, t)| title(*t)).collect();
        let plots: Vec<FieldPlot> = all
            .iter()
            .zip(&titles)
            .map(|((pts, _), t)| FieldPlot {
                title: t.clone(),
                points: pts,
                range: None,
                marker_size: m,
                diverging: false,
                colorbar_label: field.name().into(),
                lines: &[],
            })
            .collect();
        let out = args
            .out
            .unwrap_or_else(|| args.log.with_file_name("replay.gif"));
        plot::field_gif(&out, &plots, 100)?;
        println!("wrote {} ({} frames)", out.display(), plots.len());
        return Ok(());
    }
    let k = match (args.frame, args.time) {
        (Some(k), _) => k,
        (None, Some(t)) => frames
            .iter()
            .min_by(|a, b| (a.time - t).abs().total_cmp(&(b.time - t).abs()))
            .map_or(0, |f| f.index),
        (None, None) => frames.len() - 1,
    };
    let raw = frame(k)?;
    let pts = points(&raw, field);
    let out = args
        .out
        .unwrap_or_else(|| args.log.with_file_name(format!("frame-{k}.png")));
    plot::field_png(
        &out,
        &FieldPlot {
            title: title(raw.time),
            points: &pts,
            range: None,
            marker_size: marker(&pts),
            diverging: false,
            colorbar_label: field.name().into(),
            lines: &[],
        },
    )?;
    println!(
        "wrote {} (frame {k}, step {}, t = {:.6} s)",
        out.display(),
        raw.step,
        raw.time
    );
    Ok(())
}
