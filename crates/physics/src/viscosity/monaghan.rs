//! Monaghan's (1992) artificial viscosity between fluid particles, off unless a case
//! asks for it:
//!
//! m_i dv_i/dt −= Σ_j m_i m_j Π_ij ∇_i W_ij, Π_ij = −ᾱ_ij c̄_ij h μ_ij / ρ̄_ij for
//! approaching pairs (v_ij·r_ij < 0), μ_ij = h v_ij·r_ij/(|r_ij|² + 0.01 h²),
//!
//! with ᾱ_ij the mean of the two particles' α: constant, or each particle's own under
//! the switch of Morris & Monaghan (1997) ([`ViscositySwitch`]). Its dissipation heats
//! both particles equally. Wall ghosts take part as resting particles with the fluid
//! particle's own α and c, so fluid running into a wall is damped like fluid running
//! into fluid, and a resting wall does no work: all the dissipation heats the fluid.

use sph_core::Real;

use crate::density::Continuity;
use crate::terms::{
    DensityInputs, DensitySums, DensityTerm, InteractionInputs, InteractionSums, InteractionTerm, Neighbour,
};

/// Artificial viscosity: α between `low` and `high` (equal: constant α).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArtificialViscosity {
    /// α_min (the constant α without a switch).
    pub low: Real,
    /// α_max of the switch (equal to `low`: no switch).
    pub high: Real,
}

impl ArtificialViscosity {
    /// The switch of Morris & Monaghan (1997), if α may vary.
    pub fn switch(&self) -> Option<ViscositySwitch> {
        (self.high > self.low).then_some(ViscositySwitch { low: self.low, high: self.high })
    }
}

impl<const D: usize> InteractionTerm<D> for ArtificialViscosity {
    type Own = ();
    #[inline(always)]
    fn pair(
        &self,
        _: &(),
        inputs: &InteractionInputs<'_, D>,
        i: usize,
        neighbour: &Neighbour<D>,
        sums: &mut InteractionSums<D>,
    ) {
        let (j, r_ij, g) = (neighbour.j, &neighbour.r_ij, neighbour.gradient_over_r);
        // Walls take part at rest (their ghosts' velocities mirror the fluid's for the
        // viscous term; for compression the wall itself is what the fluid meets).
        let wall = j >= inputs.first_ghost;
        let velocity = inputs.velocity;
        let v_ij = if wall { velocity[i] } else { velocity[i] - velocity[j] };
        let approach = v_ij.dot(r_ij);
        if approach < 0.0 {
            let (h, h2) = (inputs.smoothing_length, inputs.smoothing_length_squared);
            let mu_ij = h * approach / (neighbour.r2 + 0.01 * h2);
            let (c, a) = if wall {
                (inputs.sound_speed[i], inputs.alpha[i])
            } else {
                (0.5 * (inputs.sound_speed[i] + inputs.sound_speed[j]), 0.5 * (inputs.alpha[i] + inputs.alpha[j]))
            };
            let rho = 0.5 * (inputs.density[i] + inputs.density[j]);
            let pi_ij = -a * c * mu_ij / rho;
            let pair = inputs.mass[i] * inputs.mass[j] * pi_ij * g;
            sums.force -= r_ij * pair;
            // Power lost: m_i m_j Π_ij (v_ij·∇_i W_ij) ≥ 0; half to each side of a fluid pair.
            sums.heating += if wall { pair * approach } else { 0.5 * pair * approach };
        }
    }
}

/// The viscosity switch of Morris & Monaghan (1997): dα_i/dt = −(α_i − α_min)/τ_i +
/// max(−∇·v_i, 0)(α_max − α_i), τ_i = h/(0.2 c_i), so α rises towards α_max where the
/// flow compresses (shocks, impacts) and decays to α_min within a few sound crossings of
/// h elsewhere. As a density-pass term it sums ∇·v_i = −(1/n_i) Σ_j w_j v_ij·∇_i W_ij.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViscositySwitch {
    pub low: Real,
    pub high: Real,
}

impl ViscositySwitch {
    /// ∇·v_i from the pass's sums and the new number density, 1/s.
    #[inline]
    pub fn divergence(sums: &DensitySums, number_density: Real) -> Real {
        -sums.switch_rate / number_density
    }

    /// α over a step of `dt` s, integrated implicitly (stable at any dt), from each
    /// particle's ∇·v (1/s) and sound speed (m/s); h in m.
    pub fn update(&self, alpha: &mut [Real], divergence: &[Real], sound_speed: &[Real], h: Real, dt: Real) {
        let (low, high) = (self.low, self.high);
        for i in 0..alpha.len() {
            let decay = 0.2 * sound_speed[i] / h;
            let source = (-divergence[i]).max(0.0);
            alpha[i] = (alpha[i] + dt * (decay * low + source * high)) / (1.0 + dt * (decay + source));
        }
    }
}

impl<const D: usize> DensityTerm<D> for ViscositySwitch {
    const KERNEL_VALUE: bool = false;
    const KERNEL_GRADIENT: bool = true;
    #[inline(always)]
    fn pair(&self, inputs: &DensityInputs<'_, D>, i: usize, neighbour: &Neighbour<D>, _: Real, sums: &mut DensitySums) {
        sums.switch_rate += Continuity::rate(inputs, i, neighbour);
    }
}
