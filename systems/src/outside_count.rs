//! The leak check of a closed scene (Diagnostics): the fluid particles outside a region,
//! counted every step, and the most at once so far. Cheap enough for every step (one pass over
//! the positions); the energies and the like are left to the stats steps. In a distributed run
//! it runs on every process over the particles each owns, the counts summed (exact).

use sph_engine::log::LoggedStats;
use sph_engine::prelude::*;
use sph_engine::reduction;

/// Whether a position is inside the region (a NaN one is not: make the test fail on it).
pub type Inside = Box<dyn Fn(DVec2) -> bool + Send>;

pub struct OutsideCount {
    /// The stats keys of the count now and of the most at once.
    pub keys: (&'static str, &'static str),
    pub inside: Inside,
    pub most: u64,
}

impl OutsideCount {
    pub fn new(keys: (&'static str, &'static str), inside: Inside) -> Self {
        OutsideCount {
            keys,
            inside,
            most: 0,
        }
    }

    fn count(&mut self, world: &World, res: &mut Resources) {
        let own = world
            .query::<(&Position, &Fluid)>()
            .without::<&Halo>()
            .iter()
            .filter(|(x, _)| !(self.inside)(x.0))
            .count() as u64;
        let now = reduction::count(res, own);
        self.most = self.most.max(now);
        let s = res.expect_mut::<Stats>();
        s.set(self.keys.0, now as f64);
        s.set(self.keys.1, self.most as f64);
    }
}

impl System for OutsideCount {
    fn name(&self) -> &str {
        "outside_count"
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        // A resumed run goes on from the most its log had seen.
        if let Some(m) = res.get::<LoggedStats>().and_then(|l| l.last(self.keys.1)) {
            self.most = m as u64;
        }
        self.count(world, res);
        Ok(())
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.count(world, res);
        Ok(())
    }
    fn on_every_process(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_the_fluid_outside_now_and_keeps_the_most() {
        let mut world = World::new();
        let e: Vec<_> = [0.5, 1.5, f64::NAN]
            .iter()
            .map(|&x| world.spawn((Position(DVec2::new(x, 0.5)), Fluid)))
            .collect();
        world.spawn((Position(DVec2::new(3.0, 0.5)),)); // not fluid: not counted
        let mut res = Resources::default();
        res.insert(Stats::default());
        let mut c = OutsideCount::new(("out", "out_max"), Box::new(|x| x.x >= 0.0 && x.x <= 1.0));
        c.start(&mut world, &mut res).unwrap();
        let read = |res: &Resources| {
            let s = res.expect::<Stats>();
            (s.get("out").unwrap(), s.get("out_max").unwrap())
        };
        assert_eq!(read(&res), (2.0, 2.0)); // 1.5 and the NaN
        world.get::<&mut Position>(e[1]).unwrap().0.x = 0.7;
        c.run(&mut world, &mut res).unwrap();
        assert_eq!(read(&res), (1.0, 2.0));
    }
}
