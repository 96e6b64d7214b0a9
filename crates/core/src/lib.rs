//! Shared vocabulary of the pipeline: math type aliases, the structure-of-arrays
//! particle store, the small enums every stage agrees on (particle kind, kernel
//! choice, conduction form) and the stage profile ([`profile`]).
//!
//! Everything is generic over the spatial dimension `D` (2 or 3) through const
//! generics, so a 2D scene stores two coordinates per particle and pays nothing
//! for 3D.

pub mod exact_sum;
pub mod profile;
pub mod ranks;

pub use exact_sum::ExactSum;
pub use profile::{Stage, StageTimes};
pub use ranks::{Communicator, Plain, bytes_of, bytes_of_mut, slab_owners};

use serde::{Deserialize, Serialize};

/// Real numbers: double precision throughout (conduction sums are compared to 1e-12).
pub type Real = f64;
/// A position, velocity or gradient in `D` dimensions.
pub type Vector<const D: usize> = nalgebra::SVector<Real, D>;

/// What a particle is, which decides the terms it takes part in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ParticleKind {
    /// Material that evolves: a conducting solid or (later) a fluid.
    Material,
    /// Ghost particle of a wall: carries the boundary condition, never evolves on its own.
    Wall,
}

/// Smoothing kernel family (Monaghan 1992; Morris et al. 1997; Wendland 1995).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Hash)]
#[serde(rename_all = "snake_case")]
pub enum KernelChoice {
    /// M4 cubic spline, support 2h.
    CubicSpline,
    /// M6 quintic spline, support 3h.
    QuinticSpline,
    /// Wendland C2, support 2h.
    WendlandC2,
}

impl KernelChoice {
    pub const ALL: [KernelChoice; 3] =
        [KernelChoice::CubicSpline, KernelChoice::QuinticSpline, KernelChoice::WendlandC2];

    /// Name as written in case files.
    pub fn name(self) -> &'static str {
        match self {
            KernelChoice::CubicSpline => "cubic_spline",
            KernelChoice::QuinticSpline => "quintic_spline",
            KernelChoice::WendlandC2 => "wendland_c2",
        }
    }

    /// Support radius in units of h.
    pub fn support_factor(self) -> Real {
        match self {
            KernelChoice::CubicSpline | KernelChoice::WendlandC2 => 2.0,
            KernelChoice::QuinticSpline => 3.0,
        }
    }
}

/// Which discretisation of the conduction term to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConductionForm {
    /// Paper eq. 6: particle-number-density form, 1/(m_i n_i n_j).
    Nform,
    /// Paper eq. 7: standard form, m_j/(ρ_i ρ_j) with ρ_i = Σ_j m_j W_ij.
    Standard,
}

/// How a static scene holds its conduction operator C_ij (case key `conduction.operator`).
/// Both sum each row over the same neighbours in the same order, so they give the same bits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OperatorStorage {
    /// C_ij assembled once and kept (12 bytes a pair): the fastest step.
    #[default]
    Stored,
    /// C_ij computed from the cell list at every step (no bytes a pair): a slower step
    /// for scenes whose operator would not fit in memory.
    Computed,
}

impl OperatorStorage {
    pub fn name(self) -> &'static str {
        match self {
            OperatorStorage::Stored => "stored",
            OperatorStorage::Computed => "computed",
        }
    }
}

/// How the pair conductivity is formed from κ_i and κ_j.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConductivityMean {
    /// Paper eq. 5 (Cleary & Monaghan 1999): 4 κ_i κ_j/(κ_i + κ_j), zero when both vanish.
    Harmonic,
    /// Paper eq. 4: κ_i + κ_j (smears material interfaces; kept for comparison).
    Arithmetic,
}

/// Linear thermal expansion of a fluid's reference density, ρ_ref(T) = ρ0 (1 − β (T − T0)):
/// the EOS-driven buoyancy model (cases/README.md, "The de Vahl Davis cavity"). Setup
/// compresses the starting lattice with it and physics puts it in the equation of
/// state, so it lives here where both stages can call the one formula.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ThermalExpansion {
    /// β, 1/°C (0: none).
    pub coefficient: Real,
    /// T0, °C, where ρ_ref = ρ0.
    pub reference_temperature: Real,
}

impl ThermalExpansion {
    /// ρ_ref(T)/ρ0 = 1 − β (T − T0), dimensionless.
    #[inline]
    pub fn relative_density(&self, temperature: Real) -> Real {
        1.0 - self.coefficient * (temperature - self.reference_temperature)
    }

    /// ρ_ref(T) = ρ0 (1 − β (T − T0)), kg/m^D.
    #[inline]
    pub fn reference_density(&self, rho0: Real, temperature: Real) -> Real {
        rho0 * self.relative_density(temperature)
    }
}

/// Particle data as structure of arrays: the live state of every particle. Index `i`
/// addresses the same particle in every array. Material particles come first, wall
/// ghosts after them, so a loop over `0..material_count` touches only what evolves.
#[derive(Clone, Debug, Default)]
pub struct Particles<const D: usize> {
    /// Position in m.
    pub position: Vec<Vector<D>>,
    /// Velocity in m/s (zero in static scenes; wall ghosts keep their wall's motion out
    /// of it: the fluid model gives them a velocity of their own where a term needs one).
    pub velocity: Vec<Vector<D>>,
    /// Mass in kg (2D: kg per metre of depth).
    pub mass: Vec<Real>,
    /// Temperature in °C.
    pub temperature: Vec<Real>,
    /// Specific heat capacity in J/(kg °C).
    pub heat_capacity: Vec<Real>,
    /// Thermal conductivity in W/(m °C); 0 on adiabatic wall ghosts.
    pub thermal_conductivity: Vec<Real>,
    /// Material index into the scene's material table.
    pub material: Vec<u16>,
    /// Material or wall ghost.
    pub kind: Vec<ParticleKind>,
}

impl<const D: usize> Particles<D> {
    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Appends one particle to every array.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        position: Vector<D>,
        velocity: Vector<D>,
        mass: Real,
        temperature: Real,
        heat_capacity: Real,
        thermal_conductivity: Real,
        material: u16,
        kind: ParticleKind,
    ) {
        self.position.push(position);
        self.velocity.push(velocity);
        self.mass.push(mass);
        self.temperature.push(temperature);
        self.heat_capacity.push(heat_capacity);
        self.thermal_conductivity.push(thermal_conductivity);
        self.material.push(material);
        self.kind.push(kind);
    }

    /// Releases what pushing left spare: setup grows the arrays by doubling, up to
    /// twice the particles, and a run keeps them at their length.
    pub fn shrink_to_fit(&mut self) {
        self.position.shrink_to_fit();
        self.velocity.shrink_to_fit();
        self.mass.shrink_to_fit();
        self.temperature.shrink_to_fit();
        self.heat_capacity.shrink_to_fit();
        self.thermal_conductivity.shrink_to_fit();
        self.material.shrink_to_fit();
        self.kind.shrink_to_fit();
    }

    /// Total thermal energy Σ m_i c_i T_i over material particles, in J (2D: J/m),
    /// relative to 0 °C.
    pub fn thermal_energy(&self, material_count: usize) -> Real {
        (0..material_count).map(|i| self.mass[i] * self.heat_capacity[i] * self.temperature[i]).sum()
    }
}

/// The space particles live in: which axes are periodic, over which interval.
/// Displacements use the minimum image along periodic axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Space<const D: usize> {
    /// Lower end of each periodic interval, m.
    pub min: Vector<D>,
    /// Period along each axis, m (ignored where `periodic` is false).
    pub length: Vector<D>,
    pub periodic: [bool; D],
}

impl<const D: usize> Space<D> {
    /// Open space: no periodic axis.
    pub fn open() -> Self {
        Space { min: Vector::<D>::zeros(), length: Vector::<D>::zeros(), periodic: [false; D] }
    }

    pub fn any_periodic(&self) -> bool {
        self.periodic.iter().any(|&p| p)
    }

    /// x_i − x_j, by the minimum image along periodic axes (both points inside the period).
    #[inline]
    pub fn delta(&self, xi: &Vector<D>, xj: &Vector<D>) -> Vector<D> {
        let mut d = xi - xj;
        for a in 0..D {
            if self.periodic[a] {
                // Both points lie inside the period, so one shift suffices; the
                // comparisons keep delta(a, b) = −delta(b, a) exactly.
                let l = self.length[a];
                if d[a] > 0.5 * l {
                    d[a] -= l;
                } else if d[a] < -0.5 * l {
                    d[a] += l;
                }
            }
        }
        d
    }

    /// Maps a position back into the periodic intervals.
    #[inline]
    pub fn wrap(&self, x: &mut Vector<D>) {
        for a in 0..D {
            if self.periodic[a] {
                let l = self.length[a];
                let rel = x[a] - self.min[a];
                x[a] = self.min[a] + rel - l * (rel / l).floor();
                // Rounding can land exactly on the upper end.
                if x[a] >= self.min[a] + l {
                    x[a] = self.min[a];
                }
            }
        }
    }
}

/// Builds a `Vector<D>` from a slice of exactly `D` components.
pub fn vector_from_slice<const D: usize>(values: &[Real]) -> Option<Vector<D>> {
    (values.len() == D).then(|| Vector::<D>::from_column_slice(values))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thermal_expansion_is_linear_about_the_reference_temperature() {
        let e = ThermalExpansion { coefficient: 0.1, reference_temperature: 0.5 };
        assert_eq!(e.relative_density(0.5), 1.0);
        assert!((e.relative_density(1.0) - 0.95).abs() < 1e-15);
        assert!((e.reference_density(2.0, 0.0) - 2.1).abs() < 1e-15);
        assert_eq!(ThermalExpansion::default().relative_density(37.0), 1.0);
    }
}
