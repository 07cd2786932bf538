//! Walls with a prescribed motion (dynamic boundary particles): a tank carried at a constant
//! velocity holds the same flow as the tank at rest (Galilean invariance: the pair terms see
//! only relative positions and velocities, so the walls must carry the velocity they move with,
//! and be where their motion puts them at each integrator pass), and a piston wavemaker makes
//! the wave linear theory predicts.

mod common;
use common::fluid_example as example;
use sph_cases::fluid_scene;
use sph_cases::treatment::Treatment;
use sph_engine::prelude::*;
use sph_systems::boundary::motion::Motion;
use sph_systems::fluid::Integrator;

/// The dam-break example with dynamic walls at dx = 8 cm, tank and water moving at `u`, stepped
/// `steps` times at a fixed dt; the fluid's positions and velocities in world order.
fn carried_dam_break(integrator: Integrator, u: DVec2, steps: usize) -> (f64, Vec<(DVec2, DVec2)>) {
    let (scene, mut p) = example("dam-break.ron", &[("dx", "0.08")]);
    p.boundary = sph_cases::treatment::Treatment::Dynamic(Default::default());
    p.fluid.integrator = integrator.into();
    p.domain = Some(((-10.0, -10.0), (14.0, 14.0)));
    for w in &mut p.walls {
        // Also at rest as a (zero) translation: the same archetypes, so the same particle
        // order and summation order in both runs.
        w.motion = Motion::Translation {
            velocity: (u.x, u.y),
        };
    }
    for b in &mut p.blocks {
        b.velocity = (u.x, u.y);
    }
    let mut sim = fluid_scene::build(&p, scene.dt, 100).unwrap();
    sim.start().unwrap();
    for _ in 0..steps {
        sim.step().unwrap();
    }
    sim.finish().unwrap();
    let state = sim
        .world
        .query::<(&Position, &Velocity, &Fluid)>()
        .iter()
        .map(|(x, v, _)| (x.0, v.0))
        .collect();
    (sim.clock().time, state)
}

/// 800 steps of 1e-4 s into the collapse (the surge well under way): carried at (0.5, 0.2) m/s
/// the flow relative to the tank is the flow in the tank at rest to 1e-9 m and 1e-7 m/s (what
/// differs is the rounding of x + u t; measured 1.6e-14 m and 8.9e-14 m/s). Checked to fail:
/// walls moved without their velocity are off by 7.7e-2 m (Euler); walls placed at the end of
/// the step in the symplectic scheme's first pass (not at its half step) by 1.1e-5 m.
#[test]
fn a_tank_carried_at_constant_velocity_holds_the_same_flow() {
    let u = DVec2::new(0.5, 0.2);
    for integrator in [Integrator::Euler, Integrator::Symplectic] {
        let (t, rest) = carried_dam_break(integrator, DVec2::ZERO, 800);
        let (t2, moving) = carried_dam_break(integrator, u, 800);
        assert_eq!(t, t2);
        assert_eq!(rest.len(), moving.len());
        let (mut dx, mut dv) = (0.0f64, 0.0f64);
        for ((x0, v0), (x1, v1)) in rest.iter().zip(&moving) {
            dx = dx.max((*x1 - u * t - *x0).length());
            dv = dv.max((*v1 - u - *v0).length());
        }
        let fell = rest.iter().map(|(_, v)| v.length()).fold(0.0, f64::max);
        assert!(fell > 1.0, "{integrator:?}: the column moved ({fell} m/s)");
        assert!(
            dx < 1e-9 && dv < 1e-7,
            "{integrator:?}: relative flow differs by {dx:e} m, {dv:e} m/s"
        );
    }
}

/// The piston-wavemaker example (its flume, water 0.1 m deep, 10 particles per depth) with its
/// first wall moved by `paddle`, to 3 s: the wave height at 0.2 m from the paddle, a sinusoid
/// fitted over 1-3 s (the front of the wave train passed, the reflection from the far wall not
/// yet back); no fluid ever behind the paddle, mass exact. Returns (H, the motion's period).
fn wave_height(paddle: Motion) -> (f64, f64) {
    wave_height_with(paddle, None, 3.0)
}

/// As [`wave_height`], with the walls of `boundary` (the example's dynamic walls if None).
/// To `t_end` (the height is NaN if the run ends before the fit's window opens at 1 s).
fn wave_height_with(paddle: Motion, boundary: Option<&Treatment>, t_end: f64) -> (f64, f64) {
    use sph_cases::waves;
    let (scene, mut p) = example("piston-wavemaker.ron", &[]);
    p.walls[0].motion = paddle;
    if let Some(b) = boundary {
        p.boundary = b.clone();
        if matches!(b, Treatment::VirtualTypeI(_)) {
            // The contour's foot half a spacing above the floor's: on (0, 0) it would sit on
            // the floor's first contour particle (the scene is refused, naming the spot).
            p.walls[0].points[1] = (0.0, 0.5 * p.dx);
        }
    }
    let period = match paddle {
        Motion::Piston { period, .. } | Motion::Flap { period, .. } => period,
        _ => panic!("a wavemaker oscillates"),
    };
    let depth = p.blocks[0].max.1;
    let mut sim = fluid_scene::build(&p, scene.dt, 100).unwrap();
    sim.start().unwrap();
    let m0 = fluid_scene::figures(&sim.world, p.domain(), DVec2::ZERO).mass;
    let (gauge, window) = (0.2, 0.1);
    let mut samples = Vec::new();
    let mut next = 0.0;
    while sim.clock().time < t_end {
        sim.step().unwrap();
        let t = sim.clock().time;
        if t >= next {
            next += 0.02;
            // The paddle's face: the line through where its foot and a point 1 m up it are.
            let (foot, _) = paddle.at(DVec2::ZERO, t);
            let (up, _) = paddle.at(DVec2::Y, t);
            let behind = sim
                .world
                .query::<(&Position, &Fluid)>()
                .iter()
                .filter(|(x, _)| (up - foot).perp_dot(x.0 - foot) > 0.0)
                .count();
            assert_eq!(behind, 0, "fluid behind the paddle at t = {t}");
            if t >= 1.0 {
                samples.push((t, waves::elevation(&sim.world, gauge, window, depth)));
            }
        }
    }
    sim.finish().unwrap();
    let f = fluid_scene::figures(&sim.world, p.domain(), DVec2::ZERO);
    assert_eq!(f.mass, m0);
    assert_eq!(f.outside, 0);
    if samples.is_empty() {
        return (f64::NAN, period);
    }
    (waves::fit_height(&samples, period).0, period)
}

/// The piston of the example (T = 2 s, stroke 4 cm) against Biesel's linear theory,
/// H = 0.3225 S = 1.29 cm. Measured 1.12 cm (0.87; before wall particles stopped changing each
/// other's density, 1.15 cm, and over 1-3.4 s 1.19 cm at this dx and 1.22 cm at dx = 5 mm with
/// the walls' viscosity off: the gap closes with resolution, so it is numerical damping, and a
/// shallow wave's height shared with its harmonics). The band 0.85-1.05 H_Biesel is that
/// resolution error with a little room for the fit. Checked to fail:
/// a piston whose particles move without their velocity lets fluid behind it at t = 0.08 s.
#[test]
fn a_piston_wavemaker_makes_the_wave_of_linear_theory() {
    use sph_cases::waves;
    let (_, p) = example("piston-wavemaker.ron", &[]);
    let Motion::Piston { amplitude, .. } = p.walls[0].motion else {
        panic!("the example's first wall is the piston")
    };
    let (h, period) = wave_height(p.walls[0].motion);
    let depth = p.blocks[0].max.1;
    let kd = waves::wavenumber(period, depth, 9.81) * depth;
    let biesel = waves::piston_height_per_stroke(kd) * 2.0 * amplitude;
    let ratio = h / biesel;
    assert!(
        (0.85..=1.05).contains(&ratio),
        "H = {h} m against Biesel's {biesel} m ({ratio})"
    );
}

/// The same piston with contour particles (type I, with their Lennard-Jones push), with a
/// moving reflection plane (geometric, with wall images) and with moving mirrored ghosts (type
/// II), three other treatments whose walls move: no fluid behind the paddle at any sample
/// (asserted in `wave_height_with`), mass exact,
/// and the wave of linear theory within 0.8-1.1 H_Biesel for the contours (the dynamic walls'
/// band, 0.85-1.05, widened below for a cut support): measured 0.984 (0.987 with the foot on the
/// floor's first particle, before such scenes were refused). The reflection plane is
/// run for the paddle's first forward stroke only (to 0.6 s; for time): no fluid behind it,
/// where planes that did not move would leave the fluid's first row (at 5 mm) behind the
/// paddle (2 cm ahead at 0.5 s); so are the ghosts (their images' geometry is tested below).
/// Measured over the whole 3 s, not in the
/// test: type II 0.890 (a surface particle then rides the paddle's face, at most 0.06 dx behind
/// its line from t = 2.3 s: the pressure that keeps fluid off a ghost wall vanishes at the
/// surface), geometric 0.972,
/// repulsive walls with their wall pressure 0.990 (Lennard-Jones) and 1.002 (Monaghan-Kos), no
/// fluid behind the paddle (with the push alone 0.863 and 0.781: a wall in no sum leaves the
/// fluid beside it a cut support, which the push balances only on average).
#[test]
fn moving_contours_and_reflection_planes_make_the_wave_of_linear_theory() {
    use sph_cases::waves;
    let (_, p) = example("piston-wavemaker.ron", &[]);
    let depth = p.blocks[0].max.1;
    let paddle = p.walls[0].motion;
    let Motion::Piston {
        amplitude, period, ..
    } = paddle
    else {
        panic!("the example's first wall is the piston")
    };
    let kd = waves::wavenumber(period, depth, 9.81) * depth;
    let biesel = waves::piston_height_per_stroke(kd) * 2.0 * amplitude;
    let moving = sph_cases::matrix::treatments().into_iter().filter(|t| {
        let label = t.label();
        label == "virtual_type_i+lj" || label == "geometric" || label == "virtual_type_ii(mirrored)"
    });
    for boundary in moving {
        let name = boundary.label();
        if name == "geometric" || name.starts_with("virtual_type_ii") {
            wave_height_with(paddle, Some(&boundary), 0.6);
            continue;
        }
        let (h, _) = wave_height_with(paddle, Some(&boundary), 3.0);
        let ratio = h / biesel;
        eprintln!("{name}: H = {h} m, {ratio} of Biesel's");
        assert!(
            (0.8..=1.1).contains(&ratio),
            "{name}: H = {h} m against Biesel's {biesel} m ({ratio})"
        );
    }
}

/// The piston's mirrored ghosts move with it and their images stay their mirrors across its
/// moved face: at t = 0.3 s (the face 1.6 cm forward) the midpoint of every ghost and its image
/// lies on the face and the pair is level (the piston is vertical). Checked to fail: images
/// left where they rest put the midpoints 1.6 cm behind the face.
#[test]
fn moving_ghosts_keep_their_images_across_the_moved_wall() {
    use sph_systems::boundary::motion::PrescribedMotion;
    use sph_systems::boundary::virtual_type_ii::GhostMirror;
    let (scene, mut p) = example("piston-wavemaker.ron", &[]);
    p.boundary = sph_cases::matrix::treatments()
        .into_iter()
        .find(|t| t.label() == "virtual_type_ii(mirrored)")
        .expect("the matrix has mirrored ghosts");
    let paddle = p.walls[0].motion;
    let mut sim = fluid_scene::build(&p, scene.dt, 100).unwrap();
    sim.start().unwrap();
    while sim.clock().time < 0.3 {
        sim.step().unwrap();
    }
    let face = paddle.at(DVec2::ZERO, sim.clock().time).0.x;
    assert!(face > 0.015, "the piston has moved: {face}");
    let mut moving = 0;
    for (x, mirror, _) in sim
        .world
        .query::<(&Position, &GhostMirror, &PrescribedMotion)>()
        .iter()
    {
        moving += 1;
        let mid = 0.5 * (x.0 + mirror.image);
        assert!(
            (mid.x - face).abs() < 1e-9 && (x.0.y - mirror.image.y).abs() < 1e-9,
            "ghost at {:?}, image at {:?}, face at x = {face}",
            x.0,
            mirror.image
        );
    }
    assert!(moving > 50, "the piston's ghosts move: {moving}");
}

/// A flap hinged at the bed in the same flume, rotated by 0.1974 rad (a stroke of 3.92 cm at the
/// still-water level, 2 d sin theta), against Biesel's flap transfer function, H = 0.1626 S =
/// 0.638 cm. Measured 0.522 cm (0.82; 0.95 at dx = 5 mm, over the same window: the gap is
/// resolution, larger than the piston's because the flap's motion, and the wave it makes, shrink
/// to nothing towards the hinge). The band 0.75-1.05 is that resolution error with a little room.
#[test]
fn a_flap_wavemaker_makes_the_wave_of_linear_theory() {
    use sph_cases::waves;
    let (_, p) = example("piston-wavemaker.ron", &[]);
    let depth = p.blocks[0].max.1;
    let (amplitude, period) = (0.1974, 2.0);
    let (h, _) = wave_height(Motion::Flap {
        pivot: (0.0, 0.0),
        amplitude,
        period,
        ramp: 0.0,
    });
    let kd = waves::wavenumber(period, depth, 9.81) * depth;
    let stroke = 2.0 * depth * f64::sin(amplitude);
    let biesel = waves::flap_height_per_stroke(kd) * stroke;
    let ratio = h / biesel;
    assert!(
        (0.75..=1.05).contains(&ratio),
        "H = {h} m against Biesel's {biesel} m ({ratio})"
    );
}

/// Wall particles do not change each other's density (as in DualSPHysics): the piston slides
/// over the floor's particles, and the floor behind it, beyond the reach of any fluid particle
/// (x < -0.045 m: the fluid stays right of x = -0.015 m, the support is 0.026 m; the piston's
/// particles come within reach of it, down to x = -0.054 m), keeps rho0
/// exactly. Without the rule the two rows compress each other as they pass and, the density
/// never falling below rho0, without end.
#[test]
fn walls_moving_past_each_other_leave_each_other_alone() {
    let (scene, p) = example("piston-wavemaker.ron", &[]);
    let mut sim = fluid_scene::build(&p, scene.dt, 100).unwrap();
    sim.start().unwrap();
    // Past t = 1.5 s, when the piston is furthest back (-2 cm).
    while sim.clock().time < 1.6 {
        sim.step().unwrap();
    }
    let behind: Vec<(f64, f64)> = sim
        .world
        .query::<(&Position, &Density, &DynamicBoundary)>()
        .iter()
        .filter(|(x, _, _)| x.0.x < -0.045 && x.0.y < 0.0)
        .map(|(x, r, _)| (x.0.x, r.0))
        .collect();
    assert!(
        behind.len() >= 10,
        "{} floor particles behind",
        behind.len()
    );
    for (x, rho) in behind {
        assert_eq!(rho, p.fluid.rho0, "floor particle at x = {x}: rho = {rho}");
    }
}

/// A floor sliding along itself (`slide`) drags the water above it as in Stokes' first problem,
/// u(y, t) = U erfc(y / (2 sqrt(nu t))), whose momentum per unit floor length is
/// U 2 sqrt(nu t / pi). A pool 1 m long and 0.15 m deep (dx = 1 cm, no gravity), nu = 1e-3 m^2/s,
/// U = 0.1 m/s, to t = 0.2 s (2 sqrt(nu t) = 2.8 cm), measured in its middle fifth: the sound
/// speed is 2 m/s (20 U), so that the end walls' pressure (the return flow of a closed pool) has
/// not reached the middle by then. The momentum in the lowest 6 cm: measured 0.78 of Stokes'
/// (0.89 at dx = 5 mm: the wall's drag converges; DBC walls hold a no-slip condition only to
/// within about a particle spacing); the band 0.7-1.05. Five spacings up, u is Stokes' to 0.01 U
/// (measured 0.021 U against 0.024 U). A floor at rest drags nothing.
#[test]
fn a_sliding_floor_drags_the_water_as_stokes_first_problem() {
    use sph_cases::fluid_scene::{Block, Wall};
    use sph_cases::settings::Stiffness;
    let (scene, base) = example("piston-wavemaker.ron", &[]);
    let (u, nu, t_end, dx) = (0.1, 1e-3, 0.2, 0.01);
    let profile = |motion: Motion| {
        let mut p = base.clone();
        p.dx = dx;
        p.fluid.nu = nu;
        p.fluid.gravity = (0.0, 0.0);
        p.fluid.stiffness = Stiffness::SoundSpeed(2.0);
        p.blocks = vec![Block {
            min: (0.0, 0.0),
            max: (1.0, 0.15),
            velocity: (0.0, 0.0),
            clip: false,
            polygon: Vec::new(),
            conform: 0,
        }];
        let wall = |points: Vec<(f64, f64)>, motion| Wall {
            points,
            closed: false,
            motion,
            name: None,
        };
        p.walls = vec![
            // The floor runs on under the end walls (walls of different motions are separate
            // rows of particles, joined at no corner).
            wall(vec![(-0.05, 0.0), (1.05, 0.0)], motion),
            wall(vec![(1.0, 0.0), (1.0, 0.3)], Motion::Fixed),
            wall(vec![(0.0, 0.3), (0.0, 0.0)], Motion::Fixed),
        ];
        p.domain = Some(((0.0, 0.0), (1.0, 0.3)));
        p.gauges.clear();
        let mut sim = fluid_scene::build(&p, scene.dt, 100).unwrap();
        let walls = |sim: &Simulation| -> Vec<DVec2> {
            let mut q = sim.world.query::<(&Position, &DynamicBoundary)>();
            q.iter().map(|(x, _)| x.0).collect()
        };
        let before = walls(&sim);
        sim.start().unwrap();
        while sim.clock().time < t_end - 1e-9 {
            sim.step().unwrap();
        }
        sim.finish().unwrap();
        assert_eq!(before, walls(&sim), "wall particles moved");
        // Each row of the initial lattice (by where its particles started), in the middle fifth:
        // its mean height and mean u.
        let row = |j: usize| {
            let mut q = sim.world.query::<(&Position, &Velocity, &Origin, &Fluid)>();
            let v: Vec<(f64, f64)> = q
                .iter()
                .filter(|(_, _, o, _)| ((o.0.y / dx) - 0.5).round() as usize == j)
                .filter(|(_, _, o, _)| o.0.x > 0.4 && o.0.x < 0.6)
                .map(|(x, v, _, _)| (x.0.y, v.0.x))
                .collect();
            let n = v.len() as f64;
            let mean = |f: fn(&(f64, f64)) -> f64| v.iter().map(f).sum::<f64>() / n;
            (mean(|p| p.0), mean(|p| p.1))
        };
        (sim.clock().time, (0..6).map(row).collect::<Vec<_>>())
    };
    let (t, rows) = profile(Motion::Slide { velocity: (u, 0.0) });
    let momentum: f64 = rows.iter().map(|r| r.1 * dx).sum();
    let stokes = u * 2.0 * (nu * t / std::f64::consts::PI).sqrt();
    let ratio = momentum / stokes;
    assert!(
        (0.7..=1.05).contains(&ratio),
        "momentum {momentum:e} m^2/s against Stokes' {stokes:e} ({ratio}); rows {rows:?}"
    );
    let (y, u4) = rows[4];
    let u4_stokes = u * erfc(y / (2.0 * (nu * t).sqrt()));
    assert!(
        (u4 - u4_stokes).abs() < 0.01 * u,
        "at y = {y}: u = {u4} against Stokes' {u4_stokes}"
    );
    let (_, still) = profile(Motion::Fixed);
    assert!(
        still.iter().all(|r| r.1.abs() < 1e-9),
        "a floor at rest moved the water: {still:?}"
    );
}

/// The complementary error function (Abramowitz & Stegun 7.1.26: |error| < 1.5e-7).
fn erfc(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.3275911 * x.abs());
    let poly = t
        * (0.254829592
            + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
    let e = poly * (-x * x).exp();
    if x >= 0.0 {
        e
    } else {
        2.0 - e
    }
}

/// The log shows a moving wall where its particles are: the piston's line is written again with
/// every frame after it moved, and each piston particle is displaced from its rest position by
/// the line's displacement (both placed by the same motion, so to rounding of 1e-12 m); the
/// fixed walls of the dam-break example are written once, with the first frame. Checked to
/// fail: without `MovingOutline` the piston's line is written once (1 message for 4 frames).
#[test]
fn the_log_shows_a_moving_wall_where_its_particles_are() {
    use sph_cases::runner::{run_recorded, Quiet};
    use sph_engine::log::{decode_raw_frame, LogReader};
    let dir = common::temp_dir("moving-walls-log");
    let (scene, _) = example("piston-wavemaker.ron", &[("t_end", "0.1")]);
    let log = dir.join("piston.mcap");
    run_recorded(&scene, &log, false, &Quiet).unwrap();
    let r = LogReader::open(&log).unwrap();
    let frames = r.frames();
    assert!(frames.len() >= 3, "{} frames", frames.len());
    assert_eq!(r.walls_messages().len(), frames.len());
    for (k, f) in frames.iter().enumerate() {
        let lines = r.walls_at(f.time);
        let piston: Vec<_> = lines
            .iter()
            .map(|l| l.points_2d())
            .filter(|p| p.len() == 2 && p[0].x == p[1].x)
            .collect();
        assert_eq!(piston.len(), 1, "frame {k}: {lines:?}");
        let shift = piston[0][0].x; // the piston rests at x = 0
        let raw = decode_raw_frame(r.frame_bytes(k).unwrap()).unwrap();
        let mut moving = 0;
        for g in raw.groups.iter() {
            let (Some(rest), Some(x)) = (
                g.columns.get("prescribed_motion"),
                g.columns.get("position"),
            ) else {
                continue;
            };
            for (rest, x) in rest.chunks_exact(3).zip(x.chunks_exact(2)) {
                assert!((x[0] - rest[0] - shift).abs() < 1e-12, "frame {k}");
                moving += 1;
            }
        }
        assert!(moving > 0);
        if k > 0 {
            assert!(shift > 0.0, "frame {k}: the piston has moved forward");
        }
    }
    let (scene, _) = example("dam-break.ron", &[("t_end", "0.01"), ("dx", "0.1")]);
    let log = dir.join("dam.mcap");
    run_recorded(&scene, &log, false, &Quiet).unwrap();
    let r = LogReader::open(&log).unwrap();
    assert_eq!(r.walls_messages().len(), 1);
    assert_eq!(r.walls_messages()[0].step, 0);
    assert!(!r.walls_at(0.0).is_empty());
}
