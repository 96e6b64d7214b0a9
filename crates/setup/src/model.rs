//! What moves a scene's particles, resolved once from the case into physics' runtime
//! models: a static scene has none (conduction only, on an operator assembled once);
//! a fluid composes the terms its `[fluid]` table asks for ([`FluidModel`]). This is
//! the only place the case file's model enums are matched.

use sph_core::{Particles, Real, Space};
use sph_physics::body_force::{BodyForce, Boussinesq};
use sph_physics::conduction::Conduction;
use sph_physics::density::{Continuity, DensityModel, Summation, lattice_number_density};
use sph_physics::density_diffusion::DensityDiffusion;
use sph_physics::eos::{EquationOfState, Linear, Tait, TemperatureEos, TemperatureSmoothing};
use sph_physics::pressure::{PressureForce, PressureGradient};
use sph_physics::shifting::ParticleShifting;
use sph_physics::viscosity::{ArtificialViscosity, MorrisViscosity};
use sph_physics::walls::WallGhosts;
use sph_physics::{FluidModel, Kernel};

use crate::Material;
use crate::case::{self, BuoyancyModel, Case, EquationOfStateSpec};

/// What moves the particles.
#[derive(Clone, Debug)]
pub enum Model<const D: usize> {
    /// Nothing moves: neighbours and pair coefficients are built once and no pressure,
    /// viscosity or gravity is computed.
    Static,
    /// A weakly compressible fluid.
    Fluid(Box<FluidModel<D>>),
}

/// The model of `case`. A fluid's masses become m = ρ0/n0 (n0: the lattice's number
/// density), so the initial lattice is at ρ0 exactly (or, compressed by
/// `fluid.hydrostatic_start`, on the column's profile).
pub fn resolve<const D: usize>(
    case: &Case,
    kernel: &Kernel<D>,
    space: Space<D>,
    materials: &[Material],
    walls: &WallGhosts<D>,
    particles: &mut Particles<D>,
) -> Model<D> {
    let Some(fluid) = &case.fluid else { return Model::Static };
    let n0 = lattice_number_density(kernel, case.resolution.spacing);
    for i in 0..particles.len() {
        particles.mass[i] = materials[particles.material[i] as usize].density / n0;
    }
    let material_count = particles.len() - walls.len();
    Model::Fluid(Box::new(FluidModel {
        kernel: *kernel,
        space,
        material_count,
        lattice_number_density: n0,
        reference_density: materials.iter().map(|m| m.density).collect(),
        neighbour_skin: case.resolution.neighbour_skin,
        density: match fluid.density {
            case::DensityModel::Summation => DensityModel::Summation(Summation),
            case::DensityModel::Continuity => DensityModel::Continuity(Continuity),
        },
        density_diffusion: density_diffusion(fluid, kernel, materials),
        equations_of_state: materials.iter().map(|m| equation_of_state(fluid, m.density)).collect(),
        temperature_smoothing: temperature_smoothing(fluid),
        pressure: PressureForce {
            free_surface: fluid.free_surface,
            gradient: match fluid.pressure_gradient {
                case::PressureGradient::Symmetric => PressureGradient::Symmetric,
                case::PressureGradient::Renormalised => PressureGradient::Renormalised,
            },
        },
        viscosity: materials
            .iter()
            .any(|m| m.viscosity > 0.0)
            .then_some(MorrisViscosity { regularisation: fluid.viscosity_regularisation }),
        artificial_viscosity: (fluid.artificial_viscosity > 0.0).then(|| ArtificialViscosity {
            low: fluid.artificial_viscosity,
            high: fluid.artificial_viscosity_max.filter(|&m| m > 0.0).unwrap_or(fluid.artificial_viscosity),
        }),
        viscous_heating: fluid.viscous_heating,
        body_force: body_force(fluid),
        conduction: (0..material_count).any(|i| particles.thermal_conductivity[i] > 0.0).then_some(Conduction {
            form: case.conduction.form,
            mean: case.conduction.conductivity_mean,
            regularisation: case.conduction.regularisation,
        }),
        shifting: fluid
            .particle_shifting
            .filter(|&a| a > 0.0)
            .map(|coefficient| ParticleShifting::new(coefficient, kernel, case.resolution.spacing)),
        density_at_ghost_temperature: expansion(fluid).coefficient > 0.0,
        particle_viscosity: particles.material.iter().map(|&m| materials[m as usize].viscosity).collect(),
        viscous: (0..particles.len())
            .map(|i| i < material_count || walls.velocity[i - material_count].viscous())
            .collect(),
        kinematic_viscosity: materials.iter().map(|m| m.viscosity / m.density).collect(),
    }))
}

/// The thermal expansion of the EOS reference density: the EOS-driven buoyancy model's,
/// none under Boussinesq (which scales the body force instead).
fn expansion(fluid: &case::Fluid) -> sph_core::ThermalExpansion {
    fluid.buoyancy.and_then(|b| b.eos_expansion()).unwrap_or_default()
}

/// The equation of state of a material of density ρ0 (paper eqs. 8-10).
fn equation_of_state(fluid: &case::Fluid, reference_density: Real) -> EquationOfState {
    let expansion = expansion(fluid);
    match fluid.equation_of_state {
        EquationOfStateSpec::Linear { sound_speed, background_pressure } => {
            EquationOfState::Linear(Linear { sound_speed, reference_density, background_pressure, expansion })
        }
        EquationOfStateSpec::Tait { sound_speed, gamma, background_pressure } => {
            EquationOfState::Tait(Tait { sound_speed, reference_density, gamma, background_pressure, expansion })
        }
        EquationOfStateSpec::Temperature { coefficient, gamma } => {
            EquationOfState::Temperature(TemperatureEos { coefficient, reference_density, gamma })
        }
    }
}

/// Eq. 10 and thermal expansion read the kernel-smoothed temperature; thermal
/// expansion takes the wall ghosts into the mean.
fn temperature_smoothing(fluid: &case::Fluid) -> Option<TemperatureSmoothing> {
    let expands = expansion(fluid).coefficient > 0.0;
    let eq10 = matches!(fluid.equation_of_state, EquationOfStateSpec::Temperature { .. });
    (eq10 || expands).then_some(TemperatureSmoothing { with_ghosts: expands })
}

fn body_force<const D: usize>(fluid: &case::Fluid) -> BodyForce<D> {
    let boussinesq = fluid.buoyancy.filter(|b| b.model == BuoyancyModel::Boussinesq).map(|b| Boussinesq {
        expansion_coefficient: b.expansion_coefficient,
        reference_temperature: b.reference_temperature,
        uniform: if b.reduced_pressure { 0.0 } else { 1.0 },
    });
    BodyForce { gravity: sph_core::Vector::<D>::from_column_slice(&fluid.gravity), boussinesq }
}

/// δ-SPH density diffusion (`fluid.density_diffusion`), with each material's c0.
fn density_diffusion<const D: usize>(
    fluid: &case::Fluid,
    kernel: &Kernel<D>,
    materials: &[Material],
) -> Option<DensityDiffusion> {
    let coefficient = fluid.density_diffusion.filter(|&d| d > 0.0)?;
    let sound_speed = materials
        .iter()
        .map(|m| equation_of_state(fluid, m.density).reference_sound_speed().expect("the case check refuses eq. 10"))
        .collect();
    Some(DensityDiffusion {
        coefficient,
        smoothing_length: kernel.smoothing_length,
        sound_speed,
        renormalised: fluid.density_diffusion_form == case::DensityDiffusionForm::Renormalised,
    })
}
