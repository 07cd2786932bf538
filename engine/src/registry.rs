//! Registry of logged components, and the snapshot of a world's particle state built from it.
//!
//! A [`Snapshot`] groups particles by their component set (their hecs archetype), in the world's
//! archetype order, and stores each data component as a flat f64 column. Spawning the groups back
//! in order rebuilds a world whose archetypes, rows and values equal the original bit for bit.

use crate::components::*;
use hecs::{Archetype, Entity, EntityBuilder, World};
use std::any::TypeId;
use std::collections::HashMap;

/// How one component type is read from an archetype and added to an entity.
pub struct ComponentEntry {
    pub name: &'static str,
    pub fields: &'static [&'static str],
    type_id: TypeId,
    has: fn(&Archetype) -> bool,
    write_column: fn(&Archetype, &mut Vec<f64>),
    read_column: fn(&Archetype, &[f64]),
    add: fn(&mut EntityBuilder, &[f64]),
    read_many: fn(&World, &[Entity], &mut Vec<f64>) -> bool,
    write_many: fn(&World, &[Entity], &[f64]) -> bool,
}

impl ComponentEntry {
    /// Add this component, read from its `fields.len()` values, to an entity being built.
    pub fn add_to(&self, builder: &mut EntityBuilder, values: &[f64]) {
        (self.add)(builder, values);
    }

    /// Append the values of this component of each of `entities`, in order, to `out`; false
    /// where one has none. One borrow of the component's storage for all of them.
    pub fn read_many(&self, world: &World, entities: &[Entity], out: &mut Vec<f64>) -> bool {
        (self.read_many)(world, entities, out)
    }

    /// Set this component of each of `entities` from consecutive runs of `fields.len()`
    /// values (in place: the entities keep their places in storage); false where one has
    /// none, or where the values are not one run per entity.
    pub fn write_many(&self, world: &World, entities: &[Entity], values: &[f64]) -> bool {
        (self.write_many)(world, entities, values)
    }
}

fn read_many_impl<T: Logged>(world: &World, entities: &[Entity], out: &mut Vec<f64>) -> bool {
    let mut q = world.query::<&T>();
    let view = q.view();
    entities
        .iter()
        .all(|&e| view.get(e).map(|c| c.write(out)).is_some())
}

fn write_many_impl<T: Logged>(world: &World, entities: &[Entity], values: &[f64]) -> bool {
    let w = T::FIELDS.len();
    if values.len() != w * entities.len() {
        return false;
    }
    let mut q = world.query::<&mut T>();
    let mut view = q.view();
    entities
        .iter()
        .enumerate()
        .all(|(i, &e)| match view.get_mut(e) {
            Some(c) => {
                *c = T::read(&values[i * w..(i + 1) * w]);
                true
            }
            None => false,
        })
}

fn has_impl<T: Logged>(a: &Archetype) -> bool {
    a.has::<T>()
}

fn write_impl<T: Logged>(a: &Archetype, out: &mut Vec<f64>) {
    if let Some(col) = a.get::<&T>() {
        for c in col.iter() {
            c.write(out);
        }
    }
}

fn read_impl<T: Logged>(a: &Archetype, values: &[f64]) {
    let w = T::FIELDS.len();
    if let (Some(mut col), true) = (a.get::<&mut T>(), w > 0) {
        for (c, v) in col.iter_mut().zip(values.chunks_exact(w)) {
            *c = T::read(v);
        }
    }
}

fn add_impl<T: Logged>(b: &mut EntityBuilder, values: &[f64]) {
    b.add(T::read(values));
}

/// The set of components the recorder writes and the reader knows how to restore.
pub struct ComponentRegistry {
    entries: Vec<ComponentEntry>,
    by_name: HashMap<&'static str, usize>,
}

impl Default for ComponentRegistry {
    /// The engine's own components.
    fn default() -> Self {
        let mut r = ComponentRegistry {
            entries: Vec::new(),
            by_name: HashMap::new(),
        };
        r.register::<Fluid>();
        r.register::<VirtualTypeI>();
        r.register::<VirtualTypeII>();
        r.register::<DynamicBoundary>();
        r.register::<Thermal>();
        r.register::<FreeSurface>();
        r.register::<Position>();
        r.register::<Velocity>();
        r.register::<Acceleration>();
        r.register::<Mass>();
        r.register::<Density>();
        r.register::<DensityRate>();
        r.register::<Pressure>();
        r.register::<Temperature>();
        r.register::<TemperatureRate>();
        r.register::<Origin>();
        r.register::<ParticleId>();
        r
    }
}

impl ComponentRegistry {
    /// Register a component; registering the same type twice is harmless.
    pub fn register<T: Logged>(&mut self) {
        if let Some(&i) = self.by_name.get(T::NAME) {
            assert_eq!(
                self.entries[i].type_id,
                TypeId::of::<T>(),
                "two component types share the log name {}",
                T::NAME
            );
            return;
        }
        self.by_name.insert(T::NAME, self.entries.len());
        self.entries.push(ComponentEntry {
            name: T::NAME,
            fields: T::FIELDS,
            type_id: TypeId::of::<T>(),
            has: has_impl::<T>,
            write_column: write_impl::<T>,
            read_column: read_impl::<T>,
            add: add_impl::<T>,
            read_many: read_many_impl::<T>,
            write_many: write_many_impl::<T>,
        });
    }

    pub fn entries(&self) -> &[ComponentEntry] {
        &self.entries
    }

    pub fn get(&self, name: &str) -> Option<&ComponentEntry> {
        self.by_name.get(name).map(|&i| &self.entries[i])
    }

    /// Components of `arch` that the registry does not know (they would not be logged).
    pub fn unknown_in(&self, arch: &Archetype) -> usize {
        let known = self.entries.iter().filter(|e| (e.has)(arch)).count();
        arch.component_types().len() - known
    }

    /// The particle state of `world`: every non-empty archetype, in world order.
    pub fn snapshot(&self, world: &World) -> Snapshot {
        let mut groups = Vec::new();
        for arch in world.archetypes() {
            if arch.is_empty() {
                continue;
            }
            let mut components = Vec::new();
            let mut columns = Vec::new();
            for e in &self.entries {
                if (e.has)(arch) {
                    components.push(e.name.to_string());
                    if !e.fields.is_empty() {
                        let mut col = Vec::with_capacity(arch.len() as usize * e.fields.len());
                        (e.write_column)(arch, &mut col);
                        columns.push(col);
                    }
                }
            }
            groups.push(Group {
                components,
                count: arch.len() as usize,
                columns,
            });
        }
        Snapshot { groups }
    }

    /// Overwrite the values of `world`'s particles with those of `snap`, whose groups are the
    /// world's non-empty archetypes in order (the component sets and counts of
    /// [`ComponentRegistry::snapshot`]); no particle moves. Refused where the layouts differ.
    pub fn overwrite(&self, snap: &Snapshot, world: &mut World) -> Result<(), String> {
        let mut groups = snap.groups.iter();
        for arch in world.archetypes().filter(|a| !a.is_empty()) {
            let g = groups
                .next()
                .ok_or("the snapshot has fewer groups than the world")?;
            let data: Vec<&ComponentEntry> = self
                .entries
                .iter()
                .filter(|e| (e.has)(arch) && !e.fields.is_empty())
                .collect();
            if g.count != arch.len() as usize || g.columns.len() != data.len() {
                return Err(format!(
                    "group {:?} of {} particles against an archetype of {}",
                    g.components,
                    g.count,
                    arch.len()
                ));
            }
            for (e, col) in data.iter().zip(&g.columns) {
                if col.len() != g.count * e.fields.len() {
                    return Err(format!("column `{}`: {} values", e.name, col.len()));
                }
                (e.read_column)(arch, col);
            }
        }
        match groups.next() {
            Some(_) => Err("the snapshot has more groups than the world".into()),
            None => Ok(()),
        }
    }

    /// Spawn the particles of `snap` into `world`, group by group, row by row.
    pub fn restore(&self, snap: &Snapshot, world: &mut World) -> Result<(), String> {
        for g in &snap.groups {
            let mut entries = Vec::with_capacity(g.components.len());
            for name in &g.components {
                let e = self.get(name).ok_or_else(|| {
                    format!("the log holds component `{name}`, which no loaded plugin registers")
                })?;
                entries.push(e);
            }
            let data: Vec<&ComponentEntry> = entries
                .iter()
                .copied()
                .filter(|e| !e.fields.is_empty())
                .collect();
            if data.len() != g.columns.len() {
                return Err(format!(
                    "group {:?}: {} data columns expected, {} found",
                    g.components,
                    data.len(),
                    g.columns.len()
                ));
            }
            for (e, col) in data.iter().zip(&g.columns) {
                if col.len() != g.count * e.fields.len() {
                    return Err(format!(
                        "column `{}` holds {} values, {} particles x {} fields expected",
                        e.name,
                        col.len(),
                        g.count,
                        e.fields.len()
                    ));
                }
            }
            let mut builder = EntityBuilder::new();
            for row in 0..g.count {
                let mut c = 0;
                for e in &entries {
                    let w = e.fields.len();
                    if w == 0 {
                        (e.add)(&mut builder, &[]);
                    } else {
                        (e.add)(&mut builder, &g.columns[c][row * w..(row + 1) * w]);
                        c += 1;
                    }
                }
                world.spawn(builder.build());
            }
        }
        Ok(())
    }
}

/// One component set and its particles.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    /// Component names, in registry order.
    pub components: Vec<String>,
    pub count: usize,
    /// One column per data component (markers have none), `count * fields` values each.
    pub columns: Vec<Vec<f64>>,
}

/// The full particle state of a world.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    pub groups: Vec<Group>,
}

impl Snapshot {
    pub fn particle_count(&self) -> usize {
        self.groups.iter().map(|g| g.count).sum()
    }

    /// Equality of every value by its bits (so NaN equals the same NaN, and -0 differs from 0).
    pub fn bit_equal(&self, other: &Snapshot) -> bool {
        self.groups.len() == other.groups.len()
            && self.groups.iter().zip(&other.groups).all(|(a, b)| {
                a.components == b.components
                    && a.count == b.count
                    && a.columns.len() == b.columns.len()
                    && a.columns.iter().zip(&b.columns).all(|(x, y)| {
                        x.len() == y.len()
                            && x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits())
                    })
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    #[test]
    fn snapshot_restores_bit_for_bit() {
        let reg = ComponentRegistry::default();
        let mut w = World::new();
        for i in 0..10 {
            let x = i as f64 * 0.1 + 1e-17;
            w.spawn((
                Fluid,
                Position(DVec2::new(x, -x)),
                Velocity(DVec2::new(f64::MIN_POSITIVE, -0.0)),
                Density(1000.0 + x),
            ));
        }
        w.spawn((
            VirtualTypeI,
            Position(DVec2::new(0.5, 0.0)),
            Temperature(100.0),
        ));
        let a = reg.snapshot(&w);
        let mut w2 = World::new();
        reg.restore(&a, &mut w2).unwrap();
        let b = reg.snapshot(&w2);
        assert!(a.bit_equal(&b));
        assert_eq!(b.particle_count(), 11);
        assert_eq!(
            b.groups[0].components,
            vec!["fluid", "position", "velocity", "density"]
        );
    }

    /// Entities' values read and written in place, bit for bit, component by component; a
    /// component one lacks is refused, not invented.
    #[test]
    fn entities_are_read_and_written_in_place() {
        let reg = ComponentRegistry::default();
        let mut w = World::new();
        let a = w.spawn((Position(DVec2::new(0.1, -0.0)), Density(1000.0)));
        let b = w.spawn((Position(DVec2::ZERO), Density(0.0)));
        let (pos, rho) = (reg.get("position").unwrap(), reg.get("density").unwrap());
        let mut cols = Vec::new();
        assert!(pos.read_many(&w, &[a, b], &mut cols) && rho.read_many(&w, &[a, b], &mut cols));
        assert_eq!(cols.len(), 6);
        // b takes a's values and a takes b's.
        assert!(pos.write_many(&w, &[b, a], &cols[..4]) && rho.write_many(&w, &[b, a], &cols[4..]));
        assert_eq!(
            w.get::<&Position>(b).unwrap().0.y.to_bits(),
            (-0.0f64).to_bits()
        );
        assert_eq!(w.get::<&Density>(b).unwrap().0, 1000.0);
        assert_eq!(w.get::<&Density>(a).unwrap().0, 0.0);
        assert!(
            !rho.write_many(&w, &[a, b], &cols[4..5]),
            "one value for two"
        );
        let temp = reg.get("temperature").unwrap();
        assert!(!temp.read_many(&w, &[a], &mut cols));
        assert!(!temp.write_many(&w, &[a], &[1.0]));
        assert!(w.get::<&Temperature>(a).is_err());
    }

    #[test]
    fn unknown_component_is_an_error() {
        let reg = ComponentRegistry::default();
        let snap = Snapshot {
            groups: vec![Group {
                components: vec!["warp_drive".into()],
                count: 1,
                columns: vec![],
            }],
        };
        let err = reg.restore(&snap, &mut World::new()).unwrap_err();
        assert!(err.contains("warp_drive"));
    }
}
