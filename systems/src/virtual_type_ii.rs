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

use crate::fluid::{FluidParams, PressureModel};
use crate::neighbours::NeighbourState;
use serde::{Deserialize, Serialize};
use sph_engine::prelude::*;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GhostValues {
    Imposed,
    Mirrored,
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
    pub fluid: FluidParams,
}

impl VirtualTypeIIPlugin {
    /// Ghost positions and their mirror rules (None for the sides marked `Open`).
    pub fn ghosts(&self) -> Vec<(DVec2, GhostMirror)> {
        let nx = ((self.hi.x - self.lo.x) / self.dx).round() as i64;
        let ny = ((self.hi.y - self.lo.y) / self.dx).round() as i64;
        let l = self.layers as i64;
        let [bottom, right, top, left] = self.sides;
        let mut out = Vec::new();
        for j in -l..ny + l {
            for i in -l..nx + l {
                let (ix, iy) = ((0..nx).contains(&i), (0..ny).contains(&j));
                if ix && iy {
                    continue;
                }
                let p =
                    self.lo + DVec2::new((i as f64 + 0.5) * self.dx, (j as f64 + 0.5) * self.dx);
                let mut rule = GhostMirror {
                    image: p,
                    pressure_sign: 1.0,
                    hydrostatic: 1.0,
                    velocity_sign: 1.0,
                };
                let mut skip = false;
                let mut reflect =
                    |side: Side, image: &mut f64, plane: f64, rule: &mut GhostMirror| {
                        *image = 2.0 * plane - *image;
                        match side {
                            Side::Wall => rule.velocity_sign *= -1.0,
                            Side::FreeSurface => {
                                rule.pressure_sign *= -1.0;
                                rule.hydrostatic = 0.0;
                            }
                            Side::Open => skip = true,
                        }
                    };
                let mut image = p;
                if i < 0 {
                    reflect(left, &mut image.x, self.lo.x, &mut rule);
                } else if i >= nx {
                    reflect(right, &mut image.x, self.hi.x, &mut rule);
                }
                if j < 0 {
                    reflect(bottom, &mut image.y, self.lo.y, &mut rule);
                } else if j >= ny {
                    reflect(top, &mut image.y, self.hi.y, &mut rule);
                }
                if skip {
                    continue;
                }
                rule.image = image;
                out.push((p, rule));
            }
        }
        out
    }

    /// Imposed values at `p`: (pressure, density).
    fn imposed(&self, p: DVec2) -> (f64, f64) {
        let f = &self.fluid;
        match f.pressure {
            PressureModel::Modified => (0.0, f.hydrostatic_density(p.y)),
            PressureModel::Absolute => {
                let pr = f.rho0 * f.gravity.length() * (f.surface - p.y).max(0.0);
                (pr, f.density_for(pr))
            }
        }
    }
}

impl Plugin for VirtualTypeIIPlugin {
    fn name(&self) -> &str {
        "virtual_type_ii"
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        if self.layers == 0 || !(self.dx > 0.0) {
            return Err(SimError::config(
                "layers",
                "type II layers need layers >= 1 and dx > 0",
            ));
        }
        let mirrored = self.values == GhostValues::Mirrored;
        if mirrored {
            sim.registry_mut().register::<GhostMirror>();
        }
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
            sim.world.spawn(b.build());
        }
        if mirrored {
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
        Ok(())
    }
}

/// Shepard interpolation weights of the fluid around each ghost's image, for this pass.
struct GhostImages {
    version: u64,
    /// (ghost frame index, rule, range into `terms`)
    ghosts: Vec<(usize, GhostMirror, std::ops::Range<usize>)>,
    /// (fluid frame index, interpolation weight, x_b - x_image)
    terms: Vec<(usize, f64, DVec2)>,
}

/// Sets ghost velocities (BoundaryPre, before continuity) or pressures and densities (State,
/// after the equation of state) from their images.
pub struct MirrorGhosts {
    pressure_pass: bool,
}

/// First row of the inverse of a symmetric 3 x 3 matrix, or None if it is (nearly) singular,
/// e.g. when the image sees too few fluid particles, all on one line.
fn first_row_of_inverse(m: &[[f64; 3]; 3]) -> Option<[f64; 3]> {
    let c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    let c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    let c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    let det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
    // Scale-free test: compare with the product of the diagonal.
    let scale = (m[0][0] * m[1][1] * m[2][2]).abs();
    if !(det.abs() > 1e-8 * scale) {
        return None;
    }
    Some([c00 / det, c01 / det, c02 / det])
}

/// The solution c of M c = e for a symmetric 3 x 3 matrix (Cramer's rule, with the singularity
/// test of [`first_row_of_inverse`]), or None if M is (nearly) singular.
fn solve_symmetric(m: &[[f64; 3]; 3], e: [f64; 3], min_det: f64) -> Option<[f64; 3]> {
    let c = [
        [
            m[1][1] * m[2][2] - m[1][2] * m[2][1],
            m[1][2] * m[2][0] - m[1][0] * m[2][2],
            m[1][0] * m[2][1] - m[1][1] * m[2][0],
        ],
        [
            m[0][2] * m[2][1] - m[0][1] * m[2][2],
            m[0][0] * m[2][2] - m[0][2] * m[2][0],
            m[0][1] * m[2][0] - m[0][0] * m[2][1],
        ],
        [
            m[0][1] * m[1][2] - m[0][2] * m[1][1],
            m[0][2] * m[1][0] - m[0][0] * m[1][2],
            m[0][0] * m[1][1] - m[0][1] * m[1][0],
        ],
    ];
    let det = m[0][0] * c[0][0] + m[0][1] * c[0][1] + m[0][2] * c[0][2];
    let scale = (m[0][0] * m[1][1] * m[2][2]).abs();
    if !(det.abs() > min_det * scale) {
        return None;
    }
    // M^-1 = C^T / det (C the cofactors).
    Some([0, 1, 2].map(|i| (c[0][i] * e[0] + c[1][i] * e[1] + c[2][i] * e[2]) / det))
}

/// Appends to `terms` the weights (fluid frame index j, w_j, x_j - x) with which first-order
/// moving least squares interpolates the fluid at the point `x`: f(x) = sum_j w_j f_j, exact
/// for linear fields. Where the moment matrix is singular (too few fluid particles, all on a
/// line) the weights are Shepard's; with no fluid particle near, none are appended.
pub(crate) fn mls_weights(
    ns: &NeighbourState,
    kernel: &Kernel,
    x: DVec2,
    (fluid, mass, rho): (&[bool], &[Mass], &[Density]),
    terms: &mut Vec<(usize, f64, DVec2)>,
) {
    mls_fit(
        ns,
        kernel,
        x,
        (fluid, mass, rho),
        terms,
        first_row_of_inverse,
    );
}

/// The least det(M) / (M00 M11 M22) for which a fit is extrapolated. The ratio is 1 for a full
/// support, 0.7 / 0.49 at a node half a spacing inside a flat / right-angled fluid edge, 0.23
/// at a node on a free surface and 0.03 half a spacing above it (cubic spline, h = 1.3 dx, a
/// square lattice): extrapolated only from nodes within the fluid or on its surface; beyond,
/// the fit is a guess from one side (a density 2.7 rho0 at a splash against a wall with the
/// 1e-8 of interpolation, the dam break diverging).
const EXTRAPOLATION_MIN_DET: f64 = 0.1;

/// As [`mls_weights`], but the linear fit about `x` is evaluated at `at`: f(at) = f(x) +
/// (at - x) . grad f(x), both from the fluid around `x` (the extrapolation of modified dynamic
/// boundaries from their ghost nodes). Where the fit is poorly conditioned
/// ([`EXTRAPOLATION_MIN_DET`]), Shepard's average at `x`. `terms` holds the fluid particles
/// within the support of `x`, (j, d = x - x_j), in index order: [`near_terms`] finds them.
pub(crate) fn mls_extrapolation_weights(
    kernel: &Kernel,
    (x, at): (DVec2, DVec2),
    (mass, rho): (&[Mass], &[Density]),
    terms: &mut [(usize, f64, DVec2)],
) {
    for t in terms.iter_mut() {
        let (j, d) = (t.0, t.2);
        *t = (j, kernel.w(d.length()) * mass[j].0 / rho[j].0, -d);
    }
    let d = at - x;
    fit_weights(terms, |m| {
        solve_symmetric(m, [1.0, d.x, d.y], EXTRAPOLATION_MIN_DET)
    });
}

/// Appends to `terms` the fluid particles within the support of `x`, (j, 0, x - x_j), in
/// index order.
pub(crate) fn near_terms(
    ns: &NeighbourState,
    x: DVec2,
    fluid: &[bool],
    terms: &mut Vec<(usize, f64, DVec2)>,
) {
    let start = terms.len();
    ns.for_each_near(x, |j, d| {
        if fluid[j] {
            terms.push((j, 0.0, d));
        }
    });
    // Sum in index order, not in the grid's cell order: the result must not depend on when
    // the grid was built (a resumed run builds it at another step).
    terms[start..].sort_unstable_by_key(|t| t.0);
}

/// The weights of a linear fit about `x` whose coefficients `coefficients(M)` gives (None:
/// Shepard's weights instead).
fn mls_fit(
    ns: &NeighbourState,
    kernel: &Kernel,
    x: DVec2,
    (fluid, mass, rho): (&[bool], &[Mass], &[Density]),
    terms: &mut Vec<(usize, f64, DVec2)>,
    coefficients: impl Fn(&[[f64; 3]; 3]) -> Option<[f64; 3]>,
) {
    let start = terms.len();
    // f(x) = e1 . M^-1 sum_b V_b W_b f_b (1, d_b), with M = sum_b V_b W_b (1, d_b)(1, d_b)^T and
    // d_b = x_b - x. It reproduces linear fields exactly (a hydrostatic pressure, a shear
    // flow), where a Shepard average is biased wherever the support is cut by the free
    // surface or a wall.
    ns.for_each_near(x, |j, d| {
        if fluid[j] {
            terms.push((j, kernel.w(d.length()) * mass[j].0 / rho[j].0, -d));
        }
    });
    // Sum in index order, not in the grid's cell order: the result must not depend on when
    // the grid was built (a resumed run builds it at another step).
    terms[start..].sort_unstable_by_key(|t| t.0);
    fit_weights(&mut terms[start..], coefficients);
}

/// Turns the terms (j, V_j W_j, x_j - x) of a fit about x into its weights.
fn fit_weights(
    terms: &mut [(usize, f64, DVec2)],
    coefficients: impl Fn(&[[f64; 3]; 3]) -> Option<[f64; 3]>,
) {
    let mut m = [[0.0f64; 3]; 3];
    let mut sum = 0.0;
    for &(_, w, d) in terms.iter() {
        let e = [1.0, d.x, d.y];
        for r in 0..3 {
            for c in 0..3 {
                m[r][c] += w * e[r] * e[c];
            }
        }
        sum += w;
    }
    match coefficients(&m) {
        Some(row) => {
            for t in terms.iter_mut() {
                t.1 *= row[0] + row[1] * t.2.x + row[2] * t.2.y;
            }
        }
        None if sum > 0.0 => {
            for t in terms.iter_mut() {
                t.1 /= sum;
            }
        }
        None => {}
    }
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
    let fluid = frame.mask::<Fluid>(world);
    let mass = frame.gather(world, Mass(0.0));
    let rho = frame.gather(world, Density(1.0));
    let mut ghosts = Vec::new();
    let mut terms = Vec::new();
    for g in (0..frame.len()).filter(|&i| is_ghost[i]) {
        let rule = rules[g];
        let start = terms.len();
        mls_weights(ns, kernel, rule.image, (&fluid, &mass, &rho), &mut terms);
        ghosts.push((g, rule, start..terms.len()));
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
            for (g, rule, range) in &img.ghosts {
                let vi: DVec2 = img.terms[range.clone()]
                    .iter()
                    .map(|&(j, w, _)| v[j].0 * w)
                    .sum();
                v[*g] = Velocity(vi * rule.velocity_sign);
            }
            frame.scatter(world, &v);
        } else {
            // The fluid's pressure from its density, as the equation of state gives it: the
            // ghosts do not depend on whether that system has run yet in this pass.
            let mut rho = frame.gather(world, Density(f.rho0));
            let mut p: Vec<Pressure> = (0..frame.len())
                .map(|i| Pressure(f.pressure_of(rho[i].0, frame.positions[i].y)))
                .collect();
            for (g, rule, range) in &img.ghosts {
                let terms = &img.terms[range.clone()];
                let (pi, ri) = if terms.is_empty() {
                    (0.0, f.rho0)
                } else {
                    terms.iter().fold((0.0, 0.0), |(sp, sr), &(j, w, _)| {
                        (sp + w * p[j].0, sr + w * rho[j].0)
                    })
                };
                let hydro = if f.pressure == PressureModel::Absolute {
                    rule.hydrostatic
                } else {
                    0.0
                };
                let pg = rule.pressure_sign * pi
                    + hydro * ri * f.gravity.dot(frame.positions[*g] - rule.image);
                p[*g] = Pressure(pg);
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
