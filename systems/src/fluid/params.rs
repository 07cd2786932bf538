//! Fluid properties shared by the fluid systems (a resource).

use serde::{Deserialize, Serialize};
use sph_engine::prelude::*;

/// How the pressure in the momentum equation is formed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PressureModel {
    /// P = B ((rho/rho0)^gamma - 1) and gravity as a body force.
    Absolute,
    /// The paper's eqs. 22-23: P_mod = (P - P0) - rho0 g (H - y), gravity dropped. Written as
    /// EOS(rho) - EOS(rho_h(y)) with rho_h the hydrostatic density, which is the same quantity
    /// and exactly zero for a fluid that starts in hydrostatic equilibrium.
    Modified,
}

/// How the pressure gradient of the momentum equation is discretised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PressureGradient {
    /// -sum_b m_b (P_a/rho_a^2 + P_b/rho_b^2) grad W (the paper's eq. 06): conserves momentum,
    /// but a uniform background pressure P_a acts on a perturbed lattice through
    /// sum_b m_b grad W != 0, and under compression that force can push particles off the lattice.
    Symmetric,
    /// -(1/rho_a) sum_b V_b (P_b - P_a) grad W: blind to a uniform pressure, exact for a linear
    /// one on a full stencil; does not conserve momentum exactly.
    Difference,
    /// CSPM (Chen et al. 1999): the difference form normalised by the kernel's first moment,
    /// grad P_a = L_a^-1 sum_b V_b (P_b - P_a) grad W with L_a = sum_b V_b (x_b - x_a) (x) grad W,
    /// exact for a linear pressure even where the support is cut by a wall or the free surface
    /// (the paper's choice with geometric walls, which leave the support cut at every wall).
    Cspm,
}

/// Properties of a weakly-compressible fluid (Tait equation of state).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FluidParams {
    /// Reference density, kg/m^3.
    pub rho0: f64,
    /// Speed of sound, m/s: B = c0^2 rho0 / gamma.
    pub sound_speed: f64,
    pub gamma: i32,
    /// Kinematic viscosity, m^2/s (laminar term of the paper's eq. 06).
    pub nu: f64,
    /// Monaghan's artificial viscosity alpha (0: none).
    pub artificial_viscosity: f64,
    /// Factor on the artificial viscosity between a fluid particle and a boundary particle (DualSPHysics'
    /// ViscoBoundFactor): 1 treats them as fluid pairs; 0 leaves the walls without viscosity.
    pub wall_viscosity: f64,
    /// delta-SPH density diffusion coefficient (0: none), with the hydrostatic correction.
    pub density_diffusion: f64,
    /// Gravity, m/s^2.
    pub gravity: DVec2,
    pub pressure: PressureModel,
    pub pressure_gradient: PressureGradient,
    /// Free-surface height H for the modified pressure, m.
    pub surface: f64,
}

impl Default for FluidParams {
    /// Water under gravity: rho0 = 1000 kg/m^3, c0 = 20 m/s (ten times the speed of a 2 m fall
    /// would be 63: set it for the scene), gamma = 7, nu = 1e-6 m^2/s, no artificial viscosity
    /// or density diffusion, g = 9.81 m/s^2 down, absolute pressure, the symmetric gradient.
    fn default() -> Self {
        FluidParams {
            rho0: 1000.0,
            sound_speed: 20.0,
            gamma: 7,
            nu: 1e-6,
            artificial_viscosity: 0.0,
            wall_viscosity: 1.0,
            density_diffusion: 0.0,
            gravity: DVec2::new(0.0, -9.81),
            pressure: PressureModel::Absolute,
            pressure_gradient: PressureGradient::Symmetric,
            surface: 0.0,
        }
    }
}

impl FluidParams {
    /// The Tait stiffness B, Pa.
    pub fn b(&self) -> f64 {
        self.sound_speed * self.sound_speed * self.rho0 / self.gamma as f64
    }

    /// Tait equation of state, Pa.
    pub fn eos(&self, rho: f64) -> f64 {
        self.b() * ((rho / self.rho0).powi(self.gamma) - 1.0)
    }

    /// The pressure the momentum equation uses for density `rho` at height `y`: the Tait
    /// pressure, or under the modified model EOS(rho) - EOS(rho_h(y)).
    pub fn pressure_of(&self, rho: f64, y: f64) -> f64 {
        match self.pressure {
            PressureModel::Absolute => self.eos(rho),
            PressureModel::Modified => self.eos(rho) - self.eos(self.hydrostatic_density(y)),
        }
    }

    /// Density for a pressure (inverse of the EOS).
    pub fn density_for(&self, p: f64) -> f64 {
        self.rho0 * (1.0 + p / self.b()).max(1e-6).powf(1.0 / self.gamma as f64)
    }

    /// Hydrostatic density at height y under a free surface at `surface` (p = rho0 g (H - y)).
    pub fn hydrostatic_density(&self, y: f64) -> f64 {
        self.density_for(self.rho0 * self.gravity.length() * (self.surface - y).max(0.0))
    }

    /// (rho0 g, 1 / c0^2) where wall images continue the source's pressure and density
    /// hydrostatically across the wall ([`crate::images::Image::hydrostatic`]): under gravity
    /// with the absolute pressure. (The modified pressure has no hydrostatic part to continue;
    /// its images keep the mirrored values, as before.)
    pub fn hydrostatic_images(&self) -> Option<(DVec2, f64)> {
        (self.pressure == PressureModel::Absolute && self.gravity != DVec2::ZERO).then(|| {
            (
                self.rho0 * self.gravity,
                1.0 / (self.sound_speed * self.sound_speed),
            )
        })
    }

    /// Smoothing parameter of the viscous terms, eta^2 = 0.01 h^2.
    pub fn eta2(h: f64) -> f64 {
        0.01 * h * h
    }
}
