//! Helpers for the end-to-end tests: run `sph-cli` in-process exactly as `main` does.

use std::path::PathBuf;

/// The repository root (this crate lives in `tests/`).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ has a parent").to_path_buf()
}

/// The case file of shipped case `name`: `cases/<name>/<name>.toml`.
pub fn case_file(name: &str) -> PathBuf {
    let stem = name.strip_suffix(".toml").unwrap_or(name);
    repo_root().join("cases").join(stem).join(format!("{stem}.toml"))
}

/// Every shipped case file: each folder of `cases/` holds one, named after it.
pub fn shipped_cases() -> Vec<PathBuf> {
    let mut cases: Vec<PathBuf> = std::fs::read_dir(repo_root().join("cases"))
        .expect("cases/ exists")
        .map(|e| e.expect("readable entry").path())
        .filter(|p| p.is_dir())
        .map(|dir| {
            let name = dir.file_name().expect("a folder name").to_string_lossy().to_string();
            dir.join(format!("{name}.toml"))
        })
        .collect();
    cases.sort();
    assert!(cases.iter().all(|c| c.exists()), "every case folder holds its case file: {cases:?}");
    cases
}

/// What one invocation printed and returned.
pub struct Outcome {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

/// Runs `sph-cli ARGS...` in-process.
pub fn sph_cli(args: &[&str]) -> Outcome {
    let mut out = Vec::new();
    let mut err = Vec::new();
    let argv = std::iter::once("sph-cli").chain(args.iter().copied());
    let code = sph_cli::execute(argv, &mut out, &mut err);
    Outcome { code, stdout: String::from_utf8_lossy(&out).into(), stderr: String::from_utf8_lossy(&err).into() }
}

/// A fresh scratch directory under the system temp dir.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sph-e2e-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir is writable");
    dir
}

/// Runs `sph-cli run CASE --set ...` with a summary file; returns the outcome and the
/// parsed summary (`Null` if none was written).
pub fn run_case_with_summary(case: &str, overrides: &[&str], extra: &[&str]) -> (Outcome, serde_json::Value) {
    let dir = scratch_dir(&format!("summary-{}", SUMMARY_COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed)));
    let summary = dir.join("summary.json");
    let case = case_file(case);
    let mut args = vec!["run".to_string(), case.display().to_string()];
    for o in overrides {
        args.extend(["--set".to_string(), o.to_string()]);
    }
    args.extend(["--summary".to_string(), summary.display().to_string()]);
    args.extend(extra.iter().map(|s| s.to_string()));
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let outcome = sph_cli(&argv);
    let json = std::fs::read_to_string(&summary)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(serde_json::Value::Null);
    (outcome, json)
}

static SUMMARY_COUNTER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
