//! The library's entry points for running a scene, reporting a logged run and resuming one:
//! `sph run`, `sph report` and `sph resume` are these with a command line around them.

use crate::failure::Failure;
use crate::registry::{scene_of_log, AnyScene, Registry};
use crate::report::Outputs;
use sph_engine::log::{LogReader, LoggedStats, Recorder, RecorderOptions, RunRecord};
use sph_engine::prelude::*;
use std::path::Path;
use std::time::Instant;

/// What a run shows while it goes, and how it is stopped early (Ctrl-C).
pub trait Progress: Sync {
    fn start(&self, _t_end: f64) {}
    /// After each step; false stops the run as interrupted.
    fn step(&self, _clock: &Clock) -> bool {
        true
    }
    fn finish(&self) {}
}

/// No progress shown; never interrupts.
pub struct Quiet;
impl Progress for Quiet {}

/// A finished run: the simulation at its end, its record, how it ended.
pub struct RunOutcome {
    pub sim: Simulation,
    /// Wall time, steps, particle counts, the end (also in the log's run record).
    pub record: RunRecord,
    pub end: RunEnd,
    /// The divergence that stopped the run, if any (the log is complete up to it).
    pub error: Option<SimError>,
}

impl RunOutcome {
    pub fn interrupted(&self) -> bool {
        self.end == RunEnd::Stopped("interrupted".into())
    }
}

/// Step `sim` to `t_end`, showing `progress`; `finish` is always called (after the run record
/// is in place, so that the recorder writes it), so the log is complete even when the run
/// diverges. A divergence is returned in the outcome; other failures are errors.
pub fn execute(
    mut sim: Simulation,
    t_end: f64,
    progress: &dyn Progress,
) -> Result<RunOutcome, Failure> {
    let active = sim.world.query::<&TemperatureRate>().iter().len()
        + sim.world.query::<&Fluid>().iter().len();
    let total = sim.world.query::<&Position>().iter().len();
    let step0 = sim.clock().step;
    progress.start(t_end);
    let t0 = Instant::now();
    let result = sim.run_while(t_end, |c| progress.step(c));
    let wall_s = t0.elapsed().as_secs_f64();
    progress.finish();
    let steps = sim.clock().step - step0;
    conclude(sim, result, wall_s, steps, (active, total))
}

/// The end of [`execute`] (and of a distributed run, whose particles are counted on all its
/// processes): the run record from how the stepping ended, then every system's `finish`.
pub fn conclude(
    mut sim: Simulation,
    result: SimResult<RunEnd>,
    wall_s: f64,
    steps: u64,
    (active, total): (usize, usize),
) -> Result<RunOutcome, Failure> {
    let (end, error) = match result {
        Ok(end) => (end, None),
        Err(e @ SimError::Diverged { .. }) => (RunEnd::Stopped("diverged".into()), Some(e)),
        Err(e) => {
            let _ = sim.finish();
            return Err(e.into());
        }
    };
    let record = RunRecord {
        wall_s,
        steps,
        active,
        total,
        threads: rayon::current_num_threads(),
        end: match &end {
            RunEnd::EndTime => "t_end".into(),
            RunEnd::Stopped(why) if why == "diverged" || why == "interrupted" => why.clone(),
            RunEnd::Stopped(why) => format!("stopped: {why}"),
        },
        error: error.as_ref().map(|e| e.to_string()),
        diverged_at_step: match &error {
            Some(SimError::Diverged { step, .. }) => Some(*step),
            _ => None,
        },
        results: Default::default(),
    };
    sim.resources.insert(record.clone());
    sim.finish()?;
    Ok(RunOutcome {
        sim,
        record,
        end,
        error,
    })
}

/// Build and start the scene, record it to `log` (the frames, the stats, the run record and,
/// if asked, the Foxglove point cloud) and run it. A scene refused at the start (a time step
/// above the bound, say) is an error before anything is written.
pub fn run_recorded(
    scene: &dyn AnyScene,
    log: &Path,
    point_cloud: bool,
    progress: &dyn Progress,
) -> Result<RunOutcome, Failure> {
    let mut sim = scene.build()?;
    sim.start()?;
    add_recorder(&mut sim, scene, log, point_cloud)?;
    execute(sim, scene.t_end(), progress)
}

/// Add the MCAP recorder of `scene` writing to `log` (it logs the first frame at once).
pub fn add_recorder(
    sim: &mut Simulation,
    scene: &dyn AnyScene,
    log: &Path,
    point_cloud: bool,
) -> Result<(), Failure> {
    let mut rec = Recorder::create(RecorderOptions {
        path: log.to_path_buf(),
        frame_every: scene.frame_every().max(1),
        stats_every: scene.stats_every().max(1),
        scene_name: scene.case_name().to_string(),
        scene_ron: scene.to_ron(),
        point_cloud: point_cloud.then(|| scene.cloud_field()),
    })?;
    rec.start(&mut sim.world, &mut sim.resources)?;
    sim.add_system(Stage::Record, rec);
    Ok(())
}

/// Print the figures of the run logged at `log` and write its outputs into `out` (refused if
/// they would replace files there, unless `force`): what `sph run` does after a run and `sph
/// report` does for any log. Returns the files written.
pub fn report(
    registry: &Registry,
    log: &Path,
    out: &Path,
    force: bool,
) -> Result<Vec<String>, Failure> {
    let reader = LogReader::open(log)?;
    let scene = scene_of_log(registry, &reader)?;
    let mut outputs = Outputs::new(out, force)?;
    scene.report(reader, &mut outputs)?;
    outputs.commit()
}

/// A log to go on from: its scene (with the new end time, if any) and the frame to restore.
pub struct Restart {
    pub scene: Box<dyn AnyScene>,
    pub info: FrameInfo,
    reader: LogReader,
    k: usize,
}

impl Restart {
    /// The frame `frame` (default: the last) of the log at `log`, to run on until `until`
    /// (default: the scene's end time).
    pub fn open(
        registry: &Registry,
        log: &Path,
        frame: Option<usize>,
        until: Option<f64>,
    ) -> Result<Self, Failure> {
        let reader = LogReader::open(log)?;
        let mut scene = scene_of_log(registry, &reader)?;
        if let Some(t) = until {
            scene.set_t_end(t);
        }
        let frames = reader.frames();
        let k = frame.unwrap_or(frames.len().saturating_sub(1));
        let info = *frames.get(k).ok_or_else(|| {
            Failure::input(format!(
                "{}: no frame {k}: the log has {} frames",
                log.display(),
                frames.len()
            ))
        })?;
        Ok(Restart {
            scene,
            info,
            reader,
            k,
        })
    }

    /// The scene built, its particles and clock those of the frame, started.
    pub fn build(&self) -> Result<Simulation, Failure> {
        let mut sim = self.scene.build()?;
        let (world, clock) = self.reader.load_world(sim.registry(), self.k)?;
        sim.restore(world, clock);
        // What systems derived from the steps before (their logged stats) for their own histories.
        sim.resources
            .insert(LoggedStats::before(self.reader.stats(), clock.step));
        sim.start()?;
        Ok(sim)
    }
}

/// Restore the state at frame `frame` (default: the last) of the log at `log` and run on until
/// `until` (default: the scene's end time), logging to `new_log`; the new log's frames after the
/// restored one equal, bit for bit, those the uninterrupted run logged.
pub fn resume(
    registry: &Registry,
    log: &Path,
    frame: Option<usize>,
    until: Option<f64>,
    new_log: &Path,
    progress: &dyn Progress,
) -> Result<(Box<dyn AnyScene>, RunOutcome, FrameInfo), Failure> {
    let restart = Restart::open(registry, log, frame, until)?;
    let mut sim = restart.build()?;
    add_recorder(&mut sim, restart.scene.as_ref(), new_log, true)?;
    let outcome = execute(sim, restart.scene.t_end(), progress)?;
    Ok((restart.scene, outcome, restart.info))
}

pub use sph_engine::log::FrameInfo;
