//! The conduction operator of a scene whose particles never move, q_i = Σ_j C_ij (T_i − T_j)
//! ([`StaticConduction`]): its pair coefficients C_ij are either assembled once and kept
//! ([`ConductionOperator`], 12 bytes a pair) or computed from the cell list at every use
//! (no bytes a pair, [`super::computed`]), as the case's `conduction.operator` chooses.
//! Each row is summed over the same neighbours in the same order either way, ascending
//! column, so the two give the same bits.

use rayon::prelude::*;
use sph_core::{OperatorStorage, Particles, Real, Space, Vector};
use sph_neighbours::{CellList, NeighbourLists};

use super::computed::{ComputedRows, Pairing, Walk};
use super::{Conduction, Side};
use crate::density::{mass_density_in, number_density_in};
use crate::geometry::for_each_row_block;
use crate::kernel::Kernel;

/// Inputs to assemble the conduction operator for particles `0..query_count`.
pub struct ConductionInputs<'a, const D: usize> {
    pub positions: &'a [Vector<D>],
    pub mass: &'a [Real],
    pub thermal_conductivity: &'a [Real],
    /// n_i for every particle (ghosts included), 1/m^D.
    pub number_density: &'a [Real],
    /// ρ_i = Σ_j m_j W_ij for every particle, kg/m^D; used by the standard form.
    pub mass_density: &'a [Real],
    pub conduction: Conduction,
    /// Periodic axes (minimum-image distances).
    pub space: Space<D>,
}

impl<const D: usize> ConductionInputs<'_, D> {
    fn side(&self, i: usize) -> Side {
        Side {
            conductivity: self.thermal_conductivity[i],
            number_density: self.number_density[i],
            mass: self.mass[i],
            density: self.mass_density[i],
        }
    }
}

/// C_ij for one pair, per the chosen form (see the module docs of [`super`]).
#[inline]
pub fn pair_coefficient<const D: usize>(
    inputs: &ConductionInputs<'_, D>,
    kernel: &Kernel<D>,
    i: usize,
    j: usize,
) -> Real {
    let r = inputs.space.delta(&inputs.positions[i], &inputs.positions[j]).norm();
    inputs.conduction.coefficient(kernel, r, &inputs.side(i), &inputs.side(j))
}

/// An assembled conduction operator (CSR rows; columns may be ghosts).
#[derive(Clone, Debug)]
pub struct ConductionOperator {
    pub offsets: Vec<usize>,
    pub neighbours: Vec<u32>,
    /// C_ij in W/°C (2D: W/(m °C)), self pairs dropped.
    pub coefficient: Vec<Real>,
}

impl ConductionOperator {
    /// C_ij of every pair of `lists` (self pairs dropped), in list order. Written in
    /// place into arrays of exactly the pairs' length, blocks of rows in parallel: the
    /// operator is the largest array of a static scene (12 bytes a pair, some 380 pairs a
    /// particle in 3D with the quintic spline), and rows assembled apart and then copied,
    /// into arrays grown by doubling, held up to three times it at the peak.
    pub fn assemble<const D: usize>(
        inputs: &ConductionInputs<'_, D>,
        lists: &NeighbourLists,
        kernel: &Kernel<D>,
    ) -> Self {
        let rows = lists.queries();
        let mut offsets = Vec::with_capacity(rows + 1);
        offsets.push(0);
        for i in 0..rows {
            let own = lists.of(i).iter().filter(|&&j| j as usize == i).count();
            offsets.push(offsets[i] + lists.of(i).len() - own);
        }
        let mut neighbours = vec![0u32; offsets[rows]];
        for_each_row_block(&mut neighbours, &offsets, |range, columns, base| {
            for i in range {
                let row = &mut columns[offsets[i] - base..offsets[i + 1] - base];
                for (column, &j) in row.iter_mut().zip(lists.of(i).iter().filter(|&&j| j as usize != i)) {
                    *column = j;
                }
            }
        });
        let mut coefficient = vec![0.0; offsets[rows]];
        for_each_row_block(&mut coefficient, &offsets, |range, coefficients, base| {
            for i in range {
                let row = &mut coefficients[offsets[i] - base..offsets[i + 1] - base];
                for (c, &j) in row.iter_mut().zip(&neighbours[offsets[i]..offsets[i + 1]]) {
                    *c = pair_coefficient(inputs, kernel, i, j as usize);
                }
            }
        });
        ConductionOperator { offsets, neighbours, coefficient }
    }

    /// An operator of no rows.
    pub fn empty() -> ConductionOperator {
        ConductionOperator { offsets: vec![0], neighbours: Vec::new(), coefficient: Vec::new() }
    }

    pub fn rows(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Orders each row by column, so a static scene's repeated products read the
    /// temperature array in ascending order (cache friendly: the cell list's order measured the
    /// plate's conduction 6-19 % slower on 2 threads). One-time cost.
    fn sort_rows(&mut self) {
        for i in 0..self.rows() {
            let range = self.offsets[i]..self.offsets[i + 1];
            let mut row: Vec<(u32, Real)> = self.neighbours[range.clone()]
                .iter()
                .copied()
                .zip(self.coefficient[range.clone()].iter().copied())
                .collect();
            row.sort_unstable_by_key(|&(j, _)| j);
            for (k, (j, c)) in row.into_iter().enumerate() {
                self.neighbours[range.start + k] = j;
                self.coefficient[range.start + k] = c;
            }
        }
    }

    /// (column, C_ij) of row `row`, in the row's order.
    #[inline]
    pub fn row(&self, row: usize) -> impl Iterator<Item = (usize, Real)> + '_ {
        let range = self.offsets[row]..self.offsets[row + 1];
        self.neighbours[range.clone()].iter().map(|&j| j as usize).zip(self.coefficient[range].iter().copied())
    }

    /// (q_i, the part of q_i from columns `first_ghost..`) of row `row`, which belongs to
    /// particle `i`: the same sums as a computed row's, in the same order.
    #[inline]
    fn row_flows(&self, row: usize, i: usize, temperature: &[Real], first_ghost: usize) -> (Real, Real) {
        let ti = temperature[i];
        let range = self.offsets[row]..self.offsets[row + 1];
        let (mut total, mut wall) = (0.0, 0.0);
        for (&j, &c) in self.neighbours[range.clone()].iter().zip(&self.coefficient[range]) {
            let flow = c * (ti - temperature[j as usize]);
            total += flow;
            if j as usize >= first_ghost {
                wall += flow;
            }
        }
        (total, wall)
    }

    /// The columns `first_ghost..` (the walls) alone, the same rows in the same order:
    /// the face heat of each diagnostics record reads these, a few per cent of the pairs.
    fn ghost_columns(&self, first_ghost: usize) -> ConductionOperator {
        self.filtered(0..self.rows(), |j| j >= first_ghost)
    }

    /// The rows of `particles` alone, in that order (a rank's share of a static scene).
    fn rows_of(&self, particles: &[usize]) -> ConductionOperator {
        self.filtered(particles.iter().copied(), |_| true)
    }

    fn filtered(&self, rows: impl Iterator<Item = usize>, keep: impl Fn(usize) -> bool) -> ConductionOperator {
        let mut part = ConductionOperator::empty();
        for i in rows {
            for (j, c) in self.row(i).filter(|&(j, _)| keep(j)) {
                part.neighbours.push(j as u32);
                part.coefficient.push(c);
            }
            part.offsets.push(part.neighbours.len());
        }
        part
    }
}

/// What a static scene's conduction operator is built from, for
/// [`StaticConduction::assemble`]: particles `0..material_count` are the material, the
/// rest wall ghosts, each mirroring the material particle `ghost_image[g]` (none: a
/// ghost with no image).
#[derive(Clone, Copy)]
pub struct StaticScene<'a, const D: usize> {
    pub particles: &'a Particles<D>,
    pub material_count: usize,
    pub ghost_image: &'a [Option<usize>],
    pub kernel: &'a Kernel<D>,
    pub space: Space<D>,
    pub conduction: Conduction,
    pub storage: OperatorStorage,
}

/// Where C_ij comes from (see the module docs).
enum Coefficients {
    /// The rows this process sums (every material row, or a rank's own), and the ghost
    /// columns of every material row (the face heat).
    Stored { rows: ConductionOperator, walls: ConductionOperator },
    /// What each use computes C_ij from ([`super::computed`]).
    Computed(ComputedRows),
}

/// Conduction in a scene whose particles never move: where its coefficients come from,
/// the cell list (which probes sample through and computed rows visit), and the rate
/// buffers each step refills.
pub struct StaticConduction<const D: usize> {
    coefficients: Coefficients,
    pub cells: CellList<D>,
    kernel: Kernel<D>,
    conduction: Conduction,
    /// Pairs of every material row (self pairs excluded).
    pairs: usize,
    /// q_i and its part from the walls, W (2D: W/m), of each row this process sums.
    pub heat_rate: Vec<Real>,
    pub wall_rate: Vec<Real>,
}

impl<const D: usize> StaticConduction<D> {
    /// The operator of the material particles among all the scene's particles, stored or
    /// computed as `scene.storage` says. Ghosts mirror the material, so they take the
    /// densities of their images (`ghost_image`); their own sums would be truncated at
    /// the outer edge of the wall.
    pub fn assemble(scene: &StaticScene<'_, D>) -> Self {
        let StaticScene { particles, material_count, ghost_image, kernel, space, conduction, storage } = *scene;
        let positions = &particles.position[..];
        let radius = kernel.support_radius();
        let cells = CellList::build_in(positions, radius, space);
        let (coefficients, pairs) = match storage {
            OperatorStorage::Stored => {
                let lists = cells.lists(positions, 0..material_count, radius);
                let n = with_ghost_images(number_density_in(positions, &lists, kernel, &space), ghost_image);
                let rho =
                    with_ghost_images(mass_density_in(positions, &particles.mass, &lists, kernel, &space), ghost_image);
                let inputs = ConductionInputs {
                    positions,
                    mass: &particles.mass,
                    thermal_conductivity: &particles.thermal_conductivity,
                    number_density: &n,
                    mass_density: &rho,
                    conduction,
                    space,
                };
                let mut rows = ConductionOperator::assemble(&inputs, &lists, kernel);
                drop(lists);
                rows.sort_rows();
                let pairs = rows.neighbours.len();
                (Coefficients::Stored { walls: rows.ghost_columns(material_count), rows }, pairs)
            }
            OperatorStorage::Computed => {
                // n and ρ summed over each row's neighbours in the order a list holds them
                // (`number_density_in`, `mass_density_in`), so the stored operator's bits.
                let sums: Vec<(Real, Real, usize)> = (0..material_count)
                    .into_par_iter()
                    .with_min_len(64)
                    .map(|i| {
                        let (mut number, mut mass, mut count) = (0.0, 0.0, 0);
                        cells.for_each_near(&positions[i], radius, |j, _, _| {
                            let w = kernel.value(space.delta(&positions[i], &positions[j]).norm());
                            number += w;
                            mass += particles.mass[j] * w;
                            count += usize::from(j != i);
                        });
                        (number, mass, count)
                    })
                    .collect();
                let pairs = sums.iter().map(|s| s.2).sum();
                let number_density = with_ghost_images(sums.iter().map(|s| s.0).collect(), ghost_image);
                let mass_density = with_ghost_images(sums.iter().map(|s| s.1).collect(), ghost_image);
                (Coefficients::Computed(ComputedRows::new(&cells, number_density, mass_density)), pairs)
            }
        };
        StaticConduction {
            coefficients,
            cells,
            kernel: *kernel,
            conduction,
            pairs,
            heat_rate: vec![0.0; material_count],
            wall_rate: vec![0.0; material_count],
        }
    }

    /// Neighbour pairs of every material row (self pairs excluded).
    pub fn pairs(&self) -> usize {
        self.pairs
    }

    /// How computed coefficients `rows` are formed over `particles`.
    fn pairing<'a>(&'a self, particles: &'a Particles<D>, rows: &'a ComputedRows) -> Pairing<'a, D> {
        Pairing { cells: &self.cells, kernel: &self.kernel, conduction: self.conduction, particles, rows }
    }

    /// The columns of material row `i` (before any rank kept only its own rows), in no
    /// set order: a computed row's are its cell-list neighbours, with no coefficient
    /// computed and no sort.
    pub fn for_each_column(&self, particles: &Particles<D>, i: usize, mut f: impl FnMut(usize)) {
        match &self.coefficients {
            Coefficients::Stored { rows, .. } => rows.row(i).for_each(|(j, _)| f(j)),
            Coefficients::Computed(_) => {
                self.cells.for_each_near(&particles.position[i], self.kernel.support_radius(), |j, _, _| {
                    if j != i {
                        f(j)
                    }
                })
            }
        }
    }

    /// Heat flowing into each material particle, W (2D: W/m), into `heat_rate`:
    /// q_i = Σ_j C_ij (T_i − T_j), and into `wall_rate` the part of it from columns
    /// `first_ghost..` (the walls). Gather-style: bitwise identical for any thread count.
    pub fn heat_rates(&mut self, particles: &Particles<D>, first_ghost: usize) {
        let (mut total, mut from_walls) = (std::mem::take(&mut self.heat_rate), std::mem::take(&mut self.wall_rate));
        self.heat_rates_into(particles, None, first_ghost, &mut total, &mut from_walls);
        (self.heat_rate, self.wall_rate) = (total, from_walls);
    }

    /// [`StaticConduction::heat_rates`] of the rows of `owned` alone, after
    /// [`StaticConduction::keep_rows`]: entry k is particle `owned[k]`, summed as one
    /// process sums it, so each rate is bitwise the same.
    pub fn heat_rates_of(
        &self,
        particles: &Particles<D>,
        owned: &[usize],
        first_ghost: usize,
        total: &mut [Real],
        from_walls: &mut [Real],
    ) {
        self.heat_rates_into(particles, Some(owned), first_ghost, total, from_walls);
    }

    fn heat_rates_into(
        &self,
        particles: &Particles<D>,
        owned: Option<&[usize]>,
        first_ghost: usize,
        total: &mut [Real],
        from_walls: &mut [Real],
    ) {
        let temperature = &particles.temperature;
        let particle = |row: usize| owned.map_or(row, |owned| owned[row]);
        let flows_of = |i: usize, row: &[(u32, Real)]| {
            let (ti, mut sum, mut wall) = (temperature[i], 0.0, 0.0);
            for &(j, c) in row {
                let flow = c * (ti - temperature[j as usize]);
                sum += flow;
                if j as usize >= first_ghost {
                    wall += flow;
                }
            }
            (sum, wall)
        };
        let rows = total.par_iter_mut().zip(from_walls.par_iter_mut()).enumerate();
        match &self.coefficients {
            // The stored rows' own loop: a closure per entry here costs the plate a third.
            Coefficients::Stored { rows: operator, .. } => rows.for_each(|(row, (q, w))| {
                (*q, *w) = operator.row_flows(row, particle(row), temperature, first_ghost);
            }),
            Coefficients::Computed(computed) => {
                let pairing = self.pairing(particles, computed);
                // Group by group into the cell list's order, then each row from its place.
                let mut flows = vec![(0.0, 0.0); computed.position.len()];
                for_each_row_block(&mut flows, &computed.start, |groups, piece, base| {
                    let mut walk = Walk::default();
                    let wanted = |i| computed.keeps(i, first_ghost);
                    pairing.walk(groups, &mut walk, wanted, |k, i, row| piece[k - base] = flows_of(i, row));
                });
                rows.for_each(|(row, (q, w))| (*q, *w) = flows[computed.position[particle(row)] as usize]);
            }
        }
    }

    /// Keeps only the rows of `owned` (a rank's share of the scene, [`Self::heat_rates_of`]).
    /// Computed coefficients keep what they compute from, which every row needs, and
    /// compute the rows of `owned` alone.
    pub fn keep_rows(&mut self, owned: &[usize]) {
        match &mut self.coefficients {
            Coefficients::Stored { rows, .. } => *rows = rows.rows_of(owned),
            Coefficients::Computed(computed) => {
                let mut kept = vec![false; computed.position.len()];
                owned.iter().for_each(|&i| kept[i] = true);
                computed.kept = Some(kept);
            }
        }
        self.heat_rate = Vec::new();
        self.wall_rate = Vec::new();
    }

    /// Conduction heat into the material through each fixed-temperature face (indexed as
    /// the case's face names), W (2D: W/m): the ghost columns of every material row,
    /// grouped by the face whose heat they carry. Rows in parallel, summed in row order.
    pub fn face_heat_rates(&self, particles: &Particles<D>, first_ghost: usize, heat_face: &[Option<u8>]) -> [Real; 6] {
        let temperature = &particles.temperature;
        let faces_of = |i: usize, row: &mut dyn Iterator<Item = (usize, Real)>| {
            let mut faces = [0.0; 6];
            let mut touched = false;
            for (j, c) in row {
                if j >= first_ghost
                    && let Some(face) = heat_face[j - first_ghost]
                {
                    faces[face as usize] += c * (temperature[i] - temperature[j]);
                    touched = true;
                }
            }
            touched.then_some(faces)
        };
        let per_row: Vec<(usize, [Real; 6])> = match &self.coefficients {
            Coefficients::Stored { walls, .. } => (0..first_ghost)
                .into_par_iter()
                .with_min_len(256)
                .filter_map(|i| faces_of(i, &mut walls.row(i)).map(|f| (i, f)))
                .collect(),
            Coefficients::Computed(computed) => {
                let add = |found: &mut Vec<_>, i, row: &[(u32, Real)]| {
                    found.extend(faces_of(i, &mut columns(row)).map(|f| (i, f)));
                };
                // Every row the first time, then only those that had a face column.
                let known = computed.face_rows.get();
                let wanted = |i: usize| i < first_ghost && known.is_none_or(|rows| rows[i]);
                let mut found: Vec<(usize, [Real; 6])> =
                    self.pairing(particles, computed).fold_groups(wanted, Vec::new, add).flatten_iter().collect();
                found.sort_unstable_by_key(|&(i, _)| i);
                if known.is_none() {
                    let mut rows = vec![false; first_ghost];
                    found.iter().for_each(|&(i, _)| rows[i] = true);
                    // Another thread may have set the same rows first: either is right.
                    let _ = computed.face_rows.set(rows);
                }
                found
            }
        };
        // Rows with no face column add +0.0 to each sum, which never changes it (a sum
        // from +0.0 is never −0.0), so summing only the others gives the same bits.
        per_row.iter().fold([0.0; 6], |mut sum, (_, row)| {
            for (s, r) in sum.iter_mut().zip(row) {
                *s += r;
            }
            sum
        })
    }

    /// A forward-Euler step that is guaranteed stable, s (Gershgorin discs of
    /// dT/dt = −A T: each eigenvalue lies in a disc of centre −c_i, radius ρ_i ≤ c_i,
    /// so dt ≤ min_i 2/(c_i + ρ_i) keeps |1 + dt λ| ≤ 1), over every material row (before
    /// [`Self::keep_rows`]). `image_of(j)` gives, for a ghost column, the material row it
    /// mirrors (T_g = 2 T_w − T_image).
    pub fn gershgorin_time_step(
        &self,
        particles: &Particles<D>,
        heat_capacity_mass: &[Real],
        image_of: impl Fn(usize) -> Option<usize> + Sync,
    ) -> Real {
        let step_of = |i: usize, row: &mut dyn Iterator<Item = (usize, Real)>| {
            let (mut centre, mut radius) = (0.0, 0.0);
            for (j, c) in row {
                centre += c.abs();
                // A mirrored ghost of i itself adds to the diagonal, others to the radius.
                match image_of(j) {
                    Some(k) if k == i => centre += c.abs(),
                    _ => radius += c.abs(),
                }
            }
            if centre + radius > 0.0 { 2.0 * heat_capacity_mass[i] / (centre + radius) } else { Real::INFINITY }
        };
        let rows = heat_capacity_mass.len();
        // The minimum is exact, so neither the order nor the grouping moves its bits.
        match &self.coefficients {
            Coefficients::Stored { rows: operator, .. } => (0..rows)
                .into_par_iter()
                .with_min_len(64)
                .map(|i| step_of(i, &mut operator.row(i)))
                .reduce(|| Real::INFINITY, Real::min),
            Coefficients::Computed(computed) => {
                let lower = |step: &mut Real, i, row: &[(u32, Real)]| *step = step.min(step_of(i, &mut columns(row)));
                let pairing = self.pairing(particles, computed);
                pairing.fold_groups(|i| i < rows, || Real::INFINITY, lower).reduce(|| Real::INFINITY, Real::min)
            }
        }
    }
}

/// A computed row's (column, C_ij) as the stored rows hand them out.
fn columns(row: &[(u32, Real)]) -> impl Iterator<Item = (usize, Real)> + '_ {
    row.iter().map(|&(j, c)| (j as usize, c))
}

/// The material's values `own` followed by each ghost's: its image's, or the material's
/// largest where it has none (ghosts mirror the material; their own sums would be
/// truncated at the outer edge of the wall).
fn with_ghost_images(mut own: Vec<Real>, ghost_image: &[Option<usize>]) -> Vec<Real> {
    let bulk = own.iter().copied().fold(0.0, Real::max);
    let ghosts: Vec<Real> = ghost_image.iter().map(|k| k.map_or(bulk, |k| own[k])).collect();
    own.extend(ghosts);
    own
}
