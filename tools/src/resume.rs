//! `sph resume run.mcap [--frame K] --until T`: restore the state at a logged frame and go on.
//! The scene comes from the log itself; the new log's frames after K equal, bit for bit, those
//! the uninterrupted run logged.

use crate::run::{build, execute};
use crate::Failure;
use clap::Args;
use sph_cases::Scene;
use sph_engine::log::{LogReader, LoggedStats, Recorder, RecorderOptions};
use sph_engine::prelude::*;
use std::path::PathBuf;

#[derive(Args, Clone)]
pub struct ResumeArgs {
    /// The log to resume from.
    pub log: PathBuf,
    /// The frame to restore (default: the last one).
    #[arg(long)]
    pub frame: Option<usize>,
    /// Run until this simulated time, s (default: the scene's t_end).
    #[arg(long)]
    pub until: Option<f64>,
    /// The new log (default: `resumed.mcap` beside the old one).
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, short)]
    pub quiet: bool,
    /// Replace an existing log at the output path.
    #[arg(long)]
    pub force: bool,
}

/// The scene a log was written by, and its RON text.
pub fn scene_of(log: &LogReader) -> Result<(Scene, String), Failure> {
    let ron = log
        .scene_ron()
        .ok_or_else(|| Failure::input(format!("{}: the log holds no scene", log.path.display())))?;
    let label = format!("{} (scene)", log.path.display());
    let scene = Scene::from_ron(&label, ron).map_err(Failure::input)?;
    Ok((scene, ron.to_string()))
}

pub fn resume(args: ResumeArgs) -> Result<(), Failure> {
    let log = LogReader::open(&args.log)?;
    let (mut scene, ron) = scene_of(&log)?;
    if let Some(t) = args.until {
        scene.t_end = t;
    }
    let frames = log.frames();
    let k = args.frame.unwrap_or(frames.len().saturating_sub(1));
    let mut sim = build(&scene)?;
    let (world, clock) = log.load_world(sim.registry(), k)?;
    sim.restore(world, clock);
    // The id counter, where particles created and then removed left it past the largest id.
    if let Some(next) = log.next_id(k)? {
        sim.resources.insert(ParticleIds::starting_at(next));
    }
    // What systems derived from the steps before (their logged stats) for their own histories.
    sim.resources
        .insert(LoggedStats::before(log.stats(), clock.step));
    sim.start()?;
    let path = args
        .out
        .unwrap_or_else(|| args.log.with_file_name("resumed.mcap"));
    crate::run::refuse_to_overwrite(&path, args.force)?;
    let mut rec = Recorder::create(RecorderOptions {
        path: path.clone(),
        frame_every: scene.frame_every,
        stats_every: scene.stats_every,
        scene_name: scene.case.name().to_string(),
        scene_ron: ron,
        point_cloud: Some(scene.case.cloud_field()),
    })?;
    rec.start(&mut sim.world, &mut sim.resources)?;
    sim.add_system(Stage::Record, rec);
    println!(
        "resuming {} from frame {k} (step {}, t = {:.6} s) until t = {} s",
        scene.case.name(),
        clock.step,
        clock.time,
        scene.t_end
    );
    let mut o = execute(sim, &scene, !args.quiet)?;
    println!(
        "  steps {}, now t = {:.6} s, wall {:.3} s; log {}",
        o.steps,
        o.sim.clock().time,
        o.wall_s,
        path.display()
    );
    if let RunEnd::Stopped(why) = &o.end {
        println!("  stopped: {why}");
    }
    if let Some(e) = o.error.take() {
        return Err(e.into());
    }
    if o.end == RunEnd::Stopped("interrupted".into()) {
        return Err(Failure {
            code: 130,
            message: "interrupted".into(),
        });
    }
    // The case's figures and outputs, as `sph run` writes them, beside the new log.
    let out = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."))
        .to_path_buf();
    crate::run::report(&scene, o, &out, &path)
}
