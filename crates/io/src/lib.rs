//! Io: what a run leaves behind, and reading it back.
//!
//! - [`stream`]: the MCAP file of a run (Foxglove and Rerun replay it; its full
//!   state lets a run resume bitwise);
//! - [`read`]: reading such a file back, damaged or not;
//! - [`picture`]: PNG pictures of a frame (`sph-cli replay`, the reports);
//! - [`vtk`]: VTK PolyData per frame and a `.pvd` index for ParaView;
//! - [`RunSummary`]: the JSON summary of a run.
//!
//! The time loop hands read-only views of the simulation to these writers, so no
//! physics code learns about file formats.

pub mod picture;
pub mod read;
pub mod stream;
pub mod vtk;

pub use read::{ChannelInfo, ParticleFrame, ReadError, RunFile};
pub use stream::{RunMetadata, RunWriter};

use std::path::Path;

use serde::Serialize;
use sph_integrate::{Diagnostics, ProbeReading, Status, TimeStepLimits};

/// The JSON summary of one run (`sph-cli run --summary FILE`).
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    /// Case name.
    pub case: String,
    /// Case file path.
    pub case_file: String,
    pub dimension: usize,
    /// Material particles (the ones that evolve).
    pub particles: usize,
    /// Wall ghost particles.
    pub wall_particles: usize,
    pub steps: u64,
    /// Simulated time reached, s.
    pub end_time: f64,
    /// Wall-clock time of the time loop, s.
    pub wall_seconds: f64,
    /// Material particles × steps / wall_seconds.
    pub particle_steps_per_second: f64,
    /// Ordered neighbour pairs within the kernel support (self pairs excluded), summed
    /// over the steps of this run.
    pub pair_interactions: u64,
    /// pair_interactions / wall_seconds.
    pub pair_interactions_per_second: f64,
    /// Peak resident memory of the process (Linux VmHWM), bytes; null where unknown.
    pub peak_memory_bytes: Option<u64>,
    pub threads: usize,
    /// Wall time of the time loop by stage of the step (`sph_integrate::Stage`), most
    /// expensive first, s; output writing is not in any stage.
    pub stage_seconds: Vec<(String, f64)>,
    /// `"completed"`, `"interrupted"` (Ctrl-C), or what stopped the run: `non_finite`,
    /// `left_domain`, `collapsed`, `out_of_range` (a static scene broke the maximum principle).
    pub status: String,
    /// What stopped the run, in words; null when completed.
    pub message: Option<String>,
    /// Machine-readable details of a failure; null when completed.
    pub failure: Option<Status>,
    /// The time-step limits at the start of the run (of this process, for a resumed run), s.
    pub time_step: TimeStepLimits,
    /// Steps limited by each criterion (`cfl`, `viscous`, `force`, `diffusion`, `stability`, `fixed`, `end_time`).
    pub limiter_steps: std::collections::BTreeMap<String, u64>,
    /// Thermal energy Σ m c T at the start and the end, J (2D: J per metre of depth).
    pub thermal_energy_initial: f64,
    pub thermal_energy_final: f64,
    /// Heat that entered through the walls, J (2D: J/m).
    pub wall_heat: f64,
    /// RMS difference between particle temperatures and the exact field, °C; null without one.
    pub rms_error: Option<f64>,
    pub probes: Vec<ProbeReading>,
    /// When the run was found steady and stopped (`time.steady_tolerance`), s; null otherwise.
    pub steady_time: Option<f64>,
    /// The MCAP file of the run; null with `--no-output`.
    pub output: Option<String>,
    /// The file this run resumed from (`--resume`), if any.
    pub resumed_from: Option<String>,
    /// The diagnostics records, one per `time.output_interval` (see `sph_integrate::Diagnostics`).
    pub diagnostics: Vec<Diagnostics>,
}

#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("cannot write {path}: {source}")]
    Write { path: String, source: std::io::Error },
    #[error("cannot write the MCAP file {path}: {message}")]
    Mcap { path: String, message: String },
}

/// Peak resident memory of this process so far, bytes (`VmHWM` of /proc/self/status);
/// `None` off Linux.
pub fn peak_resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.trim_start_matches("VmHWM:").trim().trim_end_matches("kB").trim().parse().ok()?;
    Some(kib * 1024)
}

/// Writes the summary as pretty JSON. Written to a temporary file and renamed,
/// so a reader never sees half a summary.
pub fn write_summary(path: &Path, summary: &RunSummary) -> Result<(), OutputError> {
    let text = serde_json::to_string_pretty(summary).expect("summaries always serialise");
    let tmp = path.with_extension("json.partial");
    let wrap = |source| OutputError::Write { path: path.display().to_string(), source };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(wrap)?;
    }
    std::fs::write(&tmp, text + "\n").map_err(wrap)?;
    std::fs::rename(&tmp, path).map_err(wrap)
}
