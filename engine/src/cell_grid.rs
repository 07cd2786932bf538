//! The cell grid: a cell-linked list built by counting sort, and the neighbour lists it gives.
//!
//! Cells are at least the search radius wide (squares on an open grid), so every neighbour of a
//! particle lies in its own cell or one of the eight around it. After a stable counting sort by
//! cell index, the three cells of one row are contiguous in the sorted array, so a query scans
//! three ranges.
//! Lists are stored in compressed rows (CSR). Each particle's list is built by one task and the
//! order inside a list depends only on the sort, never on the thread count.
//!
//! Periodic axes (`CellGrid::build_periodic`) are tiled by a whole number of cells and the
//! neighbouring cells of the edge cells wrap around, so pairs across the seam are found without
//! ghost copies of particles; distances then use the minimum image.

use glam::DVec2;
use rayon::prelude::*;

/// Particles per parallel task: fixed, so that the work split never depends on the thread count.
pub const CHUNK: usize = 128;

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

/// A periodic direction: positions along `axis` (0 = x, 1 = y) wrap with the given period,
/// starting at `origin` (the domain is [origin, origin + period) along that axis).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Periodic {
    pub axis: usize,
    pub origin: f64,
    pub period: f64,
}

impl Periodic {
    /// Periodic along x over [origin, origin + period).
    pub fn along_x(origin: f64, period: f64) -> Self {
        Periodic {
            axis: 0,
            origin,
            period,
        }
    }

    /// Periodic along y over [origin, origin + period).
    pub fn along_y(origin: f64, period: f64) -> Self {
        Periodic {
            axis: 1,
            origin,
            period,
        }
    }

    /// Wrap a coordinate into [origin, origin + period).
    pub fn wrap(&self, p: DVec2) -> DVec2 {
        let mut q = p;
        q[self.axis] = self.wrap_coord(p[self.axis]);
        q
    }

    /// Minimum-image difference a - b along the periodic axis (the other axis unchanged).
    #[inline]
    pub fn delta(&self, a: DVec2, b: DVec2) -> DVec2 {
        let mut d = a - b;
        d[self.axis] = self.image(d[self.axis]);
        d
    }

    fn end(&self) -> f64 {
        self.origin + self.period
    }

    fn contains(&self, x: f64) -> bool {
        x >= self.origin && x < self.end()
    }

    fn wrap_coord(&self, x: f64) -> f64 {
        // In-range coordinates are returned bit for bit: re-wrapping must not move particles.
        if self.contains(x) {
            return x;
        }
        let w = self.origin + (x - self.origin).rem_euclid(self.period);
        // rem_euclid of a tiny negative offset rounds up to exactly `period` (and the sum can
        // round up to the end): that point is the origin.
        if w < self.end() {
            w
        } else {
            self.origin
        }
    }

    /// The image of a coordinate difference nearest zero.
    #[inline]
    fn image(&self, d: f64) -> f64 {
        // Wrapped positions differ by less than one period, so one comparison settles the
        // common case; the rounding also serves differences of unwrapped positions.
        // 2|d| <= period, not |d| <= period / 2 (the same test, exactly): a product of the
        // period alone is loop-invariant, and the compiler computed it ahead of the loops of
        // non-periodic scenes too, from the empty Option's undefined bytes; when those were a
        // subnormal number, the multiplication took a microcode assist on every row (a quarter
        // of the dam break's time in the pair filter).
        if d.abs() + d.abs() <= self.period {
            d
        } else {
            d - self.period * (d / self.period).round()
        }
    }

    /// Check the period against the search radius; `name` is the axis the slot stands for.
    fn validate(&self, name: &str, axis: usize, radius: f64) -> Result<(), String> {
        if self.axis != axis {
            return Err(format!(
                "periodicity.{name} must have axis {axis} ({name}), but has axis {}",
                self.axis
            ));
        }
        if !self.origin.is_finite() || !(self.period > 0.0) || !self.period.is_finite() {
            return Err(format!(
                "periodic {name} axis: origin {} and period {} must be finite, \
                 with a positive period",
                self.origin, self.period
            ));
        }
        if self.period < 3.0 * radius {
            return Err(format!(
                "periodic {name} axis: period {} is shorter than 3 search radii \
                 (3 x {radius} = {min}): the cells on either side of a particle would wrap \
                 onto the same cells and pairs would be counted twice; use a period of at least \
                 {min} or a smaller radius",
                self.period,
                min = 3.0 * radius
            ));
        }
        Ok(())
    }
}

/// Up to one periodic direction per axis (x and/or y). `x` must have axis 0 and `y` axis 1
/// (`CellGrid::build_periodic` checks this; `Periodic::along_x`/`along_y` build them so).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Periodicity {
    pub x: Option<Periodic>,
    pub y: Option<Periodic>,
}

impl Periodicity {
    pub fn none() -> Self {
        Self::default()
    }

    pub fn is_none(&self) -> bool {
        self.x.is_none() && self.y.is_none()
    }

    /// Minimum-image x_a - x_b (plain difference if not periodic).
    #[inline]
    pub fn delta(&self, a: DVec2, b: DVec2) -> DVec2 {
        let mut d = a - b;
        // Components addressed directly (the slot is the axis): no index dispatch per pair.
        if let Some(px) = &self.x {
            d.x = px.image(d.x);
        }
        if let Some(py) = &self.y {
            d.y = py.image(d.y);
        }
        d
    }

    pub fn wrap(&self, p: DVec2) -> DVec2 {
        let mut q = p;
        if let Some(px) = &self.x {
            q.x = px.wrap_coord(q.x);
        }
        if let Some(py) = &self.y {
            q.y = py.wrap_coord(q.y);
        }
        q
    }
}

/// Cell-linked list over a set of positions.
#[derive(Clone, Debug)]
pub struct CellGrid {
    origin: DVec2,
    /// Cell sides along x and y: equal on an open grid, period / count along a periodic axis.
    cell: DVec2,
    nx: usize,
    ny: usize,
    /// `cell_start[c]..cell_start[c + 1]` indexes `sorted` for cell c (row-major, x fastest).
    cell_start: Vec<u32>,
    /// Particle indices ordered by cell (stable within a cell).
    sorted: Vec<u32>,
    periodicity: Periodicity,
}

impl CellGrid {
    /// Sort `positions` into cells of side `radius` (or wider, if particles are so spread out that
    /// the grid would need more than a few cells per particle: wider cells stay correct).
    pub fn build(positions: &[DVec2], radius: f64) -> Self {
        match Self::build_with(positions, radius, Periodicity::none()) {
            Ok(grid) => grid,
            Err(e) => unreachable!("an open grid has no period to reject: {e}"),
        }
    }

    /// Like `build`, but along a periodic axis the grid spans exactly [origin, origin + period)
    /// with a whole number of cells, each at least `radius` wide (period / floor(period / radius),
    /// or fewer, wider cells if the particles are sparse, as in `build`; never fewer than 3), and
    /// candidate cells wrap around modulo the cell count, so neighbours across the seam are found
    /// without copying particles.
    ///
    /// Positions are assumed already wrapped (`Periodicity::wrap`); one outside the domain is an
    /// error in debug builds and is clamped into the end cell otherwise (its pairs across the seam
    /// may then be missed).
    ///
    /// Errors when a period is shorter than 3 search radii (the 3 wrapped cells would repeat and
    /// pairs would be counted twice), is not positive and finite, or sits in the wrong slot.
    pub fn build_periodic(
        positions: &[DVec2],
        radius: f64,
        periodicity: Periodicity,
    ) -> Result<Self, String> {
        Self::build_with(positions, radius, periodicity)
    }

    fn build_with(
        positions: &[DVec2],
        radius: f64,
        periodicity: Periodicity,
    ) -> Result<Self, String> {
        assert!(
            radius > 0.0 && radius.is_finite(),
            "search radius must be positive"
        );
        if let Some(px) = &periodicity.x {
            px.validate("x", 0, radius)?;
        }
        if let Some(py) = &periodicity.y {
            py.validate("y", 1, radius)?;
        }
        if cfg!(debug_assertions) && !periodicity.is_none() {
            for (i, &p) in positions.iter().enumerate() {
                debug_assert!(
                    periodicity.x.is_none_or(|px| px.contains(p.x))
                        && periodicity.y.is_none_or(|py| py.contains(p.y)),
                    "position {i} = {p} lies outside the periodic domain: wrap positions first \
                     (Periodicity::wrap)"
                );
            }
        }
        let (lo, hi) = bounding_box(positions);
        let mut origin = lo;
        let mut extent = (hi - lo).max(DVec2::splat(radius));
        // A periodic axis covers exactly one period, whatever the particles span.
        if let Some(px) = &periodicity.x {
            origin.x = px.origin;
            extent.x = px.period;
        }
        if let Some(py) = &periodicity.y {
            origin.y = py.origin;
            extent.y = py.period;
        }
        let max_cells = (4 * positions.len()).max(1 << 16) as f64;
        let mut cell = radius;
        if (extent.x / cell + 1.0) * (extent.y / cell + 1.0) > max_cells {
            cell = (extent.x * extent.y / max_cells).sqrt().max(radius);
        }
        let (nx, cell_x) = axis_cells(extent.x, cell, radius, periodicity.x.is_some());
        let (ny, cell_y) = axis_cells(extent.y, cell, radius, periodicity.y.is_some());
        let cell = DVec2::new(cell_x, cell_y);
        // Saturating casts and `min` clamp out-of-range positions into the edge cells.
        let cell_of = |p: DVec2| -> usize {
            let c = ((p - origin) / cell).floor();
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
        Ok(CellGrid {
            origin,
            cell,
            nx,
            ny,
            cell_start,
            sorted,
            periodicity,
        })
    }

    /// The periodic directions the grid was built with (none for `build`).
    pub fn periodicity(&self) -> Periodicity {
        self.periodicity
    }

    /// Particle indices in cell order (a locality-friendly iteration order).
    pub fn sorted(&self) -> &[u32] {
        &self.sorted
    }

    /// Call `f` with every particle index in the 3 x 3 block of cells around `p`, wrapping
    /// around periodic axes (each particle at most once). `p` is placed in a cell as the
    /// particles were: clamped into the grid, so wrap a point outside a periodic domain first.
    pub fn for_each_candidate(&self, p: DVec2, f: impl FnMut(u32)) {
        // One test per query keeps the open grid on its original code path.
        if self.periodicity.is_none() {
            self.candidates_open(p, f);
        } else {
            let mut f = f;
            self.candidates_periodic(p, |j, _| f(j));
        }
    }

    /// The cell of `p`, clamped into the grid exactly as `build` places particles.
    #[inline]
    fn cell_coords(&self, p: DVec2) -> (usize, usize) {
        let c = ((p - self.origin) / self.cell).floor();
        let cx = c.x.clamp(0.0, (self.nx - 1) as f64) as usize;
        let cy = c.y.clamp(0.0, (self.ny - 1) as f64) as usize;
        (cx, cy)
    }

    #[inline]
    fn candidates_open(&self, p: DVec2, f: impl FnMut(u32)) {
        let (cx, cy) = self.cell_coords(p);
        self.scan_block(cx, cy, f);
    }

    /// The 3 x 3 block around cell (cx, cy), clamped to the grid.
    #[inline]
    fn scan_block(&self, cx: usize, cy: usize, mut f: impl FnMut(u32)) {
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

    /// Like `candidates_open`, with the cells wrapped around periodic axes; `f` also learns
    /// whether the candidate's cell was reached across a seam.
    #[inline]
    fn candidates_periodic(&self, p: DVec2, mut f: impl FnMut(u32, bool)) {
        let (cx, cy) = self.cell_coords(p);
        if self.away_from_seams(cx, cy) {
            self.scan_block(cx, cy, |j| f(j, false));
        } else {
            self.scan_wrapped(cx, cy, f);
        }
    }

    /// Whether the block around cell (cx, cy) stays clear of every periodic seam, so that the
    /// open scan finds exactly the right cells.
    #[inline]
    fn away_from_seams(&self, cx: usize, cy: usize) -> bool {
        let clear = |c: usize, n: usize, periodic: bool| !periodic || (c > 0 && c < n - 1);
        clear(cx, self.nx, self.periodicity.x.is_some())
            && clear(cy, self.ny, self.periodicity.y.is_some())
    }

    /// The 3 x 3 block around cell (cx, cy), wrapped modulo the cell count on periodic axes;
    /// `f` also learns whether the candidate's cell was reached across a seam.
    fn scan_wrapped(&self, cx: usize, cy: usize, mut f: impl FnMut(u32, bool)) {
        let (cols, ncols) = axis_span(cx, self.nx, self.periodicity.x.is_some());
        let (rows, nrows) = axis_span(cy, self.ny, self.periodicity.y.is_some());
        for &(r0, r1, row_seam) in &rows[..nrows] {
            for row in r0..=r1 {
                let base = row * self.nx;
                // Cells of one row within a column range are contiguous in `sorted`.
                for &(x0, x1, col_seam) in &cols[..ncols] {
                    let a = self.cell_start[base + x0] as usize;
                    let b = self.cell_start[base + x1 + 1] as usize;
                    let seam = row_seam || col_seam;
                    for &j in &self.sorted[a..b] {
                        f(j, seam);
                    }
                }
            }
        }
    }

    /// All pairs closer than `radius` (strictly, by the minimum image on periodic axes), built in
    /// parallel.
    pub fn neighbour_list(&self, positions: &[DVec2], radius: f64) -> NeighbourList {
        if self.periodicity.is_none() {
            self.list_indices::<false>(positions, radius)
        } else {
            self.list_indices::<true>(positions, radius)
        }
    }

    /// The candidates in the 3 x 3 block around cell (cx, cy) (what `scan_block` visits).
    #[inline]
    fn block_len(&self, cx: usize, cy: usize) -> usize {
        let x0 = cx.saturating_sub(1);
        let x1 = (cx + 1).min(self.nx - 1);
        (cy.saturating_sub(1)..=(cy + 1).min(self.ny - 1))
            .map(|row| {
                (self.cell_start[row * self.nx + x1 + 1] - self.cell_start[row * self.nx + x0])
                    as usize
            })
            .sum()
    }

    /// [`CellGrid::neighbour_list`]: away from the seams without a branch per candidate (about a
    /// third of the candidates are kept, at random: a branch mispredicted for many of them).
    /// Every candidate is written at the end of the row and kept by advancing the row's length.
    fn list_indices<const PERIODIC: bool>(
        &self,
        positions: &[DVec2],
        radius: f64,
    ) -> NeighbourList {
        let r2 = radius * radius;
        let n = positions.len();
        let per = self.periodicity;
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n)
            .into_par_iter()
            .step_by(CHUNK)
            .map(|start| {
                let end = (start + CHUNK).min(n);
                let mut counts = Vec::with_capacity(end - start);
                let mut idx: Vec<u32> = Vec::with_capacity((end - start) * 32);
                for i in start..end {
                    let before = idx.len();
                    let pi = positions[i];
                    let (cx, cy) = self.cell_coords(pi);
                    if !PERIODIC || self.away_from_seams(cx, cy) {
                        idx.resize(before + self.block_len(cx, cy), 0);
                        let mut k = before;
                        self.scan_block(cx, cy, |j| {
                            let d2 = (pi - positions[j as usize]).length_squared();
                            idx[k] = j;
                            k += usize::from(j as usize != i && d2 < r2);
                        });
                        idx.truncate(k);
                    } else {
                        // Seams are few: the branch is cheap there.
                        self.scan_wrapped(cx, cy, |j, seam| {
                            let pj = positions[j as usize];
                            // Only candidates across a seam need the minimum image. Any other
                            // lies within two cells, at most half a period when there are 4 or
                            // more cells, so the plain difference is its minimum image; with 3
                            // cells it may not be, but then both exceed the radius and the test
                            // agrees.
                            let d = if seam { per.delta(pi, pj) } else { pi - pj };
                            if j as usize != i && d.length_squared() < r2 {
                                idx.push(j);
                            }
                        });
                    }
                    counts.push((idx.len() - before) as u32);
                }
                (counts, idx)
            })
            .collect();
        NeighbourList::from_chunks(chunks, n)
    }
}

/// Cell count and side along one axis of length `extent`, for cells of side at least `cell`.
fn axis_cells(extent: f64, cell: f64, radius: f64, periodic: bool) -> (usize, f64) {
    if !periodic {
        // One spare cell, so the far edge (hi - lo = extent) has a cell of its own.
        return ((extent / cell).floor() as usize + 1, cell);
    }
    // A whole number of cells tiles the period, so wrapping cell indices is exact. Three is the
    // least that keeps the wrapped neighbours distinct (the period was checked to be >= 3 radii,
    // and with 3 cells every cell neighbours every other, so rounding cannot lose a pair).
    let mut n = ((extent / cell).floor() as usize).max(3);
    // Rounding in period / n must not leave a cell narrower than the radius.
    while n > 3 && extent / (n as f64) < radius {
        n -= 1;
    }
    (n, extent / n as f64)
}

/// The cells c - 1, c, c + 1 along an axis of `n` cells, as up to two inclusive ranges, each
/// flagged when reached across the seam: clamped to the grid on an open axis, taken modulo `n` on
/// a periodic one (n >= 3, so never repeated).
#[inline]
fn axis_span(c: usize, n: usize, periodic: bool) -> ([(usize, usize, bool); 2], usize) {
    const UNUSED: (usize, usize, bool) = (0, 0, false);
    if !periodic {
        (
            [(c.saturating_sub(1), (c + 1).min(n - 1), false), UNUSED],
            1,
        )
    } else if c == 0 {
        ([(0, 1, false), (n - 1, n - 1, true)], 2)
    } else if c == n - 1 {
        ([(0, 0, true), (n - 2, n - 1, false)], 2)
    } else {
        ([(c - 1, c + 1, false), UNUSED], 1)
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
    brute_force_with(positions, radius, |a, b| a - b)
}

/// Reference O(n^2) search by the minimum image, for tests.
pub fn brute_force_periodic(
    positions: &[DVec2],
    radius: f64,
    periodicity: Periodicity,
) -> NeighbourList {
    brute_force_with(positions, radius, |a, b| periodicity.delta(a, b))
}

fn brute_force_with(
    positions: &[DVec2],
    radius: f64,
    delta: impl Fn(DVec2, DVec2) -> DVec2,
) -> NeighbourList {
    let r2 = radius * radius;
    let n = positions.len();
    let chunks = vec![(0..n)
        .map(|i| {
            (0..n)
                .filter(|&j| j != i && delta(positions[i], positions[j]).length_squared() < r2)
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

    // ---- Periodic boundaries ----

    fn check_periodic(points: &[DVec2], radius: f64, per: Periodicity) {
        let grid = CellGrid::build_periodic(points, radius, per).unwrap();
        assert_eq!(grid.periodicity(), per);
        let fast = grid.neighbour_list(points, radius);
        let slow = brute_force_periodic(points, radius, per);
        assert_eq!(fast.pair_count(), slow.pair_count());
        assert_eq!(sorted_lists(&fast), sorted_lists(&slow));
        // The public query too: every neighbour among the candidates, and no particle twice
        // (a repeated wrapped cell would duplicate work and pairs).
        for (i, &p) in points.iter().enumerate() {
            let mut cand = Vec::new();
            grid.for_each_candidate(p, |j| cand.push(j));
            cand.sort_unstable();
            let before = cand.len();
            cand.dedup();
            assert_eq!(cand.len(), before, "particle {i} got a candidate twice");
            for j in slow.of(i) {
                assert!(cand.binary_search(j).is_ok(), "{i}: neighbour {j} missed");
            }
        }
    }

    /// Random points plus the awkward ones: exactly at the origin, one ulp below the end, on
    /// every cell edge, and pairs just inside the radius across the seam.
    fn periodic_points(
        rng: &mut Rng,
        n: usize,
        per: Periodicity,
        lo: DVec2,
        hi: DVec2,
        radius: f64,
    ) -> Vec<DVec2> {
        // Along a periodic axis, drawn over three periods and wrapped (exercising `wrap`); along
        // an open one, inside [lo, hi).
        let spread = |periodic: bool, u: f64| if periodic { 3.0 * u - 1.0 } else { u };
        let mut pts: Vec<DVec2> = (0..n)
            .map(|_| {
                let t = DVec2::new(
                    spread(per.x.is_some(), rng.next()),
                    spread(per.y.is_some(), rng.next()),
                );
                per.wrap(lo + (hi - lo) * t)
            })
            .collect();
        let grid = CellGrid::build_periodic(&pts, radius, per).unwrap();
        let cell = grid.cell;
        let end = DVec2::new(hi.x.next_down(), hi.y.next_down());
        let mid = 0.5 * (lo + hi);
        for &x in &[
            lo.x,
            end.x,
            lo.x + 0.3 * radius,
            end.x - 0.6 * radius,
            mid.x,
        ] {
            for &y in &[
                lo.y,
                end.y,
                lo.y + 0.45 * radius,
                end.y - 0.5 * radius,
                mid.y,
            ] {
                pts.push(DVec2::new(x, y));
            }
        }
        for k in 0..grid.nx {
            pts.push(DVec2::new(lo.x + k as f64 * cell.x, mid.y));
        }
        for k in 0..grid.ny {
            pts.push(DVec2::new(mid.x, lo.y + k as f64 * cell.y));
        }
        // Duplicates at the seam.
        pts.push(DVec2::new(lo.x, lo.y));
        pts.push(DVec2::new(end.x, end.y));
        pts.into_iter().map(|p| per.wrap(p)).collect()
    }

    #[test]
    fn periodic_random_points_match_brute_force() {
        let mut rng = Rng(21);
        // x periodic over [-0.5, 0.5), y open over [0, 0.6); radii giving 14, 3 and 33 cells.
        let lo = DVec2::new(-0.5, 0.0);
        let hi = DVec2::new(0.5, 0.6);
        let px = Periodicity {
            x: Some(Periodic::along_x(-0.5, 1.0)),
            y: None,
        };
        for &(n, radius) in &[(1500usize, 0.07), (300, 1.0 / 3.0), (2000, 0.03)] {
            let pts = periodic_points(&mut rng, n, px, lo, hi, radius);
            check_periodic(&pts, radius, px);
        }
        // Both axes periodic, with an origin off zero in y; radius 0.25 gives 4 x 3 cells (the
        // fewest allowed along y).
        let lo = DVec2::new(0.0, 0.25);
        let hi = DVec2::new(1.0, 1.05);
        let pxy = Periodicity {
            x: Some(Periodic::along_x(0.0, 1.0)),
            y: Some(Periodic::along_y(0.25, 0.8)),
        };
        for &(n, radius) in &[(1500usize, 0.07), (400, 0.25), (2000, 0.041)] {
            let pts = periodic_points(&mut rng, n, pxy, lo, hi, radius);
            check_periodic(&pts, radius, pxy);
        }
        // Only y periodic.
        let py = Periodicity {
            x: None,
            y: Some(Periodic::along_y(0.25, 0.8)),
        };
        let pts = periodic_points(&mut rng, 1000, py, lo, hi, 0.05);
        check_periodic(&pts, 0.05, py);
    }

    #[test]
    fn seam_pairs_are_found() {
        let per = Periodicity {
            x: Some(Periodic::along_x(0.0, 1.0)),
            y: None,
        };
        // 0.02 + 0.07 = 0.09 apart across the seam, 0.91 apart directly.
        let pts = [
            DVec2::new(0.02, 0.5),
            DVec2::new(0.93, 0.5),
            DVec2::new(0.5, 0.5),
        ];
        let list = CellGrid::build_periodic(&pts, 0.1, per)
            .unwrap()
            .neighbour_list(&pts, 0.1);
        assert_eq!(list.of(0), &[1]);
        assert_eq!(list.of(1), &[0]);
        assert!(list.of(2).is_empty());
        assert!((per.delta(pts[0], pts[1]) - DVec2::new(0.09, 0.0)).length() < 1e-12);
    }

    #[test]
    fn wrap_and_minimum_image() {
        let p = Periodic::along_x(-0.5, 1.0);
        // In range: unchanged bit for bit; outside: shifted by whole periods into range.
        for &x in &[-0.5, 0.0, 0.3, 0.5f64.next_down()] {
            assert_eq!(p.wrap(DVec2::new(x, 7.0)), DVec2::new(x, 7.0));
        }
        for &(x, w) in &[
            (0.5, -0.5),
            (0.75, -0.25),
            (-0.75, 0.25),
            (3.25, 0.25),
            (-2.5, -0.5),
        ] {
            assert!(
                (p.wrap(DVec2::new(x, 7.0)) - DVec2::new(w, 7.0)).length() < 1e-12,
                "{x}"
            );
        }
        // A tiny negative offset must not wrap to the excluded end.
        for (q, x) in [
            (Periodic::along_x(0.0, 1.0), -1e-20),
            (Periodic::along_x(0.1, 1.3), 0.1f64.next_down()),
        ] {
            let w = q.wrap(DVec2::new(x, 0.0)).x;
            assert!(
                w >= q.origin && w < q.origin + q.period,
                "{x} wrapped to {w}"
            );
        }
        // delta is the shortest of the images, for wrapped and for unwrapped positions.
        let mut rng = Rng(5);
        let per = Periodicity {
            x: Some(p),
            y: Some(Periodic::along_y(0.0, 2.0)),
        };
        for _ in 0..1000 {
            let a = DVec2::new(rng.next() * 10.0 - 5.0, rng.next() * 10.0 - 5.0);
            let b = DVec2::new(rng.next() * 10.0 - 5.0, rng.next() * 10.0 - 5.0);
            let mut best = DVec2::splat(f64::INFINITY);
            for kx in -10..=10 {
                for ky in -10..=10 {
                    let d = a - b + DVec2::new(kx as f64, 2.0 * ky as f64);
                    if d.length_squared() < best.length_squared() {
                        best = d;
                    }
                }
            }
            assert!((per.delta(a, b) - best).length() < 1e-9);
            assert!((per.delta(per.wrap(a), per.wrap(b)) - best).length() < 1e-9);
            let dx = p.delta(a, b);
            assert!((dx.x - best.x).abs() < 1e-9 && dx.y == a.y - b.y);
        }
        assert_eq!(
            Periodicity::none().delta(DVec2::ONE, DVec2::ZERO),
            DVec2::ONE
        );
        assert!(Periodicity::none().is_none() && !per.is_none());
    }

    /// The periodic counts equal those in an explicit tiling: the points copied at -L, 0, +L in x
    /// and searched without periodicity (each original sees the same neighbours, via the copies).
    #[test]
    fn periodic_counts_match_tiled_domain() {
        let (l, h, radius) = (1.3, 0.7, 0.06);
        let mut rng = Rng(17);
        let n = 2500;
        let mut pts: Vec<DVec2> = (0..n)
            .map(|_| DVec2::new(rng.next() * l, rng.next() * h))
            .collect();
        // Pairs straddling the seam, and points on its edges.
        pts.extend([
            DVec2::new(0.0, 0.3),
            DVec2::new(l.next_down(), 0.3),
            DVec2::new(0.01, 0.5),
            DVec2::new(l - 0.04, 0.51),
        ]);
        let n = pts.len();
        let per = Periodicity {
            x: Some(Periodic::along_x(0.0, l)),
            y: None,
        };
        let periodic = CellGrid::build_periodic(&pts, radius, per)
            .unwrap()
            .neighbour_list(&pts, radius);
        let tiled: Vec<DVec2> = [-l, 0.0, l]
            .iter()
            .flat_map(|&s| pts.iter().map(move |&p| p + DVec2::new(s, 0.0)))
            .collect();
        let open = CellGrid::build(&tiled, radius).neighbour_list(&tiled, radius);
        let mut seam_pairs = 0;
        for i in 0..n {
            // The middle copy holds the originals.
            let near = open.of(n + i);
            assert_eq!(periodic.of(i).len(), near.len(), "particle {i}");
            let mut a = periodic.of(i).to_vec();
            let mut b: Vec<u32> = near.iter().map(|&k| k % n as u32).collect();
            a.sort_unstable();
            b.sort_unstable();
            assert_eq!(a, b, "particle {i}");
            seam_pairs += near.iter().filter(|&&k| (k as usize) / n != 1).count();
        }
        assert_eq!(
            periodic.pair_count(),
            (0..n).map(|i| open.of(n + i).len()).sum::<usize>()
        );
        // The test means something only if pairs do cross the seam.
        assert!(seam_pairs > 20, "{seam_pairs}");
        assert!(
            periodic.pair_count()
                > CellGrid::build(&pts, radius)
                    .neighbour_list(&pts, radius)
                    .pair_count()
        );
    }

    #[test]
    fn period_shorter_than_three_radii_is_an_error() {
        let pts = [DVec2::new(0.1, 0.1)];
        let x = Periodicity {
            x: Some(Periodic::along_x(0.0, 0.29)),
            y: None,
        };
        let e = CellGrid::build_periodic(&pts, 0.1, x).unwrap_err();
        assert!(
            e.contains("x axis") && e.contains("0.29") && e.contains("0.1"),
            "{e}"
        );
        assert!(e.contains("3 search radii") && e.contains("twice"), "{e}");
        let y = Periodicity {
            x: Some(Periodic::along_x(0.0, 1.0)),
            y: Some(Periodic::along_y(0.0, 0.5)),
        };
        let e = CellGrid::build_periodic(&pts, 0.2, y).unwrap_err();
        assert!(
            e.contains("y axis") && e.contains("0.5") && e.contains("0.2"),
            "{e}"
        );
        // Exactly 3 radii is enough: 3 distinct cells.
        let ok = Periodicity {
            x: Some(Periodic::along_x(0.0, 0.75)),
            y: None,
        };
        assert!(CellGrid::build_periodic(&pts, 0.25, ok).is_ok());
        // A slot with the wrong axis, or a bad period, is rejected too.
        let swapped = Periodicity {
            x: Some(Periodic::along_y(0.0, 1.0)),
            y: None,
        };
        assert!(CellGrid::build_periodic(&pts, 0.1, swapped).is_err());
        let bad = Periodicity {
            x: Some(Periodic::along_x(0.0, f64::NAN)),
            y: None,
        };
        assert!(CellGrid::build_periodic(&pts, 0.1, bad).is_err());
    }

    #[test]
    fn open_periodicity_equals_build() {
        let mut rng = Rng(9);
        let pts: Vec<DVec2> = (0..2000)
            .map(|_| DVec2::new(rng.next(), rng.next()))
            .collect();
        let grid = CellGrid::build_periodic(&pts, 0.03, Periodicity::none()).unwrap();
        assert!(grid.periodicity().is_none());
        assert!(CellGrid::build(&pts, 0.03).periodicity().is_none());
        assert_eq!(
            grid.neighbour_list(&pts, 0.03),
            CellGrid::build(&pts, 0.03).neighbour_list(&pts, 0.03)
        );
    }

    #[test]
    fn periodic_thread_count_does_not_change_lists() {
        let mut rng = Rng(4);
        let pts: Vec<DVec2> = (0..3000)
            .map(|_| DVec2::new(rng.next(), rng.next()))
            .collect();
        let per = Periodicity {
            x: Some(Periodic::along_x(0.0, 1.0)),
            y: Some(Periodic::along_y(0.0, 1.0)),
        };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                CellGrid::build_periodic(&pts, 0.03, per)
                    .unwrap()
                    .neighbour_list(&pts, 0.03)
            })
        };
        let (a, b) = (run(1), run(2));
        assert!(a.len() > CHUNK, "several chunks");
        assert_eq!(a, b);
    }

    /// Unwrapped positions are a caller error, caught in debug builds.
    #[cfg(debug_assertions)]
    #[test]
    #[should_panic(expected = "outside the periodic domain")]
    fn unwrapped_position_panics_in_debug() {
        let per = Periodicity {
            x: Some(Periodic::along_x(0.0, 1.0)),
            y: None,
        };
        let _ = CellGrid::build_periodic(&[DVec2::new(1.2, 0.0)], 0.1, per);
    }

    /// In release builds an unwrapped position is clamped into the end cell instead of indexing
    /// out of the grid.
    #[cfg(not(debug_assertions))]
    #[test]
    fn unwrapped_position_is_clamped_in_release() {
        let per = Periodicity {
            x: Some(Periodic::along_x(0.0, 1.0)),
            y: None,
        };
        let pts = [
            DVec2::new(1.02, 0.0),
            DVec2::new(-0.5, 0.0),
            DVec2::new(0.97, 0.0),
        ];
        let list = CellGrid::build_periodic(&pts, 0.1, per)
            .unwrap()
            .neighbour_list(&pts, 0.1);
        assert_eq!(list.len(), 3);
        assert_eq!(list.of(0), &[2]);
    }
}
