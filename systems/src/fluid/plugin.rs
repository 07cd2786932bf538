//! The fluid plugin: adds the fluid systems a scene needs, and spawns fluid particles.

use super::continuity::Continuity;
use super::cspm::CspmDensity;
use super::divergence::DivergenceCheck;
use super::eos::EquationOfState;
use super::integrate::{Euler, SemiImplicitEuler, StepStart, Symplectic};
use super::momentum::{Gravity, Momentum};
use super::params::{FluidParams, PressureModel};
use super::timestep::TimeStepControl;
use serde::{Deserialize, Serialize};
use sph_engine::prelude::*;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Explicit Euler, first order (the paper's).
    Euler,
    /// Semi-implicit (symplectic) Euler: kick then drift, one force evaluation per step.
    SemiImplicitEuler,
    /// Symplectic position Verlet, second order, two force evaluations per step.
    Symplectic,
}

impl Integrator {
    /// The name scene files use.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Euler => "euler",
            Integrator::SemiImplicitEuler => "semi_implicit_euler",
            Integrator::Symplectic => "symplectic",
        }
    }
}

/// Fixed or CFL-controlled time step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeStepping {
    /// The CFL number: adaptive steps are cfl * bound; a fixed step must not exceed it.
    pub cfl: f64,
    pub adaptive: bool,
}

pub struct FluidPlugin {
    pub params: FluidParams,
    pub integrator: Integrator,
    pub stepping: TimeStepping,
    /// The domain for the divergence check.
    pub domain: (DVec2, DVec2),
    /// CSPM density correction every this many steps (0: none); see [`CspmDensity`].
    pub cspm_density_every: u64,
    /// Where the continuity rates are computed.
    pub density_rates: DensityRates,
}

/// Where the continuity equation's rates drho/dt come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DensityRates {
    /// In the momentum pass: bit-identical to `Separate`, one pass over the pairs cheaper.
    Fused,
    /// In a Continuity system of the Density stage: the rates are there before the forces,
    /// for a plugin of the State stage that reads them.
    Separate,
    /// None: another system sets the density each pass (summation density), so continuity
    /// would be work thrown away.
    None,
}

impl FluidPlugin {
    /// Spawn one fluid particle with what the chosen integrator needs.
    pub fn spawn(
        &self,
        world: &mut World,
        x: DVec2,
        v: DVec2,
        rho: f64,
        mass: f64,
    ) -> hecs::Entity {
        let mut b = hecs::EntityBuilder::new();
        b.add(Fluid)
            .add(Position(x))
            .add(Velocity(v))
            .add(Acceleration(DVec2::ZERO))
            .add(Mass(mass))
            .add(Density(rho))
            .add(DensityRate(0.0))
            .add(Pressure(self.params.eos(rho)));
        if self.integrator == Integrator::Symplectic {
            b.add(StepStart::default());
        }
        world.spawn(b.build())
    }
}

impl Plugin for FluidPlugin {
    fn name(&self) -> &str {
        "fluid"
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        let f = &self.params;
        for (field, v) in [("rho0", f.rho0), ("c0", f.c0)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(SimError::config(
                    field,
                    format!("must be positive, got {v}"),
                ));
            }
        }
        if !(f.nu >= 0.0 && f.alpha >= 0.0 && f.delta >= 0.0) {
            return Err(SimError::config(
                "nu/alpha/delta",
                "viscosities and diffusion must be >= 0",
            ));
        }
        if !(self.stepping.cfl > 0.0 && self.stepping.cfl <= 1.0) {
            return Err(SimError::config(
                "cfl",
                format!("must be in (0, 1], got {}", self.stepping.cfl),
            ));
        }
        sim.resources.insert(self.params);
        if self.cspm_density_every > 0 {
            // Before continuity: the rates then use the corrected density.
            sim.add_system(Stage::Density, CspmDensity::new(self.cspm_density_every));
        }
        if self.density_rates == DensityRates::Separate {
            sim.add_system(Stage::Density, Continuity::default());
        }
        sim.add_system(Stage::State, EquationOfState);
        sim.add_system(
            Stage::Forces,
            Momentum::new(self.density_rates == DensityRates::Fused),
        );
        // The modified pressure carries gravity in P_mod; a scene without gravity runs no gravity system.
        if f.pressure == PressureModel::Absolute && f.gravity != DVec2::ZERO {
            sim.add_system(Stage::Forces, Gravity);
        }
        match self.integrator {
            Integrator::Euler => sim.add_system(Stage::Integrate, Euler),
            Integrator::SemiImplicitEuler => sim.add_system(Stage::Integrate, SemiImplicitEuler),
            Integrator::Symplectic => {
                sim.registry_mut().register::<StepStart>();
                sim.resources.insert(Passes(2));
                sim.add_system(Stage::Integrate, Symplectic);
            }
        }
        // The divergence check runs first: its message names the particle nearest the cause.
        sim.add_system(
            Stage::Diagnostics,
            DivergenceCheck {
                lo: self.domain.0,
                hi: self.domain.1,
                margin: 0.5 * (self.domain.1 - self.domain.0).max_element(),
            },
        );
        let dt_max = sim.clock().dt;
        sim.add_system(
            Stage::Diagnostics,
            TimeStepControl {
                cfl: self.stepping.cfl,
                adaptive: self.stepping.adaptive,
                dt_max,
            },
        );
        Ok(())
    }
}
