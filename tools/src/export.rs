//! `sph export LOG --format vtk|csv`: a log's frames as files other tools open. VTK: one
//! `particles_NNNNN.vtu` per frame (vertices; every logged field as Float64 point data, kind and
//! id as integers), the walls as `walls_NNNNN.vtp` (poly lines), and `particles.pvd` /
//! `walls.pvd` listing them with their simulated times, so that ParaView opens the run as one
//! time series. CSV: one `particles_NNNNN.csv` per frame. Files are staged and moved into place
//! at the end, so a failed export leaves nothing half written.

use crate::frame_table::FrameTable;
use clap::Args;
use sph_cases::Failure;
use sph_engine::log::{decode_raw_frame, LogReader, WallLine};
use std::path::{Path, PathBuf};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataArray, DataSet, ElementType, IOBuffer,
    PolyDataPiece, UnstructuredGridPiece, Version, VertexNumbers, Vtk,
};

#[derive(Args, Clone)]
pub struct ExportArgs {
    /// The log (`run.mcap`, or the `.part` of a killed run: its complete frames are exported).
    pub log: PathBuf,
    #[arg(long, value_enum)]
    pub format: Format,
    /// The folder to write into (default: `vtk/` or `csv/` beside the log).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Export every K-th frame (the last frame is always exported).
    #[arg(long, default_value_t = 1)]
    pub every: usize,
    /// Only these logged fields (comma separated; positions, kind and id always come).
    #[arg(long, value_delimiter = ',')]
    pub fields: Vec<String>,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq)]
pub enum Format {
    /// VTK XML (.vtu, .vtp and .pvd collections) for ParaView.
    Vtk,
    /// One CSV per frame.
    Csv,
}

pub fn export(args: ExportArgs) -> Result<(), Failure> {
    if args.every == 0 {
        return Err(Failure::input("--every must be at least 1"));
    }
    let log = LogReader::open(&args.log)?;
    let frames = log.frames();
    if frames.is_empty() {
        return Err(Failure::input(format!(
            "{}: the log holds no complete frame to export",
            args.log.display()
        )));
    }
    if let Some(why) = &log.truncated {
        eprintln!(
            "warning: {} ends early ({why}): exporting its {} complete frames",
            args.log.display(),
            frames.len()
        );
    }
    let out = args.out.clone().unwrap_or_else(|| {
        let dir = args.log.parent().unwrap_or(Path::new("."));
        dir.join(match args.format {
            Format::Vtk => "vtk",
            Format::Csv => "csv",
        })
    });
    let chosen: Vec<usize> = (0..frames.len())
        .filter(|&k| k % args.every == 0 || k + 1 == frames.len())
        .collect();
    let width = frames.len().saturating_sub(1).to_string().len().max(5);
    let stage = Stage::new(&out)?;
    let mut particles = Vec::new();
    let mut walls = Vec::new();
    for &k in &chosen {
        let bytes = log.frame_bytes(k).expect("k is a frame index");
        let raw = decode_raw_frame(bytes)
            .map_err(|m| Failure::input(format!("{}: frame {k}: {m}", args.log.display())))?;
        let table = FrameTable::new(&raw, &args.fields)
            .map_err(|m| Failure::input(format!("{}: frame {k}: {m}", args.log.display())))?;
        let name = format!("particles_{k:0width$}");
        match args.format {
            Format::Csv => stage.write(&format!("{name}.csv"), table.csv().as_bytes())?,
            Format::Vtk => {
                let file = format!("{name}.vtu");
                stage.write(&file, &vtu(&table)?)?;
                particles.push((raw.time, file));
                let lines = log.walls_at(raw.time);
                if !lines.is_empty() {
                    let file = format!("walls_{k:0width$}.vtp");
                    stage.write(&file, &vtp(lines)?)?;
                    walls.push((raw.time, file));
                }
            }
        }
    }
    if args.format == Format::Vtk {
        stage.write("particles.pvd", pvd(&particles).as_bytes())?;
        if !walls.is_empty() {
            stage.write("walls.pvd", pvd(&walls).as_bytes())?;
        }
    }
    let files = stage.commit()?;
    let what = match args.format {
        Format::Vtk => "open particles.pvd in ParaView",
        Format::Csv => "one CSV per frame",
    };
    println!(
        "exported {} of {} frames to {} ({files} files; {what})",
        chosen.len(),
        frames.len(),
        out.display()
    );
    Ok(())
}

fn vtk_err(e: impl std::fmt::Display) -> Failure {
    Failure::other(format!("writing VTK: {e}"))
}

fn xml(data: DataSet) -> Result<Vec<u8>, Failure> {
    let vtk = Vtk {
        version: Version::new_xml(1, 0),
        byte_order: ByteOrder::LittleEndian,
        title: String::new(),
        file_path: None,
        data,
    };
    let mut bytes = Vec::new();
    vtk.write_xml(&mut bytes).map_err(vtk_err)?;
    Ok(bytes)
}

/// The particles as vertices, every field as point data.
fn vtu(t: &FrameTable) -> Result<Vec<u8>, Failure> {
    let n = t.len();
    let mut point = vec![
        Attribute::DataArray(DataArray {
            name: "kind".into(),
            elem: ElementType::Scalars {
                num_comp: 1,
                lookup_table: None,
            },
            data: IOBuffer::I32(t.kinds.iter().map(|&k| k as i32).collect()),
        }),
        Attribute::DataArray(DataArray {
            name: "id".into(),
            elem: ElementType::Generic(1),
            data: IOBuffer::I64(t.ids.clone()),
        }),
    ];
    for f in &t.fields {
        point.push(Attribute::DataArray(DataArray {
            name: f.name.clone(),
            elem: ElementType::Generic(f.labels.len() as u32),
            data: IOBuffer::F64(f.values.clone()),
        }));
    }
    xml(DataSet::inline(UnstructuredGridPiece {
        points: IOBuffer::F64(t.points_3d()),
        cells: Cells {
            cell_verts: VertexNumbers::XML {
                connectivity: (0..n as u64).collect(),
                offsets: (1..=n as u64).collect(),
            },
            types: vec![CellType::Vertex; n],
        },
        data: Attributes {
            point,
            cell: Vec::new(),
        },
    }))
}

/// The walls as poly lines (a closed wall repeats its first vertex), each line's index in the
/// log as cell data `wall`.
fn vtp(lines: &[WallLine]) -> Result<Vec<u8>, Failure> {
    let mut points = Vec::new();
    let (mut connectivity, mut offsets) = (Vec::new(), Vec::new());
    for line in lines {
        let first = (points.len() / 3) as u64;
        for p in &line.points {
            points.extend((0..3).map(|i| p.get(i).copied().unwrap_or(0.0)));
        }
        connectivity.extend(first..first + line.points.len() as u64);
        if line.closed {
            connectivity.push(first);
        }
        offsets.push(connectivity.len() as u64);
    }
    xml(DataSet::inline(PolyDataPiece {
        points: IOBuffer::F64(points),
        verts: None,
        lines: Some(VertexNumbers::XML {
            connectivity,
            offsets,
        }),
        polys: None,
        strips: None,
        data: Attributes {
            point: Vec::new(),
            cell: vec![Attribute::DataArray(DataArray {
                name: "wall".into(),
                elem: ElementType::Generic(1),
                data: IOBuffer::I32((0..lines.len() as i32).collect()),
            })],
        },
    }))
}

/// A ParaView collection: the files with their simulated times (written in full precision).
fn pvd(files: &[(f64, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, f) in files {
        s.push_str(&format!(
            "    <DataSet timestep=\"{t:?}\" group=\"\" part=\"0\" file=\"{f}\"/>\n"
        ));
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    s
}

/// Files written into a hidden folder inside the destination and moved into place together
/// (replacing an earlier export's files there, so that no stale frame outlives its series).
struct Stage {
    out: PathBuf,
    dir: PathBuf,
    /// The destination did not exist before: a failed export removes it again.
    created: bool,
    committed: bool,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> Failure + '_ {
    move |e| Failure::other(format!("{}: {e}", path.display()))
}

/// A file an export writes (and so may replace).
fn exported(name: &str) -> bool {
    let ours = name.starts_with("particles_") || name.starts_with("walls_");
    (ours && [".vtu", ".vtp", ".csv"].iter().any(|e| name.ends_with(e)))
        || name == "particles.pvd"
        || name == "walls.pvd"
}

impl Stage {
    fn new(out: &Path) -> Result<Self, Failure> {
        let dir = out.join(".sph-export.part");
        let created = !out.exists();
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(io_err(&dir))?;
        }
        std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
        Ok(Stage {
            out: out.to_path_buf(),
            dir,
            created,
            committed: false,
        })
    }

    fn write(&self, name: &str, bytes: &[u8]) -> Result<(), Failure> {
        let path = self.dir.join(name);
        std::fs::write(&path, bytes).map_err(io_err(&path))
    }

    fn names(dir: &Path) -> Result<Vec<String>, Failure> {
        let list: std::io::Result<Vec<String>> = std::fs::read_dir(dir).and_then(|d| {
            d.map(|e| e.map(|e| e.file_name().to_string_lossy().into_owned()))
                .collect()
        });
        list.map_err(io_err(dir))
    }

    /// Move every staged file into the destination; returns how many.
    fn commit(mut self) -> Result<usize, Failure> {
        for old in Self::names(&self.out)?.iter().filter(|n| exported(n)) {
            let path = self.out.join(old);
            std::fs::remove_file(&path).map_err(io_err(&path))?;
        }
        let names = Self::names(&self.dir)?;
        for name in &names {
            let to = self.out.join(name);
            std::fs::rename(self.dir.join(name), &to).map_err(io_err(&to))?;
        }
        self.committed = true;
        Ok(names.len())
    }
}

impl Drop for Stage {
    /// Whatever happened, the staging folder goes (empty after a commit), and a destination
    /// made for an export that failed.
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
        if self.created && !self.committed {
            let _ = std::fs::remove_dir(&self.out);
        }
    }
}
