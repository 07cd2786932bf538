//! Repulsive walls: walls that only push the fluid, with no particles of their own and in no
//! SPH sum. Each fluid particle within r0 of a wall line is accelerated away from the nearest
//! point of that line, by one of two laws of the distance r to it:
//!
//! - Lennard-Jones (paper eq. 9, n1 = 12, n2 = 4): a = D [(r0/r)^n1 - (r0/r)^n2] d / r^2;
//! - Monaghan & Kos (1999), for a continuous wall (their P(x) = 1): a = (D / r0) (1 - q) / sqrt(q)
//!   d / r with q = r / r0.
//!
//! Both vanish at r0 and grow without bound as r -> 0, so a particle is held off the wall at a
//! distance where the push balances the pressure it feels from the fluid side (the support is
//! cut at the wall: nothing stands in for the fluid beyond it). D is of the order of g H for
//! water at rest (the pressure force per unit mass near the wall is about g H / h).
//!
//! A point shared by two segments (a convex corner seen from the fluid) pushes once, not once
//! per segment.
//!
//! With `wall_pressure` the walls also give back the pressure force of the fluid they take out
//! of each particle's support ([`crate::boundary::support_deficit`]): the push then only has to
//! keep particles off the wall, not hold the whole pressure deficit (which, at depth, leaves the
//! rows by a wall settling into one another).

use crate::boundary::motion::{Motion, Motions, MovingOutline};
use crate::boundary::support_deficit::{PairPressure, SupportDeficit};
use crate::boundary::walls::{show_walls, NearWalls, Segment, WallSets, Walls};
use crate::fluid::params::{FluidParams, PressureGradient};
use rayon::prelude::*;
use sph_engine::prelude::*;

/// The force law of a repulsive wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WallForce {
    /// D [(r0/r)^n1 - (r0/r)^n2] / r, along the way from the wall.
    LennardJones { n1: i32, n2: i32 },
    /// (D / r0) (1 - q) / sqrt(q), q = r / r0.
    MonaghanKos,
}

impl WallForce {
    /// The paper's Lennard-Jones exponents (12, 4).
    pub const PAPER: WallForce = WallForce::LennardJones { n1: 12, n2: 4 };

    /// The acceleration's magnitude at distance `r` (zero from r0 on).
    #[inline]
    pub fn magnitude(&self, r: f64, r0: f64, strength: f64) -> f64 {
        if !(r < r0) || r <= 0.0 {
            return 0.0;
        }
        let q = r / r0;
        match *self {
            WallForce::LennardJones { n1, n2 } => {
                let s = r0 / r;
                strength * (s.powi(n1) - s.powi(n2)) / r
            }
            WallForce::MonaghanKos => strength / r0 * (1.0 - q) / q.sqrt(),
        }
    }
}

pub struct RepulsiveWallPlugin {
    /// The walls (the fluid on their left, as for reflection planes; the force itself does not
    /// depend on the side).
    pub walls: Vec<Segment>,
    pub force: WallForce,
    /// Range r0, m.
    pub r0: f64,
    /// Strength D, m^2/s^2.
    pub strength: f64,
    /// How the walls move (`Motion::Fixed` at rest; one plugin per motion). The push is taken
    /// from where the walls are at the start of each integrator pass.
    pub motion: Motion,
    /// Give back the pressure force of the fluid beyond the walls (module doc).
    pub wall_pressure: bool,
}

impl Plugin for RepulsiveWallPlugin {
    fn name(&self) -> &str {
        "repulsive_walls"
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        if !(self.r0 > 0.0 && self.r0.is_finite()) {
            return Err(SimError::config(
                "r0",
                format!("the wall force's range must be positive, got {}", self.r0),
            ));
        }
        if !(self.strength > 0.0 && self.strength.is_finite()) {
            return Err(SimError::config(
                "strength",
                format!(
                    "the wall force's strength must be positive, got {}",
                    self.strength
                ),
            ));
        }
        if let WallForce::LennardJones { n1, n2 } = self.force {
            if n1 <= n2 || n2 < 1 {
                return Err(SimError::config(
                    "n1/n2",
                    format!("need n1 > n2 >= 1 for a repulsive force, got {n1} and {n2}"),
                ));
            }
        }
        self.motion
            .validate()
            .map_err(|(field, why)| SimError::config(format!("motion.{field}"), why))?;
        let walls = Walls::with_motions(self.walls.clone(), &vec![self.motion; self.walls.len()])?;
        let set = WallSets::add(sim, walls);
        let motion = (!self.motion.is_fixed()).then(|| Motions::add(sim, self.motion));
        for line in show_walls(sim, "walls", &self.walls) {
            if let Some(motion) = motion {
                MovingOutline::add(sim, line, motion)?;
            }
        }
        sim.add_system(
            Stage::BoundaryForces,
            WallPush {
                set,
                near: None,
                force: self.force,
                r0: self.r0,
                strength: self.strength,
                fill: self.wall_pressure.then(Fill::default),
            },
        );
        Ok(())
    }
}

/// Adds the walls' push to each fluid particle's acceleration (BoundaryForces).
struct WallPush {
    /// The walls: this set of the [`WallSets`] resource.
    set: usize,
    /// The cell index over them, and the walls' version it was built for.
    near: Option<(NearWalls, u64)>,
    force: WallForce,
    r0: f64,
    strength: f64,
    /// The wall pressure, if given back.
    fill: Option<Fill>,
}

/// The wall pressure's tables (built at the first run, from the scene's kernel) and its own
/// cell index over the walls, at the kernel's support.
#[derive(Default)]
struct Fill {
    deficit: Option<SupportDeficit>,
    near: Option<(NearWalls, u64)>,
}

impl Fill {
    /// Adds the wall pressure's acceleration and density rate to each fluid particle.
    fn give_back(&mut self, world: &mut World, res: &Resources, walls: &Walls) {
        let f = *res.expect::<FluidParams>();
        let deficit = self
            .deficit
            .get_or_insert_with(|| SupportDeficit::new(res.expect::<Kernel>()));
        if self.near.as_ref().is_none_or(|(_, v)| *v != walls.version) {
            self.near = Some((NearWalls::new(walls, deficit.radius()), walls.version));
        }
        let near = &self.near.as_ref().expect("built above").0;
        // The symmetric sum sees a uniform pressure's deficit, the difference forms only
        // the hydrostatic part; CSPM's normalisation already makes up for both.
        let pair = match f.pressure_gradient {
            PressureGradient::Symmetric => PairPressure::Sum,
            PressureGradient::Difference => PairPressure::Difference,
            PressureGradient::Cspm => return,
        };
        let rho0_g = f.hydrostatic_images().map(|h| h.0);
        // Each particle on its own (in parallel: the same arithmetic on any thread).
        let mut rows: Vec<_> = world
            .query_mut::<(
                &Position,
                &Velocity,
                &Pressure,
                &Density,
                &mut Acceleration,
                &mut DensityRate,
                &Fluid,
            )>()
            .into_iter()
            .collect();
        rows.par_iter_mut().with_min_len(64).for_each_init(
            Vec::new,
            |found, (x, v, p, rho, a, rate, _)| {
                near.within(walls, x.0, found);
                if !found.is_empty() {
                    let (dv, drho) =
                        deficit.give_back((walls, found), (x.0, v.0), (p.0, rho.0), pair, rho0_g);
                    a.0 += dv;
                    rate.0 += drho;
                }
            },
        );
    }
}

impl WallPush {
    /// The push on a particle at `x`: from the nearest point of each wall within r0, in the
    /// walls' order, a point shared by two of them counted once.
    fn push(
        &self,
        (walls, near): (&Walls, &NearWalls),
        x: DVec2,
        found: &mut Vec<usize>,
        points: &mut Vec<DVec2>,
    ) -> DVec2 {
        near.within(walls, x, found);
        points.clear();
        let mut a = DVec2::ZERO;
        for &i in found.iter() {
            let s = &walls.segments[i];
            let t = s.along(x).clamp(0.0, 1.0);
            let p = s.a + t * (s.b - s.a);
            if points.iter().any(|q| (*q - p).length() <= 1e-12 * self.r0) {
                continue;
            }
            points.push(p);
            let d = x - p;
            let r = d.length();
            let m = self.force.magnitude(r, self.r0, self.strength);
            if m > 0.0 {
                a += d * (m / r);
            }
        }
        a
    }
}

impl System for WallPush {
    fn name(&self) -> &str {
        "repulsive_walls"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        // The forces of pass i of n are those of the state at t + dt i / n (moving walls are
        // placed there; a few segments: the index is rebuilt, which costs less than a step's
        // pushes).
        let c = *res.expect::<Clock>();
        let (i, n) = res.get::<Substep>().map_or((0, 1), |s| (s.index, s.count));
        let walls = &mut res.expect_mut::<WallSets>().0[self.set];
        walls.place(c.time + c.dt * i as f64 / n as f64);
        let walls = &res.expect::<WallSets>().0[self.set];
        if self.near.as_ref().is_none_or(|(_, v)| *v != walls.version) {
            self.near = Some((NearWalls::new(walls, self.r0), walls.version));
        }
        let near = &self.near.as_ref().expect("built above").0;
        let (mut found, mut points) = (Vec::new(), Vec::new());
        for (x, a, _) in world.query_mut::<(&Position, &mut Acceleration, &Fluid)>() {
            a.0 += self.push((walls, near), x.0, &mut found, &mut points);
        }
        if let Some(fill) = &mut self.fill {
            fill.give_back(world, res, walls);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn push_of(walls: Vec<Segment>, force: WallForce, x: DVec2) -> DVec2 {
        let w = Walls::new(walls).unwrap();
        let near = NearWalls::new(&w, 0.1);
        let p = WallPush {
            set: 0,
            near: None,
            force,
            r0: 0.1,
            strength: 2.0,
            fill: None,
        };
        p.push((&w, &near), x, &mut Vec::new(), &mut Vec::new())
    }

    #[test]
    fn both_laws_push_away_inside_r0_and_vanish_at_it() {
        for force in [WallForce::PAPER, WallForce::MonaghanKos] {
            assert_eq!(force.magnitude(0.1, 0.1, 2.0), 0.0);
            assert_eq!(force.magnitude(0.2, 0.1, 2.0), 0.0);
            let (near, far) = (
                force.magnitude(0.03, 0.1, 2.0),
                force.magnitude(0.06, 0.1, 2.0),
            );
            assert!(near > far && far > 0.0, "{force:?}: {near} {far}");
            let floor = vec![Segment::new(DVec2::ZERO, DVec2::X)];
            let a = push_of(floor, force, DVec2::new(0.5, 0.06));
            assert!(
                a.x == 0.0 && (a.y - far).abs() < 1e-12 * far,
                "{force:?}: {a:?}"
            );
        }
        // Lennard-Jones by hand: D [(r0/r)^12 - (r0/r)^4] / r at r = r0 / 2.
        let m = WallForce::PAPER.magnitude(0.05, 0.1, 2.0);
        assert!((m - 2.0 * (4096.0 - 16.0) / 0.05).abs() < 1e-9 * m);
        // Monaghan-Kos by hand at q = 1/4: (D / r0) (3/4) / (1/2).
        let m = WallForce::MonaghanKos.magnitude(0.025, 0.1, 2.0);
        assert!((m - 2.0 / 0.1 * 1.5).abs() < 1e-12 * m);
    }

    /// A particle off the outside of a corner (nearest to the shared vertex) is pushed once,
    /// radially; inside a corner both walls push.
    #[test]
    fn a_shared_corner_pushes_once() {
        let (o, a, b) = (DVec2::ZERO, DVec2::new(-1.0, 0.0), DVec2::new(0.0, -1.0));
        // Fluid above and to the right of an outer corner at the origin.
        let corner = vec![Segment::new(a, o), Segment::new(o, b)];
        let x = DVec2::new(0.03, 0.04);
        let got = push_of(corner, WallForce::PAPER, x);
        let one = x / 0.05 * WallForce::PAPER.magnitude(0.05, 0.1, 2.0);
        assert!(
            (got - one).length() < 1e-9 * one.length(),
            "{got:?} vs {one:?}"
        );
        // Inside a tank's corner: the floor and the side each push along their normals.
        let inside = vec![
            Segment::new(DVec2::new(0.0, 1.0), o),
            Segment::new(o, DVec2::new(1.0, 0.0)),
        ];
        let got = push_of(inside, WallForce::PAPER, DVec2::new(0.05, 0.05));
        let each = WallForce::PAPER.magnitude(0.05, 0.1, 2.0);
        assert!((got - DVec2::splat(each)).length() < 1e-9 * each, "{got:?}");
    }

    /// A moving wall pushes from where its motion has it: a floor rising at 1 cm/s, after 4 s,
    /// pushes a particle 5 cm above its rest place as a wall 1 cm away does; at the start, as
    /// one 5 cm away (weaker, both within r0 = 0.1 m).
    #[test]
    fn a_moving_wall_pushes_from_where_it_is() {
        let floor = vec![Segment::new(DVec2::new(-1.0, 0.0), DVec2::new(1.0, 0.0))];
        let lift = Motion::Translation {
            velocity: (0.0, 0.01),
        };
        let mut w = Walls::with_motions(floor, &[lift]).unwrap();
        let p = WallPush {
            set: 0,
            near: None,
            force: WallForce::PAPER,
            r0: 0.1,
            strength: 2.0,
            fill: None,
        };
        let x = DVec2::new(0.0, 0.05);
        let mut push_at = |t: f64| {
            w.place(t);
            let near = NearWalls::new(&w, 0.1);
            p.push((&w, &near), x, &mut Vec::new(), &mut Vec::new())
        };
        let at_rest = push_at(0.0);
        let raised = push_at(4.0);
        let want = WallForce::PAPER.magnitude(0.01, 0.1, 2.0);
        assert!(
            (raised.y - want).abs() < 1e-9 * want,
            "{raised:?} vs {want}"
        );
        assert!(at_rest.y < raised.y && at_rest.y > 0.0, "{at_rest:?}");
    }

    #[test]
    fn bad_settings_are_refused_by_name() {
        let mut sim = Simulation::new();
        let walls = vec![Segment::new(DVec2::ZERO, DVec2::X)];
        let bad = RepulsiveWallPlugin {
            walls: walls.clone(),
            force: WallForce::PAPER,
            r0: 0.0,
            strength: 1.0,
            motion: Motion::Fixed,
            wall_pressure: false,
        };
        assert!(bad.build(&mut sim).unwrap_err().to_string().contains("r0"));
        let bad = RepulsiveWallPlugin {
            walls,
            force: WallForce::LennardJones { n1: 4, n2: 12 },
            r0: 0.1,
            strength: 1.0,
            motion: Motion::Fixed,
            wall_pressure: false,
        };
        assert!(bad.build(&mut sim).unwrap_err().to_string().contains("n1"));
    }
}
