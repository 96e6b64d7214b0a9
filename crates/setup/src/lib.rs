//! Setup: case files to validated scenes.
//!
//! Owns the case-file schema ([`case`]), its validation, and the geometry that
//! turns a case into particles: rectangles (boxes in 3D) filled on a lattice,
//! regions with their own material and initial temperature, and walls built
//! from layers of ghost particles at least one kernel support thick.
//!
//! Lattice particles sit at `min + (k + ½) dx`, so the physical edge of the
//! material lies half a spacing outside the outermost particles, exactly where
//! the exact solutions put it. Ghosts continue the lattice outside each face;
//! every ghost is the mirror image of one material particle (reflection across
//! each face it lies beyond), which is what a fixed-temperature wall needs for
//! its second-order mirrored temperature T_g = 2 T_wall − T_image.

pub mod case;
pub mod hydrostatic;

/// Face names in index order 2 × axis + side (side 0: min, 1: max).
pub const FACE_NAMES: [&str; 6] = case::Walls::FACE_NAMES;

pub use case::{
    AdiabaticGhosts, Buoyancy, BuoyancyModel, Case, DensityModel, EquationOfStateSpec, GhostTemperature,
    ReferenceSolution, Slip, Thermal,
};
use sph_core::{ConductionForm, ConductivityMean, KernelChoice, ParticleKind, Particles, Real, Space, Vector};

/// A case-file problem: which file, which key, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {}{reason}", if key.is_empty() { String::new() } else { format!("key `{key}`: ") })]
pub struct CaseError {
    pub file: String,
    /// Dotted key path (`resolution.spacing`, `probe[0].position`); empty for whole-file errors.
    pub key: String,
    pub reason: String,
}

impl CaseError {
    pub fn new(file: &str, key: &str, reason: String) -> Self {
        CaseError { file: file.to_string(), key: key.to_string(), reason }
    }

    /// Adds the line and column of a TOML syntax error.
    pub(crate) fn with_span(mut self, text: &str, span: Option<std::ops::Range<usize>>) -> Self {
        if let Some(span) = span {
            let start = span.start.min(text.len());
            let before = &text.as_bytes()[..start];
            let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
            let column = start - before.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1) + 1;
            self.reason = format!("{} (line {line}, column {column})", self.reason);
        }
        self
    }
}

/// Thermal boundary carried by a wall ghost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GhostThermal {
    /// T_g = 2 T_wall − T_image each step (second order; mirrored ghosts).
    Fixed { wall_temperature: Real },
    /// T_g = T_wall throughout (`walls.ghost_temperature = "held"`): first order, for comparison.
    Held { wall_temperature: Real },
    /// κ_g = 0, so the harmonic mean (eq. 5) cuts the flux.
    Adiabatic,
    /// Adiabatic by symmetry: T_g = T_image, κ_g = κ (`walls.adiabatic_ghosts = "mirrored"`).
    Mirrored,
}

/// The exact solution a scene can be compared with, with its parameters resolved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reference {
    None,
    /// Uniform initial temperature, all faces at `wall`, one material of diffusivity `diffusivity` (m²/s).
    FixedEdgeBox {
        initial: Real,
        wall: Real,
        diffusivity: Real,
    },
    /// Steady profile along x: material `kappa_left` up to `x_interface` (m), `kappa_right` after.
    SteadyTwoMaterialBar {
        x_interface: Real,
        kappa_left: Real,
        kappa_right: Real,
        t_left: Real,
        t_right: Real,
    },
}

/// A probe: a named point where the temperature is sampled.
#[derive(Clone, Debug)]
pub struct Probe<const D: usize> {
    pub name: String,
    pub position: Vector<D>,
}

/// Material constants, SI units.
#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    /// kg/m³.
    pub density: Real,
    /// J/(kg °C).
    pub heat_capacity: Real,
    /// W/(m °C).
    pub thermal_conductivity: Real,
    /// Dynamic viscosity μ, Pa s.
    pub viscosity: Real,
}

impl Material {
    /// Thermal diffusivity α = κ/(ρ c), m²/s.
    pub fn diffusivity(&self) -> Real {
        self.thermal_conductivity / (self.density * self.heat_capacity)
    }
}

/// Velocity condition carried by a wall ghost (fluid scenes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GhostVelocity<const D: usize> {
    /// v_g = 2 v_wall − ṽ_fluid in the viscous term; `wall_velocity` in m/s.
    NoSlip { wall_velocity: Vector<D> },
    /// No viscous interaction with this ghost.
    FreeSlip,
}

/// What makes a scene move: fluid parameters resolved per material.
#[derive(Clone, Debug)]
pub struct FluidSpec<const D: usize> {
    pub equation_of_state: case::EquationOfStateSpec,
    /// Body acceleration, m/s².
    pub gravity: Vector<D>,
    pub free_surface: bool,
    pub density: case::DensityModel,
    /// η²/h² of the viscous denominator.
    pub viscosity_regularisation: Real,
    pub viscous_heating: bool,
    /// Monaghan's artificial viscosity α (0: off).
    pub artificial_viscosity: Real,
    /// α_max of the Morris & Monaghan (1997) switch; `None`: constant α.
    pub artificial_viscosity_max: Option<Real>,
    /// Pairs closer than this fraction of dx stop the run (0: never).
    pub collapse_fraction: Real,
    /// Thermal buoyancy, if any (`[fluid.buoyancy]`).
    pub buoyancy: Option<case::Buoyancy>,
    /// Safety factor on the time-step limits.
    pub safety: Real,
}

/// The steady-state test of `time.steady_*` (`sph_integrate::diagnostics::is_steady`):
/// a drift test between the window means of two consecutive windows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteadyTest {
    /// Largest relative drift of every fixed-temperature face's Nusselt number (without
    /// such a face: of the kinetic energy).
    pub tolerance: Real,
    /// The window, s.
    pub window: Real,
    /// If set, the kinetic energy must also drift by less than this fraction: a flow can
    /// still be changing (or never settle) while the wall heat rates already have.
    pub kinetic_energy_tolerance: Option<Real>,
}

/// A validated scene, ready for the neighbour search and the time loop.
#[derive(Clone, Debug)]
pub struct Scene<const D: usize> {
    pub name: String,
    pub particles: Particles<D>,
    /// Velocity of every particle, m/s (zeros for static scenes).
    pub velocity: Vec<Vector<D>>,
    /// Particles `0..material_count` are material; the rest are wall ghosts.
    pub material_count: usize,
    /// For ghost `material_count + g`: its mirror-image material particle, if that cell was filled.
    pub ghost_image: Vec<Option<usize>>,
    /// For ghost `material_count + g`: its mirror point (reflection across the faces it lies beyond), m.
    pub ghost_mirror: Vec<Vector<D>>,
    /// For ghost `material_count + g`: the number density of the lattice around it as a
    /// multiple of the even lattice's (1 unless `fluid.hydrostatic_start` compressed it).
    pub ghost_lattice_density: Vec<Real>,
    /// For ghost `material_count + g`: its thermal condition.
    pub ghost_thermal: Vec<GhostThermal>,
    /// For ghost `material_count + g`: its velocity condition.
    pub ghost_velocity: Vec<GhostVelocity<D>>,
    /// For ghost `material_count + g`: the fixed-temperature face (index into
    /// [`case::Walls::FACE_NAMES`]) whose heat it carries, if exactly one.
    pub ghost_heat_face: Vec<Option<u8>>,
    /// Temperature of each fixed-temperature face (indexed as [`FACE_NAMES`]), °C.
    pub face_temperature: [Option<Real>; 6],
    pub materials: Vec<Material>,
    /// Lattice spacing dx, m.
    pub spacing: Real,
    /// Multiplies the controller's step (`time.step_factor`; 1 in production).
    pub step_factor: Real,
    /// Smoothing length h, m.
    pub smoothing_length: Real,
    /// Verlet skin of moving neighbour lists, as a fraction of the support (`resolution.neighbour_skin`).
    pub neighbour_skin: Real,
    pub kernel: KernelChoice,
    pub conduction_form: ConductionForm,
    pub conductivity_mean: ConductivityMean,
    /// η²/h² of the conduction denominator.
    pub regularisation: Real,
    /// Domain corners, m.
    pub domain_min: Vector<D>,
    pub domain_max: Vector<D>,
    /// Periodic axes and their periods.
    pub space: Space<D>,
    /// End time, s.
    pub end_time: Real,
    pub diffusion_number: Real,
    pub fixed_dt: Option<Real>,
    /// Simulated time between diagnostics records, s.
    pub output_interval: Real,
    /// Simulated time between output frames, s (`time.frame_interval`).
    pub frame_interval: Real,
    /// Stop when steady (`time.steady_*`).
    pub steady: Option<SteadyTest>,
    pub probes: Vec<Probe<D>>,
    /// Ghost layers on each walled face.
    pub wall_layers: usize,
    pub reference: Reference,
    /// The case after overrides, as TOML text.
    pub resolved_case: String,
    /// `None` for pure conduction: nothing moves, so neighbours and pair geometry
    /// are built once and no pressure, viscosity or gravity is computed.
    pub fluid: Option<FluidSpec<D>>,
}

impl<const D: usize> Scene<D> {
    pub fn ghost_count(&self) -> usize {
        self.particles.len() - self.material_count
    }

    pub fn moving(&self) -> bool {
        self.fluid.is_some()
    }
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

/// Builds the particles of a validated case. `D` must equal `case.case.dimension`.
pub fn build_scene<const D: usize>(case: &Case, file: &str) -> Result<Scene<D>, CaseError> {
    if case.case.dimension != D {
        return Err(CaseError::new(
            file,
            "case.dimension",
            format!("the scene builder was asked for {D}D but the case is {}D", case.case.dimension),
        ));
    }
    let dx = case.resolution.spacing;
    let min = Vector::<D>::from_column_slice(&case.domain.min);
    let max = Vector::<D>::from_column_slice(&case.domain.max);
    let cells = case.cells_per_axis();
    let layers = case.wall_layers();
    let periodic_axes = case.periodic_axes();
    let periodic: [bool; D] = std::array::from_fn(|a| periodic_axes[a]);
    let default_material = case.material_index(&case.initial.material).expect("validated") as u16;
    let materials: Vec<Material> = case
        .materials
        .iter()
        .map(|m| Material {
            name: m.name.clone(),
            density: m.density,
            heat_capacity: m.heat_capacity,
            thermal_conductivity: m.thermal_conductivity,
            viscosity: m.viscosity,
        })
        .collect();
    let volume = dx.powi(D as i32);
    let (fill_min, fill_max) = case.fill_box();
    let initial_velocity = match case.fluid.as_ref().and_then(|f| f.initial_velocity.as_ref()) {
        Some(v) => Vector::<D>::from_column_slice(v),
        None => Vector::<D>::zeros(),
    };

    let compressed = compressed_axes::<D>(case, &cells, &fill_min, &fill_max);

    // Material particles in lexicographic lattice order (x fastest), inside the fill box.
    let cell_count: usize = cells.iter().product();
    let mut particles = Particles::<D>::default();
    let mut particle_of_cell: Vec<Option<usize>> = vec![None; cell_count];
    let mut velocity = Vec::new();
    let lattice_position =
        |k: &[i64; 3]| -> Vector<D> { Vector::<D>::from_fn(|a, _| min[a] + (k[a] as Real + 0.5) * dx) };
    let mut k = [0i64; 3];
    for (flat, slot) in particle_of_cell.iter_mut().enumerate() {
        let mut rest = flat;
        for a in 0..D {
            k[a] = (rest % cells[a]) as i64;
            rest /= cells[a];
        }
        let mut x = lattice_position(&k);
        if (0..D).any(|a| x[a] < fill_min[a] || x[a] > fill_max[a]) {
            continue;
        }
        for (a, axis) in compressed.iter().enumerate() {
            if let Some(axis) = axis {
                x[a] = axis.map(x[a]);
            }
        }
        let background = case.initial.temperature
            + case.initial.temperature_gradient.as_ref().map_or(0.0, |g| (0..D).map(|a| g[a] * (x[a] - min[a])).sum());
        let (mut material, mut temperature, mut v) = (default_material, background, initial_velocity);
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
        velocity.push(v);
        let m = &materials[material as usize];
        *slot = Some(particles.len());
        particles.push(
            x,
            m.density * volume,
            temperature,
            m.heat_capacity,
            m.thermal_conductivity,
            material,
            ParticleKind::Material,
        );
    }
    let material_count = particles.len();
    let flat_index = |k: &[i64; 3]| -> usize {
        let mut flat = 0usize;
        for a in (0..D).rev() {
            flat = flat * cells[a] + k[a] as usize;
        }
        flat
    };

    // Ghosts: the lattice extended by `layers` on every walled face, minus the interior.
    let mut ghost_image = Vec::new();
    let mut ghost_mirror = Vec::new();
    let mut ghost_lattice_density = Vec::new();
    let mut ghost_thermal = Vec::new();
    let mut ghost_velocity = Vec::new();
    let mut ghost_heat_face = Vec::new();
    let pad: Vec<usize> = (0..D).map(|a| if periodic[a] { 0 } else { layers }).collect();
    let extended: Vec<usize> = (0..D).map(|a| cells[a] + 2 * pad[a]).collect();
    let extended_count: usize = extended.iter().product();
    for flat in 0..extended_count {
        let mut rest = flat;
        for a in 0..D {
            k[a] = (rest % extended[a]) as i64 - pad[a] as i64;
            rest /= extended[a];
        }
        let outside: Vec<(usize, usize)> = (0..D)
            .filter_map(|a| {
                if k[a] < 0 {
                    Some((a, 0))
                } else if k[a] >= cells[a] as i64 {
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
            let n = cells[a] as i64;
            image_cell[a] = if side == 0 { -1 - k[a] } else { 2 * n - 1 - k[a] };
        }
        let image = particle_of_cell[flat_index(&image_cell)];
        // Compressed axes carry the map on into the wall, and the mirror point is the
        // reflection of the compressed ghost across its faces (elsewhere the image cell).
        let mut position = lattice_position(&k);
        let mut mirror = lattice_position(&image_cell);
        let mut lattice_density = 1.0;
        for (a, axis) in compressed.iter().enumerate() {
            if let Some(axis) = axis {
                position[a] = axis.map(position[a]);
                lattice_density *= axis.lattice_density(position[a]);
                mirror[a] = match outside.iter().find(|&&(b, _)| b == a) {
                    Some(&(_, 0)) => 2.0 * min[a] - position[a],
                    Some(_) => 2.0 * max[a] - position[a],
                    None => position[a],
                };
            }
        }
        // Corner ghosts take the fixed faces they lie beyond (mean temperature if
        // several); only when all those faces are adiabatic is the ghost adiabatic.
        let fixed_faces: Vec<(usize, Real)> = outside
            .iter()
            .filter_map(|&(a, s)| case.walls.face(a, s).and_then(|f| f.temperature).map(|t| (2 * a + s, t)))
            .collect();
        let fixed: Vec<Real> = fixed_faces.iter().map(|&(_, t)| t).collect();
        let heat_face = match fixed_faces.as_slice() {
            [(face, _)] => Some(*face as u8),
            _ => None,
        };
        let thermal = if fixed.is_empty() {
            match case.walls.adiabatic_ghosts {
                case::AdiabaticGhosts::ZeroConductivity => GhostThermal::Adiabatic,
                case::AdiabaticGhosts::Mirrored => GhostThermal::Mirrored,
            }
        } else {
            let wall_temperature = fixed.iter().sum::<Real>() / fixed.len() as Real;
            match case.walls.ghost_temperature {
                GhostTemperature::Mirrored => GhostThermal::Fixed { wall_temperature },
                GhostTemperature::Held => GhostThermal::Held { wall_temperature },
            }
        };
        // Velocity: no-slip unless every face it lies beyond is free-slip; a corner of a
        // sliding wall and a fixed wall stays at rest.
        let faces: Vec<&case::Face> = outside.iter().filter_map(|&(a, s)| case.walls.face(a, s)).collect();
        let velocity = if faces.iter().all(|f| f.velocity == case::Slip::FreeSlip) {
            GhostVelocity::FreeSlip
        } else {
            let wall_velocity = match faces.as_slice() {
                [f] => f.wall_velocity.as_ref().map_or(Vector::<D>::zeros(), |v| Vector::<D>::from_column_slice(v)),
                _ => Vector::<D>::zeros(),
            };
            GhostVelocity::NoSlip { wall_velocity }
        };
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
                let m = &materials[default_material as usize];
                (
                    m.density * volume,
                    m.heat_capacity,
                    m.thermal_conductivity,
                    default_material,
                    case.initial.temperature,
                )
            }
        };
        let (temperature, conductivity) = match thermal {
            GhostThermal::Fixed { wall_temperature } => (2.0 * wall_temperature - image_temperature, kappa),
            GhostThermal::Held { wall_temperature } => (wall_temperature, kappa),
            GhostThermal::Adiabatic => (image_temperature, 0.0),
            GhostThermal::Mirrored => (image_temperature, kappa),
        };
        particles.push(position, mass, temperature, heat_capacity, conductivity, material, ParticleKind::Wall);
        ghost_image.push(image);
        ghost_mirror.push(mirror);
        ghost_lattice_density.push(lattice_density);
        ghost_thermal.push(thermal);
        ghost_velocity.push(velocity);
        ghost_heat_face.push(heat_face);
    }

    let reference = match case.reference.solution {
        ReferenceSolution::None => Reference::None,
        ReferenceSolution::FixedEdgeBox => Reference::FixedEdgeBox {
            initial: case.initial.temperature,
            wall: case.walls.face(0, 0).and_then(|f| f.temperature).expect("validated"),
            diffusivity: materials[default_material as usize].diffusivity(),
        },
        ReferenceSolution::SteadyTwoMaterialBar => {
            let region = &case.regions[0];
            let right = case.material_index(region.material.as_deref().expect("validated")).expect("validated");
            Reference::SteadyTwoMaterialBar {
                x_interface: region.min[0],
                kappa_left: materials[default_material as usize].thermal_conductivity,
                kappa_right: materials[right].thermal_conductivity,
                t_left: case.walls.face(0, 0).and_then(|f| f.temperature).expect("validated"),
                t_right: case.walls.face(0, 1).and_then(|f| f.temperature).expect("validated"),
            }
        }
    };
    let probes = case
        .probes
        .iter()
        .map(|p| Probe { name: p.name.clone(), position: Vector::<D>::from_column_slice(&p.position) })
        .collect();
    let fluid = case.fluid.as_ref().map(|f| FluidSpec {
        equation_of_state: f.equation_of_state,
        gravity: Vector::<D>::from_column_slice(&f.gravity),
        free_surface: f.free_surface,
        density: f.density,
        viscosity_regularisation: f.viscosity_regularisation,
        viscous_heating: f.viscous_heating,
        artificial_viscosity: f.artificial_viscosity,
        collapse_fraction: f.collapse_fraction,
        artificial_viscosity_max: f.artificial_viscosity_max,
        buoyancy: f.buoyancy,
        safety: case.time.safety,
    });
    // Static scenes never move, whatever the case says about velocities.
    if fluid.is_none() {
        velocity.fill(Vector::<D>::zeros());
    }
    velocity.resize(particles.len(), Vector::<D>::zeros());
    Ok(Scene {
        name: case.case.name.clone(),
        particles,
        velocity,
        material_count,
        ghost_image,
        ghost_mirror,
        ghost_lattice_density,
        ghost_thermal,
        ghost_velocity,
        ghost_heat_face,
        face_temperature: std::array::from_fn(|f| {
            (f / 2 < D).then(|| case.walls.face(f / 2, f % 2).and_then(|w| w.temperature)).flatten()
        }),
        materials,
        spacing: dx,
        step_factor: case.time.step_factor,
        smoothing_length: case.smoothing_length(),
        neighbour_skin: case.resolution.neighbour_skin,
        kernel: case.resolution.kernel,
        conduction_form: case.conduction.form,
        conductivity_mean: case.conduction.conductivity_mean,
        regularisation: case.conduction.regularisation,
        domain_min: min,
        domain_max: max,
        space: Space { min, length: max - min, periodic },
        end_time: case.time.end,
        diffusion_number: case.time.diffusion_number,
        fixed_dt: case.time.dt,
        output_interval: case.time.output_interval.unwrap_or(case.time.end / 100.0),
        frame_interval: case.time.frame_interval.unwrap_or_else(|| {
            let every = case.time.output_interval.unwrap_or(case.time.end / 100.0);
            if case.fluid.is_some() { every } else { every.max(case.time.end / 10.0) }
        }),
        steady: case.time.steady_tolerance.map(|tolerance| SteadyTest {
            tolerance,
            window: case.time.steady_window.unwrap_or(case.time.end / 10.0),
            kinetic_energy_tolerance: case.time.steady_kinetic_energy_tolerance,
        }),
        probes,
        wall_layers: layers,
        reference,
        resolved_case: case.resolved_toml.clone(),
        fluid,
    })
}
