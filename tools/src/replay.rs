//! `sph replay run.mcap`: frames of a log as pictures: one frame to PNG, or all to a GIF.

use crate::plot::{self, FieldPlot};
use crate::run::build;
use crate::Failure;
use clap::Args;
use sph_engine::log::{CloudField, LogReader};
use sph_engine::prelude::*;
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

/// (x, y, value) of every particle of a world that has the field.
fn points(world: &World, field: CloudField) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::new();
    for arch in world.archetypes() {
        let Some(pos) = arch.get::<&Position>() else {
            continue;
        };
        for (p, v) in pos.iter().zip(field.column(arch)) {
            if v.is_finite() {
                out.push((p.0.x, p.0.y, v));
            }
        }
    }
    out
}

pub fn replay(args: ReplayArgs) -> Result<(), Failure> {
    let log = LogReader::open(&args.log)?;
    let (scene, _) = crate::resume::scene_of(&log)?;
    // The scene's plugins register the components the frames hold.
    let sim = build(&scene)?;
    let registry = sim.registry();
    let field: CloudField = args.field.map_or(scene.case.cloud_field(), Into::into);
    let frames = log.frames();
    if frames.is_empty() {
        return Err(Failure::input(format!("{}: no frames", args.log.display())));
    }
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
    let title = |t: f64| format!("{}: {} at t = {t:.4} s", scene.case.name(), field.name());
    if args.gif {
        let mut all = Vec::new();
        for f in &frames {
            let (world, clock) = log.load_world(registry, f.index)?;
            all.push((points(&world, field), clock.time));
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
    let (world, clock) = log.load_world(registry, k)?;
    let pts = points(&world, field);
    let out = args
        .out
        .unwrap_or_else(|| args.log.with_file_name(format!("frame-{k}.png")));
    plot::field_png(
        &out,
        &FieldPlot {
            title: title(clock.time),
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
        clock.step,
        clock.time
    );
    Ok(())
}
