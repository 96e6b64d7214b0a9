//! The fluid model: weakly compressible SPH in the particle-number-density form.
//!
//! One step ([`FluidModel::step`]) is kick-drift-kick leapfrog:
//! 1. v ← v + ½ dt a;  x ← x + dt v (wrapped on periodic axes);
//! 2. neighbours rebuilt from scratch (no skin, so the interactions are exactly
//!    those of the current positions);
//! 3. n_i = Σ_j W_ij over fluid and wall particles, ρ_i = m_i n_i, p_i = p(ρ_i, T_i);
//! 4. walls (Adami et al. 2012): p_w extrapolated with the hydrostatic term,
//!    ρ_w from the inverted EOS, no-slip ghost velocity, mirrored wall temperature,
//!    and each ghost's particle weight w = ρ_w/ρ0 (see below);
//! 5. forces (Hu & Adams 2006 pressure, Morris et al. 1997 viscosity, gravity: the
//!    Boussinesq model scales it by 1 − β (T − T0), or with the reduced pressure
//!    applies only −g β (T − T0); the EOS-driven model leaves it on the true mass and
//!    expands the EOS reference density instead) and heat (paper eq. 6 or 7, plus
//!    viscous dissipation);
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
//!
//! Ghost weights: wall ghosts sit on the lattice, one per dx^D, but stand for fluid
//! of number density n_w = ρ_w/m. Every sum Σ_j f_j over neighbours approximates
//! ∫ f n dV, so a ghost counts w = n_w/n0 = ρ_w/ρ0 times in the density sum, the
//! pressure and viscous terms (through its ∇W) and the conduction coefficient. Where
//! `fluid.hydrostatic_start` compressed the lattice, a ghost's own lattice already has
//! c_g n0 (`Scene::ghost_lattice_density`), and w = ρ_w/(ρ0 c_g).
//! Without this, fluid compressed to 2.5 ρ0 (the paper's Table 1 runs) sees a wall
//! of lattice density, i.e. a wall pressure p_w/n_w² · n0 only 0.4 of the fluid's,
//! and is sucked through all the ghost layers. With it, the wall continues the
//! fluid's own pressure gradient at any compression. Impacts and gas-like equations
//! of state are handled in [`FluidModel::ghost_state`]; see cases/README.md ("Walls")
//! for what each addition prevents. The weights come from the ghost states of the
//! previous evaluation (the ghost state itself needs the fluid pressures) and serve
//! the whole evaluation, so the pressure force stays the gradient of the elastic
//! energy; the energy a change of weight adds is booked in `wall_work`.

use crate::checkpoint::{FluidState, MismatchError, copy_into, flatten, unflatten_into};
use rayon::prelude::*;
use sph_core::{Real, Space, Vector};
use sph_neighbours::{CellList, ListBuilder, NeighbourLists};
use sph_physics::Kernel;
use sph_physics::conduction::{ConductionInputs, RowHeat, heat_flows};
use sph_physics::density::{lattice_number_density, mass_density_in};
use sph_physics::eos::EquationOfState;
use sph_physics::geometry::PairGeometry;
use sph_physics::interpolate::LinearFit;
use sph_physics::momentum::{self, MomentumInputs, ParticleForces};
use sph_physics::walls::WallSums;
use sph_setup::{BuoyancyModel, DensityModel, EquationOfStateSpec, GhostThermal, GhostVelocity, Scene};

use crate::profile::{Stage, StageTimes};
use crate::{Limiter, Status};
use std::time::Instant;

/// The fluid neighbours of every ghost, by transposing the fluid lists' fluid→ghost
/// pairs (the pair relation is symmetric), into `out`. Built in fluid-index order, so
/// each ghost's list is sorted and independent of the thread count.
fn ghost_lists(fluid_lists: &NeighbourLists, first_ghost: usize, ghosts: usize, out: &mut NeighbourLists) {
    let counts = &mut out.offsets;
    counts.clear();
    counts.resize(ghosts + 1, 0);
    for &j in &fluid_lists.indices {
        if j as usize >= first_ghost {
            counts[j as usize - first_ghost + 1] += 1;
        }
    }
    for g in 0..ghosts {
        counts[g + 1] += counts[g];
    }
    out.indices.clear();
    out.indices.resize(counts[ghosts], 0);
    // Fill each ghost's list from its end, over the fluid in reverse: ascending order.
    let mut fill = counts[1..].to_vec();
    for i in (0..first_ghost).rev() {
        for &j in fluid_lists.of(i).iter().rev() {
            if j as usize >= first_ghost {
                let g = j as usize - first_ghost;
                fill[g] -= 1;
                out.indices[fill[g]] = i as u32;
            }
        }
    }
}

/// The largest distance any fluid particle has moved from `reference`, m (∞ when
/// the reference does not match).
fn max_displacement<const D: usize>(positions: &[Vector<D>], reference: &[Vector<D>], space: &Space<D>) -> Real {
    if reference.len() > positions.len() {
        return Real::INFINITY;
    }
    let largest2 = (0..reference.len())
        .into_par_iter()
        .with_min_len(4096)
        .map(|i| space.delta(&positions[i], &reference[i]).norm_squared())
        .reduce(|| 0.0, Real::max);
    largest2.sqrt()
}

impl<const D: usize> Workspace<D> {
    /// Rebuilds every list for the current positions, with `radius` = support + skin.
    fn rebuild(&mut self, scene: &Scene<D>, radius: Real) {
        let mc = scene.material_count;
        let positions = &scene.particles.position;
        let ghosts = positions.len() - mc;
        if self.fit_row.len() != ghosts {
            // Only ghosts that mirror a temperature or a no-slip velocity fit anything.
            self.fit_row = vec![u32::MAX; ghosts];
            self.fit_points.clear();
            for g in 0..ghosts {
                let fits = matches!(scene.ghost_thermal[g], GhostThermal::Fixed { .. } | GhostThermal::Mirrored)
                    || matches!(scene.ghost_velocity[g], GhostVelocity::NoSlip { .. });
                if fits {
                    self.fit_row[g] = self.fit_points.len() as u32;
                    self.fit_points.push(scene.ghost_mirror[g]);
                }
            }
        }
        self.cells.rebuild_in(positions, radius, scene.space);
        self.builder.build_sorted(&self.cells, positions, 0..mc, radius, &mut self.fluid_lists);
        ghost_lists(&self.fluid_lists, mc, ghosts, &mut self.wall_lists);
        let fits = self.fit_points.len();
        self.builder.build_sorted(&self.cells, &self.fit_points, 0..fits, radius, &mut self.fit_lists);
        self.reference.clear();
        self.reference.extend_from_slice(&positions[..mc]);
        self.built = true;
    }
}

/// Neighbour lists with a Verlet skin, and the buffers the evaluation refills every
/// step, kept so that it allocates nothing after the first step.
///
/// The lists hold the pairs within (1 + skin) × support at the positions of their
/// last build, in ascending index, and stay valid until some particle has moved half
/// the skin (ghosts and mirror points do not move). Every loop skips the pairs beyond
/// the support with the search's own test, so the sums see exactly the pairs and the
/// order a fresh list would give: results do not depend on the skin or on when the
/// lists were built (a resumed run rebuilds at once and still matches bit for bit).
#[derive(Clone, Debug, Default)]
struct Workspace<const D: usize> {
    cells: CellList<D>,
    builder: ListBuilder,
    /// Whether the lists below are valid for `reference`.
    built: bool,
    /// Fluid positions at the last build, m.
    reference: Vec<Vector<D>>,
    /// Neighbours (fluid and ghosts) of every fluid particle.
    fluid_lists: NeighbourLists,
    /// (∂W/∂r)/r of every pair of `fluid_lists` at the current positions (0 beyond the support).
    geometry: PairGeometry,
    /// Fluid neighbours of every ghost.
    wall_lists: NeighbourLists,
    /// For each ghost, its row in `fit_lists` (`u32::MAX`: the ghost fits nothing).
    fit_row: Vec<u32>,
    /// Mirror points of the ghosts that fit a temperature or velocity there, m.
    fit_points: Vec<Vector<D>>,
    /// Particles near each of `fit_points`.
    fit_lists: NeighbourLists,
    /// p/n² of every particle, Pa m^(2D).
    pressure_term: Vec<Real>,
    /// Conduction heat into each fluid particle.
    row_heat: Vec<RowHeat>,
}

/// The state of a moving scene beyond the particle store.
pub struct FluidModel<const D: usize> {
    /// Equation of state of each material (ρ0 = the material's density).
    eos: Vec<EquationOfState>,
    gravity: Vector<D>,
    free_surface: bool,
    density_model: DensityModel,
    viscosity_regularisation: Real,
    viscous_heating: bool,
    /// Artificial viscosity: α_min and α_max (equal: constant α; α_min = 0: off).
    artificial_viscosity: (Real, Real),
    /// α of every fluid particle (empty when off).
    pub alpha: Vec<Real>,
    /// ∇·v of every fluid particle at the last evaluation, 1/s (kept only under the switch).
    divergence: Vec<Real>,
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
    /// Work done on the fluid by the walls since t = 0, J (2D: J/m): their pressure forces
    /// (Adami walls are not derived from an energy) and the elastic energy their changing
    /// weights add to the fluid's summation density.
    pub wall_work: Real,
    /// How many lattice particles each ghost stands for, w = ρ_w/ρ0, or ρ_w/(ρ0 c_g) on
    /// a lattice compressed to c_g times the even one's number density (module docs).
    pub ghost_weight: Vec<Real>,
    /// The weights this evaluation uses everywhere (the density sum, forces and heat):
    /// `ghost_weight` as the previous evaluation left it, so that the forces are the
    /// exact gradient of the elastic energy the density sum defines.
    weight_in_use: Vec<Real>,
    /// Conduction heat into the fluid through each fixed-temperature face (indexed as
    /// `Walls::FACE_NAMES`) at the last evaluation, W (2D: W/m).
    pub face_heat_rate: [Real; 6],
    /// The lattice's number density n0, 1/m^D.
    pub lattice_number_density: Real,
    /// Pairs closer than this fraction of dx stop the run (`fluid.collapse_fraction`).
    collapse_fraction: Real,
    /// Whether the EOS reads the kernel-smoothed temperature.
    smooth_temperature: bool,
    /// Whether that smoothing takes in the wall ghosts' temperatures (thermal expansion).
    smooth_with_ghosts: bool,
    /// Boussinesq body force g (u − β (T − T0)): (β in 1/°C, T0 in °C, u = 1, or 0 with
    /// the reduced pressure).
    boussinesq: Option<(Real, Real, Real)>,
    /// The temperature each fluid particle's EOS read at the last evaluation, °C.
    pub eos_temperature: Vec<Real>,
    workspace: Workspace<D>,
}

impl<const D: usize> FluidModel<D> {
    /// Sets fluid masses to m = ρ0/n0 (n0: the lattice's number density), so the
    /// initial lattice is at ρ0 exactly (or, compressed by `fluid.hydrostatic_start`,
    /// on the column's profile), and evaluates the forces at t = 0.
    pub fn new(scene: &mut Scene<D>, kernel: &Kernel<D>) -> Self {
        let spec = scene.fluid.clone().expect("a fluid scene");
        let n0 = lattice_number_density(kernel, scene.spacing);
        let p = &mut scene.particles;
        for i in 0..p.len() {
            p.mass[i] = scene.materials[p.material[i] as usize].density / n0;
        }
        // The EOS-driven buoyancy model expands the reference density; Boussinesq
        // scales the body force instead (cases/README.md, "The de Vahl Davis cavity").
        let expansion = spec.buoyancy.and_then(|b| b.eos_expansion()).unwrap_or_default();
        let boussinesq = spec
            .buoyancy
            .filter(|b| b.model == BuoyancyModel::Boussinesq)
            .map(|b| (b.expansion_coefficient, b.reference_temperature, if b.reduced_pressure { 0.0 } else { 1.0 }));
        let eos = scene
            .materials
            .iter()
            .map(|m| match spec.equation_of_state {
                EquationOfStateSpec::Linear { sound_speed, background_pressure } => EquationOfState::Linear {
                    sound_speed,
                    reference_density: m.density,
                    background_pressure,
                    expansion,
                },
                EquationOfStateSpec::Tait { sound_speed, gamma, background_pressure } => EquationOfState::Tait {
                    sound_speed,
                    reference_density: m.density,
                    gamma,
                    background_pressure,
                    expansion,
                },
                EquationOfStateSpec::Temperature { coefficient, gamma } => {
                    EquationOfState::Temperature { coefficient, reference_density: m.density, gamma }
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
            artificial_viscosity: (
                spec.artificial_viscosity,
                spec.artificial_viscosity_max.filter(|&m| m > 0.0).unwrap_or(spec.artificial_viscosity),
            ),
            alpha: if spec.artificial_viscosity > 0.0 { vec![spec.artificial_viscosity; mc] } else { Vec::new() },
            divergence: Vec::new(),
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
            ghost_weight: vec![1.0; n - mc],
            weight_in_use: vec![1.0; n - mc],
            face_heat_rate: [0.0; 6],
            lattice_number_density: n0,
            smooth_temperature: matches!(spec.equation_of_state, EquationOfStateSpec::Temperature { .. })
                || expansion.coefficient > 0.0,
            smooth_with_ghosts: expansion.coefficient > 0.0,
            boussinesq,
            eos_temperature: vec![0.0; mc],
            workspace: Workspace::default(),
            collapse_fraction: spec.collapse_fraction,
        };
        model.evaluate(scene, kernel, &mut StageTimes::default());
        model
    }

    pub fn pair_count(&self) -> usize {
        self.pairs
    }

    /// The arrays a step carries over (see [`crate::checkpoint`]).
    pub fn save_state(&self) -> FluidState {
        FluidState {
            acceleration: flatten(&self.acceleration),
            number_density: self.number_density.clone(),
            density: self.density.clone(),
            pressure: self.pressure.clone(),
            sound_speed: self.sound_speed.clone(),
            eos_temperature: self.eos_temperature.clone(),
            alpha: self.alpha.clone(),
            ghost_weight: self.ghost_weight.clone(),
            weight_in_use: self.weight_in_use.clone(),
            wall_force: flatten(&self.wall_force),
            wall_work: self.wall_work,
        }
    }

    /// Puts back what [`FluidModel::save_state`] saved, checking every length.
    pub fn restore_state(&mut self, s: &FluidState) -> Result<(), MismatchError> {
        unflatten_into("acceleration", &s.acceleration, &mut self.acceleration)?;
        copy_into("number_density", &s.number_density, &mut self.number_density)?;
        copy_into("density", &s.density, &mut self.density)?;
        copy_into("pressure", &s.pressure, &mut self.pressure)?;
        copy_into("sound_speed", &s.sound_speed, &mut self.sound_speed)?;
        copy_into("eos_temperature", &s.eos_temperature, &mut self.eos_temperature)?;
        copy_into("alpha", &s.alpha, &mut self.alpha)?;
        copy_into("ghost_weight", &s.ghost_weight, &mut self.ghost_weight)?;
        copy_into("weight_in_use", &s.weight_in_use, &mut self.weight_in_use)?;
        if self.wall_force.len() != self.acceleration.len() {
            self.wall_force = vec![Vector::<D>::zeros(); self.acceleration.len()];
        }
        unflatten_into("wall_force", &s.wall_force, &mut self.wall_force)?;
        self.wall_work = s.wall_work;
        Ok(())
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
        times: &mut StageTimes,
    ) {
        let started = Instant::now();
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
        times.lap(Stage::Integrate, started);
        self.evaluate(scene, kernel, times);
        let started = Instant::now();
        // Work over the step by the trapezoidal rule at the drift velocity: second order.
        self.wall_work +=
            dt * (0..mc).map(|i| 0.5 * (before[i] + self.wall_force[i]).dot(&scene.velocity[i])).sum::<Real>();
        let p = &mut scene.particles;
        for i in 0..mc {
            scene.velocity[i] += self.acceleration[i] * (0.5 * dt);
            p.temperature[i] += dt * self.heat[i] / heat_capacity_mass[i];
        }
        self.update_alpha(kernel.smoothing_length, dt);
        *wall_heat += dt * self.wall_heat_rate;
        times.lap(Stage::Integrate, started);
    }

    /// Densities, pressures, wall ghosts, forces and heat at the current positions.
    fn evaluate(&mut self, scene: &mut Scene<D>, kernel: &Kernel<D>, times: &mut StageTimes) {
        let started = Instant::now();
        let mc = scene.material_count;
        let space = scene.space;
        let radius = kernel.support_radius();
        let positions = &scene.particles.position;
        let n_all = positions.len();
        // Taken out of `self` for the evaluation, so the loops below can borrow both.
        let mut workspace = std::mem::take(&mut self.workspace);
        // A period must hold three search radii (the cell stencil), and the case check
        // guarantees three supports: the skin gives way where a period is that short.
        let skin = (0..D)
            .filter(|&a| space.periodic[a])
            .fold(scene.neighbour_skin * radius, |skin, a| skin.min(space.length[a] / 3.0 * (1.0 - 1e-12) - radius))
            .max(0.0);
        if !workspace.built || 2.0 * max_displacement(positions, &workspace.reference, &space) > skin {
            workspace.rebuild(scene, radius + skin);
        }
        let positions = &scene.particles.position;
        let Workspace { fluid_lists, geometry, wall_lists, fit_row, fit_lists, pressure_term, row_heat, .. } =
            &mut workspace;
        self.pairs = geometry.update(positions, fluid_lists, kernel, &space) - mc;
        let started = times.lap(Stage::Neighbours, started);
        let pairs = geometry.view(positions, fluid_lists, kernel, &space);

        // 3. Number density, density and pressure of the fluid.
        // A temperature EOS (eq. 10) reads the kernel-smoothed temperature Σ T_j W_ij/Σ W_ij
        // over fluid neighbours, as consistent with the kernel-averaged summation density:
        // with the sharp particle temperature a one-particle-thick cold layer has a
        // pressure 15 % below its neighbours' and is pushed into the cold wall. Thermal
        // expansion takes the ghosts in too (their temperatures of the last evaluation):
        // their mirrored values keep the mean unbiased beside a hot wall, where a
        // one-sided mean would be cooler than the particle by |∇T| h.
        // A change of ghost weight changes the fluid's summation density, and so its
        // elastic energy, with no force doing work: Σ_i m_i [e(ρ_i) − e(ρ_i − m_i Δn_i)] with
        // Δn_i = Σ_g Δw_g W_ig, J (2D: J/m), booked as wall work (exact, not linearised:
        // the weights jitter with the acoustic noise and a linearised sum drifts).
        // Under summation one pass over the pairs gives all three (each W_ij once).
        let (used, previous) = (&self.ghost_weight, &self.weight_in_use);
        let temperature = &scene.particles.temperature;
        let (smooth, with_ghosts) = (self.smooth_temperature, self.smooth_with_ghosts);
        let smoothed_over = |i: usize| {
            let (mut weight, mut sum) = (0.0, 0.0);
            for (j, r_ij, _) in pairs.of(i) {
                if j < mc || with_ghosts {
                    let w = kernel.value(r_ij.norm());
                    weight += w;
                    sum += w * temperature[j];
                }
            }
            sum / weight
        };
        // The viscosity switch's ∇·v_i = −(1/n_i) Σ_j w_j v_ij·∇_i W_ij comes from the same pass.
        let switch = self.artificial_viscosity.1 > self.artificial_viscosity.0;
        let velocity = &scene.velocity;
        // (n_i, smoothed T_i (NaN unless smoothing), Δn_i and Σ_j w_j v_ij·∇_i W_ij (summation only)).
        let sums: Vec<(Real, Real, Real, Real)> = (0..mc)
            .into_par_iter()
            .with_min_len(64)
            .map(|i| {
                let weight = |j: usize| if j < mc { 1.0 } else { used[j - mc] };
                match self.density_model {
                    DensityModel::Summation => {
                        // The sums start as `Iterator::sum` does, so the bits are those of
                        // separate passes.
                        let (mut n, mut change, mut rate) = (-0.0, -0.0, -0.0);
                        let (mut t_weight, mut t_sum) = (0.0, 0.0);
                        for (j, r_ij, g) in pairs.of(i) {
                            let w = kernel.value(r_ij.norm());
                            n += weight(j) * w;
                            if switch {
                                let v_j = if j < mc { velocity[j] } else { self.wall_velocity(scene, j - mc) };
                                rate += weight(j) * (velocity[i] - v_j).dot(&r_ij) * g;
                            }
                            if smooth && (j < mc || with_ghosts) {
                                t_weight += w;
                                t_sum += w * temperature[j];
                            }
                            if j >= mc {
                                change += (used[j - mc] - previous[j - mc]) * w;
                            }
                        }
                        (n, if smooth { t_sum / t_weight } else { Real::NAN }, change, rate)
                    }
                    // dn_i/dt = Σ_j (v_i − v_j)·∇_i W_ij at the new positions and the half-step
                    // velocity; walls enter with their own (wall) velocity.
                    DensityModel::Continuity => {
                        let rate: Real = pairs
                            .of(i)
                            .map(|(j, r_ij, g)| {
                                let v_j = if j < mc { scene.velocity[j] } else { self.wall_velocity(scene, j - mc) };
                                weight(j) * (scene.velocity[i] - v_j).dot(&r_ij) * g
                            })
                            .sum();
                        let smoothed = if smooth { smoothed_over(i) } else { Real::NAN };
                        (self.number_density[i] + self.dt * rate, smoothed, 0.0, Real::NAN)
                    }
                }
            })
            .collect();
        let p = &scene.particles;
        if smooth {
            for i in 0..mc {
                self.eos_temperature[i] = sums[i].1;
            }
        } else {
            self.eos_temperature.copy_from_slice(&p.temperature[..mc]);
        }
        {
            // Per particle, in parallel: the EOS (a power law for Tait and eq. 10) is the
            // costly part.
            let (eos, eos_temperature, free_surface) = (&self.eos, &self.eos_temperature, self.free_surface);
            self.number_density[..mc]
                .par_iter_mut()
                .zip(&mut self.density[..mc])
                .zip(&mut self.pressure[..mc])
                .zip(&mut self.viscous_velocity[..mc])
                .enumerate()
                .with_min_len(1024)
                .for_each(|(i, (((n, rho), pressure), viscous_velocity))| {
                    *n = sums[i].0;
                    *rho = p.mass[i] * sums[i].0;
                    let mut value = eos[p.material[i] as usize].pressure(*rho, eos_temperature[i]);
                    if free_surface {
                        value = value.max(0.0);
                    }
                    *pressure = value;
                    *viscous_velocity = scene.velocity[i];
                });
        }
        if self.density_model == DensityModel::Summation {
            let density = &self.density;
            let work: Real = (0..mc)
                .into_par_iter()
                .with_min_len(256)
                .map(|i| {
                    let change = sums[i].2;
                    if change == 0.0 {
                        return 0.0;
                    }
                    let (m, t) = (p.mass[i], self.eos_temperature[i]);
                    let eos = &self.eos[p.material[i] as usize];
                    m * (eos.elastic_energy(density[i], t) - eos.elastic_energy(density[i] - m * change, t))
                })
                .collect::<Vec<Real>>()
                .iter()
                .sum();
            self.wall_work += work;
        }
        self.weight_in_use.clone_from(&self.ghost_weight);
        if !self.alpha.is_empty() {
            let (eos, density, eos_temperature) = (&self.eos, &self.density, &self.eos_temperature);
            self.sound_speed.par_iter_mut().enumerate().with_min_len(1024).for_each(|(i, c)| {
                let c2 = eos[p.material[i] as usize].sound_speed_squared(density[i], eos_temperature[i]);
                *c = c2.max(0.0).sqrt();
            });
        }

        if switch && self.density_model == DensityModel::Summation {
            self.divergence = (0..mc).map(|i| -sums[i].3 / self.number_density[i]).collect();
        } else if switch {
            let velocity = &scene.velocity;
            let number_density = &self.number_density;
            let weights = &self.weight_in_use;
            self.divergence = (0..mc)
                .into_par_iter()
                .with_min_len(64)
                .map(|i| {
                    let rate: Real = pairs
                        .of(i)
                        .map(|(j, r_ij, g)| {
                            let (v_j, w) = if j < mc {
                                (velocity[j], 1.0)
                            } else {
                                (self.wall_velocity(scene, j - mc), weights[j - mc])
                            };
                            w * (velocity[i] - v_j).dot(&r_ij) * g
                        })
                        .sum();
                    -rate / number_density[i]
                })
                .collect();
        }

        let started = times.lap(Stage::Density, started);
        // 4. Wall ghosts from their fluid neighbours.
        let ghost_states: Vec<(Real, Real, Vector<D>, Real)> = (0..n_all - mc)
            .into_par_iter()
            .map(|g| self.ghost_state(scene, kernel, wall_lists, fit_row, fit_lists, g))
            .collect();
        let p = &mut scene.particles;
        for (g, (pressure, density, velocity, temperature)) in ghost_states.into_iter().enumerate() {
            let w = mc + g;
            self.pressure[w] = pressure;
            self.density[w] = density;
            self.number_density[w] = density / p.mass[w];
            self.viscous_velocity[w] = velocity;
            p.temperature[w] = temperature;
            // On a compressed lattice (the hydrostatic start) the ghost already stands
            // for its lattice's number density: the weight carries only the rest.
            self.ghost_weight[g] =
                density / (scene.materials[p.material[w] as usize].density * scene.ghost_lattice_density[g]);
        }
        // A ghost counts w times in every pair term: scaling its ∇W carries w into the
        // pressure (both halves), viscous and wall-work terms at once.
        let weights = &self.weight_in_use;
        geometry.gradient_over_r.par_chunks_mut(1024).zip(fluid_lists.indices.par_chunks(1024)).for_each(
            |(gradients, near)| {
                for (g, &j) in gradients.iter_mut().zip(near) {
                    if j as usize >= mc {
                        *g *= weights[j as usize - mc];
                    }
                }
            },
        );

        let started = times.lap(Stage::Walls, started);
        // 5. Forces and heat.
        momentum::pressure_terms(&self.pressure, &self.number_density, pressure_term);
        let inputs = MomentumInputs {
            positions: &p.position,
            velocity: &self.viscous_velocity,
            mass: &p.mass,
            number_density: &self.number_density,
            pressure: &self.pressure,
            pressure_term,
            viscosity: &self.viscosity,
            viscous: &self.viscous,
            space,
            regularisation: self.viscosity_regularisation,
            first_ghost: mc,
            artificial_viscosity: &self.alpha,
            sound_speed: &self.sound_speed,
            density: &self.density,
        };
        let pairs = geometry.view(&p.position, fluid_lists, kernel, &space);
        momentum::forces(&inputs, &pairs, kernel, &mut self.forces);
        self.nearest = (Real::INFINITY, 0, 0);
        self.wall_force = self.forces.iter().map(|f| f.wall_force).collect();
        for (i, f) in self.forces.iter().enumerate() {
            self.acceleration[i] = f.acceleration + self.gravity * self.body_force_factor(p.temperature[i]);
            self.heat[i] = if self.viscous_heating { f.viscous_heating } else { 0.0 };
            if f.nearest < self.nearest.0 {
                self.nearest = (f.nearest, i, f.nearest_index);
            }
        }
        let started = times.lap(Stage::Forces, started);
        self.wall_heat_rate = 0.0;
        if self.conducts {
            let mass_density = match scene.conduction_form {
                sph_core::ConductionForm::Nform => self.density.clone(),
                sph_core::ConductionForm::Standard => {
                    let mut rho = mass_density_in(&p.position, &p.mass, fluid_lists, kernel, &space);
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
            let weights = &self.weight_in_use;
            let faces = &scene.ghost_heat_face;
            heat_flows(
                &conduction,
                &pairs,
                kernel,
                &p.temperature,
                mc,
                |j| weights[j - mc],
                |j| faces[j - mc].map(usize::from),
                row_heat,
            );
            for i in 0..mc {
                self.heat[i] += row_heat[i].total;
            }
            // Sequential sums, in particle order: the same on any thread count.
            self.wall_heat_rate = row_heat.iter().map(|r| r.from_walls).sum();
            self.face_heat_rate = row_heat.iter().fold([0.0; 6], |mut sum, row| {
                for (s, r) in sum.iter_mut().zip(&row.faces) {
                    *s += r;
                }
                sum
            });
        }
        times.lap(Stage::Conduction, started);
        self.workspace = workspace;
    }

    /// The body force on a particle at temperature T, as a multiple of gravity:
    /// 1 − β (T − T0) under the Boussinesq model (−β (T − T0) with the reduced
    /// pressure), else 1.
    #[inline]
    fn body_force_factor(&self, temperature: Real) -> Real {
        self.boussinesq.map_or(1.0, |(beta, t0, uniform)| uniform - beta * (temperature - t0))
    }

    /// The viscosity switch of Morris & Monaghan (1997): dα_i/dt = −(α_i − α_min)/τ_i +
    /// max(−∇·v_i, 0)(α_max − α_i), τ_i = h/(0.2 c_i), so α rises towards α_max where
    /// the flow compresses (shocks, impacts) and decays to α_min within a few sound
    /// crossings of h elsewhere. Integrated implicitly over the step (stable at any dt).
    fn update_alpha(&mut self, h: Real, dt: Real) {
        let (low, high) = self.artificial_viscosity;
        if high <= low || self.alpha.is_empty() {
            return;
        }
        for i in 0..self.alpha.len() {
            let decay = 0.2 * self.sound_speed[i] / h;
            let source = (-self.divergence[i]).max(0.0);
            self.alpha[i] = (self.alpha[i] + dt * (decay * low + source * high)) / (1.0 + dt * (decay + source));
        }
    }

    /// (pressure, density, viscous velocity, temperature) of ghost `g`; `wall_lists.of(g)`
    /// holds its fluid neighbours.
    fn ghost_state(
        &self,
        scene: &Scene<D>,
        kernel: &Kernel<D>,
        wall_lists: &NeighbourLists,
        fit_row: &[u32],
        fit_lists: &NeighbourLists,
        g: usize,
    ) -> (Real, Real, Vector<D>, Real) {
        let mc = scene.material_count;
        let w = mc + g;
        let p = &scene.particles;
        let space = &scene.space;
        let support2 = kernel.support_radius() * kernel.support_radius();
        let mut sums = WallSums::<D>::default();
        for &f in wall_lists.of(g) {
            let f = f as usize;
            let r_wf = space.delta(&p.position[w], &p.position[f]);
            if r_wf.norm_squared() >= support2 {
                continue; // in the skin
            }
            let weight = kernel.value(r_wf.norm());
            sums.add(
                weight,
                &r_wf,
                self.pressure[f],
                self.density[f],
                &scene.velocity[f],
                p.temperature[f],
                self.body_force_factor(p.temperature[f]),
            );
        }
        let eos = self.eos_of(scene, w);
        // The fluid temperature and velocity at the ghost's mirror point by a linear fit:
        // the point lies within h of the wall, where a Shepard mean is biased inwards by
        // ∇T h (at ∇T = ΔT/L that overstated the cavity's Nu by 32 % at 40 x 40), and
        // the Shepard mean about the ghost itself (Adami et al. 2012) puts every ghost
        // layer at about one mean fluid depth instead of its own.
        // Only ghosts that mirror a temperature or a no-slip velocity need it.
        let mut fit = LinearFit::<D, 4>::new(kernel.smoothing_length);
        if fit_row[g] != u32::MAX {
            let mirror = &scene.ghost_mirror[g];
            for &f in fit_lists.of(fit_row[g] as usize) {
                let f = f as usize;
                let r = space.delta(mirror, &p.position[f]);
                let d2 = r.norm_squared();
                if f < mc && d2 < support2 {
                    let v = &scene.velocity[f];
                    fit.add_all(kernel.value(d2.sqrt()), &(-r), [p.temperature[f], v[0], v[1.min(D - 1)], v[D - 1]]);
                }
            }
        }
        let mirror_temperature = || fit.value_of(0);
        let mirror_velocity = || -> Option<Vector<D>> {
            let mut v = Vector::<D>::zeros();
            for a in 0..D {
                v[a] = fit.value_of(if a < 2 { 1 + a } else { 3 })?;
            }
            Some(v)
        };
        let temperature = match scene.ghost_thermal[g] {
            GhostThermal::Fixed { wall_temperature } => {
                // Mirrored: T_w = 2 T_wall − T(mirror point).
                mirror_temperature().map_or(wall_temperature, |t| 2.0 * wall_temperature - t)
            }
            GhostThermal::Held { wall_temperature } => wall_temperature,
            GhostThermal::Adiabatic => sums.temperature().unwrap_or(p.temperature[w]),
            // T_w = T(mirror point): zero normal gradient at the face.
            GhostThermal::Mirrored => mirror_temperature().unwrap_or(p.temperature[w]),
        };
        // The ghost continues the fluid's state. Under eq. 10 its density comes from the
        // fluid-side temperature: the mirrored T_w (which makes the wall flux right)
        // would make a hot wall look lighter than the fluid beside it. Under thermal
        // expansion it comes from T_w itself, the continuation of the fluid's
        // temperature field: the one-sided mean lags it by about ∇T h, and a ghost
        // density off by β ∇T h (0.5 % at h = 0.15 L) stirred a stably stratified
        // cavity at 15 % of its convective speed.
        let fluid_temperature =
            if self.smooth_with_ghosts { temperature } else { sums.temperature().unwrap_or(temperature) };
        let background = eos.pressure(eos.reference_density(), fluid_temperature);
        let extrapolated = match eos {
            EquationOfState::Temperature { .. } => sums.pressure_multiplicative(&self.gravity, &Vector::<D>::zeros()),
            _ => sums.pressure(&self.gravity, &Vector::<D>::zeros()),
        };
        let mut pressure = extrapolated.unwrap_or(background);
        // Fluid running into the wall: the impedance term (walls module docs). Without
        // it the soft gas-like EOS of eq. 10 lets an impact at Mach 0.4 through the wall.
        let outward = p.position[w] - scene.ghost_mirror[g];
        if let Some(density) = sums.density()
            && outward.norm() > 0.0
        {
            let c = eos.sound_speed_squared(density, fluid_temperature).max(0.0).sqrt();
            pressure += sums.impact_pressure(&outward.normalize(), &self.wall_velocity(scene, g), c);
        }
        if self.free_surface {
            pressure = pressure.max(0.0);
        }
        let density = eos.density(pressure, fluid_temperature);
        let velocity = match scene.ghost_velocity[g] {
            // v_g = 2 v_wall − v(mirror point): the no-slip condition on the face itself.
            GhostVelocity::NoSlip { wall_velocity } => {
                mirror_velocity().map_or(wall_velocity, |v| wall_velocity * 2.0 - v)
            }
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
        // Maxima in parallel: max is exact, so the result does not depend on the thread count.
        let (c_max, v_max, a_max, nu_max) = (0..mc)
            .into_par_iter()
            .with_min_len(1024)
            .map(|i| {
                let c2 = self.eos_of(scene, i).sound_speed_squared(self.density[i], self.eos_temperature[i]);
                let material = &scene.materials[p.material[i] as usize];
                (
                    c2.max(0.0).sqrt(),
                    scene.velocity[i].norm(),
                    self.acceleration[i].norm(),
                    material.viscosity / material.density,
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
                // The ghosts fill the wall from the face outwards, their first layer
                // centred dx/2 beyond it: a particle has entered the wall once its
                // centre passes that layer. Shallower excursions are reported by
                // [`Self::wall_penetration`].
                let depth = 0.5 * scene.spacing;
                let face = if p.position[i][a] < scene.domain_min[a] - depth {
                    Some(format!("{axis}_min"))
                } else if p.position[i][a] > scene.domain_max[a] + depth {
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
        if distance < self.collapse_fraction * scene.spacing {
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
            .map(|i| {
                scene.particles.mass[i]
                    * self.eos_of(scene, i).elastic_energy(self.density[i], scene.particles.temperature[i])
            })
            .sum()
    }

    /// Total momentum Σ m v, kg m/s (2D: per metre).
    pub fn momentum(&self, scene: &Scene<D>) -> Vector<D> {
        (0..scene.material_count).map(|i| scene.velocity[i] * scene.particles.mass[i]).sum()
    }

    /// How far the deepest fluid particle lies beyond a (non-periodic) face, m; 0 if
    /// every particle is inside the domain.
    pub fn wall_penetration(&self, scene: &Scene<D>) -> Real {
        let p = &scene.particles;
        let mut deepest: Real = 0.0;
        for i in 0..scene.material_count {
            for a in (0..D).filter(|&a| !scene.space.periodic[a]) {
                let x = p.position[i][a];
                deepest = deepest.max(scene.domain_min[a] - x).max(x - scene.domain_max[a]);
            }
        }
        deepest
    }

    /// Distance from each fluid particle to its nearest neighbour at the last evaluation, m.
    pub fn nearest_distances(&self) -> Vec<Real> {
        self.forces.iter().map(|f| f.nearest).collect()
    }

    /// The velocity every particle shows the viscous term, m/s: fluid particles their
    /// own, no-slip ghosts 2 v_wall − ṽ (for sampling a velocity field up to the wall).
    pub fn viscous_velocity(&self) -> &[Vector<D>] {
        &self.viscous_velocity
    }

    /// Largest speed of a fluid particle, m/s.
    pub fn max_speed(&self, scene: &Scene<D>) -> Real {
        (0..scene.material_count).map(|i| scene.velocity[i].norm()).fold(0.0, Real::max)
    }
}
