//! MCAP logs: what a run writes and how to read it back.
//!
//! Channels (all JSON messages with a JSON Schema, so any MCAP tool can read them):
//! - `/sph/frame` (schema `sph.Frame`): the full particle state at logged steps, enough to restart
//!   bit for bit. Particles are grouped by component set; each data component is a column of
//!   little-endian f64 values, particle-major, base64-encoded.
//! - `/sph/stats` (schema `sph.Stats`): step, time, dt and the scalar diagnostics of the scene.
//! - `/particles` (schema `foxglove.PointCloud`), optional: the particles for Foxglove / Lichtblick.
//!
//! Metadata record `scene` holds the scene as RON text (`ron`) and its name (`name`); the same
//! text is attached as `scene.ron`. Log times are the simulated time in nanoseconds.

mod foxglove;
mod logged_stats;
mod reader;
mod recorder;
mod schema;

pub use foxglove::{point_cloud, CloudField, POINT_CLOUD_SCHEMA, POINT_CLOUD_TOPIC};
pub use logged_stats::LoggedStats;
pub use reader::{ChannelInfo, FrameInfo, LogReader};
pub use recorder::{Recorder, RecorderOptions};
pub use schema::{
    decode_frame, decode_raw_frame, encode_frame, FrameMessage, RawFrame, RawGroup, FRAME_SCHEMA,
    FRAME_TOPIC, STATS_SCHEMA, STATS_TOPIC,
};
