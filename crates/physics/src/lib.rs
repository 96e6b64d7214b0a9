//! Physics: the SPH operators, each a small unit a scene switches on.
//!
//! - [`kernel`]: cubic spline, quintic spline and Wendland C2, normalised in 2D and 3D;
//! - [`density`]: number density n_i = Σ_j W_ij (ρ_i = m_i n_i) and mass density;
//! - [`conduction`]: the paper's NForm (eq. 6) and standard form (eq. 7) with the
//!   harmonic-mean conductivity of eq. 5;
//! - [`geometry`]: per-pair kernel gradient, computed once per step by the neighbour search;
//! - [`eos`]: equations of state (paper eqs. 8-9), their sound speeds and inverses;
//! - [`momentum`]: number-density momentum with Morris viscosity;
//! - [`walls`]: Adami wall pressure and no-slip velocity;
//! - [`interpolate`]: sampling a field at a probe point;
//! - [`exact`]: exact solutions the verification compares with.

pub mod conduction;
pub mod density;
pub mod eos;
pub mod exact;
pub mod geometry;
pub mod interpolate;
pub mod kernel;
pub mod momentum;
pub mod walls;

pub use kernel::Kernel;
