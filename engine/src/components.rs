//! Particle components: the six kinds of the design card and the data particles carry.
//!
//! A particle carries only what its scene needs: a heat-plate particle has a temperature but no
//! velocity, a dam-break particle has a velocity but no temperature. Every component that is part
//! of the state implements [`Logged`], which gives it a name and a flat f64 encoding, so that the
//! MCAP recorder can write it and the reader can restore it bit for bit.

use glam::DVec2;

/// A component that is part of the logged state.
///
/// `FIELDS` names the f64 values the component is written as (empty for kind markers). Plugins
/// implement it for their own components and register them with the
/// [`ComponentRegistry`](crate::registry::ComponentRegistry); the engine needs no edit.
pub trait Logged: hecs::Component + Copy {
    /// Name in logs and scene files (snake_case).
    const NAME: &'static str;
    /// Names of the f64 values, in order; empty for markers.
    const FIELDS: &'static [&'static str];
    /// Append the values to `out` (exactly `FIELDS.len()` of them).
    fn write(&self, out: &mut Vec<f64>);
    /// Rebuild from exactly `FIELDS.len()` values.
    fn read(values: &[f64]) -> Self;
}

/// Implements [`Logged`] for a unit struct (a kind marker).
#[macro_export]
macro_rules! logged_marker {
    ($t:ty, $name:literal) => {
        impl $crate::components::Logged for $t {
            const NAME: &'static str = $name;
            const FIELDS: &'static [&'static str] = &[];
            fn write(&self, _out: &mut Vec<f64>) {}
            fn read(_values: &[f64]) -> Self {
                Self
            }
        }
    };
}

/// Implements [`Logged`] for a newtype over f64.
#[macro_export]
macro_rules! logged_scalar {
    ($t:ident, $name:literal) => {
        impl $crate::components::Logged for $t {
            const NAME: &'static str = $name;
            const FIELDS: &'static [&'static str] = &[$name];
            fn write(&self, out: &mut Vec<f64>) {
                out.push(self.0);
            }
            fn read(values: &[f64]) -> Self {
                $t(values[0])
            }
        }
    };
}

/// Implements [`Logged`] for a newtype over `DVec2`.
#[macro_export]
macro_rules! logged_vec2 {
    ($t:ident, $name:literal) => {
        impl $crate::components::Logged for $t {
            const NAME: &'static str = $name;
            const FIELDS: &'static [&'static str] = &[concat!($name, ".x"), concat!($name, ".y")];
            fn write(&self, out: &mut Vec<f64>) {
                out.push(self.0.x);
                out.push(self.0.y);
            }
            fn read(values: &[f64]) -> Self {
                $t($crate::prelude::DVec2::new(values[0], values[1]))
            }
        }
    };
}

// ---- The six kinds of the design card ----

/// A fluid particle: moves, obeys continuity and momentum.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Fluid;
/// A virtual particle of type I: on the contour, fixed, carries imposed boundary values.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VirtualTypeI;
/// A virtual particle of type II: in a layer outside the contour, carries imposed (e.g. mirrored) values.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VirtualTypeII;
/// A boundary particle that obeys continuity and the equation of state but whose motion is prescribed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DynamicBoundary;
/// Takes part in heat conduction, with thermal diffusivity alpha = k / (rho c) in m^2/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Thermal {
    pub diffusivity: f64,
}
/// Free-surface detection on a fluid particle: the divergence of position
/// (2 inside a full 2D support, lower where the support is cut by the surface) and the flag the
/// detection set. A data component on every particle that takes part, rather than a marker
/// added and removed: toggling a component moves an entity between archetypes, which would
/// renumber the particles and force a neighbour rebuild every step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FreeSurface {
    pub divergence: f64,
    pub on_surface: bool,
}

logged_marker!(Fluid, "fluid");
logged_marker!(VirtualTypeI, "virtual_type_i");
logged_marker!(VirtualTypeII, "virtual_type_ii");
logged_marker!(DynamicBoundary, "dynamic_boundary");

impl Logged for FreeSurface {
    const NAME: &'static str = "free_surface";
    const FIELDS: &'static [&'static str] = &["free_surface.divergence", "free_surface.flag"];
    fn write(&self, out: &mut Vec<f64>) {
        out.push(self.divergence);
        out.push(if self.on_surface { 1.0 } else { 0.0 });
    }
    fn read(values: &[f64]) -> Self {
        FreeSurface {
            divergence: values[0],
            on_surface: values[1] != 0.0,
        }
    }
}

impl Logged for Thermal {
    const NAME: &'static str = "thermal";
    const FIELDS: &'static [&'static str] = &["thermal.diffusivity"];
    fn write(&self, out: &mut Vec<f64>) {
        out.push(self.diffusivity);
    }
    fn read(values: &[f64]) -> Self {
        Thermal {
            diffusivity: values[0],
        }
    }
}

// ---- Data ----

/// Position in m.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Position(pub DVec2);
/// Velocity in m/s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Velocity(pub DVec2);
/// Acceleration in m/s^2, written by the force stages, read by the integrator.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Acceleration(pub DVec2);
/// Mass in kg (per unit depth in 2D: kg/m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Mass(pub f64);
/// Density in kg/m^3 (kg/m^2 per unit depth in 2D).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Density(pub f64);
/// Rate of change of density, kg/m^3/s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DensityRate(pub f64);
/// Pressure in Pa.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pressure(pub f64);
/// Temperature in degrees C.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Temperature(pub f64);
/// dT/dt in degrees C per second, written by heat conduction, read by the integrator.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TemperatureRate(pub f64);

logged_vec2!(Position, "position");
logged_vec2!(Velocity, "velocity");
logged_vec2!(Acceleration, "acceleration");
logged_scalar!(Mass, "mass");
logged_scalar!(Density, "density");
logged_scalar!(DensityRate, "density_rate");
logged_scalar!(Pressure, "pressure");
logged_scalar!(Temperature, "temperature");
logged_scalar!(TemperatureRate, "temperature_rate");

/// The kind of a particle as a small integer, for logs and viewers: the first kind marker found.
pub fn kind_code(arch: &hecs::Archetype) -> u8 {
    if arch.has::<Fluid>() {
        1
    } else if arch.has::<VirtualTypeI>() {
        2
    } else if arch.has::<VirtualTypeII>() {
        3
    } else if arch.has::<DynamicBoundary>() {
        4
    } else if arch.has::<Thermal>() {
        5
    } else {
        0
    }
}

/// Names for [`kind_code`] values.
pub const KIND_NAMES: [&str; 6] = [
    "other",
    "fluid",
    "virtual_type_i",
    "virtual_type_ii",
    "dynamic_boundary",
    "thermal",
];

/// The [`kind_code`] of a logged group, from its component names (the same precedence: the
/// first kind marker of [`KIND_NAMES`] it has).
pub fn kind_code_of<S: AsRef<str>>(components: &[S]) -> u8 {
    (1..KIND_NAMES.len())
        .find(|&k| components.iter().any(|c| c.as_ref() == KIND_NAMES[k]))
        .unwrap_or(0) as u8
}

/// Number of particles of each kind code (index = [`kind_code`]).
pub fn count_kinds(world: &hecs::World) -> [usize; 6] {
    let mut n = [0usize; 6];
    for arch in world.archetypes() {
        if arch.has::<Position>() {
            n[kind_code(arch) as usize] += arch.len() as usize;
        }
    }
    n
}

/// A particle's identity: unique in its run, given once and kept through logs and resumes, so
/// that a particle can be followed from frame to frame (and across files: ParaView series, a
/// run split over processes). Pair sums run over each particle's neighbours in the order of
/// their ids, so that the sums do not depend on where a particle is stored.
///
/// [`Simulation::start`](crate::simulation::Simulation::start) numbers every particle that has
/// none, in storage order, from one past the largest id present; a system that creates
/// particles later (an inlet) takes new ids from [`ParticleIds`](crate::simulation::ParticleIds).
/// Logged as an f64, exact below 2^53.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ParticleId(pub u64);

impl Logged for ParticleId {
    const NAME: &'static str = "id";
    const FIELDS: &'static [&'static str] = &["id"];
    fn write(&self, out: &mut Vec<f64>) {
        out.push(self.0 as f64);
    }
    fn read(values: &[f64]) -> Self {
        ParticleId(values[0] as u64)
    }
}

/// Where a particle started, m: drift and displacement figures are measured from it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Origin(pub DVec2);
logged_vec2!(Origin, "origin");

/// A copy of a particle another process owns (a distributed run's halo): it takes part in the
/// sums of the particles near it, and is left out of every count, extreme and log. Not logged
/// (no process but its owner holds it for good); no single-process run has one.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Halo;

/// Incremented by whatever adds, removes or regroups particles during a run (open boundaries,
/// a distributed run's exchange), so that frames and neighbour lists built before know they
/// are stale even where every group kept its size.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StructureEpoch(pub u64);
