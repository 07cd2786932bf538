//! The force of the fluid on a named wall, whatever its treatment: the traction of the fluid's
//! stress integrated along the wall line,
//!
//!   F = sum over sample points s of (-p_s n_s + tau_s . n_s) ds,  tau = mu (grad v + grad v^T),
//!
//! n_s the wall's normal into the fluid, mu = rho0 nu, the sample points at the middle of pieces
//! of the wall line at most dx/2 long, p and grad v at each from the fit of the fluid particles
//! around it, first-order ([`PointFit::at`], exact for linear fields) or second-order
//! ([`FitOrder::Second`], exact for quadratic ones): the fit reaches the wall from the fluid's
//! side. The first-order fit reads the drag of a pressure peaked at the DFG cylinder's front
//! 7 % low at D/dx = 10, 1.8 % at D/dx = 20; the second-order 2.4 % and 0.3 % (the tests of
//! [`PointFit::second_order_at`]). At a no-slip wall the fluid's velocity at the wall is the
//! wall's own, and grad v comes from the second-order fit through it ([`FluidColumns::anchored`],
//! exact for quadratic profiles): a boundary layer a few spacings thick is curved across the
//! support, and the first-order fit averages its gradient there (measured round the DFG
//! cylinder at D/dx = 10: the viscous drag 1.2 against 1.7 with the cubic spline, 0.9 against
//! 2.1 with the Wendland kernel at h = 2 dx). It needs no wall particles and no knowledge of
//! how the treatment pushes, so every treatment is measured the same way; a point with no fluid
//! near is dry (no force), one where the fluid is too thin for a fit takes Shepard's pressure
//! and no shear.
//! Logged every `every` steps as `force_<name>_x`, `_y` (the total), `_pressure_x`, `_pressure_y`,
//! `_viscous_x`, `_viscous_y`; N per metre of depth.

use crate::boundary::motion::Motion;
use crate::boundary::walls::Segment;
use crate::fluid::FluidParams;
use crate::neighbours::{NeighbourPlugin, NeighbourState};
use crate::probes::{FitOrder, FluidColumns};
use sph_engine::prelude::*;

/// One named wall: its segments at rest (the fluid on their left) and its motion.
#[derive(Clone, Debug)]
pub struct ForceWall {
    pub name: String,
    pub segments: Vec<Segment>,
    pub motion: Motion,
    /// Whether the treatment holds the fluid to the wall's velocity (no slip): the shear then
    /// comes from the fit through it.
    pub no_slip: bool,
}

/// The pressure and viscous parts of a force.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallForce {
    pub pressure: DVec2,
    pub viscous: DVec2,
}

impl WallForce {
    pub fn total(&self) -> DVec2 {
        self.pressure + self.viscous
    }
}

/// The Diagnostics-stage system.
pub struct WallForces {
    pub walls: Vec<ForceWall>,
    /// The sample pieces' longest length, m (dx/2).
    pub piece: f64,
    pub every: u64,
    pub fit: FitOrder,
}

impl WallForces {
    /// The force on each wall now.
    pub fn read(&self, world: &World, res: &Resources) -> Vec<WallForce> {
        let ns = res.expect::<NeighbourState>();
        let params = res.expect::<FluidParams>();
        let t = res.expect::<Clock>().time;
        let mu = params.rho0 * params.nu;
        let cols = FluidColumns::gather(world, ns);
        self.walls
            .iter()
            .map(|w| {
                let mut f = WallForce::default();
                for s in &w.segments {
                    let (a, b) = (w.motion.at(s.a, t).0, w.motion.at(s.b, t).0);
                    let len = (b - a).length();
                    let n_pieces = (len / self.piece).ceil().max(1.0) as usize;
                    let ds = len / n_pieces as f64;
                    let normal = Segment::new(a, b).normal();
                    for k in 0..n_pieces {
                        let frac = (k as f64 + 0.5) / n_pieces as f64;
                        let x = a + (b - a) * frac;
                        let fit = cols.fit_of(self.fit, ns, x);
                        if !fit.is_wet() {
                            continue;
                        }
                        let p = fit.value(|j| params.eos(cols.rho[j].0));
                        f.pressure -= p * normal * ds;
                        if mu == 0.0 {
                            continue;
                        }
                        let anchored = w.no_slip.then(|| cols.anchored(ns, x)).flatten();
                        let (gu, gv) = match anchored {
                            Some(g) => {
                                let v_wall = w.motion.at(s.a + (s.b - s.a) * frac, t).1;
                                let grad = |c: fn(DVec2) -> f64| -> DVec2 {
                                    g.iter()
                                        .map(|&(j, gj)| gj * (c(cols.velocity[j].0) - c(v_wall)))
                                        .sum()
                                };
                                (grad(|v| v.x), grad(|v| v.y))
                            }
                            None if fit.linear => (
                                fit.gradient(|j| cols.velocity[j].0.x),
                                fit.gradient(|j| cols.velocity[j].0.y),
                            ),
                            None => continue,
                        };
                        // tau = mu (grad v + grad v^T); rows (du/dx, du/dy), (dv/dx, dv/dy).
                        let txx = 2.0 * gu.x;
                        let tyy = 2.0 * gv.y;
                        let txy = gu.y + gv.x;
                        let tn = DVec2::new(
                            txx * normal.x + txy * normal.y,
                            txy * normal.x + tyy * normal.y,
                        );
                        f.viscous += mu * tn * ds;
                    }
                }
                f
            })
            .collect()
    }

    fn update(&self, world: &World, res: &mut Resources) {
        let forces = self.read(world, res);
        let s = res.expect_mut::<Stats>();
        for (w, f) in self.walls.iter().zip(forces) {
            let total = f.total();
            for (part, v) in [
                ("", total),
                ("_pressure", f.pressure),
                ("_viscous", f.viscous),
            ] {
                s.set(&format!("force_{}{part}_x", w.name), v.x);
                s.set(&format!("force_{}{part}_y", w.name), v.y);
            }
        }
    }
}

impl System for WallForces {
    fn name(&self) -> &str {
        "wall_forces"
    }
    fn requires(&self) -> Vec<Requirement> {
        vec![Requirement::Plugin(NeighbourPlugin::NAME)]
    }
    fn needs_scene_at(&self, clock: &Clock) -> bool {
        clock.step.is_multiple_of(self.every.max(1))
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.update(world, res);
        Ok(())
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        if res.expect::<Clock>().step.is_multiple_of(self.every.max(1)) {
            self.update(world, res);
        }
        Ok(())
    }
}
