//! Periodic boundaries: a uniform flow in a periodic channel stays uniform, and the neighbour
//! search across the seam counts the same pairs as an explicitly tiled domain.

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
