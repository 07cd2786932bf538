//! The particle frame: one dense index over every particle that has a position.
//!
//! Pair loops need all interacting particles in one contiguous index space. The frame numbers
//! the particles archetype by archetype, row by row (the world's storage order), and copies
//! columns in and out of that numbering slice by slice, so a gather costs about a memcpy.
//! Index i of the frame is how errors and logs name particle i.

use crate::components::Position;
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
        };
        f.refresh_positions(world);
        f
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
}
