//! Walls as line segments: the geometry that geometric reflection and free-surface detection
//! share (a resource). Segments are looked up through an R-tree, so a scene with many wall
//! pieces (a beach, a tank with obstacles) costs a tree query per particle, not a scan.

use rstar::primitives::{GeomWithData, Line};
use rstar::{RTree, AABB};
use serde::{Deserialize, Serialize};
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

type Indexed = GeomWithData<Line<[f64; 2]>, usize>;

/// The wall segments of a scene, with an R-tree over them.
pub struct Walls {
    pub segments: Vec<Segment>,
    tree: RTree<Indexed>,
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
        let items = segments
            .iter()
            .enumerate()
            .map(|(i, s)| GeomWithData::new(Line::new(s.a.to_array(), s.b.to_array()), i))
            .collect();
        Ok(Walls {
            segments,
            tree: RTree::bulk_load(items),
        })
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

    /// Distance from `x` to the nearest segment (infinite without walls).
    pub fn clearance(&self, x: DVec2) -> f64 {
        self.tree
            .nearest_neighbor(x.to_array())
            .map_or(f64::INFINITY, |g| self.segments[g.data].distance(x))
    }

    /// Indices of the segments within `r` of `x`, in increasing order.
    pub fn within(&self, x: DVec2, r: f64, out: &mut Vec<usize>) {
        self.near_box(x, x, r, out);
        out.retain(|&i| self.segments[i].distance(x) < r);
    }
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
}
