//! Divergence checks (Diagnostics): a non-finite state, a particle far outside the domain, or a
//! density ratio outside [0.5, 2] stops the run, naming the step, the time and the particle (by
//! its id; where several are wrong, the one with the smallest id of the first kind found).

use super::params::FluidParams;
use crate::neighbours::NeighbourState;
use sph_engine::prelude::*;
use sph_engine::reduction;

pub struct DivergenceCheck {
    /// The domain; a particle more than `margin` outside it has escaped.
    pub lo: DVec2,
    pub hi: DVec2,
    pub margin: f64,
}

impl System for DivergenceCheck {
    fn name(&self) -> &str {
        "divergence_check"
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let rho0 = res.expect::<FluidParams>().rho0;
        let clock = *res.expect::<Clock>();
        let Some(ns) = res.get::<NeighbourState>() else {
            return Ok(());
        };
        // The usual case, every particle sound, in one pass over the columns without copying
        // them; only when something is wrong are they gathered to name the particle.
        let (lo, hi) = (self.lo - self.margin, self.hi + self.margin);
        let sound = world
            .query::<(&Position, Option<&Velocity>, Option<&Density>, &DensityRate)>()
            .without::<&Halo>()
            .iter()
            .all(|(x, v, rho, _)| {
                let ratio = rho.map_or(1.0, |r| r.0 / rho0);
                x.0.is_finite()
                    && v.is_none_or(|v| v.0.is_finite())
                    && !(x.0.cmplt(lo).any() || x.0.cmpgt(hi).any())
                    && (0.5..=2.0).contains(&ratio)
            });
        // Distributed: over the particles each process owns, agreed (a process whose own are
        // sound stops too, and process 0 then names the particle from the whole scene).
        if reduction::all(res, sound) {
            return Ok(());
        }
        let frame = &ns.frame;
        let x = frame.gather(world, Position(DVec2::NAN));
        let v = frame.gather(world, Velocity(DVec2::ZERO));
        let rho = frame.gather(world, Density(rho0));
        let evolving = frame.mask::<DensityRate>(world);
        let fail = |i: usize, reason: String| SimError::Diverged {
            step: clock.step,
            time: clock.time,
            particle: frame.id(i),
            reason,
        };
        // A NaN spreads to every neighbour within a step; the particle whose position went bad
        // is the one nearest the cause, so positions are scanned first, then velocities.
        let owned = frame.owned(world);
        let active = frame
            .by_id()
            .filter(|&i| evolving[i] && owned.as_ref().is_none_or(|o| o[i]));
        if let Some(i) = active.clone().find(|&i| !x[i].0.is_finite()) {
            return Err(fail(
                i,
                format!("non-finite position {:?} (velocity {:?})", x[i].0, v[i].0),
            ));
        }
        if let Some(i) = active.clone().find(|&i| !v[i].0.is_finite()) {
            return Err(fail(
                i,
                format!("non-finite velocity {:?} at x = {:?}", v[i].0, x[i].0),
            ));
        }
        for i in active {
            let (p, u, r) = (x[i].0, v[i].0, rho[i].0);
            if !r.is_finite() {
                return Err(fail(i, format!("non-finite density {r} at x = {p:?}")));
            }
            if p.cmplt(self.lo - self.margin).any() || p.cmpgt(self.hi + self.margin).any() {
                return Err(fail(
                    i,
                    format!(
                        "it left the domain [{:?}, {:?}]: x = {p:?}, v = {u:?}",
                        self.lo, self.hi
                    ),
                ));
            }
            let ratio = r / rho0;
            if !(0.5..=2.0).contains(&ratio) {
                return Err(fail(
                    i,
                    format!("density ratio rho/rho0 = {ratio:.4} outside [0.5, 2] at x = {p:?}"),
                ));
            }
        }
        if sound {
            return Err(SimError::Diverged {
                step: clock.step,
                time: clock.time,
                particle: u64::MAX,
                reason: "a particle on another process failed the checks".into(),
            });
        }
        Ok(())
    }
    fn on_every_process(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::NeighbourSearch;

    /// The check names the particle by its id, not by where it is stored: here the particle
    /// with id 1 is stored last (it carries one more component).
    #[test]
    fn names_the_particle_by_its_id() {
        let mut world = World::new();
        for i in 0..4u64 {
            let e = world.spawn((
                Position(DVec2::new(0.1 * i as f64, 0.5)),
                Velocity(DVec2::ZERO),
                Density(1000.0),
                DensityRate(0.0),
                ParticleId(i),
            ));
            if i == 1 {
                world.insert_one(e, Fluid).unwrap();
                world.get::<&mut Velocity>(e).unwrap().0.x = f64::NAN;
            }
        }
        let mut res = Resources::default();
        res.insert(Stats::default());
        res.insert(Clock::default());
        res.insert(FluidParams::default());
        let kernel = Kernel::with_support(KernelKind::Cubic, 0.15);
        NeighbourSearch::new(kernel, true, 0.0)
            .start(&mut world, &mut res)
            .unwrap();
        assert_eq!(res.expect::<NeighbourState>().frame.ids, vec![0, 2, 3, 1]);
        let mut check = DivergenceCheck {
            lo: DVec2::ZERO,
            hi: DVec2::ONE,
            margin: 0.5,
        };
        let err = check.run(&mut world, &mut res).unwrap_err();
        assert!(
            matches!(err, SimError::Diverged { particle: 1, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("particle id 1:"), "{err}");
    }
}
