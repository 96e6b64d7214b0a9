//! A still column in hydrostatic balance: the pressure of the particle row nearest
//! mid-depth against the weight of the fluid above it.

use sph_core::Real;
use sph_integrate::Simulation;

/// The mid-depth row (in 3D, layer) of a still column of `depth` m under gravity `g`
/// (m/s²) along the last axis, −y in 2D and −z in 3D.
#[derive(Clone, Copy, Debug)]
pub struct MidDepth {
    /// Height of the row, m.
    pub y: Real,
    /// How many particles the row holds.
    pub count: usize,
    /// Mean pressure of the row, Pa.
    pub pressure: Real,
    /// The weight of the fluid above the row per unit width (3D: area), half the row's
    /// own mass counted, Pa: what hydrostatic balance says the row carries.
    pub weight: Real,
}

/// The still column's weight scale: the first material's rest density (kg/m^D) and
/// the gravity down the last axis (m/s²), `None` for a scene without a fluid.
pub fn density_and_gravity<const D: usize>(sim: &Simulation<D>) -> Option<(Real, Real)> {
    let gravity = -sim.scene().fluid()?.body_force.gravity[D - 1];
    Some((sim.scene().materials.first()?.density, gravity))
}

/// The row nearest `depth`/2 of a moving run in a box of cross-section `section`
/// (its width in 2D, m; its area in 3D, m²).
pub fn mid_depth_row<const D: usize>(sim: &Simulation<D>, depth: Real, g: Real, section: Real) -> Option<MidDepth> {
    let fluid = sim.fluid()?;
    let p = sim.particles();
    let mc = sim.scene().material_count;
    let up = D - 1;
    let mid_y = (0..mc)
        .map(|i| p.position[i][up])
        .min_by(|a, b| (a - 0.5 * depth).abs().total_cmp(&(b - 0.5 * depth).abs()))
        .unwrap_or(0.5 * depth);
    let in_row = |y: Real| (y - mid_y).abs() < 0.5 * sim.scene().spacing;
    let (mut sum, mut count, mut above) = (0.0, 0, 0.0);
    for i in 0..mc {
        let y = p.position[i][up];
        if in_row(y) {
            sum += fluid.pressure[i];
            count += 1;
            above += 0.5 * p.mass[i];
        } else if y > mid_y {
            above += p.mass[i];
        }
    }
    Some(MidDepth { y: mid_y, count, pressure: sum / count as Real, weight: above * g / section })
}
