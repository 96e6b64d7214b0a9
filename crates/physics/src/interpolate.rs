//! Sampling a particle field at an arbitrary point.
//!
//! Kernel interpolation Σ_j (A_j/n_j) W (eq. 1) smooths a field by O(h² ∇²A):
//! on the paper's plate that bias is a few °C at the probe, larger than the
//! discretisation error being measured. Probes therefore use moving least
//! squares with a quadratic basis (Lancaster & Šalkauskas 1981), exact for
//! quadratic fields, weighted by the kernel. Where the moment matrix is
//! singular (too few neighbours) the Shepard-normalised kernel mean is used.

use nalgebra::{DMatrix, DVector};
use sph_core::{Real, Vector};
use sph_neighbours::CellList;

use crate::kernel::Kernel;

/// Quadratic monomials about the sample point, scaled by h to keep the matrix well conditioned.
fn basis<const D: usize>(d: &Vector<D>, h: Real) -> Vec<Real> {
    let x: Vec<Real> = (0..D).map(|a| d[a] / h).collect();
    let mut b = Vec::with_capacity(1 + D + D * (D + 1) / 2);
    b.push(1.0);
    b.extend_from_slice(&x);
    for a in 0..D {
        for c in a..D {
            b.push(x[a] * x[c]);
        }
    }
    b
}

/// The value of `field` at `point` by kernel-weighted quadratic MLS over the
/// particles of `cells` (at the positions it was built with) within the kernel support.
/// `None` if no particle is near.
pub fn sample<const D: usize>(
    field: &[Real],
    cells: &CellList<D>,
    kernel: &Kernel<D>,
    point: &Vector<D>,
) -> Option<Real> {
    let h = kernel.smoothing_length;
    let m = 1 + D + D * (D + 1) / 2;
    let mut moment = DMatrix::<Real>::zeros(m, m);
    let mut rhs = DVector::<Real>::zeros(m);
    let (mut weight_sum, mut shepard) = (0.0, 0.0);
    cells.for_each_near(point, kernel.support_radius(), |j, r, dist| {
        let w = kernel.value(dist);
        let p = basis(&(-r), h);
        for a in 0..m {
            rhs[a] += w * p[a] * field[j];
            for c in 0..m {
                moment[(a, c)] += w * p[a] * p[c];
            }
        }
        weight_sum += w;
        shepard += w * field[j];
    });
    if weight_sum <= 0.0 {
        return None;
    }
    let fallback = shepard / weight_sum;
    // The fitted polynomial's constant term is the value at the point.
    match moment.clone().cholesky() {
        Some(chol) => {
            let coeff = chol.solve(&rhs);
            let value = coeff[0];
            Some(if value.is_finite() { value } else { fallback })
        }
        None => Some(fallback),
    }
}

/// Kernel-weighted linear least squares about a point (linear MLS): exact for
/// linear fields, so unlike the Shepard mean it is unbiased where the support is cut
/// by a wall (a Shepard mean there leans towards the interior by about ∇T h).
/// Sums are kept in a fixed (D+1)² array: this runs once per wall ghost per step.
/// `F` fields are fitted at once over the same samples (temperature and the velocity
/// components of a wall ghost's mirror point).
#[derive(Clone, Copy, Debug)]
pub struct LinearFit<const D: usize, const F: usize = 1> {
    /// Σ w b bᵀ and Σ w b f, row a holding every field's sum, with b = (1, r/scale),
    /// r = x_j − point. Rows are four wide in any dimension (lanes past D unused) and
    /// the fields run along a row, so each row's update is one contiguous multiply-add
    /// the compiler can pair into vector instructions, lane by lane with the bits of
    /// scalar code (the ghosts' fits were a third of the heated cube's step).
    moment: [[Real; 4]; 4],
    rhs: [[Real; F]; 4],
    scale: Real,
}

impl<const D: usize, const F: usize> LinearFit<D, F> {
    /// `scale` (e.g. h) keeps the moment matrix well conditioned.
    pub fn new(scale: Real) -> Self {
        LinearFit { moment: [[0.0; 4]; 4], rhs: [[0.0; F]; 4], scale }
    }

    /// Adds a sample of the fields' `values` at offset `r` = x_j − point with weight `w`.
    #[inline]
    pub fn add_all(&mut self, w: Real, r: &Vector<D>, values: [Real; F]) {
        let mut b = [1.0; 4];
        for a in 0..D {
            b[a + 1] = r[a] / self.scale;
        }
        for a in 0..=D {
            let weighted = w * b[a];
            for (sum, &value) in self.rhs[a].iter_mut().zip(&values) {
                *sum += weighted * value;
            }
            for (sum, &b_c) in self.moment[a].iter_mut().zip(&b) {
                *sum += weighted * b_c;
            }
        }
    }

    /// The fitted value of field `k` at the point; the Shepard mean where the fit is
    /// singular (samples on a line), `None` without samples.
    pub fn value_of(&self, k: usize) -> Option<Real> {
        self.values().map(|values| values[k])
    }

    /// The fitted values of all `F` fields at the point, from one elimination of the
    /// moment matrix carrying every right-hand side: each field gets the same bits
    /// [`Self::value_of`] would alone. The Shepard means where the fit is singular (or a
    /// fitted value is not finite), `None` without samples.
    pub fn values(&self) -> Option<[Real; F]> {
        let n = D + 1;
        if self.moment[0][0] <= 0.0 {
            return None;
        }
        let shepard: [Real; F] = std::array::from_fn(|k| self.rhs[0][k] / self.moment[0][0]);
        let mut m = self.moment;
        let mut v: [[Real; 4]; F] = std::array::from_fn(|k| std::array::from_fn(|a| self.rhs[a][k]));
        // Gaussian elimination with partial pivoting on the small symmetric system.
        for col in 0..n {
            let pivot = (col..n).max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs())).unwrap_or(col);
            if m[pivot][col].abs() < 1e-12 * self.moment[0][0] {
                return Some(shepard);
            }
            m.swap(col, pivot);
            for field in &mut v {
                field.swap(col, pivot);
            }
            let pivot_row = m[col];
            for row in col + 1..n {
                let f = m[row][col] / pivot_row[col];
                for (entry, &p) in m[row][col..n].iter_mut().zip(&pivot_row[col..n]) {
                    *entry -= f * p;
                }
                for field in &mut v {
                    field[row] -= f * field[col];
                }
            }
        }
        Some(std::array::from_fn(|k| {
            let mut x = [0.0; 4];
            for row in (0..n).rev() {
                let tail: Real = (row + 1..n).map(|c| m[row][c] * x[c]).sum();
                x[row] = (v[k][row] - tail) / m[row][row];
            }
            if x[0].is_finite() { x[0] } else { shepard[k] }
        }))
    }
}

impl<const D: usize> LinearFit<D, 1> {
    /// Adds a sample of one field.
    #[inline]
    pub fn add(&mut self, w: Real, r: &Vector<D>, value: Real) {
        self.add_all(w, r, [value]);
    }

    /// The fitted value at the point (see [`Self::value_of`]).
    pub fn value(&self) -> Option<Real> {
        self.value_of(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::KernelChoice;

    /// A linear field sampled on one side of a point only (a wall's mirror point):
    /// the fit is exact where the Shepard mean is off by about the gradient times h.
    #[test]
    fn linear_fit_is_exact_beside_a_wall() {
        let f = |p: &Vector<2>| 1.0 - 3.0 * p.x + 0.5 * p.y;
        let point = Vector::<2>::new(0.005, 0.3);
        let mut fit = LinearFit::<2>::new(0.02);
        let (mut sw, mut sf) = (0.0, 0.0);
        for i in 0..5 {
            for j in 0..11 {
                let x = Vector::<2>::new(0.005 + 0.01 * i as Real, 0.25 + 0.01 * j as Real);
                let w = 1.0 / (1.0 + (x - point).norm_squared() * 1e4);
                fit.add(w, &(x - point), f(&x));
                sw += w;
                sf += w * f(&x);
            }
        }
        assert!((fit.value().unwrap() - f(&point)).abs() < 1e-12);
        assert!((sf / sw - f(&point)).abs() > 1e-2);
        assert!(LinearFit::<2>::new(1.0).value().is_none());
    }

    /// Several fields through one elimination: each exact for a linear field (a wall
    /// ghost's temperature and velocity in 3D), and bit for bit what a fit of that field
    /// alone gives; samples on a line fall back to every field's Shepard mean.
    #[test]
    fn fields_fitted_together_match_each_fitted_alone() {
        let fields = [
            |p: &Vector<3>| 1.0 - 3.0 * p.x + 0.5 * p.y,
            |p: &Vector<3>| 0.2 * p.z - p.y,
            |p: &Vector<3>| 4.0 + p.x + p.y + p.z,
            |p: &Vector<3>| -7.0 * p.x * 1.5,
        ];
        let point = Vector::<3>::new(0.005, 0.3, 0.2);
        let mut together = LinearFit::<3, 4>::new(0.02);
        let mut alone: Vec<LinearFit<3>> = (0..4).map(|_| LinearFit::<3>::new(0.02)).collect();
        let mut line = LinearFit::<3, 4>::new(0.02);
        for i in 0..4 {
            for j in 0..5 {
                for k in 0..5 {
                    let x =
                        Vector::<3>::new(0.005 + 0.01 * i as Real, 0.28 + 0.01 * j as Real, 0.18 + 0.01 * k as Real);
                    let w = 1.0 / (1.0 + (x - point).norm_squared() * 1e4);
                    together.add_all(w, &(x - point), fields.map(|f| f(&x)));
                    for (fit, f) in alone.iter_mut().zip(&fields) {
                        fit.add(w, &(x - point), f(&x));
                    }
                }
            }
            let on_line = Vector::<3>::new(0.01 * i as Real, 0.0, 0.0);
            line.add_all(1.0, &on_line, [1.0, 2.0, 3.0, i as Real]);
        }
        let values = together.values().unwrap();
        for k in 0..4 {
            assert!((values[k] - fields[k](&point)).abs() < 1e-12, "field {k}: {}", values[k]);
            assert_eq!(values[k].to_bits(), alone[k].value().unwrap().to_bits(), "field {k}");
        }
        assert_eq!(line.values(), Some([1.0, 2.0, 3.0, 1.5]));
        assert!(LinearFit::<3, 4>::new(1.0).values().is_none());
    }

    #[test]
    fn quadratic_fields_are_reproduced_exactly() {
        let dx = 0.05;
        let positions: Vec<Vector<3>> = (0..12)
            .flat_map(|i| {
                (0..12).flat_map(move |j| (0..12).map(move |k| Vector::<3>::new(i as Real, j as Real, k as Real) * dx))
            })
            .collect();
        let f = |p: &Vector<3>| 3.0 + p.x - 2.0 * p.y + 5.0 * p.x * p.z + 7.0 * p.y * p.y;
        let field: Vec<Real> = positions.iter().map(f).collect();
        let kernel = Kernel::<3>::new(KernelChoice::WendlandC2, 1.5 * dx);
        let cells = CellList::build(&positions, kernel.support_radius());
        for point in [Vector::<3>::new(0.27, 0.31, 0.22), Vector::<3>::new(0.301, 0.2, 0.4)] {
            let v = sample(&field, &cells, &kernel, &point).unwrap();
            assert!((v - f(&point)).abs() < 1e-10, "{v} vs {}", f(&point));
        }
        assert!(sample(&field, &cells, &kernel, &Vector::<3>::repeat(5.0)).is_none());
    }
}
