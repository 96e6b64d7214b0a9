//! Case-file errors name the file, the key and the reason; scenes have the
//! particle layout the exact solutions assume.

use sph_core::ParticleKind;
use sph_physics::walls::GhostThermal;
use sph_setup::{Case, CaseError, Setup, build_scene};

const PLATE: &str = include_str!("../../../cases/plate-conduction/plate-conduction.toml");
const BAR: &str = include_str!("../../../cases/two-material-bar/two-material-bar.toml");

fn case_with(text: &str, file: &str, overrides: &[&str]) -> Result<Case, CaseError> {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Case::from_toml(text, file, &overrides)
}

fn plate_with(overrides: &[&str]) -> Result<Case, CaseError> {
    case_with(PLATE, "plate.toml", overrides)
}

#[track_caller]
fn refused(overrides: &[&str], key: &str, reason: &str) {
    let e = plate_with(overrides).expect_err("the case should be refused");
    assert_eq!(e.file, "plate.toml");
    assert_eq!(e.key, key, "{e}");
    assert!(e.reason.contains(reason), "reason `{}` lacks `{reason}`", e.reason);
    // The message people read carries all three.
    let text = e.to_string();
    assert!(text.contains("plate.toml") && text.contains(key), "{text}");
}

#[test]
fn shipped_plate_is_valid() {
    let case = plate_with(&[]).unwrap();
    assert_eq!(case.cells_per_axis(), vec![120, 80]);
    // Cubic spline at h = 1.5 dx: support 3 dx, so three layers.
    assert_eq!(case.wall_layers(), 3);
}

#[test]
fn impossible_values_are_refused_with_their_key() {
    refused(&["resolution.spacing=0"], "resolution.spacing", "positive");
    refused(&["resolution.spacing=-0.005"], "resolution.spacing", "positive");
    refused(&["resolution.spacing=nan"], "resolution.spacing", "positive");
    refused(&["resolution.spacing=0.003"], "resolution.spacing", "whole number");
    refused(&["resolution.spacing=1.0"], "resolution.spacing", "smaller than the spacing");
    refused(&["resolution.spacing=1e-7"], "resolution.spacing", "max_particles");
    refused(&["material.0.density=0"], "material[0].density", "positive");
    refused(&["material.0.heat_capacity=-460"], "material[0].heat_capacity", "positive");
    refused(&["material.0.thermal_conductivity=-1"], "material[0].thermal_conductivity", "zero or positive");
    refused(&["probe.0.position=[0.7, 0.3]"], "probe[0].position", "outside the domain");
    refused(&["probe.0.position=[0.4]"], "probe[0].position", "2 coordinates");
    refused(&["time.end=0"], "time.end", "positive");
    refused(&["time.end=-5"], "time.end", "positive");
    refused(&["time.dt=inf"], "time.dt", "positive");
    refused(&["domain.max=[0.6, 0.0]"], "domain.max", "exceed");
    refused(&["initial.temperature=-300"], "initial.temperature", "−273.15");
    refused(&["initial.material=\"copper\""], "initial.material", "copper");
    refused(&["case.dimension=4"], "case.dimension", "2 or 3");
    refused(&["walls.layers=2"], "walls.layers", "thinner than the kernel support");
    refused(&["walls.x_min.thermal=\"adiabatic\""], "walls.x_min.temperature", "no temperature");
    refused(&["resolution.smoothing_length_ratio=9"], "resolution.smoothing_length_ratio", "[0.5, 4]");
    refused(&["conduction.regularisation=-1"], "conduction.regularisation", "[0, 1]");
    refused(&["conduction.operator=\"on_disk\""], "conduction.operator", "unknown variant");
    assert!(plate_with(&["conduction.operator=\"computed\""]).is_ok());
}

#[test]
fn unknown_and_missing_keys_are_refused() {
    refused(&["resolution.spcing=0.1"], "resolution.spcing", "unknown field `spcing`");
    refused(&["walls.z_min={thermal=\"adiabatic\"}"], "walls.z_min", "no such face");
    refused(&["resolution.kernel=\"gaussian\""], "resolution.kernel", "unknown variant");
    let no_end = PLATE.replace("end = 190.0", "");
    let e = Case::from_toml(&no_end, "plate.toml", &[]).unwrap_err();
    assert_eq!(e.key, "time");
    assert!(e.reason.contains("missing field `end`"), "{e}");
    let no_wall = PLATE.replace("y_max = { thermal = \"fixed_temperature\", temperature = 1000.0 }", "");
    let e = Case::from_toml(&no_wall, "plate.toml", &[]).unwrap_err();
    assert_eq!(e.key, "walls.y_max");
}

#[test]
fn syntax_errors_give_line_and_column() {
    let broken = PLATE.replace("spacing = 0.005", "spacing = = 0.005");
    let e = Case::from_toml(&broken, "plate.toml", &[]).unwrap_err();
    assert!(e.reason.contains("invalid TOML") && e.reason.contains("line 15"), "{e}");
}

#[test]
fn malformed_overrides_are_refused() {
    for (bad, key) in [("resolution", ""), ("=3", ""), ("probe.7.name=x", "probe.7"), ("case.name.x=1", "case.name.x")]
    {
        let e = plate_with(&[bad]).unwrap_err();
        assert_eq!(e.key, key, "{bad}: {e}");
        assert!(e.reason.contains("--set"), "{e}");
    }
}

#[test]
fn references_are_refused_where_their_assumptions_fail() {
    refused(&["walls.x_min.temperature=500"], "reference.solution", "same temperature");
    let e = Case::from_toml(BAR, "bar.toml", &["region.0.min=[0.051, 0.0]".into()]).unwrap_err();
    assert_eq!(e.key, "region[0].min");
}

#[test]
fn plate_lattice_puts_the_edge_half_a_spacing_outside() {
    let case = plate_with(&[]).unwrap();
    let Setup { scene, particles: scene_particles } = build_scene::<2>(&case, "plate.toml").unwrap();
    let p = &scene_particles;
    assert_eq!(scene.material_count, 9600);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..scene.material_count {
        lo = lo.min(p.position[i].x);
        hi = hi.max(p.position[i].x);
        assert_eq!(p.kind[i], ParticleKind::Material);
    }
    assert!((lo - 0.0025).abs() < 1e-12 && (hi - 0.5975).abs() < 1e-12);
    // Every ghost mirrors a material particle across the faces it lies beyond.
    for (g, &image) in scene.walls.image.iter().enumerate() {
        let ghost = p.position[scene.material_count + g];
        let mirror = p.position[image.expect("the plate is filled")];
        assert_eq!(mirror, scene.walls.mirror[g]);
        for a in 0..2 {
            let (min, max) = (scene.domain_min[a], scene.domain_max[a]);
            let expected = if ghost[a] < min {
                2.0 * min - ghost[a]
            } else if ghost[a] > max {
                2.0 * max - ghost[a]
            } else {
                ghost[a]
            };
            assert!((mirror[a] - expected).abs() < 1e-12);
        }
        assert_eq!(scene.walls.thermal[g], GhostThermal::Fixed { wall_temperature: 1000.0 });
        assert_eq!(p.temperature[scene.material_count + g], 2000.0);
    }
    assert_eq!(scene.ghost_count(), (120 + 6) * (80 + 6) - 9600);
}

#[test]
fn regions_set_material_and_adiabatic_ghosts_do_not_conduct() {
    let case = Case::from_toml(BAR, "bar.toml", &[]).unwrap();
    let Setup { scene, particles: scene_particles } = build_scene::<2>(&case, "bar.toml").unwrap();
    let p = &scene_particles;
    for i in 0..scene.material_count {
        let expected = if p.position[i].x > 0.05 { 1.0 } else { 100.0 };
        assert_eq!(p.thermal_conductivity[i], expected);
    }
    for g in 0..scene.ghost_count() {
        let x = p.position[scene.material_count + g];
        let side_only = x.x > 0.0 && x.x < 0.1;
        if side_only {
            assert_eq!(scene.walls.thermal[g], GhostThermal::Adiabatic);
            assert_eq!(p.thermal_conductivity[scene.material_count + g], 0.0);
        }
    }
}

const CAVITY: &str = include_str!("../../../cases/vahl-davis-cavity/vahl-davis-cavity.toml");

fn cavity_with(overrides: &[&str]) -> Result<Case, CaseError> {
    case_with(CAVITY, "cavity.toml", overrides)
}

#[track_caller]
fn cavity_refused(overrides: &[&str], key: &str, reason: &str) {
    let e = cavity_with(overrides).expect_err("the case should be refused");
    assert_eq!(e.key, key, "{e}");
    assert!(e.reason.contains(reason), "reason `{}` lacks `{reason}`", e.reason);
}

/// The buoyancy, hydrostatic-start, steady-state and initial-gradient keys of the
/// cavity case, and what each refuses.
#[test]
fn cavity_keys_are_checked() {
    let Setup { scene, particles: scene_particles } =
        build_scene::<2>(&cavity_with(&[]).unwrap(), "cavity.toml").unwrap();
    // T = 1 − x on the lattice: the conduction profile the runs start from.
    for i in 0..scene.material_count {
        let x = scene_particles.position[i].x;
        assert!((scene_particles.temperature[i] - (1.0 - x)).abs() < 1e-12);
    }
    // A fluid computes its coefficients anyway: the key of a static scene is refused.
    cavity_refused(&["conduction.operator=\"computed\""], "conduction.operator", "static scene");
    let steady = scene.time.steady.unwrap();
    assert_eq!((steady.tolerance, steady.window, steady.kinetic_energy_tolerance), (0.001, 0.05, Some(0.01)));
    let fluid = scene.fluid().unwrap();
    assert!(fluid.body_force.boussinesq.is_some());
    // Mirrored adiabatic ghosts conduct and copy their image.
    let g = (0..scene.ghost_count()).find(|&g| scene.walls.thermal[g] == GhostThermal::Mirrored).unwrap();
    assert!(scene_particles.thermal_conductivity[scene.material_count + g] > 0.0);

    let steady = cavity_with(&["time.steady_tolerance=0.002", "time.steady_window=0.1"]).unwrap();
    let test = build_scene::<2>(&steady, "cavity.toml").unwrap().scene.time.steady.unwrap();
    assert_eq!((test.tolerance, test.window), (0.002, 0.1));
    cavity_refused(&["time.steady_kinetic_energy_tolerance=0.0"], "time.steady_kinetic_energy_tolerance", "(0, 1)");
    // The plate sets no steady_tolerance for the kinetic-energy test to add to.
    refused(&["time.steady_kinetic_energy_tolerance=0.01"], "time.steady_kinetic_energy_tolerance", "not set");
    cavity_refused(&["time.steady_tolerance=2.0"], "time.steady_tolerance", "(0, 1)");
    cavity_refused(&["time.steady_tolerance=0.001", "time.steady_window=0.001"], "time.steady_window", "two output");
    cavity_refused(
        &["fluid.buoyancy.expansion_coefficient=-1.0"],
        "fluid.buoyancy.expansion_coefficient",
        "zero or positive",
    );
    // β ΔT ≥ 1 would make the hot fluid's density vanish.
    cavity_refused(&["fluid.buoyancy.expansion_coefficient=2.5"], "initial.temperature", "not positive");
    cavity_refused(
        &["fluid.buoyancy.model=\"equation_of_state\"", "fluid.buoyancy.reduced_pressure=true"],
        "fluid.buoyancy.reduced_pressure",
        "only the Boussinesq",
    );
    cavity_refused(
        &[
            "fluid.equation_of_state={kind=\"temperature\", coefficient=0.01}",
            "walls.x_max.temperature=0.5",
            "initial.temperature_gradient=[0.0, 0.0]",
        ],
        "fluid.buoyancy",
        "already makes hot fluid lighter",
    );
    cavity_refused(&["initial.temperature_gradient=[-1.0]"], "initial.temperature_gradient", "2 coordinates");
    cavity_refused(&["initial.temperature_gradient=[-400.0, 0.0]"], "initial.temperature_gradient", "−273.15");
    cavity_refused(&["walls.adiabatic_ghosts=\"cold\""], "walls.adiabatic_ghosts", "");
}

/// The hydrostatic start of the EOS-driven cavity: the lattice compressed to
/// ρ ∝ (1 − β (T − T0)) exp(g y/c0²), each row and column mapped on its own, with the
/// temperature taken at the compressed positions; the Boussinesq reduced pressure
/// leaves the lattice alone. Its refusals.
#[test]
fn hydrostatic_start_compresses_the_lattice() {
    let eos = ["fluid.buoyancy.model=\"equation_of_state\"", "fluid.buoyancy.reduced_pressure=false"];
    let Setup { scene, particles: scene_particles } =
        build_scene::<2>(&cavity_with(&eos).unwrap(), "cavity.toml").unwrap();
    let Setup { scene: boussinesq, particles: boussinesq_particles } =
        build_scene::<2>(&cavity_with(&[]).unwrap(), "cavity.toml").unwrap();
    assert_eq!(scene.material_count, boussinesq.material_count);
    let (dx, n) = (0.025, 40);
    let p = &scene_particles.position;
    for (i, (x, t)) in p.iter().zip(&scene_particles.temperature).take(scene.material_count).enumerate() {
        assert!((t - (1.0 - x.x)).abs() < 1e-12);
        let lattice = boussinesq_particles.position[i];
        assert!((lattice.x - dx * ((i % n) as f64 + 0.5)).abs() < 1e-12, "the Boussinesq lattice is untouched");
    }
    // The ghosts continue the map into the walls: their mirror points are their
    // reflections, inside the box, and below the bottom their lattice is denser than
    // the even one, above the top sparser.
    assert!(boussinesq.walls.lattice_density.iter().all(|&c| c == 1.0));
    for (g, &c) in scene.walls.lattice_density.iter().enumerate() {
        let (ghost, mirror) = (p[scene.material_count + g], scene.walls.mirror[g]);
        assert!((0.0..=1.0).contains(&mirror.x) && (0.0..=1.0).contains(&mirror.y), "{mirror:?}");
        if ghost.x > 0.0 && ghost.x < 1.0 {
            assert_eq!(mirror.x, ghost.x);
            assert!((mirror.y + ghost.y - if ghost.y < 0.0 { 0.0 } else { 2.0 }).abs() < 1e-12);
            assert!(if ghost.y < 0.0 { c > 1.0 } else { c < 1.0 }, "lattice density {c} at {ghost:?}");
        }
    }
    // Spacings ∝ 1/ρ: the hot column (ρ_ref ≈ 0.95 ρ0) against the cold (≈ 1.05 ρ0), and
    // the top row against the bottom (the case's g L/c0² = 71000/842.6² = 0.1).
    let gap = |a: usize, b: usize, axis: usize| p[b][axis] - p[a][axis];
    let (hot, cold) = (gap(0, 1, 0), gap(n - 2, n - 1, 0));
    let expected = (1.0 + 0.1 * 0.5 - 0.1 * dx) / (1.0 - 0.1 * 0.5 + 0.1 * dx);
    assert!((hot / cold / expected - 1.0).abs() < 2e-3, "hot/cold spacing {} against {expected}", hot / cold);
    let (bottom, top) = (gap(0, n, 1), gap(n * (n - 2), n * (n - 1), 1));
    let column = (71000.0 / (842.6_f64 * 842.6) * (1.0 - 2.0 * dx)).exp();
    assert!((top / bottom / column - 1.0).abs() < 2e-3, "top/bottom spacing {} against {column}", top / bottom);
    // The compressed lattice still fills the box: half a local spacing from each wall.
    assert!((p[0].x - 0.5 * hot).abs() < 0.05 * hot && (p[0].y - 0.5 * bottom).abs() < 0.05 * bottom);

    cavity_refused(
        &[&eos[..], &["initial.temperature_gradient=[-1.0, -0.5]"]].concat(),
        "fluid.hydrostatic_start",
        "one axis only",
    );
    cavity_refused(
        &[&eos[..], &["initial.temperature_gradient=[0.0, 1.0]", "fluid.gravity=[-10.0, -71000.0]"]].concat(),
        "fluid.hydrostatic_start",
        "gravity must lie",
    );
    // A periodic cavity in y (top and bottom walls removed) cannot be compressed along g.
    let periodic = CAVITY
        .replace("y_min = { thermal = \"adiabatic\" }", "periodic = [\"y\"]")
        .replace("y_max = { thermal = \"adiabatic\" }\n", "");
    let e = case_with(&periodic, "cavity.toml", &eos).expect_err("refused");
    assert_eq!(e.key, "fluid.hydrostatic_start", "{e}");
    assert!(e.reason.contains("along y, which is periodic"), "{e}");
}

/// A partly filled box: the still water tank with the hydrostatic start. The water
/// keeps its extent (surface at H = 0.1 m), its bottom rows closer than its top ones,
/// and every ghost, beside the water or beside the empty top of the box, stays
/// outside the box on the continued profile.
#[test]
fn hydrostatic_start_in_a_partly_filled_box() {
    let text = include_str!("../../../cases/hydrostatic-tank/hydrostatic-tank.toml");
    let case = case_with(text, "hydrostatic-tank.toml", &["fluid.hydrostatic_start=true"]).unwrap();
    let Setup { scene, particles: scene_particles } = build_scene::<2>(&case, "hydrostatic-tank.toml").unwrap();
    let p = &scene_particles.position;
    let fluid = &p[..scene.material_count];
    let (lowest, highest) = fluid.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(x.y), h.max(x.y)));
    let dx = case.resolution.spacing;
    // g H/c0² = 9.81 × 0.1/100 ≈ 1 %: half-spacings within 1 % of dx/2 at both ends.
    assert!((lowest - 0.5 * dx).abs() < 0.01 * dx && (0.1 - highest - 0.5 * dx).abs() < 0.01 * dx);
    assert!(lowest < 0.5 * dx && 0.1 - highest > 0.5 * dx, "denser at the bottom: {lowest}, {highest}");
    for x in &p[scene.material_count..] {
        assert!(x.x < 0.0 || x.x > 0.1 || x.y < 0.0 || x.y > 0.12, "ghost {x:?} inside the box");
    }
}

/// `fluid.density_diffusion` (Molteni & Colagrossi 2009): δ in [0, 1], only with the
/// continuity density (the equation it diffuses) and a sound speed of its own (linear
/// or Tait); resolved into the fluid model with each material's c0 and its form.
#[test]
fn density_diffusion_is_checked_and_resolved() {
    let dam = include_str!("../../../cases/dam-break/dam-break.toml");
    let dam_with = |overrides: &[&str]| case_with(dam, "dam-break.toml", overrides);
    let original = ["fluid.density_diffusion_form=\"original\""];
    let setup =
        build_scene::<2>(&dam_with(&["fluid.density_diffusion=0.2", original[0]]).unwrap(), "dam-break.toml").unwrap();
    let diffusion = setup.scene.fluid().unwrap().density_diffusion.clone().unwrap();
    assert_eq!((diffusion.coefficient, diffusion.sound_speed.as_slice()), (0.2, [15.0].as_slice()));
    assert_eq!(diffusion.smoothing_length, setup.scene.kernel.smoothing_length);
    assert!(!diffusion.renormalised);
    // The shipped dam break runs the renormalised form (Antuono et al. 2010).
    let shipped = build_scene::<2>(&dam_with(&[]).unwrap(), "dam-break.toml").unwrap();
    assert!(shipped.scene.fluid().unwrap().density_diffusion.as_ref().is_some_and(|d| d.renormalised));
    let off =
        build_scene::<2>(&dam_with(&["fluid.density_diffusion=0", original[0]]).unwrap(), "dam-break.toml").unwrap();
    assert!(off.scene.fluid().unwrap().density_diffusion.is_none());
    // A form with nothing to shape is refused, not ignored.
    let e = dam_with(&["fluid.density_diffusion=0"]).expect_err("refused");
    assert!(e.key == "fluid.density_diffusion_form" && e.reason.contains("off"), "{e}");
    let refused = |overrides: &[&str], reason: &str| {
        let e = dam_with(overrides).expect_err("refused");
        assert_eq!(e.key, "fluid.density_diffusion", "{e}");
        assert!(e.reason.contains(reason), "reason `{}` lacks `{reason}`", e.reason);
    };
    refused(&["fluid.density_diffusion=1.5"], "[0, 1]");
    refused(&["fluid.density_diffusion=-0.1"], "[0, 1]");
    refused(&["fluid.density_diffusion=0.1", "fluid.density=\"summation\""], "continuity");
    let cavity = include_str!("../../../cases/peacock-cavity/peacock-cavity.toml");
    let e = case_with(cavity, "peacock-cavity.toml", &["fluid.density=\"continuity\"", "fluid.density_diffusion=0.1"])
        .expect_err("refused");
    assert!(e.key == "fluid.density_diffusion" && e.reason.contains("eq. 10"), "{e}");
}

/// `fluid.particle_shifting` (Lind et al. 2012): A in [0, 20], 0 off, resolved with the
/// kernel's h, W(dx) and the full lattice's ∇·r (D up to the lattice sum).
#[test]
fn particle_shifting_is_checked_and_resolved() {
    let dam = include_str!("../../../cases/dam-break/dam-break.toml");
    let dam_with = |overrides: &[&str]| case_with(dam, "dam-break.toml", overrides);
    let setup = build_scene::<2>(&dam_with(&["fluid.particle_shifting=3"]).unwrap(), "dam-break.toml").unwrap();
    let shifting = setup.scene.fluid().unwrap().shifting.unwrap();
    assert_eq!(shifting.coefficient, 3.0);
    assert_eq!(shifting.smoothing_length, setup.scene.kernel.smoothing_length);
    assert!((shifting.full_divergence - 2.0).abs() < 0.1, "∇·r of a full lattice {}", shifting.full_divergence);
    let off = build_scene::<2>(&dam_with(&["fluid.particle_shifting=0"]).unwrap(), "dam-break.toml").unwrap();
    assert!(off.scene.fluid().unwrap().shifting.is_none());
    for bad in ["-1", "25", "nan"] {
        let e = dam_with(&[&format!("fluid.particle_shifting={bad}")]).expect_err("refused");
        assert!(e.key == "fluid.particle_shifting" && e.reason.contains("[0, 20]"), "{bad}: {e}");
    }
}

/// `fluid.pressure_gradient`: symmetric by default, renormalised where asked, and the
/// renormalised gradient refused beside a free surface (which cuts the support it
/// inverts), naming the key.
#[test]
fn pressure_gradient_is_checked_and_resolved() {
    use sph_physics::pressure::PressureGradient;
    let cavity = include_str!("../../../cases/vahl-davis-cavity/vahl-davis-cavity.toml");
    let file = "vahl-davis-cavity.toml";
    let gradient = |overrides: &[&str]| {
        let case = case_with(cavity, file, overrides).unwrap();
        build_scene::<2>(&case, file).unwrap().scene.fluid().unwrap().pressure.gradient
    };
    assert_eq!(gradient(&[]), PressureGradient::Symmetric);
    assert_eq!(gradient(&["fluid.pressure_gradient=\"renormalised\""]), PressureGradient::Renormalised);
    let dam = include_str!("../../../cases/dam-break/dam-break.toml");
    let e = case_with(dam, "dam-break.toml", &["fluid.pressure_gradient=\"renormalised\""]).expect_err("refused");
    assert!(e.key == "fluid.pressure_gradient" && e.reason.contains("free surface"), "{e}");
    let e = case_with(cavity, file, &["fluid.pressure_gradient=\"corrected\""]).expect_err("refused");
    assert!(e.to_string().contains("pressure_gradient"), "{e}");
}

#[test]
fn runs_that_would_never_end_or_mean_nothing_are_refused() {
    // A step that would never reach the end time: the estimate is in the message.
    refused(&["time.dt=1e-300"], "time.dt", "1.900e302 steps, above time.max_steps = 100000000");
    refused(&["time.dt=1e-5", "time.max_steps=1000"], "time.dt", "above time.max_steps = 1000");
    refused(&["time.max_steps=0"], "time.max_steps", "at least 1");
    plate_with(&["time.dt=0.019", "time.max_steps=10000"]).expect("10,000 steps fit 10,000");
    // Records (and the frames written at them) so dense that the schedule's own sum
    // would stall (5e-324 s added to 1 s is 1 s) or memory would not hold them.
    refused(&["time.output_interval=5e-324"], "time.output_interval", "records, above the 1000000");
    refused(&["time.frame_interval=1e-6"], "time.frame_interval", "1.900e8 records");
    refused(&["time.end=5e-324"], "time.end", "too short to divide into records");
    plate_with(&["time.output_interval=0.0002"]).expect("950,000 records fit");
    // Scales f64 cannot compute with: the kernel's h^(D+2) under- or overflows.
    refused(
        &["domain.max=[3e-181, 2e-181]", "resolution.spacing=1e-182", "probe.0.position=[1e-181, 1e-181]"],
        "resolution.spacing",
        "underflows",
    );
    refused(
        &["domain.max=[3e300, 2e300]", "resolution.spacing=1e299", "probe.0.position=[1e300, 1e300]"],
        "resolution.spacing",
        "overflows",
    );
    // Coordinates whose squares overflow, whatever the spacing.
    refused(&["domain.min=[-1e160, 0.0]", "domain.max=[1e160, 0.4]"], "domain.max", "overflow when squared");
    // A spacing lost in the coordinates' rounding.
    refused(
        &["domain.min=[1e12, 0.0]", "domain.max=[1000000000000.6, 0.4]", "probe.0.position=[1000000000000.4, 0.3]"],
        "resolution.spacing",
        "cannot resolve it there",
    );
    // A kernel support with no neighbour inside: cubic spline at h = dx/2 reaches dx.
    refused(&["resolution.smoothing_length_ratio=0.5"], "resolution.smoothing_length_ratio", "no neighbour");
    plate_with(&["resolution.smoothing_length_ratio=0.6"]).expect("1.2 spacings hold the nearest neighbours");
}

#[test]
fn a_region_that_holds_no_particle_is_refused_by_name() {
    let region = |min: &str, max: &str| [format!("region.0.min={min}"), format!("region.0.max={max}")];
    // The plate's exact solution assumes no regions: compared with none here.
    let with = |r: &[String; 2]| {
        plate_with(&[r[0].as_str(), r[1].as_str(), "region.0.temperature=50", "reference.solution=none"])
    };
    let e = with(&region("[1.0, 0.1]", "[1.2, 0.2]")).unwrap_err();
    assert_eq!(e.key, "region[0]");
    assert!(e.reason.contains("wholly outside the domain") && e.reason.contains("along x"), "{e}");
    let e = with(&region("[0.1, -0.5]", "[0.2, -0.1]")).unwrap_err();
    assert!(e.reason.contains("wholly outside") && e.reason.contains("along y"), "{e}");
    // Inside the domain but between two lattice rows (x = 0.0025 + 0.005 i).
    let e = with(&region("[0.1, 0.2006]", "[0.2, 0.2024]")).unwrap_err();
    assert!(e.reason.contains("holds no particle"), "{e}");
    // One row is enough; and a region over the edge keeps what lies inside.
    with(&region("[0.1, 0.2024]", "[0.2, 0.2026]")).expect("the row y = 0.2025 m");
    with(&region("[0.5, 0.3]", "[0.9, 0.9]")).expect("partly outside");
}

#[test]
fn set_appends_to_an_array_one_past_its_end() {
    let case = plate_with(&["probe.1.name=centre", "probe.1.position=[0.3, 0.2]"]).unwrap();
    assert_eq!(case.probes.len(), 2);
    assert_eq!((case.probes[1].name.as_str(), case.probes[1].points()), ("centre", vec![vec![0.3, 0.2]]));
    // An appended element is validated like any: its missing keys are named.
    let e = plate_with(&["probe.1.name=centre"]).unwrap_err();
    assert!(e.to_string().contains("position"), "{e}");
    // A missing array starts at index 0.
    let region = ["region.0.min=[0.0, 0.0]", "region.0.max=[0.1, 0.1]", "region.0.temperature=50"];
    let case = plate_with(&[&region[..], &["reference.solution=none"]].concat()).unwrap();
    assert_eq!(case.regions.len(), 1);
    let e = plate_with(&["probe.3.name=x"]).unwrap_err();
    assert!(e.reason.contains("index 1 appends one"), "{e}");
}

#[test]
fn probes_are_points_or_lines_of_the_quantities_a_case_has() {
    let line = ["probe.1.name=profile", "probe.1.from=[0.0, 0.2]", "probe.1.to=[0.6, 0.2]", "probe.1.samples=7"];
    let case = plate_with(&line).unwrap();
    let points = case.probes[1].points();
    assert_eq!(points.len(), 7);
    assert_eq!((points[0].clone(), points[6].clone()), (vec![0.0, 0.2], vec![0.6, 0.2]), "both ends included");
    assert!((points[3][0] - 0.3).abs() < 1e-15);
    fn with<'a>(line: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
        [line, extra].concat()
    }
    let with = |extra: &[&'static str]| with(&line, extra);
    refused(&with(&["probe.1.samples=1"]), "probe[1].samples", "2 to 10000");
    refused(&with(&["probe.1.to=[0.7, 0.2]"]), "probe[1].from", "outside the domain");
    refused(&with(&["probe.1.position=[0.1, 0.1]"]), "probe[1].position", "one of the two");
    refused(&["probe.1.name=half", "probe.1.from=[0.0, 0.2]"], "probe[1].position", "one of the two");
    refused(&with(&["probe.1.quantities=[]"]), "probe[1].quantities", "nothing");
    refused(&with(&["probe.1.quantities=[\"temperature\", \"temperature\"]"]), "probe[1].quantities", "twice");
    // A static case has no flow to sample.
    refused(&with(&["probe.1.quantities=[\"velocity\"]"]), "probe[1].quantities", "needs a [fluid] case");
    let e = plate_with(&with(&["probe.1.quantities=[\"vorticity\"]"])).unwrap_err();
    assert!(e.to_string().contains("vorticity"), "{e}");
}
