//! The Forces stage: pressure gradient and viscosity (paper eq. 06 with its sign fixed), and gravity.
//!
//! dv_a/dt = - sum_b m_b (P_a/rho_a^2 + P_b/rho_b^2) grad_a W_ab
//!           + 2 nu sum_b V_b v_ab (x_ab . grad_a W_ab) / (r^2 + eta^2)
//!           - sum_b m_b Pi_ab grad_a W_ab          (Monaghan's artificial viscosity, if alpha > 0)

use super::continuity::RateTerms;
use super::lanes::{Mask, L2};
use super::params::{FluidParams, PressureGradient};
use crate::images::Image;
use crate::neighbours::{NeighbourState, Pair};
use crate::pair_sum::for_each_row;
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
    vel: Vec<Velocity>,
    rho: Vec<Density>,
    p: Vec<Pressure>,
    mass: Vec<Mass>,
    out: Vec<RowOut>,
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

/// What a row writes.
#[derive(Clone, Copy, Debug, Default)]
struct RowOut {
    acc: Acceleration,
    /// max_b |mu_ab|, for the time-step bound.
    mu: f64,
    rate: DensityRate,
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
    /// `fluid` as lane-mask bits (see `lanes::mask_bits`).
    fluid_bits: f64,
}

impl System for Momentum {
    fn name(&self) -> &str {
        "momentum"
    }
    fn start(&mut self, world: &mut World, _: &mut Resources) -> SimResult<()> {
        // The fused rates take each neighbour's one velocity: a wall particle that enters
        // continuity with another would be summed with the wrong one, silently.
        let walls = world
            .query::<&super::continuity::WallVelocity>()
            .iter()
            .len();
        if self.with_continuity && walls > 0 {
            return Err(SimError::config(
                "density_rates",
                format!("{walls} wall particles enter continuity with their wall's velocity, which the fused rates of the momentum pass cannot take: compute them apart (DensityRates::Separate)"),
            ));
        }
        Ok(())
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
                fluid_bits: super::lanes::mask_bits(fluid[i]),
            }
        }));
        let nb = &self.nb;
        let h = kernel.h;
        let eta2 = FluidParams::eta2(h);
        let two_nu = 2.0 * f.nu;
        let av = f.artificial_viscosity * f.sound_speed;
        let av_wall = av * f.wall_viscosity;
        let wall_factor = f.wall_viscosity != 1.0;
        let cspm = f.pressure_gradient == PressureGradient::Cspm;
        self.out.clear();
        self.out.resize(frame.len(), RowOut::default());
        // (The scratch: this task's pair list, see NeighbourState::pairs_into.)
        for_each_row(&mut self.out, |a, o, buf: &mut Vec<Pair>| {
            let (want_acc, want_rate) = (rows[a], rate_rows[a]);
            if !(want_acc || want_rate) {
                return;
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
            // Fluid rows of the dam break and free-form scenes go through the SIMD lanes
            // (`row_sums_lanes`); the others through the scalar loop. A scaled viscosity
            // at the walls gets its own copy of either, so that the usual case (factor 1)
            // does not pay for the choice at every pair.
            let lanes = want_acc && want_rate && av > 0.0;
            let acc = match (f.pressure_gradient, wall_factor) {
                (PressureGradient::Symmetric, w) if lanes => {
                    let cubic = kernel.kind == KernelKind::Cubic;
                    let diffusion = terms.diffusion > 0.0;
                    macro_rules! lanes {
                        ($($w:literal, $d:literal, $c:literal);*) => {
                            match (w, diffusion, cubic) {
                                $(($w, $d, $c) => row_sums_lanes::<$w, $d, $c>(
                                    &ctx, ns, a, nb, buf,
                                ),)*
                            }
                        };
                    }
                    lanes!(false, false, false; false, false, true; false, true, false;
                        false, true, true; true, false, false; true, false, true;
                        true, true, false; true, true, true)
                }
                (PressureGradient::Symmetric, false) => {
                    row_sums::<SYMMETRIC, false>(&ctx, ns, a, nb, buf)
                }
                (PressureGradient::Symmetric, true) => {
                    row_sums::<SYMMETRIC, true>(&ctx, ns, a, nb, buf)
                }
                (PressureGradient::Difference, false) => {
                    row_sums::<DIFFERENCE, false>(&ctx, ns, a, nb, buf)
                }
                (PressureGradient::Difference, true) => {
                    row_sums::<DIFFERENCE, true>(&ctx, ns, a, nb, buf)
                }
                (PressureGradient::Cspm, false) => row_sums::<CSPM, false>(&ctx, ns, a, nb, buf),
                (PressureGradient::Cspm, true) => row_sums::<CSPM, true>(&ctx, ns, a, nb, buf),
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
            *o = RowOut {
                acc: Acceleration(acc_p + acc_v),
                mu: mu_max,
                rate: DensityRate(terms.rate(d, diff)),
            };
        });
        // Over the owned particles (all of them in a single process): the step is agreed
        // from every process's own.
        let mu_max = match frame.owned(world) {
            None => self.out.iter().fold(0.0f64, |m, r| m.max(r.mu)),
            Some(owned) => self
                .out
                .iter()
                .zip(&owned)
                .filter(|(_, &o)| o)
                .fold(0.0f64, |m, (r, _)| m.max(r.mu)),
        };
        frame.scatter_by(world, &self.out, |r| r.acc);
        if self.with_continuity {
            frame.scatter_by(world, &self.out, |r| r.rate);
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
    buf: &mut Vec<Pair>,
) -> Sums {
    let mut acc = Sums::default();
    for p in ns.pairs_into(a, buf) {
        let b = &nb[p.b];
        acc.pair::<FORM, WALL_FACTOR>(ctx, b, p.x_ab, p.f, b.v);
    }
    for im in ns.images.of(a) {
        let b = imaged(&nb[im.b as usize], im, ctx.terms.hydrostatic_images);
        acc.pair::<FORM, WALL_FACTOR>(ctx, &b, im.delta, im.f, im.velocity(b.v));
    }
    acc
}

/// One side of a two-lane step: b's data as the pair sees it (the velocity mirrored for an
/// image), x_ab and F.
#[derive(Clone, Copy)]
struct LaneInput {
    v: DVec2,
    m: f64,
    vol: f64,
    p_rho2: f64,
    rho: f64,
    fluid_bits: f64,
    x: DVec2,
    f: f64,
}

impl LaneInput {
    #[inline(always)]
    fn new(b: &NeighbourData, x: DVec2, f: f64, v: DVec2) -> Self {
        LaneInput {
            v,
            m: b.m,
            vol: b.vol,
            p_rho2: b.p_rho2,
            rho: b.rho,
            fluid_bits: b.fluid_bits,
            x,
            f,
        }
    }

    /// A pair that adds exact zeros (no mass, no separation, F = 0): pads an odd list.
    #[inline(always)]
    fn null(na: &NeighbourData) -> Self {
        LaneInput {
            v: na.v,
            m: 0.0,
            vol: 0.0,
            p_rho2: 0.0,
            rho: na.rho,
            fluid_bits: na.fluid_bits,
            x: DVec2::ZERO,
            f: 0.0,
        }
    }
}

/// The sums of a row that wants both its acceleration and its density rate, with the symmetric
/// pressure gradient and the artificial viscosity (the dam break's and the free-form scenes'
/// fluid rows): the terms of [`Sums::pair`], two pairs at a time in SSE2 lanes, half the
/// arithmetic instructions. Lane 0 sums pairs 0, 2, 4, ..., lane 1 pairs 1, 3, 5, ... of the
/// real neighbours, then of the images, each list padded to an even length with a pair adding
/// zeros; the lanes are added at the end. The order is fixed by the lists alone, so the
/// results do not depend on the thread count (or the machine: see `lanes`).
#[inline(always)]
fn row_sums_lanes<const WALL_FACTOR: bool, const DIFFUSION: bool, const CUBIC: bool>(
    ctx: &PairContext,
    ns: &NeighbourState,
    a: usize,
    nb: &[NeighbourData],
    buf: &mut Vec<Pair>,
) -> Sums {
    let mut acc = LaneSums::new(ctx, &ns.kernel);
    // The cubic spline's F is computed in the lanes from r^2 (no pass of scalar square roots
    // and kernel factors over the row); other kernels take F from the pair list.
    let pairs = if CUBIC {
        ns.candidates_into(a, buf)
    } else {
        ns.pairs_into(a, buf)
    };
    let input = |p: &Pair| {
        let b = &nb[p.b];
        LaneInput::new(b, p.x_ab, p.f, b.v)
    };
    let mut chunks = pairs.chunks_exact(2);
    for c in &mut chunks {
        acc.pair2::<WALL_FACTOR, DIFFUSION, CUBIC>(input(&c[0]), input(&c[1]));
    }
    if let [p] = chunks.remainder() {
        acc.pair2::<WALL_FACTOR, DIFFUSION, CUBIC>(input(p), LaneInput::null(ctx.na));
    }
    let image = |im: &Image| {
        let b = imaged(&nb[im.b as usize], im, ctx.terms.hydrostatic_images);
        LaneInput::new(&b, im.delta, im.f, im.velocity(b.v))
    };
    let images = ns.images.of(a);
    let mut chunks = images.chunks_exact(2);
    // Images carry their own F.
    for c in &mut chunks {
        acc.pair2::<WALL_FACTOR, DIFFUSION, false>(image(&c[0]), image(&c[1]));
    }
    if let [im] = chunks.remainder() {
        acc.pair2::<WALL_FACTOR, DIFFUSION, false>(image(im), LaneInput::null(ctx.na));
    }
    acc.finish()
}

/// Per-lane sums of a row, and the row's constants splatted once.
struct LaneSums {
    /// Pressure, artificial and laminar viscosity together.
    px: L2,
    py: L2,
    mu_max: L2,
    d: L2,
    diff: L2,
    fluid_a: Mask,
    zero: L2,
    one: L2,
    two: L2,
    three: L2,
    three_quarters: L2,
    inv_h: L2,
    f_scale: L2,
    va: (L2, L2),
    rho_a: L2,
    p_rho2_a: L2,
    eta2: L2,
    h: L2,
    two_nu: L2,
    av: L2,
    av_wall: L2,
    hydro_scale: L2,
    g: (L2, L2),
}

impl LaneSums {
    #[inline(always)]
    fn new(c: &PairContext, kernel: &Kernel) -> Self {
        let z = L2::splat(0.0);
        let na = c.na;
        LaneSums {
            px: z,
            py: z,
            mu_max: z,
            fluid_a: Mask::new(na.fluid, na.fluid),
            d: z,
            diff: z,
            zero: z,
            one: L2::splat(1.0),
            two: L2::splat(2.0),
            three: L2::splat(3.0),
            three_quarters: L2::splat(0.75),
            inv_h: L2::splat(kernel.inv_h()),
            f_scale: L2::splat(kernel.f_scale()),
            va: (L2::splat(na.v.x), L2::splat(na.v.y)),
            rho_a: L2::splat(na.rho),
            p_rho2_a: L2::splat(na.p_rho2),
            eta2: L2::splat(c.eta2),
            h: L2::splat(c.h),
            two_nu: L2::splat(c.two_nu),
            av: L2::splat(c.av),
            av_wall: L2::splat(c.av_wall),
            hydro_scale: L2::splat(c.terms.hydro_scale),
            g: (L2::splat(c.terms.gravity.x), L2::splat(c.terms.gravity.y)),
        }
    }

    /// [`Sums::pair`] for the symmetric form with both sums wanted, on two pairs.
    #[inline(always)]
    /// CUBIC_F: F of the cubic spline from r^2 (as `Kernel::f_over_r`), not the input's.
    fn pair2<const WALL_FACTOR: bool, const DIFFUSION: bool, const CUBIC_F: bool>(
        &mut self,
        i0: LaneInput,
        i1: LaneInput,
    ) {
        let l = |f: fn(&LaneInput) -> f64| L2::new(f(&i0), f(&i1));
        let (vbx, vby) = (l(|i| i.v.x), l(|i| i.v.y));
        let (m, vol, p_rho2_b, rho_b) = (l(|i| i.m), l(|i| i.vol), l(|i| i.p_rho2), l(|i| i.rho));
        let (xx, xy) = (l(|i| i.x.x), l(|i| i.x.y));
        let vabx = self.va.0.sub(vbx);
        let vaby = self.va.1.sub(vby);
        let r2 = xx.mul(xx).add(xy.mul(xy));
        let fr = if CUBIC_F {
            // F = sigma/h^2 (3 t1^2 - 3/4 t2^2) / q, t1 = max(1 - q, 0), t2 = max(2 - q, 0);
            // 0 at r = 0 (a particle and itself).
            let q = r2.sqrt().mul(self.inv_h);
            let t1 = self.one.sub(q).max(self.zero);
            let t2 = self.two.sub(q).max(self.zero);
            let shape = self
                .three
                .mul(t1)
                .mul(t1)
                .sub(self.three_quarters.mul(t2).mul(t2));
            self.f_scale.mul(shape.div(q)).and(r2.ne(self.zero))
        } else {
            l(|i| i.f)
        };
        let inv_d = self.one.div(r2.add(self.eta2));
        let both_fluid = self.fluid_a.and(Mask::from_bits(l(|i| i.fluid_bits)));
        // Continuity: m_b v_ab . (x_ab F).
        let (gx, gy) = (xx.mul(fr), xy.mul(fr));
        self.d = self.d.add(m.mul(vabx.mul(gx).add(vaby.mul(gy))));
        if DIFFUSION {
            let hydro = self.hydro_scale.mul(self.g.0.mul(xx).add(self.g.1.mul(xy)));
            let psi = self.rho_a.sub(rho_b).sub(hydro);
            let df = vol.mul(psi).mul(r2).mul(fr).mul(inv_d);
            self.diff = self.diff.add(df.and(both_fluid));
        }
        let mut scalar = m.neg().mul(self.p_rho2_a.add(p_rho2_b));
        let mu = self.h.mul(vabx.mul(xx).add(vaby.mul(xy))).mul(inv_d);
        // Beyond the support (F = 0) a pair takes no part in the bound.
        let mu_abs = mu.abs().and(fr.ne(self.zero));
        self.mu_max = mu_abs.max(self.mu_max);
        let av = if WALL_FACTOR {
            L2::select(both_fluid, self.av, self.av_wall)
        } else {
            self.av
        };
        let visc = m
            .mul(av)
            .mul(mu.min(self.zero))
            .mul(self.two)
            .div(self.rho_a.add(rho_b));
        scalar = scalar.add(visc);
        // Laminar viscosity, x_ab . grad W = r^2 F, into the same sums (fewer registers).
        let q = self.two_nu.mul(vol).mul(r2).mul(fr).mul(inv_d);
        self.px = self.px.add(gx.mul(scalar).add(vabx.mul(q)));
        self.py = self.py.add(gy.mul(scalar).add(vaby.mul(q)));
    }

    #[inline(always)]
    fn finish(self) -> Sums {
        let sum = |v: L2| {
            let [a, b] = v.lanes();
            a + b
        };
        let [m0, m1] = self.mu_max.lanes();
        Sums {
            acc_p: DVec2::new(sum(self.px), sum(self.py)),
            mu_max: if m1 > m0 { m1 } else { m0 },
            d: sum(self.d),
            diff: sum(self.diff),
            ..Sums::default()
        }
    }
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

/// b's data as its image `im` carries it: the source's, with the pressure and density
/// continued hydrostatically across the wall where `hydro` says so.
#[inline(always)]
fn imaged(b: &NeighbourData, im: &Image, hydro: Option<(DVec2, f64)>) -> NeighbourData {
    match hydro {
        None => *b,
        Some((rho0_g, inv_c2)) => {
            let (dp, drho) = im.hydrostatic(rho0_g, inv_c2);
            let (p, rho) = (b.p + dp, b.rho + drho);
            NeighbourData {
                vol: b.m / rho,
                p,
                p_rho2: p / (rho * rho),
                rho,
                ..*b
            }
        }
    }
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
                (na.fluid, b.fluid),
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
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let g = res.expect::<FluidParams>().gravity;
        for (a, _) in world.query_mut::<(&mut Acceleration, &Fluid)>() {
            a.0 += g;
        }
        Ok(())
    }
}
