//! What a run spread over several processes (MPI ranks) needs from its transport: a
//! rank, a count, a halo exchange and three collective operations. The pipeline depends on this trait
//! only; the MPI implementation lives in `sph-cli` behind its `mpi` feature, so the
//! default build needs no MPI.
//!
//! Every operation is collective: every rank calls it, in the same order, with sizes
//! that all ranks agree on (each rank derives them from the same replicated scene).

use crate::{Real, Vector};

pub trait Communicator: Send + Sync {
    /// This process's rank, 0-based.
    fn rank(&self) -> usize;

    /// How many ranks take part.
    fn size(&self) -> usize;

    /// Point to point in one call: `sends[r]` goes to rank r, and `receives[r]` is filled
    /// from rank r (its length already what rank r sends here). `sends[rank]` and
    /// `receives[rank]` are empty.
    fn exchange(&self, sends: &[Vec<Real>], receives: &mut [Vec<Real>]);

    /// Every rank's `local`, concatenated in rank order into `all`; `counts[r]` is the
    /// length rank r contributes.
    fn gather_all(&self, local: &[Real], counts: &[usize], all: &mut [Real]);

    /// [`Communicator::gather_all`] of raw bytes: how per-particle records of plain
    /// values ([`Plain`]) travel, bit for bit.
    fn gather_all_bytes(&self, local: &[u8], counts: &[usize], all: &mut [u8]);

    /// The largest of every rank's `value`: how ranks agree on a stop.
    fn max(&self, value: u64) -> u64;

    /// Each entry of `values` summed over every rank, in place (integers: the same in
    /// any order, so an [`crate::ExactSum`]'s words combine exactly).
    fn sum(&self, values: &mut [i64]);
}

/// A record of plain numbers that travels between ranks as its bytes: a pass's result
/// per particle (sums, forces), gathered bit for bit.
///
/// # Safety
/// The type has no padding and every bit pattern of its size is a valid value (it is
/// made of `f64`, `usize`, `u64` and arrays of them, such as nalgebra vectors).
pub unsafe trait Plain: Copy + Send + Sync + 'static {}

unsafe impl Plain for Real {}
unsafe impl<const D: usize> Plain for crate::Vector<D> {}

/// The bytes of `values`.
pub fn bytes_of<T: Plain>(values: &[T]) -> &[u8] {
    // SAFETY: `T: Plain` has no padding, so all its bytes are initialised.
    unsafe { std::slice::from_raw_parts(values.as_ptr().cast::<u8>(), std::mem::size_of_val(values)) }
}

/// The bytes of `values`, to be overwritten.
pub fn bytes_of_mut<T: Plain>(values: &mut [T]) -> &mut [u8] {
    // SAFETY: as in `bytes_of`, and any bytes written make a valid `T` (`Plain`).
    unsafe { std::slice::from_raw_parts_mut(values.as_mut_ptr().cast::<u8>(), std::mem::size_of_val(values)) }
}

/// The rank of each particle: layers `thickness` thick along the axis where the
/// particles spread furthest, given to ranks in order so that each holds about
/// `len / size` particles (a layer is never split: its particles share a rank).
pub fn slab_owners<const D: usize>(positions: &[Vector<D>], thickness: Real, size: usize) -> Vec<usize> {
    if positions.is_empty() || size == 1 {
        return vec![0; positions.len()];
    }
    let low = Vector::<D>::from_fn(|a, _| positions.iter().map(|x| x[a]).fold(Real::INFINITY, Real::min));
    let high = Vector::<D>::from_fn(|a, _| positions.iter().map(|x| x[a]).fold(Real::NEG_INFINITY, Real::max));
    let axis = (high - low).iamax();
    let slab = |x: &Vector<D>| ((x[axis] - low[axis]) / thickness).floor() as usize;
    let slabs = positions.iter().map(slab).max().unwrap_or(0) + 1;
    let mut count = vec![0usize; slabs];
    for x in positions {
        count[slab(x)] += 1;
    }
    // A slab goes to the rank its middle particle falls to in the running count.
    let total = positions.len();
    let mut before = 0;
    let rank_of: Vec<usize> = count
        .iter()
        .map(|&n| {
            let rank = (size * (2 * before + n)) / (2 * total);
            before += n;
            rank.min(size - 1)
        })
        .collect();
    positions.iter().map(|x| rank_of[slab(x)]).collect()
}

/// One collective call of a gather split into rounds: how many values each rank puts
/// in, and how many of each rank's values earlier rounds carried.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GatherRound {
    pub counts: Vec<usize>,
    pub skip: usize,
}

/// The rounds that gather `counts[r]` values from each rank r with no call carrying
/// more than `per_call` values in all: MPI counts and displacements are 32-bit, so one
/// call moves under 2^31 elements. A gather that fits takes one round. `per_call` is at
/// least the rank count (every round takes a value from each rank that has one left).
pub fn gather_rounds(counts: &[usize], per_call: usize) -> Vec<GatherRound> {
    let total: usize = counts.iter().sum();
    if total <= per_call {
        return vec![GatherRound { counts: counts.to_vec(), skip: 0 }];
    }
    let per_rank = (per_call / counts.len().max(1)).max(1);
    let longest = counts.iter().copied().max().unwrap_or(0);
    (0..longest.div_ceil(per_rank))
        .map(|k| {
            let skip = k * per_rank;
            GatherRound { counts: counts.iter().map(|&n| n.saturating_sub(skip).min(per_rank)).collect(), skip }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every value of every rank travels exactly once, in order, and no round carries
    /// more than its limit; a gather that fits is one round.
    #[test]
    fn gather_rounds_carry_every_value_once_within_the_limit() {
        assert_eq!(gather_rounds(&[3, 4], 7), vec![GatherRound { counts: vec![3, 4], skip: 0 }]);
        for (counts, limit) in [(vec![10, 0, 7], 5), (vec![2, 1, 2], 3), (vec![100, 99], 7), (vec![5], 1)] {
            let rounds = gather_rounds(&counts, limit);
            assert!(rounds.len() > 1);
            for (r, &n) in counts.iter().enumerate() {
                let mut next = 0;
                for round in &rounds {
                    assert!(round.counts.iter().sum::<usize>() <= limit, "{counts:?} over {limit}");
                    if round.counts[r] > 0 {
                        assert_eq!(round.skip, next, "rank {r} of {counts:?}");
                        next += round.counts[r];
                    }
                }
                assert_eq!(next, n, "rank {r} of {counts:?}");
            }
        }
    }
}
