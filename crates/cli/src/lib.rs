//! The `sph-cli` command line: `run` and `check` a case; `inspect`, `replay` and
//! `export` a run's MCAP file.
//!
//! [`execute`] is the whole program behind `main`, with its output streams
//! passed in, so the end-to-end tests drive exactly what users run.
//! Exit codes: 0 success, 1 the run stopped early (unstable), 2 bad input,
//! 130 interrupted (Ctrl-C; the output is closed and can be resumed).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use sph_integrate::{Control, Diagnostics, End, Observer, ObserverError, Simulation, Status, Stop};
use sph_io::picture::{FrameStyle, frame_picture};
use sph_io::{RunFile, RunMetadata, RunSummary, RunWriter};
use sph_setup::{Case, build_scene};

mod commands;
#[cfg(feature = "mpi")]
pub mod mpi_ranks;
mod outputs;

/// The ranks of a run launched by `mpirun` (the `mpi` feature), shared by its stages.
pub type Ranks = std::sync::Arc<dyn sph_core::Communicator>;

/// Set by the Ctrl-C handler; the time loop stops after the step in progress.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Makes Ctrl-C (SIGINT, and SIGTERM) stop a run cleanly after the current step:
/// the MCAP file gets a last frame and its summary section, the summary JSON says
/// `interrupted`. A second Ctrl-C exits at once.
pub fn install_interrupt_handler() {
    let _ = ctrlc::set_handler(|| {
        if INTERRUPTED.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
}

#[derive(Parser, Debug)]
#[command(name = "sph-cli", version, about = "SPH heat transfer: conduction in the particle-number-density form")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a case to its end time and report probes against the exact solution.
    Run {
        #[command(flatten)]
        case: CaseArgs,
        /// Write the JSON run summary here.
        #[arg(long, value_name = "FILE")]
        summary: Option<PathBuf>,
        /// Rayon worker threads (default: one per core).
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
        #[command(flatten)]
        memory: MemoryArgs,
        #[command(flatten)]
        output: OutputArgs,
    },
    /// Print a run file's channels, schemas, message counts, time range and stored case.
    Inspect {
        /// MCAP file written by `sph-cli run`.
        file: PathBuf,
    },
    /// Render one frame of a run file to PNG, coloured by a field, with a colour bar.
    Replay {
        /// MCAP file written by `sph-cli run`.
        file: PathBuf,
        /// Frame index (0 = first; default: the last frame).
        #[arg(long, value_name = "K", conflicts_with = "time")]
        frame: Option<usize>,
        /// The frame nearest to this simulated time, s (past the last frame: the last).
        #[arg(long, value_name = "T", value_parser = parse_time)]
        time: Option<f64>,
        /// Where to write the picture.
        #[arg(long, value_name = "OUT.png")]
        png: PathBuf,
        /// Field to colour by: temperature, density, pressure or speed.
        #[arg(long, default_value = "temperature")]
        field: String,
        /// Colour range LOW,HIGH (default: the case's temperatures for temperature, else the frame's range).
        #[arg(long, value_name = "LOW,HIGH", value_parser = parse_range)]
        range: Option<(f64, f64)>,
        /// Draw the wall ghost particles too (from /wall_ghosts, or the frame's full state).
        #[arg(long)]
        walls: bool,
        /// Picture size in pixels, WIDTHxHEIGHT.
        #[arg(long, default_value = "900x720", value_parser = parse_size)]
        size: (u32, u32),
        /// Replace an existing picture.
        #[arg(long)]
        overwrite: bool,
    },
    /// Export a run file's frames as VTK PolyData (.vtp) with a .pvd time index for ParaView.
    Export {
        /// MCAP file written by `sph-cli run`.
        file: PathBuf,
        /// Folder for the .vtp files and the .pvd index.
        #[arg(long, value_name = "DIR")]
        vtk: PathBuf,
        /// Replace the files of an earlier export in DIR.
        #[arg(long)]
        overwrite: bool,
    },
    /// Validate a case and print particle counts, time-step limits and the step estimate.
    Check {
        #[command(flatten)]
        case: CaseArgs,
        #[command(flatten)]
        memory: MemoryArgs,
    },
}

#[derive(Args, Debug)]
struct MemoryArgs {
    /// Refuse a case whose estimated peak memory exceeds this (e.g. 8GB, 512MiB), in
    /// place of the memory the OS reports available (MemAvailable).
    #[arg(long, value_name = "BYTES", value_parser = sph_setup::memory::parse_bytes)]
    max_memory: Option<f64>,
}

#[derive(Args, Debug)]
struct OutputArgs {
    /// The run's MCAP file (default: the file resumed from, else beside the summary, else
    /// runs/<case>.mcap or the first free runs/<case>-N.mcap).
    #[arg(long, value_name = "FILE.mcap")]
    out: Option<PathBuf>,
    /// Replace an existing --out or --summary file (outputs are otherwise never written
    /// over an existing file).
    #[arg(long)]
    overwrite: bool,
    /// Write no MCAP file (and no summary unless --summary is given).
    #[arg(long, conflicts_with = "out")]
    no_output: bool,
    /// Also write the wall ghost particles, on their own channel /wall_ghosts (they are
    /// never on /particles; replay --walls draws them from any file).
    #[arg(long)]
    wall_ghosts: bool,
    /// Continue from the last complete frame of this run file (same case and overrides);
    /// without --out the run continues into this file.
    #[arg(long, value_name = "FILE.mcap")]
    resume: Option<PathBuf>,
}

fn parse_range(text: &str) -> Result<(f64, f64), String> {
    let (a, b) = text.split_once(',').ok_or("expected LOW,HIGH")?;
    let (a, b): (f64, f64) =
        (a.trim().parse().map_err(|e| format!("{e}"))?, b.trim().parse().map_err(|e| format!("{e}"))?);
    if !(a.is_finite() && b.is_finite() && b > a) {
        return Err("expected finite LOW < HIGH".into());
    }
    Ok((a, b))
}

fn parse_time(text: &str) -> Result<f64, String> {
    let t: f64 = text.trim().parse().map_err(|e| format!("{e}"))?;
    if t.is_nan() {
        return Err("a time in seconds, not NaN".into());
    }
    Ok(t)
}

fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text.split_once('x').ok_or("expected WIDTHxHEIGHT, e.g. 900x720")?;
    let (w, h): (u32, u32) = (w.parse().map_err(|e| format!("{e}"))?, h.parse().map_err(|e| format!("{e}"))?);
    if !(64..=8192).contains(&w) || !(64..=8192).contains(&h) {
        return Err("each side must be 64 to 8192 pixels".into());
    }
    Ok((w, h))
}

#[derive(Args, Debug)]
struct CaseArgs {
    /// Case file (TOML), see cases/README.md.
    case: PathBuf,
    /// Override a case key, e.g. --set resolution.spacing=0.0025 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
}

/// Runs the program on `args` (program name first). Returns the exit code.
pub fn execute<I, T>(args: I, out: &mut dyn Write, err: &mut dyn Write) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    execute_on(args, out, err, None)
}

/// [`execute`] as one of several ranks (`mpirun -n N sph-cli ...`, the `mpi` feature):
/// `run` spreads the case over the ranks ([`Simulation::new_on_ranks`]); rank 0
/// alone prints, writes the run's one MCAP file and its summary, and runs every other
/// command. An error on any rank is printed with its rank; the caller then ends them all.
pub fn execute_on<I, T>(args: I, out: &mut dyn Write, err: &mut dyn Write, ranks: Option<Ranks>) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let rank = ranks.as_ref().map_or(0, |r| r.rank());
    let mut sink = std::io::sink();
    let out: &mut dyn Write = if rank == 0 { out } else { &mut sink };
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let text = e.render().to_string();
            let _ = if code == 0 { write!(out, "{text}") } else { write!(err, "{text}") };
            return code;
        }
    };
    let (out, err) = (&mut QuietWhenClosed::new(out), &mut QuietWhenClosed::new(err));
    let result = match cli.command {
        Command::Run { case, summary, threads, memory, output } => {
            run(&case, summary.as_deref(), threads, &memory, &output, ranks.as_ref(), out)
        }
        _ if rank > 0 => Ok(0),
        Command::Check { case, memory } => check(&case, &memory, out),
        Command::Inspect { file } => commands::inspect(&file, out),
        Command::Replay { file, frame, time, png, field, range, walls, size, overwrite } => {
            let picture = commands::Picture { path: &png, field: &field, range, walls, size, overwrite };
            commands::replay(&file, frame, time, &picture, out)
        }
        Command::Export { file, vtk, overwrite } => commands::export(&file, &vtk, overwrite, out),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            let on = if ranks.is_some() { format!("rank {rank}: ") } else { String::new() };
            let _ = writeln!(err, "{on}error: {e:#}");
            2
        }
    }
}

/// An output stream for which a closed pipe (`sph-cli inspect FILE | head`) is not an
/// error: the reader has seen what it wanted, so what follows is dropped quietly and
/// the command (a run included) goes on to its end.
struct QuietWhenClosed<'a> {
    inner: &'a mut dyn Write,
    closed: bool,
}

impl<'a> QuietWhenClosed<'a> {
    fn new(inner: &'a mut dyn Write) -> Self {
        QuietWhenClosed { inner, closed: false }
    }

    fn quiet<T>(&mut self, result: std::io::Result<T>, none: T) -> std::io::Result<T> {
        match result {
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {
                self.closed = true;
                Ok(none)
            }
            other => other,
        }
    }
}

impl Write for QuietWhenClosed<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.closed {
            return Ok(buf.len());
        }
        let result = self.inner.write(buf);
        self.quiet(result, buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if self.closed {
            return Ok(());
        }
        let result = self.inner.flush();
        self.quiet(result, ())
    }
}

fn load(args: &CaseArgs) -> anyhow::Result<Case> {
    Ok(Case::load(&args.case, &args.overrides)?)
}

/// Calls `body` with the scene's dimension as a const generic.
macro_rules! with_dimension {
    ($case:expr, $file:expr, |$scene:ident| $body:expr) => {
        match $case.case.dimension {
            2 => {
                let $scene = build_scene::<2>(&$case, $file)?;
                $body
            }
            _ => {
                let $scene = build_scene::<3>(&$case, $file)?;
                $body
            }
        }
    };
}

/// The memory the OS says a new process can have without swapping (MemAvailable of
/// /proc/meminfo), bytes; `None` where unknown.
fn available_memory() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: f64 = line.trim_start_matches("MemAvailable:").trim().trim_end_matches("kB").trim().parse().ok()?;
    Some(kib * 1024.0)
}

/// Refuses, before anything is allocated, a case whose estimated peak memory exceeds
/// `--max-memory` or else the memory available; returns the estimate and the limit.
fn memory_guard(
    case: &Case,
    args: &MemoryArgs,
    file: &str,
) -> anyhow::Result<(sph_setup::memory::MemoryEstimate, Option<(f64, &'static str)>)> {
    use sph_setup::memory::{estimate, human_bytes};
    let need = estimate(case);
    let limit = match args.max_memory {
        Some(bytes) => Some((bytes, "--max-memory")),
        None => available_memory().map(|b| (b, "available (MemAvailable in /proc/meminfo)")),
    };
    if let Some((bytes, source)) = limit
        && need.bytes > bytes
    {
        anyhow::bail!(
            "{file}: the case needs about {} at its peak ({:.3e} material particles + {:.3e} wall ghosts, about \
             {:.3e} neighbour pairs), more than the {} {source}; coarsen resolution.spacing{}, or set \
             --max-memory if you know better",
            human_bytes(need.bytes),
            need.material,
            need.ghosts,
            need.pairs,
            human_bytes(bytes),
            if case.fluid.is_none() && case.conduction.operator != Some(sph_core::OperatorStorage::Computed) {
                ", set conduction.operator = \"computed\" (no pairs held, slower steps)"
            } else {
                ""
            }
        );
    }
    Ok((need, limit))
}

fn check(args: &CaseArgs, memory: &MemoryArgs, out: &mut dyn Write) -> anyhow::Result<i32> {
    let case = load(args)?;
    let file = args.case.display().to_string();
    let (need, limit) = memory_guard(&case, memory, &file)?;
    with_dimension!(case, &file, |scene| {
        let sim = sph_integrate::check::CheckPlan::new(scene);
        sim.check_step_estimate(&file)?;
        report_check(&sim, &file, out)?;
        let limit = limit
            .map_or("no limit known".into(), |(b, source)| format!("{} {source}", sph_setup::memory::human_bytes(b)));
        writeln!(
            out,
            "  memory: about {} at the peak (estimate); {limit}",
            sph_setup::memory::human_bytes(need.bytes)
        )?;
    });
    Ok(0)
}

fn report_check<const D: usize>(
    sim: &sph_integrate::check::CheckPlan<D>,
    file: &str,
    out: &mut dyn Write,
) -> std::io::Result<()> {
    let s = sim.scene();
    let (material, walls) = sim.counts();
    let limits = sim.time_step_limits();
    let kernel = &s.kernel;
    writeln!(out, "{file}: case `{}` is valid ({D}D)", s.name)?;
    writeln!(out, "  particles: {material} material + {walls} wall ghosts ({} layers)", s.wall_layers)?;
    writeln!(
        out,
        "  kernel: {} with h = {:.4e} m ({} x spacing {:.4e} m), {} neighbour pairs",
        kernel.choice.name(),
        kernel.smoothing_length,
        kernel.smoothing_length / s.spacing,
        s.spacing,
        sim.pair_count()
    )?;
    match s.fluid() {
        Some(f) if f.conduction.is_none() => writeln!(out, "  conduction: off (every conductivity is 0)")?,
        _ => writeln!(out, "  conduction: {:?} form, {:?} conductivity mean", s.conduction.form, s.conduction.mean)?,
    }
    match s.fluid() {
        Some(f) => writeln!(
            out,
            "  fluid: {}; {} density, {}, {} pressure gradient, gravity {:?} m/s²",
            f.equations_of_state[0].describe(),
            match f.density {
                sph_physics::density::DensityModel::Summation(_) => "summation",
                sph_physics::density::DensityModel::Continuity(_) => "continuity",
            },
            if f.pressure.free_surface { "free surface (negative pressures clamped)" } else { "no free surface" },
            match f.pressure.gradient {
                sph_physics::pressure::PressureGradient::Symmetric => "symmetric",
                sph_physics::pressure::PressureGradient::Renormalised => "renormalised",
            },
            f.body_force.gravity.as_slice()
        )?,
        None => writeln!(
            out,
            "  static: particles never move (no pressure, viscosity or gravity); conduction operator {}",
            match s.operator_storage {
                sph_core::OperatorStorage::Stored => "stored (12 bytes a pair)",
                sph_core::OperatorStorage::Computed => "computed at every step (no pairs held)",
            }
        )?,
    }
    writeln!(out, "  time-step limits:")?;
    writeln!(out, "    diffusion  C h² ρ c / κ (C = {}): {:.6e} s", s.time.diffusion_number, limits.diffusion)?;
    if s.moving() {
        writeln!(out, "    cfl        0.25 h / (c + |v|)_max: {:.6e} s", limits.cfl)?;
        writeln!(out, "    viscous    0.125 h² / ν_max: {:.6e} s", limits.viscous)?;
        writeln!(out, "    force      0.25 √(h / |a|_max): {:.6e} s", limits.force)?;
        writeln!(out, "    safety factor {}", limits.safety)?;
    } else {
        writeln!(out, "    stability  Gershgorin bound of the operator: {:.6e} s", limits.stability)?;
    }
    if let Some(dt) = limits.fixed {
        writeln!(out, "    fixed      time.dt: {dt:.6e} s")?;
        if dt > limits.stability {
            writeln!(out, "    warning: time.dt exceeds the guaranteed-stable step; the run may blow up")?;
        }
    }
    writeln!(out, "  chosen dt = {:.6e} s ({})", limits.chosen, limits.limiter.name())?;
    let note = if s.moving() { " at the initial step" } else { "" };
    writeln!(out, "  end time {} s: about {} steps{note}", s.time.end, sim.estimated_steps())?;
    Ok(())
}

/// What a run writes about its case, resolved from the command line.
struct RunPlan {
    case_file: String,
    case_toml: String,
    resume: Option<PathBuf>,
    temperature_range: (f64, f64),
    wall_ghosts: bool,
}

fn run(
    args: &CaseArgs,
    summary: Option<&Path>,
    threads: Option<usize>,
    memory: &MemoryArgs,
    output: &OutputArgs,
    ranks: Option<&Ranks>,
    out: &mut dyn Write,
) -> anyhow::Result<i32> {
    let case = load(args)?;
    // Rank 0 writes the run's files; the others write nothing.
    let lead = ranks.is_none_or(|r| r.rank() == 0);
    let file = args.case.display().to_string();
    memory_guard(&case, memory, &file)?;
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        anyhow::ensure!(n > 0, "--threads must be at least 1");
        builder = builder.num_threads(n);
    }
    let pool = builder.build()?;
    let temperatures: Vec<f64> = case.case_temperatures().into_iter().map(|t| t.1).collect();
    let plan = RunPlan {
        case_file: file.clone(),
        case_toml: case.resolved_toml.clone(),
        resume: output.resume.clone(),
        temperature_range: (
            temperatures.iter().copied().fold(f64::INFINITY, f64::min),
            temperatures.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ),
        wall_ghosts: output.wall_ghosts,
    };
    let request = outputs::Request {
        case: &args.case,
        out: output.out.as_deref(),
        summary: summary.filter(|_| lead),
        no_output: output.no_output || !lead,
        // The file a run resumes into is rank 0's too: the others only read it.
        resume: output.resume.as_deref().filter(|_| lead),
        overwrite: output.overwrite,
    };
    let outputs = outputs::Outputs::claim(&request, Path::new("."))?;
    let created = outputs.created();
    let result = with_dimension!(case, &file, |setup| run_scene(setup, &plan, outputs, &pool, ranks, out));
    if result.is_err() {
        outputs::Outputs::discard_unwritten(&created);
    }
    result
}

/// Loads the file to resume from and checks that it was run with this very case.
fn resume_source(path: &Path, plan: &RunPlan) -> anyhow::Result<(RunFile, sph_integrate::Checkpoint)> {
    let file = RunFile::open(path)?;
    let stored = file.metadata.get("case_toml").map(String::as_str).unwrap_or("");
    if stored != plan.case_toml {
        anyhow::bail!(
            "{}: cannot resume: it was run with a different case (or different --set overrides) than {}; \
             `sph-cli inspect {}` shows the stored case",
            path.display(),
            plan.case_file,
            path.display()
        );
    }
    let saved = file.last_complete_state()?;
    Ok((file, saved))
}

/// The progress bar, in simulated time (steps per unit time change as the run goes).
struct Progress {
    bar: ProgressBar,
    end: f64,
}

impl Progress {
    /// Thousandths of the end time, so the bar moves smoothly on long runs.
    const TICKS: u64 = 1000;

    fn new(end: f64) -> Self {
        Self::drawn_to(end, ProgressDrawTarget::stderr())
    }

    fn drawn_to(end: f64, target: ProgressDrawTarget) -> Self {
        let bar = ProgressBar::with_draw_target(Some(Self::TICKS), target);
        bar.set_style(
            ProgressStyle::with_template("{bar:40} t = {msg}  eta {eta}")
                .expect("static template")
                .progress_chars("=> "),
        );
        Progress { bar, end }
    }

    /// Moves the bar to `time` of the end time: the fraction of simulated time, never
    /// a step count (the step size changes as the run goes, so a count of steps
    /// against the first estimate overshoots).
    fn advance(&mut self, time: f64, step: u64) {
        let tick = ((time / self.end).clamp(0.0, 1.0) * Self::TICKS as f64).floor() as u64;
        if tick > self.bar.position() {
            self.bar.set_position(tick);
            self.bar.set_message(format!("{time:.4e} of {:.4e} s (step {step})", self.end));
        }
    }
}

impl<const D: usize> Observer<D> for Progress {
    fn step(&mut self, sim: &Simulation<D>, _: Option<&Diagnostics>) -> Result<Control, ObserverError> {
        self.advance(sim.time, sim.step_count);
        Ok(Control::Continue)
    }

    fn finish(&mut self, _: &Simulation<D>, _: &End) -> Result<(), ObserverError> {
        self.bar.finish_and_clear();
        Ok(())
    }
}

/// Ctrl-C: stops the run after the step in progress.
struct Interrupt;

impl<const D: usize> Observer<D> for Interrupt {
    fn step(&mut self, _: &Simulation<D>, _: Option<&Diagnostics>) -> Result<Control, ObserverError> {
        Ok(if INTERRUPTED.load(Ordering::SeqCst) { Control::Stop(Stop::Interrupted) } else { Control::Continue })
    }
}

/// The MCAP writer of a run, on its claimed file (for a resumed run, holding the
/// frames it continues from), and the path the file ends up at.
fn open_output<const D: usize>(
    sim: &Simulation<D>,
    plan: &RunPlan,
    threads: usize,
    mcap: Option<(sph_io::claim::Claim, PathBuf)>,
    resume: Option<&(RunFile, sph_integrate::Checkpoint)>,
) -> anyhow::Result<Option<(RunWriter, PathBuf)>> {
    let Some((claim, path)) = mcap else { return Ok(None) };
    let meta = RunMetadata {
        case_name: sim.scene().name.clone(),
        case_file: plan.case_file.clone(),
        case_toml: plan.case_toml.clone(),
        threads,
        ranks: sim.rank().1,
        dimension: D,
        spacing: sim.scene().spacing,
        temperature_range: plan.temperature_range,
        resumed_from: plan.resume.as_ref().map(|p| p.display().to_string()),
        wall_ghosts: plan.wall_ghosts,
    };
    let mut writer = RunWriter::new(claim, &meta)?;
    if let Some((file, saved)) = resume {
        // Keep the frames the run continues from.
        let until = sph_io::stream::log_time(saved.time);
        for m in file.messages.iter().filter(|m| m.log_time <= until) {
            writer.copy_message(&file.channels[m.channel].topic, m.log_time, &m.data)?;
        }
    }
    Ok(Some((writer, path)))
}

fn run_scene<const D: usize>(
    setup: sph_setup::Setup<D>,
    plan: &RunPlan,
    outputs: outputs::Outputs,
    pool: &rayon::ThreadPool,
    ranks: Option<&Ranks>,
    out: &mut dyn Write,
) -> anyhow::Result<i32> {
    let threads = pool.current_num_threads();
    let resume = plan.resume.as_deref().map(|p| resume_source(p, plan)).transpose()?;
    let mut sim = match ranks {
        Some(ranks) => pool.install(|| Simulation::new_on_ranks(setup, ranks.clone())),
        None => pool.install(|| Simulation::new(setup)),
    };
    sim.check_step_estimate(&plan.case_file)?;
    let (material, walls) = sim.counts();
    if let Some((_, saved)) = &resume {
        sim.restore(saved)?;
    }
    let outputs::Outputs { mcap, summary: summary_file, .. } = outputs;
    let mut writer = open_output(&sim, plan, threads, mcap, resume.as_ref())?;
    if let Some((file, saved)) = &resume {
        let until = sph_io::stream::log_time(saved.time);
        let frame = file.frame_times().iter().filter(|&&t| t <= until).count();
        let (path, time, step) = (file.path.display(), sim.time, sim.step_count);
        writeln!(out, "resuming from {path} at t = {time} s (step {step}, frame {frame} of the file)")?;
    }
    let limits = sim.time_step_limits();
    writeln!(
        out,
        "case `{}` ({D}D): {material} material + {walls} wall particles, {} kernel, dt = {:.4e} s ({}), about {} steps",
        sim.scene().name,
        sim.kernel().choice.name(),
        limits.chosen,
        limits.limiter.name(),
        sim.estimated_steps()
    )?;
    if let Some((w, _)) = &writer {
        let time = &sim.scene().time;
        writeln!(
            out,
            "writing {} (a frame every {} s, time.frame_interval; diagnostics every {} s)",
            w.path().display(),
            time.frame_interval,
            time.output_interval
        )?;
    }
    let end = sim.scene().time.end;
    let progress =
        if sim.rank().0 == 0 { Progress::new(end) } else { Progress::drawn_to(end, ProgressDrawTarget::hidden()) };
    let (mut progress, mut interrupt) = (progress, Interrupt);
    let started = Instant::now();
    let first_step = sim.step_count;
    pool.install(|| -> anyhow::Result<()> {
        let mut observers: Vec<&mut dyn Observer<D>> = vec![&mut interrupt, &mut progress];
        if let Some((w, _)) = writer.as_mut() {
            observers.push(w);
        }
        sim.run(&mut observers).map_err(|e| anyhow::anyhow!(e))?;
        Ok(())
    })?;
    let wall_seconds = started.elapsed().as_secs_f64();
    let output = match writer {
        Some((w, path)) => {
            let written = w.finish()?;
            if written != path {
                std::fs::rename(&written, &path)
                    .map_err(|e| anyhow::anyhow!("cannot rename {} to {}: {e}", written.display(), path.display()))?;
            }
            Some(path)
        }
        None => None,
    };
    let steps_taken = sim.step_count - first_step;
    let rates = Rates {
        wall_seconds,
        particle_steps_per_second: material as f64 * steps_taken as f64 / wall_seconds.max(1e-9),
        initial_limits: limits,
    };
    report_run(&sim, &rates, threads, out)?;
    let exchange = sim.exchange_by_rank();
    if let Some(sent) = exchange.iter().map(|e| e[0]).max() {
        writeln!(out, "exchange per step: up to {sent} 8-byte values sent by a rank (summary: exchange_per_step)")?;
    }
    if let Some(path) = &output {
        writeln!(out, "run written to {} (sph-cli inspect / replay / export read it)", path.display())?;
    }
    if let Some(file) = summary_file {
        let mut summary = summary(&sim, plan, &rates, threads, output.as_deref());
        summary.exchange_per_step = exchange;
        let path = file.write(&summary)?;
        writeln!(out, "summary written to {}", path.display())?;
    }
    Ok(match sim.status {
        Status::Completed => 0,
        Status::Interrupted { .. } => 130,
        _ => 1,
    })
}

/// How fast a run went, and the time-step limits it started from.
struct Rates {
    wall_seconds: f64,
    particle_steps_per_second: f64,
    initial_limits: sph_integrate::TimeStepLimits,
}

/// What a finished run prints: its status, speed and stages, the steady time and the
/// probes against their exact values.
fn report_run<const D: usize>(
    sim: &Simulation<D>,
    rates: &Rates,
    threads: usize,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    writeln!(
        out,
        "{}: {} steps to t = {} s in {:.3} s on {}{threads} thread(s), {:.3e} particle-steps/s",
        sim.status.describe(),
        sim.step_count,
        sim.time,
        rates.wall_seconds,
        match sim.rank().1 {
            1 => String::new(),
            ranks => format!("{ranks} ranks x "),
        },
        rates.particle_steps_per_second
    )?;
    let ranked = sim.stage_times.ranked();
    let staged: f64 = ranked.iter().map(|r| r.1).sum();
    if staged > 0.0 {
        let top: Vec<String> =
            ranked.iter().take(3).map(|(stage, s)| format!("{} {:.0} %", stage.name(), 100.0 * s / staged)).collect();
        writeln!(out, "time by stage: {}", top.join(", "))?;
    }
    if let Some(t) = sim.steady_time {
        writeln!(out, "steady at t = {t} s (time.steady_tolerance), before time.end = {} s", sim.scene().time.end)?;
    }
    for p in sim.probe_readings().iter().filter(|p| !p.name.ends_with(']')) {
        let fmt = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.4} °C"));
        writeln!(
            out,
            "probe `{}` at {:?} m, t = {} s: simulated {}, exact {}, error {}",
            p.name,
            p.position,
            p.time,
            fmt(p.value),
            fmt(p.reference),
            fmt(p.error)
        )?;
    }
    // The fluid fields and the lines: their last values in short, histories elsewhere.
    for (probe, sample) in sim.scene().probes.iter().zip(sim.probe_samples()) {
        let fields: Vec<String> = sample
            .values
            .iter()
            .filter(|(field, _)| probe.line || *field != "temperature")
            .map(|(field, values)| match values.as_slice() {
                [one] => format!("{field} {}", one.map_or("n/a".into(), |v| format!("{v:.6e}"))),
                many => format!("{field} ({} samples)", many.len()),
            })
            .collect();
        if !fields.is_empty() {
            let kind = if probe.line { format!("a line of {} points", probe.points.len()) } else { "a point".into() };
            writeln!(out, "probe `{}` ({kind}), t = {} s: {}", probe.name, sim.time, fields.join(", "))?;
        }
    }
    if !sim.scene().probes.is_empty() {
        writeln!(
            out,
            "probe histories: every diagnostics record, in the summary (diagnostics[].probes) and on /diagnostics"
        )?;
    }
    if let Some(rms) = sim.rms_error() {
        writeln!(out, "RMS error over the material against the exact field: {rms:.4} °C")?;
    }
    Ok(())
}

/// The JSON summary of a finished run.
fn summary<const D: usize>(
    sim: &Simulation<D>,
    plan: &RunPlan,
    rates: &Rates,
    threads: usize,
    output: Option<&Path>,
) -> RunSummary {
    let (material, walls) = sim.counts();
    let ranked = sim.stage_times.ranked();
    RunSummary {
        schema_version: sph_io::SUMMARY_SCHEMA_VERSION,
        case: sim.scene().name.clone(),
        case_file: plan.case_file.clone(),
        dimension: D,
        particles: material,
        wall_particles: walls,
        steps: sim.step_count,
        end_time: sim.time,
        wall_seconds: rates.wall_seconds,
        particle_steps_per_second: rates.particle_steps_per_second,
        pair_interactions: sim.pair_interactions,
        pair_interactions_per_second: sim.pair_interactions as f64 / rates.wall_seconds.max(1e-9),
        peak_memory_bytes: sph_io::peak_resident_bytes(),
        threads,
        ranks: sim.rank().1,
        exchange_per_step: Vec::new(),
        stage_seconds: ranked.iter().map(|(stage, s)| (stage.name().to_string(), *s)).collect(),
        status: sim.status.word().into(),
        message: (!sim.status.is_completed()).then(|| sim.status.describe()),
        failure: (!sim.status.is_completed()).then(|| sim.status.clone()),
        time_step: rates.initial_limits,
        limiter_steps: sim.limiter_steps.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        thermal_energy_initial: sim.diagnostics.first().map_or(sim.thermal_energy(), |d| d.thermal_energy),
        thermal_energy_final: sim.thermal_energy(),
        wall_heat: sim.wall_heat,
        rms_error: sim.rms_error(),
        probes: sim.probe_readings(),
        steady_time: sim.steady_time,
        output: output.map(|p| p.display().to_string()),
        resumed_from: plan.resume.as_ref().map(|p| p.display().to_string()),
        diagnostics: sim.diagnostics.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 40 x 40 cavity that showed "1600/980 steps ... eta 0s": its step size fell
    /// as the flow started, so steps ran past the first estimate. In simulated time
    /// the bar ends at its end, and stands where the run stands, whatever the steps.
    #[test]
    fn progress_counts_simulated_time_not_steps() {
        let end = 2.0;
        let mut progress = Progress::drawn_to(end, ProgressDrawTarget::hidden());
        let (mut time, mut dt, mut step) = (0.0, 2.0e-3, 0);
        while time < end {
            // A step size that halves twice on the way: 1,750 steps, not the 1,000 of the first estimate.
            dt = if time > 1.5 {
                5.0e-4
            } else if time > 1.0 {
                1.0e-3
            } else {
                dt
            };
            time = (time + dt).min(end);
            step += 1;
            progress.advance(time, step);
            let expected = (time / end * Progress::TICKS as f64).floor() as u64;
            assert_eq!(progress.bar.position(), expected, "at t = {time}");
            assert!(progress.bar.position() <= progress.bar.length().unwrap());
        }
        assert!(step > 1_500, "the step size fell: {step} steps");
        assert_eq!(progress.bar.position(), Progress::TICKS);
        assert!(progress.bar.message().contains("2.0000e0 of 2.0000e0 s"), "{}", progress.bar.message());
    }

    #[test]
    fn progress_never_passes_its_end_nor_goes_back() {
        let mut progress = Progress::drawn_to(1.0, ProgressDrawTarget::hidden());
        progress.advance(0.5, 1);
        progress.advance(0.25, 2);
        assert_eq!(progress.bar.position(), 500);
        progress.advance(1.0 + 1e-9, 3);
        assert_eq!(progress.bar.position(), Progress::TICKS);
        progress.advance(f64::NAN, 4);
        assert_eq!(progress.bar.position(), Progress::TICKS);
    }
}
