//! Reductions across the processes of a distributed run, for the Diagnostics systems that run
//! on every process over the particles it owns ([`crate::schedule::System::on_every_process`]):
//! the step size, the divergence checks, the leak counts. A single process has no
//! [`Reduction`]; every helper is then the identity, so such a system reads the same in both.
//!
//! Only order-free reductions are offered: a minimum, a maximum, whether all agree, a count.
//! A floating-point sum depends on the order of its terms, so sums of energies or masses are
//! left to the systems that see the whole scene (gathered in the order of the particle ids).
//! Every process must make the same calls in the same order (they are collective): a system
//! must not reduce on one process and skip it on another.

use crate::resources::Resources;

/// The collective operations of a distributed run (implemented over MPI by `sph-distributed`).
pub trait Reduce: Send + Sync {
    fn min(&self, x: f64) -> f64;
    fn max(&self, x: f64) -> f64;
    /// A sum of whole numbers: exact, so the same whatever the order.
    fn count(&self, n: u64) -> u64;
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
    }

    #[test]
    fn without_a_reduction_each_helper_is_the_identity_and_with_one_it_reduces() {
        let mut res = Resources::default();
        assert_eq!(
            (min(&res, 4.0), max(&res, 4.0), count(&res, 4)),
            (4.0, 4.0, 4)
        );
        assert!(all(&res, true) && !all(&res, false));
        res.insert(Reduction(Box::new(Pair)));
        assert_eq!(
            (min(&res, 4.0), max(&res, 4.0), count(&res, 4)),
            (3.0, 5.0, 7)
        );
    }
}
