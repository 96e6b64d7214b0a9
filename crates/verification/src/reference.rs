//! The one reader of the reference tables in the case folders: tab-separated text,
//! `#` lines first saying where the numbers come from (kept as the table's
//! provenance), a header line naming the columns, then one row per line. `NA` marks a
//! value the source does not give.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use sph_core::Real;

/// A reference table as read.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceTable {
    pub path: PathBuf,
    /// The `#` lines, without the `#`: where the numbers come from.
    pub provenance: Vec<String>,
    pub columns: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl ReferenceTable {
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Self::parse(&text, path)
    }

    /// Parses table text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let mut provenance = Vec::new();
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header = loop {
            let line = lines.next().with_context(|| format!("{}: no header line", path.display()))?;
            match line.strip_prefix('#') {
                Some(note) => provenance.push(note.trim().to_string()),
                None => break line,
            }
        };
        anyhow::ensure!(!provenance.is_empty(), "{}: no `#` lines saying where the numbers come from", path.display());
        let columns: Vec<String> = header.split('\t').map(|c| c.trim().to_string()).collect();
        let mut rows = Vec::new();
        for (k, line) in lines.enumerate() {
            let row: Vec<String> = line.split('\t').map(|c| c.trim().to_string()).collect();
            anyhow::ensure!(
                row.len() == columns.len(),
                "{}: row {} has {} columns, the header {}",
                path.display(),
                k + 1,
                row.len(),
                columns.len()
            );
            rows.push(row);
        }
        Ok(ReferenceTable { path: path.to_path_buf(), provenance, columns, rows })
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    fn column(&self, name: &str) -> Result<usize> {
        self.columns
            .iter()
            .position(|c| c == name)
            .with_context(|| format!("{}: no column `{name}`", self.path.display()))
    }

    /// The text in row `row` (from 0), column `name`.
    pub fn text(&self, row: usize, name: &str) -> Result<&str> {
        Ok(&self.rows[row][self.column(name)?])
    }

    /// The number in row `row`, column `name`; `None` where the source gives none (`NA`).
    pub fn number(&self, row: usize, name: &str) -> Result<Option<Real>> {
        let text = self.text(row, name)?;
        if text == "NA" {
            return Ok(None);
        }
        let value = text.parse::<Real>().with_context(|| {
            format!("{}: row {}, column `{name}`: `{text}` is not a number", self.path.display(), row + 1)
        })?;
        Ok(Some(value))
    }

    /// A number the source must give.
    pub fn value(&self, row: usize, name: &str) -> Result<Real> {
        self.number(row, name)?
            .with_context(|| format!("{}: row {}, column `{name}` is NA", self.path.display(), row + 1))
    }

    /// Every row's values of columns `x` and `y` (a curve).
    pub fn curve(&self, x: &str, y: &str) -> Result<Vec<(Real, Real)>> {
        (0..self.len()).map(|k| Ok((self.value(k, x)?, self.value(k, y)?))).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_keep_their_provenance_and_name_what_is_wrong() {
        let path = Path::new("t.tsv");
        let t = ReferenceTable::parse("# Source: a paper.\n# Units: m.\nT\tZ\tnote\n1.0\t2.5\tok\n2\tNA\tgone\n", path)
            .unwrap();
        assert_eq!(t.provenance, ["Source: a paper.", "Units: m."]);
        assert_eq!(t.len(), 2);
        assert_eq!(t.value(0, "Z").unwrap(), 2.5);
        assert_eq!(t.number(1, "Z").unwrap(), None);
        assert_eq!(t.text(1, "note").unwrap(), "gone");
        assert!(t.value(1, "Z").unwrap_err().to_string().contains("NA"));
        assert!(t.value(0, "W").unwrap_err().to_string().contains("no column `W`"));
        assert!(t.value(0, "note").unwrap_err().to_string().contains("not a number"));
        assert!(ReferenceTable::parse("T\tZ\n1\t2\n", path).unwrap_err().to_string().contains("come from"));
        assert!(ReferenceTable::parse("# x\nT\tZ\n1\n", path).unwrap_err().to_string().contains("row 1"));
    }
}
