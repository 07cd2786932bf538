//! The open boundaries' systems: the buffers' values (each pass), their motion (each pass),
//! the particles entering and leaving (once a step, in the Structure stage) and the mass
//! fluxes (every stats step).

use super::{lost_key, Inflow, Line, OpenBoundary, OpenKind, Outflow};
use crate::background_pressure::BackgroundPressure;
use crate::fluid::integrate::StepStart;
use crate::fluid::FluidParams;
use crate::neighbours::NeighbourState;
use crate::probes::FluidColumns;
use sph_engine::log::LoggedStats;
use sph_engine::prelude::*;
use sph_engine::{reduction, structure};
use std::collections::HashMap;

/// BoundaryPre: the inlets' velocities (the profile, ramped) and pressures (the fluid's at
/// the mirror image), the outlets' velocities (the fluid's at the mirror image) and pressures
/// (prescribed, or the fluid's); each density is its pressure's.
pub struct BufferValues {
    pub(super) boundaries: Vec<OpenBoundary>,
    pub(super) lines: Vec<Line>,
}

impl System for BufferValues {
    fn name(&self) -> &str {
        "open_boundary_values"
    }
    /// Each buffer particle takes the fluid's values at its mirror image across the line, up
    /// to twice the buffer's depth away.
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        let reach = self.lines.iter().map(|l| l.reach).fold(0.0, f64::max);
        Neighbourhood::Sums {
            beyond: 2.0 * reach,
        }
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let ns = res.expect::<NeighbourState>();
        let params = *res.expect::<FluidParams>();
        let clock = *res.expect::<Clock>();
        let sub = res.get::<Substep>().copied().unwrap_or_default();
        let t = clock.time + clock.dt * sub.index as f64 / sub.count.max(1) as f64;
        let cols = FluidColumns::gather(world, ns);
        let eos = |j: usize| params.eos(cols.rho[j].0);
        // Pressures are the equation of state's plus the background (as the fluid's are).
        let background = res.get::<BackgroundPressure>().map_or(0.0, |b| b.0);
        for (x, v, rho, p, inflow) in world.query_mut::<(
            &Position,
            &mut Velocity,
            &mut Density,
            &mut Pressure,
            &Inflow,
        )>() {
            let (b, line) = (
                &self.boundaries[inflow.boundary as usize],
                &self.lines[inflow.boundary as usize],
            );
            if let OpenKind::Inflow { profile, ramp } = b.kind {
                let s = line.lane_s(inflow.lane as usize);
                v.0 = profile.speed(s, line.length) * OpenBoundary::ramp(ramp, t) * line.n;
            }
            let fit = cols.fit(ns, line.mirror(x.0));
            if fit.is_wet() {
                let gauge = fit.value(eos);
                rho.0 = params.density_for(gauge);
                p.0 = gauge + background;
            }
        }
        for (x, v, rho, p, outflow) in world.query_mut::<(
            &Position,
            &mut Velocity,
            &mut Density,
            &mut Pressure,
            &Outflow,
        )>() {
            let (b, line) = (
                &self.boundaries[outflow.boundary as usize],
                &self.lines[outflow.boundary as usize],
            );
            let fit = cols.fit(ns, line.mirror(x.0));
            let (prescribed, velocity, ramp) = match b.kind {
                OpenKind::Outflow {
                    pressure,
                    velocity,
                    ramp,
                } => (pressure, velocity, ramp),
                OpenKind::Inflow { .. } => (None, None, 0.0),
            };
            let s = (x.0 - line.a).dot(line.t).clamp(0.0, line.length);
            let wanted = velocity.map(|u| u.speed(s, line.length) * OpenBoundary::ramp(ramp, t));
            let fitted = fit.is_wet().then(|| {
                let v = DVec2::new(
                    fit.value(|j| cols.velocity[j].0.x),
                    fit.value(|j| cols.velocity[j].0.y),
                );
                (v, fit.value(eos))
            });
            // The outward normal speed w = -v . n.
            let out = -line.n;
            let gauge = match (prescribed, wanted, fitted) {
                // Both given: the characteristic of the reference state (w_ref, p_ref) comes in,
                // the fluid's goes out: w + p / (rho c) from the fluid, w - p / (rho c) imposed.
                // An outgoing sound wave passes without reflection (Lastiwka et al. 2009).
                (Some(p_ref), Some(w_ref), Some((v_f, p_f))) => {
                    let z = params.rho0 * params.sound_speed;
                    let w_f = v_f.dot(out);
                    let w = 0.5 * (w_f + w_ref) + 0.5 * (p_f - p_ref) / z;
                    v.0 = v_f + (w - w_f) * out;
                    0.5 * (p_f + p_ref) + 0.5 * z * (w_f - w_ref)
                }
                (Some(p_ref), Some(w_ref), None) => {
                    v.0 = w_ref * out;
                    p_ref
                }
                (Some(p_ref), None, f) => {
                    if let Some((v_f, _)) = f {
                        v.0 = v_f;
                    }
                    p_ref
                }
                (None, w, f) => {
                    match (w, f) {
                        (Some(w), _) => v.0 = w * out,
                        (None, Some((v_f, _))) => v.0 = v_f,
                        (None, None) => {}
                    }
                    f.map_or(p.0 - background, |f| f.1)
                }
            };
            rho.0 = params.density_for(gauge);
            p.0 = gauge + background;
        }
        Ok(())
    }
}

/// BoundaryPost: every buffer particle moves with its velocity over the pass's part of the step.
pub struct BufferMotion;

impl System for BufferMotion {
    fn name(&self) -> &str {
        "open_boundary_motion"
    }
    fn neighbourhood(&self, _: &World, _: &Resources) -> Neighbourhood {
        Neighbourhood::Own
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let dt = res.expect::<Clock>().dt;
        let sub = res.get::<Substep>().copied().unwrap_or_default();
        let h = dt / sub.count.max(1) as f64;
        for (x, v, _) in world.query_mut::<(&mut Position, &Velocity, &Inflow)>() {
            x.0 += h * v.0;
        }
        for (x, v, _) in world.query_mut::<(&mut Position, &Velocity, &Outflow)>() {
            x.0 += h * v.0;
        }
        Ok(())
    }
}

/// Structure (once a step, before the first pass): the particles that cross a line change
/// sides, those beyond an outlet's buffer go, and each inlet lane whose rearmost particle has
/// moved a spacing gets a new one behind it. Decided from the buffers' particles and the fluid
/// beyond a line, gathered from every process and taken in the order of their ids
/// ([`Transitions`]), then applied there (see [`sph_engine::structure`]).
pub struct BufferTransitions {
    boundaries: Vec<OpenBoundary>,
    lines: Vec<Line>,
    dx: f64,
    two_pass: bool,
    /// Fluid particles removed at each boundary (crossing an inlet backwards).
    lost: Vec<u64>,
}

impl BufferTransitions {
    pub(super) fn new(
        boundaries: Vec<OpenBoundary>,
        lines: Vec<Line>,
        dx: f64,
        two_pass: bool,
    ) -> Self {
        let lost = vec![0; boundaries.len()];
        BufferTransitions {
            boundaries,
            lines,
            dx,
            two_pass,
            lost,
        }
    }

    fn publish(&self, res: &mut Resources) {
        let s = res.expect_mut::<Stats>();
        for (i, b) in self.boundaries.iter().enumerate() {
            if matches!(b.kind, OpenKind::Inflow { .. }) {
                s.set(&lost_key(i), self.lost[i] as f64);
            }
        }
    }

    /// The boundary whose line a fluid particle at x has crossed: an outlet's line, or the far
    /// end of an inlet's buffer (a particle pushed back into an inlet's buffer stays fluid
    /// there, and is pushed out again by the buffer's pressure).
    fn crossed(&self, x: DVec2) -> Option<u32> {
        self.lines
            .iter()
            .zip(&self.boundaries)
            .position(|(l, b)| {
                let beyond = match b.kind {
                    OpenKind::Outflow { .. } => 0.0,
                    OpenKind::Inflow { .. } => l.reach,
                };
                l.beside(x) && l.depth(x) > beyond
            })
            .map(|i| i as u32)
    }

    /// This process's part of what the plan is decided from (its own particles: no copy), as
    /// [`Row`]s, with the entities by id.
    fn listed(&self, world: &World) -> (Vec<f64>, Vec<(u64, hecs::Entity)>) {
        let (mut out, mut at) = (Vec::new(), Vec::new());
        let mut push = |e: hecs::Entity, row: Row| {
            at.push((row.id, e));
            row.write(&mut out);
        };
        for (e, id, x, v, m, f) in world
            .query::<(
                hecs::Entity,
                &ParticleId,
                &Position,
                &Velocity,
                &Mass,
                &Inflow,
            )>()
            .without::<&Halo>()
            .iter()
        {
            push(
                e,
                Row::new(INFLOW, id.0, x.0, f.boundary).moving(v.0, m.0, f.lane),
            );
        }
        for (e, id, x, f) in world
            .query::<(hecs::Entity, &ParticleId, &Position, &Outflow)>()
            .without::<&Halo>()
            .iter()
        {
            push(e, Row::new(OUTFLOW, id.0, x.0, f.boundary));
        }
        for (e, id, x, _) in world
            .query::<(hecs::Entity, &ParticleId, &Position, &Fluid)>()
            .without::<&Halo>()
            .iter()
        {
            if let Some(i) = self.crossed(x.0) {
                push(e, Row::new(BEYOND, id.0, x.0, i));
            }
        }
        (out, at)
    }

    /// The step's plan from every process's rows.
    fn plan(&self, rows: &[f64], res: &Resources) -> Transitions {
        let mut rows: Vec<Row> = rows.chunks_exact(Row::WIDTH).map(Row::read).collect();
        rows.sort_unstable_by_key(|r| (r.kind, r.id));
        let lines = &self.lines;
        let mut plan = Transitions::default();
        let mut rear: Vec<Vec<Option<Rear>>> = lines.iter().map(|l| vec![None; l.lanes]).collect();
        for r in &rows {
            let line = &lines[r.boundary as usize];
            let d = line.depth(r.x);
            match r.kind {
                INFLOW if d <= 0.0 => plan.entered.push((r.id, r.x)),
                INFLOW => {
                    let slot = &mut rear[r.boundary as usize][r.lane as usize];
                    if slot.is_none_or(|(dr, ..)| d > dr) {
                        *slot = Some((d, r.x, r.v, r.m));
                    }
                }
                OUTFLOW if d <= 0.0 => plan.left.push((r.id, true)),
                OUTFLOW if d > line.reach => plan.left.push((r.id, false)),
                BEYOND => plan.crossed.push((r.id, r.boundary)),
                _ => {}
            }
        }
        let params = *res.expect::<FluidParams>();
        for (i, (b, line)) in self.boundaries.iter().zip(lines).enumerate() {
            if !matches!(b.kind, OpenKind::Inflow { .. }) {
                continue;
            }
            for (j, slot) in rear[i].iter().enumerate() {
                // An empty lane (all its particles entered at once) starts again at the back.
                let (mut d, mut x, v, m) = slot.unwrap_or((
                    line.reach + 0.5 * self.dx,
                    line.lane_point(j, line.reach + 0.5 * self.dx),
                    DVec2::ZERO,
                    params.rho0 * line.step * self.dx,
                ));
                // Rows are born dx apart, the last at (layers - 1/2) dx.
                while d + self.dx <= line.reach - 0.5 * self.dx + 1e-9 * self.dx {
                    d += self.dx;
                    x -= self.dx * line.n;
                    plan.born.push(Born {
                        boundary: i as u32,
                        lane: j as u32,
                        x,
                        v,
                        m,
                    });
                }
            }
        }
        plan
    }

    /// Make the plan's changes to the particles of `world` that `at` names (by id), in the
    /// plan's order; the new particles only where `spawn` (the first process), their ids on
    /// every process.
    fn apply(
        &mut self,
        plan: &Transitions,
        at: &HashMap<u64, hecs::Entity>,
        spawn: bool,
        world: &mut World,
        res: &mut Resources,
    ) {
        for (id, x) in &plan.entered {
            if let Some(&e) = at.get(id) {
                world.remove_one::<Inflow>(e).expect("listed");
                world
                    .insert(
                        e,
                        (
                            Fluid,
                            Acceleration(DVec2::ZERO),
                            DensityRate(0.0),
                            Origin(*x),
                        ),
                    )
                    .expect("listed");
            }
        }
        let mut lost = false;
        for &(id, i) in &plan.crossed {
            let outlet = matches!(self.boundaries[i as usize].kind, OpenKind::Outflow { .. });
            if !outlet {
                self.lost[i as usize] += 1;
                lost = true;
            }
            let Some(&e) = at.get(&id) else { continue };
            if outlet {
                world
                    .remove::<(Fluid, Acceleration, DensityRate)>(e)
                    .expect("listed");
                world
                    .insert_one(e, Outflow { boundary: i })
                    .expect("listed");
            } else {
                world.despawn(e).expect("listed");
            }
        }
        for (id, back) in &plan.left {
            let Some(&e) = at.get(id) else { continue };
            if *back {
                world.remove_one::<Outflow>(e).expect("listed");
                world
                    .insert(e, (Fluid, Acceleration(DVec2::ZERO), DensityRate(0.0)))
                    .expect("listed");
            } else {
                world.despawn(e).expect("listed");
            }
        }
        let params = *res.expect::<FluidParams>();
        let ids = res.expect_mut::<ParticleIds>();
        for b in &plan.born {
            let id = ids.allocate();
            if !spawn {
                continue;
            }
            let mut e = hecs::EntityBuilder::new();
            e.add(Position(b.x))
                .add(Velocity(b.v))
                .add(Mass(b.m))
                .add(Density(params.rho0))
                .add(Pressure(0.0))
                .add(Inflow {
                    boundary: b.boundary,
                    lane: b.lane,
                })
                .add(id);
            if self.two_pass {
                e.add(StepStart::default());
            }
            world.spawn(e.build());
        }
        if lost {
            self.publish(res);
        }
        if !plan.is_empty() {
            // Groups can keep their sizes while their rows change (one in, one out).
            let epoch = res.get::<StructureEpoch>().map_or(0, |e| e.0);
            res.insert(StructureEpoch(epoch + 1));
        }
    }
}

/// A lane's rearmost particle: (depth, position, velocity, mass).
type Rear = (f64, DVec2, DVec2, f64);

/// What a plan is decided from: an inlet's particle, an outlet's, or a fluid particle beyond a
/// line (and which).
const INFLOW: u8 = 0;
const OUTFLOW: u8 = 1;
const BEYOND: u8 = 2;

/// One particle of what the plan is decided from, sent between processes as f64 values.
#[derive(Clone, Copy, Debug)]
struct Row {
    kind: u8,
    id: u64,
    x: DVec2,
    boundary: u32,
    /// An inlet particle's velocity, mass and lane.
    v: DVec2,
    m: f64,
    lane: u32,
}

impl Row {
    const WIDTH: usize = 9;

    fn new(kind: u8, id: u64, x: DVec2, boundary: u32) -> Self {
        Row {
            kind,
            id,
            x,
            boundary,
            v: DVec2::ZERO,
            m: 0.0,
            lane: 0,
        }
    }

    fn moving(self, v: DVec2, m: f64, lane: u32) -> Self {
        Row { v, m, lane, ..self }
    }

    fn write(&self, out: &mut Vec<f64>) {
        out.extend([
            f64::from(self.kind),
            self.id as f64,
            self.x.x,
            self.x.y,
            self.v.x,
            self.v.y,
            self.m,
            f64::from(self.boundary),
            f64::from(self.lane),
        ]);
    }

    fn read(v: &[f64]) -> Self {
        Row {
            kind: v[0] as u8,
            id: v[1] as u64,
            x: DVec2::new(v[2], v[3]),
            v: DVec2::new(v[4], v[5]),
            m: v[6],
            boundary: v[7] as u32,
            lane: v[8] as u32,
        }
    }
}

/// A step's changes at the open boundaries, each list in the order of the ids (the new
/// particles by boundary, lane and row), applied in this order.
#[derive(Clone, Debug, Default)]
pub struct Transitions {
    /// Inlet particles that reached the fluid, with their positions (their origins).
    entered: Vec<(u64, DVec2)>,
    /// Fluid beyond a line: into that outlet's buffer, or lost through that inlet.
    crossed: Vec<(u64, u32)>,
    /// Outlet particles back in the fluid (true) or beyond the buffer (false).
    left: Vec<(u64, bool)>,
    born: Vec<Born>,
}

/// A new inlet particle.
#[derive(Clone, Copy, Debug)]
struct Born {
    boundary: u32,
    lane: u32,
    x: DVec2,
    v: DVec2,
    m: f64,
}

impl Transitions {
    fn is_empty(&self) -> bool {
        self.entered.is_empty()
            && self.crossed.is_empty()
            && self.left.is_empty()
            && self.born.is_empty()
    }

    /// The ids the plan changes.
    fn ids(&self) -> impl Iterator<Item = u64> + '_ {
        let entered = self.entered.iter().map(|t| t.0);
        let crossed = self.crossed.iter().map(|t| t.0);
        entered.chain(crossed).chain(self.left.iter().map(|t| t.0))
    }
}

impl System for BufferTransitions {
    fn name(&self) -> &str {
        "open_boundary_transitions"
    }
    fn start(&mut self, _world: &mut World, res: &mut Resources) -> SimResult<()> {
        // A resumed run goes on counting from its log.
        if let Some(logged) = res.get::<LoggedStats>() {
            for (i, n) in self.lost.iter_mut().enumerate() {
                *n = logged.last(&lost_key(i)).unwrap_or(0.0) as u64;
            }
        }
        self.publish(res);
        Ok(())
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        let name = self.name().to_string();
        if structure::replaying(res) {
            // Another world's plan (a distributed run's whole scene): the particles by id.
            let Some(plan) = structure::replayed::<Transitions>(res, &name) else {
                return Ok(());
            };
            let wanted: std::collections::HashSet<u64> = plan.ids().collect();
            let at = world
                .query::<(hecs::Entity, &ParticleId)>()
                .iter()
                .filter(|(_, id)| wanted.contains(&id.0))
                .map(|(e, id)| (id.0, e))
                .collect();
            self.apply(&plan, &at, true, world, res);
            return Ok(());
        }
        let (local, at) = self.listed(world);
        let rows = reduction::gather_all(res, local);
        let plan = self.plan(&rows, res);
        if plan.is_empty() {
            return Ok(());
        }
        let at = at.into_iter().collect();
        self.apply(&plan, &at, reduction::is_first(res), world, res);
        structure::record(res, &name, plan);
        Ok(())
    }
}

/// Diagnostics: each boundary's mass flux through its line and its buffer's particle count,
/// every stats step.
pub struct OpenFlux {
    pub(super) lines: Vec<Line>,
    /// Whether each boundary is an outlet.
    pub(super) outlet: Vec<bool>,
    pub(super) dx: f64,
    pub(super) every: u64,
}

impl OpenFlux {
    fn update(&self, world: &World, res: &mut Resources) {
        let n = self.lines.len();
        let (mut flux, mut count) = (vec![0.0; n], vec![0usize; n]);
        let mut q = world.query::<(
            &Position,
            &Velocity,
            &Mass,
            Option<&Inflow>,
            Option<&Outflow>,
            Option<&Fluid>,
        )>();
        for (x, v, m, inflow, outflow, fluid) in q.iter() {
            let own = inflow.map(|f| f.boundary).or(outflow.map(|f| f.boundary));
            if let Some(i) = own {
                count[i as usize] += 1;
            }
            // The strip a spacing deep beyond each line: the buffer's particles, and the fluid
            // that crossed in this step (it joins an outlet's buffer at the next).
            for (i, line) in self.lines.iter().enumerate() {
                if own != Some(i as u32) && fluid.is_none() {
                    continue;
                }
                let d = line.depth(x.0);
                if d > 0.0 && d <= self.dx && line.beside(x.0) {
                    // Into the fluid at an inlet, out of it at an outlet.
                    let sign = if self.outlet[i] { -1.0 } else { 1.0 };
                    flux[i] += sign * m.0 * v.0.dot(line.n) / self.dx;
                }
            }
        }
        let s = res.expect_mut::<Stats>();
        for i in 0..n {
            s.set(&super::flux_key(i), flux[i]);
            s.set(&format!("open_{i}_particles"), count[i] as f64);
        }
    }
}

impl System for OpenFlux {
    fn name(&self) -> &str {
        "open_boundary_flux"
    }
    fn start(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.update(world, res);
        Ok(())
    }
    fn needs_scene_at(&self, clock: &Clock) -> bool {
        clock.step.is_multiple_of(self.every)
    }
    fn run(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        if res.expect::<Clock>().step.is_multiple_of(self.every) {
            self.update(world, res);
        }
        Ok(())
    }
    fn finish(&mut self, world: &mut World, res: &mut Resources) -> SimResult<()> {
        self.update(world, res);
        Ok(())
    }
}
