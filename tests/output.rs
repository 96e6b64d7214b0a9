//! The MCAP output: round trip of every field, damaged files, bitwise resume,
//! `inspect`, `replay` and `export`.

use std::path::{Path, PathBuf};

use sph_end_to_end::{scratch_dir, sph_cli};
use sph_integrate::Simulation;
use sph_integrate::run::OnStep;
use sph_integrate::{Control, Stop};
use sph_io::stream::{KIND_FLUID, KIND_SOLID, KIND_WALL};
use sph_io::{RunFile, RunMetadata, RunWriter};
use sph_setup::{Case, build_scene};

fn case_path(name: &str) -> String {
    sph_end_to_end::case_file(name).display().to_string()
}

/// Runs a scene in-process, writing a frame after every `every` steps; returns the
/// simulation and the checkpoints it wrote, in order.
fn write_run<const D: usize>(
    case: &str,
    overrides: &[&str],
    path: &Path,
    steps: u64,
    every: u64,
    wall_ghosts: bool,
) -> (Simulation<D>, Vec<sph_integrate::Checkpoint>) {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let case_file = case_path(case);
    let case = Case::load(Path::new(&case_file), &overrides).expect("shipped case loads");
    let mut sim = Simulation::new(build_scene::<D>(&case, &case_file).expect("scene builds"));
    let meta = RunMetadata {
        case_name: sim.scene().name.clone(),
        case_file,
        case_toml: case.resolved_toml.clone(),
        threads: 1,
        ranks: 1,
        dimension: D,
        spacing: sim.scene().spacing,
        temperature_range: (0.0, 100.0),
        resumed_from: None,
        wall_ghosts,
    };
    let mut writer = RunWriter::create(path, &meta).expect("file opens");
    let mut saved = Vec::new();
    let mut write = |sim: &Simulation<D>| {
        writer.write_diagnostics(sim, &sim.diagnostics()).unwrap();
        writer.write_frame(sim).unwrap();
        saved.push(sim.checkpoint());
    };
    write(&sim);
    let mut frames = OnStep(|sim: &Simulation<D>, _: Option<&sph_integrate::Diagnostics>| {
        if sim.step_count.is_multiple_of(every) {
            write(sim);
        }
        if sim.step_count >= steps { Control::Stop(Stop::Requested) } else { Control::Continue }
    });
    sim.run(&mut [&mut frames]).unwrap();
    writer.finish().unwrap();
    (sim, saved)
}

/// Every field written comes back: the viewer fields equal to float32, the full
/// state bitwise, in 2D (a moving fluid) and 3D (static conduction).
fn assert_round_trip<const D: usize>(case: &str, overrides: &[&str], fluid: bool) {
    let dir = scratch_dir(&format!("round-trip-{D}d"));
    let path = dir.join("run.mcap");
    let (sim, saved) = write_run::<D>(case, overrides, &path, 6, 3, true);
    let file = RunFile::open(&path).unwrap();
    assert!(file.damage.is_none() && file.closed, "{:?}", file.damage);
    let topics: Vec<(&str, &str, &str, &str, u64)> = file
        .channels
        .iter()
        .map(|c| {
            (
                c.topic.as_str(),
                c.schema_name.as_str(),
                c.schema_encoding.as_str(),
                c.message_encoding.as_str(),
                c.messages,
            )
        })
        .collect();
    assert_eq!(
        topics,
        [
            ("/particles", "foxglove.PointCloud", "protobuf", "protobuf", 3),
            ("/wall_ghosts", "foxglove.PointCloud", "protobuf", "protobuf", 3),
            ("/tf", "foxglove.FrameTransform", "protobuf", "protobuf", 3),
            ("/diagnostics", "sph.Diagnostics", "jsonschema", "json", 3),
            ("/state", "", "", "sph.Checkpoint/postcard-3", 3),
        ]
    );
    assert_eq!(file.metadata["dimension"], D.to_string());
    assert!(file.metadata["case_toml"].contains("[case]"));
    let times = file.frame_times();
    for (k, expected) in saved.iter().enumerate() {
        assert_eq!(&file.checkpoint_at(times[k]).unwrap(), expected, "frame {k}: the full state is bitwise equal");
    }
    // The last frame's viewer fields against the simulation's own arrays: the material
    // on /particles, the ghosts on /wall_ghosts, and the same ghosts from the full state.
    let mut frame = file.particle_frame(2).unwrap();
    let p = &sim.particles();
    assert_eq!(frame.position.len(), sim.scene().material_count, "no ghost on /particles");
    let ghosts = file.wall_ghost_frame(2).unwrap();
    let (bare, _) = write_run::<D>(case, overrides, &dir.join("bare.mcap"), 6, 3, false);
    let bare_file = RunFile::open(&dir.join("bare.mcap")).unwrap();
    assert!(bare_file.channels.iter().all(|c| c.topic != "/wall_ghosts"), "ghosts only on request");
    assert_eq!(bare_file.wall_ghost_frame(2).unwrap(), ghosts, "from the full state, the same ghosts");
    assert_eq!(bare.checkpoint(), sim.checkpoint());
    frame.extend(ghosts);
    assert_eq!(frame.position.len(), p.len());
    for i in 0..p.len() {
        let mut xyz = [0.0f32; 3];
        for (a, c) in xyz.iter_mut().enumerate().take(D) {
            *c = p.position[i][a] as f32;
        }
        assert_eq!(frame.position[i], xyz);
        assert_eq!(frame.temperature[i], p.temperature[i] as f32);
        assert_eq!(frame.speed[i], sim.particles().velocity[i].norm() as f32);
        let kind = if i >= sim.scene().material_count {
            KIND_WALL
        } else if fluid {
            KIND_FLUID
        } else {
            KIND_SOLID
        };
        assert_eq!(frame.kind[i], kind);
        if let Some(f) = sim.fluid() {
            assert_eq!(frame.density[i], f.density[i] as f32);
            assert_eq!(frame.pressure[i], f.pressure[i] as f32);
        }
        assert_eq!(frame.colour[i][3], 255);
    }
    assert!((frame.time - sim.time).abs() < 1e-9);
    let diagnostics = file.diagnostics();
    assert_eq!(diagnostics.len(), 3);
    assert_eq!(diagnostics[2]["thermal_energy"].as_f64(), Some(sim.thermal_energy()));
}

#[test]
fn every_field_round_trips_in_2d_and_3d() {
    assert_round_trip::<2>("peacock-cavity.toml", &["resolution.spacing=0.05"], true);
    assert_round_trip::<3>("cube-conduction.toml", &["resolution.spacing=0.01"], false);
}

/// Copies the first `fraction` of a file.
fn truncated_copy(path: &Path, fraction: f64, name: &str) -> PathBuf {
    let bytes = std::fs::read(path).unwrap();
    let cut = path.with_file_name(name);
    std::fs::write(&cut, &bytes[..(bytes.len() as f64 * fraction) as usize]).unwrap();
    cut
}

#[test]
fn damaged_files_report_the_damage_and_keep_the_frames_before_it() {
    let dir = scratch_dir("damage");
    let path = dir.join("run.mcap");
    write_run::<2>("peacock-cavity.toml", &["resolution.spacing=0.05"], &path, 40, 4, false);
    let full = RunFile::open(&path).unwrap();
    let frames = full.frame_times().len();
    assert_eq!(frames, 11);
    let bytes = std::fs::read(&path).unwrap();
    // Truncation anywhere: never a panic, the damage named with its offset, the frames
    // before it intact and equal to the full file's.
    for k in 1..40 {
        let cut = truncated_copy(&path, k as f64 / 40.0, "cut.mcap");
        let file = RunFile::open(&cut).unwrap();
        let damage = file.damage.clone().expect("a truncated file is damaged");
        assert!(damage.contains("offset") && !file.closed, "{damage}");
        let kept = file.frame_times().len();
        assert!(kept <= frames);
        for f in 0..kept {
            assert_eq!(file.particle_frame(f).unwrap(), full.particle_frame(f).unwrap());
        }
        let o = sph_cli(&["inspect", cut.to_str().unwrap()]);
        assert_eq!(o.code, 0, "{}", o.stderr);
        assert!(o.stdout.contains("DAMAGED") && o.stdout.contains(&format!("{kept} frames")), "{}", o.stdout);
    }
    // Corrupted bytes inside a chunk: the chunk's checksum or its compression fails,
    // and the frames before it survive.
    let mut corrupt = bytes.clone();
    let middle = corrupt.len() / 2;
    for b in &mut corrupt[middle..middle + 64] {
        *b ^= 0x5a;
    }
    let bad = dir.join("corrupt.mcap");
    std::fs::write(&bad, &corrupt).unwrap();
    let file = RunFile::open(&bad).unwrap();
    let damage = file.damage.clone().expect("a corrupted file is damaged");
    assert!(damage.contains("offset"), "{damage}");
    assert!(file.frame_times().len() >= 3 && file.frame_times().len() < frames, "{}", file.frame_times().len());
    // Not MCAP at all: a clear error, exit code 2.
    let text = dir.join("not.mcap");
    std::fs::write(&text, "hello").unwrap();
    let o = sph_cli(&["inspect", text.to_str().unwrap()]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("not an MCAP file"), "{}", o.stderr);
}

/// The last `/state` message of a file.
fn final_state(path: &Path) -> sph_integrate::Checkpoint {
    let file = RunFile::open(path).unwrap();
    assert!(file.damage.is_none(), "{:?}", file.damage);
    file.last_complete_state().unwrap()
}

fn run(case: &str, sets: &[&str], extra: &[&str]) -> sph_end_to_end::Outcome {
    let case = case_path(case);
    let mut args = vec!["run", case.as_str()];
    for s in sets {
        args.extend(["--set", s]);
    }
    args.extend(extra);
    sph_cli(&args)
}

/// Resuming a cut-off file gives the uninterrupted run's final state bitwise, and the
/// same frames.
fn assert_resume_is_bitwise(case: &str, sets: &[&str], name: &str) {
    let dir = scratch_dir(&format!("resume-{name}"));
    let full = dir.join("full.mcap");
    let o = run(case, sets, &["--out", full.to_str().unwrap(), "--threads", "2"]);
    assert_eq!(o.code, 0, "{}{}", o.stdout, o.stderr);
    let expected = final_state(&full);
    let full_file = RunFile::open(&full).unwrap();
    for (k, fraction) in [0.35, 0.8].into_iter().enumerate() {
        let cut = truncated_copy(&full, fraction, &format!("cut{k}.mcap"));
        let resumed = dir.join(format!("resumed{k}.mcap"));
        // One thread here against two above: the state must not care.
        let o =
            run(case, sets, &["--resume", cut.to_str().unwrap(), "--out", resumed.to_str().unwrap(), "--threads", "1"]);
        assert_eq!(o.code, 0, "{}{}", o.stdout, o.stderr);
        assert!(o.stdout.contains("resuming from"), "{}", o.stdout);
        let got = final_state(&resumed);
        assert!(got.step_count == expected.step_count && got.time == expected.time);
        assert_eq!(got, expected, "{name}: resumed from {fraction} of the file, the final state differs");
        let resumed_file = RunFile::open(&resumed).unwrap();
        assert_eq!(resumed_file.frame_times(), full_file.frame_times());
        let last = full_file.frame_times().len() - 1;
        assert_eq!(resumed_file.particle_frame(last).unwrap(), full_file.particle_frame(last).unwrap());
    }
    // Resuming a file into itself (the default when --out names it) works too.
    let cut = truncated_copy(&full, 0.5, "inplace.mcap");
    let o = run(case, sets, &["--resume", cut.to_str().unwrap(), "--out", cut.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}{}", o.stdout, o.stderr);
    assert_eq!(final_state(&cut), expected);
}

#[test]
fn a_resumed_run_ends_bitwise_where_an_uninterrupted_one_does() {
    // A moving fluid with artificial viscosity and the temperature EOS (Table 1) ...
    assert_resume_is_bitwise(
        "peacock-cavity.toml",
        &["resolution.spacing=0.05", "time.end=100", "time.output_interval=5"],
        "peacock",
    );
    // ... buoyancy, a hydrostatic start, mirrored walls and the steady-state stop ...
    assert_resume_is_bitwise(
        "vahl-davis-cavity.toml",
        &["resolution.spacing=0.05", "time.end=0.02", "time.output_interval=0.001", "time.steady_window=0.004"],
        "cavity",
    );
    // ... a free surface with particle shifting (its gradient carries to the next drift) ...
    assert_resume_is_bitwise(
        "dam-break.toml",
        &["resolution.spacing=0.003571875", "time.end=0.06", "time.output_interval=0.003"],
        "dam-break",
    );
    // ... a 3D fluid (six walls, their edges and corners, gravity along −z) ...
    assert_resume_is_bitwise(
        "hydrostatic-tank-3d.toml",
        &["resolution.spacing=0.01", "time.end=0.05", "time.output_interval=0.005"],
        "column-3d",
    );
    // ... and static conduction.
    assert_resume_is_bitwise("plate-conduction.toml", &["resolution.spacing=0.02"], "plate");
}

#[test]
fn resume_refuses_a_different_case() {
    let dir = scratch_dir("resume-mismatch");
    let full = dir.join("run.mcap");
    let sets = ["resolution.spacing=0.02"];
    assert_eq!(run("plate-conduction.toml", &sets, &["--out", full.to_str().unwrap()]).code, 0);
    let o = run(
        "plate-conduction.toml",
        &["resolution.spacing=0.04"],
        &["--resume", full.to_str().unwrap(), "--out", dir.join("x.mcap").to_str().unwrap()],
    );
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("different case"), "{}", o.stderr);
}

#[test]
fn inspect_replay_and_export_read_a_run() {
    let dir = scratch_dir("read-back");
    let path = dir.join("run.mcap");
    let summary = dir.join("summary.json");
    let o = run(
        "peacock-cavity.toml",
        &["resolution.spacing=0.05"],
        &["--out", path.to_str().unwrap(), "--summary", summary.to_str().unwrap()],
    );
    assert_eq!(o.code, 0, "{}", o.stderr);
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(json["output"].as_str(), path.to_str());
    let o = sph_cli(&["inspect", path.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    for needle in ["closed cleanly", "/particles", "foxglove.PointCloud", "/diagnostics", "101 frames", "[fluid]"] {
        assert!(o.stdout.contains(needle), "`{needle}` missing from:\n{}", o.stdout);
    }
    let png = dir.join("frame.png");
    let o = sph_cli(&["replay", path.to_str().unwrap(), "--time", "250", "--png", png.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(o.stdout.contains("frame 50 of 101"), "{}", o.stdout);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let o = sph_cli(&[
        "replay",
        path.to_str().unwrap(),
        "--frame",
        "7",
        "--field",
        "speed",
        "--walls",
        "--png",
        png.to_str().unwrap(),
        "--overwrite",
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let o =
        sph_cli(&["replay", path.to_str().unwrap(), "--frame", "500", "--png", png.to_str().unwrap(), "--overwrite"]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("frame 500 does not exist"), "{}", o.stderr);
    let o = sph_cli(&[
        "replay",
        path.to_str().unwrap(),
        "--field",
        "vorticity",
        "--png",
        png.to_str().unwrap(),
        "--overwrite",
    ]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("unknown field"), "{}", o.stderr);

    let vtk = dir.join("vtk");
    let o = sph_cli(&["export", path.to_str().unwrap(), "--vtk", vtk.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let index = std::fs::read_to_string(vtk.join("run.pvd")).unwrap();
    assert_eq!(index.matches("<DataSet").count(), 101);
    // The last frame's temperatures read back from the .vtp equal the file's.
    let text = std::fs::read_to_string(vtk.join("frame_00100.vtp")).unwrap();
    let file = RunFile::open(&path).unwrap();
    let frame = file.particle_frame(100).unwrap();
    assert!(text.contains(&format!("NumberOfPoints=\"{}\"", frame.position.len())));
    let start = text.find("Name=\"temperature\"").unwrap();
    let body = &text[start..];
    let body = &body[body.find('>').unwrap() + 1..body.find("</DataArray>").unwrap()];
    let values: Vec<f32> = body.split_whitespace().map(|v| v.parse().unwrap()).collect();
    assert_eq!(values, frame.temperature);
}

#[test]
fn no_output_writes_no_file() {
    let dir = scratch_dir("no-output");
    let summary = dir.join("s.json");
    let o = run(
        "plate-conduction.toml",
        &["resolution.spacing=0.04"],
        &["--no-output", "--summary", summary.to_str().unwrap()],
    );
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(!dir.join("s.mcap").exists());
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert!(json["output"].is_null());
}

/// Every panel of the shipped Foxglove layouts reads something a run writes: each
/// topic a 3D panel draws is a channel of a 3D heated-cube run (`inspect` lists them),
/// and each `/diagnostics.FIELD…` a plot follows is a field of its diagnostics records.
#[test]
fn the_foxglove_layouts_name_what_a_run_writes() {
    let dir = scratch_dir("layouts");
    let path = dir.join("cube.mcap");
    let summary = dir.join("summary.json");
    let o = run(
        "vahl-davis-cube",
        &["resolution.spacing=0.25", "time.end=0.001"],
        &["--wall-ghosts", "--out", path.to_str().unwrap(), "--summary", summary.to_str().unwrap()],
    );
    assert_eq!(o.code, 0, "{}", o.stderr);
    let channels = sph_cli(&["inspect", path.to_str().unwrap()]).stdout;
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let record = &json["diagnostics"][0];
    for layout in ["sph-run-layout.json", "sph-cube-layout.json"] {
        let file = sph_end_to_end::repo_root().join("foxglove").join(layout);
        let text = std::fs::read_to_string(&file).unwrap();
        let parsed: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{layout}: {e}"));
        let panels = parsed["configById"].as_object().unwrap();
        let (mut topics, mut plotted) = (0, 0);
        for (id, panel) in panels {
            for topic in panel["topics"].as_object().into_iter().flat_map(|t| t.keys()) {
                assert!(channels.contains(topic.as_str()), "{layout}: panel {id} draws {topic}, which the run lacks");
                topics += 1;
            }
            for path in panel["paths"].as_array().into_iter().flatten().filter_map(|p| p["value"].as_str()) {
                let field = path.strip_prefix("/diagnostics.").unwrap_or_else(|| panic!("{layout}: {path}"));
                let head = field.split(['.', '[']).next().unwrap();
                assert!(!record[head].is_null(), "{layout}: panel {id} plots {path}, which the records lack");
                plotted += 1;
            }
        }
        assert!(topics >= 2 && plotted >= 2, "{layout}: {topics} topics and {plotted} plots checked");
        let placed = parsed["layout"].to_string();
        assert!(panels.keys().all(|id| placed.contains(id.as_str())), "{layout}: a panel is configured but not placed");
    }
}
