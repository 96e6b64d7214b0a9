//! The Tait equation of state (Monaghan 1994; paper eq. 9), with an optional thermal
//! expansion of its reference density: p = B ((ρ/ρ_ref(T))^γ − 1) + p_b, B = ρ0 c0²/γ.

use sph_core::{Real, ThermalExpansion};

use super::power;

/// p = ρ0 c0²/γ ((ρ/ρ_ref(T))^γ − 1) + p_b.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tait {
    /// c0, m/s.
    pub sound_speed: Real,
    /// ρ0, kg/m^D.
    pub reference_density: Real,
    pub gamma: Real,
    /// p_b, Pa.
    pub background_pressure: Real,
    pub expansion: ThermalExpansion,
}

impl Tait {
    /// B = ρ0 c0²/γ, Pa.
    #[inline]
    fn stiffness(&self) -> Real {
        self.reference_density * self.sound_speed * self.sound_speed / self.gamma
    }

    #[inline]
    pub fn pressure(&self, density: Real, temperature: Real) -> Real {
        let b = self.stiffness();
        let r = self.expansion.reference_density(self.reference_density, temperature);
        b * (power(density / r, self.gamma) - 1.0) + self.background_pressure
    }

    /// c² = c0² ρ0 ρ^(γ−1)/ρ_ref^γ, m²/s².
    #[inline]
    pub fn sound_speed_squared(&self, density: Real, temperature: Real) -> Real {
        let r = self.expansion.reference_density(self.reference_density, temperature);
        self.sound_speed * self.sound_speed * power(density / r, self.gamma - 1.0) * self.reference_density / r
    }

    /// Pressures below −B + p_b have no density: the ratio is clamped to a tiny positive one.
    #[inline]
    pub fn density(&self, pressure: Real, temperature: Real) -> Real {
        let b = self.stiffness();
        let ratio = ((pressure - self.background_pressure) / b + 1.0).max(1e-12);
        self.expansion.reference_density(self.reference_density, temperature) * ratio.powf(1.0 / self.gamma)
    }

    /// ∫ B((ρ/ρ_r)^γ − 1)/ρ² dρ = B [ρ^(γ−1)/((γ−1) ρ_r^γ) + 1/ρ] from ρ0 to ρ, plus
    /// p_b (1/ρ0 − 1/ρ), J/kg.
    pub fn elastic_energy(&self, density: Real, temperature: Real) -> Real {
        let (r0, gamma) = (self.reference_density, self.gamma);
        let b = self.stiffness();
        let r = self.expansion.reference_density(r0, temperature);
        let f = |rho: Real| (rho / r).powf(gamma) / ((gamma - 1.0) * rho) + 1.0 / rho;
        b * (f(density) - f(r0)) + self.background_pressure * (1.0 / r0 - 1.0 / density)
    }
}
