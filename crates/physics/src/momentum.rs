//! Momentum in the particle-number-density form (Hu & Adams 2006; Tartakovsky &
//! Meakin 2005):
//!
//! m_i dv_i/dt = −Σ_j (p_i/n_i² + p_j/n_j²) ∇_i W_ij
//!             + Σ_j [μ_ij/(n_i n_j)] v_ij (r_ij·∇_i W_ij)/(|r_ij|² + η²) + m_i g,
//!
//! with the laminar viscosity of Morris, Fox & Zhu (1997) rewritten with ρ = m n,
//! the inter-particle viscosity μ_ij the harmonic mean 4μ_iμ_j/(μ_i+μ_j)
//! (= μ_i + μ_j for equal viscosities, as in Morris) and η² = 0.01 h² by default.
//! The pressure term is the exact gradient of Σ_i m_i e(ρ_i) with ρ_i = m_i n_i,
//! so with the kinetic energy it conserves energy (up to time stepping).
//! Both pair terms are antisymmetric in i and j bit for bit: a gather loop that
//! computes each pair twice still conserves momentum to rounding.
//!
//! Optional, off unless a case asks for it: Monaghan's (1992) artificial viscosity
//! between fluid particles, m_i dv_i/dt −= Σ_j m_i m_j Π_ij ∇_i W_ij with
//! Π_ij = −ᾱ_ij c̄_ij h μ_ij / ρ̄_ij for approaching pairs (v_ij·r_ij < 0), ᾱ_ij the
//! mean of the two particles' α (constant, or each particle's own under the switch
//! of Morris & Monaghan 1997),
//! μ_ij = h v_ij·r_ij/(|r_ij|² + 0.01 h²); its dissipation heats both particles equally.
//! Wall ghosts take part as resting particles (the fluid's own α and c), so fluid
//! running into a wall is damped like fluid running into fluid.

use rayon::prelude::*;
use sph_core::{Real, Vector};
use sph_neighbours::Space;

use crate::conduction::pair_conductivity;
#[cfg(test)]
use crate::geometry::PairGeometry;
use crate::geometry::Pairs;
use crate::kernel::Kernel;

/// Per-particle state the momentum equation reads.
pub struct MomentumInputs<'a, const D: usize> {
    pub positions: &'a [Vector<D>],
    /// Velocity, m/s; for wall ghosts the velocity the viscous term sees (no-slip ghosts).
    pub velocity: &'a [Vector<D>],
    pub mass: &'a [Real],
    /// n_i, 1/m^D (wall ghosts: from their extrapolated pressure through the inverse EOS).
    pub number_density: &'a [Real],
    /// Pa.
    pub pressure: &'a [Real],
    /// p/n² of every particle, Pa m^(2D) (the pressure term's per-particle factor,
    /// computed once per particle instead of once per pair): [`pressure_terms`].
    pub pressure_term: &'a [Real],
    /// Dynamic viscosity μ, Pa s.
    pub viscosity: &'a [Real],
    /// Whether particle j's velocity enters the viscous term (false: free-slip ghost).
    pub viscous: &'a [bool],
    pub space: Space<D>,
    /// η²/h² of the viscous denominator.
    pub regularisation: Real,
    /// Particles from this index on are wall ghosts (at rest in the lab frame).
    pub first_ghost: usize,
    /// Monaghan's artificial viscosity α of each fluid particle (empty: off), applied
    /// between fluid particles with the pair mean.
    pub artificial_viscosity: &'a [Real],
    /// Sound speed of every fluid particle, m/s (read only when α > 0).
    pub sound_speed: &'a [Real],
    /// ρ of every particle, kg/m^D (read only when α > 0).
    pub density: &'a [Real],
}

/// What the gather loop returns for one particle.
#[derive(Clone, Copy, Debug)]
pub struct ParticleForces<const D: usize> {
    /// Pressure and viscous acceleration (no body force), m/s².
    pub acceleration: Vector<D>,
    /// Viscous heating power (dissipated kinetic energy) into this particle, W (2D: W/m).
    pub viscous_heating: Real,
    /// The non-conservative part of the wall ghosts' pressure force on this particle
    /// (the p_w/n_w² half), N (2D: N/m). Adami's extrapolated wall pressure is not
    /// derived from an energy, so through it fixed walls do net work.
    pub wall_force: Vector<D>,
    /// Distance to the nearest other particle, m.
    pub nearest: Real,
    /// Index of that particle.
    pub nearest_index: usize,
}

impl<const D: usize> Default for ParticleForces<D> {
    fn default() -> Self {
        ParticleForces {
            acceleration: Vector::<D>::zeros(),
            viscous_heating: 0.0,
            wall_force: Vector::<D>::zeros(),
            nearest: Real::INFINITY,
            nearest_index: 0,
        }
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

/// p/n² of every particle into `out` (resized), in parallel.
pub fn pressure_terms(pressure: &[Real], number_density: &[Real], out: &mut Vec<Real>) {
    out.resize(pressure.len(), 0.0);
    out.par_iter_mut().with_min_len(4096).enumerate().for_each(|(i, t)| {
        let n = number_density[i];
        *t = pressure[i] / (n * n);
    });
}

/// Forces on particles `0..out.len()` (gather, parallel, deterministic), with the
/// neighbour lists and their pair geometry (`crate::geometry::PairGeometry`) in `pairs`.
pub fn forces<const D: usize>(
    inputs: &MomentumInputs<'_, D>,
    pairs: &Pairs<'_, D>,
    kernel: &Kernel<D>,
    out: &mut [ParticleForces<D>],
) {
    let h = kernel.smoothing_length;
    let h2 = h * h;
    let eta2 = inputs.regularisation * h2;
    let alpha = inputs.artificial_viscosity;
    let viscous_av = !alpha.is_empty();
    out.par_iter_mut().enumerate().with_min_len(64).for_each(|(i, f)| {
        let (ni, mui) = (inputs.number_density[i], inputs.viscosity[i]);
        let pi_term = inputs.pressure_term[i];
        // Most pairs are of one material: their mean viscosity is computed once.
        let mu_same = pair_conductivity(sph_core::ConductivityMean::Harmonic, mui, mui);
        let mut force = Vector::<D>::zeros();
        let mut heating = 0.0;
        let mut wall_force = Vector::<D>::zeros();
        let (mut nearest2, mut nearest_index) = (Real::INFINITY, i);
        for (j, r_ij, g) in pairs.of(i) {
            let r_ij = &r_ij;
            if j == i {
                continue;
            }
            let r2 = r_ij.norm_squared();
            if r2 < nearest2 {
                (nearest2, nearest_index) = (r2, j);
            }
            let nj = inputs.number_density[j];
            let pj_term = inputs.pressure_term[j];
            // −(p_i/n_i² + p_j/n_j²) ∇_i W_ij with ∇_i W_ij = r_ij (∂W/∂r)/r.
            force += pressure_pair_force(r_ij, g, pi_term, pj_term);
            if j >= inputs.first_ghost {
                // The p_i/n_i² half is the gradient of Σ m e(ρ) (n_i counts the ghosts);
                // the ghost's own p_w/n_w² half comes from no energy and does net work.
                wall_force -= r_ij * (pj_term * g);
            }
            if viscous_av {
                // Walls take part at rest (their ghosts' velocities mirror the fluid's for
                // the viscous term; for compression the wall itself is what the fluid meets),
                // with the fluid particle's α and sound speed; a resting wall does no work,
                // so all the dissipation heats the fluid particle.
                let wall = j >= inputs.first_ghost;
                let v_ij = if wall { inputs.velocity[i] } else { inputs.velocity[i] - inputs.velocity[j] };
                let approach = v_ij.dot(r_ij);
                if approach < 0.0 {
                    let mu_ij = h * approach / (r2 + 0.01 * h2);
                    let (c, a) = if wall {
                        (inputs.sound_speed[i], alpha[i])
                    } else {
                        (0.5 * (inputs.sound_speed[i] + inputs.sound_speed[j]), 0.5 * (alpha[i] + alpha[j]))
                    };
                    let rho = 0.5 * (inputs.density[i] + inputs.density[j]);
                    let pi_ij = -a * c * mu_ij / rho;
                    let pair = inputs.mass[i] * inputs.mass[j] * pi_ij * g;
                    force -= r_ij * pair;
                    // Power lost: m_i m_j Π_ij (v_ij·∇_i W_ij) ≥ 0; half to each side of a fluid pair.
                    heating += if wall { pair * approach } else { 0.5 * pair * approach };
                }
            }
            if inputs.viscous[j] {
                let muj = inputs.viscosity[j];
                let mu = if muj == mui {
                    mu_same
                } else {
                    pair_conductivity(sph_core::ConductivityMean::Harmonic, mui, muj)
                };
                // F_ij = r·∇W/(r² + η²) ≤ 0, written as (∂W/∂r / r)·r²/(r² + η²).
                let f_ij = g * r2 / (r2 + eta2);
                let coefficient = mu * f_ij / (ni * nj);
                let v_ij = inputs.velocity[i] - inputs.velocity[j];
                force += v_ij * coefficient;
                heating -= if j < inputs.first_ghost {
                    // The pair loses −coefficient |v_ij|² of kinetic energy; each side takes half.
                    0.5 * coefficient * v_ij.norm_squared()
                } else {
                    // A resting wall does no work: all the friction work on i becomes i's heat.
                    coefficient * v_ij.dot(&inputs.velocity[i])
                };
            }
        }
        *f = ParticleForces {
            acceleration: force / inputs.mass[i],
            viscous_heating: heating,
            wall_force,
            nearest: nearest2.sqrt(),
            nearest_index,
        };
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::number_density;
    use sph_core::KernelChoice;
    use sph_neighbours::neighbour_lists_in;

    #[test]
    fn pair_forces_are_antisymmetric_and_conserve_momentum_bit_for_bit_in_sum() {
        let mut rng = fastrand::Rng::with_seed(3);
        let n = 500;
        let space =
            Space::<2> { min: Vector::<2>::zeros(), length: Vector::<2>::new(1.0, 1.0), periodic: [true, true] };
        let positions: Vec<Vector<2>> = (0..n).map(|_| Vector::<2>::new(rng.f64(), rng.f64())).collect();
        let velocity: Vec<Vector<2>> = (0..n).map(|_| Vector::<2>::new(rng.f64() - 0.5, rng.f64() - 0.5)).collect();
        let mass: Vec<Real> = (0..n).map(|_| 1.0 + rng.f64()).collect();
        let kernel = Kernel::<2>::new(KernelChoice::QuinticSpline, 0.04);
        let lists = neighbour_lists_in(&positions, n, kernel.support_radius(), space);
        let nd = number_density(&positions, &lists, &kernel);
        let pressure: Vec<Real> = (0..n).map(|_| rng.f64() * 100.0 - 20.0).collect();
        let viscosity: Vec<Real> = (0..n).map(|_| 0.1 + rng.f64()).collect();
        let mut pressure_term = Vec::new();
        pressure_terms(&pressure, &nd, &mut pressure_term);
        let inputs = MomentumInputs {
            positions: &positions,
            velocity: &velocity,
            mass: &mass,
            number_density: &nd,
            pressure: &pressure,
            pressure_term: &pressure_term,
            viscosity: &viscosity,
            viscous: &vec![true; n],
            space,
            regularisation: 0.01,
            first_ghost: n,
            artificial_viscosity: &(0..n).map(|k| 0.1 + 0.001 * k as Real).collect::<Vec<Real>>(),
            sound_speed: &vec![10.0; n],
            density: &nd,
        };
        let mut out = vec![ParticleForces::default(); n];
        let geometry = PairGeometry::new(&positions, &lists, &kernel, &space);
        forces(&inputs, &geometry.view(&positions, &lists, &kernel, &space), &kernel, &mut out);
        let total: Vector<2> = (0..n).map(|i| out[i].acceleration * mass[i]).sum();
        let scale: Real = (0..n).map(|i| (out[i].acceleration * mass[i]).norm()).sum();
        assert!(total.norm() < 1e-13 * scale, "net force {total:?} of {scale}");
        // Pairwise: the pressure pair force of (i, j) is exactly minus that of (j, i).
        for i in 0..n {
            for &j in lists.of(i) {
                let j = j as usize;
                let rij = space.delta(&positions[i], &positions[j]);
                let rji = space.delta(&positions[j], &positions[i]);
                let (ti, tj) = (pressure[i] / (nd[i] * nd[i]), pressure[j] / (nd[j] * nd[j]));
                let fij = pressure_pair_force(&rij, kernel.derivative_over_r(rij.norm()), ti, tj);
                let fji = pressure_pair_force(&rji, kernel.derivative_over_r(rji.norm()), tj, ti);
                assert_eq!(fij, -fji);
            }
        }
        // Viscosity only dissipates.
        assert!(out.iter().all(|f| f.viscous_heating >= 0.0));
    }
}
