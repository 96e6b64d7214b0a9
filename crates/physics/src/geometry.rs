//! Pair geometry: for every pair of a neighbour list, the displacement r_ij and
//! (∂W/∂r)/r, computed once per step and shared by the continuity equation, the
//! pressure and the viscous terms (∇_i W_ij = r_ij (∂W/∂r)/r).

use rayon::prelude::*;
use sph_core::{Real, Space, Vector};
use sph_neighbours::NeighbourLists;

use crate::kernel::Kernel;

/// Arrays aligned with `lists.indices`.
#[derive(Clone, Debug, Default)]
pub struct PairGeometry<const D: usize> {
    /// r_ij = x_i − x_j (minimum image), m.
    pub displacement: Vec<Vector<D>>,
    /// (∂W/∂r)/r at |r_ij|, 1/m^(D+2).
    pub gradient_over_r: Vec<Real>,
}

impl<const D: usize> PairGeometry<D> {
    pub fn new(positions: &[Vector<D>], lists: &NeighbourLists, kernel: &Kernel<D>, space: &Space<D>) -> Self {
        let rows = lists.offsets.len() - 1;
        let per_row: Vec<(Vec<Vector<D>>, Vec<Real>)> = (0..rows)
            .into_par_iter()
            .with_min_len(64)
            .map(|i| {
                let near = lists.of(i);
                let mut displacement = Vec::with_capacity(near.len());
                let mut gradient_over_r = Vec::with_capacity(near.len());
                for &j in near {
                    let r_ij = space.delta(&positions[i], &positions[j as usize]);
                    gradient_over_r.push(kernel.derivative_over_r(r_ij.norm()));
                    displacement.push(r_ij);
                }
                (displacement, gradient_over_r)
            })
            .collect();
        let mut geometry = PairGeometry {
            displacement: Vec::with_capacity(lists.pair_count()),
            gradient_over_r: Vec::with_capacity(lists.pair_count()),
        };
        for (d, g) in per_row {
            geometry.displacement.extend_from_slice(&d);
            geometry.gradient_over_r.extend_from_slice(&g);
        }
        geometry
    }
}
