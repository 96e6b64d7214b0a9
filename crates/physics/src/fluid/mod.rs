//! The fluid: weakly compressible SPH in the particle-number-density form, composed of
//! the terms a scene needs.
//!
//! [`FluidModel`] is the immutable composition setup resolves from a case: one field per
//! term, `None` where the scene lacks it. [`FluidFields`] is the fluid's live state
//! (structure of arrays, beside the particle store). [`FluidModel::evaluate`] computes
//! the rates at the current positions, in four stages:
//! 1. neighbours: Verlet lists with a skin, and (∂W/∂r)/r of every pair ([`workspace`]);
//! 2. the density pass ([`density_pass`]): number density (summation or continuity,
//!    with density diffusion), the smoothed EOS temperature and the viscosity switch's
//!    ∇·v, then ρ = m n and p from the equation of state of each material;
//! 3. the wall ghosts ([`crate::walls`]): pressure, density, viscous velocity and
//!    temperature from the fluid beside them, and their weights;
//! 4. the interaction pass ([`interaction`]): pressure, artificial and laminar viscosity,
//!    conduction heat and the particle-shifting gradient, then the body force.
//!
//! The time loop (sph-integrate) wraps this in kick-drift-kick leapfrog. Over several
//! ranks, each rank runs stages 1, 3 and the pair loops of 2 and 4 for its own rows and
//! gathers the rest ([`split`]).
//!
//! Free surfaces: summation density is deficient where a particle's support is cut by
//! the surface (a flat surface's top row has about 0.6 n0), which gives tension, or with
//! negative pressures clamped gives no resistance at all: under gravity the top rows
//! then fall into the rows below until pairs collapse (seen on the hydrostatic tank and
//! the dam break, caught by the collapse check). Free-surface cases therefore integrate
//! the continuity density from the lattice value n0 (`fluid.density = "continuity"`), so
//! no deficit arises, and clamp negative pressures at zero (`fluid.free_surface`).

pub mod density_pass;
pub mod interaction;
pub mod split;
pub mod workspace;

use rayon::prelude::*;
use sph_core::{Particles, Real, Space, Stage, StageTimes, Vector};

pub use workspace::Workspace;

use crate::body_force::BodyForce;
use crate::conduction::Conduction;
use crate::density::DensityModel;
use crate::density_diffusion::DensityDiffusion;
use crate::eos::{EquationOfState, TemperatureSmoothing};
use crate::kernel::Kernel;
use crate::pressure::PressureForce;
use crate::shifting::ParticleShifting;
use crate::viscosity::{ArtificialViscosity, MorrisViscosity};
use crate::walls::WallGhosts;

/// The terms of a moving fluid and the constants they share, resolved once by setup.
#[derive(Clone, Debug)]
pub struct FluidModel<const D: usize> {
    pub kernel: Kernel<D>,
    pub space: Space<D>,
    /// Particles `0..material_count` are fluid; the rest are wall ghosts.
    pub material_count: usize,
    /// The lattice's number density n0 = Σ_k W(|k| dx), 1/m^D (fluid masses are ρ0/n0).
    pub lattice_number_density: Real,
    /// ρ0 of each material, kg/m^D.
    pub reference_density: Vec<Real>,
    /// Verlet skin of the neighbour lists, a fraction of the support.
    pub neighbour_skin: Real,
    pub density: DensityModel,
    pub density_diffusion: Option<DensityDiffusion>,
    /// The equation of state of each material.
    pub equations_of_state: Vec<EquationOfState>,
    /// Whether the EOS reads the kernel-smoothed temperature (eq. 10, thermal expansion).
    pub temperature_smoothing: Option<TemperatureSmoothing>,
    pub pressure: PressureForce,
    pub viscosity: Option<MorrisViscosity>,
    pub artificial_viscosity: Option<ArtificialViscosity>,
    /// Add the viscous dissipation to the particles' internal energy.
    pub viscous_heating: bool,
    pub body_force: BodyForce<D>,
    pub conduction: Option<Conduction>,
    /// Particle shifting in the drift ([`crate::shifting`]).
    pub shifting: Option<ParticleShifting>,
    /// Under thermal expansion a ghost's density follows its own temperature
    /// ([`crate::walls::FluidSide::density_at_ghost_temperature`]).
    pub density_at_ghost_temperature: bool,
    /// μ of every particle, Pa s, and whether it enters the viscous term (free-slip
    /// ghosts do not).
    pub particle_viscosity: Vec<Real>,
    pub viscous: Vec<bool>,
    /// ν = μ/ρ0 of each material, m²/s (the viscous time-step limit).
    pub kinematic_viscosity: Vec<Real>,
}

/// The fluid's live state beside the particle store: what a step carries to the next
/// and what the outputs show. Arrays over every particle (fluid first, then ghosts)
/// unless marked "fluid".
#[derive(Clone, Debug, Default)]
pub struct FluidFields<const D: usize> {
    /// n, 1/m^D (ghosts: ρ_w/m_w).
    pub number_density: Vec<Real>,
    /// ρ, kg/m^D.
    pub density: Vec<Real>,
    /// p, Pa.
    pub pressure: Vec<Real>,
    /// The temperature each fluid particle's EOS read at the last evaluation, °C (fluid).
    pub eos_temperature: Vec<Real>,
    /// Sound speed and artificial-viscosity α of each fluid particle (empty without it).
    pub sound_speed: Vec<Real>,
    pub alpha: Vec<Real>,
    /// ∇·v of each fluid particle, 1/s (kept only under the viscosity switch).
    pub divergence: Vec<Real>,
    /// The velocity every particle shows the viscous term, m/s: fluid its own, no-slip
    /// ghosts 2 v_wall − ṽ (for sampling a velocity field up to the wall).
    pub viscous_velocity: Vec<Vector<D>>,
    /// How many lattice particles each ghost stands for ([`crate::walls::weights`]), as
    /// the last ghost states left them and as the last evaluation used them.
    pub ghost_weight: Vec<Real>,
    pub weight_in_use: Vec<Real>,
    /// Total acceleration of each fluid particle (body force included), m/s² (fluid).
    pub acceleration: Vec<Vector<D>>,
    /// Heat into each fluid particle (conduction and viscous dissipation), W (2D: W/m).
    pub heat: Vec<Real>,
    /// The non-conservative wall pressure force on each fluid particle, N (fluid).
    pub wall_force: Vec<Vector<D>>,
    /// Work done on the fluid by the walls since t = 0, J (2D: J/m): their pressure
    /// forces (Adami walls are not derived from an energy) and the elastic energy their
    /// changing weights add to the fluid's summation density.
    pub wall_work: Real,
    /// Conduction heat into the fluid through the walls, W (2D: W/m), in all and through
    /// each fixed-temperature face (indexed as the case's face names).
    pub wall_heat_rate: Real,
    pub face_heat_rate: [Real; 6],
    /// The closest pair of the last evaluation: (distance in m, i, j).
    pub nearest: (Real, usize, usize),
    /// Distance from each fluid particle to its nearest neighbour, m (fluid).
    pub nearest_distance: Vec<Real>,
    /// The gradient each fluid particle's next drift shifts it down, 1/m (fluid; empty
    /// without particle shifting).
    pub shift_direction: Vec<Vector<D>>,
    /// The renormalised density gradient of each fluid particle at the last evaluation,
    /// kg/m^(D+1) (fluid; empty unless the renormalised density diffusion reads it).
    pub density_gradient: Vec<Vector<D>>,
    /// Neighbour pairs within the support (self pairs excluded) at the last evaluation.
    pub pairs: usize,
}

impl<const D: usize> FluidModel<D> {
    /// The fields of a fluid at rest on its lattice, before the first evaluation.
    pub fn fields(&self, particles: &Particles<D>) -> FluidFields<D> {
        let (n, mc) = (particles.len(), self.material_count);
        let alpha = self.artificial_viscosity.map_or(Vec::new(), |a| vec![a.low; mc]);
        FluidFields {
            number_density: vec![self.lattice_number_density; n],
            density: vec![0.0; n],
            pressure: vec![0.0; n],
            eos_temperature: vec![0.0; mc],
            sound_speed: if alpha.is_empty() { Vec::new() } else { vec![0.0; mc] },
            alpha,
            divergence: Vec::new(),
            viscous_velocity: particles.velocity.clone(),
            ghost_weight: vec![1.0; n - mc],
            weight_in_use: vec![1.0; n - mc],
            acceleration: vec![Vector::<D>::zeros(); mc],
            heat: vec![0.0; mc],
            wall_force: vec![Vector::<D>::zeros(); mc],
            wall_work: 0.0,
            wall_heat_rate: 0.0,
            face_heat_rate: [0.0; 6],
            nearest: (Real::INFINITY, 0, 0),
            nearest_distance: vec![Real::INFINITY; mc],
            shift_direction: Vec::new(),
            density_gradient: if self.density_diffusion.as_ref().is_some_and(|d| d.renormalised) {
                vec![Vector::<D>::zeros(); mc]
            } else {
                Vec::new()
            },
            pairs: 0,
        }
    }

    /// The EOS of particle i's material.
    #[inline]
    pub fn eos_of(&self, particles: &Particles<D>, i: usize) -> &EquationOfState {
        &self.equations_of_state[particles.material[i] as usize]
    }

    /// Densities, pressures, wall ghosts, forces and heat at the current positions
    /// (module docs); `dt` is the step being taken (the continuity density integrates
    /// over it; 0 at the start of a run).
    pub fn evaluate(
        &self,
        walls: &WallGhosts<D>,
        particles: &mut Particles<D>,
        fields: &mut FluidFields<D>,
        work: &mut Workspace<D>,
        dt: Real,
        times: &mut StageTimes,
    ) {
        let started = std::time::Instant::now();
        // Over ranks, each stage's gathers are booked to the exchange.
        let mut exchanged = work.split.as_ref().map_or(0.0, |s| s.seconds);
        let mut lap = |stage: Stage, started, work: &Workspace<D>| {
            let now = times.lap(stage, started);
            if let Some(split) = &work.split {
                times.rebook(split.seconds - exchanged, stage, Stage::Exchange);
                exchanged = split.seconds;
            }
            now
        };
        work.update(self, walls, &particles.position);
        let started = lap(Stage::Neighbours, started, work);
        self.density_pass(walls, particles, fields, work, dt);
        let started = lap(Stage::Density, started, work);
        self.update_ghosts(walls, particles, fields, work);
        let started = lap(Stage::Walls, started, work);
        self.interaction_pass(walls, particles, fields, work);
        lap(Stage::Forces, started, work);
    }

    /// (CFL, viscous, force) time-step limits at the current state, s: 0.25 h/(c + |v|)_max
    /// (Monaghan 1992, c² = ∂p/∂ρ from the EOS), 0.125 h²/ν_max (Morris, Fox & Zhu 1997)
    /// and 0.25 √(h/|a|_max) (Monaghan 1992).
    pub fn time_step_limits(&self, particles: &Particles<D>, fields: &FluidFields<D>) -> (Real, Real, Real) {
        let h = self.kernel.smoothing_length;
        // Maxima in parallel: max is exact, so the result does not depend on the thread count.
        let (c_max, v_max, a_max, nu_max) = (0..self.material_count)
            .into_par_iter()
            .with_min_len(1024)
            .map(|i| {
                let c2 = self.eos_of(particles, i).sound_speed_squared(fields.density[i], fields.eos_temperature[i]);
                (
                    c2.max(0.0).sqrt(),
                    particles.velocity[i].norm(),
                    fields.acceleration[i].norm(),
                    self.kinematic_viscosity[particles.material[i] as usize],
                )
            })
            .reduce(
                || (0.0 as Real, 0.0 as Real, 0.0 as Real, 0.0 as Real),
                |a, b| (a.0.max(b.0), a.1.max(b.1), a.2.max(b.2), a.3.max(b.3)),
            );
        let cfl = if c_max + v_max > 0.0 { 0.25 * h / (c_max + v_max) } else { Real::INFINITY };
        let viscous = if nu_max > 0.0 { 0.125 * h * h / nu_max } else { Real::INFINITY };
        let force = if a_max > 0.0 { 0.25 * (h / a_max).sqrt() } else { Real::INFINITY };
        (cfl, viscous, force)
    }

    /// Advances the viscosity switch's α over a step of `dt` s (no switch: nothing).
    pub fn update_switch(&self, fields: &mut FluidFields<D>, dt: Real) {
        if let Some(switch) = self.artificial_viscosity.and_then(|a| a.switch())
            && !fields.alpha.is_empty()
        {
            let h = self.kernel.smoothing_length;
            switch.update(&mut fields.alpha, &fields.divergence, &fields.sound_speed, h, dt);
        }
    }

    /// Kinetic energy Σ ½ m v² over the fluid, J (2D: J/m).
    pub fn kinetic_energy(&self, particles: &Particles<D>) -> Real {
        (0..self.material_count).map(|i| 0.5 * particles.mass[i] * particles.velocity[i].norm_squared()).sum()
    }

    /// Potential energy −Σ m g·x, J (2D: J/m).
    pub fn potential_energy(&self, particles: &Particles<D>) -> Real {
        let g = &self.body_force.gravity;
        (0..self.material_count).map(|i| -particles.mass[i] * g.dot(&particles.position[i])).sum()
    }

    /// Elastic (compression) energy Σ m e(ρ) at each particle's temperature, J (2D: J/m).
    pub fn elastic_energy(&self, particles: &Particles<D>, fields: &FluidFields<D>) -> Real {
        (0..self.material_count)
            .map(|i| {
                particles.mass[i]
                    * self.eos_of(particles, i).elastic_energy(fields.density[i], particles.temperature[i])
            })
            .sum()
    }

    /// Total momentum Σ m v, kg m/s (2D: per metre).
    pub fn momentum(&self, particles: &Particles<D>) -> Vector<D> {
        (0..self.material_count).map(|i| particles.velocity[i] * particles.mass[i]).sum()
    }
}
