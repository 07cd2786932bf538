//! Case 5 of the paper (section 4.5): the collapse of a water column in a tank (SPHysics'
//! Case1): a 4 m x 4 m tank, a column `column_width` wide and `column_height` high against the
//! left wall, released at t = 0. Two wall treatments (`boundary`):
//! - `geometric`: the paper's own code. Walls are reflection planes (no wall particles); the
//!   paper cuts the support at every wall and lets CSPM correct the density and the pressure
//!   gradient there, with the free surface held at P = 0; by default here mirror images complete
//!   the support instead. `auto` stepping: explicit Euler at the scene's fixed dt.
//! - `dynamic`: the paper's SPHysics run. Two staggered rows of dynamic boundary particles (or
//!   mDBC, `density: ghost_node`); `auto` stepping: symplectic, at 0.2 of the stability bound, at
//!   most 1 ms. The paper's SPHysics run had dx = 3 cm (`--set dx=0.03`).
//! - any other treatment (`virtual_type_i`, `virtual_type_ii` imposed or mirrored, `repulsive`)
//!   along the closed tank's four walls, as free-form scenes build it
//!   ([`crate::fluid_scene::add_walls`]), with the dynamic walls' `auto` stepping.
//!
//! The reference is Martin & Moyce (1952): the surge front Z = x/a against T = t sqrt(2 g / a)
//! for a column of width a and height 2a.

mod report;

pub use report::{density_name, resolution_charts, Geometry, ResolutionPoint};

use crate::case::{Case, Check, Scene};
use crate::failure::Failure;
use crate::report::{Outputs, RunLog};
use crate::settings::{FluidContext, FluidSettings, TimeStep};
use crate::study::Study;
use crate::treatment::Treatment;
use serde::{Deserialize, Serialize};
use sph_engine::log::{FrameRequest, Results};
use sph_engine::prelude::*;
use sph_systems::boundary::dynamic_boundary::DynamicBoundaryPlugin;
use sph_systems::boundary::geometric_reflection::GeometricReflectionPlugin;
use sph_systems::boundary::motion::Motion;
use sph_systems::boundary::walls::Segment;
use sph_systems::fluid::{FluidParams, Integrator};
use sph_systems::outside_count::OutsideCount;
use sph_systems::NeighbourState;

/// The two families the resolution study tells runs apart by: reflection planes, and walls
/// of particles or forces (every other treatment, stepped as the dynamic walls are).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Boundary {
    Geometric,
    Dynamic,
}

impl Boundary {
    pub fn of(t: &Treatment) -> Boundary {
        match t {
            Treatment::Geometric(_) => Boundary::Geometric,
            _ => Boundary::Dynamic,
        }
    }
}

/// Where the fluid particles of the column sit.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Lattice {
    /// At ((i + 1/2) dx, (j + 1/2) dx): the particles' volumes fill the column exactly.
    #[default]
    Centred,
    /// At (i dx, j dx) from wall to wall inclusive, as the paper's code: 36 x 71 = 2556
    /// particles at dx = 2.86 cm (their volumes cover 1.03 m x 2.03 m).
    Paper,
}

/// The dam break's scene parameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DamBreak {
    pub tank_width: f64,
    pub tank_height: f64,
    pub column_width: f64,
    pub column_height: f64,
    /// Particle spacing, m (the paper's own code 2.86 cm, its SPHysics run 3 cm).
    pub dx: f64,
    #[serde(default)]
    pub lattice: Lattice,
    /// `geometric(...)` or `dynamic(...)`.
    pub boundary: Treatment,
    pub fluid: FluidSettings,
    /// Times at which to keep snapshots of the particles (the paper's Fig. 14: 0.4 and 0.8 s).
    pub snapshot_times: Vec<f64>,
    /// `--sweep`: the spacings (m) of the resolution study, both treatments at each.
    #[serde(default = "default_sweep_dx")]
    pub sweep_dx: Vec<f64>,
}

fn default_sweep_dx() -> Vec<f64> {
    vec![0.02, 0.0143, 0.01]
}

fn positive(field: &str, v: f64) -> Result<(), (String, String)> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err((field.into(), format!("must be positive, got {v}")))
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
        self.check()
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
    /// Values that cannot work; errors name the field.
    pub fn check(&self) -> Result<(), (String, String)> {
        for (f, v) in [
            ("tank_width", self.tank_width),
            ("tank_height", self.tank_height),
            ("column_width", self.column_width),
            ("column_height", self.column_height),
            ("dx", self.dx),
        ] {
            positive(f, v)?;
        }
        if let Treatment::VirtualTypeII(t) = &self.boundary {
            if t.values == crate::treatment::GhostValues::Adami {
                return Err((
                    "boundary.virtual_type_ii.values".into(),
                    "the dam break takes `imposed` or `mirrored` ghosts (`adami` serves the cavity's box)".into(),
                ));
            }
        }
        self.boundary.check()?;
        self.fluid.check()?;
        if self.column_width > self.tank_width || self.column_height > self.tank_height {
            return Err((
                "column_width".into(),
                format!(
                    "the column ({} m x {} m) must fit in the tank ({} m x {} m)",
                    self.column_width, self.column_height, self.tank_width, self.tank_height
                ),
            ));
        }
        let n = (self.column_width / self.dx).round() * (self.column_height / self.dx).round();
        if !(1.0..=4e6).contains(&n) {
            return Err((
                "dx".into(),
                format!("gives {n} fluid particles; a column needs at least one and at most 4e6"),
            ));
        }
        for (i, &dx) in self.sweep_dx.iter().enumerate() {
            if self.sweep_dx[..i].contains(&dx) {
                return Err(("sweep_dx".into(), format!("{dx} m is listed twice")));
            }
            let n = (self.column_width / dx).round() * (self.column_height / dx).round();
            if !(dx > 0.0 && (1.0..=4e6).contains(&n)) {
                return Err((
                    "sweep_dx".into(),
                    format!("{dx} m gives {n} fluid particles; each must give from 1 to 4e6"),
                ));
            }
        }
        if let Some(t) = self.snapshot_times.iter().find(|t| !(**t >= 0.0)) {
            return Err((
                "snapshot_times".into(),
                format!("times must be zero or positive, got {t}"),
            ));
        }
        Ok(())
    }

    /// The particle spacing.
    pub fn dx(&self) -> f64 {
        self.dx
    }

    /// |g|, m/s^2.
    pub fn g(&self) -> f64 {
        self.fluid.gravity().length()
    }

    /// The scene with geometric or dynamic walls: its own settings of that treatment if it has
    /// them, else the treatment's defaults.
    pub fn with_walls(&self, b: Boundary) -> DamBreak {
        let boundary = match (b, &self.boundary) {
            (Boundary::Geometric, t @ Treatment::Geometric(_))
            | (Boundary::Dynamic, t @ Treatment::Dynamic(_)) => t.clone(),
            (Boundary::Geometric, _) => Treatment::Geometric(Default::default()),
            (Boundary::Dynamic, _) => Treatment::Dynamic(Default::default()),
        };
        DamBreak {
            boundary,
            ..self.clone()
        }
    }

    /// The geometric walls' settings, if the scene has geometric walls.
    pub fn geometric_mut(&mut self) -> Option<&mut crate::treatment::Geometric> {
        match &mut self.boundary {
            Treatment::Geometric(g) => Some(g),
            _ => None,
        }
    }

    /// The dynamic walls' settings, if the scene has dynamic walls.
    pub fn dynamic_mut(&mut self) -> Option<&mut crate::treatment::Dynamic> {
        match &mut self.boundary {
            Treatment::Dynamic(d) => Some(d),
            _ => None,
        }
    }

    /// Which of the two treatments the scene uses.
    pub fn walls(&self) -> Boundary {
        Boundary::of(&self.boundary)
    }

    /// What the fluid settings need to know of the scene; the `auto` choices are those of the
    /// paper's two codes: Euler at a fixed step with the geometric walls, symplectic at 0.2 of
    /// the bound (at most 1 ms) with the dynamic ones.
    pub fn context(&self, dt: f64, stats_every: u64, fused: bool) -> FluidContext {
        let (auto_integrator, auto_time_step) = match self.walls() {
            Boundary::Geometric => (Integrator::Euler, TimeStep::Fixed { cfl: 0.4 }),
            Boundary::Dynamic => (
                Integrator::Symplectic,
                TimeStep::Adaptive {
                    cfl: 0.2,
                    dt_max: Some(1e-3),
                },
            ),
        };
        let top = self.column().iter().fold(0.0f64, |m, x| m.max(x.y));
        // The paper's lattice runs from wall to wall: its top row is the surface.
        let surface = top
            + match self.lattice {
                Lattice::Paper => 0.0,
                Lattice::Centred => 0.5 * self.dx,
            };
        FluidContext {
            dx: self.dx,
            domain: (DVec2::ZERO, DVec2::new(self.tank_width, self.tank_height)),
            height: self.column_height,
            surface,
            flow_speed: (2.0 * self.g() * self.column_height).sqrt(),
            dt,
            auto_integrator,
            auto_time_step,
            stats_every,
            // Ghosts that enter continuity with their wall's velocity need the rates apart.
            fused_continuity: fused && !self.boundary.wall_continuity(),
        }
    }

    pub fn sound_speed(&self) -> f64 {
        self.fluid.sound_speed(&self.context(1.0, 1, true))
    }

    /// The fluid's physical parameters.
    pub fn fluid_params(&self) -> FluidParams {
        self.fluid
            .params(&self.context(1.0, 1, true), self.boundary.wall_viscosity())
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
        let dx = self.dx;
        let nx = (self.column_width / dx).round() as usize;
        let ny = (self.column_height / dx).round() as usize;
        let (nx, ny, shift) = match self.lattice {
            Lattice::Paper => (nx + 1, ny + 1, 0.0),
            Lattice::Centred => (nx, ny, 0.5),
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
/// CFL bound up to 1 ms (`auto`).
pub fn build(p: &DamBreak, dt: f64, stats_every: u64) -> SimResult<Simulation> {
    build_with(p, dt, stats_every, true)
}

/// [`build`] with the continuity rates computed by their own system (`fused = false`) or in the
/// momentum pass (`true`, what `build` does); the two must agree bit for bit.
pub fn build_with(p: &DamBreak, dt: f64, stats_every: u64, fused: bool) -> SimResult<Simulation> {
    p.check().map_err(|(f, m)| SimError::config(f, m))?;
    let mut sim = Simulation::new();
    let ctx = p.context(dt, stats_every, fused);
    let plugin = p.fluid.plugin(&ctx, p.boundary.wall_viscosity());
    let dx = p.dx;
    // Hydrostatic start: the EOS pressure is rho0 g (H - y) at t = 0 (the paper's absolute
    // pressure has its hydrostatic part). The masses rho dx^2 keep every volume dx^2, so that a
    // density summation (CSPM) gives back the same stratified density.
    for x in p.column() {
        let rho = p.fluid.initial_density(&plugin.params, ctx.surface - x.y);
        let e = plugin.spawn(&mut sim.world, x, DVec2::ZERO, rho, rho * dx * dx);
        sim.world.insert_one(e, Origin(x)).expect("just spawned");
        if let Some(c) = p.fluid.surface_component() {
            sim.world.insert_one(e, c).expect("just spawned");
        }
    }
    match &p.boundary {
        Treatment::Geometric(g) => sim.add_plugin(&GeometricReflectionPlugin {
            walls: p.closed_tank(),
            restitution: g.restitution,
            images: g.images,
            motions: Vec::new(),
        })?,
        Treatment::Dynamic(d) => sim.add_plugin(&DynamicBoundaryPlugin {
            walls: p.open_tank(),
            dx,
            layers: d.layers,
            rho0: p.fluid.rho0,
            motion: Motion::Fixed,
            density: d.density,
        })?,
        other => {
            let walls: Vec<(usize, Segment)> = p.closed_tank().into_iter().enumerate().collect();
            let scene = crate::fluid_scene::WallScene {
                dx,
                fluid: plugin.params,
                support_dx: p.fluid.support_dx,
                // The push of repulsive walls: g H, the pressure scale at the column's foot.
                push_scale: p.g() * p.column_height,
            };
            crate::fluid_scene::add_walls(&mut sim, other, &walls, &[], &scene)?
        }
    }
    p.fluid.add_to(&mut sim, &plugin, &ctx)?;
    let (w, h) = (p.tank_width, p.tank_height);
    sim.add_system(
        Stage::Diagnostics,
        OutsideCount::new(
            ("outside", "outside_max"),
            Box::new(move |x| x.x >= 0.0 && x.x <= w && x.y >= 0.0 && x.y <= h),
        ),
    );
    sim.add_system(
        Stage::Diagnostics,
        DamBreakStats {
            params: p.clone(),
            every: stats_every.max(1),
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
        f.potential += m.0 * p.g() * x.y;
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
    /// Snapshot times passed.
    taken: usize,
    /// Snapshots taken by this run.
    snapshots: Vec<Snapshot>,
}

impl DamBreakStats {
    /// Whether the step `clock` ends is a snapshot's.
    fn wants_snapshot(&self, clock: &Clock) -> bool {
        self.params
            .snapshot_times
            .get(self.taken)
            .is_some_and(|&t| clock.time >= t - 0.5 * clock.dt)
    }

    /// The figures at the stats steps and the snapshots (the leak count, every step, is the
    /// scene's [`OutsideCount`]).
    fn update(&mut self, world: &World, res: &mut Resources, all: bool) {
        let clock = *res.expect::<Clock>();
        let want_snapshot = self.wants_snapshot(&clock);
        if !(all || want_snapshot || clock.step.is_multiple_of(self.every)) {
            return;
        }
        let f = figures(&self.params, world, res.get::<NeighbourState>());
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
    fn needs_scene_at(&self, clock: &Clock) -> bool {
        self.wants_snapshot(clock) || clock.step.is_multiple_of(self.every)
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
    (n * t * (p.g() / a).sqrt(), x / a)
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
    p.column_width + 2.0 * (p.g() * p.column_height).sqrt() * t
}
