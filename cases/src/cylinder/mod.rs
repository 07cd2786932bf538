//! The DFG benchmark 2D-1 (Schafer & Turek 1996): steady flow at Re = 20 past a cylinder of
//! diameter D = 0.1 m centred at (0.2, 0.2) in a channel 2.2 m x 0.41 m, a parabolic inflow of
//! peak U = 0.3 m/s (U_mean = 2 U / 3 = 0.2 m/s), nu = 1e-3 m^2/s, rho = 1 kg/m^3; no slip on
//! the channel walls and the cylinder. Figures (`../shared/reference/dfg_cylinder_2d1.csv`): the
//! drag and lift coefficients C_D, C_L = 2 F / (rho U_mean^2 D), the recirculation length
//! x_r - 0.25 m behind the cylinder and the pressure difference p(0.15, 0.2) - p(0.25, 0.2).
//!
//! Composed as a user would: a free-form fluid scene ([`crate::fluid_scene`]) whose channel is
//! filled and clipped around the cylinder (a closed wall polygon, clockwise, so that the fluid
//! is outside it, named `cylinder` for its force), an inlet at x = 0 with the parabolic profile
//! ramped up from rest, an outlet at x = 2.2 m held at p = 0 (the benchmark's "do nothing"),
//! probes at the two pressure points and along the centreline behind the cylinder (the
//! recirculation's end is where u changes sign there).

mod report;

pub use report::{steady_since, Coefficients};

use crate::case::{Case, Check, Scene};
use crate::failure::Failure;
use crate::fluid_scene::{self, Block, FluidScene, Open, PeriodicAxes, Wall};
use crate::report::{Outputs, RunLog};
use crate::settings::FluidSettings;
use crate::study::Study;
use crate::treatment::Treatment;
use serde::{Deserialize, Serialize};
use sph_engine::prelude::*;
use sph_systems::boundary::motion::Motion;
use sph_systems::open_boundary::{OpenKind, Profile};
use sph_systems::probes::FitOrder;
use std::f64::consts::PI;

/// The benchmark's channel height, cylinder diameter and centre, m.
pub const HEIGHT: f64 = 0.41;
pub const DIAMETER: f64 = 0.1;
pub const CENTRE: (f64, f64) = (0.2, 0.2);
/// The benchmark's pressure points, m.
pub const FRONT: (f64, f64) = (0.15, 0.2);
pub const BACK: (f64, f64) = (0.25, 0.2);
/// Probes along the centreline behind the cylinder, every `WAKE_STEP` m from the back: where u
/// changes sign is the recirculation's end.
pub const WAKE_PROBES: usize = 80;
pub const WAKE_STEP: f64 = 0.0025;

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Cylinder {
    /// Particles across the cylinder's diameter, D / dx.
    pub d_over_dx: f64,
    /// The channel's length, m (the benchmark's 2.2).
    pub length: f64,
    /// The inflow's peak speed U, m/s (the benchmark's 0.3; U_mean = 2 U / 3).
    pub peak: f64,
    /// The inflow rises from rest over this time, s (0: the run starts from the channel's
    /// developed flow, see [`Cylinder::initial`]).
    pub ramp: f64,
    /// The outlet: `non_reflecting` (towards p = 0 and the inflow's parabola: the start's sound
    /// leaves), `developed` (the parabola drawn out, the pressure the fluid's) or `pressure`
    /// (p = 0, the benchmark's "do nothing"; it reflects the start's sound waves).
    #[serde(default)]
    pub outlet: Outlet,
    /// The walls' and the cylinder's treatment (no slip).
    pub boundary: Treatment,
    /// The order of the fit that reads the forces and the probes (`first`, the default, or
    /// `second`: see docs/validation/general-flows.md for what it changes at D/dx = 10).
    #[serde(default)]
    pub fit: FitOrder,
    pub fluid: FluidSettings,
    /// The steady-state test: the coefficients change by less than `steady_rate` (relative, per
    /// second) over the last `steady_window` seconds.
    pub steady_window: f64,
    pub steady_rate: f64,
    /// `--sweep`: the D / dx of the resolution study.
    #[serde(default = "default_sweep")]
    pub sweep: Vec<f64>,
}

/// The cylinder's outlet at x = length.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outlet {
    /// The fully developed (Poiseuille) profile of the inflow, drawn out; the pressure the
    /// fluid's. The channel is then closed to sound: what enters leaves, at every instant.
    Developed,
    /// Non-reflecting towards p = 0 and the developed profile: sound leaves through it, and the
    /// flow settles to the benchmark's "do nothing" outflow.
    #[default]
    NonReflecting,
    /// p = 0, the velocity the fluid's (the benchmark's "do nothing").
    Pressure,
}

fn default_sweep() -> Vec<f64> {
    vec![10.0, 20.0, 40.0]
}

impl Cylinder {
    pub fn dx(&self) -> f64 {
        DIAMETER / self.d_over_dx
    }

    /// U_mean = 2 U / 3, m/s.
    pub fn mean_speed(&self) -> f64 {
        2.0 * self.peak / 3.0
    }

    pub fn reynolds(&self) -> f64 {
        self.mean_speed() * DIAMETER / self.fluid.nu
    }

    /// Force per unit depth -> coefficient, 2 F / (rho U_mean^2 D).
    pub fn coefficient(&self, force: f64) -> f64 {
        2.0 * force / (self.fluid.rho0 * self.mean_speed().powi(2) * DIAMETER)
    }

    /// The cylinder's wall: a polygon of about one side per spacing, clockwise (the fluid
    /// outside), its vertices on the circle.
    pub fn polygon(&self) -> Vec<(f64, f64)> {
        let r = 0.5 * DIAMETER;
        let n = ((PI * DIAMETER / self.dx()).round() as usize).max(16);
        (0..n)
            .map(|k| {
                let a = -2.0 * PI * k as f64 / n as f64;
                (CENTRE.0 + r * a.cos(), CENTRE.1 + r * a.sin())
            })
            .collect()
    }

    /// The probes: the two pressure points, then the centreline behind the cylinder.
    pub fn probes() -> Vec<(f64, f64)> {
        let mut p = vec![FRONT, BACK];
        p.extend((1..=WAKE_PROBES).map(|k| (BACK.0 + WAKE_STEP * k as f64, CENTRE.1)));
        p
    }

    /// The start: the channel's fully developed flow (Poiseuille's parabola and its pressure
    /// gradient 12 rho nu U_mean / H^2, p = 0 at the outlet) all along it, the cylinder then
    /// set into it; with `ramp` > 0, the fluid at rest instead (the inflow ramped up). From
    /// rest, the channel's fluid starts as a plug and takes H^2 / (pi^2 nu) = 17 s to develop.
    pub fn initial(&self, x: DVec2) -> (DVec2, f64) {
        if self.ramp > 0.0 {
            return (DVec2::ZERO, 0.0);
        }
        let h = HEIGHT;
        let u = 4.0 * self.peak * x.y * (h - x.y) / (h * h);
        let gradient = 12.0 * self.fluid.rho0 * self.fluid.nu * self.mean_speed() / (h * h);
        (DVec2::new(u, 0.0), gradient * (self.length - x.x))
    }

    /// The free-form scene.
    pub fn scene(&self) -> FluidScene {
        let (dx, l, h) = (self.dx(), self.length, HEIGHT);
        // The walls run on over the buffers (their particles need walls too).
        let buffer = (self.fluid.support_dx.ceil() + 2.0) * dx;
        let wall = |points: Vec<(f64, f64)>, closed: bool, name: Option<&str>| Wall {
            points,
            closed,
            motion: Motion::Fixed,
            name: name.map(str::to_string),
        };
        FluidScene {
            dx,
            blocks: vec![Block {
                min: (0.0, 0.0),
                max: (l, h),
                velocity: (0.0, 0.0),
                clip: true,
                polygon: Vec::new(),
                conform: 0,
            }],
            walls: vec![
                wall(
                    vec![(-buffer, 0.0), (l + buffer, 0.0)],
                    false,
                    Some("floor"),
                ),
                wall(vec![(l + buffer, h), (-buffer, h)], false, Some("ceiling")),
                wall(self.polygon(), true, Some("cylinder")),
            ],
            boundary: self.boundary.clone(),
            domain: Some(((-buffer, 0.0), (l + buffer, h))),
            fluid: self.fluid.clone(),
            gauges: Vec::new(),
            periodic: PeriodicAxes::default(),
            probes: Self::probes(),
            fit: self.fit,
            open: vec![
                Open {
                    from: (0.0, h),
                    to: (0.0, 0.0),
                    kind: OpenKind::Inflow {
                        profile: Profile::Parabolic(self.peak),
                        ramp: self.ramp,
                    },
                    layers: None,
                },
                Open {
                    from: (l, 0.0),
                    to: (l, h),
                    kind: match self.outlet {
                        Outlet::Pressure => OpenKind::Outflow {
                            pressure: Some(0.0),
                            velocity: None,
                            ramp: 0.0,
                        },
                        Outlet::Developed => OpenKind::Outflow {
                            pressure: None,
                            velocity: Some(Profile::Parabolic(self.peak)),
                            ramp: self.ramp,
                        },
                        Outlet::NonReflecting => OpenKind::Outflow {
                            pressure: Some(0.0),
                            velocity: Some(Profile::Parabolic(self.peak)),
                            ramp: self.ramp,
                        },
                    },
                    layers: None,
                },
            ],
        }
    }

    fn check(&self) -> Result<(), (String, String)> {
        if !(2.0..=200.0).contains(&self.d_over_dx) {
            return Err((
                "d_over_dx".into(),
                format!(
                    "must be 2 to 200 particles across the cylinder, got {}",
                    self.d_over_dx
                ),
            ));
        }
        let rows = HEIGHT / self.dx();
        if (rows - rows.round()).abs() > 1e-6 {
            return Err((
                "d_over_dx".into(),
                format!(
                    "the channel's height must be a whole number of spacings: 0.41 m / {} m = {rows:.4} rows (D / dx = 10, 20, 40, ... give 41 x 2^k rows)",
                    self.dx()
                ),
            ));
        }
        if !(self.length >= CENTRE.0 + DIAMETER) {
            return Err((
                "length".into(),
                format!(
                    "the channel must reach past the cylinder (0.3 m), got {}",
                    self.length
                ),
            ));
        }
        for (f, v) in [
            ("peak", self.peak),
            ("steady_window", self.steady_window),
            ("steady_rate", self.steady_rate),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err((f.into(), format!("must be positive, got {v}")));
            }
        }
        if !(self.ramp >= 0.0 && self.ramp.is_finite()) {
            return Err(("ramp".into(), format!("must be >= 0 s, got {}", self.ramp)));
        }
        if !(self.fluid.nu > 0.0) {
            return Err((
                "fluid.nu".into(),
                format!(
                    "the benchmark is viscous: nu must be positive, got {}",
                    self.fluid.nu
                ),
            ));
        }
        if self.fluid.gravity() != DVec2::ZERO {
            return Err((
                "fluid.gravity".into(),
                "the benchmark has no body force: set gravity to (0.0, 0.0)".into(),
            ));
        }
        if let Some((i, d)) = self.sweep.iter().enumerate().find(|(_, d)| !(**d >= 2.0)) {
            return Err((
                format!("sweep[{i}]"),
                format!("must be at least 2, got {d}"),
            ));
        }
        self.scene().check()
    }
}

impl Case for Cylinder {
    const NAME: &'static str = "cylinder";
    const TAG: &'static str = "cylinder";
    const ABOUT: &'static str =
        "the DFG benchmark 2D-1: steady flow past a cylinder in a channel (Re = 20), C_D, C_L, the recirculation and the pressure difference";

    fn default_scene() -> Option<&'static str> {
        Some(include_str!("../../cylinder.ron"))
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
    fn chart(csv: &[std::path::PathBuf], out: &std::path::Path) -> Result<Vec<String>, Failure> {
        report::chart(csv, out)
    }
    fn sweep(scene: &Scene<Self>, study: &Study) -> Result<(), Failure> {
        report::sweep(scene, study)
    }
    fn validation(quick: bool, study: &Study) -> Result<Vec<Check>, Failure> {
        report::validation(quick, study)
    }
}
