//! Integrate: the time loop. It owns the run's live state and advances it; the physics
//! of each step comes from the scene's models (sph-physics), resolved by setup.
//!
//! - [`Simulation::step`]: one step of the scene's model: forward Euler on T = U/c over
//!   the assembled conduction operator of a static scene (module `step`), or kick-drift-kick
//!   leapfrog around the fluid's evaluation; then the stability checks ([`stability`]),
//!   the next step's limits ([`limits`]) and a diagnostics record when one is due
//!   ([`diagnostics`]);
//! - [`Simulation::run`]: the one run loop, with [`run::Observer`]s (progress, output,
//!   summaries, analyses) and the steady-state stop ([`steady`]) watching it;
//! - [`checkpoint`]: the state between two steps, to resume bitwise;
//! - [`probes`]: sampling the temperature at probe points, beside exact solutions.
//!
//! ```text
//! let mut sim = Simulation::new(sph_setup::build_scene::<2>(&case, file)?);
//! sim.run(&mut [&mut writer, &mut progress])?;
//! ```

// Structure-of-arrays loops index several arrays with one particle index.
#![allow(clippy::needless_range_loop)]

pub mod check;
pub mod checkpoint;
pub mod diagnostics;
pub mod limits;
pub mod probes;
mod ranks;
pub mod run;
pub mod stability;
pub mod status;
pub mod steady;
mod step;
#[cfg(test)]
mod testing;

pub use checkpoint::{Checkpoint, FluidState, MismatchError};
pub use diagnostics::Diagnostics;
pub use limits::{Limiter, TimeStepLimits};
pub use probes::{ProbeReading, ProbeSample};
pub use run::{Control, End, Observer, ObserverError, Stop};
pub use sph_core::{Stage, StageTimes};
pub use status::Status;

use std::collections::BTreeMap;

use sph_core::{ParticleKind, Particles, Real, Vector};
use sph_physics::conduction::Conduction;
use sph_physics::conduction::operator::{StaticConduction, StaticScene};
use sph_physics::fluid::Workspace;
use sph_physics::{FluidFields, FluidModel, Kernel};
use sph_setup::{Model, Scene, Setup};

/// The evaluation state a model keeps beside the particles.
enum Solver<const D: usize> {
    Static(Box<StaticConduction<D>>),
    Fluid(Box<FluidSolver<D>>),
}

/// A moving fluid's fields and the neighbour lists and buffers its evaluation reuses.
struct FluidSolver<const D: usize> {
    fields: FluidFields<D>,
    work: Workspace<D>,
}

/// A simulation of one scene: the resolved scene (immutable) and the run's live state.
pub struct Simulation<const D: usize> {
    scene: Scene<D>,
    particles: Particles<D>,
    solver: Solver<D>,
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
    pub limiter_steps: BTreeMap<&'static str, u64>,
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
    /// Where the current [`Simulation::run_until`] stops, s (at most the end time).
    stop_time: Real,
    /// This rank's share of a static scene run over several ranks ([`ranks`]).
    share: Option<Box<ranks::StaticShare>>,
    /// The ranks' transport, when there are several.
    comm: Option<std::sync::Arc<dyn sph_core::Communicator>>,
}

impl<const D: usize> Simulation<D> {
    /// Builds what the scene's model needs (the assembled conduction operator, or the
    /// fluid's fields, evaluated once at t = 0) and the first diagnostics record.
    pub fn new(setup: Setup<D>) -> Self {
        let Setup { scene, mut particles } = setup;
        let solver = match &scene.model {
            Model::Fluid(model) => {
                let mut fields = model.fields(&particles);
                let mut work = Workspace::default();
                model.evaluate(&scene.walls, &mut particles, &mut fields, &mut work, 0.0, &mut StageTimes::default());
                Solver::Fluid(Box::new(FluidSolver { fields, work }))
            }
            Model::Static => Solver::Static(Box::new(StaticConduction::assemble(&static_scene(&scene, &particles)))),
        };
        let rows = scene.material_count;
        let heat_capacity_mass = heat_capacity_mass(&particles, rows);
        let mut sim = Simulation {
            solver,
            heat_capacity_mass,
            limits: TimeStepLimits::unlimited(scene.time.fixed_dt),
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
            stop_time: scene.time.end,
            share: None,
            comm: None,
            particles,
            scene,
        };
        if !sim.scene.moving() {
            sim.temperature_bounds = sim.static_temperature_bounds();
        }
        // Material constants only: the diffusion limit never changes during a run.
        sim.limits.diffusion = sim.diffusion_limit();
        sim.update_limits();
        sim.record_diagnostics();
        sim
    }

    /// [`Simulation::new`] for one of several ranks (`mpirun`); every rank ends with the
    /// single-process run's bits. A static scene: this rank keeps the rows of its slab of
    /// the scene and exchanges the rest ([`ranks`]). A fluid: every rank holds and
    /// advances the whole state, and the neighbour lists and pair loops of each
    /// evaluation are shared out by slabs and gathered ([`sph_physics::fluid::split`]).
    pub fn new_on_ranks(setup: Setup<D>, comm: std::sync::Arc<dyn sph_core::Communicator>) -> Self {
        let mut sim = Simulation::new(setup);
        if comm.size() > 1 {
            match &mut sim.solver {
                Solver::Static(st) => {
                    let share = ranks::StaticShare::new(comm.clone(), &sim.scene, &sim.particles, st);
                    // Each rank sums its own rows from now on.
                    st.keep_rows(&share.owned);
                    sim.share = Some(Box::new(share));
                }
                Solver::Fluid(f) => f.work.share_over(comm.clone(), sim.scene.spacing),
            }
            sim.comm = Some(comm);
        }
        sim
    }

    /// (rank, ranks) of this process: (0, 1) unless run by [`Simulation::new_on_ranks`].
    pub fn rank(&self) -> (usize, usize) {
        self.comm.as_ref().map_or((0, 1), |c| (c.rank(), c.size()))
    }

    /// Particles this rank sends to and receives from the others per step (0 on one;
    /// a fluid's gathers are counted by [`Simulation::exchange_by_rank`]).
    pub fn halo_counts(&self) -> (usize, usize) {
        self.share.as_ref().map_or((0, 0), |s| s.halo_counts())
    }

    /// On several ranks, what each moves per step in 8-byte values, rank by rank. A static
    /// scene: [halo temperatures sent, received, words of the exact wall-heat sum's
    /// all-reduce]; a step also takes two all-reduces of one value (the stability check,
    /// the stop). A fluid: [values put into the gathers, values received from them, the
    /// all-reduces of one value], the mean over the steps so far. Collective: every rank
    /// calls it. Empty on one process.
    pub fn exchange_by_rank(&self) -> Vec<[usize; 3]> {
        if let Some(share) = &self.share {
            return share.exchange_by_rank();
        }
        let (Some(comm), Solver::Fluid(f)) = (&self.comm, &self.solver) else { return Vec::new() };
        let Some(split) = f.work.split() else { return Vec::new() };
        let per = |bytes: u64| (bytes as f64 / 8.0 / split.evaluations.max(1) as f64).round();
        // The pair count's sum per evaluation and the stop's max per step.
        let mine = [per(split.bytes_sent), per(split.bytes_received), 2.0];
        let mut all = vec![0.0; 3 * comm.size()];
        comm.gather_all(&mine, &vec![3; comm.size()], &mut all);
        all.chunks(3).map(|c| [c[0] as usize, c[1] as usize, c[2] as usize]).collect()
    }

    /// On several ranks: every material temperature from its owner, and every wall ghost
    /// from its image, onto this rank, so that the state is whole (records, frames, the
    /// end of a run). Nothing on one.
    fn gather(&mut self) {
        let Some(share) = self.share.as_mut() else { return };
        let started = std::time::Instant::now();
        share.gather_temperatures(&mut self.particles.temperature);
        step::update_ghosts(&self.scene, &mut self.particles.temperature, 0..self.scene.walls.image.len());
        self.stage_times.lap(sph_core::Stage::Exchange, started);
    }

    /// The stop every rank takes: the strongest any rank's observers asked for (an
    /// interrupt arrives at each rank on its own). The stop itself on one rank.
    fn agree(&self, stopped: Option<Stop>) -> Option<Stop> {
        let Some(comm) = &self.comm else { return stopped };
        let code = |s: Option<Stop>| match s {
            None => 0,
            Some(Stop::Requested) => 1,
            Some(Stop::Steady) => 2,
            Some(Stop::Interrupted) => 3,
        };
        match comm.max(code(stopped)) {
            0 => None,
            1 => Some(Stop::Requested),
            2 => Some(Stop::Steady),
            _ => Some(Stop::Interrupted),
        }
    }

    /// The range of a static scene's initial and fixed wall temperatures, °C.
    fn static_temperature_bounds(&self) -> Option<[Real; 2]> {
        let walls = self.scene.walls.thermal.iter().filter_map(|g| g.wall_temperature());
        let all = self.particles.temperature[..self.scene.material_count].iter().copied().chain(walls);
        let (low, high) = all.fold((Real::INFINITY, Real::NEG_INFINITY), |(l, h), t| (l.min(t), h.max(t)));
        (low <= high).then_some([low, high])
    }

    /// The resolved scene: the run's configuration, fixed before its first step.
    pub fn scene(&self) -> &Scene<D> {
        &self.scene
    }

    /// Every particle's live state (material first, then wall ghosts).
    pub fn particles(&self) -> &Particles<D> {
        &self.particles
    }

    pub fn kernel(&self) -> &Kernel<D> {
        &self.scene.kernel
    }

    /// The fluid's live fields (pressure, densities, rates), if the scene moves.
    pub fn fluid(&self) -> Option<&FluidFields<D>> {
        match &self.solver {
            Solver::Fluid(f) => Some(&f.fields),
            Solver::Static(_) => None,
        }
    }

    /// The fluid's model (its terms), if the scene moves.
    pub fn fluid_model(&self) -> Option<&FluidModel<D>> {
        self.scene.fluid()
    }

    /// A static scene's conduction (its assembled operator).
    fn static_conduction(&self) -> Option<&StaticConduction<D>> {
        match &self.solver {
            Solver::Static(st) => Some(st),
            Solver::Fluid(_) => None,
        }
    }

    /// Appends a diagnostics record if one is due (or the run just ended); whether it did.
    fn record_diagnostics(&mut self) -> bool {
        let interval = self.scene.time.output_interval;
        if !(self.time >= self.next_output * (1.0 - 1e-12) || self.finished()) {
            return false;
        }
        self.gather();
        self.diagnostics.push(self.diagnostics());
        while self.next_output <= self.time * (1.0 + 1e-12) {
            self.next_output += interval;
        }
        true
    }

    /// The diffusion limit C min_i h² ρ_i c_i / κ_i over material particles, s.
    fn diffusion_limit(&self) -> Real {
        diffusion_limit(&self.scene, &self.particles)
    }

    fn update_limits(&mut self) {
        let mut limits = self.limits;
        let scene = &self.scene;
        match (&self.solver, &scene.model) {
            (Solver::Static(st), _) => {
                let (first_ghost, walls) = (scene.material_count, &scene.walls);
                limits.stability = st.gershgorin_time_step(&self.particles, &self.heat_capacity_mass, |j| {
                    mirrored_image(first_ghost, walls, j)
                });
            }
            (Solver::Fluid(f), Model::Fluid(model)) => {
                (limits.cfl, limits.viscous, limits.force) = model.time_step_limits(&self.particles, &f.fields);
            }
            (Solver::Fluid(_), Model::Static) => unreachable!("a fluid solver belongs to a fluid model"),
        }
        self.limits = chosen_limits(scene, limits, self.stop_time);
    }

    pub fn time_step_limits(&self) -> TimeStepLimits {
        self.limits
    }

    /// Steps needed to reach the end time at the current step size.
    pub fn estimated_steps(&self) -> u64 {
        estimated_steps(&self.scene, &self.limits)
    }

    /// Refuses a run whose step estimate exceeds `time.max_steps`, before its first
    /// step; `file` names the case in the message.
    pub fn check_step_estimate(&self, file: &str) -> Result<(), sph_setup::CaseError> {
        check_step_estimate(&self.scene, &self.limits, file)
    }

    /// Neighbour pairs (self pairs excluded) in the current interaction lists, over every rank.
    pub fn pair_count(&self) -> usize {
        match &self.solver {
            Solver::Static(st) => match &self.share {
                Some(share) => share.total_pairs,
                None => st.pairs(),
            },
            Solver::Fluid(f) => f.fields.pairs,
        }
    }

    pub fn temperature(&self) -> &[Real] {
        &self.particles.temperature
    }

    /// Σ m_i c_i T_i over material particles, J (2D: J/m).
    pub fn thermal_energy(&self) -> Real {
        self.particles.thermal_energy(self.scene.material_count)
    }

    /// Whether the run has reached its stop time, failed or become steady.
    pub fn finished(&self) -> bool {
        !self.status.is_completed() || self.steady_time.is_some() || self.time >= self.stop_time * (1.0 - 1e-12)
    }

    /// One step of the scene's model, its checks, its limits and its record.
    pub fn step(&mut self) {
        let remaining = self.stop_time - self.time;
        let (dt, limiter) = if remaining < self.limits.chosen {
            (remaining, Limiter::EndTime)
        } else {
            (self.limits.chosen, self.limits.limiter)
        };
        let next_step = self.step_count + 1;
        *self.limiter_steps.entry(limiter.name()).or_insert(0) += 1;
        let times = &mut self.stage_times;
        let status = match (&mut self.solver, &self.scene.model) {
            (Solver::Static(st), _) => {
                let (particles, hcm, heat) = (&mut self.particles, &self.heat_capacity_mass, &mut self.wall_heat);
                match self.share.as_mut() {
                    Some(share) => step::static_step_shared(&self.scene, particles, (st, share), hcm, dt, heat, times),
                    None => step::static_step(&self.scene, particles, st, hcm, dt, heat, times),
                }
                None
            }
            (Solver::Fluid(f), Model::Fluid(model)) => {
                let FluidSolver { fields, work } = &mut **f;
                let state =
                    step::FluidStep { model, walls: &self.scene.walls, heat_capacity_mass: &self.heat_capacity_mass };
                state.leapfrog(&mut self.particles, fields, work, dt, &mut self.wall_heat, times);
                stability::fluid_check(&self.scene, &self.particles, fields, self.time + dt, next_step, limiter)
            }
            (Solver::Fluid(_), Model::Static) => unreachable!("a fluid solver belongs to a fluid model"),
        };
        let started = std::time::Instant::now();
        self.time += dt;
        self.step_count = next_step;
        self.pair_interactions += self.pair_count() as u64;
        if let Some(status) = status {
            self.status = status;
        } else if let Some(status) = self.temperature_check(limiter) {
            self.status = status;
        } else if self.step_count >= self.scene.time.max_steps && !self.finished() {
            let (max_steps, time, end) = (self.scene.time.max_steps, self.time, self.scene.time.end);
            self.status = Status::StepLimit { max_steps, time, end, limiter };
        }
        self.last_step = (dt, limiter);
        if self.scene.moving() {
            self.update_limits();
        }
        self.record_diagnostics();
        self.stage_times.lap(sph_core::Stage::Bookkeeping, started);
    }

    /// The first material particle whose temperature is not finite or, in a static
    /// scene, left the range of the initial and wall temperatures ([`stability`]).
    /// On several ranks each checks its own particles, and if any finds one, all gather
    /// and take the same first particle.
    fn temperature_check(&mut self, limiter: Limiter) -> Option<Status> {
        if let Some(share) = self.share.as_mut() {
            let range = stability::checked_range(self.temperature_bounds);
            let t = &self.particles.temperature;
            let found = share.owned.iter().any(|&i| !stability::in_range(t[i], range));
            if !share.any(found) {
                return None;
            }
            share.gather_temperatures(&mut self.particles.temperature);
        }
        let at = (self.time, self.step_count, limiter);
        stability::temperature_check(&self.particles, self.scene.material_count, self.temperature_bounds, at)
    }

    /// Count of material and wall particles.
    pub fn counts(&self) -> (usize, usize) {
        let walls = self.particles.kind.iter().filter(|k| **k == ParticleKind::Wall).count();
        (self.scene.material_count, walls)
    }

    /// Largest speed of a material particle, m/s.
    pub fn max_speed(&self) -> Real {
        let v = &self.particles.velocity;
        (0..self.scene.material_count).map(|i| v[i].norm()).fold(0.0, Real::max)
    }

    /// Kinetic energy Σ ½ m v² of the material, J (2D: J/m); 0 in a static scene.
    pub fn kinetic_energy(&self) -> Real {
        self.fluid_model().map_or(0.0, |m| m.kinetic_energy(&self.particles))
    }

    /// Potential energy −Σ m g·x, J (2D: J/m); 0 in a static scene.
    pub fn potential_energy(&self) -> Real {
        self.fluid_model().map_or(0.0, |m| m.potential_energy(&self.particles))
    }

    /// Elastic (compression) energy Σ m e(ρ), J (2D: J/m); 0 in a static scene.
    pub fn elastic_energy(&self) -> Real {
        match (self.fluid_model(), self.fluid()) {
            (Some(m), Some(f)) => m.elastic_energy(&self.particles, f),
            _ => 0.0,
        }
    }

    /// Total momentum Σ m v of the material, kg m/s (2D: per metre).
    pub fn momentum(&self) -> Vector<D> {
        self.fluid_model().map_or(Vector::<D>::zeros(), |m| m.momentum(&self.particles))
    }

    /// How far the deepest material particle lies beyond a (non-periodic) face, m.
    pub fn wall_penetration(&self) -> Real {
        stability::wall_penetration(&self.scene, &self.particles)
    }
}

/// m c of each of the first `rows` particles, J/°C (2D: J/(m °C)).
fn heat_capacity_mass<const D: usize>(particles: &Particles<D>, rows: usize) -> Vec<Real> {
    (0..rows).map(|i| particles.mass[i] * particles.heat_capacity[i]).collect()
}

/// Steps needed to reach the scene's end time at the step `limits` chose.
fn estimated_steps<const D: usize>(scene: &Scene<D>, limits: &TimeStepLimits) -> u64 {
    (scene.time.end / limits.chosen).ceil() as u64
}

/// The diffusion limit C min_i h² ρ_i c_i / κ_i over a scene's material particles, s.
fn diffusion_limit<const D: usize>(s: &Scene<D>, p: &Particles<D>) -> Real {
    let h = s.smoothing_length();
    (0..s.material_count)
        .filter(|&i| p.thermal_conductivity[i] > 0.0)
        .map(|i| {
            let rho = s.materials[p.material[i] as usize].density;
            Conduction::diffusion_limit(s.time.diffusion_number, h, rho, p.heat_capacity[i], p.thermal_conductivity[i])
        })
        .fold(Real::INFINITY, Real::min)
}

/// The scene a static operator is assembled (or, for `check`, computed) from.
fn static_scene<'a, const D: usize>(scene: &'a Scene<D>, particles: &'a Particles<D>) -> StaticScene<'a, D> {
    StaticScene {
        particles,
        material_count: scene.material_count,
        ghost_image: &scene.walls.image,
        kernel: &scene.kernel,
        space: scene.space,
        conduction: scene.conduction,
        storage: scene.operator_storage,
    }
}

/// For a ghost column j of a static operator, the material row its wall mirrors
/// (T_g = 2 T_w − T_image), where its wall mirrors one.
fn mirrored_image<const D: usize>(
    first_ghost: usize,
    walls: &sph_physics::walls::WallGhosts<D>,
    j: usize,
) -> Option<usize> {
    let g = j.checked_sub(first_ghost)?;
    walls.image[g].filter(|_| walls.thermal[g].mirrors_image())
}

/// The step chosen from `limits` with the scene's safety factor (moving scenes) and
/// `time.step_factor` (stability studies, which scale the step beyond the limits).
fn chosen_limits<const D: usize>(scene: &Scene<D>, mut limits: TimeStepLimits, stop_time: Real) -> TimeStepLimits {
    let safety = if scene.moving() { scene.time.safety } else { 1.0 };
    limits.safety = safety * scene.time.step_factor;
    limits.choose(stop_time)
}

/// Refuses a run of `scene` whose step estimate at `limits` exceeds `time.max_steps`.
fn check_step_estimate<const D: usize>(
    scene: &Scene<D>,
    limits: &TimeStepLimits,
    file: &str,
) -> Result<(), sph_setup::CaseError> {
    let (end, dt, max) = (scene.time.end, limits.chosen, scene.time.max_steps);
    let steps = (end / dt).ceil();
    if steps > max as Real {
        return Err(sph_setup::CaseError::new(
            file,
            "time.max_steps",
            format!(
                "the run would take about {steps:.3e} steps (time.end {end} s / dt {dt:.3e} s, limited by {}), \
                 above time.max_steps = {max}; coarsen the case, or raise time.max_steps if you mean it",
                limits.limiter.name()
            ),
        ));
    }
    Ok(())
}
