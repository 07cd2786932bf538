//! # sph-systems
//!
//! The physics systems and boundary plugins of the SPH engine. Each module holds one concept:
//! a system (something that runs in a stage each step) and the plugin that sets it up.
//!
//! - the neighbour search ([`neighbours`]), the wall images it carries ([`images`]) and the
//!   driver every pair loop runs through ([`pair_sum`]);
//! - the physics: the fluid ([`fluid`]), heat conduction ([`heat`]), free-surface detection,
//!   density corrections and the background pressure;
//! - the boundary treatments ([`boundary`]);
//! - a small linear-algebra module ([`linalg`]).

pub mod background_pressure;
pub mod boundary;
pub mod fluid;
pub mod free_surface;
pub mod heat;
pub mod images;
pub mod linalg;
pub mod neighbours;
pub mod open_boundary;
pub mod outside_count;
pub mod pair_sum;
pub mod probes;
pub mod reach;
pub mod shepard;
pub mod summation_density;
pub mod wall_force;

pub use boundary::lennard_jones::{LennardJones, LennardJonesPlugin};
pub use boundary::mirrored_thermal::MirroredThermalLayers;
pub use boundary::no_slip_walls::NoSlipWallPlugin;
pub use boundary::virtual_type_i::{ContourSegment, VirtualTypeIPlugin};
pub use heat::HeatPlugin;
pub use neighbours::{NeighbourPlugin, NeighbourState};
pub use shepard::ShepardFilter;
