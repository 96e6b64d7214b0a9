//! The wall pressure of Adami, Hu & Adams (2012): each ghost's pressure extrapolated
//! from its fluid neighbours, the hydrostatic and acceleration term included:
//!
//! p_w = [Σ_f p_f W_wf + (g − a_w)·Σ_f ρ_f r_wf W_wf] / Σ_f W_wf, r_wf = r_w − r_f.
//!
//! Under a Boussinesq body force g (1 − β (T_f − T0)) each fluid density in the
//! hydrostatic sum carries its factor (1 − β (T_f − T0)) ([`crate::body_force`]). The
//! gas-like EOS of eq. 10 extrapolates multiplicatively
//! ([`WallSums::pressure_multiplicative`]).
//!
//! Fluid that runs into a wall at u_n = max(ũ·n, 0) raises the wall pressure by
//! ρ̃ (c̃ + u_n) u_n: the pressure behind a shock of speed c + u_n (the linear shock
//! Hugoniot U_s = c + s u_p with s = 1) that brings the fluid to rest. At low Mach
//! number it is the acoustic term ρ c u_n of a one-sided Riemann problem (Zhang, Hu
//! & Adams 2017, J. Comput. Phys. 335); at Mach 1, as in the rebound of the most
//! compressible Table 1 run, it doubles that, and without the u_n² part the rebound
//! carries particles past the first ghost layer. ũ, ρ̃ are Shepard means, n the wall
//! normal: [`WallSums::impact_pressure`].

use sph_core::{Real, Vector};

use crate::eos::EquationOfState;

/// Running sums over one wall particle's fluid neighbours.
#[derive(Clone, Copy, Debug)]
pub struct WallSums<const D: usize> {
    pub weight: Real,
    pub pressure: Real,
    pub density_offset: Vector<D>,
    pub velocity: Vector<D>,
    pub temperature: Real,
    pub density: Real,
}

impl<const D: usize> Default for WallSums<D> {
    fn default() -> Self {
        WallSums {
            weight: 0.0,
            pressure: 0.0,
            density: 0.0,
            density_offset: Vector::<D>::zeros(),
            velocity: Vector::<D>::zeros(),
            temperature: 0.0,
        }
    }
}

impl<const D: usize> WallSums<D> {
    /// Adds fluid particle f at r_wf = r_w − r_f with kernel weight `w`; the body
    /// force on f is `body_force_factor` times gravity (1 without a Boussinesq term).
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
        body_force_factor: Real,
    ) {
        self.weight += w;
        self.pressure += pressure * w;
        self.density += density * w;
        self.density_offset += r_wf * (density * body_force_factor * w);
        self.velocity += velocity * w;
        self.temperature += temperature * w;
    }

    /// Extrapolated wall pressure, Pa; `None` without fluid neighbours.
    pub fn pressure(&self, gravity: &Vector<D>, wall_acceleration: &Vector<D>) -> Option<Real> {
        (self.weight > 0.0)
            .then(|| (self.pressure + (gravity - wall_acceleration).dot(&self.density_offset)) / self.weight)
    }

    /// Extrapolated wall pressure for a gas-like equation of state (p ∝ ρ^γ, paper
    /// eq. 10), Pa: the hydrostatic term as a factor, p_w = p̃ exp(Δp/p̃), with p̃ the
    /// Shepard mean and Δp Adami's term. Exact for an isothermal atmosphere (γ = 1),
    /// equal to Adami's to first order, and never negative: the additive form does go
    /// negative several layers into a wall beside rarefied fluid, where p ≈ ρ g d,
    /// and a ghost of negative pressure pulls the fluid through the wall.
    pub fn pressure_multiplicative(&self, gravity: &Vector<D>, wall_acceleration: &Vector<D>) -> Option<Real> {
        (self.weight > 0.0 && self.pressure > 0.0).then(|| {
            let mean = self.pressure / self.weight;
            let correction = (gravity - wall_acceleration).dot(&self.density_offset) / self.weight;
            mean * (correction / mean).exp()
        })
    }

    /// Shepard mean of the fluid density, kg/m^D.
    pub fn density(&self) -> Option<Real> {
        (self.weight > 0.0).then(|| self.density / self.weight)
    }

    /// The pressure rise ρ̃ (c̃ + u_n) u_n, u_n = max((ũ − v_wall)·n, 0), of fluid running
    /// into the wall at sound speed `sound_speed`, Pa; `normal` is the unit normal
    /// pointing into the wall (module docs).
    pub fn impact_pressure(&self, normal: &Vector<D>, wall_velocity: &Vector<D>, sound_speed: Real) -> Real {
        if self.weight <= 0.0 {
            return 0.0;
        }
        let approach = (self.velocity / self.weight - wall_velocity).dot(normal);
        let u = approach.max(0.0);
        self.density / self.weight * (sound_speed + u) * u
    }

    /// Shepard mean of the fluid temperature, °C.
    pub fn temperature(&self) -> Option<Real> {
        (self.weight > 0.0).then(|| self.temperature / self.weight)
    }
}

/// A ghost's pressure, Pa, from the sums over its fluid neighbours: Adami's
/// extrapolation (multiplicative for a gas-like EOS), the background pressure at the
/// fluid-side temperature where no fluid is near, the impact term for fluid running into
/// the wall, and the free-surface clamp. `outward` points from the ghost's mirror point
/// to the ghost (into the wall); `fluid_temperature` is the temperature its EOS reads.
#[allow(clippy::too_many_arguments)]
pub fn ghost_pressure<const D: usize>(
    sums: &WallSums<D>,
    eos: &EquationOfState,
    gravity: &Vector<D>,
    outward: &Vector<D>,
    wall_velocity: &Vector<D>,
    fluid_temperature: Real,
    free_surface: bool,
) -> Real {
    let background = eos.pressure(eos.reference_density(), fluid_temperature);
    let extrapolated = if eos.is_gas_like() {
        sums.pressure_multiplicative(gravity, &Vector::<D>::zeros())
    } else {
        sums.pressure(gravity, &Vector::<D>::zeros())
    };
    let mut pressure = extrapolated.unwrap_or(background);
    // Fluid running into the wall: the impact term (module docs). Without it the soft
    // gas-like EOS of eq. 10 lets an impact at Mach 0.4 through the wall.
    if let Some(density) = sums.density()
        && outward.norm() > 0.0
    {
        let c = eos.sound_speed_squared(density, fluid_temperature).max(0.0).sqrt();
        pressure += sums.impact_pressure(&outward.normalize(), wall_velocity, c);
    }
    if free_surface { pressure.max(0.0) } else { pressure }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wall under a still column: the extrapolated pressure continues the hydrostatic line.
    #[test]
    fn hydrostatic_extrapolation_and_impact_pressure() {
        let (rho, g) = (1000.0, Vector::<2>::new(0.0, -9.81));
        let wall = Vector::<2>::new(0.0, -0.01);
        let mut sums = WallSums::<2>::default();
        let depth = |y: Real| 0.5 - y;
        for (k, y) in [0.005, 0.015, 0.025].into_iter().enumerate() {
            let f = Vector::<2>::new(0.0, y);
            let w = [3.0, 2.0, 1.0][k];
            sums.add(w, &(wall - f), rho * 9.81 * depth(y), rho, &Vector::<2>::new(0.2, 0.0), 20.0, 1.0);
        }
        let p = sums.pressure(&g, &Vector::<2>::zeros()).unwrap();
        assert!((p - rho * 9.81 * depth(-0.01)).abs() < 1e-9, "{p}");
        // The multiplicative form agrees to first order in ρ g d / p.
        let q = sums.pressure_multiplicative(&g, &Vector::<2>::zeros()).unwrap();
        assert!((q - p).abs() < 1e-3 * p, "{q} vs {p}");
        assert_eq!(sums.temperature(), Some(20.0));
        assert!(WallSums::<2>::default().pressure(&g, &Vector::<2>::zeros()).is_none());
        // Running into the wall below at 0.2 m/s along x only: no normal approach, no rise.
        assert_eq!(sums.impact_pressure(&Vector::<2>::new(0.0, -1.0), &Vector::<2>::zeros(), 10.0), 0.0);
        // Towards it: ρ (c + u) u.
        let mut towards = WallSums::<2>::default();
        towards.add(2.0, &(wall - Vector::<2>::new(0.0, 0.005)), 0.0, rho, &Vector::<2>::new(0.0, -0.3), 20.0, 1.0);
        let rise = towards.impact_pressure(&Vector::<2>::new(0.0, -1.0), &Vector::<2>::zeros(), 10.0);
        assert!((rise - rho * (10.0 + 0.3) * 0.3).abs() < 1e-9, "{rise}");
        // Away from it: none (no suction).
        assert_eq!(towards.impact_pressure(&Vector::<2>::new(0.0, 1.0), &Vector::<2>::zeros(), 10.0), 0.0);
    }

    /// Above a rarefied gas the additive extrapolation turns negative; the
    /// multiplicative one stays positive and is exact for an isothermal atmosphere.
    #[test]
    fn multiplicative_extrapolation_is_exact_for_an_isothermal_atmosphere() {
        // p = p0 exp(−y/H), ρ = p/a with a = g H.
        let (p0, height, g) = (0.05, 0.02, 0.001);
        let a = g * height;
        let gravity = Vector::<2>::new(0.0, -g);
        let wall = Vector::<2>::new(0.0, 1.1);
        let mut sums = WallSums::<2>::default();
        // One fluid particle at y = 1: Shepard mean is exactly its pressure.
        let y = 1.0;
        let p = p0 * (-y / height).exp();
        sums.add(1.0, &(wall - Vector::<2>::new(0.0, y)), p, p / a, &Vector::<2>::zeros(), 60.0, 1.0);
        let exact = p0 * (-1.1 / height).exp();
        let q = sums.pressure_multiplicative(&gravity, &Vector::<2>::zeros()).unwrap();
        assert!((q - exact).abs() < 1e-12 * exact, "{q} vs {exact}");
        assert!(sums.pressure(&gravity, &Vector::<2>::zeros()).unwrap() < 0.0);
    }
}
