//! Scalar diagnostics recorded every output interval (`time.output_interval`):
//! what the Table 1 verdicts, the reports and the diagnostics stream read.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use sph_core::Real;
use sph_setup::SteadyTest;

use crate::{Limiter, Simulation};

/// One record of a run's scalar state.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Diagnostics {
    /// s.
    pub time: Real,
    /// The step that led here, s, and what limited it.
    pub dt: Real,
    pub limiter: Limiter,
    /// Σ m c T over material particles, J (2D: J/m).
    pub thermal_energy: Real,
    /// Heat into the material through the walls since t = 0, J (2D: J/m).
    pub wall_heat: Real,
    /// Fluid scenes only (null for conduction): Σ ½ m v², J (2D: J/m).
    pub kinetic_energy: Option<Real>,
    /// Largest particle speed, m/s.
    pub max_speed: Option<Real>,
    /// Smallest and largest (ρ − ρ0)/ρ0 over fluid particles (fractions, not %).
    pub density_deviation_min: Option<Real>,
    pub density_deviation_max: Option<Real>,
    /// Closest pair distance / lattice spacing dx.
    pub min_spacing_ratio: Option<Real>,
    /// How far the deepest particle lies beyond a wall face, in units of dx (0: none).
    pub wall_penetration_ratio: Option<Real>,
    /// Nusselt number of each fixed-temperature face, by face name, heat into the
    /// fluid positive: Nu = Q L / (A κ ΔT) with Q the conduction heat through the face
    /// (W, 2D: W/m), A its area (2D: length), L the domain's extent across it, κ the
    /// initial material's conductivity and ΔT the spread of the fixed wall temperatures.
    pub nusselt: BTreeMap<String, Real>,
}

/// Whether the run has stopped drifting: over the last `window` s the mean of every
/// Nusselt number differs from its mean over the window before by less than
/// `tolerance` of itself (each window holding at least three records, the run at least
/// two windows old). Means, not the spread, so that particle noise of a few tenths of
/// a per cent about a settled value (the de Vahl Davis cavity's Nu) does not count as
/// unsteady while a drift does. Scenes without a fixed-temperature face use the
/// kinetic energy instead. With one, the kinetic energy counts only under its own
/// `kinetic_energy_tolerance`: weakly compressible flow carries acoustic noise of a
/// few per cent in it, but a flow whose wall heat rates have settled can still be
/// spinning up, or sloshing for good (the de Vahl Davis cavity at Ra = 1e5).
pub fn is_steady(records: &[Diagnostics], test: &SteadyTest) -> bool {
    let (tolerance, window) = (test.tolerance, test.window);
    let Some(last) = records.last() else { return false };
    if last.time < 2.0 * window * (1.0 - 1e-9) {
        return false;
    }
    let split = last.time - window * (1.0 + 1e-9);
    let earliest = last.time - 2.0 * window * (1.0 + 1e-9);
    let recent: Vec<&Diagnostics> = records.iter().filter(|r| r.time >= split).collect();
    let before: Vec<&Diagnostics> = records.iter().filter(|r| r.time >= earliest && r.time < split).collect();
    if recent.len() < 3 || before.len() < 3 {
        return false;
    }
    let mean = |values: &[Option<Real>]| -> Option<Real> {
        values.iter().copied().sum::<Option<Real>>().map(|s| s / values.len() as Real)
    };
    let settled = |value: &dyn Fn(&Diagnostics) -> Option<Real>, tolerance: Real| {
        let now = mean(&recent.iter().map(|r| value(r)).collect::<Vec<_>>());
        let then = mean(&before.iter().map(|r| value(r)).collect::<Vec<_>>());
        matches!((now, then), (Some(now), Some(then)) if (now - then).abs() < tolerance * now.abs())
    };
    if last.nusselt.is_empty() {
        return settled(&|r| r.kinetic_energy, tolerance);
    }
    last.nusselt.keys().all(|face| settled(&|r| r.nusselt.get(face).copied(), tolerance))
        && test.kinetic_energy_tolerance.is_none_or(|tol| settled(&|r| r.kinetic_energy, tol))
}

impl<const D: usize> Simulation<D> {
    /// The diagnostics of the current state.
    pub fn diagnostics(&self) -> Diagnostics {
        let scene = &self.scene;
        let mut record = Diagnostics {
            time: self.time,
            dt: self.last_step.0,
            limiter: self.last_step.1,
            thermal_energy: self.thermal_energy(),
            wall_heat: self.wall_heat,
            kinetic_energy: None,
            max_speed: None,
            density_deviation_min: None,
            density_deviation_max: None,
            min_spacing_ratio: None,
            wall_penetration_ratio: None,
            nusselt: BTreeMap::new(),
        };
        let Some(fluid) = self.fluid() else {
            if let Some(operator) = self.static_wall_operator() {
                let rates = crate::face_heat_rates(
                    operator,
                    &scene.particles.temperature,
                    scene.material_count,
                    &scene.ghost_heat_face,
                );
                record.nusselt = self.nusselt_numbers(&rates);
            }
            return record;
        };
        let p = &scene.particles;
        let (mut low, mut high) = (Real::INFINITY, Real::NEG_INFINITY);
        for i in 0..scene.material_count {
            let rho0 = scene.materials[p.material[i] as usize].density;
            let deviation = fluid.density[i] / rho0 - 1.0;
            low = low.min(deviation);
            high = high.max(deviation);
        }
        record.kinetic_energy = Some(fluid.kinetic_energy(scene));
        record.max_speed = Some(fluid.max_speed(scene));
        record.density_deviation_min = Some(low);
        record.density_deviation_max = Some(high);
        record.min_spacing_ratio = Some(fluid.nearest.0 / scene.spacing);
        record.wall_penetration_ratio = Some(fluid.wall_penetration(scene) / scene.spacing);
        record.nusselt = self.nusselt_numbers(&fluid.face_heat_rate);
        record
    }

    /// Nusselt numbers of the fixed-temperature faces from their heat rates (see [`Diagnostics::nusselt`]).
    fn nusselt_numbers(&self, face_heat_rate: &[Real; 6]) -> BTreeMap<String, Real> {
        let scene = &self.scene;
        let faces: Vec<(usize, Real)> = (0..2 * D).filter_map(|f| scene.face_temperature[f].map(|t| (f, t))).collect();
        let hottest = faces.iter().map(|f| f.1).fold(Real::NEG_INFINITY, Real::max);
        let coldest = faces.iter().map(|f| f.1).fold(Real::INFINITY, Real::min);
        let spread = hottest - coldest;
        let kappa = scene.materials.first().map_or(0.0, |m| m.thermal_conductivity);
        if !(spread > 0.0 && kappa > 0.0) {
            return BTreeMap::new();
        }
        let extent = |a: usize| scene.domain_max[a] - scene.domain_min[a];
        faces
            .into_iter()
            .map(|(f, _)| {
                let axis = f / 2;
                let area: Real = (0..D).filter(|&a| a != axis).map(extent).product();
                let nu = face_heat_rate[f] * extent(axis) / (area * kappa * spread);
                (sph_setup::FACE_NAMES[f].to_string(), nu)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(time: Real, nusselt: Real, kinetic: Real) -> Diagnostics {
        Diagnostics {
            time,
            dt: 0.0,
            limiter: Limiter::Cfl,
            thermal_energy: 0.0,
            wall_heat: 0.0,
            kinetic_energy: Some(kinetic),
            max_speed: None,
            density_deviation_min: None,
            density_deviation_max: None,
            min_spacing_ratio: None,
            wall_penetration_ratio: None,
            nusselt: [("x_min".to_string(), nusselt)].into_iter().collect(),
        }
    }

    /// Steady means every Nusselt number stopped drifting between two windows; noise
    /// about a settled value does not count, nor does noise in the kinetic energy when
    /// there is a Nusselt number to watch.
    #[test]
    fn steady_state_is_judged_on_the_drift_of_the_nusselt_numbers() {
        let test = |tolerance: Real| SteadyTest { tolerance, window: 0.05, kinetic_energy_tolerance: None };
        let noise = |k: usize| 0.004 * if k.is_multiple_of(2) { 1.0 } else { -1.0 };
        let approach: Vec<Diagnostics> = (0..=40)
            .map(|k| {
                let t = k as Real * 0.01;
                record(t, 2.0 - (-t * 20.0).exp() + noise(k), 1.0 + 0.05 * (k % 2) as Real)
            })
            .collect();
        // Window means: at t = 0.2 they still move by 2 %, at t = 0.4 by 0.002 %,
        // while each window spreads by 0.4 % (±0.2 % noise).
        assert!(!is_steady(&approach[..=20], &test(1e-3)));
        assert!(is_steady(&approach, &test(1e-3)));
        // Younger than two windows: never steady.
        assert!(!is_steady(&approach[..=9], &test(1.0)));
        // A steady drift of 0.5 % per window is not steady, however smooth.
        let drift: Vec<Diagnostics> =
            (0..=40).map(|k| record(k as Real * 0.01, 2.0 + 0.002 * k as Real, 1.0)).collect();
        assert!(!is_steady(&drift, &test(1e-3)));
        // Without a Nusselt number the kinetic energy decides.
        let mut quiet = approach.clone();
        quiet.iter_mut().for_each(|r| r.nusselt.clear());
        assert!(!is_steady(&quiet, &test(1e-3)));
        quiet.iter_mut().for_each(|r| r.kinetic_energy = Some(3.0));
        assert!(is_steady(&quiet, &test(1e-3)));
        // Settled wall heat with a flow still sloshing by ±20 % (the kinetic energy of
        // `approach` alternates 1 and 1.05, window means 0.3 % apart; here a slow swing):
        // steady on Nu alone, not once the kinetic energy is tested too.
        let mut sloshing = approach.clone();
        sloshing.iter_mut().for_each(|r| r.kinetic_energy = Some(1.0 + 0.2 * (r.time * 30.0).sin()));
        assert!(is_steady(&sloshing, &test(1e-3)));
        let with_kinetic = SteadyTest { kinetic_energy_tolerance: Some(0.01), ..test(1e-3) };
        assert!(!is_steady(&sloshing, &with_kinetic));
        // The noise of `approach` itself passes a 1 % kinetic-energy test.
        assert!(is_steady(&approach, &with_kinetic));
    }
}
