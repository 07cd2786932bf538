//! `sph chart cavity A.csv B.csv ...`: the cavity's speed-against-accuracy chart (pareto.png)
//! from the cavity.csv rows of any number of runs and sweeps, so that a resolution study can be
//! run in pieces (one `sph run cavity --set n=...` per size, on whatever machine has the time)
//! and charted as one.

use crate::cavity_report::{pareto_png, ParetoPoint};
use crate::{write_text, Failure};
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};

#[derive(Args, Clone)]
pub struct ChartArgs {
    #[command(subcommand)]
    pub chart: Chart,
}

#[derive(Subcommand, Clone)]
pub enum Chart {
    /// Centreline error against wall time of the Re = 100 cavity runs in cavity.csv files
    /// (pareto.png and pareto.csv); each (treatment, h / dx) is one line.
    Cavity {
        /// cavity.csv files written by `sph run cavity` or `sph run cavity --sweep`.
        #[arg(required = true)]
        csv: Vec<PathBuf>,
        /// Output directory (default: out/cavity-chart).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

pub fn chart(args: ChartArgs) -> Result<(), Failure> {
    match args.chart {
        Chart::Cavity { csv, out } => {
            let out = out.unwrap_or_else(|| crate::default_out("cavity-chart"));
            let mut points = Vec::new();
            for path in &csv {
                points.extend(read_cavity_csv(path)?);
            }
            cavity(&points, &out)
        }
    }
}

/// The rows of one cavity.csv that can be points: Re = 100, steady, not diverged.
pub fn read_cavity_csv(path: &Path) -> Result<Vec<ParetoPoint>, Failure> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
    let mut lines = text.lines().enumerate();
    let Some((_, header)) = lines.next() else {
        return Err(Failure::input(format!("{}: empty file", path.display())));
    };
    let names: Vec<&str> = header.split(',').collect();
    let col = |name: &str| {
        names.iter().position(|n| *n == name).ok_or_else(|| {
            Failure::input(format!(
                "{}:1: no column `{name}` (not a cavity.csv?)",
                path.display()
            ))
        })
    };
    let cols = [
        "n",
        "boundary",
        "re",
        "h_dx",
        "steady",
        "wall_s",
        "u_max_dev",
        "v_max_dev",
        "diverged",
    ]
    .map(col);
    let [n, boundary, re, h_dx, steady, wall_s, u_max, v_max, diverged] = {
        let mut out = [0; 9];
        for (o, c) in out.iter_mut().zip(cols) {
            *o = c?;
        }
        out
    };
    // Optional: files from before the column have no CFL factor.
    let cfl = names.iter().position(|n| *n == "cfl");
    let mut points = Vec::new();
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        let at = |c: usize| -> Result<&str, Failure> {
            fields.get(c).copied().ok_or_else(|| {
                Failure::input(format!(
                    "{}:{}: field `{}` missing ({} fields, the header has {})",
                    path.display(),
                    i + 1,
                    names[c],
                    fields.len(),
                    names.len()
                ))
            })
        };
        let num = |c: usize| parse_field::<f64>(path, i + 1, names[c], at(c)?, "a number");
        let flag = |c: usize| parse_field::<bool>(path, i + 1, names[c], at(c)?, "true or false");
        // Rows that are not points are skipped before their figures are read (a diverged
        // run's may be empty).
        if num(re)? == 100.0 && flag(steady)? && !flag(diverged)? {
            points.push(ParetoPoint {
                boundary: at(boundary)?.to_string(),
                h_dx: num(h_dx)?,
                cfl: cfl.map(num).transpose()?,
                n: num(n)? as usize,
                wall_s: num(wall_s)?,
                error: num(u_max)?.max(num(v_max)?),
            });
        }
    }
    Ok(points)
}

/// A CSV field's value, or an error naming the file, line and field.
fn parse_field<T: std::str::FromStr>(
    path: &Path,
    line: usize,
    name: &str,
    s: &str,
    what: &str,
) -> Result<T, Failure> {
    s.parse().map_err(|_| {
        Failure::input(format!(
            "{}:{line}: field `{name}`: `{s}` is not {what}",
            path.display()
        ))
    })
}

/// pareto.png and pareto.csv of the points, and the table on stdout.
pub fn cavity(points: &[ParetoPoint], out: &Path) -> Result<(), Failure> {
    std::fs::create_dir_all(out).map_err(|e| Failure::other(format!("{}: {e}", out.display())))?;
    let mut sorted = points.to_vec();
    sorted.sort_by(|a, b| {
        let key = |p: &ParetoPoint| {
            (
                p.boundary.clone(),
                p.h_dx.to_bits(),
                p.cfl.map(f64::to_bits),
                p.n,
                p.wall_s.to_bits(),
            )
        };
        key(a).cmp(&key(b))
    });
    let mut csv = String::from("boundary,h_dx,cfl,n,wall_s,centreline_error\n");
    println!("| treatment | h / dx | cfl | n | wall time (s) | centreline error (/ U) |");
    println!("|---|---|---|---|---|---|");
    for p in &sorted {
        let cfl = p.cfl.map(|c| c.to_string()).unwrap_or_default();
        csv.push_str(&format!(
            "{},{},{cfl},{},{:.3},{:.5}\n",
            p.boundary, p.h_dx, p.n, p.wall_s, p.error
        ));
        println!(
            "| {} | {} | {cfl} | {} | {:.1} | {:.4} |",
            p.boundary, p.h_dx, p.n, p.wall_s, p.error
        );
    }
    write_text(&out.join("pareto.csv"), &csv)?;
    pareto_png(&out.join("pareto.png"), &sorted)?;
    println!(
        "wrote {}/pareto.png, pareto.csv ({} points)",
        out.display(),
        sorted.len()
    );
    Ok(())
}
