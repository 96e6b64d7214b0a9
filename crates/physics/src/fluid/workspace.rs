//! What an evaluation of a moving fluid reuses from one step to the next: the Verlet
//! lists, each pair's (∂W/∂r)/r, and the buffers the passes refill, kept so that a step
//! allocates nothing after the first.

use sph_core::{Real, Vector};
use sph_neighbours::VerletLists;
use sph_neighbours::verlet::skin_in;

use super::FluidModel;
use super::interaction::ParticleForces;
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
    /// (∂W/∂r)/r of every pair of the fluid's lists (0 beyond the support).
    pub(crate) geometry: PairGeometry,
    /// p/n² of every particle, Pa m^(2D).
    pub(crate) pressure_term: Vec<Real>,
    /// The density the standard conduction form divides by, kg/m^D.
    pub(crate) conduction_density: Vec<Real>,
    /// The interaction pass's results per fluid particle.
    pub(crate) forces: Vec<ParticleForces<D>>,
    pub(crate) heat: Vec<RowHeat>,
}

impl<const D: usize> Workspace<D> {
    /// Brings the lists up to date for `positions` and recomputes every pair's geometry;
    /// returns the pairs within the support, self pairs excluded.
    pub(crate) fn update(&mut self, model: &FluidModel<D>, walls: &WallGhosts<D>, positions: &[Vector<D>]) -> usize {
        if self.fit_row.len() != walls.len() {
            (self.fit_points, self.fit_row) = walls.fit_points();
        }
        let support = model.kernel.support_radius();
        let skin = skin_in(support, model.neighbour_skin, &model.space);
        let mc = model.material_count;
        self.lists.update(positions, mc, &self.fit_points, support, skin, model.space);
        self.geometry.update(positions, &self.lists.moving, &model.kernel, &model.space) - mc
    }

    /// The fluid's pairs with their geometry, over the positions of the last update.
    pub(crate) fn pairs<'a>(&'a self, model: &'a FluidModel<D>, positions: &'a [Vector<D>]) -> Pairs<'a, D> {
        self.geometry.view(positions, &self.lists.moving, &model.kernel, &model.space)
    }
}
