//! The Neighbours stage: number the particles (the frame) and build their neighbour lists.

use rayon::prelude::*;
use sph_engine::cell_grid::{CellGrid, NeighbourList, Periodicity};
use sph_engine::frame::ParticleFrame;
use sph_engine::prelude::*;

/// The frame and neighbour lists of the current step, shared by every pair loop.
pub struct NeighbourState {
    pub frame: ParticleFrame,
    /// Candidate lists: every pair closer than the support plus the Verlet skin at the last
    /// rebuild, each row sorted by the particles' ids. Pair loops go through [`NeighbourState::pairs`], which
    /// keeps the pairs within the support.
    pub list: NeighbourList,
    /// The cell grid the lists came from, for queries at arbitrary points (probes, ghost images).
    pub grid: CellGrid,
    /// The kernel the pair factors are evaluated with.
    pub kernel: Kernel,
    /// Mirror images across wall planes, per particle (empty without such walls); rebuilt
    /// each step by [`crate::boundary::wall_images::WallImageBuilder`].
    pub images: crate::images::ImagePairs,
    /// Periodic directions (none for most scenes): pair differences use the minimum image.
    pub periodicity: Periodicity,
    /// The kernel support (the lists may hold pairs beyond it: the skin).
    pub radius: f64,
    /// Incremented at each rebuild, so that systems caching per-pair data know when to redo it.
    pub version: u64,
    /// The Verlet skin (m): until the next rebuild no particle moves more than half of it
    /// from where it was at the last one.
    pub skin: f64,
    /// Incremented at each rebuild of the lists only (not at each refresh, as `version` is), so
    /// that systems caching per-list data (candidates within support + skin) know when to redo it.
    pub builds: u64,
    /// The particles never move: the lists are built once (no rebuild is counted).
    pub static_particles: bool,
}

/// One pair (a, b) within the kernel support: b, x_ab = x_a - x_b, and the kernel gradient
/// factor F = (dW/dr)/r, so that grad_a W_ab = x_ab F.
#[derive(Clone, Copy, Debug, Default)]
pub struct Pair {
    pub b: usize,
    pub x_ab: DVec2,
    pub r: f64,
    pub f: f64,
}

impl NeighbourState {
    /// x_a - x_b for frame indices a and b.
    #[inline]
    pub fn delta(&self, a: usize, b: usize) -> DVec2 {
        self.periodicity
            .delta(self.frame.positions[a], self.frame.positions[b])
    }

    /// Whether a pair at squared distance r2 takes part: 0 < r < support. The one definition
    /// of the pair set, shared by every accessor below.
    #[inline]
    pub fn in_support(&self, r2: f64) -> bool {
        r2 > 0.0 && r2 < self.radius * self.radius
    }

    /// The pairs of `a` within the support (0 < r < support), in the order of the rows (by id). The
    /// factors are evaluated here, in the loop that uses them: storing them per step cost more
    /// than the square roots (a pass writing every pair, and a second one dropping the skin).
    #[inline]
    pub fn pair_rows(&self, a: usize) -> impl Iterator<Item = Pair> + '_ {
        let xa = self.frame.positions[a];
        self.list.of(a).iter().filter_map(move |&b| {
            let b = b as usize;
            let x_ab = self.periodicity.delta(xa, self.frame.positions[b]);
            let r2 = x_ab.length_squared();
            self.in_support(r2).then(|| {
                let r = r2.sqrt();
                Pair {
                    b,
                    x_ab,
                    r,
                    f: self.kernel.f_over_r(r),
                }
            })
        })
    }

    /// The neighbours b of `a` within the support (those of [`NeighbourState::pair_rows`]),
    /// without their kernel factors.
    #[inline]
    pub fn neighbours(&self, a: usize) -> impl Iterator<Item = usize> + '_ {
        let xa = self.frame.positions[a];
        self.list
            .of(a)
            .iter()
            .map(|&b| b as usize)
            .filter(move |&b| {
                let r2 = self
                    .periodicity
                    .delta(xa, self.frame.positions[b])
                    .length_squared();
                self.in_support(r2)
            })
    }

    /// The neighbours b of `a` within the support with their distances r (for sums of W
    /// alone: no gradient factor is evaluated).
    #[inline]
    pub fn distances(&self, a: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let xa = self.frame.positions[a];
        self.list.of(a).iter().filter_map(move |&b| {
            let b = b as usize;
            let r2 = self
                .periodicity
                .delta(xa, self.frame.positions[b])
                .length_squared();
            self.in_support(r2).then(|| (b, r2.sqrt()))
        })
    }

    /// The pairs of [`NeighbourState::pair_rows`], written into `buf` (reused from row to
    /// row; the slice returned holds this row). For the hot pair loops: the candidates are
    /// filtered without a branch (a skin pair would otherwise cost a misprediction) and the
    /// square roots and kernel factors are then taken in one tight loop.
    #[inline]
    pub fn pairs_into<'b>(&self, a: usize, buf: &'b mut Vec<Pair>) -> &'b [Pair] {
        let pairs = self.distances_into(a, buf);
        for p in pairs.iter_mut() {
            p.f = self.kernel.f_over_r(p.r);
        }
        pairs
    }

    /// The pairs of `a` within the support as [`NeighbourState::pairs_into`] writes them, but
    /// without their kernel factors (f = 0): for sums of W alone.
    #[inline]
    pub fn distances_into<'b>(&self, a: usize, buf: &'b mut Vec<Pair>) -> &'b mut [Pair] {
        let pairs = self.candidates_into(a, buf);
        for p in pairs.iter_mut() {
            p.r = p.r.sqrt();
        }
        pairs
    }

    /// The pairs of `a` within the support as [`NeighbourState::distances_into`] writes them,
    /// but with r^2 in `r` (for a loop that takes the square roots itself).
    #[inline]
    pub fn candidates_into<'b>(&self, a: usize, buf: &'b mut Vec<Pair>) -> &'b mut [Pair] {
        let row = self.list.of(a);
        if buf.len() < row.len() {
            buf.resize(row.len(), Pair::default());
        }
        let xa = self.frame.positions[a];
        // Two copies of the filter, chosen once per row: the plain difference for scenes
        // without periodic axes (nearly all), so that its loop does not test the axes at every
        // candidate (the compiler hoisted those tests out of the loop in some builds and not in
        // others: 15 % more instructions in this function when it did not).
        let k = if self.periodicity.is_none() {
            self.filter_row(row, buf, |xb| xa - xb)
        } else {
            self.filter_row(row, buf, |xb| self.periodicity.delta(xa, xb))
        };
        &mut buf[..k]
    }

    /// Writes the candidates of `row` within the support to the front of `buf` (with r^2 in
    /// `r`) and returns how many there are. `delta` gives x_a - x_b for b's position.
    #[inline(always)]
    fn filter_row(&self, row: &[u32], buf: &mut [Pair], delta: impl Fn(DVec2) -> DVec2) -> usize {
        let mut k = 0;
        for &b in row {
            let b = b as usize;
            let x_ab = delta(self.frame.positions[b]);
            let r2 = x_ab.length_squared();
            // r is kept as r^2 until the second loop.
            buf[k] = Pair {
                b,
                x_ab,
                r: r2,
                f: 0.0,
            };
            k += usize::from(self.in_support(r2));
        }
        k
    }

    /// The neighbours of `a` with their kernel gradient factors F.
    #[inline]
    pub fn pairs(&self, a: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.pair_rows(a).map(|p| (p.b, p.f))
    }

    /// The neighbours of `a` (the pairs of [`NeighbourState::pairs`]) with their kernel values W.
    #[inline]
    pub fn pairs_w(&self, a: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.pair_rows(a).map(|p| (p.b, self.kernel.w(p.r)))
    }

    /// Call `f(j, x - x_j)` for every particle j within the search radius of the point `x`.
    pub fn for_each_near(&self, x: DVec2, f: impl FnMut(usize, DVec2)) {
        self.for_each_near_in(x, &self.frame.positions, f)
    }

    /// As [`NeighbourState::for_each_near`], the particles at `positions` (in frame order):
    /// where they are now, after the step, which is less than the skin from where the grid
    /// was built (so none within the radius is missed).
    pub fn for_each_near_in(&self, x: DVec2, positions: &[DVec2], mut f: impl FnMut(usize, DVec2)) {
        let r2 = self.radius * self.radius;
        let x = self.periodicity.wrap(x);
        self.grid.for_each_candidate(x, |j| {
            let d = self.periodicity.delta(x, positions[j as usize]);
            if d.length_squared() < r2 {
                f(j as usize, d);
            }
        });
    }
}

/// Builds [`NeighbourState`]: once when particles never move; otherwise as a Verlet list. The
/// lists hold every pair closer than support + skin and are rebuilt only when some particle has
/// moved more than skin/2 since the last build (so no pair can have come within the support
/// unseen). Each particle's list is sorted by id and the pairs beyond the support are
/// skipped: sums do not depend on when the list was built, so a run restored from a log
/// continues bit for bit.
pub struct NeighbourSearch {
    pub kernel: Kernel,
    /// Particles never move: build once (and again only if particles are added or removed).
    pub static_particles: bool,
    /// Verlet skin, m (0: rebuild every step).
    pub skin: f64,
    /// Positions at the last build.
    anchor: Vec<DVec2>,
    /// Full rebuilds after the first (logged as the `neighbour_rebuilds` stat).
    rebuilds: u64,
    /// The [`StructureEpoch`] at the last build: the lists are stale once it moves on.
    epoch: StructureEpoch,
}

impl NeighbourSearch {
    pub fn new(kernel: Kernel, static_particles: bool, skin: f64) -> Self {
        NeighbourSearch {
            kernel,
            static_particles,
            skin,
            anchor: Vec::new(),
            rebuilds: 0,
            epoch: StructureEpoch::default(),
        }
    }

    fn rebuild(&mut self, world: &World, res: &mut Resources) -> SimResult<()> {
        let radius = self.kernel.support();
        let list_radius = radius + self.skin;
        let periodicity = res.get::<Periodicity>().copied().unwrap_or_default();
        let frame = ParticleFrame::build(world);
        let grid = if periodicity.is_none() {
            CellGrid::build(&frame.positions, list_radius)
        } else {
            CellGrid::build_periodic(&frame.positions, list_radius, periodicity)
                .map_err(|m| SimError::config("periodicity", m))?
        };
        let mut list = grid.neighbour_list(&frame.positions, list_radius);
        sort_rows(&mut list, &frame);
        let (version, builds) = res
            .get::<NeighbourState>()
            .map_or((0, 0), |s| (s.version + 1, s.builds + 1));
        self.anchor.clone_from(&frame.positions);
        self.epoch = res.get::<StructureEpoch>().copied().unwrap_or_default();
        res.insert(NeighbourState {
            frame,
            list,
            grid,
            kernel: self.kernel,
            images: Default::default(),
            periodicity,
            radius,
            version,
            skin: self.skin,
            builds,
            static_particles: self.static_particles,
        });
        Ok(())
    }

    /// Move the frame to the current positions; false if a particle moved too far for the
    /// lists to stay complete.
    fn refresh(&mut self, world: &World, res: &mut Resources) -> bool {
        let epoch = res.get::<StructureEpoch>().copied().unwrap_or_default();
        let Some(ns) = res.get_mut::<NeighbourState>() else {
            return false;
        };
        if self.skin <= 0.0 || epoch != self.epoch || !ns.frame.is_current(world) {
            return false;
        }
        ns.frame.refresh_positions(world);
        let limit = 0.25 * self.skin * self.skin;
        let moved_far = ns
            .frame
            .positions
            .iter()
            .zip(&self.anchor)
            .any(|(&x, &x0)| !(ns.periodicity.delta(x, x0).length_squared() <= limit));
        if moved_far {
            return false;
        }
        ns.version += 1;
        true
    }
}

/// Sort each particle's neighbours by their ids: the summation order then depends on the set
/// of neighbours only, not on when the lists were built or where the particles are stored.
fn sort_rows(list: &mut NeighbourList, frame: &ParticleFrame) {
    let offsets = &list.offsets;
    let mut rest: &mut [u32] = &mut list.indices;
    let mut rows: Vec<&mut [u32]> = Vec::with_capacity(offsets.len());
    for w in offsets.windows(2) {
        let (row, tail) = rest.split_at_mut((w[1] - w[0]) as usize);
        rows.push(row);
        rest = tail;
    }
    rows.par_iter_mut()
        .with_min_len(256)
        .for_each(|r| frame.sort_row(r));
}

impl System for NeighbourSearch {
    fn name(&self) -> &str {
        "neighbour_search"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Reads
    }

    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.rebuild(world, res)
    }

    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        if self.static_particles {
            let current = res
                .get::<NeighbourState>()
                .is_some_and(|s| s.frame.is_current(world));
            if !current {
                self.rebuild(world, res)?;
            }
            return Ok(());
        }
        if !self.refresh(world, res) {
            self.rebuild(world, res)?;
            self.rebuilds += 1;
            res.expect_mut::<Stats>()
                .set("neighbour_rebuilds", self.rebuilds as f64);
        }
        Ok(())
    }
}

/// The plugin form: adds the neighbour search for a given kernel.
pub struct NeighbourPlugin {
    pub kernel: Kernel,
    pub static_particles: bool,
    /// Verlet skin as a fraction of the kernel support (0: rebuild every step; 0.2 suits
    /// fluids: lists about 44 % longer, rebuilt every few steps).
    pub skin: f64,
}

impl NeighbourPlugin {
    /// The plugin's name, for the requirements of the plugins that need it.
    pub const NAME: &'static str = "neighbours";
}

impl Plugin for NeighbourPlugin {
    fn name(&self) -> &str {
        Self::NAME
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        sim.resources.insert(self.kernel);
        sim.add_system(
            Stage::Neighbours,
            NeighbourSearch::new(
                self.kernel,
                self.static_particles,
                self.skin * self.kernel.support(),
            ),
        );
        Ok(())
    }
}
