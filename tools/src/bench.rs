//! `sph bench`: particle-steps per second of a case at growing particle counts.

use crate::run::{build, execute};
use crate::Failure;
use clap::Args;
use sph_cases::{load_scene, Case};

#[derive(Args, Clone)]
pub struct BenchArgs {
    /// Case to measure.
    #[arg(default_value = "heat-plate")]
    pub scene: String,
    /// Simulated time per measurement, s (the heat plate runs this long, steady state or not).
    #[arg(long, default_value_t = 0.05)]
    pub duration: f64,
    /// Steps per measurement for fluid cases.
    #[arg(long, default_value_t = 200)]
    pub steps: u64,
    /// Override a scene field, as for `sph run`.
    #[arg(long = "set", value_parser = sph_engine::scene::parse_set)]
    pub sets: Vec<(String, String)>,
}

fn print_row(o: &crate::run::RunOutcome) {
    println!(
        "{:>10} {:>10} {:>10.3} {:>14.0} {:>18.4e}",
        o.total,
        o.steps,
        o.wall_s,
        o.steps as f64 / o.wall_s,
        o.all_particle_steps_per_s()
    );
}

/// Build, start and run one scene of the series and print its row; a diverged run is an error
/// (its speed would not be that of the scene).
fn measure(sc: &sph_cases::Scene) -> Result<(), Failure> {
    let mut sim = build(sc)?;
    sim.start()?;
    let o = execute(sim, sc, false)?;
    if let Some(e) = &o.error {
        return Err(Failure::other(format!("the benchmark run diverged: {e}")));
    }
    print_row(&o);
    Ok(())
}

pub fn bench(args: BenchArgs) -> Result<(), Failure> {
    let (scene, _) = load_scene(&args.scene, &args.sets).map_err(Failure::input)?;
    println!(
        "{} on {} threads",
        scene.case.name(),
        rayon::current_num_threads()
    );
    println!(
        "{:>10} {:>10} {:>10} {:>14} {:>18}",
        "particles", "steps", "wall_s", "steps/s", "particle-steps/s"
    );
    println!("(particles: all, boundary included, as PySPH and DualSPHysics count them)");
    match &scene.case {
        Case::StillWater(p) => {
            // The scene as given (the built-in: modified pressure; `--set pressure=absolute`
            // for the ordinary formulation), at dx, dx/2, dx/4 over the same tank: 1x, 4x, 16x
            // the particles. dt shrinks with dx (the CFL bound does); a step's cost does not
            // depend on it. Each size runs `steps` steps.
            for refine in [1usize, 2, 4] {
                let mut p = p.clone();
                p.nx *= refine;
                p.ny *= refine;
                p.dx /= refine as f64;
                let mut sc = scene.clone();
                sc.case = Case::StillWater(p);
                sc.dt = scene.dt / refine as f64;
                sc.t_end = sc.dt * args.steps as f64;
                measure(&sc)?;
            }
        }
        Case::DamBreak(p) => {
            // The scene's treatment at dx, dx/2, dx/4: 1x, 4x, 16x the particles; dt (and the
            // dynamic treatment's largest step, which it then takes) shrink with dx. Each size
            // runs `steps` steps from the release.
            for refine in [1usize, 2, 4] {
                let mut p = p.clone();
                p.geometric.dx /= refine as f64;
                p.dynamic.dx /= refine as f64;
                let mut sc = scene.clone();
                sc.dt = scene.dt / refine as f64;
                p.dynamic.dt_max = sc.dt;
                sc.case = Case::DamBreak(p);
                sc.t_end = sc.dt * args.steps as f64;
                measure(&sc)?;
            }
        }
        Case::Cavity(p) => {
            // The scene's cavity at n and 2n particles a side, about `steps` steps each (the
            // adaptive step is taken from the start; steady-state stop off).
            for refine in [1usize, 2] {
                let mut p = p.clone();
                p.n *= refine;
                p.steady_tolerance = 1e-300;
                let mut sc = scene.clone();
                sc.case = Case::Cavity(p);
                let mut sim = build(&sc)?;
                sim.start()?;
                sc.t_end = sim.clock().dt * args.steps as f64;
                let o = execute(sim, &sc, false)?;
                if let Some(e) = &o.error {
                    return Err(Failure::other(format!("the benchmark run diverged: {e}")));
                }
                print_row(&o);
            }
        }
        Case::Fluid(p) => {
            // The scene at dx, dx/2, dx/4 (1x, 4x, 16x the particles), dt scaled with dx,
            // `steps` steps each from the start.
            for refine in [1usize, 2, 4] {
                let mut p = p.clone();
                p.dx /= refine as f64;
                let mut sc = scene.clone();
                sc.dt = scene.dt / refine as f64;
                sc.case = Case::Fluid(p);
                sc.t_end = sc.dt * args.steps as f64;
                measure(&sc)?;
            }
        }
        Case::HeatPlate(p) => {
            for n_p in [25, 50, 100, 200] {
                let mut p = p.clone();
                p.n_p = n_p;
                p.steady_tolerance = 1e-300; // measure a fixed number of steps
                let mut sc = scene.clone();
                sc.case = Case::HeatPlate(p);
                // The Euler bound of the heat stencil scales as dx^2: shrink dt past n_p = 50.
                // The cost of a step does not depend on dt.
                sc.dt = scene.dt * (50.0 / n_p as f64).powi(2).min(1.0);
                sc.t_end = args.duration;
                measure(&sc)?;
            }
        }
    }
    Ok(())
}
