//! The walls as a log holds them: named polylines (`/sph/walls`), written with the first frame
//! and again with each frame after they moved, so that a log alone says where the walls were at
//! any logged time (ParaView, Python and Foxglove draw them from there; nothing rebuilds them
//! from the case's code).
//!
//! The outline is what a user sees, not what the boundary treatment computes with: a treatment
//! may work with reflection planes, rows of particles or a lattice of ghost nodes, and the
//! outline is the line they all stand for.

use serde::{Deserialize, Serialize};

pub const WALLS_TOPIC: &str = "/sph/walls";

/// JSON Schema of the `/sph/walls` message.
pub const WALLS_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "sph.Walls",
  "description": "The scene's walls as polylines, from this step on (until the next message).",
  "type": "object",
  "properties": {
    "step": {"type": "integer"},
    "time": {"type": "number", "description": "simulated time, s"},
    "walls": {
      "type": "array",
      "items": {
        "type": "object",
        "properties": {
          "name": {"type": "string"},
          "points": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}, "description": "vertices, m, one array of coordinates each"},
          "closed": {"type": "boolean", "description": "the last vertex joins the first"}
        },
        "required": ["name", "points", "closed"]
      }
    }
  },
  "required": ["step", "time", "walls"]
}"#;

/// One wall as a polyline: vertices in order (for walls given as reflection planes, with the
/// fluid on the left going along them), joined last to first when `closed`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WallLine {
    pub name: String,
    /// Vertices, m; each as many coordinates as the scene has dimensions.
    pub points: Vec<Vec<f64>>,
    pub closed: bool,
}

impl WallLine {
    /// A line through 2D points.
    pub fn new(name: impl Into<String>, points: &[glam::DVec2], closed: bool) -> Self {
        WallLine {
            name: name.into(),
            points: points.iter().map(|p| vec![p.x, p.y]).collect(),
            closed,
        }
    }

    /// The vertices as 2D points (a coordinate missing reads as 0).
    pub fn points_2d(&self) -> Vec<glam::DVec2> {
        let at = |p: &[f64], i: usize| p.get(i).copied().unwrap_or(0.0);
        self.points
            .iter()
            .map(|p| glam::DVec2::new(at(p, 0), at(p, 1)))
            .collect()
    }
}

/// The scene's walls (a resource; a scene without it logs no walls). Every change bumps the
/// version, which is how the recorder knows to write the walls again.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WallOutline {
    lines: Vec<WallLine>,
    version: u64,
}

impl WallOutline {
    pub fn new(lines: Vec<WallLine>) -> Self {
        WallOutline { lines, version: 1 }
    }

    /// Add a line; returns its index.
    pub fn push(&mut self, line: WallLine) -> usize {
        self.lines.push(line);
        self.version += 1;
        self.lines.len() - 1
    }

    /// Rename line `i`.
    pub fn rename(&mut self, i: usize, name: impl Into<String>) {
        self.lines[i].name = name.into();
        self.version += 1;
    }

    pub fn lines(&self) -> &[WallLine] {
        &self.lines
    }

    /// Move line `i`'s vertices (a moving wall); a change bumps the version.
    pub fn set_points(&mut self, i: usize, points: &[glam::DVec2]) {
        let line = WallLine::new(std::mem::take(&mut self.lines[i].name), points, false);
        let changed = line.points != self.lines[i].points;
        self.lines[i].name = line.name;
        if changed {
            self.lines[i].points = line.points;
            self.version += 1;
        }
    }

    pub fn version(&self) -> u64 {
        self.version
    }
}

/// A `/sph/walls` message: the walls from `step` (at `time`) on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WallsMessage {
    pub step: u64,
    pub time: f64,
    pub walls: Vec<WallLine>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    #[test]
    fn moving_a_line_bumps_the_version_only_when_it_moves() {
        let pts = [DVec2::ZERO, DVec2::X];
        let mut o = WallOutline::new(vec![WallLine::new("lid", &pts, false)]);
        let v = o.version();
        o.set_points(0, &pts);
        assert_eq!(o.version(), v, "the same points are no change");
        o.set_points(0, &[DVec2::ZERO, DVec2::new(1.0, 0.5)]);
        assert_eq!(o.version(), v + 1);
        assert_eq!(o.lines()[0].name, "lid");
        assert_eq!(o.lines()[0].points[1], vec![1.0, 0.5]);
    }

    #[test]
    fn the_message_round_trips_through_json() {
        let m = WallsMessage {
            step: 3,
            time: 0.25,
            walls: vec![WallLine::new("tank", &[DVec2::ZERO, DVec2::ONE], true)],
        };
        let json = serde_json::to_string(&m).unwrap();
        assert!(json.contains(r#""points":[[0.0,0.0],[1.0,1.0]]"#), "{json}");
        assert_eq!(serde_json::from_str::<WallsMessage>(&json).unwrap(), m);
    }
}
