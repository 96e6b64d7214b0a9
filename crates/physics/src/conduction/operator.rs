//! The assembled conduction operator of a scene whose particles never move: the pair
//! coefficients C_ij are built once, and each step is one sparse product
//! q_i = Σ_j C_ij (T_i − T_j) ([`StaticConduction`]).

use rayon::prelude::*;
use sph_core::{Particles, Real, Space, Vector};
use sph_neighbours::{CellList, NeighbourLists, neighbour_lists_in};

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

/// The assembled conduction operator of a static scene (CSR rows for the
/// evolving particles; columns may be ghosts).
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
    /// temperature array in ascending order (cache friendly). One-time cost.
    pub fn sort_rows(&mut self) {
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

    /// The ghost columns (`first_ghost..`) alone, the same rows in the same order: the
    /// face heat of each diagnostics record reads these, a few per cent of the pairs.
    pub fn ghost_columns(&self, first_ghost: usize) -> ConductionOperator {
        let mut part = ConductionOperator::empty();
        for i in 0..self.rows() {
            let range = self.offsets[i]..self.offsets[i + 1];
            for (&j, &c) in self.neighbours[range.clone()].iter().zip(&self.coefficient[range]) {
                if j as usize >= first_ghost {
                    part.neighbours.push(j);
                    part.coefficient.push(c);
                }
            }
            part.offsets.push(part.neighbours.len());
        }
        part
    }

    /// Heat flowing into each row particle, W (2D: W/m): q_i = Σ_j C_ij (T_i − T_j),
    /// and the part of it that comes from columns `first_ghost..` (the walls).
    /// Gather-style: bitwise identical for any thread count.
    pub fn heat_rates(&self, temperature: &[Real], first_ghost: usize, total: &mut [Real], from_walls: &mut [Real]) {
        total.par_iter_mut().zip(from_walls.par_iter_mut()).enumerate().for_each(|(i, (q, w))| {
            (*q, *w) = self.row_flows(i, temperature, first_ghost);
        });
    }

    /// [`ConductionOperator::heat_rates`] of an operator holding only `particles`' rows
    /// ([`ConductionOperator::rows_of`]): row k is particle `particles[k]`, summed as the
    /// full operator sums it, so each rate is bitwise the same.
    pub fn heat_rates_of(
        &self,
        particles: &[usize],
        temperature: &[Real],
        first_ghost: usize,
        total: &mut [Real],
        from_walls: &mut [Real],
    ) {
        total.par_iter_mut().zip(from_walls.par_iter_mut()).enumerate().for_each(|(k, (q, w))| {
            (*q, *w) = self.row_flows_at(k, particles[k], temperature, first_ghost);
        });
    }

    /// The rows of `particles` alone, in that order (a rank's share of a static scene).
    pub fn rows_of(&self, particles: &[usize]) -> ConductionOperator {
        let mut part = ConductionOperator::empty();
        for &i in particles {
            let range = self.offsets[i]..self.offsets[i + 1];
            part.neighbours.extend_from_slice(&self.neighbours[range.clone()]);
            part.coefficient.extend_from_slice(&self.coefficient[range]);
            part.offsets.push(part.neighbours.len());
        }
        part
    }

    /// The columns of row `row`.
    pub fn columns(&self, row: usize) -> &[u32] {
        &self.neighbours[self.offsets[row]..self.offsets[row + 1]]
    }

    /// (q_i, the part of q_i from columns `first_ghost..`) for one row.
    #[inline]
    pub fn row_flows(&self, i: usize, temperature: &[Real], first_ghost: usize) -> (Real, Real) {
        self.row_flows_at(i, i, temperature, first_ghost)
    }

    /// [`ConductionOperator::row_flows`] of row `row`, which belongs to particle `i`.
    #[inline]
    fn row_flows_at(&self, row: usize, i: usize, temperature: &[Real], first_ghost: usize) -> (Real, Real) {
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

    /// Conduction heat into the material through each fixed-temperature face (indexed as
    /// the case's face names), W (2D: W/m): the ghost columns of each row, grouped by the
    /// face whose heat they carry. Rows in parallel, summed in row order.
    pub fn face_heat_rates(&self, temperature: &[Real], first_ghost: usize, heat_face: &[Option<u8>]) -> [Real; 6] {
        let per_row: Vec<[Real; 6]> = (0..self.rows())
            .into_par_iter()
            .with_min_len(256)
            .map(|i| {
                let mut faces = [0.0; 6];
                let range = self.offsets[i]..self.offsets[i + 1];
                for (&j, &c) in self.neighbours[range.clone()].iter().zip(&self.coefficient[range]) {
                    let j = j as usize;
                    if j >= first_ghost
                        && let Some(face) = heat_face[j - first_ghost]
                    {
                        faces[face as usize] += c * (temperature[i] - temperature[j]);
                    }
                }
                faces
            })
            .collect();
        per_row.iter().fold([0.0; 6], |mut sum, row| {
            for (s, r) in sum.iter_mut().zip(row) {
                *s += r;
            }
            sum
        })
    }

    /// A forward-Euler step that is guaranteed stable, s (Gershgorin discs of
    /// dT/dt = −A T: each eigenvalue lies in a disc of centre −c_i, radius ρ_i ≤ c_i,
    /// so dt ≤ min_i 2/(c_i + ρ_i) keeps |1 + dt λ| ≤ 1). `image_of(j)` gives, for a
    /// ghost column, the material row it mirrors (T_g = 2 T_w − T_image).
    pub fn gershgorin_time_step(
        &self,
        heat_capacity_mass: &[Real],
        image_of: impl Fn(usize) -> Option<usize> + Sync,
    ) -> Real {
        (0..self.rows())
            .into_par_iter()
            .map(|i| {
                let range = self.offsets[i]..self.offsets[i + 1];
                let row = self.neighbours[range.clone()].iter().copied().zip(self.coefficient[range].iter().copied());
                gershgorin_row_step(i, row, heat_capacity_mass[i], &image_of)
            })
            .reduce(|| Real::INFINITY, Real::min)
    }
}

/// What [`StaticConduction::assemble`]'s operator would give `sph-cli check`, found row
/// by row without it: the pairs (self pairs excluded) and the Gershgorin step
/// ([`ConductionOperator::gershgorin_time_step`]), bit for bit. Each row visits the cell
/// list's neighbours in the order a list built from it holds them (the same sums of n
/// and ρ) and sorts its coefficients by column as the operator does, so a million
/// particles in 3D (some 380 pairs each: 4.5 GB of operator and lists) need only their
/// particles, the cell list, n and ρ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperatorSummary {
    pub pairs: usize,
    /// s: [`ConductionOperator::gershgorin_time_step`] of the assembled operator.
    pub gershgorin_time_step: Real,
}

impl OperatorSummary {
    /// The summary of the operator [`StaticConduction::assemble`] builds from the same
    /// scene, with `heat_capacity_mass` and `image_of` as the Gershgorin step takes them.
    pub fn of<const D: usize>(
        scene: &StaticScene<'_, D>,
        heat_capacity_mass: &[Real],
        image_of: impl Fn(usize) -> Option<usize> + Sync,
    ) -> Self {
        let StaticScene { particles, material_count, ghost_image, kernel, space, conduction } = *scene;
        let positions = &particles.position[..];
        let radius = kernel.support_radius();
        let cells = CellList::build_in(positions, radius, space);
        // Each row visits its neighbours j (self included) straight from the cell list,
        // in the order a list of them holds. n and ρ are summed as `number_density_in`
        // and `mass_density_in` sum them over a list, then mirrored onto the ghosts as
        // `assemble` does.
        let sums: Vec<(Real, Real)> = (0..material_count)
            .into_par_iter()
            .map(|i| {
                let (mut number, mut mass) = (0.0, 0.0);
                cells.for_each_near(&positions[i], radius, |j, _, _| {
                    let w = kernel.value(space.delta(&positions[i], &positions[j]).norm());
                    number += w;
                    mass += particles.mass[j] * w;
                });
                (number, mass)
            })
            .collect();
        let n = with_ghost_images(sums.iter().map(|s| s.0).collect(), ghost_image);
        let rho = with_ghost_images(sums.iter().map(|s| s.1).collect(), ghost_image);
        let inputs = ConductionInputs {
            positions,
            mass: &particles.mass,
            thermal_conductivity: &particles.thermal_conductivity,
            number_density: &n,
            mass_density: &rho,
            conduction,
            space,
        };
        let (pairs, gershgorin_time_step) = (0..material_count)
            .into_par_iter()
            .map(|i| {
                // One row of the assembled operator: self dropped, sorted by column.
                let mut row: Vec<(u32, Real)> = Vec::new();
                cells.for_each_near(&positions[i], radius, |j, _, _| {
                    if j != i {
                        row.push((j as u32, pair_coefficient(&inputs, kernel, i, j)));
                    }
                });
                row.sort_unstable_by_key(|&(j, _)| j);
                (row.len(), gershgorin_row_step(i, row.into_iter(), heat_capacity_mass[i], &image_of))
            })
            .reduce(|| (0, Real::INFINITY), |a, b| (a.0 + b.0, a.1.min(b.1)));
        OperatorSummary { pairs, gershgorin_time_step }
    }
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

/// Row i's bound 2 m c / (c_i + ρ_i) of [`ConductionOperator::gershgorin_time_step`]
/// from its (column, C_ij) pairs in column order.
fn gershgorin_row_step(
    i: usize,
    row: impl Iterator<Item = (u32, Real)>,
    heat_capacity_mass: Real,
    image_of: &impl Fn(usize) -> Option<usize>,
) -> Real {
    let (mut centre, mut radius) = (0.0, 0.0);
    for (j, c) in row {
        centre += c.abs();
        // A mirrored ghost of i itself adds to the diagonal, others to the radius.
        match image_of(j as usize) {
            Some(k) if k == i => centre += c.abs(),
            _ => radius += c.abs(),
        }
    }
    if centre + radius > 0.0 { 2.0 * heat_capacity_mass / (centre + radius) } else { Real::INFINITY }
}

/// Conduction in a scene whose particles never move: the operator, its ghost columns,
/// the cell list probes sample through, and the rate buffers each step refills.
pub struct StaticConduction<const D: usize> {
    pub operator: ConductionOperator,
    /// The ghost columns of `operator` alone ([`ConductionOperator::ghost_columns`]).
    pub wall_part: ConductionOperator,
    pub cells: CellList<D>,
    /// q_i and its part from the walls, W (2D: W/m).
    pub heat_rate: Vec<Real>,
    pub wall_rate: Vec<Real>,
}

/// What a static scene's conduction operator is built from, for
/// [`StaticConduction::assemble`] and [`OperatorSummary::of`] alike: particles
/// `0..material_count` are the material, the rest wall ghosts, each mirroring the
/// material particle `ghost_image[g]` (none: a ghost with no image).
#[derive(Clone, Copy)]
pub struct StaticScene<'a, const D: usize> {
    pub particles: &'a Particles<D>,
    pub material_count: usize,
    pub ghost_image: &'a [Option<usize>],
    pub kernel: &'a Kernel<D>,
    pub space: Space<D>,
    pub conduction: Conduction,
}

impl<const D: usize> StaticConduction<D> {
    /// Assembles the operator of the material particles among all the scene's particles.
    /// Ghosts mirror the material, so they take the densities of their images
    /// (`ghost_image`); their own sums would be truncated at the outer edge of the wall.
    pub fn assemble(scene: &StaticScene<'_, D>) -> Self {
        let StaticScene { particles, material_count, ghost_image, kernel, space, conduction } = *scene;
        let (positions, mass) = (&particles.position[..], &particles.mass[..]);
        let thermal_conductivity = &particles.thermal_conductivity[..];
        let lists = neighbour_lists_in(positions, material_count, kernel.support_radius(), space);
        let n = with_ghost_images(number_density_in(positions, &lists, kernel, &space), ghost_image);
        let rho = with_ghost_images(mass_density_in(positions, mass, &lists, kernel, &space), ghost_image);
        let inputs = ConductionInputs {
            positions,
            mass,
            thermal_conductivity,
            number_density: &n,
            mass_density: &rho,
            conduction,
            space,
        };
        let mut operator = ConductionOperator::assemble(&inputs, &lists, kernel);
        drop(lists);
        operator.sort_rows();
        StaticConduction {
            wall_part: operator.ghost_columns(material_count),
            operator,
            cells: CellList::build_in(positions, kernel.support_radius(), space),
            heat_rate: vec![0.0; material_count],
            wall_rate: vec![0.0; material_count],
        }
    }
}
