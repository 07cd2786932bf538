//! The Forces stage: pressure gradient and viscosity (paper eq. 06 with its sign fixed), and gravity.
//!
//! dv_a/dt = - sum_b m_b (P_a/rho_a^2 + P_b/rho_b^2) grad_a W_ab
//!           + 2 nu sum_b V_b v_ab (x_ab . grad_a W_ab) / (r^2 + eta^2)
//!           - sum_b m_b Pi_ab grad_a W_ab          (Monaghan's artificial viscosity, if alpha > 0)

use super::continuity::RateTerms;
use super::params::{FluidParams, PressureGradient};
use crate::neighbours::NeighbourState;
use rayon::prelude::*;
use sph_engine::neighbours::CHUNK;
use sph_engine::prelude::*;

/// max_a |h v_ab . x_ab / (r^2 + eta^2)| of the last momentum pass, for the CFL condition.
#[derive(Clone, Copy, Debug, Default)]
pub struct MaxViscousRate(pub f64);

#[derive(Default)]
pub struct Momentum {
    /// Also compute the continuity rates (DensityRate) in the same pass over the pairs, for
    /// every particle that has a DensityRate: the same sums in the same order as the
    /// [`Continuity`](super::continuity::Continuity) system, so the results are bit-identical,
    /// one pass over the pairs cheaper. The rates are then written in the Forces stage.
    pub with_continuity: bool,
    rate_out: Vec<DensityRate>,
    vel: Vec<Velocity>,
    rho: Vec<Density>,
    p: Vec<Pressure>,
    mass: Vec<Mass>,
    out: Vec<Acceleration>,
    mu: Vec<f64>,
    nb: Vec<NeighbourData>,
}

impl Momentum {
    pub fn new(with_continuity: bool) -> Self {
        Momentum {
            with_continuity,
            ..Default::default()
        }
    }
}

/// A particle's data as the momentum loop reads it from a neighbour.
#[derive(Clone, Copy, Debug, Default)]
struct NeighbourData {
    v: DVec2,
    m: f64,
    vol: f64,
    p: f64,
    p_rho2: f64,
    rho: f64,
    fluid: bool,
}

impl System for Momentum {
    fn name(&self) -> &str {
        "momentum"
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let ns = res.expect::<NeighbourState>();
        let f = *res.expect::<FluidParams>();
        let kernel = *res.expect::<Kernel>();
        let frame = &ns.frame;
        frame.gather_into(world, &mut self.vel, Velocity(DVec2::ZERO));
        frame.gather_into(world, &mut self.rho, Density(f.rho0));
        frame.gather_into(world, &mut self.p, Pressure(0.0));
        frame.gather_into(world, &mut self.mass, Mass(0.0));
        let rows = frame.mask::<Acceleration>(world);
        let fluid = frame.mask::<Fluid>(world);
        let rate_rows = if self.with_continuity {
            frame.mask::<DensityRate>(world)
        } else {
            vec![false; frame.len()]
        };
        let terms = RateTerms::new(&f, &kernel);
        // What a particle contributes as a neighbour, in one record: one cache line per pair
        // instead of one per column, and the per-particle divisions done once per step.
        self.nb.clear();
        self.nb.extend((0..frame.len()).map(|i| {
            let (r, m) = (self.rho[i].0, self.mass[i].0);
            NeighbourData {
                v: self.vel[i].0,
                m,
                vol: m / r,
                p: self.p[i].0,
                p_rho2: self.p[i].0 / (r * r),
                rho: r,
                fluid: fluid[i],
            }
        }));
        let nb = &self.nb;
        let h = kernel.h;
        let eta2 = FluidParams::eta2(h);
        let two_nu = 2.0 * f.nu;
        let av = f.alpha * f.c0;
        let av_wall = av * f.alpha_wall_factor;
        let wall_factor = f.alpha_wall_factor != 1.0;
        let cspm = f.gradient == PressureGradient::Cspm;
        self.out.clear();
        self.out.resize(frame.len(), Acceleration(DVec2::ZERO));
        self.mu.clear();
        self.mu.resize(frame.len(), 0.0);
        self.rate_out.clear();
        self.rate_out.resize(frame.len(), DensityRate(0.0));
        self.out
            .par_chunks_mut(CHUNK)
            .zip(self.mu.par_chunks_mut(CHUNK))
            .zip(self.rate_out.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, ((out, mu_out), rate_out))| {
                // This task's pair scratch (see NeighbourState::pairs_into).
                let mut buf = Vec::new();
                let outs = out
                    .iter_mut()
                    .zip(mu_out.iter_mut())
                    .zip(rate_out.iter_mut());
                for (k, ((o, m_o), r_o)) in outs.enumerate() {
                    let a = c * CHUNK + k;
                    let (want_acc, want_rate) = (rows[a], rate_rows[a]);
                    if !(want_acc || want_rate) {
                        continue;
                    }
                    let na = nb[a];
                    let inv_rho_a = 1.0 / na.rho;
                    let ctx = PairContext {
                        na: &na,
                        inv_rho_a,
                        want_rate,
                        want_acc,
                        terms: &terms,
                        eta2,
                        h,
                        av,
                        av_wall,
                        two_nu,
                    };
                    // A scaled viscosity at the walls gets its own copy of the loop, so that
                    // the usual case (factor 1) does not pay for the choice at every pair.
                    let acc = match (f.gradient, wall_factor) {
                        (PressureGradient::Symmetric, false) => {
                            row_sums::<SYMMETRIC, false>(&ctx, ns, a, nb, &mut buf)
                        }
                        (PressureGradient::Symmetric, true) => {
                            row_sums::<SYMMETRIC, true>(&ctx, ns, a, nb, &mut buf)
                        }
                        (PressureGradient::Difference, false) => {
                            row_sums::<DIFFERENCE, false>(&ctx, ns, a, nb, &mut buf)
                        }
                        (PressureGradient::Difference, true) => {
                            row_sums::<DIFFERENCE, true>(&ctx, ns, a, nb, &mut buf)
                        }
                        (PressureGradient::Cspm, false) => {
                            row_sums::<CSPM, false>(&ctx, ns, a, nb, &mut buf)
                        }
                        (PressureGradient::Cspm, true) => {
                            row_sums::<CSPM, true>(&ctx, ns, a, nb, &mut buf)
                        }
                    };
                    let Sums {
                        mut acc_p,
                        acc_v,
                        mu_max,
                        g,
                        l,
                        d,
                        diff,
                    } = acc;
                    if cspm {
                        acc_p -= cspm_gradient(g, l) * inv_rho_a;
                    }
                    *o = Acceleration(acc_p + acc_v);
                    *m_o = mu_max;
                    *r_o = DensityRate(terms.rate(d, diff));
                }
            });
        let mu_max = self.mu.iter().fold(0.0f64, |m, &x| m.max(x));
        frame.scatter(world, &self.out);
        if self.with_continuity {
            frame.scatter(world, &self.rate_out);
        }
        res.insert(MaxViscousRate(mu_max));
        Ok(())
    }
}

/// The pressure-gradient forms as const parameters: each gets its own copy of the pair loop,
/// without a test of the form at every pair.
const SYMMETRIC: u8 = 0;
const DIFFERENCE: u8 = 1;
const CSPM: u8 = 2;

/// The sums of particle a's row: real neighbours, then wall images (mirrored velocity, same
/// p and rho), as two plain loops over one inlined pair function (a chained iterator would
/// test which half it is in at every pair).
#[inline(always)]
fn row_sums<const FORM: u8, const WALL_FACTOR: bool>(
    ctx: &PairContext,
    ns: &NeighbourState,
    a: usize,
    nb: &[NeighbourData],
    buf: &mut Vec<crate::neighbours::Pair>,
) -> Sums {
    let mut acc = Sums::default();
    for p in ns.pairs_into(a, buf) {
        let b = &nb[p.b];
        acc.pair::<FORM, WALL_FACTOR>(ctx, b, p.x_ab, p.f, b.v);
    }
    for im in ns.images.of(a) {
        let b = &nb[im.b as usize];
        acc.pair::<FORM, WALL_FACTOR>(ctx, b, im.delta, im.f, im.velocity(b.v));
    }
    acc
}

/// What the pair function needs of particle a and the run.
struct PairContext<'a> {
    na: &'a NeighbourData,
    inv_rho_a: f64,
    want_rate: bool,
    want_acc: bool,
    terms: &'a RateTerms,
    eta2: f64,
    h: f64,
    av: f64,
    /// av for a pair with a boundary particle.
    av_wall: f64,
    two_nu: f64,
}

/// The sums of one particle's row.
#[derive(Default)]
struct Sums {
    /// Pressure and viscous sums kept apart: two independent addition chains.
    acc_p: DVec2,
    acc_v: DVec2,
    mu_max: f64,
    /// CSPM: g = sum V_b (P_b - P_a) x_ab F and the moment matrix
    /// L = -sum V_b F x_ab (x) x_ab (symmetric: xx, xy, yy).
    g: DVec2,
    l: [f64; 3],
    /// Continuity: sum m_b v_ab . grad W and the diffusion sum.
    d: f64,
    diff: f64,
}

impl Sums {
    #[inline(always)]
    /// WALL_FACTOR: the viscosity with boundary particles is scaled (`av_wall` differs from `av`).
    fn pair<const FORM: u8, const WALL_FACTOR: bool>(
        &mut self,
        c: &PairContext,
        b: &NeighbourData,
        x_ab: DVec2,
        fr: f64,
        v_b: DVec2,
    ) {
        let na = c.na;
        let v_ab = na.v - v_b;
        let r2 = x_ab.length_squared();
        let inv_d = 1.0 / (r2 + c.eta2);
        if c.want_rate {
            let (dd, df) = c.terms.pair(
                (b.m, b.vol),
                (na.rho, b.rho),
                v_ab,
                x_ab,
                (fr, r2, inv_d),
                na.fluid && b.fluid,
            );
            self.d += dd;
            self.diff += df;
        }
        if !c.want_acc {
            return;
        }
        let grad = x_ab * fr;
        let mut scalar = match FORM {
            DIFFERENCE => -b.vol * (b.p - na.p) * c.inv_rho_a,
            CSPM => {
                self.g += grad * (b.vol * (b.p - na.p));
                let w = -b.vol * fr;
                self.l[0] += w * x_ab.x * x_ab.x;
                self.l[1] += w * x_ab.x * x_ab.y;
                self.l[2] += w * x_ab.y * x_ab.y;
                0.0
            }
            _ => -b.m * (na.p_rho2 + b.p_rho2),
        };
        let mu = c.h * v_ab.dot(x_ab) * inv_d;
        // Pairs beyond the support (Verlet skin) take no part, in the bound too. Written as
        // selects, which compile to one maxsd: f64::max's NaN rule costs three instructions
        // more, and mu is never NaN where the run goes on (the divergence check stops it).
        let mu_abs = if fr != 0.0 { mu.abs() } else { 0.0 };
        self.mu_max = if mu_abs > self.mu_max {
            mu_abs
        } else {
            self.mu_max
        };
        // Monaghan's viscosity acts on approaching pairs only (mu < 0): min(mu, 0) instead of a
        // branch, which half the pairs took at random (a misprediction each; 7 % of the dam
        // break's run was this line).
        if c.av > 0.0 {
            let av = if WALL_FACTOR && !(na.fluid && b.fluid) {
                c.av_wall
            } else {
                c.av
            };
            scalar += b.m * av * mu.min(0.0) * 2.0 / (na.rho + b.rho);
        }
        self.acc_p += grad * scalar;
        // Laminar viscosity: x_ab . grad W = r^2 F.
        self.acc_v += v_ab * (c.two_nu * b.vol * r2 * fr * inv_d);
    }
}

/// L^-1 g for the CSPM pressure gradient; where L is nearly singular (a particle with few
/// neighbours, all on one side or in a line: a splash) the uncorrected difference g is used.
#[inline]
pub(crate) fn cspm_gradient(g: DVec2, l: [f64; 3]) -> DVec2 {
    let det = l[0] * l[2] - l[1] * l[1];
    let half_trace = 0.5 * (l[0] + l[2]);
    // det / (tr/2)^2 is 1 for an isotropic support and 0 for a degenerate one.
    if det > 0.25 * half_trace * half_trace {
        DVec2::new(l[2] * g.x - l[1] * g.y, l[0] * g.y - l[1] * g.x) / det
    } else {
        g
    }
}

/// Adds gravity to the fluid's acceleration (absent from scenes without gravity).
pub struct Gravity;

impl System for Gravity {
    fn name(&self) -> &str {
        "gravity"
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let g = res.expect::<FluidParams>().gravity;
        for (a, _) in world.query_mut::<(&mut Acceleration, &Fluid)>() {
            a.0 += g;
        }
        Ok(())
    }
}
