//! Sub-particle-scale (SPS) turbulence: the Smagorinsky-type closure of Dalrymple & Rogers
//! (2006), as SPHysics and DualSPHysics run it. The stress of the eddies smaller than a particle,
//! per unit density,
//!
//!   T = tau / rho = 2 nu_t (S - tr(S) I / 3) - (2/3) C_I Delta^2 |S|^2 I,
//!   nu_t = (C_s Delta)^2 |S|,   |S| = sqrt(2 S:S),
//!
//! with S the strain rate (the symmetric part of the velocity gradient), Delta the particle
//! spacing, C_s = 0.12 and C_I = 0.0066, enters the momentum equation as
//!
//!   dv_a/dt += sum_b m_b (T_a / rho_a + T_b / rho_b) . grad_a W_ab
//!
//! (the symmetric form of (1/rho) div tau, as the pressure term). Two passes over the pairs, in
//! the Forces stage after the momentum system: the velocity gradient of each fluid particle,
//! G_a = sum_b V_b (v_b - v_a) (x) grad_a W_ab, over every neighbour with a density (fluid and
//! wall particles, wall images with their reflected velocity), then the divergence of T. Wall
//! particles carry no stress of their own (T_b = 0), as in DualSPHysics.

use crate::images::Image;
use crate::neighbours::{NeighbourState, Pair};
use crate::pair_sum::{sum_rows, Initial, PairLoop, PairSum, Pairs};
use sph_engine::prelude::*;

/// The closure's constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sps {
    /// Smagorinsky constant C_s (0.12).
    pub cs: f64,
    /// The isotropic part's constant C_I (0.0066).
    pub ci: f64,
    /// The filter width Delta, m: the particle spacing.
    pub delta: f64,
}

impl Sps {
    /// Dalrymple & Rogers' constants at spacing `dx`.
    pub fn standard(dx: f64) -> Self {
        Sps {
            cs: 0.12,
            ci: 0.0066,
            delta: dx,
        }
    }

    /// T = tau / rho for the velocity gradient g (row-major: g[2 i + j] = du_i/dx_j), as
    /// [T_xx, T_xy, T_yy]; and the eddy viscosity nu_t.
    pub fn stress(&self, g: [f64; 4]) -> ([f64; 3], f64) {
        let (sxx, sxy, syy) = (g[0], 0.5 * (g[1] + g[2]), g[3]);
        let s2 = 2.0 * (sxx * sxx + 2.0 * sxy * sxy + syy * syy);
        let norm = s2.sqrt();
        let nu_t = (self.cs * self.delta).powi(2) * norm;
        let trace = (sxx + syy) / 3.0;
        let iso = 2.0 / 3.0 * self.ci * self.delta * self.delta * s2;
        (
            [
                2.0 * nu_t * (sxx - trace) - iso,
                2.0 * nu_t * sxy,
                2.0 * nu_t * (syy - trace) - iso,
            ],
            nu_t,
        )
    }
}

/// The SPS stress system (Forces stage, after the momentum system).
pub struct SpsTurbulence {
    pub sps: Sps,
    vel: Vec<Velocity>,
    rho: Vec<Density>,
    mass: Vec<Mass>,
    stress: Vec<[f64; 3]>,
    out: PairLoop<Acceleration>,
}

impl SpsTurbulence {
    pub fn new(sps: Sps) -> Self {
        SpsTurbulence {
            sps,
            vel: Vec::new(),
            rho: Vec::new(),
            mass: Vec::new(),
            stress: Vec::new(),
            out: PairLoop::default(),
        }
    }
}

impl System for SpsTurbulence {
    fn name(&self) -> &str {
        "sps_turbulence"
    }
    /// Two pair sums in one run: the strain rates, then the divergence of the neighbours'
    /// stresses (which read their own neighbours).
    fn neighbourhood(&self, _: &World, res: &Resources) -> Neighbourhood {
        let beyond = res
            .get::<NeighbourState>()
            .map_or(f64::INFINITY, |ns| ns.radius + ns.skin);
        Neighbourhood::Sums { beyond }
    }
    fn start(&mut self, _: &mut World, _: &mut Resources) -> SimResult<()> {
        let s = &self.sps;
        for (field, v) in [("cs", s.cs), ("ci", s.ci), ("delta", s.delta)] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(SimError::config(
                    format!("turbulence.{field}"),
                    format!("must be zero or positive, got {v}"),
                ));
            }
        }
        Ok(())
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let ns = res.expect::<NeighbourState>();
        let frame = &ns.frame;
        frame.gather_into(world, &mut self.vel, Velocity(DVec2::ZERO));
        frame.gather_into(world, &mut self.rho, Density(0.0));
        frame.gather_into(world, &mut self.mass, Mass(0.0));
        let fluid = frame.mask::<Fluid>(world);
        self.stress.clear();
        self.stress.resize(frame.len(), [0.0; 3]);
        let gradient = Gradient {
            sps: self.sps,
            vel: &self.vel,
            rho: &self.rho,
            mass: &self.mass,
        };
        sum_rows(ns, &fluid, &gradient, &mut self.stress);
        let divergence = Divergence {
            stress: &self.stress,
            rho: &self.rho,
            mass: &self.mass,
        };
        self.out.run::<Fluid, _>(
            world,
            ns,
            Initial::Current(Acceleration(DVec2::ZERO)),
            &divergence,
        );
        Ok(())
    }
}

/// Pass 1: the velocity gradient of each fluid row, turned into its stress.
struct Gradient<'a> {
    sps: Sps,
    vel: &'a [Velocity],
    rho: &'a [Density],
    mass: &'a [Mass],
}

/// A row's velocity gradient so far, with its own velocity.
struct GradientRow {
    va: DVec2,
    g: [f64; 4],
}

impl GradientRow {
    #[inline(always)]
    fn add(&mut self, volume: f64, vb: DVec2, grad: DVec2) {
        let dv = (vb - self.va) * volume;
        self.g[0] += dv.x * grad.x;
        self.g[1] += dv.x * grad.y;
        self.g[2] += dv.y * grad.x;
        self.g[3] += dv.y * grad.y;
    }
}

impl Gradient<'_> {
    fn volume(&self, b: usize) -> f64 {
        let rho = self.rho[b].0;
        if rho > 0.0 {
            self.mass[b].0 / rho
        } else {
            0.0
        }
    }
}

impl PairSum for Gradient<'_> {
    type Row = GradientRow;
    type Out = [f64; 3];
    const PAIRS: Pairs = Pairs::Gradients;
    const IMAGES: bool = true;
    fn start(&self, a: usize) -> GradientRow {
        GradientRow {
            va: self.vel[a].0,
            g: [0.0; 4],
        }
    }
    fn pair(&self, row: &mut GradientRow, p: &Pair) {
        row.add(self.volume(p.b), self.vel[p.b].0, p.x_ab * p.f);
    }
    fn image(&self, row: &mut GradientRow, im: &Image) {
        let b = im.b as usize;
        row.add(self.volume(b), im.velocity(self.vel[b].0), im.delta * im.f);
    }
    fn finish(&self, row: GradientRow, out: &mut [f64; 3]) {
        *out = self.sps.stress(row.g).0;
    }
}

/// Pass 2: sum_b m_b (T_a / rho_a + T_b / rho_b) . grad_a W_ab added to the acceleration.
struct Divergence<'a> {
    stress: &'a [[f64; 3]],
    rho: &'a [Density],
    mass: &'a [Mass],
}

/// T / rho of particle b (zero without a density).
#[inline(always)]
fn per_density(t: [f64; 3], rho: f64) -> [f64; 3] {
    if rho > 0.0 {
        [t[0] / rho, t[1] / rho, t[2] / rho]
    } else {
        [0.0; 3]
    }
}

/// (A + B) . v for symmetric A, B given as [xx, xy, yy].
#[inline(always)]
fn apply(a: [f64; 3], b: [f64; 3], v: DVec2) -> DVec2 {
    let (xx, xy, yy) = (a[0] + b[0], a[1] + b[1], a[2] + b[2]);
    DVec2::new(xx * v.x + xy * v.y, xy * v.x + yy * v.y)
}

/// R T R^T for the reflection R (row-major 2x2) of a wall image.
fn reflected(t: [f64; 3], r: [f64; 4]) -> [f64; 3] {
    // M = R T, then M R^T.
    let m = [
        r[0] * t[0] + r[1] * t[1],
        r[0] * t[1] + r[1] * t[2],
        r[2] * t[0] + r[3] * t[1],
        r[2] * t[1] + r[3] * t[2],
    ];
    [
        m[0] * r[0] + m[1] * r[1],
        m[0] * r[2] + m[1] * r[3],
        m[2] * r[2] + m[3] * r[3],
    ]
}

impl PairSum for Divergence<'_> {
    /// (T_a / rho_a, the sum).
    type Row = ([f64; 3], DVec2);
    type Out = Acceleration;
    const PAIRS: Pairs = Pairs::Gradients;
    const IMAGES: bool = true;
    fn start(&self, a: usize) -> Self::Row {
        (per_density(self.stress[a], self.rho[a].0), DVec2::ZERO)
    }
    fn pair(&self, (ta, sum): &mut Self::Row, p: &Pair) {
        let tb = per_density(self.stress[p.b], self.rho[p.b].0);
        *sum += self.mass[p.b].0 * apply(*ta, tb, p.x_ab * p.f);
    }
    fn image(&self, (ta, sum): &mut Self::Row, im: &Image) {
        let b = im.b as usize;
        let tb = reflected(per_density(self.stress[b], self.rho[b].0), im.reflect);
        *sum += self.mass[b].0 * apply(*ta, tb, im.delta * im.f);
    }
    fn finish(&self, (_, sum): Self::Row, out: &mut Acceleration) {
        out.0 += sum;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::NeighbourPlugin;

    /// An n x n square lattice of water at spacing dx with the velocity u(x) and a zero
    /// acceleration, and its neighbour search (cubic spline, h = 1.3 dx).
    fn lattice(dx: f64, n: usize, u: impl Fn(DVec2) -> DVec2) -> Simulation {
        let mut sim = Simulation::new();
        for i in 0..n {
            for j in 0..n {
                let x = DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                sim.world.spawn((
                    Fluid,
                    Position(x),
                    Velocity(u(x)),
                    Acceleration(DVec2::ZERO),
                    Mass(1000.0 * dx * dx),
                    Density(1000.0),
                ));
            }
        }
        sim.add_plugin(&NeighbourPlugin {
            kernel: Kernel::with_support(KernelKind::Cubic, 2.6 * dx),
            static_particles: true,
            skin: 0.0,
        })
        .unwrap();
        sim
    }

    /// A square lattice of fluid 40 x 40 spacings (dx = 0.01 m, h = 1.3 dx), velocity u(x, y),
    /// one SPS pass over a zero acceleration; the particles at least 4 h from every edge (a
    /// full support, as is the velocity field's) with their acceleration.
    fn interior_acceleration(u: impl Fn(DVec2) -> DVec2, sps: Sps) -> Vec<(DVec2, DVec2)> {
        let (dx, n) = (0.01, 40);
        let mut sim = lattice(dx, n, u);
        sim.add_system(Stage::Forces, SpsTurbulence::new(sps));
        sim.clock_mut().dt = 1e-4;
        sim.step().unwrap();
        let edge = 4.0 * 1.3 * dx;
        let side = n as f64 * dx;
        let out = sim
            .world
            .query::<(&Position, &Acceleration)>()
            .iter()
            .filter(|(x, _)| x.0.min_element() > edge && x.0.max_element() < side - edge)
            .map(|(x, a)| (x.0, a.0))
            .collect();
        out
    }

    /// The stress by hand: a simple shear u = (gamma y, 0) has S_xy = gamma / 2, |S| = gamma,
    /// nu_t = (C_s Delta)^2 gamma, T_xy = nu_t gamma and T_xx = T_yy = -(2/3) C_I Delta^2 gamma^2.
    #[test]
    fn the_stress_of_a_simple_shear() {
        let sps = Sps::standard(0.01);
        let gamma = 3.0;
        let (t, nu_t) = sps.stress([0.0, gamma, 0.0, 0.0]);
        let nu = (0.12f64 * 0.01).powi(2) * gamma;
        assert!((nu_t - nu).abs() < 1e-15, "{nu_t} {nu}");
        assert!((t[1] - nu * gamma).abs() < 1e-15);
        let iso = -2.0 / 3.0 * 0.0066 * 1e-4 * gamma * gamma;
        assert!((t[0] - iso).abs() < 1e-18 && (t[2] - iso).abs() < 1e-18);
    }

    /// The eddy viscosity through the SPH sums: on the 40 x 40 lattice with the shear
    /// u = (gamma y, 0), every interior particle's velocity gradient, and so its stress, gives
    /// nu_t = T_xy / gamma = (C_s Delta)^2 gamma within 4 % (the lattice sum of the cubic at
    /// h = 1.3 dx reads the gradient 1.6 % high, and nu_t T_xy both scale with it: 3.2 %).
    #[test]
    fn the_eddy_viscosity_of_a_prescribed_shear() {
        let (dx, n, gamma) = (0.01, 40, 3.0);
        let sps = Sps::standard(dx);
        let mut sim = lattice(dx, n, |x| DVec2::new(gamma * x.y, 0.0));
        sim.clock_mut().dt = 1e-4;
        sim.step().unwrap();
        let ns = sim.resources.expect::<NeighbourState>();
        let frame = &ns.frame;
        let (mut vel, mut rho, mut mass) = (Vec::new(), Vec::new(), Vec::new());
        frame.gather_into(&sim.world, &mut vel, Velocity(DVec2::ZERO));
        frame.gather_into(&sim.world, &mut rho, Density(0.0));
        frame.gather_into(&sim.world, &mut mass, Mass(0.0));
        let mut stress = vec![[0.0; 3]; frame.len()];
        let fluid = frame.mask::<Fluid>(&sim.world);
        let g = Gradient {
            sps,
            vel: &vel,
            rho: &rho,
            mass: &mass,
        };
        sum_rows(ns, &fluid, &g, &mut stress);
        let want = (sps.cs * sps.delta).powi(2) * gamma;
        let edge = 1.3 * 2.0 * dx;
        let side = n as f64 * dx;
        let mut checked = 0;
        for (i, x) in frame.positions.iter().enumerate() {
            if x.min_element() > edge && x.max_element() < side - edge {
                let nu_t = stress[i][1] / gamma;
                assert!(
                    (nu_t / want - 1.0).abs() < 0.04,
                    "at {x:?}: {nu_t} against {want}"
                );
                checked += 1;
            }
        }
        assert!(checked > 1000, "{checked}");
    }

    /// A linear shear has a uniform stress: no acceleration inside (to rounding, 1e-12 of the
    /// parabola's below). A parabola u = (c y^2, 0) for y > 0 has T_xy = 4 (C_s Delta)^2 c^2 y^2
    /// and T_yy = -(2/3) C_I Delta^2 4 c^2 y^2, so a = (8 (C_s Delta)^2 c^2 y,
    /// -(16/3) C_I Delta^2 c^2 y): the sums must give it within 5 % at every interior particle.
    /// On a regular lattice the SPH gradient is exact for this field but for the lattice sum
    /// sum_b V_b x_ab (x) grad W = -(1 + e) I, e = 1.6 % for the cubic spline at h = 1.3 dx,
    /// once per pass: measured 3.2 % high in both components at every particle. Checked to fail:
    /// the neighbour's T_b / rho_b left out gives 0 in the bulk of a regular lattice.
    #[test]
    fn the_divergence_of_the_stress_is_that_of_the_field() {
        let sps = Sps {
            cs: 0.12,
            ci: 0.0066,
            delta: 0.01,
        };
        let gamma = 2.0;
        for (_, a) in interior_acceleration(|x| DVec2::new(gamma * x.y, 0.0), sps) {
            assert!(a.length() < 1e-12, "{a:?}");
        }
        let c = 50.0;
        let k = (sps.cs * sps.delta).powi(2);
        for (x, a) in interior_acceleration(|x| DVec2::new(c * x.y * x.y, 0.0), sps) {
            let want = DVec2::new(
                8.0 * k * c * c * x.y,
                -16.0 / 3.0 * sps.ci * sps.delta * sps.delta * c * c * x.y,
            );
            let err = (a - want).abs() / want.abs();
            assert!(
                err.x < 0.05 && err.y < 0.05,
                "at {x:?}: {a:?} against {want:?}"
            );
        }
    }
}
