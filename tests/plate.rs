//! The paper's plate end to end: summary JSON, accuracy, determinism, energy.

use sph_end_to_end::{repo_root, run_case_with_summary};
use sph_integrate::Simulation;
use sph_setup::{Case, build_scene};

fn plate(overrides: &[&str]) -> Simulation<2> {
    let path = repo_root().join("cases/plate-conduction/plate-conduction.toml");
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
            sim.run(&mut []).unwrap();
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
    a.run(&mut []).unwrap();
    b.run(&mut []).unwrap();
    let n = a.scene().material_count;
    for i in 0..n {
        let (x, y) = (a.temperature()[i], b.temperature()[i]);
        assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "particle {i}: {x} vs {y}");
    }
}

#[test]
fn heat_gained_equals_heat_through_the_walls() {
    let mut sim = plate(&["resolution.spacing=0.01"]);
    let e0 = sim.thermal_energy();
    sim.run(&mut []).unwrap();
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
    // The maximum principle catches it long before the temperatures overflow.
    assert_eq!(o.code, 1, "{}", o.stdout);
    assert!(o.stdout.contains("left the range") && o.stdout.contains("fixed"), "{}", o.stdout);
    assert_eq!(json["failure"]["status"], "out_of_range");
    assert!(json["failure"]["step"].as_u64().unwrap() > 0);
    let t = json["failure"]["temperature"].as_f64().unwrap();
    assert!(t.is_finite() && !(-10.0..=1010.0).contains(&t), "{t}");
}

/// With no fixed step, forcing the controller's step past its limit
/// (`time.step_factor`) is caught the same way; within the limit the run completes.
#[test]
fn a_forced_step_beyond_the_stability_limit_stops_the_run() {
    let (o, json) =
        run_case_with_summary("plate-conduction.toml", &["resolution.spacing=0.02", "time.step_factor=4"], &[]);
    assert_eq!(o.code, 1, "{}", o.stdout);
    assert_eq!(json["failure"]["status"], "out_of_range");
    let (o, json) =
        run_case_with_summary("plate-conduction.toml", &["resolution.spacing=0.02", "time.step_factor=1.5"], &[]);
    assert_eq!(o.code, 0, "{}", o.stdout);
    assert_eq!(json["status"], "completed");
}

/// Steady conduction between a hot wall (80 °C) and a cold one (40 °C), run to ten
/// e-folding times L²/(π² α) of the slowest mode on a coarse lattice: (hot, cold)
/// Nusselt numbers of the last record, and the number of records.
fn steady_two_wall_nusselt(spacing: f64, periodic_y: bool, adiabatic_ghosts: &str) -> (f64, f64, usize) {
    let spacing = format!("resolution.spacing={spacing}");
    let hot_and_cold = "x_min = { thermal = \"fixed_temperature\", temperature = 80.0 }, \
                        x_max = { thermal = \"fixed_temperature\", temperature = 40.0 }";
    let walls = if periodic_y {
        format!("walls={{ {hot_and_cold}, periodic = [\"y\"] }}")
    } else {
        format!(
            "walls={{ {hot_and_cold}, y_min = {{ thermal = \"adiabatic\" }}, y_max = {{ thermal = \"adiabatic\" }}, \
             adiabatic_ghosts = \"{adiabatic_ghosts}\" }}"
        )
    };
    let overrides = [
        spacing.as_str(),
        "reference.solution=\"none\"",
        "probe=[]",
        "initial.temperature=60.0",
        walls.as_str(),
        "time.end=25330.0",
    ];
    let (o, json) = run_case_with_summary("plate-conduction.toml", &overrides, &[]);
    assert_eq!(o.code, 0, "{}\n{}", o.stdout, o.stderr);
    let records = json["diagnostics"].as_array().unwrap();
    // At t = 0 the profile is a step: the walls' flux is far above the steady one.
    assert!(records[0]["nusselt"]["x_min"].as_f64().unwrap() > 5.0);
    let last = records.last().unwrap();
    (last["nusselt"]["x_min"].as_f64().unwrap(), last["nusselt"]["x_max"].as_f64().unwrap(), records.len())
}

/// Steady conduction across a slab has the linear profile and Nu = 1 exactly; the
/// discrete flux carries the kernel's lattice factor (0.99985 for the quintic spline
/// at h = 1.5 dx). Periodic along the walls, so nothing else truncates the kernel.
#[test]
fn steady_conduction_between_two_walls_has_unit_nusselt_number() {
    let (hot, cold, records) = steady_two_wall_nusselt(0.02, true, "zero_conductivity");
    assert!(records >= 100, "a record per hundredth of the run: {records}");
    assert!((hot - 1.0).abs() < 1e-3, "hot-wall Nu = {hot}");
    assert!((cold + 1.0).abs() < 1e-3, "cold-wall Nu = {cold}");
}

/// With κ = 0 (adiabatic) walls above and below, the particles within a kernel of
/// them lose the wall half of their support, and with it part of the flux along the
/// wall: a boundary error that shrinks in proportion to dx (measured: Nu = 0.963 with
/// 20 rows, recorded here as at most 0.6 of that deficit with 40).
#[test]
fn adiabatic_walls_cost_a_first_order_nusselt_deficit() {
    let (coarse, _, _) = steady_two_wall_nusselt(0.02, false, "zero_conductivity");
    let (fine, cold, _) = steady_two_wall_nusselt(0.01, false, "zero_conductivity");
    assert!(coarse < 1.0 && fine < 1.0 && fine > coarse, "Nu {coarse} then {fine}");
    assert!(1.0 - fine < 0.6 * (1.0 - coarse), "deficit {} then {}", 1.0 - coarse, 1.0 - fine);
    assert!((fine + cold).abs() < 1e-6, "steady: what enters leaves ({fine} vs {cold})");
}

/// Mirrored adiabatic ghosts (T_g = T_image, κ kept: `walls.adiabatic_ghosts =
/// "mirrored"`) give the particles beside the wall their full support, and the
/// deficit of the κ = 0 walls above goes: Nu = 1 as between periodic walls.
#[test]
fn mirrored_adiabatic_walls_have_no_nusselt_deficit() {
    let (hot, cold, _) = steady_two_wall_nusselt(0.02, false, "mirrored");
    assert!((hot - 1.0).abs() < 1e-3, "hot-wall Nu = {hot}");
    assert!((cold + 1.0).abs() < 1e-3, "cold-wall Nu = {cold}");
}
