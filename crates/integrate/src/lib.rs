//! Integrate: the time loop and time-step control.
//!
//! Two models share one [`Simulation`]:
//! - **static conduction** (no `[fluid]`): particles never move, so neighbour
//!   lists, number densities and pair coefficients are built once in
//!   [`Simulation::new`] and each step is one sparse product (forward Euler
//!   on T = U/c) plus the mirrored-ghost wall update; no pressure, viscosity
//!   or gravity is ever computed;
//! - **fluid** ([`fluid`]): kick-drift-kick leapfrog with summation density,
//!   Adami walls and conduction on the moving particles.
//!
//! The whole pipeline of a step is visible in [`Simulation::step`] and
//! [`fluid::FluidModel::step`].

// Structure-of-arrays loops index several arrays with one particle index.
#![allow(clippy::needless_range_loop)]

pub mod checkpoint;
pub mod diagnostics;
pub mod fluid;
pub mod profile;

pub use checkpoint::{Checkpoint, FluidState, MismatchError};
pub use diagnostics::Diagnostics;
pub use profile::{Stage, StageTimes};

use serde::{Deserialize, Serialize};
use sph_core::{ParticleKind, Real, Vector};
use sph_neighbours::{CellList, neighbour_lists_in};
use sph_physics::conduction::{ConductionInputs, ConductionOperator};
use sph_physics::density::{mass_density_in, number_density_in};
use sph_physics::{Kernel, exact, interpolate};
use sph_setup::{GhostThermal, Reference, Scene};

/// What limited the time step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Limiter {
    /// dt = C h² ρ c / κ (diffusion number C).
    Diffusion,
    /// The Gershgorin bound of the assembled conduction operator (static scenes).
    Stability,
    /// CFL: 0.25 h / (c + |v|)_max.
    Cfl,
    /// Viscous: 0.125 h² / ν_max.
    Viscous,
    /// Body force: 0.25 √(h / |a|_max).
    Force,
    /// `time.dt` from the case.
    Fixed,
    /// The last step, shortened to land on the end time.
    EndTime,
}

impl Limiter {
    pub fn name(self) -> &'static str {
        match self {
            Limiter::Diffusion => "diffusion",
            Limiter::Stability => "stability",
            Limiter::Cfl => "cfl",
            Limiter::Viscous => "viscous",
            Limiter::Force => "force",
            Limiter::Fixed => "fixed",
            Limiter::EndTime => "end_time",
        }
    }
}

/// Every time-step limit of a scene, s (infinite where a term is absent).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimeStepLimits {
    /// Diffusion limit C min_i h² ρ_i c_i / κ_i: the viscous-diffusion limit of Morris,
    /// Fox & Zhu (1997), Δt ≤ 0.125 h²/ν, with ν replaced by the thermal diffusivity
    /// κ/(ρ c); the default C = 0.1 sits below it (0.1-0.15 are common in the
    /// literature). `cargo xtask verify` reports the guaranteed-stable C of each
    /// kernel, measured from the Gershgorin bound.
    pub diffusion: Real,
    /// Guaranteed-stable forward-Euler step of the assembled operator (Gershgorin; static scenes).
    pub stability: Real,
    /// 0.25 h / (c + |v|)_max (Monaghan 1992), c² = ∂p/∂ρ from the equation of state.
    pub cfl: Real,
    /// 0.125 h² / ν_max (Morris, Fox & Zhu 1997).
    pub viscous: Real,
    /// 0.25 √(h / |a|_max) (Monaghan 1992).
    pub force: Real,
    /// `time.dt`, if the case fixes it.
    pub fixed: Option<Real>,
    /// Factor applied to the smallest limit: `time.safety` (1 for static scenes) times
    /// `time.step_factor`.
    pub safety: Real,
    /// The step used.
    pub chosen: Real,
    pub limiter: Limiter,
}

impl TimeStepLimits {
    /// Picks safety × the smallest limit (or the fixed step).
    fn choose(mut self, end_time: Real) -> Self {
        let candidates = [
            (self.diffusion, Limiter::Diffusion),
            (self.stability, Limiter::Stability),
            (self.cfl, Limiter::Cfl),
            (self.viscous, Limiter::Viscous),
            (self.force, Limiter::Force),
        ];
        let (smallest, limiter) =
            candidates.into_iter().fold((Real::INFINITY, Limiter::EndTime), |a, b| if b.0 < a.0 { b } else { a });
        (self.chosen, self.limiter) = match self.fixed {
            Some(dt) => (dt, Limiter::Fixed),
            None if smallest.is_finite() => (self.safety * smallest, limiter),
            // Nothing limits the step: one step covers the run.
            None => (end_time, Limiter::EndTime),
        };
        self
    }
}

/// Why a run stopped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Status {
    Completed,
    /// Stopped on request (Ctrl-C) after a complete step; the run can be resumed.
    Interrupted {
        time: Real,
        step: u64,
    },
    /// A temperature, position or velocity became NaN or infinite.
    NonFinite {
        quantity: String,
        particle: usize,
        position: Vec<Real>,
        time: Real,
        step: u64,
        limiter: Limiter,
    },
    /// A fluid particle left the domain, i.e. crossed a wall.
    LeftDomain {
        particle: usize,
        position: Vec<Real>,
        face: String,
        time: Real,
        step: u64,
        limiter: Limiter,
    },
    /// Conduction alone (a static scene) took a temperature outside the range of the
    /// initial and wall temperatures by more than 1 % of that range: the maximum
    /// principle of the heat equation is broken, so the step is too large (unstable, or
    /// oscillating past the bounds).
    OutOfRange {
        particle: usize,
        temperature: Real,
        /// The allowed range, °C.
        range: [Real; 2],
        position: Vec<Real>,
        time: Real,
        step: u64,
        limiter: Limiter,
    },
    /// Two particles came closer than `fluid.collapse_fraction` of the spacing (default 0.1).
    Collapsed {
        particle: usize,
        other: usize,
        distance: Real,
        position: Vec<Real>,
        time: Real,
        step: u64,
        limiter: Limiter,
    },
}

impl Status {
    pub fn is_completed(&self) -> bool {
        matches!(self, Status::Completed)
    }

    /// One line for people.
    pub fn describe(&self) -> String {
        match self {
            Status::Completed => "completed".into(),
            Status::Interrupted { time, step } => {
                format!("interrupted at t = {time} s (step {step}); continue with `sph-cli run CASE --resume FILE`")
            }
            Status::NonFinite { quantity, particle, position, time, step, limiter } => format!(
                "{quantity} of particle {particle} at {position:?} m became non-finite at t = {time} s (step {step}, \
                 time step limited by {}); reduce time.dt, time.safety or time.diffusion_number",
                limiter.name()
            ),
            Status::LeftDomain { particle, position, face, time, step, limiter } => format!(
                "particle {particle} crossed the {face} wall to {position:?} m at t = {time} s (step {step}, \
                 time step limited by {})",
                limiter.name()
            ),
            Status::OutOfRange { particle, temperature, range, position, time, step, limiter } => format!(
                "temperature {temperature:.6e} °C of particle {particle} at {position:?} m left the range \
                 [{}, {}] °C of the initial and wall temperatures at t = {time} s (step {step}, time step limited by \
                 {}): conduction cannot do that, so the step is too large for forward Euler (unstable, or \
                 oscillating past the maximum principle); reduce time.dt, time.step_factor or time.diffusion_number",
                range[0],
                range[1],
                limiter.name()
            ),
            Status::Collapsed { particle, other, distance, position, time, step, limiter } => format!(
                "particles {particle} and {other} collapsed to {distance:.3e} m apart at {position:?} m, t = {time} s \
                 (step {step}, time step limited by {})",
                limiter.name()
            ),
        }
    }

    /// The word the summary's `status` field carries.
    pub fn word(&self) -> &'static str {
        match self {
            Status::Completed => "completed",
            Status::Interrupted { .. } => "interrupted",
            Status::NonFinite { .. } => "non_finite",
            Status::LeftDomain { .. } => "left_domain",
            Status::OutOfRange { .. } => "out_of_range",
            Status::Collapsed { .. } => "collapsed",
        }
    }
}

/// A probe's simulated value beside the exact one.
#[derive(Clone, Debug, Serialize)]
pub struct ProbeReading {
    pub name: String,
    /// m.
    pub position: Vec<Real>,
    /// s.
    pub time: Real,
    /// °C; null if no particle is near the point.
    pub value: Option<Real>,
    /// Exact value, °C; null without an exact solution.
    pub reference: Option<Real>,
    /// value − reference, °C.
    pub error: Option<Real>,
}

/// The assembled operator of a scene whose particles never move.
struct StaticConduction<const D: usize> {
    operator: ConductionOperator,
    /// The ghost columns of `operator` alone (the same rows, in the same order): the
    /// face heat of each diagnostics record reads these, a few per cent of the pairs.
    wall_part: ConductionOperator,
    cells: CellList<D>,
    heat_rate: Vec<Real>,
    wall_rate: Vec<Real>,
}

enum Model<const D: usize> {
    Static(Box<StaticConduction<D>>),
    Fluid(Box<fluid::FluidModel<D>>),
}

/// A simulation of one scene.
pub struct Simulation<const D: usize> {
    pub scene: Scene<D>,
    pub kernel: Kernel<D>,
    model: Model<D>,
    /// m_i c_i of material particles, J/°C (2D: J/(m °C)).
    heat_capacity_mass: Vec<Real>,
    limits: TimeStepLimits,
    /// Simulated time, s.
    pub time: Real,
    pub step_count: u64,
    /// Heat that entered the material through the walls since t = 0, J (2D: J/m).
    pub wall_heat: Real,
    pub status: Status,
    /// How many steps each time-step criterion limited, by name.
    pub limiter_steps: std::collections::BTreeMap<&'static str, u64>,
    /// The last step's size, s, and what limited it.
    pub last_step: (Real, Limiter),
    /// One record at t = 0, one per `time.output_interval`, and one at the end.
    pub diagnostics: Vec<Diagnostics>,
    /// When the next record is due, s.
    next_output: Real,
    /// When the run was found steady (`time.steady_tolerance`), s.
    pub steady_time: Option<Real>,
    /// Wall time spent in each stage of the steps taken so far (not in checkpoints).
    pub stage_times: StageTimes,
    /// Static scenes: the range of the initial and fixed wall temperatures, °C.
    temperature_bounds: Option<[Real; 2]>,
    /// Ordered neighbour pairs (self pairs excluded) summed over the steps taken so far
    /// by this process: the pair interactions a benchmark divides by the wall time.
    pub pair_interactions: u64,
}

impl<const D: usize> Simulation<D> {
    /// Builds what the scene needs: the static conduction operator, or the fluid model.
    pub fn new(mut scene: Scene<D>) -> Self {
        let kernel = Kernel::<D>::new(scene.kernel, scene.smoothing_length);
        let rows = scene.material_count;
        let model = if scene.moving() {
            Model::Fluid(Box::new(fluid::FluidModel::new(&mut scene, &kernel)))
        } else {
            Model::Static(Box::new(Self::assemble_static(&scene, &kernel)))
        };
        let p = &scene.particles;
        let heat_capacity_mass: Vec<Real> = (0..rows).map(|i| p.mass[i] * p.heat_capacity[i]).collect();
        let mut sim = Simulation {
            kernel,
            model,
            heat_capacity_mass,
            limits: TimeStepLimits {
                diffusion: Real::INFINITY,
                stability: Real::INFINITY,
                cfl: Real::INFINITY,
                viscous: Real::INFINITY,
                force: Real::INFINITY,
                fixed: scene.fixed_dt,
                safety: 1.0,
                chosen: 0.0,
                limiter: Limiter::EndTime,
            },
            time: 0.0,
            step_count: 0,
            wall_heat: 0.0,
            status: Status::Completed,
            limiter_steps: Default::default(),
            last_step: (0.0, Limiter::EndTime),
            diagnostics: Vec::new(),
            next_output: 0.0,
            steady_time: None,
            stage_times: StageTimes::default(),
            pair_interactions: 0,
            temperature_bounds: None,
            scene,
        };
        if !sim.scene.moving() {
            let s = &sim.scene;
            let walls = s.ghost_thermal.iter().filter_map(|g| match g {
                GhostThermal::Fixed { wall_temperature } | GhostThermal::Held { wall_temperature } => {
                    Some(*wall_temperature)
                }
                GhostThermal::Adiabatic | GhostThermal::Mirrored => None,
            });
            let all = s.particles.temperature[..s.material_count].iter().copied().chain(walls);
            let (low, high) = all.fold((Real::INFINITY, Real::NEG_INFINITY), |(l, h), t| (l.min(t), h.max(t)));
            sim.temperature_bounds = (low <= high).then_some([low, high]);
        }
        // Material constants only: the diffusion limit never changes during a run.
        sim.limits.diffusion = sim.diffusion_limit();
        sim.update_limits();
        sim.record_diagnostics();
        sim
    }

    /// Appends a diagnostics record if one is due (or the run just ended).
    fn record_diagnostics(&mut self) {
        let interval = self.scene.output_interval;
        if self.time >= self.next_output * (1.0 - 1e-12) || self.finished() {
            self.diagnostics.push(self.diagnostics());
            if self.steady_time.is_none()
                && let Some(test) = self.scene.steady
                && diagnostics::is_steady(&self.diagnostics, &test)
            {
                self.steady_time = Some(self.time);
            }
            while self.next_output <= self.time * (1.0 + 1e-12) {
                self.next_output += interval;
            }
        }
    }

    fn assemble_static(scene: &Scene<D>, kernel: &Kernel<D>) -> StaticConduction<D> {
        let p = &scene.particles;
        let rows = scene.material_count;
        let space = scene.space;
        let lists = neighbour_lists_in(&p.position, rows, kernel.support_radius(), space);
        // Ghosts mirror the material, so they take the densities of their images;
        // their own sums would be truncated at the outer edge of the wall.
        let mirror = |mut own: Vec<Real>| {
            let bulk = own.iter().copied().fold(0.0, Real::max);
            let ghosts: Vec<Real> = scene.ghost_image.iter().map(|k| k.map_or(bulk, |k| own[k])).collect();
            own.extend(ghosts);
            own
        };
        let n = mirror(number_density_in(&p.position, &lists, kernel, &space));
        let rho = mirror(mass_density_in(&p.position, &p.mass, &lists, kernel, &space));
        let inputs = ConductionInputs {
            positions: &p.position,
            mass: &p.mass,
            thermal_conductivity: &p.thermal_conductivity,
            number_density: &n,
            mass_density: &rho,
            form: scene.conduction_form,
            mean: scene.conductivity_mean,
            regularisation: scene.regularisation,
            space,
        };
        let mut operator = ConductionOperator::assemble(&inputs, &lists, kernel);
        operator.sort_rows();
        let mut wall_part = ConductionOperator { offsets: vec![0], neighbours: Vec::new(), coefficient: Vec::new() };
        for i in 0..operator.rows() {
            let range = operator.offsets[i]..operator.offsets[i + 1];
            for (&j, &c) in operator.neighbours[range.clone()].iter().zip(&operator.coefficient[range]) {
                if j as usize >= rows {
                    wall_part.neighbours.push(j);
                    wall_part.coefficient.push(c);
                }
            }
            wall_part.offsets.push(wall_part.neighbours.len());
        }
        StaticConduction {
            operator,
            wall_part,
            cells: CellList::build_in(&p.position, kernel.support_radius(), space),
            heat_rate: vec![0.0; rows],
            wall_rate: vec![0.0; rows],
        }
    }

    /// The diffusion limit C min_i h² ρ_i c_i / κ_i over material particles, s.
    fn diffusion_limit(&self) -> Real {
        let s = &self.scene;
        let h = s.smoothing_length;
        let p = &s.particles;
        (0..s.material_count)
            .filter(|&i| p.thermal_conductivity[i] > 0.0)
            .map(|i| {
                let rho = s.materials[p.material[i] as usize].density;
                s.diffusion_number * h * h * rho * p.heat_capacity[i] / p.thermal_conductivity[i]
            })
            .fold(Real::INFINITY, Real::min)
    }

    fn update_limits(&mut self) {
        let mut limits = self.limits;
        match &self.model {
            Model::Static(st) => {
                let scene = &self.scene;
                let first_ghost = scene.material_count;
                limits.stability = st.operator.gershgorin_time_step(&self.heat_capacity_mass, |j| {
                    (j >= first_ghost).then(|| match scene.ghost_thermal[j - first_ghost] {
                        GhostThermal::Fixed { .. } => scene.ghost_image[j - first_ghost],
                        GhostThermal::Held { .. } | GhostThermal::Adiabatic | GhostThermal::Mirrored => None,
                    })?
                });
            }
            Model::Fluid(f) => {
                (limits.cfl, limits.viscous, limits.force) = f.limits(&self.scene, &self.kernel);
            }
        }
        // `time.step_factor` (stability studies) scales the step beyond the limits.
        limits.safety = match &self.model {
            Model::Static(_) => 1.0,
            Model::Fluid(f) => f.safety,
        } * self.scene.step_factor;
        self.limits = limits.choose(self.scene.end_time);
    }

    pub fn time_step_limits(&self) -> TimeStepLimits {
        self.limits
    }

    /// Steps needed to reach the end time at the current step size.
    pub fn estimated_steps(&self) -> u64 {
        (self.scene.end_time / self.limits.chosen).ceil() as u64
    }

    /// Neighbour pairs (self pairs excluded) in the current interaction lists.
    pub fn pair_count(&self) -> usize {
        match &self.model {
            Model::Static(st) => st.operator.neighbours.len(),
            Model::Fluid(f) => f.pair_count(),
        }
    }

    pub fn temperature(&self) -> &[Real] {
        &self.scene.particles.temperature
    }

    /// The fluid model's state (pressure, densities, energies), if the scene moves.
    pub fn fluid(&self) -> Option<&fluid::FluidModel<D>> {
        match &self.model {
            Model::Fluid(f) => Some(f),
            Model::Static(_) => None,
        }
    }

    fn fluid_mut(&mut self) -> Option<&mut fluid::FluidModel<D>> {
        match &mut self.model {
            Model::Fluid(f) => Some(f),
            Model::Static(_) => None,
        }
    }

    /// The wall columns of a static scene's conduction operator (for the face heat).
    fn static_wall_operator(&self) -> Option<&ConductionOperator> {
        match &self.model {
            Model::Static(st) => Some(&st.wall_part),
            Model::Fluid(_) => None,
        }
    }

    /// Σ m_i c_i T_i over material particles, J (2D: J/m).
    pub fn thermal_energy(&self) -> Real {
        self.scene.particles.thermal_energy(self.scene.material_count)
    }

    pub fn finished(&self) -> bool {
        !self.status.is_completed() || self.steady_time.is_some() || self.time >= self.scene.end_time * (1.0 - 1e-12)
    }

    /// One step of the scene's model.
    pub fn step(&mut self) {
        let remaining = self.scene.end_time - self.time;
        let (dt, limiter) = if remaining < self.limits.chosen {
            (remaining, Limiter::EndTime)
        } else {
            (self.limits.chosen, self.limits.limiter)
        };
        let next_step = self.step_count + 1;
        *self.limiter_steps.entry(limiter.name()).or_insert(0) += 1;
        let times = &mut self.stage_times;
        let status = match &mut self.model {
            Model::Static(st) => {
                Self::static_step(&mut self.scene, st, &self.heat_capacity_mass, dt, &mut self.wall_heat, times);
                None
            }
            Model::Fluid(f) => {
                f.step(&mut self.scene, &self.kernel, &self.heat_capacity_mass, dt, &mut self.wall_heat, times);
                f.check(&self.scene, self.time + dt, next_step, limiter)
            }
        };
        let started = std::time::Instant::now();
        self.time += dt;
        self.step_count = next_step;
        self.pair_interactions += self.pair_count() as u64;
        if let Some(status) = status {
            self.status = status;
        } else if let Some(status) = self.temperature_check(limiter) {
            self.status = status;
        }
        self.last_step = (dt, limiter);
        if self.scene.moving() {
            self.update_limits();
        }
        self.record_diagnostics();
        self.stage_times.lap(Stage::Bookkeeping, started);
    }

    /// The first material particle (lowest index, on any thread count) whose temperature
    /// is not finite or, in a static scene, lies outside the range of the initial and
    /// wall temperatures widened by 1 % (forward Euler within its stability limit
    /// overshoots by far less), as a status. Fluid scenes are not range-checked: viscous
    /// heating may leave the range.
    fn temperature_check(&self, limiter: Limiter) -> Option<Status> {
        let (low, high) = match self.temperature_bounds {
            Some([low, high]) => (low - 0.01 * (high - low), high + 0.01 * (high - low)),
            None => (Real::NEG_INFINITY, Real::INFINITY),
        };
        let p = &self.scene.particles;
        let t = &p.temperature[..self.scene.material_count];
        // One sequential pass: a few microseconds, less than a parallel one costs to start.
        let i = t.iter().position(|&t| !(t.is_finite() && t >= low && t <= high))?;
        if !t[i].is_finite() {
            return Some(Status::NonFinite {
                quantity: "temperature".into(),
                particle: i,
                position: p.position[i].iter().copied().collect(),
                time: self.time,
                step: self.step_count,
                limiter,
            });
        }
        let [low, high] = self.temperature_bounds.expect("only static scenes are range-checked");
        Some(Status::OutOfRange {
            particle: i,
            temperature: p.temperature[i],
            range: [low, high],
            position: p.position[i].iter().copied().collect(),
            time: self.time,
            step: self.step_count,
            limiter,
        })
    }

    /// Static conduction: rates, temperature update, wall ghosts.
    fn static_step(
        scene: &mut Scene<D>,
        st: &mut StaticConduction<D>,
        heat_capacity_mass: &[Real],
        dt: Real,
        wall_heat: &mut Real,
        times: &mut StageTimes,
    ) {
        let started = std::time::Instant::now();
        let first_ghost = scene.material_count;
        // Heat rates, and the part of each that crosses a wall (for the energy balance).
        st.operator.heat_rates(&scene.particles.temperature, first_ghost, &mut st.heat_rate, &mut st.wall_rate);
        let started = times.lap(Stage::Conduction, started);
        let p = &mut scene.particles;
        for i in 0..first_ghost {
            p.temperature[i] += dt * st.heat_rate[i] / heat_capacity_mass[i];
        }
        // Sequential sum: the same order on any thread count.
        *wall_heat += dt * st.wall_rate.iter().sum::<Real>();
        for (g, (&image, thermal)) in scene.ghost_image.iter().zip(&scene.ghost_thermal).enumerate() {
            let own = p.temperature[first_ghost + g];
            let image_temperature = image.map_or(own, |k| p.temperature[k]);
            p.temperature[first_ghost + g] = match (*thermal, image) {
                (GhostThermal::Fixed { wall_temperature }, Some(_)) => 2.0 * wall_temperature - image_temperature,
                // No particle to mirror: hold the wall value.
                (GhostThermal::Fixed { wall_temperature }, None) | (GhostThermal::Held { wall_temperature }, _) => {
                    wall_temperature
                }
                (GhostThermal::Adiabatic | GhostThermal::Mirrored, _) => image_temperature,
            };
        }
        times.lap(Stage::Integrate, started);
    }

    /// Steps to the end time (or until the run fails), calling `progress` every
    /// `every` steps and at the end.
    pub fn run(&mut self, every: u64, mut progress: impl FnMut(&Self)) {
        while !self.finished() {
            self.step();
            if self.step_count.is_multiple_of(every.max(1)) {
                progress(self);
            }
        }
        progress(self);
    }

    /// Temperature at a point by quadratic moving least squares, °C.
    pub fn sample_temperature(&self, point: &Vector<D>) -> Option<Real> {
        let p = &self.scene.particles;
        match &self.model {
            Model::Static(st) => interpolate::sample(&p.temperature, &st.cells, &self.kernel, point),
            Model::Fluid(_) => {
                let cells = CellList::build_in(&p.position, self.kernel.support_radius(), self.scene.space);
                interpolate::sample(&p.temperature, &cells, &self.kernel, point)
            }
        }
    }

    /// The exact temperature at a point and the current time, if the scene has one.
    pub fn reference_temperature(&self, point: &Vector<D>) -> Option<Real> {
        reference_temperature(&self.scene, point, self.time)
    }

    /// The probes' current readings.
    pub fn probe_readings(&self) -> Vec<ProbeReading> {
        self.scene
            .probes
            .iter()
            .map(|probe| {
                let value = self.sample_temperature(&probe.position);
                let reference = self.reference_temperature(&probe.position);
                ProbeReading {
                    name: probe.name.clone(),
                    position: probe.position.iter().copied().collect(),
                    time: self.time,
                    value,
                    reference,
                    error: value.zip(reference).map(|(v, r)| v - r),
                }
            })
            .collect()
    }

    /// Root-mean-square difference between material-particle temperatures and the
    /// exact field, °C; `None` without an exact solution.
    pub fn rms_error(&self) -> Option<Real> {
        let p = &self.scene.particles;
        let n = self.scene.material_count;
        let mut sum = 0.0;
        for i in 0..n {
            let exact = reference_temperature(&self.scene, &p.position[i], self.time)?;
            sum += (p.temperature[i] - exact).powi(2);
        }
        Some((sum / n as Real).sqrt())
    }

    /// Count of material and wall particles.
    pub fn counts(&self) -> (usize, usize) {
        let walls = self.scene.particles.kind.iter().filter(|k| **k == ParticleKind::Wall).count();
        (self.scene.material_count, walls)
    }
}

/// Conduction heat into the material through each fixed-temperature face (indexed
/// as `sph_setup::FACE_NAMES`), W (2D: W/m): the ghost columns of each row, grouped
/// by the face whose heat they carry. Rows in parallel, summed in row order.
pub fn face_heat_rates(
    operator: &ConductionOperator,
    temperature: &[Real],
    first_ghost: usize,
    ghost_heat_face: &[Option<u8>],
) -> [Real; 6] {
    use rayon::prelude::*;
    let per_row: Vec<[Real; 6]> = (0..operator.rows())
        .into_par_iter()
        .with_min_len(256)
        .map(|i| {
            let mut faces = [0.0; 6];
            let range = operator.offsets[i]..operator.offsets[i + 1];
            for (&j, &c) in operator.neighbours[range.clone()].iter().zip(&operator.coefficient[range]) {
                let j = j as usize;
                if j >= first_ghost
                    && let Some(face) = ghost_heat_face[j - first_ghost]
                {
                    faces[face as usize] += c * (temperature[i] - temperature[j]);
                }
            }
            faces
        })
        .collect();
    per_row.iter().fold([0.0; 6], |mut sum, row| {
        for (s, r) in sum.iter_mut().zip(row) {
            *s += r;
        }
        sum
    })
}

/// The exact temperature of `scene`'s reference problem at `point` and time `t`.
pub fn reference_temperature<const D: usize>(scene: &Scene<D>, point: &Vector<D>, t: Real) -> Option<Real> {
    match scene.reference {
        Reference::None => None,
        Reference::FixedEdgeBox { initial, wall, diffusivity } => {
            let x: Vec<Real> = (0..D).map(|a| point[a] - scene.domain_min[a]).collect();
            let lengths: Vec<Real> = (0..D).map(|a| scene.domain_max[a] - scene.domain_min[a]).collect();
            Some(exact::fixed_edge_box(&x, &lengths, diffusivity, t, initial, wall))
        }
        Reference::SteadyTwoMaterialBar { x_interface, kappa_left, kappa_right, t_left, t_right } => {
            let bar = exact::TwoMaterialBar {
                x_left: scene.domain_min[0],
                x_interface,
                x_right: scene.domain_max[0],
                kappa_left,
                kappa_right,
                t_left,
                t_right,
            };
            Some(bar.temperature(point[0]))
        }
    }
}
