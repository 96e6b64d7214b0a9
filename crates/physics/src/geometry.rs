//! Pair geometry: for every pair of a neighbour list, (∂W/∂r)/r, computed once per
//! step and shared by the continuity equation, the pressure and the viscous terms
//! (∇_i W_ij = r_ij (∂W/∂r)/r). The displacement r_ij is recomputed where it is used:
//! storing it cost more memory traffic (16 bytes per pair, written once and read in
//! every pass) than the subtraction it saves.
//!
//! Lists may hold pairs beyond the kernel support (a Verlet skin): those get
//! (∂W/∂r)/r = 0 and [`Pairs::of`] skips them by distance, with the test the
//! neighbour search itself applies (|r_ij|² < support²), so every sum sees exactly
//! the pairs a list of the support alone would hold.

use rayon::prelude::*;
use sph_core::{Real, Space, Vector};
use sph_neighbours::NeighbourLists;

use crate::kernel::Kernel;

/// (∂W/∂r)/r at |r_ij| of every pair, aligned with `lists.indices`, 1/m^(D+2).
#[derive(Clone, Debug, Default)]
pub struct PairGeometry {
    pub gradient_over_r: Vec<Real>,
}

impl PairGeometry {
    /// The geometry of every pair of `lists` over `positions`.
    pub fn new<const D: usize>(
        positions: &[Vector<D>],
        lists: &NeighbourLists,
        kernel: &Kernel<D>,
        space: &Space<D>,
    ) -> Self {
        let mut geometry = PairGeometry::default();
        geometry.update(positions, lists, kernel, space);
        geometry
    }

    /// Recomputes (∂W/∂r)/r of every pair at the current `positions` (0 beyond the
    /// support), in parallel, reusing the buffer; returns how many pairs lie within
    /// the support (self pairs included).
    pub fn update<const D: usize>(
        &mut self,
        positions: &[Vector<D>],
        lists: &NeighbourLists,
        kernel: &Kernel<D>,
        space: &Space<D>,
    ) -> usize {
        const ROWS: usize = 256;
        let support2 = kernel.support_radius() * kernel.support_radius();
        let rows = lists.offsets.len() - 1;
        self.gradient_over_r.resize(lists.indices.len(), 0.0);
        // Disjoint slices of the output, one per chunk of rows.
        let mut pieces = Vec::with_capacity(rows.div_ceil(ROWS));
        let mut rest = self.gradient_over_r.as_mut_slice();
        for start in (0..rows).step_by(ROWS) {
            let end = (start + ROWS).min(rows);
            let (piece, tail) = rest.split_at_mut(lists.offsets[end] - lists.offsets[start]);
            pieces.push((start..end, piece));
            rest = tail;
        }
        pieces
            .into_par_iter()
            .map(|(range, piece)| {
                let base = lists.offsets[range.start];
                let mut within = 0;
                for i in range {
                    let x_i = positions[i];
                    for k in lists.offsets[i]..lists.offsets[i + 1] {
                        let r = space.delta(&x_i, &positions[lists.indices[k] as usize]);
                        let d2 = r.norm_squared();
                        piece[k - base] = if d2 < support2 {
                            within += 1;
                            kernel.derivative_over_r(d2.sqrt())
                        } else {
                            0.0
                        };
                    }
                }
                within
            })
            .sum()
    }

    /// The pairs of `lists` with their geometry, over the positions the lists were built from.
    pub fn view<'a, const D: usize>(
        &'a self,
        positions: &'a [Vector<D>],
        lists: &'a NeighbourLists,
        kernel: &Kernel<D>,
        space: &'a Space<D>,
    ) -> Pairs<'a, D> {
        debug_assert_eq!(self.gradient_over_r.len(), lists.indices.len());
        let support2 = kernel.support_radius() * kernel.support_radius();
        Pairs { positions, lists, space, gradient_over_r: &self.gradient_over_r, support2 }
    }
}

/// Neighbour lists with their pair geometry: what a gather loop iterates.
#[derive(Clone, Copy)]
pub struct Pairs<'a, const D: usize> {
    pub positions: &'a [Vector<D>],
    pub lists: &'a NeighbourLists,
    pub space: &'a Space<D>,
    pub gradient_over_r: &'a [Real],
    /// Squared kernel support, m².
    pub support2: Real,
}

impl<'a, const D: usize> Pairs<'a, D> {
    /// (j, r_ij, (∂W/∂r)/r) for every neighbour j of `i` within the kernel support
    /// (itself included), in list order.
    #[inline]
    pub fn of(&self, i: usize) -> impl Iterator<Item = (usize, Vector<D>, Real)> + 'a {
        let range = self.lists.offsets[i]..self.lists.offsets[i + 1];
        let (positions, space, support2) = (self.positions, self.space, self.support2);
        let x_i = positions[i];
        self.lists.indices[range.clone()]
            .iter()
            .zip(&self.gradient_over_r[range])
            .map(move |(&j, &g)| (j as usize, space.delta(&x_i, &positions[j as usize]), g))
            .filter(move |(_, r, _)| r.norm_squared() < support2)
    }
}
