//! What an evaluation of a moving fluid reuses from one step to the next: the Verlet
//! lists, each pair's (∂W/∂r)/r where two passes read it ([`crate::geometry`]), and the
//! buffers the passes refill, kept so that a step allocates little after the first.

use sph_core::{Real, Vector};
use sph_neighbours::VerletLists;
use sph_neighbours::verlet::{Share, skin_in};

use super::FluidModel;
use super::interaction::ParticleForces;
use super::split::RowSplit;
use crate::conduction::RowHeat;
use crate::geometry::{PairGeometry, Pairs};
use crate::walls::WallGhosts;

/// Neighbour lists and scratch buffers of a fluid evaluation.
#[derive(Clone, Debug, Default)]
pub struct Workspace<const D: usize> {
    pub(crate) lists: VerletLists<D>,
    /// Mirror points of the ghosts that fit the fluid there, and each ghost's row among them.
    pub(crate) fit_points: Vec<Vector<D>>,
    pub(crate) fit_row: Vec<u32>,
    /// (∂W/∂r)/r of every pair of the fluid's lists (0 beyond the support), where the
    /// density pass reads it; empty otherwise ([`crate::geometry`]).
    pub(crate) geometry: PairGeometry,
    /// p/n² of every particle, Pa m^(2D).
    pub(crate) pressure_term: Vec<Real>,
    /// The density the standard conduction form divides by, kg/m^D.
    pub(crate) conduction_density: Vec<Real>,
    /// The interaction pass's results per fluid particle.
    pub(crate) forces: Vec<ParticleForces<D>>,
    pub(crate) heat: Vec<RowHeat>,
    /// This rank's rows when the evaluation is shared over ranks ([`super::split`]).
    pub(crate) split: Option<RowSplit>,
}

impl<const D: usize> Workspace<D> {
    /// Brings the lists up to date for `positions`.
    pub(crate) fn update(&mut self, model: &FluidModel<D>, walls: &WallGhosts<D>, positions: &[Vector<D>]) {
        if self.fit_row.len() != walls.len() {
            (self.fit_points, self.fit_row) = walls.fit_points();
        }
        let support = model.kernel.support_radius();
        let skin = skin_in(support, model.neighbour_skin, &model.space);
        let mc = model.material_count;
        let Some(split) = &mut self.split else {
            self.lists.update(positions, mc, &self.fit_points, support, skin, model.space);
            return;
        };
        split.evaluations += 1;
        if self.lists.stale(&positions[..mc], skin, &model.space) {
            split.recut(positions, mc, &self.fit_row);
            let share = Share { moving: &split.fluid, fixed: &split.ghosts, points: &split.points };
            self.lists.rebuild(positions, mc, &self.fit_points, support + skin, model.space, Some(share));
        }
    }

    /// The pairs within the support, self pairs excluded, from the `visited` ones
    /// (self pairs included) of the `fluid` rows' loops: over ranks, this rank's rows'
    /// summed over the ranks.
    pub(crate) fn pair_count(&mut self, visited: usize, fluid: usize) -> usize {
        match &mut self.split {
            None => visited - fluid,
            Some(split) => {
                let mine = visited - split.rows();
                split.sum(mine)
            }
        }
    }

    /// Shares the evaluations from now on over the ranks of `comm`: this rank builds the
    /// lists and runs the pair loops of its rows and gathers the others' ([`super::split`]);
    /// `spacing` (m) is the lattice's, the thickness of the slabs rows are cut in.
    pub fn share_over(&mut self, comm: std::sync::Arc<dyn sph_core::Communicator>, spacing: Real) {
        self.split = Some(RowSplit::new(comm, spacing));
        self.lists.invalidate();
    }

    /// The split, when the evaluation is shared over ranks.
    pub fn split(&self) -> Option<&RowSplit> {
        self.split.as_ref()
    }

    /// The fluid's pairs, over the positions of the last update.
    pub(crate) fn pairs<'a>(&'a self, model: &'a FluidModel<D>, positions: &'a [Vector<D>]) -> Pairs<'a, D> {
        Pairs::new(positions, &self.lists.moving, &model.kernel, &model.space, &self.geometry)
    }
}
