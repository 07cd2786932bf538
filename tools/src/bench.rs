//! `sph bench`: particle-steps per second of a case at growing particle counts.

use crate::progress::Bar;
use clap::Args;
use sph_cases::runner::{execute, RunOutcome};
use sph_cases::{AnyScene, Failure, Registry};

#[derive(Args, Clone)]
pub struct BenchArgs {
    /// Case to measure (a built-in case or a scene file).
    #[arg(default_value = "heat-plate")]
    pub scene: String,
    /// Steps per measurement (the heat plate runs 0.05 s of simulated time instead).
    #[arg(long, default_value_t = 200)]
    pub steps: u64,
    /// Override a scene field, as for `sph run`.
    #[arg(long = "set", value_parser = sph_engine::scene::parse_set)]
    pub sets: Vec<(String, String)>,
}

fn print_row(o: &RunOutcome) {
    let r = &o.record;
    println!(
        "{:>10} {:>10} {:>10.3} {:>14.0} {:>18.4e}",
        r.total,
        r.steps,
        r.wall_s,
        r.steps as f64 / r.wall_s,
        r.all_particle_steps_per_s()
    );
}

/// Build, start and run one scene of the series (no log) and print its row; a diverged run is
/// an error (its speed would not be that of the scene).
fn measure(sc: &dyn AnyScene) -> Result<(), Failure> {
    let mut sim = sc.build()?;
    sim.start()?;
    // No bar, but Ctrl-C and SIGTERM stop the run as they stop `sph run`.
    let o = execute(sim, sc.t_end(), &Bar::new(false))?;
    if o.interrupted() {
        return Err(Failure::interrupted());
    }
    if let Some(e) = &o.error {
        return Err(Failure::other(format!("the benchmark run diverged: {e}")));
    }
    print_row(&o);
    Ok(())
}

pub fn bench(registry: &Registry, args: BenchArgs) -> Result<(), Failure> {
    let (scene, _) = registry.load(&args.scene, &args.sets)?;
    println!(
        "{} on {} threads",
        scene.case_name(),
        rayon::current_num_threads()
    );
    println!(
        "{:>10} {:>10} {:>10} {:>14} {:>18}",
        "particles", "steps", "wall_s", "steps/s", "particle-steps/s"
    );
    println!("(particles: all, boundary included, as PySPH and DualSPHysics count them)");
    for sc in scene.bench(args.steps) {
        measure(sc.as_ref())?;
    }
    Ok(())
}
