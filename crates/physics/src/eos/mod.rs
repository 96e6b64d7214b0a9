//! Equations of state p(ρ, T) for weakly compressible SPH, one module each:
//!
//! - [`linear`]: Morris (2000), paper eq. 8: p = c0² (ρ − ρ0) + p_b;
//! - [`tait`]: Monaghan (1994), paper eq. 9: p = B ((ρ/ρ0)^γ − 1) + p_b, B = ρ0 c0²/γ;
//! - [`temperature`]: Peacock & Holmes, paper eq. 10: p = c0² T (ρ/ρ0)^γ, T in °C,
//!   with the kernel-smoothed temperature it reads ([`smoothed_temperature`]).
//!
//! Linear and Tait take an optional [`ThermalExpansion`]: their reference density
//! becomes ρ_ref(T) = ρ0 (1 − β (T − T0)), so that at equal pressure hot fluid is
//! lighter by ρ0 β ΔT and gravity acting on the true particle mass makes buoyancy
//! through the pressure alone (the EOS-driven model of cases/README.md, "Cavity").
//!
//! Each reports its sound speed c² = ∂p/∂ρ and inverts p → ρ (for wall ghosts,
//! Adami et al. 2012). Temperature is an argument of every method so that
//! temperature-dependent forms (paper eq. 10) fit the same interface.

pub mod linear;
pub mod smoothed_temperature;
pub mod tait;
pub mod temperature;

use sph_core::Real;

pub use linear::Linear;
pub use smoothed_temperature::TemperatureSmoothing;
pub use sph_core::ThermalExpansion;
pub use tait::Tait;
pub use temperature::TemperatureEos;

/// The equation of state of one material, resolved from the case by setup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EquationOfState {
    /// Paper eq. 8 with a thermally expanding reference.
    Linear(Linear),
    /// Paper eq. 9, likewise.
    Tait(Tait),
    /// Paper eq. 10.
    Temperature(TemperatureEos),
}

impl EquationOfState {
    /// One line for people: the law, its paper equation and its constants with units.
    pub fn describe(&self) -> String {
        let expansion = |e: &sph_core::ThermalExpansion| {
            if e.coefficient == 0.0 {
                String::new()
            } else {
                format!(", thermal expansion β = {:e} 1/°C about {} °C", e.coefficient, e.reference_temperature)
            }
        };
        match self {
            EquationOfState::Linear(l) => format!(
                "linear (eq. 8): c0 = {} m/s, ρ0 = {} kg/m^D, background pressure {} Pa{}",
                l.sound_speed,
                l.reference_density,
                l.background_pressure,
                expansion(&l.expansion)
            ),
            EquationOfState::Tait(t) => format!(
                "Tait (eq. 9): c0 = {} m/s, γ = {}, ρ0 = {} kg/m^D, background pressure {} Pa{}",
                t.sound_speed,
                t.gamma,
                t.reference_density,
                t.background_pressure,
                expansion(&t.expansion)
            ),
            EquationOfState::Temperature(t) => format!(
                "temperature (eq. 10): p = {} T (ρ/ρ0)^{} Pa/°C, ρ0 = {} kg/m^D",
                t.coefficient, t.gamma, t.reference_density
            ),
        }
    }

    /// Pressure, Pa (2D: the same per unit depth), at density ρ (kg/m^D) and temperature T (°C).
    #[inline]
    pub fn pressure(&self, density: Real, temperature: Real) -> Real {
        match self {
            EquationOfState::Linear(e) => e.pressure(density, temperature),
            EquationOfState::Tait(e) => e.pressure(density, temperature),
            EquationOfState::Temperature(e) => e.pressure(density, temperature),
        }
    }

    /// c² = ∂p/∂ρ at (ρ, T), m²/s².
    #[inline]
    pub fn sound_speed_squared(&self, density: Real, temperature: Real) -> Real {
        match self {
            EquationOfState::Linear(e) => e.sound_speed_squared(),
            EquationOfState::Tait(e) => e.sound_speed_squared(density, temperature),
            EquationOfState::Temperature(e) => e.sound_speed_squared(density, temperature),
        }
    }

    /// The density at which the pressure is `pressure` (inverse of [`Self::pressure`]),
    /// clamped to a tiny positive density where the pressure has none (never NaN).
    #[inline]
    pub fn density(&self, pressure: Real, temperature: Real) -> Real {
        match self {
            EquationOfState::Linear(e) => e.density(pressure, temperature),
            EquationOfState::Tait(e) => e.density(pressure, temperature),
            EquationOfState::Temperature(e) => e.density(pressure, temperature),
        }
    }

    /// ρ0, kg/m^D.
    pub fn reference_density(&self) -> Real {
        match self {
            EquationOfState::Linear(e) => e.reference_density,
            EquationOfState::Tait(e) => e.reference_density,
            EquationOfState::Temperature(e) => e.reference_density,
        }
    }

    /// The reference sound speed c0 of the linear and Tait forms, m/s (`None` for eq. 10,
    /// whose c0² is a coefficient in Pa/°C).
    pub fn reference_sound_speed(&self) -> Option<Real> {
        match self {
            EquationOfState::Linear(e) => Some(e.sound_speed),
            EquationOfState::Tait(e) => Some(e.sound_speed),
            EquationOfState::Temperature(_) => None,
        }
    }

    /// Whether the pressure is a power law in ρ that vanishes with it (eq. 10): wall
    /// pressures are then extrapolated multiplicatively ([`crate::walls::pressure`]).
    pub fn is_gas_like(&self) -> bool {
        matches!(self, EquationOfState::Temperature(_))
    }

    /// Elastic (compression) energy per unit mass, e(ρ) = ∫_{ρ0}^{ρ} p/ρ'² dρ' at the
    /// temperature T, J/kg, the background pressure's share p_b (1/ρ0 − 1/ρ) included.
    /// With summation density, Σ m e(ρ) + kinetic energy is what the pressure force
    /// conserves (at fixed T: eq. 10 couples no heat to compression, so with
    /// conduction on it is not a conserved energy).
    pub fn elastic_energy(&self, density: Real, temperature: Real) -> Real {
        match self {
            EquationOfState::Linear(e) => e.elastic_energy(density, temperature),
            EquationOfState::Tait(e) => e.elastic_energy(density, temperature),
            EquationOfState::Temperature(e) => e.elastic_energy(density, temperature),
        }
    }
}

/// x^γ, with integer γ (the paper's 1 … 8) by repeated multiplication: powf costs
/// about ten times as much and this runs once per particle per step.
#[inline]
fn power(x: Real, gamma: Real) -> Real {
    if gamma == gamma.trunc() && (0.0..=16.0).contains(&gamma) { x.powi(gamma as i32) } else { x.powf(gamma) }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXPANDING: ThermalExpansion = ThermalExpansion { coefficient: 2e-3, reference_temperature: 30.0 };
    const NONE: ThermalExpansion = ThermalExpansion { coefficient: 0.0, reference_temperature: 0.0 };

    fn forms() -> [EquationOfState; 7] {
        [
            EquationOfState::Temperature(TemperatureEos { coefficient: 0.01, reference_density: 1000.0, gamma: 1.0 }),
            EquationOfState::Temperature(TemperatureEos { coefficient: 0.5, reference_density: 1000.0, gamma: 7.0 }),
            EquationOfState::Linear(Linear {
                sound_speed: 10.0,
                reference_density: 1000.0,
                background_pressure: 0.0,
                expansion: NONE,
            }),
            EquationOfState::Linear(Linear {
                sound_speed: 10.0,
                reference_density: 1000.0,
                background_pressure: 30.0,
                expansion: EXPANDING,
            }),
            EquationOfState::Tait(Tait {
                sound_speed: 20.0,
                reference_density: 1000.0,
                gamma: 7.0,
                background_pressure: 0.0,
                expansion: NONE,
            }),
            EquationOfState::Tait(Tait {
                sound_speed: 5.0,
                reference_density: 998.0,
                gamma: 1.5,
                background_pressure: 250.0,
                expansion: NONE,
            }),
            EquationOfState::Tait(Tait {
                sound_speed: 5.0,
                reference_density: 998.0,
                gamma: 7.0,
                background_pressure: 0.0,
                expansion: EXPANDING,
            }),
        ]
    }

    #[test]
    fn inverse_recovers_density_and_reference_state_is_background_pressure() {
        for eos in forms() {
            let rho0 = eos.reference_density();
            let pb = eos.pressure(rho0, 20.0);
            assert!(pb.is_finite());
            assert!((eos.density(pb, 20.0) - rho0).abs() < 1e-9 * rho0);
            for rel in [0.9, 0.97, 1.0, 1.01, 1.2] {
                let rho = rho0 * rel;
                let p = eos.pressure(rho, 20.0);
                assert!((eos.density(p, 20.0) - rho).abs() < 1e-9 * rho, "{eos:?} at {rel}");
            }
        }
        assert_eq!(forms()[5].pressure(998.0, 0.0), 250.0);
    }

    /// With thermal expansion the density at a given pressure is ρ_ref(T): hot
    /// fluid lighter by exactly ρ0 β ΔT (linear form), T0 the unexpanded state.
    #[test]
    fn thermal_expansion_shifts_the_reference_density() {
        let linear = forms()[3];
        let pb = 30.0;
        assert!((linear.density(pb, 30.0) - 1000.0).abs() < 1e-12);
        let (hot, cold) = (linear.density(pb + 5.0, 40.0), linear.density(pb + 5.0, 20.0));
        assert!((cold - hot - 1000.0 * 2e-3 * 20.0).abs() < 1e-9, "{cold} − {hot}");
        let tait = forms()[6];
        let r = 998.0 * (1.0 - 2e-3 * 10.0);
        assert!(tait.pressure(r, 40.0).abs() < 1e-9);
        assert!(tait.density(0.0, 40.0) < tait.density(0.0, 20.0));
    }

    #[test]
    fn sound_speed_is_the_pressure_derivative() {
        for eos in forms() {
            let rho0 = eos.reference_density();
            for rel in [0.95, 1.0, 1.05] {
                let rho = rho0 * rel;
                let d = 1e-4 * rho;
                let fd = (eos.pressure(rho + d, 60.0) - eos.pressure(rho - d, 60.0)) / (2.0 * d);
                assert!((fd - eos.sound_speed_squared(rho, 60.0)).abs() < 1e-6 * fd, "{eos:?}");
            }
        }
    }

    #[test]
    fn elastic_energy_derivative_is_p_over_rho_squared() {
        for eos in forms() {
            let rho0 = eos.reference_density();
            assert!(eos.elastic_energy(rho0, 40.0).abs() < 1e-12);
            let rho = 1.03 * rho0;
            let d = 1e-5 * rho;
            let fd = (eos.elastic_energy(rho + d, 40.0) - eos.elastic_energy(rho - d, 40.0)) / (2.0 * d);
            let expected = eos.pressure(rho, 40.0) / (rho * rho);
            assert!((fd - expected).abs() < 1e-6 * expected.abs(), "{eos:?}: {fd} vs {expected}");
        }
    }

    /// Eq. 10 against hand values: p = c0² T at ρ0, doubling ρ multiplies p by 2^γ,
    /// and c² = γ p/ρ.
    #[test]
    fn paper_eq10_values() {
        let eos =
            EquationOfState::Temperature(TemperatureEos { coefficient: 0.01, reference_density: 1000.0, gamma: 3.0 });
        assert!((eos.pressure(1000.0, 60.0) - 0.6).abs() < 1e-15);
        assert!((eos.pressure(2000.0, 60.0) - 4.8).abs() < 1e-14);
        assert!((eos.sound_speed_squared(2000.0, 60.0) - 3.0 * 4.8 / 2000.0).abs() < 1e-15);
        // Hotter at the same pressure means lighter: the buoyancy eq. 10 relies on.
        assert!(eos.density(0.6, 80.0) < eos.density(0.6, 40.0));
        assert!(eos.density(0.6, -5.0).is_finite());
        assert_eq!(power(1.1, 8.0), 1.1f64.powi(8));
    }

    /// `sph-cli check` names the law, its equation and its constants with units.
    #[test]
    fn descriptions_name_the_law_its_equation_and_units() {
        let tait = EquationOfState::Tait(Tait {
            sound_speed: 10.0,
            reference_density: 1000.0,
            gamma: 7.0,
            background_pressure: 0.0,
            expansion: sph_core::ThermalExpansion { coefficient: 2e-4, reference_temperature: 20.0 },
        });
        let text = tait.describe();
        for part in ["Tait (eq. 9)", "c0 = 10 m/s", "γ = 7", "ρ0 = 1000 kg/m^D", "β = 2e-4 1/°C about 20 °C"] {
            assert!(text.contains(part), "{text} lacks {part}");
        }
        let eq10 =
            EquationOfState::Temperature(TemperatureEos { coefficient: 0.01, reference_density: 1.0, gamma: 1.0 });
        assert!(eq10.describe().starts_with("temperature (eq. 10)"), "{}", eq10.describe());
    }
}
