//! Walls as line segments: the geometry that geometric reflection and free-surface detection
//! share (a resource). Segments are looked up through an R-tree, so a scene with many wall
//! pieces (a beach, a tank with obstacles) costs a tree query per particle, not a scan.

use crate::boundary::motion::Motion;
use rstar::primitives::{GeomWithData, Line};
use rstar::{RTree, AABB};
use serde::{Deserialize, Serialize};
use sph_engine::log::{WallLine, WallOutline};
use sph_engine::prelude::*;

/// A wall segment from `a` to `b`; the fluid is on its left (walk a -> b with the fluid on the
/// left hand), so a closed tank listed counter-clockwise has every normal pointing inside.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    pub a: DVec2,
    pub b: DVec2,
}

impl Segment {
    pub fn new(a: DVec2, b: DVec2) -> Self {
        Segment { a, b }
    }

    /// Unit normal pointing to the fluid side.
    pub fn normal(&self) -> DVec2 {
        (self.b - self.a).perp().normalize()
    }

    pub fn length(&self) -> f64 {
        (self.b - self.a).length()
    }

    /// Signed distance of `x` from the wall's line, positive on the fluid side.
    pub fn side(&self, x: DVec2) -> f64 {
        (x - self.a).dot(self.normal())
    }

    /// The mirror image of `x` across the wall's line.
    pub fn mirror(&self, x: DVec2) -> DVec2 {
        x - 2.0 * self.side(x) * self.normal()
    }

    /// Where `x` projects onto the segment's line, as the fraction of the way from a to b
    /// (in [0, 1] when beside the segment).
    pub fn along(&self, x: DVec2) -> f64 {
        let d = self.b - self.a;
        (x - self.a).dot(d) / d.length_squared()
    }

    /// Distance from `x` to the segment (not its line).
    pub fn distance(&self, x: DVec2) -> f64 {
        let d = self.b - self.a;
        let t = ((x - self.a).dot(d) / d.length_squared()).clamp(0.0, 1.0);
        (x - (self.a + t * d)).length()
    }

    /// Where the path p0 -> p1 crosses the segment from the fluid side to the other, as the
    /// fraction t of the path in [0, 1]; None if it does not.
    pub fn crossing(&self, p0: DVec2, p1: DVec2) -> Option<f64> {
        let (s0, s1) = (self.side(p0), self.side(p1));
        if !(s0 >= 0.0 && s1 < 0.0) {
            return None;
        }
        let t = s0 / (s0 - s1);
        let q = p0 + t * (p1 - p0);
        let d = self.b - self.a;
        let u = (q - self.a).dot(d) / d.length_squared();
        // The ends count as part of the wall, so a path through a corner is caught by one of them.
        (-1e-12..=1.0 + 1e-12).contains(&u).then_some(t)
    }
}

/// Show `segments` in the scene's [`WallOutline`] (the log's `/sph/walls`), chained into
/// polylines where one segment ends where the next begins (closed where the chain comes back to
/// its start); returns the indices of the lines added, named `name` (`name[k]` for several:
/// numbered on where lines of that name are already shown).
pub fn show_walls(sim: &mut Simulation, name: &str, segments: &[Segment]) -> Vec<usize> {
    let chains = chain(segments);
    if sim.resources.get::<WallOutline>().is_none() {
        sim.resources.insert(WallOutline::default());
    }
    let outline = sim.resources.expect_mut::<WallOutline>();
    // Names stay unique when several plugins show walls under the same name: the lines are
    // numbered on from those already there.
    let taken = outline
        .lines()
        .iter()
        .filter(|l| l.name == name || l.name.starts_with(&format!("{name}[")))
        .count();
    let several = taken + chains.len() > 1;
    if several {
        // The line shown alone under `name` so far becomes the first of the numbered ones.
        if let Some(i) = outline.lines().iter().position(|l| l.name == name) {
            outline.rename(i, format!("{name}[0]"));
        }
    }
    let mut added = Vec::with_capacity(chains.len());
    for (k, mut c) in chains.into_iter().enumerate() {
        let closed = c.len() > 2 && meets(c[0], *c.last().expect("two points or more"));
        if closed {
            c.pop();
        }
        let label = if several {
            format!("{name}[{}]", taken + k)
        } else {
            name.to_string()
        };
        added.push(outline.push(WallLine::new(label, &c, closed)));
    }
    added
}

/// The segments joined into polylines: a segment extends a chain at either end, turned round
/// if it meets it that way (a contour of wall particles has no side), and chains that meet are
/// merged; a chain's vertices follow the first segment's direction.
fn chain(segments: &[Segment]) -> Vec<Vec<DVec2>> {
    let mut chains: Vec<std::collections::VecDeque<DVec2>> = Vec::new();
    for s in segments {
        let joined = chains.iter_mut().any(|c| {
            if is_loop(c) {
                return false;
            }
            let (first, last) = (c[0], c[c.len() - 1]);
            let ends = [(last, s.a, s.b, true), (last, s.b, s.a, true)];
            let starts = [(first, s.b, s.a, false), (first, s.a, s.b, false)];
            for (end, near, far, back) in ends.into_iter().chain(starts) {
                if meets(end, near) {
                    if back {
                        c.push_back(far);
                    } else {
                        c.push_front(far);
                    }
                    return true;
                }
            }
            false
        });
        if !joined {
            chains.push([s.a, s.b].into());
        }
    }
    // Merge chains whose ends meet (segments listed out of order).
    let mut merged = true;
    while merged {
        merged = false;
        'pairs: for i in 0..chains.len() {
            for j in 0..chains.len() {
                if i == j || is_loop(&chains[i]) || is_loop(&chains[j]) {
                    continue;
                }
                let (ci, cj) = (&chains[i], &chains[j]);
                let (i_last, j_first, j_last) = (ci[ci.len() - 1], cj[0], cj[cj.len() - 1]);
                let forward = meets(i_last, j_first);
                if forward || meets(i_last, j_last) {
                    let mut other = chains.remove(j);
                    if !forward {
                        other.make_contiguous().reverse();
                    }
                    let i = if j < i { i - 1 } else { i };
                    other.pop_front();
                    chains[i].extend(other);
                    merged = true;
                    break 'pairs;
                }
            }
        }
    }
    chains.into_iter().map(Vec::from).collect()
}

/// A chain that has come back to its start.
fn is_loop(c: &std::collections::VecDeque<DVec2>) -> bool {
    c.len() > 2 && meets(c[0], c[c.len() - 1])
}

/// The sides of the rectangle `lo`..`hi` marked in `walls` (bottom, right, top, left), as
/// segments counter-clockwise (the fluid inside), starting after the first side that is not a
/// wall, so that an open-topped tank is one chain: left (down), bottom, right (up).
pub fn rect_walls(lo: DVec2, hi: DVec2, walls: [bool; 4]) -> Vec<Segment> {
    let c = [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)];
    let first = walls.iter().position(|w| !w).map_or(0, |k| k + 1);
    (first..first + 4)
        .map(|k| k % 4)
        .filter(|&k| walls[k])
        .map(|k| Segment::new(c[k], c[(k + 1) % 4]))
        .collect()
}

/// Two vertices are one where they agree to rounding (1e-9 of their size, at least 1e-12 m).
fn meets(p: DVec2, q: DVec2) -> bool {
    (p - q).length() <= 1e-9 * p.length().max(q.length()).max(1e-3)
}

type Indexed = GeomWithData<Line<[f64; 2]>, usize>;

/// The wall segments of a scene, with an R-tree over them.
///
/// In a distributed run a process holds only the segments near its part of the scene
/// ([`Walls::hold`]): `segments` are then those, in the order of their indices in the whole
/// scene (`ids`), so every query lists them in the same order as over the whole.
pub struct Walls {
    pub segments: Vec<Segment>,
    /// Each held segment's index in the whole scene's list (0, 1, ... when whole).
    ids: Vec<usize>,
    /// Where segments may be missing: beyond this distance of the part held (None: whole).
    held: Option<Held>,
    tree: RTree<Indexed>,
    /// Moving segments: (index, where it rests, its motion); empty when every wall is fixed.
    moving: Vec<(usize, Segment, Motion)>,
    /// The time the moving segments are placed at.
    placed_at: f64,
    /// Changes whenever segments move (what caches the geometry compares).
    pub version: u64,
}

impl Walls {
    pub fn new(segments: Vec<Segment>) -> SimResult<Self> {
        for (i, s) in segments.iter().enumerate() {
            if !(s.a.is_finite() && s.b.is_finite()) || s.length() <= 0.0 {
                return Err(SimError::config(
                    "walls",
                    format!(
                        "segment {i} from {:?} to {:?} has no length or is not finite",
                        s.a, s.b
                    ),
                ));
            }
        }
        Ok(Walls {
            ids: (0..segments.len()).collect(),
            held: None,
            tree: tree_of(&segments),
            segments,
            moving: Vec::new(),
            placed_at: 0.0,
            version: 0,
        })
    }

    /// The walls, segment i moving with `motions[i]` (fixed where missing), from where they
    /// are given: their rest positions.
    pub fn with_motions(segments: Vec<Segment>, motions: &[Motion]) -> SimResult<Self> {
        let mut w = Walls::new(segments)?;
        w.moving = w
            .segments
            .iter()
            .zip(motions)
            .enumerate()
            .filter(|(_, (_, m))| !m.is_fixed())
            .map(|(i, (s, m))| (i, *s, *m))
            .collect();
        Ok(w)
    }

    /// The moving segments: (index, rest position, motion).
    pub fn moving(&self) -> &[(usize, Segment, Motion)] {
        &self.moving
    }

    /// The time the moving segments stand at.
    pub fn placed_at(&self) -> f64 {
        self.placed_at
    }

    /// Put the moving segments where their motions have them at time t (the tree rebuilt).
    pub fn place(&mut self, t: f64) {
        if self.moving.is_empty() || t == self.placed_at {
            return;
        }
        for &(i, rest, m) in &self.moving {
            self.segments[i] = Segment::new(m.at(rest.a, t).0, m.at(rest.b, t).0);
        }
        self.tree = tree_of(&self.segments);
        self.placed_at = t;
        self.version += 1;
    }

    /// The velocity of wall segment k's point nearest to `x` (zero for a fixed wall).
    pub fn velocity_at(&self, k: usize, x: DVec2) -> DVec2 {
        match self.moving.iter().find(|(i, _, _)| *i == k) {
            Some(&(_, _, m)) => {
                let s = &self.segments[k];
                let q = s.a + s.along(x).clamp(0.0, 1.0) * (s.b - s.a);
                m.at(m.to_rest(q, self.placed_at), self.placed_at).1
            }
            None => DVec2::ZERO,
        }
    }

    /// Indices of the segments whose bounding boxes meet the box spanned by `p` and `q`
    /// (widened by `pad`), in increasing order (so results do not depend on the tree's layout).
    pub fn near_box(&self, p: DVec2, q: DVec2, pad: f64, out: &mut Vec<usize>) {
        out.clear();
        let lo = p.min(q) - DVec2::splat(pad);
        let hi = p.max(q) + DVec2::splat(pad);
        let env = AABB::from_corners(lo.to_array(), hi.to_array());
        out.extend(
            self.tree
                .locate_in_envelope_intersecting(env)
                .map(|g| g.data),
        );
        out.sort_unstable();
    }

    /// Distance from `x` to the nearest segment (infinite without walls); where only part of
    /// the walls is held, at most the reach within which every segment is held (a segment
    /// not held may be nearer than the nearest one held, but not nearer than that).
    pub fn clearance(&self, x: DVec2) -> f64 {
        let d = self
            .tree
            .nearest_neighbor(x.to_array())
            .map_or(f64::INFINITY, |g| self.segments[g.data].distance(x));
        self.held.map_or(d, |h| d.min(h.reach))
    }

    /// The segments' indices in the whole scene's list, in the order held.
    pub fn ids(&self) -> &[usize] {
        &self.ids
    }

    /// The indices (in this list) of the fixed segments a process needs that holds particles
    /// at `lo <= x < hi`: those whose extent along x comes within `reach` of it. Moving
    /// segments are held by every process and not listed.
    pub fn needed_in(&self, (lo, hi): (f64, f64), reach: f64) -> Vec<usize> {
        let moving = |i: usize| self.moving.iter().any(|(k, _, _)| *k == i);
        (0..self.segments.len())
            .filter(|&i| !moving(i))
            .filter(|&i| {
                let s = &self.segments[i];
                s.a.x.max(s.b.x) >= lo - reach && s.a.x.min(s.b.x) < hi + reach
            })
            .collect()
    }

    /// Hold only `fixed` (whole-scene index, segment) and the moving segments already held:
    /// the part of the walls within `reach` of the particles at `x_range` (see
    /// [`Walls::needed_in`]). Everything a held particle within the range asks of the walls
    /// is then what the whole walls answer.
    pub fn hold(&mut self, fixed: Vec<(usize, Segment)>, x_range: (f64, f64), reach: f64) {
        // (whole-scene index, where it is now, where it rests and how it moves).
        type Entry = (usize, Segment, Option<(Segment, Motion)>);
        let mut all: Vec<Entry> = fixed
            .into_iter()
            .map(|(id, s)| (id, s, None))
            .chain(
                self.moving
                    .iter()
                    .map(|&(k, rest, m)| (self.ids[k], self.segments[k], Some((rest, m)))),
            )
            .collect();
        all.sort_by_key(|t| t.0);
        self.ids = all.iter().map(|t| t.0).collect();
        self.segments = all.iter().map(|t| t.1).collect();
        self.moving = all
            .iter()
            .enumerate()
            .filter_map(|(k, t)| t.2.map(|(rest, m)| (k, rest, m)))
            .collect();
        self.tree = tree_of(&self.segments);
        self.held = Some(Held { x_range, reach });
        self.version += 1;
    }

    /// The x range within `reach` of which every segment is held (None: all are).
    pub fn held_range(&self) -> Option<(f64, f64)> {
        self.held
            .map(|h| (h.x_range.0 - h.reach, h.x_range.1 + h.reach))
    }

    /// Indices of the segments within `r` of `x`, in increasing order.
    pub fn within(&self, x: DVec2, r: f64, out: &mut Vec<usize>) {
        self.near_box(x, x, r, out);
        out.retain(|&i| self.segments[i].distance(x) < r);
    }
}

/// The segment sets of walls whose segments are no particles and no reflection planes (the
/// repulsive walls: one set per plugin), kept in a resource rather than in their systems so
/// that a distributed run can give each process its part of them, as of the [`Walls`]
/// resource of the reflection planes.
#[derive(Default)]
pub struct WallSets(pub Vec<Walls>);

impl WallSets {
    /// Adds `walls` to the simulation's sets; returns its index.
    pub fn add(sim: &mut Simulation, walls: Walls) -> usize {
        if sim.resources.get::<WallSets>().is_none() {
            sim.resources.insert(WallSets::default());
        }
        let sets = sim.resources.expect_mut::<WallSets>();
        sets.0.push(walls);
        sets.0.len() - 1
    }
}

/// The part of the walls a process holds: every segment within `reach` of x in `x_range`.
#[derive(Clone, Copy, Debug)]
struct Held {
    x_range: (f64, f64),
    reach: f64,
}

fn tree_of(segments: &[Segment]) -> RTree<Indexed> {
    let items = segments
        .iter()
        .enumerate()
        .map(|(i, s)| GeomWithData::new(Line::new(s.a.to_array(), s.b.to_array()), i))
        .collect();
    RTree::bulk_load(items)
}

/// Which wall segments lie within a fixed radius of each cell of a grid (cells one radius
/// wide): "walls near x" then costs a cell lookup instead of a tree query, for loops that ask
/// it of every particle every step.
pub struct NearWalls {
    lo: DVec2,
    cell: f64,
    nx: usize,
    ny: usize,
    radius: f64,
    cells: Vec<Vec<usize>>,
}

impl NearWalls {
    pub fn new(walls: &Walls, radius: f64) -> Self {
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for s in &walls.segments {
            lo = lo.min(s.a.min(s.b));
            hi = hi.max(s.a.max(s.b));
        }
        if walls.segments.is_empty() {
            return NearWalls {
                lo: DVec2::ZERO,
                cell: 1.0,
                nx: 0,
                ny: 0,
                radius,
                cells: Vec::new(),
            };
        }
        lo -= DVec2::splat(radius);
        hi += DVec2::splat(radius);
        // Where only part of the walls is held, the grid covers that part only (no particle
        // held lies beyond it).
        if let Some((x0, x1)) = walls.held_range() {
            lo.x = lo.x.max(x0 - radius);
            hi.x = hi.x.min(x1 + radius).max(lo.x);
        }
        // At most about 4e6 cells; wider scenes get wider cells.
        let cell = radius.max(((hi - lo).x * (hi - lo).y / 4e6).sqrt());
        let nx = ((hi - lo).x / cell).ceil() as usize + 1;
        let ny = ((hi - lo).y / cell).ceil() as usize + 1;
        let mut cells = vec![Vec::new(); nx * ny];
        let mut found = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let c_lo = lo + DVec2::new(i as f64, j as f64) * cell;
                let centre = c_lo + DVec2::splat(0.5 * cell);
                // Any point of the cell is within half a diagonal of its centre.
                walls.within(
                    centre,
                    radius + 0.5 * cell * std::f64::consts::SQRT_2,
                    &mut found,
                );
                cells[j * nx + i] = found.clone();
            }
        }
        NearWalls {
            lo,
            cell,
            nx,
            ny,
            radius,
            cells,
        }
    }

    /// The segments within the radius of `x` (a superset from the cell, then filtered),
    /// in increasing order.
    pub fn within(&self, walls: &Walls, x: DVec2, out: &mut Vec<usize>) {
        out.clear();
        let c = (x - self.lo) / self.cell;
        if !(c.x >= 0.0 && c.y >= 0.0) {
            return;
        }
        let (i, j) = (c.x as usize, c.y as usize);
        if i >= self.nx || j >= self.ny {
            return;
        }
        out.extend(
            self.cells[j * self.nx + i]
                .iter()
                .copied()
                .filter(|&k| walls.segments[k].distance(x) < self.radius),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_chain_into_named_lines() {
        let mut sim = Simulation::new();
        let c = [
            DVec2::ZERO,
            DVec2::new(2.0, 0.0),
            DVec2::new(2.0, 1.0),
            DVec2::new(0.0, 1.0),
        ];
        let closed: Vec<Segment> = (0..4).map(|i| Segment::new(c[i], c[(i + 1) % 4])).collect();
        assert_eq!(show_walls(&mut sim, "tank", &closed), vec![0]);
        // Segments out of order and turned either way (a contour of particles) join too.
        let mixed = [
            Segment::new(c[0], c[3]),
            Segment::new(c[1], c[2]),
            Segment::new(c[3], c[2]),
            Segment::new(c[0], c[1]),
        ];
        assert_eq!(show_walls(&mut sim, "plate", &mixed), vec![1]);
        // Two pieces that do not meet are two lines.
        let apart = [Segment::new(c[3], c[0]), Segment::new(c[1], c[2])];
        assert_eq!(show_walls(&mut sim, "sides", &apart), vec![2, 3]);
        assert_eq!(show_walls(&mut sim, "tank", &apart[..1]), vec![4]);
        let o = sim.resources.expect::<WallOutline>();
        let l = o.lines();
        assert_eq!(
            (l[0].name.as_str(), l[0].closed, l[0].points.len()),
            ("tank[0]", true, 4)
        );
        assert_eq!(l[4].name, "tank[1]");
        assert_eq!(
            (l[1].name.as_str(), l[1].closed, l[1].points.len()),
            ("plate", true, 4)
        );
        assert_eq!(
            (l[2].name.as_str(), l[2].closed, l[2].points.len()),
            ("sides[0]", false, 2)
        );
        assert_eq!(l[3].points_2d(), vec![c[1], c[2]]);
    }

    #[test]
    fn an_open_topped_box_is_one_line() {
        let (lo, hi) = (DVec2::ZERO, DVec2::new(2.0, 1.0));
        let mut sim = Simulation::new();
        let open = rect_walls(lo, hi, [true, true, false, true]);
        assert_eq!(show_walls(&mut sim, "tank", &open), vec![0]);
        let line = &sim.resources.expect::<WallOutline>().lines()[0];
        assert!(!line.closed);
        let expect = [DVec2::new(0.0, 1.0), lo, DVec2::new(2.0, 0.0), hi];
        assert_eq!(line.points_2d(), expect);
        assert_eq!(rect_walls(lo, hi, [true; 4]).len(), 4);
    }

    fn tank() -> Walls {
        let c = [
            DVec2::new(0.0, 0.0),
            DVec2::new(4.0, 0.0),
            DVec2::new(4.0, 4.0),
            DVec2::new(0.0, 4.0),
        ];
        Walls::new((0..4).map(|i| Segment::new(c[i], c[(i + 1) % 4])).collect()).unwrap()
    }

    #[test]
    fn normals_point_inside_a_counter_clockwise_tank() {
        let w = tank();
        let centre = DVec2::new(2.0, 2.0);
        for s in &w.segments {
            assert!(s.side(centre) > 0.0);
            assert!((s.normal().length() - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn crossing_and_mirror() {
        let bottom = tank().segments[0];
        let t = bottom
            .crossing(DVec2::new(1.0, 0.5), DVec2::new(1.0, -0.5))
            .unwrap();
        assert!((t - 0.5).abs() < 1e-15);
        // Moving away from the wall, or beyond its end, is no crossing.
        assert!(bottom
            .crossing(DVec2::new(1.0, -0.5), DVec2::new(1.0, 0.5))
            .is_none());
        assert!(bottom
            .crossing(DVec2::new(5.0, 0.5), DVec2::new(5.0, -0.5))
            .is_none());
        assert_eq!(bottom.mirror(DVec2::new(1.0, -0.25)), DVec2::new(1.0, 0.25));
    }

    #[test]
    fn lookups_find_the_near_segments_only() {
        let w = tank();
        let mut out = Vec::new();
        w.within(DVec2::new(0.05, 0.05), 0.1, &mut out);
        assert_eq!(out, vec![0, 3]);
        w.within(DVec2::new(2.0, 2.0), 0.1, &mut out);
        assert!(out.is_empty());
        w.near_box(DVec2::new(3.9, 1.0), DVec2::new(4.1, 1.1), 0.0, &mut out);
        assert_eq!(out, vec![1]);
    }

    #[test]
    fn the_cell_index_agrees_with_the_tree() {
        let w = tank();
        let near = NearWalls::new(&w, 0.3);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for i in -10..=90 {
            for j in -10..=90 {
                let x = DVec2::new(i as f64 * 0.05 + 0.001, j as f64 * 0.05 + 0.002);
                w.within(x, 0.3, &mut a);
                near.within(&w, x, &mut b);
                assert_eq!(a, b, "at {x:?}");
            }
        }
    }

    /// Held in part, the walls answer every query from within the range held as the whole
    /// walls do (the same segments, by their whole-scene indices, in the same order), and say
    /// no more than the reach for the clearance; the cell index covers the part held only.
    #[test]
    fn walls_held_in_part_answer_as_the_whole_within_the_range() {
        // A saw-tooth floor of 20 segments from x = 0 to 2 m.
        let p = |i: usize| DVec2::new(0.1 * i as f64, 0.03 * (i % 2) as f64);
        let whole = Walls::new((0..20).map(|i| Segment::new(p(i), p(i + 1))).collect()).unwrap();
        let (range, reach) = ((0.8, 1.1), 0.12);
        let fixed = whole
            .needed_in(range, reach)
            .into_iter()
            .map(|k| (whole.ids()[k], whole.segments[k]))
            .collect();
        let mut part = Walls::new(whole.segments.clone()).unwrap();
        part.hold(fixed, range, reach);
        assert!(part.segments.len() < 8, "{} held", part.segments.len());
        let (near_whole, near_part) = (NearWalls::new(&whole, 0.1), NearWalls::new(&part, 0.1));
        assert!(
            near_part.nx < near_whole.nx / 2,
            "{} of {}",
            near_part.nx,
            near_whole.nx
        );
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for i in 0..=30 {
            for j in 0..5 {
                let x = DVec2::new(0.8 + 0.01 * i as f64, 0.02 * j as f64 + 0.005);
                whole.within(x, 0.1, &mut a);
                part.within(x, 0.1, &mut b);
                let b_ids: Vec<usize> = b.iter().map(|&k| part.ids()[k]).collect();
                assert_eq!(a, b_ids, "within at {x:?}");
                near_whole.within(&whole, x, &mut a);
                near_part.within(&part, x, &mut b);
                let b_ids: Vec<usize> = b.iter().map(|&k| part.ids()[k]).collect();
                assert_eq!(a, b_ids, "the cell index at {x:?}");
                let c = whole.clearance(x).min(reach);
                assert_eq!(part.clearance(x), c, "clearance at {x:?}");
            }
        }
    }
}
