//! # sph-systems
//!
//! The physics systems and boundary plugins of the SPH engine. Each module holds one concept:
//! a system (something that runs in a stage each step) and the plugin that sets it up.

pub mod dynamic_boundary;
pub mod fluid;
pub mod free_surface;
pub mod geometric_reflection;
pub mod heat;
pub mod mirrored_thermal;
pub mod neighbours;
pub mod periodic;
pub mod virtual_type_i;
pub mod virtual_type_ii;
pub mod wall_images;
pub mod walls;

pub use heat::HeatPlugin;
pub use mirrored_thermal::MirroredThermalLayers;
pub use neighbours::{NeighbourPlugin, NeighbourState};
pub use virtual_type_i::{ContourSegment, VirtualTypeIPlugin};
