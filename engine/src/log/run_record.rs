//! What a run says about itself when it ends, and what its systems derived on the way: written
//! once to the log (`/sph/run`), after the last frame, so that a report rebuilt from the log
//! alone has everything the live run had (its wall time included).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

pub const RUN_TOPIC: &str = "/sph/run";

/// JSON Schema of the `/sph/run` message.
pub const RUN_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "sph.Run",
  "description": "How a run went, written once when it ends: wall time, steps, how it ended, and the named results its systems derived (a steady-state time, a time average, snapshot steps).",
  "type": "object",
  "properties": {
    "wall_s": {"type": "number", "description": "wall time of the stepping, s"},
    "steps": {"type": "integer", "description": "steps taken by this run (a resumed run: since the restart)"},
    "active": {"type": "integer", "description": "particles whose state is integrated, at the start"},
    "total": {"type": "integer", "description": "all particles, at the start"},
    "threads": {"type": "integer"},
    "end": {"type": "string", "description": "t_end, stopped: REASON, interrupted or diverged"},
    "error": {"type": ["string", "null"], "description": "the divergence message, if the run diverged"},
    "diverged_at_step": {"type": ["integer", "null"]},
    "results": {"type": "object", "description": "result name -> JSON value"}
  },
  "required": ["wall_s", "steps", "end", "results"]
}"#;

/// The run's own account (a resource the runner fills in before `Simulation::finish`; the
/// recorder writes it with the [`Results`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    pub wall_s: f64,
    pub steps: u64,
    #[serde(default)]
    pub active: usize,
    #[serde(default)]
    pub total: usize,
    #[serde(default)]
    pub threads: usize,
    /// `t_end`, `stopped: REASON`, `interrupted` or `diverged`.
    pub end: String,
    #[serde(default)]
    pub error: Option<String>,
    #[serde(default)]
    pub diverged_at_step: Option<u64>,
    #[serde(default)]
    pub results: BTreeMap<String, serde_json::Value>,
}

impl RunRecord {
    /// Integrated particles x steps per second of wall time.
    pub fn particle_steps_per_s(&self) -> f64 {
        self.active as f64 * self.steps as f64 / self.wall_s.max(1e-12)
    }

    /// All particles x steps per second (the figure PySPH and DualSPHysics report).
    pub fn all_particle_steps_per_s(&self) -> f64 {
        self.total as f64 * self.steps as f64 / self.wall_s.max(1e-12)
    }

    /// A named result, deserialised.
    pub fn result<T: serde::de::DeserializeOwned>(&self, name: &str) -> Option<T> {
        self.results
            .get(name)
            .and_then(|v| serde_json::from_value(v.clone()).ok())
    }
}

/// Named results that systems derive during a run and that are not in any one frame or stats
/// record: when a steady state was reached, a time average, the steps of snapshot frames. A
/// resource; the recorder writes it into the run record at the end.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Results {
    pub values: BTreeMap<String, serde_json::Value>,
}

impl Results {
    /// Store `value` under `name` (replacing an earlier one).
    pub fn set<T: Serialize>(&mut self, name: &str, value: &T) {
        let v = serde_json::to_value(value).expect("results serialise to JSON");
        self.values.insert(name.to_string(), v);
    }

    pub fn get<T: serde::de::DeserializeOwned>(&self, name: &str) -> Option<T> {
        self.values
            .get(name)
            .and_then(|v| serde_json::from_value(v.clone()).ok())
    }
}

/// A request to the recorder to log a full frame at the end of this step, whatever the frame
/// interval (a snapshot time, say). A resource; the recorder clears it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameRequest(pub bool);
