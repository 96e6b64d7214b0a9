//! Viscosity, one module per model:
//! - [`morris`]: the laminar viscosity of Morris, Fox & Zhu (1997) in the number-density
//!   form, with its viscous heating;
//! - [`monaghan`]: Monaghan's (1992) artificial viscosity, constant or under the switch
//!   of Morris & Monaghan (1997).

pub mod monaghan;
pub mod morris;

pub use monaghan::{ArtificialViscosity, ViscositySwitch};
pub use morris::MorrisViscosity;
