//! Verification as a library. Every validation case lives in its own folder,
//! `cases/<name>/`: its case file `<name>.toml`, the reference data it is compared with
//! (each file's header says where the numbers come from) and `checks.toml`, what is
//! checked and with which tolerance. This crate runs and measures the cases
//! ([`cases`]), holds the analyses that turn a run into numbers ([`analysis`]), reads
//! the reference tables ([`mod@reference`], one reader for all) and judges measurements
//! against the tolerances ([`checks`]). `cargo xtask verify` schedules the runs and
//! writes the report; it holds no tolerance and no analysis of its own.

pub mod analysis;
pub mod cases;
pub mod checks;
pub mod reference;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
pub use checks::{Check, Checks};
pub use reference::ReferenceTable;
use sph_core::Real;
use sph_integrate::run::OnStep;
use sph_integrate::{Control, Diagnostics, Simulation};
use sph_setup::{Case, build_scene};

/// One validation case's folder, `cases/<name>/`.
#[derive(Clone, Debug)]
pub struct CaseFolder {
    pub name: String,
    pub dir: PathBuf,
}

impl CaseFolder {
    /// The folder of case `name` under the repository root `root`.
    pub fn new(root: &Path, name: &str) -> Self {
        CaseFolder { name: name.to_string(), dir: root.join("cases").join(name) }
    }

    /// `cases/<name>/<name>.toml`.
    pub fn case_file(&self) -> PathBuf {
        self.dir.join(format!("{}.toml", self.name))
    }

    /// The case with `--set` overrides, validated.
    pub fn load(&self, overrides: &[String]) -> Result<Case> {
        Ok(Case::load(&self.case_file(), overrides)?)
    }

    /// A reference table of the folder (`file` inside it).
    pub fn reference(&self, file: &str) -> Result<ReferenceTable> {
        ReferenceTable::read(&self.dir.join(file))
    }

    /// The folder's checks (`checks.toml`).
    pub fn checks(&self) -> Result<Checks> {
        Checks::read(&self.dir.join("checks.toml"))
    }
}

/// `--set` assignments from (key, value) pairs.
pub fn set(pairs: &[(&str, String)]) -> Vec<String> {
    pairs.iter().map(|(k, v)| format!("{k}={v}")).collect()
}

/// A simulation of `case` in `D` dimensions.
pub fn simulation<const D: usize>(case: &Case) -> Result<Simulation<D>> {
    Ok(Simulation::new(build_scene::<D>(case, &case.case.name)?))
}

/// Runs `sim` to time `t`, s (its last step shortened to land there; `Real::INFINITY`:
/// to the end time), through the one run loop.
pub fn run_to<const D: usize>(sim: &mut Simulation<D>, t: Real) -> Result<()> {
    sim.run_until(t, &mut []).map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(())
}

/// [`run_to`] the end, failing unless the run completed.
pub fn run_completed<const D: usize>(sim: &mut Simulation<D>) -> Result<()> {
    run_to(sim, Real::INFINITY)?;
    anyhow::ensure!(sim.status.is_completed(), "{}: {}", sim.scene().name, sim.status.describe());
    Ok(())
}

/// Runs `sim` to its end time, calling `each` every `every` steps and at the end.
pub fn run_sampled<const D: usize>(
    sim: &mut Simulation<D>,
    every: u64,
    mut each: impl FnMut(&Simulation<D>),
) -> Result<()> {
    let mut observer = OnStep(|s: &Simulation<D>, _: Option<&Diagnostics>| {
        if s.step_count.is_multiple_of(every) || s.finished() {
            each(s);
        }
        Control::Continue
    });
    sim.run(&mut [&mut observer]).map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(())
}

/// The repository root, from a path inside it that holds `cases/`.
pub fn find_root(start: &Path) -> Result<PathBuf> {
    start
        .ancestors()
        .find(|d| d.join("cases").is_dir() && d.join("Cargo.toml").is_file())
        .map(Path::to_path_buf)
        .with_context(|| format!("no repository root with cases/ above {}", start.display()))
}
