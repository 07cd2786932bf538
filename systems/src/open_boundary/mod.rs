//! Open boundaries: inlets and outlets as buffer zones of particles beyond a line, as
//! DualSPHysics' inlet/outlet (Tafuni et al. 2018) and PySPH's inlet/outlet do.
//!
//! An open boundary is a line a -> b with the fluid on its left (as walls), and a buffer of
//! `layers` rows of particles on its right, deep enough to fill the kernel's support of the fluid
//! next to the line. The buffer's particles take part in the fluid's sums as neighbours (they
//! carry a velocity, a density, a pressure and a mass) but are not integrated: their values are
//! imposed or taken from the fluid, and they move with their velocity.
//!
//! - **Inflow**: `layers` rows on lanes at (j + 1/2) step along the line (step = length /
//!   round(length / dx)), the rows dx apart from dx/2 behind it. Each particle moves with the
//!   prescribed velocity of its lane (a profile along the line, normal to it, ramped up from rest
//!   over `ramp` seconds); its pressure is the fluid's at its mirror image across the line (moving
//!   least squares: a zero normal gradient), its density that pressure's. A particle crossing the
//!   line becomes fluid; when a lane's rearmost particle has moved a spacing, a new one enters
//!   behind it, a spacing back, with a new id.
//! - **Outflow**: the buffer starts as the inlet's, its rows continuing the fluid's lattice
//!   beyond the line; a fluid particle crossing the line joins the buffer; its velocity is then the
//!   fluid's at its mirror image (a zero normal gradient) and its pressure the one prescribed
//!   (or, without one, the fluid's there too; a background pressure is added to the buffers'
//!   pressures as to the fluid's); it moves with that velocity and is removed once
//!   it is `layers` spacings beyond the line (or becomes fluid again if it comes back). An
//!   outlet may prescribe the velocity instead (a profile along the line, as an inlet's), its
//!   pressure then the fluid's; or both, as the state a non-reflecting outlet lets the flow
//!   settle to (see [`OpenKind::Outflow`]).
//!
//! A fluid particle pushed back across an inlet's line stays fluid among the buffer's particles
//! (whose pressure pushes it out again); one that reaches the buffer's far end is removed, and
//! counted (`open_<i>_lost`: a flow leaving through an inlet has no buffer to leave by).
//!
//! The particle set changes only at the start of a step, before the neighbour search (the
//! Structure stage), in the order of the particles' ids, so that a run gives the same log at
//! any thread count and at any number of processes; new ids come
//! from [`ParticleIds`], which the log records where it is not one past the largest id, so that a
//! run resumed from any frame creates the same particles with the same ids. Every stats step logs
//! each boundary's mass flux through its line, `open_<i>_mass_flux` (kg/s per unit depth, into
//! the fluid at an inlet, out of it at an outlet): the mass of the buffer's particles within a
//! spacing of the line times their normal speed, divided by the spacing.

mod buffers;

pub use buffers::{BufferMotion, BufferTransitions, BufferValues, OpenFlux};

use crate::boundary::walls::Segment;
use crate::fluid::integrate::StepStart;
use crate::fluid::FluidPlugin;
use crate::neighbours::NeighbourPlugin;
use serde::{Deserialize, Serialize};
use sph_engine::prelude::*;

/// The speed of an inflow along its line, normal to it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Profile {
    /// The same speed all along the line, m/s.
    Uniform(f64),
    /// A parabola, zero at both ends of the line and `peak` m/s at its middle (Poiseuille's).
    Parabolic(f64),
}

impl Profile {
    /// The speed at `s` along a line `length` long, m/s.
    pub fn speed(&self, s: f64, length: f64) -> f64 {
        match *self {
            Profile::Uniform(u) => u,
            Profile::Parabolic(peak) => 4.0 * peak * s * (length - s) / (length * length),
        }
    }
}

/// What an open boundary does.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OpenKind {
    /// A velocity inlet: the profile, reached after `ramp` s from rest (0: at once), as
    /// u (1 - cos(pi t / ramp)) / 2.
    Inflow { profile: Profile, ramp: f64 },
    /// An outlet at the given pressure, Pa (None: the fluid's, a zero normal gradient); or,
    /// with `velocity` alone, one that draws the fluid out at that profile (ramped as an inlet's
    /// over `ramp` s) with the fluid's pressure; with both, a non-reflecting outlet towards that
    /// state: the incoming characteristic w - p / (rho0 c0) is the reference's (w the outward
    /// speed), the outgoing one w + p / (rho0 c0) the fluid's, so that sound leaves the domain
    /// instead of reflecting back into it (a pressure outlet reflects every wave, a velocity
    /// outlet too: a channel between them rings).
    Outflow {
        #[serde(default)]
        pressure: Option<f64>,
        #[serde(default)]
        velocity: Option<Profile>,
        #[serde(default)]
        ramp: f64,
    },
}

/// One open boundary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OpenBoundary {
    /// The line, the fluid on its left.
    pub line: Segment,
    pub kind: OpenKind,
    /// Rows of the buffer (it reaches `layers` dx beyond the line).
    pub layers: usize,
}

impl OpenBoundary {
    /// The smooth start of an inflow: 0 at t = 0, 1 from t = ramp.
    pub fn ramp(ramp: f64, t: f64) -> f64 {
        if ramp > 0.0 && t < ramp {
            0.5 * (1.0 - (std::f64::consts::PI * t / ramp).cos())
        } else {
            1.0
        }
    }
}

/// The geometry of a boundary's line, for a spacing dx.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Line {
    a: DVec2,
    /// Unit tangent a -> b.
    t: DVec2,
    /// Unit normal towards the fluid.
    n: DVec2,
    length: f64,
    lanes: usize,
    /// Lane spacing along the line, m.
    step: f64,
    /// How far the buffer reaches beyond the line, m.
    reach: f64,
}

impl Line {
    fn new(b: &OpenBoundary, dx: f64) -> Self {
        let length = b.line.length();
        let lanes = ((length / dx).round() as usize).max(1);
        Line {
            a: b.line.a,
            t: (b.line.b - b.line.a) / length,
            n: b.line.normal(),
            length,
            lanes,
            step: length / lanes as f64,
            reach: b.layers as f64 * dx,
        }
    }

    /// How far beyond the line x is (negative on the fluid side), m.
    fn depth(&self, x: DVec2) -> f64 {
        -(x - self.a).dot(self.n)
    }

    /// Whether x lies beside the line (its projection within the line's ends).
    fn beside(&self, x: DVec2) -> bool {
        let s = (x - self.a).dot(self.t);
        (0.0..=self.length).contains(&s)
    }

    /// Lane j's distance along the line, m.
    fn lane_s(&self, j: usize) -> f64 {
        (j as f64 + 0.5) * self.step
    }

    /// Lane j's point at `depth` beyond the line.
    fn lane_point(&self, j: usize, depth: f64) -> DVec2 {
        self.a + self.t * self.lane_s(j) - self.n * depth
    }

    /// x's mirror image across the line.
    fn mirror(&self, x: DVec2) -> DVec2 {
        x + 2.0 * self.depth(x) * self.n
    }
}

/// A particle of inlet `boundary`'s buffer, on lane `lane`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Inflow {
    pub boundary: u32,
    pub lane: u32,
}

/// A particle of outlet `boundary`'s buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Outflow {
    pub boundary: u32,
}

impl Logged for Inflow {
    const NAME: &'static str = "inflow";
    const FIELDS: &'static [&'static str] = &["inflow.boundary", "inflow.lane"];
    fn write(&self, out: &mut Vec<f64>) {
        out.extend([self.boundary as f64, self.lane as f64]);
    }
    fn read(v: &[f64]) -> Self {
        Inflow {
            boundary: v[0] as u32,
            lane: v[1] as u32,
        }
    }
}

impl Logged for Outflow {
    const NAME: &'static str = "outflow";
    const FIELDS: &'static [&'static str] = &["outflow.boundary"];
    fn write(&self, out: &mut Vec<f64>) {
        out.push(self.boundary as f64);
    }
    fn read(v: &[f64]) -> Self {
        Outflow {
            boundary: v[0] as u32,
        }
    }
}

/// Which particles of the frame carry the fluid's values for the walls' fits: the fluid and the
/// open boundaries' buffers (a wall ghost whose image falls in a buffer, beside an inlet, fits
/// its values there instead of extrapolating the fluid from one side). Without open boundaries,
/// the fluid alone.
pub fn fluid_values(frame: &ParticleFrame, world: &World) -> Vec<bool> {
    let mut m = frame.mask::<Fluid>(world);
    for extra in [frame.mask::<Inflow>(world), frame.mask::<Outflow>(world)] {
        for (a, b) in m.iter_mut().zip(extra) {
            *a |= b;
        }
    }
    m
}

/// The stats key of boundary i's mass flux.
pub fn flux_key(i: usize) -> String {
    format!("open_{i}_mass_flux")
}

/// The stats key of the fluid particles removed at inlet i (pushed back through its buffer).
pub fn lost_key(i: usize) -> String {
    format!("open_{i}_lost")
}

/// Builds the open boundaries: the inlets' buffers and the four systems. Add it after the fluid
/// plugin (its integrator decides whether buffer particles carry the two-pass step state).
pub struct OpenBoundaryPlugin {
    pub boundaries: Vec<OpenBoundary>,
    /// The fluid's spacing, m.
    pub dx: f64,
    /// The stats step.
    pub every: u64,
}

impl OpenBoundaryPlugin {
    fn validate(&self) -> SimResult<()> {
        for (i, b) in self.boundaries.iter().enumerate() {
            b.check(self.dx)
                .map_err(|(f, m)| SimError::config(format!("open[{i}].{f}"), m))?;
        }
        Ok(())
    }
}

impl OpenBoundary {
    /// Checks the boundary for a spacing dx: the field at fault (`layers`, `ramp`, ...) and why.
    pub fn check(&self, dx: f64) -> Result<(), (&'static str, String)> {
        if !(self.line.length() >= dx) {
            return Err((
                "to",
                format!("the line must be at least a spacing ({dx} m) long"),
            ));
        }
        if self.layers == 0 {
            return Err(("layers", "must be at least 1".into()));
        }
        let flow = |what: &'static str, profile: Profile, ramp: f64| {
            let (Profile::Uniform(u) | Profile::Parabolic(u)) = profile;
            if !(u.is_finite() && u >= 0.0) {
                return Err((what, format!("the speed must be >= 0 (through the line, out of the buffer at an inlet, into it at an outlet), got {u}")));
            }
            if !(ramp.is_finite() && ramp >= 0.0) {
                return Err(("ramp", format!("must be >= 0 s, got {ramp}")));
            }
            Ok(())
        };
        match self.kind {
            OpenKind::Inflow { profile, ramp } => flow("kind.profile", profile, ramp),
            OpenKind::Outflow {
                pressure,
                velocity,
                ramp,
            } => {
                if pressure.is_some_and(|p| !p.is_finite()) {
                    return Err(("kind.pressure", "must be finite".into()));
                }
                velocity.map_or(Ok(()), |v| flow("kind.velocity", v, ramp))
            }
        }
    }
}

impl Plugin for OpenBoundaryPlugin {
    fn name(&self) -> &str {
        "open_boundaries"
    }
    fn requires(&self) -> Vec<Requirement> {
        vec![
            Requirement::Plugin(FluidPlugin::NAME),
            Requirement::Plugin(NeighbourPlugin::NAME),
        ]
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        self.validate()?;
        sim.registry_mut().register::<Inflow>();
        sim.registry_mut().register::<Outflow>();
        let params = *sim
            .resources
            .get::<crate::fluid::FluidParams>()
            .ok_or_else(|| {
                SimError::config("open", "open boundaries need the fluid plugin added first")
            })?;
        let two_pass = sim.resources.get::<Passes>().is_some_and(|p| p.0 == 2);
        let lines: Vec<Line> = self
            .boundaries
            .iter()
            .map(|b| Line::new(b, self.dx))
            .collect();
        // Both buffers start full, continuing the fluid's lattice beyond the line (an empty
        // outlet would be a free surface, its fluid pushed out by any background pressure).
        for (i, (b, line)) in self.boundaries.iter().zip(&lines).enumerate() {
            let mass = params.rho0 * line.step * self.dx;
            for k in 0..b.layers {
                for j in 0..line.lanes {
                    let x = line.lane_point(j, (k as f64 + 0.5) * self.dx);
                    let mut e = hecs::EntityBuilder::new();
                    e.add(Position(x))
                        .add(Mass(mass))
                        .add(Density(params.rho0))
                        .add(Pressure(0.0));
                    match b.kind {
                        OpenKind::Inflow { profile, ramp } => {
                            let u = profile.speed(line.lane_s(j), line.length)
                                * OpenBoundary::ramp(ramp, 0.0);
                            e.add(Velocity(u * line.n)).add(Inflow {
                                boundary: i as u32,
                                lane: j as u32,
                            });
                        }
                        OpenKind::Outflow { .. } => {
                            e.add(Velocity(DVec2::ZERO))
                                .add(Outflow { boundary: i as u32 });
                        }
                    }
                    if two_pass {
                        e.add(StepStart::default());
                    }
                    sim.world.spawn(e.build());
                }
            }
        }
        sim.add_system(
            Stage::Structure,
            BufferTransitions::new(self.boundaries.clone(), lines.clone(), self.dx, two_pass),
        );
        sim.add_system(
            Stage::BoundaryPre,
            BufferValues {
                boundaries: self.boundaries.clone(),
                lines: lines.clone(),
            },
        );
        sim.add_system(Stage::BoundaryPost, BufferMotion);
        sim.add_system(
            Stage::Diagnostics,
            OpenFlux {
                lines,
                outlet: self
                    .boundaries
                    .iter()
                    .map(|b| matches!(b.kind, OpenKind::Outflow { .. }))
                    .collect(),
                dx: self.dx,
                every: self.every.max(1),
            },
        );
        Ok(())
    }
}
