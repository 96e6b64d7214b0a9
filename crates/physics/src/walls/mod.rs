//! Wall ghosts: layers of particles continuing the lattice beyond each face, each the
//! mirror image of one material particle, each carrying its face's conditions, one type
//! per condition:
//! - [`pressure`]: the wall pressure of Adami, Hu & Adams (2012), with the impact term;
//! - [`velocity`]: no-slip and free-slip ([`GhostVelocity`]);
//! - [`thermal`]: fixed, held, adiabatic and mirrored-adiabatic ([`GhostThermal`]);
//! - [`weights`]: how many lattice particles a ghost of its density stands for.
//!
//! [`WallGhosts`] holds every ghost's conditions, resolved once by setup; in a moving
//! fluid, [`WallGhosts::state`] gives each ghost its pressure, density, viscous velocity
//! and temperature from the fluid beside it, every evaluation.

pub mod pressure;
pub mod thermal;
pub mod velocity;
pub mod weights;

use sph_core::{Real, Space, Vector};
use sph_neighbours::NeighbourLists;

pub use pressure::WallSums;
pub use thermal::{GhostThermal, Interior};
pub use velocity::GhostVelocity;

use crate::body_force::BodyForce;
use crate::eos::EquationOfState;
use crate::geometry::{BATCH, for_each_batch_within};
use crate::interpolate::LinearFit;
use crate::kernel::Kernel;

/// Every ghost's conditions, as structure of arrays: ghost `g` is particle
/// `first_ghost + g`.
#[derive(Clone, Debug, Default)]
pub struct WallGhosts<const D: usize> {
    /// Its mirror-image material particle, if that lattice cell was filled.
    pub image: Vec<Option<usize>>,
    /// Its mirror point (reflection across the faces it lies beyond), m.
    pub mirror: Vec<Vector<D>>,
    /// The number density of the lattice around it as a multiple of the even lattice's
    /// (1 unless `fluid.hydrostatic_start` compressed it).
    pub lattice_density: Vec<Real>,
    pub thermal: Vec<GhostThermal>,
    pub velocity: Vec<GhostVelocity<D>>,
    /// The fixed-temperature face (index into the case's face names) whose heat it
    /// carries, if exactly one.
    pub heat_face: Vec<Option<u8>>,
}

/// What a ghost of a moving fluid carries in one evaluation.
#[derive(Clone, Copy, Debug)]
pub struct GhostState<const D: usize> {
    /// Pa.
    pub pressure: Real,
    /// kg/m^D.
    pub density: Real,
    /// The velocity the viscous term sees, m/s.
    pub velocity: Vector<D>,
    /// °C.
    pub temperature: Real,
}

// SAFETY: f64 and a vector of f64, no padding.
unsafe impl<const D: usize> sph_core::Plain for GhostState<D> {}

impl<const D: usize> Default for GhostState<D> {
    fn default() -> Self {
        GhostState { pressure: 0.0, density: 0.0, velocity: Vector::<D>::zeros(), temperature: 0.0 }
    }
}

/// The fluid beside the ghosts: what [`WallGhosts::state`] reads.
pub struct FluidSide<'a, const D: usize> {
    pub kernel: &'a Kernel<D>,
    pub space: &'a Space<D>,
    pub first_ghost: usize,
    pub position: &'a [Vector<D>],
    pub velocity: &'a [Vector<D>],
    /// °C, every particle (ghosts: as the last evaluation left them).
    pub temperature: &'a [Real],
    /// This evaluation's fluid pressures (Pa) and densities (kg/m^D).
    pub pressure: &'a [Real],
    pub density: &'a [Real],
    pub body_force: &'a BodyForce<D>,
    /// The fluid neighbours of each ghost.
    pub neighbours: &'a NeighbourLists,
    /// The particles near each mirror point that [`WallGhosts::fit_points`] lists.
    pub mirror_neighbours: &'a NeighbourLists,
    pub fit_row: &'a [u32],
    /// Clamp negative wall pressures at zero (free surfaces).
    pub free_surface: bool,
    /// Under thermal expansion a ghost's density follows its own (mirrored) temperature,
    /// the continuation of the fluid's temperature field; otherwise the Shepard mean of
    /// its fluid neighbours'.
    pub density_at_ghost_temperature: bool,
}

impl<const D: usize> WallGhosts<D> {
    pub fn len(&self) -> usize {
        self.image.len()
    }

    pub fn is_empty(&self) -> bool {
        self.image.is_empty()
    }

    /// The mirror points of the ghosts that fit the fluid there (a temperature or a
    /// no-slip velocity), and for every ghost its row among them (`u32::MAX`: none).
    pub fn fit_points(&self) -> (Vec<Vector<D>>, Vec<u32>) {
        let mut points = Vec::new();
        let rows = (0..self.len())
            .map(|g| {
                let fits = self.thermal[g].interior() == Interior::MirrorPoint || self.velocity[g].viscous();
                if fits {
                    points.push(self.mirror[g]);
                    (points.len() - 1) as u32
                } else {
                    u32::MAX
                }
            })
            .collect();
        (points, rows)
    }

    /// Ghost `g`'s state from the fluid beside it; `eos` is its material's.
    pub fn state(&self, fluid: &FluidSide<'_, D>, eos: &EquationOfState, g: usize) -> GhostState<D> {
        let w = fluid.first_ghost + g;
        let sums = self.neighbour_sums(fluid, g);
        // One elimination for the temperature and every velocity component.
        let fitted = self.mirror_fit(fluid, g).values();
        let mirror_velocity = || fitted.map(|f| Vector::<D>::from_fn(|a, _| f[if a < 2 { 1 + a } else { 3 }]));
        let thermal = &self.thermal[g];
        let interior = match thermal.interior() {
            Interior::MirrorPoint => fitted.map(|f| f[0]),
            Interior::NeighbourMean => sums.temperature(),
            Interior::Nothing => None,
        };
        let temperature = thermal.temperature(interior, fluid.temperature[w]);
        // The ghost continues the fluid's state. Under eq. 10 its density comes from the
        // fluid-side temperature: the mirrored T_w (which makes the wall flux right)
        // would make a hot wall look lighter than the fluid beside it. Under thermal
        // expansion it comes from T_w itself: the one-sided mean lags it by about ∇T h,
        // and a ghost density off by β ∇T h (0.5 % at h = 0.15 L) stirred a stably
        // stratified cavity at 15 % of its convective speed.
        let fluid_temperature =
            if fluid.density_at_ghost_temperature { temperature } else { sums.temperature().unwrap_or(temperature) };
        let velocity = &self.velocity[g];
        let outward = fluid.position[w] - self.mirror[g];
        let pressure = pressure::ghost_pressure(
            &sums,
            eos,
            &fluid.body_force.gravity,
            &outward,
            &velocity.wall_velocity(),
            fluid_temperature,
            fluid.free_surface,
        );
        GhostState {
            pressure,
            density: eos.density(pressure, fluid_temperature),
            velocity: velocity.ghost_velocity(mirror_velocity()),
            temperature,
        }
    }

    /// The Shepard sums over ghost `g`'s fluid neighbours within the support.
    fn neighbour_sums(&self, fluid: &FluidSide<'_, D>, g: usize) -> WallSums<D> {
        let w = fluid.first_ghost + g;
        let mut sums = WallSums::<D>::default();
        for_each_within(fluid, &fluid.position[w], fluid.neighbours.of(g), |f, r_wf, weight| {
            let t = fluid.temperature[f];
            sums.add(
                weight,
                r_wf,
                fluid.pressure[f],
                fluid.density[f],
                &fluid.velocity[f],
                t,
                fluid.body_force.factor(t),
            );
        });
        sums
    }

    /// The linear fit of the fluid's temperature and velocity at ghost `g`'s mirror
    /// point (empty where the ghost fits nothing).
    fn mirror_fit(&self, fluid: &FluidSide<'_, D>, g: usize) -> LinearFit<D, 4> {
        let mut fit = LinearFit::<D, 4>::new(fluid.kernel.smoothing_length);
        let row = fluid.fit_row[g];
        if row == u32::MAX {
            return fit;
        }
        // The lists are in ascending index, fluid before ghosts: the fit reads the fluid only.
        let near = fluid.mirror_neighbours.of(row as usize);
        let fluid_part = &near[..near.partition_point(|&f| (f as usize) < fluid.first_ghost)];
        for_each_within(fluid, &self.mirror[g], fluid_part, |f, r, weight| {
            let v = &fluid.velocity[f];
            fit.add_all(weight, &(-r), [fluid.temperature[f], v[0], v[1.min(D - 1)], v[D - 1]]);
        });
        fit
    }
}

/// Visits, in list order, the `candidates` within the kernel support of `point`: each
/// one's index, offset `point − x_f` and kernel weight, weighed a batch at a time (a
/// ghost reads about a hundred fluid particles twice a step in 3D: this walk was a third
/// of the heated cube's step).
#[inline]
fn for_each_within<const D: usize>(
    fluid: &FluidSide<'_, D>,
    point: &Vector<D>,
    candidates: &[u32],
    mut visit: impl FnMut(usize, &Vector<D>, Real),
) {
    let support2 = fluid.kernel.support_radius() * fluid.kernel.support_radius();
    let mut weight = [0.0; BATCH];
    for_each_batch_within(point, candidates, fluid.position, fluid.space, support2, |near| {
        let weight = &mut weight[..near.len()];
        fluid.kernel.values_of_squared(near.squared, weight);
        for (k, &w) in weight.iter().enumerate() {
            visit(near.index[k] as usize, &near.offset[k], w);
        }
    });
}
