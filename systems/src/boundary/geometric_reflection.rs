//! Geometric reflection (paper section 3.2, eq. 10): walls are line segments, and a fluid
//! particle whose path in a step crossed one is reflected back: the overshoot is mirrored
//! (scaled by the restitution coefficient CR), the normal velocity is reversed and scaled by CR,
//! the tangential velocity is kept. A path that then crosses another wall (a corner, the paper's
//! Fig. 3) is reflected again, until the particle is inside.
//!
//! Cost: a particle is tested against the walls only when it has travelled, since its last test,
//! as far as it then was from the nearest wall (its clearance): particles in the bulk are tested
//! once in hundreds of steps, and the result is the same as testing every particle every step.

use crate::boundary::walls::{Segment, Walls};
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
        sim.resources.insert(Walls::new(self.walls.clone())?);
        crate::boundary::walls::show_walls(sim, "walls", &self.walls);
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
    fn reflect(&mut self, walls: &Walls, p0: DVec2, x: &mut DVec2, v: &mut DVec2) -> Bounces {
        let cr = self.restitution;
        let mut from = p0;
        let mut last: Option<usize> = None;
        let mut out = Bounces::default();
        while out.count < MAX_BOUNCES {
            walls.near_box(from, *x, 0.0, &mut self.scratch);
            // The first wall the path meets.
            let hit = self
                .scratch
                .iter()
                .filter(|&&k| Some(k) != last)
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
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let Some(starts) = res.remove::<PathStarts>() else {
            return Ok(());
        };
        let walls = res.remove::<Walls>().expect("the plugin inserts the walls");
        let n = starts.0.len();
        if self.clearance.len() != n {
            // First step, or particles were added: test everyone now.
            self.clearance = vec![0.0; n];
        }
        let (mut reflected, mut gave_up) = (0u64, 0u64);
        let q = world.query_mut::<(&mut Position, &mut Velocity, &Fluid)>();
        for (i, (x, v, _)) in q.into_iter().enumerate() {
            let p0 = starts.0[i];
            self.clearance[i] -= (x.0 - p0).length();
            if self.clearance[i] > 0.0 {
                continue;
            }
            let b = self.reflect(&walls, p0, &mut x.0, &mut v.0);
            reflected += (b.count > 0) as u64;
            gave_up += b.gave_up as u64;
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

    #[test]
    fn a_path_inside_is_left_alone() {
        let w = tank();
        let (mut x, mut v) = (DVec2::new(0.5, 0.5), DVec2::new(1.0, 0.0));
        let b = reflector(1.0).reflect(&w, DVec2::new(0.4, 0.5), &mut x, &mut v);
        assert_eq!(b, Bounces::default());
        assert_eq!(x, DVec2::new(0.5, 0.5));
    }
}
