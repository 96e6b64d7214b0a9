//! Verlet lists of a moving scene: neighbour lists with a skin, rebuilt only once some
//! particle has moved half the skin.
//!
//! Three sets of lists serve one evaluation of a fluid:
//! - [`VerletLists::moving`]: the neighbours (moving and fixed) of every moving particle;
//! - [`VerletLists::fixed`]: the moving neighbours of every fixed particle (a wall
//!   ghost), the transpose of the moving lists' moving → fixed pairs;
//! - [`VerletLists::points`]: the particles near each of a set of fixed query points
//!   (the mirror points where wall ghosts read the fluid).
//!
//! Every list holds the pairs within (1 + skin) × support at the positions of its last
//! build, in ascending index. Loops skip the pairs beyond the support with the search's
//! own test (|r|² < support²), so every sum sees exactly the pairs and the order a
//! fresh list would give: results do not depend on the skin or on when the lists were
//! built (a resumed run rebuilds at once and still matches bit for bit).

use rayon::prelude::*;
use sph_core::{Real, Space, Vector};

use crate::{CellList, NeighbourLists, Only};

/// Lists with a skin over one particle set: moving particles first, fixed ones after.
#[derive(Clone, Debug, Default)]
pub struct VerletLists<const D: usize> {
    cells: CellList<D>,
    /// Whether the lists below are valid for `reference`.
    built: bool,
    /// Moving positions at the last build, m.
    reference: Vec<Vector<D>>,
    /// Neighbours (moving and fixed) of every moving particle.
    pub moving: NeighbourLists,
    /// Moving neighbours of every fixed particle.
    pub fixed: NeighbourLists,
    /// Particles near each query point of the last [`VerletLists::update`].
    pub points: NeighbourLists,
}

/// The skin a scene can afford, m: `fraction` of the support, shrunk where a periodic
/// axis is short. A period must hold three search radii (the cell stencil) and the case
/// check guarantees three supports, so the skin gives way where a period is that short.
pub fn skin_in<const D: usize>(support: Real, fraction: Real, space: &Space<D>) -> Real {
    (0..D)
        .filter(|&a| space.periodic[a])
        .fold(fraction * support, |skin, a| skin.min(space.length[a] / 3.0 * (1.0 - 1e-12) - support))
        .max(0.0)
}

impl<const D: usize> VerletLists<D> {
    /// Brings the lists up to date for `positions` (`moving` moving particles first),
    /// rebuilding them when some moving particle has moved half the `skin` since the
    /// last build; `points` are fixed query points (they must not change between calls).
    /// Returns whether the lists were rebuilt.
    pub fn update(
        &mut self,
        positions: &[Vector<D>],
        moving: usize,
        points: &[Vector<D>],
        support: Real,
        skin: Real,
        space: Space<D>,
    ) -> bool {
        let stale = self.stale(&positions[..moving], skin, &space);
        if stale {
            self.rebuild(positions, moving, points, support + skin, space, None);
        }
        stale
    }

    /// Whether some of the `moving` positions has moved half the `skin` since the last
    /// build (or there was none).
    pub fn stale(&self, moving: &[Vector<D>], skin: Real, space: &Space<D>) -> bool {
        !self.built || 2.0 * max_displacement(moving, &self.reference, space) > skin
    }

    /// Forgets the lists: the next [`VerletLists::update`] rebuilds them.
    pub fn invalidate(&mut self) {
        self.built = false;
    }

    /// Rebuilds every list within `radius`, or with `share` only those of one rank:
    /// the lists of its moving particles, its fixed ones (searched directly, for the
    /// transpose of a rank's lists misses the other ranks' particles) and the query
    /// points it reads. Each kept list is the one a full build gives.
    pub fn rebuild(
        &mut self,
        positions: &[Vector<D>],
        moving: usize,
        points: &[Vector<D>],
        radius: Real,
        space: Space<D>,
        share: Option<Share<'_>>,
    ) {
        self.cells.rebuild_in(positions, radius, space);
        let cells = &self.cells;
        match share {
            None => {
                self.moving.build_sorted(cells, positions, 0..moving, radius);
                transpose_into(&self.moving, moving, positions.len() - moving, &mut self.fixed);
                self.points.build_sorted(cells, points, 0..points.len(), radius);
            }
            Some(share) => {
                let all = usize::MAX;
                fn only(queries: &[bool], below: usize) -> Only<'_> {
                    Only { queries: Some(queries), below }
                }
                let (n, lists) = (positions.len(), &mut self.moving);
                lists.build_sorted_only(cells, positions, 0..moving, radius, only(share.moving, all));
                let lists = &mut self.fixed;
                lists.build_sorted_only(cells, positions, moving..n, radius, only(share.fixed, moving));
                let lists = &mut self.points;
                lists.build_sorted_only(cells, points, 0..points.len(), radius, only(share.points, all));
            }
        }
        self.reference.clear();
        self.reference.extend_from_slice(&positions[..moving]);
        self.built = true;
    }
}

/// The lists one rank builds: per moving particle, per fixed particle and per query
/// point, whether it is this rank's.
#[derive(Clone, Copy, Debug)]
pub struct Share<'a> {
    pub moving: &'a [bool],
    pub fixed: &'a [bool],
    pub points: &'a [bool],
}

/// The largest distance any particle has moved from `reference`, m (∞ when the
/// reference does not match).
fn max_displacement<const D: usize>(positions: &[Vector<D>], reference: &[Vector<D>], space: &Space<D>) -> Real {
    if reference.len() != positions.len() {
        return Real::INFINITY;
    }
    let largest2 = (0..reference.len())
        .into_par_iter()
        .with_min_len(4096)
        .map(|i| space.delta(&positions[i], &reference[i]).norm_squared())
        .reduce(|| 0.0, Real::max);
    largest2.sqrt()
}

/// The moving neighbours of every fixed particle, by transposing the moving lists'
/// moving → fixed pairs (the pair relation is symmetric), into `out`. Built in
/// moving-index order, so each list is sorted and independent of the thread count.
fn transpose_into(lists: &NeighbourLists, first_fixed: usize, fixed: usize, out: &mut NeighbourLists) {
    let counts = &mut out.offsets;
    counts.clear();
    counts.resize(fixed + 1, 0);
    for j in lists.entries() {
        if j as usize >= first_fixed {
            counts[j as usize - first_fixed + 1] += 1;
        }
    }
    for g in 0..fixed {
        counts[g + 1] += counts[g];
    }
    out.size_blocks_from_offsets();
    // Fill each list from its end, over the moving particles in reverse: ascending order.
    let mut fill = out.offsets[1..].to_vec();
    for i in (0..first_fixed).rev() {
        for &j in lists.of(i).iter().rev() {
            if j as usize >= first_fixed {
                let g = j as usize - first_fixed;
                fill[g] -= 1;
                *out.entry_mut(g, fill[g]) = i as u32;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(n: usize, seed: u64) -> Vec<Vector<2>> {
        let mut rng = fastrand::Rng::with_seed(seed);
        (0..n).map(|_| Vector::<2>::new(rng.f64(), rng.f64())).collect()
    }

    /// The transposed lists hold exactly the moving particles near each fixed one, in
    /// ascending order; a small move keeps the lists, a large one rebuilds them.
    #[test]
    fn fixed_lists_transpose_the_moving_ones_and_the_skin_defers_rebuilds() {
        let mut positions = cloud(600, 4);
        let moving = 450;
        let (support, skin) = (0.08, 0.02);
        let points = cloud(20, 5);
        let mut lists = VerletLists::<2>::default();
        assert!(lists.update(&positions, moving, &points, support, skin, Space::open()));
        let radius = support + skin;
        for g in 0..positions.len() - moving {
            let expected: Vec<u32> = (0..moving)
                .filter(|&i| (positions[i] - positions[moving + g]).norm() < radius)
                .map(|i| i as u32)
                .collect();
            assert_eq!(lists.fixed.of(g), expected.as_slice(), "fixed particle {g}");
        }
        for (q, point) in points.iter().enumerate() {
            let expected: Vec<u32> =
                (0..positions.len()).filter(|&j| (positions[j] - point).norm() < radius).map(|j| j as u32).collect();
            assert_eq!(lists.points.of(q), expected.as_slice());
        }
        positions[3].x += 0.4 * skin;
        assert!(!lists.update(&positions, moving, &points, support, skin, Space::open()));
        positions[3].x += 0.2 * skin;
        assert!(lists.update(&positions, moving, &points, support, skin, Space::open()));
    }

    #[test]
    fn a_short_period_shrinks_the_skin() {
        let space =
            Space::<2> { min: Vector::<2>::zeros(), length: Vector::<2>::new(0.31, 0.0), periodic: [true, false] };
        assert_eq!(skin_in(0.1, 0.2, &Space::<2>::open()), 0.1 * 0.2);
        let skin = skin_in(0.1, 0.2, &space);
        assert!(skin > 0.0 && skin < 0.0034 && 3.0 * (0.1 + skin) <= 0.31);
    }
}
