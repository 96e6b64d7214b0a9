//! The lid-driven cavity at Re = 100 against Ghia, Ghia & Shin (1982): u along the
//! vertical centreline and v along the horizontal one, sampled by MLS
//! ([`crate::analysis::sampling::VelocityField`]) at the points of their Tables I and
//! II and averaged over the last tenth of the run.

use std::time::Instant;

use anyhow::Result;
use sph_core::Real;
use sph_integrate::Simulation;

use crate::CaseFolder;
use crate::analysis::sampling::VelocityField;

/// The case folder under `cases/`.
pub const FOLDER: &str = "lid-cavity";

/// What a run gave beside the reference.
pub struct Outcome {
    /// (y/L, Ghia's u/U, SPH u/U) on x = L/2, interior points only (the lid and the
    /// floor are boundary conditions, not results); SPH's the mean of the snapshots
    /// over the last tenth of the run ([`SNAPSHOTS`]).
    pub u_vertical: Vec<(Real, Real, Real)>,
    /// (x/L, Ghia's v/U, SPH v/U) on y = L/2, interior points only.
    pub v_horizontal: Vec<(Real, Real, Real)>,
    /// The largest |SPH − Ghia| over each line, in U.
    pub worst_u: Real,
    pub worst_v: Real,
    /// |ΔE/E| between the fluid's mean kinetic energy over the snapshots of the last
    /// tenth of the run and over those of the tenth before: how steady the compared
    /// field is (NaN if it stopped).
    pub unsteadiness: Real,
    /// Why the run stopped before its end (`None`: it completed).
    pub stopped: Option<String>,
    pub steps: u64,
    pub wall_seconds: Real,
}

/// The centreline profiles are the mean of `SNAPSHOTS` snapshots `SAMPLE_EVERY` of the
/// end time apart, the last at the end: one snapshot carries the particles' noise.
/// 0.009 end (0.09 L/U in the shipped case) is no multiple of the box's acoustic period
/// 2L/c0 = 0.2 L/U, so the mean does not alias that ringing.
const SAMPLE_EVERY: Real = 0.009;
const SNAPSHOTS: usize = 11;

/// Runs the case with `overrides` to its end and samples both centrelines.
pub fn run(folder: &CaseFolder, overrides: &[String]) -> Result<(Simulation<2>, Outcome)> {
    let case = folder.load(overrides)?;
    let mut sim = crate::simulation::<2>(&case)?;
    let length = case.domain.max[0] - case.domain.min[0];
    let lid = case.walls.face(1, 1).and_then(|f| f.wall_velocity.as_ref()).map_or(1.0, |v| v[0]);
    anyhow::ensure!(lid != 0.0, "{}: the lid (walls.y_max.wall_velocity) does not move", folder.case_file().display());
    let interior = |&(s, _): &(Real, Real)| s > 0.0 && s < 1.0;
    let u_reference: Vec<_> =
        folder.reference("ghia_1982_u_vertical.tsv")?.curve("y", "u")?.into_iter().filter(interior).collect();
    let v_reference: Vec<_> =
        folder.reference("ghia_1982_v_horizontal.tsv")?.curve("x", "v")?.into_iter().filter(interior).collect();
    let started = Instant::now();
    let sample = |sim: &Simulation<2>| -> Result<Vec<Real>> {
        let field = VelocityField::of(sim).ok_or_else(|| anyhow::anyhow!("the lid cavity moves no fluid"))?;
        let u = u_reference.iter().map(|&(y, _)| field.at(0.5 * length, y * length).0 / lid);
        let v = v_reference.iter().map(|&(x, _)| field.at(x * length, 0.5 * length).1 / lid);
        Ok(u.chain(v).collect())
    };
    let (energies, snapshots) = last_tenths(&mut sim, sample)?;
    let wall_seconds = started.elapsed().as_secs_f64();
    let stopped = (!sim.status.is_completed() || snapshots.len() < SNAPSHOTS).then(|| sim.status.describe());
    let mean = |values: &[Real]| values.iter().sum::<Real>() / values.len().max(1) as Real;
    let (earlier, later) = energies.split_at(energies.len().min(SNAPSHOTS));
    let unsteadiness = if stopped.is_some() { Real::NAN } else { ((mean(later) - mean(earlier)) / mean(later)).abs() };
    let points = u_reference.len() + v_reference.len();
    let profile: Vec<Real> = (0..points).map(|p| mean(&snapshots.iter().map(|s| s[p]).collect::<Vec<_>>())).collect();
    // A point no particle reaches (NaN) counts as infinitely wrong, never as 0.
    let largest = |d: &mut dyn Iterator<Item = Real>| {
        d.map(|d| if d.is_nan() { Real::INFINITY } else { d.abs() }).fold(0.0, Real::max)
    };
    let beside = |reference: &[(Real, Real)], sph: &[Real]| -> Vec<(Real, Real, Real)> {
        reference.iter().zip(sph).map(|(&(s, r), &v)| (s, r, v)).collect()
    };
    let u_vertical = beside(&u_reference, &profile[..u_reference.len()]);
    let v_horizontal = beside(&v_reference, &profile[u_reference.len()..]);
    let outcome = Outcome {
        worst_u: largest(&mut u_vertical.iter().map(|p| p.2 - p.1)),
        worst_v: largest(&mut v_horizontal.iter().map(|p| p.2 - p.1)),
        u_vertical,
        v_horizontal,
        unsteadiness,
        stopped,
        steps: sim.step_count,
        wall_seconds,
    };
    Ok((sim, outcome))
}

/// Runs `sim` to its end through the snapshot times of the last two tenths: the fluid's
/// kinetic energy (J/m) at each of them, and `sample` at each of the last tenth's. Both
/// end early where the run stops.
fn last_tenths(
    sim: &mut Simulation<2>,
    sample: impl Fn(&Simulation<2>) -> Result<Vec<Real>>,
) -> Result<(Vec<Real>, Vec<Vec<Real>>)> {
    let end = sim.scene().time.end;
    let kinetic_energy = |sim: &Simulation<2>| -> Real {
        let p = sim.particles();
        (0..sim.scene().material_count).map(|i| 0.5 * p.mass[i] * p.velocity[i].norm_squared()).sum()
    };
    let (mut energies, mut snapshots) = (Vec::new(), Vec::new());
    for k in 0..2 * SNAPSHOTS {
        let at = end * (1.0 - SAMPLE_EVERY * (2 * SNAPSHOTS - 1 - k) as Real);
        crate::run_to(sim, at)?;
        if !sim.status.is_completed() {
            break;
        }
        energies.push(kinetic_energy(sim));
        if k >= SNAPSHOTS {
            snapshots.push(sample(sim)?);
        }
    }
    Ok((energies, snapshots))
}
