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
