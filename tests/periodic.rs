//! Periodic boundaries: a uniform flow in a periodic channel stays uniform, and the neighbour
//! search across the seam counts the same pairs as an explicitly tiled domain.

mod common;
use sph_engine::cell_grid::{CellGrid, Periodic, Periodicity};
use sph_engine::prelude::*;
use sph_systems::boundary::periodic::PeriodicPlugin;
use sph_systems::fluid::{
    FluidParams, FluidPlugin, Integrator, PressureGradient, PressureModel, TimeStepping,
};
use sph_systems::{NeighbourPlugin, NeighbourState};

const DX: f64 = 0.02;
const NX: usize = 20;
const NY: usize = 8;

fn channel(velocity: DVec2) -> Simulation {
    let mut sim = Simulation::new();
    sim.clock_mut().dt = 1e-4;
    let (w, h) = (NX as f64 * DX, NY as f64 * DX);
    let fluid = FluidPlugin {
        params: FluidParams {
            rho0: 1000.0,
            sound_speed: 20.0,
            gamma: 7,
            nu: 1e-6,
            artificial_viscosity: 0.0,
            wall_viscosity: 1.0,
            density_diffusion: 0.0,
            gravity: DVec2::ZERO,
            pressure: PressureModel::Absolute,
            pressure_gradient: PressureGradient::Symmetric,
            surface: h,
        },
        integrator: Integrator::Symplectic,
        stepping: TimeStepping {
            cfl: 0.4,
            adaptive: false,
            dt: sim.clock().dt,
            checked: true,
        },
        domain: (DVec2::ZERO, DVec2::new(w, h)),
        cspm_density_every: 0,
        density_rates: sph_systems::fluid::DensityRates::Fused,
    };
    for j in 0..NY {
        for i in 0..NX {
            let x = DVec2::new((i as f64 + 0.5) * DX, (j as f64 + 0.5) * DX);
            fluid.spawn(&mut sim.world, x, velocity, 1000.0, 1000.0 * DX * DX);
        }
    }
    sim.add_plugin(&PeriodicPlugin {
        periodicity: Periodicity {
            x: Some(Periodic::along_x(0.0, w)),
            y: Some(Periodic::along_y(0.0, h)),
        },
    })
    .unwrap();
    sim.add_plugin(&NeighbourPlugin {
        kernel: Kernel::with_support(KernelKind::Cubic, 2.5 * DX),
        static_particles: false,
        skin: 0.0, // exact lists: the pair counts are compared below
    })
    .unwrap();
    sim.add_plugin(&fluid).unwrap();
    sim
}

#[test]
fn uniform_flow_in_a_periodic_channel_stays_uniform() {
    let u = DVec2::new(1.0, 0.25);
    let mut sim = channel(u);
    // 0.5 s: every particle crosses the 0.4 m channel at least once.
    sim.run_until(0.5, |_| {}).unwrap();
    sim.finish().unwrap();
    let (w, h) = (NX as f64 * DX, NY as f64 * DX);
    for (x, v, rho, _) in sim
        .world
        .query::<(&Position, &Velocity, &Density, &Fluid)>()
        .iter()
    {
        // Every particle sees a full, uniform stencil: no force, no compression (to rounding).
        assert!((v.0 - u).length() < 1e-9, "velocity {:?}", v.0);
        assert!((rho.0 - 1000.0).abs() < 1e-9, "density {}", rho.0);
        assert!(
            x.0.x >= 0.0 && x.0.x < w && x.0.y >= 0.0 && x.0.y < h,
            "not wrapped: {:?}",
            x.0
        );
    }
    // The lattice moved as a whole: u t = (0.5, 0.125) m, i.e. 25 and 6.25 spacings.
    let moved = sim
        .world
        .query::<(&Position, &Fluid)>()
        .iter()
        .map(|(x, _)| x.0)
        .fold(DVec2::splat(f64::INFINITY), |m, x| m.min(x));
    // Lowest row: 0.01 + 0.125 = 0.135 m, i.e. 0.015 m modulo the 0.02 m spacing; the first
    // column: 0.01 + 0.5 = 0.51 m, i.e. 0.11 m modulo the 0.4 m channel, 0.01 m modulo dx.
    assert!((moved.y - 0.015).abs() < 1e-9, "lowest row at {moved:?}");
    assert!((moved.x - 0.01).abs() < 1e-9, "first column at {moved:?}");
}

#[test]
fn periodic_pairs_equal_those_of_the_tiled_domain() {
    let mut sim = channel(DVec2::ZERO);
    sim.start().unwrap();
    let ns = sim.resources.expect::<NeighbourState>();
    // Tile the lattice 3 x 3 without periodicity and count the neighbours of the middle copy.
    let (w, h) = (NX as f64 * DX, NY as f64 * DX);
    let base = ns.frame.positions.clone();
    let mut tiled = Vec::new();
    for ty in -1..=1 {
        for tx in -1..=1 {
            tiled.extend(
                base.iter()
                    .map(|p| *p + DVec2::new(tx as f64 * w, ty as f64 * h)),
            );
        }
    }
    let r = ns.radius;
    let list = CellGrid::build(&tiled, r).neighbour_list(&tiled, r);
    let middle = 4 * base.len();
    for i in 0..base.len() {
        assert_eq!(
            ns.list.of(i).len(),
            list.of(middle + i).len(),
            "particle {i}"
        );
    }
    // On a full lattice at k h = 2.5 dx each particle has 20 neighbours.
    assert!(ns.list.offsets.windows(2).all(|w| w[1] - w[0] == 20));
}

/// A channel periodic along x (one period, 1 m) with walls along its floor and ceiling that span
/// the period end to end, under `boundary`: the scene, built.
fn periodic_channel(boundary: &str) -> SimResult<Simulation> {
    use sph_cases::case::Case;
    use sph_cases::fluid_scene::FluidScene;
    let ron = format!(
        r#"Scene(
    case: fluid(
        dx: 0.05,
        blocks: [(min: (0.0, 0.0), max: (1.0, 0.3))],
        walls: [
            (points: [(0.0, 0.0), (1.0, 0.0)]),
            (points: [(1.0, 0.3), (0.0, 0.3)]),
        ],
        boundary: {boundary},
        fluid: (
            rho0: 1000.0, stiffness: sound_speed(10.0), nu: 1e-3, gravity: (0.0, 0.0),
            kernel: cubic, support_dx: 2.6, integrator: symplectic, time_step: adaptive(cfl: 0.2),
        ),
        periodic: (x: Some(0.0, 1.0)),
    ),
    dt: 1e-3, t_end: 0.01, frame_every: 10, stats_every: 10,
)"#
    );
    let scene = sph_cases::Scene::<FluidScene>::from_ron("channel.ron", &ron).unwrap();
    FluidScene::build(&scene)
}

/// Type I contours, dynamic rows (DBC and ghost-node) and type II ghost layers along walls that span a periodic
/// domain have no repeats across the seam: every two wall particles lie at least dx/2 apart by
/// the minimum image, and each row holds one particle per spacing of the period (20). Without
/// the minimum image the odd DBC rows, which include both ends, would put a particle on x = 0
/// and x = 1 alike (82 particles, two pairs on one spot), and type I contours one on each end.
#[test]
fn wall_rows_across_a_periodic_seam_have_no_repeats() {
    let periodicity = Periodicity {
        x: Some(Periodic::along_x(0.0, 1.0)),
        y: None,
    };
    for (boundary, per_row, rows) in [
        ("virtual_type_i(spacing_dx: 1.0)", 20, 2),
        ("dynamic()", 20, 4),
        ("dynamic(density: ghost_node)", 20, 4),
        ("virtual_type_ii(values: mirrored)", 20, 6),
    ] {
        let sim = periodic_channel(boundary).unwrap();
        let walls = common::wall_positions(&sim.world);
        assert_eq!(walls.len(), per_row * rows, "{boundary}");
        for (i, a) in walls.iter().enumerate() {
            for b in &walls[i + 1..] {
                let d = periodicity.delta(*a, *b).length();
                assert!(d > 0.5 * 0.05, "{boundary}: {a:?} and {b:?} are {d} apart");
            }
        }
    }
}

/// A moving wall whose foot stands on a fixed wall's end puts two contour particles on one
/// spot (each group dedupes only its own): the scene is refused, naming it.
#[test]
fn a_scene_with_two_particles_on_one_spot_is_refused() {
    use sph_cases::case::Case;
    use sph_cases::fluid_scene::FluidScene;
    let ron = r#"Scene(
    case: fluid(
        dx: 0.05,
        blocks: [(min: (0.0, 0.0), max: (1.0, 0.3))],
        walls: [
            (points: [(0.0, 0.0), (1.0, 0.0)]),
            (points: [(0.0, 0.3), (0.0, 0.0)],
             motion: piston(direction: (1.0, 0.0), amplitude: 0.02, period: 2.0)),
        ],
        boundary: virtual_type_i(),
        fluid: (
            rho0: 1000.0, stiffness: sound_speed(10.0), nu: 1e-3, gravity: (0.0, 0.0),
            kernel: cubic, support_dx: 2.6, integrator: symplectic, time_step: adaptive(cfl: 0.2),
        ),
    ),
    dt: 1e-3, t_end: 0.01, frame_every: 10, stats_every: 10,
)"#;
    let scene = sph_cases::Scene::<FluidScene>::from_ron("twice.ron", ron).unwrap();
    match FluidScene::build(&scene) {
        Err(SimError::Config { field, message }) => {
            assert_eq!(field, "walls");
            assert!(message.contains("one spot, (0.0"), "{message}");
        }
        Ok(_) => panic!("built"),
        Err(e) => panic!("{e}"),
    }
}
