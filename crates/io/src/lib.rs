//! Io: what a run leaves behind, and reading it back.
//!
//! - [`claim`]: outputs opened, locked and checked before a run's first step;
//! - [`stream`]: the MCAP file of a run (Foxglove and Rerun replay it; its full
//!   state lets a run resume bitwise);
//! - [`read`]: reading such a file back, damaged or not;
//! - [`picture`]: PNG pictures of a frame (`sph-cli replay`, the reports);
//! - [`vtk`]: VTK PolyData per frame and a `.pvd` index for ParaView;
//! - [`RunSummary`]: the JSON summary of a run.
//!
//! The time loop hands read-only views of the simulation to these writers, so no
//! physics code learns about file formats.

pub mod claim;
pub mod picture;
pub mod read;
pub mod stream;
pub mod vtk;

pub use read::{ChannelInfo, ParticleFrame, ReadError, RunFile};
pub use stream::{RunMetadata, RunWriter};

use std::path::{Path, PathBuf};

use serde::Serialize;
use sph_integrate::{Diagnostics, ProbeReading, Status, TimeStepLimits};

/// The layout version of [`RunSummary`]: 2 added this field and the probe samples
/// in every diagnostics record (1: the summaries before it, which had no version).
pub const SUMMARY_SCHEMA_VERSION: u32 = 2;

/// The JSON summary of one run (`sph-cli run --summary FILE`); every field is
/// documented in `docs/summary.md`.
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    /// [`SUMMARY_SCHEMA_VERSION`]: readers check it before reading the rest.
    pub schema_version: u32,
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
    /// Rayon threads of each process.
    pub threads: usize,
    /// Processes (MPI ranks) the run was spread over; 1 unless run under `mpirun`.
    pub ranks: usize,
    /// On several ranks, what each rank moves per step, in 8-byte values: [halo
    /// temperatures sent, received, words of the exact wall-heat sum's all-reduce]; empty on one process.
    pub exchange_per_step: Vec<[usize; 3]>,
    /// Wall time of the time loop by stage of the step (`sph_integrate::Stage`), most
    /// expensive first, s; output writing is not in any stage.
    pub stage_seconds: Vec<(String, f64)>,
    /// `"completed"`, `"interrupted"` (Ctrl-C), or what stopped the run: `non_finite`,
    /// `left_domain`, `collapsed`, `out_of_range` (a static scene broke the maximum principle),
    /// `step_limit` (`time.max_steps` reached before the end time).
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
    /// The temperature probes at the end beside the exact solution, one per point (a
    /// line's points named `name[k]`); every probe's history is in `diagnostics`.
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
    /// `cause` is not a `source`: the message already says it, and error chains would
    /// print it twice.
    #[error("cannot write {path}: {cause}")]
    Write { path: String, cause: std::io::Error },
    #[error("cannot write the MCAP file {path}: {message}")]
    Mcap { path: String, message: String },
    /// See [`OutputError::Write`] on `cause`.
    #[error("cannot read {path}: {cause}")]
    Read { path: String, cause: std::io::Error },
    #[error("{path} already exists, and an output is never written over an existing file")]
    Exists { path: String },
    #[error("{path} is being written by another run (it holds the file's lock); wait for it to end or write elsewhere")]
    Locked { path: String },
}

/// What went wrong in the MCAP writer, with the operating system's reason when it
/// was an I/O error ("No space left on device"), which the `mcap` crate's own
/// message leaves out.
pub(crate) fn mcap_message(error: &mcap::McapError) -> String {
    match error {
        mcap::McapError::Io(cause) => cause.to_string(),
        other => other.to_string(),
    }
}

/// Peak resident memory of this process so far, bytes (`VmHWM` of /proc/self/status);
/// `None` off Linux.
pub fn peak_resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.trim_start_matches("VmHWM:").trim().trim_end_matches("kB").trim().parse().ok()?;
    Some(kib * 1024)
}

/// A run's JSON summary file, claimed (opened, locked) before the run's first step, so
/// that an unwritable path is found at once; written once, when the run has ended.
#[derive(Debug)]
pub struct SummaryFile(claim::Claim);

impl SummaryFile {
    /// A summary file claimed by the caller.
    pub fn from_claim(claim: claim::Claim) -> SummaryFile {
        SummaryFile(claim)
    }

    pub fn path(&self) -> &Path {
        &self.0.path
    }

    /// Writes `summary` as pretty JSON and closes the file (releasing its lock).
    pub fn write(mut self, summary: &RunSummary) -> Result<PathBuf, OutputError> {
        use std::io::{Seek, Write};
        let text = serde_json::to_string_pretty(summary).expect("summaries always serialise") + "\n";
        let path = self.0.path.clone();
        let io = |cause| OutputError::Write { path: path.display().to_string(), cause };
        let file = &mut self.0.file;
        file.set_len(0).map_err(io)?;
        file.rewind().map_err(io)?;
        file.write_all(text.as_bytes()).map_err(io)?;
        file.sync_all().map_err(io)?;
        Ok(self.0.path)
    }
}

/// Writes the summary as pretty JSON. Written to a temporary file and renamed,
/// so a reader never sees half a summary.
pub fn write_summary(path: &Path, summary: &RunSummary) -> Result<(), OutputError> {
    let text = serde_json::to_string_pretty(summary).expect("summaries always serialise");
    let tmp = path.with_extension("json.partial");
    let wrap = |cause| OutputError::Write { path: path.display().to_string(), cause };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(wrap)?;
    }
    std::fs::write(&tmp, text + "\n").map_err(wrap)?;
    std::fs::rename(&tmp, path).map_err(wrap)
}
