//! Virtual particles of type II for fluids: fixed layers on the lattice outside a rectangular
//! contour, with properties either imposed (the paper's) or mirrored from the fluid.
//!
//! - `Imposed`: values set once, at spawn: zero modified pressure, or the hydrostatic pressure
//!   rho0 g (H - y) under a free surface at H; zero velocity.
//! - `Mirrored` (fixed ghosts, after Marrone et al. 2011): each step the fluid's pressure, velocity
//!   and density are interpolated (Shepard) at the ghost's mirror image inside the domain. Across a
//!   wall the pressure is continued hydrostatically, P_g = P_i + rho_i g . (x_g - x_i), and the
//!   velocity is reversed (no slip); across a free surface the pressure is reversed (P = 0 at the
//!   surface) and the velocity kept.

use crate::background_pressure::BackgroundPressure;
use crate::boundary::ghost_lattice::GhostLattice;
use crate::boundary::mls::mls_weights;
use crate::boundary::moving_ghosts::MovingImage;
use crate::fluid::continuity::WallVelocity;
use crate::fluid::{FluidParams, PressureModel};
use crate::neighbours::{NeighbourPlugin, NeighbourState};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sph_engine::prelude::*;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GhostValues {
    Imposed,
    Mirrored,
}

/// The velocity a mirrored ghost enters the continuity equation with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GhostContinuity {
    /// Its own: the fluid's mirrored, as its viscous sums see it.
    #[default]
    Ghost,
    /// Its wall's ([`WallVelocity`], Adami et al. 2012): zero, or the wall's motion at the
    /// ghost. Needs the continuity rates computed apart from the momentum pass.
    Wall,
}

impl GhostContinuity {
    /// The component a ghost carries for it, if any; registers it for the logs.
    pub(crate) fn component(self, sim: &mut Simulation) -> Option<WallVelocity> {
        (self == GhostContinuity::Wall).then(|| {
            sim.registry_mut().register::<WallVelocity>();
            WallVelocity(DVec2::ZERO)
        })
    }
}

/// What lies beyond one side of the rectangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// A solid wall (no slip).
    Wall,
    /// An open free surface (P = 0 on it).
    FreeSurface,
    /// No ghost layers on this side.
    Open,
}

/// How a ghost takes its values from its image: P_g = pressure_sign P_i + hydrostatic rho_i
/// g . (x_g - x_i), v_g = velocity_sign v_i.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GhostMirror {
    pub image: DVec2,
    pub pressure_sign: f64,
    pub hydrostatic: f64,
    pub velocity_sign: f64,
}

impl Logged for GhostMirror {
    const NAME: &'static str = "ghost_mirror";
    const FIELDS: &'static [&'static str] = &[
        "ghost_mirror.image.x",
        "ghost_mirror.image.y",
        "ghost_mirror.pressure_sign",
        "ghost_mirror.hydrostatic",
        "ghost_mirror.velocity_sign",
    ];
    fn write(&self, out: &mut Vec<f64>) {
        out.extend([
            self.image.x,
            self.image.y,
            self.pressure_sign,
            self.hydrostatic,
            self.velocity_sign,
        ]);
    }
    fn read(v: &[f64]) -> Self {
        GhostMirror {
            image: DVec2::new(v[0], v[1]),
            pressure_sign: v[2],
            hydrostatic: v[3],
            velocity_sign: v[4],
        }
    }
}

pub struct VirtualTypeIIPlugin {
    pub lo: DVec2,
    pub hi: DVec2,
    pub dx: f64,
    pub layers: usize,
    /// Bottom, right, top, left.
    pub sides: [Side; 4],
    pub values: GhostValues,
    /// For mirrored values (imposed ghosts are at the wall's velocity already).
    pub continuity: GhostContinuity,
    pub fluid: FluidParams,
}

impl VirtualTypeIIPlugin {
    /// The lattice the ghosts are placed on.
    pub fn lattice(&self) -> GhostLattice {
        GhostLattice {
            lo: self.lo,
            hi: self.hi,
            dx: self.dx,
            layers: self.layers,
        }
    }

    /// Ghost positions and their mirror rules (none beyond the sides marked `Open`).
    pub fn ghosts(&self) -> Vec<(DVec2, GhostMirror)> {
        let lattice = self.lattice();
        let mut out = Vec::new();
        'ghosts: for g in lattice.ghosts() {
            let mut rule = GhostMirror {
                image: lattice.image(&g),
                pressure_sign: 1.0,
                hydrostatic: 1.0,
                velocity_sign: 1.0,
            };
            for side in g.sides() {
                match self.sides[side as usize] {
                    Side::Wall => rule.velocity_sign *= -1.0,
                    Side::FreeSurface => {
                        rule.pressure_sign *= -1.0;
                        rule.hydrostatic = 0.0;
                    }
                    Side::Open => continue 'ghosts,
                }
            }
            out.push((g.position, rule));
        }
        out
    }

    /// Imposed values at `p`: (pressure, density).
    fn imposed(&self, p: DVec2) -> (f64, f64) {
        imposed_values(&self.fluid, p)
    }
}

/// The imposed values of a ghost at `p`: (pressure, density): zero modified pressure on the
/// hydrostatic density, or the absolute hydrostatic pressure rho0 g (H - y) under the free
/// surface at H (`f.surface`) and its density.
pub(crate) fn imposed_values(f: &FluidParams, p: DVec2) -> (f64, f64) {
    match f.pressure {
        PressureModel::Modified => (0.0, f.hydrostatic_density(p.y)),
        PressureModel::Absolute => {
            let pr = f.rho0 * f.gravity.length() * (f.surface - p.y).max(0.0);
            (pr, f.density_for(pr))
        }
    }
}

/// Present once the mirroring systems are installed: every ghost with a [`GhostMirror`] is
/// mirrored by them, whichever plugin spawned it, so a second plugin must not add them again.
struct MirrorGhostsInstalled;

/// Registers [`GhostMirror`] and adds the two mirroring passes, once per simulation.
pub(crate) fn install_mirror_ghosts(sim: &mut Simulation) {
    sim.registry_mut().register::<GhostMirror>();
    if sim.resources.get::<MirrorGhostsInstalled>().is_some() {
        return;
    }
    sim.resources.insert(MirrorGhostsInstalled);
    sim.add_system(
        Stage::BoundaryPre,
        MirrorGhosts {
            pressure_pass: false,
        },
    );
    sim.add_system(
        Stage::State,
        MirrorGhosts {
            pressure_pass: true,
        },
    );
}

/// The unit normal of the wall a free-slip ghost mirrors across (towards the fluid): its
/// velocity is the image's with the normal component reversed, v_g = v_i - 2 (v_i . n) n
/// (after `velocity_sign`, which such ghosts keep at 1). Ghosts without it take
/// `velocity_sign` v_i.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GhostNormal(pub DVec2);
sph_engine::logged_vec2!(GhostNormal, "ghost_normal");

impl GhostValues {
    /// What ghosts of these values need: mirrored ghosts interpolate the fluid at their images
    /// each pass, through the neighbour lists, with the fluid's parameters.
    pub fn requirements(self) -> Vec<Requirement> {
        match self {
            GhostValues::Imposed => Vec::new(),
            GhostValues::Mirrored => vec![
                Requirement::Plugin(NeighbourPlugin::NAME),
                Requirement::resource::<FluidParams>(
                    "the fluid's parameters (`FluidParams`, from the fluid plugin)",
                ),
            ],
        }
    }
}

impl Plugin for VirtualTypeIIPlugin {
    fn name(&self) -> &str {
        "virtual_type_ii"
    }
    fn requires(&self) -> Vec<Requirement> {
        self.values.requirements()
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        self.lattice().check("type II layers")?;
        let mirrored = self.values == GhostValues::Mirrored;
        if mirrored {
            sim.registry_mut().register::<GhostMirror>();
        }
        let wall_velocity = self.continuity.component(sim).filter(|_| mirrored);
        let walls = self.sides.map(|s| s == Side::Wall);
        crate::boundary::walls::show_walls(
            sim,
            "walls",
            &crate::boundary::walls::rect_walls(self.lo, self.hi, walls),
        );
        for (p, rule) in self.ghosts() {
            let (pr, rho) = self.imposed(p);
            let mut b = hecs::EntityBuilder::new();
            b.add(VirtualTypeII)
                .add(Position(p))
                .add(Velocity(DVec2::ZERO))
                .add(Mass(rho * self.dx * self.dx))
                .add(Density(rho))
                .add(Pressure(pr));
            if mirrored {
                b.add(rule);
            }
            if let Some(w) = wall_velocity {
                b.add(w);
            }
            sim.world.spawn(b.build());
        }
        if mirrored {
            install_mirror_ghosts(sim);
        }
        Ok(())
    }
}

/// Shepard interpolation weights of the fluid around each ghost's image, for this pass.
struct GhostImages {
    version: u64,
    ghosts: Vec<ImageOf>,
    /// (fluid frame index, interpolation weight, x_b - x_image)
    terms: Vec<(usize, f64, DVec2)>,
}

/// One ghost's part of [`GhostImages`].
struct ImageOf {
    /// The ghost's frame index.
    g: usize,
    rule: GhostMirror,
    /// Its wall's normal, for a free-slip ghost.
    normal: Option<DVec2>,
    /// Its wall's motion, for a ghost of a moving wall.
    moving: Option<MovingImage>,
    /// Its weights' range in `terms`.
    range: std::ops::Range<usize>,
}

/// Sets ghost velocities (BoundaryPre, before continuity) or pressures and densities (State,
/// after the equation of state) from their images.
pub struct MirrorGhosts {
    pub(crate) pressure_pass: bool,
}

fn build_images(world: &World, ns: &NeighbourState, kernel: &Kernel) -> GhostImages {
    let frame = &ns.frame;
    let rules = frame.gather(
        world,
        GhostMirror {
            image: DVec2::NAN,
            pressure_sign: 0.0,
            hydrostatic: 0.0,
            velocity_sign: 0.0,
        },
    );
    let is_ghost = frame.mask::<GhostMirror>(world);
    let has_normal = frame.mask::<GhostNormal>(world);
    let normals = frame.gather(world, GhostNormal(DVec2::ZERO));
    let is_moving = frame.mask::<MovingImage>(world);
    let moving = frame.gather(world, MovingImage::default());
    let fluid = crate::open_boundary::fluid_values(frame, world);
    let mass = frame.gather(world, Mass(0.0));
    let rho = frame.gather(world, Density(1.0));
    // Each ghost's fit on its own (in parallel: the fits are independent, and each one's
    // arithmetic is the same on any thread), then laid end to end in frame order.
    let at: Vec<usize> = (0..frame.len()).filter(|&i| is_ghost[i]).collect();
    let fits: Vec<Vec<(usize, f64, DVec2)>> = at
        .par_iter()
        .with_min_len(64)
        .map(|&g| {
            let mut t = Vec::new();
            mls_weights(ns, kernel, rules[g].image, (&fluid, &mass, &rho), &mut t);
            t
        })
        .collect();
    let mut ghosts = Vec::with_capacity(at.len());
    let mut terms = Vec::with_capacity(fits.iter().map(Vec::len).sum());
    for (&g, fit) in at.iter().zip(fits) {
        let start = terms.len();
        terms.extend(fit);
        ghosts.push(ImageOf {
            g,
            rule: rules[g],
            normal: has_normal[g].then_some(normals[g].0),
            moving: is_moving[g].then_some(moving[g]),
            range: start..terms.len(),
        });
    }
    GhostImages {
        version: ns.version,
        ghosts,
        terms,
    }
}

impl System for MirrorGhosts {
    fn name(&self) -> &str {
        if self.pressure_pass {
            "mirror_ghost_pressures"
        } else {
            "mirror_ghost_velocities"
        }
    }
    /// The fit about each ghost's image.
    fn neighbourhood(&self, world: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Sums {
            beyond: crate::reach::farthest::<GhostMirror>(world, |_, m| m.image),
        }
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.run(world, res)
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let ns = res.expect::<NeighbourState>();
        let kernel = *res.expect::<Kernel>();
        let f = *res.expect::<FluidParams>();
        let fresh = res
            .get::<GhostImages>()
            .is_some_and(|g| g.version == ns.version);
        if !fresh {
            let images = build_images(world, ns, &kernel);
            res.insert(images);
        }
        let ns = res.expect::<NeighbourState>();
        let img = res.expect::<GhostImages>();
        let frame = &ns.frame;
        if !self.pressure_pass {
            let mut v = frame.gather(world, Velocity(DVec2::ZERO));
            for im in &img.ghosts {
                let vi: DVec2 = img.terms[im.range.clone()]
                    .iter()
                    .map(|&(j, w, _)| v[j].0 * w)
                    .sum();
                let sign = im.rule.velocity_sign;
                v[im.g] = Velocity(match (&im.moving, im.normal) {
                    (Some(m), n) => m.ghost_velocity(vi, sign, n),
                    (None, Some(n)) => vi * sign - 2.0 * (vi * sign).dot(n) * n,
                    (None, None) => vi * sign,
                });
            }
            frame.scatter(world, &v);
            // A moving wall's ghosts that enter continuity with their wall's velocity.
            let wall = frame.mask::<WallVelocity>(world);
            if img
                .ghosts
                .iter()
                .any(|im| im.moving.is_some() && wall[im.g])
            {
                let mut w = frame.gather(world, WallVelocity(DVec2::ZERO));
                for im in &img.ghosts {
                    if let (Some(m), true) = (&im.moving, wall[im.g]) {
                        w[im.g] = WallVelocity(m.ghost_velocity);
                    }
                }
                frame.scatter(world, &w);
            }
        } else {
            // The fluid's pressure from its density, as the equation of state gives it: the
            // ghosts do not depend on whether that system has run yet in this pass.
            let mut rho = frame.gather(world, Density(f.rho0));
            let fit_p: Vec<f64> = (0..frame.len())
                .map(|i| f.pressure_of(rho[i].0, frame.positions[i].y))
                .collect();
            // Only the ghosts are written: the others keep what their own systems set (an
            // open boundary's buffer, its background pressure included).
            let mut p = frame.gather(world, Pressure(0.0));
            let background = res.get::<BackgroundPressure>().map_or(0.0, |b| b.0);
            for im in &img.ghosts {
                let (g, rule) = (&im.g, &im.rule);
                let terms = &img.terms[im.range.clone()];
                let (pi, ri) = if terms.is_empty() {
                    (0.0, f.rho0)
                } else {
                    terms.iter().fold((0.0, 0.0), |(sp, sr), &(j, w, _)| {
                        (sp + w * fit_p[j], sr + w * rho[j].0)
                    })
                };
                let hydro = if f.pressure == PressureModel::Absolute {
                    rule.hydrostatic
                } else {
                    0.0
                };
                // Next to an accelerating wall the fluid's pressure gradient is rho (g - a_w).
                let a_w = im.moving.map_or(DVec2::ZERO, |m| m.acceleration);
                let pg = rule.pressure_sign * pi
                    + hydro * ri * (f.gravity - a_w).dot(frame.positions[*g] - rule.image);
                p[*g] = Pressure(pg + background);
                rho[*g] = Density(match f.pressure {
                    PressureModel::Absolute => f.density_for(pg),
                    PressureModel::Modified => ri,
                });
            }
            frame.scatter(world, &p);
            frame.scatter(world, &rho);
        }
        Ok(())
    }
}
