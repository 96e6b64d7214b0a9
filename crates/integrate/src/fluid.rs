//! The fluid model: weakly compressible SPH in the particle-number-density form.
//!
//! One step ([`FluidModel::step`]) is kick-drift-kick leapfrog:
//! 1. v ← v + ½ dt a;  x ← x + dt v (wrapped on periodic axes);
//! 2. neighbours rebuilt from scratch (no skin, so the interactions are exactly
//!    those of the current positions);
//! 3. n_i = Σ_j W_ij over fluid and wall particles, ρ_i = m_i n_i, p_i = p(ρ_i, T_i);
//! 4. walls (Adami et al. 2012): p_w extrapolated with the hydrostatic term,
//!    ρ_w from the inverted EOS, no-slip ghost velocity, mirrored wall temperature;
//! 5. forces (Hu & Adams 2006 pressure, Morris et al. 1997 viscosity, gravity) and
//!    heat (paper eq. 6 or 7, plus viscous dissipation);
//! 6. v ← v + ½ dt a;  T ← T + dt q/(m c).
//!
//! Free surfaces: summation density is deficient where a particle's support
//! is cut by the surface (a flat surface's top row has about 0.6 n0), which
//! gives tension, or with negative pressures clamped gives no resistance at
//! all: under gravity the top rows then fall into the rows below until pairs
//! collapse (seen on the hydrostatic tank and the dam break, caught by the
//! collapse check). Free-surface cases therefore integrate the number-density
//! continuity equation dn_i/dt = Σ_j v_ij·∇_i W_ij from the lattice value n0
//! (`fluid.density = "continuity"`), so no deficit arises, and clamp negative
//! pressures at zero (`fluid.free_surface = true`, walls included) so that
//! splashes feel no tension.

use rayon::prelude::*;
use sph_core::{Real, Vector};
use sph_neighbours::{CellList, NeighbourLists};
use sph_physics::Kernel;
use sph_physics::conduction::{ConductionInputs, ConductionOperator};
use sph_physics::density::{lattice_number_density, mass_density_in};
use sph_physics::eos::EquationOfState;
use sph_physics::geometry::PairGeometry;
use sph_physics::momentum::{self, MomentumInputs, ParticleForces};
use sph_physics::walls::WallSums;
use sph_setup::{DensityModel, EquationOfStateSpec, GhostThermal, GhostVelocity, Scene};

use crate::{Limiter, Status};

/// The fluid neighbours of every ghost, by transposing the fluid lists' fluid→ghost
/// pairs (the pair relation is symmetric). Built in fluid-index order, so each ghost's
/// list is sorted and independent of the thread count.
fn ghost_lists(fluid_lists: &NeighbourLists, first_ghost: usize, ghosts: usize) -> NeighbourLists {
    let mut counts = vec![0usize; ghosts + 1];
    for &j in &fluid_lists.indices {
        if j as usize >= first_ghost {
            counts[j as usize - first_ghost + 1] += 1;
        }
    }
    for g in 0..ghosts {
        counts[g + 1] += counts[g];
    }
    let mut fill = counts.clone();
    let mut indices = vec![0u32; counts[ghosts]];
    for i in 0..first_ghost {
        for &j in fluid_lists.of(i) {
            if j as usize >= first_ghost {
                let g = j as usize - first_ghost;
                indices[fill[g]] = i as u32;
                fill[g] += 1;
            }
        }
    }
    NeighbourLists { offsets: counts, indices }
}

/// A pair closer than this fraction of the lattice spacing counts as collapsed.
pub const COLLAPSE_FRACTION: Real = 0.1;

/// The state of a moving scene beyond the particle store.
pub struct FluidModel<const D: usize> {
    /// Equation of state of each material (ρ0 = the material's density).
    eos: Vec<EquationOfState>,
    gravity: Vector<D>,
    free_surface: bool,
    density_model: DensityModel,
    viscosity_regularisation: Real,
    viscous_heating: bool,
    artificial_viscosity: Real,
    /// Sound speed of every fluid particle, m/s (kept only with artificial viscosity).
    sound_speed: Vec<Real>,
    pub safety: Real,
    /// μ of every particle, Pa s.
    viscosity: Vec<Real>,
    /// Whether each particle enters the viscous term (free-slip ghosts do not).
    viscous: Vec<bool>,
    /// n of every particle, 1/m^D (ghosts: ρ_w / m_w).
    pub number_density: Vec<Real>,
    /// ρ of every particle, kg/m^D.
    pub density: Vec<Real>,
    /// p of every particle, Pa.
    pub pressure: Vec<Real>,
    /// Velocity the viscous term sees: the particle's own, or a ghost's no-slip velocity.
    viscous_velocity: Vec<Vector<D>>,
    /// Total acceleration of each fluid particle (gravity included), m/s².
    pub acceleration: Vec<Vector<D>>,
    /// Heat into each fluid particle (conduction and viscous dissipation), W (2D: W/m).
    heat: Vec<Real>,
    /// Conduction heat into the fluid through the walls, W (2D: W/m).
    wall_heat_rate: Real,
    forces: Vec<ParticleForces<D>>,
    /// The closest pair seen in the last force evaluation: (distance, i, j).
    pub nearest: (Real, usize, usize),
    pairs: usize,
    conducts: bool,
    /// The step being taken (continuity density integrates over it).
    dt: Real,
    /// The non-conservative wall pressure force on each fluid particle at the last evaluation, N.
    wall_force: Vec<Vector<D>>,
    /// Work done on the fluid by the wall pressure forces since t = 0, J (2D: J/m): the
    /// part of the energy balance that Adami walls, not being derived from an energy, add.
    pub wall_work: Real,
}

impl<const D: usize> FluidModel<D> {
    /// Sets fluid masses to m = ρ0/n0 (n0: the lattice's number density), so the
    /// initial lattice is at ρ0 exactly, and evaluates the forces at t = 0.
    pub fn new(scene: &mut Scene<D>, kernel: &Kernel<D>) -> Self {
        let spec = scene.fluid.clone().expect("a fluid scene");
        let n0 = lattice_number_density(kernel, scene.spacing);
        let p = &mut scene.particles;
        for i in 0..p.len() {
            p.mass[i] = scene.materials[p.material[i] as usize].density / n0;
        }
        let eos = scene
            .materials
            .iter()
            .map(|m| match spec.equation_of_state {
                EquationOfStateSpec::Linear { sound_speed, background_pressure } => {
                    EquationOfState::Linear { sound_speed, reference_density: m.density, background_pressure }
                }
                EquationOfStateSpec::Tait { sound_speed, gamma, background_pressure } => {
                    EquationOfState::Tait { sound_speed, reference_density: m.density, gamma, background_pressure }
                }
            })
            .collect();
        let n = p.len();
        let mc = scene.material_count;
        let viscosity = (0..n).map(|i| scene.materials[p.material[i] as usize].viscosity).collect();
        let viscous =
            (0..n).map(|i| i < mc || matches!(scene.ghost_velocity[i - mc], GhostVelocity::NoSlip { .. })).collect();
        let conducts = (0..mc).any(|i| p.thermal_conductivity[i] > 0.0);
        let mut model = FluidModel {
            eos,
            gravity: spec.gravity,
            free_surface: spec.free_surface,
            density_model: spec.density,
            viscosity_regularisation: spec.viscosity_regularisation,
            viscous_heating: spec.viscous_heating,
            artificial_viscosity: spec.artificial_viscosity,
            sound_speed: if spec.artificial_viscosity > 0.0 { vec![0.0; mc] } else { Vec::new() },
            safety: spec.safety,
            viscosity,
            viscous,
            number_density: vec![n0; n],
            density: vec![0.0; n],
            pressure: vec![0.0; n],
            viscous_velocity: scene.velocity.clone(),
            acceleration: vec![Vector::<D>::zeros(); mc],
            heat: vec![0.0; mc],
            wall_heat_rate: 0.0,
            forces: vec![ParticleForces::default(); mc],
            nearest: (Real::INFINITY, 0, 0),
            pairs: 0,
            conducts,
            dt: 0.0,
            wall_force: vec![Vector::<D>::zeros(); mc],
            wall_work: 0.0,
        };
        model.evaluate(scene, kernel);
        model
    }

    pub fn pair_count(&self) -> usize {
        self.pairs
    }

    /// The EOS of particle i's material.
    fn eos_of(&self, scene: &Scene<D>, i: usize) -> &EquationOfState {
        &self.eos[scene.particles.material[i] as usize]
    }

    /// One kick-drift-kick step of size `dt` (see the module docs).
    pub fn step(
        &mut self,
        scene: &mut Scene<D>,
        kernel: &Kernel<D>,
        heat_capacity_mass: &[Real],
        dt: Real,
        wall_heat: &mut Real,
    ) {
        self.dt = dt;
        let mc = scene.material_count;
        let space = scene.space;
        {
            let p = &mut scene.particles;
            let v = &mut scene.velocity;
            for i in 0..mc {
                v[i] += self.acceleration[i] * (0.5 * dt);
                p.position[i] += v[i] * dt;
                space.wrap(&mut p.position[i]);
            }
        }
        let before = std::mem::take(&mut self.wall_force);
        self.evaluate(scene, kernel);
        // Work over the step by the trapezoidal rule at the drift velocity: second order.
        self.wall_work +=
            dt * (0..mc).map(|i| 0.5 * (before[i] + self.wall_force[i]).dot(&scene.velocity[i])).sum::<Real>();
        let p = &mut scene.particles;
        for i in 0..mc {
            scene.velocity[i] += self.acceleration[i] * (0.5 * dt);
            p.temperature[i] += dt * self.heat[i] / heat_capacity_mass[i];
        }
        *wall_heat += dt * self.wall_heat_rate;
    }

    /// Densities, pressures, wall ghosts, forces and heat at the current positions.
    fn evaluate(&mut self, scene: &mut Scene<D>, kernel: &Kernel<D>) {
        let mc = scene.material_count;
        let space = scene.space;
        let radius = kernel.support_radius();
        let positions = &scene.particles.position;
        let n_all = positions.len();
        let cells = CellList::build_in(positions, radius, space);
        let fluid_lists = cells.lists(positions, 0..mc, radius);
        let geometry = PairGeometry::new(positions, &fluid_lists, kernel, &space);
        let wall_lists = ghost_lists(&fluid_lists, mc, n_all - mc);
        self.pairs = fluid_lists.pair_count() - mc;

        // 3. Number density, density and pressure of the fluid.
        let fluid_n: Vec<Real> = (0..mc)
            .into_par_iter()
            .with_min_len(64)
            .map(|i| {
                let range = fluid_lists.offsets[i]..fluid_lists.offsets[i + 1];
                let near = fluid_lists.indices[range.clone()].iter().zip(&geometry.displacement[range.clone()]);
                match self.density_model {
                    DensityModel::Summation => near.map(|(_, r_ij)| kernel.value(r_ij.norm())).sum(),
                    // dn_i/dt = Σ_j (v_i − v_j)·∇_i W_ij at the new positions and the half-step
                    // velocity; walls enter with their own (wall) velocity.
                    DensityModel::Continuity => {
                        let rate: Real = near
                            .zip(&geometry.gradient_over_r[range])
                            .map(|((&j, r_ij), &g)| {
                                let j = j as usize;
                                let v_j = if j < mc { scene.velocity[j] } else { self.wall_velocity(scene, j - mc) };
                                (scene.velocity[i] - v_j).dot(r_ij) * g
                            })
                            .sum();
                        self.number_density[i] + self.dt * rate
                    }
                }
            })
            .collect();
        let p = &scene.particles;
        for i in 0..mc {
            self.number_density[i] = fluid_n[i];
            self.density[i] = p.mass[i] * fluid_n[i];
            let mut pressure = self.eos_of(scene, i).pressure(self.density[i], p.temperature[i]);
            if self.free_surface {
                pressure = pressure.max(0.0);
            }
            self.pressure[i] = pressure;
            self.viscous_velocity[i] = scene.velocity[i];
        }
        if self.artificial_viscosity > 0.0 {
            for i in 0..mc {
                let c2 = self.eos_of(scene, i).sound_speed_squared(self.density[i], p.temperature[i]);
                self.sound_speed[i] = c2.max(0.0).sqrt();
            }
        }

        // 4. Wall ghosts from their fluid neighbours.
        let ghost_states: Vec<(Real, Real, Vector<D>, Real)> =
            (0..n_all - mc).into_par_iter().map(|g| self.ghost_state(scene, kernel, &cells, &wall_lists, g)).collect();
        let p = &mut scene.particles;
        for (g, (pressure, density, velocity, temperature)) in ghost_states.into_iter().enumerate() {
            let w = mc + g;
            self.pressure[w] = pressure;
            self.density[w] = density;
            self.number_density[w] = density / p.mass[w];
            self.viscous_velocity[w] = velocity;
            p.temperature[w] = temperature;
        }

        // 5. Forces and heat.
        let inputs = MomentumInputs {
            positions: &p.position,
            velocity: &self.viscous_velocity,
            mass: &p.mass,
            number_density: &self.number_density,
            pressure: &self.pressure,
            viscosity: &self.viscosity,
            viscous: &self.viscous,
            space,
            regularisation: self.viscosity_regularisation,
            first_ghost: mc,
            artificial_viscosity: self.artificial_viscosity,
            sound_speed: &self.sound_speed,
            density: &self.density,
        };
        momentum::forces(&inputs, &fluid_lists, &geometry, kernel, &mut self.forces);
        self.nearest = (Real::INFINITY, 0, 0);
        self.wall_force = self.forces.iter().map(|f| f.wall_force).collect();
        for (i, f) in self.forces.iter().enumerate() {
            self.acceleration[i] = f.acceleration + self.gravity;
            self.heat[i] = if self.viscous_heating { f.viscous_heating } else { 0.0 };
            if f.nearest < self.nearest.0 {
                self.nearest = (f.nearest, i, f.nearest_index);
            }
        }
        self.wall_heat_rate = 0.0;
        if self.conducts {
            let mass_density = match scene.conduction_form {
                sph_core::ConductionForm::Nform => self.density.clone(),
                sph_core::ConductionForm::Standard => {
                    let mut rho = mass_density_in(&p.position, &p.mass, &fluid_lists, kernel, &space);
                    rho.extend_from_slice(&self.density[mc..]);
                    rho
                }
            };
            let conduction = ConductionInputs {
                positions: &p.position,
                mass: &p.mass,
                thermal_conductivity: &p.thermal_conductivity,
                number_density: &self.number_density,
                mass_density: &mass_density,
                form: scene.conduction_form,
                mean: scene.conductivity_mean,
                regularisation: scene.regularisation,
                space,
            };
            let operator = ConductionOperator::assemble(&conduction, &fluid_lists, kernel);
            let (mut rates, mut from_walls) = (vec![0.0; mc], vec![0.0; mc]);
            operator.heat_rates(&p.temperature, mc, &mut rates, &mut from_walls);
            for i in 0..mc {
                self.heat[i] += rates[i];
            }
            self.wall_heat_rate = from_walls.iter().sum();
        }
    }

    /// (pressure, density, viscous velocity, temperature) of ghost `g`; `wall_lists.of(g)`
    /// holds its fluid neighbours.
    fn ghost_state(
        &self,
        scene: &Scene<D>,
        kernel: &Kernel<D>,
        cells: &CellList<D>,
        wall_lists: &NeighbourLists,
        g: usize,
    ) -> (Real, Real, Vector<D>, Real) {
        let mc = scene.material_count;
        let w = mc + g;
        let p = &scene.particles;
        let space = &scene.space;
        let mut sums = WallSums::<D>::default();
        for &f in wall_lists.of(g) {
            let f = f as usize;
            let r_wf = space.delta(&p.position[w], &p.position[f]);
            let weight = kernel.value(r_wf.norm());
            sums.add(weight, &r_wf, self.pressure[f], self.density[f], &scene.velocity[f], p.temperature[f]);
        }
        let eos = self.eos_of(scene, w);
        let temperature = match scene.ghost_thermal[g] {
            GhostThermal::Fixed { wall_temperature } => {
                // Mirrored: T_w = 2 T_wall − T(mirror point), T by Shepard over the fluid.
                let (mut weight, mut sum) = (0.0, 0.0);
                cells.for_each_near(&p.position, &scene.ghost_mirror[g], kernel.support_radius(), |f, _, r| {
                    if f < mc {
                        let w = kernel.value(r);
                        weight += w;
                        sum += w * p.temperature[f];
                    }
                });
                if weight > 0.0 { 2.0 * wall_temperature - sum / weight } else { wall_temperature }
            }
            GhostThermal::Held { wall_temperature } => wall_temperature,
            GhostThermal::Adiabatic => sums.temperature().unwrap_or(p.temperature[w]),
        };
        let background = eos.pressure(eos.reference_density(), temperature);
        let mut pressure = sums.pressure(&self.gravity, &Vector::<D>::zeros()).unwrap_or(background);
        if self.free_surface {
            pressure = pressure.max(0.0);
        }
        let density = eos.density(pressure, temperature);
        let velocity = match scene.ghost_velocity[g] {
            GhostVelocity::NoSlip { wall_velocity } => sums.no_slip_velocity(&wall_velocity).unwrap_or(wall_velocity),
            GhostVelocity::FreeSlip => Vector::<D>::zeros(),
        };
        (pressure, density, velocity, temperature)
    }

    /// The velocity of ghost `g`'s wall, m/s.
    fn wall_velocity(&self, scene: &Scene<D>, g: usize) -> Vector<D> {
        match scene.ghost_velocity[g] {
            GhostVelocity::NoSlip { wall_velocity } => wall_velocity,
            GhostVelocity::FreeSlip => Vector::<D>::zeros(),
        }
    }

    /// (CFL, viscous, force) limits at the current state, s.
    pub fn limits(&self, scene: &Scene<D>, kernel: &Kernel<D>) -> (Real, Real, Real) {
        let h = kernel.smoothing_length;
        let mc = scene.material_count;
        let p = &scene.particles;
        let (mut c_max, mut v_max, mut a_max, mut nu_max) = (0.0 as Real, 0.0 as Real, 0.0 as Real, 0.0 as Real);
        for i in 0..mc {
            let c2 = self.eos_of(scene, i).sound_speed_squared(self.density[i], p.temperature[i]);
            c_max = c_max.max(c2.max(0.0).sqrt());
            v_max = v_max.max(scene.velocity[i].norm());
            a_max = a_max.max(self.acceleration[i].norm());
            let material = &scene.materials[p.material[i] as usize];
            nu_max = nu_max.max(material.viscosity / material.density);
        }
        let cfl = if c_max + v_max > 0.0 { 0.25 * h / (c_max + v_max) } else { Real::INFINITY };
        let viscous = if nu_max > 0.0 { 0.125 * h * h / nu_max } else { Real::INFINITY };
        let force = if a_max > 0.0 { 0.25 * (h / a_max).sqrt() } else { Real::INFINITY };
        (cfl, viscous, force)
    }

    /// A failure status if the step left the state unusable.
    pub fn check(&self, scene: &Scene<D>, time: Real, step: u64, limiter: Limiter) -> Option<Status> {
        let mc = scene.material_count;
        let p = &scene.particles;
        let at = |i: usize| p.position[i].iter().copied().collect::<Vec<Real>>();
        for i in 0..mc {
            let bad = if !p.position[i].iter().all(|v| v.is_finite()) {
                Some("position")
            } else if !scene.velocity[i].iter().all(|v| v.is_finite()) {
                Some("velocity")
            } else {
                None
            };
            if let Some(quantity) = bad {
                return Some(Status::NonFinite {
                    quantity: quantity.into(),
                    particle: i,
                    position: at(i),
                    time,
                    step,
                    limiter,
                });
            }
            for a in 0..D {
                if scene.space.periodic[a] {
                    continue;
                }
                let axis = ["x", "y", "z"][a];
                let face = if p.position[i][a] < scene.domain_min[a] {
                    Some(format!("{axis}_min"))
                } else if p.position[i][a] > scene.domain_max[a] {
                    Some(format!("{axis}_max"))
                } else {
                    None
                };
                if let Some(face) = face {
                    return Some(Status::LeftDomain { particle: i, position: at(i), face, time, step, limiter });
                }
            }
        }
        let (distance, i, j) = self.nearest;
        if distance < COLLAPSE_FRACTION * scene.spacing {
            return Some(Status::Collapsed { particle: i, other: j, distance, position: at(i), time, step, limiter });
        }
        None
    }

    /// Kinetic energy Σ ½ m v², J (2D: J/m).
    pub fn kinetic_energy(&self, scene: &Scene<D>) -> Real {
        (0..scene.material_count).map(|i| 0.5 * scene.particles.mass[i] * scene.velocity[i].norm_squared()).sum()
    }

    /// Potential energy −Σ m g·x, J (2D: J/m).
    pub fn potential_energy(&self, scene: &Scene<D>) -> Real {
        (0..scene.material_count)
            .map(|i| -scene.particles.mass[i] * self.gravity.dot(&scene.particles.position[i]))
            .sum()
    }

    /// Elastic (compression) energy Σ m e(ρ), J (2D: J/m).
    pub fn elastic_energy(&self, scene: &Scene<D>) -> Real {
        (0..scene.material_count)
            .map(|i| scene.particles.mass[i] * self.eos_of(scene, i).elastic_energy(self.density[i]))
            .sum()
    }

    /// Total momentum Σ m v, kg m/s (2D: per metre).
    pub fn momentum(&self, scene: &Scene<D>) -> Vector<D> {
        (0..scene.material_count).map(|i| scene.velocity[i] * scene.particles.mass[i]).sum()
    }

    /// Largest speed of a fluid particle, m/s.
    pub fn max_speed(&self, scene: &Scene<D>) -> Real {
        (0..scene.material_count).map(|i| scene.velocity[i].norm()).fold(0.0, Real::max)
    }
}
