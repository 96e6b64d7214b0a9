//! A dam break's surge front: the farthest fluid particle along the floor, against an
//! experimental curve.

use sph_core::Real;
use sph_integrate::Simulation;

/// The front position z, m: the farthest fluid particle along x, plus half a spacing
/// (the particle's own share of the lattice).
pub fn front(sim: &Simulation<2>) -> Real {
    let p = sim.particles();
    let scene = sim.scene();
    (0..scene.material_count).map(|i| p.position[i].x).fold(0.0, Real::max) + 0.5 * scene.spacing
}

/// A curve (t, z) sampled in increasing t, interpolated linearly at `t` (`None`
/// outside it).
pub fn interpolate(curve: &[(Real, Real)], t: Real) -> Option<Real> {
    curve
        .windows(2)
        .find(|w| w[0].0 <= t && t <= w[1].0)
        .map(|w| w[0].1 + (w[1].1 - w[0].1) * (t - w[0].0) / (w[1].0 - w[0].0))
}

/// At each reference point (T, Z) inside the simulated curve: (T, Z reference, Z
/// simulated).
pub fn beside(simulated: &[(Real, Real)], reference: &[(Real, Real)]) -> Vec<(Real, Real, Real)> {
    reference.iter().filter_map(|&(t, z)| interpolate(simulated, t).map(|zs| (t, z, zs))).collect()
}

/// The mean and largest |Z_sim − Z_ref|/Z_ref over `points` of [`beside`].
pub fn deviations(points: &[(Real, Real, Real)]) -> (Real, Real) {
    let relative: Vec<Real> = points.iter().map(|&(_, z, zs)| ((zs - z) / z).abs()).collect();
    let mean = relative.iter().sum::<Real>() / relative.len().max(1) as Real;
    (mean, relative.iter().copied().fold(0.0, Real::max))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_points_are_compared_where_the_run_reached() {
        let simulated = [(0.0, 1.0), (1.0, 2.0), (2.0, 4.0)];
        let points = beside(&simulated, &[(0.5, 1.5), (1.5, 2.0), (3.0, 9.0)]);
        assert_eq!(points, vec![(0.5, 1.5, 1.5), (1.5, 2.0, 3.0)]);
        assert_eq!(deviations(&points), (0.25, 0.5));
    }
}
