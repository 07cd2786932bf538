//! Case 2 of the paper (section 4.2): still water in an open tank.
//!
//! nx x ny fluid particles on the lattice ((i + 1/2) dx, (j + 1/2) dx), depth H = ny dx, with
//! `layers` layers of virtual type II particles on all four sides (above the free surface too, as
//! the paper). The reference is hydrostatics: p = rho0 g (H - y), particles at rest.

mod report;

use crate::case::{Case, Check, Scene};
use crate::failure::Failure;
use crate::report::{Outputs, RunLog};
use crate::study::Study;
use serde::{Deserialize, Serialize};
use sph_engine::prelude::*;
use sph_systems::fluid::{
    DensityRates, FluidParams, FluidPlugin, Integrator, PressureGradient, PressureModel,
    TimeStepping,
};
use sph_systems::virtual_type_ii::{GhostValues, Side, VirtualTypeIIPlugin};
use sph_systems::NeighbourPlugin;

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum InitialDensity {
    /// rho0 everywhere: the fluid starts out of equilibrium and settles under gravity.
    Uniform,
    /// rho0 (1 + rho0 g (H - y) / B)^(1/gamma): the EOS pressure is hydrostatic from the start.
    Hydrostatic,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StillWater {
    pub nx: usize,
    pub ny: usize,
    pub dx: f64,
    pub support_dx: f64,
    pub kernel: KernelKind,
    pub layers: usize,
    pub rho0: f64,
    pub sound_speed: f64,
    pub nu: f64,
    pub gravity: f64,
    pub pressure: PressureModel,
    pub pressure_gradient: PressureGradient,
    pub initial_density: InitialDensity,
    pub walls: GhostValues,
    pub density_diffusion: f64,
    pub artificial_viscosity: f64,
    pub integrator: Integrator,
    pub cfl: f64,
    pub adaptive_dt: bool,
}

impl Case for StillWater {
    const NAME: &'static str = "still-water";
    const TAG: &'static str = "still_water";
    const ABOUT: &'static str =
        "still water in an open tank, virtual type II walls (paper 4.2); vs hydrostatics";

    fn default_scene() -> Option<&'static str> {
        Some(include_str!("../../still-water.ron"))
    }
    fn validate(&self) -> Result<(), (String, String)> {
        self.check().map_err(|(f, m)| (f.to_string(), m))
    }
    fn build(scene: &Scene<Self>) -> SimResult<Simulation> {
        build(&scene.case, scene.dt, scene.stats_every)
    }
    fn report(run: &RunLog<Self>, out: &mut Outputs) -> Result<(), Failure> {
        report::report_run(run, out)
    }
    fn sweep(scene: &Scene<Self>, study: &Study) -> Result<(), Failure> {
        report::study(scene, study)
    }
    fn bench(scene: &Scene<Self>, steps: u64) -> Vec<Scene<Self>> {
        report::bench(scene, steps)
    }
    fn validation(quick: bool, study: &Study) -> Result<Vec<Check>, Failure> {
        report::validation(quick, study)
    }
}

impl StillWater {
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if self.nx < 4 || self.ny < 4 || self.nx * self.ny > 4_000_000 {
            return Err((
                "nx",
                format!(
                    "nx and ny must be at least 4 (and nx ny at most 4e6), got {} x {}",
                    self.nx, self.ny
                ),
            ));
        }
        if !(self.dx > 0.0 && self.dx.is_finite()) {
            return Err(("dx", format!("must be positive, got {}", self.dx)));
        }
        if !(self.support_dx >= 1.0 && self.support_dx <= 6.0) {
            return Err((
                "support_dx",
                format!("must be between 1 and 6 spacings, got {}", self.support_dx),
            ));
        }
        if (self.layers as f64) < self.support_dx - 1e-9 {
            return Err((
                "layers",
                format!(
                    "{} layers of {} m do not cover the support radius {} m: wall particles would see a truncated kernel",
                    self.layers,
                    self.dx,
                    self.support_dx * self.dx
                ),
            ));
        }
        for (f, v) in [("rho0", self.rho0), ("sound_speed", self.sound_speed)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err((f, format!("must be positive, got {v}")));
            }
        }
        for (f, v) in [
            ("nu", self.nu),
            ("gravity", self.gravity),
            ("density_diffusion", self.density_diffusion),
            ("artificial_viscosity", self.artificial_viscosity),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err((f, format!("must be zero or positive, got {v}")));
            }
        }
        if !(self.cfl > 0.0 && self.cfl <= 1.0) {
            return Err(("cfl", format!("must be in (0, 1], got {}", self.cfl)));
        }
        Ok(())
    }

    pub fn depth(&self) -> f64 {
        self.ny as f64 * self.dx
    }

    pub fn width(&self) -> f64 {
        self.nx as f64 * self.dx
    }

    pub fn fluid(&self) -> FluidParams {
        FluidParams {
            rho0: self.rho0,
            sound_speed: self.sound_speed,
            gamma: 7,
            nu: self.nu,
            artificial_viscosity: self.artificial_viscosity,
            wall_viscosity: 1.0,
            density_diffusion: self.density_diffusion,
            gravity: DVec2::new(0.0, -self.gravity),
            pressure: self.pressure,
            pressure_gradient: self.pressure_gradient,
            surface: self.depth(),
        }
    }
}

/// The study of the still-water issue, on the tank `base`: (a) the paper's modified pressure;
/// (b) the ordinary formulation (absolute pressure, gravity as a body force) with the paper's Euler
/// stepping; (b2) the same with symplectic stepping; (c) the ordinary formulation kept stable:
/// mirrored (MLS) ghost pressures, delta-SPH 0.1, artificial viscosity 0.1, symplectic stepping.
/// All start from the hydrostatic density, so (a) and (b) differ in the pressure model only.
pub fn study(base: &StillWater) -> Vec<(&'static str, StillWater)> {
    let ordinary = StillWater {
        pressure: PressureModel::Absolute,
        initial_density: InitialDensity::Hydrostatic,
        walls: GhostValues::Imposed,
        density_diffusion: 0.0,
        integrator: Integrator::Euler,
        ..base.clone()
    };
    vec![
        (
            "a",
            StillWater {
                pressure: PressureModel::Modified,
                ..ordinary.clone()
            },
        ),
        ("b", ordinary.clone()),
        (
            "b2",
            StillWater {
                integrator: Integrator::Symplectic,
                ..ordinary.clone()
            },
        ),
        (
            "c",
            StillWater {
                walls: GhostValues::Mirrored,
                density_diffusion: 0.1,
                artificial_viscosity: 0.1,
                integrator: Integrator::Symplectic,
                ..ordinary
            },
        ),
    ]
}

/// Build the tank; the figures go to the stats every `stats_every` steps.
pub fn build(p: &StillWater, dt: f64, stats_every: u64) -> SimResult<Simulation> {
    p.check().map_err(|(f, m)| SimError::config(f, m))?;
    let mut sim = Simulation::new();
    sim.clock_mut().dt = dt;
    let fluid = p.fluid();
    let kernel = Kernel::with_support(p.kernel, p.support_dx * p.dx);
    let (lo, hi) = (DVec2::ZERO, DVec2::new(p.width(), p.depth()));
    let plugin = FluidPlugin {
        params: fluid,
        integrator: p.integrator,
        stepping: TimeStepping {
            cfl: p.cfl,
            adaptive: p.adaptive_dt,
            dt: sim.clock().dt,
        },
        domain: (lo, hi),
        cspm_density_every: 0,
        density_rates: DensityRates::Fused,
    };
    for j in 0..p.ny {
        for i in 0..p.nx {
            let x = DVec2::new((i as f64 + 0.5) * p.dx, (j as f64 + 0.5) * p.dx);
            let rho = match p.initial_density {
                InitialDensity::Uniform => p.rho0,
                InitialDensity::Hydrostatic => fluid.hydrostatic_density(x.y),
            };
            let e = plugin.spawn(&mut sim.world, x, DVec2::ZERO, rho, rho * p.dx * p.dx);
            sim.world.insert_one(e, Origin(x)).expect("just spawned");
        }
    }
    sim.add_plugin(&VirtualTypeIIPlugin {
        lo,
        hi,
        dx: p.dx,
        layers: p.layers,
        sides: [Side::Wall, Side::Wall, Side::FreeSurface, Side::Wall],
        values: p.walls,
        fluid,
    })?;
    sim.add_plugin(&NeighbourPlugin {
        kernel,
        static_particles: false,
        skin: 0.2,
    })?;
    sim.add_plugin(&plugin)?;
    sim.add_system(
        Stage::Diagnostics,
        StillWaterStats {
            params: p.clone(),
            every: stats_every.max(1),
        },
    );
    Ok(sim)
}

/// Figures against hydrostatics.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StillWaterFigures {
    /// Largest |x - x0| of a fluid particle, m.
    pub max_displacement: f64,
    /// Largest fluid speed, m/s.
    pub max_speed: f64,
    /// RMS of p - rho0 g (H - y) over the fluid, Pa.
    pub p_rms_error: f64,
    /// Mean pressure of the bottom row (y < dx) against rho0 g (H - y) there, relative.
    pub p_bottom_rel_error: f64,
    /// Kinetic energy per unit depth, J/m.
    pub kinetic_energy: f64,
}

/// The absolute (gauge) pressure of a fluid particle: the modified model stores P_mod.
pub fn absolute_pressure(p: &StillWater, y: f64, stored: f64) -> f64 {
    let f = p.fluid();
    match p.pressure {
        PressureModel::Absolute => stored,
        PressureModel::Modified => stored + f.eos(f.hydrostatic_density(y)),
    }
}

pub fn figures(p: &StillWater, world: &World) -> StillWaterFigures {
    let rho_g = p.rho0 * p.gravity;
    let mut fig = StillWaterFigures::default();
    let (mut sq, mut n) = (0.0, 0usize);
    let (mut bottom_p, mut bottom_ref) = (0.0, 0.0);
    for (x, o, v, pr, m, _) in world
        .query::<(&Position, &Origin, &Velocity, &Pressure, &Mass, &Fluid)>()
        .iter()
    {
        fig.max_displacement = fig.max_displacement.max((x.0 - o.0).length());
        let s = v.0.length();
        fig.max_speed = fig.max_speed.max(s);
        fig.kinetic_energy += 0.5 * m.0 * s * s;
        let pa = absolute_pressure(p, x.0.y, pr.0);
        let pref = rho_g * (p.depth() - x.0.y);
        sq += (pa - pref) * (pa - pref);
        n += 1;
        if o.0.y < p.dx {
            bottom_p += pa;
            bottom_ref += pref;
        }
        if !(pa.is_finite() && s.is_finite()) {
            fig.max_speed = f64::NAN;
        }
    }
    fig.p_rms_error = (sq / n.max(1) as f64).sqrt();
    fig.p_bottom_rel_error = (bottom_p - bottom_ref) / bottom_ref;
    fig
}

/// (y, absolute pressure) of every fluid particle, for the pressure profile.
pub fn pressure_profile(p: &StillWater, world: &World) -> Vec<(f64, f64)> {
    world
        .query::<(&Position, &Pressure, &Fluid)>()
        .iter()
        .map(|(x, pr, _)| (x.0.y, absolute_pressure(p, x.0.y, pr.0)))
        .collect()
}

/// Logs the figures to the stats.
pub struct StillWaterStats {
    params: StillWater,
    /// Only the logged steps need the figures (they cost a pass over the fluid).
    every: u64,
}

impl System for StillWaterStats {
    fn name(&self) -> &str {
        "still_water_figures"
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.update(world, res);
        Ok(())
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        if res.expect::<Clock>().step.is_multiple_of(self.every) {
            self.update(world, res);
        }
        Ok(())
    }
    fn finish(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.update(world, res);
        crate::report::record_step_bound(res);
        Ok(())
    }
}

impl StillWaterStats {
    fn update(&self, world: &World, res: &mut Resources) {
        let f = figures(&self.params, world);
        let s = res.expect_mut::<Stats>();
        s.set("max_displacement", f.max_displacement);
        s.set("max_speed", f.max_speed);
        s.set("p_rms_error", f.p_rms_error);
        s.set("p_bottom_rel_error", f.p_bottom_rel_error);
        s.set("kinetic_energy", f.kinetic_energy);
    }
}
