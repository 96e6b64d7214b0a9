//! What a run spread over several processes (MPI ranks) needs from its transport: a
//! rank, a count, a halo exchange and three collective operations. The pipeline depends on this trait
//! only; the MPI implementation lives in `sph-cli` behind its `mpi` feature, so the
//! default build needs no MPI.
//!
//! Every operation is collective: every rank calls it, in the same order, with sizes
//! that all ranks agree on (each rank derives them from the same replicated scene).

use crate::Real;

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

    /// The largest of every rank's `value`: how ranks agree on a stop.
    fn max(&self, value: u64) -> u64;

    /// Each entry of `values` summed over every rank, in place (integers: the same in
    /// any order, so an [`crate::ExactSum`]'s words combine exactly).
    fn sum(&self, values: &mut [i64]);
}
