//! Stages and the schedule: the order in which systems run within one time step.

use crate::error::SimResult;
use crate::requirements::Requirement;
use crate::resources::Resources;
use hecs::World;
use serde::{Deserialize, Serialize};

/// The stages of a time step, in the order they run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Stage {
    /// Add, remove or regroup particles (open boundaries): once a step, before the first
    /// pass (see [`crate::structure`]).
    Structure,
    /// Build the particle frame and neighbour lists.
    Neighbours,
    /// Impose Dirichlet values, move wavemakers, mirror ghosts.
    BoundaryPre,
    /// Continuity or summation density, Shepard or CSPM corrections.
    Density,
    /// Equation of state, modified pressure, free surface.
    State,
    /// Pressure, viscosity, gravity, heat flux.
    Forces,
    /// Repulsive boundary forces.
    BoundaryForces,
    /// Advance the state by one step.
    Integrate,
    /// Geometric reflection, periodic wrap.
    BoundaryPost,
    /// Checks and statistics, on the state after the step (the clock has advanced).
    Diagnostics,
    /// Logging.
    Record,
}

impl Stage {
    pub const ALL: [Stage; 11] = [
        Stage::Structure,
        Stage::Neighbours,
        Stage::BoundaryPre,
        Stage::Density,
        Stage::State,
        Stage::Forces,
        Stage::BoundaryForces,
        Stage::Integrate,
        Stage::BoundaryPost,
        Stage::Diagnostics,
        Stage::Record,
    ];
}

/// A unit of work run once per step in its stage.
pub trait System: Send {
    /// A short name, shown by `sph run --verbose` and in errors.
    fn name(&self) -> &str;
    /// What the system needs of the scene, checked at the start when it is added with
    /// [`Simulation::add_system`](crate::simulation::Simulation::add_system) (see
    /// [`crate::requirements`]); a system added by a plugin may leave this to the plugin.
    fn requires(&self) -> Vec<Requirement> {
        Vec::new()
    }
    /// Called once before the first step (or the first step after a restore).
    fn start(&mut self, _world: &mut World, _res: &mut Resources) -> SimResult<()> {
        Ok(())
    }
    /// Do the step's work.
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()>;
    /// Called once when the run ends (normally or not): flush files, print nothing.
    fn finish(&mut self, _world: &mut World, _res: &mut Resources) -> SimResult<()> {
        Ok(())
    }
    /// A distributed run's Diagnostics system that runs on every process, over the particles
    /// each owns (those without [`crate::components::Halo`]), every step, agreeing through
    /// [`crate::reduction`] on anything global: the step size, the divergence checks. Its
    /// stats must then be the same on every process. The others run on process 0's copy of
    /// the whole scene, at the steps [`System::needs_scene_at`] asks for.
    fn on_every_process(&self) -> bool {
        false
    }
    /// A distributed run's Diagnostics or Record system that sees the whole scene: whether it
    /// must see it at the step `clock` has just ended (process 0 then gathers every particle).
    /// Every step unless the system says otherwise (a figure taken every N steps, a frame):
    /// the gather is the cost of a distributed run that such a system saves.
    fn needs_scene_at(&self, _clock: &crate::simulation::Clock) -> bool {
        true
    }
    /// A stepping system (`Neighbours` to `BoundaryPost`): which particles its run reads, as
    /// a distributed run needs to know it. Each process holds copies of the other processes'
    /// particles near its own; it refreshes them before a system that reads them after some
    /// system wrote values from neighbours (which the copies, missing their own far
    /// neighbours, get wrong), and holds copies as far as the farthest system reaches. The
    /// default, a sum over the neighbour lists, is safe for any system; saying less saves
    /// refreshes, and a system that reads farther must say how far (called once, after
    /// `start`).
    fn neighbourhood(&self, _world: &World, _res: &Resources) -> Neighbourhood {
        Neighbourhood::Sums { beyond: 0.0 }
    }
}

/// How far a stepping system's run reads from each particle (see [`System::neighbourhood`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Neighbourhood {
    /// Each particle's own values only (an equation of state, an integrator, a reflection).
    Own,
    /// The neighbours' values, writing nothing to a particle from them (the neighbour search,
    /// a system that only keeps what it read for a later one).
    Reads,
    /// Each particle's values from the others' within one neighbour-list radius and `beyond`
    /// metres more (a fit at a point that far away, such as a ghost's image; or a second
    /// pair sum over the first one's results in the same run, `beyond` = the radius).
    Sums { beyond: f64 },
}

impl Neighbourhood {
    /// Whether the system needs the copies current before it runs.
    pub fn reads(self) -> bool {
        !matches!(self, Neighbourhood::Own)
    }
    /// Whether the system leaves the copies wrong (until the next refresh).
    pub fn writes(self) -> bool {
        matches!(self, Neighbourhood::Sums { .. })
    }
    /// How far past one neighbour-list radius it reads, m.
    pub fn beyond(self) -> f64 {
        match self {
            Neighbourhood::Sums { beyond } => beyond.max(0.0),
            _ => 0.0,
        }
    }
}

/// A system made of a closure.
pub struct FnSystem<F> {
    name: String,
    f: F,
    neighbourhood: Neighbourhood,
}

impl<F> FnSystem<F> {
    /// Says the closure reads and writes each particle's own values only.
    pub fn own(mut self) -> Self {
        self.neighbourhood = Neighbourhood::Own;
        self
    }
    /// Says how far the closure reads (see [`System::neighbourhood`]).
    pub fn reading(mut self, neighbourhood: Neighbourhood) -> Self {
        self.neighbourhood = neighbourhood;
        self
    }
}

impl<F> System for FnSystem<F>
where
    F: FnMut(&mut World, &mut Resources) -> SimResult<()> + Send,
{
    fn name(&self) -> &str {
        &self.name
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        (self.f)(world, res)
    }
    fn neighbourhood(&self, _world: &World, _res: &Resources) -> Neighbourhood {
        self.neighbourhood
    }
}

/// Wrap a closure as a system.
pub fn system<F>(name: impl Into<String>, f: F) -> FnSystem<F>
where
    F: FnMut(&mut World, &mut Resources) -> SimResult<()> + Send,
{
    FnSystem {
        name: name.into(),
        f,
        neighbourhood: Neighbourhood::Sums { beyond: 0.0 },
    }
}

/// Systems by stage; within a stage, in the order they were added.
#[derive(Default)]
pub struct Schedule {
    systems: Vec<(Stage, Box<dyn System>)>,
    /// Wall time spent in each system's `run`, same order as `systems`.
    times: Vec<std::time::Duration>,
}

impl Schedule {
    pub fn add(&mut self, stage: Stage, system: impl System + 'static) {
        self.add_boxed(stage, Box::new(system));
    }

    pub fn add_boxed(&mut self, stage: Stage, system: Box<dyn System>) {
        // Keep the list sorted by stage; a stable insert after the last system of the same stage.
        let at = self.systems.partition_point(|(s, _)| *s <= stage);
        self.systems.insert(at, (stage, system));
        self.times.insert(at, std::time::Duration::ZERO);
    }

    /// Adds a system before the systems already in its stage: one that changes the set of
    /// particles (an inlet creating them) runs before the neighbour search sees them.
    pub fn add_first(&mut self, stage: Stage, system: Box<dyn System>) {
        let at = self.systems.partition_point(|(s, _)| *s < stage);
        self.systems.insert(at, (stage, system));
        self.times.insert(at, std::time::Duration::ZERO);
    }

    /// (stage, name) of every system, in run order.
    pub fn list(&self) -> Vec<(Stage, String)> {
        self.systems
            .iter()
            .map(|(s, sys)| (*s, sys.name().to_string()))
            .collect()
    }

    /// (stage, name, seconds spent in `run`) of every system, in run order.
    pub fn timings(&self) -> Vec<(Stage, String, f64)> {
        self.systems
            .iter()
            .zip(&self.times)
            .map(|((s, sys), t)| (*s, sys.name().to_string(), t.as_secs_f64()))
            .collect()
    }

    pub fn contains(&self, name: &str) -> bool {
        self.systems.iter().any(|(_, s)| s.name() == name)
    }

    /// Run the systems of the stages in `range` (inclusive), in order.
    pub fn run_stages(
        &mut self,
        from: Stage,
        to: Stage,
        world: &mut World,
        res: &mut Resources,
    ) -> SimResult<()> {
        self.run_stages_where((from, to), world, res, |_| true)
    }

    /// Like [`Schedule::run_stages`], only the systems `pick` takes.
    pub fn run_stages_where(
        &mut self,
        (from, to): (Stage, Stage),
        world: &mut World,
        res: &mut Resources,
        pick: impl Fn(&dyn System) -> bool,
    ) -> SimResult<()> {
        for ((stage, sys), t) in self.systems.iter_mut().zip(self.times.iter_mut()) {
            if *stage >= from && *stage <= to && pick(sys.as_ref()) {
                let t0 = std::time::Instant::now();
                sys.run(world, res)?;
                *t += t0.elapsed();
            }
        }
        Ok(())
    }

    /// Like [`Schedule::run_stages`], calling `before` with each system before it runs (a
    /// distributed run refreshes its copies there).
    pub fn run_stages_with(
        &mut self,
        (from, to): (Stage, Stage),
        world: &mut World,
        res: &mut Resources,
        before: &mut dyn FnMut(&dyn System, &mut World, &mut Resources) -> SimResult<()>,
    ) -> SimResult<()> {
        for ((stage, sys), t) in self.systems.iter_mut().zip(self.times.iter_mut()) {
            if *stage >= from && *stage <= to {
                before(sys.as_ref(), world, res)?;
                let t0 = std::time::Instant::now();
                sys.run(world, res)?;
                *t += t0.elapsed();
            }
        }
        Ok(())
    }

    /// Each system of the stages `from..=to` with its [`Neighbourhood`], in run order.
    pub fn neighbourhoods(
        &self,
        (from, to): (Stage, Stage),
        world: &World,
        res: &Resources,
    ) -> Vec<(String, Neighbourhood)> {
        self.systems
            .iter()
            .filter(|(stage, _)| *stage >= from && *stage <= to)
            .map(|(_, sys)| (sys.name().to_string(), sys.neighbourhood(world, res)))
            .collect()
    }

    /// Whether some system of the stages `from..=to` that `pick` takes says true.
    pub fn any_where(
        &self,
        (from, to): (Stage, Stage),
        pick: impl Fn(&dyn System) -> bool,
    ) -> bool {
        self.systems
            .iter()
            .any(|(stage, sys)| *stage >= from && *stage <= to && pick(sys.as_ref()))
    }

    /// Call every system's `start`, in run order.
    pub fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        for (_, sys) in self.systems.iter_mut() {
            sys.start(world, res)?;
        }
        Ok(())
    }

    /// Call every system's `finish`; reports the first error after finishing all of them.
    pub fn finish(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let mut first = Ok(());
        for (_, sys) in self.systems.iter_mut() {
            let r = sys.finish(world, res);
            if first.is_ok() {
                first = r;
            }
        }
        first
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulation::{Clock, Stats};

    /// Counts its runs in a stat; runs on every process or needs the scene every `every` steps.
    struct Counter {
        name: &'static str,
        everywhere: bool,
        every: u64,
    }

    impl System for Counter {
        fn name(&self) -> &str {
            self.name
        }
        fn run(&mut self, _: &mut World, res: &mut Resources) -> SimResult<()> {
            let s = res.expect_mut::<Stats>();
            let n = s.get(self.name).unwrap_or(0.0);
            s.set(self.name, n + 1.0);
            Ok(())
        }
        fn on_every_process(&self) -> bool {
            self.everywhere
        }
        fn needs_scene_at(&self, clock: &Clock) -> bool {
            clock.step.is_multiple_of(self.every)
        }
    }

    #[test]
    fn runs_the_systems_picked_and_asks_which_need_the_scene() {
        let mut schedule = Schedule::default();
        let counter = |name, everywhere, every| Counter {
            name,
            everywhere,
            every,
        };
        schedule.add(Stage::Diagnostics, counter("check", true, 1));
        schedule.add(Stage::Diagnostics, counter("figures", false, 20));
        schedule.add(Stage::Integrate, counter("step", false, 1));
        let (mut world, mut res) = (World::new(), Resources::default());
        res.insert(Stats::default());
        let span = (Stage::Diagnostics, Stage::Record);
        schedule
            .run_stages_where(span, &mut world, &mut res, |s| s.on_every_process())
            .unwrap();
        let ran = |res: &Resources, k| res.expect::<Stats>().get(k);
        assert_eq!(ran(&res, "check"), Some(1.0));
        assert_eq!((ran(&res, "figures"), ran(&res, "step")), (None, None));
        let needs = |step| {
            let clock = Clock {
                step,
                ..Clock::default()
            };
            schedule.any_where(span, |s| !s.on_every_process() && s.needs_scene_at(&clock))
        };
        assert!(needs(40) && !needs(41));
    }
}
