//! Velocity conditions of wall ghosts for the viscous term, one variant per condition:
//!
//! - [`GhostVelocity::NoSlip`]: v_g = 2 v_wall − ṽ, ṽ the fluid velocity at the ghost's
//!   mirror point by a linear fit, which puts the no-slip condition on the face itself
//!   and each ghost layer at its own depth (Adami, Hu & Adams 2012 use the Shepard mean
//!   about the ghost, which puts every layer at about one mean fluid depth);
//! - [`GhostVelocity::FreeSlip`]: the ghost takes no part in the viscous term.
//!
//! Either way the pressure and continuity terms see the wall move with `wall_velocity`.

use sph_core::Vector;

/// Velocity condition carried by a wall ghost (fluid scenes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GhostVelocity<const D: usize> {
    /// v_g = 2 v_wall − ṽ_fluid in the viscous term; `wall_velocity` in m/s.
    NoSlip { wall_velocity: Vector<D> },
    /// No viscous interaction with this ghost.
    FreeSlip,
}

impl<const D: usize> GhostVelocity<D> {
    /// The velocity of the ghost's wall, m/s.
    #[inline]
    pub fn wall_velocity(&self) -> Vector<D> {
        match self {
            GhostVelocity::NoSlip { wall_velocity } => *wall_velocity,
            GhostVelocity::FreeSlip => Vector::<D>::zeros(),
        }
    }

    /// The velocity the viscous term sees on the ghost, m/s, from the fluid velocity at
    /// its mirror point (`None` where no fluid is near it).
    #[inline]
    pub fn ghost_velocity(&self, mirror: Option<Vector<D>>) -> Vector<D> {
        match self {
            GhostVelocity::NoSlip { wall_velocity } => mirror.map_or(*wall_velocity, |v| wall_velocity * 2.0 - v),
            GhostVelocity::FreeSlip => Vector::<D>::zeros(),
        }
    }

    /// Whether the ghost enters the viscous term.
    pub fn viscous(&self) -> bool {
        matches!(self, GhostVelocity::NoSlip { .. })
    }
}
