//! The wall ghosts of an evaluation, then the interaction pass: one loop over each fluid
//! particle's neighbours for every interaction-pass term of the scene.
//!
//! Terms ([`crate::terms::InteractionTerm`]), in the order they add to each pair: the
//! pressure force ([`crate::pressure`], or [`crate::renormalised_pressure`], which adds
//! its force once every pair is summed), artificial viscosity
//! ([`crate::viscosity::monaghan`]), laminar viscosity ([`crate::viscosity::morris`])
//! and conduction ([`crate::conduction`]). The body force follows, per particle
//! ([`crate::body_force`]).

use rayon::prelude::*;
use sph_core::{Particles, Real, Vector};

use super::{FluidFields, FluidModel, Workspace};
use crate::conduction::RowHeat;
use crate::density::mass_density_in;
use crate::density_diffusion::DensityGradient;
use crate::geometry::{BATCH, Pairs};
use crate::pressure::{PressureGradient, pressure_terms};
use crate::renormalised_pressure::RenormalisedPressureForce;
use crate::shifting::ShiftingSums;
use crate::terms::{InteractionInputs, InteractionSums, InteractionTerm, Neighbour};
use crate::walls::{FluidSide, GhostState, WallGhosts, weights};
use crate::with_term;

/// What the interaction pass leaves for one fluid particle.
#[derive(Clone, Copy, Debug)]
pub struct ParticleForces<const D: usize> {
    /// Pair-force acceleration (no body force), m/s².
    pub acceleration: Vector<D>,
    /// Viscous heating power (dissipated kinetic energy) into this particle, W (2D: W/m).
    pub viscous_heating: Real,
    /// The non-conservative part of the wall ghosts' pressure force on this particle, N.
    pub wall_force: Vector<D>,
    /// Distance to the nearest other particle, m, and its index.
    pub nearest: Real,
    pub nearest_index: usize,
    /// The particle-shifting sums ([`crate::shifting`]; zero without it).
    pub shifting: ShiftingSums<D>,
    /// The renormalised density gradient, kg/m^(D+1) (zero without it).
    pub density_gradient: Vector<D>,
}

// SAFETY: vectors of f64, f64 and a usize (any bits are a valid index value here: it
// is only ever compared and reported), no padding.
unsafe impl<const D: usize> sph_core::Plain for ParticleForces<D> {}

impl<const D: usize> Default for ParticleForces<D> {
    fn default() -> Self {
        ParticleForces {
            acceleration: Vector::<D>::zeros(),
            viscous_heating: 0.0,
            wall_force: Vector::<D>::zeros(),
            nearest: Real::INFINITY,
            nearest_index: 0,
            shifting: ShiftingSums::default(),
            density_gradient: Vector::<D>::zeros(),
        }
    }
}

/// One fluid particle's pass over its neighbours (self excluded). `STORED`: the pairs
/// carry their gradients, the ghosts' already scaled by their weights
/// ([`FluidModel::update_ghosts`]); otherwise each is computed here.
#[inline(always)]
fn interact_one<const D: usize, T: InteractionTerm<D>, const STORED: bool>(
    terms: &T,
    inputs: &InteractionInputs<'_, D>,
    pairs: &Pairs<'_, D>,
    i: usize,
) -> (ParticleForces<D>, RowHeat) {
    let own = terms.particle(inputs, i);
    let mut sums = InteractionSums::<D>::default();
    let (mut nearest2, mut nearest_index) = (Real::INFINITY, i);
    let mut visit = |neighbour: Neighbour<D>| {
        if neighbour.r2 < nearest2 {
            (nearest2, nearest_index) = (neighbour.r2, neighbour.j);
        }
        terms.pair(&own, inputs, i, &neighbour, &mut sums);
    };
    if STORED {
        for (j, r_ij, r2, gradient_over_r) in pairs.with_stored_gradients(i) {
            if j != i {
                // A ghost's stored gradient already carries its weight.
                let unweighted = (j < inputs.first_ghost).then_some(gradient_over_r);
                visit(Neighbour { j, r_ij, r2, gradient_over_r, unweighted });
            }
        }
    } else {
        let mut gradient = [0.0; BATCH];
        pairs.for_each_batch(i, |near| {
            let gradient = &mut gradient[..near.len()];
            inputs.kernel.derivatives_over_r_of_squared(near.squared, gradient);
            for (k, &plain) in gradient.iter().enumerate() {
                let j = near.index[k] as usize;
                if j != i {
                    let (r_ij, r2) = (near.offset[k], near.squared[k]);
                    let gradient_over_r = inputs.ghost_scaled(j, plain);
                    visit(Neighbour { j, r_ij, r2, gradient_over_r, unweighted: Some(plain) });
                }
            }
        });
    }
    terms.finish(&own, inputs, i, &mut sums);
    let forces = ParticleForces {
        acceleration: sums.force / inputs.mass[i],
        viscous_heating: sums.heating,
        wall_force: sums.wall_force,
        nearest: nearest2.sqrt(),
        nearest_index,
        shifting: sums.shifting,
        density_gradient: if T::DENSITY_GRADIENT { sums.density_gradient.gradient() } else { Vector::<D>::zeros() },
    };
    (forces, sums.heat)
}

/// The pass over every fluid particle (gather, parallel, deterministic); the heat is
/// kept only if some term adds it.
fn interact<const D: usize, T: InteractionTerm<D>>(
    terms: &T,
    inputs: &InteractionInputs<'_, D>,
    pairs: &Pairs<'_, D>,
    forces: &mut [ParticleForces<D>],
    heat: &mut [RowHeat],
) {
    if pairs.stored() {
        interact_all::<D, T, true>(terms, inputs, pairs, forces, heat);
    } else {
        interact_all::<D, T, false>(terms, inputs, pairs, forces, heat);
    }
}

fn interact_all<const D: usize, T: InteractionTerm<D>, const STORED: bool>(
    terms: &T,
    inputs: &InteractionInputs<'_, D>,
    pairs: &Pairs<'_, D>,
    forces: &mut [ParticleForces<D>],
    heat: &mut [RowHeat],
) {
    if T::HEAT {
        forces.par_iter_mut().zip(heat.par_iter_mut()).enumerate().with_min_len(64).for_each(|(i, (f, q))| {
            (*f, *q) = interact_one::<D, T, STORED>(terms, inputs, pairs, i);
        });
    } else {
        forces.par_iter_mut().enumerate().with_min_len(64).for_each(|(i, f)| {
            *f = interact_one::<D, T, STORED>(terms, inputs, pairs, i).0;
        });
    }
}

impl<const D: usize> FluidModel<D> {
    /// Every ghost's state from the fluid beside it (in parallel), its new weight, and
    /// the weights of this evaluation carried into the ghost pairs' stored gradients.
    pub(super) fn update_ghosts(
        &self,
        walls: &WallGhosts<D>,
        particles: &mut Particles<D>,
        fields: &mut FluidFields<D>,
        work: &mut Workspace<D>,
    ) {
        let mc = self.material_count;
        let side = FluidSide {
            kernel: &self.kernel,
            space: &self.space,
            first_ghost: mc,
            position: &particles.position,
            velocity: &particles.velocity,
            temperature: &particles.temperature,
            pressure: &fields.pressure,
            density: &fields.density,
            body_force: &self.body_force,
            neighbours: &work.lists.fixed,
            mirror_neighbours: &work.lists.points,
            fit_row: &work.fit_row,
            free_surface: self.pressure.free_surface,
            density_at_ghost_temperature: self.density_at_ghost_temperature,
        };
        let mine = |g: usize| work.split.as_ref().is_none_or(|s| s.ghosts[g]);
        let mut states: Vec<GhostState<D>> = (0..walls.len())
            .into_par_iter()
            .map(
                |g| if mine(g) { walls.state(&side, self.eos_of(particles, mc + g), g) } else { GhostState::default() },
            )
            .collect();
        if let Some(split) = &mut work.split {
            split.share_ghosts(&mut states);
        }
        for (g, state) in states.into_iter().enumerate() {
            let w = mc + g;
            fields.pressure[w] = state.pressure;
            fields.density[w] = state.density;
            fields.number_density[w] = state.density / particles.mass[w];
            fields.viscous_velocity[w] = state.velocity;
            particles.temperature[w] = state.temperature;
            let rho0 = self.reference_density[particles.material[w] as usize];
            fields.ghost_weight[g] = weights::weight(state.density, rho0, walls.lattice_density[g]);
        }
        weights::scale_gradients(&mut work.geometry.gradient_over_r, &work.lists.moving, mc, &fields.weight_in_use);
    }

    /// Forces and heat of every fluid particle over the terms this scene composes, then
    /// the body force and the walls' heat.
    pub(super) fn interaction_pass(
        &self,
        walls: &WallGhosts<D>,
        particles: &Particles<D>,
        fields: &mut FluidFields<D>,
        work: &mut Workspace<D>,
    ) {
        let mc = self.material_count;
        pressure_terms(&fields.pressure, &fields.number_density, &mut work.pressure_term);
        let standard = self.conduction.is_some_and(|c| c.form == sph_core::ConductionForm::Standard);
        if standard {
            let positions = &particles.position;
            work.conduction_density =
                mass_density_in(positions, &particles.mass, &work.lists.moving, &self.kernel, &self.space);
            if let Some(split) = &mut work.split {
                split.share_fluid(&mut work.conduction_density[..mc]);
            }
            work.conduction_density.extend_from_slice(&fields.density[mc..]);
        }
        let h = self.kernel.smoothing_length;
        let inputs = InteractionInputs {
            kernel: &self.kernel,
            smoothing_length: h,
            smoothing_length_squared: h * h,
            first_ghost: mc,
            velocity: &fields.viscous_velocity,
            mass: &particles.mass,
            number_density: &fields.number_density,
            density: &fields.density,
            pressure: &fields.pressure,
            pressure_term: &work.pressure_term,
            viscosity: &self.particle_viscosity,
            viscous: &self.viscous,
            sound_speed: &fields.sound_speed,
            alpha: &fields.alpha,
            temperature: &particles.temperature,
            thermal_conductivity: &particles.thermal_conductivity,
            conduction_density: if standard { &work.conduction_density } else { &fields.density },
            ghost_weight: &fields.weight_in_use,
            heat_face: &walls.heat_face,
        };
        let pairs = Pairs::new(&particles.position, &work.lists.moving, &self.kernel, &self.space, &work.geometry);
        work.forces.resize(mc, ParticleForces::default());
        work.heat.resize(if self.conduction.is_some() { mc } else { 0 }, RowHeat::default());
        let (forces, heat) = (&mut work.forces, &mut work.heat);
        match self.pressure.gradient {
            PressureGradient::Symmetric => self.interact_with(&self.pressure, &inputs, &pairs, forces, heat),
            PressureGradient::Renormalised => {
                self.interact_with(&RenormalisedPressureForce, &inputs, &pairs, forces, heat)
            }
        }
        if let Some(split) = &mut work.split {
            split.share_fluid(&mut work.forces);
            split.share_fluid(&mut work.heat);
        }
        self.collect(particles, fields, work);
    }

    /// The pass with `pressure` as the pressure term and the scene's other terms.
    fn interact_with<P: InteractionTerm<D>>(
        &self,
        pressure: &P,
        inputs: &InteractionInputs<'_, D>,
        pairs: &Pairs<'_, D>,
        forces: &mut [ParticleForces<D>],
        heat: &mut [RowHeat],
    ) {
        let gradient = self.density_diffusion.as_ref().filter(|d| d.renormalised).map(|_| DensityGradient);
        with_term!(self.artificial_viscosity, |artificial| with_term!(self.viscosity, |viscosity| {
            with_term!(self.conduction, |conduction| with_term!(self.shifting, |shifting| {
                with_term!(gradient, |gradient| {
                    let terms = (pressure, (artificial, (viscosity, (conduction, (shifting, gradient)))));
                    interact(&terms, inputs, pairs, forces, heat)
                })
            }))
        }));
    }

    /// Accelerations (body force added), heat, the closest pair and the walls' heat
    /// from the pass's results, summed in particle order: the same on any thread count.
    fn collect(&self, particles: &Particles<D>, fields: &mut FluidFields<D>, work: &Workspace<D>) {
        fields.nearest = (Real::INFINITY, 0, 0);
        fields.wall_force.clear();
        fields.wall_force.extend(work.forces.iter().map(|f| f.wall_force));
        fields.nearest_distance.clear();
        fields.nearest_distance.extend(work.forces.iter().map(|f| f.nearest));
        fields.shift_direction.clear();
        if !fields.density_gradient.is_empty() {
            for (g, f) in fields.density_gradient.iter_mut().zip(&work.forces) {
                *g = f.density_gradient;
            }
        }
        if let Some(shifting) = &self.shifting {
            fields.shift_direction.extend(work.forces.iter().map(|f| f.shifting.direction(shifting.full_divergence)));
        }
        for (i, f) in work.forces.iter().enumerate() {
            fields.acceleration[i] = f.acceleration + self.body_force.acceleration(particles.temperature[i]);
            fields.heat[i] = if self.viscous_heating { f.viscous_heating } else { 0.0 };
            if f.nearest < fields.nearest.0 {
                fields.nearest = (f.nearest, i, f.nearest_index);
            }
        }
        fields.wall_heat_rate = 0.0;
        if self.conduction.is_some() {
            for (q, row) in fields.heat.iter_mut().zip(&work.heat) {
                *q += row.total;
            }
            fields.wall_heat_rate = work.heat.iter().map(|r| r.from_walls).sum();
            fields.face_heat_rate = work.heat.iter().fold([0.0; 6], |mut sum, row| {
                for (s, r) in sum.iter_mut().zip(&row.faces) {
                    *s += r;
                }
                sum
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::number_density;
    use crate::geometry::{PairGeometry, Pairs};
    use crate::kernel::Kernel;
    use crate::pressure::{PressureForce, PressureGradient, pressure_pair_force};
    use crate::terms::Off;
    use crate::viscosity::{ArtificialViscosity, MorrisViscosity};
    use sph_core::{KernelChoice, Space};
    use sph_neighbours::neighbour_lists_in;

    /// Pressure, artificial and laminar viscosity composed in one pass: the net force of
    /// a periodic cloud vanishes to rounding, the pressure pair force is antisymmetric
    /// bit for bit, and viscosity only dissipates.
    #[test]
    fn composed_pair_forces_conserve_momentum_and_only_dissipate() {
        let mut rng = fastrand::Rng::with_seed(3);
        let n = 500;
        let space =
            Space::<2> { min: Vector::<2>::zeros(), length: Vector::<2>::new(1.0, 1.0), periodic: [true, true] };
        let positions: Vec<Vector<2>> = (0..n).map(|_| Vector::<2>::new(rng.f64(), rng.f64())).collect();
        let velocity: Vec<Vector<2>> = (0..n).map(|_| Vector::<2>::new(rng.f64() - 0.5, rng.f64() - 0.5)).collect();
        let mass: Vec<Real> = (0..n).map(|_| 1.0 + rng.f64()).collect();
        let kernel = Kernel::<2>::new(KernelChoice::QuinticSpline, 0.04);
        let lists = neighbour_lists_in(&positions, n, kernel.support_radius(), space);
        let nd = number_density(&positions, &lists, &kernel);
        let pressure: Vec<Real> = (0..n).map(|_| rng.f64() * 100.0 - 20.0).collect();
        let viscosity: Vec<Real> = (0..n).map(|_| 0.1 + rng.f64()).collect();
        let mut pressure_term = Vec::new();
        pressure_terms(&pressure, &nd, &mut pressure_term);
        let alpha: Vec<Real> = (0..n).map(|k| 0.1 + 0.001 * k as Real).collect();
        let h = kernel.smoothing_length;
        let inputs = InteractionInputs {
            kernel: &kernel,
            smoothing_length: h,
            smoothing_length_squared: h * h,
            first_ghost: n,
            velocity: &velocity,
            mass: &mass,
            number_density: &nd,
            density: &nd,
            pressure: &pressure,
            pressure_term: &pressure_term,
            viscosity: &viscosity,
            viscous: &vec![true; n],
            sound_speed: &vec![10.0; n],
            alpha: &alpha,
            temperature: &vec![20.0; n],
            thermal_conductivity: &vec![0.0; n],
            conduction_density: &nd,
            ghost_weight: &[],
            heat_face: &[],
        };
        let geometry = PairGeometry::default();
        let pairs = Pairs::new(&positions, &lists, &kernel, &space, &geometry);
        let terms = (
            PressureForce { free_surface: false, gradient: PressureGradient::Symmetric },
            (
                ArtificialViscosity { low: 0.1, high: 0.1 },
                (MorrisViscosity { regularisation: 0.01 }, (Off, (Off, Off))),
            ),
        );
        let mut out = vec![ParticleForces::default(); n];
        interact(&terms, &inputs, &pairs, &mut out, &mut []);
        let total: Vector<2> = (0..n).map(|i| out[i].acceleration * mass[i]).sum();
        let scale: Real = (0..n).map(|i| (out[i].acceleration * mass[i]).norm()).sum();
        assert!(total.norm() < 1e-13 * scale, "net force {total:?} of {scale}");
        for i in 0..n {
            for &j in lists.of(i) {
                let j = j as usize;
                let rij = space.delta(&positions[i], &positions[j]);
                let rji = space.delta(&positions[j], &positions[i]);
                let (ti, tj) = (pressure_term[i], pressure_term[j]);
                let fij = pressure_pair_force(&rij, kernel.derivative_over_r(rij.norm()), ti, tj);
                let fji = pressure_pair_force(&rji, kernel.derivative_over_r(rji.norm()), tj, ti);
                assert_eq!(fij, -fji);
            }
        }
        assert!(out.iter().all(|f| f.viscous_heating >= 0.0));
    }
}
