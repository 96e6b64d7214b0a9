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

pub use case::{Case, GhostTemperature, ReferenceSolution, Thermal};
use sph_core::{
    ConductionForm, ConductivityMean, KernelChoice, ParticleKind, Particles, Real, Vector,
};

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
        CaseError {
            file: file.to_string(),
            key: key.to_string(),
            reason,
        }
    }

    /// Adds the line and column of a TOML syntax error.
    pub(crate) fn with_span(mut self, text: &str, span: Option<std::ops::Range<usize>>) -> Self {
        if let Some(span) = span {
            let start = span.start.min(text.len());
            let before = &text.as_bytes()[..start];
            let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
            let column = start
                - before
                    .iter()
                    .rposition(|&b| b == b'\n')
                    .map_or(0, |p| p + 1)
                + 1;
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
}

impl Material {
    /// Thermal diffusivity α = κ/(ρ c), m²/s.
    pub fn diffusivity(&self) -> Real {
        self.thermal_conductivity / (self.density * self.heat_capacity)
    }
}

/// A validated scene, ready for the neighbour search and the time loop.
#[derive(Clone, Debug)]
pub struct Scene<const D: usize> {
    pub name: String,
    pub particles: Particles<D>,
    /// Particles `0..material_count` are material; the rest are wall ghosts.
    pub material_count: usize,
    /// For ghost `material_count + g`: its mirror-image material particle.
    pub ghost_image: Vec<usize>,
    /// For ghost `material_count + g`: its thermal condition.
    pub ghost_thermal: Vec<GhostThermal>,
    pub materials: Vec<Material>,
    /// Lattice spacing dx, m.
    pub spacing: Real,
    /// Smoothing length h, m.
    pub smoothing_length: Real,
    pub kernel: KernelChoice,
    pub conduction_form: ConductionForm,
    pub conductivity_mean: ConductivityMean,
    /// η²/h² of the conduction denominator.
    pub regularisation: Real,
    /// Domain corners, m.
    pub domain_min: Vector<D>,
    pub domain_max: Vector<D>,
    /// End time, s.
    pub end_time: Real,
    pub diffusion_number: Real,
    pub fixed_dt: Option<Real>,
    pub probes: Vec<Probe<D>>,
    /// Ghost layers on each face.
    pub wall_layers: usize,
    pub reference: Reference,
    /// The case after overrides, as TOML text.
    pub resolved_case: String,
    /// False for pure conduction: nothing moves, so neighbours and pair geometry
    /// are built once and no pressure, viscosity or gravity is computed.
    pub moving: bool,
}

impl<const D: usize> Scene<D> {
    pub fn ghost_count(&self) -> usize {
        self.particles.len() - self.material_count
    }
}

/// Builds the particles of a validated case. `D` must equal `case.case.dimension`.
pub fn build_scene<const D: usize>(case: &Case, file: &str) -> Result<Scene<D>, CaseError> {
    if case.case.dimension != D {
        return Err(CaseError::new(
            file,
            "case.dimension",
            format!(
                "the scene builder was asked for {D}D but the case is {}D",
                case.case.dimension
            ),
        ));
    }
    let dx = case.resolution.spacing;
    let min = Vector::<D>::from_column_slice(&case.domain.min);
    let max = Vector::<D>::from_column_slice(&case.domain.max);
    let cells = case.cells_per_axis();
    let layers = case.wall_layers();
    let default_material = case
        .material_index(&case.initial.material)
        .expect("validated") as u16;
    let materials: Vec<Material> = case
        .materials
        .iter()
        .map(|m| Material {
            name: m.name.clone(),
            density: m.density,
            heat_capacity: m.heat_capacity,
            thermal_conductivity: m.thermal_conductivity,
        })
        .collect();
    let volume = dx.powi(D as i32);

    // Material particles in lexicographic lattice order (x fastest).
    let material_count: usize = cells.iter().product();
    let mut particles = Particles::<D>::default();
    let lattice_position = |k: &[i64; 3]| -> Vector<D> {
        Vector::<D>::from_fn(|a, _| min[a] + (k[a] as Real + 0.5) * dx)
    };
    let mut k = [0i64; 3];
    for flat in 0..material_count {
        let mut rest = flat;
        for a in 0..D {
            k[a] = (rest % cells[a]) as i64;
            rest /= cells[a];
        }
        let x = lattice_position(&k);
        let (mut material, mut temperature) = (default_material, case.initial.temperature);
        for region in &case.regions {
            if (0..D).all(|a| x[a] >= region.min[a] && x[a] <= region.max[a]) {
                if let Some(name) = &region.material {
                    material = case.material_index(name).expect("validated") as u16;
                }
                if let Some(t) = region.temperature {
                    temperature = t;
                }
            }
        }
        let m = &materials[material as usize];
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
    let flat_index = |k: &[i64; 3]| -> usize {
        let mut flat = 0usize;
        for a in (0..D).rev() {
            flat = flat * cells[a] + k[a] as usize;
        }
        flat
    };

    // Ghosts: the lattice extended by `layers` on every face, minus the interior.
    let mut ghost_image = Vec::new();
    let mut ghost_thermal = Vec::new();
    let extended: Vec<usize> = cells.iter().map(|&n| n + 2 * layers).collect();
    let extended_count: usize = extended.iter().product();
    for flat in 0..extended_count {
        let mut rest = flat;
        for a in 0..D {
            k[a] = (rest % extended[a]) as i64 - layers as i64;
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
        let mut image = k;
        for &(a, side) in &outside {
            let n = cells[a] as i64;
            image[a] = if side == 0 {
                -1 - k[a]
            } else {
                2 * n - 1 - k[a]
            };
        }
        let image = flat_index(&image);
        // Corner ghosts take the fixed faces they lie beyond (mean temperature if
        // several); only when all those faces are adiabatic is the ghost adiabatic.
        let fixed: Vec<Real> = outside
            .iter()
            .filter_map(|&(a, s)| case.walls.face(a, s).and_then(|f| f.temperature))
            .collect();
        let thermal = if fixed.is_empty() {
            GhostThermal::Adiabatic
        } else {
            let wall_temperature = fixed.iter().sum::<Real>() / fixed.len() as Real;
            match case.walls.ghost_temperature {
                GhostTemperature::Mirrored => GhostThermal::Fixed { wall_temperature },
                GhostTemperature::Held => GhostThermal::Held { wall_temperature },
            }
        };
        let (temperature, conductivity) = match thermal {
            GhostThermal::Fixed { wall_temperature } => (
                2.0 * wall_temperature - particles.temperature[image],
                particles.thermal_conductivity[image],
            ),
            GhostThermal::Held { wall_temperature } => {
                (wall_temperature, particles.thermal_conductivity[image])
            }
            GhostThermal::Adiabatic => (particles.temperature[image], 0.0),
        };
        particles.push(
            lattice_position(&k),
            particles.mass[image],
            temperature,
            particles.heat_capacity[image],
            conductivity,
            particles.material[image],
            ParticleKind::Wall,
        );
        ghost_image.push(image);
        ghost_thermal.push(thermal);
    }

    let reference = match case.reference.solution {
        ReferenceSolution::None => Reference::None,
        ReferenceSolution::FixedEdgeBox => Reference::FixedEdgeBox {
            initial: case.initial.temperature,
            wall: case
                .walls
                .face(0, 0)
                .and_then(|f| f.temperature)
                .expect("validated"),
            diffusivity: materials[default_material as usize].diffusivity(),
        },
        ReferenceSolution::SteadyTwoMaterialBar => {
            let region = &case.regions[0];
            let right = case
                .material_index(region.material.as_deref().expect("validated"))
                .expect("validated");
            Reference::SteadyTwoMaterialBar {
                x_interface: region.min[0],
                kappa_left: materials[default_material as usize].thermal_conductivity,
                kappa_right: materials[right].thermal_conductivity,
                t_left: case
                    .walls
                    .face(0, 0)
                    .and_then(|f| f.temperature)
                    .expect("validated"),
                t_right: case
                    .walls
                    .face(0, 1)
                    .and_then(|f| f.temperature)
                    .expect("validated"),
            }
        }
    };
    let probes = case
        .probes
        .iter()
        .map(|p| Probe {
            name: p.name.clone(),
            position: Vector::<D>::from_column_slice(&p.position),
        })
        .collect();
    Ok(Scene {
        name: case.case.name.clone(),
        particles,
        material_count,
        ghost_image,
        ghost_thermal,
        materials,
        spacing: dx,
        smoothing_length: case.smoothing_length(),
        kernel: case.resolution.kernel,
        conduction_form: case.conduction.form,
        conductivity_mean: case.conduction.conductivity_mean,
        regularisation: case.conduction.regularisation,
        domain_min: min,
        domain_max: max,
        end_time: case.time.end,
        diffusion_number: case.time.diffusion_number,
        fixed_dt: case.time.dt,
        probes,
        wall_layers: layers,
        reference,
        resolved_case: case.resolved_toml.clone(),
        moving: false,
    })
}
