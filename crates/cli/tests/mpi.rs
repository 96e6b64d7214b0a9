//! `mpirun -n N sph-cli run CASE` (the `mpi` feature; `.ci/run` installs OpenMPI and
//! runs these): static cases and fluids on 2 and 3 ranks write the single-process
//! run's file, message for message and byte for byte; a resumed run continues bitwise
//! on another rank count; Ctrl-C on the launcher closes the file; an error on one rank
//! ends every rank, and so does a rank that dies.

#![cfg(feature = "mpi")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use sph_io::RunFile;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sph-mpi-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `sph-cli` on `ranks` processes (1: no launcher at all).
fn sph_cli(ranks: usize) -> Command {
    let binary = env!("CARGO_BIN_EXE_sph-cli");
    let mut c = if ranks == 1 {
        Command::new(binary)
    } else {
        let mut c = Command::new("mpirun");
        c.args(["--oversubscribe", "-n", &ranks.to_string(), binary]);
        // CI machines run as root; OpenMPI refuses root unless told.
        c.env("OMPI_ALLOW_RUN_AS_ROOT", "1").env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
        c
    };
    c.current_dir(repo_root());
    c
}

fn run(ranks: usize, case: &str, sets: &[&str], extra: &[&str]) -> Output {
    let mut c = sph_cli(ranks);
    c.args(["run", case]).args(extra);
    if !extra.contains(&"--threads") {
        c.args(["--threads", "1"]);
    }
    for s in sets {
        c.args(["--set", s]);
    }
    c.output().unwrap()
}

fn text(output: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr))
}

/// Every message of a run file: (topic, log time, bytes).
fn messages(path: &Path) -> Vec<(String, u64, Vec<u8>)> {
    let file = RunFile::open(path).unwrap();
    assert!(file.damage.is_none() && file.closed, "{}: {:?}", path.display(), file.damage);
    file.messages.iter().map(|m| (file.channels[m.channel].topic.clone(), m.log_time, m.data.clone())).collect()
}

/// The plate (2D) and the cube (3D), static conduction, on 1, 2 and 3 ranks, the cube
/// also with its operator computed at every step: the same frames, records and
/// resumable states, bit for bit; the file says how it was run.
#[test]
fn static_cases_on_two_and_three_ranks_write_the_single_process_bits() {
    let dir = scratch("static");
    let cases = [
        ("plate", "cases/plate-conduction/plate-conduction.toml", vec!["resolution.spacing=0.02", "time.end=60"]),
        ("cube", "cases/cube-conduction/cube-conduction.toml", vec!["resolution.spacing=0.01", "time.end=10"]),
        (
            "cube-computed",
            "cases/cube-conduction/cube-conduction.toml",
            vec!["resolution.spacing=0.01", "time.end=10", "conduction.operator=\"computed\""],
        ),
    ];
    for (name, case, sets) in &cases {
        let mut reference = None;
        for ranks in [1, 2, 3] {
            let out = dir.join(format!("{name}-{ranks}.mcap"));
            let output = run(ranks, case, sets, &["--out", out.to_str().unwrap()]);
            assert_eq!(output.status.code(), Some(0), "{case} on {ranks}: {}", text(&output));
            let file = RunFile::open(&out).unwrap();
            assert_eq!(file.metadata["ranks"], ranks.to_string());
            if ranks > 1 {
                assert!(text(&output).contains(&format!("on {ranks} ranks x 1 thread(s)")), "{}", text(&output));
            }
            let written = messages(&out);
            assert!(written.iter().filter(|m| m.0 == "/state").count() >= 2, "{case}: frames with states");
            match &reference {
                None => reference = Some(written),
                Some(one) => assert!(&written == one, "{name}: {ranks} ranks wrote other bytes than one process"),
            }
        }
    }
}

/// The dam break (free surface, δ-SPH, particle shifting), the Peacock cavity (eq. 10,
/// conduction through the walls) and the heated box in 3D on 1 process, 2 ranks, 3
/// ranks and 2 ranks x 2 threads: the same frames, records and states, bit for bit.
#[test]
fn fluids_on_two_and_three_ranks_write_the_single_process_bits() {
    let dir = scratch("fluids");
    let cases = [
        ("cases/dam-break/dam-break.toml", vec!["resolution.spacing=0.002286", "time.end=0.1"]),
        ("cases/peacock-cavity/peacock-cavity.toml", vec!["resolution.spacing=0.05", "time.end=60"]),
        ("cases/heated-box-3d/heated-box-3d.toml", vec!["time.end=0.1"]),
    ];
    for (case, sets) in &cases {
        let mut reference = None;
        for (ranks, threads) in [(1, "1"), (2, "1"), (3, "1"), (2, "2")] {
            let name = case.rsplit('/').next().unwrap().trim_end_matches(".toml");
            let out = dir.join(format!("{name}-{ranks}-{threads}.mcap"));
            let output = run(ranks, case, sets, &["--out", out.to_str().unwrap(), "--threads", threads]);
            assert_eq!(output.status.code(), Some(0), "{case} on {ranks} x {threads}: {}", text(&output));
            if ranks > 1 {
                let said = format!("on {ranks} ranks x {threads} thread(s)");
                assert!(text(&output).contains(&said), "{}", text(&output));
            }
            let written = messages(&out);
            assert!(written.iter().filter(|m| m.0 == "/state").count() >= 2, "{case}: frames with states");
            match &reference {
                None => reference = Some(written),
                Some(one) => assert!(&written == one, "{case}: {ranks} x {threads} wrote other bytes than one process"),
            }
        }
    }
}

/// Ctrl-C on `mpirun` stops every rank after the same step; rank 0 closes the file with
/// a last frame, and the run resumes on another rank count to the uninterrupted bits:
/// the plate from 2 ranks to 3, the dam break from 3 ranks to 2.
#[test]
fn an_interrupted_run_resumes_bitwise_on_another_rank_count() {
    let dir = scratch("resume");
    // The plate: about 51,000 steps, 10 s or so, so that the interrupt lands mid-run.
    let plate = ["time.end=20000", "time.output_interval=100", "time.frame_interval=500"];
    // The dam break at a/25: about 8,400 steps.
    let dam_break = ["resolution.spacing=0.002286", "time.output_interval=0.02", "time.frame_interval=0.01"];
    let cases: [(&str, &[&str], usize, usize); 2] = [
        ("cases/plate-conduction/plate-conduction.toml", &plate, 2, 3),
        ("cases/dam-break/dam-break.toml", &dam_break, 3, 2),
    ];
    for (case, sets, cut_on, resume_on) in cases {
        let name = if case.contains("plate") { "plate" } else { "dam" };
        let whole = dir.join(format!("{name}-whole.mcap"));
        let output = run(1, case, sets, &["--out", whole.to_str().unwrap()]);
        assert_eq!(output.status.code(), Some(0), "{}", text(&output));
        let a = RunFile::open(&whole).unwrap().last_complete_state().unwrap();

        let cut = dir.join(format!("{name}-cut.mcap"));
        let mut c = sph_cli(cut_on);
        c.args(["run", case, "--threads", "1", "--out", cut.to_str().unwrap()]);
        for s in sets {
            c.args(["--set", s]);
        }
        let child = c.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
        let started = Instant::now();
        while RunFile::open(&cut).map_or(0, |f| f.frame_times().len()) < 3 {
            assert!(started.elapsed() < Duration::from_secs(60), "no frames appeared");
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(Command::new("kill").arg("-INT").arg(child.id().to_string()).status().unwrap().success());
        let output = child.wait_with_output().unwrap();
        assert!(text(&output).contains("interrupted at t ="), "{}", text(&output));
        let file = RunFile::open(&cut).unwrap();
        assert!(file.damage.is_none() && file.closed, "{:?}", file.damage);
        let stopped = file.last_complete_state().unwrap();
        assert!(stopped.step_count < a.step_count, "{case}: interrupted before the end, at {}", stopped.time);

        let resumed = dir.join(format!("{name}-resumed.mcap"));
        let into = ["--resume", cut.to_str().unwrap(), "--out", resumed.to_str().unwrap()];
        let output = run(resume_on, case, sets, &into);
        assert_eq!(output.status.code(), Some(0), "{}", text(&output));
        let b = RunFile::open(&resumed).unwrap().last_complete_state().unwrap();
        let bits = |t: &[f64]| t.iter().map(|t| t.to_bits()).collect::<Vec<_>>();
        assert_eq!((a.time, a.step_count), (b.time, b.step_count));
        assert!(
            bits(&a.temperature) == bits(&b.temperature),
            "{case}: resumed on {resume_on} ranks, other temperatures"
        );
        assert!(bits(&a.position) == bits(&b.position) && bits(&a.velocity) == bits(&b.velocity), "{case}: positions");
        assert_eq!(a.wall_heat.to_bits(), b.wall_heat.to_bits());
        assert_eq!(a.diagnostics, b.diagnostics);

        if case.contains("plate") {
            // Without --out the run continues into the file it resumes: rank 0 writes
            // it, the other ranks only read it.
            let output = run(2, case, sets, &["--resume", cut.to_str().unwrap()]);
            assert_eq!(output.status.code(), Some(0), "{}", text(&output));
            let into = RunFile::open(&cut).unwrap().last_complete_state().unwrap();
            assert!(bits(&into.temperature) == bits(&a.temperature) && into.step_count == a.step_count);
        }
    }
}

/// An error on rank 0 alone (an output that exists) ends every rank at once.
#[test]
fn an_error_on_one_rank_ends_every_rank() {
    let dir = scratch("errors");
    let taken = dir.join("taken.mcap");
    std::fs::write(&taken, b"someone's data").unwrap();
    let started = Instant::now();
    let output = run(3, "cases/plate-conduction/plate-conduction.toml", &[], &["--out", taken.to_str().unwrap()]);
    assert_ne!(output.status.code(), Some(0));
    assert!(text(&output).contains("rank 0: error:") && text(&output).contains("existing file"), "{}", text(&output));
    assert!(started.elapsed() < Duration::from_secs(30), "every rank ended");
    assert_eq!(std::fs::read(&taken).unwrap(), b"someone's data");
}

/// A rank killed mid-run (SIGKILL: no chance to say anything) does not leave the other
/// waiting in a collective: the launch ends within a bounded time with a nonzero status
/// and the launcher's message, and the file rank 0 was writing still reads up to its
/// last complete state, which a resumed run can continue.
#[test]
fn a_rank_that_dies_ends_the_launch() {
    let dir = scratch("dies");
    let case = "cases/plate-conduction/plate-conduction.toml";
    let file = dir.join("plate.mcap");
    let sets = ["time.end=20000", "time.output_interval=100", "time.frame_interval=500"];
    let mut c = sph_cli(2);
    c.args(["run", case, "--threads", "1", "--out", file.to_str().unwrap()]);
    for s in sets {
        c.args(["--set", s]);
    }
    let mut launcher = c.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let started = Instant::now();
    while RunFile::open(&file).map_or(0, |f| f.frame_times().len()) < 3 {
        assert!(started.elapsed() < Duration::from_secs(60), "no frames appeared");
        std::thread::sleep(Duration::from_millis(20));
    }
    // The ranks are the launcher's children; kill the last one started.
    let children = Command::new("pgrep").args(["-P", &launcher.id().to_string()]).output().unwrap();
    let ranks: Vec<String> = String::from_utf8_lossy(&children.stdout).split_whitespace().map(String::from).collect();
    assert_eq!(ranks.len(), 2, "two ranks under mpirun: {ranks:?}");
    assert!(Command::new("kill").args(["-KILL", ranks.last().unwrap()]).status().unwrap().success());
    let killed = Instant::now();
    let status = loop {
        if let Some(status) = launcher.try_wait().unwrap() {
            break status;
        }
        assert!(killed.elapsed() < Duration::from_secs(60), "the launch still runs 60 s after a rank died");
        std::thread::sleep(Duration::from_millis(50));
    };
    let ended = killed.elapsed();
    let output = launcher.wait_with_output().unwrap();
    assert!(!status.success(), "{}", text(&output));
    eprintln!("the launch ended {ended:?} after the kill");
    assert!(ended < Duration::from_secs(30), "ended {ended:?} after the kill");
    assert!(text(&output).contains("signal 9"), "the launcher says which rank died: {}", text(&output));
    let saved = RunFile::open(&file).unwrap().last_complete_state().unwrap();
    assert!(saved.time > 0.0 && saved.time < 20000.0, "a state from before the kill: t = {}", saved.time);
    let resumed = dir.join("resumed.mcap");
    let output = run(1, case, &sets, &["--resume", file.to_str().unwrap(), "--out", resumed.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output));
}
