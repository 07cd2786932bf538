//! The fluid plugin: adds the fluid systems a scene needs, and spawns fluid particles.

use super::continuity::Continuity;
use super::cspm::CspmDensity;
use super::divergence::DivergenceCheck;
use super::eos::EquationOfState;
use super::integrate::{Euler, PredictorCorrector, SemiImplicitEuler, StepStart, Symplectic};
use super::momentum::{Gravity, Momentum};
use super::params::{FluidParams, PressureModel};
use super::timestep::TimeStepControl;
use crate::boundary::motion::Motions;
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
    /// Monaghan's predictor-corrector (SPHysics'), second order, two force evaluations per step.
    PredictorCorrector,
}

impl Integrator {
    /// The name scene files use.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Euler => "euler",
            Integrator::SemiImplicitEuler => "semi_implicit_euler",
            Integrator::Symplectic => "symplectic",
            Integrator::PredictorCorrector => "predictor_corrector",
        }
    }

    /// Force evaluations per step.
    pub fn passes(self) -> u32 {
        match self {
            Integrator::Symplectic | Integrator::PredictorCorrector => 2,
            Integrator::Euler | Integrator::SemiImplicitEuler => 1,
        }
    }
}

/// Fixed or CFL-controlled time step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeStepping {
    /// The CFL number: adaptive steps are cfl * bound; a fixed step must not exceed it.
    pub cfl: f64,
    pub adaptive: bool,
    /// The fixed step, or the largest adaptive one, s. The plugin sets the clock's step to it.
    pub dt: f64,
    /// Whether a fixed step above cfl x the bound stops the run (false: for stability
    /// studies, where only the divergence checks stop it).
    pub checked: bool,
}

impl Default for TimeStepping {
    /// A fixed step of 1e-4 s checked against 0.4 x the stability bound.
    fn default() -> Self {
        TimeStepping {
            cfl: 0.4,
            adaptive: false,
            dt: 1e-4,
            checked: true,
        }
    }
}

/// The weakly-compressible fluid: its systems (continuity, equation of state, momentum, gravity,
/// the integrator, the divergence check, the time-step control) and its particles' components.
///
/// Needs a neighbour search (`NeighbourPlugin`, added in any order; the start checks it). Compose it with [`FluidPlugin::default`] and the
/// builder methods, setting only what differs from water in a 1 m box:
///
/// ```
/// use sph_systems::fluid::{FluidPlugin, Integrator};
/// let fluid = FluidPlugin::default()
///     .sound_speed(20.0)
///     .artificial_viscosity(0.1)
///     .integrator(Integrator::Symplectic)
///     .adaptive(0.2, 1e-3);
/// assert_eq!(fluid.params.rho0, 1000.0);
/// assert!(fluid.stepping.adaptive);
/// ```
#[derive(Clone, Debug, PartialEq)]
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

impl Default for FluidPlugin {
    /// Water ([`FluidParams::default`]), explicit Euler at a fixed 1e-4 s, the domain [0, 1]^2,
    /// no CSPM, continuity computed in the momentum pass.
    fn default() -> Self {
        FluidPlugin {
            params: FluidParams::default(),
            integrator: Integrator::Euler,
            stepping: TimeStepping::default(),
            domain: (DVec2::ZERO, DVec2::ONE),
            cspm_density_every: 0,
            density_rates: DensityRates::Fused,
        }
    }
}

impl FluidPlugin {
    /// The fluid's properties, all at once.
    pub fn params(mut self, params: FluidParams) -> Self {
        self.params = params;
        self
    }
    pub fn rho0(mut self, rho0: f64) -> Self {
        self.params.rho0 = rho0;
        self
    }
    pub fn sound_speed(mut self, c0: f64) -> Self {
        self.params.sound_speed = c0;
        self
    }
    /// Kinematic viscosity, m^2/s.
    pub fn nu(mut self, nu: f64) -> Self {
        self.params.nu = nu;
        self
    }
    pub fn artificial_viscosity(mut self, alpha: f64) -> Self {
        self.params.artificial_viscosity = alpha;
        self
    }
    pub fn density_diffusion(mut self, delta: f64) -> Self {
        self.params.density_diffusion = delta;
        self
    }
    pub fn gravity(mut self, g: DVec2) -> Self {
        self.params.gravity = g;
        self
    }
    pub fn pressure(mut self, model: PressureModel) -> Self {
        self.params.pressure = model;
        self
    }
    pub fn integrator(mut self, integrator: Integrator) -> Self {
        self.integrator = integrator;
        self
    }
    /// A fixed step `dt`, checked against `cfl` x the stability bound at every step.
    pub fn fixed_step(mut self, dt: f64, cfl: f64) -> Self {
        self.stepping = TimeStepping {
            cfl,
            adaptive: false,
            dt,
            checked: true,
        };
        self
    }
    /// Steps of `cfl` x the stability bound, at most `dt_max`.
    pub fn adaptive(mut self, cfl: f64, dt_max: f64) -> Self {
        self.stepping = TimeStepping {
            cfl,
            adaptive: true,
            dt: dt_max,
            checked: true,
        };
        self
    }
    /// The region outside which a particle far away stops the run as diverged.
    pub fn domain(mut self, lo: DVec2, hi: DVec2) -> Self {
        self.domain = (lo, hi);
        self
    }
    pub fn density_rates(mut self, rates: DensityRates) -> Self {
        self.density_rates = rates;
        self
    }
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
        if self.integrator.passes() == 2 {
            b.add(StepStart::default());
        }
        world.spawn(b.build())
    }
}

impl FluidPlugin {
    /// The plugin's name, for the requirements of the plugins that need it.
    pub const NAME: &'static str = "fluid";
}

impl Plugin for FluidPlugin {
    fn name(&self) -> &str {
        Self::NAME
    }
    fn requires(&self) -> Vec<Requirement> {
        // Its pair loops read the neighbour lists.
        vec![Requirement::Plugin(
            crate::neighbours::NeighbourPlugin::NAME,
        )]
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        let f = &self.params;
        for (field, v) in [("rho0", f.rho0), ("sound_speed", f.sound_speed)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(SimError::config(
                    field,
                    format!("must be positive, got {v}"),
                ));
            }
        }
        if !(f.nu >= 0.0 && f.artificial_viscosity >= 0.0 && f.density_diffusion >= 0.0) {
            return Err(SimError::config(
                "nu/artificial_viscosity/density_diffusion",
                "viscosities and diffusion must be >= 0",
            ));
        }
        if !(self.stepping.cfl > 0.0 && self.stepping.cfl <= 1.0) {
            return Err(SimError::config(
                "cfl",
                format!("must be in (0, 1], got {}", self.stepping.cfl),
            ));
        }
        let dt = self.stepping.dt;
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(SimError::config(
                "dt",
                format!("the time step (the largest one when adaptive) must be positive, got {dt}"),
            ));
        }
        sim.clock_mut().dt = dt;
        sim.resources.insert(self.params);
        if self.cspm_density_every > 0 {
            // Before continuity: the rates then use the corrected density.
            sim.add_system(Stage::Density, CspmDensity::new(self.cspm_density_every));
        }
        // Sliding walls take the separate continuity pass, which sees them at rest (the
        // momentum pass's fused rates would see their slide): bit for bit the same otherwise.
        let slides = sim.resources.get::<Motions>().is_some_and(|m| m.slides());
        let rates = match self.density_rates {
            DensityRates::Fused if slides => DensityRates::Separate,
            r => r,
        };
        if rates == DensityRates::Separate {
            sim.add_system(Stage::Density, Continuity::default());
        }
        sim.add_system(Stage::State, EquationOfState);
        sim.add_system(Stage::Forces, Momentum::new(rates == DensityRates::Fused));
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
            Integrator::PredictorCorrector => {
                sim.registry_mut().register::<StepStart>();
                sim.resources.insert(Passes(2));
                sim.add_system(Stage::Integrate, PredictorCorrector);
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
        sim.add_system(
            Stage::Diagnostics,
            TimeStepControl {
                cfl: self.stepping.cfl,
                adaptive: self.stepping.adaptive,
                dt_max: dt,
                checked: self.stepping.checked,
            },
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::NeighbourPlugin;

    fn water() -> Simulation {
        let mut sim = Simulation::new();
        let fluid = FluidPlugin::default();
        for i in 0..4 {
            let x = DVec2::new(0.3 + 0.02 * i as f64, 0.5);
            fluid.spawn(&mut sim.world, x, DVec2::ZERO, 1000.0, 0.4);
        }
        sim
    }

    /// A scene with the fluid but no neighbour search is refused at the start, naming both
    /// (it used to panic on the missing neighbour state in the first step).
    #[test]
    fn the_fluid_without_a_neighbour_search_is_refused_by_name() {
        let mut sim = water();
        sim.add_plugin(&FluidPlugin::default()).unwrap();
        let err = sim.step().unwrap_err();
        assert!(matches!(err, SimError::Requirement { .. }), "{err}");
        assert_eq!(
            err.to_string(),
            "plugin `fluid` needs the plugin `neighbours`, which the scene does not add"
        );
        // Added after the fluid, the search is found: the order does not matter.
        sim.add_plugin(&NeighbourPlugin {
            kernel: Kernel::with_support(KernelKind::Cubic, 0.05),
            static_particles: false,
            skin: 0.2,
        })
        .unwrap();
        sim.step().unwrap();
    }

    /// A wall particle that enters continuity with its wall's velocity: the separate pass
    /// sums it with that velocity (at rest, the pair's rate is the moving fluid's alone); the
    /// fused pass of the momentum system, which has one velocity per particle, refuses it by
    /// name rather than summing it with the other.
    #[test]
    fn the_wall_velocity_enters_the_separate_continuity_and_the_fused_one_refuses_it() {
        use super::super::continuity::WallVelocity;
        let rate_with = |rates: DensityRates, wall: Option<WallVelocity>| {
            let mut sim = Simulation::new();
            let fluid = FluidPlugin::default()
                .gravity(DVec2::ZERO)
                .density_rates(rates);
            let a = DVec2::new(0.5, 0.5);
            fluid.spawn(&mut sim.world, a, DVec2::new(1.0, 0.0), 1000.0, 0.4);
            let mut b = hecs::EntityBuilder::new();
            b.add(Position(a + DVec2::new(0.02, 0.0)))
                .add(Velocity(DVec2::new(-1.0, 0.0)))
                .add(Mass(0.4))
                .add(Density(1000.0))
                .add(Pressure(0.0));
            if let Some(w) = wall {
                b.add(w);
            }
            sim.world.spawn(b.build());
            sim.add_plugin(&fluid).unwrap();
            sim.add_plugin(&NeighbourPlugin {
                kernel: Kernel::with_support(KernelKind::Cubic, 0.05),
                static_particles: false,
                skin: 0.2,
            })
            .unwrap();
            sim.step()?;
            let mut q = sim.world.query::<(&DensityRate, &Fluid)>();
            Ok::<f64, SimError>(q.iter().next().unwrap().0 .0)
        };
        let mirrored = rate_with(DensityRates::Separate, None).unwrap();
        let wall = rate_with(DensityRates::Separate, Some(WallVelocity(DVec2::ZERO))).unwrap();
        // m (v_a - v_b) . grad W: the approach at 2 m/s, then at 1 m/s.
        assert!(mirrored > 0.0, "{mirrored}");
        assert!(
            (wall / mirrored - 0.5).abs() < 1e-12,
            "{wall} against {mirrored}"
        );
        let fused = rate_with(DensityRates::Fused, Some(WallVelocity(DVec2::ZERO)));
        let err = fused.unwrap_err().to_string();
        assert!(
            err.contains("density_rates") && err.contains("Separate"),
            "{err}"
        );
    }
}
