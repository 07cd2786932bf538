//! `sph run`, `sph report` and `sph resume`: the library's runner with arguments, refusals to
//! overwrite, and the run's summary on stdout.

use crate::progress::Bar;
use clap::Args;
use sph_cases::runner::{self, RunOutcome};
use sph_cases::{AnyScene, Failure, Registry, Study};
use sph_engine::components::{count_kinds, KIND_NAMES};
use sph_engine::prelude::*;
use sph_engine::scene::parse_set;
use std::path::{Path, PathBuf};

#[derive(Args, Clone)]
pub struct RunArgs {
    /// A built-in case (see `sph list`) or a path to a scene file (.ron).
    pub scene: String,
    /// Override a scene field without editing a file, e.g. `--set n_p=70`, `--set
    /// kernel=quintic`, `--set 'stiffness=sound_speed(62.6)'` (a value as the scene file writes it).
    #[arg(long = "set", value_parser = parse_set)]
    pub sets: Vec<(String, String)>,
    /// Output directory (default: out/CASE).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run the case's study instead (several runs; e.g. the heat plate's every n_p, kernel and
    /// boundary).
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

#[derive(Args, Clone)]
pub struct ReportArgs {
    /// The log of a run.
    pub log: PathBuf,
    /// Output directory (default: the log's folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace outputs already in the output directory (without it, that is an error).
    #[arg(long)]
    pub force: bool,
}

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

/// A run never silently destroys an earlier log: replacing one needs `--force`.
fn refuse_to_overwrite(log: &Path, force: bool) -> Result<(), Failure> {
    if log.exists() && !force {
        return Err(Failure::input(format!(
            "{} holds the log of an earlier run; pass --force to replace it, or --out DIR to write elsewhere",
            log.display()
        )));
    }
    Ok(())
}

/// `refuse_to_overwrite` for every log (`*.mcap`) already in `dir` (none if it does not exist).
fn refuse_to_overwrite_logs_in(dir: &Path, force: bool) -> Result<(), Failure> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    let mut logs: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    logs.sort();
    match logs.first() {
        Some(first) => refuse_to_overwrite(first, force),
        None => Ok(()),
    }
}

/// The particles of a world by kind, as `2450 fluid, 636 virtual_type_ii`.
fn listing(world: &World) -> String {
    count_kinds(world)
        .iter()
        .enumerate()
        .filter(|(_, &n)| n > 0)
        .map(|(k, n)| format!("{n} {}", KIND_NAMES[k]))
        .collect::<Vec<_>>()
        .join(", ")
}

/// What every finished run prints: the counts, the steps, the wall time and the speed.
fn print_summary(o: &RunOutcome) {
    let r = &o.record;
    println!("  particles      {}", listing(&o.sim.world));
    println!("  steps          {}", r.steps);
    println!("  simulated time {:.6} s", o.sim.clock().time);
    println!("  wall time      {:.3} s", r.wall_s);
    println!(
        "  speed          {:.3e} particle-steps/s ({} integrated particles; {:.3e} counting all {}), {} threads",
        r.particle_steps_per_s(),
        r.active,
        r.all_particle_steps_per_s(),
        r.total,
        r.threads
    );
    match &o.end {
        RunEnd::EndTime => println!("  ended at       t_end"),
        RunEnd::Stopped(why) => println!("  stopped        {why}"),
    }
}

pub fn run(registry: &Registry, args: RunArgs) -> Result<(), Failure> {
    let (scene, label) = registry.load(&args.scene, &args.sets)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(scene.case_name()));
    let bar = Bar::new(!args.quiet);
    #[cfg(feature = "mpi")]
    if args.sweep && crate::distributed::launched() {
        return Err(Failure::input(
            "--sweep runs on one process: a study's runs are not distributed",
        ));
    }
    if args.sweep {
        // A sweep writes a log per run under fixed names: refuse to replace those of an
        // earlier run or sweep in the same directory, as a single run does.
        refuse_to_overwrite_logs_in(&out, args.force)?;
        return scene.sweep(&Study {
            out,
            progress: &bar,
            verbose: !args.quiet,
            force: true,
        });
    }
    let log_path = out.join("run.mcap");
    #[cfg(feature = "mpi")]
    if crate::distributed::launched() {
        return run_distributed(registry, &args, scene.as_ref(), &label, &out, &bar);
    }
    refuse_to_overwrite(&log_path, args.force)?;
    let mut sim = scene.build()?;
    // Start the systems before anything is written: a setting that cannot work (a time step
    // above the stability bound, say) stops here with exit code 2 and no output.
    sim.start()?;
    std::fs::create_dir_all(&out).map_err(|e| Failure::other(format!("{}: {e}", out.display())))?;
    runner::add_recorder(&mut sim, scene.as_ref(), &log_path, true)?;
    println!("{}: {} ({})", scene.case_name(), label, listing(&sim.world));
    let outcome = match runner::execute(sim, scene.t_end(), &bar) {
        Ok(o) => o,
        Err(f) => {
            eprintln!("the log so far is in {}", log_path.display());
            return Err(f);
        }
    };
    after_run(registry, &args, outcome, &out, &log_path)
}

/// `sph run` under `mpirun -n N`: every process steps its slab; process 0 alone checks the
/// output folder, logs and reports.
#[cfg(feature = "mpi")]
fn run_distributed(
    registry: &Registry,
    args: &RunArgs,
    scene: &dyn AnyScene,
    label: &str,
    out: &Path,
    bar: &Bar,
) -> Result<(), Failure> {
    let log_path = out.join("run.mcap");
    let build = || -> Result<Simulation, Failure> {
        let mut sim = scene.build()?;
        sim.start()?;
        Ok(sim)
    };
    let heading = format!("{}: {label}", scene.case_name());
    match distributed_outcome(scene, &build, &log_path, args.force, &heading, bar)? {
        Some(o) => after_run(registry, args, o, out, &log_path),
        None => Ok(()),
    }
}

/// A distributed run of `scene` from what `build` makes (on every process alike: a setting
/// that cannot work stops every process before anything is written), logged to `log_path`;
/// process 0 alone checks and makes the folder. The outcome on process 0, None elsewhere.
#[cfg(feature = "mpi")]
fn distributed_outcome(
    scene: &dyn AnyScene,
    build: &dyn Fn() -> Result<Simulation, Failure>,
    log_path: &Path,
    force: bool,
    heading: &str,
    bar: &Bar,
) -> Result<Option<RunOutcome>, Failure> {
    use crate::distributed::{self, Ranks};
    let universe = mpi::initialize_with_threading(mpi::Threading::Serialized)
        .ok_or_else(|| Failure::other("MPI was initialised already"))?
        .0;
    let ranks = Ranks::new(universe.world());
    let root = ranks.rank == 0;
    let sim = build()?;
    let ready = if root {
        let dir = folder_of(log_path);
        refuse_to_overwrite(log_path, force).and_then(|()| {
            std::fs::create_dir_all(&dir)
                .map_err(|e| Failure::other(format!("{}: {e}", dir.display())))
        })
    } else {
        Ok(())
    };
    distributed::agree(&ranks, ready)?;
    if root {
        println!(
            "{heading} on {} processes, {} threads each",
            ranks.size,
            rayon::current_num_threads()
        );
    }
    let quiet = Bar::new(false);
    let progress = if root { bar } else { &quiet };
    let outcome = distributed::run(ranks, scene, (sim, build), log_path, progress);
    if outcome.is_err() && root {
        eprintln!("the log so far is in {}", log_path.display());
    }
    outcome
}

/// What `sph run` prints and writes once the stepping is over.
fn after_run(
    registry: &Registry,
    args: &RunArgs,
    outcome: RunOutcome,
    out: &Path,
    log_path: &Path,
) -> Result<(), Failure> {
    if let Some(e) = outcome.error {
        eprintln!("the log up to the divergence is in {}", log_path.display());
        return Err(e.into());
    }
    if outcome.interrupted() {
        println!(
            "  interrupted at t = {:.6} s; the log is complete up to there",
            outcome.sim.clock().time
        );
        println!("  log            {}", log_path.display());
        return Err(Failure::interrupted());
    }
    print_summary(&outcome);
    if args.profile {
        println!("  schedule (stage, system, wall time in run):");
        for (stage, name, secs) in outcome.sim.schedule.timings() {
            println!(
                "    {:<15} {:<26} {:>8.3} s {:>5.1} %",
                format!("{stage:?}"),
                name,
                secs,
                100.0 * secs / outcome.record.wall_s
            );
        }
    }
    // The case's figures and outputs, from the log just written (as `sph report` does). The
    // run may replace outputs of an earlier one: its log was replaced already.
    let written = runner::report(registry, log_path, out, true)?;
    println!("  outputs        {}/{}", out.display(), written.join(", "));
    println!("  log            {}", log_path.display());
    Ok(())
}

pub fn report(registry: &Registry, args: ReportArgs) -> Result<(), Failure> {
    let out = args.out.clone().unwrap_or_else(|| folder_of(&args.log));
    let written = runner::report(registry, &args.log, &out, args.force)?;
    println!("  outputs        {}/{}", out.display(), written.join(", "));
    Ok(())
}

/// The folder a file is in ("." for a bare file name).
fn folder_of(path: &Path) -> PathBuf {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf()
}

pub fn resume(registry: &Registry, args: ResumeArgs) -> Result<(), Failure> {
    let path = args
        .out
        .clone()
        .unwrap_or_else(|| args.log.with_file_name("resumed.mcap"));
    let bar = Bar::new(!args.quiet);
    #[cfg(feature = "mpi")]
    if crate::distributed::launched() {
        // At any number of processes, whatever the run that wrote the log used.
        let restart = runner::Restart::open(registry, &args.log, args.frame, args.until)?;
        let scene = restart.scene.as_ref();
        let heading = format!("resuming {}", scene.case_name());
        let build = || restart.build();
        return match distributed_outcome(scene, &build, &path, args.force, &heading, &bar)? {
            Some(o) => after_resume(registry, &path, scene, o, restart.info),
            None => Ok(()),
        };
    }
    refuse_to_overwrite(&path, args.force)?;
    let (scene, o, from): (Box<dyn AnyScene>, _, _) =
        runner::resume(registry, &args.log, args.frame, args.until, &path, &bar)?;
    after_resume(registry, &path, scene.as_ref(), o, from)
}

/// What `sph resume` prints and writes once the stepping is over.
fn after_resume(
    registry: &Registry,
    path: &Path,
    scene: &dyn AnyScene,
    o: RunOutcome,
    from: runner::FrameInfo,
) -> Result<(), Failure> {
    println!(
        "resumed {} from frame {} (step {}, t = {:.6} s) until t = {} s",
        scene.case_name(),
        from.index,
        from.step,
        from.time,
        scene.t_end()
    );
    println!(
        "  steps {}, now t = {:.6} s, wall {:.3} s; log {}",
        o.record.steps,
        o.sim.clock().time,
        o.record.wall_s,
        path.display()
    );
    if let RunEnd::Stopped(why) = &o.end {
        println!("  stopped: {why}");
    }
    if let Some(e) = o.error {
        return Err(e.into());
    }
    if o.interrupted() {
        return Err(Failure::interrupted());
    }
    // The case's figures and outputs, as `sph run` writes them, beside the new log.
    let out = folder_of(path);
    let written = runner::report(registry, path, &out, true)?;
    println!("  outputs        {}/{}", out.display(), written.join(", "));
    Ok(())
}
