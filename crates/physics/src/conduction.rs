//! Heat conduction: the paper's NForm (eq. 6) and the standard form (eq. 7),
//! with the harmonic-mean pair conductivity of eq. 5 (or the arithmetic sum of
//! eq. 4 for comparison).
//!
//! Both forms are written as dT_i/dt = 1/(m_i c_i) Σ_j C_ij (T_i − T_j) with a
//! symmetric pair coefficient C_ij = C_ji ≤ 0:
//! - NForm (eq. 6): C_ij = K_ij F_ij / (n_i n_j);
//! - standard (eq. 7): C_ij = m_i m_j K_ij F_ij / (ρ_i ρ_j), ρ_i = Σ_j m_j W_ij;
//!
//! where F_ij = r_ij·∇_i W_ij / (|r_ij|² + η²) (Brookshaw 1985 Laplacian;
//! Cleary & Monaghan 1999; η defaults to 0, see [`brookshaw_factor`]) and K_ij the pair conductivity. The two
//! coincide when all masses are equal, since then ρ_i = m n_i. Symmetry of
//! C_ij makes every pair exchange equal and opposite, so energy is conserved
//! to rounding.
//!
//! A scene whose particles never move assembles C_ij once
//! ([`ConductionOperator`]); each step is then one sparse product.

use rayon::prelude::*;
use sph_core::{ConductionForm, ConductivityMean, Real, Space, Vector};
use sph_neighbours::NeighbourLists;

use crate::geometry::Pairs;
use crate::kernel::Kernel;

/// Pair conductivity K_ij in W/(m °C), standing for (κ_i + κ_j) in eq. 4.
///
/// Harmonic (eq. 5, Cleary & Monaghan 1999): 4 κ_i κ_j / (κ_i + κ_j), defined as
/// 0 when κ_i + κ_j = 0 so adiabatic ghosts (κ = 0) give zero flux, never NaN.
#[inline]
pub fn pair_conductivity(mean: ConductivityMean, kappa_i: Real, kappa_j: Real) -> Real {
    match mean {
        ConductivityMean::Harmonic => {
            let sum = kappa_i + kappa_j;
            if sum > 0.0 { 4.0 * kappa_i * kappa_j / sum } else { 0.0 }
        }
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
    let over_r = kernel.derivative_over_r(r);
    if regularisation == 0.0 {
        over_r
    } else {
        let h = kernel.smoothing_length;
        over_r * r * r / (r * r + regularisation * h * h)
    }
}

/// Inputs to assemble the conduction operator for particles `0..query_count`.
pub struct ConductionInputs<'a, const D: usize> {
    pub positions: &'a [Vector<D>],
    pub mass: &'a [Real],
    pub thermal_conductivity: &'a [Real],
    /// n_i for every particle (ghosts included), 1/m^D.
    pub number_density: &'a [Real],
    /// ρ_i = Σ_j m_j W_ij for every particle, kg/m^D; used by the standard form.
    pub mass_density: &'a [Real],
    pub form: ConductionForm,
    pub mean: ConductivityMean,
    /// η²/h² in the Brookshaw denominator |r|² + η² (see [`brookshaw_factor`]).
    pub regularisation: Real,
    /// Periodic axes (minimum-image distances).
    pub space: Space<D>,
}

/// The assembled conduction operator of a static scene (CSR rows for the
/// evolving particles; columns may be ghosts).
#[derive(Clone, Debug)]
pub struct ConductionOperator {
    pub offsets: Vec<usize>,
    pub neighbours: Vec<u32>,
    /// C_ij in W/°C (2D: W/(m °C)), self pairs dropped.
    pub coefficient: Vec<Real>,
}

impl ConductionOperator {
    pub fn assemble<const D: usize>(
        inputs: &ConductionInputs<'_, D>,
        lists: &NeighbourLists,
        kernel: &Kernel<D>,
    ) -> Self {
        let rows: Vec<(Vec<u32>, Vec<Real>)> = (0..lists.offsets.len() - 1)
            .into_par_iter()
            .map(|i| {
                let mut cols = Vec::with_capacity(lists.of(i).len());
                let mut coef = Vec::with_capacity(lists.of(i).len());
                for &j in lists.of(i) {
                    let j = j as usize;
                    if j == i {
                        continue;
                    }
                    let c = pair_coefficient(inputs, kernel, i, j);
                    cols.push(j as u32);
                    coef.push(c);
                }
                (cols, coef)
            })
            .collect();
        let mut op = ConductionOperator { offsets: vec![0], neighbours: Vec::new(), coefficient: Vec::new() };
        for (cols, coef) in rows {
            op.neighbours.extend_from_slice(&cols);
            op.coefficient.extend_from_slice(&coef);
            op.offsets.push(op.neighbours.len());
        }
        op
    }

    pub fn rows(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Orders each row by column, so a static scene's repeated products read the
    /// temperature array in ascending order (cache friendly). One-time cost.
    pub fn sort_rows(&mut self) {
        for i in 0..self.rows() {
            let range = self.offsets[i]..self.offsets[i + 1];
            let mut row: Vec<(u32, Real)> = self.neighbours[range.clone()]
                .iter()
                .copied()
                .zip(self.coefficient[range.clone()].iter().copied())
                .collect();
            row.sort_unstable_by_key(|&(j, _)| j);
            for (k, (j, c)) in row.into_iter().enumerate() {
                self.neighbours[range.start + k] = j;
                self.coefficient[range.start + k] = c;
            }
        }
    }

    /// Heat flowing into each row particle, W (2D: W/m): q_i = Σ_j C_ij (T_i − T_j),
    /// and the part of it that comes from columns `first_ghost..` (the walls).
    /// Gather-style: bitwise identical for any thread count.
    pub fn heat_rates(&self, temperature: &[Real], first_ghost: usize, total: &mut [Real], from_walls: &mut [Real]) {
        total.par_iter_mut().zip(from_walls.par_iter_mut()).enumerate().for_each(|(i, (q, w))| {
            (*q, *w) = self.row_flows(i, temperature, first_ghost);
        });
    }

    /// (q_i, the part of q_i from columns `first_ghost..`) for one row.
    #[inline]
    pub fn row_flows(&self, i: usize, temperature: &[Real], first_ghost: usize) -> (Real, Real) {
        let ti = temperature[i];
        let range = self.offsets[i]..self.offsets[i + 1];
        let (mut total, mut wall) = (0.0, 0.0);
        for (&j, &c) in self.neighbours[range.clone()].iter().zip(&self.coefficient[range]) {
            let flow = c * (ti - temperature[j as usize]);
            total += flow;
            if j as usize >= first_ghost {
                wall += flow;
            }
        }
        (total, wall)
    }

    /// A forward-Euler step that is guaranteed stable, s (Gershgorin discs of
    /// dT/dt = −A T: each eigenvalue lies in a disc of centre −c_i, radius ρ_i ≤ c_i,
    /// so dt ≤ min_i 2/(c_i + ρ_i) keeps |1 + dt λ| ≤ 1). `image_of(j)` gives, for a
    /// ghost column, the material row it mirrors (T_g = 2 T_w − T_image).
    pub fn gershgorin_time_step(
        &self,
        heat_capacity_mass: &[Real],
        image_of: impl Fn(usize) -> Option<usize> + Sync,
    ) -> Real {
        (0..self.rows())
            .into_par_iter()
            .map(|i| {
                let mut centre = 0.0;
                let mut radius = 0.0;
                let range = self.offsets[i]..self.offsets[i + 1];
                for (&j, &c) in self.neighbours[range.clone()].iter().zip(&self.coefficient[range]) {
                    let j = j as usize;
                    centre += c.abs();
                    // A mirrored ghost of i itself adds to the diagonal, others to the radius.
                    match image_of(j) {
                        Some(k) if k == i => centre += c.abs(),
                        _ => radius += c.abs(),
                    }
                }
                let mc = heat_capacity_mass[i];
                if centre + radius > 0.0 { 2.0 * mc / (centre + radius) } else { Real::INFINITY }
            })
            .reduce(|| Real::INFINITY, Real::min)
    }
}

/// The heat into one particle of a moving scene, W (2D: W/m): [`heat_flows`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RowHeat {
    /// q_i = Σ_j C_ij (T_i − T_j) (C_ij ≤ 0: heat runs from hot to cold).
    pub total: Real,
    /// The part of `total` from wall ghosts.
    pub from_walls: Real,
    /// The part of `total` through each fixed-temperature face (`face_of`).
    pub faces: [Real; 6],
}

/// Heat flows of moving particles, without storing the operator: each step's
/// coefficients are used once, so assembling them (an allocation and a write and a
/// read per pair) costs more than it saves. Over the pairs within the support of
/// `pairs` (whose gradients are not read), the same sums, in the same order, as
/// [`ConductionOperator::heat_rates`] over an operator whose ghost columns are scaled by
/// `weight(j)`: C_ij = [`pair_coefficient`] · weight(j) for ghosts (j ≥ `first_ghost`).
/// `face_of(j)` names the face a ghost's heat crosses, if any. Gather-style, parallel,
/// bitwise independent of the thread count.
#[allow(clippy::too_many_arguments)]
pub fn heat_flows<const D: usize>(
    inputs: &ConductionInputs<'_, D>,
    pairs: &Pairs<'_, D>,
    kernel: &Kernel<D>,
    temperature: &[Real],
    first_ghost: usize,
    weight: impl Fn(usize) -> Real + Sync,
    face_of: impl Fn(usize) -> Option<usize> + Sync,
    out: &mut Vec<RowHeat>,
) {
    out.resize(pairs.lists.offsets.len() - 1, RowHeat::default());
    out.par_iter_mut().with_min_len(64).enumerate().for_each(|(i, row)| {
        let ti = temperature[i];
        let mut heat = RowHeat::default();
        for (j, _, _) in pairs.of(i) {
            if j == i {
                continue;
            }
            let mut c = pair_coefficient(inputs, kernel, i, j);
            if j >= first_ghost {
                c *= weight(j);
            }
            let flow = c * (ti - temperature[j]);
            heat.total += flow;
            if j >= first_ghost {
                heat.from_walls += flow;
                if let Some(face) = face_of(j) {
                    heat.faces[face] += flow;
                }
            }
        }
        *row = heat;
    });
}

/// C_ij for one pair, per the chosen form (see the module docs).
#[inline]
pub fn pair_coefficient<const D: usize>(
    inputs: &ConductionInputs<'_, D>,
    kernel: &Kernel<D>,
    i: usize,
    j: usize,
) -> Real {
    let r = inputs.space.delta(&inputs.positions[i], &inputs.positions[j]).norm();
    let k = pair_conductivity(inputs.mean, inputs.thermal_conductivity[i], inputs.thermal_conductivity[j]);
    if k == 0.0 {
        return 0.0;
    }
    let f = brookshaw_factor(kernel, r, inputs.regularisation);
    match inputs.form {
        // Eq. 6: (1/m_i) Σ_j 1/(n_i n_j) K (T_i − T_j) F, so m_i dU_i/dt carries 1/(n_i n_j).
        ConductionForm::Nform => k * f / (inputs.number_density[i] * inputs.number_density[j]),
        // Eq. 7: Σ_j m_j/(ρ_i ρ_j) K (T_i − T_j) F, so m_i dU_i/dt carries m_i m_j/(ρ_i ρ_j).
        ConductionForm::Standard => {
            k * f * inputs.mass[i] * inputs.mass[j] / (inputs.mass_density[i] * inputs.mass_density[j])
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::{mass_density, number_density};
    use sph_core::KernelChoice;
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
                form,
                mean: ConductivityMean::Harmonic,
                regularisation: 0.01,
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
            let op = ConductionOperator::assemble(&inputs, &lists, &kernel);
            let mut q = vec![0.0; positions.len()];
            op.heat_rates(&temperature, usize::MAX, &mut q, &mut vec![0.0; positions.len()]);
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
                form,
                mean: ConductivityMean::Harmonic,
                regularisation: 0.01,
                space: Space::open(),
            };
            let op = ConductionOperator::assemble(&inputs, &lists, &kernel);
            let mut q = vec![0.0; positions.len()];
            op.heat_rates(&temperature, usize::MAX, &mut q, &mut vec![0.0; positions.len()]);
            q
        };
        let (a, b) = (rates(ConductionForm::Nform), rates(ConductionForm::Standard));
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() <= 1e-12 * x.abs().max(1e-9));
        }
    }
}
