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
//!
//! Where a pass takes the square roots itself (no stored gradient) it walks its pairs
//! in batches of [`BATCH`] ([`for_each_batch_within`]), as the wall ghosts do: the
//! support test without a branch per candidate, then the kernel over the whole batch in
//! one loop, so the square roots overlap. The pairs and their order, hence every bit,
//! are those of the one-at-a-time walk. With stored gradients there is no root to
//! overlap, and batching the walk measured no gain (the 20k dam break), so
//! [`Pairs::with_stored_gradients`] stays. Measured in the README (speed levers).

use std::mem::MaybeUninit;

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
        // In batches: the squared distances first, then the kernel over the batch with
        // its family matched once and the support applied by a select, so the loop has
        // no branch a skin entry mispredicts and its square roots overlap. The bits are
        // those of one entry at a time (tested).
        for_each_row_block(&mut self.gradient_over_r, &lists.offsets, |rows, piece, base| {
            let mut squared = [0.0; BATCH];
            for i in rows {
                let x_i = positions[i];
                let list = lists.of(i);
                let start = lists.offsets[i] - base;
                let row = &mut piece[start..start + list.len()];
                for (gradients, batch) in row.chunks_mut(BATCH).zip(list.chunks(BATCH)) {
                    let squared = &mut squared[..batch.len()];
                    for (d2, &j) in squared.iter_mut().zip(batch) {
                        *d2 = space.delta(&x_i, &positions[j as usize]).norm_squared();
                    }
                    kernel.derivatives_over_r_within(squared, support2, gradients);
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

/// How many candidates [`for_each_batch_within`] tests at once.
pub const BATCH: usize = 32;

/// One batch of the candidates within the support of a point, in list order: index j,
/// offset r = point − x_j (minimum image), m, and |r|², m².
pub struct Near<'b, const D: usize> {
    pub index: &'b [u32],
    pub offset: &'b [Vector<D>],
    pub squared: &'b [Real],
}

impl<const D: usize> Near<'_, D> {
    pub fn len(&self) -> usize {
        self.index.len()
    }

    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }
}

/// Hands `each`, batch after batch and in list order, the `candidates` that lie within
/// the support of `point` (|r|² < `support2`, the search's own test; NaN is not).
///
/// Why batches: lists carry a skin, so a fair share of the candidates lies beyond the
/// support, and testing one at a time mispredicts a branch on many of them. A batch is
/// filtered without a branch (every candidate is written, the kept count advances only
/// for those inside), and the caller then weighs the whole batch at once
/// ([`Kernel::values_of_squared`]), so the square roots overlap. Every sum still sees the
/// same pairs in the same order: the bits do not move.
#[inline]
pub fn for_each_batch_within<const D: usize>(
    point: &Vector<D>,
    candidates: &[u32],
    positions: &[Vector<D>],
    space: &Space<D>,
    support2: Real,
    mut each: impl FnMut(Near<'_, D>),
) {
    // Left uninitialised: zeroing the batch cost more than a short list's whole walk
    // (a 2D ghost reads about a dozen candidates).
    let mut index = [const { MaybeUninit::<u32>::uninit() }; BATCH];
    let mut offset = [const { MaybeUninit::<Vector<D>>::uninit() }; BATCH];
    let mut squared = [const { MaybeUninit::<Real>::uninit() }; BATCH];
    for batch in candidates.chunks(BATCH) {
        let mut within = 0;
        for &j in batch {
            let r = space.delta(point, &positions[j as usize]);
            let r2 = r.norm_squared();
            index[within].write(j);
            offset[within].write(r);
            squared[within].write(r2);
            within += usize::from(r2 < support2);
        }
        // SAFETY: entries 0..within were written in this batch, and `within` never
        // exceeds the batch's length.
        let near = unsafe {
            Near {
                index: written(&index[..within]),
                offset: written(&offset[..within]),
                squared: written(&squared[..within]),
            }
        };
        each(near);
    }
}

/// The values of a prefix of `MaybeUninit` entries the caller has written.
///
/// # Safety
/// Every entry of `entries` must be initialised.
#[inline(always)]
unsafe fn written<T>(entries: &[MaybeUninit<T>]) -> &[T] {
    // SAFETY: `MaybeUninit<T>` has the layout of `T`, and the caller vouches for the values.
    unsafe { &*(entries as *const [MaybeUninit<T>] as *const [T]) }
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

    /// [`Pairs::of`] in batches ([`for_each_batch_within`]): the same pairs, the same order.
    #[inline]
    pub fn for_each_batch(&self, i: usize, each: impl FnMut(Near<'_, D>)) {
        for_each_batch_within(&self.positions[i], self.lists.of(i), self.positions, self.space, self.support2, each);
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

#[cfg(test)]
mod tests {
    use sph_core::KernelChoice;
    use sph_neighbours::{CellList, NeighbourLists};

    use super::*;

    /// 3,000 particles scattered over the unit square with particle 17 at a NaN
    /// position, and their lists sorted with a 30 % skin (candidates beyond the
    /// support), built where particle 17 sat at the centre.
    fn scattered_with_skin(seed: u64, kernel: &Kernel<2>) -> (Vec<Vector<2>>, NeighbourLists) {
        let mut rng = fastrand::Rng::with_seed(seed);
        let mut positions: Vec<Vector<2>> = (0..3000).map(|_| Vector::<2>::new(rng.f64(), rng.f64())).collect();
        positions[17] = Vector::<2>::repeat(0.5);
        let radius = 1.3 * kernel.support_radius();
        let cells = CellList::build(&positions, radius);
        let mut lists = NeighbourLists::default();
        lists.build_sorted(&cells, &positions, 0..positions.len(), radius);
        positions[17] = Vector::<2>::new(Real::NAN, 0.5);
        (positions, lists)
    }

    /// The batched walk hands over exactly the pairs of [`Pairs::of`], in its order,
    /// over lists longer than a batch and with a skin (candidates beyond the support),
    /// and skips a candidate at a NaN position as the one-at-a-time test does.
    #[test]
    fn batches_hold_the_pairs_of_the_one_at_a_time_walk() {
        let kernel = Kernel::<2>::new(KernelChoice::WendlandC2, 0.04);
        let space = Space::<2>::open();
        let (positions, lists) = scattered_with_skin(3, &kernel);
        let geometry = PairGeometry::default();
        let pairs = Pairs::new(&positions, &lists, &kernel, &space, &geometry);
        let (mut longest, mut skipped) = (0, 0);
        for i in (0..positions.len()).filter(|&i| i != 17) {
            let single: Vec<(usize, Vector<2>, Real)> = pairs.of(i).collect();
            let mut batched = Vec::new();
            pairs.for_each_batch(i, |near| {
                assert!(near.len() <= BATCH);
                for k in 0..near.len() {
                    batched.push((near.index[k] as usize, near.offset[k], near.squared[k]));
                }
            });
            assert_eq!(batched.len(), single.len(), "particle {i}");
            for (b, s) in batched.iter().zip(&single) {
                assert_eq!((b.0, b.1.map(Real::to_bits), b.2.to_bits()), (s.0, s.1.map(Real::to_bits), s.2.to_bits()));
            }
            longest = longest.max(lists.of(i).len());
            skipped += lists.of(i).len() - single.len();
        }
        assert!(
            longest > 2 * BATCH && skipped > 0,
            "the lists exercise several batches ({longest}) and the skin ({skipped})"
        );
    }

    /// The batched, branch-free update stores, bit for bit, what the entry-at-a-time rule
    /// gives (the gradient within the support, 0 beyond it and at a NaN position), for
    /// every kernel family, over lists longer than a batch and with a skin.
    #[test]
    fn stored_gradients_are_those_of_one_entry_at_a_time() {
        let space = Space::<2>::open();
        for choice in [KernelChoice::CubicSpline, KernelChoice::QuinticSpline, KernelChoice::WendlandC2] {
            let kernel = Kernel::<2>::new(choice, 0.03);
            let (positions, lists) = scattered_with_skin(5, &kernel);
            let mut geometry = PairGeometry::default();
            geometry.update(&positions, &lists, &kernel, &space);
            let support2 = kernel.support_radius() * kernel.support_radius();
            let (mut inside, mut beyond, mut longest) = (0, 0, 0);
            for i in 0..positions.len() {
                let stored = &geometry.gradient_over_r[lists.offsets[i]..lists.offsets[i + 1]];
                for (&j, &g) in lists.of(i).iter().zip(stored) {
                    let d2 = space.delta(&positions[i], &positions[j as usize]).norm_squared();
                    let one = if d2 < support2 { kernel.derivative_over_r(d2.sqrt()) } else { 0.0 };
                    assert_eq!(g.to_bits(), one.to_bits(), "{choice:?}: pair {i}, {j}");
                    if d2 < support2 { inside += 1 } else { beyond += 1 }
                }
                longest = longest.max(lists.of(i).len());
            }
            assert!(inside > 0 && beyond > 0 && longest > 2 * BATCH, "{choice:?}: {inside}, {beyond}, {longest}");
        }
    }
}
