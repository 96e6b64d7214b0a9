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
/// particles of `cells` within the kernel support. `None` if no particle is near.
pub fn sample<const D: usize>(
    positions: &[Vector<D>],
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
    cells.for_each_near(positions, point, kernel.support_radius(), |j, r, dist| {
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

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::KernelChoice;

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
            let v = sample(&positions, &field, &cells, &kernel, &point).unwrap();
            assert!((v - f(&point)).abs() < 1e-10, "{v} vs {}", f(&point));
        }
        assert!(sample(&positions, &field, &cells, &kernel, &Vector::<3>::repeat(5.0)).is_none());
    }
}
