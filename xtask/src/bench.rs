//! `cargo xtask bench`: whole-scene throughput of the plate (conduction only), the
//! Peacock cavity (the full thermal-fluid step) and the dam break, at about 2.5k, 10k,
//! 40k and 160k particles, and in 3D of the cube (conduction) at 8k-512k and the
//! heated cube (the thermal-fluid step) at 8k-64k, on 1 and 2 threads, with the stage
//! profile and the peak memory of each run; `target/bench/report.md` and
//! `target/bench/bench.json`.
//!
//! Whole runs, not micro-benchmarks, because particle-steps per second of a complete
//! case is what peers report (the project's ecosystem notes). Each run is a fresh child
//! process (`xtask bench-run`), so its peak resident memory (VmHWM) is its own; the
//! kernels and the neighbour search have divan micro-benchmarks
//! (`cargo bench -p sph-physics`), whose table the report includes.

use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result};
use serde_json::{Value, json};
use sph_integrate::run::OnStep;
use sph_integrate::{Control, Diagnostics, Simulation, Stop};
use sph_setup::{Case, build_scene};

pub(crate) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
}

/// The median of the runs' wall times (`wall_seconds`, s), and the run nearest it (the
/// one whose stage profile and state a report shows); `None` without runs.
pub(crate) fn median_run<'a>(runs: impl IntoIterator<Item = &'a Value>) -> Option<(&'a Value, f64)> {
    let runs: Vec<&Value> = runs.into_iter().collect();
    if runs.is_empty() {
        return None;
    }
    let wall = |r: &Value| r["wall_seconds"].as_f64().unwrap_or(f64::NAN);
    let middle = median(runs.iter().map(|r| wall(r)).collect());
    let pick = runs.into_iter().min_by(|a, b| (wall(a) - middle).abs().total_cmp(&(wall(b) - middle).abs()))?;
    Some((pick, middle))
}

/// One benchmark configuration: a shipped case, its overrides and how many steps to time.
#[derive(Clone, Debug)]
struct Config {
    scene: &'static str,
    case: &'static str,
    /// Nominal size, for the tables ("2.5k", ...).
    size: &'static str,
    sets: Vec<String>,
    /// Steps to time; `None` runs the case to its end time.
    steps: Option<u64>,
}

/// The dam break at a/n spacing (a = 2.25 in), Wendland C2 at h = √2 dx as the issue
/// specifies (about 25 neighbours): n = 35, 71, 100, 141, 283 give 2,450 to 160,178
/// fluid particles. The scene every earlier bench measured: ν = 5e-4 m²/s, no particle
/// shifting and no density diffusion (the shipped case now runs water with both; its
/// renormalised δ-SPH form is set back to the original, which the case check requires
/// beside δ = 0).
fn dam_break(n: u32, size: &'static str, steps: u64) -> Config {
    Config {
        scene: "dam break",
        case: "dam-break",
        size,
        sets: vec![
            format!("resolution.spacing={}", 0.05715 / n as f64),
            "resolution.smoothing_length_ratio=1.4142135623730951".into(),
            "material.0.viscosity=0.5".into(),
            "fluid.particle_shifting=0".into(),
            "fluid.density_diffusion=0".into(),
            "fluid.density_diffusion_form=\"original\"".into(),
        ],
        steps: Some(steps),
    }
}

/// A shipped case at the lattice spacing `dx` (m), timed over `steps` steps.
fn spaced(scene: &'static str, case: &'static str, size: &'static str, dx: f64, steps: u64) -> Config {
    Config { scene, case, size, sets: vec![format!("resolution.spacing={dx}")], steps: Some(steps) }
}

fn configs() -> Vec<Config> {
    let plate = |dx_mm: f64, size, steps| spaced("plate", "plate-conduction", size, dx_mm / 1000.0, steps);
    let cavity = |cells: u32, size, steps| spaced("Peacock cavity", "peacock-cavity", size, 1.0 / cells as f64, steps);
    // 3D: conduction in the cube (quintic spline at h = 1.5 dx), and the full
    // thermal-fluid step of the differentially heated cube (Wendland C2 at h = 1.5 dx,
    // Ra = 1e4, Boussinesq), the scenes of issue 21.
    let cube = |dx: f64, size, steps| spaced("cube (3D)", "cube-conduction", size, dx, steps);
    let heated_cube =
        |cells: u32, size, steps| spaced("heated cube (3D)", "vahl-davis-cube", size, 1.0 / cells as f64, steps);
    vec![
        Config { scene: "plate to 190 s", case: "plate-conduction", size: "5 mm", sets: vec![], steps: None },
        plate(10.0, "2.5k", 400),
        plate(5.0, "10k", 400),
        plate(2.5, "40k", 200),
        plate(1.25, "160k", 100),
        cavity(50, "2.5k", 200),
        cavity(100, "10k", 100),
        cavity(200, "40k", 40),
        cavity(400, "160k", 12),
        dam_break(35, "2.5k", 300),
        dam_break(71, "10k", 150),
        dam_break(100, "20k", 100),
        dam_break(141, "40k", 60),
        dam_break(283, "160k", 20),
        cube(0.005, "8k", 200),
        cube(0.0025, "64k", 40),
        cube(0.00125, "512k", 6),
        heated_cube(20, "8k", 60),
        heated_cube(30, "27k", 20),
        heated_cube(40, "64k", 8),
    ]
}

/// `xtask bench-run CASE STEPS [--set K=V]...`: one timed run in this process; prints
/// one JSON line (the parent reads it). STEPS = 0 runs to the case's end time.
pub fn bench_run(args: &[String]) -> Result<()> {
    let case_file = args.first().context("bench-run CASE STEPS [--set K=V]...")?;
    let steps: u64 = args.get(1).context("bench-run CASE STEPS")?.parse()?;
    let sets = overrides(&args[2..]);
    let case = Case::load(Path::new(case_file), &sets)?;
    let line = match case.case.dimension {
        3 => timed_run::<3>(&case, case_file, steps)?,
        _ => timed_run::<2>(&case, case_file, steps)?,
    };
    println!("{line}");
    Ok(())
}

fn timed_run<const D: usize>(case: &Case, case_file: &str, steps: u64) -> Result<Value> {
    let started = Instant::now();
    let mut sim = Simulation::new(build_scene::<D>(case, case_file)?);
    let setup = started.elapsed().as_secs_f64();
    // Run `steps` steps of the case's own time step (its end time only stops it), or to its end.
    let until = if steps > 0 { sim.time_step_limits().chosen * (steps as f64 + 0.5) } else { f64::INFINITY };
    let mut count =
        OnStep(
            |s: &Simulation<D>, _: Option<&Diagnostics>| {
                if steps > 0 && s.step_count >= steps { Control::Stop(Stop::Requested) } else { Control::Continue }
            },
        );
    let started = Instant::now();
    sim.run_until(until, &mut [&mut count]).map_err(|e| anyhow::anyhow!("{e}"))?;
    let wall = started.elapsed().as_secs_f64();
    let taken = sim.step_count;
    anyhow::ensure!(sim.status.is_completed(), "{case_file}: {}", sim.status.describe());
    let (material, walls) = sim.counts();
    let stages: Vec<Value> = sim.stage_times.ranked().iter().map(|(stage, s)| json!([stage.name(), s])).collect();
    // The state at the end, for the peers' comparison: how far the material reaches along x, m.
    let front = sim.particles().position[..material].iter().map(|x| x[0]).fold(f64::NEG_INFINITY, f64::max);
    Ok(json!({
        "front_m": front, "max_speed": sim.max_speed(),
        "particles": material, "wall_particles": walls, "steps": taken, "setup_seconds": setup,
        "wall_seconds": wall, "pair_interactions": sim.pair_interactions,
        "peak_memory_bytes": sph_io::peak_resident_bytes(), "stages": stages,
        "threads": rayon::current_num_threads(),
    }))
}

/// What the report keeps of one configuration on one thread count.
struct Row {
    config: Config,
    threads: usize,
    particles: u64,
    walls: u64,
    steps: u64,
    wall: f64,
    pairs: u64,
    peak: Option<u64>,
    stages: Vec<(String, f64)>,
    repeats: usize,
}

impl Row {
    fn per_step(&self) -> f64 {
        self.wall / self.steps as f64
    }
    fn particle_steps(&self) -> f64 {
        self.particles as f64 * self.steps as f64 / self.wall
    }
    fn pair_rate(&self) -> f64 {
        self.pairs as f64 / self.wall
    }
    /// Peak resident bytes over all particles, wall ghosts included (as issue 18 counts).
    fn bytes_per_particle(&self) -> Option<f64> {
        self.peak.map(|b| b as f64 / (self.particles + self.walls) as f64)
    }
    fn json(&self) -> Value {
        json!({
            "scene": self.config.scene, "size": self.config.size, "case": self.config.case,
            "overrides": self.config.sets, "threads": self.threads, "particles": self.particles,
            "wall_particles": self.walls, "steps": self.steps, "wall_seconds_median": self.wall,
            "repeats": self.repeats, "particle_steps_per_second": self.particle_steps(),
            "pair_interactions_per_second": self.pair_rate(),
            "pairs_per_particle": self.pairs as f64 / (self.steps * self.particles) as f64,
            "peak_memory_bytes": self.peak, "peak_bytes_per_particle": self.bytes_per_particle(),
            "stage_seconds": self.stages,
        })
    }
}

/// One run of the issue's dam break (a/dx = 100: 20,000 fluid particles) for `steps` steps.
pub(crate) fn dam_break_run(threads: usize, steps: u64) -> Result<Value> {
    run_child(&dam_break(100, "20k", steps), threads)
}

/// The same dam break from t = 0 to `end` s (the window `cargo xtask bench peers` runs
/// every code over).
pub(crate) fn dam_break_window(threads: usize, end: f64) -> Result<Value> {
    let mut config = dam_break(100, "20k", 0);
    config.sets.push(format!("time.end={end}"));
    config.steps = None;
    run_child(&config, threads)
}

fn run_child(config: &Config, threads: usize) -> Result<Value> {
    child("bench-run", config, Some(config.steps.unwrap_or(0)), threads)
}

/// `xtask --threads N TASK CASE [STEPS] [--set K=V]...` in a fresh process (so its peak
/// memory is its own); the JSON line it prints last.
fn child(task: &str, config: &Config, steps: Option<u64>, threads: usize) -> Result<Value> {
    let case = sph_verification::CaseFolder::new(&crate::workspace_root(), config.case).case_file();
    let mut command = Command::new(std::env::current_exe()?);
    command.args(["--threads".to_string(), threads.to_string(), task.into()]).arg(&case);
    command.args(steps.map(|s| s.to_string()));
    for s in &config.sets {
        command.args(["--set", s]);
    }
    let output = command.output()?;
    anyhow::ensure!(
        output.status.success(),
        "{task} {} {:?}: {}",
        config.case,
        config.sets,
        String::from_utf8_lossy(&output.stderr)
    );
    let text = String::from_utf8(output.stdout)?;
    let line = text.lines().last().with_context(|| format!("{task} printed nothing"))?;
    Ok(serde_json::from_str(line)?)
}

/// The `--set K=V` overrides among a child's arguments.
fn overrides(args: &[String]) -> Vec<String> {
    args.chunks(2).filter(|c| c[0] == "--set").map(|c| c[1].clone()).collect()
}

/// Least-squares slope of log y against log x.
fn fitted_exponent(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|(x, y)| (x.ln(), y.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = lx.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

pub(crate) fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let memory = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            t.lines().next().map(|l| l.split_whitespace().nth(1).unwrap_or("0").parse::<f64>().unwrap_or(0.0))
        })
        .map_or("?".into(), |kib| format!("{:.0} GiB", kib / 1024.0 / 1024.0));
    let rustc = Command::new("rustc")
        .arg("--version")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    format!("{cpu}, {cores} cores, {memory}; {}; release build, f64", rustc.unwrap_or_default())
}

/// `cargo xtask bench [--only SCENE]`: every configuration on 1 and 2 threads.
pub fn bench(dir: &Path, only: Option<&str>) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let thread_counts: Vec<usize> = if cores >= 2 { vec![1, 2] } else { vec![1] };
    let mut rows: Vec<Row> = Vec::new();
    for config in configs().into_iter().filter(|c| only.is_none_or(|o| c.scene.contains(o))) {
        // Small runs are noisier: more repeats.
        let repeats = match config.size {
            "40k" | "64k" | "160k" | "512k" => 3,
            _ => 5,
        };
        for &threads in &thread_counts {
            let mut runs = Vec::new();
            for _ in 0..repeats {
                runs.push(run_child(&config, threads)?);
            }
            // The stage profile and memory of the median run.
            let (pick, median_wall) = median_run(&runs).context("at least one run")?;
            let stages = pick["stages"]
                .as_array()
                .map(|a| {
                    a.iter().map(|s| (s[0].as_str().unwrap_or("").to_string(), s[1].as_f64().unwrap_or(0.0))).collect()
                })
                .unwrap_or_default();
            let row = Row {
                config: config.clone(),
                threads,
                particles: pick["particles"].as_u64().unwrap_or(0),
                walls: pick["wall_particles"].as_u64().unwrap_or(0),
                steps: pick["steps"].as_u64().unwrap_or(0),
                wall: median_wall,
                pairs: pick["pair_interactions"].as_u64().unwrap_or(0),
                peak: runs.iter().filter_map(|r| r["peak_memory_bytes"].as_u64()).max(),
                stages,
                repeats,
            };
            println!(
                "{} {}: {} particles, {} threads, {} steps in {:.3} s (median of {repeats}): {:.3e} particle-steps/s, {:.3e} pairs/s",
                row.config.scene,
                row.config.size,
                row.particles,
                threads,
                row.steps,
                row.wall,
                row.particle_steps(),
                row.pair_rate()
            );
            rows.push(row);
        }
    }
    let mut text = report(&rows)?;
    if only.is_none() {
        text.push_str(&micro_benchmarks());
    }
    std::fs::write(dir.join("report.md"), text)?;
    let all: Vec<Value> = rows.iter().map(Row::json).collect();
    std::fs::write(
        dir.join("bench.json"),
        serde_json::to_string_pretty(&json!({"machine": machine(), "runs": all}))? + "\n",
    )?;
    println!("written {} and {}", dir.join("report.md").display(), dir.join("bench.json").display());
    Ok(())
}

/// The divan micro-benchmarks (`cargo bench -p sph-physics`), as a report section.
fn micro_benchmarks() -> String {
    println!("micro-benchmarks: cargo bench -p sph-physics --bench kernels");
    let output = Command::new(env!("CARGO"))
        .args(["bench", "-p", "sph-physics", "--bench", "kernels"])
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .output();
    let table = match output {
        Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).into_owned(),
        Ok(o) => format!("cargo bench failed:\n{}", String::from_utf8_lossy(&o.stderr)),
        Err(e) => format!("cannot run cargo bench: {e}"),
    };
    format!(
        "\n## Micro-benchmarks (divan)\n\n`cargo bench -p sph-physics --bench kernels`: kernel evaluations over 4096 \
         distances, and the neighbour search of a jittered lattice (cell binning, index-sorted lists, a count \
         of the pairs within the support; Wendland C2 at h = √2 dx) on the global rayon pool, and a summation-density \
         sweep of a 141² lattice on one thread by the Verlet lists against cell-sorted particles (issue 18's \
         cell traversal), with the sort by cell it needs, and a pressure-force sweep gathered over whole rows \
         against half rows scattered to both particles (each pair once).\n\n```\n{}```\n",
        table
    )
}

fn report(rows: &[Row]) -> Result<String> {
    let mut text = String::new();
    writeln!(
        text,
        "# Benchmarks\n\n`cargo xtask bench` on {}. Each entry is the median wall time of the time loop \
         (setup excluded) over repeated runs, each a fresh process; the stage profile is that of the median run. \
         Particle-steps/s counts material particles × steps; pair interactions are ordered neighbour pairs within \
         the kernel support (self pairs excluded), summed over the steps. Peak memory is the process's peak resident \
         set (VmHWM), divided by all particles (material and wall ghosts).\n",
        machine()
    )?;
    text.push_str(
        "| scene | size | particles (+ walls) | threads | steps | wall s (median) | particle-steps/s | pair interactions/s | pairs/particle | peak MB | B/particle | most expensive stages |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let staged: f64 = r.stages.iter().map(|s| s.1).sum();
        let top: Vec<String> =
            r.stages.iter().take(3).map(|(n, s)| format!("{n} {:.0} %", 100.0 * s / staged.max(1e-300))).collect();
        writeln!(
            text,
            "| {} | {} | {} (+ {}) | {} | {} | {:.4} | {:.3e} | {:.3e} | {:.1} | {} | {} | {} |",
            r.config.scene,
            r.config.size,
            r.particles,
            r.walls,
            r.threads,
            r.steps,
            r.wall,
            r.particle_steps(),
            r.pair_rate(),
            r.pairs as f64 / (r.steps * r.particles) as f64,
            r.peak.map_or("n/a".into(), |b| format!("{:.1}", b as f64 / 1e6)),
            r.bytes_per_particle().map_or("n/a".into(), |b| format!("{b:.0}")),
            top.join(", ")
        )?;
    }
    // Scaling: cost per step against particle count, and the 2-thread speed-up.
    text.push_str(
        "\n## Scaling\n\nFitted exponent p of wall time per step ∝ particles^p from the smallest to the largest size \
         (1 is linear), and the speed-up of 2 threads over 1.\n\n\
         | scene | exponent (1 thread) | exponent (2 threads) | speed-up 2 vs 1 at each size |\n|---|---|---|---|\n",
    );
    let mut scenes: Vec<&str> = rows.iter().map(|r| r.config.scene).collect();
    scenes.dedup();
    for scene in scenes.iter().filter(|s| !s.contains("190")) {
        let exponent = |threads: usize| {
            let points: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.config.scene == *scene && r.threads == threads)
                .map(|r| (r.particles as f64, r.per_step()))
                .collect();
            if points.len() >= 2 { format!("{:.3}", fitted_exponent(&points)) } else { "n/a".into() }
        };
        let speedups: Vec<String> = rows
            .iter()
            .filter(|r| r.config.scene == *scene && r.threads == 1)
            .filter_map(|one| {
                let two = rows
                    .iter()
                    .find(|r| r.config.scene == *scene && r.config.size == one.config.size && r.threads == 2)?;
                Some(format!("{} {:.2}×", one.config.size, one.wall / two.wall))
            })
            .collect();
        writeln!(text, "| {scene} | {} | {} | {} |", exponent(1), exponent(2), speedups.join(", "))?;
    }
    // Targets of issue 7.
    let find = |scene: &str, size: &str, threads: usize| {
        rows.iter().find(|r| r.config.scene == scene && r.config.size == size && r.threads == threads)
    };
    text.push_str("\n## Targets\n\n| target | measured | met |\n|---|---|---|\n");
    let mut target = |what: &str, measured: Option<(f64, String)>, pass: &dyn Fn(f64) -> bool| -> std::fmt::Result {
        match measured {
            Some((v, words)) => writeln!(text, "| {what} | {words} | {} |", if pass(v) { "yes" } else { "**no**" }),
            None => writeln!(text, "| {what} | not run | |"),
        }
    };
    for (threads, floor) in [(2, 6e6), (1, 4e6)] {
        target(
            &format!("dam break, ~20k particles, h = √2 dx, {threads} thread(s): ≥ {floor:.0e} particle-steps/s"),
            find("dam break", "20k", threads)
                .map(|r| (r.particle_steps(), format!("{:.3e} particle-steps/s", r.particle_steps()))),
            &|v| v >= floor,
        )?;
    }
    target(
        "thermal-fluid step (Peacock cavity), 40k, 2 threads: ≥ 1e8 pair interactions/s",
        find("Peacock cavity", "40k", 2).map(|r| (r.pair_rate(), format!("{:.3e} pairs/s", r.pair_rate()))),
        &|v| v >= 1e8,
    )?;
    target(
        "plate at 5 mm to 190 s: < 0.1 s of compute (2 threads)",
        find("plate to 190 s", "5 mm", 2).map(|r| (r.wall, format!("{:.4} s ({} steps)", r.wall, r.steps))),
        &|v| v < 0.1,
    )?;
    for scene in ["plate", "Peacock cavity", "dam break"] {
        target(
            &format!("{scene}, 160k, 2D: ≤ 300 B per particle (peak resident / all particles)"),
            find(scene, "160k", 2).and_then(|r| r.bytes_per_particle()).map(|b| (b, format!("{b:.0} B/particle"))),
            &|v| v <= 300.0,
        )?;
    }
    // The issue asks ≤ 1,000 B at 1 M particles in 3D; the bench's largest 3D sizes stand in.
    for (scene, size) in [("cube (3D)", "512k"), ("heated cube (3D)", "64k")] {
        target(
            &format!("{scene}, {size}: ≤ 1,000 B per particle (asked at 1 M; peak resident / all particles)"),
            find(scene, size, 2).and_then(|r| r.bytes_per_particle()).map(|b| (b, format!("{b:.0} B/particle"))),
            &|v| v <= 1000.0,
        )?;
    }
    for scene in ["plate", "Peacock cavity", "dam break"] {
        target(
            &format!("{scene}, 40k: 2 threads ≥ 1.8× faster than 1"),
            find(scene, "40k", 1)
                .zip(find(scene, "40k", 2))
                .map(|(a, b)| (a.wall / b.wall, format!("{:.2}×", a.wall / b.wall))),
            &|v| v >= 1.8,
        )?;
    }
    Ok(text)
}

/// One output-overhead scene: a shipped case with `--set` overrides, and repeats.
struct OutputScene {
    label: &'static str,
    case: &'static str,
    sets: &'static [&'static str],
    repeats: usize,
}

/// Wall time of one whole `sph-cli run` (setup, time loop, closing the file), s.
fn time_cli(case: &Path, sets: &[&str], threads: usize, output: Option<&Path>) -> Result<f64> {
    let mut args = vec!["sph-cli".to_string(), "run".into(), case.display().to_string()];
    for s in sets {
        args.extend(["--set".into(), s.to_string()]);
    }
    args.extend(["--threads".into(), threads.to_string()]);
    match output {
        Some(p) => args.extend(["--out".into(), p.display().to_string(), "--overwrite".into()]),
        None => args.push("--no-output".into()),
    }
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let started = Instant::now();
    let code = sph_cli::execute(&args, &mut out, &mut err);
    let seconds = started.elapsed().as_secs_f64();
    anyhow::ensure!(code == 0, "{}: {}", args.join(" "), String::from_utf8_lossy(&err));
    Ok(seconds)
}

/// `cargo xtask bench output`: a run with its MCAP output against `--no-output`, at
/// the default output interval; medians of interleaved repeats (A, B, A, B, ...).
pub fn output_overhead(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let scenes = [
        OutputScene { label: "plate, 5 mm, to 190 s (static)", case: "plate-conduction", sets: &[], repeats: 15 },
        OutputScene {
            label: "Table 1 cavity γ = 1, 40², to 150 s (fluid)",
            case: "peacock-cavity",
            sets: &["resolution.spacing=0.025", "time.end=150"],
            repeats: 5,
        },
        OutputScene {
            label: "de Vahl Davis cavity, 40², to 0.02 (fluid)",
            case: "vahl-davis-cavity",
            sets: &["time.end=0.02"],
            repeats: 5,
        },
    ];
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let file = dir.join("overhead.mcap");
    let mut text = String::from(
        "# Output overhead\n\nWhole `sph-cli run` calls (setup, time loop, closing the file) with the MCAP output \
         at the default output interval against `--no-output`; medians of interleaved repeats.\n\n\
         | scene | threads | frames | file (MB) | with output (s) | without (s) | overhead |\n|---|---|---|---|---|---|---|\n",
    );
    let mut rows = Vec::new();
    for scene in &scenes {
        let case = sph_verification::CaseFolder::new(&crate::workspace_root(), scene.case).case_file();
        for threads in [1, cores.min(2)] {
            let (mut with, mut without) = (Vec::new(), Vec::new());
            for _ in 0..scene.repeats {
                with.push(time_cli(&case, scene.sets, threads, Some(&file))?);
                without.push(time_cli(&case, scene.sets, threads, None)?);
            }
            let run = sph_io::RunFile::open(&file)?;
            let (a, b) = (median(with), median(without));
            let overhead = a / b - 1.0;
            let line = format!(
                "| {} | {threads} | {} | {:.1} | {a:.3} | {b:.3} | {:+.1} % |",
                scene.label,
                run.frame_times().len(),
                run.size as f64 / 1e6,
                100.0 * overhead
            );
            println!("{line}");
            writeln!(text, "{line}")?;
            rows.push(serde_json::json!({
                "scene": scene.label, "threads": threads, "frames": run.frame_times().len(),
                "bytes": run.size, "with_output_s": a, "without_output_s": b, "overhead": overhead,
                "repeats": scene.repeats,
            }));
        }
    }
    let _ = std::fs::remove_file(&file);
    std::fs::write(dir.join("output.md"), &text)?;
    std::fs::write(dir.join("output.json"), serde_json::to_string_pretty(&rows)? + "\n")?;
    println!("written {}", dir.join("output.md").display());
    Ok(())
}

/// `cargo xtask bench check`: the peak memory of a static scene's runs with its operator
/// stored and computed at every step (`conduction.operator`), and of `sph-cli check`
/// (what [`sph_integrate::check::CheckPlan`] builds: the computed operator's pairs and
/// Gershgorin step); the plate at 160k particles and the cube at 125k and 1M. Each a
/// fresh child process on 2 threads: `check` three times (median time, largest peak),
/// each run of three steps once, with its conduction stage per step (the operator's
/// product; the computed one computes every coefficient). DIR/check.md, DIR/check.json.
pub fn check_memory(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(2);
    let mut text = format!(
        "# Memory of static scenes: the operator stored, computed, and `check`\n\n{}, {threads} threads. Peak \
         resident memory (VmHWM) of a fresh process, over all particles (material and wall ghosts); \
         conduction: the stage's seconds per step of a 3-step run.\n\n\
         | scene | particles (+ ghosts) | pairs | stored: peak | B/particle | conduction s/step | computed: peak | B/particle | conduction s/step | check: peak | B/particle | s (median of 3) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
        machine()
    );
    let mut rows = Vec::new();
    let scenes = [
        ("plate, cubic spline 1.5 dx", "plate-conduction", "400² = 160k", 0.00125),
        ("cube, quintic spline 1.5 dx", "cube-conduction", "50³ = 125k", 0.002),
        ("cube, quintic spline 1.5 dx", "cube-conduction", "100³ = 1M", 0.001),
    ];
    for (scene, case, size, dx) in scenes {
        let config = |storage: &str| Config {
            scene: "static",
            case,
            size,
            sets: vec![format!("resolution.spacing={dx}"), format!("conduction.operator=\"{storage}\"")],
            steps: Some(3),
        };
        let checks: Vec<Value> =
            (0..3).map(|_| child("bench-check", &config("stored"), None, threads)).collect::<Result<_>>()?;
        let stored = run_child(&config("stored"), threads)?;
        let computed = run_child(&config("computed"), threads)?;
        let number = |v: &Value, key: &str| v[key].as_f64().unwrap_or(f64::NAN);
        let all = number(&checks[0], "particles") + number(&checks[0], "wall_particles");
        let check_peak = checks.iter().map(|c| number(c, "peak_memory_bytes")).fold(0.0, f64::max);
        let check_seconds = median(checks.iter().map(|c| number(c, "seconds")).collect());
        let conduction = |run: &Value| {
            let stages = run["stages"].as_array().cloned().unwrap_or_default();
            let seconds = stages.iter().find(|s| s[0] == "conduction").and_then(|s| s[1].as_f64());
            seconds.unwrap_or(f64::NAN) / number(run, "steps")
        };
        let peak = |run: &Value| number(run, "peak_memory_bytes");
        let line = format!(
            "| {scene}, dx = {dx} m | {:.0} (+ {:.0}) | {:.3e} | {:.0} MB | {:.0} | {:.3} | {:.0} MB | {:.0} | {:.3} | {:.0} MB | {:.0} | {check_seconds:.2} |",
            number(&checks[0], "particles"),
            number(&checks[0], "wall_particles"),
            number(&checks[0], "pairs"),
            peak(&stored) / 1e6,
            peak(&stored) / all,
            conduction(&stored),
            peak(&computed) / 1e6,
            peak(&computed) / all,
            conduction(&computed),
            check_peak / 1e6,
            check_peak / all,
        );
        println!("{line}");
        writeln!(text, "{line}")?;
        rows.push(json!({"case": case, "spacing": dx, "check": checks, "stored": stored, "computed": computed}));
    }
    std::fs::write(dir.join("check.md"), &text)?;
    std::fs::write(dir.join("check.json"), serde_json::to_string_pretty(&rows)? + "\n")?;
    println!("written {}", dir.join("check.md").display());
    Ok(())
}

/// `xtask bench-check CASE [--set K=V]...`: what `check` builds, in this process; prints
/// one JSON line (particles, pairs, seconds, peak memory) for the parent.
pub fn bench_check(args: &[String]) -> Result<()> {
    let case_file = args.first().context("bench-check CASE [--set K=V]...")?;
    let sets = overrides(&args[1..]);
    let case = Case::load(Path::new(case_file), &sets)?;
    fn plan<const D: usize>(case: &Case, file: &str) -> Result<Value> {
        let started = Instant::now();
        let plan = sph_integrate::check::CheckPlan::new(build_scene::<D>(case, file)?);
        let (material, walls) = plan.counts();
        Ok(json!({
            "particles": material, "wall_particles": walls, "pairs": plan.pair_count(),
            "seconds": started.elapsed().as_secs_f64(), "peak_memory_bytes": sph_io::peak_resident_bytes(),
            "threads": rayon::current_num_threads(),
        }))
    }
    let line = match case.case.dimension {
        3 => plan::<3>(&case, case_file)?,
        _ => plan::<2>(&case, case_file)?,
    };
    println!("{line}");
    Ok(())
}
