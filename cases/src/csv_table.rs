//! CSV outputs read back (`sph chart` draws charts from the CSV files of several runs): a
//! header and rows, with errors that name the file, the line and the field.

use crate::failure::Failure;
use std::path::{Path, PathBuf};

/// A CSV file read for charting: its header and rows, with errors that name the file, the
/// line and the field.
pub struct Table {
    pub path: PathBuf,
    pub names: Vec<String>,
    /// (line number, fields) per non-empty row.
    pub rows: Vec<(usize, Vec<String>)>,
}

impl Table {
    pub fn read(path: &Path) -> Result<Table, Failure> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
        let mut lines = text.lines().enumerate();
        let Some((_, header)) = lines.next() else {
            return Err(Failure::input(format!("{}: empty file", path.display())));
        };
        Ok(Table {
            path: path.to_path_buf(),
            names: header.split(',').map(str::to_string).collect(),
            rows: lines
                .filter(|(_, l)| !l.trim().is_empty())
                .map(|(i, l)| (i + 1, l.split(',').map(str::to_string).collect()))
                .collect(),
        })
    }

    /// The index of column `name`; `what` names the file it is expected in ("a cavity.csv").
    pub fn col(&self, name: &str, what: &str) -> Result<usize, Failure> {
        self.names.iter().position(|n| n == name).ok_or_else(|| {
            Failure::input(format!(
                "{}:1: no column `{name}` (not {what}?)",
                self.path.display()
            ))
        })
    }

    /// Column `c` of row `r` as text.
    pub fn text<'t>(&'t self, r: &'t (usize, Vec<String>), c: usize) -> Result<&'t str, Failure> {
        r.1.get(c).map(String::as_str).ok_or_else(|| {
            Failure::input(format!(
                "{}:{}: field `{}` missing ({} fields, the header has {})",
                self.path.display(),
                r.0,
                self.names[c],
                r.1.len(),
                self.names.len()
            ))
        })
    }

    pub fn parse<T: std::str::FromStr>(
        &self,
        r: &(usize, Vec<String>),
        c: usize,
        what: &str,
    ) -> Result<T, Failure> {
        let s = self.text(r, c)?;
        s.parse().map_err(|_| {
            Failure::input(format!(
                "{}:{}: field `{}`: `{s}` is not {what}",
                self.path.display(),
                r.0,
                self.names[c]
            ))
        })
    }

    pub fn num(&self, r: &(usize, Vec<String>), c: usize) -> Result<f64, Failure> {
        self.parse(r, c, "a number")
    }

    pub fn flag(&self, r: &(usize, Vec<String>), c: usize) -> Result<bool, Failure> {
        self.parse(r, c, "true or false")
    }
}
