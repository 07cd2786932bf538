//! MCAP logs: what a run writes and how to read it back.
//!
//! Channels (all JSON messages with a JSON Schema, so any MCAP tool can read them):
//! - `/sph/frame` (schema `sph.Frame`): the full particle state at logged steps, enough to restart
//!   bit for bit. Particles are grouped by component set; each data component is a column of
//!   little-endian f64 values, particle-major, base64-encoded.
//! - `/sph/stats` (schema `sph.Stats`): step, time, dt and the scalar diagnostics of the scene.
//! - `/sph/run` (schema `sph.Run`): one message when the run ends: its wall time, steps, how it
//!   ended and the named results its systems derived (see [`RunRecord`]).
//! - `/sph/walls` (schema `sph.Walls`): the walls as named polylines, with the first frame and
//!   with each frame after they moved (see [`WallOutline`]).
//! - `/particles` (schema `foxglove.PointCloud`), optional: the particles for Foxglove / Lichtblick,
//!   and with it `/walls` (schema `foxglove.SceneUpdate`): the walls as line primitives.
//!
//! Metadata record `scene` holds the scene as RON text (`ron`), its name (`name`) and the log
//! format (`format`, [`LOG_FORMAT`]; absent in logs of format 1); the same text is attached as
//! `scene.ron`. Log times are the simulated time in nanoseconds.

mod foxglove;
mod logged_stats;
mod reader;
mod recorder;
mod run_record;
mod schema;
mod walls;

/// The version of the log layout this engine writes. 2: particle ids, the `/sph/run` record,
/// scenes with one fluid-settings block and treatments by name. Logs of format 1 (written before)
/// can be inspected, replayed and compared, not resumed or reported.
pub const LOG_FORMAT: u32 = 2;

pub use foxglove::{
    point_cloud, wall_scene, CloudField, POINT_CLOUD_SCHEMA, POINT_CLOUD_TOPIC,
    SCENE_UPDATE_SCHEMA, SCENE_UPDATE_TOPIC,
};
pub use logged_stats::LoggedStats;
pub use reader::{ChannelInfo, FrameInfo, LogReader};
pub use recorder::{Recorder, RecorderOptions};
pub use run_record::{FrameRequest, Results, RunRecord, RUN_SCHEMA, RUN_TOPIC};
pub use schema::{
    decode_frame, decode_next_id, decode_raw_frame, encode_frame, FrameMessage, RawFrame, RawGroup,
    FRAME_SCHEMA, FRAME_TOPIC, STATS_SCHEMA, STATS_TOPIC,
};
pub use walls::{WallLine, WallOutline, WallsMessage, WALLS_SCHEMA, WALLS_TOPIC};
