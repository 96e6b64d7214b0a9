//! The differentially heated cube (issue 21): a cube of side L, the face x = 0 at
//! T_hot and x = L at T_cold, the other four adiabatic, gravity along −z, Pr = 0.71,
//! against `cases/vahl-davis-cube/cubic_cavity_3d.tsv` (Tric, Labrosse & Betrouni 2000,
//! spectral; Fusegi, Hyun, Kuwahara & Farouk 1991, finite differences).
//!
//! The physics is the square cavity's ([`super::de_vahl_davis`]): the same scaling (L = 1 m,
//! ΔT = 1 °C, α = 1 m²/s), g from Ra, c0 from the compression δ, the same background
//! pressures, buoyancy models and steady-state test; only the geometry has a third
//! axis, and gravity points along −z. Measured: the hot and cold walls' mean Nusselt
//! numbers over the steady window (Nu = Q L/(A κ ΔT), [`sph_integrate::Diagnostics`]),
//! and, for pictures, the particles of the mid-plane y = L/2 between the heated walls.

use anyhow::{Context, Result};
use sph_core::{KernelChoice, Real};
use sph_integrate::{Diagnostics, Observer};

use super::de_vahl_davis::{CavityRun, Model, run_case, settled_state, window_mean};
use crate::{CaseFolder, Check, Checks};

/// The case folder's name.
pub const FOLDER: &str = "vahl-davis-cube";

/// The kernel of the study and of the case file (chosen by measurement, cases/vahl-davis-cube/README.md)…
pub const KERNEL: KernelChoice = KernelChoice::WendlandC2;
/// …and its h/dx.
pub const SMOOTHING_RATIO: Real = 1.5;

/// One row of `cubic_cavity_3d.tsv`: the hot wall's mean Nusselt number.
#[derive(Clone, Copy, Debug)]
pub struct Reference {
    pub rayleigh: Real,
    /// Tric et al. (2000), Chebyshev collocation.
    pub tric: Real,
    /// Fusegi et al. (1991), finite differences on 62³.
    pub fusegi: Real,
}

/// The row for `rayleigh`.
pub fn reference(folder: &CaseFolder, rayleigh: Real) -> Result<Reference> {
    let t = folder.reference("cubic_cavity_3d.tsv")?;
    (0..t.len())
        .map(|k| {
            Ok(Reference {
                rayleigh: t.value(k, "Ra")?,
                tric: t.value(k, "Nu_mean_tric2000")?,
                fusegi: t.value(k, "Nu_mean_fusegi1991")?,
            })
        })
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .find(|r| (r.rayleigh / rayleigh - 1.0).abs() < 1e-9)
        .with_context(|| format!("no heated-cube row for Ra = {rayleigh}"))
}

/// One run: the square cavity's parameters (Ra, model, particles per side) in 3D,
/// with the kernel and its h/dx.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CubeRun {
    pub cavity: CavityRun,
    pub kernel: KernelChoice,
    pub smoothing_ratio: Real,
}

impl CubeRun {
    /// Ra, the model and the resolution with the study's kernel, [`KERNEL`] at [`SMOOTHING_RATIO`].
    pub fn new(rayleigh: Real, model: Model, cells: usize) -> Self {
        CubeRun { cavity: CavityRun::new(rayleigh, model, cells), kernel: KERNEL, smoothing_ratio: SMOOTHING_RATIO }
    }

    /// The run's name in reports.
    pub fn name(&self) -> String {
        let c = &self.cavity;
        format!("cube Ra = {:.0e}, {}, {}³", c.rayleigh, c.label(), c.cells)
    }

    /// The case overrides: the square cavity's, with gravity along −z and this kernel.
    pub fn overrides(&self) -> Vec<String> {
        let gravity = format!("[0.0, 0.0, {}]", -self.cavity.gravity());
        let mut list = self.cavity.overrides_with(&gravity, self.smoothing_ratio);
        list.push(format!("resolution.kernel=\"{}\"", self.kernel.name()));
        list
    }
}

/// What one run measured.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub run: CubeRun,
    /// Why the run stopped early, if it did.
    pub failure: Option<String>,
    pub steady_time: Option<Real>,
    pub time: Real,
    pub steps: u64,
    pub wall_seconds: Real,
    pub particles: usize,
    pub wall_ghosts: usize,
    /// Hot- and cold-wall Nusselt numbers, mean over the steady window.
    pub nusselt_hot: Real,
    pub nusselt_cold: Real,
    /// Largest speed / c0 at the end.
    pub mach: Real,
    /// The mid-plane y = L/2 (the two particle layers beside it), for pictures:
    /// (x, z), temperature, and the velocity in the plane (u, w).
    pub plane_positions: Vec<(Real, Real)>,
    pub plane_temperature: Vec<Real>,
    pub plane_velocity: Vec<(Real, Real)>,
    /// Every fluid particle's position (x, y, z) and temperature, for the 3D view.
    pub positions: Vec<[Real; 3]>,
    pub temperature: Vec<Real>,
    pub diagnostics: Vec<Diagnostics>,
}

/// Runs one cube and measures it; `extra` overrides apply after the run's own, and
/// `observers` watch the run (progress).
pub fn run(
    folder: &CaseFolder,
    run: CubeRun,
    extra: &[String],
    observers: &mut [&mut dyn Observer<3>],
) -> Result<Outcome> {
    let (sim, failure, wall_seconds) = run_case::<3>(folder, run.overrides(), extra, observers)?;
    let mean = |face: &str| window_mean(&sim.diagnostics, sim.time, face);
    let (p, scene) = (sim.particles(), sim.scene());
    let mid = 0.5 * (scene.domain_min.y + scene.domain_max.y);
    let plane: Vec<usize> =
        (0..scene.material_count).filter(|&i| (p.position[i].y - mid).abs() < scene.spacing).collect();
    let (particles, wall_ghosts) = sim.counts();
    Ok(Outcome {
        run,
        failure,
        steady_time: sim.steady_time,
        time: sim.time,
        steps: sim.step_count,
        wall_seconds,
        particles,
        wall_ghosts,
        nusselt_hot: mean("x_min"),
        nusselt_cold: -mean("x_max"),
        mach: sim.max_speed() / run.cavity.sound_speed(),
        plane_positions: plane.iter().map(|&i| (p.position[i].x, p.position[i].z)).collect(),
        plane_temperature: plane.iter().map(|&i| p.temperature[i]).collect(),
        plane_velocity: plane.iter().map(|&i| (p.velocity[i].x, p.velocity[i].z)).collect(),
        positions: (0..scene.material_count).map(|i| [p.position[i].x, p.position[i].y, p.position[i].z]).collect(),
        temperature: p.temperature[..scene.material_count].to_vec(),
        diagnostics: sim.diagnostics.clone(),
    })
}

/// The hot wall's Nu against Tric et al. and the walls' disagreement
/// |Nu_hot − Nu_cold| / Nu_hot, as fractions (also for runs read back from a report).
pub fn errors(nusselt_hot: Real, nusselt_cold: Real, r: &Reference) -> (Real, Real) {
    (nusselt_hot / r.tric - 1.0, (nusselt_hot - nusselt_cold).abs() / nusselt_hot)
}

impl Outcome {
    /// The hot wall's Nu against Tric et al., and the walls' disagreement
    /// |Nu_hot − Nu_cold| / Nu_hot, as fractions.
    pub fn errors(&self, r: &Reference) -> (Real, Real) {
        errors(self.nusselt_hot, self.nusselt_cold, r)
    }

    /// This run judged by the case folder's `checks`: steady state (`steady`, or at
    /// the CI resolution, where the particle noise in Nu exceeds the steady test's
    /// 0.1 %, completion: `completes`), then, if it completed, the hot wall's Nu against
    /// Tric et al. and the walls' balance (`nusselt`, `balance`; at the CI resolution
    /// `nusselt_coarse`, `balance_coarse`).
    pub fn checks(&self, r: &Reference, checks: &Checks, coarse: bool) -> Result<Vec<Check>> {
        let name = self.run.name();
        let fill = [("name", name.as_str())];
        let state = settled_state(&self.failure, self.steady_time, self.time);
        let (settled, nusselt_id, balance_id) = if coarse {
            (self.failure.is_none(), "nusselt_coarse", "balance_coarse")
        } else {
            (self.failure.is_none() && self.steady_time.is_some(), "nusselt", "balance")
        };
        let mut list = vec![checks.judge_flag(if coarse { "completes" } else { "steady" }, &fill, settled, state)?];
        if self.failure.is_some() {
            return Ok(list);
        }
        let (error, balance) = self.errors(r);
        list.push(checks.judge_in(
            nusselt_id,
            &fill,
            error.abs(),
            format!("{:.4} vs {} ({:+.2} %; Fusegi {})", self.nusselt_hot, r.tric, 100.0 * error, r.fusegi),
        )?);
        list.push(checks.judge_in(
            balance_id,
            &fill,
            balance,
            format!("hot {:.4}, cold {:.4} ({:.2} %)", self.nusselt_hot, self.nusselt_cold, 100.0 * balance),
        )?);
        Ok(list)
    }
}
