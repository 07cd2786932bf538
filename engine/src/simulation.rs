//! The simulation: a world of particles, shared resources and a schedule of systems.

use crate::components::{ParticleId, Position};
use crate::error::{SimError, SimResult};
use crate::registry::ComponentRegistry;
use crate::requirements::{Declared, Requirement};
use crate::resources::Resources;
use crate::schedule::{Schedule, Stage, System};
use hecs::World;
use std::collections::BTreeMap;

/// Step counter and simulated time. Systems of the stages up to `BoundaryPost` see the time at
/// the start of the step; `Diagnostics` and `Record` see it after the step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Clock {
    pub step: u64,
    pub time: f64,
    /// The step size of the coming step, s.
    pub dt: f64,
}

/// Scalar diagnostics of the latest step, by name; the recorder logs them.
#[derive(Clone, Debug, Default)]
pub struct Stats {
    pub values: BTreeMap<String, f64>,
}

impl Stats {
    pub fn set(&mut self, name: &str, value: f64) {
        self.values.insert(name.to_string(), value);
    }
    pub fn get(&self, name: &str) -> Option<f64> {
        self.values.get(name).copied()
    }
}

/// A resource present when the particles were restored (from a log's frame) rather than set up:
/// a system whose `start` would derive state that the frame already holds, as it stood in the
/// uninterrupted run, keeps the frame's (summation density, which that run computed before the
/// step's last shift of the particles, not after it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Restored;

/// How many passes through the stages `Neighbours` to `BoundaryPost` make one time step: 1 for
/// one-stage integrators (Euler), 2 for the symplectic scheme. Set by the integrator's plugin.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Passes(pub u32);

/// The pass now running within the step (0-based), for systems that act differently in each.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Substep {
    pub index: u32,
    pub count: u32,
}

/// A system's request to end the run early (e.g. steady state reached), with the reason.
#[derive(Clone, Debug, Default)]
pub struct Control {
    pub stop: Option<String>,
}

/// The next free particle id (a resource). [`Simulation::start`] sets it past the largest id
/// in the world; take ids from it for particles created during a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ParticleIds {
    next: u64,
}

impl ParticleIds {
    /// A counter whose next id is `next` (a resumed run's, as its log recorded it).
    pub fn starting_at(next: u64) -> Self {
        ParticleIds { next }
    }

    /// A new id, never given before in this run.
    pub fn allocate(&mut self) -> ParticleId {
        let id = ParticleId(self.next);
        self.next += 1;
        id
    }

    /// The id the next call to [`ParticleIds::allocate`] returns.
    pub fn peek(&self) -> u64 {
        self.next
    }
}

/// Give every particle (an entity with a `Position`) that has no id one, in storage order
/// (archetype by archetype, row by row), after the largest id present; returns how many.
pub fn number_particles(world: &mut World, ids: &mut ParticleIds) -> usize {
    let largest = world
        .query::<&ParticleId>()
        .iter()
        .map(|id| id.0 + 1)
        .max()
        .unwrap_or(0);
    ids.next = ids.next.max(largest);
    let missing: Vec<hecs::Entity> = world
        .query::<(hecs::Entity, &Position)>()
        .without::<&ParticleId>()
        .iter()
        .map(|(e, _)| e)
        .collect();
    for &e in &missing {
        let id = ids.allocate();
        world.insert_one(e, id).expect("queried just now");
    }
    missing.len()
}

/// Something that sets part of a scene up: spawns its particles, inserts its resources, adds
/// its systems and registers its components. Boundary treatments are plugins.
pub trait Plugin {
    fn name(&self) -> &str;
    fn build(&self, sim: &mut Simulation) -> SimResult<()>;
    /// What the plugin needs of the scene (other plugins, resources, an order), checked by
    /// [`Simulation::start`]; see [`crate::requirements`].
    fn requires(&self) -> Vec<Requirement> {
        Vec::new()
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum RunEnd {
    /// The end time was reached.
    EndTime,
    /// A system asked to stop (the reason).
    Stopped(String),
}

pub struct Simulation {
    pub world: World,
    pub resources: Resources,
    pub schedule: Schedule,
    started: bool,
    plugins: Vec<String>,
    /// The plugins whose `build` is running (innermost last): they own the systems added.
    building: Vec<String>,
    requirements: Vec<Declared>,
}

impl Default for Simulation {
    fn default() -> Self {
        Self::new()
    }
}

impl Simulation {
    /// An empty simulation with the engine's components registered and a zero clock.
    pub fn new() -> Self {
        let mut resources = Resources::default();
        resources.insert(ComponentRegistry::default());
        resources.insert(Clock::default());
        resources.insert(Stats::default());
        resources.insert(Control::default());
        resources.insert(ParticleIds::default());
        Simulation {
            world: World::new(),
            resources,
            schedule: Schedule::default(),
            started: false,
            plugins: Vec::new(),
            building: Vec::new(),
            requirements: Vec::new(),
        }
    }

    /// Builds the plugin into the scene and records its requirements (checked at the start).
    pub fn add_plugin(&mut self, plugin: &dyn Plugin) -> SimResult<()> {
        let name = plugin.name().to_string();
        self.declare(format!("plugin `{name}`"), plugin.requires());
        self.plugins.push(name.clone());
        self.building.push(name);
        let built = plugin.build(self);
        self.building.pop();
        built
    }

    fn declare(&mut self, who: String, needs: Vec<Requirement>) {
        let plugins_before = self.plugins.len();
        self.requirements
            .extend(needs.into_iter().map(|needs| Declared {
                who: who.clone(),
                needs,
                plugins_before,
            }));
    }

    /// Every requirement of the plugins and systems added, or the first one the scene lacks.
    pub fn check_requirements(&self) -> SimResult<()> {
        for r in &self.requirements {
            if let Some(needs) = r.unmet(&self.plugins, &self.resources) {
                return Err(SimError::Requirement {
                    who: r.who.clone(),
                    needs,
                });
            }
        }
        Ok(())
    }

    /// Names of the plugins added, in order.
    pub fn plugins(&self) -> &[String] {
        &self.plugins
    }

    /// Adds a system to a stage (after the systems already in it) and records its
    /// requirements (checked at the start).
    pub fn add_system(&mut self, stage: Stage, system: impl System + 'static) {
        self.declare_system(&system);
        self.schedule.add(stage, system);
    }

    /// As [`Simulation::add_system`], but before the systems already in the stage.
    pub fn add_system_first(&mut self, stage: Stage, system: impl System + 'static) {
        self.declare_system(&system);
        self.schedule.add_first(stage, Box::new(system));
    }

    fn declare_system(&mut self, system: &dyn System) {
        let who = match self.building.last() {
            Some(plugin) => format!("system `{}` (of plugin `{plugin}`)", system.name()),
            None => format!("system `{}`", system.name()),
        };
        self.declare(who, system.requires());
    }

    pub fn registry(&self) -> &ComponentRegistry {
        self.resources.expect::<ComponentRegistry>()
    }

    pub fn registry_mut(&mut self) -> &mut ComponentRegistry {
        self.resources.expect_mut::<ComponentRegistry>()
    }

    pub fn clock(&self) -> Clock {
        *self.resources.expect::<Clock>()
    }

    pub fn clock_mut(&mut self) -> &mut Clock {
        self.resources.expect_mut::<Clock>()
    }

    pub fn stats(&self) -> &Stats {
        self.resources.expect::<Stats>()
    }

    /// Replace the particles and the clock, e.g. with a frame read from a log (the
    /// [`Restored`] resource then tells the systems' `start`).
    pub fn restore(&mut self, world: World, clock: Clock) {
        self.world = world;
        *self.clock_mut() = clock;
        self.started = false;
        self.resources.insert(Restored);
    }

    /// Check the requirements of the plugins and systems added, number the particles that
    /// have no id yet, then run every system's `start` (once; `step` calls it if needed).
    pub fn start(&mut self) -> SimResult<()> {
        if !self.started {
            self.check_requirements()?;
            self.started = true;
            number_particles(&mut self.world, self.resources.expect_mut::<ParticleIds>());
            self.schedule.start(&mut self.world, &mut self.resources)?;
        }
        Ok(())
    }

    /// Advance one time step through all stages (the first ones once per integrator pass).
    pub fn step(&mut self) -> SimResult<()> {
        self.advance()?;
        self.diagnose()
    }

    /// The first half of [`Simulation::step`]: the Structure stage, the stages `Neighbours` to
    /// `BoundaryPost` once per integrator pass, then the clock moves on (a distributed run's processes each do this
    /// on their own particles; one of them then diagnoses the whole).
    pub fn advance(&mut self) -> SimResult<()> {
        self.advance_with(&mut |_, _, _| Ok(()))
    }

    /// [`Simulation::advance`], calling `before` with each system of the passes before it runs.
    pub fn advance_with(
        &mut self,
        before: &mut dyn FnMut(&dyn System, &mut World, &mut Resources) -> SimResult<()>,
    ) -> SimResult<()> {
        self.restructure()?;
        self.advance_passes_with(before)
    }

    /// The step's [`Stage::Structure`]: the particle set changes (once a step, before the
    /// first pass). A distributed run calls it on its own, then
    /// [`Simulation::advance_passes_with`].
    pub fn restructure(&mut self) -> SimResult<()> {
        self.start()?;
        if !(self.clock().dt > 0.0) {
            return Err(SimError::config(
                "dt",
                format!("time step must be positive, got {}", self.clock().dt),
            ));
        }
        let passes = self.resources.get::<Passes>().map_or(1, |p| p.0.max(1));
        self.resources.insert(Substep {
            index: 0,
            count: passes,
        });
        self.resources.remove::<crate::structure::Restructured>();
        self.schedule.run_stages(
            Stage::Structure,
            Stage::Structure,
            &mut self.world,
            &mut self.resources,
        )
    }

    /// The passes of a step after its [`Stage::Structure`]: the stages `Neighbours` to
    /// `BoundaryPost` once per integrator pass, then the clock moves on.
    pub fn advance_passes_with(
        &mut self,
        before: &mut dyn FnMut(&dyn System, &mut World, &mut Resources) -> SimResult<()>,
    ) -> SimResult<()> {
        self.start()?;
        let passes = self.resources.get::<Passes>().map_or(1, |p| p.0.max(1));
        for index in 0..passes {
            self.resources.insert(Substep {
                index,
                count: passes,
            });
            self.schedule.run_stages_with(
                (Stage::Neighbours, Stage::BoundaryPost),
                &mut self.world,
                &mut self.resources,
                before,
            )?;
        }
        {
            let c = self.clock_mut();
            c.time += c.dt;
            c.step += 1;
        }
        Ok(())
    }

    /// The second half of [`Simulation::step`]: the stages `Diagnostics` and `Record`, on the
    /// state after the step.
    pub fn diagnose(&mut self) -> SimResult<()> {
        self.schedule.run_stages(
            Stage::Diagnostics,
            Stage::Record,
            &mut self.world,
            &mut self.resources,
        )
    }

    /// Step until `t_end` (within half a step) or until a system asks to stop. `on_step` sees
    /// the clock after each step (for a progress bar). Does not call `finish`.
    pub fn run_until(&mut self, t_end: f64, mut on_step: impl FnMut(&Clock)) -> SimResult<RunEnd> {
        self.run_while(t_end, |c| {
            on_step(c);
            true
        })
    }

    /// Like [`Simulation::run_until`]; `on_step` returns false to stop the run (e.g. on Ctrl-C),
    /// which then ends with `RunEnd::Stopped("interrupted")`.
    pub fn run_while(
        &mut self,
        t_end: f64,
        mut on_step: impl FnMut(&Clock) -> bool,
    ) -> SimResult<RunEnd> {
        self.start()?;
        loop {
            let c = self.clock();
            if c.time >= t_end - 0.5 * c.dt {
                return Ok(RunEnd::EndTime);
            }
            self.step()?;
            if !on_step(&self.clock()) {
                return Ok(RunEnd::Stopped("interrupted".into()));
            }
            if let Some(reason) = self.resources.expect_mut::<Control>().stop.take() {
                return Ok(RunEnd::Stopped(reason));
            }
        }
    }

    /// End the run: every system's `finish` (the recorder writes the last frame and closes the log).
    pub fn finish(&mut self) -> SimResult<()> {
        self.schedule.finish(&mut self.world, &mut self.resources)
    }
}
