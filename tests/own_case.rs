//! A case defined outside `cases/`: its own scene struct, build, figures and report. Registered
//! in a registry of its own, it runs, reports from its log and resumes through the library's
//! entry points (`sph_cases::runner`), as the built-in cases do; nothing in `cases/` or
//! `tools/` names it.

mod common;
use common::temp_dir;
use serde::{Deserialize, Serialize};
use sph_cases::runner::{self, Quiet};
use sph_cases::settings::{FluidContext, FluidSettings, TimeStep};
use sph_cases::{Case, Failure, Outputs, Registry, RunLog, Scene};
use sph_engine::log::{decode_raw_frame, LogReader};
use sph_engine::prelude::*;
use sph_systems::boundary::dynamic_boundary::{BoundaryDensityModel, DynamicBoundaryPlugin};
use sph_systems::boundary::motion::Motion;
use sph_systems::boundary::walls::Segment;
use sph_systems::fluid::Integrator;

/// A square of water let go in the corner of a closed box: the "sloshing corner".
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Corner {
    /// Side of the box and of the water, m.
    box_side: f64,
    water_side: f64,
    dx: f64,
    fluid: FluidSettings,
}

/// What the test's case logs: the height of the water's centre of mass.
struct CentreHeight;

impl System for CentreHeight {
    fn name(&self) -> &str {
        "centre_height"
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let (mut m, mut my) = (0.0, 0.0);
        for (x, mass, _) in world.query::<(&Position, &Mass, &Fluid)>().iter() {
            m += mass.0;
            my += mass.0 * x.0.y;
        }
        res.expect_mut::<Stats>().set("centre_height", my / m);
        Ok(())
    }
}

const SCENE: &str = "Scene(
    case: corner(
        box_side: 1.0,
        water_side: 0.4,
        dx: 0.05,
        fluid: (
            rho0: 1000.0,
            stiffness: ten_times_max_speed,
            nu: 1e-6,
            artificial_viscosity: 0.1,
            density_diffusion: 0.1,
            kernel: cubic,
            support_dx: 2.6,
        ),
    ),
    dt: 1e-3,
    t_end: 0.3,
    frame_every: 50,
    stats_every: 10,
)";

impl Case for Corner {
    const NAME: &'static str = "corner";
    const TAG: &'static str = "corner";
    const ABOUT: &'static str = "a square of water let go in the corner of a box (a test's case)";

    fn default_scene() -> Option<&'static str> {
        Some(SCENE)
    }

    fn validate(&self) -> Result<(), (String, String)> {
        if !(self.water_side < self.box_side) {
            return Err(("water_side".into(), "must be less than box_side".into()));
        }
        self.fluid.check()
    }

    fn build(scene: &Scene<Self>) -> SimResult<Simulation> {
        let p = &scene.case;
        let ctx = FluidContext {
            dx: p.dx,
            domain: (DVec2::ZERO, DVec2::splat(p.box_side)),
            height: p.water_side,
            surface: p.water_side,
            flow_speed: 0.0,
            dt: scene.dt,
            auto_integrator: Integrator::Symplectic,
            auto_time_step: TimeStep::Adaptive {
                cfl: 0.2,
                dt_max: None,
            },
            stats_every: scene.stats_every,
            fused_continuity: true,
        };
        let fluid = p.fluid.plugin(&ctx, 1.0);
        let mut sim = Simulation::new();
        let n = (p.water_side / p.dx).round() as usize;
        for j in 0..n {
            for i in 0..n {
                let x = DVec2::new(i as f64 + 0.5, j as f64 + 0.5) * p.dx;
                let rho = p.fluid.initial_density(&fluid.params, ctx.surface - x.y);
                fluid.spawn(&mut sim.world, x, DVec2::ZERO, rho, rho * p.dx * p.dx);
            }
        }
        let c = [(0.0, 1.0), (0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
            .map(|(x, y)| DVec2::new(x, y) * p.box_side);
        sim.add_plugin(&DynamicBoundaryPlugin {
            walls: c.windows(2).map(|w| Segment::new(w[0], w[1])).collect(),
            dx: p.dx,
            layers: 2,
            rho0: p.fluid.rho0,
            motion: Motion::Fixed,
            density: BoundaryDensityModel::Continuity,
        })?;
        p.fluid.add_to(&mut sim, &fluid, &ctx)?;
        sim.add_system(Stage::Diagnostics, CentreHeight);
        Ok(sim)
    }

    /// corner.csv: the centre of mass's height at the start and the end, the lowest, the run's
    /// steps and wall time, all from the log.
    fn report(run: &RunLog<Self>, out: &mut Outputs) -> Result<(), Failure> {
        let h = run.series("centre_height");
        let lowest = h.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
        out.text(
            "corner.csv",
            &format!(
                "start_m,end_m,lowest_m,steps,wall_s\n{},{},{},{},{}\n",
                h.first().map_or(f64::NAN, |s| s.1),
                h.last().map_or(f64::NAN, |s| s.1),
                lowest,
                run.record.steps,
                run.record.wall_s
            ),
        )
    }
}

#[test]
fn a_case_defined_here_runs_reports_from_its_log_and_resumes_bit_for_bit() {
    let dir = temp_dir("own-case");
    let mut registry = Registry::builtin();
    registry.register::<Corner>();
    // Found by name, as `sph run corner` would find it.
    let (scene, _) = registry.load("corner", &[]).unwrap();
    assert_eq!(scene.case_name(), "corner");
    // Run, and the report of the run from its log.
    let log = dir.join("run.mcap");
    let outcome = runner::run_recorded(scene.as_ref(), &log, false, &Quiet).unwrap();
    assert!(outcome.error.is_none(), "{:?}", outcome.error);
    let written = runner::report(&registry, &log, &dir.join("a"), false).unwrap();
    assert_eq!(written, ["corner.csv"]);
    let csv = std::fs::read_to_string(dir.join("a/corner.csv")).unwrap();
    let row: Vec<f64> = csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    // The water falls: its centre of mass, 0.2 m up at the start, goes down (a case whose
    // figures came from nowhere would not show it).
    assert!((row[0] - 0.2).abs() < 0.01, "{csv}");
    assert!(row[2] < row[0] - 0.01, "{csv}");
    assert_eq!(row[3], outcome.record.steps as f64);
    // Rebuilt again elsewhere: byte for byte the same file; into the same folder: refused.
    runner::report(&registry, &log, &dir.join("b"), false).unwrap();
    assert_eq!(
        csv,
        std::fs::read_to_string(dir.join("b/corner.csv")).unwrap()
    );
    let refused = runner::report(&registry, &log, &dir.join("a"), false).unwrap_err();
    assert_eq!(refused.code, 2, "{}", refused.message);
    // Resumed from its third frame: every later frame the same, bit for bit. (The restored
    // frame itself is logged after the systems' start, whose equation of state recomputes the
    // pressure from the restored density: the logged frame held the pressure of the step's
    // State stage, before the integrator moved the density.)
    let resumed = dir.join("resumed.mcap");
    runner::resume(&registry, &log, Some(2), None, &resumed, &Quiet).unwrap();
    let (a, b) = (
        LogReader::open(&log).unwrap(),
        LogReader::open(&resumed).unwrap(),
    );
    let (fa, fb) = (a.frames(), b.frames());
    assert_eq!(fb[0].step, fa[2].step);
    assert_eq!(fa.len() - 2, fb.len());
    for (i, f) in fb.iter().enumerate().skip(1) {
        let raw =
            |log: &LogReader, k: usize| decode_raw_frame(log.frame_bytes(k).unwrap()).unwrap();
        let (x, y) = (raw(&a, 2 + i), raw(&b, f.index));
        assert_eq!(
            (x.step, x.time.to_bits()),
            (y.step, y.time.to_bits()),
            "frame {i}: the clock"
        );
        assert_eq!(x.groups.len(), y.groups.len(), "frame {i}");
        for (gx, gy) in x.groups.iter().zip(&y.groups) {
            assert_eq!(
                (&gx.components, gx.count),
                (&gy.components, gy.count),
                "frame {i}"
            );
            for (name, col) in &gx.columns {
                let same = gy.columns[name]
                    .iter()
                    .zip(col)
                    .all(|(p, q)| p.to_bits() == q.to_bits());
                assert!(same, "frame {i} after the restart: `{name}` differs");
            }
        }
        assert!(
            a.frame_bytes(2 + i) == b.frame_bytes(f.index),
            "frame {i}: the bytes"
        );
    }
    // The built-in registry does not know it.
    let e = Registry::builtin().load("corner", &[]).unwrap_err();
    assert!(e.to_string().contains("dam-break"), "{e}");
}
