//! Summation density (Hu & Adams 2006; paper, after eq. 1): n_i = Σ_j w_j W_ij over
//! fluid and wall ghosts, self included, with w_j = 1 for fluid and a ghost's weight
//! for a ghost ([`crate::walls::weights`]). It also sums, for the energy bookkeeping of
//! the walls, the change Σ_g (w_g − w_g,previous) W_ig a change of ghost weight makes.

use sph_core::Real;

use crate::terms::{DensityInputs, DensitySums, DensityTerm, Neighbour};

/// n_i = Σ_j w_j W_ij (a density-pass term).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Summation;

impl<const D: usize> DensityTerm<D> for Summation {
    const KERNEL_VALUE: bool = true;
    const KERNEL_GRADIENT: bool = false;
    #[inline(always)]
    fn pair(&self, inputs: &DensityInputs<'_, D>, _: usize, neighbour: &Neighbour<D>, w: Real, sums: &mut DensitySums) {
        let j = neighbour.j;
        sums.number += inputs.weight(j) * w;
        if j >= inputs.first_ghost {
            let g = j - inputs.first_ghost;
            sums.weight_change += (inputs.ghost_weight[g] - inputs.previous_weight[g]) * w;
        }
    }
}
