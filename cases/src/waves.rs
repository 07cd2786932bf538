//! Water waves: linear theory (the dispersion relation, Biesel's wavemaker transfer functions)
//! and a wave gauge that reads the free-surface elevation off the particles.

use sph_engine::prelude::*;
use std::f64::consts::PI;

/// The wavenumber k (1/m) of a linear wave of period `period` (s) on water `depth` (m) deep:
/// omega^2 = g k tanh(k d), solved by fixed-point iteration from the deep-water value (it
/// converges for every depth: the map's slope is below 1).
pub fn wavenumber(period: f64, depth: f64, g: f64) -> f64 {
    let omega = 2.0 * PI / period;
    let mut k = omega * omega / g;
    for _ in 0..500 {
        let next = omega * omega / (g * (k * depth).tanh());
        // The mean of the two steps: the plain iteration oscillates slowly in shallow water.
        let k_new = 0.5 * (k + next);
        if (k_new - k).abs() <= 1e-14 * k {
            return k_new;
        }
        k = k_new;
    }
    k
}

/// Biesel (1951): wave height over stroke, H / S, of a piston wavemaker in linear theory.
pub fn piston_height_per_stroke(kd: f64) -> f64 {
    2.0 * ((2.0 * kd).cosh() - 1.0) / ((2.0 * kd).sinh() + 2.0 * kd)
}

/// Biesel (1951): H / S of a flap wavemaker hinged at the bed, S the stroke at the mean water
/// level.
pub fn flap_height_per_stroke(kd: f64) -> f64 {
    4.0 * (kd.sinh() / kd) * (kd * kd.sinh() - kd.cosh() + 1.0) / ((2.0 * kd).sinh() + 2.0 * kd)
}

/// The free-surface elevation at x, measured as the fluid's volume under a Hann window of half
/// width `half_width` (so a particle crossing the window changes it smoothly, not by dx^2 at
/// once): eta = sum_i V_i w(x_i - x) - depth, w(s) = (1 + cos(pi s / b)) / (2 b), V_i = m_i /
/// rho_i. For a wave much longer than the window the reading is the elevation averaged over
/// it (a wavelength of 10 b reads 0.6 % low). Valid where the water is one layer deep over the
/// window (no overturning, no spray).
pub fn elevation(world: &World, x: f64, half_width: f64, depth: f64) -> f64 {
    let b = half_width;
    let mut volume = 0.0;
    for (p, m, rho, _) in world.query::<(&Position, &Mass, &Density, &Fluid)>().iter() {
        let s = p.0.x - x;
        if s.abs() < b {
            volume += m.0 / rho.0 * (1.0 + (PI * s / b).cos()) / (2.0 * b);
        }
    }
    volume - depth
}

/// A sinusoid of period `period` fitted to samples (t, eta) by least squares: the height
/// (twice the amplitude), the mean and the RMS residual.
pub fn fit_height(samples: &[(f64, f64)], period: f64) -> (f64, f64, f64) {
    let omega = 2.0 * PI / period;
    let c = fit_sinusoid(samples, period);
    let res = samples
        .iter()
        .map(|&(t, eta)| {
            let fit = c[0] * (omega * t).sin() + c[1] * (omega * t).cos() + c[2];
            (eta - fit).powi(2)
        })
        .sum::<f64>();
    (
        2.0 * c[0].hypot(c[1]),
        c[2],
        (res / samples.len().max(1) as f64).sqrt(),
    )
}

/// The group velocity of a linear wave, m/s: c_g = (1 + 2 k d / sinh(2 k d)) c / 2.
pub fn group_velocity(period: f64, depth: f64, g: f64) -> f64 {
    let k = wavenumber(period, depth, g);
    let kd2 = 2.0 * k * depth;
    let c = 2.0 * PI / period / k;
    0.5 * c * (1.0 + kd2 / kd2.sinh())
}

/// Linear shoaling from energy-flux conservation: the height at depth `depth` of a wave of
/// height `h0` at depth `d0`, H = H0 sqrt(c_g0 / c_g).
pub fn shoaled_height(h0: f64, d0: f64, depth: f64, period: f64, g: f64) -> f64 {
    h0 * (group_velocity(period, d0, g) / group_velocity(period, depth, g)).sqrt()
}

/// The cosine and sine amplitudes (A, B) of eta = A cos(omega t) + B sin(omega t) + c, fitted
/// by least squares.
pub fn fit_harmonic(samples: &[(f64, f64)], period: f64) -> (f64, f64) {
    let c = fit_sinusoid(samples, period);
    (c[1], c[0])
}

/// The least-squares fit eta = c0 sin(omega t) + c1 cos(omega t) + c2: [c0, c1, c2].
fn fit_sinusoid(samples: &[(f64, f64)], period: f64) -> [f64; 3] {
    let omega = 2.0 * PI / period;
    let mut n = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for &(t, eta) in samples {
        let f = [(omega * t).sin(), (omega * t).cos(), 1.0];
        for i in 0..3 {
            r[i] += f[i] * eta;
            for j in 0..3 {
                n[i][j] += f[i] * f[j];
            }
        }
    }
    solve3(n, r)
}

/// Goda & Suzuki (1976): the incident and reflected wave heights from two gauges `spacing`
/// apart along the direction of the incident wave (gauge 2 beyond gauge 1), for waves of
/// wavenumber k, from the two gauges' harmonics at the wave's period ((A, B) of
/// [`fit_harmonic`]). Returns (H_I, H_R); None where k spacing is too near a multiple of pi
/// (the two gauges then see the same thing).
pub fn goda_suzuki(g1: (f64, f64), g2: (f64, f64), k: f64, spacing: f64) -> Option<(f64, f64)> {
    let (a1, b1) = g1;
    let (a2, b2) = g2;
    let (s, c) = (k * spacing).sin_cos();
    if s.abs() < 0.1 {
        return None;
    }
    let d = 2.0 * s.abs();
    let ai = ((a2 - a1 * c - b1 * s).powi(2) + (b2 + a1 * s - b1 * c).powi(2)).sqrt() / d;
    let ar = ((a2 - a1 * c + b1 * s).powi(2) + (b2 - a1 * s - b1 * c).powi(2)).sqrt() / d;
    Some((2.0 * ai, 2.0 * ar))
}

/// The breaker index H_b / h_b of Weggel (1972) for a plane beach of slope m (tan of its angle),
/// a wave of breaking height `hb` and period `period`: b - a H_b / (g T^2), with
/// a = 43.8 (1 - exp(-19 m)) and b = 1.56 / (1 + exp(-19.5 m)).
pub fn weggel_breaker_index(m: f64, hb: f64, period: f64, g: f64) -> f64 {
    let a = 43.8 * (1.0 - (-19.0 * m).exp());
    let b = 1.56 / (1.0 + (-19.5 * m).exp());
    b - a * hb / (g * period * period)
}

/// Gaussian elimination with partial pivoting for a 3 x 3 system.
fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> [f64; 3] {
    for col in 0..3 {
        let pivot = (col..3)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap_or(col);
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..3 {
            let f = a[row][col] / a[col][col];
            let pivot_row = a[col];
            for (x, p) in a[row][col..].iter_mut().zip(&pivot_row[col..]) {
                *x -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; 3];
    for row in (0..3).rev() {
        let s: f64 = (row + 1..3).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dispersion relation holds, and its limits: k = omega^2 / g in deep water,
    /// omega / sqrt(g d) in shallow water.
    #[test]
    fn wavenumbers_satisfy_the_dispersion_relation() {
        let g = 9.81;
        for (period, depth) in [(2.0, 0.1), (1.0, 0.2), (0.5, 10.0), (20.0, 0.5)] {
            let k = wavenumber(period, depth, g);
            let omega = 2.0 * PI / period;
            let lhs = omega * omega;
            let rhs = g * k * (k * depth).tanh();
            assert!(
                (lhs / rhs - 1.0).abs() < 1e-12,
                "T {period} d {depth}: {lhs} {rhs}"
            );
        }
        let deep = wavenumber(0.5, 10.0, g);
        assert!((deep / ((4.0 * PI).powi(2) / g) - 1.0).abs() < 1e-9);
        let shallow = wavenumber(20.0, 0.5, g);
        let limit = (2.0 * PI / 20.0) / (g * 0.5f64).sqrt();
        assert!((shallow / limit - 1.0).abs() < 0.01, "{shallow} {limit}");
    }

    /// Biesel's limits: H / S = kd (piston) and kd / 2 (flap) in shallow water; in deep water 2
    /// for the piston and 2 (kd - 1) / kd for the flap (the motion is near the surface, where
    /// a flap moves almost as a piston).
    #[test]
    fn wavemaker_transfer_functions_have_their_limits() {
        let kd = 1e-3;
        assert!((piston_height_per_stroke(kd) / kd - 1.0).abs() < 1e-3);
        assert!((flap_height_per_stroke(kd) / (kd / 2.0) - 1.0).abs() < 1e-3);
        assert!((piston_height_per_stroke(30.0) - 2.0).abs() < 1e-6);
        assert!((flap_height_per_stroke(30.0) - 2.0 * 29.0 / 30.0).abs() < 1e-6);
    }

    /// An incident wave of height 0.02 m and a reflected one of 0.004 m (any phase), read at
    /// two gauges 0.2 m apart, are separated exactly (to 1e-12 m: a least-squares fit of exact
    /// sinusoids over whole periods).
    #[test]
    fn goda_suzuki_separates_incident_and_reflected_waves() {
        let (period, depth, g) = (1.4, 0.18, 9.81);
        let k = wavenumber(period, depth, g);
        let omega = 2.0 * PI / period;
        let (hi, hr, phase) = (0.02, 0.004, 0.7);
        let eta = |x: f64, t: f64| {
            0.5 * hi * (k * x - omega * t).cos() + 0.5 * hr * (k * x + omega * t + phase).cos()
        };
        let read = |x: f64| -> Vec<(f64, f64)> {
            (0..700)
                .map(|i| (i as f64 * 0.01, eta(x, i as f64 * 0.01)))
                .collect()
        };
        let (x1, x2) = (0.6, 0.8);
        let (g1, g2) = (
            fit_harmonic(&read(x1), period),
            fit_harmonic(&read(x2), period),
        );
        let (got_i, got_r) = goda_suzuki(g1, g2, k, x2 - x1).unwrap();
        assert!(
            (got_i - hi).abs() < 1e-12 && (got_r - hr).abs() < 1e-12,
            "{got_i} {got_r}"
        );
    }

    /// Shoaling: no change at the same depth, and Green's law H ~ d^(-1/4) in shallow water.
    #[test]
    fn shoaling_follows_greens_law_in_shallow_water() {
        assert_eq!(shoaled_height(0.02, 0.18, 0.18, 1.4, 9.81), 0.02);
        let (d0, d) = (0.02, 0.005);
        let ratio = shoaled_height(1.0, d0, d, 20.0, 9.81);
        assert!((ratio / (d0 / d).powf(0.25) - 1.0).abs() < 0.01, "{ratio}");
    }

    #[test]
    fn a_sinusoid_is_fitted_exactly() {
        let samples: Vec<(f64, f64)> = (0..40)
            .map(|i| {
                let t = 0.3 + 0.037 * i as f64;
                (t, 0.01 * (2.0 * PI * t / 1.3 + 0.4).sin() + 0.002)
            })
            .collect();
        let (h, mean, rms) = fit_height(&samples, 1.3);
        assert!((h - 0.02).abs() < 1e-12 && (mean - 0.002).abs() < 1e-12 && rms < 1e-12);
    }
}
