//! Setup: case files to a validated, resolved scene and its initial state.
//!
//! Owns the case-file schema ([`case`]) and its validation, and resolves a case once
//! into an immutable [`Scene`] (what the run is: geometry, materials, walls, time
//! control, and the runtime physics models, [`model`]) and the initial [`Particles`]
//! (the state the run starts from, masses included). Nothing downstream sees a
//! case-file enum.
//!
//! The geometry ([`lattice`]): rectangles (boxes in 3D) filled on a lattice, regions
//! with their own material and initial temperature, and walls built from layers of
//! ghost particles at least one kernel support thick. Lattice particles sit at
//! `min + (k + ½) dx`, so the physical edge of the material lies half a spacing outside
//! the outermost particles, exactly where the exact solutions put it. Ghosts continue
//! the lattice outside each face; every ghost is the mirror image of one material
//! particle (reflection across each face it lies beyond), which is what a
//! fixed-temperature wall needs for its second-order mirrored temperature.

pub mod case;
pub mod hydrostatic;
pub mod lattice;
pub mod memory;
pub mod model;

/// Face names in index order 2 × axis + side (side 0: min, 1: max).
pub const FACE_NAMES: [&str; 6] = case::Walls::FACE_NAMES;

pub use case::Case;
pub use model::Model;
use sph_core::{OperatorStorage, Particles, Real, Space, Vector};
use sph_physics::Kernel;
use sph_physics::conduction::Conduction;
use sph_physics::walls::WallGhosts;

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
    /// Its point, or the points of its line, m.
    pub points: Vec<Vector<D>>,
    /// What it samples, in the case's order.
    pub quantities: Vec<case::ProbeQuantity>,
    /// A line of probes (`from`, `to`, `samples`) rather than a point.
    pub line: bool,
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

/// The steady-state test of `time.steady_*` (`sph_integrate::steady`): a drift test
/// between the window means of two consecutive windows.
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

/// How the run advances in time (`[time]`), resolved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeControl {
    /// End time, s.
    pub end: Real,
    /// C of the diffusion limit C h² ρ c / κ.
    pub diffusion_number: Real,
    /// `time.dt`, s, if the case fixes the step.
    pub fixed_dt: Option<Real>,
    /// Safety factor on a moving scene's limits (`time.safety`).
    pub safety: Real,
    /// Multiplies the controller's step (`time.step_factor`; 1 in production).
    pub step_factor: Real,
    /// Simulated time between diagnostics records, s.
    pub output_interval: Real,
    /// Simulated time between output frames, s (`time.frame_interval`).
    pub frame_interval: Real,
    /// Stop when steady (`time.steady_*`).
    pub steady: Option<SteadyTest>,
    /// The most steps the run may take (`time.max_steps`).
    pub max_steps: u64,
}

/// A validated, resolved scene: everything a run is, fixed before its first step.
#[derive(Clone, Debug)]
pub struct Scene<const D: usize> {
    pub name: String,
    /// The case after overrides, as TOML text.
    pub resolved_case: String,
    /// Particles `0..material_count` are material; the rest are wall ghosts.
    pub material_count: usize,
    pub materials: Vec<Material>,
    /// Lattice spacing dx, m.
    pub spacing: Real,
    pub kernel: Kernel<D>,
    /// The conduction settings of the case (form, pair conductivity, η²).
    pub conduction: Conduction,
    /// How a static scene holds its conduction operator (`conduction.operator`).
    pub operator_storage: OperatorStorage,
    /// Domain corners, m.
    pub domain_min: Vector<D>,
    pub domain_max: Vector<D>,
    /// Periodic axes and their periods.
    pub space: Space<D>,
    /// Ghost layers on each walled face.
    pub wall_layers: usize,
    /// Every ghost's conditions.
    pub walls: WallGhosts<D>,
    /// Temperature of each fixed-temperature face (indexed as [`FACE_NAMES`]), °C.
    pub face_temperature: [Option<Real>; 6],
    pub time: TimeControl,
    /// Pairs closer than this fraction of dx stop a moving run (`fluid.collapse_fraction`).
    pub collapse_fraction: Real,
    pub probes: Vec<Probe<D>>,
    pub reference: Reference,
    /// What moves the particles, if anything, with its terms.
    pub model: Model<D>,
}

impl<const D: usize> Scene<D> {
    pub fn ghost_count(&self) -> usize {
        self.walls.len()
    }

    pub fn moving(&self) -> bool {
        matches!(self.model, Model::Fluid(_))
    }

    /// The fluid model, if the scene moves.
    pub fn fluid(&self) -> Option<&sph_physics::FluidModel<D>> {
        match &self.model {
            Model::Fluid(f) => Some(f),
            Model::Static => None,
        }
    }

    /// Smoothing length h, m.
    pub fn smoothing_length(&self) -> Real {
        self.kernel.smoothing_length
    }
}

/// A resolved scene and the state it starts from.
#[derive(Clone, Debug)]
pub struct Setup<const D: usize> {
    pub scene: Scene<D>,
    pub particles: Particles<D>,
}

/// Builds the scene and initial particles of a validated case. `D` must equal
/// `case.case.dimension`.
pub fn build_scene<const D: usize>(case: &Case, file: &str) -> Result<Setup<D>, CaseError> {
    if case.case.dimension != D {
        return Err(CaseError::new(
            file,
            "case.dimension",
            format!("the scene builder was asked for {D}D but the case is {}D", case.case.dimension),
        ));
    }
    let min = Vector::<D>::from_column_slice(&case.domain.min);
    let max = Vector::<D>::from_column_slice(&case.domain.max);
    let periodic_axes = case.periodic_axes();
    let space = Space { min, length: max - min, periodic: std::array::from_fn(|a| periodic_axes[a]) };
    let materials = materials(case);
    let kernel = Kernel::<D>::new(case.resolution.kernel, case.smoothing_length());
    let lattice = lattice::Lattice::<D>::new(case);
    let (mut particles, cells) = lattice.material_particles(case, &materials);
    let material_count = particles.len();
    let walls = lattice.ghosts(case, &materials, &cells, &mut particles);
    let model = model::resolve(case, &kernel, space, &materials, &walls, &mut particles);
    particles.shrink_to_fit();
    let conduction = Conduction {
        form: case.conduction.form,
        mean: case.conduction.conductivity_mean,
        regularisation: case.conduction.regularisation,
    };
    let scene = Scene {
        name: case.case.name.clone(),
        resolved_case: case.resolved_toml.clone(),
        material_count,
        spacing: case.resolution.spacing,
        kernel,
        conduction,
        operator_storage: case.conduction.operator.unwrap_or_default(),
        domain_min: min,
        domain_max: max,
        space,
        wall_layers: case.wall_layers(),
        face_temperature: std::array::from_fn(|f| {
            (f / 2 < D).then(|| case.walls.face(f / 2, f % 2).and_then(|w| w.temperature)).flatten()
        }),
        time: time_control(case),
        collapse_fraction: case.fluid.as_ref().map_or(0.0, |f| f.collapse_fraction),
        probes: case
            .probes
            .iter()
            .map(|p| Probe {
                name: p.name.clone(),
                points: p.points().iter().map(|x| Vector::<D>::from_column_slice(x)).collect(),
                quantities: p.quantities.clone(),
                line: p.position.is_none(),
            })
            .collect(),
        reference: reference(case, &materials),
        walls,
        materials,
        model,
    };
    Ok(Setup { scene, particles })
}

fn materials(case: &Case) -> Vec<Material> {
    case.materials
        .iter()
        .map(|m| Material {
            name: m.name.clone(),
            density: m.density,
            heat_capacity: m.heat_capacity,
            thermal_conductivity: m.thermal_conductivity,
            viscosity: m.viscosity,
        })
        .collect()
}

/// `[time]` with its defaults: records every end/100, frames at every record for
/// moving scenes and every end/10 for conduction-only ones (their steps are too cheap
/// for a frame each), the steady window end/10.
fn time_control(case: &Case) -> TimeControl {
    let t = &case.time;
    let every = t.output_interval.unwrap_or(t.end / 100.0);
    TimeControl {
        end: t.end,
        diffusion_number: t.diffusion_number,
        fixed_dt: t.dt,
        safety: t.safety,
        step_factor: t.step_factor,
        output_interval: every,
        frame_interval: t.frame_interval.unwrap_or(if case.fluid.is_some() { every } else { every.max(t.end / 10.0) }),
        steady: t.steady_tolerance.map(|tolerance| SteadyTest {
            tolerance,
            window: t.steady_window.unwrap_or(t.end / 10.0),
            kinetic_energy_tolerance: t.steady_kinetic_energy_tolerance,
        }),
        max_steps: t.max_steps,
    }
}

fn reference(case: &Case, materials: &[Material]) -> Reference {
    let default_material = case.material_index(&case.initial.material).expect("validated");
    let wall = |side| case.walls.face(0, side).and_then(|f| f.temperature).expect("validated");
    match case.reference.solution {
        case::ReferenceSolution::None => Reference::None,
        case::ReferenceSolution::FixedEdgeBox => Reference::FixedEdgeBox {
            initial: case.initial.temperature,
            wall: wall(0),
            diffusivity: materials[default_material].diffusivity(),
        },
        case::ReferenceSolution::SteadyTwoMaterialBar => {
            let region = &case.regions[0];
            let right = case.material_index(region.material.as_deref().expect("validated")).expect("validated");
            Reference::SteadyTwoMaterialBar {
                x_interface: region.min[0],
                kappa_left: materials[default_material].thermal_conductivity,
                kappa_right: materials[right].thermal_conductivity,
                t_left: wall(0),
                t_right: wall(1),
            }
        }
    }
}
