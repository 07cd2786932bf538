//! Modified dynamic boundary particles (mDBC, `density: ghost_node`): the walls take the
//! fluid's density from their ghost nodes, so that under still water they carry the hydrostatic
//! pressure continued through the wall and the water rests on the wall line, where the
//! continuity walls (DBC) hold it off by the pressure they build up.

use sph_cases::dam_break::{build, Boundary, DamBreak};
use sph_engine::prelude::*;
use sph_systems::boundary::dynamic_boundary::BoundaryDensityModel;

/// A pool 1 m wide and 0.5 m deep at rest in a 1 m x 1 m tank of dynamic walls, dx = 5 cm.
fn pool(density: BoundaryDensityModel) -> DamBreak {
    let scene = sph_cases::load::<sph_cases::dam_break::DamBreak>("dam-break", &[]).unwrap();
    let mut p = scene.case.with_walls(Boundary::Dynamic);
    p.tank_width = 1.0;
    p.tank_height = 1.0;
    p.column_width = 1.0;
    p.column_height = 0.5;
    p.dx = 0.05;
    p.dynamic_mut().unwrap().density = density;
    p.snapshot_times.clear();
    p
}

/// Runs the pool for `t_end` s; returns (the floor particles' pressures against hydrostatic
/// rho0 g (H - y) under the middle half, as the largest relative difference; the mean height of
/// the lowest fluid row above the wall line there, in spacings; the fastest fluid particle).
fn settle(p: &DamBreak, t_end: f64) -> (f64, f64, f64) {
    let mut sim = build(p, 1e-4, 100).unwrap();
    sim.start().unwrap();
    while sim.clock().time < t_end {
        sim.step().unwrap();
    }
    sim.finish().unwrap();
    let (g, rho0, h, dx) = (p.g(), p.fluid.rho0, p.column_height, p.dx);
    let mut worst: f64 = 0.0;
    for (x, pr, _) in sim
        .world
        .query::<(&Position, &Pressure, &DynamicBoundary)>()
        .iter()
    {
        if x.0.y < 0.0 && (0.25..=0.75).contains(&x.0.x) {
            let hydro = rho0 * g * (h - x.0.y);
            worst = worst.max((pr.0 - hydro).abs() / hydro);
        }
    }
    let fluid: Vec<DVec2> = sim
        .world
        .query::<(&Position, &Fluid)>()
        .iter()
        .map(|(x, _)| x.0)
        .collect();
    let low: Vec<f64> = fluid
        .iter()
        .filter(|x| x.y < dx && (0.25..=0.75).contains(&x.x))
        .map(|x| x.y)
        .collect();
    let mean = low.iter().sum::<f64>() / low.len() as f64;
    let vmax = sim
        .world
        .query::<(&Velocity, &Fluid)>()
        .iter()
        .map(|(v, _)| v.0.length())
        .fold(0.0, f64::max);
    (worst, mean / dx, vmax)
}

/// After 2 s at rest the ghost-node floor carries rho0 g (H - y) at its particles' depths to
/// 2 % (measured 1.0 % at 2 s; 0.18 % at 1 s and 0.82 % at 3 s: the pool's small sloshing
/// swings it; the continuity walls, 73 % at 1 s: their pressure is what the fluid pressing into
/// them builds), the water rests on the wall line (its lowest row half a spacing above it,
/// within 0.05 dx: measured 0.498 dx) and stays still (under 1 % of sqrt(g H) = 2.2 m/s:
/// measured 0.0041 m/s). Checked to fail: with the staggered rows of the continuity walls
/// (their second row half a spacing deeper than the lattice's) the continued pressure pushes
/// the fluid off (at 1 s: 13.6 % off hydrostatic, lowest row at 0.667 dx, 0.069 m/s).
#[test]
fn ghost_node_walls_carry_the_hydrostatic_pressure() {
    let (worst, low, vmax) = settle(&pool(BoundaryDensityModel::GhostNode), 2.0);
    assert!(worst < 0.02, "floor pressure off hydrostatic by {worst}");
    assert!((low - 0.5).abs() < 0.05, "lowest row at {low} dx");
    assert!(vmax < 0.022, "fluid moving at {vmax} m/s");
    let (dbc, _, _) = settle(&pool(BoundaryDensityModel::Continuity), 2.0);
    assert!(
        dbc > 0.1,
        "the continuity walls' pressure: {dbc} off hydrostatic"
    );
}
