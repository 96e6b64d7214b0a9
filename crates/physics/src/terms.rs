//! How a term joins the two pair passes of a fluid evaluation ([`crate::fluid`]).
//!
//! A fluid evaluation visits every fluid particle's neighbours twice:
//! 1. the **density pass** ([`DensityTerm`]): number density (summation or continuity),
//!    the kernel-smoothed EOS temperature, the viscosity switch's ∇·v, density diffusion;
//! 2. the **interaction pass** ([`InteractionTerm`]): pressure, viscous and artificial-
//!    viscosity forces, and conduction heat.
//!
//! Each term is a small type in its own module implementing one of these traits. A
//! scene composes the terms it needs at setup, and the passes are generic over the
//! composition, so every term of a pass shares one loop over the pairs, and a term a
//! scene lacks is [`Off`]: its hooks are empty and compile away. Terms that add to the
//! same quantity (the force, the heating) write into one accumulator in a fixed order,
//! so composing them gives the same bits as one hand-written loop.

use sph_core::{Real, Vector};

use crate::conduction::RowHeat;
use crate::density_diffusion::GradientSums;
use crate::kernel::Kernel;
use crate::renormalised_pressure::PressureGradientSums;
use crate::shifting::ShiftingSums;
use crate::walls::GhostVelocity;

/// A term that is off: it adds nothing, and its hooks compile away.
#[derive(Clone, Copy, Debug, Default)]
pub struct Off;

/// A neighbour `j` of particle `i`: r_ij = x_i − x_j (minimum image) and (∂W/∂r)/r,
/// computed by the pass's loop ([`crate::geometry`]).
#[derive(Clone, Copy, Debug)]
pub struct Neighbour<const D: usize> {
    pub j: usize,
    pub r_ij: Vector<D>,
    /// |r_ij|², m².
    pub r2: Real,
    /// (∂W/∂r)/r at |r_ij|, 1/m^(D+2); in the interaction pass a ghost's is scaled by its weight.
    pub gradient_over_r: Real,
    /// (∂W/∂r)/r before any ghost weight, where the interaction pass's loop has it (read
    /// it through [`Neighbour::unweighted_gradient_over_r`]).
    pub unweighted: Option<Real>,
}

impl<const D: usize> Neighbour<D> {
    /// A neighbour that hands over no unweighted gradient (the density pass, whose
    /// `gradient_over_r` is zero where its terms do not read it; tests): a term that
    /// wants one computes it.
    #[inline(always)]
    pub fn new(j: usize, r_ij: Vector<D>, r2: Real, gradient_over_r: Real) -> Self {
        Neighbour { j, r_ij, r2, gradient_over_r, unweighted: None }
    }

    /// (∂W/∂r)/r at |r_ij| before any ghost weight, 1/m^(D+2): the loop's value where it
    /// has one, else computed, with the same bits (|r_ij| is √r2 either way); it spares
    /// a term that needs the plain gradient a second root and kernel evaluation per pair.
    #[inline(always)]
    pub fn unweighted_gradient_over_r(&self, kernel: &Kernel<D>) -> Real {
        self.unweighted.unwrap_or_else(|| kernel.derivative_over_r(self.r2.sqrt()))
    }
}

// ---------------------------------------------------------------------------------
// The density pass.

/// What density-pass terms read: the state the previous step left, at the new positions.
pub struct DensityInputs<'a, const D: usize> {
    pub kernel: &'a Kernel<D>,
    /// Particles from this index on are wall ghosts.
    pub first_ghost: usize,
    /// Velocity of every particle, m/s (the half-step velocity during a step).
    pub velocity: &'a [Vector<D>],
    /// Each ghost's velocity condition (its wall's own velocity).
    pub ghost_velocity: &'a [GhostVelocity<D>],
    /// The weight of each ghost in this evaluation's sums.
    pub ghost_weight: &'a [Real],
    /// The weight of each ghost in the previous evaluation.
    pub previous_weight: &'a [Real],
    /// °C, every particle (ghosts: as the last evaluation mirrored them).
    pub temperature: &'a [Real],
    /// n and ρ of every particle as the last evaluation left them, 1/m^D and kg/m^D.
    pub number_density: &'a [Real],
    pub density: &'a [Real],
    /// The renormalised density gradient the last evaluation left, kg/m^(D+1) (fluid;
    /// empty unless the renormalised density diffusion reads it).
    pub density_gradient: &'a [Vector<D>],
}

impl<const D: usize> DensityInputs<'_, D> {
    /// How many lattice particles particle `j` counts for: 1 for fluid, a ghost's weight.
    #[inline]
    pub fn weight(&self, j: usize) -> Real {
        if j < self.first_ghost { 1.0 } else { self.ghost_weight[j - self.first_ghost] }
    }

    /// The velocity particle `j` moves with: its own, or for a ghost its wall's, m/s.
    #[inline]
    pub fn moving_velocity(&self, j: usize) -> Vector<D> {
        if j < self.first_ghost { self.velocity[j] } else { self.ghost_velocity[j - self.first_ghost].wall_velocity() }
    }
}

/// One fluid particle's sums over its neighbours in the density pass, each owned by one
/// term. They start as `Iterator::sum` starts (−0.0), the smoothing weights at 0.
#[derive(Clone, Copy, Debug)]
pub struct DensitySums {
    /// Σ_j w_j W_ij (summation), or Σ_j w_j v_ij·∇_i W_ij (continuity), 1/m^D or 1/(m^D s).
    pub number: Real,
    /// Σ_g (w_g − w_g,previous) W_ig over ghosts, 1/m^D (summation).
    pub weight_change: Real,
    /// Σ_j w_j v_ij·∇_i W_ij for the viscosity switch, 1/(m^D s).
    pub switch_rate: Real,
    /// Σ_j W_ij and Σ_j W_ij T_j of the smoothed EOS temperature.
    pub temperature_weight: Real,
    pub temperature_sum: Real,
    /// The density-diffusion sum ([`crate::density_diffusion`]).
    pub diffusion: Real,
}

// SAFETY: six f64, no padding.
unsafe impl sph_core::Plain for DensitySums {}

impl Default for DensitySums {
    fn default() -> Self {
        DensitySums {
            number: -0.0,
            weight_change: -0.0,
            switch_rate: -0.0,
            temperature_weight: 0.0,
            temperature_sum: 0.0,
            diffusion: -0.0,
        }
    }
}

/// A term of the density pass. `w` is W_ij, computed once per pair when some term of
/// the pass reads it ([`DensityTerm::KERNEL_VALUE`]), and the neighbour's (∂W/∂r)/r
/// likewise ([`DensityTerm::KERNEL_GRADIENT`]; 0 when none does).
pub trait DensityTerm<const D: usize>: Sync {
    /// Whether [`DensityTerm::pair`] reads the kernel value.
    const KERNEL_VALUE: bool;
    /// Whether [`DensityTerm::pair`] reads the kernel gradient.
    const KERNEL_GRADIENT: bool;
    fn pair(&self, inputs: &DensityInputs<'_, D>, i: usize, neighbour: &Neighbour<D>, w: Real, sums: &mut DensitySums);
}

impl<const D: usize> DensityTerm<D> for Off {
    const KERNEL_VALUE: bool = false;
    const KERNEL_GRADIENT: bool = false;
    #[inline(always)]
    fn pair(&self, _: &DensityInputs<'_, D>, _: usize, _: &Neighbour<D>, _: Real, _: &mut DensitySums) {}
}

impl<const D: usize, A: DensityTerm<D>, B: DensityTerm<D>> DensityTerm<D> for (A, B) {
    const KERNEL_VALUE: bool = A::KERNEL_VALUE || B::KERNEL_VALUE;
    const KERNEL_GRADIENT: bool = A::KERNEL_GRADIENT || B::KERNEL_GRADIENT;
    #[inline(always)]
    fn pair(&self, inputs: &DensityInputs<'_, D>, i: usize, neighbour: &Neighbour<D>, w: Real, sums: &mut DensitySums) {
        self.0.pair(inputs, i, neighbour, w, sums);
        self.1.pair(inputs, i, neighbour, w, sums);
    }
}

// ---------------------------------------------------------------------------------
// The interaction pass.

/// What interaction-pass terms read: this evaluation's densities, pressures and ghosts.
pub struct InteractionInputs<'a, const D: usize> {
    pub kernel: &'a Kernel<D>,
    /// h and h², m and m².
    pub smoothing_length: Real,
    pub smoothing_length_squared: Real,
    /// Particles from this index on are wall ghosts.
    pub first_ghost: usize,
    /// The velocity each particle shows the viscous terms: fluid its own, a no-slip
    /// ghost 2 v_wall − ṽ (the fluid velocity at its mirror point), m/s.
    pub velocity: &'a [Vector<D>],
    /// kg (2D: kg/m).
    pub mass: &'a [Real],
    /// n and ρ of every particle, 1/m^D and kg/m^D.
    pub number_density: &'a [Real],
    pub density: &'a [Real],
    /// p, Pa, and p/n², Pa m^(2D) ([`crate::pressure::pressure_terms`]), of every particle.
    pub pressure: &'a [Real],
    pub pressure_term: &'a [Real],
    /// Dynamic viscosity μ of every particle, Pa s.
    pub viscosity: &'a [Real],
    /// Whether each particle enters the viscous term (free-slip ghosts do not).
    pub viscous: &'a [bool],
    /// Sound speed and artificial-viscosity α of each fluid particle (empty without it).
    pub sound_speed: &'a [Real],
    pub alpha: &'a [Real],
    /// °C and W/(m °C), every particle.
    pub temperature: &'a [Real],
    pub thermal_conductivity: &'a [Real],
    /// The density the standard conduction form divides by, kg/m^D (Σ_j m_j W_ij for
    /// fluid, the ghost's own for ghosts).
    pub conduction_density: &'a [Real],
    /// The weight of each ghost in this evaluation.
    pub ghost_weight: &'a [Real],
    /// The fixed-temperature face whose heat each ghost carries, if exactly one.
    pub heat_face: &'a [Option<u8>],
}

impl<const D: usize> InteractionInputs<'_, D> {
    /// A pair's (∂W/∂r)/r as the interaction terms read it: a ghost's scaled by the
    /// ghost's weight, which carries w into the pressure (both halves), viscous, wall-work
    /// and conduction terms at once (as [`crate::walls::weights::scale_gradients`] does to
    /// stored gradients, to the same bits).
    #[inline(always)]
    pub fn ghost_scaled(&self, j: usize, gradient_over_r: Real) -> Real {
        if j < self.first_ghost { gradient_over_r } else { gradient_over_r * self.ghost_weight[j - self.first_ghost] }
    }
}

/// One fluid particle's sums over its neighbours in the interaction pass.
#[derive(Clone, Copy, Debug)]
pub struct InteractionSums<const D: usize> {
    /// Σ of the pair forces on i (pressure, artificial and laminar viscosity), N (2D: N/m).
    pub force: Vector<D>,
    /// Viscous heating power into i, W (2D: W/m).
    pub heating: Real,
    /// The non-conservative p_w/n_w² half of the wall ghosts' pressure force, N.
    pub wall_force: Vector<D>,
    /// Conduction heat into i.
    pub heat: RowHeat,
    /// The particle-shifting sums ([`crate::shifting`]).
    pub shifting: ShiftingSums<D>,
    /// The renormalised density-gradient sums ([`crate::density_diffusion`]).
    pub density_gradient: GradientSums<D>,
    /// The renormalised pressure-gradient sums ([`crate::renormalised_pressure`]).
    pub pressure_gradient: PressureGradientSums<D>,
}

impl<const D: usize> Default for InteractionSums<D> {
    fn default() -> Self {
        InteractionSums {
            force: Vector::<D>::zeros(),
            heating: 0.0,
            wall_force: Vector::<D>::zeros(),
            heat: RowHeat::default(),
            shifting: ShiftingSums::default(),
            density_gradient: GradientSums::default(),
            pressure_gradient: PressureGradientSums::default(),
        }
    }
}

/// A term of the interaction pass. [`InteractionTerm::particle`] computes, once per
/// particle, what the term's pair hook reuses for every neighbour (`Own`); a term that
/// needs nothing per particle takes `()` and the default hook.
pub trait InteractionTerm<const D: usize>: Sync {
    type Own: Copy + Default;
    /// Whether the term adds conduction heat (the pass then keeps each particle's heat).
    const HEAT: bool = false;
    /// Whether the term sums the renormalised density gradient (the pass then inverts
    /// each particle's moment matrix).
    const DENSITY_GRADIENT: bool = false;
    #[inline(always)]
    fn particle(&self, _inputs: &InteractionInputs<'_, D>, _i: usize) -> Self::Own {
        Self::Own::default()
    }
    fn pair(
        &self,
        own: &Self::Own,
        inputs: &InteractionInputs<'_, D>,
        i: usize,
        neighbour: &Neighbour<D>,
        sums: &mut InteractionSums<D>,
    );
    /// After the last neighbour: what the term makes of its sums (a term whose force
    /// needs every pair first, as a renormalised gradient does).
    #[inline(always)]
    fn finish(&self, _own: &Self::Own, _inputs: &InteractionInputs<'_, D>, _i: usize, _sums: &mut InteractionSums<D>) {}
}

impl<const D: usize> InteractionTerm<D> for Off {
    type Own = ();
    #[inline(always)]
    fn pair(&self, _: &(), _: &InteractionInputs<'_, D>, _: usize, _: &Neighbour<D>, _: &mut InteractionSums<D>) {}
}

impl<const D: usize, A: InteractionTerm<D>, B: InteractionTerm<D>> InteractionTerm<D> for (A, B) {
    type Own = (A::Own, B::Own);
    const HEAT: bool = A::HEAT || B::HEAT;
    const DENSITY_GRADIENT: bool = A::DENSITY_GRADIENT || B::DENSITY_GRADIENT;
    #[inline(always)]
    fn particle(&self, inputs: &InteractionInputs<'_, D>, i: usize) -> Self::Own {
        (self.0.particle(inputs, i), self.1.particle(inputs, i))
    }
    #[inline(always)]
    fn pair(
        &self,
        own: &Self::Own,
        inputs: &InteractionInputs<'_, D>,
        i: usize,
        neighbour: &Neighbour<D>,
        sums: &mut InteractionSums<D>,
    ) {
        self.0.pair(&own.0, inputs, i, neighbour, sums);
        self.1.pair(&own.1, inputs, i, neighbour, sums);
    }
    #[inline(always)]
    fn finish(&self, own: &Self::Own, inputs: &InteractionInputs<'_, D>, i: usize, sums: &mut InteractionSums<D>) {
        self.0.finish(&own.0, inputs, i, sums);
        self.1.finish(&own.1, inputs, i, sums);
    }
}

impl<const D: usize, T: DensityTerm<D>> DensityTerm<D> for &T {
    const KERNEL_VALUE: bool = T::KERNEL_VALUE;
    const KERNEL_GRADIENT: bool = T::KERNEL_GRADIENT;
    #[inline(always)]
    fn pair(&self, inputs: &DensityInputs<'_, D>, i: usize, neighbour: &Neighbour<D>, w: Real, sums: &mut DensitySums) {
        (**self).pair(inputs, i, neighbour, w, sums);
    }
}

impl<const D: usize, T: InteractionTerm<D>> InteractionTerm<D> for &T {
    type Own = T::Own;
    const HEAT: bool = T::HEAT;
    const DENSITY_GRADIENT: bool = T::DENSITY_GRADIENT;
    #[inline(always)]
    fn particle(&self, inputs: &InteractionInputs<'_, D>, i: usize) -> Self::Own {
        (**self).particle(inputs, i)
    }
    #[inline(always)]
    fn pair(
        &self,
        own: &Self::Own,
        inputs: &InteractionInputs<'_, D>,
        i: usize,
        neighbour: &Neighbour<D>,
        sums: &mut InteractionSums<D>,
    ) {
        (**self).pair(own, inputs, i, neighbour, sums);
    }
    #[inline(always)]
    fn finish(&self, own: &Self::Own, inputs: &InteractionInputs<'_, D>, i: usize, sums: &mut InteractionSums<D>) {
        (**self).finish(own, inputs, i, sums);
    }
}

/// Runs `$body` with `$term` bound to the term in `$option` (an `Option<T>`), or to
/// [`Off`] where the scene lacks it: each arm is its own instantiation of the pass, so
/// an absent term costs nothing.
#[macro_export]
macro_rules! with_term {
    ($option:expr, |$term:ident| $body:expr) => {
        match $option.as_ref() {
            Some($term) => $body,
            None => {
                let $term = &$crate::terms::Off;
                $body
            }
        }
    };
}

/// What the terms' unit tests share: the interaction inputs of `n` fluid particles at
/// rest, each of number density `n0` and density `density[i]`, and their pair sums by
/// brute force over `positions` (no walls, open space).
#[cfg(test)]
pub(crate) mod testing {
    use super::*;

    /// The sums of every particle under `term`.
    pub fn interaction_sums<const D: usize, T: InteractionTerm<D>>(
        term: &T,
        positions: &[Vector<D>],
        kernel: &Kernel<D>,
        n0: Real,
        density: &[Real],
    ) -> Vec<InteractionSums<D>> {
        let n = positions.len();
        let zeros = vec![Vector::<D>::zeros(); n];
        let scalars = vec![n0; n];
        let inputs = InteractionInputs {
            kernel,
            smoothing_length: kernel.smoothing_length,
            smoothing_length_squared: kernel.smoothing_length.powi(2),
            first_ghost: n,
            velocity: &zeros,
            mass: &scalars,
            number_density: &scalars,
            density,
            pressure: &scalars,
            pressure_term: &scalars,
            viscosity: &scalars,
            viscous: &vec![false; n],
            sound_speed: &[],
            alpha: &[],
            temperature: &scalars,
            thermal_conductivity: &scalars,
            conduction_density: &scalars,
            ghost_weight: &[],
            heat_face: &[],
        };
        sums_over(term, positions, &inputs)
    }

    /// Every particle's sums under `term` by brute force over `positions`.
    fn sums_over<const D: usize, T: InteractionTerm<D>>(
        term: &T,
        positions: &[Vector<D>],
        inputs: &InteractionInputs<'_, D>,
    ) -> Vec<InteractionSums<D>> {
        let (n, kernel) = (positions.len(), inputs.kernel);
        let support2 = kernel.support_radius().powi(2);
        (0..n)
            .map(|i| {
                let own = term.particle(inputs, i);
                let mut sums = InteractionSums::<D>::default();
                for j in (0..n).filter(|&j| j != i) {
                    let r_ij = positions[i] - positions[j];
                    let r2 = r_ij.norm_squared();
                    if r2 < support2 {
                        let neighbour = Neighbour::new(j, r_ij, r2, kernel.derivative_over_r(r2.sqrt()));
                        term.pair(&own, inputs, i, &neighbour, &mut sums);
                    }
                }
                term.finish(&own, inputs, i, &mut sums);
                sums
            })
            .collect()
    }

    /// The summation number density Σ_j W_ij (self included) of every particle, 1/m^D.
    pub fn number_densities<const D: usize>(positions: &[Vector<D>], kernel: &Kernel<D>) -> Vec<Real> {
        let values = positions.iter().map(|x| positions.iter().map(|y| kernel.value((x - y).norm())).sum());
        values.collect()
    }

    /// The sums of every particle under `term`, with each particle's own number density
    /// and pressure (unit masses, no walls, open space).
    pub fn interaction_sums_with<const D: usize, T: InteractionTerm<D>>(
        term: &T,
        positions: &[Vector<D>],
        kernel: &Kernel<D>,
        number_density: &[Real],
        pressure: &[Real],
    ) -> Vec<InteractionSums<D>> {
        let n = positions.len();
        let zeros = vec![Vector::<D>::zeros(); n];
        let ones = vec![1.0; n];
        let mut pressure_term = Vec::new();
        crate::pressure::pressure_terms(pressure, number_density, &mut pressure_term);
        let inputs = InteractionInputs {
            kernel,
            smoothing_length: kernel.smoothing_length,
            smoothing_length_squared: kernel.smoothing_length.powi(2),
            first_ghost: n,
            velocity: &zeros,
            mass: &ones,
            number_density,
            density: number_density,
            pressure,
            pressure_term: &pressure_term,
            viscosity: &ones,
            viscous: &vec![false; n],
            sound_speed: &[],
            alpha: &[],
            temperature: &ones,
            thermal_conductivity: &ones,
            conduction_density: number_density,
            ghost_weight: &[],
            heat_face: &[],
        };
        sums_over(term, positions, &inputs)
    }
}
