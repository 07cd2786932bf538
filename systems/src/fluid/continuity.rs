//! The Density stage: the continuity equation (paper eq. 05), with optional delta-SPH diffusion.
//!
//! drho_a/dt = sum_b m_b v_ab . grad_a W_ab
//!           + delta h c0 2 sum_b V_b psi_ab (x_ab . grad_a W_ab) / (r^2 + eta^2)   (fluid b only)
//! with psi_ab = (rho_a - rho_b) - (rho_a - rho_b)_hydrostatic (Fourtakas et al. 2019; here to
//! first order, rho0 g . x_ab / c0^2): diffusing
//! the full density would smear the hydrostatic stratification and drive a spurious flow.

use super::params::FluidParams;
use crate::neighbours::NeighbourState;
use rayon::prelude::*;
use sph_engine::cell_grid::CHUNK;
use sph_engine::prelude::*;

/// The continuity terms of one pair, shared by this system and the momentum loop (which can
/// compute the rates in its own pass over the pairs, see `Momentum::with_continuity`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct RateTerms {
    /// delta h c0 2 (0: no diffusion).
    pub(crate) diffusion: f64,
    /// rho0 / c0^2 and g, for the hydrostatic part of the density difference.
    pub(crate) hydro_scale: f64,
    pub(crate) gravity: DVec2,
}

impl RateTerms {
    pub(crate) fn new(f: &FluidParams, kernel: &Kernel) -> Self {
        RateTerms {
            diffusion: f.density_diffusion * kernel.h * f.sound_speed * 2.0,
            // Hydrostatic density difference rho0 ((1 + rho0 g . x_ab / B)^(1/gamma) - 1), to
            // first order: rho0 g . x_ab / c0^2 (the next term is ~1e-3 of it for water at
            // kh = 5 cm; a power per pair would cost more than the rest of the loop).
            hydro_scale: f.rho0 / (f.sound_speed * f.sound_speed),
            gravity: f.gravity,
        }
    }

    /// (m_b v_ab . grad W, the diffusion sum's term) of a pair with (m_b, V_b), (rho_a, rho_b),
    /// (F, r^2, 1 / (r^2 + eta^2)), and whether a and b are fluid.
    /// Diffusion acts between fluid particles only, as DualSPHysics: a wall particle's density
    /// is its own (dynamic boundaries) or imposed (ghosts). Two wall particles do not change
    /// each other's density (as in DualSPHysics): at rest they could not, and walls that move
    /// past one another (a sliding floor under a fixed side wall) would otherwise compress each
    /// other without end (the density never falls below rho0).
    #[inline]
    pub(crate) fn pair(
        &self,
        (m_b, vol_b): (f64, f64),
        (rho_a, rho_b): (f64, f64),
        v_ab: DVec2,
        x_ab: DVec2,
        (fr, r2, inv_d): (f64, f64, f64),
        (a_fluid, b_fluid): (bool, bool),
    ) -> (f64, f64) {
        if !(a_fluid || b_fluid) {
            return (0.0, 0.0);
        }
        let d = m_b * v_ab.dot(x_ab * fr);
        if self.diffusion > 0.0 && a_fluid && b_fluid {
            let hydro = self.hydro_scale * self.gravity.dot(x_ab);
            let psi = (rho_a - rho_b) - hydro;
            (d, vol_b * psi * r2 * fr * inv_d)
        } else {
            (d, 0.0)
        }
    }

    #[inline]
    pub(crate) fn rate(&self, d: f64, diff: f64) -> f64 {
        d + self.diffusion * diff
    }
}

#[derive(Default)]
pub struct Continuity {
    vel: Vec<Velocity>,
    rho: Vec<Density>,
    mass: Vec<Mass>,
    out: Vec<DensityRate>,
}

impl System for Continuity {
    fn name(&self) -> &str {
        "continuity"
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let ns = res.expect::<NeighbourState>();
        let f = *res.expect::<FluidParams>();
        let kernel = *res.expect::<Kernel>();
        let frame = &ns.frame;
        frame.gather_into(world, &mut self.vel, Velocity(DVec2::ZERO));
        frame.gather_into(world, &mut self.rho, Density(f.rho0));
        frame.gather_into(world, &mut self.mass, Mass(0.0));
        let rows = frame.mask::<DensityRate>(world);
        let fluid = frame.mask::<Fluid>(world);
        let (vel, rho, mass) = (&self.vel, &self.rho, &self.mass);
        let terms = RateTerms::new(&f, &kernel);
        let eta2 = FluidParams::eta2(kernel.h);
        self.out.clear();
        self.out.resize(frame.len(), DensityRate(0.0));
        self.out
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                let mut buf = Vec::new();
                for (k, o) in out.iter_mut().enumerate() {
                    let a = c * CHUNK + k;
                    if !rows[a] {
                        continue;
                    }
                    let mut d = 0.0;
                    let mut diff = 0.0;
                    // Real neighbours, then wall images (mirrored velocity).
                    let real = ns
                        .pairs_into(a, &mut buf)
                        .iter()
                        .map(|p| (p.b, p.x_ab, p.f, vel[p.b].0));
                    let images = ns.images.of(a).iter().map(|im| {
                        let bi = im.b as usize;
                        (bi, im.delta, im.f, im.velocity(vel[bi].0))
                    });
                    for (bi, x_ab, fr, v_b) in real.chain(images) {
                        let r2 = x_ab.length_squared();
                        let (dd, df) = terms.pair(
                            (mass[bi].0, mass[bi].0 / rho[bi].0),
                            (rho[a].0, rho[bi].0),
                            vel[a].0 - v_b,
                            x_ab,
                            (fr, r2, 1.0 / (r2 + eta2)),
                            (fluid[a], fluid[bi]),
                        );
                        d += dd;
                        diff += df;
                    }
                    *o = DensityRate(terms.rate(d, diff));
                }
            });
        frame.scatter(world, &self.out);
        Ok(())
    }
}
