//! Case 3 of the paper (section 4.3): the shear-driven (lid-driven) cavity.
//!
//! A square cavity of side L filled with n x n fluid particles on the lattice ((i + 1/2) dx,
//! (j + 1/2) dx), dx = L / n, at rest at t = 0; the lid (y = L) moves at U = Re nu / L in +x.
//! Two wall treatments (`boundary`):
//! - `virtual_type_i(spacing_dx: 0.5, lennard_jones: Some(...))` (the paper's): particles on the
//!   contour, `spacing_dx` dx apart (0.5: the paper's 80 per wall at n = 40), the lid's carrying
//!   U; they repel fluid particles closer than r0 with the Lennard-Jones force (n1 = 12, n2 = 4,
//!   strength D) and enter the viscous term with their velocity (no slip). Each stands for a
//!   strip of the wall of length `spacing_dx` dx and thickness dx.
//! - `virtual_type_ii(values: adami | mirrored)`: layers of fixed ghost particles on the lattice
//!   outside the walls with Adami et al.'s (2012) extrapolated values: v_g = 2 v_wall - (Shepard
//!   average of the fluid velocity around the ghost), and the fluid's Shepard-averaged pressure
//!   (or, with `mirrored`, the fluid's values at the ghost's mirror image). The kernel is then
//!   complete up to the wall, and the wall pressure keeps the fluid in. The studies run them with
//!   a wider kernel (h = 1.5 dx) and summation density ([`with_treatment`]); `auto` stepping is
//!   semi-implicit Euler at 0.8 of the bound.
//!
//! "Radius of the domain of influence 1.25 dx" (the paper): read as the smoothing length,
//! h = 1.25 dx (`support_dx: 3.75` for the Gaussian). Read as the support radius of the Gaussian truncated at 3h, it would
//! give h = 0.42 dx and only the 4 nearest lattice neighbours inside the support, too few for
//! any SPH sum (the density of a lattice particle would be 70 % of rho0); h = 1.25 dx is also the
//! usual choice in the SPH literature (h/dx of 1.2 to 1.33), and the Gaussian then reaches 3h =
//! 3.75 dx.
//!
//! The reference is Ghia, Ghia & Shin (1982) at Re = 100 (centreline profiles and the primary
//! vortex centre) and, for Re <= 1, the Stokes-flow vortex centre (0.500, 0.765) L of Burggraf
//! (1966), as quoted in `reference/NOTES.md` of the project.

mod report;

pub use report::{pareto_png, ParetoPoint};

use crate::case::{Case, Check, Scene};
use crate::failure::Failure;
use crate::fluid_scene::{add_walls, WallScene};
use crate::report::{Outputs, RunLog};
use crate::settings::{DensityModel, FluidContext, FluidSettings, Stiffness, TimeStep};
use crate::study::Study;
use crate::treatment::{self, LennardJonesWall, Treatment, VirtualTypeI, VirtualTypeII};
use serde::{Deserialize, Serialize};
use sph_engine::cell_grid::CellGrid;
use sph_engine::log::{CloudField, LoggedStats, Results};
use sph_engine::prelude::*;
use sph_systems::boundary::lennard_jones::{LennardJones, LennardJonesPlugin};
use sph_systems::boundary::motion::Motion;
use sph_systems::boundary::no_slip_walls::WallExtrapolation;
use sph_systems::boundary::walls::Segment;
use sph_systems::fluid::{FluidParams, Integrator};
use sph_systems::linalg::Inverse3;
use sph_systems::outside_count::OutsideCount;
use sph_systems::{ContourSegment, NoSlipWallPlugin, VirtualTypeIPlugin};
use std::collections::VecDeque;

/// The two treatments the cavity builds, as its studies tell them apart.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum CavityBoundary {
    /// Virtual type I particles on the contour with Lennard-Jones repulsion (the paper's).
    LennardJones,
    /// Ghost layers outside the walls with extrapolated no-slip velocities (Adami et al. 2012).
    NoSlipGhosts,
    /// Rows of dynamic boundary particles (DBC or mDBC), the lid's sliding at U.
    Dynamic,
}

impl CavityBoundary {
    pub const ALL: [CavityBoundary; 2] =
        [CavityBoundary::LennardJones, CavityBoundary::NoSlipGhosts];

    /// The name in CSV files.
    pub fn name(self) -> &'static str {
        match self {
            CavityBoundary::LennardJones => "lennard_jones",
            CavityBoundary::NoSlipGhosts => "no_slip_ghosts",
            CavityBoundary::Dynamic => "dynamic",
        }
    }

    /// The treatment of a CSV name.
    pub fn from_name(name: &str) -> Option<Self> {
        [
            CavityBoundary::LennardJones,
            CavityBoundary::NoSlipGhosts,
            CavityBoundary::Dynamic,
        ]
        .into_iter()
        .find(|b| b.name() == name)
    }

    /// In words, for legends.
    pub fn describe(self) -> &'static str {
        match self {
            CavityBoundary::LennardJones => "Lennard-Jones walls (virtual type I)",
            CavityBoundary::NoSlipGhosts => "no-slip ghost layers (type II, Adami)",
            CavityBoundary::Dynamic => "dynamic boundary particles, the lid sliding",
        }
    }

    /// The treatment as the cavity's studies run it: the paper's Lennard-Jones walls (80
    /// particles a wall at n = 40, r0 = dx/2, D = 1e-2 m^2/s^2), or the ghost layers with
    /// Adami's values and a Lennard-Jones guard within dx of the wall line (D = U^2).
    pub fn treatment(self) -> Treatment {
        match self {
            CavityBoundary::LennardJones => Treatment::VirtualTypeI(VirtualTypeI {
                spacing_dx: 0.5,
                lennard_jones: Some(LennardJonesWall {
                    r0_dx: 0.5,
                    strength: Some(1e-2),
                }),
                ..VirtualTypeI::default()
            }),
            CavityBoundary::NoSlipGhosts => Treatment::VirtualTypeII(VirtualTypeII {
                values: treatment::GhostValues::Adami,
                layers: None,
                lennard_jones: Some(LennardJonesWall {
                    r0_dx: 1.0,
                    strength: None,
                }),
                slip: Default::default(),
                continuity: Default::default(),
            }),
            CavityBoundary::Dynamic => Treatment::Dynamic(treatment::Dynamic::default()),
        }
    }
}

/// The shear cavity's scene parameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Cavity {
    /// Fluid particles per side.
    pub n: usize,
    /// Side L, m.
    pub side: f64,
    /// Reynolds number U L / nu; sets the lid speed U.
    pub re: f64,
    /// `virtual_type_i(spacing_dx: 0.5, lennard_jones: Some(...))` (the paper's) or
    /// `virtual_type_ii(values: adami | mirrored, ...)` (no-slip ghosts).
    pub boundary: Treatment,
    /// The fluid; `stiffness: mach(M)` takes U / M, raised where viscosity rules (see
    /// [`Cavity::sound_speed`]); `auto` stepping: symplectic at 0.4 of the bound for the
    /// Lennard-Jones walls, semi-implicit Euler at 0.8 for the ghosts.
    pub fluid: FluidSettings,
    /// Steady state: the kinetic energy changes by less than this fraction per reference time
    /// T = min(L / U, 0.1 L^2 / nu), over two consecutive windows.
    pub steady_tolerance: f64,
    /// Length of a steady-state window, in units of T.
    pub steady_window: f64,
    /// `--sweep`: the Reynolds numbers run with both treatments at `n`.
    #[serde(default = "default_sweep_re")]
    pub sweep_re: Vec<f64>,
    /// `--sweep`: the resolutions of the study at Re = 100 (both treatments).
    #[serde(default = "default_sweep_n")]
    pub sweep_n: Vec<usize>,
}

fn default_sweep_re() -> Vec<f64> {
    vec![0.01, 0.1, 1.0, 10.0, 25.0, 50.0, 100.0]
}

fn default_sweep_n() -> Vec<usize> {
    vec![40, 80, 160]
}

/// h / dx of the kernel the figures interpolate the velocity with, whatever the run's kernel
/// width: the paper's 1.25 dx, so that a wider kernel does not also smooth what it is judged by.
pub const FIGURE_H_DX: f64 = 1.25;

impl Case for Cavity {
    const NAME: &'static str = "cavity";
    const TAG: &'static str = "cavity";
    const ABOUT: &'static str =
        "shear-driven cavity, Lennard-Jones, no-slip ghost or dynamic walls (paper 4.3); vs Ghia et al. 1982";

    fn default_scene() -> Option<&'static str> {
        Some(include_str!("../../cavity.ron"))
    }
    fn validate(&self) -> Result<(), (String, String)> {
        self.check()
    }
    fn build(scene: &Scene<Self>) -> SimResult<Simulation> {
        build(&scene.case, scene.dt, scene.stats_every)
    }
    fn cloud_field(&self) -> CloudField {
        CloudField::Speed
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

impl Cavity {
    /// Values that cannot work; errors name the field.
    pub fn check(&self) -> Result<(), (String, String)> {
        let bad = |f: &str, m: String| Err((f.to_string(), m));
        if !(4..=1000).contains(&self.n) {
            return bad("n", format!("must be between 4 and 1000, got {}", self.n));
        }
        for (f, v) in [
            ("side", self.side),
            ("re", self.re),
            ("steady_tolerance", self.steady_tolerance),
            ("steady_window", self.steady_window),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return bad(f, format!("must be positive, got {v}"));
            }
        }
        self.fluid.check()?;
        if !(self.fluid.nu > 0.0) {
            return bad("fluid.nu", "must be positive: Re = U L / nu".into());
        }
        if self.walls_checked().is_none() {
            return Err((
                "boundary".into(),
                format!(
                    "`{}` cannot serve the cavity: reflection planes, repulsive walls and imposed or \
                     free-slip ghosts do not drag the fluid, so a sliding lid would drive nothing; \
                     it takes virtual_type_i(...) with Lennard-Jones repulsion, \
                     virtual_type_ii(values: adami | mirrored) or dynamic(...)",
                    self.boundary.name()
                ),
            ));
        }
        self.boundary.check()?;
        if self.boundary.wall_continuity() {
            // The cavity's ghosts (NoSlipWallPlugin) have no wall velocity for continuity yet.
            return Err((
                "boundary.virtual_type_ii.continuity".into(),
                "the cavity's ghost walls take `continuity: ghost` only (`wall`: free-form scenes, still water, the dam break)".into(),
            ));
        }
        let support_dx = self.fluid.support_dx;
        if let Some(l) = self.lennard_jones_wall() {
            if l.r0_dx > support_dx {
                return bad(
                    "boundary.lennard_jones.r0_dx",
                    format!(
                        "must lie within the kernel support ({support_dx} dx), got {}",
                        l.r0_dx
                    ),
                );
            }
        }
        if self.fluid.density == DensityModel::Summation
            && self.walls() == CavityBoundary::LennardJones
        {
            return bad(
                "fluid.density",
                "summation density needs a complete kernel support at the walls (ghost layers, \
                 virtual_type_ii); with a single line of wall particles it would be too low there"
                    .into(),
            );
        }
        if self.fluid.density == DensityModel::Cspm {
            return bad(
                "fluid.density",
                "the cavity takes continuity or summation density".into(),
            );
        }
        if let Some(re) = self.sweep_re.iter().find(|r| !(**r > 0.0 && r.is_finite())) {
            return bad("sweep_re", format!("every Re must be positive, got {re}"));
        }
        if let Some(n) = self.sweep_n.iter().find(|n| !(4..=1000).contains(*n)) {
            return bad(
                "sweep_n",
                format!("every n must be between 4 and 1000, got {n}"),
            );
        }
        Ok(())
    }

    pub(crate) fn walls_checked(&self) -> Option<CavityBoundary> {
        match &self.boundary {
            Treatment::VirtualTypeI(t) if t.lennard_jones.is_some() => {
                Some(CavityBoundary::LennardJones)
            }
            Treatment::VirtualTypeII(t)
                if t.values != treatment::GhostValues::Imposed
                    && t.slip == treatment::Slip::NoSlip =>
            {
                Some(CavityBoundary::NoSlipGhosts)
            }
            Treatment::Dynamic(_) => Some(CavityBoundary::Dynamic),
            _ => None,
        }
    }

    /// Which of the two treatments the scene uses.
    pub fn walls(&self) -> CavityBoundary {
        self.walls_checked()
            .expect("checked: Lennard-Jones walls, no-slip ghosts or dynamic walls")
    }

    /// The treatment's Lennard-Jones repulsion, if it has one.
    pub fn lennard_jones_wall(&self) -> Option<LennardJonesWall> {
        match &self.boundary {
            Treatment::VirtualTypeI(t) => t.lennard_jones,
            Treatment::VirtualTypeII(t) => t.lennard_jones,
            _ => None,
        }
    }

    pub fn dx(&self) -> f64 {
        self.side / self.n as f64
    }

    /// Lid speed U = Re nu / L, m/s.
    pub fn lid_speed(&self) -> f64 {
        self.re * self.fluid.nu / self.side
    }

    /// The cavity's reference speed for `stiffness: mach(M)`, c0 = this / M: the largest of U
    /// (density variations of M^2 from the flow); sqrt(nu U / L) (the same from the viscous
    /// stresses, Morris et al. 1997); and nu / (L M), which keeps the acoustic crossing time
    /// L / c0 below M^2 of the viscous time L^2 / nu. The last one rules below Re = 1 / M:
    /// without it, at Re = 1 (c0 = 10 nu / L) the measured vortex centre sat at x = 0.59 L
    /// instead of the Stokes 0.50 L (20 x 20).
    pub fn reference_speed(&self) -> f64 {
        let (u, nu, l) = (self.lid_speed(), self.fluid.nu, self.side);
        let m = match self.fluid.stiffness {
            Stiffness::Mach(m) => m,
            _ => return u,
        };
        u.max((nu * u / l).sqrt()).max(nu / (l * m))
    }

    /// Speed of sound, m/s.
    pub fn sound_speed(&self) -> f64 {
        self.fluid.sound_speed(&self.context(1.0, 1))
    }

    /// Reference time T = min(L / U, 0.1 L^2 / nu), s: the convective time, or at low Re a
    /// tenth of the viscous time L^2 / nu (the slowest viscous mode of the cavity decays in a
    /// few hundredths of L^2 / nu, so the flow is steady after some tenths of it).
    pub fn reference_time(&self) -> f64 {
        (self.side / self.lid_speed()).min(0.1 * self.side * self.side / self.fluid.nu)
    }

    /// h / dx of the run's kernel.
    pub fn h_over_dx(&self) -> f64 {
        self.fluid.support_dx / self.fluid.kernel.support_factor()
    }

    /// The `auto` choices: symplectic at 0.4 of the bound for the Lennard-Jones walls
    /// (semi-implicit Euler lets the continuity density of the particles by the walls drain: at
    /// 40 x 40, Re = 100 a particle by the bottom wall fell to rho/rho0 = 0.47 at step 702; at
    /// 0.6 the 30 x 30 run drained a corner particle's density and diverged at step 1,108);
    /// semi-implicit Euler at 0.8 for the ghosts (the same steady state as symplectic at half
    /// the cost, and 45 % fewer steps than at 0.4 for figures as good at Re = 100).
    fn auto(&self) -> (Integrator, TimeStep) {
        match self.walls() {
            CavityBoundary::LennardJones | CavityBoundary::Dynamic => (
                Integrator::Symplectic,
                TimeStep::Adaptive {
                    cfl: 0.4,
                    dt_max: None,
                },
            ),
            CavityBoundary::NoSlipGhosts => (
                Integrator::SemiImplicitEuler,
                TimeStep::Adaptive {
                    cfl: 0.8,
                    dt_max: None,
                },
            ),
        }
    }

    /// The integrator the run uses.
    pub fn integrator(&self) -> Integrator {
        self.fluid.integrator.resolve(self.auto().0)
    }

    /// The CFL factor of the run's time step.
    pub fn step_cfl(&self) -> f64 {
        match self.fluid.time_step {
            TimeStep::Fixed { cfl } | TimeStep::Adaptive { cfl, .. } => cfl,
            TimeStep::Unchecked => 1.0,
            TimeStep::Auto => match self.auto().1 {
                TimeStep::Fixed { cfl } | TimeStep::Adaptive { cfl, .. } => cfl,
                TimeStep::Unchecked => 1.0,
                TimeStep::Auto => 0.4,
            },
        }
    }

    /// What the fluid settings need to know of the scene. Continuity runs in its own
    /// Density-stage system, as the cavity was validated with.
    pub fn context(&self, dt: f64, stats_every: u64) -> FluidContext {
        let (auto_integrator, auto_time_step) = self.auto();
        FluidContext {
            dx: self.dx(),
            domain: (DVec2::ZERO, DVec2::splat(self.side)),
            height: self.side,
            surface: 0.0,
            flow_speed: self.reference_speed(),
            dt,
            auto_integrator,
            auto_time_step,
            stats_every,
            fused_continuity: false,
        }
    }

    pub fn kernel(&self) -> Kernel {
        self.fluid.kernel(self.dx())
    }

    /// Ghost layers for the no-slip walls: as the treatment gives them, or enough to cover the
    /// support of a fluid particle.
    pub fn layers(&self) -> usize {
        match &self.boundary {
            Treatment::VirtualTypeII(t) => t
                .layers
                .unwrap_or_else(|| (self.fluid.support_dx - 1e-9).ceil() as usize),
            _ => 0,
        }
    }

    pub fn fluid_params(&self) -> FluidParams {
        self.fluid.params(&self.context(1.0, 1), 1.0)
    }

    /// The Lennard-Jones law of the walls: D as the treatment gives it, or U^2 (enough to stop a
    /// particle approaching at U, the potential inside r0/2 being about 340 D, without the kicks
    /// that the paper's fixed D = 1e-2 m^2/s^2 (10^4 U^2 at Re = 1) would give).
    pub fn lennard_jones(&self) -> Option<LennardJones> {
        let u = self.lid_speed();
        self.lennard_jones_wall()
            .map(|l| LennardJones::paper(l.r0_dx * self.dx(), l.strength.unwrap_or(u * u)))
    }
}

/// The scene `base` with one of the two wall treatments as the sweep and the tests run them:
/// the Lennard-Jones walls with continuity density (the paper's) and h = 1.25 dx; the no-slip
/// ghosts with summation density (no Shepard filter) and a wider kernel, h = 1.5 dx (with h / dx
/// fixed SPH's error does not vanish as dx does, the particles' disorder leaves a floor; a wider
/// kernel lowers it: at Re = 100, 1.5 gives 0.011 / 0.007 U at 80 x 80 where 1.25 gives 0.017 /
/// 0.012 U, at about the same cost). A treatment of the kind `base` already has keeps its
/// settings.
pub fn with_treatment(base: &Cavity, boundary: CavityBoundary) -> Cavity {
    let mut p = base.clone();
    let same = base.walls_checked() == Some(boundary);
    if !same {
        p.boundary = boundary.treatment();
    }
    let factor = p.fluid.kernel.support_factor();
    match boundary {
        CavityBoundary::LennardJones => {
            p.fluid.density = DensityModel::Continuity;
            if !same {
                p.fluid.support_dx = 1.25 * factor;
                p.fluid.shepard_every = 30;
            }
        }
        CavityBoundary::NoSlipGhosts => {
            p.fluid.density = DensityModel::Summation;
            p.fluid.shepard_every = 0;
            if !same {
                p.fluid.support_dx = 1.5 * factor;
            }
        }
        CavityBoundary::Dynamic => {
            p.fluid.density = DensityModel::Continuity;
        }
    }
    p
}

/// When the run reached steady state (simulated time, s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteadyAt(pub f64);

/// The largest number of fluid particles seen outside the cavity at once.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Leaks {
    pub now: usize,
    pub max: usize,
}

/// Build the cavity; stats every `stats_every` steps. `dt` is the fixed step, or the largest
/// adaptive one.
pub fn build(p: &Cavity, dt: f64, stats_every: u64) -> SimResult<Simulation> {
    p.check().map_err(|(f, m)| SimError::config(f, m))?;
    let mut sim = Simulation::new();
    let ctx = p.context(dt, stats_every);
    let plugin = p.fluid.plugin(&ctx, 1.0);
    let fluid = plugin.params;
    let (l, dx, u) = (p.side, p.dx(), p.lid_speed());
    let (lo, hi) = ctx.domain;
    let rho0 = p.fluid.rho0;
    for j in 0..p.n {
        for i in 0..p.n {
            let x = DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
            let e = plugin.spawn(&mut sim.world, x, DVec2::ZERO, rho0, rho0 * dx * dx);
            sim.world.insert_one(e, Origin(x)).expect("just spawned");
        }
    }
    let lid = DVec2::new(u, 0.0);
    match &p.boundary {
        Treatment::VirtualTypeI(t) => {
            let seg = |a: DVec2, b: DVec2, v: DVec2| ContourSegment {
                a,
                b,
                temperature: None,
                velocity: Some(v),
            };
            let (c00, c10, c11, c01) = (lo, DVec2::new(l, 0.0), hi, DVec2::new(0.0, l));
            // The side walls first: the corners (spawned once) take their zero velocity, as the
            // ghosts' corners do; a moving corner would drag the fluid into the side wall.
            sim.add_plugin(&VirtualTypeIPlugin {
                segments: vec![
                    seg(c00, c01, DVec2::ZERO),
                    seg(c10, c11, DVec2::ZERO),
                    seg(c00, c10, DVec2::ZERO),
                    seg(c01, c11, lid),
                ],
                spacing: t.spacing_dx * dx,
                volume: t.spacing_dx * dx * dx,
                density: rho0,
                motion: Default::default(),
            })?;
            if let Some(law) = p.lennard_jones() {
                sim.add_plugin(&LennardJonesPlugin { law })?;
            }
        }
        Treatment::VirtualTypeII(t) => {
            sim.add_plugin(&NoSlipWallPlugin {
                lo,
                hi,
                dx,
                layers: p.layers(),
                velocity: [DVec2::ZERO, DVec2::ZERO, lid, DVec2::ZERO],
                fluid,
                repulsion: p.lennard_jones(),
                extrapolation: match t.values {
                    treatment::GhostValues::Mirrored => WallExtrapolation::Mirror,
                    _ => WallExtrapolation::Adami,
                },
            })?;
        }
        Treatment::Dynamic(_) => {
            // The side walls run on 2 dx above the lid, so that their rows fill the top corners
            // behind the lid's (walls of different motions are joined at no corner).
            let top = l + 2.0 * dx;
            let (c00, c10) = (lo, DVec2::new(l, 0.0));
            let fixed = [
                Segment::new(DVec2::new(0.0, top), c00),
                Segment::new(c00, c10),
                Segment::new(c10, DVec2::new(l, top)),
            ];
            let mut segments: Vec<(usize, Segment)> = fixed.into_iter().map(|s| (0, s)).collect();
            segments.push((1, Segment::new(hi, DVec2::new(0.0, l))));
            let motions = [Motion::Fixed, Motion::Slide { velocity: (u, 0.0) }];
            let walls = WallScene {
                dx,
                fluid,
                support_dx: p.fluid.support_dx,
                push_scale: u * u,
            };
            add_walls(&mut sim, &p.boundary, &segments, &motions, &walls)?;
        }
        _ => unreachable!("checked: Lennard-Jones walls, no-slip ghosts or dynamic walls"),
    }
    // Renormalising a summation density would only smooth it: the filter goes with continuity
    // (the settings refuse it otherwise).
    p.fluid.add_to(&mut sim, &plugin, &ctx)?;
    let side = p.side;
    sim.add_system(
        Stage::Diagnostics,
        OutsideCount::new(
            ("leaked", "leaked_max"),
            Box::new(move |x| x.x >= 0.0 && x.x <= side && x.y >= 0.0 && x.y <= side),
        ),
    );
    sim.add_system(
        Stage::Diagnostics,
        CavityStats {
            params: p.clone(),
            every: stats_every.max(1),
            history: VecDeque::new(),
        },
    );
    Ok(sim)
}

/// Kinetic energy per unit depth (J/m) and the largest speed (m/s) of the fluid.
pub fn kinetic_energy(world: &World) -> (f64, f64) {
    let mut e = 0.0;
    let mut vmax = 0.0f64;
    for (v, m, _) in world.query::<(&Velocity, &Mass, &Fluid)>().iter() {
        let s2 = v.0.length_squared();
        e += 0.5 * m.0 * s2;
        vmax = vmax.max(s2.sqrt());
    }
    (e, vmax)
}

/// Diagnostics: the leak counter every step; kinetic energy, max speed and the figures on
/// logged steps; the steady-state stop.
pub struct CavityStats {
    params: Cavity,
    every: u64,
    /// The logged steps of the last two steady-state windows (and the one just before them).
    history: VecDeque<Sample>,
}

/// What the steady-state test keeps of a logged step.
struct Sample {
    time: f64,
    kinetic_energy: f64,
    /// None for a step before a resumed run's start (its fields are not in the log).
    figures: Option<CavityFigures>,
}

impl CavityStats {
    /// The leaks as the scene's [`OutsideCount`] counted them this step, for the report.
    fn leaks(&self, res: &mut Resources) {
        let s = res.expect::<Stats>();
        let read = |k| s.get(k).map_or(0, |v| v as usize);
        let (now, max) = (read("leaked"), read("leaked_max"));
        *res.get_or_default::<Leaks>() = Leaks { now, max };
    }

    fn figures(&mut self, world: &World, res: &mut Resources) {
        let (e, vmax) = kinetic_energy(world);
        let f = figures(&self.params, world);
        let s = res.expect_mut::<Stats>();
        s.set("kinetic_energy", e);
        s.set("max_speed_over_u", vmax / self.params.lid_speed());
        s.set("vortex_x", f.vortex.x);
        s.set("vortex_y", f.vortex.y);
        s.set("psi_min", f.psi_min);
        // Against Ghia's Re = 100 points (meaningful at Re = 100 only).
        s.set("ghia_u_max_dev", f.errors.u_max);
        s.set("ghia_v_max_dev", f.errors.v_max);
        self.history.push_back(Sample {
            time: res.expect::<Clock>().time,
            kinetic_energy: e,
            figures: Some(f),
        });
    }

    /// Inserts the mean of the figures of the logged steps from `first` on (see [`WindowMean`]).
    fn window_mean(&self, first: usize, res: &mut Resources) {
        // After a resume, the window's steps before the restart have no fields: the mean is
        // then that of the steps since (WindowMean says which).
        let with_fields = || self.history.range(first..).filter(|s| s.figures.is_some());
        let in_window: Vec<CavityFigures> =
            with_fields().filter_map(|s| s.figures.clone()).collect();
        if let (Some(mean), Some(a), Some(b)) = (
            CavityFigures::mean(&in_window),
            with_fields().next(),
            self.history.back(),
        ) {
            res.insert(WindowMean {
                figures: mean,
                samples: in_window.len(),
                from: a.time,
                to: b.time,
            });
        }
    }

    /// The steady-state test on the logged step just added, over the two windows that end
    /// at it (sliding, so that the run stops at the first logged step where both are calm,
    /// not at the next multiple of the window).
    fn steady_test(&mut self, res: &mut Resources) {
        let t_ref = self.params.reference_time();
        let window = self.params.steady_window * t_ref;
        let now = self.history.back().expect("just logged").time;
        // Keep the latest sample at or before now - 2 windows, and all after it.
        while self.history.len() > 1 && self.history[1].time <= now - 2.0 * window {
            self.history.pop_front();
        }
        // The latest logged step at or before t (each window is then at least `window` long).
        let at = |t: f64| self.history.iter().rposition(|s| s.time <= t);
        let (Some(i1), Some(i0)) = (at(now - window), at(now - 2.0 * window)) else {
            return;
        };
        // Relative change of the kinetic energy per reference time over a window.
        let rate = |a: &Sample, b: &Sample| {
            if b.kinetic_energy > 0.0 {
                (b.kinetic_energy - a.kinetic_energy).abs() / b.kinetic_energy * t_ref
                    / (b.time - a.time)
            } else {
                f64::INFINITY
            }
        };
        let last = self.history.back().expect("just logged");
        let (s0, s1) = (&self.history[i0], &self.history[i1]);
        let (r0, r1) = (rate(s0, s1), rate(s1, last));
        res.expect_mut::<Stats>().set("energy_change_per_t", r1);
        let tol = self.params.steady_tolerance;
        if r0 < tol && r1 < tol {
            self.window_mean(i1, res);
            res.insert(SteadyAt(now));
            res.expect_mut::<Control>().stop = Some(format!(
                "steady state at t = {:.4} s ({:.2} T): kinetic energy changed by less than {} per T = {:.3e} s over each of the two windows of {} T before it",
                now,
                now / t_ref,
                tol,
                t_ref,
                self.params.steady_window
            ));
        }
    }
}

impl System for CavityStats {
    fn name(&self) -> &str {
        "cavity_figures"
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        // A resumed run: the steady-state test's kinetic energies so far, as the uninterrupted
        // run logged them (it then stops at the same step).
        if let Some(logged) = res.get::<LoggedStats>() {
            let energies = logged.series("kinetic_energy");
            for (step, time, kinetic_energy) in energies {
                if step.is_multiple_of(self.every) {
                    self.history.push_back(Sample {
                        time,
                        kinetic_energy,
                        figures: None,
                    });
                }
            }
        }
        self.leaks(res);
        self.figures(world, res);
        Ok(())
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.leaks(res);
        let clock = *res.expect::<Clock>();
        if clock.step.is_multiple_of(self.every) {
            self.figures(world, res);
            if !res.contains::<SteadyAt>() {
                self.steady_test(res);
            }
        }
        Ok(())
    }
    fn needs_scene_at(&self, clock: &Clock) -> bool {
        clock.step.is_multiple_of(self.every)
    }
    fn finish(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.leaks(res);
        // A run that stopped short of steady state is judged by its last complete window too
        // (the mean is taken here, once, not at every logged step).
        if !res.contains::<SteadyAt>() {
            if let Some(now) = self.history.back().map(|s| s.time) {
                let window = self.params.steady_window * self.params.reference_time();
                if let Some(first) = self.history.iter().rposition(|s| s.time <= now - window) {
                    self.window_mean(first, res);
                }
            }
        }
        self.figures(world, res);
        // What the report reads that no frame holds: the steady state, the leaks, the window
        // mean of the fields, the smallest step bound.
        let steady = res.get::<SteadyAt>().map(|s| s.0);
        let leaks = res.get::<Leaks>().copied().unwrap_or_default();
        let mean = res.get::<WindowMean>().cloned();
        crate::report::record_step_bound(res);
        let r = res.get_or_default::<Results>();
        if let Some(t) = steady {
            r.set("steady_at", &t);
        }
        r.set("leaked_now", &leaks.now);
        r.set("leaked_max", &leaks.max);
        if let Some(m) = mean {
            r.set("window_mean", &m);
        }
        Ok(())
    }
}

// ---- Post-processing: the velocity field on a grid, stream function, profiles ----

/// The fluid's velocity, interpolated at any point by first-order moving least squares (exact
/// for a linear field, also where the support is cut by a wall), from the fluid particles only,
/// so that both wall treatments are measured the same way.
pub struct VelocityField {
    x: Vec<DVec2>,
    v: Vec<DVec2>,
    vol: Vec<f64>,
    grid: CellGrid,
    kernel: Kernel,
}

impl VelocityField {
    pub fn new(p: &Cavity, world: &World) -> Self {
        let (mut x, mut v, mut vol) = (Vec::new(), Vec::new(), Vec::new());
        for (xp, vp, m, r, _) in world
            .query::<(&Position, &Velocity, &Mass, &Density, &Fluid)>()
            .iter()
        {
            x.push(xp.0);
            v.push(vp.0);
            vol.push(m.0 / r.0);
        }
        // One interpolation kernel for both treatments, h = h_dx dx (the paper's 1.25 dx), so
        // that a run's wider kernel (the ghosts' 1.5 dx) does not also smooth what it is judged by.
        let kernel = Kernel::new(p.fluid.kernel, FIGURE_H_DX * p.dx());
        let grid = CellGrid::build(&x, kernel.support());
        VelocityField {
            x,
            v,
            vol,
            grid,
            kernel,
        }
    }

    /// The velocity at `at` (m/s); zero where no particle is within the support.
    pub fn at(&self, at: DVec2) -> DVec2 {
        let r2max = self.kernel.support() * self.kernel.support();
        let mut m = [[0.0f64; 3]; 3];
        let mut rhs = [DVec2::ZERO; 3];
        let mut terms: Vec<(u32, f64, DVec2)> = Vec::with_capacity(64);
        self.grid.for_each_candidate(at, |j| {
            let d = self.x[j as usize] - at;
            let r2 = d.length_squared();
            if r2 < r2max {
                terms.push((j, self.kernel.w(r2.sqrt()) * self.vol[j as usize], d));
            }
        });
        // Sum in index order: the result must not depend on the grid's cell order.
        terms.sort_unstable_by_key(|t| t.0);
        let mut sw = 0.0;
        let mut sv = DVec2::ZERO;
        for &(j, w, d) in &terms {
            let e = [1.0, d.x, d.y];
            for r in 0..3 {
                for c in 0..3 {
                    m[r][c] += w * e[r] * e[c];
                }
                rhs[r] += self.v[j as usize] * (w * e[r]);
            }
            sw += w;
            sv += self.v[j as usize] * w;
        }
        // The value of the linear fit at the point (the first component of M^-1 rhs), unless M
        // is (nearly) singular.
        match Inverse3::new(&m, 1e-8).map(|i| i.first_component(&rhs)) {
            Some(v) => v,
            None if sw > 0.0 => sv / sw,
            None => DVec2::ZERO,
        }
    }
}

/// The stream function on an m x m grid of nodes over [0, L]^2 (spacing L / (m - 1)), from the
/// interpolated velocity: psi = 0 on the bottom wall and psi(x, y) = integral of u dy from 0
/// (trapezoids), with u = 0 on the bottom and U on the lid. Normalised: psi / (U L).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StreamFunction {
    pub m: usize,
    /// `psi[j][i]` at (i, j) / (m - 1) in units of L.
    pub psi: Vec<Vec<f64>>,
    /// Velocity / U at the nodes, `[j][i]` (for averaging; not logged: the figures need psi).
    #[serde(skip)]
    pub vel: Vec<Vec<DVec2>>,
}

impl StreamFunction {
    pub fn new(p: &Cavity, field: &VelocityField, m: usize) -> Self {
        let (l, u) = (p.side, p.lid_speed());
        let h = 1.0 / (m - 1) as f64;
        let mut vel = vec![vec![DVec2::ZERO; m]; m];
        for (j, row) in vel.iter_mut().enumerate() {
            for (i, v) in row.iter_mut().enumerate() {
                *v = if j == 0 || i == 0 || i == m - 1 {
                    DVec2::ZERO
                } else if j == m - 1 {
                    DVec2::X
                } else {
                    field.at(DVec2::new(i as f64 * h * l, j as f64 * h * l)) / u
                };
            }
        }
        let mut psi = vec![vec![0.0; m]; m];
        for j in 1..m {
            for i in 0..m {
                psi[j][i] = psi[j - 1][i] + 0.5 * h * (vel[j - 1][i].x + vel[j][i].x);
            }
        }
        StreamFunction { m, psi, vel }
    }

    /// The primary vortex: the minimum of psi over the interior nodes, refined by a parabola
    /// through the node and its two neighbours along each axis. ((x, y) / L, psi / (U L)).
    pub fn vortex_centre(&self) -> (DVec2, f64) {
        let m = self.m;
        let (mut bi, mut bj, mut best) = (1, 1, f64::INFINITY);
        for j in 1..m - 1 {
            for i in 1..m - 1 {
                if self.psi[j][i] < best {
                    best = self.psi[j][i];
                    bi = i;
                    bj = j;
                }
            }
        }
        let h = 1.0 / (m - 1) as f64;
        let vertex = |a: f64, b: f64, c: f64| {
            let den = a - 2.0 * b + c;
            if den > 0.0 {
                (0.5 * (a - c) / den).clamp(-0.5, 0.5)
            } else {
                0.0
            }
        };
        let psi = &self.psi;
        let dx = vertex(psi[bj][bi - 1], psi[bj][bi], psi[bj][bi + 1]);
        let dy = vertex(psi[bj - 1][bi], psi[bj][bi], psi[bj + 1][bi]);
        (DVec2::new((bi as f64 + dx) * h, (bj as f64 + dy) * h), best)
    }
}

/// Reference data of Ghia, Ghia & Shin (1982) at Re = 100, read from the CSV files beside this
/// crate (`reference/`, with their sources): (coordinate, velocity / U) rows.
pub fn ghia_u() -> Vec<(f64, f64)> {
    parse_two_columns(include_str!("../../reference/ghia_re100_u.csv"))
}

pub fn ghia_v() -> Vec<(f64, f64)> {
    parse_two_columns(include_str!("../../reference/ghia_re100_v.csv"))
}

/// Ghia's primary vortex centre at Re = 100, (x, y) / L.
pub fn ghia_vortex() -> DVec2 {
    let text = include_str!("../../reference/ghia_vortex_centres.csv");
    let row = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .nth(1)
        .expect("a data row");
    let v: Vec<f64> = row.split(',').map(|s| s.trim().parse().unwrap()).collect();
    DVec2::new(v[1], v[2])
}

/// The Stokes-flow (Re -> 0) primary vortex centre, (x, y) / L: Burggraf (1966), as quoted in
/// the project's reference notes ("at about (0.500, 0.765)").
pub const STOKES_VORTEX: DVec2 = DVec2::new(0.500, 0.765);

fn parse_two_columns(text: &str) -> Vec<(f64, f64)> {
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let mut it = l.split(',').map(|s| s.trim().parse::<f64>().unwrap());
            (it.next().unwrap(), it.next().unwrap())
        })
        .collect()
}

/// Deviation of the SPH centreline profiles from Ghia's interior points (the walls' two points
/// are boundary values, left out), in units of U.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ProfileErrors {
    pub u_max: f64,
    pub u_rms: f64,
    pub v_max: f64,
    pub v_rms: f64,
}

/// Everything one finished cavity run is judged by.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CavityFigures {
    /// Primary vortex centre / L.
    pub vortex: DVec2,
    /// psi at the vortex centre / (U L).
    pub psi_min: f64,
    /// u / U at Ghia's y points on x = L/2, v / U at Ghia's x points on y = L/2.
    pub u_at_ghia: Vec<(f64, f64)>,
    pub v_at_ghia: Vec<(f64, f64)>,
    pub errors: ProfileErrors,
    /// Dense profiles for plots: (y / L, u / U) and (x / L, v / U).
    pub u_profile: Vec<(f64, f64)>,
    pub v_profile: Vec<(f64, f64)>,
    pub stream: StreamFunction,
}

/// Nodes of the stream-function grid per side (spacing L / 100: the vortex centre is then
/// resolved well below Ghia's own 1/128 grid once refined by the parabola fit).
pub const STREAM_NODES: usize = 101;

pub fn figures(p: &Cavity, world: &World) -> CavityFigures {
    let field = VelocityField::new(p, world);
    let (l, u) = (p.side, p.lid_speed());
    let at = |x: f64, y: f64| field.at(DVec2::new(x * l, y * l)) / u;
    let u_at_ghia: Vec<(f64, f64)> = ghia_u().iter().map(|&(y, _)| (y, at(0.5, y).x)).collect();
    let v_at_ghia: Vec<(f64, f64)> = ghia_v().iter().map(|&(x, _)| (x, at(x, 0.5).y)).collect();
    let dense = 101;
    let s = |k: usize| k as f64 / (dense - 1) as f64;
    let u_profile = (0..dense)
        .map(|k| {
            let y = s(k);
            let v = if k == 0 {
                0.0
            } else if k == dense - 1 {
                1.0
            } else {
                at(0.5, y).x
            };
            (y, v)
        })
        .collect();
    let v_profile = (0..dense)
        .map(|k| {
            let x = s(k);
            let v = if k == 0 || k == dense - 1 {
                0.0
            } else {
                at(x, 0.5).y
            };
            (x, v)
        })
        .collect();
    let stream = StreamFunction::new(p, &field, STREAM_NODES);
    CavityFigures::from_fields(u_at_ghia, v_at_ghia, u_profile, v_profile, stream)
}

impl CavityFigures {
    /// The vortex centre and the deviations from Ghia's points, from the fields.
    fn from_fields(
        u_at_ghia: Vec<(f64, f64)>,
        v_at_ghia: Vec<(f64, f64)>,
        u_profile: Vec<(f64, f64)>,
        v_profile: Vec<(f64, f64)>,
        stream: StreamFunction,
    ) -> Self {
        let dev = |sph: &[(f64, f64)], refr: &[(f64, f64)]| {
            let d: Vec<f64> = sph
                .iter()
                .zip(refr)
                .filter(|(_, r)| r.0 > 0.0 && r.0 < 1.0)
                .map(|(s, r)| (s.1 - r.1).abs())
                .collect();
            let max = d.iter().fold(0.0f64, |a, &b| a.max(b));
            let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len().max(1) as f64).sqrt();
            (max, rms)
        };
        let (u_max, u_rms) = dev(&u_at_ghia, &ghia_u());
        let (v_max, v_rms) = dev(&v_at_ghia, &ghia_v());
        let (vortex, psi_min) = stream.vortex_centre();
        CavityFigures {
            vortex,
            psi_min,
            u_at_ghia,
            v_at_ghia,
            errors: ProfileErrors {
                u_max,
                u_rms,
                v_max,
                v_rms,
            },
            u_profile,
            v_profile,
            stream,
        }
    }

    /// The figures of the time-averaged fields of `all` (velocities, profiles and stream
    /// function averaged node by node; the vortex centre and deviations recomputed from them).
    pub fn mean(all: &[CavityFigures]) -> Option<CavityFigures> {
        let first = all.first()?;
        let k = 1.0 / all.len() as f64;
        let avg = |get: fn(&CavityFigures) -> &Vec<(f64, f64)>| -> Vec<(f64, f64)> {
            (0..get(first).len())
                .map(|i| {
                    (
                        get(first)[i].0,
                        k * all.iter().map(|f| get(f)[i].1).sum::<f64>(),
                    )
                })
                .collect()
        };
        let m = first.stream.m;
        let mut stream = first.stream.clone();
        for j in 0..m {
            for i in 0..m {
                stream.psi[j][i] = k * all.iter().map(|f| f.stream.psi[j][i]).sum::<f64>();
                stream.vel[j][i] = k * all.iter().map(|f| f.stream.vel[j][i]).sum::<DVec2>();
            }
        }
        Some(CavityFigures::from_fields(
            avg(|f| &f.u_at_ghia),
            avg(|f| &f.v_at_ghia),
            avg(|f| &f.u_profile),
            avg(|f| &f.v_profile),
            stream,
        ))
    }
}

/// The figures averaged over the last complete steady-state window (the fields of the logged
/// steps in it): WCSPH velocities carry acoustic and particle noise of a few per cent of U, and
/// the instantaneous vortex centre wanders by about 0.01 L with it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct WindowMean {
    pub figures: CavityFigures,
    /// Logged steps averaged.
    pub samples: usize,
    /// The window, s.
    pub from: f64,
    pub to: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_data_reads() {
        assert_eq!(ghia_u().len(), 17);
        assert_eq!(ghia_v().len(), 17);
        assert_eq!(ghia_u()[16], (1.0, 1.0));
        assert_eq!(ghia_vortex(), DVec2::new(0.6172, 0.7344));
    }

    #[test]
    fn sound_speed_and_reference_time_follow_re() {
        let (scene, _) = crate::Registry::builtin().load("cavity", &[]).unwrap();
        let mut p = scene
            .as_any()
            .downcast_ref::<Scene<Cavity>>()
            .expect("cavity")
            .case
            .clone();
        p.re = 100.0;
        assert!((p.lid_speed() - 0.1).abs() < 1e-15);
        let mach = 0.1;
        assert_eq!(p.fluid.stiffness, Stiffness::Mach(mach));
        assert!((p.sound_speed() - 0.1 / mach).abs() < 1e-12);
        assert!((p.reference_time() - 0.01).abs() < 1e-15);
        p.re = 0.01;
        // c0 = nu / (L mach^2): L / c0 is mach^2 of the viscous time.
        let c0 = p.sound_speed();
        let expect = p.fluid.nu / (p.side * mach * mach);
        assert!((c0 - expect).abs() < 1e-12 * expect);
        assert!(c0 > (p.fluid.nu * p.lid_speed() / p.side).sqrt() / mach);
        assert!((p.reference_time() - 0.1).abs() < 1e-12);
    }
}
