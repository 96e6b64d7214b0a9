//! Project tasks: `cargo xtask verify` (verification report), `cargo xtask table1` (the paper's
//! Table 1) and `cargo xtask bench`.

mod bench;
mod cavity;
mod chart;
mod failure;
mod plot;
mod table1;
mod verify;
mod verify_fluid;

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Result;

const USAGE: &str = "usage: cargo xtask <verify | table1 | cavity | chart | bench> [--out DIR] [--threads N] [--only SECTION]\n\
  verify  run the verification cases, write DIR/report.md with charts (default target/verify), exit 1 on any failed tolerance;\n\
          --only runs the sections whose name contains SECTION (plate, convergence, lattice, energy, two-materials, cube,\n\
          hydrostatic, poiseuille, couette, dam-break, momentum, fluid-energy, cavity, chart, failure)\n\
  table1  run the paper's Table 1 (twelve runs of cases/peacock-cavity.toml), write DIR/table1.md and pictures\n\
          (default target/verify); --set KEY=VALUE overrides the case, --config GAMMA,C0SQ picks rows,\n\
          --check compares the full sweep with the insta snapshot xtask/snapshots/table1_full.snap (exit 1 if changed),\n\
          --convergence runs two rows at 20², 40², 60², 80² particles instead (DIR/table1-convergence.md)\n\
  cavity  the de Vahl Davis (1983) cavity, both buoyancy models, Ra = 1e3, 1e4, 1e5 at 20² and 40²;\n\
          write DIR/cavity.md, pictures and DIR/cavity-runs.json (default target/verify); --cells N,M,\n\
          --ra A,B and --model boussinesq|equation_of_state pick the runs; --merge DIR,DIR makes one report\n\
          from earlier studies' cavity-runs.json (a later DIR's run replaces an earlier one's)\n\
  chart   speed against accuracy: the plate over spacing x kernel x h/dx x form, errors against wall time with the\n\
          Pareto front (DIR/chart.md and pictures; also a section of verify)\n\
  bench   whole-scene benchmarks: the plate, the Peacock cavity and the dam break at 2.5k-160k particles on 1 and\n\
          2 threads, with stage profiles and peak memory; DIR/report.md and DIR/bench.json (default target/bench);\n\
          --only SCENE picks scenes (plate, Peacock, dam); `bench output` times runs with and without their MCAP\n\
          output (DIR/output.md, DIR/output.json)";

fn main() {
    match real_main() {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(2);
        }
    }
}

fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask/ has a parent").to_path_buf()
}

fn real_main() -> Result<i32> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    // `xtask --threads N bench-run ...` (the bench's children): pool first, then the run.
    if args.first().is_some_and(|a| a == "--threads") && args.get(2).is_some_and(|a| a == "bench-run") {
        let n: usize = args[1].parse()?;
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global()?;
        args.drain(..2);
        bench::bench_run(&args[1..])?;
        return Ok(0);
    }
    let task = args.first().map(String::as_str).unwrap_or("");
    let mut out: Option<PathBuf> = None;
    let mut threads: Option<usize> = None;
    let mut only: Option<String> = None;
    let mut overrides: Vec<String> = Vec::new();
    let mut configs: Vec<(f64, f64)> = Vec::new();
    let mut check = false;
    let mut convergence = false;
    let mut cells: Vec<usize> = Vec::new(); // empty: the default study
    let mut rayleighs: Vec<f64> = Vec::new();
    let mut models: Vec<cavity::Model> = Vec::new();
    let mut merge: Vec<PathBuf> = Vec::new();
    let mut positional: Vec<String> = Vec::new();
    let mut rest = args.iter().skip(1);
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--out" => out = rest.next().map(PathBuf::from),
            "--threads" => threads = rest.next().and_then(|n| n.parse().ok()),
            "--only" => only = rest.next().cloned(),
            "--set" => overrides.extend(rest.next().cloned()),
            "--check" => check = true,
            "--convergence" => convergence = true,
            "--cells" => {
                cells.extend(rest.next().iter().flat_map(|c| c.split(',')).filter_map(|c| c.parse::<usize>().ok()))
            }
            "--model" => models.extend(rest.next().and_then(|m| cavity::Model::parse(m))),
            "--merge" => merge.extend(rest.next().iter().flat_map(|c| c.split(',')).map(PathBuf::from)),
            "--ra" => {
                rayleighs.extend(rest.next().iter().flat_map(|c| c.split(',')).filter_map(|c| c.parse::<f64>().ok()))
            }
            "--config" => {
                let parsed = rest.next().and_then(|c| {
                    let (g, k) = c.split_once(',')?;
                    Some((g.parse().ok()?, k.parse().ok()?))
                });
                match parsed {
                    Some(c) => configs.push(c),
                    None => {
                        eprintln!("--config takes GAMMA,C0SQ (for example 1,0.01)\n{USAGE}");
                        return Ok(2);
                    }
                }
            }
            other if !other.starts_with('-') && positional.is_empty() => positional.push(other.to_string()),
            other => {
                eprintln!("unknown argument `{other}`\n{USAGE}");
                return Ok(2);
            }
        }
    }
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global()?;
    }
    match task {
        "verify" => {
            let dir = out.unwrap_or_else(|| workspace_root().join("target/verify"));
            let report = verify::verify(&dir, only.as_deref())?;
            let failed = report.checks.iter().filter(|c| !c.pass).count();
            let mut text = format!(
                "# Verification report\n\nGenerated by `cargo xtask verify` on {} thread(s). {} checks, {} failed.\n\n\
                 | item | measured | tolerance | result |\n|---|---|---|---|\n",
                rayon::current_num_threads(),
                report.checks.len(),
                failed
            );
            for c in &report.checks {
                let result = if c.pass { "pass" } else { "**FAIL**" };
                writeln!(text, "| {} | {} | {} | {result} |", c.item, c.measured, c.tolerance)?;
            }
            text.push('\n');
            text.push_str(&report.body);
            let path = dir.join("report.md");
            std::fs::write(&path, text)?;
            println!("report: {} ({} checks, {failed} failed)", path.display(), report.checks.len());
            Ok(if failed == 0 { 0 } else { 1 })
        }
        "table1" => {
            let dir = out.unwrap_or_else(|| workspace_root().join("target/verify"));
            if convergence { table1::convergence(&dir) } else { table1::main(&dir, &overrides, &configs, check) }
        }
        "cavity" => {
            let dir = out.unwrap_or_else(|| workspace_root().join("target/verify"));
            if !merge.is_empty() {
                return cavity::merge(&dir, &merge);
            }
            if rayleighs.is_empty() {
                rayleighs = vec![1e3, 1e4, 1e5];
            }
            if models.is_empty() {
                models = vec![cavity::Model::Boussinesq, cavity::Model::EquationOfState];
            }
            cavity::main(&dir, &cells, &rayleighs, &models)
        }
        "chart" => {
            // The verify section alone, into DIR/chart.md.
            let dir = out.unwrap_or_else(|| workspace_root().join("target/verify"));
            let report = verify::verify(&dir, Some("chart"))?;
            let failed = report.checks.iter().filter(|c| !c.pass).count();
            let path = dir.join("chart.md");
            std::fs::write(&path, format!("# Speed against accuracy\n\n{}", report.body))?;
            println!("report: {} ({} checks, {failed} failed)", path.display(), report.checks.len());
            Ok(if failed == 0 { 0 } else { 1 })
        }
        "bench" => {
            let dir = out.unwrap_or_else(|| workspace_root().join("target/bench"));
            match positional.first().map(String::as_str) {
                Some("output") => bench::output_overhead(&dir)?,
                None => bench::bench(&dir, only.as_deref())?,
                Some(other) => {
                    anyhow::bail!("unknown bench `{other}`: `cargo xtask bench` or `cargo xtask bench output`")
                }
            }
            Ok(0)
        }
        _ => {
            eprintln!("{USAGE}");
            Ok(2)
        }
    }
}
