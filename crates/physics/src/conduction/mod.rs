//! Heat conduction: the paper's NForm (eq. 6) and the standard form (eq. 7), one
//! module each, with the harmonic-mean pair conductivity of eq. 5 (or the arithmetic
//! sum of eq. 4 for comparison).
//!
//! Both forms are written as dT_i/dt = 1/(m_i c_i) Σ_j C_ij (T_i − T_j) with a
//! symmetric pair coefficient C_ij = C_ji ≤ 0:
//! - [`nform`] (eq. 6): C_ij = K_ij F_ij / (n_i n_j);
//! - [`standard`] (eq. 7): C_ij = m_i m_j K_ij F_ij / (ρ_i ρ_j), ρ_i = Σ_j m_j W_ij;
//!
//! where F_ij = r_ij·∇_i W_ij / (|r_ij|² + η²) (Brookshaw 1985 Laplacian; Cleary &
//! Monaghan 1999; η defaults to 0, see [`brookshaw_factor`]) and K_ij the pair
//! conductivity. The two coincide when all masses are equal, since then ρ_i = m n_i.
//! Symmetry of C_ij makes every pair exchange equal and opposite, so energy is
//! conserved to rounding.
//!
//! A scene whose particles never move assembles C_ij once, or computes it at each use
//! where the case asks for no stored pairs ([`operator`]). A moving fluid computes C_ij in its interaction pass
//! ([`Conduction`] is an [`InteractionTerm`]): each step's coefficients are used once,
//! so assembling them (an allocation and a write and a read per pair) would cost more
//! than it saves.

mod computed;
pub mod nform;
pub mod operator;
pub mod standard;

use sph_core::{ConductionForm, ConductivityMean, Real};

pub use operator::{ConductionInputs, ConductionOperator};

use crate::harmonic_mean;
use crate::kernel::Kernel;
use crate::terms::{InteractionInputs, InteractionSums, InteractionTerm, Neighbour};

/// Pair conductivity K_ij in W/(m °C), standing for (κ_i + κ_j) in eq. 4.
///
/// Harmonic (eq. 5, Cleary & Monaghan 1999): 4 κ_i κ_j / (κ_i + κ_j), defined as
/// 0 when κ_i + κ_j = 0 so adiabatic ghosts (κ = 0) give zero flux, never NaN.
#[inline]
pub fn pair_conductivity(mean: ConductivityMean, kappa_i: Real, kappa_j: Real) -> Real {
    match mean {
        ConductivityMean::Harmonic => harmonic_mean(kappa_i, kappa_j),
        ConductivityMean::Arithmetic => kappa_i + kappa_j,
    }
}

/// The geometric factor F_ij = r_ij·∇_i W_ij / (|r_ij|² + η²), in 1/m^(D+2), with
/// η² = `regularisation` · h². Symmetric in i and j and never positive.
///
/// Morris et al. (1997) add η² = 0.01 h² to keep the denominator from vanishing.
/// The three kernels here have ∂W/∂r ∝ r near 0, so with η = 0 the factor is
/// (∂W/∂r)/r, bounded everywhere, and is evaluated without dividing by r. A
/// regularisation proportional to h is not harmless: it lowers the effective
/// conductivity by a fixed fraction that refinement never removes (−0.83 % for
/// the quintic spline at h = 1.5 dx, −2.3 °C at the paper's plate probe).
#[inline]
pub fn brookshaw_factor<const D: usize>(kernel: &Kernel<D>, r: Real, regularisation: Real) -> Real {
    regularised(kernel.derivative_over_r(r), || r, kernel.smoothing_length, regularisation)
}

/// F_ij from (∂W/∂r)/r = `over_r`; the distance is asked for only when η > 0.
#[inline(always)]
fn regularised(over_r: Real, distance: impl FnOnce() -> Real, h: Real, regularisation: Real) -> Real {
    if regularisation == 0.0 {
        over_r
    } else {
        let r = distance();
        over_r * r * r / (r * r + regularisation * h * h)
    }
}

/// The conduction model of a scene: the form, the pair conductivity and η².
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conduction {
    pub form: ConductionForm,
    pub mean: ConductivityMean,
    /// η²/h² in the Brookshaw denominator |r|² + η² (see [`brookshaw_factor`]).
    pub regularisation: Real,
}

/// One particle of a pair, as the pair coefficient sees it.
#[derive(Clone, Copy, Debug, Default)]
pub struct Side {
    /// κ, W/(m °C).
    pub conductivity: Real,
    /// n, 1/m^D (NForm).
    pub number_density: Real,
    /// m, kg (standard form).
    pub mass: Real,
    /// ρ = Σ_j m_j W_ij, kg/m^D (standard form).
    pub density: Real,
}

impl Conduction {
    /// C_ij for a pair at distance `r`, W/°C (2D: W/(m °C)), per the form (module docs).
    #[inline]
    pub fn coefficient<const D: usize>(&self, kernel: &Kernel<D>, r: Real, i: &Side, j: &Side) -> Real {
        self.coefficient_from(|| brookshaw_factor(kernel, r, self.regularisation), i, j)
    }

    /// C_ij for a neighbour of the interaction pass, from the (∂W/∂r)/r its loop already
    /// holds where it has one (the same bits as [`Self::coefficient`] at |r_ij|).
    #[inline(always)]
    fn neighbour_coefficient<const D: usize>(&self, kernel: &Kernel<D>, n: &Neighbour<D>, i: &Side, j: &Side) -> Real {
        self.coefficient_from(
            || {
                let over_r = n.unweighted_gradient_over_r(kernel);
                regularised(over_r, || n.r_ij.norm(), kernel.smoothing_length, self.regularisation)
            },
            i,
            j,
        )
    }

    /// C_ij from the pair's Brookshaw factor, evaluated only for a conducting pair.
    #[inline(always)]
    fn coefficient_from(&self, factor: impl FnOnce() -> Real, i: &Side, j: &Side) -> Real {
        let k = pair_conductivity(self.mean, i.conductivity, j.conductivity);
        if k == 0.0 {
            return 0.0;
        }
        let f = factor();
        match self.form {
            ConductionForm::Nform => nform::coefficient(k, f, i.number_density, j.number_density),
            ConductionForm::Standard => standard::coefficient(k, f, i.mass, j.mass, i.density, j.density),
        }
    }

    /// The diffusion limit of the explicit step, C h² ρ c / κ, s: the viscous-diffusion
    /// limit of Morris, Fox & Zhu (1997), Δt ≤ 0.125 h²/ν, with ν replaced by the thermal
    /// diffusivity κ/(ρ c); `number` is C (`time.diffusion_number`).
    pub fn diffusion_limit(number: Real, h: Real, density: Real, heat_capacity: Real, conductivity: Real) -> Real {
        number * h * h * density * heat_capacity / conductivity
    }
}

/// The heat into one particle, W (2D: W/m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RowHeat {
    /// q_i = Σ_j C_ij (T_i − T_j) (C_ij ≤ 0: heat runs from hot to cold).
    pub total: Real,
    /// The part of `total` from wall ghosts.
    pub from_walls: Real,
    /// The part of `total` through each fixed-temperature face.
    pub faces: [Real; 6],
}

// SAFETY: seven f64, no padding.
unsafe impl sph_core::Plain for RowHeat {}

impl RowHeat {
    /// Adds the flow from neighbour `j`, booking a ghost's part to the walls and its face.
    #[inline]
    pub fn add(&mut self, flow: Real, ghost: bool, face: Option<u8>) {
        self.total += flow;
        if ghost {
            self.from_walls += flow;
            if let Some(face) = face {
                self.faces[face as usize] += flow;
            }
        }
    }
}

impl<const D: usize> InteractionTerm<D> for Conduction {
    type Own = (Side, Real);
    const HEAT: bool = true;
    #[inline(always)]
    fn particle(&self, inputs: &InteractionInputs<'_, D>, i: usize) -> (Side, Real) {
        (side(inputs, i), inputs.temperature[i])
    }
    /// The same sums as [`operator::StaticConduction::heat_rates`] over an operator whose
    /// ghost columns are scaled by the ghosts' weights, in the order of the pass's lists.
    #[inline(always)]
    fn pair(
        &self,
        (own, t_i): &(Side, Real),
        inputs: &InteractionInputs<'_, D>,
        _: usize,
        neighbour: &Neighbour<D>,
        sums: &mut InteractionSums<D>,
    ) {
        let j = neighbour.j;
        let mut c = self.neighbour_coefficient(inputs.kernel, neighbour, own, &side(inputs, j));
        let ghost = j >= inputs.first_ghost;
        let face = if ghost {
            let g = j - inputs.first_ghost;
            c *= inputs.ghost_weight[g];
            inputs.heat_face[g]
        } else {
            None
        };
        sums.heat.add(c * (t_i - inputs.temperature[j]), ghost, face);
    }
}

#[inline(always)]
fn side<const D: usize>(inputs: &InteractionInputs<'_, D>, i: usize) -> Side {
    Side {
        conductivity: inputs.thermal_conductivity[i],
        number_density: inputs.number_density[i],
        mass: inputs.mass[i],
        density: inputs.conduction_density[i],
    }
}

#[cfg(test)]
mod tests {
    use super::operator::pair_coefficient;
    use super::*;
    use crate::density::{mass_density, number_density};
    use sph_core::KernelChoice;
    use sph_core::{Space, Vector};
    use sph_neighbours::neighbour_lists;

    #[test]
    fn harmonic_mean_is_zero_for_adiabatic_pairs_and_never_nan() {
        assert_eq!(pair_conductivity(ConductivityMean::Harmonic, 0.0, 0.0), 0.0);
        assert_eq!(pair_conductivity(ConductivityMean::Harmonic, 0.0, 52.0), 0.0);
        assert_eq!(pair_conductivity(ConductivityMean::Harmonic, 52.0, 52.0), 104.0);
        let h = pair_conductivity(ConductivityMean::Harmonic, 1.0, 100.0);
        assert!((h - 400.0 / 101.0).abs() < 1e-12);
        assert_eq!(pair_conductivity(ConductivityMean::Arithmetic, 1.0, 100.0), 101.0);
    }

    /// q_i = Σ_j C_ij (T_i − T_j) of every row of `op`.
    fn heat_rates(op: &ConductionOperator, temperature: &[Real]) -> Vec<Real> {
        (0..op.rows()).map(|i| op.row(i).map(|(j, c)| c * (temperature[i] - temperature[j])).sum()).collect()
    }

    /// A disordered 3D cloud with two materials and unequal masses.
    fn cloud() -> (Vec<Vector<3>>, Vec<Real>, Vec<Real>, Vec<Real>) {
        let mut rng = fastrand::Rng::with_seed(11);
        let n = 400;
        let positions: Vec<Vector<3>> = (0..n).map(|_| Vector::<3>::from_fn(|_, _| rng.f64())).collect();
        let mass: Vec<Real> = (0..n).map(|_| 0.5 + rng.f64()).collect();
        let kappa: Vec<Real> = (0..n).map(|i| if i % 3 == 0 { 0.0 } else { 1.0 + 99.0 * rng.f64() }).collect();
        let temperature: Vec<Real> = (0..n).map(|_| 100.0 * rng.f64()).collect();
        (positions, mass, kappa, temperature)
    }

    #[test]
    fn pair_exchange_is_antisymmetric_and_conserves_energy() {
        let (positions, mass, kappa, temperature) = cloud();
        let kernel = Kernel::<3>::new(KernelChoice::WendlandC2, 0.12);
        let lists = neighbour_lists(&positions, positions.len(), kernel.support_radius());
        let n = number_density(&positions, &lists, &kernel);
        let rho = mass_density(&positions, &mass, &lists, &kernel);
        for form in [ConductionForm::Nform, ConductionForm::Standard] {
            let inputs = ConductionInputs {
                positions: &positions,
                mass: &mass,
                thermal_conductivity: &kappa,
                number_density: &n,
                mass_density: &rho,
                conduction: Conduction { form, mean: ConductivityMean::Harmonic, regularisation: 0.01 },
                space: Space::open(),
            };
            for i in 0..positions.len() {
                for &j in lists.of(i) {
                    let j = j as usize;
                    if i == j {
                        continue;
                    }
                    let cij = pair_coefficient(&inputs, &kernel, i, j);
                    let cji = pair_coefficient(&inputs, &kernel, j, i);
                    // Heat into i from j equals heat out of j into i.
                    let qij = cij * (temperature[i] - temperature[j]);
                    let qji = cji * (temperature[j] - temperature[i]);
                    assert!((qij + qji).abs() <= 1e-12 * qij.abs().max(1e-300), "{form:?} {i} {j}");
                    assert!(cij <= 0.0 && cij.is_finite());
                }
            }
            let q = heat_rates(&ConductionOperator::assemble(&inputs, &lists, &kernel), &temperature);
            let total: Real = q.iter().sum();
            let scale: Real = q.iter().map(|v| v.abs()).sum();
            assert!(total.abs() < 1e-12 * scale, "{form:?}: net heat {total} of {scale}");
            // Heat flows from hot to cold: the hottest particle loses heat.
            let hottest = (0..positions.len())
                .filter(|&i| kappa[i] > 0.0)
                .max_by(|&a, &b| temperature[a].total_cmp(&temperature[b]))
                .unwrap();
            assert!(q[hottest] <= 0.0);
        }
    }

    #[test]
    fn forms_agree_when_masses_are_equal() {
        let (positions, _, kappa, temperature) = cloud();
        let mass = vec![0.37; positions.len()];
        let kernel = Kernel::<3>::new(KernelChoice::QuinticSpline, 0.08);
        let lists = neighbour_lists(&positions, positions.len(), kernel.support_radius());
        let n = number_density(&positions, &lists, &kernel);
        let rho = mass_density(&positions, &mass, &lists, &kernel);
        let rates = |form| {
            let inputs = ConductionInputs {
                positions: &positions,
                mass: &mass,
                thermal_conductivity: &kappa,
                number_density: &n,
                mass_density: &rho,
                conduction: Conduction { form, mean: ConductivityMean::Harmonic, regularisation: 0.01 },
                space: Space::open(),
            };
            heat_rates(&ConductionOperator::assemble(&inputs, &lists, &kernel), &temperature)
        };
        let (a, b) = (rates(ConductionForm::Nform), rates(ConductionForm::Standard));
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() <= 1e-12 * x.abs().max(1e-9));
        }
    }
}
