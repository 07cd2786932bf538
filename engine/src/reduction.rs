//! Reductions across the processes of a distributed run, for the Diagnostics systems that run
//! on every process over the particles it owns ([`crate::schedule::System::on_every_process`]):
//! the step size, the divergence checks, the leak counts. A single process has no
//! [`Reduction`]; every helper is then the identity, so such a system reads the same in both.
//!
//! Only order-free reductions are offered: a minimum, a maximum, whether all agree, a count,
//! and every process's values gathered on every process (in process order: a system that
//! gathers sorts what it got, by particle id, before it uses it). A floating-point sum depends
//! on the order of its terms, so sums of energies or masses are left to the systems that see
//! the whole scene (gathered in the order of the particle ids).
//! Every process must make the same calls in the same order (they are collective): a system
//! must not reduce on one process and skip it on another.

use crate::resources::Resources;

/// The collective operations of a distributed run (implemented over MPI by `sph-distributed`).
pub trait Reduce: Send + Sync {
    fn min(&self, x: f64) -> f64;
    fn max(&self, x: f64) -> f64;
    /// A sum of whole numbers: exact, so the same whatever the order.
    fn count(&self, n: u64) -> u64;
    /// Every process's `local`, one after the other in process order, on every process.
    fn gather_all(&self, local: &[f64]) -> Vec<f64>;
    /// Whether this is the first process (where a change made once, as a new particle, is
    /// made).
    fn is_first(&self) -> bool;
}

/// The run's reductions, where it is distributed.
pub struct Reduction(pub Box<dyn Reduce>);

/// The least `x` over the processes.
pub fn min(res: &Resources, x: f64) -> f64 {
    res.get::<Reduction>().map_or(x, |r| r.0.min(x))
}

/// The largest `x` over the processes.
pub fn max(res: &Resources, x: f64) -> f64 {
    res.get::<Reduction>().map_or(x, |r| r.0.max(x))
}

/// Whether `ok` holds on every process.
pub fn all(res: &Resources, ok: bool) -> bool {
    min(res, if ok { 1.0 } else { 0.0 }) != 0.0
}

/// `n` summed over the processes.
pub fn count(res: &Resources, n: u64) -> u64 {
    res.get::<Reduction>().map_or(n, |r| r.0.count(n))
}

/// Every process's `local` on every process, in process order (`local` itself on one).
pub fn gather_all(res: &Resources, local: Vec<f64>) -> Vec<f64> {
    match res.get::<Reduction>() {
        Some(r) => r.0.gather_all(&local),
        None => local,
    }
}

/// Whether this is the first process of the run (always, on a single process).
pub fn is_first(res: &Resources) -> bool {
    res.get::<Reduction>().is_none_or(|r| r.0.is_first())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two processes seen from one: the other holds 5 and 3.
    struct Pair;
    impl Reduce for Pair {
        fn min(&self, x: f64) -> f64 {
            x.min(3.0)
        }
        fn max(&self, x: f64) -> f64 {
            x.max(5.0)
        }
        fn count(&self, n: u64) -> u64 {
            n + 3
        }
        fn gather_all(&self, local: &[f64]) -> Vec<f64> {
            [local, &[5.0, 3.0]].concat()
        }
        fn is_first(&self) -> bool {
            false
        }
    }

    #[test]
    fn without_a_reduction_each_helper_is_the_identity_and_with_one_it_reduces() {
        let mut res = Resources::default();
        assert_eq!(
            (min(&res, 4.0), max(&res, 4.0), count(&res, 4)),
            (4.0, 4.0, 4)
        );
        assert!(all(&res, true) && !all(&res, false));
        assert_eq!(gather_all(&res, vec![4.0]), vec![4.0]);
        assert!(is_first(&res));
        res.insert(Reduction(Box::new(Pair)));
        assert_eq!(gather_all(&res, vec![4.0]), vec![4.0, 5.0, 3.0]);
        assert!(!is_first(&res));
        assert_eq!(
            (min(&res, 4.0), max(&res, 4.0), count(&res, 4)),
            (3.0, 5.0, 7)
        );
    }
}
