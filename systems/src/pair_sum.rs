//! The pair-sum driver: the one loop over particles' neighbour rows that every SPH sum runs
//! through.
//!
//! A sum ([`PairSum`]) says what one row adds up: its start (the particle's own term, if any),
//! the term of each neighbour pair, the term of each wall image, and what the row writes. The
//! driver owns the rest, once for all sums:
//!
//! - the rows: the particles that carry a marker component ([`PairLoop::run`]) or a mask
//!   ([`sum_rows`]);
//! - the output: one value per particle, starting from a given value or from the particle's
//!   current one (which the rows not summed keep), written back into the component;
//! - the work split: fixed chunks of [`CHUNK`] rows over rayon ([`for_each_row`]), each row
//!   summed by one task in the order of its list (the order of the particles' ids), so that
//!   the results do not depend on the thread count;
//! - the neighbour buffer and the pair data the sum asks for ([`Pairs`]);
//! - the wall images: a row's images after its real neighbours.
//!
//! # Which sums take the wall images
//!
//! The images ([`crate::images`]) are mirror images of fluid particles across geometric
//! reflection walls: with them a wall is a plane of symmetry and the support of a fluid particle
//! at the wall is complete. Every sum takes them (`IMAGES = true`) unless it says why not; in a
//! scene without such walls the table is empty and nothing changes.
//!
//! | sum | images | why |
//! |---|---|---|
//! | continuity, momentum | yes | the walls' pressure and free slip come from the images |
//! | CSPM density | yes | the fit's moments see a full support at the wall |
//! | free surface | yes | a plane wall cuts the support but is no free surface |
//! | summation density, Shepard | yes | a full support at the wall: rho0 there, not about half of it |
//! | heat conduction | yes | an image carries its source's temperature: no flux through the wall (insulated) |
//! | Lennard-Jones | no | a force between fluid and wall particles only; images stand for fluid |
//! | no-slip ghosts (Adami) | yes | their rows are ghosts, which have no images (images are made for fluid rows) |
//!
//! Momentum runs its own rows (two pairs at a time in SIMD lanes, `fluid::lanes`) through
//! [`for_each_row`], with the images after the real neighbours as here. Fits about a point
//! rather than a particle (ghost-node density, mirrored ghosts: [`crate::boundary::mls`]) query
//! the cell grid, not the rows, and so see no images.

use crate::images::Image;
use crate::neighbours::{NeighbourState, Pair};
use rayon::prelude::*;
use sph_engine::cell_grid::CHUNK;
use sph_engine::prelude::*;

/// What a sum needs of each pair (a, b), given to [`PairSum::pair`] as a [`Pair`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pairs {
    /// b, x_ab and r (`f` is 0): for sums of W alone.
    Distances,
    /// b, x_ab, r and the kernel gradient factor F = (dW/dr)/r.
    Gradients,
    /// b, x_ab and r of the neighbours b that [`PairSum::selects`], tested before their
    /// distance (`f` is 0): for a sum over a few of the neighbours (the wall particles among
    /// fluid), where the distances of the others would be work thrown away.
    Selected,
}

/// One sum over each row's neighbours (and wall images). The terms are called in the row's
/// order: real neighbours in the order of their ids, then the images.
pub trait PairSum: Sync {
    /// The running sums of one row, with whatever of the row's particle they read at each pair.
    type Row;
    /// What a row writes.
    type Out: Send;
    /// What the pair terms need of each pair.
    const PAIRS: Pairs;
    /// Whether the rows add their wall images' terms ([`PairSum::image`]); a sum without them
    /// says why (see the module's table).
    const IMAGES: bool;
    /// Row a's sums before its neighbours: the particle's own term, if any.
    fn start(&self, a: usize) -> Self::Row;
    /// Adds the pair (a, p.b).
    fn pair(&self, row: &mut Self::Row, p: &Pair);
    /// Adds the image of particle `im.b` (x_a - x_b' in `im.delta`, F in `im.f`).
    fn image(&self, row: &mut Self::Row, im: &Image);
    /// Writes the row's result into `out`, which holds its initial value.
    fn finish(&self, row: Self::Row, out: &mut Self::Out);
    /// With [`Pairs::Selected`]: whether neighbour b takes part.
    fn selects(&self, _b: usize) -> bool {
        true
    }
}

/// Calls `f(i, &mut out[i], scratch)` for every i, in parallel over fixed chunks of [`CHUNK`]
/// items, with one `scratch` per chunk: the split never depends on the thread count and each
/// item is computed by one task, so neither do the results.
pub fn for_each_row<O, S>(out: &mut [O], f: impl Fn(usize, &mut O, &mut S) + Sync)
where
    O: Send,
    S: Default,
{
    out.par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(c, chunk)| {
            let mut scratch = S::default();
            for (k, o) in chunk.iter_mut().enumerate() {
                f(c * CHUNK + k, o, &mut scratch);
            }
        });
}

/// Rows whose items are lists: `f(i, scratch, items)` appends row i's items, in parallel over
/// fixed chunks as [`for_each_row`]. Returns the rows in compressed form (offsets, items).
pub fn collect_rows<T, S>(
    n: usize,
    f: impl Fn(usize, &mut S, &mut Vec<T>) + Sync,
) -> (Vec<u32>, Vec<T>)
where
    T: Send,
    S: Default,
{
    let parts: Vec<(Vec<u32>, Vec<T>)> = (0..n)
        .into_par_iter()
        .step_by(CHUNK)
        .map(|start| {
            let (mut counts, mut items, mut scratch) = (Vec::new(), Vec::new(), S::default());
            for i in start..(start + CHUNK).min(n) {
                let before = items.len();
                f(i, &mut scratch, &mut items);
                counts.push((items.len() - before) as u32);
            }
            (counts, items)
        })
        .collect();
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0);
    let mut all = Vec::new();
    for (counts, items) in parts {
        for c in counts {
            let last = *offsets.last().expect("starts with 0");
            offsets.push(last + c);
        }
        all.extend(items);
    }
    (offsets, all)
}

/// Sums `sum` over the rows a with `rows[a]`, writing each into `out[a]` (the others are left
/// as they are).
pub fn sum_rows<S: PairSum>(ns: &NeighbourState, rows: &[bool], sum: &S, out: &mut [S::Out]) {
    for_each_row(out, |a, o, buf: &mut Vec<Pair>| {
        if rows[a] {
            sum_row(ns, sum, a, buf, o);
        }
    });
}

/// One row: its start, the real neighbours, the images, the result.
#[inline(always)]
fn sum_row<S: PairSum>(
    ns: &NeighbourState,
    sum: &S,
    a: usize,
    buf: &mut Vec<Pair>,
    out: &mut S::Out,
) {
    let mut row = sum.start(a);
    match S::PAIRS {
        Pairs::Gradients => {
            for p in ns.pairs_into(a, buf).iter() {
                sum.pair(&mut row, p);
            }
        }
        Pairs::Distances => {
            for p in ns.distances_into(a, buf).iter() {
                sum.pair(&mut row, p);
            }
        }
        Pairs::Selected => {
            for &b in ns.list.of(a) {
                let b = b as usize;
                if !sum.selects(b) {
                    continue;
                }
                let x_ab = ns.delta(a, b);
                let r2 = x_ab.length_squared();
                if ns.in_support(r2) {
                    let r = r2.sqrt();
                    sum.pair(&mut row, &Pair { b, x_ab, r, f: 0.0 });
                }
            }
        }
    }
    if S::IMAGES {
        for im in ns.images.of(a) {
            sum.image(&mut row, im);
        }
    }
    sum.finish(row, out);
}

/// Where a [`PairLoop`]'s output starts, for every particle (the rows not summed keep it).
#[derive(Clone, Copy, Debug)]
pub enum Initial<T> {
    /// This value.
    Value(T),
    /// The particle's own value of the component (this one for a particle without it).
    Current(T),
}

/// A sum's output column, kept from step to step (its allocation reused): computed for the
/// rows of the particles that carry a marker component, and written back into the component
/// `T` of every particle that has it.
pub struct PairLoop<T> {
    out: Vec<T>,
}

impl<T> Default for PairLoop<T> {
    fn default() -> Self {
        PairLoop { out: Vec::new() }
    }
}

impl<T: hecs::Component + Copy> PairLoop<T> {
    /// Sums `sum` over the rows of the particles that carry `R`, from `initial`, and writes the
    /// results into the particles' `T`; returns them (frame order).
    pub fn run<R, S>(
        &mut self,
        world: &World,
        ns: &NeighbourState,
        initial: Initial<T>,
        sum: &S,
    ) -> &[T]
    where
        R: hecs::Component,
        S: PairSum<Out = T>,
    {
        let frame = &ns.frame;
        match initial {
            Initial::Value(v) => {
                self.out.clear();
                self.out.resize(frame.len(), v);
            }
            Initial::Current(default) => frame.gather_into(world, &mut self.out, default),
        }
        sum_rows(ns, &frame.mask::<R>(world), sum, &mut self.out);
        frame.scatter(world, &self.out);
        &self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::wall_images::WallImageBuilder;
    use crate::boundary::walls::{Segment, Walls};
    use crate::neighbours::NeighbourSearch;

    /// A jittered block of fluid in a tank of geometric walls, with its neighbour lists and
    /// wall images.
    fn tank() -> (World, Resources) {
        let kernel = Kernel::with_support(KernelKind::Cubic, 0.13);
        let c = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)].map(|(x, y)| DVec2::new(x, y));
        let walls = Walls::new((0..4).map(|i| Segment::new(c[i], c[(i + 1) % 4])).collect());
        let mut world = World::new();
        let mut seed = 99u64;
        let mut jitter = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.01
        };
        for i in 0..20 {
            for j in 0..12 {
                let x = DVec2::new(0.025 + 0.05 * i as f64, 0.025 + 0.05 * j as f64);
                world.spawn((Position(x + DVec2::new(jitter(), jitter())), Fluid));
            }
        }
        let mut res = Resources::default();
        res.insert(Stats::default());
        res.insert(kernel);
        res.insert(walls.unwrap());
        NeighbourSearch::new(kernel, false, 0.0)
            .start(&mut world, &mut res)
            .unwrap();
        WallImageBuilder::new().start(&mut world, &mut res).unwrap();
        (world, res)
    }

    /// sum x_ab F over the pairs, and over the images where `IMAGES`.
    struct FirstMoment<const IMAGES: bool>;

    impl<const I: bool> PairSum for FirstMoment<I> {
        type Row = (DVec2, usize);
        type Out = (DVec2, usize);
        const PAIRS: Pairs = Pairs::Gradients;
        const IMAGES: bool = I;
        fn start(&self, _a: usize) -> Self::Row {
            (DVec2::ZERO, 0)
        }
        fn pair(&self, row: &mut Self::Row, p: &Pair) {
            row.0 += p.x_ab * p.f;
        }
        fn image(&self, row: &mut Self::Row, im: &Image) {
            row.0 += im.delta * im.f;
            row.1 += 1;
        }
        fn finish(&self, row: Self::Row, out: &mut Self::Out) {
            *out = row;
        }
    }

    fn sums<const I: bool>(ns: &NeighbourState, threads: usize) -> Vec<(DVec2, usize)> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut out = vec![(DVec2::NAN, usize::MAX); ns.frame.len()];
        let rows = vec![true; ns.frame.len()];
        pool.install(|| sum_rows(ns, &rows, &FirstMoment::<I>, &mut out));
        out
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let (_world, res) = tank();
        let ns = res.expect::<NeighbourState>();
        let one = sums::<true>(ns, 1);
        assert_eq!(one, sums::<true>(ns, 3));
        // The rows near the walls took their images; without them, none.
        let images: usize = one.iter().map(|o| o.1).sum();
        assert_eq!(images, ns.images.len());
        assert!(images > 100, "{images} images");
        assert!(sums::<false>(ns, 2).iter().all(|o| o.1 == 0));
    }
}
