//! Pair geometry: what a gather loop sees of each neighbour.
//!
//! The displacement r_ij is recomputed where it is used: storing it cost more memory
//! traffic (16 bytes per pair, written once and read in every pass) than the
//! subtraction it saves. (∂W/∂r)/r is stored per pair ([`PairGeometry`], 8 bytes) only
//! where that saves a square root, which is what a pair costs on this hardware: where
//! the density pass reads the gradient and not the kernel value (continuity density),
//! one sweep computes it for both passes (computing it in each instead made the 20k dam
//! break 22 % slower). Where the density pass takes a square root anyway for W
//! (summation density), it computes the gradient from the same root, the interaction
//! pass computes its own, and the 8 bytes per pair are not held (the Peacock cavity at
//! 40k: 38 % less peak memory and 5 % faster on one thread).
//!
//! Lists may hold pairs beyond the kernel support (a Verlet skin): [`Pairs::of`] skips
//! them by distance, with the test the neighbour search itself applies
//! (|r_ij|² < support²), so every sum sees exactly the pairs a list of the support alone
//! would hold.

use rayon::prelude::*;
use sph_core::{Real, Space, Vector};
use sph_neighbours::NeighbourLists;

use crate::kernel::Kernel;

/// (∂W/∂r)/r at |r_ij| of every pair, aligned with the lists' entries, 1/m^(D+2); empty
/// where the scene computes it in the pass instead.
#[derive(Clone, Debug, Default)]
pub struct PairGeometry {
    pub gradient_over_r: Vec<Real>,
}

impl PairGeometry {
    /// Recomputes (∂W/∂r)/r of every pair at the current `positions` (0 beyond the
    /// support), in parallel, reusing the buffer.
    pub fn update<const D: usize>(
        &mut self,
        positions: &[Vector<D>],
        lists: &NeighbourLists,
        kernel: &Kernel<D>,
        space: &Space<D>,
    ) {
        let support2 = kernel.support_radius() * kernel.support_radius();
        self.gradient_over_r.resize(lists.pair_count(), 0.0);
        for_each_row_block(&mut self.gradient_over_r, &lists.offsets, |rows, piece, base| {
            for i in rows {
                let x_i = positions[i];
                let start = lists.offsets[i] - base;
                for (g, &j) in piece[start..].iter_mut().zip(lists.of(i)) {
                    let d2 = space.delta(&x_i, &positions[j as usize]).norm_squared();
                    *g = if d2 < support2 { kernel.derivative_over_r(d2.sqrt()) } else { 0.0 };
                }
            }
        });
    }

    /// Holds nothing: the passes compute (∂W/∂r)/r themselves.
    pub fn clear(&mut self) {
        self.gradient_over_r = Vec::new();
    }
}

/// Runs `work(rows, piece, base)` in parallel over blocks of rows, `piece` being the
/// part of `per_pair` those rows own (row i's entries are `offsets[i]..offsets[i + 1]`),
/// starting at entry `base`: how a per-pair array aligned with neighbour lists (or with
/// an operator's rows) is filled in parallel.
pub fn for_each_row_block<T: Send>(
    per_pair: &mut [T],
    offsets: &[usize],
    work: impl Fn(std::ops::Range<usize>, &mut [T], usize) + Sync,
) {
    const ROWS: usize = NeighbourLists::BLOCK;
    let rows = offsets.len().saturating_sub(1);
    let mut pieces = Vec::with_capacity(rows.div_ceil(ROWS));
    let mut rest = per_pair;
    for start in (0..rows).step_by(ROWS) {
        let end = (start + ROWS).min(rows);
        let (piece, tail) = rest.split_at_mut(offsets[end] - offsets[start]);
        pieces.push((start..end, piece));
        rest = tail;
    }
    pieces.into_par_iter().for_each(|(range, piece)| {
        let base = offsets[range.start];
        work(range, piece, base)
    });
}

/// Neighbour lists over the positions they were built for, with the stored (∂W/∂r)/r
/// where there is one: what a gather loop iterates.
#[derive(Clone, Copy)]
pub struct Pairs<'a, const D: usize> {
    pub positions: &'a [Vector<D>],
    pub lists: &'a NeighbourLists,
    pub space: &'a Space<D>,
    /// Aligned with the lists' entries, or empty.
    pub gradient_over_r: &'a [Real],
    /// Squared kernel support, m².
    pub support2: Real,
}

impl<'a, const D: usize> Pairs<'a, D> {
    /// The pairs of `lists` over `positions`, within the support of `kernel`, with the
    /// gradients of `geometry` (stored, or empty).
    pub fn new(
        positions: &'a [Vector<D>],
        lists: &'a NeighbourLists,
        kernel: &Kernel<D>,
        space: &'a Space<D>,
        geometry: &'a PairGeometry,
    ) -> Self {
        debug_assert!(geometry.gradient_over_r.is_empty() || geometry.gradient_over_r.len() == lists.pair_count());
        let support2 = kernel.support_radius() * kernel.support_radius();
        Pairs { positions, lists, space, gradient_over_r: &geometry.gradient_over_r, support2 }
    }

    /// (j, r_ij, |r_ij|²) for every neighbour j of `i` within the kernel support (itself
    /// included), in list order; r_ij = x_i − x_j (minimum image), m.
    #[inline]
    pub fn of(&self, i: usize) -> impl Iterator<Item = (usize, Vector<D>, Real)> + 'a {
        let (positions, space, support2) = (self.positions, self.space, self.support2);
        let x_i = positions[i];
        self.lists
            .of(i)
            .iter()
            .map(move |&j| {
                let r_ij = space.delta(&x_i, &positions[j as usize]);
                (j as usize, r_ij, r_ij.norm_squared())
            })
            .filter(move |&(_, _, r2)| r2 < support2)
    }

    /// As [`Pairs::of`], with the stored (∂W/∂r)/r of each pair, 1/m^(D+2) (there must
    /// be one: [`Pairs::stored`]).
    #[inline]
    pub fn with_stored_gradients(&self, i: usize) -> impl Iterator<Item = (usize, Vector<D>, Real, Real)> + 'a {
        let (positions, space, support2) = (self.positions, self.space, self.support2);
        let x_i = positions[i];
        let stored = &self.gradient_over_r[self.lists.offsets[i]..self.lists.offsets[i + 1]];
        self.lists
            .of(i)
            .iter()
            .zip(stored)
            .map(move |(&j, &g)| {
                let r_ij = space.delta(&x_i, &positions[j as usize]);
                (j as usize, r_ij, r_ij.norm_squared(), g)
            })
            .filter(move |&(_, _, r2, _)| r2 < support2)
    }

    /// Whether the pairs carry stored gradients.
    pub fn stored(&self) -> bool {
        !self.gradient_over_r.is_empty()
    }

    /// How many pairs lie within the support, self pairs included.
    pub fn count(&self) -> usize {
        (0..self.lists.queries()).map(|i| self.of(i).count()).sum()
    }
}
