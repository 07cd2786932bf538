//! Composing a scene from outside the workspace crates: particles spawned directly (no RON file)
//! and a plugin defined here, with its own component and system, logged and restored.

mod common;
use common::temp_dir;
use sph_engine::log::{LogReader, Recorder, RecorderOptions};
use sph_engine::prelude::*;
use sph_systems::heat::HeatPlugin;
use sph_systems::NeighbourPlugin;

/// A heater defined by this test: particles with a `Heater` component gain `power` degC/s on
/// top of conduction. It registers its component so that logs carry it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Heater {
    power: f64,
}

impl Logged for Heater {
    const NAME: &'static str = "test_heater";
    const FIELDS: &'static [&'static str] = &["test_heater.power"];
    fn write(&self, out: &mut Vec<f64>) {
        out.push(self.power);
    }
    fn read(v: &[f64]) -> Self {
        Heater { power: v[0] }
    }
}

struct HeaterPlugin;

impl Plugin for HeaterPlugin {
    fn name(&self) -> &str {
        "test_heater"
    }
    fn build(&self, sim: &mut Simulation) -> SimResult<()> {
        sim.registry_mut().register::<Heater>();
        // Runs after conduction (Forces) and before the integrator: adds to the rate.
        sim.add_system(
            Stage::BoundaryForces,
            system("test_heater", |world, _res| {
                for (h, r) in world.query_mut::<(&Heater, &mut TemperatureRate)>() {
                    r.0 += h.power;
                }
                Ok(())
            }),
        );
        Ok(())
    }
}

#[test]
fn a_scene_spawned_in_code_with_a_plugin_defined_in_the_test() {
    let dx = 0.1;
    let kernel = Kernel::with_support(KernelKind::WendlandC2, 2.5 * dx);
    let mut sim = Simulation::new();
    sim.clock_mut().dt = 1e-4;
    // A 10 x 1 rod, insulated (no boundary particles), with one heated particle in the middle.
    for i in 0..10 {
        let e = sim.world.spawn((
            Thermal { diffusivity: 1e-2 },
            Position(DVec2::new((i as f64 + 0.5) * dx, 0.0)),
            Mass(dx * dx),
            Density(1.0),
            Temperature(20.0),
            TemperatureRate(0.0),
        ));
        if i == 5 {
            sim.world.insert_one(e, Heater { power: 100.0 }).unwrap();
        }
    }
    sim.add_plugin(&NeighbourPlugin {
        kernel,
        static_particles: true,
        skin: 0.0,
    })
    .unwrap();
    sim.add_plugin(&HeatPlugin {
        kernel,
        steady_tolerance: None,
    })
    .unwrap();
    sim.add_plugin(&HeaterPlugin).unwrap();
    assert!(sim.schedule.contains("test_heater") && sim.schedule.contains("heat_conduction"));
    // Only what the scene needs: no gravity, no fluid systems, no mirror.
    assert_eq!(sim.schedule.list().len(), 4);

    let dir = temp_dir("compose");
    let path = dir.join("rod.mcap");
    sim.add_system(
        Stage::Record,
        Recorder::create(RecorderOptions {
            path: path.clone(),
            frame_every: 100,
            stats_every: 100,
            scene_name: "rod".into(),
            scene_ron: "(composed in code)".into(),
            point_cloud: None,
        })
        .unwrap(),
    );
    sim.run_until(0.1, |_| {}).unwrap();
    sim.finish().unwrap();

    // Energy balance of an insulated rod: the heater adds power * t to the sum of T V / V.
    // Adding the Heater moved particle 5 to another archetype: order the rod by x again.
    let mut rod: Vec<(f64, f64)> = sim
        .world
        .query::<(&Position, &Temperature)>()
        .iter()
        .map(|(x, t)| (x.0.x, t.0))
        .collect();
    rod.sort_by(|a, b| a.0.total_cmp(&b.0));
    let temps: Vec<f64> = rod.iter().map(|r| r.1).collect();
    let gained: f64 = temps.iter().map(|t| t - 20.0).sum();
    let expected = 100.0 * sim.clock().time;
    assert!(
        (gained - expected).abs() < 1e-9 * expected,
        "gained {gained}, expected {expected}"
    );
    // Heat spreads from the heated particle: it is the hottest, its neighbours next.
    let hottest = temps.iter().cloned().fold(f64::MIN, f64::max);
    assert_eq!(hottest, temps[5]);
    assert!(temps[4] > temps[0] && temps[6] > temps[9]);

    // The plugin's component is in the log and comes back with the state.
    let mut registry = ComponentRegistry::default();
    registry.register::<Heater>();
    let log = LogReader::open(&path).unwrap();
    let (world, _) = log.load_world(&registry, log.frames().len() - 1).unwrap();
    let heaters: Vec<f64> = world.query::<&Heater>().iter().map(|h| h.power).collect();
    assert_eq!(heaters, vec![100.0]);
    assert!(registry
        .snapshot(&world)
        .bit_equal(&registry.snapshot(&sim.world)));
}
