//! Heat plate at reduced size against the series solution, for both boundary treatments.

mod common;
use common::plate;
use sph_cases::heat_plate::{build, errors_of, plate_field, HeatBoundary};
use sph_engine::prelude::*;
use sph_systems::heat::SteadyAt;

fn run_to_steady(n_p: usize, boundary: HeatBoundary) -> (sph_cases::heat_plate::HeatErrors, f64) {
    let p = plate(n_p, boundary);
    let mut sim = build(&p, 1e-5, 1000).unwrap();
    let end = sim.run_until(2.0, |_| {}).unwrap();
    assert!(
        matches!(end, RunEnd::Stopped(_)),
        "steady state not reached: {end:?}"
    );
    sim.finish().unwrap();
    let steady = sim.resources.expect::<SteadyAt>().0;
    (errors_of(&p, &plate_field(&p, &sim.world)), steady)
}

/// The paper's treatment. The error does not shrink with n_p (the particle inconsistency at the
/// contour that the paper reports): interior max 3.1 degC at n_p = 50 and 2.9 at 90. At n_p = 20
/// we measured 4.20 degC interior max, 8.09 body max, 2.56 RMS. The bounds sit about 25 % above
/// the measurement: room for rounding, far below what a wrong sign, a wrong volume or a missing
/// wall gives (tens of degrees).
#[test]
fn virtual_type_i_plate_reaches_steady_state_with_bounded_error() {
    let (e, steady) = run_to_steady(20, HeatBoundary::VirtualTypeI);
    eprintln!("type I, n_p = 20: {e:?}, steady at {steady} s");
    assert!(e.interior_max < 5.3, "interior error {e:?}");
    assert!(e.max < 10.0, "body error {e:?}");
    assert!(e.rms < 3.2, "rms {e:?}");
    // The slowest mode decays as exp(-2 pi^2 alpha t): with a 0.1 degC/s threshold steady state
    // comes near 0.43 s (the paper: 0.431 s at 50 x 50); 15 % either way allows for n_p = 20.
    assert!(
        (steady - 0.431).abs() < 0.15 * 0.431,
        "steady at {steady} s"
    );
}

/// Mirrored type II layers make the Laplacian consistent up to the walls: the error left is the
/// corner singularity's. The measured size is below 0.2 degC at n_p = 50; at n_p = 20 we
/// measured 0.11 degC body max. A bound of 0.2 degC is the acceptance figure itself.
#[test]
fn mirrored_type_ii_plate_is_an_order_of_magnitude_better() {
    let (mirror, _) = run_to_steady(20, HeatBoundary::MirroredTypeII);
    let (type_i, _) = run_to_steady(20, HeatBoundary::VirtualTypeI);
    eprintln!("mirrored, n_p = 20: {mirror:?}");
    assert!(mirror.max < 0.2, "mirrored error {mirror:?}");
    assert!(mirror.interior_max < 0.05, "mirrored interior {mirror:?}");
    assert!(
        mirror.rms * 10.0 < type_i.rms,
        "mirror {mirror:?} vs type I {type_i:?}"
    );
    // The corner zones are reported, not hidden: there the jump from 100 to 0 dominates.
    assert!(mirror.corner_count > 0 && mirror.corner_max > mirror.max);
}

/// A fixed step above the stencil's stability bound is refused before the first step.
#[test]
fn time_step_above_the_heat_bound_is_refused() {
    let p = plate(50, HeatBoundary::VirtualTypeI);
    let mut sim = build(&p, 1e-3, 100).unwrap();
    match sim.start() {
        Err(SimError::Config { field, message }) => {
            assert_eq!(field, "dt");
            assert!(message.contains("stability bound"), "{message}");
        }
        other => panic!("expected a dt error, got {other:?}"),
    }
}
