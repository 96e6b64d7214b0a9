//! Where methods fail (a section of `cargo xtask verify`): the time step forced past
//! the controller's choice, the paper's EOS over γ × c0², and kernel pairing in the
//! cavity. Each map is a table and a picture; the checks are that the defaults keep
//! a margin and that every failure is caught by a stability status, never returned as
//! a completed run with garbage in it.

use std::fmt::Write as _;

use anyhow::{Context, Result};
use plotters::prelude::*;
use sph_core::Real;
use sph_verification::cases::peacock::{self, Outcome};
use sph_verification::{Checks, run_to, set, simulation};

use crate::plot::{self, Series};
use crate::report::Report;
use crate::table1;

/// The factors on the controller's step (`time.step_factor`).
const FACTORS: [Real; 7] = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0];

/// The map's γ axis; verify runs only the γ = 1 column, the one its check reads.
const GAMMAS: [Real; 8] = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0];

pub fn section(report: &mut Report) -> Result<()> {
    time_step(report)?;
    // The whole map is 56 runs (about 5 min on 2 cores): a study, `cargo xtask eosmap`.
    eos_map(report, &GAMMAS[..1])?;
    kernels(report)?;
    Ok(())
}

/// `cargo xtask eosmap`: the EOS map over every γ.
pub fn eos_map_full(report: &mut Report) -> Result<()> {
    eos_map(report, &GAMMAS)
}

/// One forced-step run.
struct Forced {
    factor: Real,
    status: String,
    message: String,
    steps: u64,
    /// Plate: probe error, °C; cavity: largest |ρ/ρ0 − 1| over the run.
    measure: Real,
    /// (t, measure) over the run, for the picture.
    history: Vec<(Real, Real)>,
}

fn time_step(report: &mut Report) -> Result<()> {
    println!("failure map 1: forced time steps");
    let mut body = String::from(
        "## Where methods fail\n\n### 1. The time step\n\nThe plate (5 mm, cubic spline at h = 1.5 dx, the case) and the \
         Peacock cavity (Table 1's γ = 1, c0² = 0.01, 20², to 100 s) with the time step forced to a multiple of the \
         controller's choice (`time.step_factor`). The plate's step is the diffusion limit C = 0.1; its Gershgorin \
         bound (the guaranteed-stable forward-Euler step) is a diffusion number of 0.215, 2.15 times larger, and \
         the maximum principle (no temperature outside the initial and wall values, checked every step with 1 % \
         slack) is broken a little earlier than stability is lost. The cavity's is \
         the CFL limit 0.25 h/(c + |v|).\n\n\
         | scene | factor | status | steps | measure | what stopped it |\n|---|---|---|---|---|---|\n",
    );
    let (plate_folder, cavity_folder) = (report.case("plate-conduction"), report.case(peacock::FOLDER));
    let mut plate = Vec::new();
    let mut cavity = Vec::new();
    for factor in FACTORS {
        // The plate: probe error at 190 s.
        let case = plate_folder.load(&set(&[("time.step_factor", factor.to_string())]))?;
        let mut sim = simulation::<2>(&case)?;
        run_to(&mut sim, Real::INFINITY)?;
        let reading = &sim.probe_readings()[0];
        let error = reading.value.zip(reading.reference).map_or(Real::NAN, |(v, r)| v - r);
        plate.push(Forced {
            factor,
            status: sim.status.word().into(),
            message: if sim.status.is_completed() { String::new() } else { sim.status.describe() },
            steps: sim.step_count,
            measure: error,
            history: Vec::new(),
        });
        // The cavity: the largest density deviation over the run.
        let case = cavity_folder.load(&set(&[
            ("resolution.spacing", "0.05".into()),
            ("time.end", "100".into()),
            ("time.step_factor", factor.to_string()),
        ]))?;
        let mut sim = simulation::<2>(&case)?;
        run_to(&mut sim, Real::INFINITY)?;
        let history: Vec<(Real, Real)> = sim
            .diagnostics
            .iter()
            .filter_map(|d| {
                let deviation = d.density_deviation_max?.abs().max(d.density_deviation_min?.abs());
                deviation.is_finite().then_some((d.time, deviation))
            })
            .collect();
        cavity.push(Forced {
            factor,
            status: sim.status.word().into(),
            message: if sim.status.is_completed() { String::new() } else { sim.status.describe() },
            steps: sim.step_count,
            measure: history.iter().map(|h| h.1).fold(0.0, Real::max),
            history,
        });
    }
    let (plate_checks, cavity_checks) = (plate_folder.checks()?, cavity_folder.checks()?);
    let maps: [(&str, &Vec<Forced>, &str, &Checks); 2] =
        [("plate", &plate, "probe error °C", &plate_checks), ("cavity", &cavity, "max ∣ρ/ρ0 − 1∣", &cavity_checks)];
    for (scene, runs, unit, checks) in maps {
        for r in runs.iter() {
            let what: String = r.message.chars().take(160).collect();
            writeln!(
                body,
                "| {scene} | {} | {} | {} | {unit} {:.4} | {} |",
                r.factor,
                r.status,
                r.steps,
                r.measure,
                if what.is_empty() { "-".into() } else { what }
            )?;
        }
        let stable: Vec<&Forced> = runs.iter().filter(|r| r.status == "completed").collect();
        let largest_stable = stable.iter().map(|r| r.factor).fold(0.0, Real::max);
        let first_failure = runs.iter().find(|r| r.status != "completed").map(|r| r.factor);
        let margin = stable.iter().any(|r| r.factor == 1.0) && stable.iter().any(|r| r.factor == 1.5);
        let measured = format!("largest completed factor {largest_stable}, first failing {first_failure:?}");
        report.push(checks.judge_flag("failure_margin", &[], margin, measured)?);
        // Every completed run is sane: no garbage passed off as a result.
        let sane = stable.iter().all(|r| match scene {
            "plate" => r.measure.abs() < 0.01 * 182.13,
            _ => r.measure < 3.5,
        });
        let measured =
            format!("{} completed, {} stopped by a stability status", stable.len(), runs.len() - stable.len());
        report.push(checks.judge_flag("failure_caught", &[], sane && first_failure.is_some(), measured)?);
    }
    // Pictures: the plate's probe error against the factor, the cavity's density history.
    let points: Vec<(Real, Real)> =
        plate.iter().filter(|r| r.status == "completed").map(|r| (r.factor, r.measure.abs())).collect();
    plot::line_chart(
        &report.dir.join("failure-step-plate.png"),
        "Plate: |probe error| of the completed runs against the step factor",
        "time.step_factor",
        "|T − T_exact| at the probe (°C)",
        &[Series { label: "completed runs".into(), points, dashed: false }],
        false,
        true,
    )?;
    let series: Vec<Series> = cavity
        .iter()
        .map(|r| Series {
            label: format!("factor {} ({})", r.factor, r.status),
            points: r.history.clone(),
            dashed: false,
        })
        .collect();
    plot::line_chart(
        &report.dir.join("failure-step-cavity.png"),
        "Cavity: largest density deviation over time, by step factor",
        "t (s)",
        "max |ρ/ρ0 − 1|",
        &series,
        false,
        false,
    )?;
    body.push_str("\n![plate](failure-step-plate.png)\n![cavity](failure-step-cavity.png)\n\n");
    report.body.push_str(&body);
    Ok(())
}

/// The verdict class of a Table 1 outcome for the map.
fn class(o: &Outcome) -> &'static str {
    if o.status != "completed" {
        return "collapse";
    }
    match o.verdict.as_str() {
        "clump" => "clumping",
        v if v.starts_with("yes") => "convection",
        v if v.starts_with("minor") => "minor",
        v if v.starts_with("restricted") => "restricted",
        _ => "none",
    }
}

const CLASSES: [(&str, RGBColor); 6] = [
    ("convection", RGBColor(44, 160, 44)),
    ("minor", RGBColor(166, 217, 106)),
    ("restricted", RGBColor(255, 221, 113)),
    ("none", RGBColor(200, 200, 200)),
    ("clumping", RGBColor(253, 141, 60)),
    ("collapse", RGBColor(215, 48, 39)),
];

fn eos_map(report: &mut Report, gammas: &[Real]) -> Result<()> {
    println!("failure map 2: the EOS of eq. 10 over γ × c0²");
    let column_only = gammas.len() < GAMMAS.len();
    let coefficients = [0.001, 0.00316, 0.01, 0.0316, 0.1, 0.316, 1.0];
    let reduced = ["resolution.spacing=0.05".to_string()];
    let folder = report.case(peacock::FOLDER);
    let mut cells = Vec::new();
    for &c in &coefficients {
        for &g in gammas {
            let o = table1::run_config(&folder, g, c, &reduced, None)?;
            println!("  γ = {g}, c0² = {c}: {} ({})", class(&o), o.status);
            cells.push((g, c, class(&o), o));
        }
    }
    let paper = peacock::paper_table(&folder)?;
    let mut body = format!(
        "### 2. The paper's EOS (eq. 10) over γ × c0²\n\nThe Table 1 cavity on 20 × 20 particles to 500 s at every \
         γ = 1 … 8 and c0² on a log grid from 0.001 to 1 Pa/°C, each cell coloured by the Table 1 verdict (the \
         classification of `cargo xtask table1`: clumping above 5 % of particles paired closer than 0.5 dx; \
         convection, minor, restricted or none by the departure from pure conduction and the coherence of the \
         mean flow; collapse: the run stopped on a stability status). Circles: the paper's twelve Table 1 \
         points.{}\n\n| c0² \\ γ |",
        if column_only {
            " Verify runs the γ = 1 column, which its check reads; `cargo xtask eosmap` runs every γ \
             (`target/verify/eosmap.md`)."
        } else {
            ""
        }
    );
    for g in gammas {
        write!(body, " {g} |")?;
    }
    body.push_str("\n|---|");
    for _ in gammas {
        body.push_str("---|");
    }
    body.push('\n');
    for &c in coefficients.iter().rev() {
        write!(body, "| {c} |")?;
        for &g in gammas {
            let cell = cells.iter().find(|x| x.0 == g && x.1 == c).expect("every cell ran");
            write!(body, " {} |", cell.2)?;
        }
        body.push('\n');
    }
    // The picture.
    let path = report.dir.join("failure-eos-map.png");
    {
        let root = BitMapBackend::new(&path, (900, 620)).into_drawing_area();
        root.fill(&WHITE)?;
        let (y0, y1) = (-3.25, 0.25);
        let mut chart = ChartBuilder::on(&root)
            .caption(
                if column_only {
                    "Eq. 10 at γ = 1 (20², 500 s; every γ: cargo xtask eosmap)"
                } else {
                    "Eq. 10 over γ × c0² (20², 500 s): verdict per cell"
                },
                ("sans-serif", 22),
            )
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .right_y_label_area_size(140)
            .build_cartesian_2d(0.5..8.5, y0..y1)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("γ")
            .y_desc("log10 c0² (Pa/°C)")
            .label_style(("sans-serif", 15))
            .draw()?;
        let half = 0.25;
        for (g, c, class, _) in &cells {
            let colour = CLASSES.iter().find(|k| k.0 == *class).map_or(BLACK, |k| k.1);
            let y = c.log10();
            chart.draw_series(std::iter::once(Rectangle::new(
                [(g - 0.48, y - half), (g + 0.48, y + half)],
                colour.filled(),
            )))?;
        }
        for row in &paper {
            chart.draw_series(std::iter::once(Circle::new(
                (row.gamma, row.coefficient.log10()),
                7,
                BLACK.stroke_width(2),
            )))?;
        }
        for (k, (name, colour)) in CLASSES.iter().enumerate() {
            let colour = *colour;
            chart
                .draw_series(std::iter::once(Rectangle::new([(0.0, 10.0), (0.1, 10.1)], colour.filled())))?
                .label(*name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], colour.filled()));
            let _ = k;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        root.present().with_context(|| format!("writing {}", path.display()))?;
    }
    writeln!(body, "\n![EOS map](failure-eos-map.png)\n")?;
    // The map must reproduce the paper's trend along c0² at γ = 1: convection at low
    // c0², none at c0² = 1.
    let at = |g: Real, c: Real| cells.iter().find(|x| x.0 == g && x.1 == c).map(|x| x.2);
    let trend = matches!(at(1.0, 0.01), Some("convection" | "clumping" | "minor")) && at(1.0, 1.0) == Some("none");
    let measured = format!("{:?} at 0.01, {:?} at 1", at(1.0, 0.01), at(1.0, 1.0));
    report.push(folder.checks()?.judge_flag("eos_trend", &[], trend, measured)?);
    let failed = cells.iter().filter(|c| c.2 == "collapse").count();
    writeln!(body, "{failed} of {} cells stopped on a stability status.\n", cells.len())?;
    report.body.push_str(&body);
    Ok(())
}

fn kernels(report: &mut Report) -> Result<()> {
    println!("failure map 3: kernel pairing in the cavity");
    let mut body = String::from(
        "### 3. Kernels: pairing and clumping in the cavity\n\nThe Table 1 cavity at γ = 3, c0² = 0.01 (40², to 500 s) \
         with the cubic spline and Wendland C2 at h/dx = 1.3 and 2.0. Clumped: the fraction of particles with a \
         neighbour closer than 0.5 dx at the end. γ = 3 rather than Table 1's γ = 1 row, because γ = 1 compresses \
         the fluid to 3.4 ρ0, where the mean spacing itself is 0.55 dx and the 0.5 dx test no longer separates \
         pairing from compression (it reads 5.1 % even with Wendland C2 at h = 2 dx); γ = 3 compresses by 75 % at \
         most.\n\n\
         | kernel | h/dx | status | clumped | closest pair / dx | verdict | steps | wall s |\n|---|---|---|---|---|---|---|---|\n",
    );
    let folder = report.case(peacock::FOLDER);
    let mut frames = Vec::new();
    let mut results = Vec::new();
    for kernel in ["cubic_spline", "wendland_c2"] {
        for ratio in [1.3, 2.0] {
            let file = report.dir.join(format!("failure-kernel-{kernel}-{ratio}.mcap"));
            let overrides = set(&[
                ("resolution.spacing", "0.025".into()),
                ("resolution.kernel", kernel.into()),
                ("resolution.smoothing_length_ratio", ratio.to_string()),
            ]);
            let o = table1::run_config(&folder, 3.0, 0.01, &overrides, Some(&file))?;
            println!("  {kernel} h = {ratio} dx: {} clumped {:.1} %", o.status, 100.0 * o.clumped_fraction);
            writeln!(
                body,
                "| {kernel} | {ratio} | {} | {:.1} % | {:.2} | {} | {} | {:.1} |",
                o.status,
                100.0 * o.clumped_fraction,
                o.min_spacing_ratio,
                o.verdict,
                o.steps,
                o.wall_seconds
            )?;
            {
                let path = &file;
                let run = sph_io::RunFile::open(path)?;
                let last = run.frame_times().len().saturating_sub(1);
                let frame = run.particle_frame(last)?;
                let style = sph_io::picture::FrameStyle {
                    field: "temperature".into(),
                    range: Some((40.0, 80.0)),
                    walls: false,
                    spacing: 0.025,
                    title: format!(
                        "{kernel}, h = {ratio} dx, t = {:.0} s: {:.1} % clumped",
                        o.time,
                        100.0 * o.clumped_fraction
                    ),
                };
                frames.push((frame, style));
                let _ = std::fs::remove_file(path);
            }
            results.push((kernel, ratio, o));
        }
    }
    let sheet = report.dir.join("failure-kernels.png");
    {
        let root = BitMapBackend::new(&sheet, (2 * 480, 2 * 400)).into_drawing_area();
        root.fill(&WHITE)?;
        for (panel, (frame, style)) in root.split_evenly((2, 2)).iter().zip(&frames) {
            sph_io::picture::draw_frame(panel, frame, style)?;
        }
        root.present().with_context(|| format!("writing {}", sheet.display()))?;
    }
    writeln!(body, "\n![kernels](failure-kernels.png)\n")?;
    let clumped = |k: &str, r: Real| results.iter().find(|x| x.0 == k && x.1 == r).map(|x| x.2.clumped_fraction);
    let measured = format!(
        "{:.1} % and {:.1} % clumped",
        100.0 * clumped("wendland_c2", 2.0).unwrap_or(Real::NAN),
        100.0 * clumped("cubic_spline", 1.3).unwrap_or(Real::NAN)
    );
    let pairing =
        clumped("wendland_c2", 2.0).is_some_and(|c| c < 0.05) && clumped("cubic_spline", 1.3).is_some_and(|c| c > 0.05);
    report.push(folder.checks()?.judge_flag("kernel_pairing", &[], pairing, measured)?);
    report.body.push_str(&body);
    Ok(())
}
