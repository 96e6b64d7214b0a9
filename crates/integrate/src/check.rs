//! What `sph-cli check` reports of a scene, without building all that a run needs.
//!
//! A static scene's stored conduction operator (12 bytes a pair, some 380 pairs a
//! particle in 3D with the quintic spline) is what a run of it holds most of; `check`
//! only needs its pair count and its Gershgorin step, which the same operator with its
//! coefficients computed from the cell list gives bit for bit, holding no pairs. A
//! fluid scene is built as a run builds it (its first evaluation gives the time-step
//! limits).

use sph_core::{OperatorStorage, ParticleKind};
use sph_physics::conduction::operator::{StaticConduction, StaticScene};
use sph_setup::{Model, Scene, Setup};

use crate::{Simulation, TimeStepLimits};

/// A scene's counts, pairs and time-step limits at t = 0, as a run starting from it
/// would have them.
pub struct CheckPlan<const D: usize> {
    scene: Scene<D>,
    walls: usize,
    limits: TimeStepLimits,
    pairs: usize,
}

impl<const D: usize> CheckPlan<D> {
    pub fn new(setup: Setup<D>) -> Self {
        let walls = setup.particles.kind.iter().filter(|k| **k == ParticleKind::Wall).count();
        if let Model::Fluid(_) = setup.scene.model {
            let sim = Simulation::new(setup);
            let (limits, pairs) = (sim.time_step_limits(), sim.pair_count());
            return CheckPlan { scene: sim.scene, walls, limits, pairs };
        }
        let Setup { scene, particles } = setup;
        let rows = scene.material_count;
        let heat_capacity_mass = crate::heat_capacity_mass(&particles, rows);
        let computed = StaticScene { storage: OperatorStorage::Computed, ..crate::static_scene(&scene, &particles) };
        let operator = StaticConduction::assemble(&computed);
        let mut limits = TimeStepLimits::unlimited(scene.time.fixed_dt);
        limits.diffusion = crate::diffusion_limit(&scene, &particles);
        limits.stability = operator
            .gershgorin_time_step(&particles, &heat_capacity_mass, |j| crate::mirrored_image(rows, &scene.walls, j));
        let limits = crate::chosen_limits(&scene, limits, scene.time.end);
        CheckPlan { scene, walls, limits, pairs: operator.pairs() }
    }

    /// The resolved scene.
    pub fn scene(&self) -> &Scene<D> {
        &self.scene
    }

    /// Material particles and wall ghosts.
    pub fn counts(&self) -> (usize, usize) {
        (self.scene.material_count, self.walls)
    }

    /// The limits of the first step.
    pub fn time_step_limits(&self) -> TimeStepLimits {
        self.limits
    }

    /// Neighbour pairs (self pairs excluded) of the first step.
    pub fn pair_count(&self) -> usize {
        self.pairs
    }

    /// Steps needed to reach the end time at the first step's size.
    pub fn estimated_steps(&self) -> u64 {
        crate::estimated_steps(&self.scene, &self.limits)
    }

    /// [`Simulation::check_step_estimate`].
    pub fn check_step_estimate(&self, file: &str) -> Result<(), sph_setup::CaseError> {
        crate::check_step_estimate(&self.scene, &self.limits, file)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::setup;

    /// The plan's pairs and limits equal, bit for bit, those of the simulation a run
    /// builds, for every static case shipped (2D and 3D, fixed, adiabatic and
    /// two-material walls), and for a fluid.
    #[test]
    fn a_plan_reports_what_a_run_starts_with() {
        fn same<const D: usize>(name: &str, text: &str, overrides: &[&str]) {
            let plan = CheckPlan::new(setup::<D>(text, overrides));
            let sim = Simulation::new(setup::<D>(text, overrides));
            let (a, b) = (plan.time_step_limits(), sim.time_step_limits());
            assert_eq!(plan.pair_count(), sim.pair_count(), "{name}: pairs");
            assert_eq!(plan.counts(), sim.counts(), "{name}: counts");
            for (what, x, y) in [("stability", a.stability, b.stability), ("diffusion", a.diffusion, b.diffusion)] {
                assert_eq!(x.to_bits(), y.to_bits(), "{name}: {what} limit {x:e} against {y:e}");
            }
            assert_eq!((a.chosen.to_bits(), a.limiter), (b.chosen.to_bits(), b.limiter), "{name}: the step");
            assert_eq!(plan.estimated_steps(), sim.estimated_steps(), "{name}: steps");
            assert!(plan.pair_count() > 0 && a.chosen.is_finite(), "{name}: a scene with pairs and a step");
        }
        let cases = "../../cases";
        let read = |case: &str| std::fs::read_to_string(format!("{cases}/{case}/{case}.toml")).expect("shipped case");
        same::<2>("plate", &read("plate-conduction"), &[]);
        // A larger plate: 38,400 particles, rows over many parallel tasks.
        same::<2>("plate at 2.5 mm", &read("plate-conduction"), &["resolution.spacing=0.0025"]);
        same::<2>("adiabatic plate", &read("adiabatic-plate"), &[]);
        same::<2>("two-material bar", &read("two-material-bar"), &[]);
        same::<3>("cube", &read("cube-conduction"), &[]);
        same::<2>("small box (fluid)", crate::testing::BOX, &[]);
    }

    /// Every static case shipped, its coefficients computed at each step instead of
    /// stored, on 1 and 2 threads: 40 steps end with the stored run's bits in every
    /// temperature (ghosts included), the wall heat, the records at the start and the
    /// end (face Nusselt numbers and probes included), and the same pair count.
    #[test]
    fn computed_coefficients_give_the_stored_bits() {
        fn bits<const D: usize>(sim: &Simulation<D>) -> (Vec<u64>, u64, Vec<crate::Diagnostics>, usize) {
            let t = sim.temperature().iter().map(|t| t.to_bits()).collect();
            (t, sim.wall_heat.to_bits(), sim.diagnostics.clone(), sim.pair_count())
        }
        fn run<const D: usize>(
            text: &str,
            storage: &str,
            threads: usize,
        ) -> (Vec<u64>, u64, Vec<crate::Diagnostics>, usize) {
            let overrides = format!("conduction.operator=\"{storage}\"");
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut sim = Simulation::new(setup::<D>(text, &[&overrides]));
                let start = sim.temperature().to_vec();
                for _ in 0..40 {
                    sim.step();
                }
                assert!(sim.status.is_completed() && sim.temperature() != start, "40 steps that conduct");
                // The record of the state reached, face heat included.
                sim.diagnostics.push(sim.diagnostics());
                bits(&sim)
            })
        }
        fn same<const D: usize>(name: &str, text: &str) {
            let stored = run::<D>(text, "stored", 2);
            assert!(stored.2.len() >= 2, "{name}: records");
            for threads in [1, 2] {
                assert!(run::<D>(text, "computed", threads) == stored, "{name}: computed on {threads} threads");
            }
        }
        let cases = "../../cases";
        let read = |case: &str| std::fs::read_to_string(format!("{cases}/{case}/{case}.toml")).expect("shipped case");
        same::<2>("plate", &read("plate-conduction"));
        same::<2>("adiabatic plate", &read("adiabatic-plate"));
        same::<2>("two-material bar", &read("two-material-bar"));
        same::<3>("cube", &read("cube-conduction"));
    }
}
