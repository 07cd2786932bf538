//! The Neighbours stage: number the particles (the frame) and build their neighbour lists.

use sph_engine::frame::ParticleFrame;
use sph_engine::neighbours::{CellGrid, NeighbourList};
use sph_engine::prelude::*;

/// The frame and neighbour lists of the current step, shared by every pair loop.
pub struct NeighbourState {
    pub frame: ParticleFrame,
    pub list: NeighbourList,
    /// Search radius (the kernel support).
    pub radius: f64,
    /// Incremented at each rebuild, so that systems caching per-pair data know when to redo it.
    pub version: u64,
}

/// Builds [`NeighbourState`] each step, or once when particles never move.
pub struct NeighbourSearch {
    pub radius: f64,
    /// Particles never move: build once (and again only if particles are added or removed).
    pub static_particles: bool,
}

impl NeighbourSearch {
    fn rebuild(&self, world: &World, res: &mut Resources) {
        let frame = ParticleFrame::build(world);
        let grid = CellGrid::build(&frame.positions, self.radius);
        let list = grid.neighbour_list(&frame.positions, self.radius);
        let version = res.get::<NeighbourState>().map_or(0, |s| s.version + 1);
        res.insert(NeighbourState {
            frame,
            list,
            radius: self.radius,
            version,
        });
    }
}

impl System for NeighbourSearch {
    fn name(&self) -> &str {
        "neighbour_search"
    }

    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.rebuild(world, res);
        Ok(())
    }

    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let current = res
            .get::<NeighbourState>()
            .is_some_and(|s| s.frame.is_current(world));
        if !(self.static_particles && current) {
            self.rebuild(world, res);
        }
        Ok(())
    }
}

/// The plugin form: adds the neighbour search for a given kernel.
pub struct NeighbourPlugin {
    pub kernel: Kernel,
    pub static_particles: bool,
}

impl Plugin for NeighbourPlugin {
    fn name(&self) -> &str {
        "neighbours"
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        sim.resources.insert(self.kernel);
        sim.add_system(
            Stage::Neighbours,
            NeighbourSearch {
                radius: self.kernel.support(),
                static_particles: self.static_particles,
            },
        );
        Ok(())
    }
}
