//! Distributed runs (the `mpi` feature): `mpirun -n N sph run SCENE ...` splits the particles
//! among N processes by slabs along x and writes one log, the same bit for bit as a
//! single-process run's.
//!
//! Each process builds the whole scene, then keeps the particles of its slab (the cuts at the
//! x quantiles of the particles at the start, equal counts; moved to the owned particles'
//! quantiles when one process owns more than 1.2 times the mean) and copies of those of the other
//! slabs within a thin halo: the support plus the Verlet skin, plus how far the farthest stepping
//! system reads past its neighbour lists (`System::neighbourhood`: a ghost's fit at its image,
//! a second sum over a first one's results), plus two drifts. Copies are refreshed in place:
//! each owner sends the current rows of the particles another process holds copies of, in the
//! order of their ids, and they are written over the copies (nothing is spawned, the neighbour
//! lists stand). That happens before each step, and within the step before each system that
//! reads its neighbours once some system has summed over neighbours since the last refresh
//! (its results are wrong on the outer copies, which miss their own far neighbours); systems
//! that only touch each particle's own values (an equation of state, an integrator) need none.
//! All processes run the same schedule, so they refresh at the same points. When some particle
//! has moved more than a drift (half the support plus skin) since the last full exchange, or
//! the cuts move, the exchange at the step's start is full: each process sends its particles
//! to the process that owns their slab now and copies to those whose halo they are in, and
//! every copy is dropped and made again. The two drifts of extra depth are what owners and
//! copies may each move between full exchanges.
//!
//! After the step, the Diagnostics systems that say they run on every process (the divergence
//! checks, the step size, the leak counts: `System::on_every_process`) run on each over the
//! particles it owns and agree through `sph_engine::reduction` (minima, maxima, counts: the same
//! in any order). Only at the steps where another diagnostic or the recorder needs the whole
//! scene (`System::needs_scene_at`: the stats and frame steps), where the run ends or is
//! interrupted, or where a check failed somewhere, process 0 gathers the owned particles into a
//! copy of the whole scene (the mirror, the rows in the order of their ids, which is the
//! single-process storage order) and runs those on it, so that every stat, check message and
//! frame is the single-process one. The counts that systems of the step itself log
//! (reflections, wall images) are counted on the owned particles and summed there, and the
//! largest viscous and temperature rates (the step bound, the heat plate's steady state) taken
//! over the owned particles and then over the processes; the
//! neighbour rebuilds the single process would have made are found from the owned particles'
//! moves, pass by pass (their own lists are rebuilt after every exchange).
//!
//! `sph resume` runs the same way from a log's frame, at any number of processes.
//!
//! Periodic axes: along x the first and the last slab meet across the seam (their halos wrap
//! round it); along y nothing changes.
//!
//! The particle set changes only in the Structure stage at a step's start (open boundaries'
//! inflow and outflow, see [`sph_engine::structure`]): every process runs it on its own
//! particles, the systems deciding one plan from all of them; process 0's copy of the scene
//! replays the plans, so its storage order stays the single process's; and the exchange that
//! follows is a full one (the new particles to their owners, every copy made again).
//!
//! Without the `mpi` feature the crate is empty: the default build needs no MPI.

#![cfg(feature = "mpi")]

mod rows;

use mpi::collective::SystemOperation;
use mpi::datatype::{Partition, PartitionMut};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use rows::Layout;
use sph_cases::runner::{self, Progress, RunOutcome};
use sph_cases::{AnyScene, Failure};
use sph_engine::cell_grid::{Periodic, Periodicity};
use sph_engine::prelude::*;
use sph_engine::reduction::{Reduce, Reduction};
use sph_engine::structure::{Replay, Restructured};
use sph_systems::boundary::walls::{Segment, WallSets, Walls};
use sph_systems::fluid::momentum::MaxViscousRate;
use sph_systems::fluid::timestep::StepBound;
use sph_systems::heat::MaxTemperatureRate;
use sph_systems::neighbours::NeighbourState;
use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

/// Stats that systems of the step itself set: counts, summed over the processes' owned
/// particles. Any other such stat stops a distributed run (it would not know how to combine it).
const SUMMED: [&str; 5] = [
    "free_surface_particles",
    "reflections",
    "reflections_total",
    "reflections_given_up",
    "wall_images",
];
const REBUILDS: &str = "neighbour_rebuilds";

/// The processes of the run.
pub struct Ranks {
    pub comm: SimpleCommunicator,
    pub rank: usize,
    pub size: usize,
}

impl Ranks {
    pub fn new(comm: SimpleCommunicator) -> Self {
        let (rank, size) = (comm.rank() as usize, comm.size() as usize);
        Ranks { comm, rank, size }
    }

    fn any(&self, local: bool) -> bool {
        let mut out = 0i32;
        self.comm
            .all_reduce_into(&(local as i32), &mut out, SystemOperation::max());
        out != 0
    }

    fn max(&self, local: f64) -> f64 {
        let mut out = 0.0f64;
        self.comm
            .all_reduce_into(&local, &mut out, SystemOperation::max());
        out
    }

    /// Every process's `send[r]` to process r; returns what each process sent to this one.
    fn all_to_all(&self, send: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let counts: Vec<i32> = send.iter().map(|s| s.len() as i32).collect();
        let mut recv_counts = vec![0i32; self.size];
        self.comm.all_to_all_into(&counts[..], &mut recv_counts[..]);
        let displs = offsets(&counts);
        let recv_displs = offsets(&recv_counts);
        let flat: Vec<f64> = send.concat();
        let mut buf = vec![0.0f64; recv_counts.iter().sum::<i32>() as usize];
        {
            let sp = Partition::new(&flat[..], &counts[..], &displs[..]);
            let mut rp = PartitionMut::new(&mut buf[..], &recv_counts[..], &recv_displs[..]);
            self.comm.all_to_all_varcount_into(&sp, &mut rp);
        }
        (0..self.size)
            .map(|r| {
                let a = recv_displs[r] as usize;
                buf[a..a + recv_counts[r] as usize].to_vec()
            })
            .collect()
    }

    /// Every process's `send` gathered on process 0 (empty elsewhere), by process.
    fn gather(&self, send: &[f64]) -> Vec<Vec<f64>> {
        let root = self.comm.process_at_rank(0);
        let n = send.len() as i32;
        if self.rank == 0 {
            let mut counts = vec![0i32; self.size];
            root.gather_into_root(&n, &mut counts[..]);
            let displs = offsets(&counts);
            let mut buf = vec![0.0f64; counts.iter().sum::<i32>() as usize];
            {
                let mut rp = PartitionMut::new(&mut buf[..], &counts[..], &displs[..]);
                root.gather_varcount_into_root(send, &mut rp);
            }
            (0..self.size)
                .map(|r| {
                    let a = displs[r] as usize;
                    buf[a..a + counts[r] as usize].to_vec()
                })
                .collect()
        } else {
            root.gather_into(&n);
            root.gather_varcount_into(send);
            Vec::new()
        }
    }

    /// Process 0's `values` on every process.
    fn broadcast(&self, values: &mut Vec<f64>) {
        let root = self.comm.process_at_rank(0);
        let mut n = values.len() as i32;
        root.broadcast_into(&mut n);
        values.resize(n as usize, 0.0);
        root.broadcast_into(&mut values[..]);
    }
}

/// The reductions of [`sph_engine::reduction`] over MPI, on a communicator of their own (so
/// that they never interleave with the exchange's messages).
struct MpiReduce(SimpleCommunicator);

// SAFETY: the systems that reduce run one at a time on the thread that steps the simulation
// (the main thread, which initialised MPI with `Threading::Serialized`); rayon's workers never
// touch the communicator.
unsafe impl Send for MpiReduce {}
unsafe impl Sync for MpiReduce {}

impl Reduce for MpiReduce {
    fn min(&self, x: f64) -> f64 {
        let mut out = 0.0f64;
        self.0.all_reduce_into(&x, &mut out, SystemOperation::min());
        out
    }
    fn max(&self, x: f64) -> f64 {
        let mut out = 0.0f64;
        self.0.all_reduce_into(&x, &mut out, SystemOperation::max());
        out
    }
    fn count(&self, n: u64) -> u64 {
        let mut out = 0u64;
        self.0.all_reduce_into(&n, &mut out, SystemOperation::sum());
        out
    }
    fn gather_all(&self, local: &[f64]) -> Vec<f64> {
        let size = self.0.size() as usize;
        let mut counts = vec![0i32; size];
        self.0
            .all_gather_into(&(local.len() as i32), &mut counts[..]);
        let displs = offsets(&counts);
        let mut buf = vec![0.0f64; counts.iter().sum::<i32>() as usize];
        {
            let mut rp = PartitionMut::new(&mut buf[..], &counts[..], &displs[..]);
            self.0.all_gather_varcount_into(local, &mut rp);
        }
        buf
    }
    fn is_first(&self) -> bool {
        self.0.rank() == 0
    }
}

fn offsets(counts: &[i32]) -> Vec<i32> {
    counts
        .iter()
        .scan(0, |acc, &c| {
            let a = *acc;
            *acc += c;
            Some(a)
        })
        .collect()
}

/// The slabs: process r owns x in [cuts[r - 1], cuts[r]). Along a periodic x the first and
/// the last slab meet across the seam, and each one's halo wraps round it (a periodic y needs
/// nothing: every slab holds the whole height, and the neighbour search takes the minimum
/// image).
struct Slabs {
    cuts: Vec<f64>,
    halo: f64,
    period: Option<Periodic>,
}

impl Slabs {
    /// Cuts at the quantiles of `xs` (equal counts per slab).
    fn balanced(mut xs: Vec<f64>, size: usize, halo: f64, period: Option<Periodic>) -> Self {
        xs.sort_by(f64::total_cmp);
        let cuts = (1..size).map(|r| xs[r * xs.len() / size]).collect();
        Slabs { cuts, halo, period }
    }

    /// `x` in the periodic domain (itself without a periodic x).
    fn wrapped(&self, x: f64) -> f64 {
        self.period.map_or(x, |p| p.wrap(DVec2::new(x, 0.0)).x)
    }

    /// Where process r holds particles, owned or copies, until the next full exchange: its
    /// slab, the halo and a drift either side.
    fn held(&self, r: usize, drift: f64) -> (f64, f64) {
        let lo = if r == 0 {
            f64::NEG_INFINITY
        } else {
            self.cuts[r - 1]
        };
        let hi = self.cuts.get(r).copied().unwrap_or(f64::INFINITY);
        (lo - self.halo - drift, hi + self.halo + drift)
    }

    fn owner(&self, x: f64) -> usize {
        let x = self.wrapped(x);
        self.cuts.partition_point(|&c| c <= x)
    }

    /// The processes other than `owner` whose halo holds x.
    fn halo_of(&self, x: f64, owner: usize) -> impl Iterator<Item = usize> + '_ {
        let x = self.wrapped(x);
        let (start, end) = self.period.map_or((f64::NEG_INFINITY, f64::INFINITY), |p| {
            (p.origin, p.origin + p.period)
        });
        // x itself, and along a periodic x its images a period either side.
        let shifts = match self.period {
            None => &[0.0][..],
            Some(_) => &[0.0, -1.0, 1.0][..],
        };
        let period = self.period.map_or(0.0, |p| p.period);
        (0..=self.cuts.len()).filter(move |&r| {
            let lo = if r == 0 { start } else { self.cuts[r - 1] };
            let hi = self.cuts.get(r).copied().unwrap_or(end);
            r != owner
                && shifts.iter().any(|s| {
                    let x = x + s * period;
                    x >= lo - self.halo && x < hi + self.halo
                })
        })
    }
}

/// A particle that came in a full exchange: its row, and its rebuild anchor if it is owned
/// here (a copy has none).
struct Arrival<'a> {
    id: u64,
    set: usize,
    values: &'a [f64],
    anchor: Option<DVec2>,
}

/// Particles by set, each set's in the order of their ids: what a refresh sends to, or
/// receives from, one process.
type ByProcess = Vec<Vec<hecs::Entity>>;

/// One process's part of the run.
struct Part {
    ranks: Ranks,
    sim: Simulation,
    layout: Layout,
    slabs: Slabs,
    /// Where each owned particle was at the last neighbour rebuild the single process would
    /// have made (by id).
    anchors: HashMap<u64, DVec2>,
    /// The same anchors in the order of the pass positions (the owned particles' storage
    /// order, which holds until the next full exchange), with their ids: compared by place,
    /// not looked up, at every pass.
    ordered: Option<(Vec<u64>, Vec<DVec2>)>,
    /// Verlet skin^2 / 4 (0: rebuilt at every pass).
    limit: f64,
    rebuilds: u64,
    first: bool,
    /// Wall time in the exchange, the stepping, the checks, and gathering and diagnosing, s.
    timings: [f64; 4],
    /// Steps at which the cuts were moved.
    rebalanced: Vec<u64>,
    /// The owned particles whose copies each process holds, by process and then by set, in
    /// the order of their ids: what a refresh sends.
    send: Vec<ByProcess>,
    /// This process's copies, by the process that owns them and then by set, in the order of
    /// their ids.
    recv: Vec<ByProcess>,
    /// The owned particles and where each was at the last full exchange.
    placed: Vec<(hecs::Entity, DVec2)>,
    /// A full exchange comes when some owned particle has moved farther than this since the
    /// last one, m (the halo is this much deeper on each side).
    drift: f64,
    /// Full exchanges made, the first included.
    exchanges: u64,
    /// Refreshes of the copies made (at the step starts and within the steps).
    refreshes: u64,
    /// Wall time in the full exchanges (the votes for them included), s.
    full_s: f64,
    /// The stats the Diagnostics systems that run on every process set (agreed, so the same
    /// on each), kept apart from the step's own counts.
    agreed: Stats,
    /// Steps at which process 0 gathered the scene.
    gathers: u64,
}

/// The cuts move when the fullest process owns more than this times the mean.
const IMBALANCE: f64 = 1.2;

/// The owned particles' positions at the start of each pass of the step (by id), for the
/// rebuild count; the last system of the Neighbours stage fills it.
#[derive(Default)]
struct PassPositions(Vec<Vec<(u64, DVec2)>>);

fn record_pass_positions(world: &mut World, res: &mut Resources) -> SimResult<()> {
    let mut q = world.query::<(&ParticleId, &Position, Option<&Halo>)>();
    let now: Vec<(u64, DVec2)> = q
        .iter()
        .filter(|(_, _, h)| h.is_none())
        .map(|(id, x, _)| (id.0, x.0))
        .collect();
    res.expect_mut::<PassPositions>().0.push(now);
    Ok(())
}

impl Part {
    /// New cuts at the owned particles' x quantiles where one process owns more than
    /// [`IMBALANCE`] times the mean (a count every step, the positions only then); whether
    /// they moved. Which process owns a particle never changes its results.
    fn rebalance(&mut self) -> bool {
        let xs: Vec<f64> = self
            .sim
            .world
            .query::<(&Position, Option<&Halo>)>()
            .iter()
            .filter(|(_, h)| h.is_none())
            .map(|(x, _)| x.0.x)
            .collect();
        let mut counts = vec![0.0f64; self.ranks.size];
        self.ranks
            .comm
            .all_gather_into(&(xs.len() as f64), &mut counts[..]);
        let mean = counts.iter().sum::<f64>() / counts.len() as f64;
        if counts.iter().all(|&c| c <= IMBALANCE * mean) {
            return false;
        }
        let all = self.ranks.gather(&xs);
        let mut cuts = if self.ranks.rank == 0 {
            Slabs::balanced(
                all.concat(),
                self.ranks.size,
                self.slabs.halo,
                self.slabs.period,
            )
            .cuts
        } else {
            Vec::new()
        };
        self.ranks.broadcast(&mut cuts);
        self.slabs.cuts = cuts;
        self.rebalanced.push(self.sim.clock().step);
        true
    }

    /// Whether some owned particle has moved farther than `drift` since the last full
    /// exchange (this process's part of the vote).
    fn drifted(&self) -> bool {
        let limit = self.drift * self.drift;
        let periodicity = periodicity(&self.sim);
        self.placed.iter().any(|&(e, x0)| {
            self.sim.world.get::<&Position>(e).map_or(true, |x| {
                !(periodicity.delta(x.0, x0).length_squared() <= limit)
            })
        })
    }

    /// The copies refreshed (see [`refresh`]).
    fn refresh(&self) -> Result<(), Failure> {
        let lists = (&self.send[..], &self.recv[..]);
        refresh(
            &self.ranks,
            &self.layout,
            lists,
            &self.sim.world,
            self.sim.registry(),
        )
    }

    /// Send every owned particle to its owner and its copies to the halos that hold it; spawn
    /// what came here (the copies with a [`Halo`]).
    fn exchange(&mut self) -> Result<(), Failure> {
        self.flush_anchors();
        let registry = self.sim.registry();
        let snap = registry.snapshot(&self.sim.world);
        let halo: Vec<bool> = self
            .sim
            .world
            .archetypes()
            .filter(|a| !a.is_empty())
            .map(|a| a.has::<Halo>())
            .collect();
        self.agree_on_sets(&snap, &halo)?;
        let mut send = vec![Vec::new(); self.ranks.size];
        let mut row = Vec::new();
        for (g, &is_halo) in snap.groups.iter().zip(&halo) {
            if is_halo {
                continue; // its owner sends it again
            }
            let set = self.layout.index(&g.components).expect("agreed just now");
            for r in 0..g.count {
                row.clear();
                self.layout.append_row(g, r, &mut row);
                let x = self.layout.x(set, &row);
                let owner = self.slabs.owner(x);
                if self.first && owner != self.ranks.rank {
                    continue; // every process starts with every particle: each keeps its own
                }
                let id = self.layout.id(set, &row);
                let anchor = self
                    .anchors
                    .get(&id)
                    .copied()
                    .unwrap_or_else(|| self.layout.position(set, &row));
                let out = &mut send[owner];
                out.extend([set as f64, 0.0]);
                out.extend_from_slice(&row);
                out.extend([anchor.x, anchor.y]);
                for dest in self.slabs.halo_of(x, owner) {
                    send[dest].extend([set as f64, 1.0]);
                    send[dest].extend_from_slice(&row);
                }
            }
        }
        let received = self.ranks.all_to_all(&send);
        let mut world = std::mem::take(&mut self.sim.world);
        let registry = self.sim.resources.expect::<ComponentRegistry>();
        let entries: Vec<_> = (0..self.layout.sets.len())
            .map(|s| self.layout.entries(registry, s))
            .collect();
        world.clear();
        self.anchors.clear();
        let mut builder = hecs::EntityBuilder::new();
        // Spawned in the order of their ids, so that each process's owned particles are
        // stored, and gathered, in that order (the mirror's). The refresh's lists follow it:
        // each copy under the process that owns it now, each owned particle under the
        // processes whose halo holds it.
        let mut arrived: Vec<Arrival> = Vec::new();
        for msg in &received {
            let mut k = 0;
            while k < msg.len() {
                let (set, is_halo) = (msg[k] as usize, msg[k + 1] != 0.0);
                let w = self.layout.widths[set];
                let values = &msg[k + 2..k + 2 + w];
                k += 2 + w;
                let anchor = (!is_halo).then(|| DVec2::new(msg[k], msg[k + 1]));
                if !is_halo {
                    k += 2;
                }
                arrived.push(Arrival {
                    id: self.layout.id(set, values),
                    set,
                    values,
                    anchor,
                });
            }
        }
        arrived.sort_unstable_by_key(|a| a.id);
        let by_set = vec![Vec::new(); self.layout.sets.len()];
        self.recv = vec![by_set.clone(); self.ranks.size];
        self.send = vec![by_set; self.ranks.size];
        self.placed.clear();
        for Arrival {
            id,
            set,
            values,
            anchor,
        } in arrived
        {
            let x = self.layout.position(set, values);
            let e = rows::spawn(
                &mut world,
                &entries[set],
                values,
                anchor.is_none(),
                &mut builder,
            );
            match anchor {
                None => self.recv[self.slabs.owner(x.x)][set].push(e),
                Some(a) => {
                    self.anchors.insert(id, a);
                    self.placed.push((e, x));
                    for dest in self.slabs.halo_of(x.x, self.ranks.rank) {
                        self.send[dest][set].push(e);
                    }
                }
            }
        }
        self.exchanges += 1;
        self.sim.world = world;
        if self.first {
            // What the systems' starts logged was for the whole scene: the mirror has it.
            self.sim.resources.expect_mut::<Stats>().values.clear();
        }
        let epoch = self
            .sim
            .resources
            .get::<StructureEpoch>()
            .map_or(0, |e| e.0);
        self.sim.resources.insert(StructureEpoch(epoch + 1));
        self.first = false;
        Ok(())
    }

    /// The owned particles as blocks, one per component set stored here: [set, count, then
    /// each column whole] (columns, not rows: packing is a copy of each column).
    fn owned_blocks(&self) -> Vec<f64> {
        let snap = self.sim.registry().snapshot(&self.sim.world);
        let halo = self
            .sim
            .world
            .archetypes()
            .filter(|a| !a.is_empty())
            .map(|a| a.has::<Halo>());
        let mut out = Vec::new();
        for (g, is_halo) in snap.groups.iter().zip(halo) {
            if is_halo {
                continue;
            }
            let set = self
                .layout
                .index(&g.components)
                .expect("checked at the exchange");
            out.extend([set as f64, g.count as f64]);
            for col in &g.columns {
                out.extend_from_slice(col);
            }
        }
        out
    }

    /// The rebuilds the single process would have made in this step's passes, from the owned
    /// particles' moves (agreed across processes pass by pass); at the first pass of a step
    /// whose particle set changed, one in any case.
    fn count_rebuilds(&mut self, restructured: bool) {
        let passes = std::mem::take(&mut self.sim.resources.expect_mut::<PassPositions>().0);
        let periodicity = periodicity(&self.sim);
        let fixed = self
            .sim
            .resources
            .get::<NeighbourState>()
            .is_none_or(|ns| ns.static_particles);
        if fixed {
            return; // one process builds the lists once and counts nothing
        }
        for (pass, now) in passes.into_iter().enumerate() {
            let aligned = self.ordered.as_ref().is_some_and(|(ids, _)| {
                ids.len() == now.len() && ids.iter().zip(&now).all(|(a, (b, _))| a == b)
            });
            if !aligned {
                let ids = now.iter().map(|p| p.0).collect();
                let at = now
                    .iter()
                    .map(|(id, _)| self.anchors.get(id).copied().unwrap_or(DVec2::NAN))
                    .collect();
                self.ordered = Some((ids, at));
            }
            let (_, anchors) = self.ordered.as_mut().expect("set just now");
            // The moves as the single process's search takes them (across a seam, the
            // minimum image).
            let far = (restructured && pass == 0)
                || self.limit <= 0.0
                || now
                    .iter()
                    .zip(anchors.iter())
                    .any(|((_, x), a)| !(periodicity.delta(*x, *a).length_squared() <= self.limit));
            if self.ranks.any(far) {
                self.rebuilds += 1;
                for ((_, x), a) in now.iter().zip(anchors.iter_mut()) {
                    *a = *x;
                }
            }
        }
    }

    /// The Diagnostics systems that run on every process, over the owned particles (the
    /// checks, the step size, leak counts: they agree through [`Reduction`]), with their stats
    /// kept apart from the step's own.
    fn check(&mut self) -> SimResult<()> {
        let res = &mut self.sim.resources;
        let own = std::mem::replace(res.expect_mut::<Stats>(), std::mem::take(&mut self.agreed));
        let done = self.sim.schedule.run_stages_where(
            (Stage::Diagnostics, Stage::Record),
            &mut self.sim.world,
            &mut self.sim.resources,
            |s| s.on_every_process(),
        );
        self.agreed = std::mem::replace(self.sim.resources.expect_mut::<Stats>(), own);
        done
    }

    /// The step's Structure stage on this process's own particles (its systems decide one plan
    /// from every process's, see [`sph_engine::structure`]), with what they set in the stats
    /// left to process 0's copy of the scene, which replays the plans; whether the particle
    /// set changed (the same answer on every process).
    fn restructure(&mut self, mirror: &mut Option<Simulation>) -> Result<bool, Stop> {
        let own = std::mem::take(self.sim.resources.expect_mut::<Stats>());
        let done = self.sim.restructure();
        *self.sim.resources.expect_mut::<Stats>() = own;
        done.map_err(Stop::Sim)?;
        let Some(plans) = self
            .sim
            .resources
            .remove::<Restructured>()
            .filter(|r| !r.0.is_empty())
        else {
            return Ok(false);
        };
        if let Some(m) = mirror.as_mut() {
            m.resources.insert(Replay(plans.0));
            let replayed = m.restructure();
            m.resources.remove::<Replay>();
            // The rows moved: the places by id are found again at the next gather.
            m.resources.remove::<Placement>();
            replayed.map_err(Stop::Sim)?;
        }
        Ok(true)
    }

    /// Component sets that appeared during the run (a fluid particle that joined an outlet's
    /// buffer), added to every process's layout in one order: each process's new ones, process
    /// by process. Collective: every exchange calls it.
    fn agree_on_sets(&mut self, snap: &Snapshot, halo: &[bool]) -> Result<(), Failure> {
        let mine: Vec<String> = snap
            .groups
            .iter()
            .zip(halo)
            .filter(|(g, &h)| !h && self.layout.index(&g.components).is_none())
            .map(|(g, _)| g.components.join(","))
            .collect();
        let text: Vec<f64> = mine.join(";").bytes().map(f64::from).collect();
        let gathered = self.ranks.gather(&text);
        let mut all: Vec<f64> = gathered
            .iter()
            .filter(|t| !t.is_empty())
            .map(|t| String::from_utf8_lossy(&bytes_of(t)).into_owned())
            .collect::<Vec<_>>()
            .join(";")
            .bytes()
            .map(f64::from)
            .collect();
        self.ranks.broadcast(&mut all);
        let all = String::from_utf8_lossy(&bytes_of(&all)).into_owned();
        let registry = self.sim.resources.expect::<ComponentRegistry>();
        for set in all.split(';').filter(|s| !s.is_empty()) {
            let components: Vec<String> = set.split(',').map(str::to_string).collect();
            if self.layout.index(&components).is_none() {
                self.layout
                    .add(registry, &components)
                    .map_err(Failure::other)?;
            }
        }
        Ok(())
    }

    /// The ordered anchors back into the map by id (before a full exchange sends them).
    fn flush_anchors(&mut self) {
        if let Some((ids, at)) = self.ordered.take() {
            for (id, a) in ids.into_iter().zip(at) {
                self.anchors.insert(id, a);
            }
        }
    }
}

/// Where each particle's row lies in the mirror's snapshot, by id (group, row), and that
/// snapshot, kept from step to step (the mirror's storage never changes: the ids were given in
/// its storage order).
struct Placement {
    slots: Slots,
    snap: Snapshot,
    /// Each group's set.
    sets: Vec<usize>,
    /// Which rows this step's gathered particles have filled.
    filled: Vec<Vec<bool>>,
}

impl Placement {
    fn of(mirror: &Simulation, layout: &Layout) -> Result<Self, Failure> {
        let snap = mirror.registry().snapshot(&mirror.world);
        let mut slots = HashMap::with_capacity(snap.particle_count());

        let mut sets = Vec::new();
        let mut row = Vec::new();
        for (g, group) in snap.groups.iter().enumerate() {
            let set = layout.index(&group.components).ok_or_else(|| {
                Failure::other(format!(
                    "the mirror holds particles with {:?}",
                    group.components
                ))
            })?;
            sets.push(set);
            for r in 0..group.count {
                row.clear();
                layout.append_row(group, r, &mut row);
                if slots
                    .insert(layout.id(set, &row), (g as u32, r as u32))
                    .is_some()
                {
                    return Err(Failure::other(format!(
                        "two particles share the id {}",
                        layout.id(set, &row)
                    )));
                }
            }
        }
        let filled = snap.groups.iter().map(|g| vec![false; g.count]).collect();
        Ok(Placement {
            slots: Slots::of(slots),
            snap,
            sets,
            filled,
        })
    }
}

/// Ids to places: a table where the ids are dense (as when given at the start), else a map.
enum Slots {
    Dense(Vec<(u32, u32)>),
    Sparse(HashMap<u64, (u32, u32)>),
}

impl Slots {
    fn of(map: HashMap<u64, (u32, u32)>) -> Self {
        let top = map.keys().max().map_or(0, |&m| m as usize + 1);
        if top > 4 * map.len() + 1024 {
            return Slots::Sparse(map);
        }
        let mut table = vec![(u32::MAX, u32::MAX); top];
        for (id, at) in map {
            table[id as usize] = at;
        }
        Slots::Dense(table)
    }

    fn get(&self, id: u64) -> Option<(u32, u32)> {
        match self {
            Slots::Dense(t) => t.get(id as usize).copied().filter(|s| s.0 != u32::MAX),
            Slots::Sparse(m) => m.get(&id).copied(),
        }
    }
}

/// The mirror's values from the gathered blocks, each row written where its id says (the
/// order of the ids, which is the single-process storage order).
fn overwrite_mirror(
    mirror: &mut Simulation,
    layout: &Layout,
    gathered: &[Vec<f64>],
) -> Result<(), Failure> {
    let mut p = match mirror.resources.remove::<Placement>() {
        Some(p) => p,
        None => Placement::of(mirror, layout)?,
    };
    let unfilled = |what: String| {
        Failure::other(format!(
            "the gathered particles do not fill the scene: {what}"
        ))
    };
    p.filled.iter_mut().for_each(|f| f.fill(false));
    let mut places: Vec<usize> = Vec::new();
    for msg in gathered {
        let mut k = 0;
        while k < msg.len() {
            let (set, n) = (msg[k] as usize, msg[k + 1] as usize);
            k += 2;
            let widths = layout.column_widths(set);
            let ids = &msg[k + layout.id_offset(set, n)..][..n];
            // Every block's rows land in one group (the set's): find each row's place first,
            // then copy column by column.
            let mut group = None;
            places.clear();
            for &id in ids {
                let id = id as u64;
                let (g, r) = p
                    .slots
                    .get(id)
                    .ok_or_else(|| unfilled(format!("particle {id} is not in it")))?;
                let (g, r) = (g as usize, r as usize);
                if p.sets[g] != set
                    || *group.get_or_insert(g) != g
                    || std::mem::replace(&mut p.filled[g][r], true)
                {
                    return Err(unfilled(format!(
                        "particle {id} came twice or changed its components"
                    )));
                }
                places.push(r);
            }
            if let Some(g) = group {
                for (col, &w) in p.snap.groups[g].columns.iter_mut().zip(&widths) {
                    let src = &msg[k..k + n * w];
                    for (i, &r) in places.iter().enumerate() {
                        col[r * w..(r + 1) * w].copy_from_slice(&src[i * w..(i + 1) * w]);
                    }
                    k += n * w;
                }
            }
        }
    }
    if let Some(g) = p.filled.iter().position(|f| f.contains(&false)) {
        return Err(unfilled(format!(
            "particles with {:?} are missing",
            p.snap.groups[g].components
        )));
    }
    mirror
        .resources
        .expect::<ComponentRegistry>()
        .overwrite(&p.snap, &mut mirror.world)
        .map_err(unfilled)?;
    mirror.resources.insert(p);
    Ok(())
}

/// The scene's periodic axes (none for most).
fn periodicity(sim: &Simulation) -> Periodicity {
    sim.resources
        .get::<Periodicity>()
        .copied()
        .unwrap_or_default()
}

/// The processes of this run if `mpirun` started more than one (Open MPI's environment says
/// so before MPI is initialised: a plain `sph run` never starts MPI).
pub fn launched() -> bool {
    std::env::var("OMPI_COMM_WORLD_SIZE")
        .ok()
        .and_then(|s| s.parse::<usize>().ok())
        .is_some_and(|n| n > 1)
}

/// Process 0's verdict on a question every process must agree on (a refusal to overwrite).
pub fn agree(ranks: &Ranks, ok: Result<(), Failure>) -> Result<(), Failure> {
    let mut word = match &ok {
        Ok(()) => vec![0.0],
        Err(f) => std::iter::once(f64::from(f.code))
            .chain(f.message.bytes().map(f64::from))
            .collect(),
    };
    ranks.broadcast(&mut word);
    match word[0] as u8 {
        0 => Ok(()),
        code => Err(Failure {
            code,
            message: String::from_utf8_lossy(&bytes_of(&word[1..])).into_owned(),
        }),
    }
}

/// Between full exchanges, and within a step before a system that reads the copies after
/// one that left them wrong: every owned particle's current values to the processes that
/// hold a copy of it, written over the copy in place (no particle is spawned or moved in
/// storage, so the neighbour lists stand). Set by set, component by component (one borrow
/// of a component's storage per column, not one per particle and component); both sides
/// keep each set's particles in the order of their lists. Collective: every process calls
/// it at the same point of the step.
fn refresh(
    ranks: &Ranks,
    layout: &Layout,
    (send_lists, recv_lists): (&[ByProcess], &[ByProcess]),
    world: &World,
    registry: &ComponentRegistry,
) -> Result<(), Failure> {
    let entries: Vec<_> = (0..layout.sets.len())
        .map(|s| layout.entries(registry, s))
        .collect();
    let changed = || {
        Failure::other(
            "a particle changed its components during the run: a distributed run cannot carry that yet",
        )
    };
    let mut send = vec![Vec::new(); ranks.size];
    for (out, list) in send.iter_mut().zip(send_lists) {
        for (set, es) in list.iter().enumerate() {
            if !rows::append_columns(world, &entries[set], es, out) {
                return Err(changed());
            }
        }
    }
    let received = ranks.all_to_all(&send);
    for (msg, list) in received.iter().zip(recv_lists) {
        let mut k = 0;
        for (set, es) in list.iter().enumerate() {
            k += rows::write_columns(world, &entries[set], es, &msg[k..]).ok_or_else(changed)?;
        }
        if k != msg.len() {
            return Err(changed());
        }
    }
    Ok(())
}

/// The process's part of a step: the stepping passes, with the copies refreshed before each
/// system that reads them once some system has left them wrong (`dirty`, false just after a
/// refresh or an exchange); the refreshes made and their time.
fn advance(part: &mut Part) -> Result<(u64, f64), Stop> {
    let Part {
        ranks,
        sim,
        layout,
        send,
        recv,
        ..
    } = part;
    let (mut dirty, mut count, mut time) = (false, 0u64, 0.0);
    let mut failed = None;
    let stepped = sim.advance_passes_with(&mut |sys, world, res| {
        let n = sys.neighbourhood(world, res);
        if n.reads() && dirty {
            let t0 = Instant::now();
            let registry = res.expect::<ComponentRegistry>();
            if let Err(f) = refresh(ranks, layout, (send, recv), world, registry) {
                let e = SimError::config("distributed", f.message.clone());
                failed = Some(f);
                return Err(e);
            }
            count += 1;
            time += t0.elapsed().as_secs_f64();
            dirty = false;
        }
        dirty |= n.writes();
        Ok(())
    });
    match (stepped, failed) {
        (_, Some(f)) => Err(Stop::Local(f)),
        (Err(e), None) => Err(Stop::Sim(e)),
        (Ok(()), None) => Ok((count, time)),
    }
}

/// Run `scene` on every process of `ranks`, logging to `log` on process 0; the outcome there.
/// `sim` is the scene built and started (each process holds all of it at first).
/// `mirror` builds process 0's copy the same way (a scene built and started, or a log's frame
/// restored).
pub fn run(
    ranks: Ranks,
    scene: &dyn AnyScene,
    (mut sim, mirror): (Simulation, &dyn Fn() -> Result<Simulation, Failure>),
    log: &Path,
    progress: &dyn Progress,
) -> Result<Option<RunOutcome>, Failure> {
    let layout = Layout::of(sim.registry(), &sim.world).map_err(Failure::other)?;
    let (radius, skin) = sim
        .resources
        .get::<NeighbourState>()
        .map_or((0.0, 0.0), |ns| (ns.radius, ns.skin));
    // The copies reach as far as the farthest stepping system reads past the neighbour lists.
    let (farthest, beyond) = sim
        .schedule
        .neighbourhoods(
            (Stage::Neighbours, Stage::BoundaryPost),
            &sim.world,
            &sim.resources,
        )
        .into_iter()
        .map(|(name, n)| (name, n.beyond()))
        .fold((String::new(), 0.0), |a, b| if b.1 > a.1 { b } else { a });
    let xs: Vec<f64> = sim
        .world
        .query::<&Position>()
        .iter()
        .map(|x| x.0.x)
        .collect();
    // Between full exchanges a particle moves at most `drift`, and so does its owner's
    // particle: the halo is 2 drift deeper than what a system reads.
    let drift = 0.5 * (radius + skin);
    let period = periodicity(&sim).x;
    let halo = radius + skin + beyond + 2.0 * drift;
    let slabs = Slabs::balanced(xs, ranks.size, halo, period);
    if ranks.rank == 0 {
        let cuts: Vec<String> = slabs.cuts.iter().map(|c| format!("{c:.4}")).collect();
        let reach = if beyond > 0.0 {
            format!(" + {beyond:.4} m read beyond ({farthest})")
        } else {
            String::new()
        };
        println!(
            "  slabs          cut at x = {} m; halo {:.4} m (support + skin{reach} + 2 x {drift:.4} m of drift)",
            cuts.join(", "),
            slabs.halo
        );
    }
    let anchors = sim
        .world
        .query::<(&ParticleId, &Position)>()
        .iter()
        .map(|(id, x)| (id.0, x.0))
        .collect();
    let active = sim.world.query::<&Fluid>().iter().len()
        + sim.world.query::<&TemperatureRate>().iter().len();
    let total = sim.world.query::<&Position>().iter().len();
    sim.resources.insert(PassPositions::default());
    sim.add_system(
        Stage::Neighbours,
        system("pass_positions", record_pass_positions).own(),
    );
    let mut part = Part {
        ranks,
        sim,
        layout,
        slabs,
        anchors,
        ordered: None,
        limit: 0.25 * skin * skin,
        rebuilds: 0,
        first: true,
        timings: [0.0; 4],
        rebalanced: Vec::new(),
        send: Vec::new(),
        recv: Vec::new(),
        placed: Vec::new(),
        drift,
        exchanges: 0,
        refreshes: 0,
        full_s: 0.0,
        agreed: Stats::default(),
        gathers: 0,
    };
    // After the start (which every process made on the whole scene, as one process would):
    // from here the systems that run on every process reduce over the owned particles.
    let comm = part.ranks.comm.duplicate();
    part.sim
        .resources
        .insert(Reduction(Box::new(MpiReduce(comm))));
    // Process 0's copy of the whole scene, for the diagnostics and the log.
    let mut mirror = if part.ranks.rank == 0 {
        let mut m = mirror()?;
        runner::add_recorder(&mut m, scene, log, true)?;
        Some(m)
    } else {
        None
    };
    hold_walls(&mut part, mirror.as_ref());
    let t_end = scene.t_end();
    if part.ranks.rank == 0 {
        progress.start(t_end);
    }
    let t0 = Instant::now();
    let step0 = part.sim.clock().step;
    let result = stepping_loop(&mut part, &mut mirror, t_end, progress);
    let wall_s = t0.elapsed().as_secs_f64();
    let steps = part.sim.clock().step - step0;
    if let Err(Stop::Local(f)) = result {
        return Err(f);
    }
    let local = part.sim.world.len() as f64;
    let mut held = 0.0;
    each_wall_set(&mut part.sim.resources, |w| held += w.segments.len() as f64);
    let counts = part
        .ranks
        .gather(&[local, part.timings[0], part.timings[1], held]);
    if part.ranks.rank == 0 {
        progress.finish();
        let n: Vec<String> = counts.iter().map(|c| format!("{}", c[0])).collect();
        let [e, a, c, d] = part.timings;
        println!(
            "  processes      {} particles each, halos included, at the end",
            n.join(", ")
        );
        println!(
            "  process 0      exchange {e:.3} s ({} full in {:.3} s, {} refreshes of the copies), stepping {a:.3} s, checking {c:.3} s, gathering and diagnosing {d:.3} s ({} of {steps} steps gathered)",
            part.exchanges, part.full_s, part.refreshes, part.gathers
        );
        let mut whole = 0;
        if let Some(m) = mirror.as_mut() {
            each_wall_set(&mut m.resources, |w| whole += w.segments.len());
        }
        if whole > 0 {
            let n: Vec<String> = counts.iter().map(|c| format!("{}", c[3])).collect();
            println!(
                "  walls          {} of {whole} segments held by each process",
                n.join(", "),
            );
        }
        if !part.rebalanced.is_empty() {
            let at: Vec<String> = part.rebalanced.iter().map(|s| s.to_string()).collect();
            println!("  rebalanced     at steps {}", at.join(", "));
        }
    }
    let Some(m) = mirror else {
        return result.map(|_| None).map_err(|e| match e {
            Stop::Failure(f) | Stop::Local(f) => f,
            Stop::Sim(e) => e.into(),
        });
    };
    let result = match result {
        Ok(end) => Ok(end),
        Err(Stop::Sim(e)) => Err(e),
        Err(Stop::Failure(f) | Stop::Local(f)) => return Err(f),
    };
    runner::conclude(m, result, wall_s, steps, (active, total)).map(Some)
}

enum Stop {
    Sim(SimError),
    /// Agreed by every process (process 0's word).
    Failure(Failure),
    /// This process's alone: it leaves at once (mpirun then ends the others).
    Local(Failure),
}

/// The steps until t_end, a request to stop, or a divergence (found on process 0, then told
/// to all).
fn stepping_loop(
    part: &mut Part,
    mirror: &mut Option<Simulation>,
    t_end: f64,
    progress: &dyn Progress,
) -> Result<RunEnd, Stop> {
    // Process 0's step size for the first step (the mirror started like a single process).
    // Fault injection for the tests: the last process dies (abort, as a crash) at this step.
    let die_at: Option<u64> = std::env::var("SPH_TEST_ABORT_AT_STEP")
        .ok()
        .and_then(|s| s.parse().ok())
        .filter(|_| part.ranks.rank + 1 == part.ranks.size);
    let mut head = vec![mirror.as_ref().map_or(0.0, |m| m.clock().dt)];
    part.ranks.broadcast(&mut head);
    part.sim.clock_mut().dt = head[0];
    loop {
        let c = part.sim.clock();
        if c.time >= t_end - 0.5 * c.dt {
            return Ok(RunEnd::EndTime);
        }
        if die_at == Some(c.step) {
            std::process::abort();
        }
        let t0 = Instant::now();
        // A full exchange at the start, when the particle set changed, when the cuts move, or
        // when some particle has drifted far enough to leave the halo's margin; otherwise the
        // copies are refreshed in place.
        let first = part.first;
        if first {
            part.exchange().map_err(Stop::Local)?;
        }
        let restructured = part.restructure(mirror)?;
        let moved = !first && part.rebalance();
        if moved {
            hold_walls(part, mirror.as_ref());
        }
        let full = restructured || moved || (!first && part.ranks.any(part.drifted()));
        if full {
            part.exchange().map_err(Stop::Local)?;
        } else if !first {
            part.refresh().map_err(Stop::Local)?;
            part.refreshes += 1;
        }
        if first || full {
            part.full_s += t0.elapsed().as_secs_f64();
        }
        let t1 = Instant::now();
        let (refreshes, refreshing) = advance(part)?;
        part.refreshes += refreshes;
        let t2 = Instant::now();
        part.count_rebuilds(restructured);
        // The step's own counts (absent where no process set them), summed on process 0 at a
        // gather; and whether a step's system set a stat no rule combines.
        let stats = part.sim.stats();
        let mut local: Vec<f64> = SUMMED
            .iter()
            .map(|k| stats.get(k).unwrap_or(f64::NAN))
            .collect();
        local.push(f64::from(
            stats
                .values
                .keys()
                .any(|k| !SUMMED.contains(&k.as_str()) && k != REBUILDS),
        ));
        // The largest temperature rate over the owned particles, and where a NaN one is.
        let heat = part.sim.resources.get::<MaxTemperatureRate>();
        local.push(heat.map_or(f64::NAN, |h| h.rate));
        local.push(
            heat.and_then(|h| h.nan_at)
                .map_or(f64::INFINITY, |id| id as f64),
        );
        // The checks and the step size, on every process over its own particles, agreed.
        let checked = part.check();
        // Process 0 says whether to gather: a system that sees the whole scene needs it at
        // this step, the run ends or was interrupted (the last state is logged), or a check
        // failed somewhere (process 0 then names the particle as one process would).
        let clock = part.sim.clock();
        let mut head = vec![0.0];
        if let Some(m) = mirror.as_ref() {
            let interrupted = !progress.step(&clock);
            let needed = m
                .schedule
                .any_where((Stage::Diagnostics, Stage::Record), |s| {
                    !s.on_every_process() && s.needs_scene_at(&clock)
                });
            let ends = clock.time >= t_end - 0.5 * clock.dt;
            head[0] = if interrupted {
                2.0
            } else {
                f64::from(needed || ends)
            };
        }
        part.ranks.broadcast(&mut head);
        let t3 = Instant::now();
        part.timings[0] += (t1 - t0).as_secs_f64() + refreshing;
        part.timings[1] += (t2 - t1).as_secs_f64() - refreshing;
        part.timings[2] += (t3 - t2).as_secs_f64();
        if head[0] == 0.0 && checked.is_ok() {
            continue;
        }
        part.gathers += 1;
        let mu = part.ranks.max(
            part.sim
                .resources
                .get::<MaxViscousRate>()
                .map_or(f64::NAN, |m| m.0),
        );
        let gathered_stats = part.ranks.gather(&local);
        let gathered = part.ranks.gather(&part.owned_blocks());
        // Process 0 diagnoses; the others wait for its word.
        let mut word = Vec::new();
        if let Some(m) = mirror.as_mut() {
            let failed = checked.is_err();
            word = diagnose(m, part, (&gathered, &gathered_stats), mu, failed);
            // Ctrl-C comes before a system's request to stop, as in a single process.
            if head[0] == 2.0 && (word[1] == 0.0 || word[1] == 2.0) {
                word.truncate(2);
                word[1] = 1.0;
            }
        }
        part.ranks.broadcast(&mut word);
        part.timings[3] += t3.elapsed().as_secs_f64();
        part.sim.clock_mut().dt = word[0];
        match word[1] as i32 {
            0 => {}
            1 if mirror.is_some() => return Ok(RunEnd::Stopped("interrupted".into())),
            1 => return Err(Stop::Failure(Failure::interrupted())),
            2 => {
                let reason = String::from_utf8_lossy(&bytes_of(&word[2..])).into_owned();
                return Ok(RunEnd::Stopped(reason));
            }
            3 => {
                let message = String::from_utf8_lossy(&bytes_of(&word[2..])).into_owned();
                return Err(
                    match mirror
                        .as_mut()
                        .and_then(|m| m.resources.remove::<LastError>())
                    {
                        Some(e) => Stop::Sim(e.0),
                        // The other processes end as process 0 does: exit code 3, its message.
                        None => Stop::Failure(Failure { code: 3, message }),
                    },
                );
            }
            _ => {
                let message = String::from_utf8_lossy(&bytes_of(&word[2..])).into_owned();
                return Err(Stop::Failure(Failure::other(message)));
            }
        }
    }
}

/// Each process holds the fixed wall segments (reflection planes, repulsive walls) near the
/// part of the scene it holds particles in, the moving ones all: process 0 sends each its part
/// of the mirror's whole walls, at the start and whenever the cuts move. A segment is held
/// where it comes within twice the support plus skin of the slab, its halo and a drift (where
/// a held particle can be until the next full exchange): farther than any wall reaches (a
/// reflection within a step's move, the images within the support, a plane's gap with the
/// next one at their shared end, a repulsive wall's range, which the support exceeds). Along
/// a periodic x every process holds them all.
fn hold_walls(part: &mut Part, mirror: Option<&Simulation>) {
    let mut sets = 0;
    each_wall_set(&mut part.sim.resources, |_| sets += 1);
    if sets == 0 || part.slabs.period.is_some() {
        return;
    }
    // drift = (support + skin) / 2.
    let reach = 4.0 * part.drift;
    let ranges: Vec<(f64, f64)> = (0..part.ranks.size)
        .map(|r| part.slabs.held(r, part.drift))
        .collect();
    // Rows of (set, index in the whole set, a, b) for each process.
    let mut send = vec![Vec::new(); part.ranks.size];
    if let Some(m) = mirror {
        let whole: Vec<&Walls> = m
            .resources
            .get::<Walls>()
            .into_iter()
            .chain(m.resources.get::<WallSets>().into_iter().flat_map(|w| &w.0))
            .collect();
        for (rows, &range) in send.iter_mut().zip(&ranges) {
            for (set, w) in whole.iter().enumerate() {
                for k in w.needed_in(range, reach) {
                    let s = w.segments[k];
                    rows.extend([set as f64, w.ids()[k] as f64, s.a.x, s.a.y, s.b.x, s.b.y]);
                }
            }
        }
    }
    let got = part.ranks.all_to_all(&send);
    let mut fixed = vec![Vec::new(); sets];
    for r in got[0].chunks_exact(6) {
        let s = Segment::new(DVec2::new(r[2], r[3]), DVec2::new(r[4], r[5]));
        fixed[r[0] as usize].push((r[1] as usize, s));
    }
    let range = ranges[part.ranks.rank];
    let mut fixed = fixed.into_iter();
    each_wall_set(&mut part.sim.resources, |w| {
        w.hold(fixed.next().expect("one list per set"), range, reach)
    });
}

/// Runs `f` on each of the scene's wall segment sets in turn: the reflection planes'
/// [`Walls`], then the [`WallSets`].
fn each_wall_set(res: &mut Resources, mut f: impl FnMut(&mut Walls)) {
    if let Some(w) = res.get_mut::<Walls>() {
        f(w);
    }
    if let Some(sets) = res.get_mut::<WallSets>() {
        sets.0.iter_mut().for_each(f);
    }
}

/// The error the mirror stopped on, kept for process 0's outcome.
struct LastError(SimError);

/// Process 0's step after the stepping, at a step it gathers: the mirror takes the gathered
/// particles and the agreed stats and runs the diagnostics that see the whole scene and the
/// recorder; all of them where a check `failed` on some process (the mirror's checks then name
/// the particle). Returns the word for every process: [dt, what next, text...] (0 go on, 1
/// interrupted, 2 stopped by a system, 3 diverged, 4 failed).
fn diagnose(
    m: &mut Simulation,
    part: &Part,
    (gathered, stats): (&[Vec<f64>], &[Vec<f64>]),
    mu: f64,
    failed: bool,
) -> Vec<f64> {
    let fail = |code: f64, text: &str| {
        let mut w = vec![0.0, code];
        w.extend(text.bytes().map(f64::from));
        w
    };
    if stats.iter().any(|s| s[SUMMED.len()] != 0.0) {
        let keys: Vec<&String> = part.sim.stats().values.keys().collect();
        return fail(
            4.0,
            &format!("a distributed run does not know how to combine the stats {keys:?} of the step's systems"),
        );
    }
    if let Err(f) = overwrite_mirror(m, &part.layout, gathered) {
        return fail(4.0, &f.message);
    }
    *m.clock_mut() = part.sim.clock();
    // (The step size is the one the processes agreed, for the next step, as the single
    // process's later diagnostics and its recorder see it.)
    if let Some(sub) = part.sim.resources.get::<Substep>().copied() {
        m.resources.insert(sub);
    }
    // The mirror's own neighbour lists, for diagnostics that count or look through neighbours
    // (the dam break's front skips lone droplets): its search refreshes or rebuilds them as a
    // single process's would be at the step's end.
    if let Err(e) = m.schedule.run_stages(
        Stage::Neighbours,
        Stage::Neighbours,
        &mut m.world,
        &mut m.resources,
    ) {
        return fail(4.0, &e.to_string());
    }
    let s = m.resources.expect_mut::<Stats>();
    for (i, k) in SUMMED.iter().enumerate() {
        // Absent everywhere: not set since the start, whose value the mirror holds.
        let vals: Vec<f64> = stats.iter().map(|v| v[i]).filter(|v| !v.is_nan()).collect();
        if !vals.is_empty() {
            s.set(k, vals.iter().sum());
        }
    }
    // The count one process would have logged (the mirror's search counts its own).
    if part.rebuilds > 0 {
        s.set(REBUILDS, part.rebuilds as f64);
    } else {
        s.values.remove(REBUILDS);
    }
    for (k, &v) in &part.agreed.values {
        s.set(k, v);
    }
    if !mu.is_nan() {
        m.resources.insert(MaxViscousRate(mu));
    }
    if let Some(heat) = max_temperature_rate(stats) {
        m.resources.insert(heat);
    }
    if let Some(b) = part.sim.resources.get::<StepBound>().copied() {
        m.resources.insert(b);
    }
    let diagnosed = if failed {
        // The checks that failed somewhere, on the whole scene: the single process's message.
        m.diagnose()
    } else {
        m.schedule.run_stages_where(
            (Stage::Diagnostics, Stage::Record),
            &mut m.world,
            &mut m.resources,
            |s| !s.on_every_process(),
        )
    };
    if let Err(e) = diagnosed {
        let text = e.to_string();
        m.resources.insert(LastError(e));
        return fail(3.0, &text);
    }
    if failed {
        return fail(
            4.0,
            "a check failed on a process's own particles but not on the whole scene",
        );
    }
    let mut word = vec![m.clock().dt, 0.0];
    if let Some(reason) = m.resources.expect_mut::<Control>().stop.take() {
        word[1] = 2.0;
        word.extend(reason.bytes().map(f64::from));
    }
    word
}

/// The largest temperature rate over every process (NaN where one is NaN, at the smallest such
/// id), from the two values after the flag in each process's gathered stats; None where no
/// process has heat conduction.
fn max_temperature_rate(stats: &[Vec<f64>]) -> Option<MaxTemperatureRate> {
    let at = SUMMED.len() + 1;
    let rates: Vec<(f64, f64)> = stats
        .iter()
        .map(|v| (v[at], v[at + 1]))
        .filter(|&(r, id)| !r.is_nan() || id.is_finite())
        .collect();
    if rates.is_empty() {
        return None;
    }
    let nan_at = rates
        .iter()
        .filter(|(r, _)| r.is_nan())
        .map(|&(_, id)| id)
        .fold(f64::INFINITY, f64::min);
    Some(if nan_at.is_finite() {
        MaxTemperatureRate {
            rate: f64::NAN,
            nan_at: Some(nan_at as u64),
        }
    } else {
        MaxTemperatureRate {
            rate: rates.iter().map(|&(r, _)| r).fold(0.0, f64::max),
            nan_at: None,
        }
    })
}

fn bytes_of(values: &[f64]) -> Vec<u8> {
    values.iter().map(|&v| v as u8).collect()
}
