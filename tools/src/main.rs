//! `sph`: run the built-in cases or a scene file, sweep parameters, benchmark.
//!
//! Exit codes: 0 success, 1 other failure (`compare`: the logs differ), 2 bad input (scene, option), 3 the run diverged,
//! 130 interrupted (Ctrl-C or SIGTERM; the log is closed properly first).

mod bench;
mod cavity_report;
mod chart;
mod compare;
mod dam_break_report;
mod heat_report;
mod inspect;
mod plot;
mod replay;
mod resume;
mod run;
mod scene_report;
mod still_water_report;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "sph",
    version,
    about = "A 2D SPH engine: boundary treatments compared on the paper's cases"
)]
struct Cli {
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the built-in cases.
    List,
    /// Run a built-in case or a scene file.
    Run(run::RunArgs),
    /// Measure particle-steps per second and how cost grows with particle count.
    Bench(bench::BenchArgs),
    /// Show what a log holds: the scene, channels, frames, particles, stats.
    Inspect(inspect::InspectArgs),
    /// Compare two logs frame by frame, bit for bit; where they differ, where first and by how
    /// much (exit 1 when they differ).
    Compare(compare::CompareArgs),
    /// Draw a logged frame (PNG) or all frames (GIF).
    Replay(replay::ReplayArgs),
    /// Restore the state at a logged frame and continue the run.
    Resume(resume::ResumeArgs),
    /// Draw a chart from the CSV outputs of several runs (e.g. a resolution study run in
    /// pieces).
    Chart(chart::ChartArgs),
}

/// Set by Ctrl-C (SIGINT) or SIGTERM: runs stop at the end of the step and finish their log.
pub static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// An error with the exit code it should give.
pub struct Failure {
    pub code: u8,
    pub message: String,
}

impl Failure {
    pub fn input(m: impl std::fmt::Display) -> Self {
        Failure {
            code: 2,
            message: m.to_string(),
        }
    }
    pub fn other(m: impl std::fmt::Display) -> Self {
        Failure {
            code: 1,
            message: m.to_string(),
        }
    }
}

impl From<sph_engine::error::SimError> for Failure {
    fn from(e: sph_engine::error::SimError) -> Self {
        use sph_engine::error::SimError;
        let code = match e {
            SimError::Diverged { .. } => 3,
            SimError::Config { .. } => 2,
            _ => 1,
        };
        Failure {
            code,
            message: e.to_string(),
        }
    }
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::other(format!("{e:#}"))
    }
}

/// Where a case's outputs go by default.
pub fn default_out(case: &str) -> PathBuf {
    PathBuf::from("out").join(case)
}

/// Write a text output (CSV) under a temporary name and rename it into place, so that a
/// failure never leaves a half-written file; errors name the path.
pub fn write_text(path: &std::path::Path, text: &str) -> Result<(), Failure> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|e| Failure::other(format!("{}: {e}", path.display())))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Ctrl-C or SIGTERM: finish the step, close the log, exit 130. A second one kills at once.
    let _ = ctrlc::set_handler(|| {
        if INTERRUPTED.swap(true, std::sync::atomic::Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
    // Run the whole command on a worker of the pool: parallel loops started from a worker are
    // shared by work stealing, without waking a sleeping thread from outside at every step.
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(cli.threads.unwrap_or(0))
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: --threads: {e}");
            return ExitCode::from(2);
        }
    };
    let result = pool.install(|| match cli.command {
        Command::List => {
            println!("Built-in cases (run with `sph run NAME`):");
            for (name, about) in sph_cases::builtins() {
                println!("  {name:<14} {about}");
            }
            println!(
                "Your own scene: a .ron file with `case: fluid(...)` (fluid blocks, polyline walls; \
                 `sph run FILE`); examples in cases/examples/, see the README's \"Your own scene\"."
            );
            Ok(())
        }
        Command::Run(args) => run::run(args),
        Command::Bench(args) => bench::bench(args),
        Command::Inspect(args) => inspect::inspect(args),
        Command::Compare(args) => compare::compare(args).and_then(|same| {
            if same {
                Ok(())
            } else {
                Err(Failure::other("the logs differ"))
            }
        }),
        Command::Replay(args) => replay::replay(args),
        Command::Resume(args) => resume::resume(args),
        Command::Chart(args) => chart::chart(args),
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}
