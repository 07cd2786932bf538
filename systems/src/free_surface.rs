//! Free-surface detection (State stage, after the equation of state): a fluid particle is on
//! the free surface when the divergence of position,
//!
//!   div r_a = -sum_b V_b r_ab^2 F_ab   (= sum_b V_b (x_b - x_a) . grad_a W_ab),
//!
//! falls below a threshold (about 2 inside a full 2D support, about 1 on a flat surface;
//! Lee et al. 2008 use 1.5). Walls as planes cut the support too but are no free surface: the
//! sum runs over the wall images where there are some ([`crate::boundary::wall_images`]); without them a
//! particle at a plane wall is marked. Where the scene asks, P = 0 (the paper's dam break) or
//! P >= 0 is imposed on the marked particles.

use crate::fluid::FluidPlugin;
use crate::images::Image;
use crate::neighbours::{NeighbourPlugin, NeighbourState, Pair};
use crate::pair_sum::{Initial, PairLoop, PairSum, Pairs};
use serde::{Deserialize, Serialize};
use sph_engine::prelude::*;

/// What the marking does to the pressure of a marked particle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SurfacePressure {
    /// Mark only.
    Keep,
    /// P = 0 (the paper's dam break). Marked particles then push each other by viscosity
    /// only, so a thin sheet (the toe of a surge, a few particles thick, all marked) can
    /// clump: see the dam-break study.
    Zero,
    /// P = max(P, 0): no tension at the surface, but a compressed surface particle still
    /// pushes back.
    NoTension,
}

pub struct FreeSurfacePlugin {
    /// Marked when div r is below this (1.5 is usual in 2D).
    pub threshold: f64,
    pub pressure: SurfacePressure,
    /// Steps between markings when the pressure is kept (the marks are then for the log and
    /// the viewer only: mark on the logged steps); a pressure condition marks every step.
    pub every: u64,
}

impl FreeSurfacePlugin {
    /// The component a fluid particle needs to take part.
    pub fn component() -> FreeSurface {
        FreeSurface::default()
    }
}

impl Plugin for FreeSurfacePlugin {
    fn name(&self) -> &str {
        "free_surface"
    }
    fn requires(&self) -> Vec<Requirement> {
        let mut needs = vec![Requirement::Plugin(NeighbourPlugin::NAME)];
        if self.pressure != SurfacePressure::Keep {
            // The pressure condition must follow the equation of state in the State stage.
            needs.push(Requirement::After(FluidPlugin::NAME));
        }
        needs
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        if !(self.threshold > 0.0 && self.threshold < 3.0) {
            return Err(SimError::config(
                "free_surface_threshold",
                format!(
                    "must lie between 0 and 3 (2 is a full 2D support), got {}",
                    self.threshold
                ),
            ));
        }
        sim.add_system(
            Stage::State,
            FreeSurfaceDetection {
                threshold: self.threshold,
                pressure: self.pressure,
                every: if self.pressure == SurfacePressure::Keep {
                    self.every.max(1)
                } else {
                    1
                },
                state: PairLoop::default(),
            },
        );
        Ok(())
    }
}

struct FreeSurfaceDetection {
    threshold: f64,
    pressure: SurfacePressure,
    every: u64,
    state: PairLoop<FreeSurface>,
}

impl System for FreeSurfaceDetection {
    fn name(&self) -> &str {
        "free_surface"
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        // Pressures at the start already obey the surface condition.
        if res.contains::<NeighbourState>() {
            self.mark(world, res);
        }
        Ok(())
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        // The clock has not advanced yet: mark on the steps whose end state is logged.
        if (res.expect::<Clock>().step + 1).is_multiple_of(self.every) {
            self.mark(world, res);
        }
        Ok(())
    }
}

impl FreeSurfaceDetection {
    /// Mark the particles (from the positions of the step's start) and apply the pressure rule.
    fn mark(&mut self, world: &mut World, res: &mut Resources) {
        let ns = res.expect::<NeighbourState>();
        let frame = &ns.frame;
        let rho = frame.gather(world, Density(1.0));
        let mass = frame.gather(world, Mass(0.0));
        let vol: Vec<f64> = rho.iter().zip(&mass).map(|(r, m)| m.0 / r.0).collect();
        let sum = PositionDivergence {
            vol: &vol,
            threshold: self.threshold,
        };
        let state = self.state.run::<FreeSurface, _>(
            world,
            ns,
            Initial::Value(FreeSurface::default()),
            &sum,
        );
        // Counted on the owned particles (all of them in a single process).
        let marked = match frame.owned(world) {
            None => state.iter().filter(|s| s.on_surface).count(),
            Some(owned) => state
                .iter()
                .zip(&owned)
                .filter(|(s, &o)| o && s.on_surface)
                .count(),
        };
        if self.pressure != SurfacePressure::Keep {
            let floor_only = self.pressure == SurfacePressure::NoTension;
            for (p, s) in world.query_mut::<(&mut Pressure, &FreeSurface)>() {
                if s.on_surface && !(floor_only && p.0 > 0.0) {
                    p.0 = 0.0;
                }
            }
        }
        res.expect_mut::<Stats>()
            .set("free_surface_particles", marked as f64);
    }
}

/// div r_a = -sum_b V_b r_ab^2 F_ab over a's neighbours and wall images, and the mark.
struct PositionDivergence<'a> {
    vol: &'a [f64],
    threshold: f64,
}

impl PairSum for PositionDivergence<'_> {
    type Row = f64;
    type Out = FreeSurface;
    const PAIRS: Pairs = Pairs::Gradients;
    const IMAGES: bool = true;
    fn start(&self, _a: usize) -> f64 {
        0.0
    }
    fn pair(&self, div: &mut f64, p: &Pair) {
        *div -= self.vol[p.b] * p.x_ab.length_squared() * p.f;
    }
    fn image(&self, div: &mut f64, im: &Image) {
        *div -= self.vol[im.b as usize] * im.delta.length_squared() * im.f;
    }
    fn finish(&self, div: f64, out: &mut FreeSurface) {
        *out = FreeSurface {
            divergence: div,
            on_surface: div < self.threshold,
        };
    }
}
