//! Open boundaries (inlets and outlets with buffers of particles): what goes in comes out, the
//! particle set changes deterministically (the same log at 1 and 2 threads, a run resumed from a
//! frame continuing bit for bit), and the log keeps the id counter where the ids cannot tell it.

mod common;
use common::temp_dir;
use sph_cases::case::Case;
use sph_cases::fluid_scene::FluidScene;
use sph_engine::log::{LogReader, Recorder, RecorderOptions};
use sph_engine::prelude::*;
use sph_systems::open_boundary::{flux_key, lost_key};

const CHANNEL: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../cases/examples/channel-inflow.ron"
);

fn channel(t_end: f64) -> sph_cases::Scene<FluidScene> {
    let mut scene = sph_cases::load::<FluidScene>(CHANNEL, &[]).unwrap();
    scene.t_end = t_end;
    scene
}

/// Water at rest in a channel (periodic across, cases/examples/channel-inflow.ron), an inlet at
/// 1 m/s ramped up over 1 s and an outlet at p = 0: from t = 1.2 s to 2 s the flux out of the
/// outlet is the inlet's within 1 % on average (measured -0.0003 %; each stats step within
/// 0.8 %), and the fluid's mass stays within 1 % of its start (one row of 20 particles is 1 %;
/// measured at most one row off). It fails if the buffers lose or duplicate particles, or if the
/// outlet drains the fluid (a first version that counted only the buffer's particles read 0 at
/// some steps, and one without the ramp tore the fluid apart at its rarefaction).
#[test]
fn a_uniform_inflow_keeps_its_mass_flux() {
    let scene = channel(2.0);
    let mass0 = 200.0; // rho0 x the channel's area, kg/m
    let (mut n, mut sum_in, mut sum_out) = (0, 0.0, 0.0);
    let mut sim = FluidScene::build(&scene).unwrap();
    let every = scene.stats_every;
    let mut worst_mass: f64 = 0.0;
    while sim.clock().time < scene.t_end - 0.5 * sim.clock().dt {
        sim.step().unwrap();
        let c = sim.clock();
        if c.time > 1.2 && c.step.is_multiple_of(every) {
            let s = sim.stats();
            let (fin, fout) = (s.get(&flux_key(0)).unwrap(), s.get(&flux_key(1)).unwrap());
            assert!(
                (fout / fin - 1.0).abs() < 0.02,
                "t = {}: out {fout} kg/s, in {fin}",
                c.time
            );
            sum_in += fin;
            sum_out += fout;
            n += 1;
            worst_mass = worst_mass.max((s.get("mass").unwrap() / mass0 - 1.0).abs());
            assert_eq!(s.get(&lost_key(0)), Some(0.0));
        }
    }
    assert!(n > 10, "{n} stats steps in the window");
    assert!(
        (sum_out / sum_in - 1.0).abs() < 0.01,
        "mean flux out {} against in {}",
        sum_out / n as f64,
        sum_in / n as f64
    );
    assert!(
        (sum_in / n as f64 / 200.0 - 1.0).abs() < 1e-9,
        "the inlet's flux is rho0 U H"
    );
    assert!(
        worst_mass <= 0.0101,
        "the fluid's mass drifted by {worst_mass}"
    );
}

/// The channel at 1 and 2 threads gives the same log, byte for byte, and a run restored from a
/// frame in the middle (particles created and removed before it and after) ends as the run that
/// never stopped, bit for bit: the buffers' state is in the particles, the order of the changes is
/// the ids'.
#[test]
fn open_boundaries_are_deterministic_and_resume_bit_for_bit() {
    let scene = channel(0.6);
    let dir = temp_dir("open-boundaries");
    let run = |threads: usize, name: &str| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let path = dir.join(name);
        pool.install(|| {
            let mut sim = FluidScene::build(&scene).unwrap();
            sim.add_system(
                Stage::Record,
                Recorder::create(RecorderOptions {
                    path: path.clone(),
                    frame_every: 100,
                    stats_every: 20,
                    scene_name: "channel".into(),
                    scene_ron: String::new(),
                    point_cloud: None,
                })
                .unwrap(),
            );
            sim.run_until(scene.t_end, |_| {}).unwrap();
            sim.finish().unwrap();
            sim
        });
        path
    };
    let one = run(1, "one.mcap");
    let two = run(2, "two.mcap");
    assert_eq!(
        std::fs::read(&one).unwrap(),
        std::fs::read(&two).unwrap(),
        "the logs differ between 1 and 2 threads"
    );
    // Resume from frame 2 (step 200) to the same end.
    let log = LogReader::open(&two).unwrap();
    let frames = log.frames();
    let k = 2;
    let mut full = FluidScene::build(&scene).unwrap();
    full.run_until(scene.t_end, |_| {}).unwrap();
    let mut resumed = FluidScene::build(&scene).unwrap();
    let (world, clock) = log.load_world(resumed.registry(), k).unwrap();
    resumed.restore(world, clock);
    if let Some(next) = log.next_id(k).unwrap() {
        resumed.resources.insert(ParticleIds::starting_at(next));
    }
    resumed.run_until(scene.t_end, |_| {}).unwrap();
    assert_eq!(resumed.clock(), full.clock());
    let (a, b) = (
        full.registry().snapshot(&full.world),
        resumed.registry().snapshot(&resumed.world),
    );
    assert!(b.bit_equal(&a), "the resumed run differs");
    // Particles were created after the frame (new ids past the frame's largest).
    let largest = |w: &World| w.query::<&ParticleId>().iter().map(|i| i.0).max().unwrap();
    let (before, _) = log.load_world(full.registry(), k).unwrap();
    assert!(
        largest(&full.world) > largest(&before),
        "{} frames",
        frames.len()
    );
}

/// A frame records the id counter when it is past one more than the largest id (the newest
/// particles removed), and the reader gives it back; otherwise the frame has none.
#[test]
fn the_log_keeps_the_id_counter_past_removed_particles() {
    let dir = temp_dir("next-id");
    let path = dir.join("run.mcap");
    let mut sim = Simulation::new();
    for i in 0..3 {
        sim.world.spawn((Position(DVec2::new(i as f64, 0.0)),));
    }
    sim.clock_mut().dt = 1.0;
    sim.start().unwrap();
    // Two particles created, the newest then removed.
    let ids = sim.resources.expect_mut::<ParticleIds>();
    let (a, b) = (ids.allocate(), ids.allocate());
    sim.world.spawn((Position(DVec2::new(5.0, 0.0)), a));
    let e = sim.world.spawn((Position(DVec2::new(6.0, 0.0)), b));
    sim.world.despawn(e).unwrap();
    let mut rec = Recorder::create(RecorderOptions {
        path: path.clone(),
        frame_every: 1,
        stats_every: 1,
        scene_name: "ids".into(),
        scene_ron: String::new(),
        point_cloud: None,
    })
    .unwrap();
    rec.start(&mut sim.world, &mut sim.resources).unwrap();
    rec.finish(&mut sim.world, &mut sim.resources).unwrap();
    let log = LogReader::open(&path).unwrap();
    assert_eq!(log.next_id(0).unwrap(), Some(5));
}
