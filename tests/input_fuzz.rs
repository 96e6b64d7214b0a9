//! Bad input of every kind, at random, through the whole program: the case fuzzer
//! sets random keys of the shipped cases to hostile values (NaN, ±∞, 0, negative,
//! 1e±300, wrong types and lengths, huge integers) and runs `check`, and some of them
//! `run`; the output fuzzer combines `--out`, `--summary`, `--resume`, `--overwrite`
//! and `--no-output` over existing and new files, the case file, folders and
//! unwritable paths. Zero panics; every input either refused with a message naming
//! the file (and, for a case error, the key), or run to an end the run reports; and no
//! file is ever changed that the command did not name as an output with
//! `--overwrite`, or continue into by `--resume`. The seeds are fixed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use sph_end_to_end::{Outcome, case_file, scratch_dir, sph_cli};

/// Case keys and the shape of a sensible value for each: how a fuzzer reaches every
/// section of the schema.
const KEYS: [&str; 44] = [
    "case.dimension",
    "case.name",
    "domain.min",
    "domain.max",
    "domain.fill_min",
    "domain.fill_max",
    "resolution.spacing",
    "resolution.smoothing_length_ratio",
    "resolution.kernel",
    "resolution.neighbour_skin",
    "resolution.max_particles",
    "material.0.density",
    "material.0.heat_capacity",
    "material.0.thermal_conductivity",
    "material.0.viscosity",
    "material.1.name",
    "initial.material",
    "initial.temperature",
    "initial.temperature_gradient",
    "region.0.min",
    "region.0.max",
    "region.0.temperature",
    "walls.x_min.temperature",
    "walls.x_min.thermal",
    "walls.layers",
    "walls.periodic",
    "conduction.form",
    "conduction.regularisation",
    "time.end",
    "time.dt",
    "time.diffusion_number",
    "time.output_interval",
    "time.frame_interval",
    "time.safety",
    "time.step_factor",
    "time.steady_tolerance",
    "time.max_steps",
    "probe.0.position",
    "probe.1.samples",
    "probe.0.quantities",
    "fluid.gravity",
    "fluid.equation_of_state.sound_speed",
    "fluid.artificial_viscosity",
    "fluid.collapse_fraction",
];

/// Hostile values, and a few sensible ones so that combinations get past the first key.
const VALUES: [&str; 36] = [
    "0",
    "-1",
    "-0.0",
    "nan",
    "inf",
    "-inf",
    "1e-300",
    "1e300",
    "1e-182",
    "3e300",
    "5e-324",
    "18446744073709551615",
    "-9223372036854775808",
    "4294967297",
    "0.5",
    "2",
    "3",
    "0.01",
    "0.02",
    "1000",
    "\"text\"",
    "\"\"",
    "true",
    "[]",
    "{}",
    "[0.1]",
    "[0.1, 0.2]",
    "[0.1, 0.2, 0.3]",
    "[nan, 0.1]",
    "[1e300, 1e300]",
    "[-1e300, 0.0]",
    "[0.3, 0.2]",
    "[\"x\"]",
    "[\"temperature\", \"velocity\"]",
    "{ kind = \"linear\" }",
    "=",
];

/// How one invocation ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum End {
    /// Exit 2 with a message naming the file.
    Refused,
    /// Exit 0.
    Completed,
    /// Exit 1: a run that stopped and said what, where and when.
    Stopped,
}

/// Classifies an outcome, failing the test on anything but the three good endings.
fn ending(o: &Outcome, file: &str, what: &str) -> End {
    match o.code {
        0 => End::Completed,
        1 => {
            assert!(o.stdout.contains(" at t = ") || o.stdout.contains("steps to t ="), "{what}: {}", o.stdout);
            End::Stopped
        }
        2 => {
            assert!(o.stderr.starts_with("error:"), "{what}: {}", o.stderr);
            assert!(o.stderr.lines().count() <= 40, "{what}: a message, not a dump: {}", o.stderr);
            let names_key = o.stderr.contains("key `");
            assert!(o.stderr.contains(file) || !names_key, "{what}: a case error names its file: {}", o.stderr);
            End::Refused
        }
        code => panic!("{what}: exit {code}: {}{}", o.stdout, o.stderr),
    }
}

/// `FUZZ_COUNT` in the environment overrides the number of inputs (a longer hunt).
fn fuzz_count(default: usize) -> usize {
    std::env::var("FUZZ_COUNT").ok().and_then(|n| n.parse().ok()).unwrap_or(default)
}

#[test]
fn hostile_case_values_are_refused_or_run_never_crash() {
    let mut rng = fastrand::Rng::with_seed(0x16_ca5e);
    let bases: [(&str, &[&str]); 4] = [
        ("plate-conduction", &["resolution.spacing=0.02"]),
        ("peacock-cavity", &["resolution.spacing=0.1", "time.end=5"]),
        ("cube-conduction", &["resolution.spacing=0.02"]),
        ("dam-break", &["resolution.spacing=0.01143", "time.end=0.01"]),
    ];
    let mut counts: BTreeMap<(&str, End), usize> = BTreeMap::new();
    let (mut panics, mut named_keys) = (0, 0);
    for k in 0..fuzz_count(10_000) {
        let (base, sets) = bases[k % bases.len()];
        let case = case_file(base).display().to_string();
        let mut overrides: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        for _ in 0..rng.usize(1..=3) {
            overrides.push(format!("{}={}", KEYS[rng.usize(0..KEYS.len())], VALUES[rng.usize(0..VALUES.len())]));
        }
        // Every tenth input is run as well (a few hundred steps at most, no output).
        let command = if k % 10 == 0 { "run" } else { "check" };
        let mut args = vec![command, case.as_str(), "--max-memory", "200MB"];
        if command == "run" {
            args.extend(["--no-output", "--set", "time.max_steps=400"]);
        }
        for o in &overrides {
            args.extend(["--set", o.as_str()]);
        }
        let what = format!("{command} {base} {overrides:?}");
        if std::env::var_os("FUZZ_TRACE").is_some() {
            eprintln!("{k}: {what}");
        }
        let started = std::time::Instant::now();
        let result = std::panic::catch_unwind(|| sph_cli(&args));
        if started.elapsed().as_secs_f64() > 0.5 {
            eprintln!("slow {:.1} s: {what}", started.elapsed().as_secs_f64());
        }
        match result {
            Ok(o) => {
                named_keys += usize::from(o.code == 2 && o.stderr.contains("key `"));
                *counts.entry((command, ending(&o, &case, &what))).or_insert(0) += 1;
            }
            Err(_) => {
                eprintln!("panic: {what}");
                panics += 1;
            }
        }
    }
    println!("case fuzz: {counts:?}, {named_keys} refusals named their key, {panics} panics");
    assert_eq!(panics, 0);
    let refused: usize = counts.iter().filter(|(k, _)| k.1 == End::Refused).map(|(_, n)| n).sum();
    assert!(
        refused * 3 > fuzz_count(10_000) && named_keys * 10 > refused * 8,
        "most hostile values are refused by key: {counts:?}"
    );
}

/// Every file under `dir` with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut files = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                files.insert(path.clone(), std::fs::read(&path).unwrap());
            }
        }
    }
    files
}

#[test]
fn output_paths_at_random_never_lose_a_file() {
    let dir = scratch_dir("output-fuzz");
    let case = dir.join("plate.toml");
    std::fs::copy(case_file("plate-conduction"), &case).unwrap();
    let quick = ["--set", "resolution.spacing=0.02", "--set", "time.end=40"];
    let run_into = |out: &Path| {
        let o = sph_cli(
            &[&["run", case.to_str().unwrap()][..], &quick, &["--out", out.to_str().unwrap(), "--overwrite"]].concat(),
        );
        assert_eq!(o.code, 0, "{}", o.stderr);
    };
    // The world each command meets: a finished run, a cut-off one, a folder, a file
    // standing where a folder should be, and names not yet taken.
    let reset = || {
        let _ = std::fs::remove_dir_all(dir.join("w"));
        std::fs::create_dir_all(dir.join("w/folder")).unwrap();
        run_into(&dir.join("w/done.mcap"));
        let bytes = std::fs::read(dir.join("w/done.mcap")).unwrap();
        std::fs::write(dir.join("w/cut.mcap"), &bytes[..bytes.len() / 2]).unwrap();
        std::fs::write(dir.join("w/file"), "not a folder").unwrap();
    };
    let candidates = [
        "w/done.mcap",
        "w/done.json",
        "w/cut.mcap",
        "w/cut.json",
        "w/new.mcap",
        "w/new.json",
        "w/folder",
        "w/file/x.json",
        "plate.toml",
        "w/nested/deeper/run.mcap",
    ];
    let mut rng = fastrand::Rng::with_seed(0x16_0a7);
    let mut counts: BTreeMap<End, usize> = BTreeMap::new();
    for k in 0..1000 {
        if k % 25 == 0 {
            reset();
        }
        let mut pick = || dir.join(candidates[rng.usize(0..candidates.len())]);
        let (out, summary, resume) = (pick(), pick(), pick());
        let mut flags: Vec<String> = Vec::new();
        let out = rng.bool().then_some(out);
        let summary = rng.bool().then_some(summary);
        let resume = (rng.usize(0..3) == 0).then_some(resume);
        let overwrite = rng.bool();
        // Without any path the run would default to runs/ in the working directory: none here.
        let no_output = out.is_none() && ((summary.is_none() && resume.is_none()) || rng.usize(0..4) == 0);
        for (flag, path) in [("--out", &out), ("--summary", &summary), ("--resume", &resume)] {
            if let Some(p) = path {
                flags.extend([flag.to_string(), p.display().to_string()]);
            }
        }
        if overwrite {
            flags.push("--overwrite".into());
        }
        if no_output {
            flags.push("--no-output".into());
        }
        let before = snapshot(&dir);
        let case_text = case.display().to_string();
        let mut args: Vec<&str> = vec!["run", case_text.as_str()];
        args.extend(quick);
        args.extend(flags.iter().map(String::as_str));
        let o = sph_cli(&args);
        let what = format!("{flags:?}");
        *counts.entry(ending(&o, &case_text, &what)).or_insert(0) += 1;
        // What the command may change: the outputs it named with --overwrite (and the
        // summary beside --out), the file --resume continues into and its summary.
        let mut allowed: Vec<PathBuf> = Vec::new();
        if overwrite {
            allowed.extend(out.iter().cloned());
            allowed.extend(summary.iter().cloned());
            allowed.extend(out.iter().map(|p| p.with_extension("json")));
            if summary.is_some() && out.is_none() {
                allowed.extend(summary.iter().map(|p| p.with_extension("mcap")));
            }
        }
        // A run continues into the file it resumes from when --out is that file or absent.
        if let Some(r) = &resume
            && !no_output
            && out.as_ref().is_none_or(|o| o == r)
        {
            allowed.push(r.clone());
            if summary.is_none() {
                allowed.push(r.with_extension("json"));
            }
        }
        let after = snapshot(&dir);
        for (path, bytes) in &before {
            let kept = after.get(path) == Some(bytes);
            assert!(kept || allowed.contains(path), "{what}: {} changed or vanished\n{}", path.display(), o.stderr);
        }
        assert_eq!(after.get(&case), before.get(&case), "{what}: the case file is never an output");
    }
    println!("output fuzz: {counts:?} over 1000 commands, no file lost");
    assert!(
        counts.get(&End::Refused).copied().unwrap_or(0) > 50 && counts.get(&End::Completed).copied().unwrap_or(0) > 20
    );
    let _ = std::fs::remove_dir_all(&dir);
}
