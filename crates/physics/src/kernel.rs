//! Smoothing kernels W(r, h) = σ_D / h^D · f(q), q = r/h.
//!
//! Shapes and normalisations as in the project formula sheet, each checked by
//! numerical integration in the tests below:
//! cubic spline (Monaghan 1992), quintic spline (Morris, Fox & Zhu 1997),
//! Wendland C2 (Wendland 1995; Dehnen & Aly 2012 normalisation).

use std::f64::consts::PI;

use sph_core::{KernelChoice, Real, Vector};

/// A kernel of a given family and smoothing length, in `D` dimensions.
#[derive(Clone, Copy, Debug)]
pub struct Kernel<const D: usize> {
    pub choice: KernelChoice,
    /// Smoothing length h, m.
    pub smoothing_length: Real,
    /// σ_D / h^D.
    scale: Real,
    /// 1/h, 1/m: q = r/h by one multiplication (these run once per pair and pass).
    inverse_h: Real,
    /// σ_D / h^(D+2).
    gradient_scale: Real,
}

impl<const D: usize> Kernel<D> {
    pub fn new(choice: KernelChoice, smoothing_length: Real) -> Self {
        assert!(D == 2 || D == 3, "kernels are normalised for 2D and 3D only");
        let sigma = match (choice, D) {
            (KernelChoice::CubicSpline, 2) => 10.0 / (7.0 * PI),
            (KernelChoice::CubicSpline, _) => 1.0 / PI,
            (KernelChoice::QuinticSpline, 2) => 7.0 / (478.0 * PI),
            (KernelChoice::QuinticSpline, _) => 1.0 / (120.0 * PI),
            (KernelChoice::WendlandC2, 2) => 7.0 / (4.0 * PI),
            (KernelChoice::WendlandC2, _) => 21.0 / (16.0 * PI),
        };
        let scale = sigma / smoothing_length.powi(D as i32);
        Kernel {
            choice,
            smoothing_length,
            scale,
            inverse_h: 1.0 / smoothing_length,
            gradient_scale: scale / (smoothing_length * smoothing_length),
        }
    }

    /// Radius beyond which W vanishes, m.
    pub fn support_radius(&self) -> Real {
        self.choice.support_factor() * self.smoothing_length
    }

    /// W(r), 1/m^D.
    #[inline]
    pub fn value(&self, r: Real) -> Real {
        self.scale * shape(self.choice, r * self.inverse_h)
    }

    /// W(√r²) of a batch of squared distances into `out` (the shorter length of the two),
    /// bit for bit what [`Self::value`] gives one at a time. The family is matched once
    /// per batch, so the loop is straight-line code the compiler can vectorise: the square
    /// roots then run two at a time instead of one after another.
    #[inline]
    pub fn values_of_squared(&self, squared: &[Real], out: &mut [Real]) {
        per_family(self.choice, |choice| {
            for (w, &r2) in out.iter_mut().zip(squared) {
                *w = self.scale * shape(choice, r2.sqrt() * self.inverse_h);
            }
        });
    }

    /// (∂W/∂r)/r at √r² of a batch of squared distances into `out`, bit for bit what
    /// [`Self::derivative_over_r`] gives one at a time (see [`Self::values_of_squared`]).
    #[inline]
    pub fn derivatives_over_r_of_squared(&self, squared: &[Real], out: &mut [Real]) {
        per_family(self.choice, |choice| {
            for (g, &r2) in out.iter_mut().zip(squared) {
                *g = self.gradient_scale * shape_derivative_over_q(choice, r2.sqrt() * self.inverse_h);
            }
        });
    }

    /// [`Self::derivatives_over_r_of_squared`] where r² < `support2`, m², and 0 elsewhere
    /// (a list's skin entries), chosen by a select rather than a branch: bit for bit
    /// `if r2 < support2 { self.derivative_over_r(r2.sqrt()) } else { 0.0 }` entry by entry.
    #[inline]
    pub fn derivatives_over_r_within(&self, squared: &[Real], support2: Real, out: &mut [Real]) {
        per_family(self.choice, |choice| {
            for (g, &r2) in out.iter_mut().zip(squared) {
                let inside = self.gradient_scale * shape_derivative_over_q(choice, r2.sqrt() * self.inverse_h);
                *g = if r2 < support2 { inside } else { 0.0 };
            }
        });
    }

    /// W and (∂W/∂r)/r of a batch from one square root each (the summation density pass
    /// reads both), bit for bit [`Self::value`] and [`Self::derivative_over_r`].
    #[inline]
    pub fn both_of_squared(&self, squared: &[Real], values: &mut [Real], gradients: &mut [Real]) {
        per_family(self.choice, |choice| {
            for ((w, g), &r2) in values.iter_mut().zip(gradients.iter_mut()).zip(squared) {
                let q = r2.sqrt() * self.inverse_h;
                *w = self.scale * shape(choice, q);
                *g = self.gradient_scale * shape_derivative_over_q(choice, q);
            }
        });
    }

    /// ∂W/∂r, 1/m^(D+1); zero at r = 0 and beyond the support.
    #[inline]
    pub fn derivative(&self, r: Real) -> Real {
        self.scale * self.inverse_h * shape_derivative(self.choice, r * self.inverse_h)
    }

    /// (∂W/∂r)/r, 1/m^(D+2), evaluated without division so it is exact at r = 0,
    /// where it tends to ∂²W/∂r² (all three kernels have ∂W/∂r ∝ r near 0).
    #[inline]
    pub fn derivative_over_r(&self, r: Real) -> Real {
        self.gradient_scale * shape_derivative_over_q(self.choice, r * self.inverse_h)
    }

    /// ∇_i W_ij = ∂W/∂r · r_ij/|r_ij| with r_ij = x_i − x_j; zero for coincident points.
    pub fn gradient(&self, r_ij: &Vector<D>, r: Real) -> Vector<D> {
        if r > 0.0 { r_ij * (self.derivative(r) / r) } else { Vector::<D>::zeros() }
    }
}

/// f(q).
#[inline]
fn shape(choice: KernelChoice, q: Real) -> Real {
    match choice {
        KernelChoice::CubicSpline => {
            if q < 1.0 {
                1.0 - 1.5 * q * q + 0.75 * q * q * q
            } else if q < 2.0 {
                0.25 * (2.0 - q).powi(3)
            } else {
                0.0
            }
        }
        KernelChoice::QuinticSpline => {
            let term = |a: Real| if q < a { (a - q).powi(5) } else { 0.0 };
            term(3.0) - 6.0 * term(2.0) + 15.0 * term(1.0)
        }
        KernelChoice::WendlandC2 => {
            if q < 2.0 {
                (1.0 - 0.5 * q).powi(4) * (2.0 * q + 1.0)
            } else {
                0.0
            }
        }
    }
}

/// Runs a batch loop `body` with the kernel family as a constant in each arm, so that
/// every branch on it inside the loop folds away and the loop is straight-line code.
#[inline(always)]
fn per_family(choice: KernelChoice, body: impl FnOnce(KernelChoice)) {
    match choice {
        KernelChoice::CubicSpline => body(KernelChoice::CubicSpline),
        KernelChoice::QuinticSpline => body(KernelChoice::QuinticSpline),
        KernelChoice::WendlandC2 => body(KernelChoice::WendlandC2),
    }
}

/// df/dq.
#[inline]
fn shape_derivative(choice: KernelChoice, q: Real) -> Real {
    match choice {
        KernelChoice::CubicSpline => {
            if q < 1.0 {
                -3.0 * q + 2.25 * q * q
            } else if q < 2.0 {
                -0.75 * (2.0 - q).powi(2)
            } else {
                0.0
            }
        }
        KernelChoice::QuinticSpline => {
            let term = |a: Real| if q < a { (a - q).powi(4) } else { 0.0 };
            -5.0 * term(3.0) + 30.0 * term(2.0) - 75.0 * term(1.0)
        }
        KernelChoice::WendlandC2 => {
            if q < 2.0 {
                -5.0 * q * (1.0 - 0.5 * q).powi(3)
            } else {
                0.0
            }
        }
    }
}

/// (df/dq)/q, finite at q = 0.
#[inline]
fn shape_derivative_over_q(choice: KernelChoice, q: Real) -> Real {
    match choice {
        KernelChoice::CubicSpline => {
            if q < 1.0 {
                -3.0 + 2.25 * q
            } else if q < 2.0 {
                -0.75 * (2.0 - q).powi(2) / q
            } else {
                0.0
            }
        }
        KernelChoice::QuinticSpline => {
            if q < 1.0 {
                // −5(3−q)⁴ + 30(2−q)⁴ − 75(1−q)⁴ = −120 q + 120 q³ − 50 q⁴, divided by q.
                -120.0 + q * q * (120.0 - 50.0 * q)
            } else {
                shape_derivative(choice, q) / q
            }
        }
        KernelChoice::WendlandC2 => {
            if q < 2.0 {
                -5.0 * (1.0 - 0.5 * q).powi(3)
            } else {
                0.0
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ g(r) dr over [0, R] by composite Simpson, split at the kernel's knots.
    fn integrate(g: impl Fn(Real) -> Real, support: Real, h: Real) -> Real {
        let pieces = (support / h).round() as usize;
        let n = 4000;
        let mut total = 0.0;
        for p in 0..pieces {
            let (a, b) = (p as Real * h, (p + 1) as Real * h);
            let step = (b - a) / n as Real;
            let mut s = g(a) + g(b);
            for k in 1..n {
                s += g(a + k as Real * step) * if k % 2 == 1 { 4.0 } else { 2.0 };
            }
            total += s * step / 3.0;
        }
        total
    }

    fn normalisation<const D: usize>(choice: KernelChoice, h: Real) -> Real {
        let k = Kernel::<D>::new(choice, h);
        let shell = |r: Real| {
            if D == 2 { 2.0 * PI * r } else { 4.0 * PI * r * r }
        };
        integrate(|r| k.value(r) * shell(r), k.support_radius(), h)
    }

    #[test]
    fn kernels_integrate_to_one_in_2d_and_3d() {
        for choice in KernelChoice::ALL {
            for h in [0.01, 0.7, 1.3] {
                let n2 = normalisation::<2>(choice, h);
                let n3 = normalisation::<3>(choice, h);
                assert!((n2 - 1.0).abs() < 1e-10, "{choice:?} 2D h={h}: {n2}");
                assert!((n3 - 1.0).abs() < 1e-10, "{choice:?} 3D h={h}: {n3}");
            }
        }
    }

    #[test]
    fn derivative_matches_finite_difference_and_vanishes_outside() {
        for choice in KernelChoice::ALL {
            let k = Kernel::<2>::new(choice, 0.9);
            for i in 1..60 {
                let r = i as Real * k.support_radius() / 60.0;
                let eps = 1e-6;
                let fd = (k.value(r + eps) - k.value(r - eps)) / (2.0 * eps);
                assert!((fd - k.derivative(r)).abs() < 1e-7 * k.value(0.0).max(1.0), "{choice:?} r={r}");
                assert!(k.derivative(r) <= 0.0, "kernels decrease monotonically");
            }
            assert_eq!(k.value(k.support_radius()), 0.0);
            assert_eq!(k.derivative(k.support_radius() * 1.01), 0.0);
            assert_eq!(k.derivative(0.0), 0.0);
            for i in 1..90 {
                let r = i as Real * k.support_radius() / 80.0;
                let expected = k.derivative(r) / r;
                assert!(
                    (k.derivative_over_r(r) - expected).abs() <= 1e-12 * expected.abs().max(1e-12),
                    "{choice:?} r={r}"
                );
            }
            // At r = 0 it is the second derivative.
            let eps = 1e-5;
            let second = (k.derivative(eps) - k.derivative(0.0)) / eps;
            assert!((k.derivative_over_r(0.0) - second).abs() < 1e-4 * second.abs());
        }
    }

    #[test]
    fn gradient_is_antisymmetric() {
        let mut rng = fastrand::Rng::with_seed(5);
        for choice in KernelChoice::ALL {
            let k = Kernel::<3>::new(choice, 0.3);
            for _ in 0..200 {
                let xi = Vector::<3>::from_fn(|_, _| rng.f64() * 0.5);
                let xj = Vector::<3>::from_fn(|_, _| rng.f64() * 0.5);
                let (rij, rji) = (xi - xj, xj - xi);
                let gi = k.gradient(&rij, rij.norm());
                let gj = k.gradient(&rji, rji.norm());
                assert!((gi + gj).norm() <= 1e-14 * gi.norm().max(1e-300));
                // Points down the slope: r_ij · ∇_i W_ij ≤ 0.
                assert!(rij.dot(&gi) <= 0.0);
            }
        }
    }

    /// The batched evaluations give, entry for entry, the bits of the one-at-a-time
    /// ones (the walls and the passes rely on it: batching must not move a result),
    /// across the support, at its edge and beyond it.
    #[test]
    fn batches_give_the_bits_of_single_evaluations() {
        let mut rng = fastrand::Rng::with_seed(11);
        for choice in KernelChoice::ALL {
            let k = Kernel::<2>::new(choice, 0.013);
            let support = k.support_radius();
            let mut squared: Vec<Real> = (0..77).map(|_| (rng.f64() * 1.1 * support).powi(2)).collect();
            squared.extend([0.0, support * support, (0.5 * support).powi(2)]);
            let m = squared.len();
            let (mut values, mut gradients) = (vec![0.0; m], vec![0.0; m]);
            let (mut both_values, mut both_gradients) = (vec![0.0; m], vec![0.0; m]);
            k.values_of_squared(&squared, &mut values);
            k.derivatives_over_r_of_squared(&squared, &mut gradients);
            k.both_of_squared(&squared, &mut both_values, &mut both_gradients);
            for (n, &r2) in squared.iter().enumerate() {
                let (value, gradient) = (k.value(r2.sqrt()).to_bits(), k.derivative_over_r(r2.sqrt()).to_bits());
                assert_eq!(
                    (values[n].to_bits(), both_values[n].to_bits()),
                    (value, value),
                    "{choice:?} W at r² = {r2}"
                );
                let batched = (gradients[n].to_bits(), both_gradients[n].to_bits());
                assert_eq!(batched, (gradient, gradient), "{choice:?} (∂W/∂r)/r at r² = {r2}");
            }
        }
    }
}
