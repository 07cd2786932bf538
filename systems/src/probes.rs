//! Point probes: the fluid's pressure and velocity at fixed points, as the pressure sensors of
//! a dam-break experiment read them, every `every` steps into the stats channel as
//! `probe_<i>_p`, `probe_<i>_u` and `probe_<i>_v`.
//!
//! Each value is the moving-least-squares fit of the fluid particles within the kernel's support
//! of the point, of the first order ([`PointFit::at`], exact for a linear field) or, with
//! [`FitOrder::Second`], of the second ([`PointFit::second_order_at`], exact for a quadratic
//! one); both hold on a wall or at the free surface, where a Shepard average is biased by the
//! cut support. Where a field peaks at a wall (a stagnation point) the first-order fit reads
//! the peak low by O(h^2): a resolution study should compare the two. The pressure is the
//! equation of state's (the physical pressure, whichever pressure the momentum equation uses:
//! the modified pressure and a background pressure are left out). A point with no fluid near
//! (a dry sensor) reads zero. The fit is of the state after the step: the particles' positions
//! and values then (found through the last neighbour search's grid, which they have moved less
//! than the skin from).

use crate::boundary::mls::{anchored_gradient, PointFit};
use crate::fluid::FluidParams;
use crate::neighbours::{NeighbourPlugin, NeighbourState};
use serde::{Deserialize, Serialize};
use sph_engine::prelude::*;

/// The order of the fit with which probes and wall forces read the fluid.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FitOrder {
    /// First-order moving least squares: exact for linear fields, the least noisy.
    #[default]
    First,
    /// Second-order: exact for quadratic fields; about twice the noise of the first order
    /// where the support is one-sided (measured round the DFG cylinder).
    Second,
}

impl FitOrder {
    /// The name as a scene spells it.
    pub fn name(self) -> &'static str {
        match self {
            FitOrder::First => "first",
            FitOrder::Second => "second",
        }
    }
}

/// The stats keys of probe i: pressure, velocity x and y.
pub fn probe_keys(i: usize) -> [String; 3] {
    [
        format!("probe_{i}_p"),
        format!("probe_{i}_u"),
        format!("probe_{i}_v"),
    ]
}

/// What the fluid particles carry, in frame order, for fits of their fields.
pub struct FluidColumns {
    /// Where the particles are after the step (the neighbour search's frame holds where
    /// they were at the step's last pass): the fit is of the state the step ends in, which
    /// is also all that a distributed run's gathered scene knows.
    pub position: Vec<DVec2>,
    pub fluid: Vec<bool>,
    pub mass: Vec<Mass>,
    pub rho: Vec<Density>,
    pub velocity: Vec<Velocity>,
}

impl FluidColumns {
    pub fn gather(world: &World, ns: &NeighbourState) -> Self {
        let frame = &ns.frame;
        FluidColumns {
            position: frame
                .gather(world, Position(DVec2::ZERO))
                .iter()
                .map(|x| x.0)
                .collect(),
            fluid: frame.mask::<Fluid>(world),
            mass: frame.gather(world, Mass(0.0)),
            rho: frame.gather(world, Density(0.0)),
            velocity: frame.gather(world, Velocity(DVec2::ZERO)),
        }
    }

    /// What a fit reads of the particles.
    fn columns(&self) -> (&[DVec2], &[bool], &[Mass], &[Density]) {
        (&self.position, &self.fluid, &self.mass, &self.rho)
    }

    /// The first-order fit at x.
    pub fn fit(&self, ns: &NeighbourState, x: DVec2) -> PointFit {
        PointFit::at(ns, &ns.kernel, x, self.columns())
    }

    /// The fit of that order at x.
    pub fn fit_of(&self, order: FitOrder, ns: &NeighbourState, x: DVec2) -> PointFit {
        match order {
            FitOrder::First => self.fit(ns, x),
            FitOrder::Second => PointFit::second_order_at(ns, &ns.kernel, x, self.columns()),
        }
    }

    /// The weights of the second-order gradient at x where the field's value is known
    /// ([`anchored_gradient`]).
    pub fn anchored(&self, ns: &NeighbourState, x: DVec2) -> Option<Vec<(usize, DVec2)>> {
        anchored_gradient(ns, &ns.kernel, x, self.columns())
    }
}

/// The Diagnostics-stage system.
pub struct Probes {
    pub points: Vec<DVec2>,
    pub every: u64,
    pub fit: FitOrder,
}

impl Probes {
    /// (pressure, velocity) at every point.
    pub fn read(&self, world: &World, res: &Resources) -> Vec<(f64, DVec2)> {
        let ns = res.expect::<NeighbourState>();
        let params = res.expect::<FluidParams>();
        let cols = FluidColumns::gather(world, ns);
        self.points
            .iter()
            .map(|&x| {
                let fit = cols.fit_of(self.fit, ns, x);
                let p = fit.value(|j| params.eos(cols.rho[j].0));
                let v = DVec2::new(
                    fit.value(|j| cols.velocity[j].0.x),
                    fit.value(|j| cols.velocity[j].0.y),
                );
                (p, v)
            })
            .collect()
    }

    fn update(&self, world: &World, res: &mut Resources) {
        let values = self.read(world, res);
        let s = res.expect_mut::<Stats>();
        for (i, (p, v)) in values.into_iter().enumerate() {
            let [kp, ku, kv] = probe_keys(i);
            s.set(&kp, p);
            s.set(&ku, v.x);
            s.set(&kv, v.y);
        }
    }
}

impl System for Probes {
    fn name(&self) -> &str {
        "probes"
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
