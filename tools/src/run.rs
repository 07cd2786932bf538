//! `sph run`: load a scene, run it with a progress bar, write the log and the case's outputs.

use crate::{
    cavity_report, dam_break_report, default_out, heat_report, scene_report, still_water_report,
    Failure,
};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use sph_cases::{load_scene, Case, Scene};
use sph_engine::components::{count_kinds, KIND_NAMES};
use sph_engine::log::{Recorder, RecorderOptions};
use sph_engine::prelude::*;
use sph_engine::scene::parse_set;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Clone)]
pub struct RunArgs {
    /// A built-in case (see `sph list`) or a path to a scene file (.ron).
    pub scene: String,
    /// Override a scene field without editing a file, e.g. `--set n_p=70 --set kernel=quintic`.
    #[arg(long = "set", value_parser = parse_set)]
    pub sets: Vec<(String, String)>,
    /// Output directory (default: out/CASE).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run the case's parameter sweep instead (heat plate: every n_p, kernel and boundary).
    #[arg(long)]
    pub sweep: bool,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// Print the schedule and the wall time spent in each system.
    #[arg(long)]
    pub profile: bool,
    /// Replace the log of an earlier run in the output directory (without it, that is an error).
    #[arg(long)]
    pub force: bool,
}

/// What one run measured.
pub struct RunOutcome {
    pub sim: Simulation,
    pub steps: u64,
    pub wall_s: f64,
    pub end: RunEnd,
    /// Particles whose state is integrated.
    pub active: usize,
    /// All particles (boundary particles included: they take part in every pair loop).
    pub total: usize,
    /// Why the run stopped early, if it diverged (the log is complete up to there).
    pub error: Option<sph_engine::error::SimError>,
}

impl RunOutcome {
    /// Integrated particles x steps per second of wall time.
    pub fn particle_steps_per_s(&self) -> f64 {
        self.active as f64 * self.steps as f64 / self.wall_s.max(1e-12)
    }

    /// All particles x steps per second (the figure PySPH and DualSPHysics report, walls included).
    pub fn all_particle_steps_per_s(&self) -> f64 {
        self.total as f64 * self.steps as f64 / self.wall_s.max(1e-12)
    }
}

/// A run never silently destroys an earlier log: replacing one needs `--force`.
pub fn refuse_to_overwrite(log: &std::path::Path, force: bool) -> Result<(), Failure> {
    if log.exists() && !force {
        return Err(Failure::input(format!(
            "{} holds the log of an earlier run; pass --force to replace it, or --out DIR to write elsewhere",
            log.display()
        )));
    }
    Ok(())
}

/// `refuse_to_overwrite` for every log (`*.mcap`) already in `dir` (none if it does not exist).
pub fn refuse_to_overwrite_logs_in(dir: &std::path::Path, force: bool) -> Result<(), Failure> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    let mut logs: Vec<std::path::PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    logs.sort();
    match logs.first() {
        Some(first) => refuse_to_overwrite(first, force),
        None => Ok(()),
    }
}

/// Build the scene's simulation (no recorder).
pub fn build(scene: &Scene) -> Result<Simulation, Failure> {
    let sim = match &scene.case {
        Case::HeatPlate(p) => sph_cases::heat_plate::build(p, scene.dt, scene.stats_every)?,
        Case::StillWater(p) => sph_cases::still_water::build(p, scene.dt, scene.stats_every)?,
        Case::DamBreak(p) => sph_cases::dam_break::build(p, scene.dt, scene.stats_every)?,
        Case::Cavity(p) => sph_cases::cavity::build(p, scene.dt, scene.stats_every)?,
        Case::Fluid(p) => sph_cases::fluid_scene::build(p, scene.dt, scene.stats_every)?,
    };
    Ok(sim)
}

/// Build and start the scene, record it to `log` (the frames, the stats and, if asked, the
/// Foxglove point cloud) and run it: what every study does for each of its runs. A scene refused
/// at the start (a time step above the bound, say) is an error before anything is written.
pub fn run_recorded(
    scene: &Scene,
    log: &std::path::Path,
    point_cloud: bool,
    progress: bool,
) -> Result<RunOutcome, Failure> {
    let mut sim = build(scene)?;
    sim.start()?;
    let mut rec = Recorder::create(RecorderOptions {
        path: log.to_path_buf(),
        frame_every: scene.frame_every.max(1),
        stats_every: scene.stats_every,
        scene_name: scene.case.name().to_string(),
        scene_ron: scene.to_ron(),
        point_cloud: point_cloud.then(|| scene.case.cloud_field()),
    })?;
    rec.start(&mut sim.world, &mut sim.resources)?;
    sim.add_system(Stage::Record, rec);
    execute(sim, scene, progress)
}

/// Step `sim` to the scene's end time with an optional progress bar; `finish` is always called,
/// so the log is complete even when the run diverges. A divergence is returned in the outcome
/// (`error`), so that studies can report it; other failures are errors.
pub fn execute(mut sim: Simulation, scene: &Scene, progress: bool) -> Result<RunOutcome, Failure> {
    let bar = if progress {
        // By simulated time (in thousandths of t_end): variable steps make step counts unknown.
        let b = ProgressBar::new(1000);
        b.set_style(
            ProgressStyle::with_template("{bar:40.cyan/blue} t = {msg} [{elapsed_precise}]")
                .expect("valid template"),
        );
        Some(b)
    } else {
        None
    };
    let active = sim.world.query::<&TemperatureRate>().iter().len()
        + sim.world.query::<&Fluid>().iter().len();
    let total = sim.world.query::<&Position>().iter().len();
    let step0 = sim.clock().step;
    let t0 = Instant::now();
    let mut last = Instant::now();
    let result = sim.run_while(scene.t_end, |c| {
        if let Some(b) = &bar {
            if c.step % 200 == 0 && last.elapsed().as_millis() >= 100 {
                last = Instant::now();
                let rate = (c.step - step0) as f64 / t0.elapsed().as_secs_f64();
                b.set_position((1000.0 * c.time / scene.t_end).min(1000.0) as u64);
                b.set_message(format!("{:.4} s, {:.0} steps/s", c.time, rate));
            }
        }
        !crate::INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed)
    });
    let wall_s = t0.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let steps = sim.clock().step - step0;
    let fin = sim.finish();
    let (end, error) = match (result, fin) {
        (Ok(end), Ok(())) => (end, None),
        (Err(e @ SimError::Diverged { .. }), Ok(())) => {
            (RunEnd::Stopped("diverged".into()), Some(e))
        }
        (Err(e), _) | (Ok(_), Err(e)) => return Err(e.into()),
    };
    Ok(RunOutcome {
        sim,
        steps,
        wall_s,
        end,
        active,
        total,
        error,
    })
}

pub fn run(args: RunArgs) -> Result<(), Failure> {
    let (scene, label) = load_scene(&args.scene, &args.sets).map_err(Failure::input)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(scene.case.name()));
    if args.sweep {
        // A sweep writes a log per run under fixed names: refuse to replace those of an
        // earlier run or sweep in the same directory, as a single run does.
        refuse_to_overwrite_logs_in(&out, args.force)?;
        return match &scene.case {
            Case::HeatPlate(p) => heat_report::sweep(&scene, p, &out, !args.quiet),
            Case::StillWater(p) => still_water_report::study(&scene, p, &out, !args.quiet),
            Case::DamBreak(p) => dam_break_report::sweep(&scene, p, &out, !args.quiet),
            Case::Cavity(p) => cavity_report::sweep(&scene, p, &out, !args.quiet),
            Case::Fluid(_) => Err(Failure::input(
                "a free-form fluid scene has no built-in sweep: vary it with --set",
            )),
        };
    }
    refuse_to_overwrite(&out.join("run.mcap"), args.force)?;
    let mut sim = build(&scene)?;
    // Start the systems before anything is written: a setting that cannot work (a time step
    // above the stability bound, say) stops here with exit code 2 and no output.
    sim.start()?;
    std::fs::create_dir_all(&out).map_err(|e| Failure::other(format!("{}: {e}", out.display())))?;
    let log_path = out.join("run.mcap");
    let mut rec = Recorder::create(RecorderOptions {
        path: log_path.clone(),
        frame_every: scene.frame_every,
        stats_every: scene.stats_every,
        scene_name: scene.case.name().to_string(),
        scene_ron: scene.to_ron(),
        point_cloud: Some(scene.case.cloud_field()),
    })?;
    rec.start(&mut sim.world, &mut sim.resources)?;
    sim.add_system(Stage::Record, rec);

    let kinds = count_kinds(&sim.world);
    let listing: Vec<String> = kinds
        .iter()
        .enumerate()
        .filter(|(_, &n)| n > 0)
        .map(|(k, n)| format!("{n} {}", KIND_NAMES[k]))
        .collect();
    println!("{}: {} ({})", scene.case.name(), label, listing.join(", "));
    let mut outcome = match execute(sim, &scene, !args.quiet) {
        Ok(o) => o,
        Err(f) => {
            eprintln!("the log so far is in {}", log_path.display());
            return Err(f);
        }
    };
    if let Some(e) = outcome.error.take() {
        eprintln!("the log up to the divergence is in {}", log_path.display());
        return Err(e.into());
    }
    if outcome.end == RunEnd::Stopped("interrupted".into()) {
        println!(
            "  interrupted at t = {:.6} s; the log is complete up to there",
            outcome.sim.clock().time
        );
        println!("  log            {}", log_path.display());
        return Err(Failure {
            code: 130,
            message: "interrupted".into(),
        });
    }
    println!("  particles      {}", listing.join(", "));
    println!("  steps          {}", outcome.steps);
    println!("  simulated time {:.6} s", outcome.sim.clock().time);
    println!("  wall time      {:.3} s", outcome.wall_s);
    println!(
        "  speed          {:.3e} particle-steps/s ({} integrated particles; {:.3e} counting all {}), {} threads",
        outcome.particle_steps_per_s(),
        outcome.active,
        outcome.all_particle_steps_per_s(),
        outcome.total,
        rayon::current_num_threads()
    );
    match &outcome.end {
        RunEnd::EndTime => println!("  ended at       t_end"),
        RunEnd::Stopped(why) => println!("  stopped        {why}"),
    }
    if args.profile {
        println!("  schedule (stage, system, wall time in run):");
        for (stage, name, secs) in outcome.sim.schedule.timings() {
            println!(
                "    {:<15} {:<26} {:>8.3} s {:>5.1} %",
                format!("{stage:?}"),
                name,
                secs,
                100.0 * secs / outcome.wall_s
            );
        }
    }
    report(&scene, outcome, &out, &log_path)?;
    println!("  log            {}", log_path.display());
    Ok(())
}

/// The case's figures and outputs (CSV, pictures) of a finished run, into `out`.
pub fn report(
    scene: &Scene,
    outcome: RunOutcome,
    out: &std::path::Path,
    log_path: &std::path::Path,
) -> Result<(), Failure> {
    match &scene.case {
        Case::HeatPlate(p) => heat_report::report_run(scene, p, &outcome, out),
        Case::StillWater(p) => still_water_report::report_run(p, outcome, out, log_path),
        Case::DamBreak(p) => dam_break_report::report_run(p, outcome, out, log_path),
        Case::Cavity(p) => cavity_report::report_run(p, &outcome, out),
        Case::Fluid(p) => scene_report::report_run(p, &outcome, out, log_path),
    }
}
