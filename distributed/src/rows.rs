//! Particles as rows of f64 values for the messages between processes: a row is one particle's
//! logged components (the values the log holds, so a particle sent and spawned again is the
//! same particle bit for bit), in the order of its component set's columns.

use sph_engine::prelude::*;
use sph_engine::registry::ComponentEntry;

/// The component sets of a scene (the full world's archetypes at the start, in order, then
/// those that appear during the run) and where a row of each holds its id and position.
pub struct Layout {
    pub sets: Vec<Vec<String>>,
    /// Values per row, per set.
    pub widths: Vec<usize>,
    /// Each set's data components: (name, offset in the row, width).
    columns: Vec<Vec<(String, usize, usize)>>,
    id_at: Vec<usize>,
    x_at: Vec<usize>,
}

impl Layout {
    /// The layout of the particles of `world` (the whole scene, before any is sent away).
    pub fn of(registry: &ComponentRegistry, world: &World) -> Result<Self, String> {
        let snap = registry.snapshot(world);
        let mut layout = Layout {
            sets: Vec::new(),
            widths: Vec::new(),
            columns: Vec::new(),
            id_at: Vec::new(),
            x_at: Vec::new(),
        };
        for g in &snap.groups {
            if layout.index(&g.components).is_none() {
                layout.add(registry, &g.components)?;
            }
        }
        Ok(layout)
    }

    /// Add the set of `components` (names in registry order).
    pub fn add(
        &mut self,
        registry: &ComponentRegistry,
        components: &[String],
    ) -> Result<(), String> {
        let mut cols = Vec::new();
        let (mut at, mut id_at, mut x_at) = (0, None, None);
        for name in components {
            let e = registry
                .get(name)
                .ok_or_else(|| format!("component `{name}` is not registered"))?;
            if e.fields.is_empty() {
                continue;
            }
            match name.as_str() {
                "id" => id_at = Some(at),
                "position" => x_at = Some(at),
                _ => {}
            }
            cols.push((name.clone(), at, e.fields.len()));
            at += e.fields.len();
        }
        let (Some(i), Some(x)) = (id_at, x_at) else {
            return Err(format!(
                "particles with {components:?} have no id or no position"
            ));
        };
        self.sets.push(components.to_vec());
        self.widths.push(at);
        self.columns.push(cols);
        self.id_at.push(i);
        self.x_at.push(x);
        Ok(())
    }

    pub fn index(&self, components: &[String]) -> Option<usize> {
        self.sets.iter().position(|s| s == components)
    }

    pub fn id(&self, set: usize, row: &[f64]) -> u64 {
        row[self.id_at[set]] as u64
    }

    pub fn x(&self, set: usize, row: &[f64]) -> f64 {
        row[self.x_at[set]]
    }

    pub fn position(&self, set: usize, row: &[f64]) -> DVec2 {
        DVec2::new(row[self.x_at[set]], row[self.x_at[set] + 1])
    }

    /// Append row `r` of `group` (of set `set`) to `out`.
    pub fn append_row(&self, group: &sph_engine::registry::Group, r: usize, out: &mut Vec<f64>) {
        for col in &group.columns {
            let w = col.len() / group.count.max(1);
            out.extend_from_slice(&col[r * w..(r + 1) * w]);
        }
    }

    /// The registry entries of a set, in row order, with their widths.
    pub fn entries<'r>(
        &self,
        registry: &'r ComponentRegistry,
        set: usize,
    ) -> Vec<(&'r ComponentEntry, usize)> {
        self.sets[set]
            .iter()
            .map(|n| {
                let e = registry.get(n).expect("layout names are registered");
                (e, e.fields.len())
            })
            .collect()
    }

    /// The widths of set `set`'s data columns, in order.
    pub fn column_widths(&self, set: usize) -> Vec<usize> {
        self.columns[set].iter().map(|&(_, _, w)| w).collect()
    }

    /// Where the id column starts in a column-major block of `n` particles of set `set`.
    pub fn id_offset(&self, set: usize, n: usize) -> usize {
        self.columns[set]
            .iter()
            .take_while(|&&(_, at, _)| at != self.id_at[set])
            .map(|&(_, _, w)| w * n)
            .sum()
    }
}

/// Spawn one particle of set `set` from its row, with a [`Halo`] marker if it is a copy.
pub fn spawn(
    world: &mut World,
    entries: &[(&ComponentEntry, usize)],
    row: &[f64],
    halo: bool,
    builder: &mut hecs::EntityBuilder,
) -> hecs::Entity {
    let mut at = 0;
    for &(e, w) in entries {
        e.add_to(builder, &row[at..at + w]);
        at += w;
    }
    if halo {
        builder.add(Halo);
    }
    world.spawn(builder.build())
}

/// Append the values of `entities` (all of the set whose entries these are) column by column:
/// each component's values for every one of them, in order; false where one lacks one of the
/// set's components (it changed its set since it was placed).
pub fn append_columns(
    world: &World,
    entries: &[(&ComponentEntry, usize)],
    entities: &[hecs::Entity],
    out: &mut Vec<f64>,
) -> bool {
    entries
        .iter()
        .filter(|(_, w)| *w > 0)
        .all(|(c, _)| c.read_many(world, entities, out))
}

/// Overwrite the values of `entities` in place from `values` laid out as
/// [`append_columns`] writes them; the number of values read, or None where one lacks one of
/// the set's components.
pub fn write_columns(
    world: &World,
    entries: &[(&ComponentEntry, usize)],
    entities: &[hecs::Entity],
    values: &[f64],
) -> Option<usize> {
    let mut at = 0;
    for &(c, w) in entries.iter().filter(|(_, w)| *w > 0) {
        let n = w * entities.len();
        if !c.write_many(world, entities, values.get(at..at + n)?) {
            return None;
        }
        at += n;
    }
    Some(at)
}
