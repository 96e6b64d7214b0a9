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
//! This is the original form, off by default (`fluid.density_diffusion`, continuity
//! density with the linear or Tait EOS only). Its known defect, a spurious flux of the
//! hydrostatic density gradient near free surfaces and walls, is what the renormalised
//! gradient of Antuono et al. (2010) removes; that is the free-surface work's next step.

use sph_core::Real;

use crate::terms::{DensityInputs, DensitySums, DensityTerm, Neighbour};

/// δ-SPH density diffusion (a density-pass term).
#[derive(Clone, Debug, PartialEq)]
pub struct DensityDiffusion {
    /// δ, dimensionless (Molteni & Colagrossi: 0.1).
    pub coefficient: Real,
    /// h, m.
    pub smoothing_length: Real,
    /// c0 of each material, m/s.
    pub sound_speed: Vec<Real>,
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
    #[inline(always)]
    fn pair(&self, inputs: &DensityInputs<'_, D>, i: usize, neighbour: &Neighbour<D>, _: Real, sums: &mut DensitySums) {
        let j = neighbour.j;
        if j < inputs.first_ghost && j != i {
            let (rho, n) = (inputs.density, inputs.number_density);
            sums.diffusion += 2.0 * (rho[i] - rho[j]) * neighbour.gradient_over_r / n[j];
        }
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
        let term = DensityDiffusion { coefficient: 0.1, smoothing_length: 2.0 * dx, sound_speed: vec![20.0] };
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
                    let neighbour = Neighbour { j, r_ij, r2, gradient_over_r: kernel.derivative_over_r(r2.sqrt()) };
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
}
