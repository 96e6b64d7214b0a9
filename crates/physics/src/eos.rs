//! Equations of state p(ρ, T) for weakly compressible SPH.
//!
//! - [`EquationOfState::Linear`]: Morris (2000), paper eq. 8: p = c0² (ρ − ρ0) + p_b;
//! - [`EquationOfState::Tait`]: Monaghan (1994), paper eq. 9: p = B ((ρ/ρ0)^γ − 1) + p_b,
//!   B = ρ0 c0²/γ;
//! - [`EquationOfState::Temperature`]: Peacock & Holmes, paper eq. 10:
//!   p = c0² T (ρ/ρ0)^γ with T in °C, as the paper has it (so p → 0 as T → 0 °C;
//!   the case validation refuses temperatures at or below 0 °C). Here c0² is a
//!   coefficient in Pa/°C "without direct physical significance" (paper, §3).
//!
//! Linear and Tait take an optional [`ThermalExpansion`]: their reference density
//! becomes ρ_ref(T) = ρ0 (1 − β (T − T0)), so that at equal pressure hot fluid is
//! lighter by ρ0 β ΔT and gravity acting on the true particle mass makes buoyancy
//! through the pressure alone (the EOS-driven model of cases/README.md, "Cavity").
//!
//! Each reports its sound speed c² = ∂p/∂ρ and inverts p → ρ (for wall ghosts,
//! Adami et al. 2012). Temperature is an argument of every method so that
//! temperature-dependent forms (paper eq. 10) fit the same interface.

use sph_core::Real;

pub use sph_core::ThermalExpansion;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EquationOfState {
    /// p = c0² (ρ − ρ_ref(T)) + p_b (eq. 8 with a thermally expanding reference).
    Linear { sound_speed: Real, reference_density: Real, background_pressure: Real, expansion: ThermalExpansion },
    /// p = ρ0 c0²/γ ((ρ/ρ_ref(T))^γ − 1) + p_b (eq. 9, likewise).
    Tait {
        sound_speed: Real,
        reference_density: Real,
        gamma: Real,
        background_pressure: Real,
        expansion: ThermalExpansion,
    },
    /// p = c0² T (ρ/ρ0)^γ, T in °C (paper eq. 10); `coefficient` is c0², Pa/°C.
    Temperature { coefficient: Real, reference_density: Real, gamma: Real },
}

/// Temperatures at or below this (°C) are treated as this in eq. 10, so a
/// mirrored ghost that dips below 0 °C cannot produce a negative or infinite density.
const SMALLEST_EQ10_TEMPERATURE: Real = 1e-6;

impl EquationOfState {
    /// Pressure, Pa (2D: the same per unit depth), at density ρ (kg/m^D) and temperature T (°C).
    #[inline]
    pub fn pressure(&self, density: Real, temperature: Real) -> Real {
        match *self {
            EquationOfState::Linear { sound_speed, reference_density, background_pressure, expansion } => {
                let r = expansion.reference_density(reference_density, temperature);
                sound_speed * sound_speed * (density - r) + background_pressure
            }
            EquationOfState::Tait { sound_speed, reference_density, gamma, background_pressure, expansion } => {
                let b = reference_density * sound_speed * sound_speed / gamma;
                let r = expansion.reference_density(reference_density, temperature);
                b * (power(density / r, gamma) - 1.0) + background_pressure
            }
            EquationOfState::Temperature { coefficient, reference_density, gamma } => {
                coefficient * temperature * power(density / reference_density, gamma)
            }
        }
    }

    /// c² = ∂p/∂ρ at (ρ, T), m²/s²; for eq. 10, c² = γ c0² T ρ^(γ−1)/ρ0^γ; for Tait,
    /// c0² ρ0 ρ^(γ−1)/ρ_ref^γ.
    #[inline]
    pub fn sound_speed_squared(&self, density: Real, temperature: Real) -> Real {
        match *self {
            EquationOfState::Linear { sound_speed, .. } => sound_speed * sound_speed,
            EquationOfState::Tait { sound_speed, reference_density, gamma, expansion, .. } => {
                let r = expansion.reference_density(reference_density, temperature);
                sound_speed * sound_speed * power(density / r, gamma - 1.0) * reference_density / r
            }
            EquationOfState::Temperature { coefficient, reference_density, gamma } => {
                gamma * coefficient * temperature * power(density / reference_density, gamma - 1.0) / reference_density
            }
        }
    }

    /// The density at which the pressure is `pressure` (inverse of [`Self::pressure`]).
    /// Tait pressures below −B + p_b have no density; the result is then clamped to a
    /// tiny positive density rather than NaN.
    /// Eq. 10 inverts to ρ0 (p/(c0² T))^(1/γ), with the same clamp for p ≤ 0.
    #[inline]
    pub fn density(&self, pressure: Real, temperature: Real) -> Real {
        match *self {
            EquationOfState::Linear { sound_speed, reference_density, background_pressure, expansion } => {
                expansion.reference_density(reference_density, temperature)
                    + (pressure - background_pressure) / (sound_speed * sound_speed)
            }
            EquationOfState::Tait { sound_speed, reference_density, gamma, background_pressure, expansion } => {
                let b = reference_density * sound_speed * sound_speed / gamma;
                let ratio = ((pressure - background_pressure) / b + 1.0).max(1e-12);
                expansion.reference_density(reference_density, temperature) * ratio.powf(1.0 / gamma)
            }
            EquationOfState::Temperature { coefficient, reference_density, gamma } => {
                let t = temperature.max(SMALLEST_EQ10_TEMPERATURE);
                let ratio = (pressure / (coefficient * t)).max(1e-12);
                reference_density * power(ratio, 1.0 / gamma)
            }
        }
    }

    pub fn reference_density(&self) -> Real {
        match *self {
            EquationOfState::Linear { reference_density, .. }
            | EquationOfState::Tait { reference_density, .. }
            | EquationOfState::Temperature { reference_density, .. } => reference_density,
        }
    }

    /// Elastic (compression) energy per unit mass, e(ρ) = ∫_{ρ0}^{ρ} p/ρ'² dρ' at the
    /// temperature T, J/kg, the background pressure's share p_b (1/ρ0 − 1/ρ) included.
    /// With summation density, Σ m e(ρ) + kinetic energy is what the pressure force
    /// conserves (at fixed T: eq. 10 couples no heat to compression, so with
    /// conduction on it is not a conserved energy).
    pub fn elastic_energy(&self, density: Real, temperature: Real) -> Real {
        match *self {
            EquationOfState::Linear { sound_speed, reference_density: r0, background_pressure, expansion } => {
                // ∫ c0² (ρ − ρ_r)/ρ² dρ = c0² [ln ρ + ρ_r/ρ] from ρ0 to ρ.
                let r = expansion.reference_density(r0, temperature);
                sound_speed * sound_speed * ((density / r0).ln() + r / density - r / r0)
                    + background_pressure * (1.0 / r0 - 1.0 / density)
            }
            EquationOfState::Tait { sound_speed, reference_density: r0, gamma, background_pressure, expansion } => {
                let b = r0 * sound_speed * sound_speed / gamma;
                let r = expansion.reference_density(r0, temperature);
                // ∫ B((ρ/ρ_r)^γ − 1)/ρ² dρ = B [ρ^(γ−1)/((γ−1) ρ_r^γ) + 1/ρ] from ρ0 to ρ.
                let f = |rho: Real| (rho / r).powf(gamma) / ((gamma - 1.0) * rho) + 1.0 / rho;
                b * (f(density) - f(r0)) + background_pressure * (1.0 / r0 - 1.0 / density)
            }
            EquationOfState::Temperature { coefficient, reference_density: r0, gamma } => {
                let a = coefficient * temperature / r0;
                if gamma == 1.0 {
                    a * (density / r0).ln()
                } else {
                    a * ((density / r0).powf(gamma - 1.0) - 1.0) / (gamma - 1.0)
                }
            }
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
            EquationOfState::Temperature { coefficient: 0.01, reference_density: 1000.0, gamma: 1.0 },
            EquationOfState::Temperature { coefficient: 0.5, reference_density: 1000.0, gamma: 7.0 },
            EquationOfState::Linear {
                sound_speed: 10.0,
                reference_density: 1000.0,
                background_pressure: 0.0,
                expansion: NONE,
            },
            EquationOfState::Linear {
                sound_speed: 10.0,
                reference_density: 1000.0,
                background_pressure: 30.0,
                expansion: EXPANDING,
            },
            EquationOfState::Tait {
                sound_speed: 20.0,
                reference_density: 1000.0,
                gamma: 7.0,
                background_pressure: 0.0,
                expansion: NONE,
            },
            EquationOfState::Tait {
                sound_speed: 5.0,
                reference_density: 998.0,
                gamma: 1.5,
                background_pressure: 250.0,
                expansion: NONE,
            },
            EquationOfState::Tait {
                sound_speed: 5.0,
                reference_density: 998.0,
                gamma: 7.0,
                background_pressure: 0.0,
                expansion: EXPANDING,
            },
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
        let eos = EquationOfState::Temperature { coefficient: 0.01, reference_density: 1000.0, gamma: 3.0 };
        assert!((eos.pressure(1000.0, 60.0) - 0.6).abs() < 1e-15);
        assert!((eos.pressure(2000.0, 60.0) - 4.8).abs() < 1e-14);
        assert!((eos.sound_speed_squared(2000.0, 60.0) - 3.0 * 4.8 / 2000.0).abs() < 1e-15);
        // Hotter at the same pressure means lighter: the buoyancy eq. 10 relies on.
        assert!(eos.density(0.6, 80.0) < eos.density(0.6, 40.0));
        assert!(eos.density(0.6, -5.0).is_finite());
        assert_eq!(power(1.1, 8.0), 1.1f64.powi(8));
    }
}
