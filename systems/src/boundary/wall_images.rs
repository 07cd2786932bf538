//! Mirror images across wall planes (Takeda et al. 1994; Cummins & Rudman 1999): a fluid
//! particle near a wall sees, beside its real neighbours, the mirror images of its neighbours
//! and of itself across each wall within reach (and across both walls of a right-angled
//! corner), with the same mass, density and pressure and the velocity reflected (free slip).
//! The wall then acts as a plane of symmetry: the kernel support is complete, and the pressure
//! of the fluid itself holds the fluid off the wall. Geometric reflection keeps the particles
//! inside; the images make the sums at the wall right.
//!
//! Built each step (BoundaryPre) into [`NeighbourState::images`] ([`crate::images`]); the pair
//! loops that take images add the image terms of a row after the real ones
//! ([`crate::pair_sum`] says which do).

use crate::boundary::chains::SMOOTH_TURN_DEG;
use crate::boundary::walls::{NearWalls, Segment, Walls};
use crate::images::{Image, ImagePairs};
use crate::neighbours::NeighbourState;
use crate::pair_sum::collect_rows;
use sph_engine::prelude::*;

/// The reflection matrix I - 2 n n^T.
fn reflection(n: DVec2) -> [f64; 4] {
    [
        1.0 - 2.0 * n.x * n.x,
        -2.0 * n.x * n.y,
        -2.0 * n.x * n.y,
        1.0 - 2.0 * n.y * n.y,
    ]
}

fn compose(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] + a[1] * b[2],
        a[0] * b[1] + a[1] * b[3],
        a[2] * b[0] + a[3] * b[2],
        a[2] * b[1] + a[3] * b[3],
    ]
}

/// Builds the image table each step for the fluid particles.
pub struct WallImageBuilder {
    index: Option<NearWalls>,
    planes: Vec<Plane>,
    candidates: Candidates,
    /// The walls' version the index and planes were built for.
    version: u64,
}

impl WallImageBuilder {
    pub fn new() -> Self {
        WallImageBuilder {
            index: None,
            planes: Vec::new(),
            candidates: Candidates::default(),
            version: 0,
        }
    }
}

/// The images that can come within the support of each fluid particle before the neighbour
/// lists are next rebuilt, found when they are (the Verlet idea applied to images): a source
/// among the particle's list candidates, a wall within support + skin/2 of it, an image within
/// support + skin. Until the rebuild no particle moves more than skin/2 and a mirror image
/// moves as its source does, so no image within the support is missed; each step then tests
/// only these few (about 1.5 per image made) instead of every neighbour against every near wall.
#[derive(Default)]
struct Candidates {
    /// `NeighbourState::builds` of the lists they were found from (None: not yet found).
    builds: Option<u64>,
    offsets: Vec<u32>,
    items: Vec<Candidate>,
}

/// A possible image of `b` across wall `k`, or across `k` and then the corner's second wall
/// `m`. Each (b, k) entry comes before its corner entries, in the order in which the images
/// are made, so that the table keeps the order (and the sums their bits) of a search over
/// every neighbour.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    b: u32,
    k: u32,
    m: u32,
}

/// `Candidate::m` of an image across one wall.
const ONE_WALL: u32 = u32::MAX;

impl Candidates {
    fn of(&self, a: usize) -> &[Candidate] {
        &self.items[self.offsets[a] as usize..self.offsets[a + 1] as usize]
    }
}

/// A wall's line with what the image search asks of it at every pair, computed once: the
/// normal is a square root and a division, and it was taken four times per pair and wall.
/// The formulas are those of [`Segment`], so the images are bit for bit the same.
struct Plane {
    a: DVec2,
    /// Unit normal to the fluid side.
    n: DVec2,
    /// b - a.
    d: DVec2,
    reflect: [f64; 4],
    /// The corner gaps at its ends a and b ([`Gap`]), where there is one.
    ends: [Option<Gap>; 2],
    /// At a convex joint of a curve's chords at its end b, the next chord's start and
    /// direction: the sources beside neither chord (in the wedge between their normals) are
    /// mirrored across this one.
    wedge: Option<(DVec2, DVec2)>,
}

/// This wall's half of the sector that the one-wall images leave empty behind an obtuse
/// concave corner. Each wall mirrors only the sources beside it (past the end of a wall
/// piece, at a convex corner, a mirror image would land in the fluid), so behind a concave
/// corner of interior angle theta between 90 and 180 degrees a sector of 180 - theta is left
/// empty (60 degrees at the sloped tank's 120-degree corner): a particle in the corner has a
/// support that much short, a low density and pressure, and the fluid pushes it into the
/// corner. There the sources past the end are mirrored too, each wall filling its half of the
/// sector (split along its bisector), so that the two walls' images tile it from 120 degrees
/// up. Between 90 and 120 they fill only 2 (theta - 90) of it (the rest would take images of
/// images); a right angle is filled by the corner images, an acute one is not filled.
#[derive(Clone, Copy, Debug)]
struct Gap {
    /// The corner.
    c: DVec2,
    /// The sector's bisector, pointing away from the fluid.
    g: DVec2,
    /// The sign of `g.perp_dot(x - c)` on this wall's half.
    sign: f64,
}

impl Gap {
    /// The gap of walls `k` and then `m` meeting at `c`, as (k's half, m's half), where `m`
    /// turns into the fluid at an obtuse angle.
    fn between(k: &Plane, m: &Plane, c: DVec2) -> Option<(Gap, Gap)> {
        let concave = k.n.dot(m.d) > 0.0;
        if !concave || k.n.dot(m.n) < RIGHT_ANGLE {
            return None;
        }
        let g = (-k.n - m.n).normalize();
        let half = |n: DVec2| Gap {
            c,
            g,
            sign: g.perp_dot(-n).signum(),
        };
        Some((half(k.n), half(m.n)))
    }

    /// Whether an image at `x` lies in this wall's half.
    fn holds(&self, x: DVec2) -> bool {
        self.g.perp_dot(x - self.c) * self.sign > 0.0
    }
}

/// The planes of `segments`, each with the gaps at the concave corners where a segment ends at
/// the start of another (the walls' polylines: the same point, bit for bit).
fn planes(segments: &[Segment]) -> Vec<Plane> {
    let key = |p: DVec2| (p.x.to_bits(), p.y.to_bits());
    let starts: std::collections::HashMap<_, usize> = segments
        .iter()
        .enumerate()
        .map(|(i, s)| (key(s.a), i))
        .collect();
    let mut planes: Vec<Plane> = segments.iter().map(Plane::new).collect();
    for (k, s) in segments.iter().enumerate() {
        let Some(&m) = starts.get(&key(s.b)) else {
            continue;
        };
        if let Some((gk, gm)) = Gap::between(&planes[k], &planes[m], s.b) {
            planes[k].ends[1] = Some(gk);
            planes[m].ends[0] = Some(gm);
        } else if planes[k].n.dot(planes[m].d) < 0.0
            && planes[k].n.dot(planes[m].n) > SMOOTH_TURN_DEG.to_radians().cos()
        {
            planes[k].wedge = Some((planes[m].a, planes[m].d));
        }
    }
    planes
}

impl Plane {
    fn new(s: &Segment) -> Self {
        let n = s.normal();
        Plane {
            a: s.a,
            n,
            d: s.b - s.a,
            reflect: reflection(n),
            ends: [None; 2],
            wedge: None,
        }
    }

    /// The image of `x` across this wall where it is made: `x` beside the wall, past an end at
    /// a concave corner's [`Gap`] with its image in this wall's half of it, or past its end b
    /// at a curve's convex joint and before the next chord's start (the wedge).
    #[inline]
    fn image_of(&self, x: DVec2) -> Option<DVec2> {
        let t = (x - self.a).dot(self.d) / self.d.length_squared();
        let image = self.mirror(x);
        if (0.0..=1.0).contains(&t) {
            return Some(image);
        }
        if t > 1.0 && self.wedge.is_some_and(|(a, d)| (x - a).dot(d) < 0.0) {
            return Some(image);
        }
        let end = if t < 0.0 { self.ends[0] } else { self.ends[1] };
        end.is_some_and(|g| g.holds(image)).then_some(image)
    }

    /// As [`Segment::side`].
    #[inline]
    fn side(&self, x: DVec2) -> f64 {
        (x - self.a).dot(self.n)
    }

    /// As [`Segment::mirror`].
    #[inline]
    fn mirror(&self, x: DVec2) -> DVec2 {
        x - 2.0 * self.side(x) * self.n
    }

    /// Whether `x` projects onto the segment ([`Segment::along`] in [0, 1]).
    #[inline]
    fn projects_onto(&self, x: DVec2) -> bool {
        (0.0..=1.0).contains(&((x - self.a).dot(self.d) / self.d.length_squared()))
    }

    /// Whether `x` lies beside the wall: on its fluid side and projecting onto the segment.
    #[inline]
    fn beside(&self, x: DVec2) -> bool {
        self.side(x) >= 0.0 && self.projects_onto(x)
    }
}

impl Default for WallImageBuilder {
    fn default() -> Self {
        Self::new()
    }
}

/// Two walls whose normals are this close to perpendicular make corner images.
const RIGHT_ANGLE: f64 = 1e-3;

/// The candidates of fluid particle `a` ([`Candidates`]) from the lists just rebuilt.
fn candidates_of(
    a: usize,
    ns: &NeighbourState,
    (walls, planes): (&Walls, &[Plane]),
    near: &mut Vec<usize>,
    out: &mut Vec<Candidate>,
) {
    let xa = ns.frame.positions[a];
    // A margin of 1e-9 of the radii, so that rounding never drops a candidate.
    let grow = 1.0 + 1e-9;
    walls.within(xa, (ns.radius + 0.5 * ns.skin) * grow, near);
    if near.is_empty() {
        return;
    }
    let reach2 = ((ns.radius + ns.skin) * grow).powi(2);
    let close = |image: DVec2| (xa - image).length_squared() < reach2;
    let sources = std::iter::once(a).chain(ns.list.of(a).iter().map(|&b| b as usize));
    for b in sources {
        let xb = ns.frame.positions[b];
        for (i, &k) in near.iter().enumerate() {
            let wk = &planes[k];
            let once = wk.mirror(xb);
            let at = out.len();
            out.push(Candidate {
                b: b as u32,
                k: k as u32,
                m: ONE_WALL,
            });
            for &m in &near[i + 1..] {
                let wm = &planes[m];
                if wm.n.dot(wk.n).abs() < RIGHT_ANGLE && close(wm.mirror(once)) {
                    out.push(Candidate {
                        b: b as u32,
                        k: k as u32,
                        m: m as u32,
                    });
                }
            }
            // The one-wall entry stays if its image can come within reach or a corner image
            // of it can (the corner images are made only where it passes its tests).
            if out.len() == at + 1 && !close(once) {
                out.pop();
            }
        }
    }
}

/// The images of fluid particle `a` this step, from its candidates.
fn images_of(
    a: usize,
    ns: &NeighbourState,
    kernel: &Kernel,
    (walls, index, planes): (&Walls, &NearWalls, &[Plane]),
    candidates: &[Candidate],
    near: &mut Vec<usize>,
    out: &mut Vec<Image>,
) {
    if candidates.is_empty() {
        return;
    }
    let xa = ns.frame.positions[a];
    index.within(walls, xa, near);
    if near.is_empty() {
        return;
    }
    let r2max = kernel.support() * kernel.support();
    let mut push = |b: usize, image: DVec2, reflect: [f64; 4], offset: DVec2| {
        let delta = xa - image;
        let r2 = delta.length_squared();
        if r2 < r2max {
            let r = r2.sqrt();
            out.push(Image {
                b: b as u32,
                delta,
                f: kernel.f_over_r(r),
                reflect,
                offset,
                shift: image - ns.frame.positions[b],
            });
        }
    };
    // (I - R) v_wall for wall k at x: what a moving wall adds to an image's velocity.
    let moves = !walls.moving().is_empty();
    let offset = |k: usize, reflect: [f64; 4], x: DVec2| -> DVec2 {
        if !moves {
            return DVec2::ZERO;
        }
        let w = walls.velocity_at(k, x);
        let r = reflect;
        w - DVec2::new(r[0] * w.x + r[1] * w.y, r[2] * w.x + r[3] * w.y)
    };
    // Every image within reach of a comes from a neighbour of a (or a): a point and its image
    // lie on opposite sides, so |x_a - x_b'| >= |x_a - x_b| for b on a's side of the wall.
    // (Not so for a wall whose line a is behind, at a convex corner: there a source beyond the
    // support can have an image within it. The sources stay the neighbours within the support.)
    // The normal part of x_a - x_b' is side(a) + side(b) (across a second, perpendicular wall
    // as well), so a b farther than support - side(a) from the wall has no image within reach
    // (with a margin of 1e-9 of the support, so that this test never drops an image that the
    // distance test, rounded differently, would keep).
    // A point is mirrored across a wall only when it lies beside it (projects onto the
    // segment): past the end of a wall piece, at a convex corner (the top of a block on the
    // floor), its mirror image would land in the fluid. Two exceptions ([`Plane::image_of`]):
    // past the end at an obtuse concave corner, into the wall's half of the gap behind it
    // ([`Gap`]); and at a convex joint of a curve's chords, the wedge between the two normals
    // (beside neither chord), across the first chord.
    // The walls taking part are those within the support of a now (`near`).
    let reach = kernel.support() * (1.0 + 1e-9);
    // The one-wall image of the current (b, k) and whether it passed its tests.
    let mut once: Option<(DVec2, DVec2)> = None;
    for c in candidates {
        let (b, k) = (c.b as usize, c.k as usize);
        let xb = ns.frame.positions[b];
        let wk = &planes[k];
        if c.m == ONE_WALL {
            let source = b == a || ns.in_support(ns.delta(a, b).length_squared());
            let side = wk.side(xb);
            once = (source && near.contains(&k) && side >= 0.0 && side < reach - wk.side(xa))
                .then(|| wk.image_of(xb))
                .flatten()
                .map(|image| (image, offset(k, wk.reflect, xb)));
            if let Some((image, o)) = once {
                push(b, image, wk.reflect, o);
            }
        } else if let Some((image, o)) = once.filter(|_| wk.projects_onto(xb)) {
            let m = c.m as usize;
            let wm = &planes[m];
            if near.contains(&m) && wm.beside(xb) {
                let r = wm.reflect;
                let turned = DVec2::new(r[0] * o.x + r[1] * o.y, r[2] * o.x + r[3] * o.y);
                let o2 = offset(m, r, image) + turned;
                push(b, wm.mirror(image), compose(r, wk.reflect), o2);
            }
        }
    }
}

/// Every fluid particle's candidates, in chunks across the threads.
fn find_candidates(
    ns: &NeighbourState,
    walls: &Walls,
    planes: &[Plane],
    fluid: &[bool],
) -> Candidates {
    let (offsets, items) = collect_rows(ns.frame.len(), |a, near, items| {
        if fluid[a] {
            candidates_of(a, ns, (walls, planes), near, items);
        }
    });
    Candidates {
        builds: Some(ns.builds),
        offsets,
        items,
    }
}

impl System for WallImageBuilder {
    fn name(&self) -> &str {
        "wall_images"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Reads
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        // The start-of-run passes (equation of state, free surface) see the images too.
        self.run(world, res)
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let kernel = *res.expect::<Kernel>();
        let Some(mut walls) = res.remove::<Walls>() else {
            return Ok(());
        };
        if !walls.moving().is_empty() {
            // Moving walls where they are at the start of this pass; the geometry built
            // from them, and the candidates found near them, are then out of date.
            let c = *res.expect::<Clock>();
            let (pass, passes) = res.get::<Substep>().map_or((0, 1), |s| (s.index, s.count));
            walls.place(c.time + c.dt * pass as f64 / passes as f64);
        }
        // Moved walls, or another part of them held (a distributed run's new cuts).
        if walls.version != self.version {
            self.version = walls.version;
            self.index = None;
            self.candidates.builds = None;
        }
        if self.index.is_none() {
            self.index = Some(NearWalls::new(&walls, kernel.support()));
            self.planes = planes(&walls.segments);
        }
        let planes = &self.planes;
        let index = self.index.as_ref().expect("built above");
        let Some(ns) = res.get::<NeighbourState>() else {
            res.insert(walls);
            return Ok(());
        };
        let fluid = ns.frame.mask::<Fluid>(world);
        let n = ns.frame.len();
        if self.candidates.builds != Some(ns.builds) {
            self.candidates = find_candidates(ns, &walls, planes, &fluid);
        }
        let candidates = &self.candidates;
        let (offsets, items) = collect_rows(n, |a, near, items| {
            if fluid[a] {
                let walls = (&walls, index, planes.as_slice());
                images_of(a, ns, &kernel, walls, candidates.of(a), near, items);
            }
        });
        let table = ImagePairs { offsets, items };
        // The owned particles' images (all of them in a single process).
        let count = match ns.frame.owned(world) {
            None => table.len(),
            Some(owned) => (0..n)
                .filter(|&a| owned[a])
                .map(|a| table.of(a).len())
                .sum(),
        };
        res.expect_mut::<NeighbourState>().images = table;
        res.expect_mut::<Stats>().set("wall_images", count as f64);
        res.insert(walls);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::NeighbourSearch;

    /// The image table against a search over every neighbour within the support and every
    /// wall with `Segment`'s own formulas and no shortcut: same images, same order, same bits.
    /// Fluid fills a tank with a block on its floor (right-angled corners, convex ones on the
    /// block), jittered so that pairs fall at every distance, some at the support's edge.
    #[test]
    fn images_are_those_of_a_search_over_everything() {
        let kernel = Kernel::with_support(KernelKind::Cubic, 0.1);
        let outline = [
            (0.0, 0.0),
            (0.4, 0.0),
            (0.4, 0.2),
            (0.6, 0.2),
            (0.6, 0.0),
            (1.0, 0.0),
            (1.0, 1.0),
            (0.0, 1.0),
        ];
        let pts: Vec<DVec2> = outline.iter().map(|&(x, y)| DVec2::new(x, y)).collect();
        let segments: Vec<Segment> = (0..pts.len())
            .map(|i| Segment::new(pts[i], pts[(i + 1) % pts.len()]))
            .collect();
        let walls = Walls::new(segments.clone()).unwrap();
        let mut world = World::new();
        let mut seed = 12345u64;
        let mut jitter = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.02
        };
        for i in 0..25 {
            for j in 0..12 {
                let x = DVec2::new(0.02 + 0.04 * i as f64, 0.02 + 0.04 * j as f64)
                    + DVec2::new(jitter(), jitter());
                let in_block = x.x > 0.4 && x.x < 0.6 && x.y < 0.2;
                if !in_block {
                    world.spawn((Position(x), Fluid));
                }
            }
        }
        let mut res = Resources::default();
        res.insert(Stats::default());
        res.insert(kernel);
        res.insert(walls);
        let skin = 0.2 * kernel.support();
        let mut search = NeighbourSearch::new(kernel, false, skin);
        search.start(&mut world, &mut res).unwrap();
        let mut builder = WallImageBuilder::new();
        builder.start(&mut world, &mut res).unwrap();
        let anchor: Vec<(hecs::Entity, DVec2)> = world
            .query::<(hecs::Entity, &Position)>()
            .iter()
            .map(|(e, p)| (e, p.0))
            .collect();
        let mut total = 0;
        // The positions the lists were built at, then three sets of moves of just under half
        // the skin from them, which keep the lists (so the images come from the candidates
        // found at the build).
        for round in 0..4 {
            if round > 0 {
                for &(e, x0) in &anchor {
                    let angle = 400.0 * jitter();
                    let step = DVec2::new(angle.cos(), angle.sin()) * (0.499 * skin);
                    world.get::<&mut Position>(e).unwrap().0 = x0 + step;
                }
                search.run(&mut world, &mut res).unwrap();
                builder.run(&mut world, &mut res).unwrap();
                assert_eq!(
                    res.expect::<NeighbourState>().builds,
                    0,
                    "the lists were kept"
                );
            }
            total += check_against_search_over_everything(&res, &segments, kernel.support());
        }
        // The scene has images at plane walls and at concave and convex corners.
        assert!(total > 500, "{total} images");
    }

    /// Compares the image table in `res` with a search over every neighbour within the support
    /// and every wall, with `Segment`'s own formulas; returns the number of images.
    fn check_against_search_over_everything(
        res: &Resources,
        segments: &[Segment],
        r: f64,
    ) -> usize {
        let ns = res.expect::<NeighbourState>();
        let x = &ns.frame.positions;
        let mut total = 0;
        let beside = |s: &Segment, p: DVec2| s.side(p) >= 0.0 && (0.0..=1.0).contains(&s.along(p));
        for a in 0..x.len() {
            let near: Vec<usize> = (0..segments.len())
                .filter(|&k| segments[k].distance(x[a]) < r)
                .collect();
            let mut expected = Vec::new();
            let mut push = |b: usize, image: DVec2| {
                let delta = x[a] - image;
                if delta.length_squared() < r * r {
                    expected.push((b as u32, delta));
                }
            };
            let sources = std::iter::once(a)
                .chain((0..x.len()).filter(|&b| b != a && (x[a] - x[b]).length() < r));
            for b in sources {
                for (i, &k) in near.iter().enumerate() {
                    let wk = &segments[k];
                    if !beside(wk, x[b]) {
                        continue;
                    }
                    let once = wk.mirror(x[b]);
                    push(b, once);
                    for &m in &near[i + 1..] {
                        let wm = &segments[m];
                        if wm.normal().dot(wk.normal()).abs() < RIGHT_ANGLE && beside(wm, x[b]) {
                            push(b, wm.mirror(once));
                        }
                    }
                }
            }
            let got: Vec<(u32, DVec2)> =
                ns.images.of(a).iter().map(|im| (im.b, im.delta)).collect();
            assert_eq!(got, expected, "images of particle {a} at {:?}", x[a]);
            total += got.len();
        }
        total
    }

    /// The neighbour lists and the image table of the fluid in `world` by `segments`.
    fn imaged(world: &mut World, segments: &[Segment], kernel: Kernel) -> Resources {
        let mut res = Resources::default();
        res.insert(Stats::default());
        res.insert(kernel);
        res.insert(Walls::new(segments.to_vec()).unwrap());
        let mut search = NeighbourSearch::new(kernel, false, 0.2 * kernel.support());
        search.start(world, &mut res).unwrap();
        WallImageBuilder::new().start(world, &mut res).unwrap();
        res
    }

    /// At an obtuse concave corner (a floor, then a wall rising at `angle` from it: the fluid's
    /// interior angle 180 - angle), a fluid particle next to the corner has the kernel sum of an
    /// interior one, sum over itself, its neighbours and the images of V W, V = dx^2 (on a
    /// lattice 20 to a support radius: within 1 % inside), and no image lands in the fluid.
    /// The 2 % allows for the lattice clipped along the sloping wall (measured: 0.991 to 0.997
    /// of the interior sum). Checked to fail with the sources past each wall's end not
    /// mirrored: at the 150-degree corner the sum was 0.929 (a twelfth of the support empty;
    /// a sixth at 120 degrees). Between 90
    /// and 120 degrees the sources past the ends cannot fill the gap (at 100 degrees the sum
    /// is 0.85): not asserted.
    #[test]
    fn an_obtuse_corner_gives_a_full_support() {
        for degrees in [30.0f64, 50.0, 60.0] {
            let (sin, cos) = degrees.to_radians().sin_cos();
            let top = DVec2::new(0.5 * cos, 0.5 * sin) / sin.max(0.5);
            let segments = vec![
                Segment::new(DVec2::new(-0.5, 0.0), DVec2::ZERO),
                Segment::new(DVec2::ZERO, top),
            ];
            let kernel = Kernel::with_support(KernelKind::Cubic, 0.1);
            let dx = 0.005;
            let mut world = World::new();
            for i in -60..60 {
                for j in 0..60 {
                    let x = DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                    // Off the walls' lines (a point on one is its own image).
                    if segments.iter().all(|s| s.side(x) > 1e-9) {
                        world.spawn((Position(x), Fluid));
                    }
                }
            }
            let res = imaged(&mut world, &segments, kernel);
            let ns = res.expect::<NeighbourState>();
            let x = &ns.frame.positions;
            let nearest = |p: DVec2| {
                (0..x.len())
                    .min_by(|&a, &b| (x[a] - p).length().total_cmp(&(x[b] - p).length()))
                    .unwrap()
            };
            let sum = |a: usize| {
                let real: f64 = std::iter::once(0.0)
                    .chain(
                        ns.list
                            .of(a)
                            .iter()
                            .map(|&b| ns.delta(a, b as usize).length()),
                    )
                    .map(|r| kernel.w(r))
                    .sum();
                let images: f64 = ns
                    .images
                    .of(a)
                    .iter()
                    .map(|im| kernel.w(im.delta.length()))
                    .sum();
                (real + images) * dx * dx
            };
            let interior = sum(nearest(DVec2::new(-0.15, 0.15)));
            assert!((interior - 1.0).abs() < 0.01, "interior sum {interior}");
            let corner = sum(nearest(DVec2::new(-0.5 * dx, 0.5 * dx)));
            assert!(
                (corner / interior - 1.0).abs() < 0.02,
                "{degrees} degrees: the corner's sum is {corner}, the interior's {interior}"
            );
            for (a, &xa) in x.iter().enumerate() {
                for im in ns.images.of(a) {
                    let at = xa - im.delta;
                    assert!(
                        segments.iter().any(|s| s.side(at) < 0.0),
                        "{degrees} degrees: an image at {at:?} in the fluid"
                    );
                }
            }
        }
    }

    /// Over a convex curve of chords (a half-disk on a floor, 16 chords turning 11.25 degrees
    /// each), a fluid particle just outside a joint, beside neither chord (in the wedge between
    /// their normals), has its own mirror image across the first of them, and each of its
    /// neighbours in the wedge theirs; no image lands in the fluid. Checked to fail with the
    /// wedge's sources not mirrored (no image of the particle). The sloped tank's reflection
    /// planes measure what it does: the fluid over its bump 19-24 % below hydrostatic without
    /// it, 1.3 % with it at 1.4 cm (docs/validation/matrix.md).
    #[test]
    fn the_joints_of_a_curve_mirror_the_wedge_between_their_normals() {
        let (r, c) = (0.1, DVec2::new(0.1, 0.0));
        let mut pts = vec![DVec2::new(-0.05, 0.0)];
        pts.extend((0..=16).map(|k| {
            let a = std::f64::consts::PI * (1.0 - k as f64 / 16.0);
            c + r * DVec2::new(a.cos(), a.sin())
        }));
        pts.push(DVec2::new(0.25, 0.0));
        let segments: Vec<Segment> = pts.windows(2).map(|w| Segment::new(w[0], w[1])).collect();
        let kernel = Kernel::with_support(KernelKind::Cubic, 0.04);
        let dx = 0.002;
        let in_bump = |x: DVec2| segments[1..17].iter().all(|s| s.side(x) < 1e-9);
        let mut world = World::new();
        for i in -25..125 {
            for j in 0..125 {
                let x = DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                if !in_bump(x) && segments.iter().all(|s| s.distance(x) > 1e-9) {
                    world.spawn((Position(x), Fluid));
                }
            }
        }
        // Just outside three joints, on their bisectors.
        let joints = [4, 8, 12].map(|k| pts[1 + k]);
        for &j in &joints {
            world.spawn((Position(j + (j - c).normalize() * (0.3 * dx)), Fluid));
        }
        let res = imaged(&mut world, &segments, kernel);
        let ns = res.expect::<NeighbourState>();
        let x = &ns.frame.positions;
        let beside = |s: &Segment, p: DVec2| (0.0..=1.0).contains(&s.along(p));
        for (&k, &j) in [4usize, 8, 12].iter().zip(&joints) {
            let a = (0..x.len())
                .min_by(|&p, &q| (x[p] - j).length().total_cmp(&(x[q] - j).length()))
                .unwrap();
            let (before, after) = (&segments[k], &segments[k + 1]);
            // Every source within the support in the wedge (a itself included) has an image.
            let wedge: Vec<usize> = std::iter::once(a)
                .chain(ns.list.of(a).iter().map(|&b| b as usize))
                .filter(|&b| (x[a] - x[b]).length() < kernel.support())
                .filter(|&b| !beside(before, x[b]) && !beside(after, x[b]))
                .filter(|&b| (x[b] - j).length() < 0.5 * kernel.support())
                .collect();
            assert!(
                wedge.contains(&a),
                "joint {k}: the particle is in the wedge"
            );
            for b in wedge {
                assert!(
                    ns.images.of(a).iter().any(|im| im.b as usize == b),
                    "joint {k}: no image of the wedge's particle at {:?}",
                    x[b]
                );
            }
        }
        for (a, &xa) in x.iter().enumerate() {
            for im in ns.images.of(a) {
                let at = xa - im.delta;
                assert!(at.y < 0.0 || in_bump(at), "an image at {at:?} in the fluid");
            }
        }
    }

    #[test]
    fn reflections_mirror_velocities() {
        let r = reflection(DVec2::new(0.0, 1.0));
        let img = Image {
            b: 0,
            delta: DVec2::ZERO,
            f: 0.0,
            reflect: r,
            offset: DVec2::ZERO,
            shift: DVec2::ZERO,
        };
        assert_eq!(img.velocity(DVec2::new(1.0, -2.0)), DVec2::new(1.0, 2.0));
        let corner = Image {
            reflect: compose(reflection(DVec2::new(1.0, 0.0)), r),
            ..img
        };
        assert_eq!(
            corner.velocity(DVec2::new(1.0, -2.0)),
            DVec2::new(-1.0, 2.0)
        );
    }
}
