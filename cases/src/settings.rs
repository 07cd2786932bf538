//! One set of fluid settings for every fluid scene (`fluid: (...)` in the scene file), one name
//! per parameter from the file to the system that uses it, and what builds the fluid from them:
//! the fluid plugin, the neighbour search and the density, pressure and free-surface systems
//! the settings ask for.

use serde::{Deserialize, Serialize};
use sph_engine::prelude::*;
use sph_systems::background_pressure::AddBackgroundPressure;
use sph_systems::fluid::settling::Settling;
use sph_systems::fluid::shifting::{ParticleShifting, Shifting};
use sph_systems::fluid::sps::{Sps, SpsTurbulence};
use sph_systems::fluid::transport::{
    give_offsets, TransportOffset, TransportShift, TransportStress, TransportVelocity,
};
use sph_systems::fluid::{
    DensityRates, FluidParams, FluidPlugin, Integrator, PressureGradient, PressureModel,
    TimeStepping,
};
use sph_systems::free_surface::{FreeSurfacePlugin, SurfacePressure};
use sph_systems::summation_density::SummationDensity;
use sph_systems::{NeighbourPlugin, ShepardFilter};

/// How stiff the weakly-compressible fluid is: the speed of sound c0 (B = c0^2 rho0 / gamma).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum Stiffness {
    /// The Tait constant B in Pa (the paper's dam break: 0.85e5), c0 = sqrt(7 B / rho0).
    TaitB(f64),
    /// The speed of sound in m/s.
    SoundSpeed(f64),
    /// The usual rule: c0 = 10 sqrt(2 g H), ten times the speed of a fall from the top of the
    /// water (H: the height of the fluid).
    TenTimesMaxSpeed,
    /// c0 = U / mach for the scene's reference speed U (the cavity's lid; which also raises c0
    /// where viscosity rules, see the cavity).
    Mach(f64),
}

impl Stiffness {
    /// The speed of sound for reference density `rho0`, a scene's fall speed sqrt(2 g H) and its
    /// reference flow speed (each asked for only by the rule that needs it).
    pub fn sound_speed(
        self,
        rho0: f64,
        fall_speed: impl FnOnce() -> f64,
        flow_speed: impl FnOnce() -> f64,
    ) -> f64 {
        match self {
            Stiffness::TaitB(b) => (7.0 * b / rho0).sqrt(),
            Stiffness::SoundSpeed(c) => c,
            Stiffness::TenTimesMaxSpeed => 10.0 * fall_speed(),
            Stiffness::Mach(m) => flow_speed() / m,
        }
    }
}

/// How the fluid's density evolves.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum DensityModel {
    /// The continuity equation (paper eq. 05), with delta-SPH diffusion if `density_diffusion`.
    #[default]
    Continuity,
    /// rho = sum_b m_b W_ab each pass: needs a complete support at the walls (ghost layers).
    Summation,
    /// CSPM-corrected density every step (Chen et al. 1999; the paper's dam break), exact for a
    /// linear density also where the support is cut.
    Cspm,
}

/// Where the fluid starts.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum InitialDensity {
    /// The EOS pressure is hydrostatic from the start, rho0 g below the top of the water.
    #[default]
    Hydrostatic,
    /// rho0 everywhere: the fluid starts out of equilibrium and settles under gravity.
    Uniform,
}

/// The time integrator; `auto`: the case's choice for the scene's wall treatment.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorChoice {
    #[default]
    Auto,
    /// Explicit Euler (the paper's).
    Euler,
    /// Kick then drift: one force evaluation per step.
    SemiImplicitEuler,
    /// Position Verlet, two force evaluations per step.
    Symplectic,
    /// Monaghan's predictor-corrector (SPHysics'), two force evaluations per step.
    PredictorCorrector,
}

impl From<Integrator> for IntegratorChoice {
    fn from(i: Integrator) -> Self {
        match i {
            Integrator::Euler => IntegratorChoice::Euler,
            Integrator::SemiImplicitEuler => IntegratorChoice::SemiImplicitEuler,
            Integrator::Symplectic => IntegratorChoice::Symplectic,
            Integrator::PredictorCorrector => IntegratorChoice::PredictorCorrector,
        }
    }
}

impl IntegratorChoice {
    /// The integrator, `auto` resolved to `case_choice`.
    pub fn resolve(self, case_choice: Integrator) -> Integrator {
        match self {
            IntegratorChoice::Auto => case_choice,
            IntegratorChoice::Euler => Integrator::Euler,
            IntegratorChoice::SemiImplicitEuler => Integrator::SemiImplicitEuler,
            IntegratorChoice::Symplectic => Integrator::Symplectic,
            IntegratorChoice::PredictorCorrector => Integrator::PredictorCorrector,
        }
    }
}

/// The time step; `auto`: the case's choice for the scene's wall treatment.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum TimeStep {
    #[default]
    Auto,
    /// The scene's `dt`, checked at every step against cfl x the stability bound.
    Fixed { cfl: f64 },
    /// cfl x the stability bound, at most `dt_max` (None: the scene's `dt`).
    Adaptive {
        cfl: f64,
        #[serde(default)]
        dt_max: Option<f64>,
    },
    /// The scene's `dt`, not checked against the bound (the bound still logged as `dt_bound`):
    /// for stability studies, where the divergence checks alone say whether a step holds.
    Unchecked,
}

/// Free-surface marking: particles with div r below `threshold` (2 inside a full 2D support),
/// and the pressure rule on them.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FreeSurfaceSettings {
    pub threshold: f64,
    /// keep, zero (P = 0, the paper's dam break) or no_tension (P >= 0).
    pub pressure: SurfacePressure,
}

fn down() -> (f64, f64) {
    (0.0, -9.81)
}

fn absolute() -> PressureModel {
    PressureModel::Absolute
}

fn symmetric() -> PressureGradient {
    PressureGradient::Symmetric
}

/// The fluid of a scene.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FluidSettings {
    /// Reference density, kg/m^3.
    pub rho0: f64,
    pub stiffness: Stiffness,
    /// Kinematic viscosity, m^2/s (the laminar term of eq. 06).
    pub nu: f64,
    /// Monaghan's artificial viscosity alpha (0: none).
    #[serde(default)]
    pub artificial_viscosity: f64,
    /// delta-SPH density diffusion (0.1 is usual; 0: none), with the hydrostatic correction.
    #[serde(default)]
    pub density_diffusion: f64,
    /// m/s^2, a vector (tilt it for a tilted tank).
    #[serde(default = "down")]
    pub gravity: (f64, f64),
    pub kernel: KernelKind,
    /// The kernel support k h in particle spacings (cubic spline h = 1.3 dx: 2.6).
    pub support_dx: f64,
    /// `absolute` (the Tait pressure, gravity a body force) or `modified` (the paper's eqs.
    /// 22-23: P - rho0 g (H - y), gravity dropped).
    #[serde(default = "absolute")]
    pub pressure: PressureModel,
    /// `symmetric` (eq. 06), `difference` or `cspm`.
    #[serde(default = "symmetric")]
    pub pressure_gradient: PressureGradient,
    #[serde(default)]
    pub density: DensityModel,
    /// Steps between Shepard density renormalisations (0: none; continuity density only).
    #[serde(default)]
    pub shepard_every: u64,
    /// Background pressure / (rho0 c0^2), added to the Tait pressure (0: none).
    #[serde(default)]
    pub background_pressure: f64,
    #[serde(default)]
    pub initial_density: InitialDensity,
    #[serde(default)]
    pub integrator: IntegratorChoice,
    #[serde(default)]
    pub time_step: TimeStep,
    /// Free-surface marking (None: no marking).
    #[serde(default)]
    pub free_surface: Option<FreeSurfaceSettings>,
    /// Sub-particle-scale turbulence (None: none); `Some(())` for the usual constants.
    #[serde(default)]
    pub turbulence: Option<Turbulence>,
    /// Particle shifting (None: none); `Some(coefficient: 4.0)` for Sun et al.'s constants
    /// ([`sph_systems::fluid::shifting`]).
    #[serde(default)]
    pub shifting: Option<ShiftingSettings>,
    /// A damped start for water meant to be at rest (None: none): the fluid's velocities are
    /// damped until `until` s ([`sph_systems::fluid::settling`]).
    #[serde(default)]
    pub settling: Option<SettlingSettings>,
    /// The transport-velocity formulation of Adami et al. (2013) for confined flows (None:
    /// none); `Some(())` for a background pressure of 5 rho0 c0^2
    /// ([`sph_systems::fluid::transport`]). Not with `shifting`.
    #[serde(default)]
    pub transport_velocity: Option<TransportSettings>,
}

/// The transport-velocity formulation's settings ([`sph_systems::fluid::transport`]).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TransportSettings {
    /// The background pressure p_b / (rho0 c0^2) that carries the particles: of the order of
    /// the reference pressure (Adami et al.); 5 by default, measured on the Taylor-Green
    /// vortex (docs/validation/general-flows.md: at 1 it decays 37 % too fast at 50 x 50).
    #[serde(default = "transport_background")]
    pub background: f64,
}

fn transport_background() -> f64 {
    5.0
}

/// Settling's settings ([`sph_systems::fluid::settling`]).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SettlingSettings {
    /// The damping ends at this time, s.
    pub until: f64,
    /// The damping rate, 1/s: 10 damps the slowest sloshing of a tank a metre long (about
    /// 5 rad/s) past critical.
    #[serde(default = "settling_rate")]
    pub rate: f64,
}

fn settling_rate() -> f64 {
    10.0
}

/// Particle shifting's settings ([`sph_systems::fluid::shifting`]); each has a default.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ShiftingSettings {
    /// A in dr = -A h U dt sum_b V_b [1 + R (W/W(dx))^n] grad W.
    #[serde(default = "shift_coefficient")]
    pub coefficient: f64,
    /// The largest shift per step, in spacings.
    #[serde(default = "shift_max")]
    pub max_dx: f64,
    /// div r below which a particle is near a free surface and moves along it only.
    #[serde(default = "shift_surface")]
    pub surface: f64,
}

fn shift_coefficient() -> f64 {
    Shifting::new(1.0).coefficient
}

fn shift_max() -> f64 {
    Shifting::new(1.0).max_dx
}

fn shift_surface() -> f64 {
    Shifting::new(1.0).surface
}

impl ShiftingSettings {
    pub fn params(&self, dx: f64) -> Shifting {
        Shifting {
            coefficient: self.coefficient,
            max_dx: self.max_dx,
            surface: self.surface,
            ..Shifting::new(dx)
        }
    }
}

fn smagorinsky() -> f64 {
    0.12
}

fn isotropic() -> f64 {
    0.0066
}

/// The SPS closure of Dalrymple & Rogers (2006) ([`sph_systems::fluid::sps`]), its filter width
/// the particle spacing.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Turbulence {
    /// Smagorinsky constant C_s.
    #[serde(default = "smagorinsky")]
    pub cs: f64,
    /// The isotropic stress's constant C_I.
    #[serde(default = "isotropic")]
    pub ci: f64,
}

impl Default for Turbulence {
    fn default() -> Self {
        Turbulence {
            cs: smagorinsky(),
            ci: isotropic(),
        }
    }
}

/// What a case tells the fluid about its scene.
#[derive(Clone, Copy, Debug)]
pub struct FluidContext {
    /// Particle spacing, m.
    pub dx: f64,
    /// The region a particle far outside of stops the run.
    pub domain: (DVec2, DVec2),
    /// The height of the water, m (for `ten_times_max_speed` and the modified pressure's H).
    pub height: f64,
    /// The top of the water (the modified pressure's free surface), m.
    pub surface: f64,
    /// The scene's reference flow speed (for `mach`), m/s.
    pub flow_speed: f64,
    /// The scene's dt.
    pub dt: f64,
    /// The case's choices where the settings say `auto`.
    pub auto_integrator: Integrator,
    pub auto_time_step: TimeStep,
    /// Steps between logged stats (free-surface marks are then logged).
    pub stats_every: u64,
    /// Continuity in the momentum pass (bit-identical, one pass cheaper) or its own system.
    pub fused_continuity: bool,
}

/// A rule broken: (field, why).
type Invalid = (String, String);

impl FluidSettings {
    /// Values that cannot work; fields named as `fluid.NAME`.
    pub fn check(&self) -> Result<(), Invalid> {
        let bad = |f: &str, m: String| Err((format!("fluid.{f}"), m));
        if !(self.rho0 > 0.0 && self.rho0.is_finite()) {
            return bad("rho0", format!("must be positive, got {}", self.rho0));
        }
        match self.stiffness {
            Stiffness::TaitB(v) | Stiffness::SoundSpeed(v) if !(v > 0.0 && v.is_finite()) => {
                return bad("stiffness", format!("must be positive, got {v}"));
            }
            Stiffness::Mach(m) if !(m > 0.0 && m <= 0.5) => {
                return bad(
                    "stiffness",
                    format!("mach must be in (0, 0.5] for a weakly compressible fluid, got {m}"),
                );
            }
            _ => {}
        }
        for (f, v) in [
            ("nu", self.nu),
            ("artificial_viscosity", self.artificial_viscosity),
            ("density_diffusion", self.density_diffusion),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(f, format!("must be zero or positive, got {v}"));
            }
        }
        if !(self.gravity.0.is_finite() && self.gravity.1.is_finite()) {
            return bad("gravity", "must be finite".into());
        }
        if !(self.support_dx >= 1.0 && self.support_dx <= 6.0) {
            return bad(
                "support_dx",
                format!("must be between 1 and 6 spacings, got {}", self.support_dx),
            );
        }
        if !(self.background_pressure >= 0.0 && self.background_pressure <= 10.0) {
            return bad(
                "background_pressure",
                format!(
                    "must be between 0 and 10 (in units of rho0 c0^2), got {}",
                    self.background_pressure
                ),
            );
        }
        if self.density == DensityModel::Cspm && self.density_diffusion > 0.0 {
            return bad(
                "density_diffusion",
                "CSPM density is summed anew every step: set density_diffusion to 0 with it".into(),
            );
        }
        if self.shepard_every > 0 && self.density != DensityModel::Continuity {
            return bad(
                "shepard_every",
                "the Shepard filter renormalises a continuity density: with summation or CSPM density set it to 0".into(),
            );
        }
        match self.time_step {
            TimeStep::Fixed { cfl } | TimeStep::Adaptive { cfl, .. }
                if !(cfl > 0.0 && cfl <= 1.0) =>
            {
                return bad("time_step", format!("cfl must be in (0, 1], got {cfl}"));
            }
            TimeStep::Adaptive {
                dt_max: Some(d), ..
            } if !(d > 0.0 && d.is_finite()) => {
                return bad("time_step", format!("dt_max must be positive, got {d}"));
            }
            _ => {}
        }
        if let Some(t) = self.turbulence {
            for (f, v) in [("cs", t.cs), ("ci", t.ci)] {
                if !(v >= 0.0 && v.is_finite()) {
                    return bad(
                        &format!("turbulence.{f}"),
                        format!("must be zero or positive, got {v}"),
                    );
                }
            }
        }
        if let Some(sh) = self.shifting {
            for (f, v, lo, hi) in [
                ("coefficient", sh.coefficient, 0.0, 100.0),
                ("max_dx", sh.max_dx, 0.0, 1.0),
                ("surface", sh.surface, 0.0, 3.0),
            ] {
                if !(v > lo && v <= hi) {
                    return bad(
                        &format!("shifting.{f}"),
                        format!("must be in ({lo}, {hi}], got {v}"),
                    );
                }
            }
        }
        if let Some(tv) = self.transport_velocity {
            if !(tv.background > 0.0 && tv.background <= 100.0) {
                return bad(
                    "transport_velocity.background",
                    format!("must be in (0, 100] (rho0 c0^2), got {}", tv.background),
                );
            }
            if self.shifting.is_some() {
                return bad(
                    "transport_velocity",
                    "both carry the particles off their velocity: choose it or `shifting`, not both"
                        .into(),
                );
            }
        }
        if let Some(st) = self.settling {
            for (f, v) in [("until", st.until), ("rate", st.rate)] {
                if !(v > 0.0 && v.is_finite()) {
                    return bad(
                        &format!("settling.{f}"),
                        format!("must be positive, got {v}"),
                    );
                }
            }
        }
        if let Some(fs) = self.free_surface {
            if !(fs.threshold > 0.0 && fs.threshold < 3.0) {
                return bad(
                    "free_surface",
                    format!(
                        "the threshold must lie between 0 and 3 (2 is a full 2D support), got {}",
                        fs.threshold
                    ),
                );
            }
        }
        Ok(())
    }

    pub fn gravity(&self) -> DVec2 {
        DVec2::new(self.gravity.0, self.gravity.1)
    }

    /// The kernel at spacing `dx`.
    pub fn kernel(&self, dx: f64) -> Kernel {
        Kernel::with_support(self.kernel, self.support_dx * dx)
    }

    /// The speed of sound of the scene.
    pub fn sound_speed(&self, ctx: &FluidContext) -> f64 {
        self.stiffness.sound_speed(
            self.rho0,
            || (2.0 * self.gravity().length() * ctx.height).sqrt(),
            || ctx.flow_speed,
        )
    }

    /// The fluid's physical parameters; `wall_viscosity`: the treatment's factor on the
    /// artificial viscosity at the walls.
    pub fn params(&self, ctx: &FluidContext, wall_viscosity: f64) -> FluidParams {
        FluidParams {
            rho0: self.rho0,
            sound_speed: self.sound_speed(ctx),
            gamma: 7,
            nu: self.nu,
            artificial_viscosity: self.artificial_viscosity,
            wall_viscosity,
            density_diffusion: self.density_diffusion,
            gravity: self.gravity(),
            pressure: self.pressure,
            pressure_gradient: self.pressure_gradient,
            surface: ctx.surface,
        }
    }

    /// The fluid plugin for the scene (spawn the fluid particles with it).
    pub fn plugin(&self, ctx: &FluidContext, wall_viscosity: f64) -> FluidPlugin {
        let choice = match self.time_step {
            TimeStep::Auto => ctx.auto_time_step,
            other => other,
        };
        let (adaptive, cfl, dt) = match choice {
            TimeStep::Auto => (false, 0.4, ctx.dt),
            TimeStep::Fixed { cfl } => (false, cfl, ctx.dt),
            TimeStep::Adaptive { cfl, dt_max } => (true, cfl, dt_max.unwrap_or(ctx.dt)),
            TimeStep::Unchecked => (false, 1.0, ctx.dt),
        };
        let checked = choice != TimeStep::Unchecked;
        FluidPlugin {
            params: self.params(ctx, wall_viscosity),
            integrator: self.integrator.resolve(ctx.auto_integrator),
            stepping: TimeStepping {
                cfl,
                adaptive,
                dt,
                checked,
            },
            domain: ctx.domain,
            cspm_density_every: if self.density == DensityModel::Cspm {
                1
            } else {
                0
            },
            density_rates: match (self.density, ctx.fused_continuity) {
                (DensityModel::Summation, _) => DensityRates::None,
                (_, true) => DensityRates::Fused,
                (_, false) => DensityRates::Separate,
            },
        }
    }

    /// The density of a fluid particle at height `depth` below the top of its water, as
    /// `initial_density` asks.
    pub fn initial_density(&self, params: &FluidParams, depth: f64) -> f64 {
        match self.initial_density {
            InitialDensity::Uniform => params.rho0,
            InitialDensity::Hydrostatic => {
                params.density_for(params.rho0 * params.gravity.length() * depth.max(0.0))
            }
        }
    }

    /// The free-surface component a fluid particle needs, if the settings mark the surface.
    pub fn surface_component(&self) -> Option<FreeSurface> {
        self.free_surface.map(|_| FreeSurfacePlugin::component())
    }

    /// Add the neighbour search, the fluid plugin and the systems the settings ask for (in this
    /// order: the fluid's Density- and State-stage systems come before the ones added here).
    pub fn add_to(
        &self,
        sim: &mut Simulation,
        plugin: &FluidPlugin,
        ctx: &FluidContext,
    ) -> SimResult<()> {
        sim.add_plugin(&NeighbourPlugin {
            kernel: self.kernel(ctx.dx),
            static_particles: false,
            skin: 0.2,
        })?;
        sim.add_plugin(plugin)?;
        if self.background_pressure > 0.0 {
            // After the fluid plugin: it follows the equation of state in the State stage.
            let c0 = plugin.params.sound_speed;
            sim.add_system(
                Stage::State,
                AddBackgroundPressure {
                    pressure: self.background_pressure * self.rho0 * c0 * c0,
                },
            );
        }
        if self.density == DensityModel::Summation {
            // After the fluid plugin: replaces the continuity equation's result in the stage.
            sim.add_system(Stage::Density, SummationDensity::default());
        }
        if self.shepard_every > 0 {
            sim.add_system(Stage::Density, ShepardFilter::new(self.shepard_every));
        }
        if let Some(t) = self.turbulence {
            // After the fluid plugin: adds to the momentum system's accelerations.
            sim.add_system(
                Stage::Forces,
                SpsTurbulence::new(Sps {
                    cs: t.cs,
                    ci: t.ci,
                    delta: ctx.dx,
                }),
            );
        }
        if let Some(sh) = self.shifting {
            // After the fluid plugin: moves the positions its integrator has just advanced.
            sim.add_system(Stage::Integrate, ParticleShifting::new(sh.params(ctx.dx)));
        }
        if let Some(tv) = self.transport_velocity {
            let c0 = plugin.params.sound_speed;
            let params = TransportVelocity {
                background: tv.background * self.rho0 * c0 * c0,
            };
            sim.registry_mut().register::<TransportOffset>();
            give_offsets(&mut sim.world);
            // After the fluid plugin: adds to the momentum system's accelerations, and moves
            // the positions its integrator has just advanced.
            sim.add_system(Stage::Forces, TransportStress::default());
            sim.add_system(Stage::Integrate, TransportShift::new(params));
        }
        if let Some(st) = self.settling {
            // After the integrator (and the shifting): damps the velocities the step ends with.
            sim.add_system(
                Stage::Integrate,
                Settling {
                    until: st.until,
                    rate: st.rate,
                },
            );
        }
        if let Some(fs) = self.free_surface {
            sim.add_plugin(&FreeSurfacePlugin {
                threshold: fs.threshold,
                pressure: fs.pressure,
                every: ctx.stats_every,
            })?;
        }
        Ok(())
    }
}
