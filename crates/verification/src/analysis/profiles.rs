//! Averages over lattice columns and rows, and least-squares lines through them.

use std::collections::BTreeMap;

use sph_core::Real;
use sph_integrate::Simulation;

/// Temperatures averaged over each lattice column: (x, T) along x.
pub fn column_profile(sim: &Simulation<2>) -> Vec<(Real, Real)> {
    let (p, scene) = (sim.particles(), sim.scene());
    let mut columns: BTreeMap<i64, (Real, Real, usize)> = Default::default();
    for i in 0..scene.material_count {
        let x = p.position[i].x;
        let e = columns.entry((x / scene.spacing).floor() as i64).or_insert((x, 0.0, 0));
        e.1 += p.temperature[i];
        e.2 += 1;
    }
    columns.values().map(|&(x, t, n)| (x, t / n as Real)).collect()
}

/// The x velocity averaged over each lattice row: (y, u) across the channel.
pub fn row_velocity(sim: &Simulation<2>) -> Vec<(Real, Real)> {
    let (p, scene) = (sim.particles(), sim.scene());
    let mut rows: BTreeMap<i64, (Real, Real, usize)> = Default::default();
    for i in 0..scene.material_count {
        let y = p.position[i].y;
        let e = rows.entry((y / scene.spacing).floor() as i64).or_insert((y, 0.0, 0));
        e.1 += p.velocity[i].x;
        e.2 += 1;
    }
    rows.values().map(|&(y, u, n)| (y, u / n as Real)).collect()
}

/// The least-squares line through `points`, evaluated at `at`.
pub fn line_fit_at(points: &[(Real, Real)], at: Real) -> Real {
    let n = points.len() as Real;
    let (sx, sy) = points.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (mx, my) = (sx / n, sy / n);
    let (sxy, sxx) = points.iter().fold((0.0, 0.0), |(a, b), p| (a + (p.0 - mx) * (p.1 - my), b + (p.0 - mx).powi(2)));
    my + sxy / sxx * (at - mx)
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_line_fits_itself() {
        let points: Vec<(f64, f64)> = (0..5).map(|k| (k as f64, 2.0 * k as f64 + 1.0)).collect();
        assert!((super::line_fit_at(&points, 10.0) - 21.0).abs() < 1e-12);
    }
}
