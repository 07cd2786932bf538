//! What a case is: a kind of scene the engine runs by name. A case is its parameter type: it
//! says how to check the parameters, build the simulation and report a finished run from its
//! log. [`crate::Registry`] finds cases by name; nothing else in the engine, the command line
//! or the other cases names a case, so a case defined anywhere (in a test, in a crate of your
//! own) runs, reports and resumes through the same entry points as the built-in ones.

use crate::failure::Failure;
use crate::report::{Outputs, RunLog};
use crate::study::Study;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use sph_engine::log::CloudField;
use sph_engine::prelude::*;
use std::fmt::Debug;
use std::path::{Path, PathBuf};

/// A case: the parameters written in a scene file as `case: TAG(...)`, and what to do with them.
pub trait Case:
    Clone + Debug + PartialEq + Serialize + DeserializeOwned + Send + Sync + 'static
{
    /// The name on the command line (`sph run dam-break`), in logs and in output folders.
    const NAME: &'static str;
    /// The name in scene files (`case: dam_break(...)`): NAME in snake_case.
    const TAG: &'static str;
    /// One line for `sph list`.
    const ABOUT: &'static str;

    /// The built-in scene's RON text, if the case has one (`sph run NAME` runs it).
    fn default_scene() -> Option<&'static str> {
        None
    }

    /// Values that parse but cannot work: (the field as a dotted path, why).
    fn validate(&self) -> Result<(), (String, String)> {
        Ok(())
    }

    /// The simulation: particles, plugins and the diagnostics whose stats the report reads.
    fn build(scene: &Scene<Self>) -> SimResult<Simulation>;

    /// The field Foxglove's point cloud and `sph replay` colour particles by.
    fn cloud_field(&self) -> CloudField {
        CloudField::Pressure
    }

    /// Print the figures of a finished run and write its outputs (CSV, pictures), from its log
    /// alone: `sph run` and `sph report` both come here.
    fn report(run: &RunLog<Self>, out: &mut Outputs) -> Result<(), Failure>;

    /// `sph run NAME --sweep`: the case's study (several runs, one set of charts).
    fn sweep(_scene: &Scene<Self>, _study: &Study) -> Result<(), Failure> {
        Err(Failure::input(format!(
            "the case `{}` has no built-in sweep: vary it with --set",
            Self::NAME
        )))
    }

    /// `sph bench NAME`: the scenes of a benchmark series (growing particle counts), each run
    /// for about `steps` steps.
    fn bench(scene: &Scene<Self>, steps: u64) -> Vec<Scene<Self>> {
        let mut s = scene.clone();
        s.t_end = s.dt * steps as f64;
        vec![s]
    }

    /// `sph validate`: runs at a reduced size compared with the case's reference (`quick`: the
    /// smallest that still tells; what CI runs).
    fn validation(_quick: bool, _study: &Study) -> Result<Vec<Check>, Failure> {
        Ok(Vec::new())
    }

    /// `sph chart NAME FILE.csv ...`: a chart drawn from the CSV outputs of several runs (a
    /// study run in pieces); the files written.
    fn chart(_csv: &[PathBuf], _out: &Path) -> Result<Vec<String>, Failure> {
        Err(Failure::input(format!(
            "the case `{}` has no chart of several runs",
            Self::NAME
        )))
    }
}

/// One line of `sph validate`'s table: a figure of a reduced run against its reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    pub case: String,
    pub figure: String,
    /// The reference value (or the bound) and what it is.
    pub reference: String,
    pub value: f64,
    /// The allowed difference, in words (`|value - ref| <= 0.05`, `< 0.01 dx`).
    pub tolerance: String,
    pub pass: bool,
}

/// A scene: one case's parameters and how long and how often to log.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene<C> {
    pub case: C,
    /// Time step, s: the fixed step, or the largest one where the step is adaptive.
    pub dt: f64,
    /// End time, s (an upper bound when the case stops at steady state).
    pub t_end: f64,
    /// Steps between logged frames (the first and last are always logged).
    pub frame_every: u64,
    /// Steps between logged stats.
    pub stats_every: u64,
}

/// The scene file's layout; `case` written as the case's tag around its parameters.
#[derive(Serialize, Deserialize)]
#[serde(rename = "Scene", deny_unknown_fields)]
struct SceneFile<T> {
    case: T,
    dt: f64,
    t_end: f64,
    frame_every: u64,
    stats_every: u64,
}

/// A case's parameters with its tag: `dam_break(...)` in RON, `{"dam_break": {...}}` in JSON.
struct Tagged<C>(C);

impl<C: Case> Serialize for Tagged<C> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_newtype_variant("Case", 0, C::TAG, &self.0)
    }
}

impl<'de, C: Case> Deserialize<'de> for Tagged<C> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit<C>(std::marker::PhantomData<C>);
        impl<'de, C: Case> serde::de::Visitor<'de> for Visit<C> {
            type Value = Tagged<C>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "the case `{}(...)`", C::TAG)
            }
            fn visit_enum<A: serde::de::EnumAccess<'de>>(
                self,
                data: A,
            ) -> Result<Self::Value, A::Error> {
                use serde::de::{Error, VariantAccess};
                let (Ident(tag), variant) = data.variant()?;
                if tag != C::TAG {
                    return Err(A::Error::custom(format!(
                        "the case is `{tag}`, not `{}`",
                        C::TAG
                    )));
                }
                variant.newtype_variant::<C>().map(Tagged)
            }
        }
        // The variant list only feeds messages; the visitor checks the tag itself.
        d.deserialize_enum("Case", &[], Visit(std::marker::PhantomData))
    }
}

/// An enum variant's name, as a deserializer gives identifiers (RON does not give them as
/// strings).
pub(crate) struct Ident(pub(crate) String);

impl<'de> Deserialize<'de> for Ident {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit;
        impl serde::de::Visitor<'_> for Visit {
            type Value = Ident;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a name")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Ident, E> {
                Ok(Ident(v.to_string()))
            }
        }
        d.deserialize_identifier(Visit)
    }
}

impl<C: Case> Serialize for Scene<C> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        SceneFile {
            case: Tagged(self.case.clone()),
            dt: self.dt,
            t_end: self.t_end,
            frame_every: self.frame_every,
            stats_every: self.stats_every,
        }
        .serialize(s)
    }
}

impl<'de, C: Case> Deserialize<'de> for Scene<C> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let f = SceneFile::<Tagged<C>>::deserialize(d)?;
        Ok(Scene {
            case: f.case.0,
            dt: f.dt,
            t_end: f.t_end,
            frame_every: f.frame_every,
            stats_every: f.stats_every,
        })
    }
}

impl<C: Case> Scene<C> {
    /// The run settings and the case's own rules; errors name the field.
    pub fn validate(&self) -> Result<(), (String, String)> {
        if !(self.dt > 0.0 && self.dt.is_finite()) {
            return Err((
                "dt".into(),
                format!("must be a positive number of seconds, got {}", self.dt),
            ));
        }
        if !(self.t_end > 0.0 && self.t_end.is_finite()) {
            return Err((
                "t_end".into(),
                format!("must be positive, got {}", self.t_end),
            ));
        }
        if self.frame_every == 0 {
            return Err(("frame_every".into(), "must be at least 1".into()));
        }
        if self.stats_every == 0 {
            return Err(("stats_every".into(), "must be at least 1".into()));
        }
        self.case.validate()
    }

    /// The scene as RON text (what the log stores).
    pub fn to_ron(&self) -> String {
        let cfg = ron::ser::PrettyConfig::new()
            .extensions(ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES);
        ron::ser::to_string_pretty(self, cfg).expect("scenes serialise")
    }

    /// Parse RON text (`file` names it in errors) and check it; errors name the file, the line
    /// and the field.
    pub fn from_ron(file: &str, text: &str) -> Result<Self, sph_engine::scene::SceneError> {
        let scene: Scene<C> = sph_engine::scene::parse_ron(file, text)?;
        scene
            .validate()
            .map_err(|(field, message)| sph_engine::scene::SceneError::Invalid {
                file: file.to_string(),
                line: sph_engine::scene::field_line(text, &field),
                field,
                message,
            })?;
        Ok(scene)
    }

    /// The same scene with other case parameters (a study's variant).
    pub fn with(&self, case: C) -> Self {
        Scene {
            case,
            ..self.clone()
        }
    }
}
