//! Density renormalisation (Shepard filter), a Density-stage system: every `every` steps the
//! density of each fluid particle is replaced by the kernel-normalised sum
//!
//!   rho_a = sum_b m_b W_ab / sum_b V_b W_ab,   V_b = m_b / rho_b,
//!
//! over the particle itself, every neighbour that carries a density (fluid and boundary
//! particles) and the wall images. The normalisation makes it exact for a uniform density also where the kernel is
//! cut by a wall, and it removes the density noise that continuity accumulates (Colagrossi &
//! Landrini 2003; SPHysics applies it every 30 steps).
//!
//! Under a two-pass integrator it acts in the first pass only, before the integrator stores the
//! state at the step start, so that the step starts from the filtered density.

use crate::images::Image;
use crate::neighbours::{NeighbourPlugin, NeighbourState, Pair};
use crate::pair_sum::{Initial, PairLoop, PairSum, Pairs};
use sph_engine::prelude::*;

pub struct ShepardFilter {
    /// Steps between filterings (>= 1).
    pub every: u64,
    rho: Vec<Density>,
    mass: Vec<Mass>,
    out: PairLoop<Density>,
}

impl ShepardFilter {
    pub fn new(every: u64) -> Self {
        ShepardFilter {
            every: every.max(1),
            rho: Vec::new(),
            mass: Vec::new(),
            out: PairLoop::default(),
        }
    }
}

impl System for ShepardFilter {
    fn name(&self) -> &str {
        "shepard_density"
    }
    fn requires(&self) -> Vec<Requirement> {
        vec![Requirement::Plugin(NeighbourPlugin::NAME)]
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let step = res.expect::<Clock>().step;
        let pass = res.get::<Substep>().map_or(0, |s| s.index);
        if pass != 0 || step == 0 || !step.is_multiple_of(self.every) {
            return Ok(());
        }
        let ns = res.expect::<NeighbourState>();
        let frame = &ns.frame;
        frame.gather_into(world, &mut self.rho, Density(0.0));
        frame.gather_into(world, &mut self.mass, Mass(0.0));
        let sum = ShepardSum {
            rho: &self.rho,
            mass: &self.mass,
            has_rho: &frame.mask::<Density>(world),
            kernel: res.expect::<Kernel>(),
        };
        self.out
            .run::<Fluid, _>(world, ns, Initial::Current(Density(0.0)), &sum);
        Ok(())
    }
}

/// sum_b m_b W_ab / sum_b V_b W_ab over a itself and the neighbours and wall images that carry
/// a density.
struct ShepardSum<'a> {
    rho: &'a [Density],
    mass: &'a [Mass],
    has_rho: &'a [bool],
    kernel: &'a Kernel,
}

impl ShepardSum<'_> {
    #[inline(always)]
    fn add(&self, (num, den): &mut (f64, f64), b: usize, r: f64) {
        if self.has_rho[b] && self.rho[b].0 > 0.0 {
            let w = self.kernel.w(r);
            *num += self.mass[b].0 * w;
            *den += self.mass[b].0 / self.rho[b].0 * w;
        }
    }
}

impl PairSum for ShepardSum<'_> {
    type Row = (f64, f64);
    type Out = Density;
    const PAIRS: Pairs = Pairs::Distances;
    const IMAGES: bool = true;
    fn start(&self, a: usize) -> (f64, f64) {
        let w0 = self.kernel.w(0.0);
        (self.mass[a].0 * w0, self.mass[a].0 / self.rho[a].0 * w0)
    }
    fn pair(&self, row: &mut (f64, f64), p: &Pair) {
        self.add(row, p.b, p.r);
    }
    fn image(&self, row: &mut (f64, f64), im: &Image) {
        self.add(row, im.b as usize, im.delta.length());
    }
    fn finish(&self, (num, den): (f64, f64), out: &mut Density) {
        if den > 0.0 {
            *out = Density(num / den);
        }
    }
}
