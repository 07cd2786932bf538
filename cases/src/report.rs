//! What a report reads and where it writes: a finished run as its log holds it ([`RunLog`]),
//! and the outputs of a report, staged and moved into place together ([`Outputs`]).

use crate::case::{Case, Scene};
use crate::failure::Failure;
use serde_json::Value;
use sph_engine::log::{LogReader, RunRecord};
use sph_engine::prelude::*;
use std::path::{Path, PathBuf};

/// A finished run, read back from its log: the scene, the stats channel, the run record and the
/// last frame as a world. Everything a report knows of a run comes from here.
pub struct RunLog<C> {
    pub scene: Scene<C>,
    pub reader: LogReader,
    /// The run record (wall time, steps, how the run ended, the systems' results); a log
    /// without one (a killed run's) reads as an empty record.
    pub record: RunRecord,
    /// The particles of the last frame, and its clock.
    pub world: World,
    pub clock: Clock,
    /// The simulation the scene builds, whose registry knows the frames' components.
    sim: Simulation,
}

impl<C: Case> RunLog<C> {
    /// Read the run of `scene` from its log.
    pub fn new(scene: Scene<C>, reader: LogReader) -> Result<Self, Failure> {
        let sim = C::build(&scene)?;
        let frames = reader.frames();
        let Some(last) = frames.last() else {
            return Err(Failure::input(format!(
                "{}: the log holds no frame",
                reader.path.display()
            )));
        };
        let (world, clock) = reader.load_world(sim.registry(), last.index)?;
        let record = reader.run_record().cloned().unwrap_or_default();
        Ok(RunLog {
            scene,
            reader,
            record,
            world,
            clock,
            sim,
        })
    }

    /// Open the log at `path` as a run of case C.
    pub fn open(path: &Path) -> Result<Self, Failure> {
        let reader = LogReader::open(path)?;
        let scene = crate::registry::scene_of_log(&single::<C>(), &reader)?;
        let scene = scene
            .as_any()
            .downcast_ref::<Scene<C>>()
            .expect("a registry of one case gives scenes of that case")
            .clone();
        RunLog::new(scene, reader)
    }

    /// The case's parameters.
    pub fn params(&self) -> &C {
        &self.scene.case
    }

    /// The stats channel, one JSON object per logged step.
    pub fn stats(&self) -> &[Value] {
        self.reader.stats()
    }

    /// (time, value) of a stat at every logged step that has it.
    pub fn series(&self, key: &str) -> Vec<(f64, f64)> {
        self.stats()
            .iter()
            .filter_map(|s| Some((s["time"].as_f64()?, s[key].as_f64()?)))
            .collect()
    }

    /// The last logged value of a stat.
    pub fn last_stat(&self, key: &str) -> Option<f64> {
        self.stats().iter().rev().find_map(|s| s[key].as_f64())
    }

    /// A named result of the run record.
    pub fn result<T: serde::de::DeserializeOwned>(&self, name: &str) -> Option<T> {
        self.record.result(name)
    }

    /// The frame logged at `step`, as a world.
    pub fn frame_at_step(&self, step: u64) -> Result<Option<(World, Clock)>, Failure> {
        match self.reader.frames().iter().find(|f| f.step == step) {
            Some(f) => Ok(Some(self.reader.load_world(self.sim.registry(), f.index)?)),
            None => Ok(None),
        }
    }

    /// The component registry of the case's simulation, for [`LogReader::load_world`] of any
    /// frame.
    pub fn sim_registry(&self) -> &ComponentRegistry {
        self.sim.registry()
    }

    /// The divergence that ended the run, if it diverged.
    pub fn diverged(&self) -> Option<&str> {
        self.record.error.as_deref()
    }

    /// Particles whose state is integrated, and all particles (from the run record, or
    /// counted in the last frame if the log has none).
    pub fn counts(&self) -> (usize, usize) {
        if self.record.total > 0 {
            (self.record.active, self.record.total)
        } else {
            let active = self.world.query::<&TemperatureRate>().iter().len()
                + self.world.query::<&Fluid>().iter().len();
            (active, self.world.query::<&Position>().iter().len())
        }
    }
}

fn single<C: Case>() -> crate::Registry {
    let mut r = crate::Registry::new();
    r.register::<C>();
    r
}

/// The outputs of a report: each is written under a staging folder inside `dir`, and all are
/// moved into `dir` when the report is done, so that a failed report leaves nothing half
/// written and a refusal to replace earlier outputs is decided before any is touched.
pub struct Outputs {
    dir: PathBuf,
    stage: PathBuf,
    names: Vec<String>,
    force: bool,
    /// `dir` did not exist before: removed again if nothing is moved into it.
    created: bool,
}

impl Outputs {
    /// Outputs into `dir` (created if needed); `force`: replace files already there.
    pub fn new(dir: &Path, force: bool) -> Result<Self, Failure> {
        let created = !dir.exists();
        std::fs::create_dir_all(dir)
            .map_err(|e| Failure::other(format!("{}: {e}", dir.display())))?;
        let stage = dir.join(format!(".sph-outputs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&stage);
        std::fs::create_dir_all(&stage)
            .map_err(|e| Failure::other(format!("{}: {e}", stage.display())))?;
        Ok(Outputs {
            dir: dir.to_path_buf(),
            stage,
            names: Vec::new(),
            force,
            created,
        })
    }

    /// The folder the outputs go to.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Where to write the output `name` (a file name, no folders) now.
    pub fn path(&mut self, name: &str) -> PathBuf {
        if !self.names.iter().any(|n| n == name) {
            self.names.push(name.to_string());
        }
        self.stage.join(name)
    }

    /// Write a text output.
    pub fn text(&mut self, name: &str, text: &str) -> Result<(), Failure> {
        let p = self.path(name);
        std::fs::write(&p, text).map_err(|e| Failure::other(format!("{}: {e}", p.display())))
    }

    /// The outputs written so far, in the order first written.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Move the outputs into place; refused, with nothing moved, if one would replace a file
    /// and `force` is not set. Returns their names.
    pub fn commit(self) -> Result<Vec<String>, Failure> {
        let result = self.move_all();
        let _ = std::fs::remove_dir_all(&self.stage);
        result.map(|()| self.names.clone())
    }

    fn move_all(&self) -> Result<(), Failure> {
        let written: Vec<&String> = self
            .names
            .iter()
            .filter(|n| self.stage.join(n).exists())
            .collect();
        if !self.force {
            if let Some(n) = written.iter().find(|n| self.dir.join(n).exists()) {
                return Err(Failure::input(format!(
                    "{} exists (an earlier report's); pass --force to replace the outputs, or --out DIR to write elsewhere",
                    self.dir.join(n).display()
                )));
            }
        }
        for n in written {
            let (from, to) = (self.stage.join(n), self.dir.join(n));
            std::fs::rename(&from, &to)
                .map_err(|e| Failure::other(format!("{}: {e}", to.display())))?;
        }
        Ok(())
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.stage);
        if self.created {
            // Only if empty: nothing was written (a refusal, a failed report).
            let _ = std::fs::remove_dir(&self.dir);
        }
    }
}

/// Put the fluid's smallest time-step bound of the run (`StepBound`, met at every step, not only
/// at the logged ones) into the run's results as `dt_bound_min`: for a diagnostics system's
/// `finish`.
pub fn record_step_bound(res: &mut Resources) {
    if let Some(b) = res.get::<sph_systems::fluid::timestep::StepBound>() {
        let min = b.min_bound;
        res.get_or_default::<sph_engine::log::Results>()
            .set("dt_bound_min", &min);
    }
}
