//! `cargo xtask bench ranks`: the rank count as a dimension of the benchmarks. The
//! static scenes: the plate (2D) at about 10k, 40k and 160k particles and the cube (3D)
//! at 8k and 64k; the fluids: the dam break and the Peacock cavity at 40k and 160k;
//! each as 1 rank x 1 thread,
//! 1 x 2 and 2 x 1, each a fresh `sph-cli run` (built with `--features mpi`, under
//! `mpirun` for 2 ranks) without output, timed by its summary; the exchange stage and
//! the values moved per step beside it, a check that every layout ends with the same
//! bits, and the scaling model fitted to them ([`projection`]). `target/bench/ranks.md`
//! and `ranks.json`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result};
use serde_json::{Value, json};

/// One benchmark scene: (name, case folder, nominal size, spacing m, simulated end s).
/// The end times give about 2,000, 800 and 400 steps of the plate, 300 and 200 of the
/// cube, and of the fluids: the dam break (column a = 0.05715 m at a/dx = 141 and 282,
/// 40k and 160k fluid particles; about 200 steps) and the Peacock cavity (200² and 400²;
/// 150 and 80 steps).
const SCENES: [(&str, &str, &str, f64, f64); 9] = [
    ("plate", "plate-conduction", "10k", 0.005, 781.0),
    ("plate", "plate-conduction", "40k", 0.0025, 78.1),
    ("plate", "plate-conduction", "160k", 0.00125, 9.77),
    ("cube", "cube-conduction", "8k", 0.005, 117.0),
    ("cube", "cube-conduction", "64k", 0.0025, 19.5),
    ("dam break", "dam-break", "40k", 0.05715 / 141.0, 0.0018),
    ("dam break", "dam-break", "160k", 0.05715 / 282.0, 0.0009),
    ("Peacock cavity", "peacock-cavity", "40k", 0.005, 15.3),
    ("Peacock cavity", "peacock-cavity", "160k", 0.0025, 4.08),
];

/// (ranks, threads per rank).
const LAYOUTS: [(usize, usize); 3] = [(1, 1), (1, 2), (2, 1)];

const REPEATS: usize = 3;

/// Builds the MPI-enabled binary and copies it aside, so that later builds leave it.
fn mpi_binary(dir: &Path) -> Result<PathBuf> {
    let root = crate::workspace_root();
    let mpirun = Command::new("mpirun").arg("--version").output();
    anyhow::ensure!(
        mpirun.is_ok_and(|o| o.status.success()),
        "cargo xtask bench ranks needs OpenMPI: apt-get install openmpi-bin libopenmpi-dev libclang-dev"
    );
    println!("building sph-cli with --features mpi");
    let status = Command::new(env!("CARGO"))
        .args(["build", "--release", "-p", "sph-cli", "--features", "mpi"])
        .current_dir(&root)
        .status()?;
    anyhow::ensure!(status.success(), "cargo build -p sph-cli --features mpi failed");
    let binary = dir.join("sph-cli-mpi");
    std::fs::copy(root.join("target/release/sph-cli"), &binary)?;
    Ok(binary)
}

/// One run; its summary.
fn run(
    binary: &Path,
    dir: &Path,
    (ranks, threads): (usize, usize),
    case: &str,
    spacing: f64,
    end: f64,
) -> Result<Value> {
    let summary = dir.join(format!("ranks-{ranks}x{threads}.json"));
    let _ = std::fs::remove_file(&summary);
    let mut command = if ranks == 1 {
        Command::new(binary)
    } else {
        let mut c = Command::new("mpirun");
        c.args(["-n", &ranks.to_string(), "--bind-to", "none"]).arg(binary);
        c.env("OMPI_ALLOW_RUN_AS_ROOT", "1").env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
        c
    };
    let case = sph_verification::CaseFolder::new(&crate::workspace_root(), case).case_file();
    command.arg("run").arg(case).args(["--threads", &threads.to_string(), "--no-output", "--summary"]);
    command.arg(&summary);
    command.args(["--set", &format!("resolution.spacing={spacing}"), "--set", &format!("time.end={end}")]);
    let output = command.output()?;
    anyhow::ensure!(output.status.success(), "{ranks} x {threads}: {}", String::from_utf8_lossy(&output.stderr));
    Ok(serde_json::from_str(&std::fs::read_to_string(&summary)?)?)
}

/// The end of a run as bits: every record (energies, wall heat, probes), the last
/// thermal energy and wall heat.
fn fingerprint(summary: &Value) -> String {
    let keep = ["diagnostics", "thermal_energy_final", "wall_heat", "probes", "steps"];
    keep.iter().map(|k| summary[*k].to_string()).collect::<Vec<_>>().join("|")
}

pub fn bench_ranks(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let binary = mpi_binary(dir)?;
    let mut rows = Vec::new();
    let mut text = String::new();
    writeln!(
        text,
        "# Benchmarks across ranks\n\n`cargo xtask bench ranks` on {}. The static scenes (the plate, 2D; the cube, \
         3D) and the fluids (the dam break, the Peacock cavity; 2D) to a fixed simulated time, no output; each entry is the median of {REPEATS} fresh runs (`mpirun -n 2 --bind-to none` \
         for 2 ranks), timed by the run summary's time loop. \"Exchange\" is the `exchange` stage: halo exchange, \
         the all-reduce of the exact wall-heat sum (73 integers) and the two one-value all-reduces of each step, and the gathers of the diagnostics \
         records. Values moved are 8-byte reals per step of the busiest rank (halo sent + received + the words of \
         the wall-heat all-reduce). A fluid shares its evaluation by replicated data (docs/ranks.md): its \
         exchange is the gathers of each pass's per-particle results, and its values moved are those put into \
         and received from them per step. Every layout's records, probes, energy and wall heat are compared bit for bit.\n",
        crate::bench::machine()
    )?;
    writeln!(
        text,
        "| scene | particles | ranks x threads | steps | wall s | particle-steps/s | vs 1 x 1 | exchange per step | values moved per step | peak B per material particle (rank 0; the peak includes the wall ghosts) | same bits |\n|---|---|---|---|---|---|---|---|---|---|---|"
    )?;
    for (scene, case, size, spacing, end) in SCENES {
        let mut base = None;
        let mut reference = None;
        for layout in LAYOUTS {
            let runs: Vec<Value> =
                (0..REPEATS).map(|_| run(&binary, dir, layout, case, spacing, end)).collect::<Result<_>>()?;
            let (pick, wall) = crate::bench::median_run(&runs).context("at least one run")?;
            let steps = pick["steps"].as_u64().unwrap_or(0) as f64;
            let particles = pick["particles"].as_u64().unwrap_or(0) as f64;
            let exchange = pick["stage_seconds"]
                .as_array()
                .and_then(|a| a.iter().find(|s| s[0] == "exchange"))
                .and_then(|s| s[1].as_f64())
                .unwrap_or(0.0);
            let moved = pick["exchange_per_step"]
                .as_array()
                .map(|a| a.iter().map(|e| (0..3).map(|k| e[k].as_u64().unwrap_or(0)).sum::<u64>()).max().unwrap_or(0))
                .unwrap_or(0);
            let rate = particles * steps / wall;
            let base_rate = *base.get_or_insert(rate);
            let print = fingerprint(pick);
            let same = runs.iter().all(|r| fingerprint(r) == print) && *reference.get_or_insert(print.clone()) == print;
            anyhow::ensure!(same, "{scene} {size}, {} x {}: other bits than 1 x 1", layout.0, layout.1);
            let peak = pick["peak_memory_bytes"].as_f64().map_or(f64::NAN, |b| b / particles);
            let line = format!(
                "| {scene} {size} | {particles} | {} x {} | {steps} | {wall:.3} | {rate:.3e} | {:.2} | {:.1} µs ({:.1} %) | {} ({:.1} kB) | {peak:.0} | yes |",
                layout.0,
                layout.1,
                rate / base_rate,
                1e6 * exchange / steps,
                100.0 * exchange / wall,
                moved,
                moved as f64 * 8.0 / 1000.0
            );
            println!("{line}");
            writeln!(text, "{line}")?;
            rows.push(json!({
                "scene": scene, "size": size, "spacing": spacing, "end_time": end, "ranks": layout.0, "threads": layout.1,
                "particles": particles, "steps": steps, "wall_seconds_median": wall, "repeats": REPEATS,
                "particle_steps_per_second": rate, "exchange_seconds": exchange,
                "values_moved_per_step": moved, "exchange_per_step": pick["exchange_per_step"],
                "peak_bytes_per_particle": peak,
            }));
        }
    }
    text.push_str(&projection(&rows)?);
    text.push_str(&fluid_projection(&rows)?);
    std::fs::write(dir.join("ranks.md"), text)?;
    std::fs::write(
        dir.join("ranks.json"),
        serde_json::to_string_pretty(&json!({"machine": crate::bench::machine(), "runs": rows}))? + "\n",
    )?;
    println!("written {} and {}", dir.join("ranks.md").display(), dir.join("ranks.json").display());
    Ok(())
}

/// What the model assumes of a cluster: MPI latency per message, s, and bandwidth per
/// rank, B/s (InfiniBand EDR, 100 Gb/s, shared by a node's off-node halo streams).
const LATENCY: f64 = 2e-6;
const BANDWIDTH: f64 = 10e9;
/// The cube's kernel (quintic spline, h = 1.5 dx): support 4.5 dx, so a halo is the 4
/// lattice layers within it on each side.
const HALO_LAYERS: f64 = 4.0;

/// The scaling model: a step of N particles on P ranks takes
/// t = N / (P R η) + w N / (P R) + t_halo + t_reduce, with R the 1 x 1 rate, η the
/// 2 x 1 efficiency and w the exchange stage's share of the 2 x 1 step (waiting for the
/// slower rank), both fitted to the largest cube here; t_halo = messages α + 8 h / β
/// for h halo values, t_reduce = 3 all-reduces of 2 ⌈log2 P⌉ α. Slabs (what runs now)
/// and cubic blocks (what recursive bisection would give) for the 3D cube.
fn projection(rows: &[Value]) -> Result<String> {
    let get = |layout: (usize, usize)| {
        rows.iter()
            .rev()
            .find(|r| r["scene"] == "cube" && r["ranks"] == layout.0 && r["threads"] == layout.1)
            .context("the cube rows")
    };
    let (one, two) = (get((1, 1))?, get((2, 1))?);
    let rate = one["particle_steps_per_second"].as_f64().unwrap_or(f64::NAN);
    let efficiency = two["particle_steps_per_second"].as_f64().unwrap_or(f64::NAN) / (2.0 * rate);
    let steps = two["steps"].as_f64().unwrap_or(1.0);
    let wait = two["exchange_seconds"].as_f64().unwrap_or(0.0) / two["wall_seconds_median"].as_f64().unwrap_or(1.0);
    let peak = one["peak_bytes_per_particle"].as_f64().unwrap_or(f64::NAN);
    let measured_exchange = two["exchange_seconds"].as_f64().unwrap_or(0.0) / steps;
    let moved = two["values_moved_per_step"].as_f64().unwrap_or(0.0);
    let mut text = String::new();
    writeln!(
        text,
        "\n## Scaling model (3D, static conduction)\n\nFitted to the cube at {:.0} particles on this machine: \
         R = {rate:.3e} particle-steps/s on 1 rank x 1 thread; 2 ranks reach η = {efficiency:.2} of twice that \
         (two ranks share one memory system); the exchange stage is w = {:.1} % of the 2-rank step. Checked against \
         the measurement: the bytes and latency of the 2-rank step ({moved} values, 2 messages and 3 all-reduces) \
         come to {:.1} µs at the cluster figures below, and {:.1} µs at shared-memory figures (0.5 µs, 5 GB/s), \
         against {:.1} µs measured: the exchange stage is waiting for the slower rank, not moving data, and the \
         model keeps that share as w.\n\nAssumed: latency α = {} µs per message, bandwidth β = {} GB/s per rank, \
         a halo of {HALO_LAYERS} lattice layers (the quintic spline at h = 1.5 dx), one rank per core, the cube \
         n particles on a side (N = n³). Slabs (what runs now) are n/P particles thick and send {HALO_LAYERS} · 2 n² \
         values to up to ⌈{HALO_LAYERS} P/n⌉ ranks on each side; cubic blocks (recursive bisection, not built) of \
         side m = n/P^(1/3) send (m + 2 · {HALO_LAYERS})³ − m³ values to 26 neighbours. Strong-scaling efficiency is \
         t(1)/(P t(P)) with t(1) = N/R; weak scaling holds N/P = 1e5.\n",
        one["particles"].as_f64().unwrap_or(0.0),
        100.0 * wait,
        1e6 * (2.0 * LATENCY + 8.0 * moved / BANDWIDTH + 6.0 * LATENCY),
        1e6 * (2.0 * 0.5e-6 + 8.0 * moved / 5e9 + 6.0 * 0.5e-6),
        1e6 * measured_exchange,
        LATENCY * 1e6,
        BANDWIDTH / 1e9
    )?;
    writeln!(
        text,
        "| N | P | step, slabs | strong efficiency, slabs | halo MB per rank, slabs | step, blocks | strong efficiency, blocks | halo MB per rank, blocks |\n|---|---|---|---|---|---|---|---|"
    )?;
    let step = |n_total: f64, ranks: f64, halo: f64, messages: f64| {
        let compute = n_total / (ranks * rate * efficiency) + wait * n_total / (ranks * rate);
        let reduce = 3.0 * 2.0 * ranks.log2().ceil() * LATENCY;
        compute + messages * LATENCY + 8.0 * halo / BANDWIDTH + reduce
    };
    for n_total in [1e7_f64, 1e8] {
        let n = n_total.cbrt();
        for ranks in [64.0, 256.0, 1024.0] {
            let slab_halo = 2.0 * HALO_LAYERS * n * n;
            let slab_messages = 4.0 * (HALO_LAYERS * ranks / n).ceil().max(1.0);
            let m = n / ranks.cbrt();
            let block_halo = (m + 2.0 * HALO_LAYERS).powi(3) - m.powi(3);
            let (slab, block) =
                (step(n_total, ranks, slab_halo, slab_messages), step(n_total, ranks, block_halo, 52.0));
            let serial = n_total / rate;
            writeln!(
                text,
                "| {n_total:.0e} | {ranks} | {:.2} ms | {:.0} % | {:.1} | {:.2} ms | {:.0} % | {:.2} |",
                1e3 * slab,
                100.0 * serial / (ranks * slab),
                8.0 * slab_halo / 1e6,
                1e3 * block,
                100.0 * serial / (ranks * block),
                8.0 * block_halo / 1e6
            )?;
        }
    }
    writeln!(text, "\nWeak scaling, N/P = 1e5 (blocks):\n\n| P | N | step | efficiency |\n|---|---|---|---|")?;
    for ranks in [64.0, 256.0, 1024.0] {
        let n_total = 1e5 * ranks;
        let m = 1e5_f64.cbrt();
        let block = step(n_total, ranks, (m + 2.0 * HALO_LAYERS).powi(3) - m.powi(3), 52.0);
        let alone = 1e5 / (rate * efficiency) + wait * 1e5 / rate;
        writeln!(text, "| {ranks} | {n_total:.1e} | {:.2} ms | {:.0} % |", 1e3 * block, 100.0 * alone / block)?;
    }
    writeln!(
        text,
        "\nMemory: every rank holds the whole scene's particle arrays and, while it assembles, the whole operator \
         (setup is replicated; only the operator's rows are kept per rank), so the peak is about {peak:.0} B per \
         particle of the whole scene on every rank. A node of 256 GB then fits N = {:.1e} with one rank per node \
         (threads inside it), or {:.1e} with 32 ranks per node. With setup distributed (each rank building its \
         slab and halo only) the node's share would be N/nodes: the 1e8-particle cube at {peak:.0} B per particle \
         needs {:.0} GB, {:.0} nodes of 256 GB.",
        256e9 / peak,
        256e9 / (32.0 * peak),
        1e8 * peak / 1e9,
        (1e8 * peak / 256e9).ceil()
    )?;
    Ok(text)
}

/// The replicated-data fluid projected (`sph_physics::fluid::split`), fitted to the
/// largest dam break here: a step of N particles on P ranks takes
/// t = t1 (s + (1 − s)/P) + (P − 1)/P · N b/β + 3 · 2 ⌈log2 P⌉ α, with t1 the 1 x 1 step,
/// s the share of it that every rank repeats (from the 2 x 1 step less its exchange)
/// and b the bytes a particle's rows put into the gathers per step.
fn fluid_projection(rows: &[Value]) -> Result<String> {
    let get = |layout: (usize, usize)| {
        rows.iter()
            .rev()
            .find(|r| r["scene"] == "dam break" && r["ranks"] == layout.0 && r["threads"] == layout.1)
            .context("the dam-break rows")
    };
    let (one, two) = (get((1, 1))?, get((2, 1))?);
    let value = |r: &Value, k: &str| r[k].as_f64().unwrap_or(f64::NAN);
    let (particles, steps) = (value(one, "particles"), value(one, "steps"));
    let t1 = value(one, "wall_seconds_median") / steps;
    let t2 = value(two, "wall_seconds_median") / value(two, "steps");
    let x2 = value(two, "exchange_seconds") / value(two, "steps");
    let repeated = (2.0 * (t2 - x2) / t1 - 1.0).clamp(0.0, 1.0);
    // Values moved per step by the busiest rank: its rows out, the other rank's in.
    let moved = value(two, "values_moved_per_step");
    let bytes = 8.0 * moved / particles;
    let peak = value(one, "peak_bytes_per_particle");
    let mut text = String::new();
    writeln!(
        text,
        "\n## Scaling model (fluid, replicated data)\n\nFitted to the dam break at {particles:.0} fluid particles: \
         t1 = {:.2} ms a step on 1 x 1; on 2 x 1 {:.2} ms, of which {:.2} ms exchange, so every rank repeats \
         s = {:.0} % of the 1 x 1 step (the cell binning, the equation of state, the wall weights, the leapfrog, \
         the checks); each particle's rows put b = {bytes:.0} B into the gathers per step. Checked against the \
         measurement: {moved:.0} values a step at shared-memory figures (5 GB/s) take {:.2} ms against {:.2} ms \
         measured exchange (the rest is waiting for the slower rank). Assumed for a cluster: α = {} µs, β = {} GB/s \
         per rank, three gathers a step, the 2D dam break's rates at every size.\n",
        1e3 * t1,
        1e3 * t2,
        1e3 * x2,
        100.0 * repeated,
        1e3 * 8.0 * moved / 5e9,
        1e3 * x2,
        LATENCY * 1e6,
        BANDWIDTH / 1e9
    )?;
    writeln!(
        text,
        "| N | P | step | strong efficiency | gathered per rank per step | memory per rank |\n|---|---|---|---|---|---|"
    )?;
    for n_total in [1e7_f64, 1e8] {
        for ranks in [2.0, 64.0, 256.0, 1024.0_f64] {
            let serial = t1 * n_total / particles;
            let gather = (ranks - 1.0) / ranks * n_total * bytes / BANDWIDTH;
            let step = serial * (repeated + (1.0 - repeated) / ranks) + gather + 6.0 * ranks.log2().ceil() * LATENCY;
            writeln!(
                text,
                "| {n_total:.0e} | {ranks} | {:.0} ms | {:.1} % | {:.2} GB | {:.0} GB |",
                1e3 * step,
                100.0 * serial / (ranks * step),
                n_total * bytes / 1e9,
                n_total * peak / 1e9
            )?;
        }
    }
    writeln!(
        text,
        "\nThe repeated share caps the speed-up at 1/s = {:.1}x whatever the rank count, the gathers move every \
         particle's rows to every rank each step, and every rank holds the whole state: replicated data serves the \
         ranks of one node, and a fluid beyond one node needs the halo exchange of the static scenes.",
        1.0 / repeated.max(1e-9)
    )?;
    Ok(text)
}
