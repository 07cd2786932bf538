//! Repulsive boundary (paper eq. 09, with the physical branch of DESIGN.md): virtual type I
//! particles fixed on the contour push every fluid particle closer than the cut-off r0 with the
//! Lennard-Jones force, as an acceleration of the fluid particle:
//!
//!   f_a = D [(r0/r)^n1 - (r0/r)^n2] x_ab / r^2   for r < r0, zero otherwise,
//!
//! with x_ab = x_a - x_b (from the wall particle to the fluid particle), n1 = 12, n2 = 4 and D of
//! the order of the square of the largest speed. The bracket is positive for r < r0 and zero at
//! r0, so the force only repels and joins the zero outside continuously.
//!
//! The wall particles take part in the other pair loops as ordinary neighbours: a wall particle
//! that carries a `Velocity` (the lid) enters the laminar viscous term of the momentum equation
//! with that velocity (no slip), and with its mass in the continuity equation. They have no
//! `Acceleration` and no `DensityRate`, so nothing integrates them.

use crate::images::Image;
use crate::neighbours::{NeighbourPlugin, NeighbourState, Pair};
use crate::pair_sum::{Initial, PairLoop, PairSum, Pairs};
use sph_engine::prelude::*;

/// Marks a particle other than a virtual type I particle as a source of the repulsion (e.g.
/// the first ghost layer of a no-slip wall, as a guard against penetration).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Repulsive;
sph_engine::logged_marker!(Repulsive, "repulsive");

/// The force law's parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LennardJones {
    /// Cut-off distance r0, m.
    pub r0: f64,
    /// Strength D, m^2/s^2.
    pub strength: f64,
    /// Repulsive exponent n1 (12 in the paper).
    pub n1: i32,
    /// Attractive exponent n2 (4 in the paper); n1 > n2.
    pub n2: i32,
}

impl LennardJones {
    /// The paper's exponents (12, 4).
    pub fn paper(r0: f64, strength: f64) -> Self {
        LennardJones {
            r0,
            strength,
            n1: 12,
            n2: 4,
        }
    }

    /// The acceleration on a fluid particle at `x_ab` from the wall particle.
    #[inline]
    pub fn acceleration(&self, x_ab: DVec2) -> DVec2 {
        let r2 = x_ab.length_squared();
        if !(r2 < self.r0 * self.r0) || r2 <= 0.0 {
            return DVec2::ZERO;
        }
        let q = self.r0 / r2.sqrt();
        x_ab * (self.strength * (q.powi(self.n1) - q.powi(self.n2)) / r2)
    }

    fn check(&self) -> SimResult<()> {
        if !(self.r0 > 0.0 && self.r0.is_finite()) {
            return Err(SimError::config(
                "r0",
                format!(
                    "the Lennard-Jones cut-off must be positive, got {}",
                    self.r0
                ),
            ));
        }
        if !(self.strength > 0.0 && self.strength.is_finite()) {
            return Err(SimError::config(
                "strength",
                format!(
                    "the Lennard-Jones strength D must be positive, got {}",
                    self.strength
                ),
            ));
        }
        if self.n1 <= self.n2 || self.n2 < 1 {
            return Err(SimError::config(
                "n1/n2",
                format!(
                    "need n1 > n2 >= 1 for a repulsive force, got {} and {}",
                    self.n1, self.n2
                ),
            ));
        }
        Ok(())
    }
}

/// The BoundaryForces system: adds the repulsion of every virtual type I (or [`Repulsive`])
/// neighbour closer than r0 to the acceleration of each fluid particle. Runs over the neighbour lists, so r0 must not
/// exceed the kernel support (checked at the start).
pub struct LennardJonesForce {
    pub law: LennardJones,
    acc: Vec<Acceleration>,
    out: PairLoop<Acceleration>,
}

impl LennardJonesForce {
    pub fn new(law: LennardJones) -> Self {
        LennardJonesForce {
            law,
            acc: Vec::new(),
            out: PairLoop::default(),
        }
    }
}

impl System for LennardJonesForce {
    fn name(&self) -> &str {
        "lennard_jones"
    }
    fn start(&mut self, _world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.law.check()?;
        let support = res.expect::<Kernel>().support();
        if self.law.r0 > support {
            return Err(SimError::config(
                "r0",
                format!(
                    "the Lennard-Jones cut-off {} m is beyond the kernel support {support} m: \
                     the neighbour lists would miss wall particles within r0",
                    self.law.r0
                ),
            ));
        }
        Ok(())
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let ns = res.expect::<NeighbourState>();
        let frame = &ns.frame;
        let mut wall = frame.mask::<VirtualTypeI>(world);
        for (w, r) in wall.iter_mut().zip(frame.mask::<Repulsive>(world)) {
            *w |= r;
        }
        frame.gather_into(world, &mut self.acc, Acceleration(DVec2::ZERO));
        let sum = Repulsion {
            law: self.law,
            wall: &wall,
            acc: &self.acc,
        };
        self.out
            .run::<Fluid, _>(world, ns, Initial::Current(Acceleration(DVec2::ZERO)), &sum);
        Ok(())
    }
}

/// Each fluid particle's acceleration plus the repulsion of its wall neighbours.
struct Repulsion<'a> {
    law: LennardJones,
    wall: &'a [bool],
    acc: &'a [Acceleration],
}

impl PairSum for Repulsion<'_> {
    type Row = DVec2;
    type Out = Acceleration;
    // The wall test first: most neighbours are fluid, and a bool is cheaper than a distance.
    const PAIRS: Pairs = Pairs::Selected;
    // The force acts between fluid and wall particles; the images stand for fluid.
    const IMAGES: bool = false;
    fn start(&self, a: usize) -> DVec2 {
        self.acc[a].0
    }
    fn selects(&self, b: usize) -> bool {
        self.wall[b]
    }
    fn pair(&self, f: &mut DVec2, p: &Pair) {
        *f += self.law.acceleration(p.x_ab);
    }
    fn image(&self, _f: &mut DVec2, _im: &Image) {}
    fn finish(&self, f: DVec2, out: &mut Acceleration) {
        *out = Acceleration(f);
    }
}

/// Adds the repulsion to a scene whose virtual type I particles are spawned elsewhere (e.g. by
/// [`crate::VirtualTypeIPlugin`]).
pub struct LennardJonesPlugin {
    pub law: LennardJones,
}

impl Plugin for LennardJonesPlugin {
    fn name(&self) -> &str {
        "lennard_jones"
    }
    fn requires(&self) -> Vec<Requirement> {
        vec![Requirement::Plugin(NeighbourPlugin::NAME)]
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        self.law.check()?;
        sim.registry_mut().register::<Repulsive>();
        sim.add_system(Stage::BoundaryForces, LennardJonesForce::new(self.law));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repels_inside_r0_and_vanishes_outside() {
        let lj = LennardJones::paper(1.0, 2.0);
        // At r0 the bracket is zero: the force joins the zero outside continuously.
        assert_eq!(lj.acceleration(DVec2::new(1.0, 0.0)), DVec2::ZERO);
        assert_eq!(lj.acceleration(DVec2::new(0.0, 1.5)), DVec2::ZERO);
        // Inside it points from the wall particle to the fluid particle (along x_ab).
        let f = lj.acceleration(DVec2::new(0.0, 0.5));
        assert!(f.x == 0.0 && f.y > 0.0, "{f:?}");
        // D [(2)^12 - 2^4] / 0.5 = 2 (4096 - 16) / 0.5 along y.
        assert!(
            (f.y - 2.0 * (4096.0 - 16.0) / 0.5).abs() < 1e-9 * f.y,
            "{f:?}"
        );
        // Stronger the closer.
        assert!(lj.acceleration(DVec2::new(0.0, 0.4)).y > f.y);
    }

    #[test]
    fn bad_parameters_are_refused_by_name() {
        let e = LennardJones::paper(0.0, 1.0).check().unwrap_err();
        assert!(e.to_string().contains("r0"), "{e}");
        let e = LennardJones::paper(1.0, -1.0).check().unwrap_err();
        assert!(e.to_string().contains("strength"), "{e}");
    }
}
