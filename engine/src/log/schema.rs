//! The frame and stats message formats and their JSON Schemas.

use crate::registry::{ComponentRegistry, Group, Snapshot};
use crate::simulation::Clock;
use base64::Engine as _;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

pub const FRAME_TOPIC: &str = "/sph/frame";
pub const STATS_TOPIC: &str = "/sph/stats";

/// JSON Schema of `/sph/frame` messages.
pub const FRAME_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "sph.Frame",
  "description": "Full particle state at one step. Particles are grouped by component set (in engine storage order); each data component of a group is a column of count*len(fields[name]) little-endian f64 values, particle-major, base64-encoded. Units: SI (m, s, kg, Pa), temperatures in degrees C.",
  "type": "object",
  "properties": {
    "step": {"type": "integer", "description": "time step number"},
    "time": {"type": "number", "description": "simulated time, s"},
    "dt": {"type": "number", "description": "time step that the next step will use, s"},
    "particles": {"type": "integer"},
    "fields": {"type": "object", "description": "component name -> names of its f64 values", "additionalProperties": {"type": "array", "items": {"type": "string"}}},
    "groups": {"type": "array", "items": {"type": "object", "properties": {
      "components": {"type": "array", "items": {"type": "string"}},
      "count": {"type": "integer"},
      "columns": {"type": "object", "additionalProperties": {"type": "string", "contentEncoding": "base64"}}
    }, "required": ["components", "count", "columns"]}}
  },
  "required": ["step", "time", "dt", "particles", "fields", "groups"]
}"#;

/// JSON Schema of `/sph/stats` messages.
pub const STATS_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "sph.Stats",
  "description": "Scalar diagnostics at one logged step. Besides step, time and dt, each scene adds its own figures (e.g. max_dTdt in degrees C/s, err_max in degrees C, kinetic_energy in J/m).",
  "type": "object",
  "properties": {
    "step": {"type": "integer"},
    "time": {"type": "number"},
    "dt": {"type": "number"}
  },
  "required": ["step", "time", "dt"],
  "additionalProperties": {"type": "number"}
}"#;

#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct GroupMessage {
    pub components: Vec<String>,
    pub count: usize,
    pub columns: BTreeMap<String, String>,
}

#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct FrameMessage {
    pub step: u64,
    pub time: f64,
    pub dt: f64,
    pub particles: usize,
    pub fields: BTreeMap<String, Vec<String>>,
    pub groups: Vec<GroupMessage>,
    /// The id the next particle created will take, where it is not one past the largest id in
    /// the frame (an outlet removed the newest particles); absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub next_id: Option<u64>,
}

fn encode_f64s(values: &[f64]) -> String {
    let mut bytes = Vec::with_capacity(values.len() * 8);
    for v in values {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn decode_f64s(text: &str) -> Result<Vec<f64>, String> {
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(text)
        .map_err(|e| format!("bad base64: {e}"))?;
    if bytes.len() % 8 != 0 {
        return Err(format!(
            "{} bytes is not a whole number of f64 values",
            bytes.len()
        ));
    }
    Ok(bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("chunks of 8")))
        .collect())
}

/// The JSON bytes of a frame message for `snap` at `clock` (`next_id`: see [`FrameMessage`]).
pub fn encode_frame(
    registry: &ComponentRegistry,
    snap: &Snapshot,
    clock: &Clock,
    next_id: Option<u64>,
) -> Vec<u8> {
    let mut fields = BTreeMap::new();
    let mut groups = Vec::with_capacity(snap.groups.len());
    for g in &snap.groups {
        let mut columns = BTreeMap::new();
        let mut c = 0;
        for name in &g.components {
            let e = registry
                .get(name)
                .expect("snapshot components come from the registry");
            fields.insert(
                name.clone(),
                e.fields.iter().map(|s| s.to_string()).collect(),
            );
            if !e.fields.is_empty() {
                columns.insert(name.clone(), encode_f64s(&g.columns[c]));
                c += 1;
            }
        }
        groups.push(GroupMessage {
            components: g.components.clone(),
            count: g.count,
            columns,
        });
    }
    let msg = FrameMessage {
        step: clock.step,
        time: clock.time,
        dt: clock.dt,
        particles: snap.particle_count(),
        fields,
        groups,
        next_id,
    };
    serde_json::to_vec(&msg).expect("frame messages serialise")
}

/// A frame's values without a registry (for comparing logs of any scene): per group, each
/// data component's values, `count * fields` of them, with the field names of the message.
#[derive(Clone, Debug, PartialEq)]
pub struct RawFrame {
    pub step: u64,
    pub time: f64,
    pub fields: BTreeMap<String, Vec<String>>,
    pub groups: Vec<RawGroup>,
}

/// One group of a [`RawFrame`].
#[derive(Clone, Debug, PartialEq)]
pub struct RawGroup {
    pub components: Vec<String>,
    pub count: usize,
    pub columns: BTreeMap<String, Vec<f64>>,
}

/// The `next_id` of a frame message (None where the frame has none: one past its largest id).
pub fn decode_next_id(bytes: &[u8]) -> Result<Option<u64>, String> {
    #[derive(Deserialize)]
    struct Head {
        #[serde(default)]
        next_id: Option<u64>,
    }
    let head: Head = serde_json::from_slice(bytes).map_err(|e| format!("frame message: {e}"))?;
    Ok(head.next_id)
}

/// Parse a frame message into its values, without a registry.
pub fn decode_raw_frame(bytes: &[u8]) -> Result<RawFrame, String> {
    let msg: FrameMessage =
        serde_json::from_slice(bytes).map_err(|e| format!("frame message: {e}"))?;
    let mut groups = Vec::with_capacity(msg.groups.len());
    for g in msg.groups {
        let mut columns = BTreeMap::new();
        for (name, text) in &g.columns {
            let col = decode_f64s(text).map_err(|m| format!("column `{name}`: {m}"))?;
            columns.insert(name.clone(), col);
        }
        groups.push(RawGroup {
            components: g.components,
            count: g.count,
            columns,
        });
    }
    Ok(RawFrame {
        step: msg.step,
        time: msg.time,
        fields: msg.fields,
        groups,
    })
}

/// Parse a frame message back into a snapshot and the clock it was taken at.
pub fn decode_frame(
    registry: &ComponentRegistry,
    bytes: &[u8],
) -> Result<(Snapshot, Clock), String> {
    let msg: FrameMessage =
        serde_json::from_slice(bytes).map_err(|e| format!("frame message: {e}"))?;
    let mut groups = Vec::with_capacity(msg.groups.len());
    for g in msg.groups {
        let mut columns = Vec::new();
        for name in &g.components {
            let e = registry.get(name).ok_or_else(|| {
                format!("unknown component `{name}` (no loaded plugin registers it)")
            })?;
            if e.fields.is_empty() {
                continue;
            }
            let text = g
                .columns
                .get(name)
                .ok_or_else(|| format!("group {:?} lacks the column `{name}`", g.components))?;
            let col = decode_f64s(text).map_err(|m| format!("column `{name}`: {m}"))?;
            if col.len() != g.count * e.fields.len() {
                return Err(format!(
                    "column `{name}` holds {} values for {} particles of {} fields",
                    col.len(),
                    g.count,
                    e.fields.len()
                ));
            }
            columns.push(col);
        }
        groups.push(Group {
            components: g.components,
            count: g.count,
            columns,
        });
    }
    let clock = Clock {
        step: msg.step,
        time: msg.time,
        dt: msg.dt,
    };
    Ok((Snapshot { groups }, clock))
}
