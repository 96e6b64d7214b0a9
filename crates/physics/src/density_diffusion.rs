//! Density diffusion, the δ-SPH term of Molteni & Colagrossi (2009), in the
//! particle-number-density form. Weakly compressible SPH with a continuity density
//! carries high-frequency density (and so pressure) noise; this term adds to the
//! continuity equation a diffusion of the density field:
//!
//! dρ_i/dt += δ h c0 Σ_j ψ_ij·∇_i W_ij V_j, ψ_ij = 2 (ρ_j − ρ_i) (x_j − x_i)/|r_ij|²,
//!
//! V_j = m_j/ρ_j = 1/n_j. With ∇_i W_ij = r_ij (∂W/∂r)/r this is
//! δ h c0 Σ_j 2 (ρ_i − ρ_j) F_ij / n_j with F_ij = (∂W/∂r)/r ≤ 0, the Brookshaw (1985)
//! estimate of δ h c0 ∇²ρ, and with ρ = m n the number density changes at
//! dn_i/dt += that / m_i. Fluid neighbours only: no density flows through a wall.
//!
//! It reads the densities the previous evaluation left, so it adds to the continuity
//! rate of the step without an extra pass (explicit in ρ, like the rest of the step).
//! Off by default (`fluid.density_diffusion`, continuity density with the linear or
//! Tait EOS only).
//!
//! The original form diffuses every density gradient, the hydrostatic one of a still
//! column too: a spurious flux that moves a column at rest. The renormalised form of
//! Antuono et al. (2010) (`fluid.density_diffusion_form = "renormalised"`) subtracts the
//! first-order part, ψ_ij = 2 (ρ_j − ρ_i) r_ji/|r_ij|² − (⟨∇ρ⟩_i + ⟨∇ρ⟩_j), with the
//! renormalised gradient ⟨∇ρ⟩_i = L_i Σ_j (ρ_j − ρ_i) ∇_i W_ij V_j,
//! L_i = [Σ_j r_ji ⊗ ∇_i W_ij V_j]⁻¹ (fluid and wall ghosts, exact for a linear field).
//! A linear density field then gives no flux at all. The gradient is summed in the
//! interaction pass ([`DensityGradient`]) from the densities the next density pass
//! reads, so it costs no pass of its own.

use sph_core::{Real, Vector};

use crate::terms::{
    DensityInputs, DensitySums, DensityTerm, InteractionInputs, InteractionSums, InteractionTerm, Neighbour,
};

/// δ-SPH density diffusion (a density-pass term).
#[derive(Clone, Debug, PartialEq)]
pub struct DensityDiffusion {
    /// δ, dimensionless (Molteni & Colagrossi: 0.1).
    pub coefficient: Real,
    /// h, m.
    pub smoothing_length: Real,
    /// c0 of each material, m/s.
    pub sound_speed: Vec<Real>,
    /// Subtract the renormalised gradient (Antuono et al. 2010).
    pub renormalised: bool,
}

impl DensityDiffusion {
    /// dn_i/dt from the pass's sum, 1/(m^D s), for a particle of `mass` kg of `material`.
    #[inline]
    pub fn rate(&self, sums: &DensitySums, material: u16, mass: Real) -> Real {
        self.coefficient * self.smoothing_length * self.sound_speed[material as usize] * sums.diffusion / mass
    }
}

impl<const D: usize> DensityTerm<D> for DensityDiffusion {
    const KERNEL_VALUE: bool = false;
    const KERNEL_GRADIENT: bool = true;
    #[inline(always)]
    fn pair(&self, inputs: &DensityInputs<'_, D>, i: usize, neighbour: &Neighbour<D>, _: Real, sums: &mut DensitySums) {
        let j = neighbour.j;
        if j < inputs.first_ghost && j != i {
            let (rho, n) = (inputs.density, inputs.number_density);
            if self.renormalised {
                let first_order = (inputs.density_gradient[i] + inputs.density_gradient[j]).dot(&neighbour.r_ij);
                sums.diffusion += (2.0 * (rho[i] - rho[j]) - first_order) * neighbour.gradient_over_r / n[j];
            } else {
                sums.diffusion += 2.0 * (rho[i] - rho[j]) * neighbour.gradient_over_r / n[j];
            }
        }
    }
}

/// The renormalised density gradient of the δ-SPH of Antuono et al. (2010), an
/// interaction-pass term (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DensityGradient;

/// One fluid particle's sums for [`DensityGradient`].
#[derive(Clone, Copy, Debug)]
pub struct GradientSums<const D: usize> {
    /// Σ_j r_ji ⊗ ∇_i W_ij V_j (the identity in a full, ordered support).
    pub moment: nalgebra::SMatrix<Real, D, D>,
    /// Σ_j (ρ_j − ρ_i) ∇_i W_ij V_j, kg/m^(D+1).
    pub difference: Vector<D>,
}

impl<const D: usize> Default for GradientSums<D> {
    fn default() -> Self {
        GradientSums { moment: nalgebra::SMatrix::<Real, D, D>::zeros(), difference: Vector::<D>::zeros() }
    }
}

impl<const D: usize> GradientSums<D> {
    /// ⟨∇ρ⟩ = L Σ_j (ρ_j − ρ_i) ∇_i W_ij V_j, kg/m^(D+1); zero where the moment matrix
    /// cannot be inverted (a particle with too few neighbours to span D dimensions).
    pub fn gradient(&self) -> Vector<D> {
        self.moment.try_inverse().map_or(Vector::<D>::zeros(), |l| l * self.difference)
    }
}

impl<const D: usize> InteractionTerm<D> for DensityGradient {
    type Own = ();
    const DENSITY_GRADIENT: bool = true;
    #[inline(always)]
    fn pair(
        &self,
        _: &(),
        inputs: &InteractionInputs<'_, D>,
        i: usize,
        neighbour: &Neighbour<D>,
        sums: &mut InteractionSums<D>,
    ) {
        // ∇_i W_ij V_j, with a ghost's weight already in its F.
        let gradient = neighbour.r_ij * (neighbour.gradient_over_r / inputs.number_density[neighbour.j]);
        let s = &mut sums.density_gradient;
        s.moment -= neighbour.r_ij * gradient.transpose();
        s.difference += gradient * (inputs.density[neighbour.j] - inputs.density[i]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::Kernel;
    use sph_core::{KernelChoice, Space, Vector};

    /// On a periodic lattice at rest with ρ = ρ0 (1 + ε sin kx), the term is the heat
    /// equation's: dρ/dt = δ h c0 ∇²ρ = −δ h c0 k² ε ρ0 sin kx (exact), to the lattice
    /// factor of the Brookshaw Laplacian. With equal masses the pair sums of
    /// Σ_i V_i dρ_i/dt are antisymmetric: the integral of the density is kept to rounding.
    #[test]
    fn a_density_wave_diffuses_at_delta_h_c0() {
        let (dx, cells) = (0.01, 40);
        let length = dx * cells as Real;
        let kernel = Kernel::<2>::new(KernelChoice::WendlandC2, 2.0 * dx);
        let space =
            Space::<2> { min: Vector::<2>::zeros(), length: Vector::<2>::new(length, length), periodic: [true, true] };
        let positions: Vec<Vector<2>> = (0..cells * cells)
            .map(|k| Vector::<2>::new(((k % cells) as Real + 0.5) * dx, ((k / cells) as Real + 0.5) * dx))
            .collect();
        let (rho0, mass, epsilon) = (1000.0, 0.1, 1e-4);
        let wave = 2.0 * std::f64::consts::PI / length;
        let density: Vec<Real> = positions.iter().map(|x| rho0 * (1.0 + epsilon * (wave * x.x).sin())).collect();
        let number_density: Vec<Real> = density.iter().map(|r| r / mass).collect();
        let term = DensityDiffusion {
            coefficient: 0.1,
            smoothing_length: 2.0 * dx,
            sound_speed: vec![20.0],
            renormalised: false,
        };
        let n = positions.len();
        let zeros = vec![Vector::<2>::zeros(); n];
        let inputs = DensityInputs {
            kernel: &kernel,
            first_ghost: n,
            velocity: &zeros,
            ghost_velocity: &[],
            ghost_weight: &[],
            previous_weight: &[],
            temperature: &vec![20.0; n],
            number_density: &number_density,
            density: &density,
            density_gradient: &[],
        };
        let support = kernel.support_radius();
        let mut worst: Real = 0.0;
        let (mut total, mut scale) = (0.0, 0.0);
        let amplitude = term.coefficient * term.smoothing_length * 20.0 * wave * wave * epsilon * rho0 / mass;
        for i in 0..n {
            let mut sums = DensitySums::default();
            for j in 0..n {
                let r_ij = space.delta(&positions[i], &positions[j]);
                let r2 = r_ij.norm_squared();
                if r2 < support * support {
                    let neighbour = Neighbour::new(j, r_ij, r2, kernel.derivative_over_r(r2.sqrt()));
                    DensityTerm::<2>::pair(&term, &inputs, i, &neighbour, 0.0, &mut sums);
                }
            }
            let rate = term.rate(&sums, 0, mass);
            let exact = -amplitude * (wave * positions[i].x).sin();
            worst = worst.max((rate - exact).abs() / amplitude);
            total += rate * mass / density[i];
            scale += (rate * mass / density[i]).abs();
        }
        // Measured 0.77 %: the Brookshaw Laplacian's lattice factor of Wendland C2 at h = 2 dx
        // and its O((k h)²) truncation for a wave of 20 h; 1 % holds both.
        assert!(worst < 0.01, "largest error {:.3} % of the exact amplitude", 100.0 * worst);
        assert!(total.abs() < 1e-12 * scale, "net change {total} of {scale}");
    }

    /// The renormalised gradient is exact for a linear density field, at the free
    /// surface and corners of a block too, so the renormalised diffusion of a
    /// hydrostatic column vanishes where the original one diffuses it.
    #[test]
    fn a_linear_density_field_diffuses_nothing_in_the_renormalised_form() {
        let (dx, side) = (0.01, 16);
        let kernel = Kernel::<2>::new(KernelChoice::WendlandC2, 1.3 * dx);
        let positions: Vec<Vector<2>> =
            (0..side * side).map(|k| Vector::<2>::new((k % side) as Real * dx, (k / side) as Real * dx)).collect();
        let slope = Vector::<2>::new(30.0, -500.0);
        let density: Vec<Real> = positions.iter().map(|x| 1000.0 + slope.dot(x)).collect();
        let n0 = crate::density::lattice_number_density(&kernel, dx);
        let sums = crate::terms::testing::interaction_sums(&DensityGradient, &positions, &kernel, n0, &density);
        let gradient: Vec<Vector<2>> = sums.iter().map(|s| s.density_gradient.gradient()).collect();
        for (k, g) in gradient.iter().enumerate() {
            assert!((g - slope).norm() < 1e-9 * slope.norm(), "particle {k}: {g:?}");
        }
        let number_density = vec![n0; positions.len()];
        let zeros = vec![Vector::<2>::zeros(); positions.len()];
        let inputs = DensityInputs {
            kernel: &kernel,
            first_ghost: positions.len(),
            velocity: &zeros,
            ghost_velocity: &[],
            ghost_weight: &[],
            previous_weight: &[],
            temperature: &number_density,
            number_density: &number_density,
            density: &density,
            density_gradient: &gradient,
        };
        let rate = |renormalised: bool, i: usize| {
            let term = DensityDiffusion {
                coefficient: 0.1,
                smoothing_length: kernel.smoothing_length,
                sound_speed: vec![20.0],
                renormalised,
            };
            let mut s = DensitySums::default();
            for (j, x) in positions.iter().enumerate() {
                let r_ij = positions[i] - x;
                let r2 = r_ij.norm_squared();
                if r2 < kernel.support_radius().powi(2) {
                    let neighbour = Neighbour::new(j, r_ij, r2, kernel.derivative_over_r(r2.sqrt()));
                    DensityTerm::<2>::pair(&term, &inputs, i, &neighbour, 0.0, &mut s);
                }
            }
            s.diffusion
        };
        let top = (side - 1) * side + side / 2;
        // Σ_j 2 (ρ_i − ρ_j) F_ij V_j is of order |∇ρ|/h where the support is cut.
        let scale = slope.norm() / dx;
        assert!(rate(false, top).abs() > 0.1 * scale, "the original form diffuses the gradient at the surface");
        for i in 0..positions.len() {
            assert!(rate(true, i).abs() < 1e-9 * scale, "particle {i}: {}", rate(true, i));
        }
    }
}
