//! The rows of a static scene's conduction operator computed at every use
//! (`conduction.operator = "computed"`), a group of particles at a time.
//!
//! Each row is the stored operator's row: the neighbours within the support in
//! ascending column, each C_ij computed as the stored operator computes it
//! ([`super::operator::pair_coefficient`]), so the same bits. Walking particle by
//! particle, each row gathered from the cell list and then sorted, tested 6.5 candidates
//! a pair in 3D (the 27-cell stencil against the support's sphere) one branch at a time
//! and spent a fifth of its time sorting. Here a cell's particles are walked in groups
//! of up to [`GROUP`] (consecutive in the cell, so close together): the cell's stencil
//! is gathered and sorted once for all of them ([`CellList::stencil_candidates`]), each
//! group keeps, still in ascending order, the candidates that can lie within the support
//! of its bounding box, and each member's row filters those in batches without a branch
//! and weighs each batch at once ([`Kernel::derivatives_over_r_of_squared`]).

use rayon::prelude::*;
use sph_core::{Particles, Real, Vector};
use sph_neighbours::CellList;

use super::{Conduction, Side, regularised};
use crate::geometry::BATCH;
use crate::kernel::Kernel;

/// The most particles of one cell walked together: their bounding box stays small
/// beside the support, and the cell's sorted stencil serves all of them.
const GROUP: usize = 32;

/// What a computed row is computed from: n and ρ of every particle (ghosts mirror their
/// images), and the groups the cell list's particles are walked in.
pub(super) struct ComputedRows {
    pub number_density: Vec<Real>,
    pub mass_density: Vec<Real>,
    /// Group g is the cell list's particles `start[g]..start[g + 1]` (in its cell order),
    /// all in cell `cell[g]`.
    pub start: Vec<usize>,
    cell: Vec<u32>,
    /// Where each particle lies in the cell list's order.
    pub position: Vec<u32>,
    /// The material rows this process sums (all, unless a rank kept its own).
    pub kept: Option<Vec<bool>>,
    /// The material rows with a column on a fixed-temperature face, found by the first
    /// face-heat record (the scene never moves, so they never change): later records
    /// compute only these rows, a few hundredths of a plate's.
    pub face_rows: std::sync::OnceLock<Vec<bool>>,
}

/// What one walker (a parallel task) reuses from group to group.
#[derive(Default)]
pub(super) struct Walk<const D: usize> {
    /// The sorted stencil of cell `stencil_cell`.
    stencil_cell: Option<u32>,
    stencil: Vec<u32>,
    /// The group's candidates, ascending index, with their positions.
    candidates: Vec<(u32, Vector<D>)>,
    /// The row being handed out: (column, C_ij), ascending column.
    row: Vec<(u32, Real)>,
}

/// How a computed coefficient is formed: the scene's kernel, conduction model and
/// particles, and the computed rows' own densities.
pub(super) struct Pairing<'a, const D: usize> {
    pub cells: &'a CellList<D>,
    pub kernel: &'a Kernel<D>,
    pub conduction: Conduction,
    pub particles: &'a Particles<D>,
    pub rows: &'a ComputedRows,
}

impl ComputedRows {
    pub fn new<const D: usize>(cells: &CellList<D>, number_density: Vec<Real>, mass_density: Vec<Real>) -> Self {
        // Each group takes GROUP particles of its cell, the last one the rest.
        let (mut start, mut cell, mut next) = (vec![0], Vec::new(), 0);
        for c in 0..cells.cell_count() {
            let end = next + cells.particles_of(c).len();
            while next < end {
                next = (next + GROUP).min(end);
                start.push(next);
                cell.push(c as u32);
            }
        }
        let mut position = vec![0u32; cells.sorted().len()];
        for (k, &i) in cells.sorted().iter().enumerate() {
            position[i as usize] = k as u32;
        }
        ComputedRows { number_density, mass_density, start, cell, position, kept: None, face_rows: Default::default() }
    }

    /// How many groups there are.
    pub fn groups(&self) -> usize {
        self.cell.len()
    }

    /// Whether this process sums material row `i` (`material_count` rows in all).
    pub fn keeps(&self, i: usize, material_count: usize) -> bool {
        i < material_count && self.kept.as_ref().is_none_or(|kept| kept[i])
    }
}

impl<const D: usize> Pairing<'_, D> {
    fn side(&self, k: usize) -> Side {
        Side {
            conductivity: self.particles.thermal_conductivity[k],
            number_density: self.rows.number_density[k],
            mass: self.particles.mass[k],
            density: self.rows.mass_density[k],
        }
    }

    /// Calls `each(k, i, row)` for every member i of the groups `groups` that `wanted`
    /// takes, k being its place in the cell list's order and `row` its (column, C_ij),
    /// ascending column, self excluded.
    pub fn walk(
        &self,
        groups: std::ops::Range<usize>,
        walk: &mut Walk<D>,
        wanted: impl Fn(usize) -> bool,
        mut each: impl FnMut(usize, usize, &[(u32, Real)]),
    ) {
        let sorted = self.cells.sorted();
        for g in groups {
            let range = self.rows.start[g]..self.rows.start[g + 1];
            let members = &sorted[range.clone()];
            if !members.iter().any(|&i| wanted(i as usize)) {
                continue;
            }
            self.gather(self.rows.cell[g], members, walk);
            for (k, &i) in range.zip(members) {
                let i = i as usize;
                if wanted(i) {
                    self.fill_row(i, walk);
                    each(k, i, &walk.row);
                }
            }
        }
    }

    /// Every group in parallel, folding the rows `wanted` takes into one `T` a group:
    /// `fold(value, i, row)` for each, from `init()`, in group order.
    pub fn fold_groups<T: Send>(
        &self,
        wanted: impl Fn(usize) -> bool + Sync + Send,
        init: impl Fn() -> T + Sync + Send,
        fold: impl Fn(&mut T, usize, &[(u32, Real)]) + Sync + Send,
    ) -> impl IndexedParallelIterator<Item = T> {
        (0..self.rows.groups()).into_par_iter().with_min_len(64).map_init(Walk::default, move |walk, g| {
            let mut value = init();
            self.walk(g..g + 1, walk, &wanted, |_, i, row| fold(&mut value, i, row));
            value
        })
    }

    /// The candidates of a group: those of its cell's stencil within the support of
    /// the members' bounding box, ascending index.
    fn gather(&self, cell: u32, members: &[u32], walk: &mut Walk<D>) {
        if walk.stencil_cell != Some(cell) {
            self.cells.stencil_candidates(cell as usize, &mut walk.stencil);
            walk.stencil_cell = Some(cell);
        }
        let positions = &self.particles.position;
        let (mut low, mut high) = (positions[members[0] as usize], positions[members[0] as usize]);
        for &i in members {
            low = low.inf(&positions[i as usize]);
            high = high.sup(&positions[i as usize]);
        }
        let periodic = self.cells.space().periodic;
        // A candidate is dropped only when its distance from the box exceeds the support
        // by far more than rounding: every member's own test would reject it.
        let reach2 = self.kernel.support_radius().powi(2) * (1.0 + 1e-6);
        walk.candidates.clear();
        for &j in &walk.stencil {
            let x = positions[j as usize];
            let mut d2 = 0.0;
            for a in (0..D).filter(|&a| !periodic[a]) {
                let d = (low[a] - x[a]).max(x[a] - high[a]).max(0.0);
                d2 += d * d;
            }
            if d2 < reach2 {
                walk.candidates.push((j, x));
            }
        }
    }

    /// Row i from the group's candidates, into `walk.row`.
    fn fill_row(&self, i: usize, walk: &mut Walk<D>) {
        let (space, kernel) = (self.cells.space(), self.kernel);
        let support2 = kernel.support_radius() * kernel.support_radius();
        let (h, regularisation) = (kernel.smoothing_length, self.conduction.regularisation);
        let (x_i, own) = (self.particles.position[i], self.side(i));
        let (mut index, mut squared, mut gradient) = ([0u32; BATCH], [0.0; BATCH], [0.0; BATCH]);
        walk.row.clear();
        for batch in walk.candidates.chunks(BATCH) {
            // Every candidate is written, the kept count advances only for those inside.
            let mut within = 0;
            for &(j, x_j) in batch {
                let r2 = space.delta(&x_i, &x_j).norm_squared();
                index[within] = j;
                squared[within] = r2;
                within += usize::from((r2 < support2) & (j as usize != i));
            }
            kernel.derivatives_over_r_of_squared(&squared[..within], &mut gradient[..within]);
            for k in 0..within {
                let j = index[k] as usize;
                let factor = || regularised(gradient[k], || squared[k].sqrt(), h, regularisation);
                walk.row.push((j as u32, self.conduction.coefficient_from(factor, &own, &self.side(j))));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::{ConductionForm, ConductivityMean, KernelChoice, ParticleKind, Space};

    /// Every computed row is the brute-force row: the particles within the support, self
    /// excluded, in ascending index, each C_ij bit for bit the pair's own
    /// [`Conduction::coefficient`], in 2D and 3D, with a periodic axis (not pruned), two
    /// conductivities and an adiabatic (κ = 0) share, for both forms.
    #[test]
    fn computed_rows_are_the_brute_force_rows() {
        rows_match::<2>([true, false, false], 900);
        rows_match::<3>([false, true, false], 1500);
    }

    fn rows_match<const D: usize>(periodic: [bool; 3], n: usize) {
        let mut rng = fastrand::Rng::with_seed(D as u64);
        let space = Space::<D> {
            min: Vector::<D>::zeros(),
            length: Vector::<D>::from_fn(|a, _| if periodic[a] { 1.0 } else { 0.0 }),
            periodic: std::array::from_fn(|a| periodic[a]),
        };
        let mut particles = Particles::<D>::default();
        for _ in 0..n {
            let x = Vector::<D>::from_fn(|_, _| rng.f64());
            let kappa = [0.0, 1.5, 40.0][rng.usize(0..3)];
            particles.push(x, Vector::<D>::zeros(), 1.0 + rng.f64(), 0.0, 1.0, kappa, 0, ParticleKind::Material);
        }
        let kernel = Kernel::<D>::new(KernelChoice::QuinticSpline, 0.04);
        let cells = CellList::build_in(&particles.position, kernel.support_radius(), space);
        let number_density: Vec<Real> = (0..n).map(|_| 100.0 + rng.f64()).collect();
        let mass_density: Vec<Real> = (0..n).map(|_| 900.0 + rng.f64()).collect();
        let rows = ComputedRows::new(&cells, number_density.clone(), mass_density.clone());
        let side = |k: usize| Side {
            conductivity: particles.thermal_conductivity[k],
            number_density: number_density[k],
            mass: particles.mass[k],
            density: mass_density[k],
        };
        for form in [ConductionForm::Nform, ConductionForm::Standard] {
            let conduction = Conduction { form, mean: ConductivityMean::Harmonic, regularisation: 0.0 };
            let pairing = Pairing { cells: &cells, kernel: &kernel, conduction, particles: &particles, rows: &rows };
            let mut walk = Walk::default();
            let mut seen = 0;
            pairing.walk(
                0..rows.groups(),
                &mut walk,
                |_| true,
                |k, i, row| {
                    assert_eq!(rows.position[i] as usize, k);
                    let expected: Vec<(u32, Real)> = (0..n)
                        .filter_map(|j| {
                            let r = space.delta(&particles.position[i], &particles.position[j]).norm();
                            (j != i && r < kernel.support_radius())
                                .then(|| (j as u32, conduction.coefficient(&kernel, r, &side(i), &side(j))))
                        })
                        .collect();
                    assert!(!expected.is_empty());
                    assert_eq!(row, expected.as_slice(), "row {i}");
                    seen += 1;
                },
            );
            assert_eq!(seen, n);
        }
    }
}
