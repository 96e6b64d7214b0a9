//! The standard form (paper eq. 7; Cleary & Monaghan 1999):
//! dU_i/dt = Σ_j m_j/(ρ_i ρ_j) K_ij (T_i − T_j) F_ij with ρ_i = Σ_j m_j W_ij, so that
//! m_i dU_i/dt carries m_i m_j/(ρ_i ρ_j).

use sph_core::Real;

/// C_ij = K_ij F_ij m_i m_j / (ρ_i ρ_j), W/°C (2D: W/(m °C)), from the pair conductivity
/// (W/(m °C)), the Brookshaw factor (1/m^(D+2)), the masses (kg) and the mass densities
/// Σ_j m_j W_ij (kg/m^D).
#[inline]
pub fn coefficient(conductivity: Real, factor: Real, m_i: Real, m_j: Real, rho_i: Real, rho_j: Real) -> Real {
    conductivity * factor * m_i * m_j / (rho_i * rho_j)
}
