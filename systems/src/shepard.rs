//! Density renormalisation (Shepard filter), a Density-stage system: every `every` steps the
//! density of each fluid particle is replaced by the kernel-normalised sum
//!
//!   rho_a = sum_b m_b W_ab / sum_b V_b W_ab,   V_b = m_b / rho_b,
//!
//! over the particle itself and every neighbour that carries a density (fluid and boundary
//! particles). The normalisation makes it exact for a uniform density also where the kernel is
//! cut by a wall, and it removes the density noise that continuity accumulates (Colagrossi &
//! Landrini 2003; SPHysics applies it every 30 steps).
//!
//! Under a two-pass integrator it acts in the first pass only, before the integrator stores the
//! state at the step start, so that the step starts from the filtered density.

use crate::neighbours::NeighbourState;
use rayon::prelude::*;
use sph_engine::cell_grid::CHUNK;
use sph_engine::prelude::*;

pub struct ShepardFilter {
    /// Steps between filterings (>= 1).
    pub every: u64,
    rho: Vec<Density>,
    mass: Vec<Mass>,
    out: Vec<Density>,
}

impl ShepardFilter {
    pub fn new(every: u64) -> Self {
        ShepardFilter {
            every: every.max(1),
            rho: Vec::new(),
            mass: Vec::new(),
            out: Vec::new(),
        }
    }
}

impl System for ShepardFilter {
    fn name(&self) -> &str {
        "shepard_density"
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let step = res.expect::<Clock>().step;
        let pass = res.get::<Substep>().map_or(0, |s| s.index);
        if pass != 0 || step == 0 || !step.is_multiple_of(self.every) {
            return Ok(());
        }
        let ns = res.expect::<NeighbourState>();
        let kernel = *res.expect::<Kernel>();
        let frame = &ns.frame;
        let rows = frame.mask::<Fluid>(world);
        let has_rho = frame.mask::<Density>(world);
        frame.gather_into(world, &mut self.rho, Density(0.0));
        frame.gather_into(world, &mut self.mass, Mass(0.0));
        let (rho, mass) = (&self.rho, &self.mass);
        let w0 = kernel.w(0.0);
        self.out.clear();
        self.out.extend_from_slice(rho);
        self.out
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                for (k, o) in out.iter_mut().enumerate() {
                    let a = c * CHUNK + k;
                    if !rows[a] {
                        continue;
                    }
                    let mut num = mass[a].0 * w0;
                    let mut den = mass[a].0 / rho[a].0 * w0;
                    for b in ns.neighbours(a) {
                        if has_rho[b] && rho[b].0 > 0.0 {
                            let w = kernel.w(ns.delta(a, b).length());
                            num += mass[b].0 * w;
                            den += mass[b].0 / rho[b].0 * w;
                        }
                    }
                    if den > 0.0 {
                        *o = Density(num / den);
                    }
                }
            });
        frame.scatter(world, &self.out);
        Ok(())
    }
}
