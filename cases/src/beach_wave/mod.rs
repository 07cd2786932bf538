//! Case 4 of the paper (section 4.4): regular waves from a flap wavemaker running up a plane
//! beach. Water `depth` deep over a flat bed from the flap (hinged on the bed at x = 0) to the
//! beach's toe, then a plane beach rising 1 in `beach` to the end of the flume, where a vertical
//! wall closes it (the paper's beach ends only 2.4 cm above the still water, less than the
//! run-up: the wall keeps the water in the flume). The flap's angle amplitude comes from
//! Biesel's flap transfer function for the wave height asked for, under a start ramp.
//!
//! The case is a free-form fluid scene ([`crate::fluid_scene`]) that it composes itself:
//! any treatment whose walls move (`dynamic`, `virtual_type_i`, `repulsive`) runs it. Gauges
//! every `gauge_spacing` along the flume log the water level; the report reads them back
//! (wave heights, incident and reflected waves, shoaling, breaking) and draws the particles at
//! `snapshot_time` (the paper's Fig. 11 at 28 s).

mod report;

use crate::case::{Case, Check, Scene};
use crate::failure::Failure;
use crate::fluid_scene::{self, Block, FluidScene, Gauge, Wall};
use crate::report::{Outputs, RunLog};
use crate::settings::FluidSettings;
use crate::study::Study;
use crate::treatment::Treatment;
use crate::waves;
use serde::{Deserialize, Serialize};
use sph_engine::log::{FrameRequest, Results};
use sph_engine::prelude::*;
use sph_systems::boundary::motion::Motion;

/// The flume, the wave and the wall treatment.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BeachWave {
    /// Particle spacing, m.
    pub dx: f64,
    /// Still-water depth over the flat bed, m.
    pub depth: f64,
    /// Wave period, s.
    pub period: f64,
    /// Wave height H (crest to trough) asked of the flap on the flat bed, m.
    pub wave_height: f64,
    /// Periods over which the flap's stroke ramps up from rest.
    pub ramp_periods: f64,
    /// Where the beach starts, m from the flap.
    pub toe: f64,
    /// The beach rises 1 in `beach` (13.5: 4.2364 degrees).
    pub beach: f64,
    /// The end of the flume (the closing wall), m.
    pub length: f64,
    /// Height of the flap and of the closing wall, m.
    pub wall_top: f64,
    /// Gauges from `first_gauge` to the still-water shoreline, this far apart, m.
    pub gauge_spacing: f64,
    /// The first gauge, m from the flap.
    pub first_gauge: f64,
    /// Half width of each gauge's window, m.
    pub gauge_half_width: f64,
    /// The time of the surface snapshot, s.
    pub snapshot_time: f64,
    /// The periods over which wave heights are measured, [first, last).
    pub periods: (f64, f64),
    /// Rows of fluid laid along the beach (see [`fluid_scene::Block::conform`]; 0: none):
    /// the lattice alone, clipped along the beach, holds 3 % less water than the flume, and
    /// its still water settles 3.9 mm low at dx = 1 cm.
    #[serde(default = "two")]
    pub conform: usize,
    /// The walls' treatment: one whose walls move.
    pub boundary: Treatment,
    pub fluid: FluidSettings,
}

fn two() -> usize {
    2
}

fn v2(x: f64, y: f64) -> (f64, f64) {
    (x, y)
}

impl BeachWave {
    /// The bed's height at x (0 on the flat, rising from the toe).
    pub fn bed(&self, x: f64) -> f64 {
        ((x - self.toe) / self.beach).max(0.0)
    }

    /// Still-water depth at x (0 on the dry beach).
    pub fn depth_at(&self, x: f64) -> f64 {
        (self.depth - self.bed(x)).max(0.0)
    }

    /// Where the still water meets the beach.
    pub fn shoreline(&self) -> f64 {
        self.toe + self.depth * self.beach
    }

    /// The flap's angle amplitude, rad: the stroke S = 2 d tan(theta) at the still-water level
    /// that Biesel's flap transfer function asks for H.
    pub fn flap_angle(&self) -> f64 {
        let kd = waves::wavenumber(self.period, self.depth, self.g()) * self.depth;
        let stroke = self.wave_height / waves::flap_height_per_stroke(kd);
        (stroke / (2.0 * self.depth)).atan()
    }

    pub fn g(&self) -> f64 {
        self.fluid.gravity().length()
    }

    /// The gauges' positions.
    pub fn gauges(&self) -> Vec<f64> {
        let end = self.shoreline() - 0.5 * self.gauge_spacing;
        let n = ((end - self.first_gauge) / self.gauge_spacing)
            .floor()
            .max(0.0) as usize;
        (0..=n)
            .map(|k| self.first_gauge + k as f64 * self.gauge_spacing)
            .collect()
    }

    /// The flap, hinged on the bed. Walls of particles on the contour (type I, repulsive,
    /// geometric) start it half a spacing above the hinge, so that its particles never sit on
    /// the bed's (the foot barely moves); walls of layers laid outward (dynamic, type II) start
    /// it at the hinge, so that its layers meet the bed's behind the hinge: from half a spacing
    /// up they left a hole a spacing wide in the corner, through which the corner's fluid
    /// particle went under the bed within 0.05 s (mDBC) or 3 s (DBC).
    fn flap(&self) -> Wall {
        let layered = matches!(
            self.boundary,
            Treatment::Dynamic(_) | Treatment::VirtualTypeII(_)
        );
        let foot = if layered { 0.0 } else { 0.5 * self.dx };
        Wall {
            points: vec![v2(0.0, self.wall_top), v2(0.0, foot)],
            closed: false,
            motion: Motion::Flap {
                pivot: (0.0, 0.0),
                amplitude: self.flap_angle(),
                period: self.period,
                ramp: self.ramp_periods * self.period,
            },
            name: None,
        }
    }

    /// The free-form scene the case runs.
    pub fn scene(&self) -> FluidScene {
        let end = self.bed(self.length);
        // The bed runs on behind the hinge, under the flap's own layers of particles (dynamic
        // walls), so that the corner at the hinge has no gap in any treatment.
        let bed = Wall {
            points: vec![
                v2(-4.0 * self.dx, 0.0),
                v2(self.toe, 0.0),
                v2(self.length, end),
                v2(
                    self.length,
                    end.max(self.depth) + (self.wall_top - self.depth),
                ),
            ],
            closed: false,
            motion: Motion::Fixed,
            name: None,
        };
        let margin = 0.1;
        FluidScene {
            dx: self.dx,
            blocks: vec![Block {
                min: (0.0, 0.0),
                max: (self.shoreline().min(self.length), self.depth),
                velocity: (0.0, 0.0),
                clip: true,
                polygon: Vec::new(),
                conform: self.conform,
            }],
            walls: vec![self.flap(), bed],
            boundary: self.boundary.clone(),
            domain: Some((
                (-margin - 4.0 * self.dx, -margin),
                (self.length + margin, self.wall_top + margin),
            )),
            fluid: self.fluid.clone(),
            gauges: self
                .gauges()
                .into_iter()
                .map(|x| Gauge {
                    x,
                    half_width: self.gauge_half_width,
                })
                .collect(),
            periodic: Default::default(),
            probes: Vec::new(),
            fit: Default::default(),
            open: Vec::new(),
        }
    }

    fn check(&self) -> Result<(), (String, String)> {
        let positive = |f: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err((f.to_string(), format!("must be positive, got {v}")))
            }
        };
        for (f, v) in [
            ("dx", self.dx),
            ("depth", self.depth),
            ("period", self.period),
            ("wave_height", self.wave_height),
            ("toe", self.toe),
            ("beach", self.beach),
            ("gauge_spacing", self.gauge_spacing),
            ("gauge_half_width", self.gauge_half_width),
        ] {
            positive(f, v)?;
        }
        if !(self.ramp_periods >= 0.0) {
            return Err((
                "ramp_periods".into(),
                format!("must be zero or positive, got {}", self.ramp_periods),
            ));
        }
        if !(self.length > self.toe) {
            return Err((
                "length".into(),
                format!(
                    "must lie beyond the toe ({} m), got {}",
                    self.toe, self.length
                ),
            ));
        }
        if !(self.wall_top > self.depth + self.wave_height) {
            return Err((
                "wall_top".into(),
                format!(
                    "must stand above the wave crests ({} m), got {}",
                    self.depth + self.wave_height,
                    self.wall_top
                ),
            ));
        }
        if !(self.first_gauge > 0.0 && self.first_gauge < self.toe) {
            return Err((
                "first_gauge".into(),
                format!(
                    "must lie on the flat bed, between the flap and the toe ({} m), got {}",
                    self.toe, self.first_gauge
                ),
            ));
        }
        if !(self.periods.0 >= 0.0 && self.periods.1 > self.periods.0) {
            return Err((
                "periods".into(),
                format!(
                    "must be (first, last) with last > first, got {:?}",
                    self.periods
                ),
            ));
        }
        self.scene().check()
    }
}

impl Case for BeachWave {
    const NAME: &'static str = "beach-wave";
    const TAG: &'static str = "beach_wave";
    const ABOUT: &'static str =
        "regular waves from a flap running up a 1:13.5 beach (paper 4.4); vs linear shoaling and breaker indices";

    fn default_scene() -> Option<&'static str> {
        Some(include_str!("../../beach-wave.ron"))
    }
    fn validate(&self) -> Result<(), (String, String)> {
        self.check()
    }
    fn build(scene: &Scene<Self>) -> SimResult<Simulation> {
        let p = &scene.case;
        p.check().map_err(|(f, m)| SimError::config(&f, m))?;
        let mut sim = fluid_scene::build(&p.scene(), scene.dt, scene.stats_every)?;
        sim.add_system(
            Stage::Diagnostics,
            BeachStats {
                params: p.clone(),
                every: scene.stats_every.max(1),
                snapshot: None,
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

/// The run-up (the highest fluid particle within two spacings of the beach, above the still
/// water) every `every` steps, and the frame at the snapshot time.
struct BeachStats {
    params: BeachWave,
    every: u64,
    snapshot: Option<u64>,
}

impl BeachStats {
    fn runup(&self, world: &World) -> f64 {
        let p = &self.params;
        world
            .query::<(&Position, &Fluid)>()
            .iter()
            .map(|(x, _)| x.0)
            .filter(|x| x.x > p.toe && x.y - p.bed(x.x) < 2.0 * p.dx)
            .map(|x| x.y - p.depth)
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

impl System for BeachStats {
    fn name(&self) -> &str {
        "beach_wave_figures"
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let r = self.runup(world);
        res.expect_mut::<Stats>().set("runup", r);
        Ok(())
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let clock = *res.expect::<Clock>();
        let t = self.params.snapshot_time;
        if self.snapshot.is_none() && clock.time >= t - 0.5 * clock.dt {
            res.get_or_default::<FrameRequest>().0 = true;
            self.snapshot = Some(clock.step);
        }
        if clock.step.is_multiple_of(self.every) {
            let r = self.runup(world);
            res.expect_mut::<Stats>().set("runup", r);
        }
        Ok(())
    }
    fn needs_scene_at(&self, clock: &Clock) -> bool {
        let t = self.params.snapshot_time;
        clock.step.is_multiple_of(self.every)
            || (self.snapshot.is_none() && clock.time >= t - 0.5 * clock.dt)
    }
    fn finish(&mut self, _: &mut World, res: &mut Resources) -> SimResult<()> {
        if let Some(step) = self.snapshot {
            res.get_or_default::<Results>().set("snapshot_step", &step);
        }
        Ok(())
    }
}
