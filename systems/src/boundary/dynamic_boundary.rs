//! Dynamic boundary particles (paper section 3.3; SPHysics/DualSPHysics "DBC"): wall particles
//! that evolve their density by the continuity equation and their pressure by the equation of
//! state, like fluid, but whose position is fixed. A fluid particle that approaches them raises
//! their density, and their pressure pushes it back through the ordinary momentum equation.
//!
//! `density`: by continuity (DBC, the paper's), or from the fluid at each particle's ghost node
//! (mDBC, [`crate::boundary::ghost_node_density`]).
//!
//! Layout: `layers` staggered rows along each wall segment, row j at (j + 1) dx/2 outside the
//! wall line and shifted by dx/2 along it from row j - 1, so that the fluid lattice (first row at
//! dx/2 inside) continues into the wall and the wall surface lies on the segment. The chords of
//! a curve (joined at small turns) are laid as one line by arc length ([`crate::boundary::chains`]).

use crate::boundary::chains::{continues, smooth_chains, Chain};
use crate::boundary::ghost_node_density::{GhostNode, GhostNodeDensity};
use crate::boundary::motion::{Motion, Motions, PrescribedMotion};
use crate::boundary::walls::Segment;
use crate::fluid::FluidPlugin;
use crate::neighbours::NeighbourPlugin;
use serde::{Deserialize, Serialize};
use sph_engine::cell_grid::Periodicity;
use sph_engine::prelude::*;

/// How dynamic boundary particles get their density.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryDensityModel {
    /// The continuity equation, as the fluid (DBC: SPHysics, the paper).
    #[default]
    Continuity,
    /// From the fluid at the particle's ghost node across the wall line (mDBC, English et
    /// al. 2022; DualSPHysics 5).
    GhostNode,
}

/// Present once the boundary-density system is installed: a second plugin (walls with another
/// motion) must not integrate the densities twice.
struct BoundaryDensityInstalled;

/// Present once the ghost-node density system is installed.
struct GhostNodeDensityInstalled;

pub struct DynamicBoundaryPlugin {
    /// Wall segments, fluid on their left; consecutive segments that share an end are joined
    /// with corner particles.
    pub walls: Vec<Segment>,
    /// Particle spacing, m.
    pub dx: f64,
    /// Rows of boundary particles (2 is the staggered arrangement of SPHysics).
    pub layers: usize,
    /// Reference density, kg/m^3 (initial density; the density never falls below it, as in
    /// DualSPHysics, so that walls cannot pull fluid).
    pub rho0: f64,
    /// How these walls move (a piston, a flap); `Motion::Fixed` for walls at rest. A scene with
    /// walls of several motions adds one plugin per motion.
    pub motion: Motion,
    pub density: BoundaryDensityModel,
}

impl DynamicBoundaryPlugin {
    /// The positions of the boundary particles.
    pub fn positions(&self) -> Vec<DVec2> {
        self.layout().into_iter().map(|(x, _)| x).collect()
    }

    /// (position, ghost node) of every boundary particle: the ghost node is the particle's
    /// mirror image across its wall line, or through the corner point for a corner particle.
    /// Continuity walls take SPHysics' staggered rows; ghost-node walls continue the fluid's
    /// lattice through the wall (rows at (j + 1/2) dx, corners filled), so that the fluid's
    /// pressure continued into them is summed as it would be in fluid.
    pub fn layout(&self) -> Vec<(DVec2, DVec2)> {
        self.layout_in(Periodicity::none())
    }

    /// [`DynamicBoundaryPlugin::layout`] in a periodic domain: a repeat across a seam (the
    /// minimum image within 1e-6 dx of an earlier particle: the last particle of a row that
    /// spans the period, on its first) is dropped too.
    pub fn layout_in(&self, periodicity: Periodicity) -> Vec<(DVec2, DVec2)> {
        let lattice = self.density == BoundaryDensityModel::GhostNode;
        let mut out = Vec::new();
        let n_seg = self.walls.len();
        let tol = 1e-9 * self.dx;
        // Segments that continue each other at small turns (a curve's chords) are laid as one
        // line by arc length, so that short chords do not each round to one spacing.
        for run in smooth_chains(&self.walls, tol) {
            let k = run.start % n_seg;
            let closed = run.len() == n_seg && continues(&self.walls, k, tol);
            let chain = Chain::new(&self.walls, run);
            let s = chain.first();
            let n = (chain.length() / self.dx).round().max(1.0) as usize;
            let step = chain.length() / n as f64;
            let prev = (k + n_seg - 1) % n_seg;
            let joined = n_seg > 1 && (self.walls[prev].b - s.a).length() < tol;
            // Corner particles fill the quadrant outside a corner the walls turn left at (the
            // fluid's side is the inside, as in a tank's corner); where they turn right (the
            // top of a step) both walls' rows already cover the solid there. A closed curve
            // has no corner.
            let before = self.walls[prev].b - self.walls[prev].a;
            let turns_left = before.perp_dot(s.b - s.a) > 1e-9 * before.length() * s.length();
            let joined_before = joined && turns_left && !closed;
            let o2 = -self.walls[prev].normal();
            let depth = |j: usize| {
                if lattice {
                    (j as f64 + 0.5) * self.dx
                } else {
                    (j + 1) as f64 * 0.5 * self.dx
                }
            };
            for j in 0..self.layers {
                let off = depth(j);
                // Staggered: even rows sit between the lattice points, odd rows on them.
                let (shift, count) = if lattice || j % 2 == 0 {
                    (0.5, n)
                } else {
                    (0.0, n + 1)
                };
                for i in 0..count {
                    let (seg, d) = chain.at((i as f64 + shift) * step);
                    let outward = -seg.normal();
                    let along = (seg.b - seg.a) / seg.length();
                    let x = seg.a + along * d + outward * off;
                    out.push((x, x - outward * (2.0 * off)));
                }
                let outward = -s.normal();
                if joined_before && lattice {
                    // The corner's block, row j against every row of the wall before.
                    for m in 0..self.layers {
                        let x = s.a + outward * off + o2 * depth(m);
                        out.push((x, 2.0 * s.a - x));
                    }
                } else if joined_before {
                    let x = s.a + (outward + o2) * off;
                    out.push((x, 2.0 * s.a - x));
                }
            }
        }
        without_repeats(out, 1e-6 * self.dx, periodicity)
    }

    fn validate(&self) -> SimResult<()> {
        if !(self.dx > 0.0 && self.dx.is_finite()) {
            return Err(SimError::config(
                "dx",
                format!("must be positive, got {}", self.dx),
            ));
        }
        if self.layers == 0 || self.layers > 8 {
            return Err(SimError::config(
                "layers",
                format!("dynamic boundaries need 1 to 8 layers, got {}", self.layers),
            ));
        }
        if !(self.rho0 > 0.0 && self.rho0.is_finite()) {
            return Err(SimError::config(
                "rho0",
                format!("must be positive, got {}", self.rho0),
            ));
        }
        self.motion
            .validate()
            .map_err(|(field, why)| SimError::config(format!("motion.{field}"), why))
    }
}

/// `points` without those within `tol` of an earlier one, by the minimum image (where two
/// walls' rows meet, at the far side of a step, they can place particles on the same spots; a
/// row spanning a periodic domain ends on its own first particle), in their order.
fn without_repeats(
    points: Vec<(DVec2, DVec2)>,
    tol: f64,
    periodicity: Periodicity,
) -> Vec<(DVec2, DVec2)> {
    use std::collections::HashMap;
    let cell = |x: DVec2| ((x.x / tol).floor() as i64, (x.y / tol).floor() as i64);
    let mut seen: HashMap<(i64, i64), Vec<DVec2>> = HashMap::new();
    let mut out = Vec::with_capacity(points.len());
    for (x, ghost) in points {
        let w = periodicity.wrap(x);
        // The cells around the wrapped point, and around its images just across a seam.
        let mut repeat = false;
        for ox in [-tol, 0.0, tol] {
            for oy in [-tol, 0.0, tol] {
                let (cx, cy) = cell(periodicity.wrap(w + DVec2::new(ox, oy)));
                repeat |= (cx - 1..=cx + 1).any(|i| {
                    (cy - 1..=cy + 1).any(|j| {
                        seen.get(&(i, j)).is_some_and(|v| {
                            v.iter().any(|y| periodicity.delta(*y, w).length() < tol)
                        })
                    })
                });
            }
        }
        if !repeat {
            seen.entry(cell(w)).or_default().push(w);
            out.push((x, ghost));
        }
    }
    out
}

impl Plugin for DynamicBoundaryPlugin {
    fn name(&self) -> &str {
        "dynamic_boundary"
    }
    fn requires(&self) -> Vec<Requirement> {
        // The particles' density rates come from the fluid's continuity equation; ghost nodes
        // are fitted from the fluid around them.
        let mut needs = vec![Requirement::Plugin(FluidPlugin::NAME)];
        if self.density == BoundaryDensityModel::GhostNode {
            needs.push(Requirement::Plugin(NeighbourPlugin::NAME));
        }
        needs
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        self.validate()?;
        crate::boundary::walls::Walls::new(self.walls.clone())?;
        let mass = self.rho0 * self.dx * self.dx;
        let particle = |x| {
            (
                DynamicBoundary,
                Position(x),
                Velocity(DVec2::ZERO),
                Mass(mass),
                Density(self.rho0),
                DensityRate(0.0),
                Pressure(0.0),
            )
        };
        let periodicity = sim
            .resources
            .get::<Periodicity>()
            .copied()
            .unwrap_or_default();
        let layout = self.layout_in(periodicity);
        let motion = (!self.motion.is_fixed()).then(|| Motions::add(sim, self.motion));
        // The wall lines the rows stand for, in the log, moving with them.
        for line in crate::boundary::walls::show_walls(sim, "walls", &self.walls) {
            if let Some(motion) = motion {
                crate::boundary::motion::MovingOutline::add(sim, line, motion)?;
            }
        }
        let ghost_nodes = self.density == BoundaryDensityModel::GhostNode;
        // One bundle per particle (hecs spawns flat tuples); the motion and the ghost node
        // added where the plugin has them.
        let mut entities = Vec::with_capacity(layout.len());
        for &(x, _) in &layout {
            entities.push(sim.world.spawn(particle(x)));
        }
        for (&e, &(x, ghost)) in entities.iter().zip(&layout) {
            if let Some(motion) = motion {
                let moving = PrescribedMotion { rest: x, motion };
                sim.world.insert_one(e, moving).expect("just spawned");
            }
            if ghost_nodes {
                sim.world
                    .insert_one(e, GhostNode(ghost))
                    .expect("just spawned");
            }
        }
        if ghost_nodes && sim.resources.get::<GhostNodeDensityInstalled>().is_none() {
            sim.resources.insert(GhostNodeDensityInstalled);
            sim.registry_mut().register::<GhostNode>();
            sim.add_system(Stage::BoundaryPre, GhostNodeDensity::new(self.rho0));
        }
        if sim.resources.get::<BoundaryDensityInstalled>().is_none() {
            sim.resources.insert(BoundaryDensityInstalled);
            sim.add_system(
                Stage::Integrate,
                BoundaryDensity {
                    rho0: self.rho0,
                    start: Vec::new(),
                },
            );
        }
        Ok(())
    }
}

/// Advances the density of dynamic boundary particles with the step of the fluid's
/// integrator: once per step (one pass), or as the symplectic scheme (half step, then full
/// step from the start).
struct BoundaryDensity {
    rho0: f64,
    /// Densities at the step start (query order), for two-pass integrators.
    start: Vec<f64>,
}

impl System for BoundaryDensity {
    fn name(&self) -> &str {
        "dynamic_boundary_density"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let dt = res.expect::<Clock>().dt;
        let pass = res.get::<Substep>().map_or((0, 1), |s| (s.index, s.count));
        let rho0 = self.rho0;
        // (Walls whose density comes from their ghost nodes are not integrated.)
        let q = world
            .query_mut::<(&mut Density, &DensityRate, &DynamicBoundary)>()
            .without::<&GhostNode>();
        match pass {
            (_, 1) => {
                for (rho, d, _) in q {
                    rho.0 = (rho.0 + dt * d.0).max(rho0);
                }
            }
            (0, _) => {
                self.start.clear();
                for (rho, d, _) in q {
                    self.start.push(rho.0);
                    rho.0 = (rho.0 + 0.5 * dt * d.0).max(rho0);
                }
            }
            _ => {
                for ((rho, d, _), s) in q.into_iter().zip(&self.start) {
                    rho.0 = (s + dt * d.0).max(rho0);
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open_tank(dx: f64, layers: usize) -> DynamicBoundaryPlugin {
        let (w, h) = (1.0, 1.0);
        let c = [
            DVec2::new(0.0, h),
            DVec2::ZERO,
            DVec2::new(w, 0.0),
            DVec2::new(w, h),
        ];
        DynamicBoundaryPlugin {
            walls: (0..3).map(|i| Segment::new(c[i], c[i + 1])).collect(),
            dx,
            layers,
            rho0: 1000.0,
            motion: Motion::Fixed,
            density: BoundaryDensityModel::Continuity,
        }
    }

    #[test]
    fn layers_lie_outside_at_half_spacings_and_do_not_overlap() {
        let p = open_tank(0.1, 2);
        let x = p.positions();
        // Row 0: 10 per wall; row 1: 11 per wall; 2 corners x 2 rows.
        assert_eq!(x.len(), 3 * (10 + 11) + 2 * 2);
        for (i, a) in x.iter().enumerate() {
            let e = 1e-12;
            assert!(
                a.x <= -0.05 + e || a.x >= 1.05 - e || a.y <= -0.05 + e,
                "inside the tank: {a:?}"
            );
            for b in &x[i + 1..] {
                assert!((*a - *b).length() > 0.3 * 0.1, "{a:?} and {b:?} overlap");
            }
        }
    }

    /// A floor with a block on it (concave corners at its foot, convex ones at its top): no two
    /// boundary particles on the same spot, with either layout, and the ghost-node lattice
    /// spaced at least dx everywhere. Checked to fail: without the left-turn rule and the
    /// removal of repeats, particles coincide at the convex corners ((1.05, 0.45) twice with
    /// the continuity walls).
    #[test]
    fn a_step_gets_no_particles_twice() {
        let dx = 0.1;
        let pts = [
            (0.0, 1.0),
            (0.0, 0.0),
            (1.0, 0.0),
            (1.0, 0.5),
            (1.5, 0.5),
            (1.5, 0.0),
        ]
        .map(|(x, y)| DVec2::new(x, y));
        let mut walls: Vec<Segment> = pts.windows(2).map(|w| Segment::new(w[0], w[1])).collect();
        walls.push(Segment::new(pts[5], DVec2::new(2.5, 0.0)));
        for (density, layers, min) in [
            (BoundaryDensityModel::Continuity, 2, 0.3 * dx),
            (BoundaryDensityModel::GhostNode, 3, 0.999 * dx),
        ] {
            let p = DynamicBoundaryPlugin {
                walls: walls.clone(),
                dx,
                layers,
                rho0: 1000.0,
                motion: Motion::Fixed,
                density,
            };
            let x = p.positions();
            for (i, a) in x.iter().enumerate() {
                for b in &x[i + 1..] {
                    assert!(
                        (*a - *b).length() > min,
                        "{density:?}: {a:?} and {b:?} closer than {min}"
                    );
                }
            }
        }
    }

    /// A half-cylinder bump of 16 chords, each 1.4 dx long, on a floor (the sloped tank's at
    /// dx = 1.4 cm): every point of the wall line has a boundary particle within 0.75 dx (the
    /// lattice's farthest, between two particles of the first row at dx/2 outside, is
    /// sqrt(2)/2 dx) and no two particles are closer than 0.3 dx. Checked to fail with each
    /// chord rounded to its own spacing: one particle per chord, a point 0.86 dx from the
    /// nearest, where mDBC walls let the fluid through.
    #[test]
    fn a_curve_of_long_chords_is_laid_at_the_spacing() {
        let (r, dx) = (0.1, 0.014);
        let mut pts = vec![DVec2::new(-0.3, 0.0), DVec2::new(0.0, 0.0)];
        for i in 1..16 {
            let a = std::f64::consts::PI * (1.0 - i as f64 / 16.0);
            pts.push(DVec2::new(r + r * a.cos(), r * a.sin()));
        }
        pts.extend([DVec2::new(2.0 * r, 0.0), DVec2::new(0.5, 0.0)]);
        let walls: Vec<Segment> = pts.windows(2).map(|w| Segment::new(w[0], w[1])).collect();
        for density in [
            BoundaryDensityModel::Continuity,
            BoundaryDensityModel::GhostNode,
        ] {
            let p = DynamicBoundaryPlugin {
                walls: walls.clone(),
                dx,
                layers: 2,
                rho0: 1000.0,
                motion: Motion::Fixed,
                density,
            };
            let x = p.positions();
            for s in &walls[1..17] {
                for m in 0..=20 {
                    let w = s.a + (s.b - s.a) * (m as f64 / 20.0);
                    let near = x.iter().map(|y| y.distance(w)).fold(f64::MAX, f64::min);
                    assert!(
                        near < 0.75 * dx,
                        "{density:?}: {w:?} is {:.2} dx from the nearest",
                        near / dx
                    );
                }
            }
            for (i, a) in x.iter().enumerate() {
                for b in &x[i + 1..] {
                    assert!(
                        a.distance(*b) > 0.3 * dx,
                        "{density:?}: {a:?} and {b:?} overlap"
                    );
                }
            }
        }
    }
}
