//! First-order moving least squares at a point: the weights with which the fluid around a
//! point x gives a field's value there (or the linear fit about x evaluated elsewhere),
//!
//!   f(x) = e1 . M^-1 sum_j V_j W_j f_j (1, d_j),  M = sum_j V_j W_j (1, d_j)(1, d_j)^T,
//!
//! with d_j = x_j - x. It reproduces linear fields exactly (a hydrostatic pressure, a shear
//! flow), where a Shepard average is biased wherever the support is cut by the free surface or
//! a wall. Mirrored ghosts take their values from it at their mirror images, no-slip ghosts at
//! theirs, modified dynamic boundary particles from their ghost nodes.

use crate::linalg::{Cholesky, Inverse3};
use crate::neighbours::NeighbourState;
use sph_engine::prelude::*;

/// One fluid particle's part in a fit: (frame index j, weight, d). [`near_terms`] writes
/// d = x - x_j and no weight; the weights functions turn that into (j, w_j, x_j - x).
pub(crate) type Term = (usize, f64, DVec2);

/// The least det(M) / (M00 M11 M22) for which a fit is extrapolated. The ratio is 1 for a full
/// support, 0.7 / 0.49 at a node half a spacing inside a flat / right-angled fluid edge, 0.23
/// at a node on a free surface and 0.03 half a spacing above it (cubic spline, h = 1.3 dx, a
/// square lattice): extrapolated only from nodes within the fluid or on its surface; beyond,
/// the fit is a guess from one side (a density 2.7 rho0 at a splash against a wall with the
/// 1e-8 of interpolation, the dam break diverging).
const EXTRAPOLATION_MIN_DET: f64 = 0.1;

/// The least kernel sum sum_j V_j W(x - x_j) over the fluid at a point from which a fit is
/// extrapolated ([`mls_extrapolation_weights`]). On a square lattice the sum is 0.50 half a
/// spacing beyond a flat fluid edge and 0.47 / 0.58 (Wendland C2 at h = 2 dx / cubic spline at
/// h = 1.3 dx) at a node half a spacing inside a right-angled one, a tank's corner; it is 0.37
/// at the ghost node of a beach's bed particle under water a particle deep at the shoreline,
/// from which the fit's gradient, extrapolated a spacing down, amplified the fluid's density
/// noise until the wall's density grew threefold in 2.5 ms (mDBC, the beach wave with the
/// Wendland kernel). The determinant's test alone ([`EXTRAPOLATION_MIN_DET`]) depends on the
/// kernel's width: it let that node through.
const EXTRAPOLATION_MIN_KERNEL_SUM: f64 = 0.45;

/// Appends to `terms` the weights (fluid frame index j, w_j, x_j - x) with which first-order
/// moving least squares interpolates the fluid at the point `x`: f(x) = sum_j w_j f_j, exact
/// for linear fields. Where the fit is poorly conditioned ([`EXTRAPOLATION_MIN_DET`]: a mirror
/// image beyond a free surface, where a linear fit from one side gave ghosts at a sloping
/// wall's contact line velocities of 1,000 m/s) the weights are Shepard's; with no fluid
/// particle near, none are appended.
pub(crate) fn mls_weights(
    ns: &NeighbourState,
    kernel: &Kernel,
    x: DVec2,
    (fluid, mass, rho): (&[bool], &[Mass], &[Density]),
    terms: &mut Vec<Term>,
) {
    let start = terms.len();
    near_terms(ns, x, fluid, terms);
    let terms = &mut terms[start..];
    kernel_terms(kernel, (mass, rho), terms);
    fit_weights(terms, |m| {
        Inverse3::new(m, EXTRAPOLATION_MIN_DET).map(|inv| inv.first_row())
    });
}

/// As [`mls_weights`], but the linear fit about `x` is evaluated at `at`: f(at) = f(x) +
/// (at - x) . grad f(x), both from the fluid around `x` (the extrapolation of modified dynamic
/// boundaries from their ghost nodes). Where the fit is poorly conditioned
/// ([`EXTRAPOLATION_MIN_DET`]), Shepard's average at `x`. `terms` holds the fluid particles
/// within the support of `x`, (j, 0, x - x_j), in the order of their ids: [`near_terms`]
/// finds them.
pub(crate) fn mls_extrapolation_weights(
    kernel: &Kernel,
    (x, at): (DVec2, DVec2),
    (mass, rho): (&[Mass], &[Density]),
    terms: &mut [Term],
) {
    kernel_terms(kernel, (mass, rho), terms);
    let d = at - x;
    fit_weights(terms, |m| {
        // m[0][0] is the kernel sum at x.
        if m[0][0] < EXTRAPOLATION_MIN_KERNEL_SUM {
            return None;
        }
        Inverse3::new(m, EXTRAPOLATION_MIN_DET).map(|inv| inv.solve([1.0, d.x, d.y]))
    });
}

/// Appends to `terms` the fluid particles within the support of `x`, (j, 0, x - x_j), in the
/// order of their ids.
pub(crate) fn near_terms(ns: &NeighbourState, x: DVec2, fluid: &[bool], terms: &mut Vec<Term>) {
    near_terms_in(ns, x, &ns.frame.positions, fluid, terms)
}

/// As [`near_terms`], the particles at `positions` (in frame order).
fn near_terms_in(
    ns: &NeighbourState,
    x: DVec2,
    positions: &[DVec2],
    fluid: &[bool],
    terms: &mut Vec<Term>,
) {
    let start = terms.len();
    ns.for_each_near_in(x, positions, |j, d| {
        if fluid[j] {
            terms.push((j, 0.0, d));
        }
    });
    // Sum in the order of the ids, not in the grid's cell order: the result must not depend on
    // when the grid was built (a resumed run builds it at another step) or on where the
    // particles are stored.
    ns.frame.sort_by_id(&mut terms[start..], |t| t.0);
}

/// Turns the terms (j, 0, x - x_j) of [`near_terms`] into (j, V_j W_j, x_j - x).
fn kernel_terms(kernel: &Kernel, (mass, rho): (&[Mass], &[Density]), terms: &mut [Term]) {
    for t in terms.iter_mut() {
        let (j, d) = (t.0, t.2);
        *t = (j, kernel.w(d.length()) * mass[j].0 / rho[j].0, -d);
    }
}

/// The terms (j, V_j W_j, x_j - x) of a fit about x: the fluid particles within the support, in
/// the order of their ids.
fn fit_terms(
    ns: &NeighbourState,
    kernel: &Kernel,
    x: DVec2,
    (positions, fluid, mass, rho): (&[DVec2], &[bool], &[Mass], &[Density]),
) -> Vec<Term> {
    let mut terms = Vec::new();
    near_terms_in(ns, x, positions, fluid, &mut terms);
    kernel_terms(kernel, (mass, rho), &mut terms);
    terms
}

/// The second-order part of a fit's basis, (a, b, a^2 / 2, a b, b^2 / 2) with (a, b) = d / h:
/// in units of h, so that the moment matrix's entries are of one scale.
fn quadratic(d: DVec2, h: f64) -> [f64; 5] {
    let (a, b) = (d.x / h, d.y / h);
    [a, b, 0.5 * a * a, a * b, 0.5 * b * b]
}

/// The moment matrix M = sum_j w_j e(d_j) e(d_j)^T of a fit's terms (j, w_j, d_j) in the
/// basis e.
fn moment_matrix<const N: usize>(
    terms: &[Term],
    basis: impl Fn(DVec2) -> [f64; N],
) -> [[f64; N]; N] {
    let mut m = [[0.0f64; N]; N];
    for &(_, w, d) in terms {
        let e = basis(d);
        for r in 0..N {
            for c in 0..N {
                m[r][c] += w * e[r] * e[c];
            }
        }
    }
    m
}

/// The first-order basis (1, d).
fn linear(d: DVec2) -> [f64; 3] {
    [1.0, d.x, d.y]
}

/// The least pivot ratio of a second-order fit's moment matrix ([`Cholesky::new`]).
const SECOND_ORDER_MIN_PIVOT: f64 = 1e-3;

/// The second-order fit of the fluid about a point x where the field's value is known (a
/// point of a no-slip wall, whose velocity the fluid takes there): f_j - f(x) = g . d_j +
/// d_j^T H d_j / 2 by least squares over the fluid particles within the support, weighted by
/// V_j W_j, d_j = x_j - x. Returns the weights g_j of the gradient, grad f(x) = sum_j g_j
/// (f_j - f(x)), in the order of the ids: exact for quadratic fields, where a first-order fit
/// about a point on a wall averages a boundary layer's gradient over the support (Poiseuille's
/// wall shear 5 % low at h = 1.3 dx, 6.5 % at h = 2 dx). None where the fluid near x is too
/// thin for the five coefficients ([`SECOND_ORDER_MIN_PIVOT`]).
pub fn anchored_gradient(
    ns: &NeighbourState,
    kernel: &Kernel,
    x: DVec2,
    columns: (&[DVec2], &[bool], &[Mass], &[Density]),
) -> Option<Vec<(usize, DVec2)>> {
    let terms = fit_terms(ns, kernel, x, columns);
    let h = kernel.h;
    let basis = |d: DVec2| quadratic(d, h);
    let m = moment_matrix(&terms, basis);
    let chol = Cholesky::new(&m, SECOND_ORDER_MIN_PIVOT)?;
    let rows = [
        chol.solve([1.0, 0.0, 0.0, 0.0, 0.0]),
        chol.solve([0.0, 1.0, 0.0, 0.0, 0.0]),
    ];
    let dot = |r: &[f64; 5], e: &[f64; 5]| r.iter().zip(e).map(|(a, b)| a * b).sum::<f64>();
    Some(
        terms
            .iter()
            .map(|&(j, w, d)| {
                let e = basis(d);
                (j, w * DVec2::new(dot(&rows[0], &e), dot(&rows[1], &e)) / h)
            })
            .collect(),
    )
}

/// Turns the terms (j, V_j W_j, x_j - x) of a fit about x into its weights, with the
/// coefficients `coefficients(M)` gives (None: Shepard's weights instead).
fn fit_weights(terms: &mut [Term], coefficients: impl Fn(&[[f64; 3]; 3]) -> Option<[f64; 3]>) {
    let m = moment_matrix(terms, linear);
    let sum: f64 = terms.iter().map(|t| t.1).sum();
    match coefficients(&m) {
        Some(row) => {
            for t in terms.iter_mut() {
                t.1 *= row[0] + row[1] * t.2.x + row[2] * t.2.y;
            }
        }
        None if sum > 0.0 => {
            for t in terms.iter_mut() {
                t.1 /= sum;
            }
        }
        None => {}
    }
}

/// A fit of the fluid about a point: for each fluid particle j near it, its weights for the
/// field's value at the point and for the field's gradient there, so that f(x) = sum_j w_j f_j
/// and grad f(x) = sum_j g_j f_j; exact for linear fields ([`PointFit::at`]) or for quadratic
/// ones ([`PointFit::second_order_at`]).
#[derive(Clone, Debug, Default)]
pub struct PointFit {
    /// (frame index j, w_j, g_j).
    pub weights: Vec<(usize, f64, DVec2)>,
    /// Whether the fit is linear or of a higher order (false: Shepard's average and no
    /// gradient, where the fluid around the point is too thin for a fit from one side; empty:
    /// no fluid near).
    pub linear: bool,
}

impl PointFit {
    /// The fit at x from the fluid particles (`fluid` marks them) at `positions` (in frame
    /// order) within the support, in the order of their ids; linear where det(M) / (M00 M11
    /// M22) reaches the extrapolation's bound (a point on a wall or a free surface qualifies:
    /// see [`EXTRAPOLATION_MIN_DET`]).
    pub fn at(
        ns: &NeighbourState,
        kernel: &Kernel,
        x: DVec2,
        columns: (&[DVec2], &[bool], &[Mass], &[Density]),
    ) -> PointFit {
        let terms = fit_terms(ns, kernel, x, columns);
        let m = moment_matrix(&terms, linear);
        let sum: f64 = terms.iter().map(|t| t.1).sum();
        match Inverse3::new(&m, EXTRAPOLATION_MIN_DET) {
            Some(inv) => {
                // M is symmetric: its inverse's rows are its columns.
                let rows = [
                    inv.first_row(),
                    inv.solve([0.0, 1.0, 0.0]),
                    inv.solve([0.0, 0.0, 1.0]),
                ];
                let dot = |r: &[f64; 3], d: DVec2| r[0] + r[1] * d.x + r[2] * d.y;
                PointFit {
                    weights: terms
                        .iter()
                        .map(|&(j, w, d)| {
                            (
                                j,
                                w * dot(&rows[0], d),
                                w * DVec2::new(dot(&rows[1], d), dot(&rows[2], d)),
                            )
                        })
                        .collect(),
                    linear: true,
                }
            }
            None if sum > 0.0 => PointFit {
                weights: terms
                    .iter()
                    .map(|&(j, w, _)| (j, w / sum, DVec2::ZERO))
                    .collect(),
                linear: false,
            },
            None => PointFit::default(),
        }
    }

    /// The second-order fit at x: f_j = f(x) + g . d_j + d_j^T H d_j / 2 by least squares over
    /// the fluid particles within the support, weighted by V_j W_j, d_j = x_j - x; its weights
    /// give the value f(x) and the gradient g, exact for quadratic fields. Where the fluid near x
    /// is too thin for the six coefficients ([`SECOND_ORDER_MIN_PIVOT`]), the first-order fit
    /// ([`PointFit::at`]). At a point on a wall the first-order fit reaches the wall from one
    /// side and reads a peak low: round the DFG cylinder at D/dx = 10 (Wendland C2, h = 2 dx) a
    /// pressure peaked at the front stagnation point, falling off over R along the wall and away
    /// from it, has its drag read 7 % low, 2.4 % by the second-order fit (the tests below).
    pub fn second_order_at(
        ns: &NeighbourState,
        kernel: &Kernel,
        x: DVec2,
        columns: (&[DVec2], &[bool], &[Mass], &[Density]),
    ) -> PointFit {
        let terms = fit_terms(ns, kernel, x, columns);
        let h = kernel.h;
        let basis = |d: DVec2| {
            let [a, b, aa, ab, bb] = quadratic(d, h);
            [1.0, a, b, aa, ab, bb]
        };
        let m = moment_matrix(&terms, basis);
        let Some(chol) = Cholesky::new(&m, SECOND_ORDER_MIN_PIVOT) else {
            return PointFit::at(ns, kernel, x, columns);
        };
        let unit = |k: usize| {
            let mut b = [0.0; 6];
            b[k] = 1.0;
            chol.solve(b)
        };
        let rows = [unit(0), unit(1), unit(2)];
        let dot = |r: &[f64; 6], e: &[f64; 6]| r.iter().zip(e).map(|(a, b)| a * b).sum::<f64>();
        PointFit {
            weights: terms
                .iter()
                .map(|&(j, w, d)| {
                    let e = basis(d);
                    let g = DVec2::new(dot(&rows[1], &e), dot(&rows[2], &e)) / h;
                    (j, w * dot(&rows[0], &e), w * g)
                })
                .collect(),
            linear: true,
        }
    }

    /// Whether any fluid particle is near the point.
    pub fn is_wet(&self) -> bool {
        !self.weights.is_empty()
    }

    /// The value of a field (`f(j)` of particle j) at the point.
    pub fn value(&self, f: impl Fn(usize) -> f64) -> f64 {
        self.weights.iter().map(|&(j, w, _)| w * f(j)).sum()
    }

    /// The gradient of a field at the point (zero where the fit is not linear).
    pub fn gradient(&self, f: impl Fn(usize) -> f64) -> DVec2 {
        self.weights.iter().map(|&(j, _, g)| g * f(j)).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::NeighbourSearch;

    /// The fit through a wall point's known value recovers the gradient of a quadratic field
    /// at the wall from the fluid on one side (a jittered lattice filling y > 0): a boundary
    /// layer's u = a y - b y^2 with a cross term, to rounding. The first-order fit about the
    /// same point averages the curvature over the support: it reads du/dy 2.53 against 4.5.
    #[test]
    fn the_fit_through_a_wall_point_is_exact_for_a_quadratic_profile() {
        let dx = 0.02;
        let kernel = Kernel::with_support(KernelKind::WendlandC2, 4.0 * dx);
        let (a, b, c) = (3.0, 40.0, 5.0);
        let field = |x: DVec2| a * x.y - b * x.y * x.y + c * x.x * x.y;
        let mut seed = 11u64;
        let mut jitter = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.2 * dx
        };
        let points: Vec<DVec2> = (0..30)
            .flat_map(|i| (0..12).map(move |j| (i, j)))
            .map(|(i, j)| {
                DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx)
                    + DVec2::new(jitter(), jitter())
            })
            .collect();
        let (world, res) = lattice(kernel, points.into_iter(), dx);
        let ns = res.expect::<NeighbourState>();
        let (pos, fluid, mass, rho) = columns(&world, ns);
        let wall = DVec2::new(0.3, 0.0);
        let g = anchored_gradient(ns, &kernel, wall, (&pos, &fluid, &mass, &rho)).unwrap();
        let grad: DVec2 = g
            .iter()
            .map(|&(j, gj)| gj * (field(pos[j]) - field(wall)))
            .sum();
        let exact = DVec2::new(c * wall.y, a + c * wall.x);
        assert!((grad - exact).length() < 1e-9, "{grad} against {exact}");
        let first = PointFit::at(ns, &kernel, wall, (&pos, &fluid, &mass, &rho));
        let du_dy = first.gradient(|j| field(pos[j])).y;
        assert!(
            du_dy < 0.95 * exact.y,
            "first-order: {du_dy} against {}",
            exact.y
        );
    }

    /// What a fit reads of the particles: positions, fluid mask, masses, densities.
    fn columns(
        world: &World,
        ns: &NeighbourState,
    ) -> (Vec<DVec2>, Vec<bool>, Vec<Mass>, Vec<Density>) {
        (
            ns.frame.positions.clone(),
            ns.frame.mask::<Fluid>(world),
            ns.frame.gather(world, Mass(0.0)),
            ns.frame.gather(world, Density(0.0)),
        )
    }

    /// Fluid particles of mass dx^2 and density 1 at the points, and their neighbour search.
    fn lattice(kernel: Kernel, points: impl Iterator<Item = DVec2>, dx: f64) -> (World, Resources) {
        let mut world = World::new();
        for x in points {
            world.spawn((Position(x), Fluid, Mass(dx * dx), Density(1.0)));
        }
        let mut res = Resources::default();
        res.insert(Stats::default());
        res.insert(kernel);
        let mut search = NeighbourSearch::new(kernel, true, 0.0);
        search.start(&mut world, &mut res).unwrap();
        (world, res)
    }

    /// The second-order fit at a point on a wall (a lattice filling y > 0) gives a quadratic
    /// field's value and gradient there to rounding; the first-order fit reads the value of
    /// one that peaks there 1.2 % low.
    #[test]
    fn the_second_order_fit_is_exact_for_a_quadratic_field_at_a_wall() {
        let dx = 0.02;
        let kernel = Kernel::with_support(KernelKind::WendlandC2, 4.0 * dx);
        // Peaked at the wall point (0.31, 0), falling off over a few h along it and away.
        let field = |x: DVec2| {
            let (a, b) = (x.x - 0.31, x.y);
            10.0 + 0.5 * a - 3.0 * b - 600.0 * a * a + 80.0 * a * b - 400.0 * b * b
        };
        let grad = |x: DVec2| {
            let (a, b) = (x.x - 0.31, x.y);
            DVec2::new(0.5 - 1200.0 * a + 80.0 * b, -3.0 + 80.0 * a - 800.0 * b)
        };
        let points = (0..30).flat_map(|i| {
            (0..12).map(move |j| DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx))
        });
        let (world, res) = lattice(kernel, points, dx);
        let ns = res.expect::<NeighbourState>();
        let (pos, fluid, mass, rho) = columns(&world, ns);
        let cols = (&pos[..], &fluid[..], &mass[..], &rho[..]);
        let wall = DVec2::new(0.31, 0.0);
        let fit = PointFit::second_order_at(ns, &kernel, wall, cols);
        let value = fit.value(|j| field(pos[j]));
        let g = fit.gradient(|j| field(pos[j]));
        assert!(
            (value - field(wall)).abs() < 1e-9,
            "{value} against {}",
            field(wall)
        );
        assert!(
            (g - grad(wall)).length() < 1e-7,
            "{g} against {}",
            grad(wall)
        );
        let first = PointFit::at(ns, &kernel, wall, cols).value(|j| field(pos[j]));
        assert!(
            first < 0.99 * field(wall),
            "first-order: {first} against {}",
            field(wall)
        );
    }

    /// Round a cylinder of D = 10 dx (the DFG cylinder's default; Wendland C2 at h = 2 dx, the
    /// particles on a lattice outside it), a pressure peaked at the front stagnation point,
    /// p = ((1 + cos theta) / 2)^3 exp(-(r - R) / R), integrated as the wall force integrates it
    /// (-p n_x over points dx/2 apart, the fit at each): the second-order fit reads the drag
    /// 2.4 % low, the first-order one 7.0 % low. At D = 20 dx: 0.3 % and 1.8 %. The bounds
    /// (3 % and 1 %) are the second-order fit's figures with some margin for the lattice's
    /// placement; the first-order fit fails both.
    #[test]
    fn the_second_order_fit_reads_the_drag_of_a_peaked_pressure_round_a_cylinder() {
        let r = 0.05;
        let field = |x: DVec2| {
            let (d, rr) = (x, x.length());
            let cos = -d.x / rr;
            (0.5 * (1.0 + cos)).powi(3) * (-(rr - r) / r).exp()
        };
        // The exact drag, by the midpoint rule on 20,000 points.
        let n_exact = 20_000;
        let exact: f64 = (0..n_exact)
            .map(|k| {
                let t = (k as f64 + 0.5) * std::f64::consts::TAU / n_exact as f64;
                let n = DVec2::new(t.cos(), t.sin());
                -field(n * r) * n.x * r * std::f64::consts::TAU / n_exact as f64
            })
            .sum();
        for (d_over_dx, bound) in [(10.0, 0.03), (20.0, 0.01)] {
            let dx = 2.0 * r / d_over_dx;
            let kernel = Kernel::with_support(KernelKind::WendlandC2, 4.0 * dx);
            let m = (0.15 / dx) as i32;
            let points = (-m..m)
                .flat_map(|i| (-m..m).map(move |j| DVec2::new(i as f64 + 0.5, j as f64 + 0.5) * dx))
                .filter(|x| x.length() > r);
            let (world, res) = lattice(kernel, points, dx);
            let ns = res.expect::<NeighbourState>();
            let (pos, fluid, mass, rho) = columns(&world, ns);
            let cols = (&pos[..], &fluid[..], &mass[..], &rho[..]);
            let n = (std::f64::consts::TAU * r / (0.5 * dx)).ceil() as usize;
            let drag = |fit: &dyn Fn(DVec2) -> PointFit| -> f64 {
                (0..n)
                    .map(|k| {
                        let t = (k as f64 + 0.5) * std::f64::consts::TAU / n as f64;
                        let nrm = DVec2::new(t.cos(), t.sin());
                        let p = fit(nrm * r).value(|j| field(pos[j]));
                        -p * nrm.x * r * std::f64::consts::TAU / n as f64
                    })
                    .sum()
            };
            let second = drag(&|x| PointFit::second_order_at(ns, &kernel, x, cols)) / exact - 1.0;
            let first = drag(&|x| PointFit::at(ns, &kernel, x, cols)) / exact - 1.0;
            eprintln!("D/dx = {d_over_dx}: second-order {second:+.4}, first-order {first:+.4}");
            assert!(
                second.abs() < bound,
                "D/dx = {d_over_dx}: second-order drag {second:+.4}"
            );
            assert!(
                first.abs() > bound,
                "D/dx = {d_over_dx}: first-order drag {first:+.4}"
            );
        }
    }
}
