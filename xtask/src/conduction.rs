//! `cargo xtask verify`, conduction part: the paper's plate with both forms, its
//! convergence and lattice factors, energy, two materials and the cube in 3D. Each
//! section runs its case folder's case and judges it by the folder's `checks.toml`.

use std::fmt::Write as _;
use std::time::Instant;

use anyhow::Result;
use sph_core::{KernelChoice, Real};
use sph_integrate::Simulation;
use sph_physics::exact;
use sph_setup::Case;
use sph_verification::analysis::lattice::lattice_factor;
use sph_verification::analysis::profiles::{column_profile, line_fit_at};
use sph_verification::analysis::statistics::observed_order;
use sph_verification::{run_completed, run_sampled, run_to, set, simulation};

use crate::plot::{self, Series};
use crate::report::Report;

/// The kernel and h/dx each kernel is studied at: the default cubic at 1.5,
/// the quintic at 1.5 and Wendland C2 at 2.0 (shorter Wendland supports are
/// several percent off on a lattice, see the lattice-factor table).
pub const STUDY: [(KernelChoice, Real); 3] =
    [(KernelChoice::CubicSpline, 1.5), (KernelChoice::QuinticSpline, 1.5), (KernelChoice::WendlandC2, 2.0)];

/// Runs `case` to its end: the simulation and the wall time of its loop, s.
fn run<const D: usize>(case: &Case) -> Result<(Simulation<D>, f64)> {
    let mut sim = simulation::<D>(case)?;
    let start = Instant::now();
    run_completed(&mut sim)?;
    Ok((sim, start.elapsed().as_secs_f64()))
}

/// Probe `k`'s (simulated, exact) temperature, °C.
fn probe(sim: &Simulation<2>, k: usize) -> (f64, f64) {
    let r = &sim.probe_readings()[k];
    (r.value.expect("probe inside"), r.reference.expect("case has a reference"))
}

/// Item 1: the paper's plate at 5 mm with both forms.
pub fn plate_forms(report: &mut Report) -> Result<()> {
    println!("1. plate probe, NForm and standard form, 5 mm");
    let folder = report.case("plate-conduction");
    let checks = folder.checks()?;
    let nform = folder.load(&[])?;
    let standard = folder.load(&set(&[("conduction.form", "standard".into())]))?;
    let (a, seconds) = run::<2>(&nform)?;
    let (b, _) = run::<2>(&standard)?;
    let (va, exact_value) = probe(&a, 0);
    let (vb, _) = probe(&b, 0);
    let held = folder.load(&set(&[("walls.ghost_temperature", "held".into())]))?;
    let (c, _) = run::<2>(&held)?;
    let (vc, _) = probe(&c, 0);
    let n = a.scene().material_count;
    let max_rel = (0..n)
        .map(|i| ((a.temperature()[i] - b.temperature()[i]) / a.temperature()[i].abs().max(1.0)).abs())
        .fold(0.0, f64::max);
    let rate = n as f64 * a.step_count as f64 / seconds;
    let measured = format!("{va:.3} °C vs exact {exact_value:.3} °C (error {:+.3})", va - exact_value);
    report.push(checks.judge("probe_nform", (va - exact_value).abs(), measured)?);
    let measured = format!("{vb:.3} °C (error {:+.3})", vb - exact_value);
    report.push(checks.judge("probe_standard", (vb - exact_value).abs(), measured)?);
    report.push(checks.judge("forms_agree", max_rel, format!("max relative difference {max_rel:.2e}"))?);

    let positions: Vec<(f64, f64)> = a.particles().position[..n].iter().map(|p| (p.x, p.y)).collect();
    let error: Vec<f64> =
        (0..n).map(|i| a.temperature()[i] - a.reference_temperature(&a.particles().position[i]).unwrap()).collect();
    plot::field_picture(
        &report.dir.join("plate-temperature.png"),
        "Plate at 190 s, NForm, 5 mm: temperature",
        &positions,
        &a.temperature()[..n],
        a.scene().spacing,
        "T (°C)",
    )?;
    plot::field_picture(
        &report.dir.join("plate-error.png"),
        "Plate at 190 s: SPH − exact",
        &positions,
        &error,
        a.scene().spacing,
        "error (°C)",
    )?;
    let history = probe_history(&a, report)?;
    report.push(checks.judge("probe_history", history, format!("largest error over the history {history:.3} °C"))?);
    let threads = rayon::current_num_threads();
    writeln!(
        report.body,
        "## 1. The paper's plate (section 2.1)\n\n\
         0.6 m × 0.4 m steel plate, edges at 1000 °C, probe (0.4, 0.3) m at 190 s, 5 mm spacing ({n} plate particles), \
         {}, h = {} dx. The exact value is {exact_value:.4} °C (the paper quotes 186.5 °C as benchmark; its SPH gave 183.52 °C).\n\n\
         | form | probe (°C) | error (°C) | RMS error over the plate (°C) |\n|---|---|---|---|\n\
         | NForm (eq. 6) | {va:.4} | {:+.4} | {:.4} |\n| standard (eq. 7) | {vb:.4} | {:+.4} | {:.4} |\n\
         | NForm, ghosts held at T_wall instead of mirrored | {vc:.4} | {:+.4} | {:.4} |\n\n\
         Largest relative difference between the two forms' particle temperatures: {max_rel:.2e} (masses equal).\n\n\
         Wall time of the NForm run: {seconds:.3} s for {} steps on {threads} thread(s), {rate:.3e} particle-steps/s.\n\n\
         ![temperature](plate-temperature.png)\n![error](plate-error.png)\n\n\
         The probe's history, sampled at every diagnostics record (the run's `/diagnostics` and the summary's \
         `diagnostics[].probes` carry it), against the exact series at each record's time: largest difference \
         {history:.3} °C.\n\n![probe history](plate-probe-history.png)\n",
        a.kernel().choice.name(),
        a.kernel().smoothing_length / a.scene().spacing,
        va - exact_value,
        a.rms_error().unwrap(),
        vb - exact_value,
        b.rms_error().unwrap(),
        vc - exact_value,
        c.rms_error().unwrap(),
        a.step_count,
    )?;
    Ok(())
}

/// The first probe's temperature at every diagnostics record of `sim` against the
/// exact solution at each record's time, charted; the largest difference, °C.
fn probe_history(sim: &Simulation<2>, report: &Report) -> Result<f64> {
    let point = sim.scene().probes[0].points[0];
    let mut simulated = Vec::new();
    let mut exact_series = Vec::new();
    for record in &sim.diagnostics {
        let value = record.probes[0].values["temperature"][0].expect("the probe lies inside the plate");
        let exact =
            sph_integrate::probes::reference_temperature(sim.scene(), &point, record.time).expect("a reference");
        simulated.push((record.time, value));
        exact_series.push((record.time, exact));
    }
    // The first record is the initial state, where the exact series (a sum over modes)
    // resolves the jump at the walls slowest; every later record counts.
    let worst = simulated.iter().zip(&exact_series).skip(1).map(|(s, e)| (s.1 - e.1).abs()).fold(0.0, f64::max);
    plot::line_chart(
        &report.dir.join("plate-probe-history.png"),
        &format!("Plate probe at ({}, {}) m: temperature history", point.x, point.y),
        "t (s)",
        "T (°C)",
        &[
            Series { label: "SPH, NForm, probe history".into(), points: simulated, dashed: false },
            Series { label: "exact (double Fourier series)".into(), points: exact_series, dashed: true },
        ],
        false,
        false,
    )?;
    Ok(worst)
}

/// Item 2: convergence at 20, 10, 5, 2.5 mm for each kernel.
pub fn convergence(report: &mut Report) -> Result<()> {
    println!("2. convergence study");
    let folder = report.case("plate-conduction");
    let checks = folder.checks()?;
    let spacings = [0.02, 0.01, 0.005, 0.0025];
    let mut table = String::from(
        "| kernel | h/dx | dx (mm) | particles | steps | wall (s) | probe error (°C) | order | RMS error (°C) | order |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let (mut probe_series, mut rms_series) = (Vec::new(), Vec::new());
    for (kernel, ratio) in STUDY {
        let mut rows: Vec<(f64, f64, f64)> = Vec::new();
        for dx in spacings {
            let case = folder.load(&set(&[
                ("resolution.spacing", dx.to_string()),
                ("resolution.kernel", kernel.name().into()),
                ("resolution.smoothing_length_ratio", ratio.to_string()),
            ]))?;
            let (sim, seconds) = run::<2>(&case)?;
            let (v, r) = probe(&sim, 0);
            let rms = sim.rms_error().unwrap();
            let order = |prev: Option<&(f64, f64, f64)>, now: f64, pick: fn(&(f64, f64, f64)) -> f64| {
                prev.map_or("".to_string(), |p| format!("{:.2}", observed_order(pick(p), now, 2.0)))
            };
            let probe_order = order(rows.last(), (v - r).abs(), |p| p.1);
            let rms_order = order(rows.last(), rms, |p| p.2);
            writeln!(
                table,
                "| {} | {ratio} | {} | {} | {} | {seconds:.2} | {:+.4} | {probe_order} | {rms:.4} | {rms_order} |",
                kernel.name(),
                dx * 1000.0,
                sim.scene().material_count,
                sim.step_count,
                v - r
            )?;
            rows.push((dx, (v - r).abs(), rms));
        }
        if kernel == KernelChoice::CubicSpline {
            let monotone = rows.windows(2).all(|w| w[1].2 < w[0].2);
            let last = &rows[rows.len() - 2..];
            let order = observed_order(last[0].2, last[1].2, 2.0);
            report.push(checks.judge("convergence_order", order, format!("order {order:.2}"))?);
            report.push(checks.judge_flag("convergence_monotone", &[], monotone, format!("monotone: {monotone}"))?);
        }
        let label = format!("{} h = {ratio} dx", kernel.name());
        probe_series.push(Series {
            label: label.clone(),
            points: rows.iter().map(|r| (r.0 * 1000.0, r.1)).collect(),
            dashed: false,
        });
        rms_series.push(Series { label, points: rows.iter().map(|r| (r.0 * 1000.0, r.2)).collect(), dashed: false });
    }
    let slope = |series: &mut Vec<Series>, anchor: f64| {
        series.push(Series {
            label: "second order".into(),
            points: spacings.iter().map(|&dx| (dx * 1000.0, anchor * (dx / 0.02).powi(2))).collect(),
            dashed: true,
        })
    };
    let top = |s: &[Series]| s.iter().map(|s| s.points[0].1).fold(0.0, f64::max);
    let anchor = top(&probe_series);
    slope(&mut probe_series, anchor);
    let anchor = top(&rms_series);
    slope(&mut rms_series, anchor);
    plot::line_chart(
        &report.dir.join("convergence-probe.png"),
        "Plate probe |error| at 190 s",
        "spacing (mm)",
        "|T − T_exact| (°C)",
        &probe_series,
        true,
        true,
    )?;
    plot::line_chart(
        &report.dir.join("convergence-rms.png"),
        "Plate RMS error at 190 s",
        "spacing (mm)",
        "RMS error (°C)",
        &rms_series,
        true,
        true,
    )?;
    writeln!(
        report.body,
        "## 2. Convergence on the plate\n\nProbe error and RMS error over the plate against the exact field at 190 s. \
         The observed order is log2 of the ratio of successive errors. At fixed h/dx the lattice factor (section 2b) \
         is a resolution-independent error, so a kernel whose factor is not 1 stalls once it dominates.\n\n{table}\n\
         ![probe](convergence-probe.png)\n![rms](convergence-rms.png)\n"
    )?;
    Ok(())
}

pub fn lattice_factors(report: &mut Report) -> Result<()> {
    println!("2b. lattice factors and stable diffusion numbers");
    let folder = report.case("plate-conduction");
    let checks = folder.checks()?;
    let ratios = [1.0, 1.2, 1.3, 1.5, 2.0, 2.5];
    let mut table = String::from("| kernel |");
    for r in ratios {
        write!(table, " h = {r} dx |")?;
    }
    table.push_str("\n|---|");
    table.push_str(&"---|".repeat(ratios.len()));
    table.push('\n');
    for kernel in KernelChoice::ALL {
        write!(table, "| {} |", kernel.name())?;
        for r in ratios {
            write!(table, " {:.5} ({:.5}) |", lattice_factor(kernel, r, 0.0), lattice_factor(kernel, r, 0.01))?;
        }
        table.push('\n');
    }
    let default = lattice_factor(KernelChoice::CubicSpline, 1.5, 0.0);
    report.push(checks.judge("lattice_factor", (default - 1.0).abs(), format!("{default:.6}"))?);

    // The Gershgorin-stable diffusion number C = dt_stable / (h² ρ c / κ) for each kernel.
    let mut stable = String::from("| kernel | h/dx | guaranteed-stable C (Gershgorin) |\n|---|---|---|\n");
    for (kernel, ratio) in STUDY {
        let case = folder.load(&set(&[
            ("resolution.spacing", "0.01".into()),
            ("resolution.kernel", kernel.name().into()),
            ("resolution.smoothing_length_ratio", ratio.to_string()),
        ]))?;
        let sim = simulation::<2>(&case)?;
        let limits = sim.time_step_limits();
        let c = limits.stability / limits.diffusion * case.time.diffusion_number;
        writeln!(stable, "| {} | {ratio} | {c:.3} |", kernel.name())?;
    }
    writeln!(
        report.body,
        "## 2b. Lattice factors and time-step limits\n\nEffective conductivity of the conduction operator on a square lattice relative to exact \
         (the discrete Laplacian of x² over 2), with η = 0 and, in brackets, with the common η² = 0.01 h². \
         A factor of 0.99 makes the plate probe about 3 °C low at 190 s, at any resolution.\n\n{table}\n\
         The time step is the smaller of the diffusion limit dt = C h² ρ c/κ (C = 0.1 by default) and the Gershgorin bound \
         of the assembled operator, under which forward Euler is provably stable. The bound expressed as a diffusion number:\n\n{stable}"
    )?;
    Ok(())
}

/// Item 3: energy conservation (adiabatic) and balance (isothermal walls).
pub fn energy(report: &mut Report) -> Result<()> {
    println!("3. energy");
    let adiabatic = report.case("adiabatic-plate");
    let mut sim = simulation::<2>(&adiabatic.load(&[])?)?;
    let e0 = sim.thermal_energy();
    let mut drift: Vec<(f64, f64)> = Vec::new();
    let mut worst: f64 = 0.0;
    run_sampled(&mut sim, 100, |s| {
        let rel = (s.thermal_energy() - e0) / e0;
        worst = worst.max(rel.abs());
        drift.push((s.step_count as f64, rel.abs().max(1e-18)));
    })?;
    anyhow::ensure!(sim.status.is_completed());
    let steps = sim.step_count;
    let spread = {
        let t = &sim.temperature()[..sim.scene().material_count];
        t.iter().copied().fold(f64::NEG_INFINITY, f64::max) - t.iter().copied().fold(f64::INFINITY, f64::min)
    };
    let checks = adiabatic.checks()?;
    report.push(checks.judge("drift", worst, format!("{worst:.2e} over {steps} steps"))?);
    report.push(checks.judge("steps", steps as Real, format!("{steps}"))?);
    plot::line_chart(
        &report.dir.join("energy-drift.png"),
        "Adiabatic plate: |E(t) − E(0)| / E(0)",
        "step",
        "relative drift",
        &[Series { label: "thermal energy".into(), points: drift, dashed: false }],
        false,
        true,
    )?;

    // Isothermal walls: energy gained equals the heat through the walls; both against the exact gain.
    let folder = report.case("plate-conduction");
    let (sim, _) = run::<2>(&folder.load(&[])?)?;
    let m = &sim.scene().materials[0];
    let e_start = 0.0; // the plate starts at 0 °C
    let gained = sim.thermal_energy() - e_start;
    let balance = (gained - sim.wall_heat).abs() / gained;
    let (lx, ly) = (0.6, 0.4);
    let alpha = m.diffusivity();
    let mean_factor = |l: f64| -> f64 {
        // Mean over the slab of the 1D factor: Σ_{n odd} 8/(n²π²) exp(−α (nπ/L)² t).
        let k = alpha * std::f64::consts::PI.powi(2) * 190.0 / (l * l);
        (0..100_000)
            .map(|j| {
                let n = (2 * j + 1) as f64;
                8.0 / (n * n * std::f64::consts::PI.powi(2)) * (-k * n * n).exp()
            })
            .sum()
    };
    let exact_gain = m.density * m.heat_capacity * lx * ly * 1000.0 * (1.0 - mean_factor(lx) * mean_factor(ly));
    let vs_exact = (gained - exact_gain) / exact_gain;
    let checks = folder.checks()?;
    report.push(checks.judge("energy_balance", balance, format!("relative mismatch {balance:.2e}"))?);
    let measured = format!("{gained:.5e} J/m vs {exact_gain:.5e} J/m ({:+.3} %)", 100.0 * vs_exact);
    report.push(checks.judge("energy_exact", vs_exact.abs(), measured)?);
    writeln!(
        report.body,
        "## 3. Energy\n\nAdiabatic plate (`cases/adiabatic-plate/adiabatic-plate.toml`: κ = 0 ghosts, a hot square in a cold plate, \
         {steps} steps of 1 s, temperature spread {spread:.2} °C at the end): largest relative drift of Σ m c T {worst:.2e}.\n\n\
         ![drift](energy-drift.png)\n\n\
         Plate with walls at 1000 °C, 190 s: energy gained {gained:.6e} J/m, heat through the walls {:.6e} J/m (mismatch {balance:.2e}); \
         the exact gain ρ c A (T_w − T_0)(1 − S̄_x S̄_y) is {exact_gain:.6e} J/m ({:+.3} %).\n",
        sim.wall_heat,
        100.0 * vs_exact
    )?;
    Ok(())
}

/// Item 4: two materials, harmonic vs arithmetic mean.
pub fn two_materials(report: &mut Report) -> Result<()> {
    println!("4. two-material bar");
    let folder = report.case("two-material-bar");
    let checks = folder.checks()?;
    let mut table = String::from(
        "| mean | form | interface T (°C) | error (% of ΔT) | largest particle error (% of ΔT) | change over the last 200 s (°C) |\n|---|---|---|---|---|---|\n",
    );
    let mut series = Vec::new();
    let (t_left, t_right, x_i) = (100.0, 0.0, 0.05);
    let bar = exact::TwoMaterialBar {
        x_left: 0.0,
        x_interface: x_i,
        x_right: 0.1,
        kappa_left: 100.0,
        kappa_right: 1.0,
        t_left,
        t_right,
    };
    let exact_interface = bar.interface_temperature();
    for (mean, form) in [("harmonic", "nform"), ("harmonic", "standard"), ("arithmetic", "nform")] {
        let case =
            folder.load(&set(&[("conduction.conductivity_mean", mean.into()), ("conduction.form", form.into())]))?;
        let mut sim = simulation::<2>(&case)?;
        let end = sim.scene().time.end;
        run_to(&mut sim, end - 200.0)?;
        let before = sim.temperature().to_vec();
        run_to(&mut sim, end)?;
        anyhow::ensure!(sim.status.is_completed());
        let change =
            (0..sim.scene().material_count).map(|i| (sim.temperature()[i] - before[i]).abs()).fold(0.0, f64::max);
        let profile = column_profile(&sim);
        // The interface temperature from the insulator's straight profile, away from the
        // interface and the wall by one kernel support.
        let support = sim.kernel().support_radius();
        let far: Vec<(f64, f64)> =
            profile.iter().copied().filter(|p| p.0 > x_i + support && p.0 < 0.1 - support).collect();
        let interface = line_fit_at(&far, x_i);
        let error_pct = 100.0 * (interface - exact_interface) / (t_left - t_right);
        let worst = profile.iter().map(|&(x, t)| (t - bar.temperature(x)).abs()).fold(0.0, f64::max);
        writeln!(
            table,
            "| {mean} | {form} | {interface:.4} | {error_pct:+.3} | {:.3} | {change:.2e} |",
            100.0 * worst / (t_left - t_right)
        )?;
        if mean == "harmonic" && form == "nform" {
            let measured = format!("{interface:.3} °C vs exact {exact_interface:.3} °C ({error_pct:+.3} % of ΔT)");
            report.push(checks.judge_in("interface", &[("form", form)], error_pct.abs(), measured)?);
        }
        series.push(Series { label: format!("SPH, {mean} mean, {form}"), points: profile, dashed: false });
    }
    let exact_points: Vec<(f64, f64)> =
        (0..=200).map(|k| k as f64 * 0.1 / 200.0).map(|x| (x, bar.temperature(x))).collect();
    series.push(Series { label: "exact".into(), points: exact_points, dashed: true });
    plot::line_chart(
        &report.dir.join("two-material-bar.png"),
        "Steady bar: κ = 100 | κ = 1 W/(m °C)",
        "x (m)",
        "T (°C)",
        &series,
        false,
        false,
    )?;
    writeln!(
        report.body,
        "## 4. Two materials (eq. 5)\n\n`cases/two-material-bar/two-material-bar.toml`: κ = 100 and 1 W/(m °C) in series, ends at 100 °C and 0 °C, 600 s \
         (steady: see the last column). The exact interface temperature is {exact_interface:.4} °C. \
         The SPH interface temperature is the insulator's straight profile (particles more than one support from the interface and the wall, \
         column averages, least squares) extended to the interface.\n\n{table}\n\
         The standard form (eq. 7) takes ρ_i = Σ_j m_j W_ij, which near the interface mixes the two materials' masses (here 100× apart): an insulator particle beside the conductor sees a density up to about 50× its own, so its pair coefficients m_i m_j/(ρ_i ρ_j) shrink and the interface acts as a thermal resistance. The NForm's 1/(n_i n_j) depends on particle positions only, which is the paper's reason for it. The arithmetic mean (eq. 4) over-conducts across the interface instead.\n\n![bar](two-material-bar.png)\n"
    )?;
    Ok(())
}

/// Item 5: a cube in 3D against its triple series.
pub fn cube(report: &mut Report) -> Result<()> {
    println!("5. cube in 3D");
    let folder = report.case("cube-conduction");
    let checks = folder.checks()?;
    let (sim, seconds) = run::<3>(&folder.load(&[])?)?;
    let mut rows =
        String::from("| probe | position (m) | SPH (°C) | exact (°C) | error (% of range) |\n|---|---|---|---|---|\n");
    for r in sim.probe_readings() {
        let (v, e) = (r.value.unwrap(), r.reference.unwrap());
        let pct = 100.0 * (v - e) / 1000.0;
        writeln!(rows, "| {} | {:?} | {v:.3} | {e:.3} | {pct:+.3} |", r.name, r.position)?;
        let measured = format!("{v:.2} °C vs exact {e:.2} °C ({pct:+.3} % of range)");
        report.push(checks.judge_in("probe", &[("name", &r.name)], pct.abs(), measured)?);
    }
    writeln!(
        report.body,
        "## 5. 3D from the same code\n\n`cases/cube-conduction/cube-conduction.toml`: 0.1 m steel cube, faces at 1000 °C, 60 s, 5 mm spacing \
         ({} particles, {} steps, {seconds:.2} s). RMS error over the cube {:.3} °C.\n\n{rows}",
        sim.scene().material_count,
        sim.step_count,
        sim.rms_error().unwrap()
    )?;
    Ok(())
}
