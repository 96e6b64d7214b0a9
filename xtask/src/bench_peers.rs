//! `cargo xtask bench peers`: the CPU SPH codes that install from the package
//! registries, run on the bench's dam break beside this project in one session
//! (issue 18): PySPH 1.0b2 (`pysph`) and SPlisHSPlasH 2.19.0 (`pysplishsplash`) from
//! PyPI, in a virtual environment the bench creates (`target/bench/peers-venv`). The
//! scene scripts are `xtask/peers/*.py`; each prints one JSON line. Every code runs the
//! same window (t = 0 to 0.02 s, about 1,500 steps) at this project's mean time step,
//! on 1 and 2 threads, repeats interleaved; `target/bench/peers.md` and `peers.json`.
//! A benchmark, never part of `cargo test` or CI.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result};
use serde_json::{Value, json};

use crate::bench::{dam_break_window, machine};

/// Simulated window, s: the side-by-side with DualSPHysics.
const END: f64 = 0.02;
const REPEATS: usize = 3;
/// The dam break's column width a, m (`cases/dam-break`).
const COLUMN_WIDTH: f64 = 0.05715;
/// The pinned peers (`pip install`).
const PACKAGES: [&str; 2] = ["pysph==1.0b2", "pysplishsplash==2.19.0"];

#[derive(Clone, Copy, PartialEq)]
enum Code {
    Project,
    PySph,
    SplishSplash,
}

impl Code {
    const ALL: [Code; 3] = [Code::Project, Code::PySph, Code::SplishSplash];
    fn name(self) -> &'static str {
        match self {
            Code::Project => "this project (f64)",
            Code::PySph => "PySPH 1.0b2 (Cython, OpenMP, f64)",
            Code::SplishSplash => "SPlisHSPlasH 2.19.0 (C++, OpenMP, f32)",
        }
    }
}

/// The virtual environment with the peers installed; created on first use.
fn environment(dir: &Path) -> Result<PathBuf> {
    let venv = dir.join("peers-venv");
    let python = venv.join("bin/python");
    if !python.exists() {
        println!("creating {}", venv.display());
        let status = Command::new("python3").args(["-m", "venv"]).arg(&venv).status();
        anyhow::ensure!(
            status.is_ok_and(|s| s.success()),
            "cannot create a Python virtual environment at {} (python3 -m venv)",
            venv.display()
        );
    }
    let installed = Command::new(&python)
        .args(["-c", "import pysph, pysplishsplash"])
        .env("LD_PRELOAD", libgl().unwrap_or_default())
        .output();
    if !installed.is_ok_and(|o| o.status.success()) {
        println!("pip install {} (PySPH builds its Cython extensions: minutes)", PACKAGES.join(" "));
        let status = Command::new(venv.join("bin/pip")).arg("install").args(PACKAGES).status()?;
        anyhow::ensure!(status.success(), "pip install {} failed in {}", PACKAGES.join(" "), venv.display());
    }
    Ok(python)
}

/// The system's libGL, which the SPlisHSPlasH wheel's extension needs preloaded (it
/// links OpenGL for its viewer; without the preload its import crashes).
fn libgl() -> Option<PathBuf> {
    ["/usr/lib/x86_64-linux-gnu/libGL.so.1", "/usr/lib64/libGL.so.1", "/usr/lib/libGL.so.1"]
        .iter()
        .map(PathBuf::from)
        .find(|p| p.exists())
}

/// One run of `code` on `threads`: its JSON line, with `particle_steps_per_second` and
/// `pair_interactions_per_second` added.
fn run(code: Code, python: &Path, dir: &Path, threads: usize, step: f64) -> Result<Value> {
    let peers = crate::workspace_root().join("xtask/peers");
    let mut line = match code {
        Code::Project => {
            let run = dam_break_window(threads, END)?;
            let steps = run["steps"].as_f64().unwrap_or(0.0);
            let fluid = run["particles"].as_f64().unwrap_or(0.0);
            json!({
                "code": code.name(), "fluid": run["particles"], "walls": run["wall_particles"], "steps": run["steps"],
                "wall_seconds": run["wall_seconds"], "evaluations_per_step": 1,
                "neighbours_per_fluid": run["pair_interactions"].as_f64().unwrap_or(0.0) / (steps * fluid),
                "method": "number-density WCSPH, continuity density, mirrored wall ghosts, leapfrog",
                "kernel": "Wendland C2, support 2.83 dx", "peak_memory_bytes": run["peak_memory_bytes"],
                "front_m": run["front_m"], "max_speed": run["max_speed"],
            })
        }
        Code::PySph | Code::SplishSplash => {
            let (script, extra): (&str, Vec<String>) = if code == Code::PySph {
                let out = dir.join("peers-pysph").display().to_string();
                ("pysph_dam_break.py", ["--openmp", "--disable-output", "-q", "-d", &out].map(String::from).to_vec())
            } else {
                ("splishsplash_dam_break.py", vec![dir.join("peers-splishsplash").display().to_string()])
            };
            let mut command = Command::new(python);
            command.arg(peers.join(script)).arg(step.to_string()).arg(END.to_string()).args(extra);
            command.env("OMP_NUM_THREADS", threads.to_string());
            if code == Code::SplishSplash {
                let gl = libgl().context("SPlisHSPlasH needs the system's libGL.so.1: apt-get install libgl1")?;
                command.env("LD_PRELOAD", gl);
            }
            let output = command.output().with_context(|| format!("cannot start {}", python.display()))?;
            anyhow::ensure!(
                output.status.success(),
                "{script} exited with {}: {}",
                output.status,
                String::from_utf8_lossy(&output.stderr).lines().rev().take(5).collect::<Vec<_>>().join(" | ")
            );
            let text = String::from_utf8(output.stdout)?;
            serde_json::from_str(text.lines().last().context("no JSON line")?)?
        }
    };
    let number = |k: &str| line[k].as_f64().unwrap_or(f64::NAN);
    let (rate, neighbours) =
        (number("fluid") * number("steps") / number("wall_seconds"), number("neighbours_per_fluid"));
    line["version"] = line["code"].clone();
    line["code"] = json!(code.name());
    line["particle_steps_per_second"] = json!(rate);
    line["pair_interactions_per_second"] = json!(rate * neighbours);
    line["threads"] = json!(threads);
    Ok(line)
}

/// `cargo xtask bench peers`.
pub fn bench_peers(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let python = environment(dir)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let thread_counts: Vec<usize> = if cores >= 2 { vec![1, 2] } else { vec![1] };
    // The project's mean time step over the window sets every peer's fixed step.
    let first = dam_break_window(cores.min(2), END)?;
    let step = END / first["steps"].as_f64().context("steps")?;
    println!("time step {step:.4e} s ({} steps to {END} s)", first["steps"]);
    let mut runs: Vec<Value> = Vec::new();
    let mut failures: Vec<String> = Vec::new();
    for repeat in 0..REPEATS {
        for &threads in &thread_counts {
            for code in Code::ALL {
                if failures.iter().any(|f| f.starts_with(code.name())) {
                    continue;
                }
                match run(code, &python, dir, threads, step) {
                    Ok(line) => {
                        println!(
                            "{} {} threads (repeat {}): {} steps in {:.2} s, {:.3e} particle-steps/s",
                            code.name(),
                            threads,
                            repeat + 1,
                            line["steps"],
                            line["wall_seconds"].as_f64().unwrap_or(f64::NAN),
                            line["particle_steps_per_second"].as_f64().unwrap_or(f64::NAN)
                        );
                        runs.push(line);
                    }
                    Err(e) if code != Code::Project => failures.push(format!("{}: {e:#}", code.name())),
                    Err(e) => return Err(e),
                }
            }
        }
    }
    // The runs first: a report that fails leaves them on disk.
    std::fs::write(
        dir.join("peers.json"),
        serde_json::to_string_pretty(
            &json!({"machine": machine(), "time_step": step, "runs": runs, "failures": failures}),
        )? + "\n",
    )?;
    let text = report(&runs, &failures, &thread_counts, step)?;
    std::fs::write(dir.join("peers.md"), &text)?;
    print!("{text}");
    println!("written {} and {}", dir.join("peers.md").display(), dir.join("peers.json").display());
    Ok(())
}

/// The median run of `code` on `threads` (by wall time), and the median wall time.
fn median_run<'a>(runs: &'a [Value], name: &str, threads: usize) -> Option<(&'a Value, f64)> {
    crate::bench::median_run(runs.iter().filter(|r| r["code"] == name && r["threads"] == threads))
}

fn report(runs: &[Value], failures: &[String], thread_counts: &[usize], step: f64) -> Result<String> {
    let mut text = String::new();
    writeln!(
        text,
        "# Peers on the same scene\n\n`cargo xtask bench peers` on {}. The bench's dam break: a water column a x 2a \
         (a = 0.05715 m) at a/dx = 100, 20,000 fluid particles, in a tank 15a x 3a; Tait EOS γ = 7, c0 = 15 m/s, \
         ν = 5e-4 m²/s, no artificial viscosity; t = 0 to {END} s at this project's mean time step ({step:.4e} s, \
         fixed in the peers). Each code keeps its own walls, integrator and kernel support (columns below). Medians \
         of {REPEATS} interleaved runs, each a fresh process, timing the time loop only. Pair interactions/s = \
         particle-steps/s × neighbours per fluid particle (within the support, self excluded, walls included), one \
         count a step whatever the evaluations a step. The last two columns compare the state each code \
         reaches: how far the fluid reaches along the floor (x/a = 0.995 at rest: the outermost particle centre) and its largest speed.\n",
        machine()
    )?;
    text.push_str(
        "| code | threads | fluid (+ walls) | steps | evaluations a step | neighbours a fluid particle | wall s | \
         particle-steps/s | pair interactions/s | this project's ratio (particle-steps, pairs) | front x/a at the end \
         | largest speed, m/s |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for &threads in thread_counts {
        let ours = median_run(runs, Code::Project.name(), threads);
        for code in Code::ALL {
            let Some((run, wall)) = median_run(runs, code.name(), threads) else { continue };
            let rate = |r: &Value, w: f64| r["fluid"].as_f64().unwrap_or(0.0) * r["steps"].as_f64().unwrap_or(0.0) / w;
            let neighbours = run["neighbours_per_fluid"].as_f64().unwrap_or(f64::NAN);
            let ratio = match ours {
                Some((o, ow)) if code != Code::Project => {
                    let (a, b) = (rate(o, ow), rate(run, wall));
                    let on = o["neighbours_per_fluid"].as_f64().unwrap_or(f64::NAN);
                    format!("{:.2}×, {:.2}×", a / b, (a * on) / (b * neighbours))
                }
                _ => "—".into(),
            };
            writeln!(
                text,
                "| {} | {threads} | {} (+ {}) | {} | {} | {neighbours:.1} | {wall:.2} | {:.2e} | {:.2e} | {ratio} | {:.4} | {:.3} |",
                code.name(),
                run["fluid"],
                run["walls"],
                run["steps"],
                run["evaluations_per_step"],
                rate(run, wall),
                rate(run, wall) * neighbours,
                run["front_m"].as_f64().unwrap_or(f64::NAN) / COLUMN_WIDTH,
                run["max_speed"].as_f64().unwrap_or(f64::NAN),
            )?;
        }
    }
    text.push_str("\n| code | method | kernel |\n|---|---|---|\n");
    for code in Code::ALL {
        if let Some((run, _)) = median_run(runs, code.name(), thread_counts[0]) {
            writeln!(
                text,
                "| {} | {} | {} |",
                code.name(),
                run["method"].as_str().unwrap_or(""),
                run["kernel"].as_str().unwrap_or("")
            )?;
        }
    }
    for failure in failures {
        writeln!(text, "\n**Not run:** {failure}")?;
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(code: Code, threads: usize, wall: f64, neighbours: f64) -> Value {
        json!({"code": code.name(), "threads": threads, "fluid": 1000, "walls": 10, "steps": 100,
               "wall_seconds": wall, "evaluations_per_step": 1, "neighbours_per_fluid": neighbours,
               "method": "m", "kernel": "k", "front_m": 0.05715, "max_speed": 0.25})
    }

    #[test]
    fn the_report_takes_medians_and_ratios_of_particle_steps_and_pairs() {
        let runs = vec![
            line(Code::Project, 1, 1.0, 20.0),
            line(Code::Project, 1, 3.0, 20.0),
            line(Code::Project, 1, 2.0, 20.0),
            line(Code::SplishSplash, 1, 4.0, 10.0),
        ];
        let text = report(&runs, &["PySPH: not installed".into()], &[1], 1e-5).unwrap();
        // Medians 2 s and 4 s: 5e4 and 2.5e4 particle-steps/s; pairs 1e6 and 2.5e5 a second.
        assert!(text.contains("| 2.00 | 5.00e4 | 1.00e6 | — | 1.0000 | 0.250 |"), "{text}");
        assert!(text.contains("| 4.00 | 2.50e4 | 2.50e5 | 2.00×, 4.00× |"), "{text}");
        assert!(text.contains("**Not run:** PySPH: not installed"), "{text}");
        assert!(!text.contains("PySPH 1.0b2 (Cython"), "a code with no run has no row: {text}");
    }
}
