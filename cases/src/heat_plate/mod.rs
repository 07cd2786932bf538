//! Case 1 of the paper (section 4.1): heat diffusion in a unit plate with Dirichlet edges.
//!
//! n_p x n_p particles on the lattice ((i + 1/2) dx, (j + 1/2) dx), dx = 1/n_p, never move.
//! Boundary treatments:
//! - `virtual_type_i` (the paper's): virtual particles on the contour, two per spacing, carrying
//!   the edge temperatures; each stands for the volume dx^2 of a plate particle.
//! - `mirrored_type_ii`: ceil(k h / dx) layers of ghosts outside the contour with antisymmetric
//!   temperatures T_g = 2 T_wall - T_image (see `sph_systems::boundary::mirrored_thermal`).

mod report;

use crate::case::{Case, Check, Scene};
use crate::failure::Failure;
use crate::report::{Outputs, RunLog};
use crate::study::Study;
use crate::treatment::{GhostValues, Treatment, VirtualTypeI, VirtualTypeII};
use serde::{Deserialize, Serialize};
use sph_engine::log::{CloudField, Results};
use sph_engine::prelude::*;
use sph_systems::heat::{HeatPlugin, HeatStepBound, SteadyAt};
use sph_systems::{ContourSegment, MirroredThermalLayers, NeighbourPlugin, VirtualTypeIPlugin};
use std::f64::consts::PI;

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum HeatBoundary {
    VirtualTypeI,
    #[serde(rename = "mirrored_type_ii")]
    MirroredTypeII,
}

impl HeatBoundary {
    pub const ALL: [HeatBoundary; 2] = [HeatBoundary::VirtualTypeI, HeatBoundary::MirroredTypeII];
    pub fn name(self) -> &'static str {
        match self {
            HeatBoundary::VirtualTypeI => "virtual_type_i",
            HeatBoundary::MirroredTypeII => "mirrored_type_ii",
        }
    }

    /// In words, for legends.
    pub fn describe(self) -> &'static str {
        match self {
            HeatBoundary::VirtualTypeI => "virtual type I particles on the contour",
            HeatBoundary::MirroredTypeII => "mirrored type II ghost layers",
        }
    }

    /// The treatment as the heat plate's studies run it: the paper's contour particles, two
    /// per spacing, or ghost layers with antisymmetric (mirrored) temperatures.
    pub fn treatment(self) -> Treatment {
        match self {
            HeatBoundary::VirtualTypeI => Treatment::VirtualTypeI(VirtualTypeI::default()),
            HeatBoundary::MirroredTypeII => Treatment::VirtualTypeII(VirtualTypeII {
                values: GhostValues::Mirrored,
                ..VirtualTypeII::default()
            }),
        }
    }
}

/// The heat plate's scene parameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HeatPlate {
    pub n_p: usize,
    pub kernel: KernelKind,
    pub support_dx: f64,
    /// `virtual_type_i(spacing_dx: 0.5)` (the paper's: contour particles with the edge
    /// temperatures) or `virtual_type_ii(values: mirrored)` (ghost layers, T_g = 2 T_wall -
    /// T_image).
    pub boundary: Treatment,
    pub diffusivity: f64,
    pub t_bottom: f64,
    pub t_walls: f64,
    pub t_initial: f64,
    pub steady_tolerance: f64,
}

impl Case for HeatPlate {
    const NAME: &'static str = "heat-plate";
    const TAG: &'static str = "heat_plate";
    const ABOUT: &'static str =
        "heat diffusion in a unit plate, Dirichlet walls (paper 4.1); vs the series solution";

    fn default_scene() -> Option<&'static str> {
        Some(include_str!("../../heat-plate.ron"))
    }
    fn validate(&self) -> Result<(), (String, String)> {
        self.check().map_err(|(f, m)| (f.to_string(), m))?;
        self.boundary.check()?;
        if self.walls_checked().is_none() {
            return Err(self.boundary.refused(
                "heat plate",
                "virtual_type_i(...) without repulsion, or virtual_type_ii(values: mirrored)",
                "the plate's walls carry temperatures, not forces",
            ));
        }
        Ok(())
    }
    fn build(scene: &Scene<Self>) -> SimResult<Simulation> {
        build(&scene.case, scene.dt, scene.stats_every)
    }
    fn cloud_field(&self) -> CloudField {
        CloudField::Temperature
    }
    fn report(run: &RunLog<Self>, out: &mut Outputs) -> Result<(), Failure> {
        report::report_run(run, out)
    }
    fn sweep(scene: &Scene<Self>, study: &Study) -> Result<(), Failure> {
        report::sweep(scene, study)
    }
    fn bench(scene: &Scene<Self>, _steps: u64) -> Vec<Scene<Self>> {
        report::bench(scene)
    }
    fn validation(quick: bool, study: &Study) -> Result<Vec<Check>, Failure> {
        report::validation(quick, study)
    }
}

impl HeatPlate {
    /// (field, message) for a value that cannot work.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if self.n_p < 4 || self.n_p > 2000 {
            return Err((
                "n_p",
                format!(
                    "must be between 4 and 2000 particles per side, got {}",
                    self.n_p
                ),
            ));
        }
        if !(self.support_dx >= 1.0 && self.support_dx <= 6.0) {
            return Err((
                "support_dx",
                format!(
                    "must be between 1 and 6 spacings (the paper uses 2.5), got {}",
                    self.support_dx
                ),
            ));
        }
        if !(self.diffusivity > 0.0 && self.diffusivity.is_finite()) {
            return Err((
                "diffusivity",
                format!("must be positive, got {}", self.diffusivity),
            ));
        }
        if !(self.steady_tolerance > 0.0) {
            return Err((
                "steady_tolerance",
                format!("must be positive, got {}", self.steady_tolerance),
            ));
        }
        for (f, v) in [
            ("t_bottom", self.t_bottom),
            ("t_walls", self.t_walls),
            ("t_initial", self.t_initial),
        ] {
            if !v.is_finite() {
                return Err((f, "must be a finite temperature".into()));
            }
        }
        Ok(())
    }

    pub fn dx(&self) -> f64 {
        1.0 / self.n_p as f64
    }

    fn walls_checked(&self) -> Option<HeatBoundary> {
        match &self.boundary {
            Treatment::VirtualTypeI(t) if t.lennard_jones.is_none() => {
                Some(HeatBoundary::VirtualTypeI)
            }
            Treatment::VirtualTypeII(t)
                if t.values == GhostValues::Mirrored && t.lennard_jones.is_none() =>
            {
                Some(HeatBoundary::MirroredTypeII)
            }
            _ => None,
        }
    }

    /// Which of the two treatments the plate uses.
    pub fn walls(&self) -> HeatBoundary {
        self.walls_checked()
            .expect("checked: contour particles or mirrored ghosts")
    }

    pub fn kernel(&self) -> Kernel {
        Kernel::with_support(self.kernel, self.support_dx * self.dx())
    }
}

/// sinh(N pi (1 - y)) / sinh(N pi), written without overflow.
fn sinh_ratio(n: f64, y: f64) -> f64 {
    (-n * PI * y).exp() * (1.0 - (-2.0 * n * PI * (1.0 - y)).exp()) / (1.0 - (-2.0 * n * PI).exp())
}

/// Steady temperature of the unit plate with `ts` on y = 0 and 0 on the other edges:
/// T = sum over odd N of 4 ts / (N pi) sin(N pi x) sinh(N pi (1 - y)) / sinh(N pi).
/// Terms are summed until they fall below 1e-12 ts (many near y = 0, where it converges slowly).
pub fn series(x: f64, y: f64, ts: f64) -> f64 {
    if y <= 0.0 {
        return if x > 0.0 && x < 1.0 { ts } else { 0.0 };
    }
    let mut sum = 0.0;
    let mut n = 1.0;
    loop {
        let amp = 4.0 / (n * PI) * sinh_ratio(n, y);
        sum += amp * (n * PI * x).sin();
        if amp < 1e-12 || n > 2.0e6 {
            break;
        }
        n += 2.0;
    }
    ts * sum
}

/// The steady solution for the scene's edge values: superpose the bottom and the uniform walls.
pub fn exact(p: &HeatPlate, x: f64, y: f64) -> f64 {
    // T = t_walls + (t_bottom - t_walls) * series(x, y, 1).
    p.t_walls + (p.t_bottom - p.t_walls) * series(x, y, 1.0)
}

/// Build the plate: particles, boundary plugin, neighbour search (once: particles never move),
/// heat conduction with a steady-state stop, and the error diagnostics.
pub fn build(p: &HeatPlate, dt: f64, stats_every: u64) -> SimResult<Simulation> {
    p.validate().map_err(|(f, m)| SimError::config(f, m))?;
    let mut sim = Simulation::new();
    sim.clock_mut().dt = dt;
    let dx = p.dx();
    let kernel = p.kernel();
    let density = 1.0; // plays no role: only the volume m/rho = dx^2 enters the Laplacian
    for j in 0..p.n_p {
        for i in 0..p.n_p {
            let x = DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
            sim.world.spawn((
                Thermal {
                    diffusivity: p.diffusivity,
                },
                Position(x),
                Mass(dx * dx * density),
                Density(density),
                Temperature(p.t_initial),
                TemperatureRate(0.0),
            ));
        }
    }
    match &p.boundary {
        Treatment::VirtualTypeI(t) => {
            let c = |x: f64, y: f64| DVec2::new(x, y);
            let seg = |a, b, t| ContourSegment {
                a,
                b,
                temperature: Some(t),
                velocity: None,
            };
            // Side walls first: the bottom corners belong to them (T(0, y) = 0 for 0 <= y <= 1).
            sim.add_plugin(&VirtualTypeIPlugin {
                segments: vec![
                    seg(c(0.0, 0.0), c(0.0, 1.0), p.t_walls),
                    seg(c(1.0, 0.0), c(1.0, 1.0), p.t_walls),
                    seg(c(0.0, 1.0), c(1.0, 1.0), p.t_walls),
                    seg(c(0.0, 0.0), c(1.0, 0.0), p.t_bottom),
                ],
                spacing: t.spacing_dx * dx,
                volume: dx * dx,
                density,
                motion: Default::default(),
            })?;
        }
        Treatment::VirtualTypeII(t) => {
            sim.add_plugin(&MirroredThermalLayers {
                lo: DVec2::ZERO,
                hi: DVec2::ONE,
                dx,
                layers: t
                    .layers
                    .unwrap_or_else(|| (p.support_dx - 1e-9).ceil() as usize),
                wall_temperature: [p.t_bottom, p.t_walls, p.t_walls, p.t_walls],
                density,
            })?;
        }
        _ => unreachable!("checked: contour particles or mirrored ghosts"),
    }
    sim.add_plugin(&NeighbourPlugin {
        kernel,
        static_particles: true,
        skin: 0.0,
    })?;
    sim.add_plugin(&HeatPlugin {
        kernel,
        steady_tolerance: Some(p.steady_tolerance),
    })?;
    sim.add_system(
        Stage::Diagnostics,
        HeatErrorStats {
            params: p.clone(),
            every: stats_every.max(1),
            exact: Vec::new(),
        },
    );
    Ok(sim)
}

/// Error figures against the series solution, degrees C.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HeatErrors {
    /// Max |T - T_exact| over the plate, the two corner zones excluded.
    pub max: f64,
    /// RMS of T - T_exact over the same particles.
    pub rms: f64,
    /// Max |T - T_exact| over particles at least one support radius from every edge.
    pub interior_max: f64,
    /// Max |T - T_exact| in the corner zones: particles within one support radius k h of a bottom
    /// corner, whose kernel reaches the point where the edge temperature jumps.
    pub corner_max: f64,
    pub body_count: usize,
    pub corner_count: usize,
}

/// Whether a plate point lies in a bottom-corner zone (within the support radius of (0,0) or (1,0)).
pub fn in_corner_zone(p: &HeatPlate, x: DVec2) -> bool {
    let r = p.support_dx * p.dx();
    x.length() < r || (x - DVec2::X).length() < r
}

/// Errors from (position, temperature, exact) triples of the plate particles.
pub fn errors_of(p: &HeatPlate, points: &[(DVec2, f64, f64)]) -> HeatErrors {
    let r = p.support_dx * p.dx();
    let mut e = HeatErrors::default();
    let mut sq = 0.0;
    for &(x, t, te) in points {
        let d = (t - te).abs();
        if in_corner_zone(p, x) {
            e.corner_max = e.corner_max.max(d);
            e.corner_count += 1;
        } else {
            e.max = e.max.max(d);
            sq += d * d;
            e.body_count += 1;
            if x.x > r && x.x < 1.0 - r && x.y > r && x.y < 1.0 - r {
                e.interior_max = e.interior_max.max(d);
            }
        }
        if d.is_nan() {
            e.max = f64::NAN;
        }
    }
    e.rms = (sq / e.body_count.max(1) as f64).sqrt();
    e
}

/// (position, T, T_exact) of every plate particle (those whose temperature evolves).
pub fn plate_field(p: &HeatPlate, world: &World) -> Vec<(DVec2, f64, f64)> {
    let mut out: Vec<(DVec2, f64, f64)> = world
        .query::<(&Position, &Temperature, &TemperatureRate)>()
        .iter()
        .map(|(x, t, _)| (x.0, t.0, exact(p, x.0.x, x.0.y)))
        .collect();
    out.shrink_to_fit();
    out
}

/// Writes err_max, err_rms, err_interior_max and err_corner_max to the stats every `every` steps.
pub struct HeatErrorStats {
    params: HeatPlate,
    every: u64,
    /// Exact temperature of each evolving particle, in query order (particles never move).
    exact: Vec<f64>,
}

impl HeatErrorStats {
    fn update(&mut self, world: &mut World, res: &mut Resources) {
        let mut q = world.query::<(&Position, &Temperature, &TemperatureRate)>();
        if self.exact.len() != q.iter().len() {
            self.exact = q
                .iter()
                .map(|(x, _, _)| exact(&self.params, x.0.x, x.0.y))
                .collect();
        }
        let pts: Vec<(DVec2, f64, f64)> = q
            .iter()
            .zip(&self.exact)
            .map(|((x, t, _), &te)| (x.0, t.0, te))
            .collect();
        drop(q);
        let e = errors_of(&self.params, &pts);
        let s = res.expect_mut::<Stats>();
        s.set("err_max", e.max);
        s.set("err_rms", e.rms);
        s.set("err_interior_max", e.interior_max);
        s.set("err_corner_max", e.corner_max);
    }
}

impl System for HeatErrorStats {
    fn name(&self) -> &str {
        "heat_plate_errors"
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.update(world, res);
        Ok(())
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        if res.expect::<Clock>().step.is_multiple_of(self.every)
            || res.expect::<Control>().stop.is_some()
        {
            self.update(world, res);
        }
        Ok(())
    }
    fn finish(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.update(world, res);
        // What the report reads that no frame holds: when the plate became steady, and the
        // stencil's step bound.
        let steady = res.get::<SteadyAt>().map(|s| s.0);
        let bound = res.get::<HeatStepBound>().map(|b| b.0);
        let r = res.get_or_default::<Results>();
        if let Some(t) = steady {
            r.set("steady_at", &t);
        }
        if let Some(b) = bound {
            r.set("dt_bound", &b);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// DESIGN.md section 3 / reference NOTES section 7: the series checks to 3 decimals.
    #[test]
    fn series_check_values() {
        assert!((series(0.5, 0.5, 100.0) - 25.0).abs() < 5e-4);
        assert!((series(0.5, 0.1, 100.0) - 80.169).abs() < 5e-4);
        assert!((series(0.1, 0.1, 100.0) - 48.906).abs() < 5e-4);
        assert!((series(0.25, 0.25, 100.0) - 43.203).abs() < 5e-4);
        assert!((series(0.5, 0.9, 100.0) - 3.513).abs() < 5e-4);
    }

    #[test]
    fn series_meets_the_edges() {
        assert!(series(0.5, 1e-4, 100.0) > 99.9);
        assert!(series(1e-9, 0.5, 100.0).abs() < 1e-6);
        assert!(series(0.5, 1.0, 100.0).abs() < 1e-9);
    }
}
