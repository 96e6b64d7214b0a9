//! `cargo xtask bench`: whole-run throughput of the 5 mm plate, median of repeated runs.
//!
//! Whole runs, not micro-benchmarks, because particle-steps per second of a
//! complete case is what peers report (shared/notes/ecosystem.md).

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use sph_integrate::Simulation;
use sph_setup::{Case, build_scene};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
}

pub fn bench(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/plate-conduction.toml");
    let mut text = String::from(
        "# Benchmarks\n\nWhole runs of `cases/plate-conduction.toml` to 190 s (NForm, quintic spline, h = 1.5 dx); \
         median over repeats. Particle-steps/s counts plate particles × steps / run time (setup excluded).\n\n\
         | spacing (mm) | threads | particles | steps | setup (s, median) | run (s, median) | particle-steps/s | pair interactions/s | repeats |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    for spacing in [0.005, 0.0025] {
        for threads in [1, cores.min(2)] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
            let case = Case::load(&path, &[format!("resolution.spacing={spacing}")])?;
            let repeats = if spacing < 0.004 { 3 } else { 9 };
            let (mut setups, mut runs) = (Vec::new(), Vec::new());
            let (mut particles, mut steps, mut pairs) = (0, 0, 0);
            for _ in 0..repeats {
                pool.install(|| -> Result<()> {
                    let t0 = Instant::now();
                    let mut sim = Simulation::new(build_scene::<2>(&case, "plate")?);
                    setups.push(t0.elapsed().as_secs_f64());
                    let t1 = Instant::now();
                    sim.run(u64::MAX, |_| {});
                    runs.push(t1.elapsed().as_secs_f64());
                    (particles, steps, pairs) = (sim.scene.material_count, sim.step_count, sim.pair_count());
                    Ok(())
                })?;
            }
            let run = median(runs);
            let rate = particles as f64 * steps as f64 / run;
            let pair_rate = pairs as f64 * steps as f64 / run;
            let line = format!(
                "| {} | {threads} | {particles} | {steps} | {:.4} | {run:.4} | {rate:.3e} | {pair_rate:.3e} | {repeats} |",
                spacing * 1000.0,
                median(setups)
            );
            println!("{line}");
            writeln!(text, "{line}")?;
        }
    }
    let out = dir.join("bench.md");
    std::fs::write(&out, text)?;
    println!("written {}", out.display());
    Ok(())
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
        Some(p) => args.extend(["--out".into(), p.display().to_string()]),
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
    let cases = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases");
    let scenes = [
        OutputScene { label: "plate, 5 mm, to 190 s (static)", case: "plate-conduction.toml", sets: &[], repeats: 15 },
        OutputScene {
            label: "Table 1 cavity γ = 1, 40², to 150 s (fluid)",
            case: "peacock-cavity.toml",
            sets: &["resolution.spacing=0.025", "time.end=150"],
            repeats: 5,
        },
        OutputScene {
            label: "de Vahl Davis cavity, 40², to 0.02 (fluid)",
            case: "vahl-davis-cavity.toml",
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
        let case = cases.join(scene.case);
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
