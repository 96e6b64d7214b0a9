//! The pressure force from the renormalised pressure gradient (`fluid.pressure_gradient
//! = "renormalised"`), the kernel-gradient correction of Bonet & Lok (1999) applied to
//! the difference form:
//!
//! m_i dv_i/dt = −V_i ⟨∇p⟩_i, ⟨∇p⟩_i = L_i Σ_j (p_j − p_i) ∇_i W_ij V_j,
//! L_i = [Σ_j r_ji ⊗ ∇_i W_ij V_j]⁻¹,
//!
//! V = 1/n, over fluid and wall ghosts (a ghost's weight in its ∇W, its extrapolated
//! pressure as p_j). The gradient is exact for a linear pressure field whatever the
//! particle order and however a wall cuts the support.
//!
//! Why a scene wants it: under buoyancy from the equation of state alone the buoyancy is
//! the small difference, β ΔT of the whole, between the column's weight and the pressure
//! gradient that holds it. The symmetric form ([`crate::pressure`]) errs by a relative ε
//! for disordered particles, and most of that error scales with the absolute pressure
//! (the background pressure included), so it acts as ε/(β ΔT) of the buoyancy. The
//! renormalised gradient has no zeroth- or first-order error: at h = 2 dx in the
//! de Vahl Davis cavity (40², Ra = 1e3 and 1e4) it takes the EOS-driven Nusselt number
//! from 2.6 % and 3.6 % low to within 1 % (cases/README.md, "The de Vahl Davis cavity").
//!
//! What it costs: it is neither antisymmetric nor the gradient of an energy, so momentum
//! and energy are not conserved to rounding (the energy diagnostics book the ghosts'
//! part as wall work, as for the symmetric form's wall half), and a constant background
//! pressure no longer pushes disordered particles apart: without particle shifting the
//! cavity's closest pairs fell to 0.23 dx. A scene pairs it with `fluid.particle_shifting`.
//! Free surfaces cut the support, where L_i is ill-conditioned; case validation refuses
//! the two together.

use nalgebra::SMatrix;
use sph_core::{Real, Vector};

use crate::terms::{InteractionInputs, InteractionSums, InteractionTerm, Neighbour};

/// The pressure force from the renormalised gradient (an interaction-pass term, in
/// place of [`crate::pressure::PressureForce`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenormalisedPressureForce;

/// One fluid particle's sums for [`RenormalisedPressureForce`].
#[derive(Clone, Copy, Debug)]
pub struct PressureGradientSums<const D: usize> {
    /// Σ_j r_ji ⊗ ∇_i W_ij V_j (the identity in a full, ordered support; symmetric,
    /// since ∇_i W_ij lies along r_ij).
    pub moment: SMatrix<Real, D, D>,
    /// Σ_j (p_j − p_i) ∇_i W_ij V_j over every neighbour, and over the ghosts alone, Pa/m.
    pub difference: Vector<D>,
    pub from_walls: Vector<D>,
}

impl<const D: usize> Default for PressureGradientSums<D> {
    fn default() -> Self {
        PressureGradientSums {
            moment: SMatrix::<Real, D, D>::zeros(),
            difference: Vector::<D>::zeros(),
            from_walls: Vector::<D>::zeros(),
        }
    }
}

impl<const D: usize> PressureGradientSums<D> {
    /// L_i, or the identity where the moment matrix cannot be inverted (a particle with
    /// too few neighbours to span D dimensions keeps the plain difference form rather
    /// than losing its pressure force).
    pub fn correction(&self) -> SMatrix<Real, D, D> {
        self.moment.try_inverse().unwrap_or_else(SMatrix::<Real, D, D>::identity)
    }
}

impl<const D: usize> InteractionTerm<D> for RenormalisedPressureForce {
    /// p_i, Pa.
    type Own = Real;
    #[inline(always)]
    fn particle(&self, inputs: &InteractionInputs<'_, D>, i: usize) -> Real {
        inputs.pressure[i]
    }
    #[inline(always)]
    fn pair(
        &self,
        pressure_i: &Real,
        inputs: &InteractionInputs<'_, D>,
        _: usize,
        neighbour: &Neighbour<D>,
        sums: &mut InteractionSums<D>,
    ) {
        let (j, r_ij) = (neighbour.j, &neighbour.r_ij);
        // ∇_i W_ij V_j, with a ghost's weight already in its (∂W/∂r)/r.
        let gradient = r_ij * (neighbour.gradient_over_r / inputs.number_density[j]);
        let push = gradient * (inputs.pressure[j] - pressure_i);
        let s = &mut sums.pressure_gradient;
        s.moment -= r_ij * gradient.transpose();
        s.difference += push;
        if j >= inputs.first_ghost {
            s.from_walls += push;
        }
    }
    #[inline(always)]
    fn finish(&self, _: &Real, inputs: &InteractionInputs<'_, D>, i: usize, sums: &mut InteractionSums<D>) {
        let s = &sums.pressure_gradient;
        let correction = s.correction();
        let volume = 1.0 / inputs.number_density[i];
        sums.force -= correction * s.difference * volume;
        sums.wall_force -= correction * s.from_walls * volume;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::Kernel;
    use sph_core::KernelChoice;

    /// A patch of jittered particles under a linear pressure field p = p_b + a·x: the
    /// renormalised force is −V_i a to rounding at every particle whose support is full,
    /// while the symmetric form errs by the jitter times the background pressure.
    #[test]
    fn a_linear_pressure_field_gives_its_exact_gradient_on_disordered_particles() {
        let dx = 0.1;
        let kernel = Kernel::<2>::new(KernelChoice::WendlandC2, 2.0 * dx);
        let mut state = 12345u64;
        let mut jitter = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as Real / (1u64 << 53) as Real - 0.5) * 0.3 * dx
        };
        let positions: Vec<Vector<2>> = (0..21 * 21)
            .map(|k| Vector::<2>::new((k % 21) as Real * dx + jitter(), (k / 21) as Real * dx + jitter()))
            .collect();
        let (background, slope) = (1.0e4, Vector::<2>::new(3.0, -7.0));
        let pressure: Vec<Real> = positions.iter().map(|x| background + slope.dot(x)).collect();
        let number_density = crate::terms::testing::number_densities(&positions, &kernel);
        let sums = crate::terms::testing::interaction_sums_with(
            &RenormalisedPressureForce,
            &positions,
            &kernel,
            &number_density,
            &pressure,
        );
        let symmetric = crate::terms::testing::interaction_sums_with(
            &crate::pressure::PressureForce {
                free_surface: false,
                gradient: crate::pressure::PressureGradient::Symmetric,
            },
            &positions,
            &kernel,
            &number_density,
            &pressure,
        );
        let centre = 10 * 21 + 10;
        for (k, s) in sums.iter().enumerate() {
            let (x, y) = (k % 21, k / 21);
            if (5..=15).contains(&x) && (5..=15).contains(&y) {
                let exact = -slope / number_density[k];
                assert!((s.force - exact).norm() < 1e-9 * exact.norm(), "particle {k}: {} against {exact}", s.force);
            }
        }
        // The symmetric form's error at the centre is of the background pressure's order.
        let exact = -slope / number_density[centre];
        let error = (symmetric[centre].force - exact).norm() / exact.norm();
        assert!(error > 1.0, "the symmetric form's relative error {error} should exceed 1 here");
    }
}
