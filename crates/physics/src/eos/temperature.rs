//! The temperature equation of state of Peacock & Holmes (paper eq. 10):
//! p = c0² T (ρ/ρ0)^γ with T in °C, as the paper has it (so p → 0 as T → 0 °C; the
//! case validation refuses temperatures at or below 0 °C). Here c0² is a coefficient in
//! Pa/°C "without direct physical significance" (paper, §3). It reads the kernel-
//! smoothed temperature ([`super::smoothed_temperature`]).

use sph_core::Real;

use super::power;

/// Temperatures at or below this (°C) are treated as this when inverting eq. 10, so a
/// mirrored ghost that dips below 0 °C cannot produce a negative or infinite density.
const SMALLEST_TEMPERATURE: Real = 1e-6;

/// p = c0² T (ρ/ρ0)^γ, T in °C; `coefficient` is c0², Pa/°C.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TemperatureEos {
    pub coefficient: Real,
    /// ρ0, kg/m^D.
    pub reference_density: Real,
    pub gamma: Real,
}

impl TemperatureEos {
    #[inline]
    pub fn pressure(&self, density: Real, temperature: Real) -> Real {
        self.coefficient * temperature * power(density / self.reference_density, self.gamma)
    }

    /// c² = γ c0² T ρ^(γ−1)/ρ0^γ, m²/s².
    #[inline]
    pub fn sound_speed_squared(&self, density: Real, temperature: Real) -> Real {
        self.gamma * self.coefficient * temperature * power(density / self.reference_density, self.gamma - 1.0)
            / self.reference_density
    }

    /// ρ0 (p/(c0² T))^(1/γ), the ratio clamped to a tiny positive one for p ≤ 0.
    #[inline]
    pub fn density(&self, pressure: Real, temperature: Real) -> Real {
        let t = temperature.max(SMALLEST_TEMPERATURE);
        let ratio = (pressure / (self.coefficient * t)).max(1e-12);
        self.reference_density * power(ratio, 1.0 / self.gamma)
    }

    /// ∫ p/ρ² dρ from ρ0 to ρ at fixed T, J/kg.
    pub fn elastic_energy(&self, density: Real, temperature: Real) -> Real {
        let (r0, gamma) = (self.reference_density, self.gamma);
        let a = self.coefficient * temperature / r0;
        if gamma == 1.0 {
            a * (density / r0).ln()
        } else {
            a * ((density / r0).powf(gamma - 1.0) - 1.0) / (gamma - 1.0)
        }
    }
}
