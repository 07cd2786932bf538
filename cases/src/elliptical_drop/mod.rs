//! The elliptical drop of Monaghan (1994): a circle of inviscid fluid of radius R, no gravity,
//! a free surface all round, started with the velocity (-A0 x, A0 y) and the pressure
//! p = rho0 A0^2 (R^2 - r^2) / 2 that keeps it an ellipse: its semi-axes a (along x) and b
//! (along y) follow
//!
//!   dA/dt = A^2 (a^2 - b^2) / (a^2 + b^2),   da/dt = -A a,   b = R^2 / a
//!
//! (the area pi a b stays pi R^2). A test of the free surface and of particle regularisation
//! under strong stretching: the drop's particles are pulled into lines along y.
//!
//! Composed as a user would: a free-form fluid scene (one block, a polygon of many sides round
//! the circle, no walls) whose particles are then given the drop's velocity and the density of
//! its pressure. Every `stats_every` steps the semi-axes are measured two ways (the second
//! moments of the positions, <x^2> = a^2 / 4 for a uniform ellipse; and the extreme particles
//! plus half a spacing) and the smallest distance between two particles is logged.

mod report;

use crate::case::{Case, Check, Scene};
use crate::failure::Failure;
use crate::fluid_scene::{self, Block, FluidScene};
use crate::report::{Outputs, RunLog};
use crate::settings::FluidSettings;
use crate::study::Study;
use crate::treatment::{Geometric, Treatment};
use serde::{Deserialize, Serialize};
use sph_engine::prelude::*;
use sph_systems::NeighbourState;
use std::f64::consts::PI;

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EllipticalDrop {
    /// The drop's initial radius, m.
    pub radius: f64,
    /// Particles across the radius (dx = R / n).
    pub n: usize,
    /// The initial stretching rate A0, 1/s.
    pub rate: f64,
    pub fluid: FluidSettings,
}

/// The semi-axes (a along x, b along y) of the exact drop at time t, from the ODE by RK4 at
/// steps of at most 1e-6 / A0 (the solution is smooth: its error is far below 1e-9 there).
pub fn exact_axes(radius: f64, rate: f64, t: f64) -> (f64, f64) {
    let n = ((t * rate / 1e-6).ceil() as usize).max(1);
    let h = t / n as f64;
    // State (A, a); b = R^2 / a.
    let f = |s: (f64, f64)| {
        let (aa, a) = s;
        let b = radius * radius / a;
        (aa * aa * (a * a - b * b) / (a * a + b * b), -aa * a)
    };
    let mut s = (rate, radius);
    for _ in 0..n {
        let k1 = f(s);
        let k2 = f((s.0 + 0.5 * h * k1.0, s.1 + 0.5 * h * k1.1));
        let k3 = f((s.0 + 0.5 * h * k2.0, s.1 + 0.5 * h * k2.1));
        let k4 = f((s.0 + h * k3.0, s.1 + h * k3.1));
        s.0 += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        s.1 += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
    }
    (s.1, radius * radius / s.1)
}

impl EllipticalDrop {
    pub fn dx(&self) -> f64 {
        self.radius / self.n as f64
    }

    /// The exact velocity and pressure at x, t = 0.
    pub fn initial(&self, x: DVec2) -> (DVec2, f64) {
        let a = self.rate;
        let p = 0.5 * self.fluid.rho0 * a * a * (self.radius * self.radius - x.length_squared());
        (DVec2::new(-a * x.x, a * x.y), p)
    }

    /// The free-form scene: the circle as a polygon of 720 sides (its sides 0.9 % of R: the
    /// lattice points it keeps are those of the circle), no walls, a domain wide enough for the
    /// drop stretched to 0.015 s and beyond.
    pub fn scene(&self) -> FluidScene {
        let r = self.radius;
        let polygon = (0..720)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / 720.0;
                (r * t.cos(), r * t.sin())
            })
            .collect();
        FluidScene {
            dx: self.dx(),
            blocks: vec![Block {
                min: (-r, -r),
                max: (r, r),
                velocity: (0.0, 0.0),
                clip: false,
                polygon,
                conform: 0,
            }],
            walls: Vec::new(),
            // No walls: the treatment is never built.
            boundary: Treatment::Geometric(Geometric::default()),
            domain: Some(((-4.0 * r, -8.0 * r), (4.0 * r, 8.0 * r))),
            fluid: self.fluid.clone(),
            gauges: Vec::new(),
            periodic: Default::default(),
            probes: Vec::new(),
            fit: Default::default(),
            open: Vec::new(),
        }
    }

    fn check(&self) -> Result<(), (String, String)> {
        if !(4..=1000).contains(&self.n) {
            return Err((
                "n".into(),
                format!(
                    "must be 4 to 1000 particles across the radius, got {}",
                    self.n
                ),
            ));
        }
        for (f, v) in [("radius", self.radius), ("rate", self.rate)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err((f.into(), format!("must be positive, got {v}")));
            }
        }
        if self.fluid.gravity() != DVec2::ZERO {
            return Err((
                "fluid.gravity".into(),
                "the drop has no body force: set gravity to (0.0, 0.0)".into(),
            ));
        }
        self.scene().check()
    }
}

impl Case for EllipticalDrop {
    const NAME: &'static str = "elliptical-drop";
    const TAG: &'static str = "elliptical_drop";
    const ABOUT: &'static str =
        "Monaghan's stretching drop of inviscid fluid, free surface all round; semi-axes vs the exact ODE";

    fn default_scene() -> Option<&'static str> {
        Some(include_str!("../../elliptical-drop.ron"))
    }
    fn validate(&self) -> Result<(), (String, String)> {
        self.check()
    }
    fn build(scene: &Scene<Self>) -> SimResult<Simulation> {
        let p = &scene.case;
        p.check().map_err(|(f, m)| SimError::config(&f, m))?;
        let mut sim =
            fluid_scene::build_with_field(&p.scene(), scene.dt, scene.stats_every, |x| {
                p.initial(x)
            })?;
        sim.add_system(
            Stage::Diagnostics,
            DropStats {
                dx: p.dx(),
                every: scene.stats_every.max(1),
            },
        );
        Ok(sim)
    }
    fn report(run: &RunLog<Self>, out: &mut Outputs) -> Result<(), Failure> {
        report::report_run(run, out)
    }
    fn validation(quick: bool, study: &Study) -> Result<Vec<Check>, Failure> {
        report::validation(quick, study)
    }
}

/// The drop's measured semi-axes and its closest pair, every `every` steps.
struct DropStats {
    dx: f64,
    every: u64,
}

/// The semi-axes from the second moments about the centroid and from the extreme particles
/// (plus dx/2), and the particle count.
pub fn measured_axes(world: &World, dx: f64) -> ((f64, f64), (f64, f64), usize) {
    let xs: Vec<DVec2> = world
        .query::<(&Position, &Fluid)>()
        .iter()
        .map(|(x, _)| x.0)
        .collect();
    let n = xs.len().max(1) as f64;
    let c = xs.iter().copied().sum::<DVec2>() / n;
    let m2 = xs.iter().map(|x| (*x - c) * (*x - c)).sum::<DVec2>() / n;
    let moments = (2.0 * m2.x.sqrt(), 2.0 * m2.y.sqrt());
    let ext = xs
        .iter()
        .map(|x| (*x - c).abs())
        .fold(DVec2::ZERO, |m, d| m.max(d));
    (moments, (ext.x + 0.5 * dx, ext.y + 0.5 * dx), xs.len())
}

/// The smallest distance between two particles on the neighbour lists (positions now).
fn min_spacing(world: &World, ns: &NeighbourState) -> f64 {
    let x: Vec<Position> = ns.frame.gather(world, Position(DVec2::ZERO));
    let mut best = f64::INFINITY;
    for a in 0..x.len() {
        for &b in ns.list.of(a) {
            let d = ns.periodicity.delta(x[a].0, x[b as usize].0).length();
            best = best.min(d);
        }
    }
    best
}

impl DropStats {
    fn update(&self, world: &World, res: &mut Resources) {
        let (m, e, _) = measured_axes(world, self.dx);
        let spacing = res
            .get::<NeighbourState>()
            .map_or(f64::NAN, |ns| min_spacing(world, ns));
        let s = res.expect_mut::<Stats>();
        s.set("a_moments", m.0);
        s.set("b_moments", m.1);
        s.set("a_extremes", e.0);
        s.set("b_extremes", e.1);
        s.set("min_spacing_dx", spacing / self.dx);
    }
}

impl System for DropStats {
    fn name(&self) -> &str {
        "drop_figures"
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.update(world, res);
        Ok(())
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        if res.expect::<Clock>().step.is_multiple_of(self.every) {
            self.update(world, res);
        }
        Ok(())
    }
    fn needs_scene_at(&self, clock: &Clock) -> bool {
        clock.step.is_multiple_of(self.every)
    }
    fn finish(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.update(world, res);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::exact_axes;

    /// The ODE's solution at t = 0.0076 s for R = 1 m, A0 = 100 1/s: the b = 1.9445 m,
    /// a = 0.5143 m (to their four decimals), and the area pi a b = pi R^2 kept. Checked to
    /// fail: with dA/dt's sign reversed a = 0.48.
    #[test]
    fn the_drop_ode_gives_the_published_semi_axes() {
        let (a, b) = exact_axes(1.0, 100.0, 0.0076);
        assert!((a - 0.5143).abs() < 5e-5, "a = {a}");
        assert!((b - 1.9445).abs() < 5e-5, "b = {b}");
        assert!((a * b - 1.0).abs() < 1e-12);
        assert_eq!(exact_axes(1.0, 100.0, 0.0), (1.0, 1.0));
    }
}
