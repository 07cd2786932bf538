//! Prescribed rigid motion of boundary particles: a piston or a flap wavemaker, a tank carried at
//! a constant velocity, a lid or belt sliding along itself. The position of each moving particle
//! is a function of time and of where it rests (`PrescribedMotion::rest`), evaluated exactly at
//! every step, so nothing drifts and a run restored from a logged frame places the walls where the
//! original run had them.
//!
//! The velocity given to the particles is the motion's time derivative: the fluid sees it through
//! the continuity equation and the artificial viscosity, as it sees any neighbour's velocity.

use serde::{Deserialize, Serialize};
use sph_engine::log::WallOutline;
use sph_engine::prelude::*;
use std::f64::consts::PI;

/// A rigid motion, as a function of time from t = 0. `ramp` (s, 0 for none) multiplies an
/// oscillation by 0.5 (1 - cos(pi t / ramp)) until t = ramp, so that a wavemaker starts from
/// rest instead of with a jump of its velocity.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Motion {
    /// At rest.
    #[default]
    Fixed,
    /// x(t) = x0 + velocity t.
    Translation { velocity: (f64, f64) },
    /// In place, moving along itself at `velocity`: a belt, a lid dragging the fluid (the
    /// particles keep their positions and carry the velocity; give it along the wall).
    Slide { velocity: (f64, f64) },
    /// A piston: x(t) = x0 + direction s(t), s(t) = amplitude sin(2 pi t / period) (the stroke is
    /// twice the amplitude); `direction` is normalised.
    Piston {
        direction: (f64, f64),
        amplitude: f64,
        period: f64,
        #[serde(default)]
        ramp: f64,
    },
    /// A flap hinged at `pivot`: rotated counter-clockwise by theta(t) = amplitude
    /// sin(2 pi t / period) radians.
    Flap {
        pivot: (f64, f64),
        amplitude: f64,
        period: f64,
        #[serde(default)]
        ramp: f64,
    },
}

fn v2(p: (f64, f64)) -> DVec2 {
    DVec2::new(p.0, p.1)
}

/// amplitude sin(omega t) under the start ramp, and its first and second time derivatives.
fn oscillation3(amplitude: f64, period: f64, ramp: f64, t: f64) -> (f64, f64, f64) {
    let omega = 2.0 * PI / period;
    let (s, c) = (omega * t).sin_cos();
    let (r, dr, ddr) = if ramp > 0.0 && t < ramp {
        let k = PI / ramp;
        let (rs, rc) = (k * t).sin_cos();
        (0.5 * (1.0 - rc), 0.5 * k * rs, 0.5 * k * k * rc)
    } else {
        (1.0, 0.0, 0.0)
    };
    (
        amplitude * r * s,
        amplitude * (dr * s + r * omega * c),
        amplitude * (ddr * s + 2.0 * dr * omega * c - r * omega * omega * s),
    )
}

/// amplitude sin(omega t) under the start ramp, and its time derivative.
fn oscillation(amplitude: f64, period: f64, ramp: f64, t: f64) -> (f64, f64) {
    let (s, ds, _) = oscillation3(amplitude, period, ramp, t);
    (s, ds)
}

impl Motion {
    /// Where a point resting at `rest` is at time t, and its velocity.
    pub fn at(&self, rest: DVec2, t: f64) -> (DVec2, DVec2) {
        match *self {
            Motion::Fixed => (rest, DVec2::ZERO),
            Motion::Translation { velocity } => (rest + v2(velocity) * t, v2(velocity)),
            Motion::Slide { velocity } => (rest, v2(velocity)),
            Motion::Piston {
                direction,
                amplitude,
                period,
                ramp,
            } => {
                let n = v2(direction).normalize();
                let (s, ds) = oscillation(amplitude, period, ramp, t);
                (rest + n * s, n * ds)
            }
            Motion::Flap {
                pivot,
                amplitude,
                period,
                ramp,
            } => {
                let p = v2(pivot);
                let (theta, omega) = oscillation(amplitude, period, ramp, t);
                let arm = DVec2::from_angle(theta).rotate(rest - p);
                // v = omega x arm (counter-clockwise rotation in the plane).
                (p + arm, omega * arm.perp())
            }
        }
    }

    /// The acceleration at time t of the point resting at `rest` (what the fluid's pressure
    /// gradient next to the wall must supply besides gravity).
    pub fn acceleration(&self, rest: DVec2, t: f64) -> DVec2 {
        match *self {
            Motion::Fixed | Motion::Translation { .. } | Motion::Slide { .. } => DVec2::ZERO,
            Motion::Piston {
                direction,
                amplitude,
                period,
                ramp,
            } => v2(direction).normalize() * oscillation3(amplitude, period, ramp, t).2,
            Motion::Flap {
                pivot,
                amplitude,
                period,
                ramp,
            } => {
                let p = v2(pivot);
                let (theta, omega, alpha) = oscillation3(amplitude, period, ramp, t);
                let arm = DVec2::from_angle(theta).rotate(rest - p);
                // Tangential alpha x arm and centripetal -omega^2 arm.
                alpha * arm.perp() - omega * omega * arm
            }
        }
    }

    /// Where a point at `x` at time t rests: the inverse of [`Motion::at`]'s placement (a
    /// point of the moving frame, for what happens relative to a moving wall).
    pub fn to_rest(&self, x: DVec2, t: f64) -> DVec2 {
        match *self {
            Motion::Fixed | Motion::Slide { .. } => x,
            Motion::Translation { velocity } => x - v2(velocity) * t,
            Motion::Piston {
                direction,
                amplitude,
                period,
                ramp,
            } => x - v2(direction).normalize() * oscillation(amplitude, period, ramp, t).0,
            Motion::Flap {
                pivot,
                amplitude,
                period,
                ramp,
            } => {
                let p = v2(pivot);
                let theta = oscillation(amplitude, period, ramp, t).0;
                p + DVec2::from_angle(-theta).rotate(x - p)
            }
        }
    }

    pub fn is_fixed(&self) -> bool {
        matches!(self, Motion::Fixed)
    }

    /// Check the parameters; the error names the field (relative to the motion).
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let finite2 = |p: (f64, f64)| p.0.is_finite() && p.1.is_finite();
        let oscillating = |amplitude: f64, period: f64, ramp: f64| {
            if !amplitude.is_finite() {
                return Err(("amplitude", format!("must be finite, got {amplitude}")));
            }
            if !(period > 0.0 && period.is_finite()) {
                return Err(("period", format!("must be positive, got {period}")));
            }
            if !(ramp >= 0.0 && ramp.is_finite()) {
                return Err(("ramp", format!("must be zero or positive, got {ramp}")));
            }
            Ok(())
        };
        match *self {
            Motion::Fixed => Ok(()),
            Motion::Translation { velocity } | Motion::Slide { velocity } => {
                if finite2(velocity) {
                    Ok(())
                } else {
                    Err(("velocity", format!("must be finite, got {velocity:?}")))
                }
            }
            Motion::Piston {
                direction,
                amplitude,
                period,
                ramp,
            } => {
                let d = v2(direction);
                if !(finite2(direction) && d.length() > 0.0) {
                    return Err((
                        "direction",
                        format!("must be a non-zero vector, got {direction:?}"),
                    ));
                }
                oscillating(amplitude, period, ramp)
            }
            Motion::Flap {
                pivot,
                amplitude,
                period,
                ramp,
            } => {
                if !finite2(pivot) {
                    return Err(("pivot", format!("must be finite, got {pivot:?}")));
                }
                oscillating(amplitude, period, ramp)
            }
        }
    }
}

/// A particle that follows `Motions[motion]` from its rest position. Logged, so that a restored
/// run knows where each wall particle rests.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrescribedMotion {
    pub rest: DVec2,
    pub motion: u32,
}

impl Logged for PrescribedMotion {
    const NAME: &'static str = "prescribed_motion";
    const FIELDS: &'static [&'static str] = &[
        "prescribed_motion.rest.x",
        "prescribed_motion.rest.y",
        "prescribed_motion.motion",
    ];
    fn write(&self, out: &mut Vec<f64>) {
        out.extend([self.rest.x, self.rest.y, self.motion as f64]);
    }
    fn read(v: &[f64]) -> Self {
        PrescribedMotion {
            rest: DVec2::new(v[0], v[1]),
            motion: v[2] as u32,
        }
    }
}

/// The scene's motions, indexed by [`PrescribedMotion::motion`].
#[derive(Clone, Debug, Default)]
pub struct Motions(pub Vec<Motion>);

impl Motions {
    /// Whether any of the motions is a slide (a wall that moves along itself in place).
    pub fn slides(&self) -> bool {
        self.0.iter().any(|m| matches!(m, Motion::Slide { .. }))
    }

    /// Add `motion` to the scene's list (installing the system that applies the motions when
    /// the first one comes) and return its index.
    pub fn add(sim: &mut Simulation, motion: Motion) -> u32 {
        if sim.resources.get::<Motions>().is_none() {
            sim.resources.insert(Motions::default());
            sim.registry_mut().register::<PrescribedMotion>();
            sim.add_system(Stage::Integrate, MoveBoundaries);
        }
        let list = &mut sim.resources.expect_mut::<Motions>().0;
        list.push(motion);
        (list.len() - 1) as u32
    }
}

/// A wall line of the scene's [`WallOutline`] that moves with `Motions[motion]`, its vertices
/// resting at `rest`, so that the log shows the wall where its particles are.
#[derive(Clone, Debug)]
struct MovingLine {
    line: usize,
    rest: Vec<DVec2>,
    motion: u32,
}

/// The moving lines of the outline (a resource, with the system that moves them).
#[derive(Clone, Debug, Default)]
pub struct MovingOutline(Vec<MovingLine>);

impl MovingOutline {
    /// Make line `line` of the scene's [`WallOutline`] follow motion `motion` (an index from
    /// [`Motions::add`]) from where it is now. A sliding wall stays in place, so it is logged once.
    pub fn add(sim: &mut Simulation, line: usize, motion: u32) -> SimResult<()> {
        let rest = sim
            .resources
            .get::<WallOutline>()
            .and_then(|o| o.lines().get(line))
            .map(|l| l.points_2d())
            .ok_or_else(|| {
                SimError::config(
                    "walls",
                    format!("no wall line {line} in the scene's outline to move"),
                )
            })?;
        if sim.resources.get::<MovingOutline>().is_none() {
            sim.resources.insert(MovingOutline::default());
            sim.add_system(Stage::Diagnostics, MoveOutline);
        }
        let list = &mut sim.resources.expect_mut::<MovingOutline>().0;
        list.push(MovingLine { line, rest, motion });
        Ok(())
    }
}

/// Puts the moving wall lines where their motions have them at the clock's time (after the
/// step, where the logged frame has the particles).
pub struct MoveOutline;

impl System for MoveOutline {
    fn name(&self) -> &str {
        "move_outline"
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.run(world, res)
    }
    fn run(&mut self, _: &mut World, res: &mut Resources) -> SimResult<()> {
        let t = res.expect::<Clock>().time;
        let moved: Vec<(usize, Vec<DVec2>)> = {
            let motions = &res.expect::<Motions>().0;
            res.expect::<MovingOutline>()
                .0
                .iter()
                .map(|m| {
                    let motion = motions[m.motion as usize];
                    let pts = m.rest.iter().map(|&p| motion.at(p, t).0).collect();
                    (m.line, pts)
                })
                .collect()
        };
        let outline = res.expect_mut::<WallOutline>();
        for (line, pts) in moved {
            outline.set_points(line, &pts);
        }
        Ok(())
    }
    /// A function of the time alone: right whenever it runs.
    fn needs_scene_at(&self, _: &Clock) -> bool {
        false
    }
}

/// Places every moving particle where its motion has it at the end of the current integrator
/// pass: after pass i of n, at t + dt (i + 1) / n (Euler: t + dt; the symplectic scheme's first
/// pass ends at the half step), with the motion's velocity there.
pub struct MoveBoundaries;

impl System for MoveBoundaries {
    fn name(&self) -> &str {
        "move_boundaries"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        // The state at the start time (a restored run: the logged time).
        let t = res.expect::<Clock>().time;
        place(world, res, t)
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        place(world, res, pass_end_time(res))
    }
}

/// The time at the end of the current integrator pass: after pass i of n, t + dt (i + 1) / n
/// (where the moving walls are placed for the next pass).
pub fn pass_end_time(res: &Resources) -> f64 {
    let c = *res.expect::<Clock>();
    let (i, n) = res.get::<Substep>().map_or((0, 1), |s| (s.index, s.count));
    c.time + c.dt * (i + 1) as f64 / n as f64
}

fn place(world: &mut World, res: &Resources, t: f64) -> SimResult<()> {
    let motions = &res.expect::<Motions>().0;
    for (x, v, m) in world.query_mut::<(&mut Position, &mut Velocity, &PrescribedMotion)>() {
        let motion = motions.get(m.motion as usize).ok_or_else(|| {
            SimError::config(
                "prescribed_motion.motion",
                format!(
                    "motion {} of a particle, but the scene has {}",
                    m.motion,
                    motions.len()
                ),
            )
        })?;
        (x.0, v.0) = motion.at(m.rest, t);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The velocity is the derivative of the position and the acceleration that of the
    /// velocity: a central difference over 1e-6 s agrees to 1e-6 relative (its truncation
    /// error, (dt)^2 x''' / 6, is about 1e-11 here; rounding of x / dt about 1e-10).
    #[test]
    fn velocity_and_acceleration_are_the_derivatives_of_position() {
        let motions = [
            Motion::Translation {
                velocity: (0.3, -0.1),
            },
            Motion::Piston {
                direction: (2.0, 0.0),
                amplitude: 0.05,
                period: 1.3,
                ramp: 2.0,
            },
            Motion::Flap {
                pivot: (0.2, -0.5),
                amplitude: 0.2,
                period: 0.8,
                ramp: 1.0,
            },
        ];
        let rest = DVec2::new(0.25, 0.4);
        for m in motions {
            for t in [0.0, 0.3, 0.99, 1.7, 2.5] {
                let e = 1e-6;
                let (x1, _) = m.at(rest, t + e);
                let (x0, _) = m.at(rest, t - e);
                let fd = (x1 - x0) / (2.0 * e);
                let (_, v) = m.at(rest, t);
                assert!(
                    (fd - v).length() <= 1e-6 * v.length().max(1e-3),
                    "{m:?} at {t}: {v:?} against {fd:?}"
                );
                // And the acceleration the derivative of the velocity (the ramp's end, where
                // it jumps, is not among these times).
                let fd = (m.at(rest, t + e).1 - m.at(rest, t - e).1) / (2.0 * e);
                let a = m.acceleration(rest, t);
                assert!(
                    (fd - a).length() <= 1e-6 * a.length().max(1e-3),
                    "{m:?} at {t}: acceleration {a:?} against {fd:?}"
                );
            }
        }
    }

    /// A flap keeps every point's distance to the hinge; a piston moves along its direction
    /// only, and comes back to rest after a whole number of periods past the ramp.
    #[test]
    fn a_flap_rotates_about_its_hinge_and_a_piston_returns() {
        let flap = Motion::Flap {
            pivot: (1.0, 0.0),
            amplitude: 0.3,
            period: 2.0,
            ramp: 0.0,
        };
        let rest = DVec2::new(1.0, 0.7);
        let (x, _) = flap.at(rest, 0.5);
        assert!(((x - DVec2::new(1.0, 0.0)).length() - 0.7).abs() < 1e-12);
        // A quarter period: the full amplitude, counter-clockwise (the top moves to -x).
        assert!((x.x - (1.0 - 0.7 * 0.3f64.sin())).abs() < 1e-12, "{x:?}");
        let piston = Motion::Piston {
            direction: (0.0, 3.0),
            amplitude: 0.1,
            period: 0.5,
            ramp: 1.0,
        };
        let (x, _) = piston.at(rest, 1.125);
        assert_eq!(x.x, rest.x);
        assert!((x.y - rest.y - 0.1).abs() < 1e-12, "{x:?}");
        let (x, _) = piston.at(rest, 3.0);
        assert!((x - rest).length() < 1e-12, "{x:?}");
        // A sliding wall stays where it is and carries its velocity.
        let slide = Motion::Slide {
            velocity: (0.5, 0.0),
        };
        assert_eq!(slide.at(rest, 7.0), (rest, DVec2::new(0.5, 0.0)));
    }

    /// to_rest undoes at: a point placed and taken back is where it started (to rounding).
    #[test]
    fn to_rest_inverts_the_placement() {
        let motions = [
            Motion::Translation {
                velocity: (0.3, -0.1),
            },
            Motion::Piston {
                direction: (2.0, 1.0),
                amplitude: 0.05,
                period: 1.3,
                ramp: 2.0,
            },
            Motion::Flap {
                pivot: (0.2, -0.5),
                amplitude: 0.2,
                period: 0.8,
                ramp: 1.0,
            },
        ];
        let rest = DVec2::new(0.25, 0.4);
        for m in motions {
            for t in [0.0, 0.3, 1.7] {
                let back = m.to_rest(m.at(rest, t).0, t);
                assert!((back - rest).length() < 1e-14, "{m:?} at {t}: {back:?}");
            }
        }
    }

    #[test]
    fn bad_parameters_name_the_field() {
        let bad = Motion::Piston {
            direction: (0.0, 0.0),
            amplitude: 0.1,
            period: 1.0,
            ramp: 0.0,
        };
        assert_eq!(bad.validate().unwrap_err().0, "direction");
        let bad = Motion::Flap {
            pivot: (0.0, 0.0),
            amplitude: 0.1,
            period: 0.0,
            ramp: 0.0,
        };
        assert_eq!(bad.validate().unwrap_err().0, "period");
    }
}
