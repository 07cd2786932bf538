//! # sph-engine
//!
//! The core of a 2D SPH engine in ECS style: particles are [`hecs`] entities carrying
//! [`components`]; [`schedule::System`]s run in named [`schedule::Stage`]s each time step;
//! [`simulation::Plugin`]s spawn particles and add systems (boundary treatments are plugins);
//! logged steps go to MCAP files ([`log`]) from which any frame can be loaded back.
//!
//! ```
//! use sph_engine::prelude::*;
//! let mut sim = Simulation::new();
//! sim.world.spawn((Position(glam::DVec2::ZERO), Temperature(1.0)));
//! sim.clock_mut().dt = 1e-3;
//! sim.add_system(Stage::Integrate, system("cool", |world, _res| {
//!     for t in world.query_mut::<&mut Temperature>() { t.0 *= 0.5; }
//!     Ok(())
//! }));
//! sim.step().unwrap();
//! assert_eq!(sim.clock().step, 1);
//! ```

pub mod cell_grid;
pub mod components;
pub mod error;
pub mod frame;
pub mod kernels;
pub mod log;
pub mod reduction;
pub mod registry;
pub mod requirements;
pub mod resources;
pub mod ron_value;
pub mod scene;
pub mod schedule;
pub mod simulation;
pub mod structure;

/// The names most code needs.
pub mod prelude {
    pub use crate::cell_grid::{CellGrid, NeighbourList};
    pub use crate::components::*;
    pub use crate::error::{SimError, SimResult};
    pub use crate::frame::ParticleFrame;
    pub use crate::kernels::{Kernel, KernelKind};
    pub use crate::registry::{ComponentRegistry, Snapshot};
    pub use crate::requirements::Requirement;
    pub use crate::resources::Resources;
    pub use crate::schedule::{system, Neighbourhood, Stage, System};
    pub use crate::simulation::{
        Clock, Control, ParticleIds, Passes, Plugin, Restored, RunEnd, Simulation, Stats, Substep,
    };
    pub use glam::DVec2;
    pub use hecs::World;
}
