//! The case registry: name -> case, as SPlisHSPlasH registers its methods. `sph list` lists it,
//! `sph run NAME` and `sph run FILE` find the case in it (a file by its `case: TAG(...)`), and
//! `sph report` and `sph resume` find the case of a log by the scene the log holds.

use crate::case::{Case, Check, Scene};
use crate::failure::Failure;
use crate::report::{Outputs, RunLog};
use crate::study::Study;
use serde::Deserialize;
use sph_engine::log::{CloudField, LogReader};
use sph_engine::prelude::*;
use sph_engine::scene::{apply_overrides, field_line, parse_ron, SceneError};
use std::any::Any;
use std::path::{Path, PathBuf};

/// A scene of any registered case: what the command line and the runner do with it.
pub trait AnyScene: Send + Sync {
    fn case_name(&self) -> &'static str;
    fn dt(&self) -> f64;
    fn t_end(&self) -> f64;
    fn set_t_end(&mut self, t: f64);
    fn frame_every(&self) -> u64;
    fn stats_every(&self) -> u64;
    fn to_ron(&self) -> String;
    fn build(&self) -> SimResult<Simulation>;
    fn cloud_field(&self) -> CloudField;
    /// The case's report of the run logged at `log` (already opened as `reader`), into `out`.
    fn report(&self, reader: LogReader, out: &mut Outputs) -> Result<(), Failure>;
    fn sweep(&self, study: &Study) -> Result<(), Failure>;
    fn bench(&self, steps: u64) -> Vec<Box<dyn AnyScene>>;
    fn clone_box(&self) -> Box<dyn AnyScene>;
    /// The typed scene, for code that knows the case (`downcast_ref::<Scene<MyCase>>()`).
    fn as_any(&self) -> &dyn Any;
}

impl<C: Case> AnyScene for Scene<C> {
    fn case_name(&self) -> &'static str {
        C::NAME
    }
    fn dt(&self) -> f64 {
        self.dt
    }
    fn t_end(&self) -> f64 {
        self.t_end
    }
    fn set_t_end(&mut self, t: f64) {
        self.t_end = t;
    }
    fn frame_every(&self) -> u64 {
        self.frame_every
    }
    fn stats_every(&self) -> u64 {
        self.stats_every
    }
    fn to_ron(&self) -> String {
        Scene::to_ron(self)
    }
    fn build(&self) -> SimResult<Simulation> {
        self.validate().map_err(|(f, m)| SimError::config(f, m))?;
        C::build(self)
    }
    fn cloud_field(&self) -> CloudField {
        self.case.cloud_field()
    }
    fn report(&self, reader: LogReader, out: &mut Outputs) -> Result<(), Failure> {
        let run = RunLog::new(self.clone(), reader)?;
        C::report(&run, out)
    }
    fn sweep(&self, study: &Study) -> Result<(), Failure> {
        C::sweep(self, study)
    }
    fn bench(&self, steps: u64) -> Vec<Box<dyn AnyScene>> {
        C::bench(self, steps)
            .into_iter()
            .map(|s| Box::new(s) as Box<dyn AnyScene>)
            .collect()
    }
    fn clone_box(&self) -> Box<dyn AnyScene> {
        Box::new(self.clone())
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

impl std::fmt::Debug for dyn AnyScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "a {} scene", self.case_name())
    }
}

impl Clone for Box<dyn AnyScene> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// Parse, override and check a scene's text: (label, text, overrides).
type LoadFn = fn(&str, &str, &[(String, String)]) -> Result<Box<dyn AnyScene>, SceneError>;

/// One registered case.
#[derive(Clone, Copy)]
pub struct CaseEntry {
    pub name: &'static str,
    pub tag: &'static str,
    pub about: &'static str,
    pub default_scene: Option<&'static str>,
    load: LoadFn,
    validation: fn(bool, &Study) -> Result<Vec<Check>, Failure>,
    chart: fn(&[PathBuf], &Path) -> Result<Vec<String>, Failure>,
}

impl CaseEntry {
    fn of<C: Case>() -> Self {
        CaseEntry {
            name: C::NAME,
            tag: C::TAG,
            about: C::ABOUT,
            default_scene: C::default_scene(),
            load: load_typed::<C>,
            validation: C::validation,
            chart: C::chart,
        }
    }

    /// `sph validate`'s runs of this case.
    pub fn validation(&self, quick: bool, study: &Study) -> Result<Vec<Check>, Failure> {
        (self.validation)(quick, study)
    }

    /// `sph chart NAME ...`.
    pub fn chart(&self, csv: &[PathBuf], out: &Path) -> Result<Vec<String>, Failure> {
        (self.chart)(csv, out)
    }
}

/// The cases the engine knows, by name.
#[derive(Clone, Default)]
pub struct Registry {
    entries: Vec<CaseEntry>,
}

impl Registry {
    /// An empty registry.
    pub fn new() -> Self {
        Registry::default()
    }

    /// The built-in cases.
    pub fn builtin() -> Self {
        let mut r = Registry::new();
        r.register::<crate::heat_plate::HeatPlate>();
        r.register::<crate::still_water::StillWater>();
        r.register::<crate::cavity::Cavity>();
        r.register::<crate::dam_break::DamBreak>();
        r.register::<crate::beach_wave::BeachWave>();
        r.register::<crate::taylor_green::TaylorGreen>();
        r.register::<crate::elliptical_drop::EllipticalDrop>();
        r.register::<crate::cylinder::Cylinder>();
        r.register::<crate::fluid_scene::FluidScene>();
        r
    }

    /// Add a case (replacing one of the same name).
    pub fn register<C: Case>(&mut self) {
        self.entries
            .retain(|e| e.name != C::NAME && e.tag != C::TAG);
        self.entries.push(CaseEntry::of::<C>());
    }

    pub fn entries(&self) -> &[CaseEntry] {
        &self.entries
    }

    pub fn get(&self, name: &str) -> Option<&CaseEntry> {
        self.entries.iter().find(|e| e.name == name)
    }

    fn by_tag(&self, tag: &str) -> Option<&CaseEntry> {
        self.entries.iter().find(|e| e.tag == tag)
    }

    fn names(&self) -> String {
        self.entries
            .iter()
            .map(|e| e.name)
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// A scene by built-in case name or file path, with `key=value` overrides applied.
    /// Returns the scene and the label used in messages (the path, or `builtin:NAME`).
    pub fn load(
        &self,
        name_or_path: &str,
        sets: &[(String, String)],
    ) -> Result<(Box<dyn AnyScene>, String), SceneError> {
        let builtin = self.get(name_or_path).and_then(|e| e.default_scene);
        let (label, text) = match builtin {
            Some(t) => (format!("builtin:{name_or_path}"), t.to_string()),
            None => {
                let text = std::fs::read_to_string(name_or_path).map_err(|source| {
                    let known = self.get(name_or_path).is_some();
                    SceneError::Io {
                        file: if known {
                            format!("{name_or_path} (a case without a built-in scene: give a scene file)")
                        } else {
                            format!(
                                "{name_or_path} (neither a built-in case, {}, nor a readable file)",
                                self.names()
                            )
                        },
                        source,
                    }
                })?;
                (name_or_path.to_string(), text)
            }
        };
        let scene = self.parse(&label, &text, sets)?;
        Ok((scene, label))
    }

    /// Parse RON text (from `label`) as a scene of the case it names, with overrides.
    pub fn parse(
        &self,
        label: &str,
        text: &str,
        sets: &[(String, String)],
    ) -> Result<Box<dyn AnyScene>, SceneError> {
        let tag = case_tag(label, text)?;
        let entry = self.by_tag(&tag).ok_or_else(|| SceneError::Invalid {
            file: label.to_string(),
            line: field_line(text, "case"),
            field: "case".into(),
            message: format!(
                "no case `{tag}`; the cases are: {}",
                self.entries
                    .iter()
                    .map(|e| e.tag)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        })?;
        (entry.load)(label, text, sets)
    }
}

/// The case's tag in a scene file (`case: TAG(...)`), read before its parameters are.
fn case_tag(label: &str, text: &str) -> Result<String, SceneError> {
    #[derive(Deserialize)]
    #[serde(rename = "Scene")]
    struct Peek {
        case: TagOnly,
    }
    struct TagOnly(String);
    impl<'de> Deserialize<'de> for TagOnly {
        fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            struct Visit;
            impl<'de> serde::de::Visitor<'de> for Visit {
                type Value = TagOnly;
                fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                    f.write_str("a case, `NAME(...)`")
                }
                fn visit_enum<A: serde::de::EnumAccess<'de>>(
                    self,
                    data: A,
                ) -> Result<TagOnly, A::Error> {
                    use serde::de::VariantAccess;
                    let (crate::case::Ident(tag), variant) = data.variant()?;
                    variant.newtype_variant::<serde::de::IgnoredAny>()?;
                    Ok(TagOnly(tag))
                }
            }
            d.deserialize_enum("Case", &[], Visit)
        }
    }
    parse_ron::<Peek>(label, text).map(|p| p.case.0)
}

/// Parse, override and validate a scene of case C.
fn load_typed<C: Case>(
    label: &str,
    text: &str,
    sets: &[(String, String)],
) -> Result<Box<dyn AnyScene>, SceneError> {
    let scene: Scene<C> = if sets.is_empty() {
        Scene::from_ron(label, text)?
    } else {
        apply_overrides(label, &parse_ron::<Scene<C>>(label, text)?, sets)?
    };
    scene
        .validate()
        .map_err(|(field, message)| SceneError::Invalid {
            file: label.to_string(),
            line: field_line(text, &field),
            field,
            message,
        })?;
    Ok(Box::new(scene))
}

/// The scene a log was written by, as the registry reads it; a log of another format is
/// refused with a message that says so.
pub fn scene_of_log(registry: &Registry, log: &LogReader) -> Result<Box<dyn AnyScene>, Failure> {
    let format = log.format();
    if format != sph_engine::log::LOG_FORMAT {
        return Err(Failure::input(format!(
            "{}: a log of format {format}, written by an earlier version of sph (this one writes format {}): \
             it can be inspected, replayed and compared, not resumed or reported; run its scene again",
            log.path.display(),
            sph_engine::log::LOG_FORMAT
        )));
    }
    let ron = log
        .scene_ron()
        .ok_or_else(|| Failure::input(format!("{}: the log holds no scene", log.path.display())))?;
    let label = format!("{} (scene)", log.path.display());
    registry.parse(&label, ron, &[]).map_err(Failure::input)
}

/// A scene of case C by built-in name or file path, with `key=value` overrides: for code that
/// knows its case (a test, a study). A scene of another case is an error naming both.
pub fn load<C: Case>(
    name_or_path: &str,
    sets: &[(String, String)],
) -> Result<Scene<C>, SceneError> {
    let mut registry = Registry::builtin();
    registry.register::<C>();
    let (scene, label) = registry.load(name_or_path, sets)?;
    scene
        .as_any()
        .downcast_ref::<Scene<C>>()
        .cloned()
        .ok_or_else(|| SceneError::Invalid {
            file: label,
            line: None,
            field: "case".into(),
            message: format!("a scene of `{}`, not of `{}`", scene.case_name(), C::NAME),
        })
}

/// The built-in scene of case C (panics if it has none: for tests and studies of built-ins).
pub fn builtin<C: Case>() -> Scene<C> {
    load::<C>(C::NAME, &[]).unwrap_or_else(|e| panic!("the built-in scene of {}: {e}", C::NAME))
}

/// The run settings of a scene's RON text (dt, t_end, frame_every, stats_every), whatever its
/// case and format; None if the text does not hold them.
pub fn run_settings(ron_text: &str) -> Option<(f64, f64, u64, u64)> {
    #[derive(Deserialize)]
    #[serde(rename = "Scene")]
    struct Settings {
        dt: f64,
        t_end: f64,
        frame_every: u64,
        stats_every: u64,
    }
    let s: Settings = parse_ron("log", ron_text).ok()?;
    Some((s.dt, s.t_end, s.frame_every, s.stats_every))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_parse_and_round_trip() {
        let r = Registry::builtin();
        for e in r.entries() {
            let Some(text) = e.default_scene else {
                continue;
            };
            let (s, _) = r.load(e.name, &[]).unwrap();
            assert_eq!(run_settings(text).map(|t| t.0), Some(s.dt()), "{}", e.name);
            let back = r.parse("x", &s.to_ron(), &[]).unwrap();
            assert_eq!(s.to_ron(), back.to_ron(), "{}", e.name);
        }
    }

    #[test]
    fn an_unknown_case_is_named_with_the_known_ones() {
        let text = "Scene(case: warp_drive(speed: 9), dt: 1.0, t_end: 1.0, frame_every: 1, stats_every: 1)";
        let e = Registry::builtin().parse("x.ron", text, &[]).unwrap_err();
        let m = e.to_string();
        assert!(m.contains("warp_drive") && m.contains("dam_break"), "{m}");
        assert!(m.starts_with("x.ron:1:"), "{m}");
    }
}
