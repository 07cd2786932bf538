//! The dam break at reduced resolution: the surge front against Martin & Moyce and the
//! shallow-water bound, no particle outside the tank, exact mass, a still column that stays
//! still, free-surface marking, and logs that do not depend on the thread count.

mod common;
use common::temp_dir;
use sph_cases::dam_break::{build, figures, Boundary, DamBreak, Lattice};
use sph_cases::reference::martin_moyce_z;
use sph_engine::log::{Recorder, RecorderOptions};
use sph_engine::prelude::*;
use sph_systems::NeighbourState;

/// The built-in scene's parameters with the spacing of both treatments set to `dx`.
fn params(boundary: Boundary, dx: f64) -> DamBreak {
    let scene = sph_cases::load::<sph_cases::dam_break::DamBreak>("dam-break", &[]).unwrap();
    let mut p = scene.case.with_walls(boundary);
    p.dx = dx;
    p.snapshot_times.clear();
    p
}

/// Run to `t_end` at `dt`, checking after every step that no fluid particle is outside the
/// tank; returns the simulation (finished) and the most particles outside at any step.
fn run(p: &DamBreak, dt: f64, t_end: f64) -> (Simulation, usize) {
    let mut sim = build(p, dt, 10).unwrap();
    sim.start().unwrap();
    let mut outside = 0usize;
    while sim.clock().time < t_end - 0.5 * sim.clock().dt {
        sim.step().unwrap();
        let f = figures(p, &sim.world, None);
        outside = outside.max(f.outside);
    }
    sim.finish().unwrap();
    (sim, outside)
}

fn front(p: &DamBreak, sim: &Simulation) -> f64 {
    figures(p, &sim.world, sim.resources.get::<NeighbourState>()).front
}

/// At 0.2 s (T = 0.89) the front must have moved at least as far as Martin & Moyce measured,
/// less 10 % (the experiment's front lags that of an ideal fluid: the gate, friction; peers at
/// dx = 3 cm lead it by about 10 % at 0.4 s), and no farther than the shallow-water (Ritter)
/// front x = a + 2 sqrt(g H) t, which no real collapse outruns.
fn assert_front_in_bounds(p: &DamBreak, x: f64, t: f64) {
    let (tt, _) = sph_cases::dam_break::martin_moyce_variables(p, t, 0.0);
    let z_mm = martin_moyce_z(tt).expect("T inside the data");
    let lo = 0.9 * z_mm * p.column_width;
    let hi = sph_cases::dam_break::ritter_front(p, t);
    assert!(
        x >= lo && x <= hi,
        "{:?}: front at t = {t} s is {x:.3} m, outside [{lo:.3}, {hi:.3}]",
        p.boundary
    );
}

#[test]
fn the_front_at_0_2_s_lies_between_martin_moyce_and_the_shallow_water_bound() {
    for boundary in [Boundary::Geometric, Boundary::Dynamic] {
        // dx = 5 cm: 20 x 40 particles, a tenth of a second of wall time per treatment.
        let p = params(boundary, 0.05);
        let (sim, outside) = run(&p, 1e-4, 0.2);
        assert_front_in_bounds(&p, front(&p, &sim), sim.clock().time);
        assert_eq!(outside, 0, "{boundary:?}: particles left the tank");
    }
}

/// The other treatments the tank takes (along its four walls, as free-form scenes build them):
/// contour particles with their Lennard-Jones push and Lennard-Jones repulsive walls keep the
/// column in the tank and its front within the same bounds at 0.2 s. Type II mirrored ghosts
/// are left out: they let the column's foot through the floor at dx = 5.7 cm by 0.22 s (the
/// matrix reports it).
#[test]
fn other_treatments_hold_the_front_in_bounds() {
    use sph_cases::treatment::Treatment;
    for label in ["virtual_type_i+lj", "repulsive(lennard_jones)"] {
        let t: Treatment = sph_cases::matrix::treatments()
            .into_iter()
            .find(|t| t.label() == label)
            .unwrap();
        let mut p = params(Boundary::Dynamic, 0.05);
        p.boundary = t;
        p.check().unwrap();
        let (sim, outside) = run(&p, 1e-4, 0.2);
        assert_front_in_bounds(&p, front(&p, &sim), sim.clock().time);
        assert_eq!(outside, 0, "{label}: particles left the tank");
    }
}

#[test]
fn through_the_impact_no_particle_leaves_the_tank_and_mass_is_exact() {
    for boundary in [Boundary::Geometric, Boundary::Dynamic] {
        // dx = 8 cm (12 x 25), to t = 1 s: the surge hits the right wall at about 0.6 s.
        let p = params(boundary, 0.08);
        let mut sim = build(&p, 2e-4, 10).unwrap();
        let mass0: f64 = sim
            .world
            .query::<(&Mass, &Fluid)>()
            .iter()
            .map(|(m, _)| m.0)
            .sum();
        let n0 = sim.world.query::<&Fluid>().iter().len();
        sim.start().unwrap();
        let mut highest: f64 = 0.0;
        while sim.clock().time < 1.0 {
            sim.step().unwrap();
            let f = figures(&p, &sim.world, sim.resources.get::<NeighbourState>());
            assert_eq!(
                f.outside,
                0,
                "{boundary:?}: a particle left the tank at t = {}",
                sim.clock().time
            );
            highest = highest.max(f.runup);
        }
        sim.finish().unwrap();
        let mass1: f64 = sim
            .world
            .query::<(&Mass, &Fluid)>()
            .iter()
            .map(|(m, _)| m.0)
            .sum();
        assert_eq!(sim.world.query::<&Fluid>().iter().len(), n0);
        assert_eq!(
            mass0.to_bits(),
            mass1.to_bits(),
            "{boundary:?}: mass changed"
        );
        // The surge did reach and climb the right wall (the test would pass on a frozen tank).
        assert!(highest > 0.5, "{boundary:?}: run-up only {highest} m");
    }
}

#[test]
fn a_still_column_between_geometric_walls_stays_still() {
    // The column fills the tank's width: hydrostatic, nothing should move. Without the wall
    // images (the paper's recipe) this column collapses into its corners within 0.2 s.
    let mut p = params(Boundary::Geometric, 0.05);
    p.tank_width = p.column_width;
    p.lattice = Lattice::Centred;
    let (sim, _) = run(&p, 1e-4, 0.3);
    let f = figures(&p, &sim.world, None);
    let scale = (p.g() * p.column_height).sqrt();
    // 2 % of sqrt(g H) (0.09 m/s): the acoustic noise of the start (the first row's half
    // spacing to the wall, Euler's growth) stays below it; a column that collapses or leaks
    // reaches several m/s.
    assert!(
        f.max_speed < 0.02 * scale,
        "max speed {} m/s after 0.3 s",
        f.max_speed
    );
}

#[test]
fn the_free_surface_is_the_top_row_of_a_still_column() {
    let mut p = params(Boundary::Geometric, 0.05);
    p.tank_width = p.column_width;
    p.lattice = Lattice::Centred;
    let mut sim = build(&p, 1e-4, 10).unwrap();
    sim.start().unwrap();
    let top = p.column_height - 0.5 * p.dx;
    for (x, s, _) in sim
        .world
        .query::<(&Position, &FreeSurface, &Fluid)>()
        .iter()
    {
        let on_top = (x.0.y - top).abs() < 1e-9;
        assert_eq!(
            s.on_surface, on_top,
            "particle at {:?} (div r = {:.3}): marked {} (walls and floor are no free surface)",
            x.0, s.divergence, s.on_surface
        );
    }
}

#[test]
fn logs_are_identical_at_one_and_two_threads() {
    let dir = temp_dir("dam-threads");
    for boundary in [Boundary::Geometric, Boundary::Dynamic] {
        let p = params(boundary, 0.08);
        let mut files = Vec::new();
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let path = dir.join(format!("{boundary:?}-{threads}.mcap"));
            pool.install(|| {
                let mut sim = build(&p, 2e-4, 10).unwrap();
                let rec = Recorder::create(RecorderOptions {
                    path: path.clone(),
                    frame_every: 100,
                    stats_every: 10,
                    scene_name: "dam-break".into(),
                    scene_ron: String::new(),
                    point_cloud: None,
                })
                .unwrap();
                sim.add_system(Stage::Record, rec);
                common::run_steps(&mut sim, 1500);
            });
            files.push(std::fs::read(&path).unwrap());
        }
        assert!(
            files[0] == files[1],
            "{boundary:?}: the MCAP files differ between 1 and 2 threads"
        );
    }
}

/// The continuity rates computed in the momentum pass are those of the Continuity system: the
/// same terms, summed in another order (the momentum pass sums two pairs at a time in SIMD
/// lanes), so equal to rounding. Dynamic boundaries: rates of boundary rows too, delta-SPH, two
/// passes per step. After one step the rates agree to 1e-14 of the largest (measured 3.4e-13
/// of 547, 6e-16: the last bit); after 1,000 steps the positions to 1e-10 m (measured 3.3e-13
/// m). A fused pass that dropped a term (the diffusion, the images, the boundary rows) would
/// differ by far more.
#[test]
fn continuity_fused_into_the_momentum_pass_changes_nothing() {
    let p = params(Boundary::Dynamic, 0.08);
    let state = |fused: bool, steps: usize| {
        let mut sim = sph_cases::dam_break::build_with(&p, 2e-4, 10, fused).unwrap();
        common::run_steps(&mut sim, steps as u64);
        let v: Vec<(DVec2, f64)> = sim
            .world
            .query::<(&Position, &DensityRate)>()
            .iter()
            .map(|(x, d)| (x.0, d.0))
            .collect();
        v
    };
    let (a, b) = (state(false, 1), state(true, 1));
    let largest = a.iter().map(|s| s.1.abs()).fold(0.0, f64::max);
    let rate_gap = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x.1 - y.1).abs())
        .fold(0.0, f64::max);
    let (a, b) = (state(false, 1000), state(true, 1000));
    let pos_gap = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x.0 - y.0).length())
        .fold(0.0, f64::max);
    assert!(
        largest > 0.0 && rate_gap <= 1e-14 * largest,
        "rates differ by {rate_gap:e} (largest {largest:e})"
    );
    assert!(
        pos_gap <= 1e-10,
        "positions differ by {pos_gap:e} m after 1000 steps"
    );
}

#[test]
fn the_wall_viscosity_factor_acts_between_fluid_and_boundary_particles_only() {
    // dx = 5 cm to 0.2 s, as the front test. Without viscosity at the walls the floor holds the
    // surge back less: its front must be ahead (at full resolution 2.318 m against 2.304 m at
    // 0.4 s), and by more than rounding (the factor must reach the pair sums).
    let mut p = params(Boundary::Dynamic, 0.05);
    let (sim, _) = run(&p, 1e-4, 0.2);
    let with = front(&p, &sim);
    p.dynamic_mut().unwrap().wall_viscosity = 0.0;
    let (sim, _) = run(&p, 1e-4, 0.2);
    let without = front(&p, &sim);
    assert!(
        without > with + 1e-4,
        "front without wall viscosity {without:.5} m, with {with:.5} m"
    );
    // A negative factor is refused, naming the field.
    p.dynamic_mut().unwrap().wall_viscosity = -1.0;
    let (field, _) = p.check().unwrap_err();
    assert_eq!(field, "boundary.dynamic.wall_viscosity");
}

/// The resolution study's spacings are checked as the scene's own: a spacing that gives no
/// particle, or more than the engine takes, or one listed twice, is refused naming `sweep_dx`.
#[test]
fn bad_sweep_spacings_are_refused() {
    let mut p = params(Boundary::Geometric, 0.0286);
    assert!(p.check().is_ok());
    for bad in [0.0, -0.01, 5.0, 1e-4, f64::NAN, 0.02] {
        p.sweep_dx = vec![0.02, bad];
        let (field, msg) = p.check().unwrap_err();
        assert_eq!(field, "sweep_dx", "{bad}: {msg}");
    }
}

/// The front is compared with Martin & Moyce's series of the column's own aspect ratio: a
/// square column (n^2 = 1) with the n^2 = 1 points, none for a ratio the data do not cover.
#[test]
fn the_front_is_compared_with_the_series_of_its_aspect_ratio() {
    use sph_cases::dam_break::front_against_martin_moyce;
    use sph_cases::reference::martin_moyce_front;
    let mut p = params(Boundary::Geometric, 0.0286);
    // A front moving at 1 m/s from x = a, sampled finely.
    let front: Vec<(f64, f64)> = (0..=2000)
        .map(|i| (i as f64 * 1e-3, 1.0 + i as f64 * 1e-3))
        .collect();
    let ts = |n2: f64| -> Vec<f64> {
        martin_moyce_front(n2)
            .iter()
            .map(|m| m.t)
            .filter(|t| (0.5..=2.5).contains(t))
            .collect()
    };
    let got = |p: &DamBreak| -> Vec<f64> {
        front_against_martin_moyce(p, &front, 0.5, 2.5)
            .iter()
            .map(|c| c.0)
            .collect()
    };
    assert_eq!(got(&p), ts(2.0), "the built-in column, n^2 = 2");
    p.column_height = p.column_width;
    let square = got(&p);
    assert!(!square.is_empty());
    assert_eq!(square, ts(1.0), "a square column, n^2 = 1");
    p.column_height = 0.5 * p.column_width;
    assert!(got(&p).is_empty(), "no data for n^2 = 0.5");
}
