//! Periodic boundaries (the paper's section 3.3: where a boundary is open, periodicity keeps the
//! particles in the domain). Positions wrap after each step and the neighbour search sees across
//! the seam through wrapped cell indices: no particle is copied, however wide the domain.

use sph_engine::cell_grid::Periodicity;
use sph_engine::prelude::*;

/// Wraps every position into the periodic domain (BoundaryPost).
pub struct PeriodicWrap {
    pub periodicity: Periodicity,
}

impl System for PeriodicWrap {
    fn name(&self) -> &str {
        "periodic_wrap"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn run(&mut self, world: &mut World, _res: &mut Resources) -> SimResult<()> {
        for x in world.query_mut::<&mut Position>() {
            x.0 = self.periodicity.wrap(x.0);
        }
        Ok(())
    }
}

/// Makes the given directions periodic: the neighbour search reads the `Periodicity` resource.
/// Add it before the neighbour plugin's first step (any order of `add_plugin` works).
pub struct PeriodicPlugin {
    pub periodicity: Periodicity,
}

impl Plugin for PeriodicPlugin {
    fn name(&self) -> &str {
        "periodic"
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        sim.resources.insert(self.periodicity);
        // Particles spawned outside the periodic range start wrapped.
        for x in sim.world.query_mut::<&mut Position>() {
            x.0 = self.periodicity.wrap(x.0);
        }
        sim.add_system(
            Stage::BoundaryPost,
            PeriodicWrap {
                periodicity: self.periodicity,
            },
        );
        Ok(())
    }
}
