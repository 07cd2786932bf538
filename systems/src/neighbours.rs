//! The Neighbours stage: number the particles (the frame) and build their neighbour lists.

use rayon::prelude::*;
use sph_engine::frame::ParticleFrame;
use sph_engine::neighbours::{CellGrid, NeighbourList, Periodicity, CHUNK};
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
    /// Kernel value W of each pair, in list order; filled only when a system asked for it by
    /// inserting the [`WantKernelValues`] resource (empty otherwise).
    pub pair_w: Vec<f64>,
    /// Mirror images across wall planes, per particle (empty without such walls); rebuilt
    /// each step by [`crate::wall_images::WallImageBuilder`].
    pub images: crate::wall_images::ImagePairs,
    /// Periodic directions (none for most scenes): pair differences use the minimum image.
    pub periodicity: Periodicity,
    /// The kernel support (lists may hold pairs somewhat beyond it, with F = 0).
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

    /// The neighbours of `a` with their kernel values W (needs [`WantKernelValues`]).
    #[inline]
    pub fn pairs_w(&self, a: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.row_with(a, &self.pair_w)
    }

    /// The neighbours of `a` with their kernel gradient factors F.
    #[inline]
    pub fn pairs(&self, a: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.row_with(a, &self.pair_f)
    }

    /// The neighbours of `a` zipped with a per-pair column in list order.
    #[inline]
    fn row_with<'a>(
        &'a self,
        a: usize,
        column: &'a [f64],
    ) -> impl Iterator<Item = (usize, f64)> + 'a {
        let (s, e) = (
            self.list.offsets[a] as usize,
            self.list.offsets[a + 1] as usize,
        );
        self.list.indices[s..e]
            .iter()
            .map(|&b| b as usize)
            .zip(column[s..e].iter().copied())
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

/// Insert this resource (at build) to have [`NeighbourState::pair_w`] filled each step: the
/// kernel values then cost one polynomial per pair in the pass that already computes r.
#[derive(Clone, Copy, Debug, Default)]
pub struct WantKernelValues;

/// Builds [`NeighbourState`]: once when particles never move; otherwise as a Verlet list. The
/// lists hold every pair closer than support + skin and are rebuilt only when some particle has
/// moved more than skin/2 since the last build (so no pair can have come within the support
/// unseen); in between, only the kernel factors are recomputed. Each particle's list is sorted by
/// index and pairs beyond the support get F = 0, which adds exact zeros: sums do not depend on
/// when the list was built, so a run restored from a log continues bit for bit.
pub struct NeighbourSearch {
    pub kernel: Kernel,
    /// Particles never move: build once (and again only if particles are added or removed).
    pub static_particles: bool,
    /// Verlet skin, m (0: rebuild every step).
    pub skin: f64,
    /// Positions at the last build.
    anchor: Vec<DVec2>,
    /// Index of the reverse of each pair (see `mirror_pairs`).
    mirror: Vec<u32>,
    /// Full rebuilds after the first (logged as the `neighbour_rebuilds` stat).
    rebuilds: u64,
    /// Scratch for `kernel_factors`: F and W of the pairs with a < b.
    half: Vec<f64>,
    half_w: Vec<f64>,
    /// The Verlet lists (support + skin) and their factors; `NeighbourState::list` holds the
    /// pairs within the support only, so that pair loops do no work on the skin.
    verlet: NeighbourList,
}

impl NeighbourSearch {
    pub fn new(kernel: Kernel, static_particles: bool, skin: f64) -> Self {
        NeighbourSearch {
            kernel,
            static_particles,
            skin,
            anchor: Vec::new(),
            mirror: Vec::new(),
            rebuilds: 0,
            half: Vec::new(),
            half_w: Vec::new(),
            verlet: NeighbourList::default(),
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
        let mut verlet = grid.neighbour_list(&frame.positions, list_radius);
        sort_rows(&mut verlet);
        self.mirror = mirror_pairs(&verlet);
        self.verlet = verlet;
        let version = res.get::<NeighbourState>().map_or(0, |s| s.version + 1);
        let mut ns = NeighbourState {
            frame,
            list: NeighbourList::default(),
            grid,
            pair_f: Vec::new(),
            pair_w: Vec::new(),
            images: Default::default(),
            periodicity,
            radius,
            version,
        };
        self.update_pairs(&mut ns, res.contains::<WantKernelValues>());
        self.anchor.clone_from(&ns.frame.positions);
        res.insert(ns);
        Ok(())
    }

    /// Kernel factors of the Verlet pairs at the frame's positions, and the lists of the pairs
    /// within the support.
    fn update_pairs(&mut self, ns: &mut NeighbourState, want_w: bool) {
        let (positions, periodicity) = (&ns.frame.positions, ns.periodicity);
        let delta = |a: usize, b: usize| periodicity.delta(positions[a], positions[b]);
        kernel_factors(
            &self.verlet,
            delta,
            &self.kernel,
            &self.mirror,
            (&mut self.half, want_w.then_some(&mut self.half_w)),
            &mut ns.list,
            (&mut ns.pair_f, want_w.then_some(&mut ns.pair_w)),
        );
    }

    /// Move the frame to the current positions and recompute the kernel factors; false if a
    /// particle moved too far for the lists to stay complete.
    fn refresh(&mut self, world: &World, res: &mut Resources) -> bool {
        let want_w = res.contains::<WantKernelValues>();
        let Some(ns) = res.get_mut::<NeighbourState>() else {
            return false;
        };
        if self.skin <= 0.0 || !ns.frame.is_current(world) {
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
        self.update_pairs(ns, want_w);
        ns.version += 1;
        true
    }
}

/// Sort each particle's neighbours by index: the summation order then depends on the set of
/// neighbours only.
fn sort_rows(list: &mut NeighbourList) {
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
        .for_each(|r| r.sort_unstable());
}

/// For each pair (a, b), the index of (b, a) in the lists (they are symmetric and sorted).
fn mirror_pairs(list: &NeighbourList) -> Vec<u32> {
    let n = list.len();
    let parts: Vec<Vec<u32>> = (0..n)
        .into_par_iter()
        .step_by(CHUNK)
        .map(|start| {
            let end = (start + CHUNK).min(n);
            let mut out = Vec::new();
            for a in start..end {
                for &b in list.of(a) {
                    let row = list.of(b as usize);
                    let k = row
                        .binary_search(&(a as u32))
                        .expect("neighbour lists are symmetric");
                    out.push(list.offsets[b as usize] + k as u32);
                }
            }
            out
        })
        .collect();
    parts.concat()
}

/// The pairs of `list` within the support (into `out`) with their factors F = (dW/dr)/r at
/// the frame's positions (into `values`), in list order. F is symmetric, so it is evaluated for pairs with a < b only (into `half`) and copied
/// to (b, a): half the square roots and divisions of this pass, the costliest of the stage.
/// Both buffers are reused from step to step: fresh ones would be mapped and zeroed each time.
fn kernel_factors(
    list: &NeighbourList,
    delta: impl Fn(usize, usize) -> DVec2 + Sync,
    kernel: &Kernel,
    mirror: &[u32],
    (half, half_w): (&mut Vec<f64>, Option<&mut Vec<f64>>),
    out: &mut NeighbourList,
    (values, values_w): (&mut Vec<f64>, Option<&mut Vec<f64>>),
) {
    let n = list.len();
    let pairs = list.pair_count();
    half.resize(pairs, 0.0);
    let want_w = half_w.is_some();
    let mut no_w = Vec::new();
    let half_w = half_w.unwrap_or(&mut no_w);
    half_w.resize(if want_w { pairs } else { 0 }, 0.0);
    // Split `half` at the row-chunk boundaries so that chunks fill their own slices in parallel.
    let mut slices: Vec<(usize, &mut [f64], &mut [f64])> = Vec::with_capacity(n / CHUNK + 1);
    let mut rest: &mut [f64] = half;
    let mut rest_w: &mut [f64] = half_w;
    for start in (0..n).step_by(CHUNK) {
        let end = (start + CHUNK).min(n);
        let len = (list.offsets[end] - list.offsets[start]) as usize;
        let (head, tail) = rest.split_at_mut(len);
        let (head_w, tail_w) = rest_w.split_at_mut(if want_w { len } else { 0 });
        slices.push((start, head, head_w));
        rest = tail;
        rest_w = tail_w;
    }
    slices.par_iter_mut().for_each(|(start, slot, slot_w)| {
        let end = (*start + CHUNK).min(n);
        let mut k = 0;
        for a in *start..end {
            for &b in list.of(a) {
                let b = b as usize;
                if b > a {
                    let r = delta(a, b).length();
                    slot[k] = kernel.f_over_r(r);
                    if want_w {
                        slot_w[k] = kernel.w(r);
                    }
                } else {
                    slot[k] = 0.0;
                }
                k += 1;
            }
        }
    });
    // The pairs within the support, with their factors: mirrored where a > b, in list order.
    let half = &*half;
    let half_w = &*half_w;
    // Per chunk: row counts, neighbour indices, F and W.
    type Part = (Vec<u32>, Vec<u32>, Vec<f64>, Vec<f64>);
    let parts: Vec<Part> = (0..n)
        .into_par_iter()
        .step_by(CHUNK)
        .map(|start| {
            let end = (start + CHUNK).min(n);
            let cap = (list.offsets[end] - list.offsets[start]) as usize;
            let (mut counts, mut idx, mut vals, mut vals_w) = (
                Vec::with_capacity(end - start),
                Vec::with_capacity(cap),
                Vec::with_capacity(cap),
                Vec::with_capacity(if want_w { cap } else { 0 }),
            );
            for a in start..end {
                let before = idx.len();
                let (s, e) = (list.offsets[a] as usize, list.offsets[a + 1] as usize);
                for (p, &b) in (s..e).zip(&list.indices[s..e]) {
                    let m = mirror[p] as usize;
                    let q = if m < p { m } else { p };
                    let f = half[q];
                    if f != 0.0 {
                        idx.push(b);
                        vals.push(f);
                        if want_w {
                            vals_w.push(half_w[q]);
                        }
                    }
                }
                counts.push((idx.len() - before) as u32);
            }
            (counts, idx, vals, vals_w)
        })
        .collect();
    out.offsets.clear();
    out.offsets.push(0u32);
    out.indices.clear();
    values.clear();
    let mut no_w = Vec::new();
    let values_w = values_w.unwrap_or(&mut no_w);
    values_w.clear();
    for (counts, idx, vals, vals_w) in parts {
        for c in counts {
            let last = *out.offsets.last().expect("starts with 0");
            out.offsets.push(last + c);
        }
        out.indices.extend_from_slice(&idx);
        values.extend_from_slice(&vals);
        values_w.extend_from_slice(&vals_w);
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

impl Plugin for NeighbourPlugin {
    fn name(&self) -> &str {
        "neighbours"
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
