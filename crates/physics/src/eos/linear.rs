//! The linear equation of state (Morris 2000; paper eq. 8), with an optional thermal
//! expansion of its reference density: p = c0² (ρ − ρ_ref(T)) + p_b.

use sph_core::{Real, ThermalExpansion};

/// p = c0² (ρ − ρ_ref(T)) + p_b, ρ_ref(T) = ρ0 (1 − β (T − T0)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linear {
    /// c0, m/s.
    pub sound_speed: Real,
    /// ρ0, kg/m^D.
    pub reference_density: Real,
    /// p_b, Pa.
    pub background_pressure: Real,
    pub expansion: ThermalExpansion,
}

impl Linear {
    #[inline]
    pub fn pressure(&self, density: Real, temperature: Real) -> Real {
        let r = self.expansion.reference_density(self.reference_density, temperature);
        self.sound_speed * self.sound_speed * (density - r) + self.background_pressure
    }

    #[inline]
    pub fn sound_speed_squared(&self) -> Real {
        self.sound_speed * self.sound_speed
    }

    #[inline]
    pub fn density(&self, pressure: Real, temperature: Real) -> Real {
        self.expansion.reference_density(self.reference_density, temperature)
            + (pressure - self.background_pressure) / (self.sound_speed * self.sound_speed)
    }

    /// ∫ c0² (ρ − ρ_r)/ρ² dρ = c0² [ln ρ + ρ_r/ρ] from ρ0 to ρ, plus p_b (1/ρ0 − 1/ρ), J/kg.
    pub fn elastic_energy(&self, density: Real, temperature: Real) -> Real {
        let r0 = self.reference_density;
        let r = self.expansion.reference_density(r0, temperature);
        self.sound_speed * self.sound_speed * ((density / r0).ln() + r / density - r / r0)
            + self.background_pressure * (1.0 / r0 - 1.0 / density)
    }
}
