//! Virtual particles of type I: fixed particles on the contour that carry imposed values
//! (a Dirichlet temperature, a wall velocity) and act as neighbours of the interior particles.

use crate::boundary::motion::{Motion, Motions, MovingOutline, PrescribedMotion};
use sph_engine::cell_grid::Periodicity;
use sph_engine::prelude::*;

/// One straight piece of contour.
#[derive(Clone, Debug)]
pub struct ContourSegment {
    pub a: DVec2,
    pub b: DVec2,
    /// Imposed temperature, degrees C.
    pub temperature: Option<f64>,
    /// Imposed velocity (a moving lid), m/s.
    pub velocity: Option<DVec2>,
}

/// Spawns virtual type I particles along segments, `spacing` apart, ends included. A point shared
/// by two segments (a corner) is spawned once, with the values of the segment listed first.
pub struct VirtualTypeIPlugin {
    pub segments: Vec<ContourSegment>,
    pub spacing: f64,
    /// Volume m/rho each particle stands for, m^2.
    pub volume: f64,
    pub density: f64,
    /// How the contour moves (a flap, a piston; `Motion::Fixed` at rest): its particles follow
    /// the motion from where they are spawned and carry its velocity (which the viscous term
    /// sees, so a moving contour drags the fluid). A scene with contours of several motions
    /// adds one plugin per motion.
    pub motion: Motion,
}

impl VirtualTypeIPlugin {
    /// The particle positions and the segment each comes from.
    pub fn points(&self) -> Vec<(DVec2, usize)> {
        self.points_in(Periodicity::none())
    }

    /// [`VirtualTypeIPlugin::points`] in a periodic domain: a point on an earlier one by the
    /// minimum image (the end of a contour that spans the period, on its start) is left out.
    pub fn points_in(&self, periodicity: Periodicity) -> Vec<(DVec2, usize)> {
        let mut out: Vec<(DVec2, usize)> = Vec::new();
        let tol = 1e-9 * self.spacing;
        for (s, seg) in self.segments.iter().enumerate() {
            let len = (seg.b - seg.a).length();
            let n = (len / self.spacing).round().max(1.0) as usize;
            for k in 0..=n {
                let p = seg.a + (seg.b - seg.a) * (k as f64 / n as f64);
                if !out
                    .iter()
                    .any(|(q, _)| periodicity.delta(*q, p).length() < tol)
                {
                    out.push((p, s));
                }
            }
        }
        out
    }
}

impl Plugin for VirtualTypeIPlugin {
    fn name(&self) -> &str {
        "virtual_type_i"
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        if !(self.spacing > 0.0) {
            return Err(SimError::config(
                "spacing",
                "virtual type I spacing must be positive",
            ));
        }
        self.motion
            .validate()
            .map_err(|(field, why)| SimError::config(format!("motion.{field}"), why))?;
        let lines: Vec<_> = self
            .segments
            .iter()
            .map(|s| crate::boundary::walls::Segment::new(s.a, s.b))
            .collect();
        let motion = (!self.motion.is_fixed()).then(|| Motions::add(sim, self.motion));
        for line in crate::boundary::walls::show_walls(sim, "walls", &lines) {
            if let Some(motion) = motion {
                MovingOutline::add(sim, line, motion)?;
            }
        }
        let mass = Mass(self.volume * self.density);
        let periodicity = sim
            .resources
            .get::<Periodicity>()
            .copied()
            .unwrap_or_default();
        for (p, s) in self.points_in(periodicity) {
            let seg = &self.segments[s];
            let mut b = hecs::EntityBuilder::new();
            b.add(VirtualTypeI)
                .add(Position(p))
                .add(mass)
                .add(Density(self.density));
            if let Some(t) = seg.temperature {
                b.add(Temperature(t));
            }
            if let Some(motion) = motion {
                // The motion sets the velocity (the lid's imposed one, if any, is replaced).
                b.add(PrescribedMotion { rest: p, motion })
                    .add(Velocity(self.motion.at(p, 0.0).1));
            } else if let Some(v) = seg.velocity {
                b.add(Velocity(v));
            }
            sim.world.spawn(b.build());
        }
        Ok(())
    }
}
