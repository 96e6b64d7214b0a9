//! The conduction operator on an infinite lattice: how far its effective conductivity
//! is from exact at a given kernel and h/dx, a resolution-independent error.

use sph_core::{KernelChoice, Real, Vector};
use sph_physics::Kernel;
use sph_physics::conduction::brookshaw_factor;

/// The effective-diffusivity factor of the operator on an infinite square lattice
/// (dx = 1, masses ρ dx^D as in the scenes): the discrete Laplacian of x² over its
/// exact value 2, which is −Σ_j F_ij x_ij² / n² (2D).
pub fn lattice_factor(kernel: KernelChoice, ratio: Real, regularisation: Real) -> Real {
    let k = Kernel::<2>::new(kernel, ratio);
    let reach = (k.support_radius().ceil() as i64) + 1;
    let (mut n, mut sum) = (0.0, 0.0);
    for i in -reach..=reach {
        for j in -reach..=reach {
            let r = Vector::<2>::new(i as Real, j as Real).norm();
            n += k.value(r);
            if r > 0.0 {
                sum -= brookshaw_factor(&k, r, regularisation) * (i * i) as Real;
            }
        }
    }
    // 1/(n_i n_j) from eq. 6, the mass ρ dx^D with dx = 1, and 2Σ(...)/2 for x².
    sum / (n * n)
}
