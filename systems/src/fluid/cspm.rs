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
use crate::neighbours::NeighbourState;
use rayon::prelude::*;
use sph_engine::cell_grid::CHUNK;
use sph_engine::prelude::*;

pub struct CspmDensity {
    /// Steps between corrections (1: every step).
    pub every: u64,
    rho: Vec<Density>,
    mass: Vec<Mass>,
    out: Vec<Density>,
}

impl CspmDensity {
    pub fn new(every: u64) -> Self {
        CspmDensity {
            every: every.max(1),
            rho: Vec::new(),
            mass: Vec::new(),
            out: Vec::new(),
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
        let w0 = res.expect::<Kernel>().w(0.0);
        let frame = &ns.frame;
        frame.gather_into(world, &mut self.rho, Density(1.0));
        frame.gather_into(world, &mut self.mass, Mass(0.0));
        let rows = frame.mask::<Fluid>(world);
        let (rho, mass) = (&self.rho, &self.mass);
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
                    let rho_a = rho[a].0;
                    // The particle itself: W(0), no offset, no gradient term.
                    let mut num = mass[a].0 * w0;
                    let mut den = mass[a].0 / rho_a * w0;
                    let mut m1 = DVec2::ZERO;
                    let mut g = DVec2::ZERO;
                    let mut l = [0.0f64; 3];
                    let real = ns
                        .pair_rows(a)
                        .map(|p| (p.b, p.x_ab, ns.kernel.w(p.r), p.f));
                    let images = ns.images.of(a).iter().map(|im| {
                        (
                            im.b as usize,
                            im.delta,
                            ns.kernel.w(im.delta.length()),
                            im.f,
                        )
                    });
                    for (b, x_ab, w, fr) in real.chain(images) {
                        let vol = mass[b].0 / rho[b].0;
                        num += mass[b].0 * w;
                        den += vol * w;
                        m1 -= x_ab * (vol * w);
                        g += x_ab * (fr * vol * (rho[b].0 - rho_a));
                        let s = -vol * fr;
                        l[0] += s * x_ab.x * x_ab.x;
                        l[1] += s * x_ab.x * x_ab.y;
                        l[2] += s * x_ab.y * x_ab.y;
                    }
                    let grad = cspm_gradient(g, l);
                    *o = Density((num - grad.dot(m1)) / den);
                }
            });
        frame.scatter(world, &self.out);
        Ok(())
    }
}
