//! A logged frame as one table: a row per particle (in the log's storage order, group by group),
//! a column block per field. Particles without a field read NaN there, as in `sphlog`.

use sph_engine::components::{kind_code_of, KIND_NAMES};
use sph_engine::log::RawFrame;

/// One field: its name, its component labels (`velocity.x`, `velocity.y`) and its values,
/// particle-major (n x k).
pub struct TableField {
    pub name: String,
    pub labels: Vec<String>,
    pub values: Vec<f64>,
}

pub struct FrameTable {
    /// Positions, particle-major (n x d).
    pub position: Vec<f64>,
    pub dims: usize,
    pub kinds: Vec<u8>,
    /// Particle ids (-1 in logs of format 1, which have none).
    pub ids: Vec<i64>,
    /// Every logged field with values (or those asked for), by name; positions and ids too.
    pub fields: Vec<TableField>,
}

impl FrameTable {
    /// The frame's table, with only the fields in `only` (all when empty).
    pub fn new(raw: &RawFrame, only: &[String]) -> Result<Self, String> {
        for name in only {
            if raw.fields.get(name).is_none_or(|l| l.is_empty()) {
                let known: Vec<&str> = raw
                    .fields
                    .iter()
                    .filter(|(_, l)| !l.is_empty())
                    .map(|(n, _)| n.as_str())
                    .collect();
                return Err(format!(
                    "--fields: no field `{name}` in the log (it has {})",
                    known.join(", ")
                ));
            }
        }
        let n: usize = raw.groups.iter().map(|g| g.count).sum();
        let mut fields: Vec<TableField> = raw
            .fields
            .iter()
            .filter(|(name, labels)| {
                let always = *name == "id" || *name == "position";
                !labels.is_empty() && (only.is_empty() || only.contains(name) || always)
            })
            .map(|(name, labels)| TableField {
                name: name.clone(),
                labels: labels.clone(),
                values: vec![f64::NAN; n * labels.len()],
            })
            .collect();
        let mut kinds = Vec::with_capacity(n);
        let mut start = 0;
        for g in &raw.groups {
            kinds.extend(std::iter::repeat_n(kind_code_of(&g.components), g.count));
            for f in &mut fields {
                if let Some(col) = g.columns.get(&f.name) {
                    let k = f.labels.len();
                    if col.len() != g.count * k {
                        return Err(format!(
                            "column `{}` holds {} values for {} particles of {k}",
                            f.name,
                            col.len(),
                            g.count
                        ));
                    }
                    f.values[start * k..(start + g.count) * k].copy_from_slice(col);
                }
            }
            start += g.count;
        }
        let Some(pos) = fields.iter().find(|f| f.name == "position") else {
            return Err("the frame logs no positions".into());
        };
        let (position, dims) = (pos.values.clone(), pos.labels.len());
        let ids = match fields.iter().find(|f| f.name == "id") {
            Some(f) => f
                .values
                .iter()
                .map(|&v| if v.is_finite() { v as i64 } else { -1 })
                .collect(),
            None => vec![-1; n],
        };
        // The ids are a column of their own (integers), not one of the float fields.
        fields.retain(|f| f.name != "id");
        Ok(FrameTable {
            position,
            dims,
            kinds,
            ids,
            fields,
        })
    }

    pub fn len(&self) -> usize {
        self.kinds.len()
    }

    /// Positions with three coordinates (z = 0 in 2D), as VTK wants them.
    pub fn points_3d(&self) -> Vec<f64> {
        let d = self.dims.max(1);
        let mut out = Vec::with_capacity(3 * self.len());
        for i in 0..self.len() {
            for c in 0..3 {
                let v = if c < self.dims {
                    self.position[i * d + c]
                } else {
                    0.0
                };
                out.push(v);
            }
        }
        out
    }

    /// The table as CSV: `id,kind,` (the kind by name) then a column per field component (NaN left empty); values
    /// in Rust's shortest exact form, so they read back bit for bit.
    pub fn csv(&self) -> String {
        let mut s = String::from("id,kind");
        for f in &self.fields {
            for l in &f.labels {
                s.push(',');
                s.push_str(l);
            }
        }
        s.push('\n');
        for i in 0..self.len() {
            let kind = KIND_NAMES[self.kinds[i] as usize];
            s.push_str(&format!("{},{kind}", self.ids[i]));
            for f in &self.fields {
                let k = f.labels.len();
                for v in &f.values[i * k..(i + 1) * k] {
                    s.push(',');
                    if v.is_finite() {
                        s.push_str(&format!("{v:?}"));
                    }
                }
            }
            s.push('\n');
        }
        s
    }
}
