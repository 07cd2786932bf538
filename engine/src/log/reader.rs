//! Reading logs back: the scene, the list of frames, any frame as a world, the stats.
//!
//! The reader walks the file record by record and does not need the summary section, so a log
//! cut short (a killed run's `.part` file) is read up to its last complete chunk.

use super::run_record::{RunRecord, RUN_TOPIC};
use super::schema::*;
use super::walls::{WallLine, WallsMessage, WALLS_TOPIC};
use crate::error::{SimError, SimResult};
use crate::registry::{ComponentRegistry, Snapshot};
use crate::simulation::Clock;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Where a frame sits in the log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameInfo {
    pub index: usize,
    pub step: u64,
    pub time: f64,
}

/// A channel of the log.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct ChannelInfo {
    pub schema: String,
    pub schema_encoding: String,
    pub message_encoding: String,
    pub messages: usize,
}

/// An MCAP log loaded into memory.
pub struct LogReader {
    pub path: PathBuf,
    /// Metadata records by name (e.g. `scene` with `name` and `ron`).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    frames: Vec<(FrameInfo, Vec<u8>)>,
    stats: Vec<serde_json::Value>,
    /// The `/sph/run` record, if the run got to write it (absent in a killed run's log).
    run: Option<RunRecord>,
    /// The `/sph/walls` messages, in order (none in a log of a scene without walls).
    walls: Vec<WallsMessage>,
    /// Every channel seen, by topic: its schema and encodings, and how many messages it holds.
    pub channels: BTreeMap<String, ChannelInfo>,
    /// Why reading stopped before the end of the file, if it did (a truncated log).
    pub truncated: Option<String>,
}

impl LogReader {
    pub fn open(path: &Path) -> SimResult<Self> {
        let bytes = std::fs::read(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(path, &bytes)
    }

    pub fn from_bytes(path: &Path, bytes: &[u8]) -> SimResult<Self> {
        let bad = |m: String| SimError::Log {
            path: path.to_path_buf(),
            message: m,
        };
        if bytes.len() < 8 || &bytes[..8] != mcap::MAGIC {
            return Err(bad("not an MCAP file (the magic bytes are missing)".into()));
        }
        let mut metadata = BTreeMap::new();
        let mut truncated = None;
        let mut footer = false;
        let mut frames = Vec::new();
        let mut stats = Vec::new();
        let mut run = None;
        let mut walls = Vec::new();
        let mut channels: BTreeMap<String, ChannelInfo> = BTreeMap::new();
        // Schemas and channels by id, as the file declares them.
        let mut schema_of: BTreeMap<u16, (String, String)> = BTreeMap::new();
        let mut channel_of: BTreeMap<u16, mcap::records::Channel> = BTreeMap::new();
        let mut handle = |rec: mcap::records::Record<'_>,
                          frames: &mut Vec<(FrameInfo, Vec<u8>)>,
                          stats: &mut Vec<serde_json::Value>,
                          run: &mut Option<RunRecord>,
                          walls: &mut Vec<WallsMessage>|
         -> Result<(), String> {
            use mcap::records::Record;
            match rec {
                Record::Schema { header, .. } => {
                    schema_of.insert(header.id, (header.name, header.encoding));
                }
                Record::Channel(c) => {
                    channel_of.insert(c.id, c);
                }
                Record::Message { header, data } => {
                    let Some(c) = channel_of.get(&header.channel_id) else {
                        return Err(format!(
                            "a message on undeclared channel {}",
                            header.channel_id
                        ));
                    };
                    let (schema, schema_encoding) =
                        schema_of.get(&c.schema_id).cloned().unwrap_or_default();
                    let info = channels
                        .entry(c.topic.clone())
                        .or_insert_with(|| ChannelInfo {
                            schema,
                            schema_encoding,
                            message_encoding: c.message_encoding.clone(),
                            messages: 0,
                        });
                    info.messages += 1;
                    match c.topic.as_str() {
                        FRAME_TOPIC => {
                            #[derive(serde::Deserialize)]
                            struct Head {
                                step: u64,
                                time: f64,
                            }
                            let head: Head = serde_json::from_slice(&data)
                                .map_err(|e| format!("frame {}: {e}", frames.len()))?;
                            let info = FrameInfo {
                                index: frames.len(),
                                step: head.step,
                                time: head.time,
                            };
                            frames.push((info, data.into_owned()));
                        }
                        STATS_TOPIC => {
                            let v = serde_json::from_slice(&data)
                                .map_err(|e| format!("stats message {}: {e}", stats.len()))?;
                            stats.push(v);
                        }
                        RUN_TOPIC => {
                            let r = serde_json::from_slice(&data)
                                .map_err(|e| format!("the run record: {e}"))?;
                            *run = Some(r);
                        }
                        WALLS_TOPIC => {
                            let w = serde_json::from_slice(&data)
                                .map_err(|e| format!("walls message {}: {e}", walls.len()))?;
                            walls.push(w);
                        }
                        _ => {}
                    }
                }
                _ => {}
            }
            Ok(())
        };
        let linear = mcap::read::LinearReader::new_with_options(
            bytes,
            mcap::read::Options::IgnoreEndMagic.into(),
        )
        .map_err(|e| bad(e.to_string()))?;
        for rec in linear {
            let rec = match rec {
                Ok(r) => r,
                Err(e) => {
                    truncated = Some(e.to_string());
                    break;
                }
            };
            match rec {
                mcap::records::Record::Metadata(m) => {
                    metadata.insert(m.name, m.metadata);
                }
                mcap::records::Record::Footer(_) => footer = true,
                mcap::records::Record::Chunk { header, data } => {
                    // A corrupt header could declare any size, and the decompressor would try to
                    // allocate it: refuse sizes no real chunk of ours reaches.
                    let plausible = header.uncompressed_size <= (1 << 30)
                        && header.uncompressed_size <= 1000 * data.len() as u64 + (1 << 20);
                    if !plausible {
                        truncated = Some(format!(
                            "a chunk declares {} bytes uncompressed from {} bytes: the file is damaged",
                            header.uncompressed_size,
                            data.len()
                        ));
                        break;
                    }
                    // Decompress here, then read the records with a length limit: the crate's own
                    // chunk reader trusts each record's declared length and would try to reserve it.
                    let plain: Result<std::borrow::Cow<'_, [u8]>, String> = match header
                        .compression
                        .as_str()
                    {
                        "" => Ok(std::borrow::Cow::Borrowed(&data[..])),
                        "zstd" => zstd::bulk::decompress(&data, header.uncompressed_size as usize)
                            .map(std::borrow::Cow::Owned)
                            .map_err(|e| format!("a chunk does not decompress: {e}")),
                        other => Err(format!(
                            "chunks compressed with `{other}` are not supported"
                        )),
                    };
                    let mut stop = None;
                    match plain {
                        Ok(plain) => {
                            for r in mcap::read::LinearReader::sans_magic(&plain) {
                                match r {
                                    Ok(r) => {
                                        if let Err(m) =
                                            handle(r, &mut frames, &mut stats, &mut run, &mut walls)
                                        {
                                            stop = Some(m);
                                            break;
                                        }
                                    }
                                    Err(e) => {
                                        stop = Some(e.to_string());
                                        break;
                                    }
                                }
                            }
                        }
                        Err(m) => stop = Some(m),
                    }
                    if let Some(m) = stop {
                        truncated = Some(m);
                        break;
                    }
                }
                other => {
                    if let Err(m) = handle(other, &mut frames, &mut stats, &mut run, &mut walls) {
                        truncated = Some(m);
                        break;
                    }
                }
            }
        }
        if !footer && truncated.is_none() {
            truncated = Some("no footer: the log was never closed (the run was killed)".into());
        }
        Ok(LogReader {
            path: path.to_path_buf(),
            metadata,
            frames,
            stats,
            run,
            walls,
            channels,
            truncated,
        })
    }

    /// The log format ([`super::LOG_FORMAT`]); 1 for logs written before the field existed.
    pub fn format(&self) -> u32 {
        self.metadata
            .get("scene")
            .and_then(|m| m.get("format"))
            .and_then(|f| f.parse().ok())
            .unwrap_or(1)
    }

    /// The run record, if the run ended (normally, stopped, diverged or interrupted) and wrote it.
    pub fn run_record(&self) -> Option<&RunRecord> {
        self.run.as_ref()
    }

    /// Every `/sph/walls` message, in the order written.
    pub fn walls_messages(&self) -> &[WallsMessage] {
        &self.walls
    }

    /// Where the walls were at `time`: the last walls message at or before it (the first one
    /// for a time before it); empty for a log without walls.
    pub fn walls_at(&self, time: f64) -> &[WallLine] {
        let later = self.walls.partition_point(|m| m.time <= time);
        self.walls
            .get(later.saturating_sub(1))
            .map_or(&[], |m| m.walls.as_slice())
    }

    /// The scene as RON text, if the log holds it.
    pub fn scene_ron(&self) -> Option<&str> {
        self.metadata
            .get("scene")
            .and_then(|m| m.get("ron"))
            .map(|s| s.as_str())
    }

    pub fn scene_name(&self) -> Option<&str> {
        self.metadata
            .get("scene")
            .and_then(|m| m.get("name"))
            .map(|s| s.as_str())
    }

    pub fn frames(&self) -> Vec<FrameInfo> {
        self.frames.iter().map(|f| f.0).collect()
    }

    pub fn stats(&self) -> &[serde_json::Value] {
        &self.stats
    }

    /// The raw JSON of frame `k`.
    pub fn frame_bytes(&self, k: usize) -> Option<&[u8]> {
        self.frames.get(k).map(|f| f.1.as_slice())
    }

    /// Frame `k` as a snapshot and its clock.
    pub fn frame(&self, registry: &ComponentRegistry, k: usize) -> SimResult<(Snapshot, Clock)> {
        decode_frame(registry, self.frame_or_err(k)?).map_err(|m| self.frame_err(k, m))
    }

    fn frame_or_err(&self, k: usize) -> SimResult<&[u8]> {
        self.frame_bytes(k).ok_or_else(|| SimError::Log {
            path: self.path.clone(),
            message: format!("no frame {k}: the log has {} frames", self.frames.len()),
        })
    }

    fn frame_err(&self, k: usize, m: String) -> SimError {
        SimError::Log {
            path: self.path.clone(),
            message: format!("frame {k}: {m}"),
        }
    }

    /// The id counter of frame `k` (see [`FrameMessage`](super::FrameMessage)): Some where
    /// the frame records one, to be restored with the world.
    pub fn next_id(&self, k: usize) -> SimResult<Option<u64>> {
        super::decode_next_id(self.frame_or_err(k)?).map_err(|m| self.frame_err(k, m))
    }

    /// Load frame `k` into a new world.
    pub fn load_world(
        &self,
        registry: &ComponentRegistry,
        k: usize,
    ) -> SimResult<(hecs::World, Clock)> {
        let (snap, clock) = self.frame(registry, k)?;
        let mut world = hecs::World::new();
        registry
            .restore(&snap, &mut world)
            .map_err(|m| SimError::Log {
                path: self.path.clone(),
                message: format!("frame {k}: {m}"),
            })?;
        Ok((world, clock))
    }
}
