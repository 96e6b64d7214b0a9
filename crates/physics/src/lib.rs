//! Physics: every term of the model, one module each, with the equation it implements
//! cited beside it (full references in `docs/bibliography.md`).
//!
//! Operators and references:
//! - [`kernel`]: cubic spline, quintic spline and Wendland C2, normalised in 2D and 3D;
//! - [`geometry`]: per-pair (∂W/∂r)/r, computed once per step and shared by the passes;
//! - [`interpolate`]: sampling a field at a probe point; [`exact`]: exact solutions.
//!
//! Terms of a moving fluid, composed by [`fluid::FluidModel`] (how a term joins the two
//! fused pair passes: [`terms`]):
//! - [`density`]: summation (Hu & Adams 2006) and continuity number density;
//! - [`density_diffusion`]: δ-SPH density diffusion (Molteni & Colagrossi 2009), and its
//!   renormalised form (Antuono et al. 2010);
//! - [`eos`]: the linear (eq. 8), Tait (eq. 9) and temperature (eq. 10) equations of state,
//!   and the kernel-smoothed temperature eq. 10 reads;
//! - [`pressure`]: the number-density pressure force (Hu & Adams 2006), and
//!   [`renormalised_pressure`], the force from the renormalised pressure gradient
//!   (Bonet & Lok 1999) for buoyancy from the equation of state;
//! - [`viscosity`]: Morris, Fox & Zhu (1997) laminar viscosity; Monaghan's (1992)
//!   artificial viscosity with the Morris & Monaghan (1997) switch;
//! - [`body_force`]: gravity and Boussinesq buoyancy;
//! - [`shifting`]: particle shifting (Lind et al. 2012; Skillen et al. 2013) with a
//!   free-surface band that shifts only along the surface;
//! - [`walls`]: Adami, Hu & Adams (2012) wall pressure, no-slip and free-slip velocity,
//!   fixed, held and adiabatic thermal ghosts, ghost weights;
//! - [`conduction`]: the paper's NForm (eq. 6) and standard form (eq. 7) with the
//!   harmonic-mean conductivity (eq. 5), assembled once for static scenes.
//!
//! The paper: Peacock & Holmes, "Development and verification of a particle number
//! density variant of SPH to robustly incorporate energy and heat transfer" (James Cook
//! University); equation numbers in this crate are that paper's.

pub mod body_force;
pub mod conduction;
pub mod density;
pub mod density_diffusion;
pub mod eos;
pub mod exact;
pub mod fluid;
pub mod geometry;
pub mod interpolate;
pub mod kernel;
pub mod pressure;
pub mod renormalised_pressure;
pub mod shifting;
pub mod terms;
pub mod viscosity;
pub mod walls;

pub use fluid::{FluidFields, FluidModel};
pub use kernel::Kernel;

use sph_core::Real;

/// The harmonic mean 4 a b/(a + b) that pair conductivities (paper eq. 5, Cleary &
/// Monaghan 1999) and pair viscosities use; 0 when a + b = 0, never NaN.
#[inline]
pub fn harmonic_mean(a: Real, b: Real) -> Real {
    let sum = a + b;
    if sum > 0.0 { 4.0 * a * b / sum } else { 0.0 }
}
