//! The case file: its TOML schema, `--set` overrides and validation.
//!
//! Every key is documented with its unit in `cases/README.md`. Parsing goes
//! TOML text → table → overrides applied → typed [`Case`] (unknown and missing
//! keys refused, with the key path) → [`Case::validate`] (impossible values
//! refused). No input makes this panic.

use std::path::Path;

use serde::Deserialize;
use sph_core::{ConductionForm, ConductivityMean, KernelChoice, OperatorStorage, Real, ThermalExpansion};

use crate::CaseError;

/// Default cap on the particle count, so a typo in the spacing cannot exhaust memory.
pub const DEFAULT_MAX_PARTICLES: usize = 20_000_000;

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    pub case: CaseInfo,
    pub domain: Domain,
    pub resolution: Resolution,
    #[serde(rename = "material")]
    pub materials: Vec<MaterialSpec>,
    pub initial: Initial,
    #[serde(default, rename = "region")]
    pub regions: Vec<RegionSpec>,
    pub walls: Walls,
    #[serde(default)]
    pub conduction: Conduction,
    pub time: Time,
    #[serde(default, rename = "probe")]
    pub probes: Vec<ProbeSpec>,
    #[serde(default)]
    pub reference: Reference,
    /// Fluid motion; without it nothing moves (pure conduction).
    pub fluid: Option<Fluid>,
    /// The case as resolved after `--set` overrides, as TOML text (run metadata).
    #[serde(skip)]
    pub resolved_toml: String,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseInfo {
    /// Short name, used in summaries and reports.
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Spatial dimension: 2 or 3.
    pub dimension: usize,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Lower corner of the material block, m.
    pub min: Vec<Real>,
    /// Upper corner of the material block, m.
    pub max: Vec<Real>,
    /// Lower corner of the part filled with particles at t = 0, m (default: `min`).
    pub fill_min: Option<Vec<Real>>,
    /// Upper corner of the part filled with particles at t = 0, m (default: `max`).
    pub fill_max: Option<Vec<Real>>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Resolution {
    /// Lattice spacing dx, m.
    pub spacing: Real,
    /// Smoothing length over spacing, h/dx.
    #[serde(default = "default_smoothing_ratio")]
    pub smoothing_length_ratio: Real,
    #[serde(default = "default_kernel")]
    pub kernel: KernelChoice,
    /// Refuse scenes with more particles than this (material plus wall).
    #[serde(default = "default_max_particles")]
    pub max_particles: usize,
    /// Verlet skin of moving scenes' neighbour lists, as a fraction of the kernel
    /// support: lists hold the pairs within (1 + skin) × support and are rebuilt once a
    /// particle has moved half the skin. Results do not depend on it (lists are in
    /// index order and pairs beyond the support are skipped); only speed does.
    #[serde(default = "default_neighbour_skin")]
    pub neighbour_skin: Real,
}

fn default_smoothing_ratio() -> Real {
    1.5
}
/// The cubic spline: on the plate at h = 1.5 dx it has the quintic's lattice factor
/// (0.99983 against 0.99985) with under half its neighbours, and lower probe and L2
/// errors at every spacing (`cargo xtask chart`, the Pareto front).
fn default_kernel() -> KernelChoice {
    KernelChoice::CubicSpline
}
fn default_max_particles() -> usize {
    DEFAULT_MAX_PARTICLES
}
fn default_neighbour_skin() -> Real {
    0.1
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    pub name: String,
    /// kg/m³.
    pub density: Real,
    /// J/(kg °C).
    pub heat_capacity: Real,
    /// W/(m °C).
    pub thermal_conductivity: Real,
    /// Dynamic viscosity μ, Pa s (fluids only; default 0).
    #[serde(default)]
    pub viscosity: Real,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// Material of every particle not inside a region.
    pub material: String,
    /// Initial temperature, °C, of every particle not inside a region (at `domain.min`
    /// when a gradient is given).
    pub temperature: Real,
    /// Initial temperature gradient, °C/m: T = temperature + gradient · (x − domain.min)
    /// outside regions (default: uniform). A linear conduction profile shortens the
    /// approach to a steady convective state.
    pub temperature_gradient: Option<Vec<Real>>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    /// Lower corner, m.
    pub min: Vec<Real>,
    /// Upper corner, m.
    pub max: Vec<Real>,
    /// Material inside the region (default: keep the initial material).
    pub material: Option<String>,
    /// Initial temperature inside the region, °C (default: keep).
    pub temperature: Option<Real>,
    /// Initial velocity inside the region, m/s (fluids; default: keep).
    pub velocity: Option<Vec<Real>>,
}

/// Thermal condition on one face of the domain.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Thermal {
    /// Held at `temperature`; ghosts mirror the material (T_g = 2 T_wall − T_image).
    FixedTemperature,
    /// No heat flux: ghosts have κ = 0, so eq. 5 gives zero pair conductivity.
    Adiabatic,
}

/// Velocity condition of a wall on the fluid.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Slip {
    /// Ghosts carry 2 v_wall − ṽ_fluid in the viscous term (Adami et al. 2012).
    #[default]
    NoSlip,
    /// Ghosts take no part in the viscous term.
    FreeSlip,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Face {
    pub thermal: Thermal,
    /// Wall temperature, °C; required for `fixed_temperature`, refused otherwise.
    pub temperature: Option<Real>,
    /// Velocity condition (fluids): `no_slip` (default) or `free_slip`.
    #[serde(default)]
    pub velocity: Slip,
    /// Tangential velocity of a sliding wall (a lid), m/s (default: at rest).
    pub wall_velocity: Option<Vec<Real>>,
}

/// How fixed-temperature ghosts carry the wall temperature.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum GhostTemperature {
    /// T_g = 2 T_wall − T_image: the wall value sits on the edge to second order.
    #[default]
    Mirrored,
    /// T_g = T_wall: a first-order boundary, kept to show the difference.
    Held,
}

/// How ghosts of an adiabatic face stop the heat flux.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum AdiabaticGhosts {
    /// κ_g = 0, so the harmonic mean (paper eq. 5) of every wall pair vanishes. Simple
    /// and exactly adiabatic, but particles beside the wall lose the ghost part of their
    /// support for heat flowing along it: a first-order deficit (Nu 2 % low at 40 rows).
    #[default]
    ZeroConductivity,
    /// T_g = T(mirror point), κ_g = κ: zero normal gradient to second order with the full
    /// support for heat flowing along the wall (adiabatic to discretisation error; the
    /// small net flux is booked as wall heat).
    Mirrored,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Walls {
    /// Ghost layers; default: enough to cover one kernel support.
    pub layers: Option<usize>,
    /// Mirrored (default) or held ghost temperatures on fixed-temperature faces.
    #[serde(default)]
    pub ghost_temperature: GhostTemperature,
    /// How adiabatic faces cut the heat flux: κ = 0 ghosts (default, paper eq. 5) or
    /// mirrored temperatures.
    #[serde(default)]
    pub adiabatic_ghosts: AdiabaticGhosts,
    /// Periodic axes ("x", "y", "z"): no walls there, particles wrap around.
    #[serde(default)]
    pub periodic: Vec<String>,
    pub x_min: Option<Face>,
    pub x_max: Option<Face>,
    pub y_min: Option<Face>,
    pub y_max: Option<Face>,
    pub z_min: Option<Face>,
    pub z_max: Option<Face>,
}

impl Walls {
    pub const FACE_NAMES: [&'static str; 6] = ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"];

    /// Face by axis and side (0 = min, 1 = max).
    pub fn face(&self, axis: usize, side: usize) -> Option<&Face> {
        match (axis, side) {
            (0, 0) => self.x_min.as_ref(),
            (0, 1) => self.x_max.as_ref(),
            (1, 0) => self.y_min.as_ref(),
            (1, 1) => self.y_max.as_ref(),
            (2, 0) => self.z_min.as_ref(),
            (2, 1) => self.z_max.as_ref(),
            _ => None,
        }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Conduction {
    #[serde(default = "default_form")]
    pub form: ConductionForm,
    #[serde(default = "default_mean")]
    pub conductivity_mean: ConductivityMean,
    /// η²/h² in the denominator |r|² + η² of eqs. 6-7; 0 by default (see cases/README.md).
    #[serde(default)]
    pub regularisation: Real,
    /// A static scene's C_ij stored (default) or computed at every step; refused with a
    /// fluid, which computes its coefficients in its interaction pass anyway.
    #[serde(default)]
    pub operator: Option<OperatorStorage>,
}

impl Default for Conduction {
    fn default() -> Self {
        Conduction { form: default_form(), conductivity_mean: default_mean(), regularisation: 0.0, operator: None }
    }
}
fn default_form() -> ConductionForm {
    ConductionForm::Nform
}
fn default_mean() -> ConductivityMean {
    ConductivityMean::Harmonic
}

/// The equation of state (paper eqs. 8-10); ρ0 is each material's density.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum EquationOfStateSpec {
    /// Morris (2000), eq. 8: p = c0² (ρ − ρ0) + p_b.
    Linear {
        /// c0, m/s.
        sound_speed: Real,
        /// p_b, Pa.
        #[serde(default)]
        background_pressure: Real,
    },
    /// Monaghan (1994), eq. 9: p = ρ0 c0²/γ ((ρ/ρ0)^γ − 1) + p_b.
    Tait {
        sound_speed: Real,
        #[serde(default = "default_gamma")]
        gamma: Real,
        #[serde(default)]
        background_pressure: Real,
    },
    /// Peacock & Holmes, paper eq. 10: p = c0² T (ρ/ρ0)^γ with T in °C; every
    /// temperature of the case must be above 0 °C.
    Temperature {
        /// c0² of eq. 10, Pa/°C (the paper's "constant without direct physical significance").
        coefficient: Real,
        #[serde(default = "default_eq10_gamma")]
        gamma: Real,
    },
}

fn default_gamma() -> Real {
    7.0
}
fn default_eq10_gamma() -> Real {
    1.0
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    pub equation_of_state: EquationOfStateSpec,
    /// Body acceleration (gravity, or a driving force per unit mass), m/s².
    pub gravity: Vec<Real>,
    /// Initial velocity of every fluid particle, m/s (default: at rest).
    pub initial_velocity: Option<Vec<Real>>,
    /// Free surfaces: negative pressures are clamped to zero (no tension at a surface).
    #[serde(default)]
    pub free_surface: bool,
    /// The discrete pressure gradient: `symmetric` (Hu & Adams 2006; conserves momentum
    /// and energy) or `renormalised` (Bonet & Lok 1999; exact for a linear pressure
    /// field, for buoyancy from the equation of state; pair it with particle shifting).
    #[serde(default)]
    pub pressure_gradient: PressureGradient,
    /// How number density is found: `summation` (n_i = Σ_j W_ij) or `continuity`
    /// (dn_i/dt = Σ_j v_ij·∇_i W_ij from the lattice value; for free surfaces).
    #[serde(default)]
    pub density: DensityModel,
    /// δ of the density diffusion of Molteni & Colagrossi (2009) in the continuity
    /// equation (continuity density, linear or Tait EOS; default: off). 0.1 is theirs.
    pub density_diffusion: Option<Real>,
    /// `original` (Molteni & Colagrossi 2009) or `renormalised` (Antuono et al. 2010:
    /// the first-order part of the density difference subtracted, so that a hydrostatic
    /// column diffuses nothing).
    #[serde(default)]
    pub density_diffusion_form: DensityDiffusionForm,
    /// A of the particle shifting δr = −A h U dt ∇C (Lind et al. 2012; Skillen et al.
    /// 2013), with a free-surface band that shifts only along the surface (default:
    /// off; 0 is off).
    pub particle_shifting: Option<Real>,
    /// η²/h² of the viscous denominator |r|² + η² (Morris et al. 1997: 0.01).
    #[serde(default = "default_viscous_regularisation")]
    pub viscosity_regularisation: Real,
    /// Add the viscous dissipation to the particles' internal energy.
    #[serde(default = "default_true")]
    pub viscous_heating: bool,
    /// Monaghan's (1992) artificial viscosity α between fluid particles (0: off).
    #[serde(default)]
    pub artificial_viscosity: Real,
    /// With it, α varies per particle between `artificial_viscosity` and this value
    /// (Morris & Monaghan 1997 switch); without it (or 0) α is constant.
    pub artificial_viscosity_max: Option<Real>,
    /// A pair closer than this fraction of dx stops the run as `collapsed` (0: never).
    #[serde(default = "default_collapse_fraction")]
    pub collapse_fraction: Real,
    /// Thermal buoyancy (default: none beyond what the EOS itself implies).
    pub buoyancy: Option<Buoyancy>,
    /// Start in hydrostatic balance: equal masses on a lattice compressed to the
    /// column's density ρ ∝ exp(g·x/c0²) (times ρ_ref(T)/ρ0 under EOS-driven
    /// buoyancy), the same total mass, so the summation density already carries the
    /// column's weight (linear or Tait EOS; default false: the lattice starts at ρ0
    /// and settles through acoustic waves). See [`crate::hydrostatic`].
    #[serde(default)]
    pub hydrostatic_start: bool,
}

/// The discrete pressure gradient of the pressure force (`fluid.pressure_gradient`).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PressureGradient {
    /// −Σ_j (p_i/n_i² + p_j/n_j²) ∇_i W_ij.
    #[default]
    Symmetric,
    /// −V_i L_i Σ_j (p_j − p_i) ∇_i W_ij V_j.
    Renormalised,
}

/// The form of the δ-SPH density diffusion (`fluid.density_diffusion_form`).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum DensityDiffusionForm {
    /// Molteni & Colagrossi (2009).
    #[default]
    Original,
    /// Antuono et al. (2010), with the renormalised density gradient.
    Renormalised,
}

/// Which term turns temperature into buoyancy (cases/README.md, "Cavity").
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum BuoyancyModel {
    /// Body force g (1 − β (T − T0)) per unit mass; the EOS keeps ρ near ρ0.
    Boussinesq,
    /// Gravity on the true mass; the EOS reference density is ρ0 (1 − β (T − T0)).
    EquationOfState,
}

/// `[fluid.buoyancy]`: thermal expansion ρ(T) = ρ0 (1 − β (T − T0)).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Buoyancy {
    pub model: BuoyancyModel,
    /// β, 1/°C.
    pub expansion_coefficient: Real,
    /// T0, °C: the temperature at which ρ = ρ0 (the body force is g).
    pub reference_temperature: Real,
    /// Boussinesq only: drop the uniform part g of the body force, leaving −g β (T − T0),
    /// i.e. solve for the reduced pressure p − ρ0 g·x. The column's weight is then
    /// carried by no density gradient, so the sound speed needs only to hold the buoyancy
    /// pressures ρ0 g β ΔT L, not ρ0 g L (default false: the full g (1 − β (T − T0))).
    #[serde(default)]
    pub reduced_pressure: bool,
}

impl Buoyancy {
    /// β and T0 as the one formula ρ_ref(T)/ρ0 = 1 − β (T − T0) that setup and physics share.
    pub fn expansion(&self) -> ThermalExpansion {
        ThermalExpansion { coefficient: self.expansion_coefficient, reference_temperature: self.reference_temperature }
    }

    /// The thermal expansion of the EOS reference density: this one under the EOS-driven
    /// model, none under Boussinesq (which scales the body force instead).
    pub fn eos_expansion(&self) -> Option<ThermalExpansion> {
        (self.model == BuoyancyModel::EquationOfState).then(|| self.expansion())
    }
}

fn default_collapse_fraction() -> Real {
    0.1
}

/// How the number density is obtained.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum DensityModel {
    /// n_i = Σ_j W_ij: exact mass bookkeeping, but deficient where a free surface cuts the support.
    #[default]
    Summation,
    /// dn_i/dt = Σ_j (v_i − v_j)·∇_i W_ij, starting from the lattice's n0: no surface deficit.
    Continuity,
}

fn default_viscous_regularisation() -> Real {
    0.01
}
fn default_true() -> bool {
    true
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Time {
    /// Simulated end time, s.
    pub end: Real,
    /// C in the diffusion limit dt = C h² ρ c / κ.
    #[serde(default = "default_diffusion_number")]
    pub diffusion_number: Real,
    /// Fixed time step, s; overrides the limits.
    pub dt: Option<Real>,
    /// Safety factor multiplying the smallest limit (moving scenes).
    #[serde(default = "default_safety")]
    pub safety: Real,
    /// Multiplies the step the controller chooses, beyond its limits: for stability
    /// studies (`cargo xtask verify`, section "failure"), not for production runs.
    #[serde(default = "default_step_factor")]
    pub step_factor: Real,
    /// Simulated time between diagnostics records, s; default: a hundredth of the end time.
    pub output_interval: Option<Real>,
    /// Simulated time between frames of the MCAP output (particles and full state), s;
    /// frames are written at diagnostics records once this much time has passed.
    /// Default: every record for moving scenes; a tenth of the end time for static
    /// (conduction-only) scenes, whose steps are so cheap that a frame per record would
    /// cost more than the run.
    pub frame_interval: Option<Real>,
    /// Stop before `end` once the run is steady: the mean of every fixed-temperature
    /// face's Nusselt number (without such a face: the kinetic energy) over the last
    /// `steady_window` s of diagnostics records differs from its mean over the window
    /// before by less than this fraction (default: run to `end`).
    pub steady_tolerance: Option<Real>,
    /// The window of that test, s (default: a tenth of `end`).
    pub steady_window: Option<Real>,
    /// With `steady_tolerance`: the kinetic energy's window means must also differ by
    /// less than this fraction (default: not tested where a face has a Nusselt number).
    pub steady_kinetic_energy_tolerance: Option<Real>,
    /// The most steps a run may take: a case whose step estimate is larger is refused
    /// before it starts, and a run that gets there stops (`step_limit`). A guard
    /// against a time step that would never reach `end` (default 100,000,000).
    #[serde(default = "default_max_steps")]
    pub max_steps: u64,
}

fn default_max_steps() -> u64 {
    100_000_000
}

fn default_safety() -> Real {
    1.0
}
fn default_step_factor() -> Real {
    1.0
}

fn default_diffusion_number() -> Real {
    0.1
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeSpec {
    pub name: String,
    /// A point probe, m.
    pub position: Option<Vec<Real>>,
    /// A line of probes: `samples` points evenly spaced from `from` to `to` (both
    /// included), m.
    pub from: Option<Vec<Real>>,
    pub to: Option<Vec<Real>>,
    pub samples: Option<usize>,
    /// What it samples (default: temperature); velocity, pressure and density are
    /// for `[fluid]` cases.
    #[serde(default = "default_quantities")]
    pub quantities: Vec<ProbeQuantity>,
}

/// The most samples a line of probes takes.
pub const MAX_PROBE_SAMPLES: usize = 10_000;

/// The most diagnostics records (and so frames, which are written at records) a run
/// keeps: records are held in memory for the summary, a few hundred bytes each.
pub const MAX_RECORDS: usize = 1_000_000;

fn default_quantities() -> Vec<ProbeQuantity> {
    vec![ProbeQuantity::Temperature]
}

/// A field a probe samples.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum ProbeQuantity {
    /// °C.
    Temperature,
    /// m/s, one value per axis (`velocity_x`, `velocity_y`, `velocity_z`).
    Velocity,
    /// Pa.
    Pressure,
    /// kg/m^D (2D: kg/m²).
    Density,
}

impl ProbeQuantity {
    pub fn name(self) -> &'static str {
        match self {
            ProbeQuantity::Temperature => "temperature",
            ProbeQuantity::Velocity => "velocity",
            ProbeQuantity::Pressure => "pressure",
            ProbeQuantity::Density => "density",
        }
    }
}

impl ProbeSpec {
    /// Where it samples: its point, or the points of its line, m.
    pub fn points(&self) -> Vec<Vec<Real>> {
        match (&self.position, &self.from, &self.to, self.samples) {
            (Some(p), ..) => vec![p.clone()],
            (None, Some(a), Some(b), Some(n)) => (0..n)
                .map(|k| {
                    let s = k as Real / (n - 1) as Real;
                    a.iter().zip(b).map(|(x, y)| x + s * (y - x)).collect()
                })
                .collect(),
            _ => Vec::new(),
        }
    }
}

/// Exact solution the probes are compared with.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceSolution {
    /// No exact solution: probe reference and error are null.
    #[default]
    None,
    /// Rectangle (box in 3D) at a uniform initial temperature with every face
    /// held at one temperature: product of 1D Fourier series.
    FixedEdgeBox,
    /// Steady profile of a bar of two materials along x, x faces fixed, other faces adiabatic.
    SteadyTwoMaterialBar,
}

#[derive(Clone, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    #[serde(default)]
    pub solution: ReferenceSolution,
}

impl Case {
    /// Reads, overrides and validates a case file.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Case, CaseError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| CaseError::new(&file, "", format!("cannot read the file: {e}")))?;
        Case::from_toml(&text, &file, overrides)
    }

    /// Parses case text; `file` names the source in errors.
    pub fn from_toml(text: &str, file: &str, overrides: &[String]) -> Result<Case, CaseError> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            CaseError::new(file, "", format!("invalid TOML: {}", e.message().trim())).with_span(text, e.span())
        })?;
        let mut root = toml::Value::Table(table);
        for assignment in overrides {
            apply_override(&mut root, assignment)
                .map_err(|(key, reason)| CaseError::new(file, &key, format!("in --set {assignment}: {reason}")))?;
        }
        let resolved_toml = toml::to_string(&root).unwrap_or_default();
        let mut case: Case = serde_path_to_error::deserialize(root).map_err(|e| {
            let key = e.path().to_string();
            let key = if key == "." { String::new() } else { key };
            CaseError::new(file, &key, e.into_inner().to_string())
        })?;
        case.validate(file)?;
        case.resolved_toml = resolved_toml;
        Ok(case)
    }

    /// Smoothing length h, m.
    pub fn smoothing_length(&self) -> Real {
        self.resolution.spacing * self.resolution.smoothing_length_ratio
    }

    /// Kernel support radius, m.
    pub fn support_radius(&self) -> Real {
        self.smoothing_length() * self.resolution.kernel.support_factor()
    }

    /// Wall ghost layers: as given, or the fewest that cover one kernel support.
    pub fn wall_layers(&self) -> usize {
        self.walls.layers.unwrap_or_else(|| {
            // Small tolerance so that a support of exactly k spacings needs k layers.
            (self.support_radius() / self.resolution.spacing - 1e-9).ceil().max(1.0) as usize
        })
    }

    /// Lattice cells per axis.
    pub fn cells_per_axis(&self) -> Vec<usize> {
        (0..self.case.dimension)
            .map(|a| ((self.domain.max[a] - self.domain.min[a]) / self.resolution.spacing).round() as usize)
            .collect()
    }

    /// The box filled with particles at t = 0.
    pub fn fill_box(&self) -> (Vec<Real>, Vec<Real>) {
        (
            self.domain.fill_min.clone().unwrap_or_else(|| self.domain.min.clone()),
            self.domain.fill_max.clone().unwrap_or_else(|| self.domain.max.clone()),
        )
    }

    fn axis_index(&self, name: &str) -> Option<usize> {
        ["x", "y", "z"].iter().position(|a| *a == name)
    }

    /// Which axes are periodic.
    pub fn periodic_axes(&self) -> [bool; 3] {
        let mut p = [false; 3];
        for name in &self.walls.periodic {
            if let Some(a) = self.axis_index(name) {
                p[a] = true;
            }
        }
        p
    }

    pub fn material_index(&self, name: &str) -> Option<usize> {
        self.materials.iter().position(|m| m.name == name)
    }

    /// Checks every value a scene depends on, section by section. Errors name the key.
    pub fn validate(&self, file: &str) -> Result<(), CaseError> {
        self.validate_domain(file)?;
        self.validate_lattice(file)?;
        self.validate_materials(file)?;
        self.validate_initial(file)?;
        self.validate_walls(file)?;
        self.validate_fluid(file)?;
        self.validate_time(file)?;
        self.validate_probes(file)?;
        self.validate_reference(file)
    }

    /// The dimension, name, spacing, smoothing length, skin, domain and fill box.
    fn validate_domain(&self, file: &str) -> Result<(), CaseError> {
        let err = |key: &str, reason: String| Err(CaseError::new(file, key, reason));
        let d = self.case.dimension;
        if d != 2 && d != 3 {
            return err("case.dimension", format!("must be 2 or 3, got {d}"));
        }
        if self.case.name.trim().is_empty() {
            return err("case.name", "must not be empty".into());
        }
        check_point(file, "domain.min", &self.domain.min, d)?;
        check_point(file, "domain.max", &self.domain.max, d)?;
        let dx = self.resolution.spacing;
        if !(dx.is_finite() && dx > 0.0) {
            return err("resolution.spacing", format!("must be a positive length in m, got {dx}"));
        }
        let ratio = self.resolution.smoothing_length_ratio;
        if !(ratio.is_finite() && (0.5..=4.0).contains(&ratio)) {
            return err("resolution.smoothing_length_ratio", format!("h/dx must lie in [0.5, 4], got {ratio}"));
        }
        let skin = self.resolution.neighbour_skin;
        if !(skin.is_finite() && (0.0..=1.0).contains(&skin)) {
            return err(
                "resolution.neighbour_skin",
                format!("must lie in [0, 1] (a fraction of the kernel support), got {skin}"),
            );
        }
        self.check_representable(file)?;
        for a in 0..d {
            let length = self.domain.max[a] - self.domain.min[a];
            let axis = ["x", "y", "z"][a];
            if length.is_nan() || length <= 0.0 {
                return err("domain.max", format!("must exceed domain.min along {axis}"));
            }
            if length < dx {
                return err(
                    "resolution.spacing",
                    format!("the domain is {length} m along {axis}, smaller than the spacing {dx} m"),
                );
            }
            let cells = length / dx;
            if (cells - cells.round()).abs() > 1e-6 * cells.max(1.0) {
                return err(
                    "resolution.spacing",
                    format!(
                        "the domain length {length} m along {axis} is not a whole number of spacings ({cells:.4}); \
                         the lattice must end exactly on the domain edge, where the walls sit"
                    ),
                );
            }
        }
        for (key, corner) in [("domain.fill_min", &self.domain.fill_min), ("domain.fill_max", &self.domain.fill_max)] {
            if let Some(c) = corner {
                check_point(file, key, c, d)?;
                for a in 0..d {
                    let cells = (c[a] - self.domain.min[a]) / dx;
                    if c[a] < self.domain.min[a] - 1e-12 || c[a] > self.domain.max[a] + 1e-12 {
                        return err(key, format!("{:?} m lies outside the domain", c));
                    }
                    if (cells - cells.round()).abs() > 1e-6 * cells.max(1.0) {
                        return err(key, "must lie a whole number of spacings from domain.min".into());
                    }
                }
            }
        }
        let (fill_min, fill_max) = self.fill_box();
        if (0..d).any(|a| fill_max[a] - fill_min[a] < dx * (1.0 - 1e-9)) {
            return err("domain.fill_max", "the filled box must span at least one spacing on every axis".into());
        }
        Ok(())
    }

    /// Periodic axes, wall layers and the particle count.
    /// Refuses scales that f64 cannot compute with: a kernel support that holds no
    /// neighbour, a smoothing length whose kernel gradient (∝ h^-(D+1), squared
    /// distances ∝ h²) over- or underflows, lengths whose squares overflow, and a
    /// spacing too fine for the coordinates' own precision.
    fn check_representable(&self, file: &str) -> Result<(), CaseError> {
        let err = |key: &str, reason: String| Err(CaseError::new(file, key, reason));
        let d = self.case.dimension as i32;
        let (dx, h, support) = (self.resolution.spacing, self.smoothing_length(), self.support_radius());
        if support <= dx * (1.0 + 1e-9) {
            return err(
                "resolution.smoothing_length_ratio",
                format!(
                    "the {} kernel's support is {:.3} spacings at h/dx = {}: no neighbour lies inside it; \
                     raise the ratio",
                    self.resolution.kernel.name(),
                    support / dx,
                    self.resolution.smoothing_length_ratio
                ),
            );
        }
        // The widest quantities of a step: h^(D+2) (kernel gradients over distances,
        // the conduction operator) and its inverse, and the squared domain diagonal.
        let widest = h.powi(d + 2);
        if !(widest.is_normal() && widest.recip().is_finite()) {
            return err(
                "resolution.spacing",
                format!(
                    "{dx:e} m cannot be computed with in double precision: the kernel gradients need \
                     h^{} = {widest:e} m^{} and its inverse, and one of them {} f64",
                    d + 2,
                    d + 2,
                    if h < 1.0 { "underflows" } else { "overflows" }
                ),
            );
        }
        let extent =
            (0..d as usize).map(|a| self.domain.min[a].abs().max(self.domain.max[a].abs())).fold(0.0, Real::max);
        if !(extent * extent * Real::from(d)).is_finite() {
            return err(
                "domain.max",
                format!("coordinates of {extent:e} m overflow when squared; use smaller lengths"),
            );
        }
        // Positions carry 16 digits: a lattice finer than 1e-9 of the coordinates
        // would lose the spacing in rounding (neighbour distances, cell indices).
        if extent > 1e9 * dx {
            return err(
                "resolution.spacing",
                format!(
                    "{dx:e} m is below 1e-9 of the coordinates ({extent:e} m): double precision cannot \
                     resolve it there; move the domain towards the origin or coarsen the spacing"
                ),
            );
        }
        Ok(())
    }

    fn validate_lattice(&self, file: &str) -> Result<(), CaseError> {
        let err = |key: &str, reason: String| Err(CaseError::new(file, key, reason));
        let d = self.case.dimension;
        let dx = self.resolution.spacing;
        for name in &self.walls.periodic {
            match self.axis_index(name) {
                Some(a) if a < d => {
                    if self.walls.face(a, 0).is_some() || self.walls.face(a, 1).is_some() {
                        return err(
                            "walls.periodic",
                            format!("axis {name} is periodic, so it takes no x_min/x_max-style faces"),
                        );
                    }
                    let period = self.domain.max[a] - self.domain.min[a];
                    if period < 3.0 * self.support_radius() {
                        return err(
                            "walls.periodic",
                            format!(
                                "the period along {name} ({period} m) must hold three kernel supports ({:.4e} m)",
                                3.0 * self.support_radius()
                            ),
                        );
                    }
                }
                _ => return err("walls.periodic", format!("`{name}` is not an axis of a {d}D case (x, y or z)")),
            }
        }
        let layers = self.wall_layers();
        let needed = (self.support_radius() / dx - 1e-9).ceil() as usize;
        if layers < needed {
            return err(
                "walls.layers",
                format!(
                    "{layers} layers of {dx} m are thinner than the kernel support {:.6} m; need at least {needed}",
                    self.support_radius()
                ),
            );
        }
        let cells = self.cells_per_axis();
        let periodic = self.periodic_axes();
        for (a, &n) in cells.iter().enumerate() {
            if n < layers && !periodic[a] {
                return err(
                    "resolution.spacing",
                    format!(
                        "only {n} particles along {} but walls need {layers} layers of mirror images inside the domain; refine the spacing",
                        ["x", "y", "z"][a]
                    ),
                );
            }
        }
        let material_count: f64 = cells.iter().map(|&n| n as f64).product();
        let total: f64 =
            cells.iter().enumerate().map(|(a, &n)| (n + if periodic[a] { 0 } else { 2 * layers }) as f64).product();
        if total > self.resolution.max_particles as f64 {
            return err(
                "resolution.spacing",
                format!(
                    "the scene would hold {total:.3e} particles ({material_count:.3e} material), above resolution.max_particles = {}",
                    self.resolution.max_particles
                ),
            );
        }

        Ok(())
    }

    /// Every material's constants.
    fn validate_materials(&self, file: &str) -> Result<(), CaseError> {
        let err = |key: &str, reason: String| Err(CaseError::new(file, key, reason));
        if self.materials.is_empty() {
            return err("material", "at least one [[material]] is required".into());
        }
        if self.materials.len() > u16::MAX as usize {
            return err("material", "too many materials".into());
        }
        for (k, m) in self.materials.iter().enumerate() {
            let key = |f: &str| format!("material[{k}].{f}");
            if m.name.trim().is_empty() {
                return err(&key("name"), "must not be empty".into());
            }
            if self.materials[..k].iter().any(|o| o.name == m.name) {
                return err(&key("name"), format!("material `{}` is defined twice", m.name));
            }
            if !(m.density.is_finite() && m.density > 0.0) {
                return err(&key("density"), format!("must be positive (kg/m³), got {}", m.density));
            }
            if !(m.heat_capacity.is_finite() && m.heat_capacity > 0.0) {
                return err(&key("heat_capacity"), format!("must be positive (J/(kg °C)), got {}", m.heat_capacity));
            }
            if !(m.thermal_conductivity.is_finite() && m.thermal_conductivity >= 0.0) {
                return err(
                    &key("thermal_conductivity"),
                    format!("must be zero or positive (W/(m °C)), got {}", m.thermal_conductivity),
                );
            }
        }
        Ok(())
    }

    /// The initial state and the regions.
    fn validate_initial(&self, file: &str) -> Result<(), CaseError> {
        let err = |key: &str, reason: String| Err(CaseError::new(file, key, reason));
        let d = self.case.dimension;
        if self.material_index(&self.initial.material).is_none() {
            return err("initial.material", format!("no [[material]] is named `{}`", self.initial.material));
        }
        check_temperature(file, "initial.temperature", self.initial.temperature)?;
        if let Some(g) = &self.initial.temperature_gradient {
            check_point(file, "initial.temperature_gradient", g, d)?;
            for (key, t) in self.case_temperatures() {
                check_temperature(file, &key, t)?;
            }
        }
        for (k, r) in self.regions.iter().enumerate() {
            check_point(file, &format!("region[{k}].min"), &r.min, d)?;
            check_point(file, &format!("region[{k}].max"), &r.max, d)?;
            if (0..d).any(|a| r.max[a] <= r.min[a]) {
                return err(&format!("region[{k}].max"), "must exceed region.min on every axis".into());
            }
            self.check_region_holds_particles(file, k, r)?;
            if let Some(name) = &r.material
                && self.material_index(name).is_none()
            {
                return err(&format!("region[{k}].material"), format!("no [[material]] is named `{name}`"));
            }
            if let Some(t) = r.temperature {
                check_temperature(file, &format!("region[{k}].temperature"), t)?;
            }
            if let Some(v) = &r.velocity {
                check_point(file, &format!("region[{k}].velocity"), v, d)?;
            }
        }

        Ok(())
    }

    /// A region sets the particles inside it: one that holds none is a mistake, not a
    /// no-op (wholly outside the domain or the filled box, or between lattice points).
    fn check_region_holds_particles(&self, file: &str, k: usize, r: &RegionSpec) -> Result<(), CaseError> {
        let key = format!("region[{k}]");
        let (fill_min, fill_max) = self.fill_box();
        let dx = self.resolution.spacing;
        for a in 0..self.case.dimension {
            let axis = ["x", "y", "z"][a];
            if r.max[a] < self.domain.min[a] || r.min[a] > self.domain.max[a] {
                return Err(CaseError::new(
                    file,
                    &key,
                    format!(
                        "lies wholly outside the domain: [{}, {}] m along {axis}, the domain spans [{}, {}] m",
                        r.min[a], r.max[a], self.domain.min[a], self.domain.max[a]
                    ),
                ));
            }
            // Lattice points sit at domain.min + (i + 1/2) dx; is one in the region and filled?
            let (low, high) = (r.min[a].max(fill_min[a]), r.max[a].min(fill_max[a]));
            let first = ((low - self.domain.min[a]) / dx - 0.5).ceil().max(0.0);
            let x = self.domain.min[a] + (first + 0.5) * dx;
            if x > high {
                return Err(CaseError::new(
                    file,
                    &key,
                    format!(
                        "holds no particle: no lattice point (domain.min + (i + 1/2) x {dx} m) of the filled box \
                         lies in [{}, {}] m along {axis}",
                        r.min[a], r.max[a]
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Every face's conditions.
    fn validate_walls(&self, file: &str) -> Result<(), CaseError> {
        let err = |key: &str, reason: String| Err(CaseError::new(file, key, reason));
        let d = self.case.dimension;
        for axis in 0..3 {
            for side in 0..2 {
                let name = Walls::FACE_NAMES[2 * axis + side];
                let face = self.walls.face(axis, side);
                let periodic = self.periodic_axes()[axis];
                match (axis < d && !periodic, face) {
                    (true, None) => {
                        return err(&format!("walls.{name}"), "missing: every face needs a wall".into());
                    }
                    (false, Some(_)) if axis >= d => {
                        return err(&format!("walls.{name}"), format!("a {d}D case has no such face"));
                    }
                    (false, Some(_)) => {}
                    (true, Some(f)) => match (f.thermal, f.temperature) {
                        (Thermal::FixedTemperature, None) => {
                            return err(
                                &format!("walls.{name}.temperature"),
                                "missing: a fixed_temperature wall needs one".into(),
                            );
                        }
                        (Thermal::FixedTemperature, Some(t)) => {
                            check_temperature(file, &format!("walls.{name}.temperature"), t)?
                        }
                        (Thermal::Adiabatic, Some(_)) => {
                            return err(
                                &format!("walls.{name}.temperature"),
                                "an adiabatic wall takes no temperature".into(),
                            );
                        }
                        (Thermal::Adiabatic, None) => {}
                    },
                    (false, None) => {}
                }
            }
        }

        for axis in 0..d {
            for side in 0..2 {
                let name = Walls::FACE_NAMES[2 * axis + side];
                if let Some(v) = self.walls.face(axis, side).and_then(|f| f.wall_velocity.as_ref()) {
                    let key = format!("walls.{name}.wall_velocity");
                    check_point(file, &key, v, d)?;
                    if v[axis] != 0.0 {
                        return err(&key, "a wall may only slide tangentially: its normal component must be 0".into());
                    }
                }
            }
        }
        Ok(())
    }

    /// The viscosities and `[fluid]`.
    fn validate_fluid(&self, file: &str) -> Result<(), CaseError> {
        let err = |key: &str, reason: String| Err(CaseError::new(file, key, reason));
        let d = self.case.dimension;
        for (k, m) in self.materials.iter().enumerate() {
            if !(m.viscosity.is_finite() && m.viscosity >= 0.0) {
                return err(
                    &format!("material[{k}].viscosity"),
                    format!("must be zero or positive (Pa s), got {}", m.viscosity),
                );
            }
        }
        if self.fluid.is_some() && self.conduction.operator.is_some() {
            return err(
                "conduction.operator",
                "applies to a static scene (no [fluid]): a fluid computes its pair coefficients at every step".into(),
            );
        }
        if let Some(fluid) = &self.fluid {
            check_point(file, "fluid.gravity", &fluid.gravity, d)?;
            if let Some(v) = &fluid.initial_velocity {
                check_point(file, "fluid.initial_velocity", v, d)?;
            }
            self.check_equation_of_state(file, fluid)?;
            let alpha = fluid.artificial_viscosity;
            if !(alpha.is_finite() && (0.0..=10.0).contains(&alpha)) {
                return err("fluid.artificial_viscosity", format!("α must lie in [0, 10], got {alpha}"));
            }
            if let Some(top) = fluid.artificial_viscosity_max
                && !(top.is_finite() && (top == 0.0 || (top >= alpha && top <= 10.0 && alpha > 0.0)))
            {
                return err(
                    "fluid.artificial_viscosity_max",
                    format!(
                        "must be 0 (no switch) or lie in [artificial_viscosity, 10] with artificial_viscosity > 0, \
                         got {top}"
                    ),
                );
            }
            if let Some(delta) = fluid.density_diffusion {
                self.check_density_diffusion(file, fluid, delta)?;
            }
            if fluid.density_diffusion_form != DensityDiffusionForm::Original
                && !fluid.density_diffusion.is_some_and(|d| d > 0.0)
            {
                return err(
                    "fluid.density_diffusion_form",
                    "chooses the form of the density diffusion, which is off: set fluid.density_diffusion (δ, e.g. 0.1)".into(),
                );
            }
            if fluid.pressure_gradient == PressureGradient::Renormalised && fluid.free_surface {
                return err(
                    "fluid.pressure_gradient",
                    "\"renormalised\" needs every particle's support full (fluid or wall ghosts), which a free \
                     surface cuts: use \"symmetric\" with fluid.free_surface"
                        .into(),
                );
            }
            if let Some(a) = fluid.particle_shifting
                && !(a.is_finite() && (0.0..=20.0).contains(&a))
            {
                return err(
                    "fluid.particle_shifting",
                    format!("A of δr = −A h U dt ∇C must lie in [0, 20] (0: off; 1-6 is usual), got {a}"),
                );
            }
            let collapse = fluid.collapse_fraction;
            if !(collapse.is_finite() && (0.0..1.0).contains(&collapse)) {
                return err("fluid.collapse_fraction", format!("must lie in [0, 1), got {collapse}"));
            }
            let eta = fluid.viscosity_regularisation;
            if !(eta.is_finite() && (0.0..=1.0).contains(&eta)) {
                return err("fluid.viscosity_regularisation", format!("η²/h² must lie in [0, 1], got {eta}"));
            }
            if let Some(b) = &fluid.buoyancy {
                self.check_buoyancy(file, b)?;
            }
            if fluid.hydrostatic_start && matches!(fluid.equation_of_state, EquationOfStateSpec::Temperature { .. }) {
                return err(
                    "fluid.hydrostatic_start",
                    "needs the linear or Tait equation of state (its profile uses their sound speed c0)".into(),
                );
            }
            if fluid.hydrostatic_start {
                self.check_hydrostatic_start(file, fluid)?;
            }
            if self.reference.solution != ReferenceSolution::None {
                return err(
                    "reference.solution",
                    "the conduction references assume particles at rest; a [fluid] case takes none".into(),
                );
            }
        }
        Ok(())
    }

    /// The time control and the conduction regularisation.
    fn validate_time(&self, file: &str) -> Result<(), CaseError> {
        let err = |key: &str, reason: String| Err(CaseError::new(file, key, reason));
        if !(self.time.safety.is_finite() && self.time.safety > 0.0 && self.time.safety <= 1.0) {
            return err("time.safety", format!("must lie in (0, 1], got {}", self.time.safety));
        }
        let factor = self.time.step_factor;
        if !(factor.is_finite() && factor > 0.0 && factor <= 100.0) {
            return err("time.step_factor", format!("must lie in (0, 100], got {factor}"));
        }
        let eta = self.conduction.regularisation;
        if !(eta.is_finite() && (0.0..=1.0).contains(&eta)) {
            return err("conduction.regularisation", format!("η²/h² must lie in [0, 1], got {eta}"));
        }
        let t = &self.time;
        if !(t.end.is_finite() && t.end > 0.0) {
            return err("time.end", format!("must be a positive time in s, got {}", t.end));
        }
        if !(t.diffusion_number.is_finite() && t.diffusion_number > 0.0 && t.diffusion_number <= 1.0) {
            return err("time.diffusion_number", format!("must lie in (0, 1], got {}", t.diffusion_number));
        }
        if let Some(dt) = t.dt
            && !(dt.is_finite() && dt > 0.0)
        {
            return err("time.dt", format!("must be a positive time in s, got {dt}"));
        }
        if t.max_steps == 0 {
            return err("time.max_steps", "must be at least 1".into());
        }
        if let Some(dt) = t.dt {
            let steps = (t.end / dt).ceil();
            if steps > t.max_steps as Real {
                return err(
                    "time.dt",
                    format!(
                        "time.end / time.dt = {} s / {dt:e} s is {steps:.3e} steps, above time.max_steps = {}: \
                         the run would not end; raise time.dt (or time.max_steps, if you mean it)",
                        t.end, t.max_steps
                    ),
                );
            }
        }
        if let Some(every) = t.output_interval
            && !(every.is_finite() && every > 0.0)
        {
            return err("time.output_interval", format!("must be a positive time in s, got {every}"));
        }
        if let Some(every) = t.frame_interval
            && !(every.is_finite() && every > 0.0)
        {
            return err("time.frame_interval", format!("must be a positive time in s, got {every}"));
        }
        if t.output_interval.is_none() && t.end / 100.0 <= 0.0 {
            return err(
                "time.end",
                format!("{:e} s is too short to divide into records (end / 100 underflows)", t.end),
            );
        }
        for (key, every) in [("time.output_interval", t.output_interval), ("time.frame_interval", t.frame_interval)] {
            let count = every.map_or(0.0, |every| (t.end / every).ceil());
            if count > MAX_RECORDS as Real {
                return err(
                    key,
                    format!(
                        "time.end / {key} = {} s / {:e} s is {count:.3e} records, above the {MAX_RECORDS} a run \
                         keeps (each is held in memory and written to the summary); sample less often",
                        t.end,
                        every.unwrap_or(0.0)
                    ),
                );
            }
        }
        if let Some(tol) = t.steady_tolerance
            && !(tol.is_finite() && tol > 0.0 && tol < 1.0)
        {
            return err("time.steady_tolerance", format!("must be a fraction in (0, 1), got {tol}"));
        }
        if let Some(tol) = t.steady_kinetic_energy_tolerance {
            if !(tol.is_finite() && tol > 0.0 && tol < 1.0) {
                return err("time.steady_kinetic_energy_tolerance", format!("must be a fraction in (0, 1), got {tol}"));
            }
            if t.steady_tolerance.is_none() {
                return err(
                    "time.steady_kinetic_energy_tolerance",
                    "adds to the steady-state test of time.steady_tolerance, which is not set".into(),
                );
            }
        }
        if let Some(window) = t.steady_window {
            let every = t.output_interval.unwrap_or(t.end / 100.0);
            if !(window.is_finite() && window >= 2.0 * every) {
                return err(
                    "time.steady_window",
                    format!("must span at least two output intervals ({every} s), got {window} s"),
                );
            }
        }

        Ok(())
    }

    /// The probes.
    fn validate_probes(&self, file: &str) -> Result<(), CaseError> {
        let err = |key: &str, reason: String| Err(CaseError::new(file, key, reason));
        let d = self.case.dimension;
        for (k, p) in self.probes.iter().enumerate() {
            let key = |name: &str| format!("probe[{k}].{name}");
            match (&p.position, &p.from, &p.to, p.samples) {
                (Some(point), None, None, None) => check_point(file, &key("position"), point, d)?,
                (None, Some(from), Some(to), Some(n)) => {
                    check_point(file, &key("from"), from, d)?;
                    check_point(file, &key("to"), to, d)?;
                    if !(2..=MAX_PROBE_SAMPLES).contains(&n) {
                        return err(&key("samples"), format!("a line takes 2 to {MAX_PROBE_SAMPLES} samples, got {n}"));
                    }
                }
                _ => {
                    return err(
                        &key("position"),
                        "a probe is a point (`position`) or a line (`from`, `to` and `samples`), one of the two".into(),
                    );
                }
            }
            for point in p.points() {
                if (0..d).any(|a| point[a] < self.domain.min[a] || point[a] > self.domain.max[a]) {
                    let which = if p.position.is_some() { "position" } else { "from" };
                    return err(&key(which), format!("{point:?} m lies outside the domain"));
                }
            }
            if p.quantities.is_empty() {
                return err(&key("quantities"), "names nothing to sample".into());
            }
            if let Some(q) = p.quantities.iter().enumerate().find(|(i, q)| p.quantities[..*i].contains(q)) {
                return err(&key("quantities"), format!("`{}` is listed twice", q.1.name()));
            }
            if self.fluid.is_none()
                && let Some(q) = p.quantities.iter().find(|q| **q != ProbeQuantity::Temperature)
            {
                return err(
                    &key("quantities"),
                    format!(
                        "`{}` needs a [fluid] case: in a static one nothing moves and there is no pressure",
                        q.name()
                    ),
                );
            }
            if self.probes[..k].iter().any(|o| o.name == p.name) {
                return err(&key("name"), format!("probe `{}` is defined twice", p.name));
            }
        }
        Ok(())
    }

    /// Eq. 10 takes T in °C: pressure vanishes at 0 °C and turns negative below, so
    /// every temperature the case sets must be above 0 °C. Conduction keeps the
    /// fluid within the range of its initial and wall temperatures (maximum
    /// principle) and viscous heating only warms it, so the run stays above 0 °C too.
    fn check_eq10_temperatures(&self, file: &str) -> Result<(), CaseError> {
        match self.case_temperatures().into_iter().find(|(_, t)| *t <= 0.0) {
            Some((key, t)) => Err(CaseError::new(
                file,
                &key,
                format!(
                    "the temperature equation of state (paper eq. 10, T in °C) has no pressure at 0 °C and a \
                     negative one below; every temperature must be above 0 °C, got {t} °C"
                ),
            )),
            None => Ok(()),
        }
    }

    /// Every temperature the case sets, by key: the initial value (with a gradient, its
    /// extremes over the domain), regions and walls, °C. By the maximum principle the
    /// run stays within their range (viscous heating aside).
    pub fn case_temperatures(&self) -> Vec<(String, Real)> {
        let mut set = vec![("initial.temperature".to_string(), self.initial.temperature)];
        if let Some(g) = &self.initial.temperature_gradient {
            let (mut low, mut high) = (self.initial.temperature, self.initial.temperature);
            for (a, slope) in g.iter().enumerate().take(self.case.dimension) {
                let rise = slope * (self.domain.max[a] - self.domain.min[a]);
                low += rise.min(0.0);
                high += rise.max(0.0);
            }
            set.push(("initial.temperature_gradient".to_string(), low));
            set.push(("initial.temperature_gradient".to_string(), high));
        }
        for (k, r) in self.regions.iter().enumerate() {
            if let Some(t) = r.temperature {
                set.push((format!("region[{k}].temperature"), t));
            }
        }
        for (axis, side) in (0..self.case.dimension).flat_map(|a| [(a, 0), (a, 1)]) {
            if let Some(t) = self.walls.face(axis, side).and_then(|f| f.temperature) {
                set.push((format!("walls.{}.temperature", Walls::FACE_NAMES[2 * axis + side]), t));
            }
        }
        set
    }

    /// β must be finite and non-negative, and ρ0 (1 − β (T − T0)) positive at every
    /// temperature of the case; eq. 10 carries its own temperature dependence.
    /// The compressed lattice of `fluid.hydrostatic_start` maps each axis on its own
    /// (sph_setup::hydrostatic): under EOS-driven buoyancy the initial temperature may
    /// vary along one axis only, and along g only if g has no other component; no
    /// compressed axis may be periodic (ρ_ref(T) > 0 is checked with the buoyancy).
    fn check_hydrostatic_start(&self, file: &str, fluid: &Fluid) -> Result<(), CaseError> {
        let key = "fluid.hydrostatic_start";
        // The Boussinesq reduced pressure carries no column: nothing is compressed.
        if fluid.buoyancy.is_some_and(|b| b.reduced_pressure) {
            return Ok(());
        }
        let expansion = fluid.buoyancy.and_then(|b| b.eos_expansion()).filter(|e| e.coefficient > 0.0);
        let gradient = self.initial.temperature_gradient.clone().unwrap_or_default();
        let varies = |a: usize| gradient.get(a).is_some_and(|&g| g != 0.0);
        let pulls = |a: usize| fluid.gravity.get(a).is_some_and(|&g| g != 0.0);
        let d = self.case.dimension;
        let periodic = self.periodic_axes();
        for a in 0..d {
            if (pulls(a) || (expansion.is_some() && varies(a))) && periodic[a] {
                return Err(CaseError::new(
                    file,
                    key,
                    format!("compresses the lattice along {}, which is periodic", ["x", "y", "z"][a]),
                ));
            }
        }
        if expansion.is_some() && (0..d).any(|a| varies(a) && pulls(a)) && (0..d).filter(|&a| pulls(a)).count() > 1 {
            return Err(CaseError::new(
                file,
                key,
                "with EOS-driven buoyancy and the initial temperature varying along gravity, gravity must lie \
                 along one axis (the compressed lattice maps each axis on its own)"
                    .into(),
            ));
        }
        if expansion.is_some() && (0..d).filter(|&a| varies(a)).count() > 1 {
            return Err(CaseError::new(
                file,
                key,
                "with EOS-driven buoyancy the initial temperature may vary along one axis only \
                 (initial.temperature_gradient): the compressed lattice maps each axis on its own"
                    .into(),
            ));
        }
        Ok(())
    }

    /// The equation of state (paper eqs. 8-10): c0 (or eq. 10's c0²) positive, γ ≥ 1,
    /// p_b finite, and eq. 10's temperatures above 0 °C.
    fn check_equation_of_state(&self, file: &str, fluid: &Fluid) -> Result<(), CaseError> {
        let err = |key: &str, reason: String| Err(CaseError::new(file, key, reason));
        let (c0, gamma, pb) = match fluid.equation_of_state {
            EquationOfStateSpec::Linear { sound_speed, background_pressure } => (sound_speed, 1.0, background_pressure),
            EquationOfStateSpec::Tait { sound_speed, gamma, background_pressure } => {
                (sound_speed, gamma, background_pressure)
            }
            EquationOfStateSpec::Temperature { coefficient, gamma } => {
                if !(coefficient.is_finite() && coefficient > 0.0) {
                    return err(
                        "fluid.equation_of_state.coefficient",
                        format!("c0² of eq. 10 must be positive (Pa/°C), got {coefficient}"),
                    );
                }
                self.check_eq10_temperatures(file)?;
                (1.0, gamma, 0.0)
            }
        };
        if !(c0.is_finite() && c0 > 0.0) {
            return err("fluid.equation_of_state.sound_speed", format!("must be a positive speed in m/s, got {c0}"));
        }
        if !(gamma.is_finite() && gamma >= 1.0) {
            return err("fluid.equation_of_state.gamma", format!("must be at least 1, got {gamma}"));
        }
        if !pb.is_finite() {
            return err("fluid.equation_of_state.background_pressure", format!("must be finite, got {pb}"));
        }
        Ok(())
    }

    /// δ-SPH diffuses the density of the continuity equation at δ h c0, with the c0 of
    /// the linear or Tait form: summation density has no equation to diffuse, and eq. 10
    /// has no sound speed of its own.
    fn check_density_diffusion(&self, file: &str, fluid: &Fluid, delta: Real) -> Result<(), CaseError> {
        let key = "fluid.density_diffusion";
        if !(delta.is_finite() && (0.0..=1.0).contains(&delta)) {
            return Err(CaseError::new(
                file,
                key,
                format!("δ must lie in [0, 1] (Molteni & Colagrossi use 0.1), got {delta}"),
            ));
        }
        if fluid.density != DensityModel::Continuity {
            return Err(CaseError::new(
                file,
                key,
                "diffuses the continuity equation's density: it needs fluid.density = \"continuity\"".into(),
            ));
        }
        if matches!(fluid.equation_of_state, EquationOfStateSpec::Temperature { .. }) {
            return Err(CaseError::new(
                file,
                key,
                "needs the sound speed c0 of the linear or Tait equation of state; eq. 10 has none".into(),
            ));
        }
        Ok(())
    }

    fn check_buoyancy(&self, file: &str, b: &Buoyancy) -> Result<(), CaseError> {
        let beta = b.expansion_coefficient;
        if !(beta.is_finite() && beta >= 0.0) {
            return Err(CaseError::new(
                file,
                "fluid.buoyancy.expansion_coefficient",
                format!("β must be zero or positive (1/°C), got {beta}"),
            ));
        }
        if b.reduced_pressure && b.model != BuoyancyModel::Boussinesq {
            return Err(CaseError::new(
                file,
                "fluid.buoyancy.reduced_pressure",
                "only the Boussinesq model can drop the uniform body force: the EOS-driven model's buoyancy is \
                 gravity acting on the true mass"
                    .into(),
            ));
        }
        if !b.reference_temperature.is_finite() {
            return Err(CaseError::new(
                file,
                "fluid.buoyancy.reference_temperature",
                format!("must be a finite temperature in °C, got {}", b.reference_temperature),
            ));
        }
        if let Some(fluid) = &self.fluid
            && matches!(fluid.equation_of_state, EquationOfStateSpec::Temperature { .. })
        {
            return Err(CaseError::new(
                file,
                "fluid.buoyancy",
                "the temperature equation of state (paper eq. 10) already makes hot fluid lighter; use the \
                 linear or Tait form with [fluid.buoyancy]"
                    .into(),
            ));
        }
        if let Some((key, t)) =
            self.case_temperatures().into_iter().find(|(_, t)| b.expansion().relative_density(*t) <= 0.0)
        {
            return Err(CaseError::new(
                file,
                &key,
                format!(
                    "at {t} °C the expanded density ρ0 (1 − β (T − T0)) with β = {beta} 1/°C and T0 = {} °C is not \
                     positive",
                    b.reference_temperature
                ),
            ));
        }
        Ok(())
    }

    /// The exact solutions hold only for the setups they were derived for.
    fn validate_reference(&self, file: &str) -> Result<(), CaseError> {
        let key = "reference.solution";
        let d = self.case.dimension;
        let faces = || (0..d).flat_map(|a| (0..2).map(move |s| (a, s)));
        match self.reference.solution {
            ReferenceSolution::None => Ok(()),
            ReferenceSolution::FixedEdgeBox => {
                let why = if self.materials.len() != 1 || !self.regions.is_empty() {
                    Some("needs one material, a uniform initial temperature and no regions")
                } else {
                    let temps: Vec<Option<Real>> =
                        faces().map(|(a, s)| self.walls.face(a, s).and_then(|f| f.temperature)).collect();
                    (temps.iter().any(|t| t.is_none()) || temps.iter().any(|t| *t != temps[0]))
                        .then_some("needs every face fixed at the same temperature")
                };
                match why {
                    Some(reason) => Err(CaseError::new(file, key, format!("fixed_edge_box {reason}"))),
                    None => Ok(()),
                }
            }
            ReferenceSolution::SteadyTwoMaterialBar => {
                let fixed_x =
                    (0..2).all(|s| self.walls.face(0, s).is_some_and(|f| f.thermal == Thermal::FixedTemperature));
                let adiabatic_rest = faces()
                    .filter(|&(a, _)| a > 0)
                    .all(|(a, s)| self.walls.face(a, s).is_some_and(|f| f.thermal == Thermal::Adiabatic));
                if !(fixed_x && adiabatic_rest) {
                    return Err(CaseError::new(
                        file,
                        key,
                        "steady_two_material_bar needs fixed x faces and adiabatic other faces".into(),
                    ));
                }
                if self.regions.len() != 1 || self.regions[0].material.is_none() {
                    return Err(CaseError::new(
                        file,
                        key,
                        "steady_two_material_bar needs exactly one region giving the second material".into(),
                    ));
                }
                let r = &self.regions[0];
                let spans = |a: usize| r.min[a] <= self.domain.min[a] && r.max[a] >= self.domain.max[a];
                let starts_inside = r.min[0] > self.domain.min[0] && r.min[0] < self.domain.max[0];
                if !(starts_inside && r.max[0] >= self.domain.max[0] && (1..d).all(spans)) {
                    return Err(CaseError::new(
                        file,
                        key,
                        "steady_two_material_bar needs the region to fill the bar from an interface x = region.min[0] to x = domain.max[0]".into(),
                    ));
                }
                let cells = (r.min[0] - self.domain.min[0]) / self.resolution.spacing;
                if (cells - cells.round()).abs() > 1e-6 * cells.max(1.0) {
                    return Err(CaseError::new(
                        file,
                        "region[0].min",
                        format!(
                            "the interface x = {} m must lie on a lattice line (a whole number of spacings from domain.min)",
                            r.min[0]
                        ),
                    ));
                }
                Ok(())
            }
        }
    }
}

fn check_point(file: &str, key: &str, p: &[Real], d: usize) -> Result<(), CaseError> {
    if p.len() != d {
        return Err(CaseError::new(file, key, format!("needs {d} coordinates for a {d}D case, got {}", p.len())));
    }
    if let Some(v) = p.iter().find(|v| !v.is_finite()) {
        return Err(CaseError::new(file, key, format!("coordinates must be finite, got {v}")));
    }
    Ok(())
}

fn check_temperature(file: &str, key: &str, t: Real) -> Result<(), CaseError> {
    // Below absolute zero is impossible whatever the scale; °C throughout.
    if !(t.is_finite() && t >= -273.15) {
        return Err(CaseError::new(file, key, format!("must be a finite temperature ≥ −273.15 °C, got {t}")));
    }
    Ok(())
}

/// Applies `key.path=value` to the table. The value is read as a TOML value
/// (number, boolean, array, quoted string), or taken as a bare string.
/// Array elements are addressed by index: `probe.0.position=[0.1, 0.2]`; the index
/// one past the last appends an element (`probe.1.name=centre` with one probe adds a
/// second, whose other keys further `--set`s give), and a missing array is started
/// by index 0.
fn apply_override(root: &mut toml::Value, assignment: &str) -> Result<(), (String, String)> {
    let (key, raw) = assignment.split_once('=').ok_or_else(|| (String::new(), "expected key=value".to_string()))?;
    let key = key.trim();
    let raw = raw.trim();
    if key.is_empty() || key.split('.').any(|p| p.is_empty()) {
        return Err((key.to_string(), "empty key".into()));
    }
    let value = match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").expect("the key v was just written"),
        Err(_) => toml::Value::String(raw.to_string()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    let mut value = Some(value); // taken at the last part
    let mut node: &mut toml::Value = root;
    for (depth, part) in parts.iter().enumerate() {
        let last = depth + 1 == parts.len();
        let walked = parts[..=depth].join(".");
        let mut take = || value.take().expect("only the last part takes the value");
        // What a missing step becomes: an array where the next part is an index.
        let fresh = || match parts.get(depth + 1).map(|p| p.parse::<usize>()) {
            Some(Ok(_)) => toml::Value::Array(Vec::new()),
            _ => toml::Value::Table(toml::Table::new()),
        };
        node = match node {
            toml::Value::Table(t) => {
                if last {
                    t.insert(part.to_string(), take());
                    return Ok(());
                }
                t.entry(part.to_string()).or_insert_with(fresh)
            }
            toml::Value::Array(items) => {
                let index: usize =
                    part.parse().map_err(|_| (walked.clone(), "an array is indexed by a number".to_string()))?;
                let len = items.len();
                if index > len {
                    return Err((walked, format!("index {index} is past the {len} entries (index {len} appends one)")));
                }
                if index == len {
                    items.push(if last { take() } else { fresh() });
                    if last {
                        return Ok(());
                    }
                } else if last {
                    items[index] = take();
                    return Ok(());
                }
                &mut items[index]
            }
            _ => return Err((walked, "is a value, not a table".into())),
        };
    }
    Ok(())
}
