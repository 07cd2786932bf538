//! Smoothing kernels W(r, h) in two dimensions, with their radial derivatives.
//!
//! All kernels are normalised so that the integral of W over the plane is one. Each kernel has a
//! support factor k: W vanishes for r >= k h. The paper's "radius of the domain of influence"
//! is this k h; scenes give that radius and each kernel derives its own h from it, so that the
//! neighbour count does not change when the kernel does.

use glam::DVec2;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The kernels the engine offers, by the names scene files use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KernelKind {
    /// Cubic B-spline (Monaghan & Lattanzio 1985), support 2h.
    Cubic,
    /// Quintic spline (Morris 1996), support 3h.
    Quintic,
    /// Gaussian truncated at 3h and renormalised so that it still integrates to one.
    Gaussian,
    /// Wendland C2 (Wendland 1995), support 2h.
    WendlandC2,
}

impl KernelKind {
    pub const ALL: [KernelKind; 4] = [
        KernelKind::Cubic,
        KernelKind::Quintic,
        KernelKind::Gaussian,
        KernelKind::WendlandC2,
    ];

    /// The name used in scene files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            KernelKind::Cubic => "cubic",
            KernelKind::Quintic => "quintic",
            KernelKind::Gaussian => "gaussian",
            KernelKind::WendlandC2 => "wendland_c2",
        }
    }

    /// Support radius in units of h.
    pub fn support_factor(self) -> f64 {
        match self {
            KernelKind::Cubic | KernelKind::WendlandC2 => 2.0,
            KernelKind::Quintic | KernelKind::Gaussian => 3.0,
        }
    }
}

/// One kernel at one smoothing length: precomputes the normalisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kernel {
    pub kind: KernelKind,
    pub h: f64,
    sigma: f64,
    /// 1/h and sigma/h^2, so that the hot functions multiply instead of divide.
    inv_h: f64,
    f_scale: f64,
}

/// 1 - exp(-9): the mass of the Gaussian inside 3h, used to renormalise its truncation.
fn gaussian_mass_inside_3h() -> f64 {
    1.0 - (-9.0f64).exp()
}

impl Kernel {
    /// Kernel with smoothing length `h`.
    pub fn new(kind: KernelKind, h: f64) -> Self {
        let h2 = h * h;
        let sigma = match kind {
            KernelKind::Cubic => 10.0 / (7.0 * PI * h2),
            KernelKind::Quintic => 7.0 / (478.0 * PI * h2),
            KernelKind::Gaussian => 1.0 / (PI * h2 * gaussian_mass_inside_3h()),
            KernelKind::WendlandC2 => 7.0 / (4.0 * PI * h2),
        };
        Kernel {
            kind,
            h,
            sigma,
            inv_h: 1.0 / h,
            f_scale: sigma / h2,
        }
    }

    /// Kernel whose support radius (the paper's k h) is `radius`.
    pub fn with_support(kind: KernelKind, radius: f64) -> Self {
        Kernel::new(kind, radius / kind.support_factor())
    }

    /// Support radius k h: W and its gradient vanish at and beyond it.
    #[inline]
    pub fn support(&self) -> f64 {
        self.kind.support_factor() * self.h
    }

    /// W(r).
    #[inline]
    pub fn w(&self, r: f64) -> f64 {
        let q = r / self.h;
        self.sigma * shape(self.kind, q)
    }

    /// dW/dr at distance r (zero at r = 0 and outside the support).
    #[inline]
    pub fn dw_dr(&self, r: f64) -> f64 {
        let q = r / self.h;
        self.sigma * shape_derivative(self.kind, q) / self.h
    }

    /// grad_a W(x_a - x_b) for `x_ab = x_a - x_b`.
    #[inline]
    pub fn grad(&self, x_ab: DVec2) -> DVec2 {
        let r = x_ab.length();
        if r <= 0.0 {
            return DVec2::ZERO;
        }
        x_ab * (self.dw_dr(r) / r)
    }

    /// (dW/dr)/r, the factor F with grad W = x_ab F; zero at r = 0. This is the hot function of
    /// every pair loop, so it is written as sigma/h^2 (f'(q)/q), with one division at most.
    #[inline]
    /// 1 / h.
    pub fn inv_h(&self) -> f64 {
        self.inv_h
    }

    /// sigma / h^2: F = f_scale f'(q) / q (what a vectorised loop needs to evaluate F itself).
    pub fn f_scale(&self) -> f64 {
        self.f_scale
    }

    pub fn f_over_r(&self, r: f64) -> f64 {
        if r <= 0.0 {
            return 0.0;
        }
        self.f_scale * shape_derivative_over_q(self.kind, r * self.inv_h)
    }
}

/// The dimensionless shape f(q) with W = sigma f(q).
#[inline]
fn shape(kind: KernelKind, q: f64) -> f64 {
    match kind {
        KernelKind::Cubic => {
            if q < 1.0 {
                1.0 - 1.5 * q * q + 0.75 * q * q * q
            } else if q < 2.0 {
                0.25 * (2.0 - q).powi(3)
            } else {
                0.0
            }
        }
        KernelKind::Quintic => {
            let t3 = if q < 3.0 { (3.0 - q).powi(5) } else { 0.0 };
            let t2 = if q < 2.0 { (2.0 - q).powi(5) } else { 0.0 };
            let t1 = if q < 1.0 { (1.0 - q).powi(5) } else { 0.0 };
            t3 - 6.0 * t2 + 15.0 * t1
        }
        KernelKind::Gaussian => {
            if q < 3.0 {
                (-q * q).exp()
            } else {
                0.0
            }
        }
        KernelKind::WendlandC2 => {
            if q < 2.0 {
                (1.0 - 0.5 * q).powi(4) * (2.0 * q + 1.0)
            } else {
                0.0
            }
        }
    }
}

/// df/dq.
#[inline]
fn shape_derivative(kind: KernelKind, q: f64) -> f64 {
    match kind {
        KernelKind::Cubic => {
            if q < 1.0 {
                -3.0 * q + 2.25 * q * q
            } else if q < 2.0 {
                -0.75 * (2.0 - q).powi(2)
            } else {
                0.0
            }
        }
        KernelKind::Quintic => {
            let t3 = if q < 3.0 { (3.0 - q).powi(4) } else { 0.0 };
            let t2 = if q < 2.0 { (2.0 - q).powi(4) } else { 0.0 };
            let t1 = if q < 1.0 { (1.0 - q).powi(4) } else { 0.0 };
            -5.0 * (t3 - 6.0 * t2 + 15.0 * t1)
        }
        KernelKind::Gaussian => {
            if q < 3.0 {
                -2.0 * q * (-q * q).exp()
            } else {
                0.0
            }
        }
        KernelKind::WendlandC2 => {
            if q < 2.0 {
                // d/dq [(1 - q/2)^4 (2q + 1)] = -5 q (1 - q/2)^3
                -5.0 * q * (1.0 - 0.5 * q).powi(3)
            } else {
                0.0
            }
        }
    }
}

/// f'(q)/q without branches on q: the pieces of the splines are written with t = max(c - q, 0),
/// so that pairs at mixed distances do not cost a branch misprediction each (this function runs
/// once per pair per step and dominated the neighbour pass when written with if/else).
#[inline]
fn shape_derivative_over_q(kind: KernelKind, q: f64) -> f64 {
    match kind {
        KernelKind::Cubic => {
            // f = t2^3 / 4 - t1^3, f' = -3/4 t2^2 + 3 t1^2.
            let t1 = (1.0 - q).max(0.0);
            let t2 = (2.0 - q).max(0.0);
            (3.0 * t1 * t1 - 0.75 * t2 * t2) / q
        }
        KernelKind::Quintic => {
            let t1 = (1.0 - q).max(0.0);
            let t2 = (2.0 - q).max(0.0);
            let t3 = (3.0 - q).max(0.0);
            let (t1, t2, t3) = (t1 * t1 * t1 * t1, t2 * t2 * t2 * t2, t3 * t3 * t3 * t3);
            -5.0 * (t3 - 6.0 * t2 + 15.0 * t1) / q
        }
        KernelKind::Gaussian => {
            let inside = if q < 3.0 { 1.0 } else { 0.0 };
            -2.0 * (-q * q).exp() * inside
        }
        KernelKind::WendlandC2 => {
            let t = (1.0 - 0.5 * q).max(0.0);
            -5.0 * t * t * t
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integral of W over the plane by radial quadrature: 2 pi int_0^{kh} W(r) r dr, composite
    /// Simpson on each smooth piece (the splines have kinks at integer q, so split there).
    fn plane_integral(k: &Kernel) -> f64 {
        let pieces = k.kind.support_factor() as usize;
        let n = 2000; // even, per piece
        let mut total = 0.0;
        for p in 0..pieces {
            let a = p as f64 * k.h;
            let b = (p + 1) as f64 * k.h;
            let step = (b - a) / n as f64;
            let f = |r: f64| k.w(r) * r;
            let mut s = f(a) + f(b);
            for i in 1..n {
                let r = a + i as f64 * step;
                s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(r);
            }
            total += s * step / 3.0;
        }
        2.0 * PI * total
    }

    #[test]
    fn every_kernel_integrates_to_one() {
        for kind in KernelKind::ALL {
            for h in [0.013, 1.0, 2.5] {
                let k = Kernel::new(kind, h);
                let i = plane_integral(&k);
                assert!((i - 1.0).abs() < 1e-6, "{kind:?} h={h}: integral {i}");
            }
        }
    }

    /// The same check on a Cartesian lattice, independent of the radial formula. A lattice sum
    /// converges only as d^2 across the kinks of the splines and the step of the truncated
    /// Gaussian at 3h, so at d = h/100 it is held to 1e-4, not to the quadrature's 1e-6.
    #[test]
    fn lattice_sum_is_one() {
        for kind in KernelKind::ALL {
            let k = Kernel::new(kind, 1.0);
            let d = 0.01;
            let m = (k.support() / d).ceil() as i64 + 1;
            let mut s = 0.0;
            for i in -m..=m {
                for j in -m..=m {
                    let r = DVec2::new(i as f64 * d, j as f64 * d).length();
                    s += k.w(r) * d * d;
                }
            }
            assert!((s - 1.0).abs() < 1e-4, "{kind:?}: lattice sum {s}");
        }
    }

    #[test]
    fn gradient_matches_finite_difference() {
        for kind in KernelKind::ALL {
            let k = Kernel::new(kind, 0.7);
            let eps = 1e-7;
            for i in 1..60 {
                let r = i as f64 * k.support() / 60.0;
                // Skip points within eps of a kink of the piecewise splines.
                let q = r / k.h;
                if (q - q.round()).abs() < 1e-4 {
                    continue;
                }
                let fd = (k.w(r + eps) - k.w(r - eps)) / (2.0 * eps);
                let scale = k.w(0.0) / k.h;
                assert!(
                    (fd - k.dw_dr(r)).abs() < 1e-6 * scale,
                    "{kind:?} r={r}: fd {fd} vs {}",
                    k.dw_dr(r)
                );
            }
            // Vector gradient against a 2D central difference in an oblique direction.
            let x = DVec2::new(0.31, -0.52);
            let g = k.grad(x);
            let e = 1e-7;
            let gx =
                (k.w((x + DVec2::X * e).length()) - k.w((x - DVec2::X * e).length())) / (2.0 * e);
            let gy =
                (k.w((x + DVec2::Y * e).length()) - k.w((x - DVec2::Y * e).length())) / (2.0 * e);
            assert!(
                (g - DVec2::new(gx, gy)).length() < 1e-6 * k.w(0.0) / k.h,
                "{kind:?}"
            );
        }
    }

    #[test]
    fn gradient_is_antisymmetric_and_points_inward() {
        for kind in KernelKind::ALL {
            let k = Kernel::new(kind, 1.0);
            for (x, y) in [(0.3, 0.1), (-1.2, 0.7), (0.05, -1.9)] {
                let d = DVec2::new(x, y);
                assert_eq!(k.grad(d), -k.grad(-d), "{kind:?}");
                // grad_a W(x_a - x_b) points from a towards b: x_ab . grad < 0.
                assert!(d.dot(k.grad(d)) < 0.0, "{kind:?}");
            }
            assert_eq!(k.grad(DVec2::ZERO), DVec2::ZERO);
        }
    }

    #[test]
    fn f_over_r_is_the_radial_derivative_over_r() {
        for kind in KernelKind::ALL {
            let k = Kernel::new(kind, 0.9);
            for i in 1..100 {
                let r = i as f64 * k.support() / 100.0;
                let a = k.f_over_r(r);
                let b = k.dw_dr(r) / r;
                assert!(
                    (a - b).abs() <= 1e-12 * b.abs().max(1e-300) + 1e-300,
                    "{kind:?} r={r}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn zero_outside_support() {
        for kind in KernelKind::ALL {
            let k = Kernel::new(kind, 0.4);
            for r in [k.support(), k.support() * 1.0001, k.support() * 3.0] {
                assert_eq!(k.w(r), 0.0, "{kind:?} W({r})");
                assert_eq!(k.dw_dr(r), 0.0, "{kind:?} dW({r})");
            }
            assert!(k.w(k.support() * 0.999) >= 0.0);
        }
    }

    #[test]
    fn support_radius_sets_h() {
        let k = Kernel::with_support(KernelKind::Quintic, 2.5);
        assert!((k.h - 2.5 / 3.0).abs() < 1e-15);
        assert!((k.support() - 2.5).abs() < 1e-15);
    }
}
