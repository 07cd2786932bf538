//! The part of a particle's kernel support that lies beyond a wall, for walls that stand in no
//! SPH sum (repulsive walls). There the pressure gradient's sum misses the fluid the wall has
//! taken away: under a pressure p it pushes a particle at the wall towards it with about
//! 2 (p / rho) |grad gamma| (gamma the kernel's share inside the fluid), some g H / h for
//! water H deep, and under gravity the missing fluid's hydrostatic support is missing too.
//! Continuing the particle's own pressure across the wall hydrostatically, as the reflection
//! planes' images do, gives back what the sum misses (the idea of Kulasegaram et al. 2004 and
//! the semi-analytical walls of Ferrand et al. 2013):
//!
//! a = -(1 / rho_a) [2 p_a M0 + rho0 M1 g],
//!
//! with M0 = int grad_a W dV and M1 = int (x - x_a) (x) grad_a W dV over the part of the
//! support beyond the walls: what cannot be seen from x_a along a straight line without
//! crossing one. In polar coordinates about x_a both are sums over directions e of
//! G0(s) e and G1(s) e (x) e, s the distance to the first wall along e and
//! G0(s) = -int_s^R W'(r) r dr, G1(s) = -int_s^R W'(r) r^2 dr (tabulated once per kernel), so
//! corners, convex and concave, and curves need nothing of their own.
//! (The directions are those of a plane: a 3D engine would sum over a sphere's.)
//!
//! The continuity sum misses the same fluid. Taken as the particle's mirror image in the wall
//! (its velocity's normal part reversed relative to the wall, as reflection planes' images do),
//! it adds 2 rho_a ((v_a - v_wall) . n) (n . M0) to the density rate: a particle moving onto a
//! wall is compressed and one moving off it expands, which is what holds it at its distance.
//! Under no pressure (p <= 0) a particle leaving the wall is not held back, the wall pulls no
//! tension: the normal part counts once (on the beach with the full mirror, a swash particle
//! leaving the bed expanded to a negative density at 8.7 s; with this, the 30 s run).
//! (A fluid whose density is a summation takes no rate: it gets the pressure part alone, which
//! was not tried.) Measured, two ways that do not hold still water:
//! - no continuity share: the given-back pressure runs away, a particle pushed off the wall into
//!   its neighbours is compressed, its pressure rises and the wall pushes harder (a corner
//!   particle of the sloped tank, 4.9 -> 32 kPa in 12 ms, then 8-12 m/s);
//! - the fluid beyond moving with the wall, rho_a (v_a - v_wall) . M0: to first order it only
//!   cancels what the fluid side's sum reports as the particle moves (sum_b V_b grad W = -M0),
//!   so the particle's distance from the wall is free: still water on the beach of
//!   `beach-wave` reached 1-2 m/s in 1 s, particles drifting onto the bed (0.05-0.15 m/s with
//!   the mirror).

use crate::boundary::walls::Walls;
use sph_engine::prelude::*;
use std::f64::consts::{PI, TAU};

/// Rays per particle: the midpoint rule over the directions. Measured against a direct 2D
/// quadrature for a flat wall (`a_flat_wall_takes_what_a_fine_grid_finds`), the largest error
/// of M0 over its value at the wall: 0.014 % with 64 rays (0.03 % with 32, 0.7 % with 16).
/// Still water is quieter with 64 than 32 (the 30-degree wall of `tests/sloped_tank.rs`, with
/// the fluid beyond moving with the wall in the continuity sum, as first built: the fastest
/// particle 0.027 against 0.063 m/s with Lennard-Jones pushes, 0.038 against 0.057 with
/// Monaghan-Kos'): a corner passing from ray to ray moves the sum by less. 64: a ray's bit
/// fits a u64.
pub const RAYS: usize = 64;

/// Table points over the support radius (linear interpolation between them).
const TABLE: usize = 1024;

/// The moments of the kernel beyond the walls for one particle (geometry only).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Deficit {
    /// int grad_a W dV beyond the walls, 1/m (points into the walls).
    pub m0: DVec2,
    /// int (x - x_a) (x) grad_a W dV beyond the walls, symmetric: (xx, xy, yy).
    pub m1: [f64; 3],
}

/// How the pressure gradient's sum takes the pressures of a pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PairPressure {
    /// p_a + p_b (the symmetric sum: blind to nothing).
    Sum,
    /// p_b - p_a (the difference form: blind to a uniform pressure).
    Difference,
}

/// The tables and rays for one kernel.
#[derive(Clone, Debug)]
pub struct SupportDeficit {
    radius: f64,
    rays: [DVec2; RAYS],
    dtheta: f64,
    g0: Vec<f64>,
    g1: Vec<f64>,
}

impl SupportDeficit {
    pub fn new(kernel: &Kernel) -> Self {
        let radius = kernel.support();
        let ds = radius / TABLE as f64;
        let (mut g0, mut g1) = (vec![0.0; TABLE + 1], vec![0.0; TABLE + 1]);
        // From the support's edge inwards, Simpson's rule on each table cell.
        for i in (0..TABLE).rev() {
            let (a, b) = (i as f64 * ds, (i + 1) as f64 * ds);
            let simpson = |f: &dyn Fn(f64) -> f64| {
                let m = 0.5 * (a + b);
                (b - a) / 6.0 * (f(a) + 4.0 * f(m) + f(b))
            };
            g0[i] = g0[i + 1] - simpson(&|r| kernel.dw_dr(r) * r);
            g1[i] = g1[i + 1] - simpson(&|r| kernel.dw_dr(r) * r * r);
        }
        let dtheta = TAU / RAYS as f64;
        let rays = (0..RAYS)
            .map(|k| {
                let t = (k as f64 + 0.5) * dtheta;
                DVec2::new(t.cos(), t.sin())
            })
            .collect::<Vec<_>>()
            .try_into()
            .expect("RAYS directions");
        SupportDeficit {
            radius,
            rays,
            dtheta,
            g0,
            g1,
        }
    }

    /// The kernel's support radius: walls farther than this take nothing.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// (G0, G1) at distance s from the particle.
    fn tables(&self, s: f64) -> (f64, f64) {
        let u = (s / self.radius * TABLE as f64).clamp(0.0, TABLE as f64);
        let i = (u as usize).min(TABLE - 1);
        let f = u - i as f64;
        (
            self.g0[i] + f * (self.g0[i + 1] - self.g0[i]),
            self.g1[i] + f * (self.g1[i + 1] - self.g1[i]),
        )
    }

    /// Each ray that meets a wall within the support, with the distance to the first wall
    /// along it and that wall's index. Each wall is met only by the rays within the angle it
    /// subtends, so only those are tried; a wall whose fluid side does not face `x` is hidden
    /// behind another (or is not in the way).
    fn hits(
        &self,
        walls: &Walls,
        near: &[usize],
        x: DVec2,
    ) -> impl Iterator<Item = (DVec2, f64, usize)> + '_ {
        let mut first = [(f64::INFINITY, 0usize); RAYS];
        let mut met = 0u64;
        for &i in near {
            let s = &walls.segments[i];
            if s.side(x) < 0.0 || s.distance(x) >= self.radius {
                continue;
            }
            let (a, d) = (s.a - x, s.b - s.a);
            let b = a + d;
            let turn = |v: DVec2| v.y.atan2(v.x).rem_euclid(TAU);
            let (ta, tb) = (turn(a), turn(b));
            // The segment, seen from x, spans less than half a turn: the short way round.
            let sweep = (tb - ta + PI).rem_euclid(TAU) - PI;
            let lo = if sweep >= 0.0 { ta } else { tb };
            let (k0, k1) = (
                (lo / self.dtheta - 0.5).ceil() as i64,
                ((lo + sweep.abs()) / self.dtheta - 0.5).floor() as i64,
            );
            let across = a.perp_dot(d);
            for k in k0..=k1 {
                let k = k.rem_euclid(RAYS as i64) as usize;
                let e = self.rays[k];
                let denom = e.perp_dot(d);
                if denom == 0.0 {
                    continue;
                }
                let r = across / denom;
                if r >= 0.0 && r < first[k].0 {
                    first[k] = (r, i);
                    met |= 1 << k;
                }
            }
        }
        // The rays met, in increasing order.
        std::iter::successors((met != 0).then_some(met), |m| {
            let m = m & (m - 1);
            (m != 0).then_some(m)
        })
        .filter_map(move |m| {
            let k = m.trailing_zeros() as usize;
            let (r, i) = first[k];
            (r <= self.radius).then_some((self.rays[k], r, i))
        })
    }

    /// The moments beyond the walls `near` (indices into `walls`, those within the support)
    /// for a particle at `x`.
    pub fn moments(&self, walls: &Walls, near: &[usize], x: DVec2) -> Deficit {
        let mut d = Deficit::default();
        for (e, s, _) in self.hits(walls, near, x) {
            let (g0, g1) = self.tables(s);
            d.m0 += g0 * self.dtheta * e;
            let m = g1 * self.dtheta;
            d.m1[0] += m * e.x * e.x;
            d.m1[1] += m * e.x * e.y;
            d.m1[2] += m * e.y * e.y;
        }
        d
    }

    /// What the fluid beyond the walls gives back to a particle at `x` moving at `v`, of
    /// pressure `p` and density `rho`: (acceleration, density rate). The fluid there carries p,
    /// continued hydrostatically where `rho0_g` (rho0 g) is given but never below min(p, 0)
    /// (fluid above a free surface's level is air, not tension), and moves as the particle's
    /// mirror image in the wall each ray meets.
    pub fn give_back(
        &self,
        (walls, near): (&Walls, &[usize]),
        (x, v): (DVec2, DVec2),
        (p, rho): (f64, f64),
        pair: PairPressure,
        rho0_g: Option<DVec2>,
    ) -> (DVec2, f64) {
        let own = match pair {
            PairPressure::Sum => p,
            PairPressure::Difference => -p,
        };
        let (mut f, mut rate) = (DVec2::ZERO, 0.0);
        for (e, s, wall) in self.hits(walls, near, x) {
            let (g0, g1) = self.tables(s);
            // Along e the continued pressure is p + k r, k = rho0 g . e; from u on it is held
            // at the floor min(p, 0).
            let k = rho0_g.map_or(0.0, |g| g.dot(e));
            let u = if k < 0.0 {
                ((p.min(0.0) - p) / k).clamp(s, self.radius)
            } else {
                self.radius
            };
            let (h0, h1) = self.tables(u);
            f += (own * g0 + p * (g0 - h0) + k * (g1 - h1) + p.min(0.0) * h0) * e;
            // Its velocity is the particle's mirrored in the wall it lies behind: v - v_b is
            // twice the normal part of v - v_wall. A particle leaving the wall under no pressure
            // is not held back (the wall pulls no tension): there the fluid beyond keeps the
            // wall's normal velocity, once the normal part.
            let n = walls.segments[wall].normal();
            let vn = (v - walls.velocity_at(wall, x)).dot(n);
            let mirror = if vn > 0.0 && p <= 0.0 { 1.0 } else { 2.0 };
            rate += g0 * mirror * vn * n.dot(e);
        }
        (-f * self.dtheta / rho, rho * rate * self.dtheta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::walls::Segment;

    fn deficit_of(kernel: &Kernel, segments: Vec<Segment>, x: DVec2) -> Deficit {
        let w = Walls::new(segments).unwrap();
        let all: Vec<usize> = (0..w.segments.len()).collect();
        SupportDeficit::new(kernel).moments(&w, &all, x)
    }

    /// Over the whole plane M1 is the identity (the kernel's unit mass, integrated by parts:
    /// G1(0) pi = 1), for every kernel (the Gaussian, cut at 3h, loses 9 e^-9 of it there:
    /// 1.1e-3); a wall through the particle takes half: M1 = I / 2.
    #[test]
    fn the_tables_hold_the_kernels_moments() {
        for kind in KernelKind::ALL {
            let k = Kernel::new(kind, 0.1);
            let t = SupportDeficit::new(&k);
            let (g0, g1) = t.tables(0.0);
            let cut = if kind == KernelKind::Gaussian {
                2e-3
            } else {
                1e-6
            };
            assert!(
                (g1 * std::f64::consts::PI - 1.0).abs() < cut,
                "{kind:?}: {g1}"
            );
            assert!(g0 > 0.0 && t.tables(t.radius()) == (0.0, 0.0));
            let floor = vec![Segment::new(DVec2::new(-1.0, 0.0), DVec2::new(1.0, 0.0))];
            let d = deficit_of(&k, floor, DVec2::new(0.0, 1e-9));
            assert!((d.m1[0] - 0.5).abs() < 1e-3 && (d.m1[2] - 0.5).abs() < 1e-3);
            assert!(d.m1[1].abs() < 1e-9 && d.m0.x.abs() < 1e-9 && d.m0.y < 0.0);
        }
    }

    /// A flat floor at distance d: the rays' M0 and M1 against a fine Cartesian quadrature of
    /// grad W and (x - x_a) (x) grad W over the half-plane beneath, at distances across the
    /// support. The tolerance is 0.1 % of M0's value at the wall (measured: 0.014 % over 64
    /// directions, part of it the grid's own; 16 rays miss by 0.7 %, checked).
    #[test]
    fn a_flat_wall_takes_what_a_fine_grid_finds() {
        let k = Kernel::new(KernelKind::WendlandC2, 0.05);
        let r = k.support();
        let floor = vec![Segment::new(DVec2::new(-1.0, 0.0), DVec2::new(1.0, 0.0))];
        let at_wall = deficit_of(&k, floor.clone(), DVec2::new(0.0, 1e-9))
            .m0
            .y
            .abs();
        for d in [0.1, 0.25, 0.5, 0.75, 0.9].map(|f| f * r) {
            let x = DVec2::new(0.0, d);
            let got = deficit_of(&k, floor.clone(), x);
            let n = 800;
            let h = 2.0 * r / n as f64;
            let (mut m0, mut m1yy) = (DVec2::ZERO, 0.0);
            for i in 0..n {
                for j in 0..n {
                    let p = DVec2::new(-r + (i as f64 + 0.5) * h, -r + (j as f64 + 0.5) * h);
                    if p.y >= 0.0 {
                        continue;
                    }
                    let g = k.grad(x - p);
                    m0 += g * h * h;
                    m1yy += (p.y - x.y) * g.y * h * h;
                }
            }
            assert!(
                (got.m0 - m0).length() < 1e-3 * at_wall,
                "d = {d}: {:?} vs {m0:?}",
                got.m0
            );
            assert!(
                (got.m1[2] - m1yy).abs() < 3e-3,
                "d = {d}: {got:?} vs {m1yy}"
            );
        }
    }

    /// Inside a right-angled corner the part beyond both walls is counted once: at the corner
    /// itself the fluid holds a quarter of the support, so M1 = 3/4 I; off the corner along the
    /// diagonal the moments are symmetric in x and y.
    #[test]
    fn a_corner_takes_its_quadrants_once() {
        let k = Kernel::new(KernelKind::Cubic, 0.05);
        let o = DVec2::ZERO;
        let corner = vec![
            Segment::new(DVec2::new(0.0, 1.0), o),
            Segment::new(o, DVec2::new(1.0, 0.0)),
        ];
        let d = deficit_of(&k, corner.clone(), DVec2::splat(1e-9));
        assert!((d.m1[0] - 0.75).abs() < 2e-3 && (d.m1[2] - 0.75).abs() < 2e-3);
        let d = deficit_of(&k, corner, DVec2::splat(0.02));
        assert!((d.m0.x - d.m0.y).abs() < 1e-9 && d.m0.x < 0.0);
        assert!((d.m1[0] - d.m1[2]).abs() < 1e-9, "{d:?}");
    }

    /// The acceleration undoes the missing fluid: a particle 3 m under water with a floor
    /// through it, under hydrostatic pressure, gets back the moments' force (half the support's
    /// hydrostatic support, g / 2, and the uniform pressure's push out of the floor); the
    /// difference form only the hydrostatic half. At a free surface's level (p = 0) the fluid
    /// beyond a wall above the particle is air: a ceiling takes nothing.
    #[test]
    fn the_acceleration_gives_back_the_missing_fluid() {
        let k = Kernel::new(KernelKind::WendlandC2, 0.05);
        let t = SupportDeficit::new(&k);
        let floor = Walls::new(vec![Segment::new(DVec2::new(-1.0, 0.0), DVec2::X)]).unwrap();
        let x = DVec2::new(0.0, 0.02);
        let d = t.moments(&floor, &[0], x);
        let g = DVec2::new(0.0, -9.81);
        let (p, rho) = (1000.0 * 9.81 * 3.0, 1000.0);
        let a = t
            .give_back(
                (&floor, &[0]),
                (x, DVec2::ZERO),
                (p, rho),
                PairPressure::Sum,
                Some(1000.0 * g),
            )
            .0;
        let want = -(2.0 * p * d.m0 + 1000.0 * DVec2::new(d.m1[1] * g.y, d.m1[2] * g.y)) / rho;
        assert!(
            (a - want).length() < 1e-9 * want.length(),
            "{a:?} vs {want:?}"
        );
        assert!(a.y > 0.0 && a.x.abs() < 1e-9);
        let a = t
            .give_back(
                (&floor, &[0]),
                (x, DVec2::ZERO),
                (p, rho),
                PairPressure::Difference,
                Some(1000.0 * g),
            )
            .0;
        assert!((a.y + 1000.0 * d.m1[2] * g.y / rho).abs() < 1e-9, "{a:?}");
        let ceiling = Walls::new(vec![Segment::new(DVec2::X, DVec2::new(-1.0, 0.0))]).unwrap();
        let below = DVec2::new(0.0, -0.02);
        let a = t.give_back(
            (&ceiling, &[0]),
            (below, DVec2::ZERO),
            (0.0, rho),
            PairPressure::Sum,
            Some(1000.0 * g),
        );
        assert_eq!(a.0, DVec2::ZERO);
        // Moving onto the floor compresses, off it expands, along it nothing: the mirror image
        // approaches at twice the normal speed, 2 rho v_n (n . M0).
        let v = DVec2::new(0.3, -0.1);
        let (_, rate) = t.give_back((&floor, &[0]), (x, v), (p, rho), PairPressure::Sum, None);
        let want = 2.0 * rho * v.y * d.m0.y;
        assert!(
            (rate - want).abs() < 1e-9 * want && rate > 0.0,
            "{rate} vs {want}"
        );
        let along = DVec2::new(0.3, 0.0);
        let (_, rate) = t.give_back(
            (&floor, &[0]),
            (x, along),
            (p, rho),
            PairPressure::Sum,
            None,
        );
        assert_eq!(rate, 0.0);
        // Leaving the floor: under pressure the mirror expands it as fast; under none, the
        // wall pulls no tension and the rate is half that.
        let up = DVec2::new(0.0, 0.1);
        let (_, pressed) = t.give_back((&floor, &[0]), (x, up), (p, rho), PairPressure::Sum, None);
        let (_, free) = t.give_back((&floor, &[0]), (x, up), (0.0, rho), PairPressure::Sum, None);
        assert!((pressed - 2.0 * rho * up.y * d.m0.y).abs() < 1e-9 * pressed.abs());
        assert!(pressed < 0.0 && (free - pressed / 2.0).abs() < 1e-9 * free.abs());
    }
}
