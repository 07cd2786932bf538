//! `sph`: the command line around the library's entry points (`sph_cases::runner`): run a
//! built-in case or a scene file, report a logged run, resume one, validate every case, sweep,
//! benchmark, chart, and read logs back.
//!
//! Exit codes: 0 success, 1 other failure (`compare`, `validate`: the logs differ, a check
//! failed), 2 bad input (scene, option, log), 3 the run diverged, 130 interrupted (Ctrl-C or
//! SIGTERM; the log is closed properly first).

mod bench;
mod compare;
mod export;
mod frame_table;
mod inspect;
mod matrix;
mod progress;
mod replay;
mod run;
mod validate;

use clap::{Parser, Subcommand};
use sph_cases::{Failure, Registry};
#[cfg(feature = "mpi")]
use sph_distributed as distributed;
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
    /// List the cases.
    List,
    /// Run a built-in case or a scene file.
    Run(run::RunArgs),
    /// Rebuild every output of a run (figures, CSV, pictures) from its log alone.
    Report(run::ReportArgs),
    /// Restore the state at a logged frame and continue the run.
    Resume(run::ResumeArgs),
    /// Run every case at a reduced size against its reference; one table, exit 1 if any fails.
    Validate(validate::ValidateArgs),
    /// Every boundary treatment on every fluid case at two or three resolutions: matrix.csv
    /// (accuracy, cost, outcome), matrix.png (accuracy against wall time), stability.png.
    Matrix(matrix::MatrixArgs),
    /// Measure particle-steps per second and how cost grows with particle count.
    Bench(bench::BenchArgs),
    /// Show what a log holds: the scene, channels, frames, particles, stats.
    Inspect(inspect::InspectArgs),
    /// Compare two logs frame by frame, bit for bit; where they differ, where first and by how
    /// much (exit 1 when they differ).
    Compare(compare::CompareArgs),
    /// Draw a logged frame (PNG) or all frames (GIF).
    Replay(replay::ReplayArgs),
    /// Write a log's frames for other tools: `--format vtk` (a ParaView series: .vtu, .vtp,
    /// .pvd) or `--format csv` (one CSV per frame).
    Export(export::ExportArgs),
    /// Draw a case's chart from the CSV outputs of several runs (a study run in pieces):
    /// `sph chart cavity A.csv B.csv`, `sph chart dam-break A.csv`.
    Chart(ChartArgs),
}

#[derive(clap::Args)]
struct ChartArgs {
    /// The case (`cavity`: the Pareto chart of cavity.csv files; `dam-break`: the resolution
    /// study of dam-break.csv files).
    case: String,
    /// The CSV files.
    #[arg(required = true)]
    csv: Vec<PathBuf>,
    /// Output directory (default: out/CASE-chart).
    #[arg(long)]
    out: Option<PathBuf>,
}

fn chart(registry: &Registry, args: ChartArgs) -> Result<(), Failure> {
    let entry = registry
        .get(&args.case)
        .ok_or_else(|| Failure::input(format!("no case `{}`", args.case)))?;
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{}-chart", args.case)));
    let written = entry.chart(&args.csv, &out)?;
    println!("wrote {}/{}", out.display(), written.join(", "));
    Ok(())
}

fn list(registry: &Registry) {
    println!("Cases (run with `sph run NAME`, or `sph run FILE.ron` for a scene file):");
    for e in registry.entries() {
        let how = if e.default_scene.is_some() {
            e.name.to_string()
        } else {
            format!("{} (a file)", e.name)
        };
        println!("  {how:<14} {}", e.about);
    }
    println!("Examples of scene files are in cases/examples/.");
    println!("Boundary treatments (a scene's `boundary`; a case refuses one it cannot build yet):");
    for (name, about) in sph_cases::treatment::TREATMENTS {
        println!("  {name:<16} {about}");
    }
}

/// All cores (0: rayon's choice), or one per process in a distributed run.
fn default_threads() -> usize {
    #[cfg(feature = "mpi")]
    if distributed::launched() {
        return 1;
    }
    0
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    progress::catch_interrupts();
    // Run the whole command on a worker of the pool: parallel loops started from a worker are
    // shared by work stealing, without waking a sleeping thread from outside at every step.
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(cli.threads.unwrap_or(default_threads()))
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: --threads: {e}");
            return ExitCode::from(2);
        }
    };
    let registry = Registry::builtin();
    #[cfg(feature = "mpi")]
    if distributed::launched() && !matches!(cli.command, Command::Run(_) | Command::Resume(_)) {
        // N copies of any other command would write the same files at once.
        eprintln!(
            "error: under mpirun only `sph run` and `sph resume` run (distributed); run the others on one process"
        );
        return ExitCode::from(2);
    }
    let result = pool.install(|| match cli.command {
        Command::List => {
            list(&registry);
            Ok(())
        }
        Command::Run(args) => run::run(&registry, args),
        Command::Report(args) => run::report(&registry, args),
        Command::Resume(args) => run::resume(&registry, args),
        Command::Validate(args) => validate::validate(&registry, args),
        Command::Bench(args) => bench::bench(&registry, args),
        Command::Matrix(args) => matrix::matrix(args),
        Command::Inspect(args) => inspect::inspect(&registry, args),
        Command::Compare(args) => compare::compare(args).and_then(|same| {
            if same {
                Ok(())
            } else {
                Err(Failure::other("the logs differ"))
            }
        }),
        Command::Replay(args) => replay::replay(&registry, args),
        Command::Export(args) => export::export(args),
        Command::Chart(args) => chart(&registry, args),
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}
