//! Changes to the particle set during a run (particles entering, leaving, or changing their
//! components, as at open boundaries), made by the systems of [`Stage::Structure`] once a
//! step, before the first pass.
//!
//! Such a system first decides its changes (a plan, from the particles' values alone and in
//! the order of their ids), then applies them, and records the plan it applied in
//! [`Restructured`]. In a distributed run each process holds only its own particles: the
//! system gathers what its plan needs from every process (through
//! [`crate::reduction::gather_all`]), so that every process decides the same plan, applies it
//! to the particles it owns, and spawns new ones on the first process only
//! ([`crate::reduction::is_first`]; the exchange that follows takes them to their owners).
//! Process 0's copy of the whole scene then gets the same plans through [`Replay`]: given one,
//! a system applies it instead of deciding, so that the copy makes the same changes in the same
//! order as a single process (its storage order, and so the log's, is then the single
//! process's).

use crate::resources::Resources;
use std::any::Any;
use std::sync::Arc;

/// A system's plan of changes, opaque to everything but the system that made it.
pub type Plan = Arc<dyn Any + Send + Sync>;

/// The plans applied in this step's Structure stage, by system name (absent or empty: the
/// particle set did not change).
#[derive(Clone, Default)]
pub struct Restructured(pub Vec<(String, Plan)>);

/// Plans to apply in place of deciding, by system name (a distributed run's copy of the whole
/// scene replays the processes' plans).
#[derive(Clone, Default)]
pub struct Replay(pub Vec<(String, Plan)>);

/// Record that `system` applied `plan` in this step.
pub fn record<T: Any + Send + Sync>(res: &mut Resources, system: &str, plan: T) {
    res.get_or_default::<Restructured>()
        .0
        .push((system.to_string(), Arc::new(plan)));
}

/// Whether this world replays plans made elsewhere: a Structure system then decides nothing,
/// and applies its plan if it was given one ([`replayed`]).
pub fn replaying(res: &Resources) -> bool {
    res.contains::<Replay>()
}

/// The plan `system` is given to replay, if any (taken: a plan is replayed once).
pub fn replayed<T: Any + Send + Sync>(res: &mut Resources, system: &str) -> Option<Arc<T>> {
    let replay = res.get_mut::<Replay>()?;
    let at = replay.0.iter().position(|(name, _)| name == system)?;
    let (_, plan) = replay.0.remove(at);
    plan.downcast::<T>().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recorded_plan_replays_once_to_its_system() {
        let mut res = Resources::default();
        record(&mut res, "a", 7u32);
        let done = res.remove::<Restructured>().unwrap();
        assert!(!replaying(&res));
        res.insert(Replay(done.0));
        assert!(replaying(&res));
        assert!(replayed::<u32>(&mut res, "b").is_none());
        assert_eq!(replayed::<u32>(&mut res, "a").as_deref(), Some(&7));
        assert!(replayed::<u32>(&mut res, "a").is_none());
    }
}
