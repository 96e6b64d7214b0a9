//! The collapse of a water column (dam break) against Martin & Moyce (1952): the surge
//! front along the floor, in T = t √(2g/a) and Z = z/a, against
//! `cases/dam-break/martin_moyce_1952.tsv`.

use std::time::Instant;

use anyhow::Result;
use sph_core::Real;
use sph_integrate::Simulation;

use crate::analysis::surge_front::{beside, deviations, front};
use crate::{CaseFolder, run_to};

/// The case folder's name.
pub const FOLDER: &str = "dam-break";

/// What the run measured.
pub struct Outcome {
    /// The column width a, m.
    pub width: Real,
    /// (T, Z) of the simulated front, every 0.1 in T.
    pub front: Vec<(Real, Real)>,
    /// Martin & Moyce's (T, Z).
    pub reference: Vec<(Real, Real)>,
    /// (T, Z experiment, Z simulated) at each experimental point the run reached.
    pub beside: Vec<(Real, Real, Real)>,
    /// Mean and largest |ΔZ|/Z over those points.
    pub mean_deviation: Real,
    pub worst_deviation: Real,
    pub wall_seconds: Real,
}

/// Runs the case (with `overrides`) to its end, measuring the front every 0.1 in T;
/// `at_time` is called at each such time (pictures).
pub fn run(
    folder: &CaseFolder,
    overrides: &[String],
    mut at_time: impl FnMut(&Simulation<2>, Real) -> Result<()>,
) -> Result<(Simulation<2>, Outcome)> {
    let case = folder.load(overrides)?;
    let mut sim = crate::simulation::<2>(&case)?;
    let a = case.domain.fill_max.as_ref().map_or(0.05715, |f| f[0]);
    let g = case.fluid.as_ref().map_or(9.81, |f| -f.gravity[1]);
    let time_scale = (a / (2.0 * g)).sqrt();
    let reference = folder.reference("martin_moyce_1952.tsv")?.curve("T", "Z")?;
    let end = sim.scene().time.end;
    let started = Instant::now();
    let mut curve: Vec<(Real, Real)> = Vec::new();
    let mut t_next = 0.0;
    while sim.time < end * (1.0 - 1e-12) {
        t_next = (t_next + 0.1 * time_scale).min(end);
        run_to(&mut sim, t_next)?;
        anyhow::ensure!(sim.status.is_completed(), "{}: {}", sim.scene().name, sim.status.describe());
        curve.push((sim.time / time_scale, front(&sim) / a));
        at_time(&sim, sim.time / time_scale)?;
    }
    let points = beside(&curve, &reference);
    let (mean_deviation, worst_deviation) = deviations(&points);
    let outcome = Outcome {
        width: a,
        front: curve,
        reference,
        beside: points,
        mean_deviation,
        worst_deviation,
        wall_seconds: started.elapsed().as_secs_f64(),
    };
    Ok((sim, outcome))
}
