//! # sph-systems
//!
//! The physics systems and boundary plugins of the SPH engine. Each module holds one concept:
//! a system (something that runs in a stage each step) and the plugin that sets it up.

pub mod background_pressure;
pub mod dynamic_boundary;
pub mod fluid;
pub mod free_surface;
pub mod geometric_reflection;
pub mod ghost_node_density;
pub mod heat;
pub mod lennard_jones;
pub mod mirrored_thermal;
pub mod motion;
pub mod neighbours;
pub mod no_slip_walls;
pub mod periodic;
pub mod shepard;
pub mod summation_density;
pub mod virtual_type_i;
pub mod virtual_type_ii;
pub mod wall_images;
pub mod walls;

pub use heat::HeatPlugin;
pub use lennard_jones::{LennardJones, LennardJonesPlugin};
pub use mirrored_thermal::MirroredThermalLayers;
pub use neighbours::{NeighbourPlugin, NeighbourState};
pub use no_slip_walls::NoSlipWallPlugin;
pub use shepard::ShepardFilter;
pub use virtual_type_i::{ContourSegment, VirtualTypeIPlugin};
