//! Nothing aborts, nothing is overwritten (issue 16): outputs checked and claimed
//! before the first step, a second writer refused, messages that give the cause once,
//! replay times, closed pipes and the Ctrl-C frame.

use std::path::{Path, PathBuf};

use sph_end_to_end::{Outcome, case_file, scratch_dir, sph_cli};
use sph_integrate::run::OnStep;
use sph_integrate::{Control, Observer, Simulation, Stop};
use sph_io::{RunFile, RunMetadata, RunWriter};
use sph_setup::{Case, build_scene};

/// A quick plate run's case overrides (10 × 10 particles, a few frames).
const QUICK: [&str; 2] = ["resolution.spacing=0.02", "time.end=40"];

fn run(case: &Path, extra: &[&str]) -> Outcome {
    let case = case.display().to_string();
    let mut args = vec!["run", case.as_str()];
    for s in QUICK {
        args.extend(["--set", s]);
    }
    args.extend(extra);
    sph_cli(&args)
}

fn text(path: &Path) -> String {
    path.display().to_string()
}

/// The shipped plate case copied into `dir`, as a user's own case file.
fn own_case(dir: &Path) -> PathBuf {
    let case = dir.join("plate.toml");
    std::fs::copy(case_file("plate-conduction"), &case).unwrap();
    case
}

#[test]
fn no_output_is_written_over_an_input_or_another_output() {
    let dir = scratch_dir("distinct");
    let case = own_case(&dir);
    let original = std::fs::read(&case).unwrap();
    let same = text(&dir.join("r.json"));
    for extra in [
        vec!["--out", same.as_str(), "--summary", same.as_str()],
        vec!["--out", same.as_str(), "--summary", same.as_str(), "--overwrite"],
    ] {
        let o = run(&case, &extra);
        assert_eq!(o.code, 2, "{}", o.stdout);
        assert!(o.stderr.contains("are the same file"), "{}", o.stderr);
    }
    // --summary naming the MCAP file it defaults beside: refused the same way.
    let mcap = text(&dir.join("r.mcap"));
    let o = run(&case, &["--summary", mcap.as_str()]);
    assert!(o.code == 2 && o.stderr.contains("are the same file"), "{}", o.stderr);
    // The case file is never an output, whatever the flags.
    let case_text = text(&case);
    for flag in ["--out", "--summary"] {
        let o = run(&case, &[flag, case_text.as_str(), "--overwrite"]);
        assert!(o.code == 2 && o.stderr.contains("would be the case file"), "{flag}: {}", o.stderr);
    }
    assert_eq!(std::fs::read(&case).unwrap(), original, "the case file is untouched");
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, vec!["plate.toml"], "a refused run leaves nothing behind");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_existing_run_is_replaced_only_with_overwrite() {
    let dir = scratch_dir("existing");
    let case = own_case(&dir);
    let out = text(&dir.join("run.mcap"));
    assert_eq!(run(&case, &["--out", out.as_str()]).code, 0);
    let (mcap, summary) = (std::fs::read(dir.join("run.mcap")).unwrap(), std::fs::read(dir.join("run.json")).unwrap());
    let o = run(&case, &["--out", out.as_str()]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("already exists") && o.stderr.contains("--overwrite"), "{}", o.stderr);
    assert_eq!(std::fs::read(dir.join("run.mcap")).unwrap(), mcap, "the run file is untouched");
    // The summary beside an explicit --out is an existing file too.
    std::fs::remove_file(dir.join("run.mcap")).unwrap();
    let o = run(&case, &["--out", out.as_str()]);
    assert!(o.code == 2 && o.stderr.contains("summary"), "{}", o.stderr);
    assert_eq!(std::fs::read(dir.join("run.json")).unwrap(), summary);
    assert!(!dir.join("run.mcap").exists(), "the refused run took back the file it claimed");
    let o = run(&case, &["--out", out.as_str(), "--overwrite"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(RunFile::open(&dir.join("run.mcap")).unwrap().damage.is_none());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unwritable_summary_is_refused_before_the_first_step() {
    let dir = scratch_dir("unwritable");
    let case = own_case(&dir);
    // A folder that cannot be made: its parent is a file (refused for root too).
    std::fs::write(dir.join("file"), "").unwrap();
    let summary = text(&dir.join("file").join("summary.json"));
    let out = text(&dir.join("run.mcap"));
    let o = run(&case, &["--out", out.as_str(), "--summary", summary.as_str()]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains(&summary), "names the path: {}", o.stderr);
    assert!(!o.stdout.contains("steps to t ="), "no step was taken: {}", o.stdout);
    assert!(!dir.join("run.mcap").exists(), "the run file it claimed is taken back");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_second_writer_is_refused_while_the_first_writes() {
    let dir = scratch_dir("second-writer");
    let case = own_case(&dir);
    let path = dir.join("run.mcap");
    let out = text(&path);
    // A run long enough to be caught writing (about a second at 240 x 160 particles).
    let first = {
        let (case, out) = (case.clone(), out.clone());
        std::thread::spawn(move || {
            let case = case.display().to_string();
            sph_cli(&["run", &case, "--set", "resolution.spacing=0.0025", "--set", "time.end=190", "--out", &out])
        })
    };
    let started = std::time::Instant::now();
    while std::fs::metadata(&path).map_or(true, |m| m.len() == 0) {
        assert!(started.elapsed().as_secs() < 60, "the first run never wrote");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let second = run(&case, &["--out", out.as_str(), "--overwrite"]);
    let resume = run(&case, &["--resume", out.as_str()]);
    assert!(!first.is_finished(), "the first run must still be writing for this test to mean anything");
    let first = first.join().unwrap();
    assert_eq!(first.code, 0, "{}", first.stderr);
    for o in [&second, &resume] {
        assert_eq!(o.code, 2, "{}", o.stdout);
        assert!(o.stderr.contains("being written by another run"), "{}", o.stderr);
    }
    let file = RunFile::open(&path).unwrap();
    assert!(file.damage.is_none(), "the first run's file is whole: {:?}", file.damage);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn resume_without_out_continues_into_the_file_it_resumes() {
    let dir = scratch_dir("continue");
    let case = own_case(&dir);
    let full = text(&dir.join("full.mcap"));
    assert_eq!(run(&case, &["--out", full.as_str()]).code, 0);
    let bytes = std::fs::read(dir.join("full.mcap")).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    // A killed run leaves no summary; one from an earlier try is replaced.
    std::fs::write(dir.join("cut.json"), "{}").unwrap();
    let o = run(&case, &["--resume", text(&cut).as_str()]);
    assert_eq!(o.code, 0, "{}{}", o.stdout, o.stderr);
    let resumed = RunFile::open(&cut).unwrap();
    assert!(resumed.damage.is_none());
    let want = RunFile::open(&dir.join("full.mcap")).unwrap();
    assert_eq!(resumed.last_complete_state().unwrap(), want.last_complete_state().unwrap());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("cut.json")).unwrap()).unwrap();
    assert_eq!(summary["output"], text(&cut));
    let mut left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    left.sort();
    assert_eq!(left, ["cut.json", "cut.mcap", "full.json", "full.mcap", "plate.toml"], "nothing else written");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_full_disk_names_its_cause_once() {
    if !Path::new("/dev/full").exists() {
        return; // not Linux: nothing to fill
    }
    let dir = scratch_dir("full");
    let case = own_case(&dir);
    let summary = text(&dir.join("summary.json"));
    let o = run(&case, &["--out", "/dev/full", "--overwrite", "--summary", summary.as_str()]);
    assert_eq!(o.code, 2, "{}", o.stdout);
    assert!(o.stderr.contains("/dev/full") && o.stderr.contains("No space left on device"), "{}", o.stderr);
    assert_eq!(o.stderr.matches("No space left").count(), 1, "{}", o.stderr);
    // An OS error, reading: said once.
    let o = sph_cli(&["inspect", text(&dir.join("missing.mcap")).as_str()]);
    assert_eq!(o.code, 2);
    assert_eq!(o.stderr.matches("No such file or directory").count(), 1, "{}", o.stderr);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn replay_times_beyond_the_frames_and_nan() {
    let dir = scratch_dir("replay-time");
    let case = own_case(&dir);
    let out = text(&dir.join("run.mcap"));
    assert_eq!(run(&case, &["--out", out.as_str(), "--set", "time.frame_interval=10"]).code, 0);
    let frames = RunFile::open(&dir.join("run.mcap")).unwrap().frame_times().len();
    assert!(frames >= 4);
    let last = format!("frame {} of {frames}", frames - 1);
    for (time, want) in [("1e300", last.as_str()), ("inf", last.as_str()), ("=-5", "frame 0 of"), ("11", "frame 1 of")]
    {
        let png = text(&dir.join(format!("t{time}.png")));
        let flag = if time.starts_with('=') { format!("--time{time}") } else { format!("--time={time}") };
        let o = sph_cli(&["replay", out.as_str(), flag.as_str(), "--png", png.as_str()]);
        assert_eq!(o.code, 0, "{time}: {}", o.stderr);
        assert!(o.stdout.contains(want), "--time {time}: {}", o.stdout);
    }
    // A picture or an export is never written over an existing file, nor over the run.
    let png = text(&dir.join("t11.png"));
    let o = sph_cli(&["replay", out.as_str(), "--png", png.as_str()]);
    assert!(o.code == 2 && o.stderr.contains("--overwrite"), "{}", o.stderr);
    assert_eq!(sph_cli(&["replay", out.as_str(), "--png", png.as_str(), "--overwrite"]).code, 0);
    let o = sph_cli(&["replay", out.as_str(), "--png", out.as_str(), "--overwrite"]);
    assert!(o.code == 2 && o.stderr.contains("is the run file"), "{}", o.stderr);
    assert!(RunFile::open(&dir.join("run.mcap")).unwrap().damage.is_none());
    let vtk = text(&dir.join("vtk"));
    assert_eq!(sph_cli(&["export", out.as_str(), "--vtk", vtk.as_str()]).code, 0);
    let o = sph_cli(&["export", out.as_str(), "--vtk", vtk.as_str()]);
    assert!(o.code == 2 && o.stderr.contains("already exists") && o.stderr.contains("--overwrite"), "{}", o.stderr);
    assert_eq!(sph_cli(&["export", out.as_str(), "--vtk", vtk.as_str(), "--overwrite"]).code, 0);
    let png = text(&dir.join("nan.png"));
    let o = sph_cli(&["replay", out.as_str(), "--time", "nan", "--png", png.as_str()]);
    assert!(o.code == 2 && o.stderr.contains("NaN"), "{}", o.stderr);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A stream whose reader has gone (a closed pipe).
struct ClosedPipe;

impl std::io::Write for ClosedPipe {
    fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
        Err(std::io::ErrorKind::BrokenPipe.into())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Err(std::io::ErrorKind::BrokenPipe.into())
    }
}

#[test]
fn a_closed_pipe_ends_quietly() {
    let dir = scratch_dir("pipe");
    let case = own_case(&dir);
    let out = text(&dir.join("run.mcap"));
    assert_eq!(run(&case, &["--out", out.as_str()]).code, 0);
    let mut err = Vec::new();
    let code = sph_cli::execute(["sph-cli", "inspect", out.as_str()], &mut ClosedPipe, &mut err);
    assert_eq!((code, String::from_utf8_lossy(&err).to_string()), (0, String::new()));
    // A run whose output stream closes still runs to its end and writes its files.
    let again = text(&dir.join("again.mcap"));
    let case = text(&case);
    let args = ["sph-cli", "run", case.as_str(), "--set", QUICK[0], "--set", QUICK[1], "--out", again.as_str()];
    let code = sph_cli::execute(args, &mut ClosedPipe, &mut err);
    assert_eq!(code, 0, "{}", String::from_utf8_lossy(&err));
    assert!(RunFile::open(&dir.join("again.mcap")).unwrap().damage.is_none());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Stops the run as Ctrl-C does, at the first step after which the writer wrote a frame.
struct CtrlCAfterFrame;

impl<const D: usize> Observer<D> for CtrlCAfterFrame {
    fn step(
        &mut self,
        _: &Simulation<D>,
        record: Option<&sph_integrate::Diagnostics>,
    ) -> Result<Control, sph_integrate::ObserverError> {
        // With output_interval = frame_interval, every record comes with a frame.
        Ok(if record.is_some() { Control::Stop(Stop::Interrupted) } else { Control::Continue })
    }
}

#[test]
fn ctrl_c_just_after_a_frame_writes_it_once() {
    let dir = scratch_dir("ctrl-c-frame");
    let file = case_file("plate-conduction").display().to_string();
    let sets: Vec<String> = ["resolution.spacing=0.02", "time.output_interval=10", "time.frame_interval=10"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let case = Case::load(Path::new(&file), &sets).unwrap();
    let mut sim = Simulation::new(build_scene::<2>(&case, &file).unwrap());
    let meta = RunMetadata {
        case_name: "plate".into(),
        case_file: file.clone(),
        case_toml: case.resolved_toml.clone(),
        threads: 1,
        ranks: 1,
        dimension: 2,
        spacing: 0.02,
        temperature_range: (0.0, 100.0),
        resumed_from: None,
        wall_ghosts: false,
    };
    let path = dir.join("run.mcap");
    let mut writer = RunWriter::create(&path, &meta).unwrap();
    let mut noop = OnStep(|_: &Simulation<2>, _: Option<&sph_integrate::Diagnostics>| Control::Continue);
    sim.run(&mut [&mut noop, &mut writer, &mut CtrlCAfterFrame]).unwrap();
    writer.finish().unwrap();
    let file = RunFile::open(&path).unwrap();
    let times = file.frame_times();
    assert_eq!(times.len(), 2, "the first frame and the one the stop came after: {times:?}");
    assert!(times.windows(2).all(|w| w[0] < w[1]), "no frame twice: {times:?}");
    let records: Vec<f64> = file.diagnostics().iter().map(|r| r["time"].as_f64().unwrap()).collect();
    assert!(records.len() == 2 && records[0] < records[1], "no record twice: {records:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn memory_and_step_limits_are_refused_before_anything_is_allocated() {
    let plate = case_file("plate-conduction").display().to_string();
    // check prints the estimate and the limit it was held against.
    let o = sph_cli(&["check", plate.as_str()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(o.stdout.contains("memory: about") && o.stdout.contains("at the peak"), "{}", o.stdout);
    // 6e10 particles once max_particles allows them: refused by the estimate, in
    // both commands, naming both numbers; nothing is allocated (the test would abort).
    let huge = ["--set", "resolution.spacing=2e-6", "--set", "resolution.max_particles=1000000000000"];
    for command in [&["check"][..], &["run", "--no-output"]] {
        let mut args = vec![command[0], plate.as_str()];
        args.extend(huge.iter().chain(&command[1..]));
        let o = sph_cli(&args);
        assert_eq!(o.code, 2, "{command:?}: {}", o.stdout);
        assert!(o.stderr.contains("TB at its peak") && o.stderr.contains("more than the"), "{}", o.stderr);
        assert!(o.stderr.contains("6.000e10 material particles"), "{}", o.stderr);
    }
    // --max-memory replaces the OS figure: a small plate held to 1 MB is refused.
    let o = sph_cli(&["run", plate.as_str(), "--max-memory", "1MB", "--no-output"]);
    assert!(o.code == 2 && o.stderr.contains("more than the 1.000 MB --max-memory"), "{}", o.stderr);
    let o = sph_cli(&["run", plate.as_str(), "--max-memory", "8 parsecs", "--no-output"]);
    assert!(o.code == 2 && o.stderr.contains("unknown unit"), "{}", o.stderr);
    // A step that would never reach the end: refused by check and run, the estimate given.
    for command in ["check", "run"] {
        let o = sph_cli(&[command, plate.as_str(), "--set", "time.dt=1e-300"]);
        assert_eq!(o.code, 2);
        assert!(o.stderr.contains("1.900e302 steps") && o.stderr.contains("time.max_steps"), "{}", o.stderr);
    }
    // The adaptive step's estimate, against a lowered cap.
    let o = sph_cli(&["run", plate.as_str(), "--set", "time.max_steps=10", "--no-output"]);
    assert!(o.code == 2 && o.stderr.contains("key `time.max_steps`") && o.stderr.contains("about"), "{}", o.stderr);
    // A region outside the domain is named.
    let region = ["region.0.min=[1.0, 0.0]", "region.0.max=[1.1, 0.1]", "region.0.temperature=50"];
    let mut args = vec!["check", plate.as_str(), "--set", "reference.solution=none"];
    for r in &region {
        args.extend(["--set", r]);
    }
    let o = sph_cli(&args);
    assert!(o.code == 2 && o.stderr.contains("region[0]") && o.stderr.contains("wholly outside"), "{}", o.stderr);
}

/// The float64 arrays of a `.vtp` file: (name, type, values) of each DataArray.
fn vtp_arrays(text: &str) -> Vec<(String, String, Vec<f64>)> {
    text.split("<DataArray")
        .skip(1)
        .map(|chunk| {
            let attribute =
                |key: &str| chunk.split(&format!("{key}=\"")).nth(1).unwrap().split('"').next().unwrap().to_string();
            let body = chunk.split_once('>').unwrap().1.split("</DataArray>").next().unwrap();
            (attribute("Name"), attribute("type"), body.split_whitespace().map(|v| v.parse().unwrap()).collect())
        })
        .collect()
}

#[test]
fn viewers_get_the_material_and_exports_float64_positions_and_velocities() {
    let dir = scratch_dir("ghosts-vtk");
    // The 3D cube: 8,000 material particles inside 7,000-odd ghosts mirrored to 2,000 °C.
    let cube = case_file("cube-conduction").display().to_string();
    let out = text(&dir.join("cube.mcap"));
    let o = sph_cli(&["run", cube.as_str(), "--set", "time.end=2", "--out", out.as_str()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let file = RunFile::open(&dir.join("cube.mcap")).unwrap();
    assert!(file.channels.iter().all(|c| c.topic != "/wall_ghosts"));
    let last = file.frame_times().len() - 1;
    let frame = file.particle_frame(last).unwrap();
    assert_eq!(frame.position.len(), 8000, "the material only");
    assert!(frame.temperature.iter().all(|&t| (0.0..=1000.0).contains(&t)), "all within the physical range");
    let ghosts = file.wall_ghost_frame(last).unwrap();
    assert!(ghosts.temperature.iter().any(|&t| t > 1000.0), "the mirrored ghosts lie outside it, on request only");
    // Static export: float64 positions rebuilt from the case, zero velocities.
    let vtk = text(&dir.join("vtk"));
    assert_eq!(sph_cli(&["export", out.as_str(), "--vtk", vtk.as_str()]).code, 0);
    let arrays = vtp_arrays(&std::fs::read_to_string(dir.join("vtk").join(format!("frame_{last:05}.vtp"))).unwrap());
    let find = |name: &str| arrays.iter().find(|a| a.0 == name).unwrap_or_else(|| panic!("no {name} array"));
    let (position, velocity) = (find("position"), find("velocity"));
    assert_eq!((position.1.as_str(), velocity.1.as_str()), ("Float64", "Float64"));
    assert_eq!(position.2.len(), 3 * 8000);
    assert_eq!(position.2[..3], [0.0025, 0.0025, 0.0025], "the first lattice point, exactly");
    assert!(velocity.2.iter().all(|&v| v == 0.0));
    // A moving scene: positions and velocities from the state, bitwise.
    let cavity = case_file("peacock-cavity").display().to_string();
    let out = text(&dir.join("cavity.mcap"));
    let sets = ["--set", "resolution.spacing=0.05", "--set", "time.end=20"];
    let mut args = vec!["run", cavity.as_str(), "--out", out.as_str()];
    args.extend(sets);
    assert_eq!(sph_cli(&args).code, 0);
    let vtk = text(&dir.join("vtk-cavity"));
    assert_eq!(sph_cli(&["export", out.as_str(), "--vtk", vtk.as_str()]).code, 0);
    let file = RunFile::open(&dir.join("cavity.mcap")).unwrap();
    let last = file.frame_times().len() - 1;
    let state = file.checkpoint_at(file.frame_times()[last]).unwrap();
    let arrays =
        vtp_arrays(&std::fs::read_to_string(dir.join("vtk-cavity").join(format!("frame_{last:05}.vtp"))).unwrap());
    let find = |name: &str| arrays.iter().find(|a| a.0 == name).unwrap().2.clone();
    let n = state.material_count;
    let padded = |flat: &[f64]| -> Vec<f64> { flat[..2 * n].chunks(2).flat_map(|c| [c[0], c[1], 0.0]).collect() };
    assert_eq!(find("position"), padded(&state.position));
    assert_eq!(find("velocity"), padded(&state.velocity));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `case` with `sets`, writing the summary and the run file into `dir`; the summary.
fn run_with_summary(case: &str, sets: &[&str], dir: &Path) -> serde_json::Value {
    let case = case_file(case).display().to_string();
    let summary = text(&dir.join("run.json"));
    let mut args = vec!["run", case.as_str(), "--summary", summary.as_str()];
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = sph_cli(&args);
    assert_eq!(o.code, 0, "{}{}", o.stdout, o.stderr);
    assert!(o.stdout.contains("probe histories"), "{}", o.stdout);
    serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap()
}

/// The values of `field` of probe `k` at each diagnostics record: (time, values).
fn history(summary: &serde_json::Value, k: usize, field: &str) -> Vec<(f64, Vec<f64>)> {
    summary["diagnostics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let values = r["probes"][k]["values"][field].as_array().unwrap();
            (r["time"].as_f64().unwrap(), values.iter().map(|v| v.as_f64().unwrap()).collect())
        })
        .collect()
}

#[test]
fn a_line_of_velocity_probes_follows_the_poiseuille_start_up_at_every_record() {
    let dir = scratch_dir("probe-poiseuille");
    // Appended to the case's probes by --set (it has none): 10 points across the channel.
    let sets = [
        "time.end=0.25",
        "probe.0.name=across",
        "probe.0.from=[0.0002, 0.00005]",
        "probe.0.to=[0.0002, 0.00095]",
        "probe.0.samples=10",
        "probe.0.quantities=[\"velocity\"]",
    ];
    let summary = run_with_summary("poiseuille", &sets, &dir);
    assert_eq!(summary["schema_version"], 2);
    let records = history(&summary, 0, "velocity_x");
    assert_eq!(records.len(), 101, "every record carries the probe");
    // Morris et al. (1997) eq. 21, F = 1e-4 m/s², ν = 1e-6 m²/s, L = 1 mm; 2 % of the
    // steady peak F L²/(8ν), the tolerance of the particles' own check (cargo xtask verify).
    let peak = 1e-4 * 1e-6 / (8.0 * 1e-6);
    let mut worst: f64 = 0.0;
    for (t, values) in records.iter().skip(1) {
        for (k, v) in values.iter().enumerate() {
            let y = 0.00005 + k as f64 * 0.0001;
            let exact = sph_physics::exact::poiseuille_startup(y, 0.001, 1e-4, 1e-6, *t);
            worst = worst.max((v - exact).abs() / peak);
        }
    }
    println!("Poiseuille line probe: worst error {:.3} % of the steady peak over 100 records", 100.0 * worst);
    assert!(worst < 0.02, "worst probe error {:.3} % of the peak", 100.0 * worst);
    let centre = records.last().unwrap().1[4];
    assert!(centre > 0.8 * peak, "the flow has started: {centre} m/s");
    // The same samples on /diagnostics, where Foxglove plots them.
    let file = RunFile::open(&dir.join("run.mcap")).unwrap();
    let streamed = file.diagnostics();
    assert_eq!(streamed.len(), records.len());
    for (message, record) in streamed.iter().zip(summary["diagnostics"].as_array().unwrap()) {
        assert_eq!(message["probes"], record["probes"]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn pressure_and_density_probes_hold_a_column_at_rest_in_balance() {
    let dir = scratch_dir("probe-column");
    // A closed, full box started in hydrostatic balance (linear EOS, summation density):
    // at rest, so dp/dy = −ρ g holds exactly; the probes must sample it.
    let sets = [
        "domain.max=[0.1, 0.1]",
        "fluid.free_surface=false",
        "fluid.density=\"summation\"",
        "fluid.equation_of_state={ kind = \"linear\", sound_speed = 10.0 }",
        "fluid.hydrostatic_start=true",
        "time.end=0.01",
        "probe.1.name=column",
        "probe.1.from=[0.05, 0.01]",
        "probe.1.to=[0.05, 0.09]",
        "probe.1.samples=9",
        "probe.1.quantities=[\"pressure\", \"density\", \"velocity\"]",
    ];
    let summary = run_with_summary("hydrostatic-tank", &sets, &dir);
    let (g, dy, c2) = (9.81, 0.01, 100.0);
    let (_, pressure) = history(&summary, 1, "pressure").pop().unwrap();
    let (_, density) = history(&summary, 1, "density").pop().unwrap();
    for k in 0..8 {
        // Hydrostatic balance between neighbouring samples, within 0.1 % of ρ0 g Δy.
        let balance = (pressure[k] - pressure[k + 1]) - g * 0.5 * (density[k] + density[k + 1]) * dy;
        println!("column probe {k}: balance {:.2e} of ρ0 g Δy", balance / (1000.0 * g * dy));
        assert!(balance.abs() < 1e-3 * 1000.0 * g * dy, "sample {k}: {balance} Pa off");
    }
    for k in 0..9 {
        // The linear EOS, p = c0² (ρ − ρ0), relates the two sampled fields exactly.
        assert!((pressure[k] - c2 * (density[k] - 1000.0)).abs() < 1e-9 * 1000.0 * c2, "sample {k}");
    }
    for field in ["velocity_x", "velocity_y"] {
        let (_, v) = history(&summary, 1, field).pop().unwrap();
        assert!(v.iter().all(|v| v.abs() < 1e-4), "{field}: {v:?} m/s, at rest");
    }
    // The case's own temperature probe is unchanged beside it.
    assert_eq!(summary["probes"][0]["name"], "mid-depth");
    let _ = std::fs::remove_dir_all(&dir);
}
