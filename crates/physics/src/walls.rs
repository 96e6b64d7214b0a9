//! Wall ghosts for fluids (Adami, Hu & Adams 2012): pressure extrapolated from
//! the fluid including the hydrostatic and acceleration term, and the no-slip
//! ghost velocity.
//!
//! p_w = [Σ_f p_f W_wf + (g − a_w)·Σ_f ρ_f r_wf W_wf] / Σ_f W_wf, r_wf = r_w − r_f,
//! v_w = 2 v_wall − Σ_f v_f W_wf / Σ_f W_wf.

use sph_core::{Real, Vector};

/// Running sums over one wall particle's fluid neighbours.
#[derive(Clone, Copy, Debug)]
pub struct WallSums<const D: usize> {
    pub weight: Real,
    pub pressure: Real,
    pub density_offset: Vector<D>,
    pub velocity: Vector<D>,
    pub temperature: Real,
}

impl<const D: usize> Default for WallSums<D> {
    fn default() -> Self {
        WallSums {
            weight: 0.0,
            pressure: 0.0,
            density_offset: Vector::<D>::zeros(),
            velocity: Vector::<D>::zeros(),
            temperature: 0.0,
        }
    }
}

impl<const D: usize> WallSums<D> {
    /// Adds fluid particle f at r_wf = r_w − r_f with kernel weight `w`.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &mut self,
        w: Real,
        r_wf: &Vector<D>,
        pressure: Real,
        density: Real,
        velocity: &Vector<D>,
        temperature: Real,
    ) {
        self.weight += w;
        self.pressure += pressure * w;
        self.density_offset += r_wf * (density * w);
        self.velocity += velocity * w;
        self.temperature += temperature * w;
    }

    /// Extrapolated wall pressure, Pa; `None` without fluid neighbours.
    pub fn pressure(&self, gravity: &Vector<D>, wall_acceleration: &Vector<D>) -> Option<Real> {
        (self.weight > 0.0)
            .then(|| (self.pressure + (gravity - wall_acceleration).dot(&self.density_offset)) / self.weight)
    }

    /// No-slip ghost velocity 2 v_wall − ṽ_f; `None` without fluid neighbours.
    pub fn no_slip_velocity(&self, wall_velocity: &Vector<D>) -> Option<Vector<D>> {
        (self.weight > 0.0).then(|| wall_velocity * 2.0 - self.velocity / self.weight)
    }

    /// Shepard mean of the fluid temperature, °C.
    pub fn temperature(&self) -> Option<Real> {
        (self.weight > 0.0).then(|| self.temperature / self.weight)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wall under a still column: the extrapolated pressure continues the hydrostatic line.
    #[test]
    fn hydrostatic_extrapolation_and_no_slip_mirror() {
        let (rho, g) = (1000.0, Vector::<2>::new(0.0, -9.81));
        let wall = Vector::<2>::new(0.0, -0.01);
        let mut sums = WallSums::<2>::default();
        let depth = |y: Real| 0.5 - y;
        for (k, y) in [0.005, 0.015, 0.025].into_iter().enumerate() {
            let f = Vector::<2>::new(0.0, y);
            let w = [3.0, 2.0, 1.0][k];
            sums.add(w, &(wall - f), rho * 9.81 * depth(y), rho, &Vector::<2>::new(0.2, 0.0), 20.0);
        }
        let p = sums.pressure(&g, &Vector::<2>::zeros()).unwrap();
        assert!((p - rho * 9.81 * depth(-0.01)).abs() < 1e-9, "{p}");
        let v = sums.no_slip_velocity(&Vector::<2>::new(0.0, 0.0)).unwrap();
        assert!((v - Vector::<2>::new(-0.2, 0.0)).norm() < 1e-15);
        assert_eq!(sums.temperature(), Some(20.0));
        assert!(WallSums::<2>::default().pressure(&g, &Vector::<2>::zeros()).is_none());
    }
}
