//! The recorder: a system of the Record stage that writes frames and stats to an MCAP file.
//!
//! The file is written under `NAME.mcap.part` and renamed to `NAME.mcap` when the run ends, so an
//! earlier log is never half overwritten, and a run killed outright leaves a `.part` file that the
//! reader still opens up to its last complete chunk.

use super::foxglove::{
    point_cloud, wall_scene, CloudField, POINT_CLOUD_SCHEMA, POINT_CLOUD_TOPIC,
    SCENE_UPDATE_SCHEMA, SCENE_UPDATE_TOPIC,
};
use super::run_record::{FrameRequest, Results, RunRecord, RUN_SCHEMA, RUN_TOPIC};
use super::schema::*;
use super::walls::{WallOutline, WallsMessage, WALLS_SCHEMA, WALLS_TOPIC};
use super::LOG_FORMAT;
use crate::components::ParticleId;
use crate::error::{SimError, SimResult};
use crate::registry::ComponentRegistry;
use crate::resources::Resources;
use crate::schedule::System;
use crate::simulation::{Clock, ParticleIds, Stats};
use hecs::World;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// What to log and where.
#[derive(Clone, Debug)]
pub struct RecorderOptions {
    pub path: PathBuf,
    /// Log a frame every this many steps (the first and last step are always logged).
    pub frame_every: u64,
    /// Log stats every this many steps.
    pub stats_every: u64,
    pub scene_name: String,
    /// The scene as RON text, stored in the log so that it can be replayed and resumed.
    pub scene_ron: String,
    /// Also write a `foxglove.PointCloud` of the particles, coloured by this field, with each frame.
    pub point_cloud: Option<CloudField>,
}

pub struct Recorder {
    opts: RecorderOptions,
    part: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    frame_channel: u16,
    stats_channel: u16,
    run_channel: u16,
    walls_channel: u16,
    cloud_channel: Option<u16>,
    /// The walls for Foxglove's 3D panel (with the point cloud).
    scene_channel: Option<u16>,
    /// The version of the [`WallOutline`] last written (none yet: 0, which no outline has).
    walls_version: u64,
    last_frame_step: Option<u64>,
    last_stats_step: Option<u64>,
    frames: u64,
}

fn log_err(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Log {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Nanoseconds of simulated time, the MCAP log time.
pub fn log_time(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

impl Recorder {
    /// Open `opts.path` + `.part` for writing and write the header, schemas and scene.
    pub fn create(opts: RecorderOptions) -> SimResult<Self> {
        let part = part_path(&opts.path);
        if let Some(dir) = part.parent() {
            if !dir.as_os_str().is_empty() {
                std::fs::create_dir_all(dir).map_err(|source| SimError::Io {
                    path: dir.to_path_buf(),
                    source,
                })?;
            }
        }
        let file = File::create(&part).map_err(|source| SimError::Io {
            path: part.clone(),
            source,
        })?;
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .create(BufWriter::new(file))
            .map_err(|e| log_err(&part, e))?;
        let fs = writer
            .add_schema("sph.Frame", "jsonschema", FRAME_SCHEMA.as_bytes())
            .map_err(|e| log_err(&part, e))?;
        let ss = writer
            .add_schema("sph.Stats", "jsonschema", STATS_SCHEMA.as_bytes())
            .map_err(|e| log_err(&part, e))?;
        let frame_channel = writer
            .add_channel(fs, FRAME_TOPIC, "json", &BTreeMap::new())
            .map_err(|e| log_err(&part, e))?;
        let stats_channel = writer
            .add_channel(ss, STATS_TOPIC, "json", &BTreeMap::new())
            .map_err(|e| log_err(&part, e))?;
        let rs = writer
            .add_schema("sph.Run", "jsonschema", RUN_SCHEMA.as_bytes())
            .map_err(|e| log_err(&part, e))?;
        let run_channel = writer
            .add_channel(rs, RUN_TOPIC, "json", &BTreeMap::new())
            .map_err(|e| log_err(&part, e))?;
        let ws = writer
            .add_schema("sph.Walls", "jsonschema", WALLS_SCHEMA.as_bytes())
            .map_err(|e| log_err(&part, e))?;
        let walls_channel = writer
            .add_channel(ws, WALLS_TOPIC, "json", &BTreeMap::new())
            .map_err(|e| log_err(&part, e))?;
        let (cloud_channel, scene_channel) = match opts.point_cloud {
            Some(_) => {
                let cs = writer
                    .add_schema(
                        "foxglove.PointCloud",
                        "jsonschema",
                        POINT_CLOUD_SCHEMA.as_bytes(),
                    )
                    .map_err(|e| log_err(&part, e))?;
                let cloud = writer
                    .add_channel(cs, POINT_CLOUD_TOPIC, "json", &BTreeMap::new())
                    .map_err(|e| log_err(&part, e))?;
                let us = writer
                    .add_schema(
                        "foxglove.SceneUpdate",
                        "jsonschema",
                        SCENE_UPDATE_SCHEMA.as_bytes(),
                    )
                    .map_err(|e| log_err(&part, e))?;
                let scene = writer
                    .add_channel(us, SCENE_UPDATE_TOPIC, "json", &BTreeMap::new())
                    .map_err(|e| log_err(&part, e))?;
                (Some(cloud), Some(scene))
            }
            None => (None, None),
        };
        let mut meta = BTreeMap::new();
        meta.insert("name".to_string(), opts.scene_name.clone());
        meta.insert("ron".to_string(), opts.scene_ron.clone());
        meta.insert(
            "engine".to_string(),
            format!("sph-engine {}", env!("CARGO_PKG_VERSION")),
        );
        meta.insert("format".to_string(), LOG_FORMAT.to_string());
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "scene".to_string(),
                metadata: meta,
            })
            .map_err(|e| log_err(&part, e))?;
        writer
            .attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: "scene.ron".to_string(),
                media_type: "text/plain".to_string(),
                data: std::borrow::Cow::Borrowed(opts.scene_ron.as_bytes()),
            })
            .map_err(|e| log_err(&part, e))?;
        Ok(Recorder {
            opts,
            part,
            writer: Some(writer),
            frame_channel,
            stats_channel,
            run_channel,
            walls_channel,
            cloud_channel,
            scene_channel,
            walls_version: 0,
            last_frame_step: None,
            last_stats_step: None,
            frames: 0,
        })
    }

    /// Frames written so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    fn write(&mut self, channel: u16, clock: &Clock, data: &[u8]) -> SimResult<()> {
        let w = self
            .writer
            .as_mut()
            .ok_or_else(|| log_err(&self.part, "log already finished"))?;
        let t = log_time(clock.time);
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: clock.step as u32,
                log_time: t,
                publish_time: t,
            },
            data,
        )
        .map_err(|e| log_err(&self.part, e))
    }

    fn log_frame(&mut self, world: &World, res: &Resources) -> SimResult<()> {
        let clock = *res.expect::<Clock>();
        if self.last_frame_step == Some(clock.step) {
            return Ok(());
        }
        let registry = res.expect::<ComponentRegistry>();
        let snap = registry.snapshot(world);
        let bytes = encode_frame(registry, &snap, &clock, next_id(world, res));
        self.write(self.frame_channel, &clock, &bytes)?;
        if let (Some(ch), Some(field)) = (self.cloud_channel, self.opts.point_cloud) {
            let cloud = point_cloud(world, field, clock.time);
            self.write(ch, &clock, &cloud)?;
        }
        self.log_walls(res, &clock)?;
        // Close the chunk: each frame reaches the disk whole, so a killed run's log still
        // holds every frame written before the kill.
        if let Some(w) = self.writer.as_mut() {
            w.flush().map_err(|e| log_err(&self.part, e))?;
        }
        self.last_frame_step = Some(clock.step);
        self.frames += 1;
        Ok(())
    }

    /// The walls, when they are new or have moved since they were last written.
    fn log_walls(&mut self, res: &Resources, clock: &Clock) -> SimResult<()> {
        let Some(outline) = res.get::<WallOutline>() else {
            return Ok(());
        };
        if outline.version() == self.walls_version {
            return Ok(());
        }
        let msg = WallsMessage {
            step: clock.step,
            time: clock.time,
            walls: outline.lines().to_vec(),
        };
        let bytes = serde_json::to_vec(&msg).expect("the walls serialise");
        self.walls_version = outline.version();
        self.write(self.walls_channel, clock, &bytes)?;
        if let Some(ch) = self.scene_channel {
            self.write(ch, clock, &wall_scene(&msg.walls, clock.time))?;
        }
        Ok(())
    }

    fn log_stats(&mut self, res: &Resources) -> SimResult<()> {
        let clock = *res.expect::<Clock>();
        if self.last_stats_step == Some(clock.step) {
            return Ok(());
        }
        let mut obj = serde_json::Map::new();
        obj.insert("step".into(), clock.step.into());
        obj.insert("time".into(), clock.time.into());
        obj.insert("dt".into(), clock.dt.into());
        if let Some(stats) = res.get::<Stats>() {
            for (k, v) in &stats.values {
                // JSON has no NaN or infinity: such values are left out rather than faked.
                if let Some(n) = serde_json::Number::from_f64(*v) {
                    obj.insert(k.clone(), serde_json::Value::Number(n));
                }
            }
        }
        let bytes = serde_json::to_vec(&obj).expect("stats serialise");
        self.write(self.stats_channel, &clock, &bytes)?;
        self.last_stats_step = Some(clock.step);
        Ok(())
    }

    /// The run record (the runner's [`RunRecord`] if it left one, with the systems' [`Results`]).
    fn log_run(&mut self, res: &Resources) -> SimResult<()> {
        let clock = *res.expect::<Clock>();
        let mut record = res.get::<RunRecord>().cloned().unwrap_or_default();
        if let Some(r) = res.get::<Results>() {
            record.results.extend(r.values.clone());
        }
        let bytes = serde_json::to_vec(&record).expect("the run record serialises");
        self.write(self.run_channel, &clock, &bytes)
    }
}

/// The next particle id, where the world's largest id does not tell it (see [`FrameMessage`]).
fn next_id(world: &World, res: &Resources) -> Option<u64> {
    let next = res.get::<ParticleIds>()?.peek();
    let largest = world.query::<&ParticleId>().iter().map(|i| i.0 + 1).max();
    (next > largest.unwrap_or(0)).then_some(next)
}

/// `run.mcap` -> `run.mcap.part`.
pub fn part_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".part");
    PathBuf::from(s)
}

impl System for Recorder {
    fn name(&self) -> &str {
        "mcap_recorder"
    }

    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.log_frame(world, res)?;
        self.log_stats(res)
    }

    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let step = res.expect::<Clock>().step;
        if step.is_multiple_of(self.opts.stats_every.max(1)) {
            self.log_stats(res)?;
        }
        let requested = res
            .get_mut::<FrameRequest>()
            .is_some_and(|r| std::mem::take(&mut r.0));
        if requested || step.is_multiple_of(self.opts.frame_every.max(1)) {
            self.log_frame(world, res)?;
        }
        Ok(())
    }

    /// The stats and frame steps (a frame another system requests comes with a system that
    /// needs the scene then: the request is made in the same step).
    fn needs_scene_at(&self, clock: &crate::simulation::Clock) -> bool {
        clock.step.is_multiple_of(self.opts.stats_every.max(1))
            || clock.step.is_multiple_of(self.opts.frame_every.max(1))
    }

    /// Log the last state, close the file and move it to its final name.
    fn finish(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        if self.writer.is_none() {
            return Ok(());
        }
        self.log_stats(res)?;
        self.log_frame(world, res)?;
        self.log_run(res)?;
        let mut w = self.writer.take().expect("checked above");
        w.finish().map_err(|e| log_err(&self.part, e))?;
        drop(w);
        std::fs::rename(&self.part, &self.opts.path).map_err(|source| SimError::Io {
            path: self.opts.path.clone(),
            source,
        })
    }
}
