//! # sph-cases
//!
//! The validation cases of the paper as scene types, builders, reference solutions and error
//! metrics. Scene files (`*.ron` beside this crate) are embedded as the built-in cases.

pub mod cavity;
pub mod dam_break;
pub mod fluid_scene;
pub mod heat_plate;
pub mod reference;
pub mod scene;
pub mod still_water;
pub mod waves;

pub use scene::{builtin, builtins, load_scene, Case, Scene};
