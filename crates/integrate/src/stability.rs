//! The checks after each step that stop a run which has gone wrong, with what, where
//! and when: a non-finite state, a particle through a wall, a collapsed pair, or a
//! static scene's temperature outside what conduction allows.

use sph_core::{Particles, Real};
use sph_physics::FluidFields;
use sph_setup::Scene;

use crate::{Limiter, Status};

/// A failure status if a fluid step left the state unusable: a non-finite position or
/// velocity, a particle beyond a wall's first ghost layer, or a pair closer than
/// `fluid.collapse_fraction` of dx. The first failing particle by index, so the same on
/// any thread count.
pub fn fluid_check<const D: usize>(
    scene: &Scene<D>,
    particles: &Particles<D>,
    fields: &FluidFields<D>,
    time: Real,
    step: u64,
    limiter: Limiter,
) -> Option<Status> {
    let at = |i: usize| particles.position[i].iter().copied().collect::<Vec<Real>>();
    for i in 0..scene.material_count {
        let bad = if !particles.position[i].iter().all(|v| v.is_finite()) {
            Some("position")
        } else if !particles.velocity[i].iter().all(|v| v.is_finite()) {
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
        if let Some(face) = beyond_wall(scene, particles, i) {
            return Some(Status::LeftDomain { particle: i, position: at(i), face, time, step, limiter });
        }
    }
    let (distance, i, j) = fields.nearest;
    if distance < scene.collapse_fraction * scene.spacing {
        return Some(Status::Collapsed { particle: i, other: j, distance, position: at(i), time, step, limiter });
    }
    None
}

/// The face particle `i` has crossed, if any. The ghosts fill the wall from the face
/// outwards, their first layer centred dx/2 beyond it: a particle has entered the wall
/// once its centre passes that layer. Shallower excursions are reported by
/// [`wall_penetration`].
fn beyond_wall<const D: usize>(scene: &Scene<D>, particles: &Particles<D>, i: usize) -> Option<String> {
    let depth = 0.5 * scene.spacing;
    for a in (0..D).filter(|&a| !scene.space.periodic[a]) {
        let axis = ["x", "y", "z"][a];
        let x = particles.position[i][a];
        if x < scene.domain_min[a] - depth {
            return Some(format!("{axis}_min"));
        }
        if x > scene.domain_max[a] + depth {
            return Some(format!("{axis}_max"));
        }
    }
    None
}

/// How far the deepest material particle lies beyond a (non-periodic) face, m; 0 if
/// every particle is inside the domain.
pub fn wall_penetration<const D: usize>(scene: &Scene<D>, particles: &Particles<D>) -> Real {
    let mut deepest: Real = 0.0;
    for i in 0..scene.material_count {
        for a in (0..D).filter(|&a| !scene.space.periodic[a]) {
            let x = particles.position[i][a];
            deepest = deepest.max(scene.domain_min[a] - x).max(x - scene.domain_max[a]);
        }
    }
    deepest
}

/// The temperatures [`temperature_check`] accepts, °C: `bounds` widened by 1 % of their
/// span, or every finite value.
pub(crate) fn checked_range(bounds: Option<[Real; 2]>) -> (Real, Real) {
    match bounds {
        Some([low, high]) => (low - 0.01 * (high - low), high + 0.01 * (high - low)),
        None => (Real::NEG_INFINITY, Real::INFINITY),
    }
}

/// Whether `t` is finite and within `(low, high)` of [`checked_range`].
pub(crate) fn in_range(t: Real, (low, high): (Real, Real)) -> bool {
    t.is_finite() && t >= low && t <= high
}

/// The first material particle (lowest index, on any thread count) whose temperature
/// is not finite or, in a static scene (`bounds`), lies outside the range of the
/// initial and wall temperatures widened by 1 % (forward Euler within its stability
/// limit overshoots by far less), as a status. Fluid scenes are not range-checked:
/// viscous heating may leave the range. `at` is (time, step, limiter).
pub fn temperature_check<const D: usize>(
    particles: &Particles<D>,
    material_count: usize,
    bounds: Option<[Real; 2]>,
    (time, step, limiter): (Real, u64, Limiter),
) -> Option<Status> {
    let range = checked_range(bounds);
    let t = &particles.temperature[..material_count];
    // One sequential pass: a few microseconds, less than a parallel one costs to start.
    let i = t.iter().position(|&t| !in_range(t, range))?;
    let position = particles.position[i].iter().copied().collect();
    if !t[i].is_finite() {
        return Some(Status::NonFinite { quantity: "temperature".into(), particle: i, position, time, step, limiter });
    }
    let range = bounds.expect("only static scenes are range-checked");
    Some(Status::OutOfRange { particle: i, temperature: t[i], range, position, time, step, limiter })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{BOX, PLATE, setup};
    use sph_core::Vector;

    /// Each failure is caught with what, where and when; the first particle by index.
    #[test]
    fn non_finite_states_wall_crossings_and_collapsed_pairs_are_caught() {
        let sim = crate::Simulation::new(setup::<2>(BOX, &[]));
        let (scene, fields) = (sim.scene(), sim.fluid().unwrap());
        let mut particles = sim.particles().clone();
        let at = (0.5, 7, Limiter::Cfl);
        assert_eq!(fluid_check(scene, &particles, fields, at.0, at.1, at.2), None);
        particles.velocity[5].y = Real::NAN;
        particles.velocity[9].x = Real::INFINITY;
        match fluid_check(scene, &particles, fields, at.0, at.1, at.2) {
            Some(Status::NonFinite { quantity, particle: 5, time: 0.5, step: 7, .. }) => {
                assert_eq!(quantity, "velocity")
            }
            other => panic!("{other:?}"),
        }
        // A periodic box has no wall to cross; a collapsed pair it can have.
        let mut fields = fields.clone();
        fields.nearest = (1e-5, 3, 4);
        assert!(matches!(
            fluid_check(scene, &sim.particles().clone(), &fields, at.0, at.1, at.2),
            Some(Status::Collapsed { particle: 3, other: 4, .. })
        ));
        // The walled plate: a particle past the first ghost layer has left the domain.
        let plate = crate::Simulation::new(setup::<2>(PLATE, &[]));
        let mut p = plate.particles().clone();
        p.position[2] = Vector::<2>::new(0.05, -0.0051);
        assert!(matches!(
            fluid_check(plate.scene(), &p, &fields, 0.0, 1, Limiter::Fixed),
            Some(Status::LeftDomain { particle: 2, ref face, .. }) if face == "y_min"
        ));
        assert!((wall_penetration(plate.scene(), &p) - 0.0051).abs() < 1e-15);
    }

    /// A static scene's temperatures must stay within the initial and wall values (1 %
    /// slack); a non-finite one is reported as such.
    #[test]
    fn temperatures_outside_the_maximum_principle_are_caught() {
        let sim = crate::Simulation::new(setup::<2>(PLATE, &[]));
        let mut p = sim.particles().clone();
        let mc = sim.scene().material_count;
        let bounds = Some([0.0, 100.0]);
        let at = (1.0, 2, Limiter::Stability);
        assert_eq!(temperature_check(&p, mc, bounds, at), None);
        p.temperature[4] = 100.9;
        assert_eq!(temperature_check(&p, mc, bounds, at), None);
        p.temperature[6] = 101.5;
        assert!(matches!(temperature_check(&p, mc, bounds, at), Some(Status::OutOfRange { particle: 6, .. })));
        p.temperature[1] = Real::NAN;
        assert!(matches!(temperature_check(&p, mc, None, at), Some(Status::NonFinite { particle: 1, .. })));
    }
}
