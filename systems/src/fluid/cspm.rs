//! CSPM density correction (Chen et al. 1999), in the Density stage. The density of each fluid
//! particle is re-interpolated from its neighbours with the kernel's own moments, to first
//! order (the Taylor expansion of CSPM kept to the gradient term):
//!
//!   rho_a = (sum_b m_b W_ab - grad rho_a . sum_b V_b (x_b - x_a) W_ab) / sum_b V_b W_ab,
//!   grad rho_a = L_a^-1 sum_b V_b (rho_b - rho_a) grad_a W_ab   (b over all neighbours, W with a),
//!
//! which is exact for a linear density field even where the support is cut by a wall or the
//! free surface. The zeroth-order form alone (the Shepard filter, sum m W / sum V W) is exact
//! for a uniform density only: in a stratified fluid at rest it averages the bottom row with the
//! lighter rows above, and the pressure deficit (about rho0 g dx / 2 per row) pulls the bottom row
//! into the floor at up to 0.7 g (measured on the dam break with geometric walls).
//! Applied every `every` steps (1: every step, as the paper). The pressure-gradient half of
//! CSPM is `PressureGradient::Cspm` in the momentum system.

use super::momentum::cspm_gradient;
use crate::images::Image;
use crate::neighbours::{NeighbourState, Pair};
use crate::pair_sum::{Initial, PairLoop, PairSum, Pairs};
use sph_engine::prelude::*;

pub struct CspmDensity {
    /// Steps between corrections (1: every step).
    pub every: u64,
    rho: Vec<Density>,
    mass: Vec<Mass>,
    out: PairLoop<Density>,
}

impl CspmDensity {
    pub fn new(every: u64) -> Self {
        CspmDensity {
            every: every.max(1),
            rho: Vec::new(),
            mass: Vec::new(),
            out: PairLoop::default(),
        }
    }
}

impl System for CspmDensity {
    fn name(&self) -> &str {
        "cspm_density"
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let clock = res.expect::<Clock>();
        // In a multi-pass step, correct on the first pass only (the step's own density).
        let first_pass = res.get::<Substep>().is_none_or(|s| s.index == 0);
        if !first_pass || !clock.step.is_multiple_of(self.every) {
            return Ok(());
        }
        let ns = res.expect::<NeighbourState>();
        let frame = &ns.frame;
        frame.gather_into(world, &mut self.rho, Density(1.0));
        frame.gather_into(world, &mut self.mass, Mass(0.0));
        let sum = CspmSum {
            rho: &self.rho,
            mass: &self.mass,
            kernel: &ns.kernel,
            w0: res.expect::<Kernel>().w(0.0),
        };
        self.out
            .run::<Fluid, _>(world, ns, Initial::Current(Density(1.0)), &sum);
        Ok(())
    }
}

/// The corrected density of a fluid particle from its neighbours and wall images.
struct CspmSum<'a> {
    rho: &'a [Density],
    mass: &'a [Mass],
    kernel: &'a Kernel,
    /// W(0), with the resources' kernel.
    w0: f64,
}

/// The sums of one row: sum m W, sum V W, the first moment sum V (x_b - x_a) W, the gradient
/// sum g and the moment matrix L (xx, xy, yy).
struct CspmRow {
    rho_a: f64,
    num: f64,
    den: f64,
    m1: DVec2,
    g: DVec2,
    l: [f64; 3],
}

impl CspmSum<'_> {
    #[inline(always)]
    fn add(&self, row: &mut CspmRow, b: usize, x_ab: DVec2, w: f64, fr: f64) {
        let (m_b, rho_b) = (self.mass[b].0, self.rho[b].0);
        let vol = m_b / rho_b;
        row.num += m_b * w;
        row.den += vol * w;
        row.m1 -= x_ab * (vol * w);
        row.g += x_ab * (fr * vol * (rho_b - row.rho_a));
        let s = -vol * fr;
        row.l[0] += s * x_ab.x * x_ab.x;
        row.l[1] += s * x_ab.x * x_ab.y;
        row.l[2] += s * x_ab.y * x_ab.y;
    }
}

impl PairSum for CspmSum<'_> {
    type Row = CspmRow;
    type Out = Density;
    const PAIRS: Pairs = Pairs::Gradients;
    const IMAGES: bool = true;
    fn start(&self, a: usize) -> CspmRow {
        let (m_a, rho_a) = (self.mass[a].0, self.rho[a].0);
        // The particle itself: W(0), no offset, no gradient term.
        CspmRow {
            rho_a,
            num: m_a * self.w0,
            den: m_a / rho_a * self.w0,
            m1: DVec2::ZERO,
            g: DVec2::ZERO,
            l: [0.0; 3],
        }
    }
    fn pair(&self, row: &mut CspmRow, p: &Pair) {
        self.add(row, p.b, p.x_ab, self.kernel.w(p.r), p.f);
    }
    fn image(&self, row: &mut CspmRow, im: &Image) {
        let w = self.kernel.w(im.delta.length());
        self.add(row, im.b as usize, im.delta, w, im.f);
    }
    fn finish(&self, row: CspmRow, out: &mut Density) {
        let grad = cspm_gradient(row.g, row.l);
        *out = Density((row.num - grad.dot(row.m1)) / row.den);
    }
}
