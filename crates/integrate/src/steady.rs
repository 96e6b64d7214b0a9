//! The steady-state stop (`time.steady_*`): an observer of the run loop that ends a run
//! once its diagnostics records stop drifting. [`Simulation::run`] attaches it whenever
//! the scene has a steady test.

use sph_core::Real;
use sph_setup::SteadyTest;

use crate::run::{Control, Observer, ObserverError, Stop};
use crate::{Diagnostics, Simulation};

/// Watches the records of a run for the scene's steady test.
pub struct SteadyState {
    test: SteadyTest,
}

impl SteadyState {
    pub fn new(test: SteadyTest) -> Self {
        SteadyState { test }
    }
}

impl<const D: usize> Observer<D> for SteadyState {
    fn step(&mut self, sim: &Simulation<D>, record: Option<&Diagnostics>) -> Result<Control, ObserverError> {
        let steady = record.is_some() && sim.steady_time.is_none() && is_steady(&sim.diagnostics, &self.test);
        Ok(if steady { Control::Stop(Stop::Steady) } else { Control::Continue })
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Diagnostics, Limiter};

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
            probes: Vec::new(),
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
