//! The lattice a case is built on: material particles in the fill box (with regions
//! and, for `fluid.hydrostatic_start`, the compressed column), and the ghost layers
//! beyond every walled face, each the mirror image of one material particle and
//! carrying its face's conditions.

// Lattice loops index the cell coordinates and the per-axis counts with one axis index.
#![allow(clippy::needless_range_loop)]

use sph_core::{ParticleKind, Particles, Real, Vector};
use sph_physics::walls::{GhostThermal, GhostVelocity, WallGhosts};

use crate::case::{self, AdiabaticGhosts, Case, EquationOfStateSpec, GhostTemperature};
use crate::{Material, hydrostatic};

/// The lattice of a validated case in `D` dimensions.
pub struct Lattice<const D: usize> {
    dx: Real,
    min: Vector<D>,
    max: Vector<D>,
    cells: Vec<usize>,
    periodic: [bool; D],
    compressed: [Option<hydrostatic::CompressedAxis>; D],
    default_material: u16,
}

/// Which material particle fills each lattice cell (flat index, x fastest), if any.
pub struct Cells(Vec<Option<usize>>);

impl<const D: usize> Lattice<D> {
    pub fn new(case: &Case) -> Self {
        let cells = case.cells_per_axis();
        let (fill_min, fill_max) = case.fill_box();
        let periodic_axes = case.periodic_axes();
        Lattice {
            dx: case.resolution.spacing,
            min: Vector::<D>::from_column_slice(&case.domain.min),
            max: Vector::<D>::from_column_slice(&case.domain.max),
            compressed: compressed_axes::<D>(case, &cells, &fill_min, &fill_max),
            cells,
            periodic: std::array::from_fn(|a| periodic_axes[a]),
            default_material: case.material_index(&case.initial.material).expect("validated") as u16,
        }
    }

    fn position(&self, k: &[i64; 3]) -> Vector<D> {
        Vector::<D>::from_fn(|a, _| self.min[a] + (k[a] as Real + 0.5) * self.dx)
    }

    fn flat_index(&self, k: &[i64; 3]) -> usize {
        let mut flat = 0usize;
        for a in (0..D).rev() {
            flat = flat * self.cells[a] + k[a] as usize;
        }
        flat
    }

    /// Material particles in lexicographic lattice order (x fastest), inside the fill
    /// box, with their regions' material, temperature and velocity; masses ρ dx^D
    /// (a fluid's are reset by [`crate::model`]).
    pub fn material_particles(&self, case: &Case, materials: &[Material]) -> (Particles<D>, Cells) {
        let (fill_min, fill_max) = case.fill_box();
        let volume = self.dx.powi(D as i32);
        let initial_velocity = case
            .fluid
            .as_ref()
            .and_then(|f| f.initial_velocity.as_ref())
            .map_or(Vector::<D>::zeros(), |v| Vector::<D>::from_column_slice(v));
        let cell_count: usize = self.cells.iter().product();
        let mut particles = Particles::<D>::default();
        let mut particle_of_cell = vec![None; cell_count];
        let mut k = [0i64; 3];
        for (flat, slot) in particle_of_cell.iter_mut().enumerate() {
            let mut rest = flat;
            for a in 0..D {
                k[a] = (rest % self.cells[a]) as i64;
                rest /= self.cells[a];
            }
            let mut x = self.position(&k);
            if (0..D).any(|a| x[a] < fill_min[a] || x[a] > fill_max[a]) {
                continue;
            }
            for (a, axis) in self.compressed.iter().enumerate() {
                if let Some(axis) = axis {
                    x[a] = axis.map(x[a]);
                }
            }
            let gradient = case.initial.temperature_gradient.as_ref();
            let background =
                case.initial.temperature + gradient.map_or(0.0, |g| (0..D).map(|a| g[a] * (x[a] - self.min[a])).sum());
            let (mut material, mut temperature, mut v) = (self.default_material, background, initial_velocity);
            for region in &case.regions {
                if (0..D).all(|a| x[a] >= region.min[a] && x[a] <= region.max[a]) {
                    if let Some(name) = &region.material {
                        material = case.material_index(name).expect("validated") as u16;
                    }
                    if let Some(t) = region.temperature {
                        temperature = t;
                    }
                    if let Some(rv) = &region.velocity {
                        v = Vector::<D>::from_column_slice(rv);
                    }
                }
            }
            // Static scenes never move, whatever the case says about velocities.
            if case.fluid.is_none() {
                v = Vector::<D>::zeros();
            }
            let m = &materials[material as usize];
            *slot = Some(particles.len());
            particles.push(
                x,
                v,
                m.density * volume,
                temperature,
                m.heat_capacity,
                m.thermal_conductivity,
                material,
                ParticleKind::Material,
            );
        }
        (particles, Cells(particle_of_cell))
    }

    /// The lattice extended by the wall layers on every walled face, minus the
    /// interior: one ghost per cell, appended to `particles` (at rest), and their
    /// conditions.
    pub fn ghosts(
        &self,
        case: &Case,
        materials: &[Material],
        cells: &Cells,
        particles: &mut Particles<D>,
    ) -> WallGhosts<D> {
        let layers = case.wall_layers();
        let volume = self.dx.powi(D as i32);
        let mut walls = WallGhosts::<D>::default();
        let pad: Vec<usize> = (0..D).map(|a| if self.periodic[a] { 0 } else { layers }).collect();
        let extended: Vec<usize> = (0..D).map(|a| self.cells[a] + 2 * pad[a]).collect();
        let mut k = [0i64; 3];
        for flat in 0..extended.iter().product::<usize>() {
            let mut rest = flat;
            for a in 0..D {
                k[a] = (rest % extended[a]) as i64 - pad[a] as i64;
                rest /= extended[a];
            }
            let outside: Vec<(usize, usize)> = (0..D)
                .filter_map(|a| {
                    if k[a] < 0 {
                        Some((a, 0))
                    } else if k[a] >= self.cells[a] as i64 {
                        Some((a, 1))
                    } else {
                        None
                    }
                })
                .collect();
            if outside.is_empty() {
                continue;
            }
            // Mirror image: reflect across every face the ghost lies beyond.
            let mut image_cell = k;
            for &(a, side) in &outside {
                let n = self.cells[a] as i64;
                image_cell[a] = if side == 0 { -1 - k[a] } else { 2 * n - 1 - k[a] };
            }
            let image = cells.0[self.flat_index(&image_cell)];
            let (position, mirror, lattice_density) = self.ghost_position(&k, &image_cell, &outside);
            let (thermal, heat_face) = ghost_thermal(case, &outside);
            let velocity = ghost_velocity::<D>(case, &outside);
            // Ghost properties follow the image (or the default material if that cell is empty).
            let (mass, heat_capacity, kappa, material, image_temperature) = match image {
                Some(i) => (
                    particles.mass[i],
                    particles.heat_capacity[i],
                    particles.thermal_conductivity[i],
                    particles.material[i],
                    particles.temperature[i],
                ),
                None => {
                    let m = &materials[self.default_material as usize];
                    (
                        m.density * volume,
                        m.heat_capacity,
                        m.thermal_conductivity,
                        self.default_material,
                        case.initial.temperature,
                    )
                }
            };
            let temperature = thermal.temperature(Some(image_temperature), image_temperature);
            let conductivity = thermal.conductivity(kappa);
            let at_rest = Vector::<D>::zeros();
            particles.push(
                position,
                at_rest,
                mass,
                temperature,
                heat_capacity,
                conductivity,
                material,
                ParticleKind::Wall,
            );
            walls.image.push(image);
            walls.mirror.push(mirror);
            walls.lattice_density.push(lattice_density);
            walls.thermal.push(thermal);
            walls.velocity.push(velocity);
            walls.heat_face.push(heat_face);
        }
        walls
    }

    /// A ghost's position, its mirror point and its lattice's number density relative
    /// to the even lattice's. Compressed axes carry the map on into the wall, and the
    /// mirror point is the reflection of the compressed ghost across its faces
    /// (elsewhere the image cell).
    fn ghost_position(
        &self,
        k: &[i64; 3],
        image_cell: &[i64; 3],
        outside: &[(usize, usize)],
    ) -> (Vector<D>, Vector<D>, Real) {
        let mut position = self.position(k);
        let mut mirror = self.position(image_cell);
        let mut lattice_density = 1.0;
        for (a, axis) in self.compressed.iter().enumerate() {
            if let Some(axis) = axis {
                position[a] = axis.map(position[a]);
                lattice_density *= axis.lattice_density(position[a]);
                mirror[a] = match outside.iter().find(|&&(b, _)| b == a) {
                    Some(&(_, 0)) => 2.0 * self.min[a] - position[a],
                    Some(_) => 2.0 * self.max[a] - position[a],
                    None => position[a],
                };
            }
        }
        (position, mirror, lattice_density)
    }
}

/// A ghost's thermal condition and the one fixed face whose heat it carries. Corner
/// ghosts take the fixed faces they lie beyond (the mean temperature if several); only
/// when all those faces are adiabatic is the ghost adiabatic.
fn ghost_thermal(case: &Case, outside: &[(usize, usize)]) -> (GhostThermal, Option<u8>) {
    let fixed_faces: Vec<(usize, Real)> = outside
        .iter()
        .filter_map(|&(a, s)| case.walls.face(a, s).and_then(|f| f.temperature).map(|t| (2 * a + s, t)))
        .collect();
    let heat_face = match fixed_faces.as_slice() {
        [(face, _)] => Some(*face as u8),
        _ => None,
    };
    let thermal = if fixed_faces.is_empty() {
        match case.walls.adiabatic_ghosts {
            AdiabaticGhosts::ZeroConductivity => GhostThermal::Adiabatic,
            AdiabaticGhosts::Mirrored => GhostThermal::Mirrored,
        }
    } else {
        let wall_temperature = fixed_faces.iter().map(|&(_, t)| t).sum::<Real>() / fixed_faces.len() as Real;
        match case.walls.ghost_temperature {
            GhostTemperature::Mirrored => GhostThermal::Fixed { wall_temperature },
            GhostTemperature::Held => GhostThermal::Held { wall_temperature },
        }
    };
    (thermal, heat_face)
}

/// No-slip unless every face the ghost lies beyond is free-slip; a corner of a sliding
/// wall and a fixed wall stays at rest.
fn ghost_velocity<const D: usize>(case: &Case, outside: &[(usize, usize)]) -> GhostVelocity<D> {
    let faces: Vec<&case::Face> = outside.iter().filter_map(|&(a, s)| case.walls.face(a, s)).collect();
    if faces.iter().all(|f| f.velocity == case::Slip::FreeSlip) {
        return GhostVelocity::FreeSlip;
    }
    let wall_velocity = match faces.as_slice() {
        [f] => f.wall_velocity.as_ref().map_or(Vector::<D>::zeros(), |v| Vector::<D>::from_column_slice(v)),
        _ => Vector::<D>::zeros(),
    };
    GhostVelocity::NoSlip { wall_velocity }
}

/// The axes along which `fluid.hydrostatic_start` compresses the lattice
/// ([`hydrostatic`]), each over the filled extent of the lattice; `None` elsewhere.
fn compressed_axes<const D: usize>(
    case: &Case,
    cells: &[usize],
    fill_min: &[Real],
    fill_max: &[Real],
) -> [Option<hydrostatic::CompressedAxis>; D] {
    let Some(fluid) = case.fluid.as_ref().filter(|f| f.hydrostatic_start) else {
        return std::array::from_fn(|_| None);
    };
    // The Boussinesq reduced pressure carries no column: nothing to compress.
    if fluid.buoyancy.is_some_and(|b| b.reduced_pressure) {
        return std::array::from_fn(|_| None);
    }
    let sound_speed = match fluid.equation_of_state {
        EquationOfStateSpec::Linear { sound_speed, .. } | EquationOfStateSpec::Tait { sound_speed, .. } => sound_speed,
        EquationOfStateSpec::Temperature { .. } => unreachable!("refused by the case check"),
    };
    let expansion = fluid.buoyancy.and_then(|b| b.eos_expansion());
    let dx = case.resolution.spacing;
    let min = &case.domain.min;
    std::array::from_fn(|a| {
        let gravity = fluid.gravity[a];
        let gradient = case.initial.temperature_gradient.as_ref().map_or(0.0, |g| g[a]);
        let expands = expansion.is_some_and(|e| e.coefficient * gradient != 0.0);
        if gravity == 0.0 && !expands {
            return None;
        }
        // The lattice cells whose centres lie in the fill box, and the extent they fill.
        let centres: Vec<Real> = (0..cells[a])
            .map(|k| min[a] + (k as Real + 0.5) * dx)
            .filter(|&x| x >= fill_min[a] && x <= fill_max[a])
            .collect();
        let (first, last) = (*centres.first()?, *centres.last()?);
        let (lo, hi) = (first - 0.5 * dx, last + 0.5 * dx);
        let expanding = expansion.filter(|_| expands);
        let beta_gradient = expanding.map_or(0.0, |e| e.coefficient * gradient);
        let profile = hydrostatic::profile(gravity / (sound_speed * sound_speed), beta_gradient, lo, hi, |s| {
            let t = case.initial.temperature + gradient * (s - min[a]);
            expanding.map_or(1.0, |e| e.relative_density(t))
        });
        // The table reaches over the whole domain and through its wall layers (with a
        // margin for their compression), whatever part of it the fluid fills.
        let margin = 1.5 * (case.wall_layers() + 1) as Real * dx;
        let reach = (case.domain.min[a] - margin, case.domain.max[a] + margin);
        Some(hydrostatic::CompressedAxis::new(lo, hi, reach, profile))
    })
}
