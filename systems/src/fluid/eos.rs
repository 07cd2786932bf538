//! The State stage: pressure from density by the Tait equation of state.

use super::params::FluidParams;
use sph_engine::prelude::*;

/// Sets `Pressure` of every particle that evolves its density (fluid, dynamic boundary).
pub struct EquationOfState;

impl System for EquationOfState {
    fn name(&self) -> &str {
        "equation_of_state"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.run(world, res)
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let f = *res.expect::<FluidParams>();
        for (x, rho, p, _) in
            world.query_mut::<(&Position, &Density, &mut Pressure, &DensityRate)>()
        {
            p.0 = f.pressure_of(rho.0, x.0.y);
        }
        Ok(())
    }
}
