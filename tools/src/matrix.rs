//! `sph matrix`: every boundary treatment on every fluid case (sph_cases::matrix), its table and
//! charts.

use clap::Args;
use sph_cases::matrix::{self, MatrixOptions, Row, CASES};
use sph_cases::{Failure, Outputs};
use std::path::PathBuf;

#[derive(Args, Clone)]
pub struct MatrixArgs {
    /// The cases (comma separated; default: still-water, cavity, dam-break, sloped-tank).
    #[arg(long, value_delimiter = ',')]
    pub cases: Vec<String>,
    /// The treatments by label (comma separated, as matrix.csv writes them; default: all).
    #[arg(long, value_delimiter = ',')]
    pub treatments: Vec<String>,
    /// Resolutions per case, coarse first (at most 2 with --quick, 3 without).
    #[arg(long, default_value_t = 3)]
    pub levels: usize,
    /// Two coarse resolutions and shortened runs (a few minutes).
    #[arg(long)]
    pub quick: bool,
    /// The folder for matrix.csv, matrix.png, stability.png and the runs' logs (runs/).
    #[arg(long)]
    pub out: PathBuf,
    /// Replace the outputs of an earlier matrix in --out.
    #[arg(long)]
    pub force: bool,
}

fn show(r: &Row) {
    let value = r
        .value
        .map(|v| format!("{v:.4e}"))
        .unwrap_or_else(|| "-".into());
    println!(
        "{:<12} {:<26} dx {:<8} {:>6} particles {:>8.2} s  {} = {value}  {}{}",
        r.case,
        r.treatment,
        if r.dx.is_finite() {
            format!("{:.4}", r.dx)
        } else {
            "-".into()
        },
        r.particles,
        r.wall_s,
        r.metric,
        r.outcome,
        if r.reason.is_empty() {
            String::new()
        } else {
            format!(" ({})", r.reason)
        }
    );
}

pub fn matrix(args: MatrixArgs) -> Result<(), Failure> {
    let cases = if args.cases.is_empty() {
        CASES.iter().map(|c| c.to_string()).collect()
    } else {
        args.cases.clone()
    };
    for c in &cases {
        if !CASES.contains(&c.as_str()) {
            return Err(Failure::input(format!(
                "--cases: no case `{c}` in the matrix (it has {})",
                CASES.join(", ")
            )));
        }
    }
    // Refuse to replace an earlier matrix before running anything.
    let earlier = ["matrix.csv", "matrix.png", "stability.png"]
        .iter()
        .map(|n| args.out.join(n))
        .find(|p| p.exists());
    if let (Some(p), false) = (earlier, args.force) {
        return Err(Failure::input(format!(
            "{} exists (an earlier matrix's); pass --force to replace it, or --out DIR to write elsewhere",
            p.display()
        )));
    }
    let mut out = Outputs::new(&args.out, args.force)?;
    let opts = MatrixOptions {
        cases: cases.clone(),
        treatments: args.treatments.clone(),
        levels: args.levels,
        quick: args.quick,
        out: args.out.clone(),
    };
    let rows = matrix::run(&opts, &show)?;
    out.text("matrix.csv", &matrix::csv(&rows))?;
    let (m, s) = (out.path("matrix.png"), out.path("stability.png"));
    matrix::charts(&rows, &cases, &m, &s)?;
    let written = out.commit()?;
    println!("wrote {}: {}", args.out.display(), written.join(", "));
    Ok(())
}
