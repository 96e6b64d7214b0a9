//! The density pass: one loop over each fluid particle's neighbours for every
//! density-pass term of the scene, then the equation of state of each particle.
//!
//! Terms ([`crate::terms::DensityTerm`]): the density model ([`crate::density`]), the
//! smoothed EOS temperature ([`crate::eos::smoothed_temperature`]), the viscosity
//! switch's ∇·v ([`crate::viscosity::monaghan`]) and density diffusion
//! ([`crate::density_diffusion`], continuity only).

use rayon::prelude::*;
use sph_core::{Particles, Real, Vector};

use super::{FluidFields, FluidModel, Workspace};
use crate::density::DensityModel;
use crate::eos::TemperatureSmoothing;
use crate::geometry::BATCH;
use crate::terms::{DensityInputs, DensitySums, DensityTerm, Neighbour};
use crate::viscosity::ViscositySwitch;
use crate::walls::{WallGhosts, weights};
use crate::with_term;

/// Every fluid particle's sums over its neighbours (self included), in parallel; each
/// particle's own loop, so the result does not depend on the thread count. Also returns
/// how many pairs the loops visited (self pairs included). Where the terms read the
/// kernel gradient and not its value, the pairs' gradients are computed first and kept
/// for the interaction pass; otherwise each loop computes what it reads from one square
/// root, and none are kept ([`crate::geometry`]).
fn sum_pairs<const D: usize, T: DensityTerm<D>>(
    terms: &T,
    inputs: &DensityInputs<'_, D>,
    model: &FluidModel<D>,
    positions: &[Vector<D>],
    work: &mut Workspace<D>,
) -> (Vec<DensitySums>, usize) {
    let store = T::KERNEL_GRADIENT && !T::KERNEL_VALUE;
    if store {
        work.geometry.update(positions, &work.lists.moving, &model.kernel, &model.space);
    } else {
        work.geometry.clear();
    }
    let pairs = work.pairs(model, positions);
    let kernel = &model.kernel;
    let (sums, counts): (Vec<DensitySums>, Vec<u32>) = (0..model.material_count)
        .into_par_iter()
        .with_min_len(64)
        .map(|i| {
            let (mut sums, mut count) = (DensitySums::default(), 0);
            if store {
                for (j, r_ij, r2, gradient_over_r) in pairs.with_stored_gradients(i) {
                    count += 1;
                    terms.pair(inputs, i, &Neighbour::new(j, r_ij, r2, gradient_over_r), 0.0, &mut sums);
                }
            } else {
                // Zero where a term does not read it, as the terms expect.
                let (mut value, mut gradient) = ([0.0; BATCH], [0.0; BATCH]);
                pairs.for_each_batch(i, |near| {
                    let n = near.len();
                    count += n as u32;
                    match (T::KERNEL_VALUE, T::KERNEL_GRADIENT) {
                        (true, true) => kernel.both_of_squared(near.squared, &mut value[..n], &mut gradient[..n]),
                        (true, false) => kernel.values_of_squared(near.squared, &mut value[..n]),
                        (false, true) => kernel.derivatives_over_r_of_squared(near.squared, &mut gradient[..n]),
                        (false, false) => {}
                    }
                    for k in 0..n {
                        let (j, r_ij, r2) = (near.index[k] as usize, near.offset[k], near.squared[k]);
                        let neighbour = Neighbour::new(j, r_ij, r2, gradient[k]);
                        terms.pair(inputs, i, &neighbour, value[k], &mut sums);
                    }
                });
            }
            (sums, count)
        })
        .unzip();
    (sums, counts.iter().map(|&c: &u32| c as usize).sum())
}

impl<const D: usize> FluidModel<D> {
    /// n, the EOS temperature, ρ and p of every fluid particle, the viscosity switch's
    /// ∇·v and sound speeds, the walls' work from changed ghost weights, and the count of
    /// pairs within the support.
    pub(super) fn density_pass(
        &self,
        walls: &WallGhosts<D>,
        particles: &Particles<D>,
        fields: &mut FluidFields<D>,
        work: &mut Workspace<D>,
        dt: Real,
    ) {
        let (mut sums, visited) = self.pair_sums(walls, particles, fields, work);
        fields.pairs = work.pair_count(visited, self.material_count);
        if let Some(split) = &mut work.split {
            split.share_fluid(&mut sums);
        }
        let mc = self.material_count;
        let smoothing = self.temperature_smoothing.is_some();
        for (i, (t, sum)) in fields.eos_temperature.iter_mut().zip(&sums).enumerate() {
            *t = if smoothing { TemperatureSmoothing::temperature(sum) } else { particles.temperature[i] };
        }
        self.particle_states(particles, fields, &sums, dt);
        if let DensityModel::Summation(_) = self.density {
            let change: Vec<Real> = sums.iter().map(|s| s.weight_change).collect();
            let eos = |i: usize| *self.eos_of(particles, i);
            fields.wall_work +=
                weights::weight_change_work(&change, &particles.mass, &fields.density, &fields.eos_temperature, eos);
        }
        fields.weight_in_use.clone_from(&fields.ghost_weight);
        if !fields.alpha.is_empty() {
            let (density, eos_temperature) = (&fields.density, &fields.eos_temperature);
            fields.sound_speed.par_iter_mut().enumerate().with_min_len(1024).for_each(|(i, c)| {
                let c2 = self.eos_of(particles, i).sound_speed_squared(density[i], eos_temperature[i]);
                *c = c2.max(0.0).sqrt();
            });
        }
        if self.artificial_viscosity.and_then(|a| a.switch()).is_some() {
            fields.divergence =
                (0..mc).map(|i| ViscositySwitch::divergence(&sums[i], fields.number_density[i])).collect();
        }
    }

    /// The pass itself, over the terms this scene composes.
    fn pair_sums(
        &self,
        walls: &WallGhosts<D>,
        particles: &Particles<D>,
        fields: &FluidFields<D>,
        work: &mut Workspace<D>,
    ) -> (Vec<DensitySums>, usize) {
        let inputs = DensityInputs {
            kernel: &self.kernel,
            first_ghost: self.material_count,
            velocity: &particles.velocity,
            ghost_velocity: &walls.velocity,
            ghost_weight: &fields.ghost_weight,
            previous_weight: &fields.weight_in_use,
            temperature: &particles.temperature,
            number_density: &fields.number_density,
            density: &fields.density,
            density_gradient: &fields.density_gradient,
        };
        let positions = &particles.position;
        let switch = self.artificial_viscosity.and_then(|a| a.switch());
        with_term!(self.temperature_smoothing, |smoothing| with_term!(switch, |switch| match &self.density {
            DensityModel::Summation(summation) =>
                sum_pairs(&(summation, (smoothing, switch)), &inputs, self, positions, work),
            DensityModel::Continuity(continuity) => with_term!(self.density_diffusion, |diffusion| {
                sum_pairs(&(continuity, (smoothing, (switch, diffusion))), &inputs, self, positions, work)
            }),
        }))
    }

    /// n, ρ = m n and p = p(ρ, T) of each fluid particle, in parallel (the EOS, a power
    /// law for Tait and eq. 10, is the costly part).
    fn particle_states(&self, particles: &Particles<D>, fields: &mut FluidFields<D>, sums: &[DensitySums], dt: Real) {
        let mc = self.material_count;
        let eos_temperature = &fields.eos_temperature;
        fields.number_density[..mc]
            .par_iter_mut()
            .zip(&mut fields.density[..mc])
            .zip(&mut fields.pressure[..mc])
            .zip(&mut fields.viscous_velocity[..mc])
            .enumerate()
            .with_min_len(1024)
            .for_each(|(i, (((n, rho), pressure), viscous_velocity))| {
                *n = match self.density {
                    DensityModel::Summation(_) => sums[i].number,
                    DensityModel::Continuity(_) => match &self.density_diffusion {
                        None => *n + dt * sums[i].number,
                        Some(d) => {
                            *n + dt * (sums[i].number + d.rate(&sums[i], particles.material[i], particles.mass[i]))
                        }
                    },
                };
                *rho = particles.mass[i] * *n;
                *pressure = self.pressure.clamp(self.eos_of(particles, i).pressure(*rho, eos_temperature[i]));
                *viscous_velocity = particles.velocity[i];
            });
    }
}
