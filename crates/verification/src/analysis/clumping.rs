//! Clumping (the pairing instability): the fraction of fluid particles whose nearest
//! neighbour is closer than a fraction of the lattice spacing.

use sph_core::Real;

/// The fraction of `nearest` distances (m) below `fraction` × `spacing` (m).
pub fn clumped_fraction(nearest: &[Real], spacing: Real, fraction: Real) -> Real {
    let clumped = nearest.iter().filter(|&&d| d < fraction * spacing).count();
    clumped as Real / nearest.len().max(1) as Real
}

#[cfg(test)]
mod tests {
    #[test]
    fn counts_the_close_ones() {
        assert_eq!(super::clumped_fraction(&[0.1, 0.6, 0.4, 1.0], 1.0, 0.5), 0.5);
        assert_eq!(super::clumped_fraction(&[], 1.0, 0.5), 0.0);
    }
}
