//! The pressure force in the particle-number-density form (Hu & Adams 2006;
//! Tartakovsky & Meakin 2005):
//!
//! m_i dv_i/dt = −Σ_j (p_i/n_i² + p_j/n_j²) ∇_i W_ij.
//!
//! It is the exact gradient of Σ_i m_i e(ρ_i) with ρ_i = m_i n_i, so with the kinetic
//! energy it conserves energy (up to time stepping), and it is antisymmetric in i and j
//! bit for bit: a gather loop that computes each pair twice still conserves momentum to
//! rounding. Against wall ghosts, the p_i/n_i² half is the gradient of that energy (n_i
//! counts the ghosts); the ghost's own p_w/n_w² half comes from no energy (Adami's
//! extrapolated pressure), so it is booked apart as the walls' work.
//!
//! Free surfaces clamp negative pressures at zero (`fluid.free_surface`), walls
//! included, so that splashes feel no tension.

use rayon::prelude::*;
use sph_core::{Real, Vector};

use crate::terms::{InteractionInputs, InteractionSums, InteractionTerm, Neighbour};

/// The pressure force (an interaction-pass term), and which gradient the scene uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PressureForce {
    /// Clamp negative pressures at zero.
    pub free_surface: bool,
    /// The symmetric form of this module, or the renormalised gradient of
    /// [`crate::renormalised_pressure`] in its place.
    pub gradient: PressureGradient,
}

/// Which discrete pressure gradient the force uses (`fluid.pressure_gradient`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PressureGradient {
    /// −Σ_j (p_i/n_i² + p_j/n_j²) ∇_i W_ij: conserves momentum and energy.
    #[default]
    Symmetric,
    /// −V_i L_i Σ_j (p_j − p_i) ∇_i W_ij V_j (Bonet & Lok 1999): exact for a linear
    /// pressure field, conserves neither.
    Renormalised,
}

impl PressureForce {
    /// The pressure a particle carries, Pa: the EOS's, clamped at zero at a free surface.
    #[inline]
    pub fn clamp(&self, pressure: Real) -> Real {
        if self.free_surface { pressure.max(0.0) } else { pressure }
    }
}

/// The pressure force on i from j, −(p_i/n_i² + p_j/n_j²) ∇_i W_ij, N (2D: N/m), from
/// the pair's r_ij, (∂W/∂r)/r and the two terms p/n². Exactly antisymmetric: swapping
/// i and j negates r_ij and keeps the (commutative) sum of the terms.
#[inline]
pub fn pressure_pair_force<const D: usize>(
    r_ij: &Vector<D>,
    gradient_over_r: Real,
    term_i: Real,
    term_j: Real,
) -> Vector<D> {
    r_ij * -((term_i + term_j) * gradient_over_r)
}

/// p/n² of every particle into `out` (resized), in parallel: the pressure term's
/// per-particle factor, computed once per particle instead of once per pair.
pub fn pressure_terms(pressure: &[Real], number_density: &[Real], out: &mut Vec<Real>) {
    out.resize(pressure.len(), 0.0);
    out.par_iter_mut().with_min_len(4096).enumerate().for_each(|(i, t)| {
        let n = number_density[i];
        *t = pressure[i] / (n * n);
    });
}

impl<const D: usize> InteractionTerm<D> for PressureForce {
    type Own = Real;
    #[inline(always)]
    fn particle(&self, inputs: &InteractionInputs<'_, D>, i: usize) -> Real {
        inputs.pressure_term[i]
    }
    #[inline(always)]
    fn pair(
        &self,
        term_i: &Real,
        inputs: &InteractionInputs<'_, D>,
        _: usize,
        neighbour: &Neighbour<D>,
        sums: &mut InteractionSums<D>,
    ) {
        let (j, r_ij, g) = (neighbour.j, &neighbour.r_ij, neighbour.gradient_over_r);
        let term_j = inputs.pressure_term[j];
        sums.force += pressure_pair_force(r_ij, g, *term_i, term_j);
        if j >= inputs.first_ghost {
            sums.wall_force -= r_ij * (term_j * g);
        }
    }
}
