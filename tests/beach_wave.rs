//! The wave on a plane beach at reduced size (dx = 2 cm, 4.5 s): the flap makes the incident
//! wave that Biesel's transfer function asks for, the reflection from the beach is small, and no
//! fluid particle crosses the bed or the flap.

use sph_cases::beach_wave::BeachWave;
use sph_cases::case::Case;
use sph_cases::fluid_scene;
use sph_cases::waves;
use sph_engine::log::WallOutline;

/// The built-in scene at dx = 2 cm with a one-period ramp; the level at gauges x1 and x2
/// sampled every 0.02 s over [t0, t_end], and the most fluid particles beyond a wall at a sample.
fn run(
    boundary: Option<&str>,
    x: (f64, f64),
    t0: f64,
    t_end: f64,
) -> (BeachWave, Vec<(f64, f64, f64)>, usize) {
    let mut sets = vec![
        ("dx".to_string(), "0.02".to_string()),
        ("ramp_periods".to_string(), "1.0".to_string()),
    ];
    if let Some(b) = boundary {
        sets.push(("boundary".to_string(), b.to_string()));
    }
    let scene = sph_cases::load::<BeachWave>("beach-wave", &sets).unwrap();
    let p = scene.case.clone();
    let mut sim = BeachWave::build(&scene).unwrap();
    sim.start().unwrap();
    let (mut samples, mut crossed, mut next) = (Vec::new(), 0, 0.0);
    while sim.clock().time < t_end {
        sim.step().unwrap();
        let t = sim.clock().time;
        if t >= next {
            next += 0.02;
            crossed = crossed.max(fluid_scene::crossed(
                &sim.world,
                sim.resources.get::<WallOutline>(),
            ));
            if t >= t0 {
                let eta = |x| waves::elevation(&sim.world, x, p.gauge_half_width, p.depth_at(x));
                samples.push((t, eta(x.0), eta(x.1)));
            }
        }
    }
    sim.finish().unwrap();
    (p, samples, crossed)
}

/// Over periods 2 to 3.5 (the ramp over, the reflection from the beach back at the gauges), the
/// incident height at 0.55-0.75 m from the flap (Goda & Suzuki) lies within 0.75-1.05 of the
/// 2 cm asked of the flap, and the reflected height under 25 % of it. Measured with the paper's
/// treatment (type I contours, Lennard-Jones): H_I = 1.74 cm (0.87) and K_r = 0.09 at this size,
/// 9 particles per depth; at the default dx = 1 cm, 0.85 over periods 5-15 (the gap is
/// resolution, as the dynamic flap's in tests/moving_walls.rs: 0.82 at 10 particles per depth,
/// 0.95 at 20). With the Shepard filter every 30 steps (SPHysics') it reads 0.68: the filter
/// packs the water (docs/validation/beach-wave.md). A flap that did not move, or turned by the
/// wrong angle (degrees for radians), falls outside. No fluid particle is ever beyond the bed
/// or the flap.
#[test]
fn the_flap_makes_the_incident_wave_of_linear_theory() {
    let (x1, x2) = (0.55, 0.75);
    let (p, samples, crossed) = run(None, (x1, x2), 2.8, 4.9);
    assert_eq!(crossed, 0, "fluid beyond a wall");
    let k = waves::wavenumber(p.period, p.depth, 9.81);
    let g1: Vec<(f64, f64)> = samples.iter().map(|s| (s.0, s.1)).collect();
    let g2: Vec<(f64, f64)> = samples.iter().map(|s| (s.0, s.2)).collect();
    let (hi, hr) = waves::goda_suzuki(
        waves::fit_harmonic(&g1, p.period),
        waves::fit_harmonic(&g2, p.period),
        k,
        x2 - x1,
    )
    .unwrap();
    eprintln!("H_I = {hi} m, H_R = {hr} m");
    let ratio = hi / p.wave_height;
    assert!(
        (0.75..=1.05).contains(&ratio),
        "incident height {hi} m against {} m ({ratio})",
        p.wave_height
    );
    assert!(hr < 0.25 * hi, "reflected {hr} m of incident {hi} m");
}

/// The flap is a moving wall: a treatment whose walls cannot move is refused by name.
#[test]
fn a_treatment_whose_walls_cannot_move_is_refused() {
    let sets = [(
        "boundary".to_string(),
        "virtual_type_ii(values: mirrored)".to_string(),
    )];
    let err = sph_cases::load::<BeachWave>("beach-wave", &sets).unwrap_err();
    let message = err.to_string();
    assert!(
        message.contains("boundary") && message.contains("walls are fixed"),
        "{message}"
    );
}
