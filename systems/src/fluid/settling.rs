//! Settling: a damped start, so that water meant to be at rest finds the equilibrium of its own
//! discrete particles and walls before the run proper.
//!
//! A lattice cut to walls at an angle or round a curve is not the discrete equilibrium: it
//! leaves gaps of up to a spacing along the wall, the water falls into them, and the pressure
//! waves of that first settling ring through the tank for seconds in a weakly compressible
//! fluid. Settling damps the fluid's velocities for t < `until`, v <- v / (1 + rate dt) after each
//! step (dynamic relaxation under the scene's own equations and boundary treatment), then lets
//! the fluid go. Adami et al. (2012) ramp the gravity up for the same reason; a damping keeps
//! the hydrostatic initial pressure the scenes start from. The factor is a function of the clock
//! alone, so a resumed run repeats it bit for bit.

use sph_engine::prelude::*;

/// The settling's constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settling {
    /// The damping acts for t < until, s.
    pub until: f64,
    /// The damping rate, 1/s (a velocity left alone falls by e^-rate t).
    pub rate: f64,
}

impl System for Settling {
    fn name(&self) -> &str {
        "settling"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        // After the last pass of the step: the velocities the step ends with.
        let s = res.get::<Substep>().copied().unwrap_or_default();
        if s.index + 1 < s.count.max(1) {
            return Ok(());
        }
        let clock = res.expect::<Clock>();
        if clock.time >= self.until {
            return Ok(());
        }
        let factor = 1.0 / (1.0 + self.rate * clock.dt);
        for (v, _) in world.query_mut::<(&mut Velocity, &Fluid)>() {
            v.0 *= factor;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_at(time: f64) -> f64 {
        let mut world = World::new();
        world.spawn((Fluid, Velocity(DVec2::new(1.0, 0.0))));
        let mut res = Resources::default();
        res.insert(Clock {
            step: 0,
            time,
            dt: 0.01,
        });
        let mut s = Settling {
            until: 0.5,
            rate: 10.0,
        };
        s.run(&mut world, &mut res).unwrap();
        let v = world
            .query_mut::<&Velocity>()
            .into_iter()
            .next()
            .unwrap()
            .0
            .x;
        v
    }

    #[test]
    fn damps_before_its_end_and_not_after() {
        assert!((run_at(0.0) - 1.0 / 1.1).abs() < 1e-15);
        assert_eq!(run_at(0.5), 1.0);
    }
}
