//! Thermal conditions of wall ghosts, one variant per condition; the rule each applies
//! lives here alone, for static and moving scenes and for setup's initial ghosts.
//!
//! - [`GhostThermal::Fixed`]: T_g = 2 T_wall − T_interior, which puts the wall value on
//!   the face to second order (mirrored ghosts, Cleary & Monaghan 1999);
//! - [`GhostThermal::Held`]: T_g = T_wall, first order, kept for comparison;
//! - [`GhostThermal::Adiabatic`]: κ_g = 0, so the harmonic mean (paper eq. 5) cuts every
//!   flux through the wall; the ghost still takes a temperature for the EOS;
//! - [`GhostThermal::Mirrored`]: adiabatic by symmetry, T_g = T_interior with κ_g = κ.
//!
//! The interior temperature a ghost reads: in a static scene its mirror-image particle;
//! in a moving fluid the linear fit of the fluid temperature at its mirror point
//! (Fixed, Mirrored: the point lies within h of the wall, where a Shepard mean is biased
//! inwards by ∇T h, which overstated the cavity's Nu by 32 % at 40 x 40), or for a κ = 0
//! ghost the Shepard mean of its fluid neighbours.

use sph_core::Real;

/// Thermal boundary carried by a wall ghost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GhostThermal {
    /// T_g = 2 T_wall − T_interior each step (second order; mirrored ghosts).
    Fixed { wall_temperature: Real },
    /// T_g = T_wall throughout (`walls.ghost_temperature = "held"`): first order, for comparison.
    Held { wall_temperature: Real },
    /// κ_g = 0, so the harmonic mean (eq. 5) cuts the flux.
    Adiabatic,
    /// Adiabatic by symmetry: T_g = T_interior, κ_g = κ (`walls.adiabatic_ghosts = "mirrored"`).
    Mirrored,
}

/// Which interior temperature a ghost of a moving fluid reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interior {
    /// The linear fit of the fluid at the ghost's mirror point.
    MirrorPoint,
    /// The Shepard mean of the ghost's fluid neighbours.
    NeighbourMean,
    /// None: the ghost holds its wall's temperature.
    Nothing,
}

impl GhostThermal {
    /// The ghost's temperature, °C, from the interior temperature it reads (`None`
    /// where no particle is there to read) and its own previous temperature.
    #[inline]
    pub fn temperature(&self, interior: Option<Real>, own: Real) -> Real {
        match *self {
            GhostThermal::Fixed { wall_temperature } => {
                interior.map_or(wall_temperature, |t| 2.0 * wall_temperature - t)
            }
            GhostThermal::Held { wall_temperature } => wall_temperature,
            GhostThermal::Adiabatic | GhostThermal::Mirrored => interior.unwrap_or(own),
        }
    }

    /// What a moving fluid's ghost reads for [`GhostThermal::temperature`].
    pub fn interior(&self) -> Interior {
        match self {
            GhostThermal::Fixed { .. } | GhostThermal::Mirrored => Interior::MirrorPoint,
            GhostThermal::Adiabatic => Interior::NeighbourMean,
            GhostThermal::Held { .. } => Interior::Nothing,
        }
    }

    /// The ghost's conductivity given its material's, W/(m °C): zero on κ = 0 ghosts.
    pub fn conductivity(&self, material: Real) -> Real {
        match self {
            GhostThermal::Adiabatic => 0.0,
            _ => material,
        }
    }

    /// The temperature the wall is held at, °C, if it is held at one.
    pub fn wall_temperature(&self) -> Option<Real> {
        match *self {
            GhostThermal::Fixed { wall_temperature } | GhostThermal::Held { wall_temperature } => {
                Some(wall_temperature)
            }
            GhostThermal::Adiabatic | GhostThermal::Mirrored => None,
        }
    }

    /// Whether the ghost mirrors its interior across the face (the Gershgorin bound
    /// of a static scene counts such a ghost of i on i's diagonal).
    pub fn mirrors_image(&self) -> bool {
        matches!(self, GhostThermal::Fixed { .. })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_condition_applies_its_rule() {
        let fixed = GhostThermal::Fixed { wall_temperature: 100.0 };
        assert_eq!(fixed.temperature(Some(80.0), 0.0), 120.0);
        assert_eq!(fixed.temperature(None, 0.0), 100.0);
        let held = GhostThermal::Held { wall_temperature: 100.0 };
        assert_eq!(held.temperature(Some(80.0), 7.0), 100.0);
        for adiabatic in [GhostThermal::Adiabatic, GhostThermal::Mirrored] {
            assert_eq!(adiabatic.temperature(Some(80.0), 7.0), 80.0);
            assert_eq!(adiabatic.temperature(None, 7.0), 7.0);
            assert_eq!(adiabatic.wall_temperature(), None);
        }
        assert_eq!(GhostThermal::Adiabatic.conductivity(52.0), 0.0);
        assert_eq!(GhostThermal::Mirrored.conductivity(52.0), 52.0);
        assert_eq!(fixed.interior(), Interior::MirrorPoint);
        assert_eq!(GhostThermal::Adiabatic.interior(), Interior::NeighbourMean);
        assert_eq!(held.interior(), Interior::Nothing);
    }
}
