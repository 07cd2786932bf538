//! Geometric reflection (paper section 3.2, eq. 10): walls are line segments, and a fluid
//! particle whose path in a step crossed one is reflected back: the overshoot is mirrored
//! (scaled by the restitution coefficient CR), the normal velocity is reversed and scaled by CR,
//! the tangential velocity is kept. A path that then crosses another wall (a corner, the paper's
//! Fig. 3) is reflected again, until the particle is inside.
//!
//! A moving wall (a piston, a flap) reflects in its own frame: the particle's path is taken
//! into the wall's rest frame (its start at the pass's start time, its end at the pass's end),
//! tested and mirrored there, and the velocity relative to the wall's is reflected, so that a
//! wall sweeping towards a particle at rest pushes it ahead (and a particle keeps its side).
//!
//! Cost: a particle is tested against the walls only when it has travelled, since its last test,
//! as far as it then was from the nearest wall (its clearance): particles in the bulk are tested
//! once in hundreds of steps, and the result is the same as testing every particle every step.

use crate::boundary::motion::{Motion, Motions, MovingOutline};
use crate::boundary::walls::{show_walls, Segment, Walls};
use crate::neighbours::NeighbourPlugin;
use sph_engine::prelude::*;

/// The most reflections of one particle in one step; beyond it the particle is put back where
/// the step started (inside), with its velocity reflected, and the event counted.
const MAX_BOUNCES: usize = 8;

pub struct GeometricReflectionPlugin {
    pub walls: Vec<Segment>,
    /// Coefficient of restitution CR in [0, 1] (1: elastic, the paper's).
    pub restitution: f64,
    /// Complete the kernel support at the walls with mirror images of the fluid
    /// ([`crate::boundary::wall_images`]); without them the support is cut at every wall, as in the paper.
    pub images: bool,
    /// How each wall moves, by its index in `walls` (fixed where the list is short: empty for
    /// a scene at rest).
    pub motions: Vec<Motion>,
}

impl Plugin for GeometricReflectionPlugin {
    fn name(&self) -> &str {
        "geometric_reflection"
    }
    fn requires(&self) -> Vec<Requirement> {
        // The images are made from the neighbour lists.
        if self.images {
            vec![Requirement::Plugin(NeighbourPlugin::NAME)]
        } else {
            Vec::new()
        }
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        if !(0.0..=1.0).contains(&self.restitution) {
            return Err(SimError::config(
                "restitution",
                format!("must be in [0, 1], got {}", self.restitution),
            ));
        }
        for m in &self.motions {
            m.validate()
                .map_err(|(field, why)| SimError::config(format!("motion.{field}"), why))?;
        }
        let walls = Walls::with_motions(self.walls.clone(), &self.motions)?;
        // The wall lines in the log: the fixed ones together, each moving wall on its own
        // line that moves with it.
        let fixed: Vec<Segment> = (0..self.walls.len())
            .filter(|&i| !walls.moving().iter().any(|(k, _, _)| *k == i))
            .map(|i| self.walls[i])
            .collect();
        show_walls(sim, "walls", &fixed);
        let moving: Vec<(usize, Segment, Motion)> = walls.moving().to_vec();
        for (_, s, m) in moving {
            let index = Motions::add(sim, m);
            for line in show_walls(sim, "walls", &[s]) {
                MovingOutline::add(sim, line, index)?;
            }
        }
        sim.resources.insert(walls);
        if self.images {
            sim.add_system(
                Stage::BoundaryPre,
                crate::boundary::wall_images::WallImageBuilder::new(),
            );
        }
        sim.add_system(Stage::BoundaryForces, PathStart);
        sim.add_system(
            Stage::BoundaryPost,
            Reflect {
                restitution: self.restitution,
                clearance: Vec::new(),
                epoch: StructureEpoch::default(),
                scratch: Vec::new(),
            },
        );
        Ok(())
    }
}

/// Fluid positions before the integrator moves them, in query order (a resource).
#[derive(Default)]
struct PathStarts(Vec<DVec2>);

/// Records where each fluid particle starts its move.
struct PathStart;

impl System for PathStart {
    fn name(&self) -> &str {
        "reflection_path_start"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let mut starts = res.remove::<PathStarts>().unwrap_or_default();
        starts.0.clear();
        starts.0.extend(
            world
                .query_mut::<(&Position, &Fluid)>()
                .into_iter()
                .map(|(x, _)| x.0),
        );
        res.insert(starts);
        Ok(())
    }
}

struct Reflect {
    restitution: f64,
    /// Distance each particle may still travel before it could reach a wall (query order).
    clearance: Vec<f64>,
    /// The [`StructureEpoch`] the clearances were measured in (query order is stale after).
    epoch: StructureEpoch,
    scratch: Vec<usize>,
}

/// What reflecting one path did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Bounces {
    count: usize,
    gave_up: bool,
}

impl Reflect {
    /// Reflect the move p0 -> x (x, v updated in place).
    #[cfg(test)]
    fn reflect(&mut self, walls: &Walls, p0: DVec2, x: &mut DVec2, v: &mut DVec2) -> Bounces {
        self.reflect_moving(walls, (p0, walls.placed_at()), x, v)
    }

    /// Reflect the move p0 (at time t0) -> x (at the time the walls are placed at): first off
    /// the moving walls, each in its own frame, then off the fixed ones.
    fn reflect_moving(
        &mut self,
        walls: &Walls,
        (p0, t0): (DVec2, f64),
        x: &mut DVec2,
        v: &mut DVec2,
    ) -> Bounces {
        let cr = self.restitution;
        let t1 = walls.placed_at();
        let mut out = Bounces::default();
        for &(k, rest, m) in walls.moving() {
            let (a0, a1) = (m.to_rest(p0, t0), m.to_rest(*x, t1));
            if rest.crossing(a0, a1).is_none() {
                continue;
            }
            let y = a1 + (1.0 + cr) * (-rest.side(a1)) * rest.normal();
            let (placed, wall_v) = m.at(y, t1);
            *x = placed;
            let n = walls.segments[k].normal();
            let rel = *v - wall_v;
            let vn = rel.dot(n);
            if vn < 0.0 {
                *v = wall_v + rel - (1.0 + cr) * vn * n;
            }
            out.count += 1;
        }
        let moves = !walls.moving().is_empty();
        let mut from = p0;
        let mut last: Option<usize> = None;
        while out.count < MAX_BOUNCES {
            walls.near_box(from, *x, 0.0, &mut self.scratch);
            // The first fixed wall the path meets.
            let hit = self
                .scratch
                .iter()
                .filter(|&&k| Some(k) != last)
                .filter(|&&k| !moves || !walls.moving().iter().any(|(i, _, _)| *i == k))
                .filter_map(|&k| walls.segments[k].crossing(from, *x).map(|t| (t, k)))
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let Some((t, k)) = hit else {
                return out;
            };
            let s = &walls.segments[k];
            let n = s.normal();
            let q = from + t * (*x - from);
            // Overshoot -side(x) beyond the wall comes back as CR times as much inside.
            *x += (1.0 + cr) * (-s.side(*x)) * n;
            let vn = v.dot(n);
            if vn < 0.0 {
                *v -= (1.0 + cr) * vn * n;
            }
            from = q;
            last = Some(k);
            out.count += 1;
        }
        // A path still bouncing after MAX_BOUNCES (a sliver of a corner): back to the start.
        *x = p0;
        out.gave_up = true;
        out
    }
}

impl System for Reflect {
    fn name(&self) -> &str {
        "geometric_reflection"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let Some(starts) = res.remove::<PathStarts>() else {
            return Ok(());
        };
        let mut walls = res.remove::<Walls>().expect("the plugin inserts the walls");
        let n = starts.0.len();
        let epoch = res.get::<StructureEpoch>().copied().unwrap_or_default();
        if self.clearance.len() != n || self.epoch != epoch {
            // First step, or particles were added, removed or regrouped: test everyone now.
            self.epoch = epoch;
            self.clearance = vec![0.0; n];
        }
        // Moving walls go to where they are at the end of this pass; a particle's clearance
        // shrinks by as much as any moving wall's point has moved (a segment's farthest
        // point from a hinge is an end, so its ends bound the move).
        let c = *res.expect::<Clock>();
        let (pass, passes) = res.get::<Substep>().map_or((0, 1), |s| (s.index, s.count));
        let t0 = c.time + c.dt * pass as f64 / passes as f64;
        let t1 = c.time + c.dt * (pass + 1) as f64 / passes as f64;
        let mut sweep = 0.0f64;
        if !walls.moving().is_empty() {
            for &(_, rest, m) in walls.moving() {
                for e in [rest.a, rest.b] {
                    sweep = sweep.max((m.at(e, t1).0 - m.at(e, t0).0).length());
                }
            }
            walls.place(t1);
        }
        let (mut reflected, mut gave_up) = (0u64, 0u64);
        let q = world.query_mut::<(&mut Position, &mut Velocity, &Fluid, Option<&Halo>)>();
        for (i, (x, v, _, halo)) in q.into_iter().enumerate() {
            let p0 = starts.0[i];
            self.clearance[i] -= (x.0 - p0).length() + sweep;
            if self.clearance[i] > 0.0 {
                continue;
            }
            let b = self.reflect_moving(&walls, (p0, t0), &mut x.0, &mut v.0);
            // Counted where the particle is owned (a halo copy is its owner's to count).
            let own = halo.is_none();
            reflected += (own && b.count > 0) as u64;
            gave_up += (own && b.gave_up) as u64;
            self.clearance[i] = walls.clearance(x.0);
        }
        let stats = res.expect_mut::<Stats>();
        let total = stats.get("reflections_total").unwrap_or(0.0) + reflected as f64;
        stats.set("reflections", reflected as f64);
        stats.set("reflections_total", total);
        if gave_up > 0 {
            let g = stats.get("reflections_given_up").unwrap_or(0.0) + gave_up as f64;
            stats.set("reflections_given_up", g);
        }
        res.insert(walls);
        res.insert(starts);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tank() -> Walls {
        let c = [
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
        ];
        Walls::new((0..4).map(|i| Segment::new(c[i], c[(i + 1) % 4])).collect()).unwrap()
    }

    fn reflector(cr: f64) -> Reflect {
        Reflect {
            restitution: cr,
            clearance: Vec::new(),
            epoch: StructureEpoch::default(),
            scratch: Vec::new(),
        }
    }

    #[test]
    fn elastic_reflection_mirrors_position_and_normal_velocity() {
        let w = tank();
        let (mut x, mut v) = (DVec2::new(0.5, -0.1), DVec2::new(1.0, -2.0));
        let b = reflector(1.0).reflect(&w, DVec2::new(0.45, 0.1), &mut x, &mut v);
        assert_eq!(b.count, 1);
        assert!((x - DVec2::new(0.5, 0.1)).length() < 1e-15);
        assert_eq!(v, DVec2::new(1.0, 2.0));
    }

    #[test]
    fn restitution_scales_the_rebound() {
        let w = tank();
        let (mut x, mut v) = (DVec2::new(0.5, -0.1), DVec2::new(0.0, -2.0));
        reflector(0.5).reflect(&w, DVec2::new(0.5, 0.1), &mut x, &mut v);
        assert!((x.y - 0.05).abs() < 1e-15, "{x:?}");
        assert!((v.y - 1.0).abs() < 1e-15);
    }

    #[test]
    fn a_corner_takes_two_reflections_and_ends_inside() {
        let w = tank();
        let (mut x, mut v) = (DVec2::new(-0.05, -0.02), DVec2::new(-1.0, -1.0));
        let b = reflector(1.0).reflect(&w, DVec2::new(0.02, 0.03), &mut x, &mut v);
        assert_eq!(b.count, 2);
        assert!(x.x > 0.0 && x.y > 0.0, "{x:?}");
        assert_eq!(v, DVec2::new(1.0, 1.0));
    }

    /// A wall moving at 1 m/s towards a particle at rest 5 mm ahead of it passes the particle
    /// within a pass of 10 ms: in the wall's frame the particle crossed it, so the particle is
    /// put back as far in front of the wall's new place (15 mm) and leaves at twice the wall's
    /// speed (its velocity relative to the wall reversed). Checked to fail: reflecting against
    /// the wall's new place alone, the particle's path (none) crosses nothing and it stays
    /// behind the wall.
    #[test]
    fn a_moving_plane_keeps_a_particle_on_its_side() {
        let piston = Motion::Translation {
            velocity: (1.0, 0.0),
        };
        let face = Segment::new(DVec2::new(0.0, 1.0), DVec2::ZERO);
        let mut w = Walls::with_motions(vec![face], &[piston]).unwrap();
        w.place(0.01);
        let p0 = DVec2::new(0.005, 0.5);
        let (mut x, mut v) = (p0, DVec2::ZERO);
        let b = reflector(1.0).reflect_moving(&w, (p0, 0.0), &mut x, &mut v);
        assert_eq!(b.count, 1);
        assert!((x - DVec2::new(0.015, 0.5)).length() < 1e-15, "{x:?}");
        assert!((v - DVec2::new(2.0, 0.0)).length() < 1e-15, "{v:?}");
        // A flap turning towards the particle: it ends on the fluid side of the flap.
        let flap = Motion::Flap {
            pivot: (0.0, 0.0),
            amplitude: -0.3,
            period: 4.0,
            ramp: 0.0,
        };
        let mut w = Walls::with_motions(vec![face], &[flap]).unwrap();
        w.place(0.5);
        let p0 = DVec2::new(0.1, 0.8);
        let (mut x, mut v) = (p0, DVec2::ZERO);
        reflector(1.0).reflect_moving(&w, (p0, 0.0), &mut x, &mut v);
        assert!(w.segments[0].side(x) > 0.0, "{x:?} behind the flap");
        assert!(v.x > 0.0, "{v:?}");
    }

    #[test]
    fn a_path_inside_is_left_alone() {
        let w = tank();
        let (mut x, mut v) = (DVec2::new(0.5, 0.5), DVec2::new(1.0, 0.0));
        let b = reflector(1.0).reflect(&w, DVec2::new(0.4, 0.5), &mut x, &mut v);
        assert_eq!(b, Bounces::default());
        assert_eq!(x, DVec2::new(0.5, 0.5));
    }
}
