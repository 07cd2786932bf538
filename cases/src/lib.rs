//! # sph-cases
//!
//! The cases the engine runs by name, and what runs them. A case ([`Case`]) is a type of scene
//! parameters that knows how to check itself, build its simulation and report a finished run
//! from its log; the [`Registry`] finds cases by name, the [`runner`] runs, reports and resumes
//! them. Each built-in case is one module here: its scene, build, figures and report (the
//! paper's heat plate, still water, shear cavity and dam break, and free-form fluid scenes).
//! [`plot`] draws the charts and field pictures the reports write.
//!
//! The built-in scenes (`*.ron` beside this crate) are embedded.

pub mod beach_wave;
pub mod case;
pub mod cavity;
pub mod csv_table;
pub mod cylinder;
pub mod dam_break;
pub mod elliptical_drop;
pub mod failure;
pub mod fluid_scene;
pub mod heat_plate;
pub mod matrix;
pub mod plot;
pub mod reference;
pub mod registry;
pub mod report;
pub mod runner;
pub mod settings;
pub mod still_water;
pub mod study;
pub mod taylor_green;
pub mod treatment;
pub mod waves;

pub use case::{Case, Check, Scene};
pub use failure::Failure;
pub use registry::{builtin, load, AnyScene, Registry};
pub use report::{Outputs, RunLog};
pub use study::Study;
