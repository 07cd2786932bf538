//! A uniform background pressure added to the equation of state, P = P_Tait(rho) + P_b, as a
//! State-stage system for closed domains (no free surface).
//!
//! In the symmetric pressure term of the momentum equation, negative pressures attract particles
//! to one another and to pressure-carrying walls (the tensile instability): in a lid-driven
//! cavity the fluid under the lid's upstream corner goes into tension and is sucked into the
//! wall. A background pressure larger than the dynamic pressure range keeps every pressure
//! positive; on a complete kernel support it exerts no net force (sum_b m_b grad W = 0 on a
//! uniform lattice), and where particles bunch it pushes them apart. (Morris et al. 1997 use
//! P = c^2 rho, i.e. P_b = c^2 rho0, for their low-Re flows.)
//!
//! Add it after the fluid plugin (the start checks it): it must run after the equation of state
//! within the stage. It
//! writes P_Tait(rho) + P_b itself (not P += P_b), so running it twice in a pass is harmless.

use crate::fluid::{FluidParams, FluidPlugin};
use sph_engine::prelude::*;

/// The background pressure P_b, Pa (a resource, for the systems that form wall pressures).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BackgroundPressure(pub f64);

pub struct AddBackgroundPressure {
    pub pressure: f64,
}

impl System for AddBackgroundPressure {
    fn name(&self) -> &str {
        "background_pressure"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn requires(&self) -> Vec<Requirement> {
        // It must follow the equation of state in the State stage.
        vec![Requirement::After(FluidPlugin::NAME)]
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        if !(self.pressure >= 0.0 && self.pressure.is_finite()) {
            return Err(SimError::config(
                "background_pressure",
                format!("must be zero or positive, got {}", self.pressure),
            ));
        }
        res.insert(BackgroundPressure(self.pressure));
        self.run(world, res)
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let f = *res.expect::<FluidParams>();
        let pb = self.pressure;
        for (x, rho, p, _) in
            world.query_mut::<(&Position, &Density, &mut Pressure, &DensityRate)>()
        {
            p.0 = f.pressure_of(rho.0, x.0.y) + pb;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::NeighbourPlugin;

    /// Added before the fluid plugin, it would run before the equation of state and its
    /// pressure be overwritten: the scene is refused at the start.
    #[test]
    fn added_before_the_fluid_it_is_refused() {
        let mut sim = Simulation::new();
        sim.add_plugin(&NeighbourPlugin {
            kernel: Kernel::with_support(KernelKind::Cubic, 0.05),
            static_particles: false,
            skin: 0.2,
        })
        .unwrap();
        sim.add_system(Stage::State, AddBackgroundPressure { pressure: 1.0 });
        sim.add_plugin(&FluidPlugin::default()).unwrap();
        let err = sim.start().unwrap_err();
        assert!(
            err.to_string().starts_with(
                "system `background_pressure` needs to be added after the plugin `fluid`"
            ),
            "{err}"
        );
    }
}
