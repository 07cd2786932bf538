//! Case 2 of the paper (section 4.2): still water in an open tank.
//!
//! nx x ny fluid particles on the lattice ((i + 1/2) dx, (j + 1/2) dx), depth H = ny dx, with
//! `layers` layers of virtual type II particles on all four sides (above the free surface too, as
//! the paper). The reference is hydrostatics: p = rho0 g (H - y), particles at rest.

mod report;

use crate::case::{Case, Check, Scene};
use crate::failure::Failure;
use crate::report::{Outputs, RunLog};
use crate::settings::{FluidContext, FluidSettings, IntegratorChoice, TimeStep};
use crate::study::Study;
use crate::treatment::{self, Treatment};
use serde::{Deserialize, Serialize};
use sph_engine::prelude::*;
use sph_systems::boundary::motion::Motion;
use sph_systems::boundary::virtual_type_ii::{GhostValues, Side, VirtualTypeIIPlugin};
use sph_systems::boundary::walls::Segment;
use sph_systems::fluid::{FluidParams, Integrator, PressureModel};

pub use crate::settings::InitialDensity;

/// Still water's scene parameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StillWater {
    /// Fluid particles across and up; the depth is H = ny dx.
    pub nx: usize,
    pub ny: usize,
    /// Particle spacing, m.
    pub dx: f64,
    /// `virtual_type_ii(values: imposed | mirrored, layers: Some(3))`: ghost layers on all four
    /// sides (above the free surface too, as the paper).
    pub boundary: Treatment,
    pub fluid: FluidSettings,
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
        self.check()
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
    /// Values that cannot work; errors name the field.
    pub fn check(&self) -> Result<(), (String, String)> {
        if self.nx < 4 || self.ny < 4 || self.nx * self.ny > 4_000_000 {
            return Err((
                "nx".into(),
                format!(
                    "nx and ny must be at least 4 (and nx ny at most 4e6), got {} x {}",
                    self.nx, self.ny
                ),
            ));
        }
        if !(self.dx > 0.0 && self.dx.is_finite()) {
            return Err(("dx".into(), format!("must be positive, got {}", self.dx)));
        }
        self.boundary.check()?;
        self.fluid.check()?;
        if let Treatment::VirtualTypeII(ghosts) = &self.boundary {
            if ghosts.slip != treatment::Slip::NoSlip {
                return Err((
                    "boundary.virtual_type_ii.slip".into(),
                    "still water's ghost lattice is no-slip (free slip: a free-form scene)".into(),
                ));
            }
            if ghosts.values == treatment::GhostValues::Adami || ghosts.lennard_jones.is_some() {
                return Err((
                    "boundary".into(),
                    "still water's ghosts take `values: imposed` or `mirrored`, without repulsion"
                        .into(),
                ));
            }
            if (self.layers() as f64) < self.fluid.support_dx - 1e-9 {
                return Err((
                    "boundary.virtual_type_ii.layers".into(),
                    format!(
                        "{} layers of {} m do not cover the support radius {} m: wall particles would see a truncated kernel",
                        self.layers(),
                        self.dx,
                        self.fluid.support_dx * self.dx
                    ),
                ));
            }
        }
        if self.fluid.free_surface.is_some() {
            return Err((
                "fluid.free_surface".into(),
                "still water marks no free surface (its top layer of ghosts is the surface): set None".into(),
            ));
        }
        Ok(())
    }

    pub fn depth(&self) -> f64 {
        self.ny as f64 * self.dx
    }

    pub fn width(&self) -> f64 {
        self.nx as f64 * self.dx
    }

    /// |g|, m/s^2.
    pub fn g(&self) -> f64 {
        self.fluid.gravity().length()
    }

    /// Ghost layers: as the treatment gives them, or enough to cover the support.
    pub fn layers(&self) -> usize {
        match &self.boundary {
            Treatment::VirtualTypeII(t) => t
                .layers
                .unwrap_or_else(|| (self.fluid.support_dx - 1e-9).ceil() as usize),
            _ => 0,
        }
    }

    /// Where the ghosts' values come from (imposed: the paper's type II).
    pub fn ghost_values(&self) -> GhostValues {
        match &self.boundary {
            Treatment::VirtualTypeII(t) if t.values == treatment::GhostValues::Mirrored => {
                GhostValues::Mirrored
            }
            _ => GhostValues::Imposed,
        }
    }

    /// The scene with ghosts of these values.
    pub fn with_ghosts(&self, values: treatment::GhostValues) -> StillWater {
        let mut p = self.clone();
        if let Treatment::VirtualTypeII(t) = &mut p.boundary {
            t.values = values;
        }
        p
    }

    /// The factor on the artificial viscosity at dynamic walls (1 for the others).
    fn wall_viscosity(&self) -> f64 {
        match &self.boundary {
            Treatment::Dynamic(d) => d.wall_viscosity,
            _ => 1.0,
        }
    }

    /// Whether the walls are the paper's type II ghost layers round the tank (else walls of the
    /// other treatments along the open tank's sides, as in a free-form scene).
    pub fn ghost_layers(&self) -> bool {
        matches!(self.boundary, Treatment::VirtualTypeII(_))
    }

    /// The open tank's walls for the treatments other than type II: left (down), bottom, right
    /// (up), twice the depth high, the fluid on their left.
    pub fn tank(&self) -> Vec<(usize, Segment)> {
        let (w, h) = (self.width(), 2.0 * self.depth());
        let c = [
            DVec2::new(0.0, h),
            DVec2::ZERO,
            DVec2::new(w, 0.0),
            DVec2::new(w, h),
        ];
        c.windows(2)
            .map(|p| (0, Segment::new(p[0], p[1])))
            .collect()
    }

    /// What the fluid settings need to know of the scene (`auto`: the paper's Euler at the
    /// fixed dt, checked against 0.4 of the bound, with type II ghosts; with other walls, the
    /// symplectic scheme at 0.2 of the bound, as free-form scenes step).
    pub fn context(&self, dt: f64, stats_every: u64) -> FluidContext {
        FluidContext {
            dx: self.dx,
            // With walls other than the ghost layers, room for their particles and the tank's
            // height (the divergence check stops a particle leaving the domain).
            domain: if self.ghost_layers() {
                (DVec2::ZERO, DVec2::new(self.width(), self.depth()))
            } else {
                let m = DVec2::splat(10.0 * self.dx);
                (-m, DVec2::new(self.width(), 2.0 * self.depth()) + m)
            },
            height: self.depth(),
            surface: self.depth(),
            flow_speed: (2.0 * self.g() * self.depth()).sqrt(),
            dt,
            auto_integrator: if self.ghost_layers() {
                Integrator::Euler
            } else {
                Integrator::Symplectic
            },
            auto_time_step: if self.ghost_layers() {
                TimeStep::Fixed { cfl: 0.4 }
            } else {
                TimeStep::Adaptive {
                    cfl: 0.2,
                    dt_max: None,
                }
            },
            stats_every,
            fused_continuity: !self.boundary.wall_continuity(),
        }
    }

    pub fn fluid_params(&self) -> FluidParams {
        self.fluid
            .params(&self.context(1.0, 1), self.wall_viscosity())
    }
}

/// The study of the still-water issue, on the tank `base`: (a) the paper's modified pressure;
/// (b) the ordinary formulation (absolute pressure, gravity as a body force) with the paper's Euler
/// stepping; (b2) the same with symplectic stepping; (c) the ordinary formulation kept stable:
/// mirrored (MLS) ghost pressures, delta-SPH 0.1, artificial viscosity 0.1, symplectic stepping.
/// All start from the hydrostatic density, so (a) and (b) differ in the pressure model only.
pub fn study(base: &StillWater) -> Vec<(&'static str, StillWater)> {
    let mut ordinary = base.with_ghosts(treatment::GhostValues::Imposed);
    ordinary.fluid.pressure = PressureModel::Absolute;
    ordinary.fluid.initial_density = InitialDensity::Hydrostatic;
    ordinary.fluid.density_diffusion = 0.0;
    ordinary.fluid.integrator = IntegratorChoice::Euler;
    let mut a = ordinary.clone();
    a.fluid.pressure = PressureModel::Modified;
    let mut b2 = ordinary.clone();
    b2.fluid.integrator = IntegratorChoice::Symplectic;
    let mut c = ordinary.with_ghosts(treatment::GhostValues::Mirrored);
    c.fluid.density_diffusion = 0.1;
    c.fluid.artificial_viscosity = 0.1;
    c.fluid.integrator = IntegratorChoice::Symplectic;
    vec![("a", a), ("b", ordinary), ("b2", b2), ("c", c)]
}

/// Build the tank; the figures go to the stats every `stats_every` steps.
pub fn build(p: &StillWater, dt: f64, stats_every: u64) -> SimResult<Simulation> {
    p.check().map_err(|(f, m)| SimError::config(f, m))?;
    let mut sim = Simulation::new();
    let ctx = p.context(dt, stats_every);
    let plugin = p.fluid.plugin(&ctx, p.wall_viscosity());
    let fluid = plugin.params;
    let (lo, hi) = ctx.domain;
    for j in 0..p.ny {
        for i in 0..p.nx {
            let x = DVec2::new((i as f64 + 0.5) * p.dx, (j as f64 + 0.5) * p.dx);
            let rho = p.fluid.initial_density(&fluid, p.depth() - x.y);
            let e = plugin.spawn(&mut sim.world, x, DVec2::ZERO, rho, rho * p.dx * p.dx);
            sim.world.insert_one(e, Origin(x)).expect("just spawned");
        }
    }
    if p.ghost_layers() {
        sim.add_plugin(&VirtualTypeIIPlugin {
            lo,
            hi,
            dx: p.dx,
            layers: p.layers(),
            sides: [Side::Wall, Side::Wall, Side::FreeSurface, Side::Wall],
            values: p.ghost_values(),
            continuity: match &p.boundary {
                Treatment::VirtualTypeII(t) => t.continuity,
                _ => Default::default(),
            },
            fluid,
        })?;
    } else {
        let walls = crate::fluid_scene::WallScene {
            dx: p.dx,
            fluid,
            support_dx: p.fluid.support_dx,
            push_scale: p.g() * p.depth(),
        };
        crate::fluid_scene::add_walls(&mut sim, &p.boundary, &p.tank(), &[Motion::Fixed], &walls)?;
    }
    p.fluid.add_to(&mut sim, &plugin, &ctx)?;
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
    let f = p.fluid_params();
    match p.fluid.pressure {
        PressureModel::Absolute => stored,
        PressureModel::Modified => stored + f.eos(f.hydrostatic_density(y)),
    }
}

pub fn figures(p: &StillWater, world: &World) -> StillWaterFigures {
    let rho_g = p.fluid.rho0 * p.g();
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
    fn needs_scene_at(&self, clock: &Clock) -> bool {
        clock.step.is_multiple_of(self.every)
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
