//! One step of each model: forward Euler over a static scene's conduction operator, and
//! kick-drift-kick leapfrog around a fluid's evaluation.

use std::time::Instant;

use sph_core::{ExactSum, Particles, Real, Stage, StageTimes};
use sph_physics::conduction::operator::StaticConduction;
use sph_physics::fluid::Workspace;
use sph_physics::walls::WallGhosts;
use sph_physics::{FluidFields, FluidModel};
use sph_setup::Scene;

use crate::ranks::StaticShare;

/// Static conduction: the rates of the operator, T ← T + dt q/(m c), then the wall
/// ghosts from their images ([`sph_physics::walls::thermal`]).
pub(crate) fn static_step<const D: usize>(
    scene: &Scene<D>,
    particles: &mut Particles<D>,
    st: &mut StaticConduction<D>,
    heat_capacity_mass: &[Real],
    dt: Real,
    wall_heat: &mut Real,
    times: &mut StageTimes,
) {
    let started = Instant::now();
    let first_ghost = scene.material_count;
    // Heat rates, and the part of each that crosses a wall (for the energy balance).
    st.heat_rates(particles, first_ghost);
    let started = times.lap(Stage::Conduction, started);
    let t = &mut particles.temperature;
    for i in 0..first_ghost {
        t[i] += dt * st.heat_rate[i] / heat_capacity_mass[i];
    }
    // An exact sum: the same bits whatever splits the rows (threads, ranks).
    *wall_heat += dt * ExactSum::of(&st.wall_rate).value();
    update_ghosts(scene, t, 0..scene.walls.image.len());
    times.lap(Stage::Integrate, started);
}

/// [`static_step`] on one rank's share ([`crate::ranks`]): its rows, its particles, the
/// halo sent on, then the ghosts its rows read. The same arithmetic in the same order,
/// so the same bits.
pub(crate) fn static_step_shared<const D: usize>(
    scene: &Scene<D>,
    particles: &mut Particles<D>,
    (st, share): (&StaticConduction<D>, &mut StaticShare),
    heat_capacity_mass: &[Real],
    dt: Real,
    wall_heat: &mut Real,
    times: &mut StageTimes,
) {
    let started = Instant::now();
    let first_ghost = scene.material_count;
    st.heat_rates_of(particles, &share.owned, first_ghost, &mut share.heat_rate, &mut share.wall_rate);
    let started = times.lap(Stage::Conduction, started);
    let t = &mut particles.temperature;
    for (k, &i) in share.owned.iter().enumerate() {
        t[i] += dt * share.heat_rate[k] / heat_capacity_mass[i];
    }
    let started = times.lap(Stage::Integrate, started);
    *wall_heat += dt * share.wall_rate_sum();
    share.exchange_halo(t);
    let started = times.lap(Stage::Exchange, started);
    update_ghosts(scene, t, share.ghosts.iter().copied());
    times.lap(Stage::Integrate, started);
}

/// The wall ghosts `ghosts` (0-based among the ghosts) of a static scene from their
/// images ([`sph_physics::walls::thermal`]).
pub(crate) fn update_ghosts<const D: usize>(scene: &Scene<D>, t: &mut [Real], ghosts: impl Iterator<Item = usize>) {
    let first_ghost = scene.material_count;
    for g in ghosts {
        let interior = scene.walls.image[g].map(|k| t[k]);
        t[first_ghost + g] = scene.walls.thermal[g].temperature(interior, t[first_ghost + g]);
    }
}

/// What a fluid step reads besides the state it advances.
pub(crate) struct FluidStep<'a, const D: usize> {
    pub model: &'a FluidModel<D>,
    pub walls: &'a WallGhosts<D>,
    /// m_i c_i of each fluid particle, J/°C.
    pub heat_capacity_mass: &'a [Real],
}

impl<const D: usize> FluidStep<'_, D> {
    /// One kick-drift-kick step of size `dt`: v ← v + ½ dt a; x ← x + dt v (plus the
    /// particle shift, [`sph_physics::shifting`]; wrapped on periodic axes); the
    /// evaluation at the new positions; v ← v + ½ dt a; T ← T + dt q/(m c); then the
    /// viscosity switch's α, the walls' work (trapezoidal, second order) and their heat.
    pub(crate) fn leapfrog(
        &self,
        particles: &mut Particles<D>,
        fields: &mut FluidFields<D>,
        work: &mut Workspace<D>,
        dt: Real,
        wall_heat: &mut Real,
        times: &mut StageTimes,
    ) {
        let started = Instant::now();
        let mc = self.model.material_count;
        let space = self.model.space;
        for i in 0..mc {
            particles.velocity[i] += fields.acceleration[i] * (0.5 * dt);
        }
        // Particle shifting moves each particle down the gradient the last evaluation
        // left, scaled by the largest speed (a max: the same on any thread count).
        let shifting = self.model.shifting.filter(|_| fields.shift_direction.len() == mc);
        let speed = shifting.map_or(0.0, |_| particles.velocity[..mc].iter().map(|v| v.norm()).fold(0.0, Real::max));
        for i in 0..mc {
            let v = particles.velocity[i];
            particles.position[i] += v * dt;
            if let Some(shifting) = &shifting {
                particles.position[i] += shifting.displacement(&fields.shift_direction[i], speed, dt);
            }
            space.wrap(&mut particles.position[i]);
        }
        let before = std::mem::take(&mut fields.wall_force);
        times.lap(Stage::Integrate, started);
        self.model.evaluate(self.walls, particles, fields, work, dt, times);
        let started = Instant::now();
        let v = &particles.velocity;
        fields.wall_work += dt * (0..mc).map(|i| 0.5 * (before[i] + fields.wall_force[i]).dot(&v[i])).sum::<Real>();
        for i in 0..mc {
            particles.velocity[i] += fields.acceleration[i] * (0.5 * dt);
            particles.temperature[i] += dt * fields.heat[i] / self.heat_capacity_mass[i];
        }
        self.model.update_switch(fields, dt);
        *wall_heat += dt * fields.wall_heat_rate;
        times.lap(Stage::Integrate, started);
    }
}
