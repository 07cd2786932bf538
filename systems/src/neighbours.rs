//! The Neighbours stage: number the particles (the frame) and build their neighbour lists.

use sph_engine::frame::ParticleFrame;
use sph_engine::neighbours::{CellGrid, NeighbourList, Periodicity};
use sph_engine::prelude::*;

/// The frame and neighbour lists of the current step, shared by every pair loop.
pub struct NeighbourState {
    pub frame: ParticleFrame,
    pub list: NeighbourList,
    /// The cell grid the lists came from, for queries at arbitrary points (probes, ghost images).
    pub grid: CellGrid,
    /// Kernel gradient factor F = (dW/dr)/r of each pair, in list order: grad_a W_ab = x_ab F.
    /// Computed once per rebuild and shared by every pair loop of the step.
    pub pair_f: Vec<f64>,
    /// Periodic directions (none for most scenes): pair differences use the minimum image.
    pub periodicity: Periodicity,
    /// Search radius (the kernel support).
    pub radius: f64,
    /// Incremented at each rebuild, so that systems caching per-pair data know when to redo it.
    pub version: u64,
}

impl NeighbourState {
    /// x_a - x_b for frame indices a and b.
    #[inline]
    pub fn delta(&self, a: usize, b: usize) -> DVec2 {
        self.periodicity
            .delta(self.frame.positions[a], self.frame.positions[b])
    }

    /// The neighbours of `a` with their kernel gradient factors F.
    #[inline]
    pub fn pairs(&self, a: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (s, e) = (
            self.list.offsets[a] as usize,
            self.list.offsets[a + 1] as usize,
        );
        self.list.indices[s..e]
            .iter()
            .map(|&b| b as usize)
            .zip(self.pair_f[s..e].iter().copied())
    }

    /// Call `f(j, x - x_j)` for every particle j within the search radius of the point `x`.
    pub fn for_each_near(&self, x: DVec2, mut f: impl FnMut(usize, DVec2)) {
        let r2 = self.radius * self.radius;
        let x = self.periodicity.wrap(x);
        self.grid.for_each_candidate(x, |j| {
            let d = self.periodicity.delta(x, self.frame.positions[j as usize]);
            if d.length_squared() < r2 {
                f(j as usize, d);
            }
        });
    }
}

/// Builds [`NeighbourState`] each step, or once when particles never move.
pub struct NeighbourSearch {
    pub kernel: Kernel,
    /// Particles never move: build once (and again only if particles are added or removed).
    pub static_particles: bool,
}

impl NeighbourSearch {
    fn rebuild(&self, world: &World, res: &mut Resources) -> SimResult<()> {
        let radius = self.kernel.support();
        let periodicity = res.get::<Periodicity>().copied().unwrap_or_default();
        let frame = ParticleFrame::build(world);
        let grid = if periodicity.is_none() {
            CellGrid::build(&frame.positions, radius)
        } else {
            CellGrid::build_periodic(&frame.positions, radius, periodicity)
                .map_err(|m| SimError::config("periodicity", m))?
        };
        let kernel = self.kernel;
        let (list, pair_f) =
            grid.neighbour_list_with_values(&frame.positions, radius, |r| kernel.f_over_r(r));
        let version = res.get::<NeighbourState>().map_or(0, |s| s.version + 1);
        res.insert(NeighbourState {
            frame,
            list,
            grid,
            pair_f,
            periodicity,
            radius,
            version,
        });
        Ok(())
    }
}

impl System for NeighbourSearch {
    fn name(&self) -> &str {
        "neighbour_search"
    }

    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.rebuild(world, res)
    }

    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let current = res
            .get::<NeighbourState>()
            .is_some_and(|s| s.frame.is_current(world));
        if !(self.static_particles && current) {
            self.rebuild(world, res)?;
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
                kernel: self.kernel,
                static_particles: self.static_particles,
            },
        );
        Ok(())
    }
}
