//! A fluid's evaluation shared out over ranks (`mpirun`), by replicated data: every
//! rank holds the whole state and advances all of it, but builds the neighbour lists
//! and runs the pair loops only for its own rows, then gathers every rank's rows of
//! each pass's result before the per-particle step that reads them.
//!
//! - Rows: the fluid is cut into slabs one lattice spacing thick along its longest axis,
//!   balanced by particle count ([`sph_core::slab_owners`]), recut at every list rebuild,
//!   so a particle that crosses a border changes rank with its lists and the load
//!   follows the flow; the wall ghosts go to ranks in contiguous blocks (their states
//!   read replicated data, so they need no locality).
//! - What is gathered, per pass: the density pass's pair sums, the ghost states, the
//!   interaction pass's forces and heat (and the standard conduction form's density).
//!   These are the sums a single process computes for the same rows over the same
//!   lists, so after a gather every rank holds the single-process bits; everything after
//!   (the equation of state, the walls' weights, the closing sums in particle order, the
//!   leapfrog) runs replicated on them.
//!
//! This is the atom (replicated-data) decomposition of molecular dynamics (Plimpton 1995): the
//! pair work divides over ranks, the per-particle work and the memory do not, and a
//! gather moves every row to every rank. Halos exchanged with the neighbouring ranks
//! alone are what lets a fluid outgrow one node; they are not built yet.

use std::sync::Arc;
use std::time::Instant;

use sph_core::{Communicator, Plain, Real, Vector, bytes_of, bytes_of_mut, slab_owners};

/// Which rows this rank computes, and the plan of the gathers that share them.
#[derive(Clone)]
pub struct RowSplit {
    comm: Arc<dyn Communicator>,
    /// The lattice spacing, m: slabs are this thick.
    spacing: Real,
    /// Per fluid particle, per ghost and per mirror point: whether this rank computes it.
    pub fluid: Vec<bool>,
    pub ghosts: Vec<bool>,
    pub points: Vec<bool>,
    fluid_plan: Plan,
    ghost_plan: Plan,
    /// Bytes this rank has put into gathers, and received from them, since the start.
    pub bytes_sent: u64,
    pub bytes_received: u64,
    /// Wall time spent in gathers and sums, s.
    pub seconds: f64,
    /// Evaluations shared so far.
    pub evaluations: u64,
}

impl std::fmt::Debug for RowSplit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (rank, size) = (self.comm.rank(), self.comm.size());
        write!(f, "RowSplit {{ rank {rank} of {size}, {} rows }}", self.fluid_plan.mine.len())
    }
}

/// Who owns what: this rank's items, and every rank's in rank order (where a gather lands).
#[derive(Clone, Debug, Default)]
struct Plan {
    mine: Vec<usize>,
    order: Vec<usize>,
    counts: Vec<usize>,
}

impl Plan {
    fn new(owner: &[usize], size: usize, me: usize) -> Self {
        let mut by_rank: Vec<Vec<usize>> = vec![Vec::new(); size];
        for (k, &r) in owner.iter().enumerate() {
            by_rank[r].push(k);
        }
        Plan { mine: by_rank[me].clone(), counts: by_rank.iter().map(Vec::len).collect(), order: by_rank.concat() }
    }
}

impl RowSplit {
    /// A split for this rank of `comm`; rows are assigned at the first [`RowSplit::recut`].
    pub fn new(comm: Arc<dyn Communicator>, spacing: Real) -> Self {
        RowSplit {
            comm,
            spacing,
            fluid: Vec::new(),
            ghosts: Vec::new(),
            points: Vec::new(),
            fluid_plan: Plan::default(),
            ghost_plan: Plan::default(),
            bytes_sent: 0,
            bytes_received: 0,
            seconds: 0.0,
            evaluations: 0,
        }
    }

    /// Assigns the rows again from the fluid's current `positions` (fluid first, then the
    /// ghosts); `fit_row` is each ghost's mirror point (`u32::MAX`: none).
    pub fn recut<const D: usize>(&mut self, positions: &[Vector<D>], fluid: usize, fit_row: &[u32]) {
        let (size, me) = (self.comm.size(), self.comm.rank());
        let owner = slab_owners(&positions[..fluid], self.spacing, size);
        self.fluid = owner.iter().map(|&r| r == me).collect();
        self.fluid_plan = Plan::new(&owner, size, me);
        let ghosts = positions.len() - fluid;
        let ghost_owner: Vec<usize> = (0..ghosts).map(|g| g * size / ghosts.max(1)).collect();
        self.ghosts = ghost_owner.iter().map(|&r| r == me).collect();
        self.ghost_plan = Plan::new(&ghost_owner, size, me);
        let points = fit_row.iter().filter(|&&row| row != u32::MAX).count();
        self.points = vec![false; points];
        for (g, &row) in fit_row.iter().enumerate() {
            if row != u32::MAX && self.ghosts[g] {
                self.points[row as usize] = true;
            }
        }
    }

    /// Fills every other rank's rows of `values` (one per fluid particle) from them.
    pub fn share_fluid<T: Plain>(&mut self, values: &mut [T]) {
        let plan = std::mem::take(&mut self.fluid_plan);
        self.share(&plan, values);
        self.fluid_plan = plan;
    }

    /// Fills every other rank's ghosts of `values` (one per ghost) from them.
    pub fn share_ghosts<T: Plain>(&mut self, values: &mut [T]) {
        let plan = std::mem::take(&mut self.ghost_plan);
        self.share(&plan, values);
        self.ghost_plan = plan;
    }

    fn share<T: Plain>(&mut self, plan: &Plan, values: &mut [T]) {
        let Some(&first) = values.first() else { return };
        let started = Instant::now();
        let local: Vec<T> = plan.mine.iter().map(|&k| values[k]).collect();
        let mut all = vec![first; plan.order.len()];
        let bytes: Vec<usize> = plan.counts.iter().map(|n| n * std::mem::size_of::<T>()).collect();
        self.comm.gather_all_bytes(bytes_of(&local), &bytes, bytes_of_mut(&mut all));
        for (&k, value) in plan.order.iter().zip(all) {
            values[k] = value;
        }
        self.bytes_sent += std::mem::size_of_val(local.as_slice()) as u64;
        self.bytes_received += (std::mem::size_of_val(values) - std::mem::size_of_val(local.as_slice())) as u64;
        self.seconds += started.elapsed().as_secs_f64();
    }

    /// A count summed over every rank.
    pub fn sum(&mut self, count: usize) -> usize {
        let started = Instant::now();
        let mut value = [count as i64];
        self.comm.sum(&mut value);
        self.seconds += started.elapsed().as_secs_f64();
        value[0] as usize
    }

    /// The fluid rows this rank computes.
    pub fn rows(&self) -> usize {
        self.fluid_plan.mine.len()
    }
}
