//! The particle frame: one dense index over every particle that has a position.
//!
//! Pair loops need all interacting particles in one contiguous index space. The frame numbers
//! the particles archetype by archetype, row by row (the world's storage order), and copies
//! columns in and out of that numbering slice by slice, so a gather costs about a memcpy.
//!
//! The frame also holds the particles' ids ([`ParticleId`]) and their order: sums over a
//! particle's neighbours run in the order of the ids ([`ParticleFrame::sort_row`]), so that
//! they do not depend on where a particle is stored, and errors name a particle by its id.

use crate::components::{ParticleId, Position};
use glam::DVec2;
use hecs::{ArchetypesGeneration, World};

#[derive(Clone, Copy, Debug, PartialEq)]
struct Span {
    arch: usize,
    start: usize,
    len: usize,
}

/// Dense numbering of the particles of a world.
#[derive(Clone, Debug)]
pub struct ParticleFrame {
    spans: Vec<Span>,
    len: usize,
    generation: ArchetypesGeneration,
    /// Positions in frame order, as of the last [`ParticleFrame::refresh_positions`].
    pub positions: Vec<DVec2>,
    /// Each particle's id ([`ParticleId`]; `u64::MAX` for a particle without one), frame order.
    pub ids: Vec<u64>,
    /// The order of the ids, where it is not the frame order itself (it is in the usual case:
    /// ids are numbered in storage order at the start).
    id_order: Option<IdOrder>,
}

/// The particles in the order of their ids (particles without one last, by index).
#[derive(Clone, Debug)]
struct IdOrder {
    /// Frame indices, by id.
    by_id: Vec<u32>,
    /// Each particle's place in `by_id`.
    rank: Vec<u32>,
}

impl IdOrder {
    /// None when the ids rise with the frame index.
    fn of(ids: &[u64]) -> Option<Self> {
        if ids.windows(2).all(|w| w[0] < w[1]) {
            return None;
        }
        let mut by_id: Vec<u32> = (0..ids.len() as u32).collect();
        by_id.sort_unstable_by_key(|&i| (ids[i as usize], i));
        let mut rank = vec![0u32; ids.len()];
        for (k, &i) in by_id.iter().enumerate() {
            rank[i as usize] = k as u32;
        }
        Some(IdOrder { by_id, rank })
    }
}

impl ParticleFrame {
    /// Number the particles of `world` and read their positions.
    pub fn build(world: &World) -> Self {
        let mut spans = Vec::new();
        let mut len = 0;
        for (i, arch) in world.archetypes().enumerate() {
            if arch.has::<Position>() && !arch.is_empty() {
                spans.push(Span {
                    arch: i,
                    start: len,
                    len: arch.len() as usize,
                });
                len += arch.len() as usize;
            }
        }
        let mut f = ParticleFrame {
            spans,
            len,
            generation: world.archetypes_generation(),
            positions: Vec::new(),
            ids: Vec::new(),
            id_order: None,
        };
        f.refresh_positions(world);
        f.ids = f
            .gather(world, ParticleId(u64::MAX))
            .iter()
            .map(|id| id.0)
            .collect();
        f.id_order = IdOrder::of(&f.ids);
        f
    }

    /// Particle i's id (`u64::MAX` if it has none).
    pub fn id(&self, i: usize) -> u64 {
        self.ids[i]
    }

    /// Sorts a list of frame indices (a neighbour row) by the particles' ids.
    pub fn sort_row(&self, row: &mut [u32]) {
        match &self.id_order {
            None => row.sort_unstable(),
            Some(o) => row.sort_unstable_by_key(|&b| o.rank[b as usize]),
        }
    }

    /// Sorts `items` by the ids of the particles `index` names.
    pub fn sort_by_id<T>(&self, items: &mut [T], index: impl Fn(&T) -> usize) {
        match &self.id_order {
            None => items.sort_unstable_by_key(index),
            Some(o) => items.sort_unstable_by_key(|t| o.rank[index(t)]),
        }
    }

    /// The frame indices in the order of the particles' ids.
    pub fn by_id(&self) -> impl Iterator<Item = usize> + Clone + '_ {
        (0..self.len).map(move |k| match &self.id_order {
            None => k,
            Some(o) => o.by_id[k] as usize,
        })
    }

    /// Whether the numbering still matches the world (no archetype or row count changed).
    pub fn is_current(&self, world: &World) -> bool {
        if world.archetypes_generation() != self.generation {
            return false;
        }
        let mut it = self.spans.iter().peekable();
        for (i, arch) in world.archetypes().enumerate() {
            let has = arch.has::<Position>() && !arch.is_empty();
            match it.peek() {
                Some(s) if s.arch == i => {
                    if !has || s.len != arch.len() as usize {
                        return false;
                    }
                    it.next();
                }
                _ if has => return false,
                _ => {}
            }
        }
        it.next().is_none()
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Re-read positions (after the integrator moved particles).
    pub fn refresh_positions(&mut self, world: &World) {
        let p = self.gather(world, Position(DVec2::ZERO));
        self.positions.clear();
        self.positions.extend(p.iter().map(|x| x.0));
    }

    fn for_each_span(&self, world: &World, mut f: impl FnMut(&Span, &hecs::Archetype)) {
        let mut spans = self.spans.iter().peekable();
        for (i, arch) in world.archetypes().enumerate() {
            if let Some(s) = spans.peek() {
                if s.arch == i {
                    f(s, arch);
                    spans.next();
                }
            }
        }
    }

    /// Column T in frame order; particles without T get `default`.
    pub fn gather<T: hecs::Component + Copy>(&self, world: &World, default: T) -> Vec<T> {
        let mut out = Vec::new();
        self.gather_into(world, &mut out, default);
        out
    }

    /// Like [`ParticleFrame::gather`], reusing `out`'s allocation.
    pub fn gather_into<T: hecs::Component + Copy>(
        &self,
        world: &World,
        out: &mut Vec<T>,
        default: T,
    ) {
        out.clear();
        out.resize(self.len, default);
        self.for_each_span(world, |s, arch| {
            if let Some(col) = arch.get::<&T>() {
                out[s.start..s.start + s.len].copy_from_slice(&col);
            }
        });
    }

    /// Write `values` (frame order) back into the particles that have T; others are skipped.
    pub fn scatter<T: hecs::Component + Copy>(&self, world: &World, values: &[T]) {
        assert_eq!(
            values.len(),
            self.len,
            "scatter needs one value per particle"
        );
        self.for_each_span(world, |s, arch| {
            if let Some(mut col) = arch.get::<&mut T>() {
                col.copy_from_slice(&values[s.start..s.start + s.len]);
            }
        });
    }

    /// Like [`ParticleFrame::scatter`], with particle i's value `f(&values[i])`: for a loop
    /// whose rows write several components in one record.
    pub fn scatter_by<T: hecs::Component + Copy, V>(
        &self,
        world: &World,
        values: &[V],
        f: impl Fn(&V) -> T,
    ) {
        assert_eq!(
            values.len(),
            self.len,
            "scatter needs one value per particle"
        );
        self.for_each_span(world, |s, arch| {
            if let Some(mut col) = arch.get::<&mut T>() {
                for (c, v) in col.iter_mut().zip(&values[s.start..s.start + s.len]) {
                    *c = f(v);
                }
            }
        });
    }

    /// Which particles carry component T.
    pub fn mask<T: hecs::Component>(&self, world: &World) -> Vec<bool> {
        let mut out = vec![false; self.len];
        self.for_each_span(world, |s, arch| {
            if arch.has::<T>() {
                out[s.start..s.start + s.len].fill(true);
            }
        });
        out
    }

    /// Which particles this process owns (those without a [`crate::components::Halo`]), or
    /// None when it owns them all (every single-process run): for counts and extremes.
    pub fn owned(&self, world: &World) -> Option<Vec<bool>> {
        if !world
            .archetypes()
            .any(|a| a.has::<crate::components::Halo>() && !a.is_empty())
        {
            return None;
        }
        let mut out = self.mask::<crate::components::Halo>(world);
        out.iter_mut().for_each(|h| *h = !*h);
        Some(out)
    }

    /// The kind code ([`crate::components::kind_code`]) of every particle.
    pub fn kinds(&self, world: &World) -> Vec<u8> {
        let mut out = vec![0u8; self.len];
        self.for_each_span(world, |s, arch| {
            out[s.start..s.start + s.len].fill(crate::components::kind_code(arch));
        });
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::components::*;

    #[test]
    fn gather_and_scatter_follow_archetypes() {
        let mut w = World::new();
        w.spawn((Position(DVec2::new(1.0, 0.0)), Temperature(1.0)));
        w.spawn((
            Position(DVec2::new(2.0, 0.0)),
            VirtualTypeI,
            Temperature(5.0),
        ));
        w.spawn((Position(DVec2::new(3.0, 0.0)), Temperature(2.0)));
        w.spawn((Temperature(9.0),)); // no position: not in the frame
        let f = ParticleFrame::build(&w);
        assert_eq!(f.len(), 3);
        let t = f.gather(&w, Temperature(0.0));
        assert_eq!(
            t.iter().map(|t| t.0).collect::<Vec<_>>(),
            vec![1.0, 2.0, 5.0]
        );
        let mask = f.mask::<VirtualTypeI>(&w);
        assert_eq!(mask, vec![false, false, true]);
        f.scatter(&w, &[Temperature(7.0), Temperature(8.0), Temperature(9.5)]);
        assert_eq!(f.gather(&w, Temperature(0.0))[2].0, 9.5);
        assert!(f.is_current(&w));
        w.spawn((Position(DVec2::ZERO), Temperature(0.0)));
        assert!(!f.is_current(&w));
    }

    /// Rows sort by id, not by storage: a particle moved to another archetype keeps its place.
    #[test]
    fn rows_sort_by_id() {
        let mut w = World::new();
        let e: Vec<hecs::Entity> = (0..4u64)
            .map(|i| w.spawn((Position(DVec2::new(i as f64, 0.0)), ParticleId(i))))
            .collect();
        let f = ParticleFrame::build(&w);
        let mut row = vec![3, 1, 2, 0];
        f.sort_row(&mut row);
        assert_eq!(row, vec![0, 1, 2, 3]);
        // Particle 1 moves to a second archetype (particle 3 takes its row): frame order 0, 3,
        // 2, 1.
        w.insert_one(e[1], Temperature(1.0)).unwrap();
        let f = ParticleFrame::build(&w);
        assert_eq!(f.ids, vec![0, 3, 2, 1]);
        let mut row = vec![0, 1, 2, 3];
        f.sort_row(&mut row);
        assert_eq!(
            row.iter().map(|&i| f.id(i as usize)).collect::<Vec<_>>(),
            [0, 1, 2, 3]
        );
        assert_eq!(f.by_id().collect::<Vec<_>>(), [0, 3, 2, 1]);
        let mut items = vec![(2usize, 'c'), (3, 'a'), (0, 'x')];
        f.sort_by_id(&mut items, |t| t.0);
        assert_eq!(items, vec![(0, 'x'), (3, 'a'), (2, 'c')]);
    }
}
