//! `sph chart cavity A.csv B.csv ...`: the cavity's speed-against-accuracy chart (pareto.png)
//! from the cavity.csv rows of any number of runs and sweeps, so that a resolution study can be
//! run in pieces (one `sph run cavity --set n=...` per size, on whatever machine has the time)
//! and charted as one. `sph chart dam-break A.csv ...`: the dam break's resolution study
//! (convergence.png, cost.png) from the dam-break.csv files of its sweeps.

use crate::cavity_report::{pareto_png, ParetoPoint};
use crate::dam_break_report::{resolution_charts, Geometry, ResolutionPoint};
use crate::{write_text, Failure};
use clap::{Args, Subcommand};
use sph_cases::dam_break::Boundary;
use sph_systems::dynamic_boundary::BoundaryDensityModel;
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
    /// The dam break's resolution study from dam-break.csv files of `sph run dam-break
    /// --sweep` (convergence.png: the front at 0.4 s against dx; cost.png: wall time against
    /// the front's difference from the finest geometric run).
    DamBreak {
        #[arg(required = true)]
        csv: Vec<PathBuf>,
        /// Output directory (default: out/dam-break-chart).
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
        Chart::DamBreak { csv, out } => {
            let out = out.unwrap_or_else(|| crate::default_out("dam-break-chart"));
            let mut points = Vec::new();
            for path in &csv {
                points.extend(read_dam_break_csv(path)?);
            }
            let written = resolution_charts(&points, &out)?;
            println!(
                "wrote {}/{} ({} points)",
                out.display(),
                written.join(", "),
                points.len()
            );
            Ok(())
        }
    }
}

/// A CSV file read for charting: its header and rows, with errors that name the file, the
/// line and the field.
struct Table {
    path: PathBuf,
    names: Vec<String>,
    /// (line number, fields) per non-empty row.
    rows: Vec<(usize, Vec<String>)>,
}

impl Table {
    fn read(path: &Path) -> Result<Table, Failure> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
        let mut lines = text.lines().enumerate();
        let Some((_, header)) = lines.next() else {
            return Err(Failure::input(format!("{}: empty file", path.display())));
        };
        Ok(Table {
            path: path.to_path_buf(),
            names: header.split(',').map(str::to_string).collect(),
            rows: lines
                .filter(|(_, l)| !l.trim().is_empty())
                .map(|(i, l)| (i + 1, l.split(',').map(str::to_string).collect()))
                .collect(),
        })
    }

    /// The index of column `name`; `what` names the file it is expected in ("a cavity.csv").
    fn col(&self, name: &str, what: &str) -> Result<usize, Failure> {
        self.names.iter().position(|n| n == name).ok_or_else(|| {
            Failure::input(format!(
                "{}:1: no column `{name}` (not {what}?)",
                self.path.display()
            ))
        })
    }

    /// Column `c` of row `r` as text.
    fn text<'t>(&'t self, r: &'t (usize, Vec<String>), c: usize) -> Result<&'t str, Failure> {
        r.1.get(c).map(String::as_str).ok_or_else(|| {
            Failure::input(format!(
                "{}:{}: field `{}` missing ({} fields, the header has {})",
                self.path.display(),
                r.0,
                self.names[c],
                r.1.len(),
                self.names.len()
            ))
        })
    }

    fn parse<T: std::str::FromStr>(
        &self,
        r: &(usize, Vec<String>),
        c: usize,
        what: &str,
    ) -> Result<T, Failure> {
        let s = self.text(r, c)?;
        s.parse().map_err(|_| {
            Failure::input(format!(
                "{}:{}: field `{}`: `{s}` is not {what}",
                self.path.display(),
                r.0,
                self.names[c]
            ))
        })
    }

    fn num(&self, r: &(usize, Vec<String>), c: usize) -> Result<f64, Failure> {
        self.parse(r, c, "a number")
    }

    fn flag(&self, r: &(usize, Vec<String>), c: usize) -> Result<bool, Failure> {
        self.parse(r, c, "true or false")
    }
}

/// The rows of one cavity.csv that can be points: Re = 100, steady, not diverged.
pub fn read_cavity_csv(path: &Path) -> Result<Vec<ParetoPoint>, Failure> {
    let t = Table::read(path)?;
    let col = |name| t.col(name, "a cavity.csv");
    let (n, boundary, re, h_dx, steady) = (
        col("n")?,
        col("boundary")?,
        col("re")?,
        col("h_dx")?,
        col("steady")?,
    );
    let (wall_s, u_max, v_max, diverged) = (
        col("wall_s")?,
        col("u_max_dev")?,
        col("v_max_dev")?,
        col("diverged")?,
    );
    // Optional: files from before the column have no CFL factor.
    let cfl = t.names.iter().position(|n| n == "cfl");
    let mut points = Vec::new();
    for r in &t.rows {
        // Rows that are not points are skipped before their figures are read (a diverged
        // run's may be empty).
        if t.num(r, re)? == 100.0 && t.flag(r, steady)? && !t.flag(r, diverged)? {
            points.push(ParetoPoint {
                boundary: t.text(r, boundary)?.to_string(),
                h_dx: t.num(r, h_dx)?,
                cfl: cfl.map(|c| t.num(r, c)).transpose()?,
                n: t.num(r, n)? as usize,
                wall_s: t.num(r, wall_s)?,
                error: t.num(r, u_max)?.max(t.num(r, v_max)?),
            });
        }
    }
    Ok(points)
}

/// The rows of one dam-break.csv (from `sph run dam-break --sweep`) that belong to its
/// resolution study: the two runs at the scene's spacings ("geometric", "dynamic") and those
/// of `sweep_dx` ("geometric dx=...", "dynamic dx=..."), when they reached 0.4 s.
pub fn read_dam_break_csv(path: &Path) -> Result<Vec<ResolutionPoint>, Failure> {
    let t = Table::read(path)?;
    let col = |name| {
        t.col(
            name,
            "a dam-break.csv written by `sph run dam-break --sweep`",
        )
    };
    let (label, boundary, dx, wall_s, front, diverged) = (
        col("label")?,
        col("boundary")?,
        col("dx_m")?,
        col("wall_s")?,
        col("front_at_0.4_m")?,
        col("diverged")?,
    );
    // Optional: files from before these columns are of the built-in scene, with continuity
    // walls.
    let geometry_cols = [
        "column_width_m",
        "column_height_m",
        "tank_width_m",
        "tank_height_m",
        "gravity",
    ]
    .map(|n| t.names.iter().position(|c| c == n));
    let density = t.names.iter().position(|c| c == "wall_density");
    let mut points = Vec::new();
    for r in &t.rows {
        let l = t.text(r, label)?;
        let in_study = ["geometric", "dynamic"]
            .iter()
            .any(|b| l == *b || l.starts_with(&format!("{b} dx=")));
        if !in_study || !t.text(r, diverged)?.is_empty() || t.text(r, front)?.is_empty() {
            continue;
        }
        let boundary = match t.text(r, boundary)? {
            "geometric" => Boundary::Geometric,
            "dynamic" => Boundary::Dynamic,
            other => {
                return Err(Failure::input(format!(
                    "{}:{}: field `boundary`: `{other}` is not geometric or dynamic",
                    path.display(),
                    r.0
                )))
            }
        };
        let mut geometry = Geometry::BUILT_IN;
        for (c, v) in [
            (geometry_cols[0], &mut geometry.column.0),
            (geometry_cols[1], &mut geometry.column.1),
            (geometry_cols[2], &mut geometry.tank.0),
            (geometry_cols[3], &mut geometry.tank.1),
            (geometry_cols[4], &mut geometry.gravity),
        ] {
            if let Some(c) = c {
                *v = t.num(r, c)?;
            }
        }
        let wall_density = match density.map(|c| t.text(r, c)).transpose()? {
            None | Some("continuity") => BoundaryDensityModel::Continuity,
            Some("ghost_node") => BoundaryDensityModel::GhostNode,
            Some(other) => {
                return Err(Failure::input(format!(
                    "{}:{}: field `wall_density`: `{other}` is not continuity or ghost_node",
                    path.display(),
                    r.0
                )))
            }
        };
        points.push(ResolutionPoint {
            boundary,
            dx: t.num(r, dx)?,
            front_04: t.num(r, front)?,
            wall_s: t.num(r, wall_s)?,
            geometry,
            wall_density,
            source: format!("{}:{}", path.display(), r.0),
        });
    }
    Ok(points)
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
