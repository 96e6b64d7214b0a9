//! Continuity density in the number-density form: dn_i/dt = Σ_j w_j v_ij·∇_i W_ij,
//! integrated from the lattice value n0 (so a free surface shows no deficit). Walls enter
//! with their own velocity and their weight. Evaluated at the new positions and the
//! half-step velocity of the leapfrog step, then n_i ← n_i + dt dn_i/dt.

use sph_core::Real;

use crate::terms::{DensityInputs, DensitySums, DensityTerm, Neighbour};

/// dn_i/dt = Σ_j w_j v_ij·∇_i W_ij (a density-pass term).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Continuity;

impl Continuity {
    /// The rate's pair term, w_j v_ij·∇_i W_ij, 1/(m^D s); the viscosity switch sums the same.
    #[inline(always)]
    pub fn rate<const D: usize>(inputs: &DensityInputs<'_, D>, i: usize, neighbour: &Neighbour<D>) -> Real {
        let j = neighbour.j;
        let v_j = inputs.moving_velocity(j);
        inputs.weight(j) * (inputs.velocity[i] - v_j).dot(&neighbour.r_ij) * neighbour.gradient_over_r
    }
}

impl<const D: usize> DensityTerm<D> for Continuity {
    const KERNEL_VALUE: bool = false;
    const KERNEL_GRADIENT: bool = true;
    #[inline(always)]
    fn pair(&self, inputs: &DensityInputs<'_, D>, i: usize, neighbour: &Neighbour<D>, _: Real, sums: &mut DensitySums) {
        sums.number += Self::rate(inputs, i, neighbour);
    }
}
