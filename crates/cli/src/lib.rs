//! The `sph-cli` command line: `run` and `check` a case.
//!
//! [`execute`] is the whole program behind `main`, with its output streams
//! passed in, so the end-to-end tests drive exactly what users run.
//! Exit codes: 0 success, 1 the run stopped early (unstable), 2 bad input.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use sph_integrate::Simulation;
use sph_io::{RunSummary, write_summary};
use sph_setup::{Case, build_scene};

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
    },
    /// Validate a case and print particle counts, time-step limits and the step estimate.
    Check {
        #[command(flatten)]
        case: CaseArgs,
    },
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
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let text = e.render().to_string();
            let _ = if code == 0 { write!(out, "{text}") } else { write!(err, "{text}") };
            return code;
        }
    };
    let result = match cli.command {
        Command::Run { case, summary, threads } => run(&case, summary.as_deref(), threads, out),
        Command::Check { case } => check(&case, out),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            let _ = writeln!(err, "error: {e:#}");
            2
        }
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

fn check(args: &CaseArgs, out: &mut dyn Write) -> anyhow::Result<i32> {
    let case = load(args)?;
    let file = args.case.display().to_string();
    with_dimension!(case, &file, |scene| {
        let sim = Simulation::new(scene);
        report_check(&sim, &file, out)?;
    });
    Ok(0)
}

fn report_check<const D: usize>(sim: &Simulation<D>, file: &str, out: &mut dyn Write) -> std::io::Result<()> {
    let s = &sim.scene;
    let (material, walls) = sim.counts();
    let limits = sim.time_step_limits();
    writeln!(out, "{file}: case `{}` is valid ({D}D)", s.name)?;
    writeln!(out, "  particles: {material} material + {walls} wall ghosts ({} layers)", s.wall_layers)?;
    writeln!(
        out,
        "  kernel: {} with h = {:.4e} m ({} x spacing {:.4e} m), {} neighbour pairs",
        s.kernel.name(),
        s.smoothing_length,
        s.smoothing_length / s.spacing,
        s.spacing,
        sim.pair_count()
    )?;
    writeln!(out, "  conduction: {:?} form, {:?} conductivity mean", s.conduction_form, s.conductivity_mean)?;
    match &s.fluid {
        Some(f) => writeln!(
            out,
            "  fluid: {:?}, {:?} density, free surface {}, gravity {:?} m/s²",
            f.equation_of_state,
            f.density,
            f.free_surface,
            f.gravity.as_slice()
        )?,
        None => writeln!(out, "  static: particles never move (no pressure, viscosity or gravity)")?,
    }
    writeln!(out, "  time-step limits:")?;
    writeln!(out, "    diffusion  C h² ρ c / κ (C = {}): {:.6e} s", s.diffusion_number, limits.diffusion)?;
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
    writeln!(out, "  end time {} s: about {} steps{note}", s.end_time, sim.estimated_steps())?;
    Ok(())
}

fn run(args: &CaseArgs, summary: Option<&Path>, threads: Option<usize>, out: &mut dyn Write) -> anyhow::Result<i32> {
    let case = load(args)?;
    let file = args.case.display().to_string();
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        anyhow::ensure!(n > 0, "--threads must be at least 1");
        builder = builder.num_threads(n);
    }
    let pool = builder.build()?;
    with_dimension!(case, &file, |scene| run_scene(scene, &file, summary, &pool, out))
}

fn run_scene<const D: usize>(
    scene: sph_setup::Scene<D>,
    file: &str,
    summary_path: Option<&Path>,
    pool: &rayon::ThreadPool,
    out: &mut dyn Write,
) -> anyhow::Result<i32> {
    let threads = pool.current_num_threads();
    let mut sim = pool.install(|| Simulation::new(scene));
    let (material, walls) = sim.counts();
    let limits = sim.time_step_limits();
    writeln!(
        out,
        "case `{}` ({D}D): {material} material + {walls} wall particles, {} kernel, dt = {:.4e} s ({}), about {} steps",
        sim.scene.name,
        sim.scene.kernel.name(),
        limits.chosen,
        limits.limiter.name(),
        sim.estimated_steps()
    )?;
    let energy_initial = sim.thermal_energy();
    let bar = ProgressBar::with_draw_target(Some(sim.estimated_steps()), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} steps  t = {msg}  eta {eta}")
            .expect("static template")
            .progress_chars("=> "),
    );
    let started = Instant::now();
    let every = (sim.estimated_steps() / 200).max(1);
    pool.install(|| {
        sim.run(every, |s| {
            bar.set_position(s.step_count);
            bar.set_message(format!("{:.3} s", s.time));
        })
    });
    let wall_seconds = started.elapsed().as_secs_f64();
    bar.finish_and_clear();

    let steps_per_second = material as f64 * sim.step_count as f64 / wall_seconds.max(1e-9);
    writeln!(
        out,
        "{}: {} steps to t = {} s in {wall_seconds:.3} s on {threads} thread(s), {:.3e} particle-steps/s",
        sim.status.describe(),
        sim.step_count,
        sim.time,
        steps_per_second
    )?;
    if let Some(t) = sim.steady_time {
        writeln!(out, "steady at t = {t} s (time.steady_tolerance), before time.end = {} s", sim.scene.end_time)?;
    }
    let probes = sim.probe_readings();
    for p in &probes {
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
    let rms_error = sim.rms_error();
    if let Some(rms) = rms_error {
        writeln!(out, "RMS error over the material against the exact field: {rms:.4} °C")?;
    }
    if let Some(path) = summary_path {
        let summary = RunSummary {
            case: sim.scene.name.clone(),
            case_file: file.to_string(),
            dimension: D,
            particles: material,
            wall_particles: walls,
            steps: sim.step_count,
            end_time: sim.time,
            wall_seconds,
            particle_steps_per_second: steps_per_second,
            threads,
            status: sim.status.word().into(),
            message: (!sim.status.is_completed()).then(|| sim.status.describe()),
            failure: (!sim.status.is_completed()).then(|| sim.status.clone()),
            time_step: limits,
            limiter_steps: sim.limiter_steps.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
            thermal_energy_initial: energy_initial,
            thermal_energy_final: sim.thermal_energy(),
            wall_heat: sim.wall_heat,
            rms_error,
            probes,
            steady_time: sim.steady_time,
            diagnostics: sim.diagnostics.clone(),
        };
        write_summary(path, &summary)?;
        writeln!(out, "summary written to {}", path.display())?;
    }
    Ok(if sim.status.is_completed() { 0 } else { 1 })
}
