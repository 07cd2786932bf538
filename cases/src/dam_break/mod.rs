//! Case 5 of the paper (section 4.5): the collapse of a water column in a tank (SPHysics'
//! Case1): a 4 m x 4 m tank, a column `column_width` wide and `column_height` high against the
//! left wall, released at t = 0. Two wall treatments:
//! - geometric: the paper's own code. Walls are reflection planes (no wall particles), so the
//!   support is cut at every wall; CSPM corrects the density and the pressure gradient there,
//!   and the free surface is marked and held at P = 0. Fixed dt, explicit Euler.
//! - dynamic: the paper's SPHysics run. Two staggered layers of dynamic boundary particles;
//!   variable dt, symplectic stepping, delta-SPH.
//!
//! The reference is Martin & Moyce (1952): the surge front Z = x/a against T = t sqrt(2 g / a)
//! for a column of width a and height 2a.

mod report;

pub use report::{density_name, resolution_charts, Geometry, ResolutionPoint};

use crate::case::{Case, Check, Scene};
use crate::failure::Failure;
use crate::report::{Outputs, RunLog};
use crate::study::Study;
use serde::{Deserialize, Serialize};
use sph_engine::log::{FrameRequest, Results};
use sph_engine::prelude::*;
use sph_systems::dynamic_boundary::{BoundaryDensityModel, DynamicBoundaryPlugin};
use sph_systems::fluid::{
    DensityRates, FluidParams, FluidPlugin, Integrator, PressureGradient, PressureModel,
    TimeStepping,
};
use sph_systems::free_surface::{FreeSurfacePlugin, SurfacePressure};
use sph_systems::geometric_reflection::GeometricReflectionPlugin;
use sph_systems::motion::Motion;
use sph_systems::walls::Segment;
use sph_systems::{NeighbourPlugin, NeighbourState};

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Boundary {
    Geometric,
    Dynamic,
}

/// How stiff the weakly-compressible fluid is.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum Stiffness {
    /// The Tait constant B in Pa (the paper: 0.85e5), c0 = sqrt(7 B / rho0).
    TaitB(f64),
    /// The speed of sound in m/s.
    SoundSpeed(f64),
    /// The usual rule: c0 = 10 sqrt(2 g H), ten times the speed of a fall from the column top.
    TenTimesMaxSpeed,
}

impl Stiffness {
    /// The speed of sound for reference density `rho0`; `fall_speed` is sqrt(2 g H) of the
    /// scene's water (asked for only by `ten_times_max_speed`).
    pub fn sound_speed(self, rho0: f64, fall_speed: impl FnOnce() -> f64) -> f64 {
        match self {
            Stiffness::TaitB(b) => (7.0 * b / rho0).sqrt(),
            Stiffness::SoundSpeed(c) => c,
            Stiffness::TenTimesMaxSpeed => 10.0 * fall_speed(),
        }
    }
}

/// The fluid and wall settings the dam break and the free-form scenes check the same way.
pub(crate) struct CommonSettings {
    pub stiffness: Stiffness,
    pub nu: f64,
    pub artificial_viscosity: f64,
    pub density_diffusion: f64,
    pub restitution: f64,
    pub layers: usize,
    pub free_surface_threshold: f64,
}

impl CommonSettings {
    pub(crate) fn validate(&self) -> Result<(), (&'static str, String)> {
        match self.stiffness {
            Stiffness::TaitB(b) => positive("stiffness", b)?,
            Stiffness::SoundSpeed(c) => positive("stiffness", c)?,
            Stiffness::TenTimesMaxSpeed => {}
        }
        for (f, v) in [
            ("nu", self.nu),
            ("artificial_viscosity", self.artificial_viscosity),
            ("density_diffusion", self.density_diffusion),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err((f, format!("must be zero or positive, got {v}")));
            }
        }
        if !(0.0..=1.0).contains(&self.restitution) {
            return Err((
                "restitution",
                format!("must be in [0, 1] (1: elastic), got {}", self.restitution),
            ));
        }
        if self.layers == 0 || self.layers > 8 {
            return Err(("layers", format!("must be 1 to 8, got {}", self.layers)));
        }
        if !(self.free_surface_threshold > 0.0 && self.free_surface_threshold < 3.0) {
            return Err((
                "free_surface_threshold",
                format!(
                    "must lie between 0 and 3 (2 is a full 2D support), got {}",
                    self.free_surface_threshold
                ),
            ));
        }
        Ok(())
    }
}

/// Where the fluid particles of the column sit.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Lattice {
    /// At ((i + 1/2) dx, (j + 1/2) dx): the particles' volumes fill the column exactly.
    Centred,
    /// At (i dx, j dx) from wall to wall inclusive, as the paper's code: 36 x 71 = 2556
    /// particles at dx = 2.86 cm (their volumes cover 1.03 m x 2.03 m).
    Paper,
}

/// The settings of the geometric-reflection treatment (the paper's own code).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GeometricSettings {
    pub dx: f64,
    pub lattice: Lattice,
    /// Coefficient of restitution CR of the reflections (1: elastic).
    pub restitution: f64,
    /// Mirror images of the fluid across the walls complete the kernel support there (not in
    /// the paper: without them the support is cut at every wall and only CSPM corrects for it).
    pub wall_images: bool,
    /// CSPM on density (every step) and on the pressure gradient (the paper's), instead of
    /// continuity and the symmetric pressure gradient.
    pub cspm: bool,
    /// The pressure of the marked free-surface particles: zero (the paper's), no_tension
    /// (P >= 0) or keep.
    pub surface_pressure: SurfacePressure,
    pub integrator: Integrator,
    /// The fixed step (the scene's dt) must stay below cfl x the stability bound.
    pub cfl: f64,
}

/// The settings of the dynamic-boundary treatment (the paper's SPHysics run).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DynamicSettings {
    pub dx: f64,
    /// Rows of boundary particles (2: the staggered layout of SPHysics).
    pub layers: usize,
    pub integrator: Integrator,
    /// The step is cfl x the stability bound, at most dt_max (s).
    pub cfl: f64,
    pub dt_max: f64,
    /// Factor on the artificial viscosity between fluid and boundary particles (DualSPHysics'
    /// ViscoBoundFactor; 1, its default, when absent from a scene).
    #[serde(default = "one")]
    pub wall_viscosity: f64,
    /// The boundary particles' density: `continuity` (DBC, the paper's SPHysics run) or
    /// `ghost_node` (mDBC: from the fluid at their mirror images across the wall line).
    #[serde(default)]
    pub density: BoundaryDensityModel,
}

pub(crate) fn one() -> f64 {
    1.0
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DamBreak {
    pub tank_width: f64,
    pub tank_height: f64,
    pub column_width: f64,
    pub column_height: f64,
    pub boundary: Boundary,
    pub geometric: GeometricSettings,
    pub dynamic: DynamicSettings,
    pub kernel: KernelKind,
    /// Kernel support in particle spacings (k h; cubic spline h = 1.3 dx gives 2.6).
    pub support_dx: f64,
    pub rho0: f64,
    pub stiffness: Stiffness,
    pub gravity: f64,
    pub nu: f64,
    /// Monaghan's artificial viscosity alpha (0: none).
    pub artificial_viscosity: f64,
    /// delta-SPH density diffusion (0.1 is usual; 0: none; with CSPM density it is not used).
    pub density_diffusion: f64,
    /// Free-surface marking: div r below this (2 inside a full support).
    pub free_surface_threshold: f64,
    /// Times at which to keep snapshots of the particles (the paper's Fig. 14: 0.4 and 0.8 s).
    pub snapshot_times: Vec<f64>,
    /// `--sweep`: the spacings (m) of the resolution study, both treatments at each.
    #[serde(default = "default_sweep_dx")]
    pub sweep_dx: Vec<f64>,
}

fn default_sweep_dx() -> Vec<f64> {
    vec![0.02, 0.0143, 0.01]
}

pub(crate) fn positive(field: &'static str, v: f64) -> Result<(), (&'static str, String)> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err((field, format!("must be positive, got {v}")))
    }
}

impl Case for DamBreak {
    const NAME: &'static str = "dam-break";
    const TAG: &'static str = "dam_break";
    const ABOUT: &'static str =
        "collapse of a water column, geometric or dynamic walls (paper 4.5); vs Martin & Moyce";

    fn default_scene() -> Option<&'static str> {
        Some(include_str!("../../dam-break.ron"))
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
        report::sweep(scene, study)
    }
    fn bench(scene: &Scene<Self>, steps: u64) -> Vec<Scene<Self>> {
        report::bench(scene, steps)
    }
    fn validation(quick: bool, study: &Study) -> Result<Vec<Check>, Failure> {
        report::validation(quick, study)
    }
    fn chart(csv: &[std::path::PathBuf], out: &std::path::Path) -> Result<Vec<String>, Failure> {
        report::chart(csv, out)
    }
}

impl DamBreak {
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        for (f, v) in [
            ("tank_width", self.tank_width),
            ("tank_height", self.tank_height),
            ("column_width", self.column_width),
            ("column_height", self.column_height),
            ("rho0", self.rho0),
            ("gravity", self.gravity),
            ("geometric.dx", self.geometric.dx),
            ("dynamic.dx", self.dynamic.dx),
            ("dynamic.dt_max", self.dynamic.dt_max),
        ] {
            positive(f, v)?;
        }
        let w = self.dynamic.wall_viscosity;
        if !(w >= 0.0 && w.is_finite()) {
            return Err((
                "dynamic.wall_viscosity",
                format!("must be zero or positive, got {w}"),
            ));
        }
        if self.column_width > self.tank_width || self.column_height > self.tank_height {
            return Err((
                "column_width",
                format!(
                    "the column ({} m x {} m) must fit in the tank ({} m x {} m)",
                    self.column_width, self.column_height, self.tank_width, self.tank_height
                ),
            ));
        }
        let n = (self.column_width / self.dx()).round() * (self.column_height / self.dx()).round();
        if !(1.0..=4e6).contains(&n) {
            return Err((
                "dx",
                format!("gives {n} fluid particles; a column needs at least one and at most 4e6"),
            ));
        }
        if !(self.support_dx >= 1.0 && self.support_dx <= 6.0) {
            return Err((
                "support_dx",
                format!("must be between 1 and 6 spacings, got {}", self.support_dx),
            ));
        }
        CommonSettings {
            stiffness: self.stiffness,
            nu: self.nu,
            artificial_viscosity: self.artificial_viscosity,
            density_diffusion: self.density_diffusion,
            restitution: self.geometric.restitution,
            layers: self.dynamic.layers,
            free_surface_threshold: self.free_surface_threshold,
        }
        .validate()?;
        for (f, c) in [
            ("geometric.cfl", self.geometric.cfl),
            ("dynamic.cfl", self.dynamic.cfl),
        ] {
            if !(c > 0.0 && c <= 1.0) {
                return Err((f, format!("must be in (0, 1], got {c}")));
            }
        }
        for (i, &dx) in self.sweep_dx.iter().enumerate() {
            if self.sweep_dx[..i].contains(&dx) {
                return Err(("sweep_dx", format!("{dx} m is listed twice")));
            }
            let n = (self.column_width / dx).round() * (self.column_height / dx).round();
            if !(dx > 0.0 && (1.0..=4e6).contains(&n)) {
                return Err((
                    "sweep_dx",
                    format!("{dx} m gives {n} fluid particles; each must give from 1 to 4e6"),
                ));
            }
        }
        if let Some(t) = self.snapshot_times.iter().find(|t| !(**t >= 0.0)) {
            return Err((
                "snapshot_times",
                format!("times must be zero or positive, got {t}"),
            ));
        }
        Ok(())
    }

    /// The particle spacing of the chosen treatment.
    pub fn dx(&self) -> f64 {
        match self.boundary {
            Boundary::Geometric => self.geometric.dx,
            Boundary::Dynamic => self.dynamic.dx,
        }
    }

    pub fn sound_speed(&self) -> f64 {
        self.stiffness.sound_speed(self.rho0, || {
            (2.0 * self.gravity * self.column_height).sqrt()
        })
    }

    pub fn fluid(&self) -> FluidParams {
        let geometric = self.boundary == Boundary::Geometric;
        FluidParams {
            rho0: self.rho0,
            sound_speed: self.sound_speed(),
            gamma: 7,
            nu: self.nu,
            artificial_viscosity: self.artificial_viscosity,
            wall_viscosity: if geometric {
                1.0
            } else {
                self.dynamic.wall_viscosity
            },
            density_diffusion: if geometric && self.geometric.cspm {
                0.0
            } else {
                self.density_diffusion
            },
            gravity: DVec2::new(0.0, -self.gravity),
            pressure: PressureModel::Absolute,
            pressure_gradient: if geometric && self.geometric.cspm {
                PressureGradient::Cspm
            } else {
                PressureGradient::Symmetric
            },
            surface: self.column_height,
        }
    }

    /// The tank's corners, counter-clockwise from the bottom left.
    fn corners(&self) -> [DVec2; 4] {
        [
            DVec2::ZERO,
            DVec2::new(self.tank_width, 0.0),
            DVec2::new(self.tank_width, self.tank_height),
            DVec2::new(0.0, self.tank_height),
        ]
    }

    /// The closed tank as reflection planes (counter-clockwise: normals point inside).
    pub fn closed_tank(&self) -> Vec<Segment> {
        let c = self.corners();
        (0..4).map(|i| Segment::new(c[i], c[(i + 1) % 4])).collect()
    }

    /// The open-topped tank as boundary-particle walls: left (down), bottom, right (up).
    pub fn open_tank(&self) -> Vec<Segment> {
        let c = self.corners();
        vec![
            Segment::new(c[3], c[0]),
            Segment::new(c[0], c[1]),
            Segment::new(c[1], c[2]),
        ]
    }

    /// The fluid particles' positions.
    pub fn column(&self) -> Vec<DVec2> {
        let dx = self.dx();
        let paper =
            self.boundary == Boundary::Geometric && self.geometric.lattice == Lattice::Paper;
        let nx = (self.column_width / dx).round() as usize;
        let ny = (self.column_height / dx).round() as usize;
        let (nx, ny, shift) = if paper {
            (nx + 1, ny + 1, 0.0)
        } else {
            (nx, ny, 0.5)
        };
        let mut out = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                out.push(DVec2::new((i as f64 + shift) * dx, (j as f64 + shift) * dx));
            }
        }
        out
    }
}

/// Build the dam break. `dt` is the fixed step (geometric); the dynamic treatment steps by the
/// CFL bound up to `dynamic.dt_max`.
pub fn build(p: &DamBreak, dt: f64, stats_every: u64) -> SimResult<Simulation> {
    build_with(p, dt, stats_every, true)
}

/// [`build`] with the continuity rates computed by their own system (`fused = false`) or in the
/// momentum pass (`true`, what `build` does); the two must agree bit for bit.
pub fn build_with(p: &DamBreak, dt: f64, stats_every: u64, fused: bool) -> SimResult<Simulation> {
    p.check().map_err(|(f, m)| SimError::config(f, m))?;
    let mut sim = Simulation::new();
    let fluid = p.fluid();
    let dx = p.dx();
    let kernel = Kernel::with_support(p.kernel, p.support_dx * dx);
    let geometric = p.boundary == Boundary::Geometric;
    let (integrator, adaptive, cfl) = if geometric {
        (p.geometric.integrator, false, p.geometric.cfl)
    } else {
        (p.dynamic.integrator, true, p.dynamic.cfl)
    };
    sim.clock_mut().dt = if adaptive { p.dynamic.dt_max } else { dt };
    let plugin = FluidPlugin {
        params: fluid,
        integrator,
        stepping: TimeStepping {
            cfl,
            adaptive,
            dt: sim.clock().dt,
        },
        domain: (DVec2::ZERO, DVec2::new(p.tank_width, p.tank_height)),
        cspm_density_every: if geometric && p.geometric.cspm { 1 } else { 0 },
        density_rates: if fused {
            DensityRates::Fused
        } else {
            DensityRates::Separate
        },
    };
    // Hydrostatic start: the EOS pressure is rho0 g (H - y) at t = 0 (the paper's absolute
    // pressure has its hydrostatic part). The masses rho dx^2 keep every volume dx^2, so that a
    // density summation (CSPM) gives back the same stratified density.
    let top = p.column().iter().fold(0.0f64, |m, x| m.max(x.y));
    let surface = top
        + if geometric && p.geometric.lattice == Lattice::Paper {
            0.0
        } else {
            0.5 * dx
        };
    let hydro = FluidParams { surface, ..fluid };
    // The free surface is marked in every run (it is in the log); the geometric treatment may
    // also impose a pressure on it.
    let with_surface = true;
    let surface_pressure = if geometric {
        p.geometric.surface_pressure
    } else {
        SurfacePressure::Keep
    };
    for x in p.column() {
        let rho = hydro.hydrostatic_density(x.y);
        let e = plugin.spawn(&mut sim.world, x, DVec2::ZERO, rho, rho * dx * dx);
        sim.world.insert_one(e, Origin(x)).expect("just spawned");
        if with_surface {
            sim.world
                .insert_one(e, FreeSurfacePlugin::component())
                .expect("just spawned");
        }
    }
    if geometric {
        sim.add_plugin(&GeometricReflectionPlugin {
            walls: p.closed_tank(),
            restitution: p.geometric.restitution,
            images: p.geometric.wall_images,
        })?;
    } else {
        sim.add_plugin(&DynamicBoundaryPlugin {
            walls: p.open_tank(),
            dx,
            layers: p.dynamic.layers,
            rho0: p.rho0,
            motion: Motion::Fixed,
            density: p.dynamic.density,
        })?;
    }
    sim.add_plugin(&NeighbourPlugin {
        kernel,
        static_particles: false,
        skin: 0.2,
    })?;
    sim.add_plugin(&plugin)?;
    if with_surface {
        sim.add_plugin(&FreeSurfacePlugin {
            threshold: p.free_surface_threshold,
            pressure: surface_pressure,
            every: stats_every,
        })?;
    }
    sim.add_system(
        Stage::Diagnostics,
        DamBreakStats {
            params: p.clone(),
            every: stats_every.max(1),
            outside_max: 0,
            taken: 0,
            snapshots: Vec::new(),
        },
    );
    Ok(sim)
}

/// What the stats channel carries each logged step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DamBreakFigures {
    /// Surge front: the largest x of a fluid particle with at least [`MIN_NEIGHBOURS`]
    /// neighbours (a lone droplet ahead of the front does not count), m.
    pub front: f64,
    /// Height at the right wall: the largest y of such a particle within [`WALL_BAND`] m of
    /// the right wall (0 before the water arrives), m.
    pub runup: f64,
    /// Fluid particles outside the tank now.
    pub outside: usize,
    pub mass: f64,
    /// Kinetic and potential energy per unit depth (potential from y = 0), J/m.
    pub kinetic: f64,
    pub potential: f64,
    pub max_speed: f64,
}

/// A particle with fewer neighbours within the support is not counted as the front.
pub const MIN_NEIGHBOURS: usize = 4;
/// Width of the band along the right wall in which the run-up height is measured, m.
pub const WALL_BAND: f64 = 0.1;

pub fn figures(p: &DamBreak, world: &World, ns: Option<&NeighbourState>) -> DamBreakFigures {
    let mut f = DamBreakFigures::default();
    let fluid = ns.map(|ns| ns.frame.mask::<Fluid>(world));
    let x = ns.map(|ns| ns.frame.gather(world, Position(DVec2::ZERO)));
    for (xp, v, m, _) in world
        .query::<(&Position, &Velocity, &Mass, &Fluid)>()
        .iter()
    {
        let (x, s) = (xp.0, v.0.length());
        f.mass += m.0;
        f.kinetic += 0.5 * m.0 * s * s;
        f.potential += m.0 * p.gravity * x.y;
        f.max_speed = f.max_speed.max(s);
        if x.x < 0.0 || x.x > p.tank_width || x.y < 0.0 || x.y > p.tank_height || !x.is_finite() {
            f.outside += 1;
        }
    }
    if let (Some(ns), Some(fluid), Some(x)) = (ns, fluid, x) {
        // Fluid neighbours only: a droplet sliding along dynamic walls has wall particles
        // around it, and is no more the front for that. Counted only for the particles that
        // could be the answer, taken from the farthest (the first that qualifies is it).
        let counts = |i: &usize| ns.neighbours(*i).filter(|&b| fluid[b]).count();
        let first = |mut order: Vec<usize>, key: &dyn Fn(usize) -> f64| {
            order.sort_by(|&a, &b| key(b).total_cmp(&key(a)));
            order
                .into_iter()
                .find(|i| counts(i) >= MIN_NEIGHBOURS)
                .map_or(0.0, |i| key(i).max(0.0))
        };
        let candidates = (0..x.len()).filter(|&i| fluid[i] && x[i].0.is_finite());
        f.front = first(candidates.clone().collect(), &|i| x[i].0.x);
        let band = candidates.filter(|&i| x[i].0.x > p.tank_width - WALL_BAND);
        f.runup = first(band.collect(), &|i| x[i].0.y);
    }
    f
}

/// A snapshot of the particles (the paper's Fig. 14): the recorder logs a frame at its step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    pub time: f64,
    pub step: u64,
}

/// Logs the figures every `every` steps, counts particles outside the tank every step, and has
/// a frame logged at each snapshot time (their steps go into the run's results, `snapshots`).
pub struct DamBreakStats {
    params: DamBreak,
    every: u64,
    /// Most fluid particles outside the tank at any step so far.
    outside_max: usize,
    /// Snapshot times passed.
    taken: usize,
    /// Snapshots taken by this run.
    snapshots: Vec<Snapshot>,
}

impl DamBreakStats {
    fn update(&mut self, world: &World, res: &mut Resources, all: bool) {
        let clock = *res.expect::<Clock>();
        let want_snapshot = self
            .params
            .snapshot_times
            .get(self.taken)
            .is_some_and(|&t| clock.time >= t - 0.5 * clock.dt);
        if !(all || want_snapshot || clock.step.is_multiple_of(self.every)) {
            // Every step: the leak count, cheaply.
            let out = world
                .query::<(&Position, &Fluid)>()
                .iter()
                .filter(|(x, _)| {
                    let x = x.0;
                    !(x.x >= 0.0
                        && x.x <= self.params.tank_width
                        && x.y >= 0.0
                        && x.y <= self.params.tank_height)
                })
                .count();
            self.outside_max = self.outside_max.max(out);
            res.expect_mut::<Stats>()
                .set("outside_max", self.outside_max as f64);
            return;
        }
        let f = figures(&self.params, world, res.get::<NeighbourState>());
        self.outside_max = self.outside_max.max(f.outside);
        if want_snapshot {
            res.get_or_default::<FrameRequest>().0 = true;
            self.snapshots.push(Snapshot {
                time: clock.time,
                step: clock.step,
            });
            self.taken += 1;
        }
        let s = res.expect_mut::<Stats>();
        s.set("front", f.front);
        s.set("runup", f.runup);
        s.set("outside", f.outside as f64);
        s.set("outside_max", self.outside_max as f64);
        s.set("mass", f.mass);
        s.set("kinetic_energy", f.kinetic);
        s.set("potential_energy", f.potential);
        s.set("max_speed", f.max_speed);
    }
}

impl System for DamBreakStats {
    fn name(&self) -> &str {
        "dam_break_figures"
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        // A resumed run has passed the snapshot times before its start.
        let t = res.expect::<Clock>().time;
        self.taken = self
            .params
            .snapshot_times
            .iter()
            .filter(|&&s| s < t)
            .count();
        self.update(world, res, true);
        Ok(())
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.update(world, res, false);
        Ok(())
    }
    fn finish(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.update(world, res, true);
        let r = res.get_or_default::<Results>();
        r.set("snapshots", &self.snapshots);
        Ok(())
    }
}

/// Martin & Moyce's variables for the front of this column: T = t sqrt(2 g / a) as their
/// n^2 = 2 series use (n t sqrt(g / a) in general), Z = x / a.
pub fn martin_moyce_variables(p: &DamBreak, t: f64, x: f64) -> (f64, f64) {
    let a = p.column_width;
    let n = (p.column_height / a).sqrt();
    (n * t * (p.gravity / a).sqrt(), x / a)
}

/// Linear interpolation of a time series (t ascending) at `t`; None outside its range.
pub fn interpolate(series: &[(f64, f64)], t: f64) -> Option<f64> {
    series.windows(2).find_map(|w| {
        let ((t0, y0), (t1, y1)) = (w[0], w[1]);
        (t >= t0 && t <= t1 && t1 > t0).then(|| y0 + (y1 - y0) * (t - t0) / (t1 - t0))
    })
}

/// The simulated front against each Martin & Moyce (n^2 = 2) point with T in [t_lo, t_hi]:
/// (T, Z measured, Z simulated, relative difference). `front` is (t, x_front).
pub fn front_against_martin_moyce(
    p: &DamBreak,
    front: &[(f64, f64)],
    t_lo: f64,
    t_hi: f64,
) -> Vec<(f64, f64, f64, f64)> {
    let in_mm: Vec<(f64, f64)> = front
        .iter()
        .map(|&(t, x)| martin_moyce_variables(p, t, x))
        .collect();
    // The series of the column's own aspect ratio; none for one the data do not cover.
    let Some(n2) = crate::reference::martin_moyce_n2(p.column_height / p.column_width) else {
        return Vec::new();
    };
    crate::reference::martin_moyce_front(n2)
        .into_iter()
        .filter(|m| m.t >= t_lo && m.t <= t_hi)
        .filter_map(|m| {
            let z = interpolate(&in_mm, m.t)?;
            Some((m.t, m.z, z, (z - m.z) / m.z))
        })
        .collect()
}

/// The shallow-water (Ritter 1892) front, an upper bound: x = a + 2 sqrt(g H) t.
pub fn ritter_front(p: &DamBreak, t: f64) -> f64 {
    p.column_width + 2.0 * (p.gravity * p.column_height).sqrt() * t
}
