//! The weakly-compressible fluid solver: continuity, equation of state, momentum, gravity,
//! integrators, time-step control and divergence checks, each a system of its own.

pub mod continuity;
pub mod cspm;
pub mod divergence;
pub mod eos;
pub mod integrate;
mod lanes;
pub mod momentum;
pub mod params;
pub mod plugin;
pub mod settling;
pub mod shifting;
pub mod sps;
pub mod timestep;
pub mod transport;

pub use params::{FluidParams, PressureGradient, PressureModel};
pub use plugin::{DensityRates, FluidPlugin, Integrator, TimeStepping};
