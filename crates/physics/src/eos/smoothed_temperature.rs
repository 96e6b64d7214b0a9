//! The temperature an equation of state reads, smoothed by the kernel:
//! T̄_i = Σ_j W_ij T_j / Σ_j W_ij over fluid neighbours, consistent with the
//! kernel-averaged summation density. With the sharp particle temperature a
//! one-particle-thick cold layer has a pressure 15 % below its neighbours' under eq. 10
//! and is pushed into the cold wall. Under thermal expansion the wall ghosts take part
//! too (their temperatures of the last evaluation): their mirrored values keep the mean
//! unbiased beside a hot wall, where a one-sided mean would be cooler than the particle
//! by |∇T| h.

use sph_core::Real;

use crate::terms::{DensityInputs, DensitySums, DensityTerm, Neighbour};

/// Kernel smoothing of the EOS temperature (a density-pass term).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TemperatureSmoothing {
    /// Whether wall ghosts enter the mean (thermal expansion) or only fluid (eq. 10).
    pub with_ghosts: bool,
}

impl TemperatureSmoothing {
    /// T̄_i from the pass's sums, °C.
    #[inline]
    pub fn temperature(sums: &DensitySums) -> Real {
        sums.temperature_sum / sums.temperature_weight
    }
}

impl<const D: usize> DensityTerm<D> for TemperatureSmoothing {
    const KERNEL_VALUE: bool = true;
    const KERNEL_GRADIENT: bool = false;
    #[inline(always)]
    fn pair(&self, inputs: &DensityInputs<'_, D>, _: usize, neighbour: &Neighbour<D>, w: Real, sums: &mut DensitySums) {
        let j = neighbour.j;
        if j < inputs.first_ghost || self.with_ghosts {
            sums.temperature_weight += w;
            sums.temperature_sum += w * inputs.temperature[j];
        }
    }
}
