//! Ctrl-C: a real SIGINT to the `sph-cli` binary closes the MCAP file cleanly, writes
//! the summary with status `interrupted`, and the run resumes to the uninterrupted
//! result bitwise.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use sph_io::RunFile;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn sph_cli() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sph-cli"));
    c.current_dir(repo_root());
    c
}

const SETS: [&str; 4] = ["--set", "resolution.spacing=0.025", "--set", "time.end=150"];

#[test]
fn ctrl_c_closes_the_file_and_the_run_resumes_bitwise() {
    let dir = std::env::temp_dir().join(format!("sph-interrupt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let case = repo_root().join("cases/peacock-cavity/peacock-cavity.toml");
    let cut = dir.join("cut.mcap");
    let child = sph_cli()
        .arg("run")
        .arg(&case)
        .args(SETS)
        .arg("--out")
        .arg(&cut)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until a few frames are on disk, then interrupt.
    let started = Instant::now();
    while RunFile::open(&cut).map_or(0, |f| f.frame_times().len()) < 5 {
        assert!(started.elapsed() < Duration::from_secs(60), "no frames appeared");
        std::thread::sleep(Duration::from_millis(50));
    }
    let status = Command::new("kill").arg("-INT").arg(child.id().to_string()).status().unwrap();
    assert!(status.success());
    let output = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(output.status.code(), Some(130), "{stdout}");
    assert!(stdout.contains("interrupted at t ="), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cut.with_extension("json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "interrupted");
    let end_time = summary["end_time"].as_f64().unwrap();
    assert!(end_time < 150.0, "the run was interrupted before its end ({end_time} s)");
    // The file is closed: summary section, footer, and its last frame at the stop.
    let file = RunFile::open(&cut).unwrap();
    assert!(file.damage.is_none() && file.closed, "{:?}", file.damage);
    let last = file.last_complete_state().unwrap();
    assert_eq!(last.time, end_time);

    // Resume to the end, and compare with a run that was never interrupted.
    let resumed = dir.join("resumed.mcap");
    let o = sph_cli()
        .arg("run")
        .arg(&case)
        .args(SETS)
        .arg("--resume")
        .arg(&cut)
        .arg("--out")
        .arg(&resumed)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let whole = dir.join("whole.mcap");
    let o = sph_cli().arg("run").arg(&case).args(SETS).arg("--out").arg(&whole).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = RunFile::open(&resumed).unwrap().last_complete_state().unwrap();
    let b = RunFile::open(&whole).unwrap().last_complete_state().unwrap();
    assert_eq!(a.time, 150.0);
    assert_eq!(a, b, "the resumed run's final state equals the uninterrupted run's");
    let _ = std::fs::remove_dir_all(&dir);
}
