//! The Forces stage: pressure gradient and viscosity (paper eq. 06 with its sign fixed), and gravity.
//!
//! dv_a/dt = - sum_b m_b (P_a/rho_a^2 + P_b/rho_b^2) grad_a W_ab
//!           + 2 nu sum_b V_b v_ab (x_ab . grad_a W_ab) / (r^2 + eta^2)
//!           - sum_b m_b Pi_ab grad_a W_ab          (Monaghan's artificial viscosity, if alpha > 0)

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
    vel: Vec<Velocity>,
    rho: Vec<Density>,
    p: Vec<Pressure>,
    mass: Vec<Mass>,
    out: Vec<Acceleration>,
    mu: Vec<f64>,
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
        let (vel, rho, p, mass) = (&self.vel, &self.rho, &self.p, &self.mass);
        let h = kernel.h;
        let eta2 = FluidParams::eta2(h);
        let two_nu = 2.0 * f.nu;
        let alpha = f.alpha;
        let difference = f.gradient == PressureGradient::Difference;
        self.out.clear();
        self.out.resize(frame.len(), Acceleration(DVec2::ZERO));
        self.mu.clear();
        self.mu.resize(frame.len(), 0.0);
        self.out
            .par_chunks_mut(CHUNK)
            .zip(self.mu.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (out, mu_out))| {
                for (k, (o, m_o)) in out.iter_mut().zip(mu_out.iter_mut()).enumerate() {
                    let a = c * CHUNK + k;
                    if !rows[a] {
                        continue;
                    }
                    let pa = p[a].0 / (rho[a].0 * rho[a].0);
                    let mut acc = DVec2::ZERO;
                    let mut mu_max: f64 = 0.0;
                    for (bi, fr) in ns.pairs(a) {
                        let x_ab = ns.delta(a, bi);
                        let r2 = x_ab.length_squared();
                        let grad = x_ab * fr;
                        let v_ab = vel[a].0 - vel[bi].0;
                        let mut scalar = if difference {
                            -mass[bi].0 * (p[bi].0 - p[a].0) / (rho[a].0 * rho[bi].0)
                        } else {
                            -mass[bi].0 * (pa + p[bi].0 / (rho[bi].0 * rho[bi].0))
                        };
                        let vx = v_ab.dot(x_ab);
                        let mu = h * vx / (r2 + eta2);
                        mu_max = mu_max.max(mu.abs());
                        if alpha > 0.0 && vx < 0.0 {
                            let rho_bar = 0.5 * (rho[a].0 + rho[bi].0);
                            scalar += mass[bi].0 * alpha * f.c0 * mu / rho_bar;
                        }
                        acc += grad * scalar;
                        // Laminar viscosity: x_ab . grad W = r^2 F.
                        acc += v_ab * (two_nu * mass[bi].0 / rho[bi].0 * r2 * fr / (r2 + eta2));
                    }
                    *o = Acceleration(acc);
                    *m_o = mu_max;
                }
            });
        let mu_max = self.mu.iter().fold(0.0f64, |m, &x| m.max(x));
        frame.scatter(world, &self.out);
        res.insert(MaxViscousRate(mu_max));
        Ok(())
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
