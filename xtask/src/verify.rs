//! `cargo xtask verify`: schedules the verification sections, each running a case
//! folder's case and judging it by the folder's `checks.toml`, and collects the report.

use std::path::Path;

use anyhow::{Context, Result};

use crate::report::Report;
use crate::{cavity, cavity3d, chart, conduction, failure, fluid, plot};

/// A verification section: its name (for `--only`) and what it runs.
type Section = (&'static str, fn(&mut Report) -> Result<()>);

const SECTIONS: [Section; 21] = [
    ("plate", conduction::plate_forms),
    ("convergence", conduction::convergence),
    ("lattice", conduction::lattice_factors),
    ("energy", conduction::energy),
    ("two-materials", conduction::two_materials),
    ("cube", conduction::cube),
    ("hydrostatic", fluid::hydrostatic),
    ("3d-hydrostatic", fluid::hydrostatic_3d),
    ("poiseuille", fluid::poiseuille),
    ("couette", fluid::couette),
    ("3d-duct", fluid::duct_3d),
    ("dam-break", fluid::dam_break),
    ("lid-cavity", fluid::lid_cavity),
    ("momentum", fluid::momentum),
    ("3d-momentum", fluid::momentum_3d),
    ("fluid-energy", fluid::energy),
    ("3d-fluid-energy", fluid::energy_3d),
    ("cavity", cavity::verify),
    ("3d-cube", cavity3d::verify),
    ("chart", chart::section),
    ("failure", failure::section),
];

/// Runs every section whose name contains `only` (all of them without a filter).
pub fn verify(root: &Path, dir: &Path, only: Option<&str>) -> Result<Report> {
    let chosen = SECTIONS.iter().filter(|(name, _)| only.is_none_or(|o| name.contains(o)));
    run_sections(root, dir, chosen.map(|(_, section)| *section))
}

/// Runs `sections` in order into one report under `dir` (verify, or a study such as
/// `cargo xtask eosmap` that is one section's longer form).
pub fn run_sections(
    root: &Path,
    dir: &Path,
    sections: impl IntoIterator<Item = fn(&mut Report) -> Result<()>>,
) -> Result<Report> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    plot::register_font()?;
    let mut report = Report::new(dir, root);
    for section in sections {
        section(&mut report)?;
    }
    Ok(report)
}
