//! The hydrostatic start (`fluid.hydrostatic_start`): equal masses on a lattice
//! compressed to the density of the column at rest.
//!
//! In the number-density form ρ_i = m n_i, so a lattice whose spacing follows
//! 1/ρ(x) starts at the density ρ(x) with every mass equal. The profile is
//! ρ(x) ∝ exp(g·x/c0²), the balance c0² dρ = ρ g·dx of the linear EOS (eq. 8; to first
//! order for Tait, eq. 9), times ρ_ref(T)/ρ0 = 1 − β (T − T0) under the EOS-driven
//! buoyancy, so hot and cold fluid start at their own reference densities.
//!
//! Equal masses matter once the fluid moves: particles of unequal mass that meet
//! need unequal number densities at one pressure, which a wide kernel can only give
//! by pulling pairs together (the de Vahl Davis cavity collapsed pairs at t ≈ 0.09
//! when the start used masses ∝ ρ(x) on an even lattice instead; cases/README.md).
//!
//! The profile is a product of one factor per axis ([`profile`]), so each axis is
//! mapped on its own: lattice coordinate ξ ∈ [0, 1] goes to the x whose share of the
//! column's mass, ∫_lo^x f / ∫_lo^hi f, is ξ. That is exact where the initial
//! temperature varies along one axis, normal to g or along a g that has no other
//! component (the case check refuses the rest).
//! The wall ghosts continue the same map beyond the faces, so they stay the mirror
//! images of the fluid rows; their weights divide out the lattice density the map
//! gives them ([`CompressedAxis::lattice_density`]).

use sph_core::Real;

/// The density factor of one axis, ρ/ρ0 up to a constant, for k = g_a/c0² (1/m) and
/// βG = β ∂T/∂x_a (1/m) along it; `thermal(s)` = ρ_ref(T(s))/ρ0 on the axis.
/// - T uniform along the axis: the column under g_a, e^{k s}, times `thermal` (a
///   constant here, or, with k = 0, the expansion across g). A product with the other
///   axes' factors, it is the exact balance of every column of the linear EOS,
///   ∂p/∂x_a = ρ g_a with p = c0² (ρ − ρ_ref) + p_b.
/// - T varying along g: the same balance is the linear ODE q' = k q + g_a ρ_ref for
///   q = p − p_b; with ρ_ref = ρ0 (1 − β (T − T0)) linear in s its solutions are
///   ρ/ρ0 = βG/k + C e^{k s}, and C sets the mean over [lo, hi] to 1 (the lattice's
///   mass is the mean density's).
pub fn profile(
    k: Real,
    beta_gradient: Real,
    lo: Real,
    hi: Real,
    thermal: impl Fn(Real) -> Real,
) -> impl Fn(Real) -> Real {
    let along_gravity = k != 0.0 && beta_gradient != 0.0;
    let mean_exponential = if k != 0.0 { ((k * hi).exp() - (k * lo).exp()) / (k * (hi - lo)) } else { 1.0 };
    let offset = if along_gravity { beta_gradient / k } else { 0.0 };
    let scale = if along_gravity { (1.0 - offset) / mean_exponential } else { 1.0 };
    move |s| if along_gravity { offset + scale * (k * s).exp() } else { (k * s).exp() * thermal(s) }
}

/// Samples of each axis' profile per lattice extent; the inverse is piecewise linear
/// between them, within about 1e-8 of the extent for these smooth profiles.
const SAMPLES: usize = 4096;

/// One axis of the compressed lattice: the cumulative of its density factor f,
/// normalised to 0 at `lo` and 1 at `hi` (the filled extent), tabulated over a
/// reach that holds the whole domain and its wall layers, so that every ghost maps
/// too (beside an unfilled part of the domain, on the profile continued).
#[derive(Clone, Debug)]
pub struct CompressedAxis {
    lo: Real,
    hi: Real,
    /// Where the table starts, m, and its step, m.
    start: Real,
    step: Real,
    cumulative: Vec<Real>,
    /// f / (its mean over [lo, hi]) at the same points.
    density: Vec<Real>,
}

impl CompressedAxis {
    /// The axis over [lo, hi] with density factor `f` (positive), its table reaching
    /// from `from` ≤ lo to `to` ≥ hi, by the trapezoidal rule.
    pub fn new(lo: Real, hi: Real, (from, to): (Real, Real), f: impl Fn(Real) -> Real) -> Self {
        let step = (hi - lo) / SAMPLES as Real;
        let before = ((lo - from).max(0.0) / step).ceil() as usize;
        let after = ((to - hi).max(0.0) / step).ceil() as usize;
        let start = lo - before as Real * step;
        let count = before + SAMPLES + after;
        let values: Vec<Real> = (0..=count).map(|k| f(start + k as Real * step)).collect();
        let mut cumulative = Vec::with_capacity(count + 1);
        cumulative.push(0.0);
        for k in 1..=count {
            cumulative.push(cumulative[k - 1] + 0.5 * (values[k - 1] + values[k]) * step);
        }
        let (at_lo, at_hi) = (cumulative[before], cumulative[before + SAMPLES]);
        let total = at_hi - at_lo;
        let mean = total / (hi - lo);
        CompressedAxis {
            lo,
            hi,
            start,
            step,
            cumulative: cumulative.iter().map(|c| (c - at_lo) / total).collect(),
            density: values.iter().map(|v| v / mean).collect(),
        }
    }

    /// The compressed position of lattice coordinate x, m: the point whose share of
    /// the mass from `lo` is (x − lo)/(hi − lo) (negative and above 1 in the walls).
    pub fn map(&self, x: Real) -> Real {
        let share = (x - self.lo) / (self.hi - self.lo);
        let last = self.cumulative.len() - 1;
        let k = self.cumulative.partition_point(|&c| c <= share).clamp(1, last);
        let (a, b) = (self.cumulative[k - 1], self.cumulative[k]);
        self.start + ((k - 1) as Real + (share - a) / (b - a)) * self.step
    }

    /// The compressed lattice's number density at x along this axis, as a multiple
    /// of the even lattice's: f(x) over its mean on [lo, hi].
    pub fn lattice_density(&self, x: Real) -> Real {
        let s = ((x - self.start) / self.step).clamp(0.0, (self.density.len() - 1) as Real);
        let k = (s as usize).min(self.density.len() - 2);
        let t = s - k as Real;
        self.density[k] * (1.0 - t) + self.density[k + 1] * t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A uniform profile leaves the lattice alone; an exponential one puts each
    /// point where the exact inverse of its cumulative does, walls included, and its
    /// lattice density is the profile over its mean.
    #[test]
    fn maps_invert_the_cumulative_profile() {
        let flat = CompressedAxis::new(0.0, 2.0, (-0.3, 2.3), |_| 1.0);
        for x in [-0.25, 0.0, 0.3, 1.0, 1.9, 2.0, 2.25] {
            assert!((flat.map(x) - x).abs() < 1e-12, "{x} -> {}", flat.map(x));
            assert!((flat.lattice_density(x) - 1.0).abs() < 1e-12);
        }
        // f = exp(k s) on [0, 1]: F(x) = (e^{kx} − 1)/(e^k − 1), inverse ln(1 + ξ (e^k − 1))/k.
        let k: Real = -0.5;
        let column = CompressedAxis::new(0.0, 1.0, (-0.2, 1.5), |s| (k * s).exp());
        for xi in [-0.1, 0.0125, 0.2, 0.5, 0.9875, 1.1] {
            let exact = (1.0 + xi * (k.exp() - 1.0)).ln() / k;
            assert!((column.map(xi) - exact).abs() < 1e-8, "{xi}: {} against {exact}", column.map(xi));
        }
        // Denser at the bottom (k < 0): the lower half holds more than half the points.
        assert!(column.map(0.5) < 0.5);
        let mean = (k.exp() - 1.0) / k;
        // Hot fluid on top (T = s, β = 0.05 on [0, 1]): ρ/ρ0 = βG/k + C e^{ks} balances
        // c0² (ρ − ρ_ref)' = ρ g with a mean of 1.
        let (c0_squared, g, beta) = (284_089.0, -14_200.0, 0.05);
        let f = profile(g / c0_squared, beta, 0.0, 1.0, |_| unreachable!("not a product here"));
        let rho_ref = |s: Real| 1.0 - beta * (s - 0.5);
        for s in [0.1, 0.5, 0.9] {
            let slope = (f(s + 1e-6) - f(s - 1e-6)) / 2e-6;
            let ref_slope = -beta;
            let balance = c0_squared * (slope - ref_slope) - f(s) * g;
            assert!(balance.abs() < 1e-3 * g.abs(), "imbalance {balance} at {s}");
            assert!(f(s) > 0.0 && rho_ref(s) > 0.0);
        }
        let mean_f: Real = (0..1000).map(|i| f((i as Real + 0.5) / 1000.0)).sum::<Real>() / 1000.0;
        assert!((mean_f - 1.0).abs() < 1e-6, "mean {mean_f}");
        for x in [-0.1, 0.3, 1.1] {
            assert!((column.lattice_density(x) - (k * x).exp() / mean).abs() < 1e-7);
        }
    }
}
