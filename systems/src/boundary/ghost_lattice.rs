//! The ghost lattice of a rectangle: `layers` rows of points outside each side of [lo, hi], on
//! the interior's own lattice lo + ((i + 1/2) dx, (j + 1/2) dx), corners filled. Virtual type II
//! walls, mirrored thermal layers and no-slip walls place their ghosts on it; each then gives a
//! ghost its values by the sides it lies beyond.

use sph_engine::prelude::*;

/// A side of the rectangle. Plugins list per-side values in this order: bottom, right, top,
/// left (`[T; 4]` indexed by `side as usize`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RectSide {
    Bottom = 0,
    Right = 1,
    Top = 2,
    Left = 3,
}

/// One ghost: where it is and which sides it lies beyond (two for a corner ghost).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatticeGhost {
    pub position: DVec2,
    /// `Left` or `Right` where the ghost is beyond one of them.
    pub beyond_x: Option<RectSide>,
    /// `Bottom` or `Top` where the ghost is beyond one of them.
    pub beyond_y: Option<RectSide>,
}

impl LatticeGhost {
    /// The sides the ghost lies beyond: the x side first, then the y side.
    pub fn sides(&self) -> impl Iterator<Item = RectSide> {
        self.beyond_x.into_iter().chain(self.beyond_y)
    }
}

/// The lattice outside [lo, hi] (the sides a whole number of spacings long).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GhostLattice {
    pub lo: DVec2,
    pub hi: DVec2,
    pub dx: f64,
    pub layers: usize,
}

impl GhostLattice {
    /// Refuses a lattice of no layers or no spacing, naming the treatment (`what`).
    pub fn check(&self, what: &str) -> SimResult<()> {
        if self.layers == 0 || !(self.dx > 0.0) {
            return Err(SimError::config(
                "layers",
                format!("{what} need layers >= 1 and dx > 0"),
            ));
        }
        Ok(())
    }

    /// Every ghost, row by row from the bottom, each row from the left.
    pub fn ghosts(&self) -> Vec<LatticeGhost> {
        let nx = ((self.hi.x - self.lo.x) / self.dx).round() as i64;
        let ny = ((self.hi.y - self.lo.y) / self.dx).round() as i64;
        let l = self.layers as i64;
        let mut out = Vec::new();
        for j in -l..ny + l {
            for i in -l..nx + l {
                if (0..nx).contains(&i) && (0..ny).contains(&j) {
                    continue;
                }
                let beyond = |k: i64, n: i64, low: RectSide, high: RectSide| {
                    if k < 0 {
                        Some(low)
                    } else if k >= n {
                        Some(high)
                    } else {
                        None
                    }
                };
                out.push(LatticeGhost {
                    position: self.lo
                        + DVec2::new((i as f64 + 0.5) * self.dx, (j as f64 + 0.5) * self.dx),
                    beyond_x: beyond(i, nx, RectSide::Left, RectSide::Right),
                    beyond_y: beyond(j, ny, RectSide::Bottom, RectSide::Top),
                });
            }
        }
        out
    }

    /// The ghost's mirror image inside the rectangle: reflected across each side it lies
    /// beyond (through the corner point for a corner ghost).
    pub fn image(&self, g: &LatticeGhost) -> DVec2 {
        let mut image = g.position;
        for side in g.sides() {
            match side {
                RectSide::Left => image.x = 2.0 * self.lo.x - image.x,
                RectSide::Right => image.x = 2.0 * self.hi.x - image.x,
                RectSide::Bottom => image.y = 2.0 * self.lo.y - image.y,
                RectSide::Top => image.y = 2.0 * self.hi.y - image.y,
            }
        }
        image
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ghosts_surround_the_rectangle_and_mirror_into_it() {
        let lattice = GhostLattice {
            lo: DVec2::new(0.0, 0.0),
            hi: DVec2::new(0.4, 0.3),
            dx: 0.1,
            layers: 2,
        };
        let ghosts = lattice.ghosts();
        assert_eq!(ghosts.len(), 8 * 7 - 4 * 3);
        let corners = ghosts.iter().filter(|g| g.sides().count() == 2).count();
        assert_eq!(corners, 4 * 2 * 2);
        for g in &ghosts {
            let (x, im) = (g.position, lattice.image(g));
            let inside = |p: DVec2| p.x > 0.0 && p.x < 0.4 && p.y > 0.0 && p.y < 0.3;
            assert!(!inside(x) && inside(im), "{x:?} -> {im:?}");
            // The image is on the interior lattice, as far inside as the ghost is outside.
            let on_lattice = |v: f64| ((v / 0.1 - 0.5).round() - (v / 0.1 - 0.5)).abs() < 1e-9;
            assert!(on_lattice(im.x) && on_lattice(im.y), "{im:?}");
        }
    }
}
