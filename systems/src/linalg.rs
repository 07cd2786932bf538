//! Small dense linear algebra: the 3 x 3 symmetric systems of first-order fits (moving least
//! squares about a point, whose moment matrix is sum_j w_j (1, d_j)(1, d_j)^T), and the
//! Cholesky factor of the larger symmetric positive-definite ones of second-order fits.

use std::ops::{Add, Div, Mul};

/// The inverse of a symmetric 3 x 3 matrix M, as its cofactors C and determinant (M^-1 = C^T /
/// det), for the few ways a fit uses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inverse3 {
    cofactors: [[f64; 3]; 3],
    det: f64,
}

impl Inverse3 {
    /// The inverse of `m`, or None where M is (nearly) singular: det(M) <= min_det |M00 M11 M22|
    /// (a test free of the matrix's scale; 1 for a diagonal matrix). A fit's moment matrix is
    /// singular where too few points are near, or all on one line.
    pub fn new(m: &[[f64; 3]; 3], min_det: f64) -> Option<Self> {
        let cofactors = [
            [
                m[1][1] * m[2][2] - m[1][2] * m[2][1],
                m[1][2] * m[2][0] - m[1][0] * m[2][2],
                m[1][0] * m[2][1] - m[1][1] * m[2][0],
            ],
            [
                m[0][2] * m[2][1] - m[0][1] * m[2][2],
                m[0][0] * m[2][2] - m[0][2] * m[2][0],
                m[0][1] * m[2][0] - m[0][0] * m[2][1],
            ],
            [
                m[0][1] * m[1][2] - m[0][2] * m[1][1],
                m[0][2] * m[1][0] - m[0][0] * m[1][2],
                m[0][0] * m[1][1] - m[0][1] * m[1][0],
            ],
        ];
        let c = &cofactors[0];
        let det = m[0][0] * c[0] + m[0][1] * c[1] + m[0][2] * c[2];
        let scale = (m[0][0] * m[1][1] * m[2][2]).abs();
        (det.abs() > min_det * scale).then_some(Inverse3 { cofactors, det })
    }

    /// The first row of M^-1 (M symmetric: also its first column), the weights of the value of
    /// a fit at its centre.
    pub fn first_row(&self) -> [f64; 3] {
        let c = &self.cofactors[0];
        [c[0] / self.det, c[1] / self.det, c[2] / self.det]
    }

    /// The first component of M^-1 rhs, for right-hand sides of any vector type (a fit of a
    /// velocity field): (sum_j C_0j rhs_j) / det.
    pub fn first_component<T>(&self, rhs: &[T; 3]) -> T
    where
        T: Copy + Mul<f64, Output = T> + Add<Output = T> + Div<f64, Output = T>,
    {
        let c = &self.cofactors[0];
        (rhs[0] * c[0] + rhs[1] * c[1] + rhs[2] * c[2]) / self.det
    }

    /// The solution x of M x = e.
    pub fn solve(&self, e: [f64; 3]) -> [f64; 3] {
        let c = &self.cofactors;
        [0, 1, 2].map(|i| (c[0][i] * e[0] + c[1][i] * e[1] + c[2][i] * e[2]) / self.det)
    }
}

/// The Cholesky factor L (M = L L^T) of a symmetric positive-definite N x N matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cholesky<const N: usize> {
    l: [[f64; N]; N],
}

impl<const N: usize> Cholesky<N> {
    /// The factor of `m`, or None where M is not safely positive definite: a pivot (what is
    /// left of a diagonal entry once the earlier unknowns are eliminated) at most `min_ratio`
    /// times the entry itself (for a fit: too few points, or all on a line or a conic, to
    /// pin down that coefficient).
    pub fn new(m: &[[f64; N]; N], min_ratio: f64) -> Option<Self> {
        let mut l = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..=i {
                let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
                if i == j {
                    let pivot = m[i][i] - s;
                    if !(pivot > min_ratio * m[i][i].abs()) {
                        return None;
                    }
                    l[i][i] = pivot.sqrt();
                } else {
                    l[i][j] = (m[i][j] - s) / l[j][j];
                }
            }
        }
        Some(Cholesky { l })
    }

    /// The solution x of M x = b.
    pub fn solve(&self, b: [f64; N]) -> [f64; N] {
        let l = &self.l;
        let mut y = [0.0; N];
        for i in 0..N {
            y[i] = (b[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
        }
        let mut x = [0.0; N];
        for i in (0..N).rev() {
            x[i] = (y[i] - (i + 1..N).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_positive_definite_system_and_refuses_a_singular_one() {
        let m = [
            [4.0, 1.0, 0.5, 0.0],
            [1.0, 3.0, 0.25, 0.1],
            [0.5, 0.25, 2.0, 0.3],
            [0.0, 0.1, 0.3, 1.5],
        ];
        let b = [1.0, -2.0, 0.5, 0.75];
        let x = Cholesky::new(&m, 1e-8).unwrap().solve(b);
        for (r, &want) in m.iter().zip(&b) {
            let got: f64 = r.iter().zip(&x).map(|(a, b)| a * b).sum();
            assert!((got - want).abs() < 1e-14, "{got} against {want}");
        }
        // The third row the sum of the first two: rank 2.
        let m = [[2.0, 1.0, 3.0], [1.0, 1.0, 2.0], [3.0, 2.0, 5.0]];
        assert!(Cholesky::new(&m, 1e-8).is_none());
    }

    #[test]
    fn inverts_a_symmetric_matrix() {
        let m = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.25], [0.5, 0.25, 2.0]];
        let inv = Inverse3::new(&m, 1e-8).unwrap();
        let e = [1.0, -2.0, 0.5];
        let x = inv.solve(e);
        for (r, &want) in m.iter().zip(&e) {
            let got: f64 = r.iter().zip(&x).map(|(a, b)| a * b).sum();
            assert!((got - want).abs() < 1e-14, "{got} against {want}");
        }
        let row = inv.first_row();
        let first = inv.first_component(&e);
        let by_row: f64 = row.iter().zip(&e).map(|(a, b)| a * b).sum();
        assert!((first - x[0]).abs() < 1e-15 && (by_row - x[0]).abs() < 1e-15);
    }

    #[test]
    fn refuses_a_singular_matrix() {
        // Points all on one line: the moment matrix has rank 2.
        let m = [[2.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]];
        assert!(Inverse3::new(&m, 1e-8).is_none());
    }
}
