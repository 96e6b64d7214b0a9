//! The paper's NForm (eq. 6), the particle-number-density form of the conduction
//! equation: m_i dU_i/dt = Σ_j K_ij (T_i − T_j) F_ij / (n_i n_j).

use sph_core::Real;

/// C_ij = K_ij F_ij / (n_i n_j), W/°C (2D: W/(m °C)), from the pair conductivity K_ij
/// (W/(m °C)), the Brookshaw factor F_ij (1/m^(D+2)) and the number densities (1/m^D).
#[inline]
pub fn coefficient(conductivity: Real, factor: Real, n_i: Real, n_j: Real) -> Real {
    conductivity * factor / (n_i * n_j)
}
