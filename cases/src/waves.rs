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
    // Normal equations of eta = a sin + b cos + c.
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
    let c = solve3(n, r);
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
