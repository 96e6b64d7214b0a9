//! Integrate: the time loop and time-step control.
//!
//! For now the scenes are static conductors: particles never move, so the
//! neighbour lists, number densities and pair coefficients are built once in
//! [`Simulation::new`] and each step is one sparse product (no pressure,
//! viscosity or gravity is ever computed). The step itself is explicit
//! (forward Euler on T = U/c), followed by the mirrored-ghost wall update.
//!
//! The whole pipeline of a step is visible in [`Simulation::step`].

use serde::Serialize;
use sph_core::{ParticleKind, Real, Vector};
use sph_neighbours::{CellList, neighbour_lists};
use sph_physics::conduction::{ConductionInputs, ConductionOperator};
use sph_physics::density::{mass_density, number_density};
use sph_physics::{Kernel, exact, interpolate};
use sph_setup::{GhostThermal, Reference, Scene};

/// What limited the time step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Limiter {
    /// dt = C h² ρ c / κ (diffusion number C).
    Diffusion,
    /// The Gershgorin bound of the assembled operator, which guarantees stability.
    Stability,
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
            Limiter::Fixed => "fixed",
            Limiter::EndTime => "end_time",
        }
    }
}

/// Every time-step limit of a scene, s.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct TimeStepLimits {
    /// Diffusion limit C min_i h² ρ_i c_i / κ_i: the viscous-diffusion limit of Morris,
    /// Fox & Zhu (1997), Δt ≤ 0.125 h²/ν, with ν replaced by the thermal diffusivity
    /// κ/(ρ c); the default C = 0.1 sits below it (0.1-0.15 are common in the
    /// literature). Infinite with no conduction. `cargo xtask verify` reports the
    /// guaranteed-stable C of each kernel, measured from the Gershgorin bound.
    pub diffusion: Real,
    /// Guaranteed-stable forward-Euler step of the assembled operator (Gershgorin).
    pub stability: Real,
    /// `time.dt`, if the case fixes it.
    pub fixed: Option<Real>,
    /// The step used.
    pub chosen: Real,
    pub limiter: Limiter,
}

/// Why a run stopped.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Status {
    Completed,
    /// A temperature became NaN or infinite.
    NonFinite {
        particle: usize,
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
            Status::NonFinite {
                particle,
                position,
                time,
                step,
                limiter,
            } => format!(
                "temperature of particle {particle} at {position:?} m became non-finite at t = {time} s (step {step}, \
                 time step limited by {}); reduce time.dt or time.diffusion_number",
                limiter.name()
            ),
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

/// A conduction simulation of a static scene.
pub struct Simulation<const D: usize> {
    pub scene: Scene<D>,
    pub kernel: Kernel<D>,
    operator: ConductionOperator,
    /// m_i c_i of material particles, J/°C (2D: J/(m °C)).
    heat_capacity_mass: Vec<Real>,
    /// n_i of every particle, 1/m^D (ghosts take their image's value).
    pub number_density: Vec<Real>,
    cells: CellList<D>,
    limits: TimeStepLimits,
    heat_rate: Vec<Real>,
    wall_rate: Vec<Real>,
    /// Simulated time, s.
    pub time: Real,
    pub step_count: u64,
    /// Heat that entered the material through the walls since t = 0, J (2D: J/m).
    pub wall_heat: Real,
    pub status: Status,
}

impl<const D: usize> Simulation<D> {
    /// Builds neighbours, densities and the conduction operator once.
    pub fn new(scene: Scene<D>) -> Self {
        let kernel = Kernel::<D>::new(scene.kernel, scene.smoothing_length);
        let p = &scene.particles;
        let rows = scene.material_count;
        let lists = neighbour_lists(&p.position, rows, kernel.support_radius());
        // Ghosts mirror the material, so they take the densities of their images;
        // their own sums would be truncated at the outer edge of the wall.
        let mirror = |mut own: Vec<Real>| {
            let ghosts: Vec<Real> = scene.ghost_image.iter().map(|&k| own[k]).collect();
            own.extend(ghosts);
            own
        };
        let n = mirror(number_density(&p.position, &lists, &kernel));
        let rho = mirror(mass_density(&p.position, &p.mass, &lists, &kernel));
        let inputs = ConductionInputs {
            positions: &p.position,
            mass: &p.mass,
            thermal_conductivity: &p.thermal_conductivity,
            number_density: &n,
            mass_density: &rho,
            form: scene.conduction_form,
            mean: scene.conductivity_mean,
            regularisation: scene.regularisation,
        };
        let operator = ConductionOperator::assemble(&inputs, &lists, &kernel);
        let heat_capacity_mass: Vec<Real> =
            (0..rows).map(|i| p.mass[i] * p.heat_capacity[i]).collect();
        let limits = Self::limits(&scene, &operator, &heat_capacity_mass);
        let cells = CellList::build(&p.position, kernel.support_radius());
        Simulation {
            kernel,
            operator,
            heat_capacity_mass,
            number_density: n,
            cells,
            limits,
            heat_rate: vec![0.0; rows],
            wall_rate: vec![0.0; rows],
            time: 0.0,
            step_count: 0,
            wall_heat: 0.0,
            status: Status::Completed,
            scene,
        }
    }

    fn limits(
        scene: &Scene<D>,
        operator: &ConductionOperator,
        heat_capacity_mass: &[Real],
    ) -> TimeStepLimits {
        let h = scene.smoothing_length;
        let p = &scene.particles;
        let diffusion = (0..scene.material_count)
            .filter(|&i| p.thermal_conductivity[i] > 0.0)
            .map(|i| {
                let rho = p.mass[i] / scene.spacing.powi(D as i32);
                scene.diffusion_number * h * h * rho * p.heat_capacity[i]
                    / p.thermal_conductivity[i]
            })
            .fold(Real::INFINITY, Real::min);
        let first_ghost = scene.material_count;
        let stability = operator.gershgorin_time_step(heat_capacity_mass, |j| {
            (j >= first_ghost).then(|| match scene.ghost_thermal[j - first_ghost] {
                GhostThermal::Fixed { .. } => Some(scene.ghost_image[j - first_ghost]),
                GhostThermal::Held { .. } | GhostThermal::Adiabatic => None,
            })?
        });
        let (chosen, limiter) = match scene.fixed_dt {
            Some(dt) => (dt, Limiter::Fixed),
            None if stability < diffusion => (stability, Limiter::Stability),
            None => (diffusion, Limiter::Diffusion),
        };
        // Nothing conducts: one step covers the run.
        let (chosen, limiter) = if chosen.is_finite() {
            (chosen, limiter)
        } else {
            (scene.end_time, Limiter::EndTime)
        };
        TimeStepLimits {
            diffusion,
            stability,
            fixed: scene.fixed_dt,
            chosen,
            limiter,
        }
    }

    pub fn time_step_limits(&self) -> TimeStepLimits {
        self.limits
    }

    /// Steps needed to reach the end time.
    pub fn estimated_steps(&self) -> u64 {
        (self.scene.end_time / self.limits.chosen).ceil() as u64
    }

    /// Neighbour pairs in the operator (self pairs excluded).
    pub fn pair_count(&self) -> usize {
        self.operator.neighbours.len()
    }

    pub fn temperature(&self) -> &[Real] {
        &self.scene.particles.temperature
    }

    /// Σ m_i c_i T_i over material particles, J (2D: J/m).
    pub fn thermal_energy(&self) -> Real {
        self.scene
            .particles
            .thermal_energy(self.scene.material_count)
    }

    pub fn finished(&self) -> bool {
        !self.status.is_completed() || self.time >= self.scene.end_time * (1.0 - 1e-12)
    }

    /// One explicit step: conduction rates, temperature update, wall ghosts.
    pub fn step(&mut self) {
        let remaining = self.scene.end_time - self.time;
        let (dt, limiter) = if remaining < self.limits.chosen {
            (remaining, Limiter::EndTime)
        } else {
            (self.limits.chosen, self.limits.limiter)
        };
        let first_ghost = self.scene.material_count;
        let temperature = &self.scene.particles.temperature;
        // Heat rates, and the part of each that crosses a wall (for the energy balance).
        self.operator.heat_rates(
            temperature,
            first_ghost,
            &mut self.heat_rate,
            &mut self.wall_rate,
        );
        let p = &mut self.scene.particles;
        for i in 0..first_ghost {
            p.temperature[i] += dt * self.heat_rate[i] / self.heat_capacity_mass[i];
        }
        // Sequential sum: the same order on any thread count.
        self.wall_heat += dt * self.wall_rate.iter().sum::<Real>();
        for (g, (&image, thermal)) in self
            .scene
            .ghost_image
            .iter()
            .zip(&self.scene.ghost_thermal)
            .enumerate()
        {
            p.temperature[first_ghost + g] = match *thermal {
                GhostThermal::Fixed { wall_temperature } => {
                    2.0 * wall_temperature - p.temperature[image]
                }
                GhostThermal::Held { wall_temperature } => wall_temperature,
                GhostThermal::Adiabatic => p.temperature[image],
            };
        }
        self.time += dt;
        self.step_count += 1;
        if let Some(i) = (0..first_ghost).find(|&i| !p.temperature[i].is_finite()) {
            self.status = Status::NonFinite {
                particle: i,
                position: p.position[i].iter().copied().collect(),
                time: self.time,
                step: self.step_count,
                limiter,
            };
        }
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
        interpolate::sample(
            &p.position,
            &p.temperature,
            &self.cells,
            &self.kernel,
            point,
        )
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
        let walls = self
            .scene
            .particles
            .kind
            .iter()
            .filter(|k| **k == ParticleKind::Wall)
            .count();
        (self.scene.material_count, walls)
    }
}

/// The exact temperature of `scene`'s reference problem at `point` and time `t`.
pub fn reference_temperature<const D: usize>(
    scene: &Scene<D>,
    point: &Vector<D>,
    t: Real,
) -> Option<Real> {
    match scene.reference {
        Reference::None => None,
        Reference::FixedEdgeBox {
            initial,
            wall,
            diffusivity,
        } => {
            let x: Vec<Real> = (0..D).map(|a| point[a] - scene.domain_min[a]).collect();
            let lengths: Vec<Real> = (0..D)
                .map(|a| scene.domain_max[a] - scene.domain_min[a])
                .collect();
            Some(exact::fixed_edge_box(
                &x,
                &lengths,
                diffusivity,
                t,
                initial,
                wall,
            ))
        }
        Reference::SteadyTwoMaterialBar {
            x_interface,
            kappa_left,
            kappa_right,
            t_left,
            t_right,
        } => {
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
