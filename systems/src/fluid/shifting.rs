//! Particle shifting: after each step every fluid particle moves a little down the gradient of
//! the particle concentration, away from where particles crowd and into where they thin out,
//! which keeps the distribution regular where the flow would stretch it into lines and holes
//! (at stagnation points, under negative pressure). Fick's law of Lind et al. (2012), with the
//! anti-clustering term of Monaghan's tensile correction, in the form of Sun et al. (2017, the
//! delta-plus-SPH):
//!
//!   dr_a = -A h U dt sum_b V_b [1 + R (W_ab / W(dx))^n] grad_a W_ab,
//!
//! U the fastest fluid particle's speed in the step (Sun's CFL Ma (2h)^2 is A = 4 with their h;
//! Skillen et al. 2013 take A = 2), R = 0.2, n = 4, |dr| at most `max_dx` dx. The sum runs over
//! every neighbour that carries a density (fluid and wall particles: the walls' particles count
//! as crowding, so no particle is shifted into a wall) and the wall images.
//!
//! At a free surface the concentration falls off by itself, not by disorder: there the shift
//! keeps only its component along the surface (Sun et al.'s treatment), found from the
//! divergence of the position, div r (2 inside a full 2D support): a particle with div r below
//! `surface` is near the surface (its support is cut) and moves along it, perpendicular to the
//! normal -grad C / |grad C|; one below `splash` (a droplet, nearly alone) does not move.
//! Sun et al. mark the surface by the renormalisation matrix's smallest eigenvalue and the
//! region by a scan of the kernel support; div r marks both in one pass.
//!
//! The fields are not corrected for the shift (no Taylor term phi += grad phi . dr): the shift is
//! a small fraction of dx per step, the quasi-Lagrangian form of Lind et al. It acts in the last
//! pass of the step, after the integrator, from the positions at that pass's start.

use super::transport::{last_pass, volumes};
use crate::images::Image;
use crate::neighbours::{NeighbourPlugin, NeighbourState, Pair};
use crate::pair_sum::{sum_rows, PairSum, Pairs};
use sph_engine::prelude::*;

/// The shifting's constants (see the module).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shifting {
    /// A in dr = -A h U dt sum ...
    pub coefficient: f64,
    /// The anti-clustering term's R and n.
    pub tensile: f64,
    pub exponent: i32,
    /// The largest shift per step, in particle spacings.
    pub max_dx: f64,
    /// div r below which a particle is near a free surface (moves along it only).
    pub surface: f64,
    /// div r below which a particle does not move.
    pub splash: f64,
    /// The particle spacing, m.
    pub dx: f64,
}

impl Shifting {
    /// Sun et al.'s constants (A = 4, R = 0.2, n = 4), at most 0.1 dx a step, the surface
    /// region below div r = 1.8 and no shift below 1.0.
    pub fn new(dx: f64) -> Self {
        Shifting {
            coefficient: 4.0,
            tensile: 0.2,
            exponent: 4,
            max_dx: 0.1,
            surface: 1.8,
            splash: 1.0,
            dx,
        }
    }
}

/// The Integrate-stage system (after the integrator).
pub struct ParticleShifting {
    pub params: Shifting,
    out: Vec<Sums>,
    volume: Vec<f64>,
    mass: Vec<f64>,
}

impl ParticleShifting {
    pub fn new(params: Shifting) -> Self {
        ParticleShifting {
            params,
            out: Vec::new(),
            volume: Vec::new(),
            mass: Vec::new(),
        }
    }
}

/// One row's sums.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sums {
    /// sum V_b [1 + R (W/W(dx))^n] grad W: the shift's direction (reversed).
    pub shift: DVec2,
    /// sum V_b grad W: grad C, whose reverse is the surface's normal.
    pub grad_c: DVec2,
    /// div r = -sum V_b x_ab . grad W.
    pub div_r: f64,
}

struct ShiftSum<'a> {
    volume: &'a [f64],
    kernel: &'a Kernel,
    w_dx: f64,
    tensile: f64,
    exponent: i32,
}

impl ShiftSum<'_> {
    #[inline(always)]
    fn add(&self, row: &mut Sums, v: f64, x_ab: DVec2, f: f64) {
        if v <= 0.0 {
            return;
        }
        let grad = x_ab * f;
        let r = x_ab.length();
        let clump = 1.0 + self.tensile * (self.kernel.w(r) / self.w_dx).powi(self.exponent);
        row.shift += v * clump * grad;
        row.grad_c += v * grad;
        row.div_r -= v * x_ab.dot(grad);
    }
}

impl PairSum for ShiftSum<'_> {
    type Row = Sums;
    type Out = Sums;
    const PAIRS: Pairs = Pairs::Gradients;
    const IMAGES: bool = true;
    fn start(&self, _a: usize) -> Sums {
        Sums::default()
    }
    fn pair(&self, row: &mut Sums, p: &Pair) {
        self.add(row, self.volume[p.b], p.x_ab, p.f);
    }
    fn image(&self, row: &mut Sums, im: &Image) {
        self.add(row, self.volume[im.b as usize], im.delta, im.f);
    }
    fn finish(&self, row: Sums, out: &mut Sums) {
        *out = row;
    }
}

impl Shifting {
    /// The shift of a particle with sums `s`, at speed scale `u` and step `dt`, smoothing
    /// length `h`.
    pub fn shift(&self, s: &Sums, h: f64, u: f64, dt: f64) -> DVec2 {
        if s.div_r < self.splash {
            return DVec2::ZERO;
        }
        let mut dr = -self.coefficient * h * u * dt * s.shift;
        if s.div_r < self.surface {
            let n = s.grad_c.normalize_or_zero();
            dr -= n * dr.dot(n);
        }
        let max = self.max_dx * self.dx;
        let len = dr.length();
        if len > max {
            dr *= max / len;
        }
        dr
    }
}

impl System for ParticleShifting {
    fn name(&self) -> &str {
        "particle_shifting"
    }
    fn requires(&self) -> Vec<Requirement> {
        vec![Requirement::Plugin(NeighbourPlugin::NAME)]
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        if !last_pass(res) {
            return Ok(());
        }
        let dt = res.expect::<Clock>().dt;
        let ns = res.expect::<NeighbourState>();
        let frame = &ns.frame;
        volumes(world, ns, &mut self.volume, &mut self.mass);
        let kernel = ns.kernel;
        let sum = ShiftSum {
            volume: &self.volume,
            kernel: &kernel,
            w_dx: kernel.w(self.params.dx),
            tensile: self.params.tensile,
            exponent: self.params.exponent,
        };
        self.out.clear();
        self.out.resize(frame.len(), Sums::default());
        let rows = frame.mask::<Fluid>(world);
        sum_rows(ns, &rows, &sum, &mut self.out);
        // The speed scale: the fastest fluid particle now (a maximum: the same at any thread
        // count, and over the processes of a distributed run, each over the particles it owns).
        let u = world
            .query::<(&Velocity, &Fluid, Option<&Halo>)>()
            .iter()
            .filter(|(_, _, h)| h.is_none())
            .map(|(v, _, _)| v.0.length())
            .fold(0.0, f64::max);
        let u = sph_engine::reduction::max(res, u);
        let periodicity = ns.periodicity;
        let mut x: Vec<Position> = frame.gather(world, Position(DVec2::ZERO));
        for ((x, s), &fluid) in x.iter_mut().zip(&self.out).zip(&rows) {
            if fluid {
                let dr = self.params.shift(s, kernel.h, u, dt);
                x.0 = periodicity.wrap(x.0 + dr);
            }
        }
        frame.scatter(world, &x);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::NeighbourSearch;
    use sph_engine::cell_grid::{Periodic, Periodicity};

    const DX: f64 = 0.1;
    const N: usize = 16;

    /// An N x N lattice of fluid at rest but for a speed scale of 1 m/s, periodic along x (and
    /// along y when `periodic_y`; otherwise the top row is a free surface and the bottom is
    /// cut too), with particle `moved` displaced by `by`; one shifting pass at dt = 1e-3 s.
    /// Returns (the displaced particle's shift, the largest shift of any other particle).
    fn shift_of(
        params: Shifting,
        periodic_y: bool,
        moved: (usize, usize),
        by: DVec2,
    ) -> (DVec2, f64) {
        let kernel = Kernel::with_support(KernelKind::WendlandC2, 4.0 * DX);
        let mut world = World::new();
        let site = |i: usize, j: usize| DVec2::new((i as f64 + 0.5) * DX, (j as f64 + 0.5) * DX);
        for j in 0..N {
            for i in 0..N {
                let x = site(i, j) + if (i, j) == moved { by } else { DVec2::ZERO };
                let speed = if (i, j) == (0, 0) { 1.0 } else { 0.0 };
                world.spawn((
                    Fluid,
                    Position(x),
                    Velocity(DVec2::new(speed, 0.0)),
                    Density(1000.0),
                    Mass(1000.0 * DX * DX),
                ));
            }
        }
        let side = N as f64 * DX;
        let mut res = Resources::default();
        res.insert(Stats::default());
        res.insert(kernel);
        res.insert(Periodicity {
            x: Some(Periodic::along_x(0.0, side)),
            y: periodic_y.then(|| Periodic::along_y(0.0, side)),
        });
        res.insert(Clock {
            dt: 1e-3,
            ..Clock::default()
        });
        NeighbourSearch::new(kernel, false, 0.0)
            .start(&mut world, &mut res)
            .unwrap();
        let before: Vec<DVec2> = world.query::<&Position>().iter().map(|x| x.0).collect();
        ParticleShifting::new(params)
            .run(&mut world, &mut res)
            .unwrap();
        let after: Vec<DVec2> = world.query::<&Position>().iter().map(|x| x.0).collect();
        let k = moved.1 * N + moved.0;
        let mut others = 0.0f64;
        for (i, (a, b)) in before.iter().zip(&after).enumerate() {
            let d = Periodicity::none().delta(*b, *a);
            if i != k && d.length() < side / 2.0 {
                others = others.max(d.length());
            }
        }
        (after[k] - before[k], others)
    }

    /// On a uniform periodic lattice nothing moves (the sums vanish by symmetry); a particle
    /// pushed 0.2 dx off its site is shifted back towards it (along -x), by less than the
    /// limit of 0.1 dx (with the shift's sign reversed it would move on, away, and fail).
    #[test]
    fn a_displaced_particle_is_shifted_back_towards_its_site() {
        let (dr, others) = shift_of(Shifting::new(DX), true, (5, 5), DVec2::ZERO);
        assert!(dr.length() < 1e-12 && others < 1e-12, "{dr:?} {others}");
        let (dr, _) = shift_of(Shifting::new(DX), true, (5, 5), DVec2::new(0.2 * DX, 0.0));
        assert!(dr.x < 0.0, "{dr:?}");
        assert!(dr.y.abs() < 1e-9 * dr.x.abs(), "{dr:?}");
        assert!(dr.length() <= 0.1 * DX * (1.0 + 1e-12), "{dr:?}");
    }

    /// At a free surface the concentration falls off outward by itself: a particle of the top
    /// row pushed along the surface is shifted back along it. Without the surface rule the
    /// fall-off pushes it out of the fluid (measured dr.y = +2.9e-3 m, 8 times |dr.x|): the
    /// shift that tears a free surface apart. With it, the normal component left is what the
    /// tilt of the displaced particle's own normal lets through (-1.1e-5 m), asserted below a
    /// tenth of the unprojected one.
    #[test]
    fn at_a_free_surface_the_shift_runs_along_it() {
        let by = DVec2::new(0.2 * DX, 0.0);
        let (dr, _) = shift_of(Shifting::new(DX), false, (5, N - 1), by);
        let free = Shifting {
            surface: 0.0,
            splash: 0.0,
            ..Shifting::new(DX)
        };
        let (unprojected, _) = shift_of(free, false, (5, N - 1), by);
        assert!(dr.x < 0.0, "{dr:?}");
        assert!(
            dr.y.abs() < 0.1 * unprojected.y.abs(),
            "{dr:?} against {unprojected:?}"
        );
        assert!(unprojected.y > 0.0, "{unprojected:?}");
    }
}
