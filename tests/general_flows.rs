//! Flows the paper does not have, at reduced size: the Taylor-Green vortex (viscous decay in a
//! periodic box, no walls) and Monaghan's elliptical drop (a free surface all round under strong
//! stretching), each with the particle shifting its built-in scene takes.

use sph_cases::case::Case;
use sph_cases::elliptical_drop::{exact_axes, measured_axes, EllipticalDrop};
use sph_cases::taylor_green::{decay_rate, TaylorGreen};
use sph_engine::prelude::*;

fn sets(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// The vortex at n a side to 1 s: the kinetic energy's decay rate over 0 < t <= 1 s.
fn vortex_decay(n: usize, shifting: &str) -> f64 {
    vortex_energy(n, &[("shifting", shifting)]).0
}

/// The same with other settings of the scene: the decay rate, and the largest relative
/// difference of the kinetic energy from the exact exp(-16 pi^2 nu t) at any logged step.
fn vortex_energy(n: usize, settings: &[(&str, &str)]) -> (f64, f64) {
    let n = n.to_string();
    let mut all = vec![("n", n.as_str()), ("t_end", "1.0")];
    all.extend_from_slice(settings);
    let scene = sph_cases::load::<TaylorGreen>("taylor-green", &sets(&all)).unwrap();
    let mut sim = TaylorGreen::build(&scene).unwrap();
    sim.start().unwrap();
    let energy = |sim: &Simulation| -> f64 {
        sim.world
            .query::<(&Velocity, &Mass, &Fluid)>()
            .iter()
            .map(|(v, m, _)| 0.5 * m.0 * v.0.length_squared())
            .sum()
    };
    let mut series = vec![(0.0, energy(&sim))];
    while sim.clock().time < 1.0 {
        sim.step().unwrap();
        if sim.clock().step.is_multiple_of(10) {
            series.push((sim.clock().time, energy(&sim)));
        }
    }
    let rate = 16.0 * std::f64::consts::PI.powi(2) * 0.01;
    let worst = series
        .iter()
        .map(|&(t, e)| (e / (series[0].1 * (-rate * t).exp()) - 1.0).abs())
        .fold(0.0, f64::max);
    (decay_rate(&series, 1.0).unwrap(), worst)
}

/// At 40 x 40 (Re = 100) the kinetic energy decays at 16 pi^2 nu within 5 %, the bound
/// at 50 x 50 (measured: +1.4 % here; +3.7 % at 50, -1.5 % at 100). Without the shifting the
/// particles' disorder at the stagnation points dissipates it: measured +32 % at 40 (+173 %
/// at 50), which this test's first half would catch.
#[test]
fn the_taylor_green_vortex_decays_at_the_viscous_rate() {
    let exact = 16.0 * std::f64::consts::PI.powi(2) * 0.01;
    let rate = vortex_decay(40, "Some(coefficient: 4.0)");
    assert!(
        (rate / exact - 1.0).abs() < 0.05,
        "decay rate {rate}, exact {exact}"
    );
    let unshifted = vortex_decay(40, "None");
    assert!(
        unshifted / exact - 1.0 > 0.15,
        "without shifting {unshifted}, exact {exact}"
    );
}

/// The transport-velocity formulation (Adami et al. 2013) in place of the shifting: at
/// 40 x 40 the decay rate within 5 % of 16 pi^2 nu (measured -0.8 %; -0.4 % at 50), and the
/// kinetic energy within 3 % of the exact one at every logged step (measured 1.2 %; at 30 a
/// side it is 23 % off). Without any regularisation the same scene decays 32 % too fast at 40 (the shifting
/// test's measure), which the second half checks.
#[test]
fn the_transport_velocity_keeps_the_vortex_at_the_viscous_rate() {
    let exact = 16.0 * std::f64::consts::PI.powi(2) * 0.01;
    let (rate, worst) = vortex_energy(
        40,
        &[("shifting", "None"), ("transport_velocity", "Some(())")],
    );
    assert!(
        (rate / exact - 1.0).abs() < 0.05,
        "decay rate {rate}, exact {exact}"
    );
    assert!(worst < 0.03, "kinetic energy off the exact by {worst}");
    let bare = vortex_decay(40, "None");
    assert!(
        bare / exact - 1.0 > 0.15,
        "without regularisation {bare}, exact {exact}"
    );
}

/// The drop at 25 particles across the radius, to 0.015 s: at 0.0076 s the semi-major axis
/// (from the second moments) within 1 % of the ODE's (measured +0.3 %), the area N dx^2 against
/// pi a b within 1 % (measured -0.1 %); at no logged step (every 10) two particles closer than
/// 0.5 dx (measured 0.56 dx at the closest; 0.41 dx at 20 across, where the rows the stretching
/// squeezes break up later: not asserted there); no divergence to the end.
#[test]
fn the_elliptical_drop_keeps_its_exact_shape_without_clumping() {
    let scene =
        sph_cases::load::<EllipticalDrop>("elliptical-drop", &sets(&[("n", "25")])).unwrap();
    let p = scene.case.clone();
    let dx = p.dx();
    let mut sim = EllipticalDrop::build(&scene).unwrap();
    sim.start().unwrap();
    let (mut closest, mut checked) = (f64::INFINITY, None);
    while sim.clock().time < scene.t_end {
        sim.step().unwrap();
        if sim.clock().step.is_multiple_of(scene.stats_every) {
            let s = sim.resources.expect::<Stats>();
            closest = closest.min(s.get("min_spacing_dx").unwrap());
        }
        let t = sim.clock().time;
        if checked.is_none() && t >= 0.0076 {
            let (moments, _, count) = measured_axes(&sim.world, dx);
            let (a, b) = exact_axes(p.radius, p.rate, t);
            let area = count as f64 * dx * dx / (std::f64::consts::PI * moments.0 * moments.1);
            checked = Some((moments.1 / b - 1.0, area - 1.0, a));
        }
    }
    let (b_err, area_err, _) = checked.unwrap();
    assert!(b_err.abs() < 0.01, "semi-major axis off by {b_err}");
    assert!(area_err.abs() < 0.01, "area off by {area_err}");
    assert!(closest >= 0.5, "two particles {closest} dx apart");
}

/// Water at rest in a tank with probes and named walls (cases/examples/tank-probes.ron: type II
/// mirrored ghosts, dx = 2.5 cm), after 0.5 s: each probe reads rho0 g (H - y) within 1 %
/// (measured 0.5 % low at mid-depth and by the floor, 0.4 % high by the surface), the thrust on
/// the left wall is rho0 g H^2 / 2 within 1 % (measured +0.2 %), pointing out of the tank, and
/// the floor carries the water's weight within 1 % (measured -0.4 %), with no shear on either.
/// It fails if the wall's normal is taken the wrong way (the thrust then points into the tank).
/// The same with the second-order fit (`fit: second`), which must read a linear field as well:
/// measured 0.5 % low at mid-depth and by the floor, 0.2 % low by the surface, thrust -0.5 %,
/// weight -0.4 %.
#[test]
fn probes_and_wall_forces_read_hydrostatics() {
    use sph_cases::fluid_scene::FluidScene;
    use sph_systems::probes::probe_keys;
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../cases/examples");
    for fit in ["first", "second"] {
        let scene = sph_cases::load::<FluidScene>(
            &format!("{dir}/tank-probes.ron"),
            &sets(&[("fit", fit)]),
        )
        .unwrap();
        let p = scene.case.clone();
        let mut sim = FluidScene::build(&scene).unwrap();
        sim.run_until(scene.t_end, |_| {}).unwrap();
        // The last stats step's values (stats every 20 steps).
        let stats = sim.resources.expect::<Stats>();
        let (rho, g, h, width) = (1000.0, 9.81, 0.5, 1.0);
        for (i, &(_, y)) in p.probes.iter().enumerate() {
            let [kp, ku, kv] = probe_keys(i);
            let read = stats.get(&kp).unwrap();
            let exact = rho * g * (h - y);
            assert!(
                (read / exact - 1.0).abs() < 0.01,
                "{fit}-order fit: probe {i} at y = {y}: {read} Pa, hydrostatic {exact}"
            );
            let speed = stats.get(&ku).unwrap().hypot(stats.get(&kv).unwrap());
            assert!(speed < 0.01, "{fit}-order fit: probe {i} reads {speed} m/s");
        }
        let thrust = stats.get("force_left_x").unwrap();
        let exact = -0.5 * rho * g * h * h;
        assert!(
            (thrust / exact - 1.0).abs() < 0.01,
            "{fit}-order fit: left wall: {thrust} N/m, hydrostatic {exact}"
        );
        let weight = stats.get("force_floor_y").unwrap();
        let exact = -rho * g * h * width;
        assert!(
            (weight / exact - 1.0).abs() < 0.01,
            "{fit}-order fit: floor: {weight} N/m, weight {exact}"
        );
        for k in ["force_left_viscous_y", "force_floor_viscous_x"] {
            let shear = stats.get(k).unwrap().abs();
            assert!(
                shear < 1e-3 * weight.abs(),
                "{fit}-order fit: {k} = {shear}"
            );
        }
        eprintln!(
            "{fit}-order fit: probes {:?}, thrust {:.4}, weight {:.4}",
            p.probes
                .iter()
                .enumerate()
                .map(|(i, &(_, y))| stats.get(&probe_keys(i)[0]).unwrap() / (rho * g * (h - y)))
                .collect::<Vec<_>>(),
            thrust / (-0.5 * rho * g * h * h),
            weight / (-rho * g * h * width)
        );
    }
}

/// Poiseuille's flow in a periodic channel under the cylinder's own fluid settings
/// (cases/cylinder.ron at D/dx = 10: the Wendland kernel at h = 2 dx, summation density,
/// shifting, no background pressure, mirrored no-slip ghosts), driven by the body force
/// 8 nu U / H^2 that holds it and started on its parabola. After 1 s:
/// - the mean speed of every tenth of the channel is within 1 % of U of the parabola's
///   (measured: within 0.15 %). Checked to fail: under the cylinder's former settings (the
///   cubic spline at h = 1.3 dx and a background pressure of 0.1 rho0 c0^2) the background
///   pressure acts on the sheared rows of particles and flattens the parabola within half a
///   second (the tenth next to the floor then reads 0.020 against 0.055 m/s; in the cylinder's
///   channel the centre fell from 0.295 to 0.23 m/s), which made the cylinder's drag 18 % low;
/// - the shear on the floor and the ceiling (the named walls' viscous force) is mu 4 U / H
///   within 5 %: a third of the cylinder's drag is viscous, so that keeps its share of the
///   drag's error under 2 %, inside the benchmark's 3 %. Measured +3.5 % (+2.3 % with the cubic
///   spline, whose first row of particles runs 1.8 % faster than the parabola: the ghosts' no
///   slip is not exact, and the fit through the wall's velocity reads it). Checked to fail: the
///   first-order fit about the wall point reads it 6.5 % low.
#[test]
fn the_cylinders_settings_keep_poiseuilles_parabola_and_its_wall_shear() {
    use sph_cases::cylinder::{Cylinder, HEIGHT};
    use sph_cases::fluid_scene::{self, PeriodicAxes};
    let scene = sph_cases::load::<Cylinder>("cylinder", &sets(&[])).unwrap();
    let c = scene.case.clone();
    let mut p = c.scene();
    let l = 0.3;
    // The floor and the ceiling only, across a periodic length l; no cylinder, no inlet.
    p.walls.truncate(2);
    p.walls[0].points = vec![(0.0, 0.0), (l, 0.0)];
    p.walls[1].points = vec![(l, HEIGHT), (0.0, HEIGHT)];
    p.blocks[0].max = (l, HEIGHT);
    p.open.clear();
    p.probes.clear();
    p.periodic = PeriodicAxes {
        x: Some((0.0, l)),
        y: None,
    };
    p.domain = Some(((0.0, 0.0), (l, HEIGHT)));
    let u = c.peak;
    p.fluid.gravity = (8.0 * c.fluid.nu * u / (HEIGHT * HEIGHT), 0.0);
    let parabola = |y: f64| 4.0 * u * y * (HEIGHT - y) / (HEIGHT * HEIGHT);
    let mut sim =
        fluid_scene::build_with_field(&p, scene.dt, 1, |x| (DVec2::new(parabola(x.y), 0.0), 0.0))
            .unwrap();
    sim.run_until(1.0, |_| {}).unwrap();
    let bands = 10;
    let (mut sum, mut n) = (vec![0.0; bands], vec![0usize; bands]);
    let mut exact = vec![0.0; bands];
    for (x, v, _) in sim.world.query::<(&Position, &Velocity, &Fluid)>().iter() {
        let b = ((x.0.y / HEIGHT * bands as f64) as usize).min(bands - 1);
        sum[b] += v.0.x;
        exact[b] += parabola(x.0.y);
        n[b] += 1;
    }
    for b in 0..bands {
        let (got, want) = (sum[b] / n[b] as f64, exact[b] / n[b] as f64);
        assert!(
            (got - want).abs() < 0.01 * u,
            "band {b} (y {:.3}-{:.3} m): mean u {got:.4} m/s, Poiseuille {want:.4}",
            b as f64 * HEIGHT / bands as f64,
            (b + 1) as f64 * HEIGHT / bands as f64
        );
    }
    // The fluid drags the floor along (+x) and the ceiling too.
    let shear = c.fluid.rho0 * c.fluid.nu * 4.0 * u / HEIGHT * l;
    let stats = sim.resources.expect::<Stats>();
    for wall in ["floor", "ceiling"] {
        let got = stats.get(&format!("force_{wall}_viscous_x")).unwrap();
        assert!(
            (got / shear - 1.0).abs() < 0.05,
            "{wall}: viscous force {got:.4e} N/m, Poiseuille's {shear:.4e}"
        );
    }
}
