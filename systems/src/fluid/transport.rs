//! The transport-velocity formulation of Adami, Hu & Adams (2013), for confined flows: the
//! particles are carried by a transport velocity that a constant background pressure p_b keeps
//! evenly spread, while the momentum equation sees only the physical pressure. Shifting
//! ([`super::shifting`]) is the free-surface counterpart.
//!
//! Adami's kick-drift-kick step advects a particle with v~ = v + (dt / 2) a_b, where
//!
//!   a_b,a = -(p_b / m_a) sum_b (V_a^2 + V_b^2) grad_a W_ab,   V = m / rho,
//!
//! vanishes on a uniform distribution and points from where particles crowd to where they
//! thin out. Here the integrator advances the particles with v, and [`TransportShift`] then
//! moves them on by what the difference adds over the step, dt (v~ - v) = (dt^2 / 2) a_b, from the
//! positions at the last pass's start (as shifting does), and keeps v~ - v in
//! [`TransportOffset`] (logged: a resumed run goes on bit for bit).
//!
//! Momentum carried at v~ rather than v adds the divergence of A = rho v (v~ - v) to the
//! momentum equation (Adami et al.'s extra stress), which [`TransportStress`] adds to the
//! accelerations:
//!
//!   a_a += (1 / m_a) sum_b (V_a^2 + V_b^2) (A_a + A_b) / 2 . grad_a W_ab,
//!   A . grad W = rho v ((v~ - v) . grad W).
//!
//! Its pair terms are antisymmetric, so it conserves momentum. Wall particles carry no offset
//! (A = 0: they are not advected) but take part in both sums; a wall image carries its source's
//! A reflected. Adami et al. use it with the summation density, which follows the particles
//! wherever they are carried; with the continuity density the density is not corrected for the
//! carriage (as with shifting: the carriage is a small fraction of dx per step, and delta-SPH
//! smooths what is left). It is meant for flows without a free surface: there the one-sided sum
//! pushes the surface particles outward.

use crate::images::Image;
use crate::neighbours::{NeighbourPlugin, NeighbourState, Pair};
use crate::pair_sum::{sum_rows, Initial, PairLoop, PairSum, Pairs};
use sph_engine::prelude::*;

/// v~ - v of a fluid particle, m/s: what the last step's transport added to its velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TransportOffset(pub DVec2);
sph_engine::logged_vec2!(TransportOffset, "transport_offset");

/// The transport-velocity formulation's constant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransportVelocity {
    /// The background pressure p_b, Pa: of the order of the reference pressure (Adami et
    /// al.); the scene settings take 5 rho0 c0^2 by default (measured on the Taylor-Green
    /// vortex).
    pub background: f64,
}

/// Give every fluid particle of `world` that has none a zero [`TransportOffset`] (before the
/// run starts: the neighbour search's frame is built on the components the particles carry).
/// Fluid made later (by an inlet) is carried all the same but keeps no offset: its A is zero.
pub fn give_offsets(world: &mut World) {
    let missing: Vec<hecs::Entity> = world
        .query::<(hecs::Entity, &Fluid, Option<&TransportOffset>)>()
        .iter()
        .filter(|(_, _, o)| o.is_none())
        .map(|(e, _, _)| e)
        .collect();
    for e in missing {
        world
            .insert_one(e, TransportOffset(DVec2::ZERO))
            .expect("queried just now");
    }
}

/// The Integrate-stage system (after the integrator): carries the fluid on by the transport
/// velocity's difference and records it.
pub struct TransportShift {
    pub params: TransportVelocity,
    volume: Vec<f64>,
    mass: Vec<f64>,
    sums: Vec<DVec2>,
}

impl TransportShift {
    pub fn new(params: TransportVelocity) -> Self {
        TransportShift {
            params,
            volume: Vec::new(),
            mass: Vec::new(),
            sums: Vec::new(),
        }
    }
}

/// sum_b (V_a^2 + V_b^2) grad_a W_ab over every neighbour with a volume, and the images.
struct BackgroundSum<'a> {
    volume: &'a [f64],
}

impl PairSum for BackgroundSum<'_> {
    /// (V_a^2, the sum).
    type Row = (f64, DVec2);
    type Out = DVec2;
    const PAIRS: Pairs = Pairs::Gradients;
    const IMAGES: bool = true;
    fn start(&self, a: usize) -> Self::Row {
        (self.volume[a] * self.volume[a], DVec2::ZERO)
    }
    fn pair(&self, (va2, sum): &mut Self::Row, p: &Pair) {
        let vb = self.volume[p.b];
        if vb > 0.0 {
            *sum += (*va2 + vb * vb) * p.f * p.x_ab;
        }
    }
    fn image(&self, (va2, sum): &mut Self::Row, im: &Image) {
        let vb = self.volume[im.b as usize];
        if vb > 0.0 {
            *sum += (*va2 + vb * vb) * im.f * im.delta;
        }
    }
    fn finish(&self, (_, sum): Self::Row, out: &mut DVec2) {
        *out = sum;
    }
}

/// Whether this is the step's last integrator pass (or its only one): where the systems that
/// move the particles after the integrator (shifting, the transport velocity) act.
pub(crate) fn last_pass(res: &Resources) -> bool {
    res.get::<Substep>()
        .is_none_or(|s| s.index + 1 == s.count.max(1))
}

/// m / rho of each particle of the frame (0 without a density or a mass), and the masses.
pub(crate) fn volumes(
    world: &World,
    ns: &NeighbourState,
    volume: &mut Vec<f64>,
    mass: &mut Vec<f64>,
) {
    let frame = &ns.frame;
    let rho: Vec<Density> = frame.gather(world, Density(0.0));
    let m: Vec<Mass> = frame.gather(world, Mass(0.0));
    mass.clear();
    mass.extend(m.iter().map(|m| m.0));
    volume.clear();
    volume.extend(
        rho.iter()
            .zip(&m)
            .map(|(r, m)| if r.0 > 0.0 { m.0 / r.0 } else { 0.0 }),
    );
}

impl System for TransportShift {
    fn name(&self) -> &str {
        "transport_shift"
    }
    fn requires(&self) -> Vec<Requirement> {
        vec![Requirement::Plugin(NeighbourPlugin::NAME)]
    }
    fn start(&mut self, _world: &mut World, _res: &mut Resources) -> SimResult<()> {
        let p = self.params.background;
        if !(p > 0.0 && p.is_finite()) {
            return Err(SimError::config(
                "transport_velocity.background",
                format!("the background pressure must be positive, got {p}"),
            ));
        }
        Ok(())
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        if !last_pass(res) {
            return Ok(());
        }
        let dt = res.expect::<Clock>().dt;
        let ns = res.expect::<NeighbourState>();
        let frame = &ns.frame;
        volumes(world, ns, &mut self.volume, &mut self.mass);
        self.sums.clear();
        self.sums.resize(frame.len(), DVec2::ZERO);
        let rows = frame.mask::<Fluid>(world);
        let sum = BackgroundSum {
            volume: &self.volume,
        };
        sum_rows(ns, &rows, &sum, &mut self.sums);
        let periodicity = ns.periodicity;
        let mut x: Vec<Position> = frame.gather(world, Position(DVec2::ZERO));
        let mut offset: Vec<TransportOffset> = frame.gather(world, TransportOffset(DVec2::ZERO));
        for (a, fluid) in rows.iter().enumerate() {
            if *fluid && self.mass[a] > 0.0 {
                let acc = -self.params.background / self.mass[a] * self.sums[a];
                offset[a].0 = 0.5 * dt * acc;
                x[a].0 = periodicity.wrap(x[a].0 + dt * offset[a].0);
            }
        }
        frame.scatter(world, &x);
        frame.scatter(world, &offset);
        Ok(())
    }
}

/// The Forces-stage system (after the momentum system): the divergence of A = rho v (v~ - v).
#[derive(Default)]
pub struct TransportStress {
    volume: Vec<f64>,
    mass: Vec<f64>,
    /// rho v and v~ - v of each particle (zero for those without an offset).
    momentum: Vec<DVec2>,
    offset: Vec<TransportOffset>,
    out: PairLoop<Acceleration>,
}

struct StressSum<'a> {
    volume: &'a [f64],
    mass: &'a [f64],
    momentum: &'a [DVec2],
    offset: &'a [TransportOffset],
}

/// Row a's constants and its sum.
struct StressRow {
    va2: f64,
    mass: f64,
    momentum: DVec2,
    offset: DVec2,
    sum: DVec2,
}

/// A . g for A = m (x) d: m (d . g).
#[inline(always)]
fn a_dot(momentum: DVec2, offset: DVec2, g: DVec2) -> DVec2 {
    momentum * offset.dot(g)
}

impl StressRow {
    #[inline(always)]
    fn add(&mut self, vb: f64, momentum: DVec2, offset: DVec2, g: DVec2) {
        if vb > 0.0 {
            let ab = a_dot(self.momentum, self.offset, g) + a_dot(momentum, offset, g);
            self.sum += (self.va2 + vb * vb) * 0.5 * ab;
        }
    }
}

impl PairSum for StressSum<'_> {
    type Row = StressRow;
    type Out = Acceleration;
    const PAIRS: Pairs = Pairs::Gradients;
    const IMAGES: bool = true;
    fn start(&self, a: usize) -> StressRow {
        StressRow {
            va2: self.volume[a] * self.volume[a],
            mass: self.mass[a],
            momentum: self.momentum[a],
            offset: self.offset[a].0,
            sum: DVec2::ZERO,
        }
    }
    fn pair(&self, row: &mut StressRow, p: &Pair) {
        let b = p.b;
        row.add(
            self.volume[b],
            self.momentum[b],
            self.offset[b].0,
            p.f * p.x_ab,
        );
    }
    fn image(&self, row: &mut StressRow, im: &Image) {
        let b = im.b as usize;
        let r = im.reflect;
        let mirror = |v: DVec2| DVec2::new(r[0] * v.x + r[1] * v.y, r[2] * v.x + r[3] * v.y);
        row.add(
            self.volume[b],
            mirror(self.momentum[b]),
            mirror(self.offset[b].0),
            im.f * im.delta,
        );
    }
    fn finish(&self, row: StressRow, out: &mut Acceleration) {
        if row.mass > 0.0 {
            out.0 += row.sum / row.mass;
        }
    }
}

impl System for TransportStress {
    fn name(&self) -> &str {
        "transport_stress"
    }
    fn requires(&self) -> Vec<Requirement> {
        vec![Requirement::Plugin(NeighbourPlugin::NAME)]
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let ns = res.expect::<NeighbourState>();
        let frame = &ns.frame;
        volumes(world, ns, &mut self.volume, &mut self.mass);
        let rho: Vec<Density> = frame.gather(world, Density(0.0));
        let v: Vec<Velocity> = frame.gather(world, Velocity(DVec2::ZERO));
        frame.gather_into(world, &mut self.offset, TransportOffset(DVec2::ZERO));
        self.momentum.clear();
        self.momentum
            .extend(rho.iter().zip(&v).map(|(r, v)| r.0 * v.0));
        let sum = StressSum {
            volume: &self.volume,
            mass: &self.mass,
            momentum: &self.momentum,
            offset: &self.offset,
        };
        self.out
            .run::<Fluid, _>(world, ns, Initial::Current(Acceleration(DVec2::ZERO)), &sum);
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
    const RHO: f64 = 1000.0;

    /// An N x N periodic lattice of fluid, particle k at `site + offsets(k)`, each with
    /// velocity `vel(k)` and transport offset `off(k)`, its neighbour search started.
    fn lattice(
        shift: impl Fn(usize) -> DVec2,
        vel: impl Fn(usize) -> DVec2,
        off: impl Fn(usize) -> DVec2,
    ) -> (World, Resources) {
        let kernel = Kernel::with_support(KernelKind::WendlandC2, 4.0 * DX);
        let mut world = World::new();
        for k in 0..N * N {
            let (i, j) = (k % N, k / N);
            let site = DVec2::new((i as f64 + 0.5) * DX, (j as f64 + 0.5) * DX);
            world.spawn((
                Fluid,
                Position(site + shift(k)),
                Velocity(vel(k)),
                Acceleration(DVec2::ZERO),
                Density(RHO),
                Mass(RHO * DX * DX),
                TransportOffset(off(k)),
            ));
        }
        let side = N as f64 * DX;
        let mut res = Resources::default();
        res.insert(Stats::default());
        res.insert(kernel);
        res.insert(Periodicity {
            x: Some(Periodic::along_x(0.0, side)),
            y: Some(Periodic::along_y(0.0, side)),
        });
        res.insert(Clock {
            dt: 1e-3,
            ..Clock::default()
        });
        NeighbourSearch::new(kernel, false, 0.0)
            .start(&mut world, &mut res)
            .unwrap();
        (world, res)
    }

    fn positions(world: &World) -> Vec<DVec2> {
        world.query::<&Position>().iter().map(|x| x.0).collect()
    }

    /// On a uniform lattice nothing moves (the background pressure's sum vanishes by
    /// symmetry); a particle pushed 0.2 dx off its site is carried back towards it (along
    /// -x: with the sign of a_b reversed it would move on, away), and its offset is what moved
    /// it, dt (v~ - v).
    #[test]
    fn a_displaced_particle_is_carried_back_towards_its_site() {
        let params = TransportVelocity {
            background: RHO * 100.0,
        };
        let zero = |_| DVec2::ZERO;
        let (mut world, mut res) = lattice(zero, zero, zero);
        let before = positions(&world);
        TransportShift::new(params)
            .run(&mut world, &mut res)
            .unwrap();
        let moved = before
            .iter()
            .zip(positions(&world))
            .map(|(a, b)| (b - *a).length())
            .fold(0.0, f64::max);
        assert!(moved < 1e-15, "{moved}");

        let k = 5 * N + 5;
        let push = |i| {
            if i == k {
                DVec2::new(0.2 * DX, 0.0)
            } else {
                DVec2::ZERO
            }
        };
        let (mut world, mut res) = lattice(push, zero, zero);
        let before = positions(&world);
        TransportShift::new(params)
            .run(&mut world, &mut res)
            .unwrap();
        let after = positions(&world);
        let dr = after[k] - before[k];
        assert!(dr.x < 0.0 && dr.y.abs() < 1e-9 * dr.x.abs(), "{dr:?}");
        let offsets: Vec<DVec2> = world
            .query::<&TransportOffset>()
            .iter()
            .map(|o| o.0)
            .collect();
        let dt = res.expect::<Clock>().dt;
        assert!(
            (offsets[k] * dt - dr).length() < 1e-15,
            "{:?} {dr:?}",
            offsets[k]
        );
    }

    /// The transport stress's pair terms are antisymmetric: over a disordered lattice with
    /// velocities and offsets that vary from particle to particle, the accelerations it adds
    /// sum (times the masses) to zero, while each is far from it.
    #[test]
    fn the_transport_stress_conserves_momentum() {
        let wobble = |k: usize, a: f64| {
            let t = k as f64;
            DVec2::new((1.3 * t + a).sin(), (0.7 * t - a).cos())
        };
        let (mut world, mut res) = lattice(
            |k| 0.1 * DX * wobble(k, 0.0),
            |k| wobble(k, 1.0),
            |k| 0.01 * wobble(k, 2.0),
        );
        TransportStress::default()
            .run(&mut world, &mut res)
            .unwrap();
        let m = RHO * DX * DX;
        let (mut total, mut scale) = (DVec2::ZERO, 0.0);
        for a in world.query::<&Acceleration>().iter() {
            total += m * a.0;
            scale += m * a.0.length();
        }
        assert!(scale > 0.0);
        assert!(total.length() < 1e-12 * scale, "{total:?} against {scale}");
    }
}
