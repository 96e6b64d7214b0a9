//! Neighbours: a cell-linked list and gather-style neighbour iteration.
//!
//! Particles are binned into cubic cells at least one search radius wide and
//! sorted by cell (a counting sort, stable in particle index). A query visits
//! the 3^D surrounding cells in a fixed order, so every particle sees its
//! neighbours in the same order whatever the thread count: loops in which
//! each particle sums over its own neighbours ("gather") are deterministic
//! under rayon without any reduction tricks.
//!
//! Moving scenes keep [`VerletLists`]: lists with a skin, rebuilt only when some
//! particle has moved half of it, whose results do not depend on the skin.

pub mod verlet;

use rayon::prelude::*;
pub use sph_core::Space;
use sph_core::{Real, Vector};
pub use verlet::VerletLists;

/// Particles binned by cell.
#[derive(Clone, Debug)]
pub struct CellList<const D: usize> {
    origin: Vector<D>,
    /// Cell edge per axis, at least the search radius.
    cell_size: Vector<D>,
    dims: [usize; D],
    space: Space<D>,
    /// `cell_start[c]..cell_start[c + 1]` indexes `sorted` for cell `c`.
    cell_start: Vec<usize>,
    /// Particle indices ordered by cell, then by index.
    sorted: Vec<u32>,
    /// Positions in `sorted` order: a query reads each cell's candidates contiguously.
    sorted_positions: Vec<Vector<D>>,
    /// The cell of each particle (kept to reuse its allocation).
    cell_of: Vec<usize>,
}

impl<const D: usize> Default for CellList<D> {
    fn default() -> Self {
        CellList {
            origin: Vector::<D>::zeros(),
            cell_size: Vector::<D>::repeat(1.0),
            dims: [1; D],
            space: Space::open(),
            cell_start: vec![0, 0],
            sorted: Vec::new(),
            sorted_positions: Vec::new(),
            cell_of: Vec::new(),
        }
    }
}

impl<const D: usize> CellList<D> {
    /// Bins `positions` into cells of at least `search_radius` in open space.
    pub fn build(positions: &[Vector<D>], search_radius: Real) -> Self {
        Self::build_in(positions, search_radius, Space::open())
    }

    /// Bins `positions` in `space`. Along a periodic axis the grid spans the
    /// period exactly (which must hold at least 3 search radii, so the 3-cell
    /// stencil never visits a cell twice); elsewhere it covers the particles'
    /// bounding box. Should that box be huge compared with the radius
    /// (scattered particles), cells grow until the grid holds at most a few
    /// cells per particle: bigger cells still find every neighbour, they only
    /// cost more distance checks.
    pub fn build_in(positions: &[Vector<D>], search_radius: Real, space: Space<D>) -> Self {
        let mut list = CellList::default();
        list.rebuild_in(positions, search_radius, space);
        list
    }

    /// [`CellList::build_in`] into this list's buffers: after the first step of a run
    /// rebinning allocates nothing.
    pub fn rebuild_in(&mut self, positions: &[Vector<D>], search_radius: Real, space: Space<D>) {
        assert!(search_radius > 0.0 && search_radius.is_finite(), "search radius must be positive");
        assert!(positions.len() < u32::MAX as usize, "too many particles for u32 indices");
        let mut lo = Vector::<D>::repeat(Real::INFINITY);
        let mut hi = Vector::<D>::repeat(Real::NEG_INFINITY);
        for p in positions {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        if positions.is_empty() {
            lo = Vector::<D>::zeros();
            hi = Vector::<D>::zeros();
        }
        for a in 0..D {
            if space.periodic[a] {
                assert!(space.length[a] >= 3.0 * search_radius, "a period must hold three search radii");
                lo[a] = space.min[a];
                hi[a] = space.min[a] + space.length[a];
            }
        }
        let max_cells = (4 * positions.len()).max(1024) as Real;
        let layout = |scale: Real| -> ([usize; D], Vector<D>) {
            let dims: [usize; D] = std::array::from_fn(|a| {
                if space.periodic[a] {
                    ((space.length[a] / (search_radius * scale)).floor() as usize).max(3)
                } else {
                    (((hi[a] - lo[a]) / (search_radius * scale)).floor() as usize).saturating_add(1)
                }
            });
            let size = Vector::<D>::from_fn(|a, _| {
                if space.periodic[a] { space.length[a] / dims[a] as Real } else { search_radius * scale }
            });
            (dims, size)
        };
        let mut scale = 1.0;
        let (mut dims, mut cell_size) = layout(scale);
        while dims.iter().map(|&n| n as Real).product::<Real>() > max_cells {
            scale *= 2.0;
            (dims, cell_size) = layout(scale);
        }
        let cell_count: usize = dims.iter().product();
        (self.origin, self.cell_size, self.dims, self.space) = (lo, cell_size, dims, space);
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.clear();
        positions.par_iter().with_min_len(4096).map(|p| self.flat(&self.coords(p))).collect_into_vec(&mut cell_of);
        self.cell_start.clear();
        self.cell_start.resize(cell_count + 1, 0);
        for &c in &cell_of {
            self.cell_start[c + 1] += 1;
        }
        for c in 0..cell_count {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        // Counting sort, stable in particle index: fill each cell from its end backwards
        // over the particles in reverse.
        self.sorted.resize(positions.len(), 0);
        self.sorted_positions.resize(positions.len(), Vector::<D>::zeros());
        let mut fill: Vec<usize> = self.cell_start[1..].to_vec();
        for (i, &c) in cell_of.iter().enumerate().rev() {
            fill[c] -= 1;
            self.sorted[fill[c]] = i as u32;
            self.sorted_positions[fill[c]] = positions[i];
        }
        self.cell_of = cell_of;
    }

    fn coords(&self, p: &Vector<D>) -> [usize; D] {
        std::array::from_fn(|a| {
            // Truncation is the floor for the non-negative values kept (and NaN maps to 0).
            let c = (p[a] - self.origin[a]) / self.cell_size[a];
            (c.max(0.0) as usize).min(self.dims[a] - 1)
        })
    }

    fn flat(&self, c: &[usize; D]) -> usize {
        let mut flat = 0;
        for a in (0..D).rev() {
            flat = flat * self.dims[a] + c[a];
        }
        flat
    }

    /// Smallest cell edge, m (at least the search radius).
    pub fn cell_size(&self) -> Real {
        self.cell_size.min()
    }

    pub fn space(&self) -> &Space<D> {
        &self.space
    }

    /// Calls `f(j, r_ij, |r_ij|)` for every particle `j` (including `i` itself when
    /// `point` is particle i's position) with `|r_ij| < radius`, where r_ij = point − x_j
    /// (minimum image on periodic axes) and x_j the position the list was built with.
    /// `radius` must not exceed the search radius the list was built with.
    #[inline]
    pub fn for_each_near(&self, point: &Vector<D>, radius: Real, mut f: impl FnMut(usize, Vector<D>, Real)) {
        debug_assert!(radius <= self.cell_size() * (1.0 + 1e-12));
        let radius2 = radius * radius;
        self.for_each_stencil_run(self.coords(point), |range| {
            for (&j, x_j) in self.sorted[range.clone()].iter().zip(&self.sorted_positions[range]) {
                let r = self.space.delta(point, x_j);
                let d2 = r.norm_squared();
                if d2 < radius2 {
                    f(j as usize, r, d2.sqrt());
                }
            }
        });
    }

    /// How many cells the grid has.
    pub fn cell_count(&self) -> usize {
        self.cell_start.len() - 1
    }

    /// Every particle index, cell by cell (cells in order, ascending index within each).
    pub fn sorted(&self) -> &[u32] {
        &self.sorted
    }

    /// The particles binned in cell `c`, ascending index.
    pub fn particles_of(&self, c: usize) -> &[u32] {
        &self.sorted[self.cell_start[c]..self.cell_start[c + 1]]
    }

    /// Every particle of the 3^D cells around cell `c`, ascending index, into `out`
    /// (cleared first): the candidates [`CellList::for_each_near`] tests for any point
    /// binned in `c`. A gather that walks a cell's particles together sorts them once
    /// for all of them, where a sorted row per particle would sort its own.
    pub fn stencil_candidates(&self, c: usize, out: &mut Vec<u32>) {
        out.clear();
        let mut center = [0usize; D];
        let mut rest = c;
        for (coordinate, &n) in center.iter_mut().zip(&self.dims) {
            *coordinate = rest % n;
            rest /= n;
        }
        self.for_each_stencil_run(center, |range| out.extend_from_slice(&self.sorted[range]));
        out.sort_unstable();
    }

    /// Calls `visit` with each run of `sorted` that the 3^D stencil around the cell at
    /// `center` covers, in lexicographic order, x fastest (fixed, thread-independent).
    /// Without a period along x the three cells of a stencil row are adjacent in
    /// `sorted`, so a row is one contiguous run of candidates.
    #[inline(always)]
    fn for_each_stencil_run(&self, center: [usize; D], mut visit: impl FnMut(std::ops::Range<usize>)) {
        let rows = 3usize.pow(D as u32 - 1);
        let (nx, periodic_x) = (self.dims[0] as isize, self.space.periodic[0]);
        let mut cells = |first: usize, last: usize| visit(self.cell_start[first]..self.cell_start[last + 1]);
        'rows: for s in 0..rows {
            let mut rest = s;
            let mut c = [0usize; D];
            for a in 1..D {
                let offset = (rest % 3) as isize - 1;
                rest /= 3;
                let mut v = center[a] as isize + offset;
                let n = self.dims[a] as isize;
                if self.space.periodic[a] {
                    v = v.rem_euclid(n);
                } else if v < 0 || v >= n {
                    continue 'rows;
                }
                c[a] = v as usize;
            }
            let x = center[0] as isize;
            if periodic_x {
                for offset in -1..=1 {
                    c[0] = (x + offset).rem_euclid(nx) as usize;
                    let cell = self.flat(&c);
                    cells(cell, cell);
                }
            } else {
                c[0] = (x - 1).max(0) as usize;
                let first = self.flat(&c);
                c[0] = (x + 1).min(nx - 1) as usize;
                cells(first, self.flat(&c));
            }
        }
    }
}

/// Compressed neighbour lists: the neighbours of query `q` are its entries
/// `offsets[q]..offsets[q + 1]` (counted over all queries), self included, in a fixed
/// order. The entries are held in blocks of [`NeighbourLists::BLOCK`] consecutive
/// queries, each filled in place by one parallel task of the search: a build writes
/// every entry once and holds no second copy of the lists (a flat array gathered from
/// per-task buffers held both, half of a fluid run's list memory).
#[derive(Clone, Debug, Default)]
pub struct NeighbourLists {
    pub offsets: Vec<usize>,
    /// Block b holds the entries of queries b·BLOCK.. (b + 1)·BLOCK − 1.
    blocks: Vec<Vec<u32>>,
}

impl NeighbourLists {
    /// Queries per block (and per parallel task of a build).
    pub const BLOCK: usize = 256;

    pub fn of(&self, q: usize) -> &[u32] {
        let b = q / Self::BLOCK;
        let base = self.offsets[b * Self::BLOCK];
        &self.blocks[b][self.offsets[q] - base..self.offsets[q + 1] - base]
    }

    /// Entries over all queries.
    pub fn pair_count(&self) -> usize {
        self.offsets.last().copied().unwrap_or(0)
    }

    /// How many queries the lists are of.
    pub fn queries(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Every entry, query by query.
    pub fn entries(&self) -> impl Iterator<Item = u32> + '_ {
        self.blocks.iter().flatten().copied()
    }

    /// Sizes the blocks for the offsets already in place (entries left 0).
    fn size_blocks_from_offsets(&mut self) {
        let queries = self.queries();
        let chunks = queries.div_ceil(Self::BLOCK);
        self.blocks.resize_with(chunks, Vec::new);
        for (b, block) in self.blocks.iter_mut().enumerate() {
            let (start, end) = (b * Self::BLOCK, ((b + 1) * Self::BLOCK).min(queries));
            block.clear();
            block.resize(self.offsets[end] - self.offsets[start], 0);
        }
    }

    /// The entry with global position `k` of query `q`, to write.
    fn entry_mut(&mut self, q: usize, k: usize) -> &mut u32 {
        let b = q / Self::BLOCK;
        let base = self.offsets[b * Self::BLOCK];
        &mut self.blocks[b][k - base]
    }
}

/// Equal when every query has the same neighbours, in the same order.
impl PartialEq for NeighbourLists {
    fn eq(&self, other: &Self) -> bool {
        self.offsets == other.offsets && (0..self.queries()).all(|q| self.of(q) == other.of(q))
    }
}

/// Neighbour lists of particles `0..query_count` among all `positions`, within `radius`.
/// Built in parallel; the result does not depend on the thread count.
pub fn neighbour_lists<const D: usize>(positions: &[Vector<D>], query_count: usize, radius: Real) -> NeighbourLists {
    neighbour_lists_in(positions, query_count, radius, Space::open())
}

/// [`neighbour_lists`] in a space with periodic axes.
pub fn neighbour_lists_in<const D: usize>(
    positions: &[Vector<D>],
    query_count: usize,
    radius: Real,
    space: Space<D>,
) -> NeighbourLists {
    CellList::build_in(positions, radius, space).lists(positions, 0..query_count, radius)
}

impl<const D: usize> CellList<D> {
    /// Neighbour lists (self included) of the particles in `queries`, each in the
    /// list's fixed visiting order (stencil cell by cell, by index within a cell),
    /// which does not depend on the thread count.
    pub fn lists(&self, positions: &[Vector<D>], queries: std::ops::Range<usize>, radius: Real) -> NeighbourLists {
        let mut lists = NeighbourLists::default();
        lists.build(self, positions, queries, radius);
        lists
    }
}

/// Which queries a build keeps and which particles their lists hold.
#[derive(Clone, Copy, Debug)]
pub struct Only<'a> {
    /// Per query (from the first of the range), whether it gets a list; `None`: all.
    pub queries: Option<&'a [bool]>,
    /// Only particles with an index below this one enter the lists.
    pub below: usize,
}

impl Default for Only<'_> {
    fn default() -> Self {
        Only { queries: None, below: usize::MAX }
    }
}

impl Only<'_> {
    fn keeps(&self, q: usize) -> bool {
        self.queries.is_none_or(|k| k[q])
    }
}

/// Building: in parallel blocks of queries, into the lists' own buffers, so a time loop
/// that rebuilds its lists allocates nothing once they have grown to size.
impl NeighbourLists {
    /// Fills the lists with the neighbours within `radius` of each point `points[q]`,
    /// q in `queries` (particle positions, or any points), among the particles of
    /// `cells`, in the cell list's visiting order. The result does not depend on the
    /// thread count.
    pub fn build<const D: usize>(
        &mut self,
        cells: &CellList<D>,
        points: &[Vector<D>],
        queries: std::ops::Range<usize>,
        radius: Real,
    ) {
        search(cells, points, queries, radius, false, Only::default(), self);
    }

    /// [`NeighbourLists::build`] with each list in ascending particle index: the order,
    /// and so every sum over the list, then depends only on which pairs are near, not on
    /// the cells or on when the list was built.
    pub fn build_sorted<const D: usize>(
        &mut self,
        cells: &CellList<D>,
        points: &[Vector<D>],
        queries: std::ops::Range<usize>,
        radius: Real,
    ) {
        self.build_sorted_only(cells, points, queries, radius, Only::default());
    }

    /// [`NeighbourLists::build_sorted`] for the queries `only` keeps (the others get
    /// empty lists), holding the particles below `only.below` alone: a rank's share of
    /// the lists of a scene split over ranks.
    pub fn build_sorted_only<const D: usize>(
        &mut self,
        cells: &CellList<D>,
        points: &[Vector<D>],
        queries: std::ops::Range<usize>,
        radius: Real,
        only: Only<'_>,
    ) {
        search(cells, points, queries, radius, true, only, self);
    }
}

/// Pushes onto a block, growing it by a sixteenth when full rather than doubling it:
/// the blocks are the lists, kept from build to build, and the spare half of a doubled
/// block is memory held for nothing (measured: `check` of the 3D cube at 50³, 832 MB
/// with doubling, 800 MB with this; the fluids' peaks within noise either way).
#[inline]
fn push_growing_gently(block: &mut Vec<u32>, j: u32) {
    if block.len() == block.capacity() {
        block.reserve_exact((block.len() / 16).max(256));
    }
    block.push(j);
}

/// The search itself: each block of queries fills its own block of `lists` and the
/// counts of its queries (in the offsets' places), in parallel; the offsets are then
/// summed in query order.
fn search<const D: usize>(
    cells: &CellList<D>,
    points: &[Vector<D>],
    queries: std::ops::Range<usize>,
    radius: Real,
    sort: bool,
    only: Only<'_>,
    lists: &mut NeighbourLists,
) {
    const BLOCK: usize = NeighbourLists::BLOCK;
    let n = queries.len();
    lists.blocks.resize_with(n.div_ceil(BLOCK), Vec::new);
    lists.offsets.clear();
    lists.offsets.resize(n + 1, 0);
    lists.blocks.par_iter_mut().zip(lists.offsets[1..].par_chunks_mut(BLOCK)).enumerate().for_each(
        |(k, (block, counts))| {
            let start = queries.start + k * BLOCK;
            let end = (start + BLOCK).min(queries.end);
            block.clear();
            for ((q, point), count) in (start..end).zip(&points[start..end]).zip(counts) {
                let before = block.len();
                if only.keeps(q - queries.start) {
                    cells.for_each_near(point, radius, |j, _, _| {
                        if j < only.below {
                            push_growing_gently(block, j as u32)
                        }
                    });
                }
                if sort {
                    block[before..].sort_unstable();
                }
                *count = block.len() - before;
            }
        },
    );
    for q in 0..n {
        lists.offsets[q + 1] += lists.offsets[q];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sorted(list: &[u32]) -> Vec<u32> {
        let mut v = list.to_vec();
        v.sort_unstable();
        v
    }

    fn brute_force<const D: usize>(positions: &[Vector<D>], i: usize, radius: Real) -> Vec<u32> {
        (0..positions.len()).filter(|&j| (positions[i] - positions[j]).norm() < radius).map(|j| j as u32).collect()
    }

    fn random_cloud<const D: usize>(n: usize, seed: u64, extent: Real) -> Vec<Vector<D>> {
        let mut rng = fastrand::Rng::with_seed(seed);
        (0..n).map(|_| Vector::<D>::from_fn(|_, _| (rng.f64() - 0.3) * extent)).collect()
    }

    fn check_against_brute_force<const D: usize>(seed: u64) {
        let positions = random_cloud::<D>(700, seed, 1.0);
        for radius in [0.05, 0.13, 0.4] {
            let lists = neighbour_lists(&positions, positions.len(), radius);
            for i in 0..positions.len() {
                assert_eq!(sorted(lists.of(i)), brute_force(&positions, i, radius), "particle {i}, radius {radius}");
            }
        }
    }

    #[test]
    fn matches_brute_force_2d() {
        for seed in 0..4 {
            check_against_brute_force::<2>(seed);
        }
    }

    #[test]
    fn matches_brute_force_3d() {
        for seed in 0..4 {
            check_against_brute_force::<3>(seed);
        }
    }

    #[test]
    fn scattered_particles_grow_cells_and_stay_correct() {
        let mut positions = random_cloud::<2>(200, 9, 1.0);
        positions.push(Vector::<2>::new(1.0e6, -1.0e6));
        let list = CellList::build(&positions, 0.05);
        assert!(list.cell_size() >= 0.05);
        let lists = neighbour_lists(&positions, positions.len(), 0.05);
        for i in 0..positions.len() {
            assert_eq!(sorted(lists.of(i)), brute_force(&positions, i, 0.05));
        }
    }

    /// Brute force with the minimum image.
    fn brute_force_periodic<const D: usize>(
        positions: &[Vector<D>],
        i: usize,
        radius: Real,
        space: &Space<D>,
    ) -> Vec<u32> {
        (0..positions.len())
            .filter(|&j| space.delta(&positions[i], &positions[j]).norm() < radius)
            .map(|j| j as u32)
            .collect()
    }

    #[test]
    fn periodic_axes_match_brute_force_with_minimum_image() {
        let mut rng = fastrand::Rng::with_seed(21);
        let space = Space::<3> {
            min: Vector::<3>::new(-0.2, 0.0, 0.1),
            length: Vector::<3>::new(1.0, 0.7, 0.0),
            periodic: [true, true, false],
        };
        let positions: Vec<Vector<3>> =
            (0..800).map(|_| Vector::<3>::new(-0.2 + rng.f64(), 0.7 * rng.f64(), 0.1 + 0.5 * rng.f64())).collect();
        for radius in [0.07, 0.2, 0.233] {
            let lists = neighbour_lists_in(&positions, positions.len(), radius, space);
            for i in 0..positions.len() {
                assert_eq!(sorted(lists.of(i)), brute_force_periodic(&positions, i, radius, &space), "{i} {radius}");
            }
        }
    }

    #[test]
    fn wrap_maps_into_the_period_and_delta_is_antisymmetric() {
        let space =
            Space::<2> { min: Vector::<2>::new(0.0, 0.0), length: Vector::<2>::new(1.0, 0.0), periodic: [true, false] };
        let mut x = Vector::<2>::new(1.25, 3.0);
        space.wrap(&mut x);
        assert!((x.x - 0.25).abs() < 1e-15 && x.y == 3.0);
        let mut x = Vector::<2>::new(-0.25, 3.0);
        space.wrap(&mut x);
        assert!((x.x - 0.75).abs() < 1e-15);
        let (a, b) = (Vector::<2>::new(0.05, 0.1), Vector::<2>::new(0.93, 0.4));
        let d = space.delta(&a, &b);
        assert!((d.x - 0.12).abs() < 1e-12 && (d.y + 0.3).abs() < 1e-12);
        assert_eq!(d, -space.delta(&b, &a));
    }

    #[test]
    fn sorted_lists_are_the_brute_force_lists_in_index_order() {
        let positions = random_cloud::<2>(900, 5, 1.0);
        let points = random_cloud::<2>(50, 6, 1.0);
        let cells = CellList::build(&positions, 0.11);
        let mut lists = NeighbourLists::default();
        lists.build_sorted(&cells, &positions, 0..positions.len(), 0.11);
        for i in 0..positions.len() {
            assert_eq!(lists.of(i), brute_force(&positions, i, 0.11).as_slice());
        }
        // Arbitrary query points, into the same (reused) buffers.
        lists.build_sorted(&cells, &points, 0..points.len(), 0.11);
        for (q, point) in points.iter().enumerate() {
            let expected: Vec<u32> =
                (0..positions.len()).filter(|&j| (point - positions[j]).norm() < 0.11).map(|j| j as u32).collect();
            assert_eq!(lists.of(q), expected.as_slice());
        }
    }

    /// A cell's stencil candidates: ascending, each once, and holding every neighbour
    /// of every particle binned in the cell, periodic axes included.
    #[test]
    fn stencil_candidates_hold_every_neighbour_of_the_cell_in_ascending_order() {
        let mut rng = fastrand::Rng::with_seed(8);
        let space = Space::<3> {
            min: Vector::<3>::zeros(),
            length: Vector::<3>::new(1.0, 0.0, 0.8),
            periodic: [true, false, true],
        };
        let positions: Vec<Vector<3>> =
            (0..1500).map(|_| Vector::<3>::new(rng.f64(), 0.6 * rng.f64(), 0.8 * rng.f64())).collect();
        let radius = 0.15;
        let cells = CellList::build_in(&positions, radius, space);
        let mut candidates = Vec::new();
        let mut binned = 0;
        for c in 0..cells.cell_count() {
            cells.stencil_candidates(c, &mut candidates);
            assert!(candidates.windows(2).all(|w| w[0] < w[1]), "cell {c}: not strictly ascending");
            for &i in cells.particles_of(c) {
                binned += 1;
                for j in brute_force_periodic(&positions, i as usize, radius, &space) {
                    assert!(candidates.binary_search(&j).is_ok(), "cell {c}: neighbour {j} of {i} missing");
                }
            }
        }
        assert_eq!(binned, positions.len());
        assert_eq!(cells.sorted().len(), positions.len());
    }

    #[test]
    fn lists_do_not_depend_on_thread_count() {
        let positions = random_cloud::<3>(2000, 3, 1.0);
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| neighbour_lists(&positions, positions.len(), 0.1))
        };
        assert_eq!(run(1), run(2));
    }
}
