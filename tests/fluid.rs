//! Fluid runs end to end: every stability status, and determinism across thread counts.

use sph_end_to_end::{repo_root, run_case_with_summary};
use sph_integrate::Simulation;
use sph_setup::{Case, build_scene};

#[track_caller]
fn stops_with(case: &str, overrides: &[&str], status: &str, words: &str) {
    let (o, json) = run_case_with_summary(case, overrides, &[]);
    assert_eq!(o.code, 1, "a failed run exits 1: {}\n{}", o.stdout, o.stderr);
    assert_eq!(json["status"], status, "{json}");
    assert_eq!(json["failure"]["status"], status);
    let message = json["message"].as_str().unwrap();
    assert!(message.contains(words) && message.contains("step") && message.contains("limited by"), "{message}");
    assert!(json["failure"]["time"].as_f64().unwrap() > 0.0 && json["failure"]["position"].is_array());
    assert!(o.stdout.contains(words), "{}", o.stdout);
}

#[test]
fn a_particle_crossing_a_wall_stops_the_run() {
    stops_with(
        "poiseuille.toml",
        &["fluid.initial_velocity=[0.0, -5.0]", "fluid.gravity=[0.0, 0.0]", "time.end=0.01"],
        "left_domain",
        "crossed the y_min wall",
    );
}

#[test]
fn collapsing_particles_stop_the_run() {
    stops_with(
        "periodic-shear.toml",
        &[
            "fluid.equation_of_state.sound_speed=1e-4",
            "material.0.viscosity=0.0",
            "material.0.thermal_conductivity=0.0",
            "fluid.initial_velocity=[0.0, 0.0]",
            "region.0.velocity=[0.0, 0.5]",
        ],
        "collapsed",
        "collapsed",
    );
}

#[test]
fn a_blown_up_temperature_stops_the_run() {
    stops_with(
        "periodic-shear.toml",
        &[
            "material.0.viscosity=0.0",
            "fluid.equation_of_state.sound_speed=1e-6",
            "fluid.initial_velocity=[0.0, 0.0]",
            "region.0.velocity=[0.0, 0.0]",
            "time.dt=1000.0",
            "time.end=1e9",
        ],
        "non_finite",
        "temperature",
    );
}

/// The bits of a run's positions, velocities, pressures and temperatures, and its step count.
type RunBits = (Vec<u64>, Vec<u64>, Vec<u64>, u64, Vec<u64>);

/// A short run of `case` (with `overrides`) on `threads` threads.
fn run_bits<const D: usize>(case: &str, overrides: &[&str], threads: usize) -> RunBits {
    let path = repo_root().join(format!("cases/{case}/{case}.toml"));
    let case_file = Case::load(&path, &overrides.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut sim = Simulation::new(build_scene::<D>(&case_file, case).unwrap());
        sim.run(&mut []).unwrap();
        assert!(sim.status.is_completed(), "{}", sim.status.describe());
        let bits = |v: &mut dyn Iterator<Item = f64>| v.map(f64::to_bits).collect::<Vec<_>>();
        let p = sim.particles();
        let positions = bits(&mut p.position.iter().flat_map(|x| x.iter().copied().collect::<Vec<_>>()));
        let velocity = bits(&mut p.velocity.iter().flat_map(|v| v.iter().copied().collect::<Vec<_>>()));
        let pressure = bits(&mut sim.fluid().expect("a fluid case").pressure.iter().copied());
        let temperature = bits(&mut sim.temperature().iter().copied());
        (positions, velocity, pressure, sim.step_count, temperature)
    })
}

#[test]
fn fluid_runs_are_bitwise_identical_on_one_and_two_threads() {
    let overrides = ["time.end=0.01", "resolution.spacing=0.005"];
    let (a, b) = (run_bits::<2>("heated-box", &overrides, 1), run_bits::<2>("heated-box", &overrides, 2));
    assert!(a.3 > 10);
    assert_eq!(a, b);
    // The renormalised pressure gradient (a moment matrix inverted per particle once its
    // pairs are summed) with particle shifting: as deterministic, and a run of its own.
    let renormalised =
        [&overrides[..], &["fluid.pressure_gradient=\"renormalised\"", "fluid.particle_shifting=2"]].concat();
    let (c, d) = (run_bits::<2>("heated-box", &renormalised, 1), run_bits::<2>("heated-box", &renormalised, 2));
    assert_eq!(c, d);
    assert_ne!(c.0, a.0, "the renormalised gradient moved no particle differently");
    // The dam break: a free surface and particle shifting (a max speed and a gradient
    // per particle).
    let overrides = ["time.end=0.05", "resolution.spacing=0.003571875"];
    let (a, b) = (run_bits::<2>("dam-break", &overrides, 1), run_bits::<2>("dam-break", &overrides, 2));
    assert!(a.3 > 100);
    assert_eq!(a, b);
}

/// The 3D fluid paths (six walls with their edges and corners, gravity along −z) are
/// as deterministic as the 2D ones.
#[test]
fn a_3d_fluid_run_is_bitwise_identical_on_one_and_two_threads() {
    let (case, overrides) = ("hydrostatic-tank-3d", ["time.end=0.02", "resolution.spacing=0.01"]);
    let (a, b) = (run_bits::<3>(case, &overrides, 1), run_bits::<3>(case, &overrides, 2));
    assert!(a.3 > 50 && a.1.iter().any(|&v| f64::from_bits(v) != 0.0), "the column moves under its weight");
    assert_eq!(a, b);
}

#[test]
fn still_water_with_no_forces_stays_still() {
    // A lattice at ρ0 without gravity has zero pressure everywhere: nothing may move.
    let path = repo_root().join("cases/periodic-shear/periodic-shear.toml");
    let overrides: Vec<String> = ["fluid.initial_velocity=[0.0, 0.0]", "region.0.velocity=[0.0, 0.0]", "time.end=0.05"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let case = Case::load(&path, &overrides).unwrap();
    let mut sim = Simulation::new(build_scene::<2>(&case, "still").unwrap());
    sim.run(&mut []).unwrap();
    assert!(sim.max_speed() < 1e-12, "{}", sim.max_speed());
}

/// A cavity heated from above (T = y, hot lid, cold floor) is stably stratified: with
/// the Boussinesq body force the conduction profile at rest is an exact steady state
/// (the reduced pressure balances −g β (T − T0) exactly), so the fluid must stay still
/// while the same box heated from the side convects at u L/α ≈ 3.6 (de Vahl Davis,
/// Ra = 1e3). Parameters as in `cargo xtask cavity` at Ra = 1e3 on 20 × 20 particles.
#[test]
fn a_stably_stratified_boussinesq_cavity_stays_still() {
    let overrides = [
        &["fluid.equation_of_state={kind=\"linear\", sound_speed=266.5, background_pressure=710.0}"][..],
        &["fluid.buoyancy.reduced_pressure=true"],
        &HEATED_FROM_ABOVE,
    ]
    .concat();
    // The lattice starts at ρ0 and compresses by g β ΔT L/c0² ≈ 1 % to hold the buoyancy
    // stratification: the acoustic adjustment stirs it at 1.5 % of the convective speed
    // (0.054 m/s at 20², h = 3 dx).
    assert_still_and_conducting(&small_cavity(&overrides));
}

/// Adiabatic sides, the bottom at 0 °C and the top at 1 °C, starting from the
/// conduction profile T = y: a stable stratification.
const HEATED_FROM_ABOVE: [&str; 6] = [
    "walls.x_min={thermal=\"adiabatic\"}",
    "walls.x_max={thermal=\"adiabatic\"}",
    "walls.y_min={thermal=\"fixed_temperature\", temperature=0.0}",
    "walls.y_max={thermal=\"fixed_temperature\", temperature=1.0}",
    "initial.temperature=0.0",
    "initial.temperature_gradient=[0.0, 1.0]",
];

/// The EOS-driven model with the c0 and p_b of `cargo xtask cavity` at this g.
const EOS_DRIVEN: [&str; 3] = [
    "fluid.equation_of_state={kind=\"linear\", sound_speed=533.0, background_pressure=7810.0}",
    "fluid.buoyancy.model=\"equation_of_state\"",
    "fluid.buoyancy.reduced_pressure=false",
];

/// Still: the largest speed below 2 % of the 3.6 that the side-heated box reaches; and
/// conducting only: the top wall's Nu within 1 % of 1.
#[track_caller]
fn assert_still_and_conducting(sim: &Simulation<2>) {
    let speed = sim.max_speed();
    assert!(speed < 0.02 * 3.6, "largest speed {speed} m/s against ≈ 3.6 when heated from the side");
    let nusselt = sim.diagnostics.last().unwrap().nusselt["y_max"];
    assert!((nusselt - 1.0).abs() < 0.01, "conduction only: Nu = {nusselt}");
}

/// Under the EOS-driven model at uniform temperature the hydrostatic start (equal
/// masses on a lattice compressed to the column's exact profile for the linear EOS) is
/// a steady state too: gravity on the true mass, held by a 5 % density gradient, moves
/// nothing (below 0.02 m/s, a tighter bound than the stratified runs').
#[test]
fn an_isothermal_eos_driven_column_stays_still() {
    let uniform = [
        "walls.x_min={thermal=\"adiabatic\"}",
        "walls.x_max={thermal=\"adiabatic\"}",
        "initial.temperature=0.5",
        "initial.temperature_gradient=[0.0, 0.0]",
    ];
    let sim = small_cavity(&[&EOS_DRIVEN[..], &uniform].concat());
    let speed = sim.max_speed();
    assert!(speed < 0.02, "largest speed {speed} m/s against ≈ 3.6 when heated from the side");
    let deviation = sim.diagnostics.last().unwrap();
    assert!(deviation.density_deviation_max.unwrap() > 0.02, "the column is compressed by g L/c0² = 5 %");
}

/// The EOS-driven cavity heated from above: the hydrostatic start compresses the
/// lattice along g by the column's weight and, on the same axis, by the thermal
/// expansion (hot fluid on top, 5 % lighter), and that stable state must stay still.
/// With the ghosts' density read at the Shepard mean of the fluid's temperatures
/// instead of the wall's T_w it stirred at 0.59 m/s (cases/README.md).
#[test]
fn a_stably_stratified_eos_driven_cavity_stays_still() {
    assert_still_and_conducting(&small_cavity(&[&EOS_DRIVEN[..], &HEATED_FROM_ABOVE].concat()));
}

/// The cavity case at Ra = 1e3 (g = 14200 m/s², β ΔT = 0.05) on 20 × 20 particles, run
/// 0.02 diffusion times.
fn small_cavity(extra: &[&str]) -> Simulation<2> {
    let path = repo_root().join("cases/vahl-davis-cavity/vahl-davis-cavity.toml");
    let mut overrides: Vec<String> = [
        "resolution.spacing=0.05",
        "fluid.gravity=[0.0, -14200.0]",
        "fluid.buoyancy.expansion_coefficient=0.05",
        "time.end=0.02",
    ]
    .map(String::from)
    .to_vec();
    overrides.extend(extra.iter().map(|s| s.to_string()));
    let case = Case::load(&path, &overrides).unwrap();
    let mut sim = Simulation::new(build_scene::<2>(&case, "small cavity").unwrap());
    sim.run(&mut []).unwrap();
    assert!(sim.status.is_completed(), "{}", sim.status.describe());
    sim
}

/// The Verlet skin changes how often the neighbour lists are rebuilt, never the result:
/// lists are in index order and pairs beyond the support are skipped, so a run is
/// bitwise the same with no skin (a fresh list every step) as with a wide one. Checked
/// on the two paths that use the lists differently: the dam break (free surface,
/// continuity density, fast motion, frequent rebuilds) and the de Vahl Davis cavity
/// (mirror-point fits, conduction through the lists, hydrostatic start).
#[test]
fn results_do_not_depend_on_the_neighbour_skin() {
    let runs: [(&str, &[&str]); 2] = [
        ("dam-break.toml", &["resolution.spacing=0.003571875", "time.end=0.08"]),
        ("vahl-davis-cavity.toml", &["resolution.spacing=0.05", "time.end=0.004"]),
    ];
    for (file, overrides) in runs {
        let run = |skin: f64| {
            let mut o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
            o.push(format!("resolution.neighbour_skin={skin}"));
            let case = Case::load(&sph_end_to_end::case_file(file), &o).unwrap();
            let mut sim = Simulation::new(build_scene::<2>(&case, file).unwrap());
            sim.run(&mut []).unwrap();
            assert!(sim.status.is_completed(), "{file}: {}", sim.status.describe());
            (sim.checkpoint(), sim.step_count)
        };
        let fresh = run(0.0);
        assert!(fresh.1 > 50, "{file}: {} steps", fresh.1);
        for skin in [0.1, 0.4] {
            assert!(run(skin) == fresh, "{file}: skin {skin} changed the result");
        }
    }
}

/// A period only just over three kernel supports (what the case check demands) leaves
/// no room for the skin in the cell stencil: the skin shrinks there instead of the run
/// failing, and the result is still that of fresh lists.
#[test]
fn a_short_period_shrinks_the_skin() {
    let run = |skin: f64| {
        let overrides: Vec<String> = [
            "resolution.smoothing_length_ratio=2.2".to_string(), // 3 supports = 0.099 m of the 0.1 m period
            "time.end=0.02".into(),
            format!("resolution.neighbour_skin={skin}"),
        ]
        .to_vec();
        let case = Case::load(&repo_root().join("cases/periodic-shear/periodic-shear.toml"), &overrides).unwrap();
        let mut sim = Simulation::new(build_scene::<2>(&case, "short period").unwrap());
        sim.run(&mut []).unwrap();
        assert!(sim.status.is_completed(), "{}", sim.status.describe());
        (sim.checkpoint(), sim.step_count)
    };
    let fresh = run(0.0);
    assert!(fresh.1 > 5);
    assert!(run(0.3) == fresh);
}

/// Density diffusion (`fluid.density_diffusion`, Molteni & Colagrossi 2009) damps the
/// acoustic noise of the continuity density: in the sheared periodic box its spread
/// falls to under a tenth of the plain run's within 2 s, while total momentum, which the
/// term does not touch, stays conserved to rounding.
#[test]
fn density_diffusion_damps_the_continuity_density_noise() {
    let run = |extra: &[&str]| {
        let mut overrides = vec!["fluid.density=\"continuity\"".to_string(), "time.end=2.0".to_string()];
        overrides.extend(extra.iter().map(|s| s.to_string()));
        let case = Case::load(&sph_end_to_end::case_file("periodic-shear"), &overrides).unwrap();
        let mut sim = Simulation::new(build_scene::<2>(&case, "periodic-shear").unwrap());
        let momentum = sim.momentum();
        sim.run(&mut []).unwrap();
        assert!(sim.status.is_completed(), "{}", sim.status.describe());
        let last = sim.diagnostics.last().unwrap();
        let drift = (sim.momentum() - momentum).norm() / momentum.norm();
        (last.density_deviation_max.unwrap() - last.density_deviation_min.unwrap(), drift)
    };
    let (plain, _) = run(&[]);
    let (diffused, drift) = run(&["fluid.density_diffusion=0.1"]);
    assert!(diffused < 0.1 * plain, "density spread {diffused:.3e} with δ = 0.1 against {plain:.3e} without");
    assert!(drift < 1e-10, "momentum drift {drift:.2e}");
}

/// The original density diffusion moves a still column: it diffuses the hydrostatic
/// density gradient through the free surface. The renormalised form (Antuono et al.
/// 2010) subtracts that gradient, and the column stays as still as with no diffusion
/// (measured: 1.93e-4 m/s renormalised, 1.95e-4 without, 2.42e-3 original).
#[test]
fn renormalised_density_diffusion_leaves_a_still_column_still() {
    let speed = |extra: &[&str]| {
        let overrides: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
        let case = Case::load(&sph_end_to_end::case_file("hydrostatic-tank"), &overrides).unwrap();
        let mut sim = Simulation::new(build_scene::<2>(&case, "hydrostatic-tank").unwrap());
        sim.run(&mut []).unwrap();
        assert!(sim.status.is_completed(), "{}", sim.status.describe());
        sim.max_speed()
    };
    let plain = speed(&[]);
    let original = speed(&["fluid.density_diffusion=0.1"]);
    let renormalised = speed(&["fluid.density_diffusion=0.1", "fluid.density_diffusion_form=\"renormalised\""]);
    assert!(original > 5.0 * plain, "original {original:.2e} m/s against {plain:.2e} without");
    assert!(renormalised < 1.1 * plain, "renormalised {renormalised:.2e} m/s against {plain:.2e} without");
}
