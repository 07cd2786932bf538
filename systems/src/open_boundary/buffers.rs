//! The open boundaries' systems: the buffers' values (each pass), their motion (each pass),
//! the particles entering and leaving (once a step, before the neighbour search) and the mass
//! fluxes (every stats step).

use super::{lost_key, Inflow, Line, OpenBoundary, OpenKind, Outflow};
use crate::background_pressure::BackgroundPressure;
use crate::fluid::integrate::StepStart;
use crate::fluid::FluidParams;
use crate::neighbours::NeighbourState;
use crate::probes::FluidColumns;
use sph_engine::log::LoggedStats;
use sph_engine::prelude::*;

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

/// Neighbours (first, at the first pass): the particles that cross a line change sides, those
/// beyond an outlet's buffer go, and each inlet lane whose rearmost particle has moved a spacing
/// gets a new one behind it.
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
}

/// A lane's rearmost particle: (depth, position, velocity, mass).
type Rear = (f64, DVec2, DVec2, f64);

/// (id, entity, position, boundary) of each particle kept, sorted by id: the order every change
/// is made in.
type Listed = Vec<(u64, hecs::Entity, DVec2, u32)>;

fn sorted(mut v: Listed) -> Listed {
    v.sort_unstable_by_key(|t| t.0);
    v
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
        if res.get::<Substep>().is_some_and(|s| s.index > 0) {
            return Ok(());
        }
        let before = world.len();
        let mut regrouped = false;
        let lines = &self.lines;
        let inflows = sorted(
            world
                .query::<(hecs::Entity, &ParticleId, &Position, &Inflow)>()
                .iter()
                .map(|(e, id, x, f)| (id.0, e, x.0, f.boundary))
                .collect(),
        );
        let outflows = sorted(
            world
                .query::<(hecs::Entity, &ParticleId, &Position, &Outflow)>()
                .iter()
                .map(|(e, id, x, f)| (id.0, e, x.0, f.boundary))
                .collect(),
        );
        // Fluid particles beside a line and beyond it, with the boundary they crossed: an
        // outlet's line, or the far end of an inlet's buffer (a particle pushed back into an
        // inlet's buffer stays fluid there, and is pushed out again by the buffer's pressure).
        let boundaries = &self.boundaries;
        let crossed = |x: DVec2| {
            lines
                .iter()
                .zip(boundaries)
                .position(|(l, b)| {
                    let beyond = match b.kind {
                        OpenKind::Outflow { .. } => 0.0,
                        OpenKind::Inflow { .. } => l.reach,
                    };
                    l.beside(x) && l.depth(x) > beyond
                })
                .map(|i| i as u32)
        };
        let fluid = sorted(
            world
                .query::<(hecs::Entity, &ParticleId, &Position, &Fluid)>()
                .iter()
                .filter_map(|(e, id, x, _)| crossed(x.0).map(|i| (id.0, e, x.0, i)))
                .collect(),
        );
        let mut lost = false;
        // Inlet particles that reached the fluid.
        for &(_, e, x, i) in &inflows {
            if lines[i as usize].depth(x) <= 0.0 {
                regrouped = true;
                world.remove_one::<Inflow>(e).expect("queried");
                world
                    .insert(
                        e,
                        (
                            Fluid,
                            Acceleration(DVec2::ZERO),
                            DensityRate(0.0),
                            Origin(x),
                        ),
                    )
                    .expect("queried");
            }
        }
        // Fluid beyond a line: into an outlet's buffer, or lost through an inlet.
        for &(_, e, _, i) in &fluid {
            regrouped = true;
            match self.boundaries[i as usize].kind {
                OpenKind::Outflow { .. } => {
                    world
                        .remove::<(Fluid, Acceleration, DensityRate)>(e)
                        .expect("queried");
                    world
                        .insert_one(e, Outflow { boundary: i })
                        .expect("queried");
                }
                OpenKind::Inflow { .. } => {
                    world.despawn(e).expect("queried");
                    self.lost[i as usize] += 1;
                    lost = true;
                }
            }
        }
        // Outlet particles back in the fluid, or beyond the buffer.
        for &(_, e, x, i) in &outflows {
            let d = lines[i as usize].depth(x);
            regrouped |= d <= 0.0 || d > lines[i as usize].reach;
            if d <= 0.0 {
                world.remove_one::<Outflow>(e).expect("queried");
                world
                    .insert(e, (Fluid, Acceleration(DVec2::ZERO), DensityRate(0.0)))
                    .expect("queried");
            } else if d > lines[i as usize].reach {
                world.despawn(e).expect("queried");
            }
        }
        // New particles behind each lane's rearmost one.
        let mut rear: Vec<Vec<Option<Rear>>> = lines.iter().map(|l| vec![None; l.lanes]).collect();
        for (x, v, m, f) in world
            .query::<(&Position, &Velocity, &Mass, &Inflow)>()
            .iter()
        {
            let d = lines[f.boundary as usize].depth(x.0);
            let slot = &mut rear[f.boundary as usize][f.lane as usize];
            if slot.is_none_or(|(dr, ..)| d > dr) {
                *slot = Some((d, x.0, v.0, m.0));
            }
        }
        let params = *res.expect::<FluidParams>();
        let ids = res.expect_mut::<ParticleIds>();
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
                    let mut e = hecs::EntityBuilder::new();
                    e.add(Position(x))
                        .add(Velocity(v))
                        .add(Mass(m))
                        .add(Density(params.rho0))
                        .add(Pressure(0.0))
                        .add(Inflow {
                            boundary: i as u32,
                            lane: j as u32,
                        })
                        .add(ids.allocate());
                    if self.two_pass {
                        e.add(StepStart::default());
                    }
                    world.spawn(e.build());
                }
            }
        }
        if lost {
            self.publish(res);
        }
        if regrouped || world.len() != before {
            // Groups can keep their sizes while their rows change (one in, one out).
            let epoch = res.get::<StructureEpoch>().map_or(0, |e| e.0);
            res.insert(StructureEpoch(epoch + 1));
        }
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
