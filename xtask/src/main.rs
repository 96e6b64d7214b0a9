//! Project tasks: `cargo xtask verify` (verification report), `cargo xtask table1` (the
//! paper's Table 1), `cargo xtask cavity` (the de Vahl Davis study), `cargo xtask chart`
//! and `cargo xtask bench`. They schedule runs and write reports; the validation cases,
//! their analyses and their tolerances live in sph-verification and `cases/<name>/`.
//!
//! Modules, each using only those below it: `main` → `verify` → the sections
//! (`conduction`, `fluid`, `cavity`, `chart`, `failure`) → `table1` → `report`, `plot`;
//! `bench` stands alone.

mod bench;
mod bench_peers;
mod bench_ranks;
mod cavity;
mod cavity3d;
mod chart;
mod conduction;
mod dambreak;
mod failure;
mod fluid;
mod lid_cavity;
mod machine;
mod plot;
mod report;
mod still_water;
mod table1;
mod verify;

use std::path::PathBuf;

use anyhow::Result;
use sph_core::Real;
use sph_verification::cases::de_vahl_davis::{Gradient, Model};

const USAGE: &str = r"usage: cargo xtask <verify | table1 | cavity | cavity3d | dambreak | lidcavity | chart | eosmap | bench> [--out DIR] [--threads N] [--only SECTION]
  verify  run the verification cases, write DIR/report.md with charts (default target/verify), exit 1 on any failed tolerance;
          --only runs the sections whose name contains SECTION (plate, convergence, lattice, energy, two-materials, cube,
          hydrostatic, 3d-hydrostatic, poiseuille, couette, 3d-duct, dam-break, lid-cavity, momentum, 3d-momentum, fluid-energy,
          3d-fluid-energy, cavity, 3d-cube, chart, failure)
  table1  run the paper's Table 1 (twelve runs of cases/peacock-cavity/peacock-cavity.toml), write DIR/table1.md and pictures
          (default target/verify); --set KEY=VALUE overrides the case, --config GAMMA,C0SQ picks rows,
          --check compares the full sweep with the insta snapshot xtask/snapshots/table1_full.snap (exit 1 if changed),
          --convergence runs two rows at 20², 40², 60², 80² particles instead (DIR/table1-convergence.md)
  cavity  the de Vahl Davis (1983) cavity, both buoyancy models, Ra = 1e3, 1e4, 1e5 at 20² and 40²;
          write DIR/cavity.md, pictures and DIR/cavity-runs.json (default target/verify); --cells N,M,
          --ra A,B and --model boussinesq|equation_of_state pick the runs, --gradient symmetric|renormalised the
          pressure gradient (renormalised: with particle shifting at h = 2 dx); --merge DIR,DIR makes one report
          from earlier studies' cavity-runs.json (a later DIR's run replaces an earlier one's)
  cavity3d  the differentially heated cube, both buoyancy models, Ra = 1e4 and 1e5 at 10³, 13³, 16³ (--cells, --ra,
          --model, --gradient pick runs; renormalised keeps the cube's h = 1.5 dx); DIR/cavity3d.md, pictures, and DIR/cavity3d-runs.json, which keeps every run made
          (default target/cavity3d); --merge DIR,DIR makes one report of earlier studies' runs (cases/vahl-davis-cube/study holds the runs measured so far)
  dambreak  the dam break at water viscosity over free-surface variants (--only picks by name) at a/dx = 25, 50 (--cells picks,
          --set adds overrides); DIR/dambreak.md and DIR/dambreak.json (default target/dambreak);
          `dambreak tank`: pressure noise of the still tank with and without each term (DIR/tank.md);
          `dambreak settle`: the dam break in a 4a tank to 4 s, the far wall's foot pressure against hydrostatic
          (DIR/settle.md, --cells, --set)
  lidcavity  the lid-driven cavity at Re = 100 at 40 and 80 particles across (--cells picks, --set adds overrides)
          against Ghia et al. (1982); DIR/lidcavity.md and DIR/lidcavity.json (default target/lidcavity)
  chart   speed against accuracy: the plate over spacing x kernel x h/dx x form, errors against wall time with the
          Pareto front (DIR/chart.md and pictures; also a section of verify)
  eosmap  where the EOS of eq. 10 fails: the Table 1 cavity at 20² over γ = 1-8 × c0² = 0.001-1 (56 runs, about 5 min on
          2 cores; verify runs the γ = 1 column); DIR/eosmap.md and DIR/failure-eos-map.png (default target/verify)
  bench   whole-scene benchmarks: the plate, the Peacock cavity and the dam break at 2.5k-160k particles, the cube
          (3D conduction) at 8k-512k and the heated cube (3D thermal fluid) at 8k-64k, on 1 and 2 threads, with
          stage profiles and peak memory; DIR/report.md and DIR/bench.json (default target/bench);
          --only SCENE picks scenes (plate, Peacock, dam, cube, 3D); `bench output` times runs with and without their MCAP
          output (DIR/output.md, DIR/output.json); `bench check` the peak memory of static runs with the operator stored and
          computed, and of `check`, on the plate at 160k and the 3D cube at 125k and 1M particles (DIR/check.md,
          DIR/check.json); `bench machine` measures memory bandwidth and peak flop rate and
          places each pass of the dam break under them (DIR/machine.md, DIR/machine.json); `bench ranks` runs the
          static and fluid scenes as 1 x 1, 1 x 2 and 2 x 1 ranks x threads (needs OpenMPI; DIR/ranks.md);
          `bench peers` runs PySPH and SPlisHSPlasH (from PyPI, in DIR/peers-venv) on the dam break beside this
          project, 1 and 2 threads (DIR/peers.md, DIR/peers.json; about 10 min, 4 more on its first install)";

fn main() {
    match real_main() {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(2);
        }
    }
}

pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask/ has a parent").to_path_buf()
}

/// The command line after the task name.
#[derive(Default)]
struct Options {
    out: Option<PathBuf>,
    threads: Option<usize>,
    only: Option<String>,
    overrides: Vec<String>,
    configs: Vec<(Real, Real)>,
    check: bool,
    convergence: bool,
    /// Empty: the default study.
    cells: Vec<usize>,
    rayleighs: Vec<Real>,
    models: Vec<Model>,
    gradients: Vec<Gradient>,
    merge: Vec<PathBuf>,
    positional: Vec<String>,
}

/// A comma-separated list of `T`, unparsable items dropped.
fn list<T: std::str::FromStr>(value: Option<&String>) -> Vec<T> {
    value.iter().flat_map(|c| c.split(',')).filter_map(|c| c.parse::<T>().ok()).collect()
}

/// Parses the options after the task name; `Err` holds the message for an unusable one.
fn parse(args: &[String]) -> std::result::Result<Options, String> {
    let mut o = Options::default();
    let mut rest = args.iter();
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--out" => o.out = rest.next().map(PathBuf::from),
            "--threads" => o.threads = rest.next().and_then(|n| n.parse().ok()),
            "--only" => o.only = rest.next().cloned(),
            "--set" => o.overrides.extend(rest.next().cloned()),
            "--check" => o.check = true,
            "--convergence" => o.convergence = true,
            "--cells" => o.cells.extend(list::<usize>(rest.next())),
            "--ra" => o.rayleighs.extend(list::<Real>(rest.next())),
            "--model" => o.models.extend(rest.next().and_then(|m| Model::parse(m))),
            "--gradient" => o.gradients.extend(rest.next().and_then(|g| Gradient::parse(g))),
            "--merge" => o.merge.extend(list::<PathBuf>(rest.next())),
            "--config" => {
                let parsed = rest.next().and_then(|c| {
                    let (g, k) = c.split_once(',')?;
                    Some((g.parse().ok()?, k.parse().ok()?))
                });
                o.configs.push(parsed.ok_or("--config takes GAMMA,C0SQ (for example 1,0.01)")?);
            }
            other if !other.starts_with('-') && o.positional.is_empty() => o.positional.push(other.to_string()),
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    Ok(o)
}

fn real_main() -> Result<i32> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // `xtask --threads N bench-run|bench-check ...` (the bench's children): pool first.
    let child = args.get(2).map(String::as_str).filter(|&t| t == "bench-run" || t == "bench-check");
    if let (Some(task), true) = (child, args.first().is_some_and(|a| a == "--threads")) {
        let n: usize = args[1].parse()?;
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global()?;
        match task {
            "bench-run" => bench::bench_run(&args[3..])?,
            _ => bench::bench_check(&args[3..])?,
        }
        return Ok(0);
    }
    let task = args.first().map(String::as_str).unwrap_or("");
    let options = match parse(args.get(1..).unwrap_or_default()) {
        Ok(o) => o,
        Err(message) => {
            eprintln!("{message}\n{USAGE}");
            return Ok(2);
        }
    };
    if let Some(n) = options.threads {
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global()?;
    }
    let root = workspace_root();
    let dir = |default: &str| options.out.clone().unwrap_or_else(|| root.join(default));
    match task {
        "verify" => verify_task(&dir("target/verify"), options.only.as_deref()),
        "table1" if options.convergence => table1::convergence(&root, &dir("target/verify")),
        "table1" => table1::main(&root, &dir("target/verify"), &options.overrides, &options.configs, options.check),
        "cavity" => cavity_task(&dir("target/verify"), options),
        "cavity3d" if !options.merge.is_empty() => cavity3d::merge(&root, &dir("target/cavity3d"), &options.merge),
        "cavity3d" => {
            let rayleighs = if options.rayleighs.is_empty() { vec![1e4, 1e5] } else { options.rayleighs.clone() };
            let models = if options.models.is_empty() { Model::BOTH.to_vec() } else { options.models.clone() };
            let gradients =
                if options.gradients.is_empty() { vec![Gradient::Symmetric] } else { options.gradients.clone() };
            cavity3d::main(&root, &dir("target/cavity3d"), &options.cells, &rayleighs, &models, &gradients)
        }
        "chart" => {
            let report = verify::verify(&root, &dir("target/verify"), Some("chart"))?;
            section_task(&dir("target/verify"), "chart.md", "Speed against accuracy", &report)
        }
        "eosmap" => {
            let report = verify::run_sections(&root, &dir("target/verify"), [failure::eos_map_full as _])?;
            section_task(&dir("target/verify"), "eosmap.md", "Where methods fail: the EOS of eq. 10", &report)
        }
        "dambreak" => {
            let dir = dir("target/dambreak");
            match options.positional.first().map(String::as_str) {
                None => dambreak::main(&root, &dir, &options.cells, options.only.as_deref(), &options.overrides),
                Some("tank") => still_water::tank(&root, &dir),
                Some("settle") => still_water::settle(&root, &dir, &options.cells, &options.overrides),
                Some(other) => anyhow::bail!("unknown dambreak study {other:?} (tank or settle)\n{USAGE}"),
            }
        }
        "lidcavity" => lid_cavity::main(&root, &dir("target/lidcavity"), &options.cells, &options.overrides),
        "bench" => {
            let dir = dir("target/bench");
            match options.positional.first().map(String::as_str) {
                Some("output") => bench::output_overhead(&dir)?,
                Some("check") => bench::check_memory(&dir)?,
                Some("machine") => machine::machine(&dir)?,
                Some("ranks") => bench_ranks::bench_ranks(&dir)?,
                Some("peers") => bench_peers::bench_peers(&dir)?,
                None => bench::bench(&dir, options.only.as_deref())?,
                Some(other) => {
                    anyhow::bail!(
                        "unknown bench `{other}`: `cargo xtask bench`, `cargo xtask bench output`, `cargo xtask bench check`, `cargo xtask bench machine`, `cargo xtask bench ranks` or `cargo xtask bench peers`"
                    )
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

/// `cargo xtask verify`: DIR/report.md; exit 1 on any failed check.
fn verify_task(dir: &std::path::Path, only: Option<&str>) -> Result<i32> {
    let report = verify::verify(&workspace_root(), dir, only)?;
    let failed = report.checks.iter().filter(|c| !c.pass).count();
    let path = dir.join("report.md");
    std::fs::write(&path, report.markdown())?;
    println!("report: {} ({} checks, {failed} failed)", path.display(), report.checks.len());
    Ok(if failed == 0 { 0 } else { 1 })
}

/// `cargo xtask cavity`: the study (or `--merge` of earlier ones).
fn cavity_task(dir: &std::path::Path, options: Options) -> Result<i32> {
    let root = workspace_root();
    if !options.merge.is_empty() {
        return cavity::merge(&root, dir, &options.merge);
    }
    let rayleighs = if options.rayleighs.is_empty() { vec![1e3, 1e4, 1e5] } else { options.rayleighs };
    let models = if options.models.is_empty() { Model::BOTH.to_vec() } else { options.models };
    let gradients = if options.gradients.is_empty() { vec![Gradient::Symmetric] } else { options.gradients };
    cavity::main(&root, dir, &options.cells, &rayleighs, &models, &gradients)
}

/// `cargo xtask chart` and `eosmap`: one section's report into DIR/FILE; exit 1 on a
/// failed check.
fn section_task(dir: &std::path::Path, file: &str, title: &str, report: &report::Report) -> Result<i32> {
    let failed = report.checks.iter().filter(|c| !c.pass).count();
    let path = dir.join(file);
    std::fs::write(&path, format!("# {title}\n\n{}", report.body))?;
    println!("report: {} ({} checks, {failed} failed)", path.display(), report.checks.len());
    Ok(if failed == 0 { 0 } else { 1 })
}
