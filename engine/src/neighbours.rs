//! Neighbour search: a cell-linked list built by counting sort, queried in parallel.
//!
//! Cells are squares of side at least the search radius, so every neighbour of a particle lies in
//! its own cell or one of the eight around it. After a stable counting sort by cell index, the
//! three cells of one row are contiguous in the sorted array, so a query scans three ranges.
//! Lists are stored in compressed rows (CSR). Each particle's list is built by one task and the
//! order inside a list depends only on the sort, never on the thread count.

use glam::DVec2;
use rayon::prelude::*;

/// Particles per parallel task: fixed, so that the work split never depends on the thread count.
pub const CHUNK: usize = 512;

/// Neighbours of every particle in compressed rows; a particle is not its own neighbour.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NeighbourList {
    /// `offsets[i]..offsets[i + 1]` indexes `indices` for particle i.
    pub offsets: Vec<u32>,
    pub indices: Vec<u32>,
}

impl NeighbourList {
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The neighbours of particle `i`.
    pub fn of(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Number of ordered pairs (each unordered pair counts twice).
    pub fn pair_count(&self) -> usize {
        self.indices.len()
    }

    /// Assemble from per-chunk (counts, indices) in chunk order.
    fn from_chunks(chunks: Vec<(Vec<u32>, Vec<u32>)>, n: usize) -> Self {
        let total: usize = chunks.iter().map(|c| c.1.len()).sum();
        let mut offsets = Vec::with_capacity(n + 1);
        let mut indices = Vec::with_capacity(total);
        offsets.push(0u32);
        for (counts, idx) in chunks {
            for c in counts {
                let last = *offsets.last().unwrap_or(&0);
                offsets.push(last + c);
            }
            indices.extend_from_slice(&idx);
        }
        NeighbourList { offsets, indices }
    }
}

/// Cell-linked list over a set of positions.
#[derive(Clone, Debug)]
pub struct CellGrid {
    origin: DVec2,
    cell: f64,
    nx: usize,
    ny: usize,
    /// `cell_start[c]..cell_start[c + 1]` indexes `sorted` for cell c (row-major, x fastest).
    cell_start: Vec<u32>,
    /// Particle indices ordered by cell (stable within a cell).
    sorted: Vec<u32>,
}

impl CellGrid {
    /// Sort `positions` into cells of side `radius` (or wider, if particles are so spread out that
    /// the grid would need more than a few cells per particle: wider cells stay correct).
    pub fn build(positions: &[DVec2], radius: f64) -> Self {
        assert!(
            radius > 0.0 && radius.is_finite(),
            "search radius must be positive"
        );
        let (lo, hi) = bounding_box(positions);
        let extent = (hi - lo).max(DVec2::splat(radius));
        let max_cells = (4 * positions.len()).max(1 << 16) as f64;
        let mut cell = radius;
        if (extent.x / cell + 1.0) * (extent.y / cell + 1.0) > max_cells {
            cell = (extent.x * extent.y / max_cells).sqrt().max(radius);
        }
        let nx = (extent.x / cell).floor() as usize + 1;
        let ny = (extent.y / cell).floor() as usize + 1;
        let cell_of = |p: DVec2| -> usize {
            let c = ((p - lo) / cell).floor();
            let cx = (c.x as usize).min(nx - 1);
            let cy = (c.y as usize).min(ny - 1);
            cy * nx + cx
        };
        let cells: Vec<u32> = positions.iter().map(|&p| cell_of(p) as u32).collect();
        let mut cell_start = vec![0u32; nx * ny + 1];
        for &c in &cells {
            cell_start[c as usize + 1] += 1;
        }
        for c in 0..nx * ny {
            cell_start[c + 1] += cell_start[c];
        }
        let mut fill = cell_start.clone();
        let mut sorted = vec![0u32; positions.len()];
        for (i, &c) in cells.iter().enumerate() {
            sorted[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        CellGrid {
            origin: lo,
            cell,
            nx,
            ny,
            cell_start,
            sorted,
        }
    }

    /// Particle indices in cell order (a locality-friendly iteration order).
    pub fn sorted(&self) -> &[u32] {
        &self.sorted
    }

    /// Call `f` with every particle index in the 3 x 3 block of cells around `p`.
    pub fn for_each_candidate(&self, p: DVec2, mut f: impl FnMut(u32)) {
        let c = ((p - self.origin) / self.cell).floor();
        let cx = c.x.clamp(0.0, (self.nx - 1) as f64) as usize;
        let cy = c.y.clamp(0.0, (self.ny - 1) as f64) as usize;
        let x0 = cx.saturating_sub(1);
        let x1 = (cx + 1).min(self.nx - 1);
        for row in cy.saturating_sub(1)..=(cy + 1).min(self.ny - 1) {
            let a = self.cell_start[row * self.nx + x0] as usize;
            let b = self.cell_start[row * self.nx + x1 + 1] as usize;
            for &j in &self.sorted[a..b] {
                f(j);
            }
        }
    }

    /// All pairs closer than `radius` (strictly), built in parallel.
    pub fn neighbour_list(&self, positions: &[DVec2], radius: f64) -> NeighbourList {
        let r2 = radius * radius;
        let n = positions.len();
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n)
            .into_par_iter()
            .step_by(CHUNK)
            .map(|start| {
                let end = (start + CHUNK).min(n);
                let mut counts = Vec::with_capacity(end - start);
                let mut idx = Vec::with_capacity((end - start) * 24);
                for i in start..end {
                    let before = idx.len();
                    let pi = positions[i];
                    self.for_each_candidate(pi, |j| {
                        if j as usize != i && (pi - positions[j as usize]).length_squared() < r2 {
                            idx.push(j);
                        }
                    });
                    counts.push((idx.len() - before) as u32);
                }
                (counts, idx)
            })
            .collect();
        NeighbourList::from_chunks(chunks, n)
    }
}

fn bounding_box(positions: &[DVec2]) -> (DVec2, DVec2) {
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    for &p in positions {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    if positions.is_empty() || !lo.is_finite() || !hi.is_finite() {
        return (DVec2::ZERO, DVec2::ZERO);
    }
    (lo, hi)
}

/// Reference O(n^2) search, for tests and tiny scenes.
pub fn brute_force(positions: &[DVec2], radius: f64) -> NeighbourList {
    let r2 = radius * radius;
    let n = positions.len();
    let chunks = vec![(0..n)
        .map(|i| {
            (0..n)
                .filter(|&j| j != i && (positions[i] - positions[j]).length_squared() < r2)
                .map(|j| j as u32)
                .collect::<Vec<u32>>()
        })
        .fold((Vec::new(), Vec::new()), |(mut c, mut all), l| {
            c.push(l.len() as u32);
            all.extend(l);
            (c, all)
        })];
    NeighbourList::from_chunks(chunks, n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Small deterministic generator (SplitMix64), so tests need no extra crate.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn sorted_lists(l: &NeighbourList) -> Vec<Vec<u32>> {
        (0..l.len())
            .map(|i| {
                let mut v = l.of(i).to_vec();
                v.sort_unstable();
                v
            })
            .collect()
    }

    fn check(points: &[DVec2], radius: f64) {
        let grid = CellGrid::build(points, radius);
        let fast = grid.neighbour_list(points, radius);
        let slow = brute_force(points, radius);
        assert_eq!(fast.pair_count(), slow.pair_count());
        assert_eq!(sorted_lists(&fast), sorted_lists(&slow));
    }

    #[test]
    fn random_points_match_brute_force() {
        let mut rng = Rng(7);
        for &(n, radius) in &[(500usize, 0.05), (2000, 0.031), (50, 0.5), (1, 0.1)] {
            let pts: Vec<DVec2> = (0..n).map(|_| DVec2::new(rng.next(), rng.next())).collect();
            check(&pts, radius);
        }
    }

    /// Points on cell edges, on the domain edges and exactly one radius apart (excluded: the
    /// search is strict, matching kernels that vanish at the support radius).
    #[test]
    fn lattice_on_cell_edges_matches_brute_force() {
        let radius = 0.1;
        let mut pts = Vec::new();
        for i in 0..=20 {
            for j in 0..=20 {
                pts.push(DVec2::new(i as f64 * 0.05, j as f64 * 0.05));
            }
        }
        check(&pts, radius);
        // Exact multiples of the cell size with a few points duplicated.
        let mut edge: Vec<DVec2> = (0..30)
            .map(|i| DVec2::new(i as f64 * radius, 0.0))
            .collect();
        edge.push(DVec2::new(0.0, 0.0));
        edge.push(DVec2::new(2.9, radius));
        check(&edge, radius);
    }

    #[test]
    fn clustered_and_spread_points_match() {
        let mut rng = Rng(11);
        let mut pts: Vec<DVec2> = (0..300)
            .map(|_| DVec2::new(rng.next(), rng.next()) * 0.01)
            .collect();
        // One particle very far away: the grid widens its cells instead of allocating millions.
        pts.push(DVec2::new(1e6, -1e6));
        check(&pts, 0.002);
    }

    #[test]
    fn thread_count_does_not_change_lists() {
        let mut rng = Rng(3);
        let pts: Vec<DVec2> = (0..3000)
            .map(|_| DVec2::new(rng.next(), rng.next()))
            .collect();
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let a = one.install(|| CellGrid::build(&pts, 0.03).neighbour_list(&pts, 0.03));
        let b = two.install(|| CellGrid::build(&pts, 0.03).neighbour_list(&pts, 0.03));
        assert_eq!(a, b);
    }
}
