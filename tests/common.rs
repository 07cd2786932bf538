//! Helpers shared by the integration tests.

use sph_cases::fluid_scene::FluidScene;
use sph_cases::heat_plate::{HeatBoundary, HeatPlate};
use sph_engine::prelude::*;

/// Heat-plate parameters at a reduced size.
#[allow(dead_code)]
pub fn plate(n_p: usize, boundary: HeatBoundary) -> HeatPlate {
    HeatPlate {
        n_p,
        kernel: KernelKind::Cubic,
        support_dx: 2.5,
        boundary: boundary.treatment(),
        diffusivity: 1.0,
        t_bottom: 100.0,
        t_walls: 0.0,
        t_initial: 0.0,
        steady_tolerance: 0.1,
    }
}

/// A fresh directory under the system temp dir.
#[allow(dead_code)]
pub fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("sph-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run `sim` for `steps` steps (or until it stops) and finish it.
#[allow(dead_code)]
pub fn run_steps(sim: &mut Simulation, steps: u64) {
    sim.start().unwrap();
    for _ in 0..steps {
        sim.step().unwrap();
        if sim.resources.expect_mut::<Control>().stop.take().is_some() {
            break;
        }
    }
    sim.finish().unwrap();
}

/// An example scene from `cases/examples/` with `--set` overrides, and its fluid parameters.
#[allow(dead_code)]
pub fn fluid_example(
    name: &str,
    sets: &[(&str, &str)],
) -> (sph_cases::Scene<FluidScene>, FluidScene) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../cases/examples");
    let sets: Vec<(String, String)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let scene = sph_cases::load::<FluidScene>(&format!("{dir}/{name}"), &sets).unwrap();
    let p = scene.case.clone();
    (scene, p)
}

/// Where the particles that are not fluid (the walls' particles) are.
#[allow(dead_code)]
pub fn wall_positions(world: &World) -> Vec<DVec2> {
    world
        .query::<(&Position, Option<&Fluid>)>()
        .iter()
        .filter(|(_, f)| f.is_none())
        .map(|(x, _)| x.0)
        .collect()
}
