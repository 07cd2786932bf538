//! The image neighbours of each particle: mirror images of fluid particles across wall planes
//! ([`crate::boundary::wall_images`] builds them each step), which the pair sums add to a row
//! after its real neighbours ([`crate::pair_sum`] says which sums do). The table is empty in
//! scenes without such walls.

use sph_engine::prelude::*;

/// One image neighbour of a particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Image {
    /// The particle imaged (frame index).
    pub b: u32,
    /// x_a - x_b' (from the image to the particle).
    pub delta: DVec2,
    /// F = (dW/dr)/r at |delta| (W, which only the CSPM density needs, it takes from |delta|).
    pub f: f64,
    /// The reflection (row-major 2x2) that maps b's velocity to its image's.
    pub reflect: [f64; 4],
    /// Added to the reflected velocity: (I - R) v_wall for a moving wall (zero at rest), so
    /// that the image's velocity relative to the wall is the source's, reflected.
    pub offset: DVec2,
    /// x_b' - x_b (from the particle imaged to its image): under gravity, how far down the
    /// image's hydrostatic pressure continues the source's ([`Image::hydrostatic`]).
    pub shift: DVec2,
}

impl Image {
    /// The image's pressure and density over the source's, continued hydrostatically across
    /// the wall: rho0 g . (x_b' - x_b) and that over c0^2 (`rho0_g` = rho0 g, `inv_c2` =
    /// 1 / c0^2). A mirror of the values alone would give the image the source's pressure and
    /// density: the pressure gradient would vanish at the wall, and the density diffusion,
    /// which takes the hydrostatic difference out of each pair's, would drain the rows by the
    /// wall; under gravity they sink onto it.
    #[inline]
    pub fn hydrostatic(&self, rho0_g: DVec2, inv_c2: f64) -> (f64, f64) {
        let dp = rho0_g.dot(self.shift);
        (dp, dp * inv_c2)
    }

    /// The image's velocity for b's velocity `v`.
    #[inline]
    pub fn velocity(&self, v: DVec2) -> DVec2 {
        let r = &self.reflect;
        DVec2::new(r[0] * v.x + r[1] * v.y, r[2] * v.x + r[3] * v.y) + self.offset
    }
}

/// Image neighbours per particle, in frame order (CSR). Empty when no walls make images.
#[derive(Clone, Debug, Default)]
pub struct ImagePairs {
    pub offsets: Vec<u32>,
    pub items: Vec<Image>,
}

impl ImagePairs {
    /// The images seen by particle `a` (none if the table is empty).
    #[inline]
    pub fn of(&self, a: usize) -> &[Image] {
        if a + 1 < self.offsets.len() {
            &self.items[self.offsets[a] as usize..self.offsets[a + 1] as usize]
        } else {
            &[]
        }
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}
