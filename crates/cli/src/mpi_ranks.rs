//! The MPI transport (the `mpi` feature): [`sph_core::Communicator`] over rsmpi's
//! world communicator, for `mpirun -n N sph-cli run CASE`.

use mpi::collective::SystemOperation;
use mpi::datatype::PartitionMut;
use mpi::topology::Communicator as _;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use sph_core::ranks::gather_rounds;
use sph_core::{Communicator, Real};

/// The world of an `mpirun` launch. Its universe finalizes MPI when dropped.
pub struct MpiWorld {
    // Declared before the universe so that it is dropped first.
    world: SimpleCommunicator,
    _universe: mpi::environment::Universe,
}

// SAFETY: MPI is initialised at MPI_THREAD_SERIALIZED (checked in `start`), and every
// call comes from the one thread that runs the time loop, one call at a time: the rayon
// workers never touch the communicator.
unsafe impl Send for MpiWorld {}
unsafe impl Sync for MpiWorld {}

impl MpiWorld {
    /// Initialises MPI (a process started without `mpirun` is a world of one).
    pub fn start() -> Result<MpiWorld, String> {
        let (universe, provided) = mpi::initialize_with_threading(mpi::Threading::Serialized)
            .ok_or("MPI was already initialised in this process")?;
        if provided < mpi::Threading::Serialized {
            return Err(format!("this MPI library provides {provided:?} threading; sph-cli needs Serialized"));
        }
        Ok(MpiWorld { world: universe.world(), _universe: universe })
    }

    /// Ends every rank of the launch with `code` (an error on one rank must not leave
    /// the others waiting in a collective).
    pub fn abort(&self, code: i32) -> ! {
        self.world.abort(code)
    }
}

/// (counts, displacements) for a partitioned buffer of under 2^31 elements in all.
fn layout(lengths: impl Iterator<Item = usize>) -> (Vec<i32>, Vec<i32>) {
    let counts: Vec<i32> = lengths.map(|n| n as i32).collect();
    let displs = counts.iter().scan(0, |at, &n| Some(std::mem::replace(at, *at + n))).collect();
    (counts, displs)
}

/// Every rank's `local` values into `all` in rank order (`counts[r]` from rank r), in
/// as many calls as MPI's 32-bit counts need ([`sph_core::ranks::gather_rounds`]): one
/// for any case that fits a node today, more beyond 2^31 values in all (a 2D fluid's
/// 112-byte records of some 19 million particles) instead of a failed conversion.
fn all_gather<T: Equivalence + Copy + Default>(
    world: &SimpleCommunicator,
    local: &[T],
    counts: &[usize],
    all: &mut [T],
) {
    let rounds = gather_rounds(counts, i32::MAX as usize);
    if let [round] = rounds.as_slice() {
        let (counts, displs) = layout(round.counts.iter().copied());
        world.all_gather_varcount_into(local, &mut PartitionMut::new(all, counts, displs));
        return;
    }
    let starts: Vec<usize> = counts.iter().scan(0, |at, &n| Some(std::mem::replace(at, *at + n))).collect();
    let mut buffer = Vec::new();
    let me = world.rank() as usize;
    for round in rounds {
        buffer.clear();
        buffer.resize(round.counts.iter().sum(), T::default());
        let mine = &local[round.skip.min(local.len())..][..round.counts[me]];
        let (round_counts, displs) = layout(round.counts.iter().copied());
        world.all_gather_varcount_into(mine, &mut PartitionMut::new(&mut buffer[..], round_counts, displs));
        let mut at = 0;
        for (r, &n) in round.counts.iter().enumerate() {
            all[starts[r] + round.skip..][..n].copy_from_slice(&buffer[at..at + n]);
            at += n;
        }
    }
}

impl Communicator for MpiWorld {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    /// Point to point, with the neighbours only: a rank posts a receive for each rank it
    /// reads from and a send for each rank that reads from it (both sides know the
    /// lengths from the same plan), so a step costs a few messages whatever the rank count.
    fn exchange(&self, sends: &[Vec<Real>], receives: &mut [Vec<Real>]) {
        mpi::request::scope(|scope| {
            let mut pending = Vec::new();
            for (r, buffer) in receives.iter_mut().enumerate().filter(|(_, b)| !b.is_empty()) {
                pending.push(self.world.process_at_rank(r as i32).immediate_receive_into(scope, &mut buffer[..]));
            }
            for (r, buffer) in sends.iter().enumerate().filter(|(_, b)| !b.is_empty()) {
                pending.push(self.world.process_at_rank(r as i32).immediate_send(scope, &buffer[..]));
            }
            for request in pending {
                request.wait();
            }
        });
    }

    fn gather_all(&self, local: &[Real], counts: &[usize], all: &mut [Real]) {
        all_gather(&self.world, local, counts, all);
    }

    fn gather_all_bytes(&self, local: &[u8], counts: &[usize], all: &mut [u8]) {
        all_gather(&self.world, local, counts, all);
    }

    fn max(&self, value: u64) -> u64 {
        let mut largest = 0u64;
        self.world.all_reduce_into(&value, &mut largest, SystemOperation::max());
        largest
    }

    fn sum(&self, values: &mut [i64]) {
        let mine = values.to_vec();
        self.world.all_reduce_into(&mine[..], values, SystemOperation::sum());
    }
}
