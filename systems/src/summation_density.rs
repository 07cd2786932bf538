//! Summation density, a Density-stage system for closed domains: each pass, the density of every
//! fluid particle is set to the kernel sum over itself and its neighbours (fluid and boundary
//! particles that carry a mass), rho_a = sum_b m_b W_ab, and its density rate to zero, so that
//! the integrator keeps that value.
//!
//! It replaces the continuity equation's result: add it after the fluid plugin, whose continuity
//! system runs first in the stage. Unlike continuity it accumulates no error where the velocity
//! is singular (the corners under a moving lid, where the velocity jumps by U over one spacing
//! and continuity would drain the density of the corner particles within a few hundred steps),
//! and a uniform lattice with complete boundary layers gets rho0 to the accuracy of the lattice
//! sum. It needs a complete kernel support (ghost layers), as at a free surface it would give too
//! low a density.

use crate::neighbours::NeighbourState;
use rayon::prelude::*;
use sph_engine::cell_grid::CHUNK;
use sph_engine::prelude::*;

#[derive(Default)]
pub struct SummationDensity {
    mass: Vec<Mass>,
    rho: Vec<Density>,
    rate: Vec<DensityRate>,
}

impl System for SummationDensity {
    fn name(&self) -> &str {
        "summation_density"
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.run(world, res)
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let ns = res.expect::<NeighbourState>();
        let kernel = *res.expect::<Kernel>();
        let frame = &ns.frame;
        let rows = frame.mask::<Fluid>(world);
        frame.gather_into(world, &mut self.mass, Mass(0.0));
        frame.gather_into(world, &mut self.rho, Density(0.0));
        let mass = &self.mass;
        let w0 = kernel.w(0.0);
        self.rho
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                let mut buf = Vec::new();
                for (k, o) in out.iter_mut().enumerate() {
                    let a = c * CHUNK + k;
                    if !rows[a] {
                        continue;
                    }
                    let mut sum = mass[a].0 * w0;
                    for p in ns.distances_into(a, &mut buf).iter() {
                        sum += mass[p.b].0 * kernel.w(p.r);
                    }
                    *o = Density(sum);
                }
            });
        frame.scatter(world, &self.rho);
        self.rate.clear();
        self.rate.resize(frame.len(), DensityRate(0.0));
        frame.scatter(world, &self.rate);
        Ok(())
    }
}
