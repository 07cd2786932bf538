//! The Density stage: the continuity equation (paper eq. 05), with optional delta-SPH diffusion.
//!
//! drho_a/dt = sum_b m_b v_ab . grad_a W_ab
//!           + delta h c0 2 sum_b V_b psi_ab (x_ab . grad_a W_ab) / (r^2 + eta^2)   (fluid b only)
//! with psi_ab = (rho_a - rho_b) - (rho_a - rho_b)_hydrostatic (Fourtakas et al. 2019; here to
//! first order, rho0 g . x_ab / c0^2): diffusing
//! the full density would smear the hydrostatic stratification and drive a spurious flow.

use super::params::FluidParams;
use crate::boundary::motion::{Motion, Motions, PrescribedMotion};
use crate::images::Image;
use crate::neighbours::{NeighbourState, Pair};
use crate::pair_sum::{Initial, PairLoop, PairSum, Pairs};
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
    /// (rho0 g, 1 / c0^2) where wall images carry the hydrostatic continuation of their
    /// source's pressure and density ([`FluidParams::hydrostatic_images`]).
    pub(crate) hydrostatic_images: Option<(DVec2, f64)>,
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
            hydrostatic_images: f.hydrostatic_images(),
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

/// The velocity a wall particle enters the continuity equation with where it is not the one
/// its viscous sums see: the wall's own (Adami et al. 2012), for a no-slip ghost whose
/// velocity is the fluid's mirrored. Mirrored, a velocity that varies along a curved wall (round
/// a cylinder, from its stagnation point to its shoulder) turns into a divergence the fluid
/// does not have: the cylinder of the DFG benchmark at D/dx = 10 under continuity read C_D 17 %
/// and the pressure difference 78 % high with it, 1 % and 4 % with the wall's velocity. The
/// continuity system uses it (the fused pass of the momentum system cannot: it refuses it).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallVelocity(pub DVec2);
sph_engine::logged_vec2!(WallVelocity, "wall_velocity");

#[derive(Default)]
pub struct Continuity {
    vel: Vec<Velocity>,
    rho: Vec<Density>,
    mass: Vec<Mass>,
    rates: PairLoop<DensityRate>,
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
        // Before the slides' rule: a sliding wall's ghost then enters at rest, as its
        // particles do.
        let walls = frame.mask::<WallVelocity>(world);
        if walls.contains(&true) {
            let wall_v = frame.gather(world, WallVelocity(DVec2::ZERO));
            for ((v, w), _) in self
                .vel
                .iter_mut()
                .zip(&wall_v)
                .zip(&walls)
                .filter(|(_, &m)| m)
            {
                v.0 = w.0;
            }
        }
        if let Some(motions) = res.get::<Motions>().filter(|m| m.slides()) {
            // A sliding wall's particles stay where they are: the continuity equation sees
            // them at rest (their velocity is the slide's for the viscous drag only). With
            // the slide in it, a lid's particle by a corner, where the fluid lies on one
            // side only, compressed itself without end (DBC: 2 rho0 at 0.08 s).
            let moving = frame.gather(
                world,
                PrescribedMotion {
                    rest: DVec2::ZERO,
                    motion: u32::MAX,
                },
            );
            for (v, m) in self.vel.iter_mut().zip(&moving) {
                if let Some(Motion::Slide { velocity }) = motions.0.get(m.motion as usize) {
                    v.0 -= DVec2::new(velocity.0, velocity.1);
                }
            }
        }
        let sum = ContinuitySum {
            vel: &self.vel,
            rho: &self.rho,
            mass: &self.mass,
            fluid: &frame.mask::<Fluid>(world),
            terms: RateTerms::new(&f, &kernel),
            eta2: FluidParams::eta2(kernel.h),
        };
        self.rates
            .run::<DensityRate, _>(world, ns, Initial::Value(DensityRate(0.0)), &sum);
        Ok(())
    }
}

/// drho_a/dt over a's neighbours and wall images (their velocities mirrored).
struct ContinuitySum<'a> {
    vel: &'a [Velocity],
    rho: &'a [Density],
    mass: &'a [Mass],
    fluid: &'a [bool],
    terms: RateTerms,
    eta2: f64,
}

/// Particle a's data, and its two sums.
struct RateRow {
    v: DVec2,
    rho: f64,
    fluid: bool,
    d: f64,
    diff: f64,
}

impl ContinuitySum<'_> {
    #[inline(always)]
    fn add(&self, row: &mut RateRow, (b, rho_b): (usize, f64), x_ab: DVec2, fr: f64, v_b: DVec2) {
        let m_b = self.mass[b].0;
        let r2 = x_ab.length_squared();
        let (d, diff) = self.terms.pair(
            (m_b, m_b / rho_b),
            (row.rho, rho_b),
            row.v - v_b,
            x_ab,
            (fr, r2, 1.0 / (r2 + self.eta2)),
            (row.fluid, self.fluid[b]),
        );
        row.d += d;
        row.diff += diff;
    }
}

impl PairSum for ContinuitySum<'_> {
    type Row = RateRow;
    type Out = DensityRate;
    const PAIRS: Pairs = Pairs::Gradients;
    const IMAGES: bool = true;
    fn start(&self, a: usize) -> RateRow {
        RateRow {
            v: self.vel[a].0,
            rho: self.rho[a].0,
            fluid: self.fluid[a],
            d: 0.0,
            diff: 0.0,
        }
    }
    #[inline(always)]
    fn pair(&self, row: &mut RateRow, p: &Pair) {
        self.add(row, (p.b, self.rho[p.b].0), p.x_ab, p.f, self.vel[p.b].0);
    }
    #[inline(always)]
    fn image(&self, row: &mut RateRow, im: &Image) {
        let b = im.b as usize;
        // The image's density continued hydrostatically, as the momentum loop's.
        let drho = self
            .terms
            .hydrostatic_images
            .map_or(0.0, |(rho0_g, inv_c2)| im.hydrostatic(rho0_g, inv_c2).1);
        let rho_b = self.rho[b].0 + drho;
        self.add(row, (b, rho_b), im.delta, im.f, im.velocity(self.vel[b].0));
    }
    fn finish(&self, row: RateRow, out: &mut DensityRate) {
        *out = DensityRate(self.terms.rate(row.d, row.diff));
    }
}
