//! Summation density, a Density-stage system for closed domains: each pass, the density of every
//! fluid particle is set to the kernel sum over itself and its neighbours (fluid and boundary
//! particles that carry a mass) and wall images, rho_a = sum_b m_b W_ab, and its density rate to
//! zero, so that the integrator keeps that value.
//!
//! It replaces the continuity equation's result: add it after the fluid plugin, whose continuity
//! system runs first in the stage (the start checks it). Unlike continuity it accumulates no error where the velocity
//! is singular (the corners under a moving lid, where the velocity jumps by U over one spacing
//! and continuity would drain the density of the corner particles within a few hundred steps),
//! and a uniform lattice with complete boundary layers gets rho0 to the accuracy of the lattice
//! sum. It needs a complete kernel support (ghost layers, or the images of geometric walls), as
//! at a free surface it would give too low a density.

use crate::fluid::FluidPlugin;
use crate::images::Image;
use crate::neighbours::{NeighbourPlugin, NeighbourState, Pair};
use crate::pair_sum::{Initial, PairLoop, PairSum, Pairs};
use sph_engine::prelude::*;

#[derive(Default)]
pub struct SummationDensity {
    mass: Vec<Mass>,
    rho: PairLoop<Density>,
    rate: Vec<DensityRate>,
}

impl System for SummationDensity {
    fn name(&self) -> &str {
        "summation_density"
    }
    fn requires(&self) -> Vec<Requirement> {
        // It replaces the continuity equation's result in the Density stage.
        vec![
            Requirement::Plugin(NeighbourPlugin::NAME),
            Requirement::After(FluidPlugin::NAME),
        ]
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        // A restored frame holds the density the run went on with: the sum before the step's
        // last shift of the particles (shifting, the transport velocity), which the systems
        // of the next step's first stages read. Summed again here at the shifted positions,
        // a resumed cylinder parted from its run at the first step (0.002 in density).
        if res.get::<Restored>().is_some() {
            return Ok(());
        }
        self.run(world, res)
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let ns = res.expect::<NeighbourState>();
        let kernel = *res.expect::<Kernel>();
        let frame = &ns.frame;
        frame.gather_into(world, &mut self.mass, Mass(0.0));
        let sum = KernelSum {
            mass: &self.mass,
            kernel: &kernel,
        };
        self.rho
            .run::<Fluid, _>(world, ns, Initial::Current(Density(0.0)), &sum);
        self.rate.clear();
        self.rate.resize(frame.len(), DensityRate(0.0));
        frame.scatter(world, &self.rate);
        Ok(())
    }
}

/// rho_a = sum_b m_b W_ab over a itself, its neighbours and its wall images.
struct KernelSum<'a> {
    mass: &'a [Mass],
    kernel: &'a Kernel,
}

impl PairSum for KernelSum<'_> {
    type Row = f64;
    type Out = Density;
    const PAIRS: Pairs = Pairs::Distances;
    const IMAGES: bool = true;
    fn start(&self, a: usize) -> f64 {
        self.mass[a].0 * self.kernel.w(0.0)
    }
    fn pair(&self, sum: &mut f64, p: &Pair) {
        *sum += self.mass[p.b].0 * self.kernel.w(p.r);
    }
    fn image(&self, sum: &mut f64, im: &Image) {
        *sum += self.mass[im.b as usize].0 * self.kernel.w(im.delta.length());
    }
    fn finish(&self, sum: f64, out: &mut Density) {
        *out = Density(sum);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::wall_images::WallImageBuilder;
    use crate::boundary::walls::{Segment, Walls};
    use crate::neighbours::NeighbourSearch;

    /// On a lattice of fluid standing on a geometric floor, the images complete the support of
    /// the bottom row: its summed density is that of the rows inside (without them, about a
    /// third lower).
    #[test]
    fn wall_images_complete_the_support_at_a_wall() {
        let dx = 0.05;
        let kernel = Kernel::with_support(KernelKind::Cubic, 2.6 * dx);
        let rho0 = 1000.0;
        let mut world = World::new();
        for i in 0..20 {
            for j in 0..10 {
                let x = DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                world.spawn((Position(x), Fluid, Mass(rho0 * dx * dx), Density(rho0)));
            }
        }
        let c = [(0.0, 1.0), (0.0, 0.0), (1.0, 0.0), (1.0, 1.0)].map(|(x, y)| DVec2::new(x, y));
        let walls = Walls::new((0..3).map(|i| Segment::new(c[i], c[i + 1])).collect());
        let mut res = Resources::default();
        res.insert(Stats::default());
        res.insert(kernel);
        res.insert(walls.unwrap());
        NeighbourSearch::new(kernel, true, 0.0)
            .start(&mut world, &mut res)
            .unwrap();
        WallImageBuilder::new().start(&mut world, &mut res).unwrap();
        SummationDensity::default()
            .start(&mut world, &mut res)
            .unwrap();
        let at = |x: f64, y: f64| {
            let mut q = world.query::<(&Position, &Density)>();
            let near = q
                .iter()
                .find(|(p, _)| (p.0 - DVec2::new(x, y)).length() < 1e-9);
            near.map(|(_, r)| r.0).unwrap()
        };
        let (bottom, inside) = (at(0.525, 0.025), at(0.525, 0.225));
        assert!(
            ((bottom - inside) / inside).abs() < 1e-12,
            "bottom row {bottom}, inside {inside}"
        );
    }
}
