//! The Taylor-Green vortex: a decaying array of vortices in a doubly periodic square of side L,
//!
//!   u = -U cos(2 pi x / L) sin(2 pi y / L),   v = U sin(2 pi x / L) cos(2 pi y / L),
//!   p = -rho0 U^2 / 4 (cos(4 pi x / L) + cos(4 pi y / L)),
//!
//! each scaled by exp(-8 pi^2 nu t / L^2) (the pressure by its square): the kinetic energy
//! decays as exp(-16 pi^2 nu t / L^2), the peak speed as exp(-8 pi^2 nu t / L^2). No walls and no
//! free surface: a test of the fluid core alone (the viscous term, the pressure's tensile
//! instability at the stagnation points, particle regularisation).
//!
//! Composed as a user would: a free-form fluid scene (one block filling the square, periodic
//! both ways, no walls; [`crate::fluid_scene`]) whose particles are then given the vortex's
//! velocity and the density of its pressure.

mod report;

pub use report::decay_rate;

use crate::case::{Case, Check, Scene};
use crate::failure::Failure;
use crate::fluid_scene::{self, Block, FluidScene, PeriodicAxes};
use crate::report::{Outputs, RunLog};
use crate::settings::FluidSettings;
use crate::study::Study;
use crate::treatment::{Geometric, Treatment};
use serde::{Deserialize, Serialize};
use sph_engine::prelude::*;
use std::f64::consts::PI;

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TaylorGreen {
    /// Particles a side.
    pub n: usize,
    /// The side of the periodic square (one wavelength of the vortex array), m.
    pub side: f64,
    /// The peak speed at t = 0, m/s.
    pub speed: f64,
    /// The fluid; its `nu` sets the Reynolds number U L / nu.
    pub fluid: FluidSettings,
}

impl TaylorGreen {
    pub fn dx(&self) -> f64 {
        self.side / self.n as f64
    }

    pub fn reynolds(&self) -> f64 {
        self.speed * self.side / self.fluid.nu
    }

    /// The exact decay rate of the velocity, 1/s (the kinetic energy's is twice it).
    pub fn velocity_decay_rate(&self) -> f64 {
        8.0 * PI * PI * self.fluid.nu / (self.side * self.side)
    }

    /// The exact velocity and pressure at x, t = 0.
    pub fn initial(&self, x: DVec2) -> (DVec2, f64) {
        let k = 2.0 * PI / self.side;
        let (u, rho0) = (self.speed, self.fluid.rho0);
        let v = DVec2::new(
            -u * (k * x.x).cos() * (k * x.y).sin(),
            u * (k * x.x).sin() * (k * x.y).cos(),
        );
        let p = -0.25 * rho0 * u * u * ((2.0 * k * x.x).cos() + (2.0 * k * x.y).cos());
        (v, p)
    }

    /// The free-form scene: the square filled, periodic both ways, no walls.
    pub fn scene(&self) -> FluidScene {
        let l = self.side;
        FluidScene {
            dx: self.dx(),
            blocks: vec![Block {
                min: (0.0, 0.0),
                max: (l, l),
                velocity: (0.0, 0.0),
                clip: false,
                polygon: Vec::new(),
                conform: 0,
            }],
            walls: Vec::new(),
            // No walls: the treatment is never built.
            boundary: Treatment::Geometric(Geometric::default()),
            domain: None,
            fluid: self.fluid.clone(),
            gauges: Vec::new(),
            periodic: PeriodicAxes {
                x: Some((0.0, l)),
                y: Some((0.0, l)),
            },
            probes: Vec::new(),
            fit: Default::default(),
            open: Vec::new(),
        }
    }

    fn check(&self) -> Result<(), (String, String)> {
        if !(8..=2000).contains(&self.n) {
            return Err((
                "n".into(),
                format!("must be 8 to 2000 particles a side, got {}", self.n),
            ));
        }
        for (f, v) in [("side", self.side), ("speed", self.speed)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err((f.into(), format!("must be positive, got {v}")));
            }
        }
        if !(self.fluid.nu > 0.0) {
            return Err((
                "fluid.nu".into(),
                format!(
                    "the vortex decays by viscosity: nu must be positive, got {}",
                    self.fluid.nu
                ),
            ));
        }
        if self.fluid.gravity() != DVec2::ZERO {
            return Err((
                "fluid.gravity".into(),
                "the vortex has no body force: set gravity to (0.0, 0.0)".into(),
            ));
        }
        self.scene().check()
    }
}

impl Case for TaylorGreen {
    const NAME: &'static str = "taylor-green";
    const TAG: &'static str = "taylor_green";
    const ABOUT: &'static str =
        "the Taylor-Green vortex in a periodic square (Re = 100); kinetic energy vs exp(-16 pi^2 nu t)";

    fn default_scene() -> Option<&'static str> {
        Some(include_str!("../../taylor-green.ron"))
    }
    fn validate(&self) -> Result<(), (String, String)> {
        self.check()
    }
    fn cloud_field(&self) -> sph_engine::log::CloudField {
        sph_engine::log::CloudField::Speed
    }
    fn build(scene: &Scene<Self>) -> SimResult<Simulation> {
        let p = &scene.case;
        p.check().map_err(|(f, m)| SimError::config(&f, m))?;
        fluid_scene::build_with_field(&p.scene(), scene.dt, scene.stats_every, |x| p.initial(x))
    }
    fn report(run: &RunLog<Self>, out: &mut Outputs) -> Result<(), Failure> {
        report::report_run(run, out)
    }
    fn validation(quick: bool, study: &Study) -> Result<Vec<Check>, Failure> {
        report::validation(quick, study)
    }
}
