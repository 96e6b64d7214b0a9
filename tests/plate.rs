//! The paper's plate end to end: summary JSON, accuracy, determinism, energy.

use sph_end_to_end::{repo_root, run_case_with_summary};
use sph_integrate::Simulation;
use sph_setup::{Case, build_scene};

fn plate(overrides: &[&str]) -> Simulation<2> {
    let path = repo_root().join("cases/plate-conduction.toml");
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let case = Case::load(&path, &overrides).unwrap();
    Simulation::new(build_scene::<2>(&case, "plate").unwrap())
}

#[test]
fn run_writes_the_summary_with_probe_against_exact() {
    let (o, json) = run_case_with_summary("plate-conduction.toml", &[], &["--threads", "2"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(o.stdout.contains("particle-steps/s") && o.stdout.contains("exact 182.1"), "{}", o.stdout);
    for key in ["case", "dimension", "particles", "steps", "end_time", "wall_seconds", "threads", "status", "probes"] {
        assert!(json.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(json["status"], "completed");
    assert_eq!(json["particles"], 9600);
    assert_eq!(json["threads"], 2);
    assert_eq!(json["end_time"], 190.0);
    // Every step but the shortened last one was limited by the diffusion criterion.
    assert_eq!(json["limiter_steps"]["diffusion"].as_u64().unwrap() + 1, json["steps"].as_u64().unwrap());
    assert_eq!(json["limiter_steps"]["end_time"], 1);
    let probe = &json["probes"][0];
    for key in ["name", "position", "time", "value", "reference", "error"] {
        assert!(probe.get(key).is_some(), "probe lacks {key}");
    }
    let reference = probe["reference"].as_f64().unwrap();
    assert!((reference - 182.13).abs() < 0.005, "exact value {reference}");
    // The verification target: within 0.5 °C of the exact value at 5 mm.
    assert!(probe["error"].as_f64().unwrap().abs() < 0.5, "{probe}");
}

#[test]
fn a_case_without_reference_reports_null() {
    let (o, json) =
        run_case_with_summary("plate-conduction.toml", &["reference.solution=none", "resolution.spacing=0.02"], &[]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(json["probes"][0]["reference"].is_null() && json["probes"][0]["error"].is_null());
    assert!(json["probes"][0]["value"].is_f64());
}

#[test]
fn bitwise_identical_on_one_and_two_threads() {
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut sim = plate(&["resolution.spacing=0.01"]);
            sim.run(1000, |_| {});
            (sim.temperature().to_vec(), sim.wall_heat)
        })
    };
    let (a, qa) = run(1);
    let (b, qb) = run(2);
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert_eq!(qa.to_bits(), qb.to_bits());
}

#[test]
fn nform_and_standard_agree_with_equal_masses() {
    let mut a = plate(&["resolution.spacing=0.01"]);
    let mut b = plate(&["resolution.spacing=0.01", "conduction.form=standard"]);
    a.run(1000, |_| {});
    b.run(1000, |_| {});
    let n = a.scene.material_count;
    for i in 0..n {
        let (x, y) = (a.temperature()[i], b.temperature()[i]);
        assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "particle {i}: {x} vs {y}");
    }
}

#[test]
fn heat_gained_equals_heat_through_the_walls() {
    let mut sim = plate(&["resolution.spacing=0.01"]);
    let e0 = sim.thermal_energy();
    sim.run(1000, |_| {});
    let gained = sim.thermal_energy() - e0;
    assert!(gained > 0.0);
    assert!((gained - sim.wall_heat).abs() < 1e-10 * gained, "{gained} vs {}", sim.wall_heat);
}

#[test]
fn a_too_large_fixed_step_stops_with_a_clear_status() {
    let (o, json) = run_case_with_summary(
        "plate-conduction.toml",
        &["resolution.spacing=0.02", "time.dt=40.0", "time.end=100000.0"],
        &[],
    );
    assert_eq!(o.code, 1, "{}", o.stdout);
    assert!(o.stdout.contains("non-finite") && o.stdout.contains("fixed"), "{}", o.stdout);
    assert_eq!(json["failure"]["status"], "non_finite");
    assert!(json["failure"]["step"].as_u64().unwrap() > 0);
}
