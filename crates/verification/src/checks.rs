//! Checks: what is compared with what, read from each case folder's `checks.toml`, so
//! that every tolerance stands beside the case and its reference data, with its reason:
//!
//! ```toml
//! [[check]]
//! id = "probe_nform"                       # the measurement the verification reports
//! item = "1. plate probe, NForm (eq. 6)"   # the report's line ({name} placeholders filled in)
//! tolerance = "0.5 °C"                     # the tolerance as the report states it
//! below = 0.5                              # pass when the measured value is below this
//! why = "…"                                # where the tolerance comes from
//! ```
//!
//! Each check has exactly one criterion: `below` (<), `at_most` (≤), `at_least` (≥),
//! `equals` (=) or, for a yes/no measurement, `expect`. A NaN measurement fails.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::Deserialize;
use sph_core::Real;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ChecksFile {
    check: Vec<Spec>,
}

/// One check as its case folder states it.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    pub id: String,
    pub item: String,
    pub tolerance: String,
    pub below: Option<Real>,
    pub at_most: Option<Real>,
    pub at_least: Option<Real>,
    pub equals: Option<Real>,
    pub expect: Option<bool>,
    /// Where the tolerance comes from.
    pub why: Option<String>,
}

impl Spec {
    fn criteria(&self) -> usize {
        [self.below.is_some(), self.at_most.is_some(), self.at_least.is_some(), self.equals.is_some()]
            .into_iter()
            .filter(|&c| c)
            .count()
            + usize::from(self.expect.is_some())
    }

    /// Whether `value` meets the numeric criterion.
    fn passes(&self, value: Real) -> Option<bool> {
        if let Some(b) = self.below {
            return Some(value < b);
        }
        if let Some(b) = self.at_most {
            return Some(value <= b);
        }
        if let Some(b) = self.at_least {
            return Some(value >= b);
        }
        self.equals.map(|b| value == b)
    }
}

/// One pass/fail line of the report.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    pub item: String,
    pub measured: String,
    pub tolerance: String,
    pub pass: bool,
}

/// The checks of one case folder.
#[derive(Clone, Debug)]
pub struct Checks {
    pub path: PathBuf,
    pub specs: Vec<Spec>,
}

impl Checks {
    pub fn read(path: &Path) -> Result<Checks> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Self::parse(&text, path)
    }

    /// Parses `checks.toml` text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Checks> {
        let file: ChecksFile =
            toml::from_str(text).with_context(|| format!("{}: not a checks file", path.display()))?;
        for (k, spec) in file.check.iter().enumerate() {
            anyhow::ensure!(
                spec.criteria() == 1,
                "{}: check `{}` needs exactly one of below, at_most, at_least, equals, expect",
                path.display(),
                spec.id
            );
            anyhow::ensure!(
                !file.check[..k].iter().any(|s| s.id == spec.id),
                "{}: check `{}` is defined twice",
                path.display(),
                spec.id
            );
        }
        Ok(Checks { path: path.to_path_buf(), specs: file.check })
    }

    pub fn spec(&self, id: &str) -> Result<&Spec> {
        self.specs.iter().find(|s| s.id == id).with_context(|| format!("{}: no check `{id}`", self.path.display()))
    }

    /// Judges the measured `value` (described by `measured`) against check `id`.
    pub fn judge(&self, id: &str, value: Real, measured: String) -> Result<Check> {
        self.judge_in(id, &[], value, measured)
    }

    /// [`Checks::judge`], with the item's `{name}` placeholders filled from `fill`.
    pub fn judge_in(&self, id: &str, fill: &[(&str, &str)], value: Real, measured: String) -> Result<Check> {
        let spec = self.spec(id)?;
        let pass = spec.passes(value).with_context(|| format!("{}: check `{id}` is yes/no", self.path.display()))?;
        Ok(Self::check(spec, fill, measured, pass))
    }

    /// Judges a yes/no measurement against check `id` (`expect`).
    pub fn judge_flag(&self, id: &str, fill: &[(&str, &str)], value: bool, measured: String) -> Result<Check> {
        let spec = self.spec(id)?;
        let expected = spec.expect.with_context(|| format!("{}: check `{id}` is numeric", self.path.display()))?;
        Ok(Self::check(spec, fill, measured, value == expected))
    }

    fn check(spec: &Spec, fill: &[(&str, &str)], measured: String, pass: bool) -> Check {
        let item = fill.iter().fold(spec.item.clone(), |item, (k, v)| item.replace(&format!("{{{k}}}"), v));
        Check { item, measured, tolerance: spec.tolerance.clone(), pass }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = r#"
[[check]]
id = "probe"
item = "probe `{name}`"
tolerance = "0.5 °C"
below = 0.5

[[check]]
id = "steps"
item = "steps"
tolerance = "10,000"
equals = 10000

[[check]]
id = "steady"
item = "steady"
tolerance = "reached"
expect = true
"#;

    #[test]
    fn each_criterion_judges_and_a_nan_fails() {
        let checks = Checks::parse(FILE, Path::new("checks.toml")).unwrap();
        let c = checks.judge_in("probe", &[("name", "centre")], 0.2, "0.2 °C".into()).unwrap();
        assert_eq!((c.item.as_str(), c.tolerance.as_str(), c.pass), ("probe `centre`", "0.5 °C", true));
        assert!(!checks.judge("probe", 0.5, String::new()).unwrap().pass);
        assert!(!checks.judge("probe", Real::NAN, String::new()).unwrap().pass);
        assert!(checks.judge("steps", 10_000.0, String::new()).unwrap().pass);
        assert!(checks.judge_flag("steady", &[], true, String::new()).unwrap().pass);
        assert!(checks.judge("steady", 1.0, String::new()).is_err());
        assert!(checks.judge("nothing", 1.0, String::new()).unwrap_err().to_string().contains("no check"));
        let two = "[[check]]\nid = \"a\"\nitem = \"a\"\ntolerance = \"t\"\nbelow = 1.0\nat_least = 0.0\n";
        assert!(Checks::parse(two, Path::new("c.toml")).unwrap_err().to_string().contains("exactly one"));
    }

    /// Every case folder's checks file reads.
    #[test]
    fn every_shipped_checks_file_reads() {
        let root = crate::find_root(Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap();
        let mut found = 0;
        for entry in std::fs::read_dir(root.join("cases")).unwrap() {
            let path = entry.unwrap().path().join("checks.toml");
            if path.exists() {
                Checks::read(&path).unwrap();
                found += 1;
            }
        }
        assert!(found >= 10, "{found} checks files");
    }
}
