//! Exact solutions the simulations are verified against.
//!
//! - [`fixed_edge_box`]: a rectangle (box in 3D) at uniform initial temperature
//!   T0 whose faces are held at T_w from t = 0 (Carslaw & Jaeger 1959, §§ 3.4, 6.3).
//!   Its solution is T_w + (T0 − T_w) Π_a S(x_a, L_a, t), with the 1D factor
//!   S(x, L, t) = Σ_{n odd} 4/(nπ) sin(nπx/L) exp(−α (nπ/L)² t).
//! - [`TwoMaterialBar`]: the piecewise-linear steady profile across two
//!   materials in series, continuous in temperature and heat flux.

use std::f64::consts::PI;

use sph_core::Real;

/// Summation stops when the bound on the remaining terms of each 1D factor is below this.
const FACTOR_TOLERANCE: Real = 1e-12;
/// A safety cap on the number of odd terms (reached only for t ≲ 1e-12 L²/α).
const MAX_TERMS: usize = 10_000_000;

/// Below this k = α π² t / L² the Fourier series needs over 500 terms, and
/// [`slab_factor`] sums the image series instead, which needs one or two there.
const SHORT_TIME_K: Real = 1e-4;

/// The 1D factor S(x, L, t) for 0 ≤ x ≤ L, diffusivity `alpha` in m²/s.
///
/// The Fourier series (Carslaw & Jaeger 1959, § 3.3) converges slowly at short times
/// (about √(28/k) terms); there the image series of the same solution is used.
pub fn slab_factor(x: Real, length: Real, alpha: Real, t: Real) -> Real {
    if x <= 0.0 || x >= length {
        return 0.0;
    }
    if t <= 0.0 {
        return 1.0;
    }
    let k = alpha * PI * PI * t / (length * length);
    if k < SHORT_TIME_K { slab_factor_images(x, length, alpha, t) } else { slab_factor_fourier(x, length, k) }
}

/// S by its Fourier series, k = α π² t / L².
///
/// The tail after term N is bounded by 4/(Nπ) e^{−k N²} / (1 − e^{−4kN}),
/// since every later term is smaller by at least e^{−4kN}.
fn slab_factor_fourier(x: Real, length: Real, k: Real) -> Real {
    let mut sum = 0.0;
    let mut n = 1usize;
    for _ in 0..MAX_TERMS {
        let nf = n as Real;
        let decay = (-k * nf * nf).exp();
        sum += 4.0 / (nf * PI) * (nf * PI * x / length).sin() * decay;
        let next = nf + 2.0;
        let tail = 4.0 / (next * PI) * (-k * next * next).exp() / (1.0 - (-4.0 * k * next).exp());
        if tail < FACTOR_TOLERANCE {
            break;
        }
        n += 2;
    }
    sum
}

/// S by images (Carslaw & Jaeger 1959, § 3.3 eq. 8, there about the slab's centre):
/// S = 1 − Σ_{n≥0} (−1)^n {erfc[(nL + x)/(2√(αt))] + erfc[(nL + L − x)/(2√(αt))]},
/// written with the distances to the two faces so that a point a hair from a face
/// keeps its distance. The terms fall faster than geometrically; the sum stops when a
/// pair is below the tolerance.
fn slab_factor_images(x: Real, length: Real, alpha: Real, t: Real) -> Real {
    let spread = 2.0 * (alpha * t).sqrt();
    let mut sum = 0.0;
    for n in 0..MAX_TERMS {
        let images = n as Real * length;
        let pair = libm::erfc((images + x) / spread) + libm::erfc((images + (length - x)) / spread);
        sum += if n % 2 == 0 { pair } else { -pair };
        if pair < FACTOR_TOLERANCE {
            break;
        }
    }
    1.0 - sum
}

/// Temperature in °C at `x` (m, each coordinate measured from the box's lower corner)
/// at time `t` (s) in a box of edge `lengths` (m) with diffusivity `alpha` (m²/s),
/// initially at `initial` and with all faces held at `wall` (°C).
/// Converged to better than 1e-6 °C for |initial − wall| ≤ 1e5 °C.
pub fn fixed_edge_box(x: &[Real], lengths: &[Real], alpha: Real, t: Real, initial: Real, wall: Real) -> Real {
    let product: Real = x.iter().zip(lengths).map(|(&xa, &la)| slab_factor(xa, la, alpha, t)).product();
    wall + (initial - wall) * product
}

/// The steady two-material bar: material `left` from `x_left` to `x_interface`,
/// `right` from there to `x_right` (m), conductivities in W/(m °C), ends held at
/// `t_left`, `t_right` (°C), sides insulated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoMaterialBar {
    pub x_left: Real,
    pub x_interface: Real,
    pub x_right: Real,
    pub kappa_left: Real,
    pub kappa_right: Real,
    pub t_left: Real,
    pub t_right: Real,
}

impl TwoMaterialBar {
    /// Interface temperature: equal flux on both sides,
    /// T_I = (G_l T_l + G_r T_r)/(G_l + G_r) with conductances G = κ/L.
    pub fn interface_temperature(&self) -> Real {
        let gl = self.kappa_left / (self.x_interface - self.x_left);
        let gr = self.kappa_right / (self.x_right - self.x_interface);
        (gl * self.t_left + gr * self.t_right) / (gl + gr)
    }

    /// Steady temperature at `x`, °C: linear in each material.
    pub fn temperature(&self, x: Real) -> Real {
        let ti = self.interface_temperature();
        if x <= self.x_interface {
            self.t_left + (ti - self.t_left) * (x - self.x_left) / (self.x_interface - self.x_left)
        } else {
            ti + (self.t_right - ti) * (x - self.x_interface) / (self.x_right - self.x_interface)
        }
    }
}

/// Start-up Poiseuille flow between plates at y = 0 and y = `width` (m), driven
/// from rest by a body force `force` (m/s²) along x, kinematic viscosity `nu` (m²/s)
/// (Morris, Fox & Zhu 1997, eq. 21):
/// u = F/(2ν) y (L − y) − Σ_{n odd} 4 F L²/(ν π³ n³) sin(nπy/L) exp(−n²π²νt/L²).
pub fn poiseuille_startup(y: Real, width: Real, force: Real, nu: Real, t: Real) -> Real {
    let steady = force / (2.0 * nu) * y * (width - y);
    let k = nu * PI * PI * t / (width * width);
    let mut transient = 0.0;
    let mut n = 1.0;
    loop {
        let term = 4.0 * force * width * width / (nu * PI.powi(3) * n * n * n)
            * (n * PI * y / width).sin()
            * (-k * n * n).exp();
        transient += term;
        // Terms fall as 1/n³ even at t = 0; stop when the bound on the rest is negligible.
        if 4.0 * force * width * width / (nu * PI.powi(3) * n * n) * (-k * n * n).exp()
            < 1e-12 * steady.abs().max(1e-300)
            || n > 1e6
        {
            break;
        }
        n += 2.0;
    }
    steady - transient
}

/// Start-up flow in a rectangular duct 0 ≤ y ≤ `width`, 0 ≤ z ≤ `height`, driven
/// along x by a body force `force` (m/s²) from rest at t = 0, no slip on all four
/// walls: ν ∇²u + F = ∂u/∂t.
///
/// Steady part (White 2006, *Viscous Fluid Flow*, § 3-3.3, in corner coordinates, with
/// a ≤ b the narrower side): the plane Poiseuille profile F y (a − y)/(2ν) less
/// Σ_{n odd} 4 F a²/(ν π³ n³) sin(nπy/a) cosh(nπ(z − b/2)/a)/cosh(nπb/(2a)),
/// which converges exponentially inside the duct. Transient: the double sine series
/// Σ_{m,n odd} 16 F/(ν π² m n λ) sin(mπy/a) sin(nπz/b) exp(−ν λ t), λ = π²(m²/a² + n²/b²),
/// subtracted; its terms are summed while exp(−ν λ t) > 1e-16, so its cost grows as
/// 1/t (capped at [`DUCT_MAX_MODES`] odd modes per axis).
pub fn duct_startup(y: Real, z: Real, width: Real, height: Real, force: Real, nu: Real, t: Real) -> Real {
    if y <= 0.0 || y >= width || z <= 0.0 || z >= height {
        return 0.0;
    }
    // The plane profile is taken across the narrower side, where the correction
    // series converges fastest.
    let (y, z, a, b) = if width <= height { (y, z, width, height) } else { (z, y, height, width) };
    let scale = 4.0 * force * a * a / (nu * PI.powi(3));
    let mut steady = force / (2.0 * nu) * y * (a - y);
    let mut n = 1.0;
    loop {
        // cosh(x)/cosh(X) for 0 ≤ x ≤ X without overflow.
        let (x, big_x) = ((n * PI * (z - b / 2.0) / a).abs(), n * PI * b / (2.0 * a));
        let ratio = (x - big_x).exp() * (1.0 + (-2.0 * x).exp()) / (1.0 + (-2.0 * big_x).exp());
        let bound = scale / (n * n * n) * ratio;
        steady -= bound * (n * PI * y / a).sin();
        if bound < 1e-16 * scale || n > 2.0 * DUCT_MAX_MODES as Real {
            break;
        }
        n += 2.0;
    }
    if t <= 0.0 {
        return 0.0;
    }
    // Modes with ν λ t > 37 weigh less than 1e-16 of the first.
    let last = |length: Real| ((37.0 / (nu * t)).sqrt() * length / PI).min(2.0 * DUCT_MAX_MODES as Real);
    let mut transient = 0.0;
    let mut m = 1.0;
    while m <= last(a).max(1.0) {
        let mut n = 1.0;
        while n <= last(b).max(1.0) {
            let lambda = PI * PI * (m * m / (a * a) + n * n / (b * b));
            transient += 16.0 * force / (nu * PI * PI * m * n * lambda)
                * (m * PI * y / a).sin()
                * (n * PI * z / b).sin()
                * (-nu * lambda * t).exp();
            n += 2.0;
        }
        m += 2.0;
    }
    steady - transient
}

/// The cap on the odd modes per axis that [`duct_startup`] sums (reached only for
/// t ≲ 1e-6 L²/ν).
pub const DUCT_MAX_MODES: usize = 3000;

/// Start-up Couette flow: plate y = 0 at rest, plate y = `width` sliding at `speed`
/// (m/s) from t = 0 (Morris, Fox & Zhu 1997, eq. 22):
/// u = U y/L + Σ_{n≥1} 2U/(nπ) (−1)^n sin(nπy/L) exp(−n²π²νt/L²).
pub fn couette_startup(y: Real, width: Real, speed: Real, nu: Real, t: Real) -> Real {
    let k = nu * PI * PI * t / (width * width);
    let mut sum = 0.0;
    let mut n = 1.0;
    loop {
        let sign = if (n as i64) % 2 == 0 { 1.0 } else { -1.0 };
        sum += 2.0 * speed / (n * PI) * sign * (n * PI * y / width).sin() * (-k * n * n).exp();
        if 2.0 * speed / (n * PI) * (-k * n * n).exp() < 1e-12 * speed.abs() || n > 1e7 {
            break;
        }
        n += 1.0;
    }
    speed * y / width + sum
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALPHA_STEEL: Real = 52.0 / (7850.0 * 460.0);

    #[test]
    fn paper_plate_probe_is_182_13() {
        let t = fixed_edge_box(&[0.4, 0.3], &[0.6, 0.4], ALPHA_STEEL, 190.0, 0.0, 1000.0);
        assert!((t - 182.13).abs() < 0.005, "{t}");
    }

    #[test]
    fn satisfies_the_heat_equation_and_boundary_values() {
        let (l, alpha) = ([0.6, 0.4], ALPHA_STEEL);
        let f = |x: Real, y: Real, t: Real| fixed_edge_box(&[x, y], &l, alpha, t, 0.0, 1000.0);
        let (x, y, t) = (0.21, 0.13, 150.0);
        let (dx, dt) = (1e-3, 1e-2);
        let dtdt = (f(x, y, t + dt) - f(x, y, t - dt)) / (2.0 * dt);
        let lap =
            (f(x + dx, y, t) + f(x - dx, y, t) + f(x, y + dx, t) + f(x, y - dx, t) - 4.0 * f(x, y, t)) / (dx * dx);
        assert!((dtdt - alpha * lap).abs() < 1e-3 * dtdt.abs(), "{dtdt} vs {}", alpha * lap);
        assert_eq!(f(0.0, 0.2, 10.0), 1000.0);
        assert_eq!(f(0.3, 0.4, 10.0), 1000.0);
        // Long after, the plate reaches the wall temperature.
        assert!((f(0.3, 0.2, 1.0e5) - 1000.0).abs() < 1e-6);
        // Early on, the centre has not felt the walls.
        assert!(f(0.3, 0.2, 1.0).abs() < 1e-6);
    }

    #[test]
    fn image_and_fourier_series_agree_where_both_converge() {
        let len = 0.4;
        for k in [1e-5, 1e-4, 1e-3, 1e-2, 0.1] {
            let t = k * len * len / (ALPHA_STEEL * PI * PI);
            for x in [1e-4, 0.003, 0.05, 0.17, 0.2, 0.39] {
                let (images, fourier) = (slab_factor_images(x, len, ALPHA_STEEL, t), slab_factor_fourier(x, len, k));
                assert!((images - fourier).abs() < 1e-10, "k = {k}, x = {x}: {images} vs {fourier}");
            }
        }
    }

    #[test]
    fn short_times_follow_the_semi_infinite_solid() {
        // t = 1e-182 s: the Fourier series would need ~1e90 terms; near a face the
        // slab is a semi-infinite solid, S = erf(x / (2√(αt))).
        let (len, t) = (0.1, 1e-182);
        let spread = 2.0 * (ALPHA_STEEL * t).sqrt();
        for x in [0.5 * spread, spread, 3.0 * spread] {
            let s = slab_factor(x, len, ALPHA_STEEL, t);
            assert!((s - libm::erf(x / spread)).abs() < 1e-14, "{s}");
        }
        assert_eq!(slab_factor(0.05, len, ALPHA_STEEL, t), 1.0);
    }

    #[test]
    fn converged_to_a_micro_degree() {
        // Compare against a sum with many more terms than the stopping rule keeps.
        let (x, len, t) = (0.17, 0.4, 3.0);
        let k = ALPHA_STEEL * PI * PI * t / (len * len);
        let brute: Real = (0..200_000)
            .map(|m| {
                let n = (2 * m + 1) as Real;
                4.0 / (n * PI) * (n * PI * x / len).sin() * (-k * n * n).exp()
            })
            .sum();
        assert!((slab_factor(x, len, ALPHA_STEEL, t) - brute).abs() * 1000.0 < 1e-6);
    }

    #[test]
    fn cube_is_a_triple_product_symmetric_in_its_axes() {
        let l = [0.1; 3];
        let a = fixed_edge_box(&[0.02, 0.05, 0.07], &l, 1e-5, 40.0, 20.0, 100.0);
        let b = fixed_edge_box(&[0.07, 0.02, 0.05], &l, 1e-5, 40.0, 20.0, 100.0);
        assert!((a - b).abs() < 1e-12);
        let s = slab_factor(0.02, 0.1, 1e-5, 40.0)
            * slab_factor(0.05, 0.1, 1e-5, 40.0)
            * slab_factor(0.07, 0.1, 1e-5, 40.0);
        assert!((a - (100.0 - 80.0 * s)).abs() < 1e-12);
    }

    #[test]
    fn startup_flows_start_at_rest_and_reach_their_steady_profiles() {
        let (l, f, nu) = (1e-3, 1e-4, 1e-6);
        let steady_peak = f * l * l / (8.0 * nu);
        assert!((poiseuille_startup(0.5 * l, l, f, nu, 100.0) - steady_peak).abs() < 1e-12 * steady_peak);
        assert!(poiseuille_startup(0.3 * l, l, f, nu, 0.0).abs() < 1e-3 * steady_peak);
        assert_eq!(poiseuille_startup(0.0, l, f, nu, 0.3), 0.0);
        // The PDE: ∂u/∂t = ν ∂²u/∂y² + F.
        let (y, t, dy, dt) = (0.37 * l, 0.05, 1e-6, 1e-5);
        let u = |y, t| poiseuille_startup(y, l, f, nu, t);
        let dudt = (u(y, t + dt) - u(y, t - dt)) / (2.0 * dt);
        let d2u = (u(y + dy, t) - 2.0 * u(y, t) + u(y - dy, t)) / (dy * dy);
        assert!((dudt - nu * d2u - f).abs() < 1e-4 * f, "{dudt} vs {}", nu * d2u + f);
        let c = |y, t| couette_startup(y, l, 2.5e-5, nu, t);
        assert!((c(0.4 * l, 100.0) - 0.4 * 2.5e-5).abs() < 1e-15);
        assert!(c(0.4 * l, 1e-4).abs() < 1e-3 * 2.5e-5);
        let dcdt = (c(y, t + dt) - c(y, t - dt)) / (2.0 * dt);
        let d2c = (c(y + dy, t) - 2.0 * c(y, t) + c(y - dy, t)) / (dy * dy);
        assert!((dcdt - nu * d2c).abs() < 1e-3 * dcdt.abs());
    }

    #[test]
    fn duct_flow_solves_its_equation_and_meets_known_limits() {
        let (a, f, nu) = (1e-3, 1e-4, 1e-6);
        let u = |y, z, t| duct_startup(y, z, a, a, f, nu, t);
        // The square duct's centre speed, 0.0736713 F a²/ν, and its flow rate against
        // White's (2006) eq. 3-48 for half-sides h = a/2:
        // Q = 4 h⁴ F/(3ν) [1 − 192/π⁵ Σ_{i odd} tanh(iπ/2)/i⁵].
        let peak = u(0.5 * a, 0.5 * a, 100.0);
        assert!((peak / (f * a * a / nu) - 0.0736713).abs() < 1e-6, "{}", peak / (f * a * a / nu));
        let sum: Real = (0..50).map(|k| (2 * k + 1) as Real).map(|i| (i * PI / 2.0).tanh() / i.powi(5)).sum();
        let h = a / 2.0;
        let rate = 4.0 * h.powi(4) * f / (3.0 * nu) * (1.0 - 192.0 / PI.powi(5) * sum);
        let cells = 200;
        let d = a / cells as Real;
        let midpoint: Real = (0..cells * cells)
            .map(|k| u((k / cells) as Real * d + d / 2.0, (k % cells) as Real * d + d / 2.0, 100.0) * d * d)
            .sum();
        assert!((midpoint / rate - 1.0).abs() < 1e-4, "flow rate {midpoint} vs {rate}");
        let steady = u(0.3 * a, 0.2 * a, 100.0);
        assert!((u(0.3 * a, 0.2 * a, 0.5) - steady).abs() < 1e-4 * peak);
        assert!((u(0.2 * a, 0.3 * a, 100.0) - steady).abs() < 1e-14 * peak, "symmetric in y and z");
        // Early on, away from the walls, the fluid accelerates freely: u = F t.
        assert!((u(0.5 * a, 0.5 * a, 1e-3) - f * 1e-3).abs() < 1e-9 * f * 1e-3);
        assert_eq!(u(0.5 * a, 0.0, 0.3), 0.0);
        assert_eq!(u(0.5 * a, 0.5 * a, 0.0), 0.0);
        // A duct 40 times wider than deep is plane Poiseuille flow at its middle.
        let wide = duct_startup(20.0 * a, 0.3 * a, 40.0 * a, a, f, nu, 100.0);
        assert!((wide - poiseuille_startup(0.3 * a, a, f, nu, 100.0)).abs() < 1e-12 * peak);
        // The PDE: ∂u/∂t = ν (∂²u/∂y² + ∂²u/∂z²) + F.
        let (y, z, t, d, dt) = (0.37 * a, 0.21 * a, 0.05, 1e-6, 1e-5);
        let dudt = (u(y, z, t + dt) - u(y, z, t - dt)) / (2.0 * dt);
        let laplacian =
            (u(y + d, z, t) + u(y - d, z, t) + u(y, z + d, t) + u(y, z - d, t) - 4.0 * u(y, z, t)) / (d * d);
        assert!((dudt - nu * laplacian - f).abs() < 1e-4 * f, "{dudt} vs {}", nu * laplacian + f);
    }

    #[test]
    fn two_material_bar_has_continuous_flux() {
        let bar = TwoMaterialBar {
            x_left: 0.0,
            x_interface: 0.3,
            x_right: 1.0,
            kappa_left: 100.0,
            kappa_right: 1.0,
            t_left: 100.0,
            t_right: 0.0,
        };
        let ti = bar.interface_temperature();
        let flux_left: Real = 100.0 * (100.0 - ti) / 0.3;
        let flux_right: Real = ti / 0.7;
        assert!((flux_left - flux_right).abs() < 1e-10);
        assert_eq!(bar.temperature(0.0), 100.0);
        assert!((bar.temperature(0.3) - ti).abs() < 1e-12);
        assert!(bar.temperature(1.0).abs() < 1e-12);
    }
}
