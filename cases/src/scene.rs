//! The scene file format: which case, its parameters, and the run settings.

use serde::{Deserialize, Serialize};
use sph_engine::scene::{apply_overrides, field_line, parse_ron, SceneError};

/// A scene: one case and how long and how often to log.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub case: Case,
    /// Time step, s (fixed for the heat plate).
    pub dt: f64,
    /// End time, s (an upper bound when the case stops at steady state).
    pub t_end: f64,
    /// Steps between logged frames (the first and last are always logged).
    pub frame_every: u64,
    /// Steps between logged stats.
    pub stats_every: u64,
}

/// The cases the engine knows, with their parameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum Case {
    HeatPlate(crate::heat_plate::HeatPlateParams),
    StillWater(crate::still_water::StillWaterParams),
    DamBreak(crate::dam_break::DamBreakParams),
    Cavity(crate::cavity::CavityParams),
    /// A free-form scene: fluid blocks and walls of any shape.
    Fluid(crate::fluid_scene::FluidSceneParams),
}

impl Case {
    /// The field the Foxglove point cloud and `sph replay` colour particles by, by default.
    pub fn cloud_field(&self) -> sph_engine::log::CloudField {
        match self {
            Case::HeatPlate(_) => sph_engine::log::CloudField::Temperature,
            Case::StillWater(_) => sph_engine::log::CloudField::Pressure,
            Case::DamBreak(_) => sph_engine::log::CloudField::Pressure,
            Case::Cavity(_) => sph_engine::log::CloudField::Speed,
            Case::Fluid(_) => sph_engine::log::CloudField::Pressure,
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Case::HeatPlate(_) => "heat-plate",
            Case::StillWater(_) => "still-water",
            Case::DamBreak(_) => "dam-break",
            Case::Cavity(_) => "cavity",
            Case::Fluid(_) => "fluid",
        }
    }
}

impl Scene {
    /// Check values that parse but cannot work; errors name the field.
    pub fn validate(&self, file: &str) -> Result<(), SceneError> {
        let bad = |field: &str, message: String| SceneError::Invalid {
            file: file.to_string(),
            line: None,
            field: field.to_string(),
            message,
        };
        if !(self.dt > 0.0 && self.dt.is_finite()) {
            return Err(bad(
                "dt",
                format!("must be a positive number of seconds, got {}", self.dt),
            ));
        }
        if !(self.t_end > 0.0 && self.t_end.is_finite()) {
            return Err(bad(
                "t_end",
                format!("must be positive, got {}", self.t_end),
            ));
        }
        if self.frame_every == 0 {
            return Err(bad("frame_every", "must be at least 1".into()));
        }
        if self.stats_every == 0 {
            return Err(bad("stats_every", "must be at least 1".into()));
        }
        match &self.case {
            Case::HeatPlate(p) => p.validate().map_err(|(f, m)| bad(f, m)),
            Case::StillWater(p) => p.validate().map_err(|(f, m)| bad(f, m)),
            Case::DamBreak(p) => p.validate().map_err(|(f, m)| bad(f, m)),
            Case::Cavity(p) => p.validate().map_err(|(f, m)| bad(f, m)),
            Case::Fluid(p) => p.validate().map_err(|(f, m)| bad(&f, m)),
        }
    }

    /// The scene as RON text (what the log stores).
    pub fn to_ron(&self) -> String {
        let cfg = ron::ser::PrettyConfig::new()
            .extensions(ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES);
        ron::ser::to_string_pretty(self, cfg).expect("scenes serialise")
    }

    /// Parse RON text; `file` names it in errors.
    pub fn from_ron(file: &str, text: &str) -> Result<Scene, SceneError> {
        let scene: Scene = parse_ron(file, text)?;
        scene.validate(file).map_err(|e| with_line(e, text))?;
        Ok(scene)
    }
}

/// A validation error with the line where its field is written in `text`.
fn with_line(e: SceneError, text: &str) -> SceneError {
    match e {
        SceneError::Invalid {
            file,
            line: None,
            field,
            message,
        } => SceneError::Invalid {
            line: field_line(text, &field),
            file,
            field,
            message,
        },
        e => e,
    }
}

const BUILTINS: &[(&str, &str, &str)] = &[
    (
        "dam-break",
        include_str!("../dam-break.ron"),
        "collapse of a water column, geometric or dynamic walls (paper 4.5); vs Martin & Moyce",
    ),
    (
        "heat-plate",
        include_str!("../heat-plate.ron"),
        "heat diffusion in a unit plate, Dirichlet walls (paper 4.1); vs the series solution",
    ),
    (
        "still-water",
        include_str!("../still-water.ron"),
        "still water in an open tank, virtual type II walls (paper 4.2); vs hydrostatics",
    ),
    (
        "cavity",
        include_str!("../cavity.ron"),
        "shear-driven cavity, Lennard-Jones or no-slip ghost walls (paper 4.3); vs Ghia et al. 1982",
    ),
];

/// (name, one-line description) of every built-in case.
pub fn builtins() -> Vec<(&'static str, &'static str)> {
    BUILTINS.iter().map(|(n, _, d)| (*n, *d)).collect()
}

/// The RON text of a built-in case.
pub fn builtin(name: &str) -> Option<&'static str> {
    BUILTINS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, t, _)| *t)
}

/// Load a scene by built-in name or file path and apply `key=value` overrides.
/// Returns the scene and the label used in messages (the file path or `builtin:NAME`).
pub fn load_scene(
    name_or_path: &str,
    sets: &[(String, String)],
) -> Result<(Scene, String), SceneError> {
    let (label, text) = match builtin(name_or_path) {
        Some(t) => (format!("builtin:{name_or_path}"), t.to_string()),
        None => {
            let text = std::fs::read_to_string(name_or_path).map_err(|source| SceneError::Io {
                file: name_or_path.to_string(),
                source,
            })?;
            (name_or_path.to_string(), text)
        }
    };
    let scene: Scene = parse_ron(&label, &text)?;
    let scene = if sets.is_empty() {
        scene
    } else {
        apply_overrides(&label, &scene, sets)?
    };
    scene.validate(&label).map_err(|e| with_line(e, &text))?;
    Ok((scene, label))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_parse_and_round_trip() {
        for (name, _) in builtins() {
            let (s, _) = load_scene(name, &[]).unwrap();
            let back = Scene::from_ron("x", &s.to_ron()).unwrap();
            assert_eq!(s, back, "{name}");
        }
    }
}
