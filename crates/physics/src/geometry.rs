//! Pair geometry: for every pair of a neighbour list, (∂W/∂r)/r, computed once per
//! step by the neighbour search and shared by the continuity equation, the pressure
//! and the viscous terms (∇_i W_ij = r_ij (∂W/∂r)/r). The displacement r_ij is
//! recomputed where it is used: storing it cost more memory traffic (16 bytes per
//! pair, written once and read in every pass) than the subtraction it saves.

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
        let rows = lists.offsets.len() - 1;
        let gradient_over_r = (0..rows)
            .into_par_iter()
            .flat_map_iter(|i| {
                lists
                    .of(i)
                    .iter()
                    .map(move |&j| kernel.derivative_over_r(space.delta(&positions[i], &positions[j as usize]).norm()))
            })
            .collect();
        PairGeometry { gradient_over_r }
    }

    /// The pairs of `lists` with their geometry, over the positions the lists were built from.
    pub fn view<'a, const D: usize>(
        &'a self,
        positions: &'a [Vector<D>],
        lists: &'a NeighbourLists,
        space: &'a Space<D>,
    ) -> Pairs<'a, D> {
        debug_assert_eq!(self.gradient_over_r.len(), lists.indices.len());
        Pairs { positions, lists, space, gradient_over_r: &self.gradient_over_r }
    }
}

/// Neighbour lists with their pair geometry: what a gather loop iterates.
#[derive(Clone, Copy)]
pub struct Pairs<'a, const D: usize> {
    pub positions: &'a [Vector<D>],
    pub lists: &'a NeighbourLists,
    pub space: &'a Space<D>,
    pub gradient_over_r: &'a [Real],
}

impl<'a, const D: usize> Pairs<'a, D> {
    /// (j, r_ij, (∂W/∂r)/r) for every neighbour j of `i` (itself included), in list order.
    #[inline]
    pub fn of(&self, i: usize) -> impl Iterator<Item = (usize, Vector<D>, Real)> + 'a {
        let range = self.lists.offsets[i]..self.lists.offsets[i + 1];
        let (positions, space) = (self.positions, self.space);
        let x_i = positions[i];
        self.lists.indices[range.clone()]
            .iter()
            .zip(&self.gradient_over_r[range])
            .map(move |(&j, &g)| (j as usize, space.delta(&x_i, &positions[j as usize]), g))
    }
}
