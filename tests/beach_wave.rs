//! The wave on a plane beach at reduced size (dx = 2 cm, 7 s): the flap makes the incident
//! wave that Biesel's transfer function asks for, with its period, the reflection from the beach
//! is small, and no fluid particle crosses the bed or the flap.

mod common;
use sph_cases::beach_wave::BeachWave;
use sph_cases::case::Case;
use sph_cases::fluid_scene;
use sph_cases::waves;
use sph_engine::log::WallOutline;

/// The built-in scene at dx = 2 cm with a one-period ramp and the settings `extra`, to
/// `t_end`: the level at each of `gauges` sampled every 0.02 s from `t0` on, and the most fluid
/// particles beyond a wall (the bed, the flap, the closing wall) at any step.
fn run(
    extra: &[(&str, &str)],
    gauges: &[f64],
    t0: f64,
    t_end: f64,
) -> (BeachWave, Vec<(f64, Vec<f64>)>, usize) {
    let mut sets = vec![
        ("dx".to_string(), "0.02".to_string()),
        ("ramp_periods".to_string(), "1.0".to_string()),
    ];
    sets.extend(extra.iter().map(|(k, v)| (k.to_string(), v.to_string())));
    let scene = sph_cases::load::<BeachWave>("beach-wave", &sets).unwrap();
    let p = scene.case.clone();
    let mut sim = BeachWave::build(&scene).unwrap();
    sim.start().unwrap();
    let (mut samples, mut crossed, mut next) = (Vec::new(), 0, 0.0);
    while sim.clock().time < t_end {
        sim.step().unwrap();
        crossed = crossed.max(fluid_scene::crossed(
            &sim.world,
            sim.resources.get::<WallOutline>(),
        ));
        let t = sim.clock().time;
        if t >= next {
            next += 0.02;
            if t >= t0 {
                let eta = |x| waves::elevation(&sim.world, x, p.gauge_half_width, p.depth_at(x));
                samples.push((t, gauges.iter().map(|&x| eta(x)).collect()));
            }
        }
    }
    sim.finish().unwrap();
    (p, samples, crossed)
}

/// The mean period between up-crossings of the mean level, and the mean crest-to-trough
/// height between them.
fn period_and_height(series: &[(f64, f64)]) -> (f64, f64) {
    let mean = series.iter().map(|s| s.1).sum::<f64>() / series.len() as f64;
    let mut ups = Vec::new();
    for w in series.windows(2) {
        let ((t0, e0), (t1, e1)) = (w[0], w[1]);
        if e0 - mean < 0.0 && e1 - mean >= 0.0 {
            ups.push(t0 + (t1 - t0) * (mean - e0) / (e1 - e0));
        }
    }
    assert!(ups.len() >= 3, "too few waves: {ups:?}");
    let period = (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64;
    let heights: Vec<f64> = ups
        .windows(2)
        .map(|u| {
            let inside = series
                .iter()
                .filter(|s| s.0 >= u[0] && s.0 < u[1])
                .map(|s| s.1);
            let (lo, hi) = inside.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), e| {
                (lo.min(e), hi.max(e))
            });
            hi - lo
        })
        .collect();
    (period, heights.iter().sum::<f64>() / heights.len() as f64)
}

/// One run to 7 s (about 20 s of wall time):
/// - over periods 2 to 3.5 (the ramp over, the reflection from the beach back at the gauges),
///   the incident height at 0.55-0.75 m from the flap (Goda & Suzuki) lies within 0.85-1.05 of
///   the 2 cm asked of the flap, and the reflected height under 25 % of it. Measured with the
///   paper's treatment (type I contours, Lennard-Jones) and the default Wendland C2 kernel at
///   h = 2 dx: H_I = 1.89 cm (0.945) and K_r = 0.087 at this size, 9 particles per depth; at the
///   default dx = 1 cm, 0.965 over periods 5-15. With the paper's cubic spline at h = 1.3 dx it
///   read 1.64 cm (0.82), outside the band: that kernel loses the wave's height within its first
///   half metre (docs/validation/beach-wave.md). A flap that did not move, or turned by the wrong
///   angle (degrees for radians), falls outside too;
/// - the gauge 1 m from the flap (the beach's toe) sees the flap's period within 5 % and a
///   height within 25 % of 2 cm over 2.8 to 7 s: measured T = 1.428 s (2.0 % long), H = 2.13 cm
///   (the first waves of the train, with the beach's reflection);
/// - no fluid particle is beyond the bed, the flap or the closing wall at any step.
#[test]
fn the_flap_makes_the_incident_wave_of_linear_theory() {
    incident_wave_under(&[]);
}

/// The same run and bounds with repulsive walls that give back the pressure of the fluid
/// beyond them (the treatment that runs the 30 s closest to linear theory at dx = 1 cm: see
/// docs/validation/beach-wave.md). Measured at this size: H_I = 2.01 cm (1.007), K_r = 0.050;
/// at 1 m T = 1.399 s, H = 2.10 cm; none beyond a wall. Checked to fail with the push alone
/// (`wall_pressure: false`): H_I = 1.65 cm (0.83), outside the band.
#[test]
fn repulsive_walls_make_the_incident_wave_too() {
    incident_wave_under(&[("boundary", "repulsive")]);
}

/// The checks of the two tests above, under the settings `extra`.
fn incident_wave_under(extra: &[(&str, &str)]) {
    let (x1, x2, toe) = (0.55, 0.75, 1.0);
    let (p, samples, crossed) = run(extra, &[x1, x2, toe], 2.8, 7.0);
    assert_eq!(crossed, 0, "fluid beyond a wall");
    let k = waves::wavenumber(p.period, p.depth, 9.81);
    let gauge = |i: usize, t_end: f64| -> Vec<(f64, f64)> {
        samples
            .iter()
            .filter(|s| s.0 <= t_end)
            .map(|s| (s.0, s.1[i]))
            .collect()
    };
    let (hi, hr) = waves::goda_suzuki(
        waves::fit_harmonic(&gauge(0, 4.9), p.period),
        waves::fit_harmonic(&gauge(1, 4.9), p.period),
        k,
        x2 - x1,
    )
    .unwrap();
    let (period, height) = period_and_height(&gauge(2, 7.0));
    eprintln!("H_I = {hi} m, H_R = {hr} m; at 1 m: T = {period} s, H = {height} m");
    let ratio = hi / p.wave_height;
    assert!(
        (0.85..=1.05).contains(&ratio),
        "incident height {hi} m against {} m ({ratio})",
        p.wave_height
    );
    assert!(hr < 0.25 * hi, "reflected {hr} m of incident {hi} m");
    assert!(
        (period / p.period - 1.0).abs() < 0.05,
        "period {period} s at 1 m against {} s",
        p.period
    );
    assert!(
        (height / p.wave_height - 1.0).abs() < 0.25,
        "height {height} m at 1 m against {} m",
        p.wave_height
    );
}

/// The flap is a moving wall under any treatment: with mirrored ghosts its ghosts follow the
/// flap's motion (and the bed's do not).
#[test]
fn the_flap_moves_under_mirrored_ghosts() {
    use sph_engine::prelude::*;
    use sph_systems::boundary::motion::PrescribedMotion;
    let sets = [(
        "boundary".to_string(),
        "virtual_type_ii(values: mirrored)".to_string(),
    )];
    let scene = sph_cases::load::<BeachWave>("beach-wave", &sets).unwrap();
    let sim = BeachWave::build(&scene).unwrap();
    let moving = sim
        .world
        .query::<(&VirtualTypeII, &PrescribedMotion)>()
        .iter()
        .count();
    let ghosts = sim.world.query::<&VirtualTypeII>().iter().count();
    assert!(
        moving > 0 && moving < ghosts,
        "{moving} of {ghosts} ghosts move"
    );
}

/// Layered walls (dynamic rows, type II ghosts) close the corner at the flap's hinge: a wall
/// particle sits at every lattice site behind the flap and under the bed near the hinge. With
/// the flap's layers starting half a spacing up, the site (-dx/2, dx/2) was empty and the
/// corner's fluid particle went through it, under the bed (mDBC within 0.05 s).
#[test]
fn layered_walls_close_the_corner_at_the_hinge() {
    use sph_engine::prelude::*;
    for boundary in [
        "dynamic(density: ghost_node, layers: 2)",
        "dynamic(layers: 2)",
        "virtual_type_ii(values: mirrored)",
    ] {
        let sets = [
            ("boundary".to_string(), boundary.to_string()),
            ("dx".to_string(), "0.02".to_string()),
        ];
        let scene = sph_cases::load::<BeachWave>("beach-wave", &sets).unwrap();
        let sim = BeachWave::build(&scene).unwrap();
        let dx = 0.02;
        let walls = common::wall_positions(&sim.world);
        for site in [
            DVec2::new(-0.5, 0.5),
            DVec2::new(-0.5, 1.5),
            DVec2::new(-0.5, -0.5),
        ] {
            let site = site * dx;
            let nearest = walls
                .iter()
                .map(|w| (*w - site).length())
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest < 0.3 * dx,
                "{boundary}: no wall particle near {site:?} (nearest {nearest} m)"
            );
        }
    }
}
