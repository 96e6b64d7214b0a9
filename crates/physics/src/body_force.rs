//! The body force per unit mass: gravity g, or under the Boussinesq model
//! g (1 − β (T − T0)) (with the reduced pressure, only −g β (T − T0)). The EOS-driven
//! buoyancy model leaves gravity on the true mass and expands the EOS reference density
//! instead ([`crate::eos`]; cases/README.md, "The de Vahl Davis cavity").

use sph_core::{Real, Vector};

/// Boussinesq buoyancy: the body force g (u − β (T − T0)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Boussinesq {
    /// β, 1/°C.
    pub expansion_coefficient: Real,
    /// T0, °C.
    pub reference_temperature: Real,
    /// u = 1, or 0 with the reduced pressure p − ρ0 g·x (the uniform part dropped).
    pub uniform: Real,
}

/// Gravity, and the Boussinesq buoyancy if the scene has it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyForce<const D: usize> {
    /// g, m/s².
    pub gravity: Vector<D>,
    pub boussinesq: Option<Boussinesq>,
}

impl<const D: usize> BodyForce<D> {
    /// The body force on a particle at temperature T as a multiple of gravity:
    /// u − β (T − T0) under the Boussinesq model, else 1.
    #[inline]
    pub fn factor(&self, temperature: Real) -> Real {
        self.boussinesq.map_or(1.0, |b| b.uniform - b.expansion_coefficient * (temperature - b.reference_temperature))
    }

    /// The body acceleration at temperature T, m/s².
    #[inline]
    pub fn acceleration(&self, temperature: Real) -> Vector<D> {
        self.gravity * self.factor(temperature)
    }
}
