//! Dynamic boundary particles (paper section 3.3; SPHysics/DualSPHysics "DBC"): wall particles
//! that evolve their density by the continuity equation and their pressure by the equation of
//! state, like fluid, but whose position is fixed. A fluid particle that approaches them raises
//! their density, and their pressure pushes it back through the ordinary momentum equation.
//!
//! Layout: `layers` staggered rows along each wall segment, row j at (j + 1) dx/2 outside the
//! wall line and shifted by dx/2 along it from row j - 1, so that the fluid lattice (first row at
//! dx/2 inside) continues into the wall and the wall surface lies on the segment.

use crate::motion::{Motion, Motions, PrescribedMotion};
use crate::walls::Segment;
use sph_engine::prelude::*;

/// Present once the boundary-density system is installed: a second plugin (walls with another
/// motion) must not integrate the densities twice.
struct BoundaryDensityInstalled;

pub struct DynamicBoundaryPlugin {
    /// Wall segments, fluid on their left; consecutive segments that share an end are joined
    /// with corner particles.
    pub walls: Vec<Segment>,
    /// Particle spacing, m.
    pub dx: f64,
    /// Rows of boundary particles (2 is the staggered arrangement of SPHysics).
    pub layers: usize,
    /// Reference density, kg/m^3 (initial density; the density never falls below it, as in
    /// DualSPHysics, so that walls cannot pull fluid).
    pub rho0: f64,
    /// How these walls move (a piston, a flap); `Motion::Fixed` for walls at rest. A scene with
    /// walls of several motions adds one plugin per motion.
    pub motion: Motion,
}

impl DynamicBoundaryPlugin {
    /// The positions of the boundary particles.
    pub fn positions(&self) -> Vec<DVec2> {
        let mut out = Vec::new();
        let n_seg = self.walls.len();
        for (k, s) in self.walls.iter().enumerate() {
            let along = (s.b - s.a) / s.length();
            let outward = -s.normal();
            let n = (s.length() / self.dx).round().max(1.0) as usize;
            let step = s.length() / n as f64;
            let prev = (k + n_seg - 1) % n_seg;
            let joined_before = n_seg > 1 && (self.walls[prev].b - s.a).length() < 1e-9 * self.dx;
            for j in 0..self.layers {
                let off = (j + 1) as f64 * 0.5 * self.dx;
                // Even rows sit between the lattice points, odd rows on them.
                let shift = if j % 2 == 0 { 0.5 } else { 0.0 };
                let count = if j % 2 == 0 { n } else { n + 1 };
                for i in 0..count {
                    out.push(s.a + along * ((i as f64 + shift) * step) + outward * off);
                }
                if joined_before {
                    let o2 = -self.walls[prev].normal();
                    out.push(s.a + (outward + o2) * off);
                }
            }
        }
        out
    }

    fn validate(&self) -> SimResult<()> {
        if !(self.dx > 0.0 && self.dx.is_finite()) {
            return Err(SimError::config(
                "dx",
                format!("must be positive, got {}", self.dx),
            ));
        }
        if self.layers == 0 || self.layers > 8 {
            return Err(SimError::config(
                "layers",
                format!("dynamic boundaries need 1 to 8 layers, got {}", self.layers),
            ));
        }
        if !(self.rho0 > 0.0 && self.rho0.is_finite()) {
            return Err(SimError::config(
                "rho0",
                format!("must be positive, got {}", self.rho0),
            ));
        }
        self.motion
            .validate()
            .map_err(|(field, why)| SimError::config(format!("motion.{field}"), why))
    }
}

impl Plugin for DynamicBoundaryPlugin {
    fn name(&self) -> &str {
        "dynamic_boundary"
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        self.validate()?;
        crate::walls::Walls::new(self.walls.clone())?;
        let mass = self.rho0 * self.dx * self.dx;
        let particle = |x| {
            (
                DynamicBoundary,
                Position(x),
                Velocity(DVec2::ZERO),
                Mass(mass),
                Density(self.rho0),
                DensityRate(0.0),
                Pressure(0.0),
            )
        };
        let positions = self.positions();
        if self.motion.is_fixed() {
            let batch: Vec<_> = positions.into_iter().map(particle).collect();
            sim.world.spawn_batch(batch).for_each(drop);
        } else {
            let motion = Motions::add(sim, self.motion);
            // The same components and the motion, as one bundle (hecs spawns flat tuples).
            let batch: Vec<_> = positions
                .into_iter()
                .map(|x| {
                    let (kind, pos, vel, m, rho, rate, p) = particle(x);
                    let moving = PrescribedMotion { rest: x, motion };
                    (kind, pos, vel, m, rho, rate, p, moving)
                })
                .collect();
            sim.world.spawn_batch(batch).for_each(drop);
        }
        if sim.resources.get::<BoundaryDensityInstalled>().is_none() {
            sim.resources.insert(BoundaryDensityInstalled);
            sim.add_system(
                Stage::Integrate,
                BoundaryDensity {
                    rho0: self.rho0,
                    start: Vec::new(),
                },
            );
        }
        Ok(())
    }
}

/// Advances the density of dynamic boundary particles with the step of the fluid's
/// integrator: once per step (one pass), or as the symplectic scheme (half step, then full
/// step from the start).
struct BoundaryDensity {
    rho0: f64,
    /// Densities at the step start (query order), for two-pass integrators.
    start: Vec<f64>,
}

impl System for BoundaryDensity {
    fn name(&self) -> &str {
        "dynamic_boundary_density"
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let dt = res.expect::<Clock>().dt;
        let pass = res.get::<Substep>().map_or((0, 1), |s| (s.index, s.count));
        let rho0 = self.rho0;
        let q = world.query_mut::<(&mut Density, &DensityRate, &DynamicBoundary)>();
        match pass {
            (_, 1) => {
                for (rho, d, _) in q {
                    rho.0 = (rho.0 + dt * d.0).max(rho0);
                }
            }
            (0, _) => {
                self.start.clear();
                for (rho, d, _) in q {
                    self.start.push(rho.0);
                    rho.0 = (rho.0 + 0.5 * dt * d.0).max(rho0);
                }
            }
            _ => {
                for ((rho, d, _), s) in q.into_iter().zip(&self.start) {
                    rho.0 = (s + dt * d.0).max(rho0);
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open_tank(dx: f64, layers: usize) -> DynamicBoundaryPlugin {
        let (w, h) = (1.0, 1.0);
        let c = [
            DVec2::new(0.0, h),
            DVec2::ZERO,
            DVec2::new(w, 0.0),
            DVec2::new(w, h),
        ];
        DynamicBoundaryPlugin {
            walls: (0..3).map(|i| Segment::new(c[i], c[i + 1])).collect(),
            dx,
            layers,
            rho0: 1000.0,
            motion: Motion::Fixed,
        }
    }

    #[test]
    fn layers_lie_outside_at_half_spacings_and_do_not_overlap() {
        let p = open_tank(0.1, 2);
        let x = p.positions();
        // Row 0: 10 per wall; row 1: 11 per wall; 2 corners x 2 rows.
        assert_eq!(x.len(), 3 * (10 + 11) + 2 * 2);
        for (i, a) in x.iter().enumerate() {
            let e = 1e-12;
            assert!(
                a.x <= -0.05 + e || a.x >= 1.05 - e || a.y <= -0.05 + e,
                "inside the tank: {a:?}"
            );
            for b in &x[i + 1..] {
                assert!((*a - *b).length() > 0.3 * 0.1, "{a:?} and {b:?} overlap");
            }
        }
    }
}
