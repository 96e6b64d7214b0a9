//! `cargo xtask cavity3d`: the differentially heated cube (issue 21) with both buoyancy
//! models against Tric et al. (2000) and Fusegi et al. (1991): the study's schedule,
//! its report (DIR/cavity3d.md), pictures of the mid-plane, the resolution chart, and
//! the `cargo xtask verify` section. The case's parameterisation, the run and its
//! measures are `sph_verification::cases::heated_cube`; the tolerances are the
//! folder's checks.
//!
//! The study keeps every run it has made in DIR/cavity3d-runs.json (a later run of the
//! same Ra, model and resolution replaces an earlier one), so the long runs can be
//! made one `--cells` at a time and the report always covers them all.
//!
//! Knobs for studies: `CUBE_KERNEL=NAME:H_OVER_DX` replaces the kernel, `CUBE_SET` adds
//! `;`-separated `KEY=VALUE` overrides to every run.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use plotters::prelude::*;
use rayon::prelude::*;
use serde_json::json;
use sph_core::{KernelChoice, Real};
use sph_verification::CaseFolder;
use sph_verification::cases::de_vahl_davis::{
    BOUSSINESQ_COMPRESSION, CavityRun, EOS_COMPRESSION, EXPANSION, Gradient, Model, STEADY_KINETIC_TOLERANCE,
    STEADY_TOLERANCE, STEADY_WINDOW,
};
use sph_verification::cases::heated_cube::{self, CubeRun, Outcome};

use crate::cavity::{self, fixed};
use crate::plot;
use crate::report::Report;

/// Particles per side in `cargo xtask verify` (CI).
pub const VERIFY_CELLS: usize = 10;
/// The default study's resolutions (particles per side).
pub const DEFAULT_CELLS: [usize; 3] = [10, 13, 16];

/// The study's run of `ra`, `model`, `cells`, with the kernel `CUBE_KERNEL=NAME:H_OVER_DX`
/// where set (for kernel studies), else the study's own.
fn cube_run(ra: Real, model: Model, cells: usize, gradient: Gradient) -> Result<CubeRun> {
    let mut run = CubeRun::new(ra, model, cells);
    run.cavity.gradient = gradient;
    if let Ok(choice) = std::env::var("CUBE_KERNEL") {
        let parsed = choice.split_once(':').and_then(|(name, ratio)| {
            Some((KernelChoice::ALL.into_iter().find(|k| k.name() == name)?, ratio.parse::<Real>().ok()?))
        });
        (run.kernel, run.smoothing_ratio) =
            parsed.with_context(|| format!("CUBE_KERNEL=`{choice}`: expected NAME:H_OVER_DX"))?;
    }
    Ok(run)
}

/// Runs one cube with a progress line every tenth of its end time.
fn run(folder: &CaseFolder, run: CubeRun) -> Result<Outcome> {
    let label = format!("Ra = {:e}, {}, {}³", run.cavity.rayleigh, run.cavity.label(), run.cavity.cells);
    let mut progress = cavity::progress::<3>(label, run.cavity.end_time());
    heated_cube::run(folder, run, &cavity::env_overrides("CUBE_SET"), &mut [&mut progress])
}

/// What the report keeps of a run: its scalars (the particle fields are pictured, not stored).
fn record(o: &Outcome, peak_bytes: Option<u64>) -> serde_json::Value {
    json!({
        "rayleigh": o.run.cavity.rayleigh, "model": o.run.cavity.model.key(), "cells": o.run.cavity.cells,
        "gradient": o.run.cavity.gradient.key(),
        "kernel": o.run.kernel.name(), "smoothing_ratio": o.run.smoothing_ratio, "particles": o.particles, "wall_ghosts": o.wall_ghosts,
        "steps": o.steps, "time": o.time, "steady_time": o.steady_time, "wall_seconds": o.wall_seconds,
        "threads": rayon::current_num_threads(), "peak_resident_bytes": peak_bytes,
        "nusselt_hot": o.nusselt_hot, "nusselt_cold": o.nusselt_cold, "mach": o.mach, "failure": o.failure,
        "nusselt_history": o.diagnostics.iter().filter_map(|d| d.nusselt.get("x_min").map(|&n| [d.time, n])).collect::<Vec<_>>(),
    })
}

fn same_run(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    ["rayleigh", "model", "cells", "kernel", "smoothing_ratio"].iter().all(|k| a[k] == b[k])
        && gradient_of(a) == gradient_of(b)
}

/// A record's pressure gradient: symmetric where a record from before the choice lacks it.
fn gradient_of(v: &serde_json::Value) -> Gradient {
    v["gradient"].as_str().and_then(Gradient::parse).unwrap_or_default()
}

/// A record's model as reports name it ([`CavityRun::label`]).
fn model_label(model: Model, v: &serde_json::Value) -> String {
    CavityRun { gradient: gradient_of(v), ..CavityRun::new(1.0, model, 1) }.label()
}

/// The temperature of the mid-plane y = L/2 with the in-plane velocity as arrows.
fn picture(o: &Outcome, path: &Path) -> Result<()> {
    let c = &o.run.cavity;
    let state = match (&o.failure, o.steady_time) {
        (Some(_), _) => format!("at failure, t = {:.3}", o.time),
        (None, Some(_)) => "steady".to_string(),
        (None, None) => format!("t = {:.2}, not steady", o.time),
    };
    let title = format!("Ra = {:.0e}, {}, {}³, mid-plane y = L/2 (up: z), {state}", c.rayleigh, c.label(), c.cells);
    // Arrows on every other particle of the two layers, so that they stay legible.
    let spacing = 1.0 / c.cells as Real;
    let longest = o.plane_velocity.iter().map(|v| v.0.hypot(v.1)).fold(0.0, Real::max).max(1e-300);
    let scale = 0.9 * spacing / longest;
    let arrows: Vec<(Real, Real, Real, Real)> = o
        .plane_positions
        .iter()
        .zip(&o.plane_velocity)
        .enumerate()
        .filter(|(k, _)| k % 2 == 0)
        .map(|(_, (&(x, z), &(u, w)))| (x, z, u * scale, w * scale))
        .collect();
    // The section y = L/2 is the x-z plane, gravity along -z.
    let axes = ["x (m)", "z (m)"];
    cavity::temperature_picture(path, &title, &o.plane_positions, &o.plane_temperature, spacing, &arrows, axes)
}

/// A cut-away 3D view: the half y ≥ L/2 of the cube's particles coloured by
/// temperature, seen from the front (−y) and above, so the mid-plane section and the
/// top and heated faces of the back half show.
fn view_3d(o: &Outcome, path: &Path) -> Result<()> {
    let root = BitMapBackend::new(path, (760, 640)).into_drawing_area();
    root.fill(&WHITE)?;
    let c = &o.run.cavity;
    let title = format!("Ra = {:.0e}, {}, {}³: T in the half y ≥ L/2", c.rayleigh, c.label(), c.cells);
    let mut chart = ChartBuilder::on(&root).caption(title, ("sans-serif", 20)).margin(20).build_cartesian_3d(
        0.0..1.0,
        0.0..1.0,
        0.0..1.0,
    )?;
    chart.with_projection(|mut p| {
        p.yaw = -0.5;
        p.pitch = 0.45;
        p.scale = 0.85;
        p.into_matrix()
    });
    chart.configure_axes().x_labels(3).y_labels(3).z_labels(3).draw()?;
    // Back to front: the chart's axes are (x, z up, y into the page).
    let mut back: Vec<usize> = (0..o.positions.len()).filter(|&i| o.positions[i][1] >= 0.5).collect();
    let depth = |i: usize| o.positions[i][1] - 0.6 * o.positions[i][2] - 0.3 * o.positions[i][0];
    back.sort_by(|&a, &b| depth(b).total_cmp(&depth(a)));
    let size = (160.0 / c.cells as Real).clamp(3.0, 12.0) as i32;
    chart.draw_series(back.iter().map(|&i| {
        let [x, y, z] = o.positions[i];
        Circle::new((x, z, y), size, sph_io::picture::colour_map(o.temperature[i].clamp(0.0, 1.0)).filled())
    }))?;
    root.present().with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// The resolution chart of one Ra: the Nu error against wall time.
fn chart_name(rayleigh: Real) -> String {
    format!("cube-ra{rayleigh:.0e}-error-vs-time.png")
}

fn view_name(run: &CubeRun) -> String {
    picture_name(run).replace("cube-", "cube3d-")
}

fn picture_name(run: &CubeRun) -> String {
    let c = &run.cavity;
    format!("cube-ra{:.0e}-{}-{}.png", c.rayleigh, c.key(), c.cells)
}

/// The study: each Ra × model × resolution (ascending, so the process's peak resident
/// memory after each run is that run's own). Writes DIR/cavity3d.md, pictures and
/// DIR/cavity3d-runs.json.
pub fn main(
    root: &Path,
    dir: &Path,
    cells: &[usize],
    rayleighs: &[Real],
    models: &[Model],
    gradients: &[Gradient],
) -> Result<i32> {
    std::fs::create_dir_all(dir)?;
    plot::register_font()?;
    let folder = CaseFolder::new(root, heated_cube::FOLDER);
    let runs_file = dir.join("cavity3d-runs.json");
    let mut records: Vec<serde_json::Value> = match std::fs::read_to_string(&runs_file) {
        Ok(text) => serde_json::from_str(&text).with_context(|| format!("reading {}", runs_file.display()))?,
        Err(_) => Vec::new(),
    };
    let mut cells = if cells.is_empty() { DEFAULT_CELLS.to_vec() } else { cells.to_vec() };
    cells.sort_unstable();
    for &n in &cells {
        for &ra in rayleighs {
            for (&model, &gradient) in models.iter().flat_map(|m| gradients.iter().map(move |g| (m, g))) {
                let r = cube_run(ra, model, n, gradient)?;
                eprintln!("cavity3d: {} ...", r.name());
                let o = run(&folder, r)?;
                if let Some(f) = &o.failure {
                    eprintln!("  failed: {f}");
                }
                eprintln!(
                    "  Nu hot {:.4}, cold {:.4}, {}, {} steps in {:.0} s",
                    o.nusselt_hot,
                    o.nusselt_cold,
                    o.steady_time.map_or("not steady".to_string(), |t| format!("steady at {t:.3}")),
                    o.steps,
                    o.wall_seconds
                );
                picture(&o, &dir.join(picture_name(&r)))?;
                view_3d(&o, &dir.join(view_name(&r)))?;
                let new = record(&o, sph_io::peak_resident_bytes());
                records.retain(|old| !same_run(old, &new));
                records.push(new);
                std::fs::write(&runs_file, serde_json::to_string_pretty(&records)?)?;
            }
        }
    }
    write_report(&folder, dir, &records)?;
    Ok(0)
}

/// `cargo xtask cavity3d --merge DIR,DIR`: one report in `dir` from the runs of earlier
/// studies (each DIR's cavity3d-runs.json; a later DIR's run replaces an earlier one of
/// the same Ra, model, resolution, kernel and gradient), their pictures copied along.
/// Runs nothing.
pub fn merge(root: &Path, dir: &Path, sources: &[std::path::PathBuf]) -> Result<i32> {
    std::fs::create_dir_all(dir)?;
    plot::register_font()?;
    let folder = CaseFolder::new(root, heated_cube::FOLDER);
    let mut records: Vec<serde_json::Value> = Vec::new();
    for source in sources {
        let file = source.join("cavity3d-runs.json");
        let text = std::fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
        let runs: Vec<serde_json::Value> =
            serde_json::from_str(&text).with_context(|| format!("{}: not a list of runs", file.display()))?;
        for new in runs {
            records.retain(|old| !same_run(old, &new));
            let run = record_run(&new)?;
            for name in [picture_name(&run), view_name(&run)] {
                cavity::copy_picture(source, dir, &name)?;
            }
            records.push(new);
        }
    }
    std::fs::write(dir.join("cavity3d-runs.json"), serde_json::to_string_pretty(&records)?)?;
    write_report(&folder, dir, &records)?;
    Ok(0)
}

/// The run a record describes (for its pictures' names).
fn record_run(v: &serde_json::Value) -> Result<CubeRun> {
    let model = v["model"].as_str().and_then(Model::parse).context("a record's model")?;
    let mut run = CubeRun::new(number(v, "rayleigh"), model, number(v, "cells") as usize);
    run.cavity.gradient = gradient_of(v);
    Ok(run)
}

/// A record's integer `key`, or "–" where a record (transcribed from a README table)
/// lacks it.
fn count(v: &serde_json::Value, key: &str) -> String {
    v[key].as_u64().map_or("–".into(), |n| n.to_string())
}

/// `e` as a signed percentage to 2 decimals, "–" where NaN.
fn signed_percent(e: Real) -> String {
    if e.is_nan() { "–".into() } else { format!("{:+.2} %", 100.0 * e) }
}

/// A number from a record, NaN where absent.
fn number(v: &serde_json::Value, key: &str) -> Real {
    v[key].as_f64().unwrap_or(Real::NAN)
}

/// DIR/cavity3d.md from every run recorded, with the resolution chart.
fn write_report(folder: &CaseFolder, dir: &Path, records: &[serde_json::Value]) -> Result<()> {
    let mut records = records.to_vec();
    records.sort_by(|a, b| {
        (number(a, "rayleigh"), a["model"].as_str(), gradient_of(a) as u8, number(a, "cells"))
            .partial_cmp(&(number(b, "rayleigh"), b["model"].as_str(), gradient_of(b) as u8, number(b, "cells")))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let checks = folder.checks()?;
    let nusselt = checks.spec("nusselt")?;
    let target = nusselt.tolerance.clone();
    // A resolved flow peaks near a quarter of the free-fall speed √(g β ΔT L); over c0 that
    // speed is √(β ΔT δ) EOS-driven (c0² = g L/δ) and √δ Boussinesq (c0² = g β ΔT L/δ).
    let resolved_mach_eos = 0.25 * (EXPANSION * EOS_COMPRESSION).sqrt();
    let resolved_mach_boussinesq = 0.25 * BOUSSINESQ_COMPRESSION.sqrt();
    let mut md =
        String::from("# The differentially heated cube against Tric et al. (2000) and Fusegi et al. (1991)\n\n");
    writeln!(
        md,
        "`cargo xtask cavity3d`: cases/vahl-davis-cube/vahl-davis-cube.toml, Pr = 0.71, β ΔT = {EXPANSION}, gravity along −z, the \
         square cavity's c0 and background pressures (sph_verification::cases::de_vahl_davis), the kernel each row \
         names (the case file's Wendland C2 at h = 1.5 dx unless `CUBE_KERNEL` chose another). \
         Nu: the mean over the steady window ({STEADY_WINDOW} diffusion times) of each heated wall's conduction heat rate, \
         Q L/(A κ ΔT). Steady: both walls' window means within {} % and the kinetic energy's within {} %. Target: the hot \
         wall within {target} of Tric et al., the hot and cold walls within 1 % of each other. Wall times on this machine \
         with the threads given; memory is the process's peak resident set after the run (runs in ascending size). \
         Mach: the largest particle speed over c0 at the end; a resolved flow peaks near a quarter of the free-fall \
         speed √(g β ΔT L) (de Vahl Davis' 2D v_max is 0.23 and 0.26 of it at Ra = 1e4 and 1e5), about \
         {resolved_mach_eos:.3} c0 EOS-driven and {resolved_mach_boussinesq:.3} c0 Boussinesq at their c0, so a run several times above that carries a spurious \
         mode besides the convection.\n",
        100.0 * STEADY_TOLERANCE,
        100.0 * STEADY_KINETIC_TOLERANCE
    )?;
    md.push_str(
        "| Ra | model | kernel | particles | + wall ghosts | steps | steady at | Mach | wall s (threads) | peak MB | Nu hot | Nu cold | Tric (2000) | vs Tric | Fusegi (1991) | vs Fusegi | hot − cold | targets |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    // Per Ra, one series per model, gradient and kernel: (Ra, series, each point's resolution).
    let mut series: Vec<(Real, plot::Series, Vec<usize>)> = Vec::new();
    for v in &records {
        let (ra, n) = (number(v, "rayleigh"), number(v, "cells"));
        let model = v["model"].as_str().and_then(Model::parse).context("a record's model")?;
        let r = heated_cube::reference(folder, ra)?;
        let (hot, cold) = (number(v, "nusselt_hot"), number(v, "nusselt_cold"));
        let (error, balance) = heated_cube::errors(hot, cold, &r);
        let passes = |id: &str, value: Real| -> Result<bool> { Ok(checks.judge(id, value, String::new())?.pass) };
        let met = v["failure"].is_null()
            && v["steady_time"].is_number()
            && passes("nusselt", error.abs())?
            && passes("balance", balance)?;
        let steady = match (v["failure"].as_str(), v["steady_time"].as_f64()) {
            (Some(f), _) => format!("failed: {f}"),
            (None, Some(t)) => format!("{t:.3}"),
            (None, None) => format!("not by {:.2}", number(v, "time")),
        };
        writeln!(
            md,
            "| {ra:.0e} | {} | {}, h = {} dx | {n}³ | {} | {} | {steady} | {} | {} ({}) | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            model_label(model, v),
            v["kernel"].as_str().unwrap_or("?"),
            number(v, "smoothing_ratio"),
            count(v, "wall_ghosts"),
            count(v, "steps"),
            fixed(number(v, "mach"), 3),
            fixed(number(v, "wall_seconds"), 0),
            count(v, "threads"),
            fixed(number(v, "peak_resident_bytes") / 1e6, 0),
            fixed(hot, 4),
            fixed(cold, 4),
            r.tric,
            signed_percent(error),
            r.fusegi,
            signed_percent(hot / r.fusegi - 1.0),
            fixed(100.0 * balance, 2) + " %",
            if met { "met" } else { "not met" },
        )?;
        let label = format!(
            "{}, {} h = {} dx",
            model_label(model, v),
            v["kernel"].as_str().unwrap_or("?"),
            number(v, "smoothing_ratio")
        );
        // A run that failed measured nothing: it has no point on the chart.
        if !v["failure"].is_null() || !error.is_finite() {
            continue;
        }
        let point = (number(v, "wall_seconds"), error.abs().max(1e-4));
        match series.iter_mut().find(|(r, s, _)| *r == ra && s.label == label) {
            Some((_, s, cells)) => {
                s.points.push(point);
                cells.push(n as usize);
            }
            None => {
                let dashed = model == Model::EquationOfState;
                series.push((ra, plot::Series { label, points: vec![point], dashed }, vec![n as usize]));
            }
        }
    }
    let target_label = format!("target: {target}");
    let mut rayleighs: Vec<Real> = series.iter().map(|(ra, _, _)| *ra).collect();
    rayleighs.dedup();
    for &ra in &rayleighs {
        // Each series in the order of its resolutions, each point named by it.
        let (lines, notes): (Vec<plot::Series>, Vec<Vec<String>>) = series
            .iter()
            .filter(|(r, _, _)| *r == ra)
            .map(|(_, s, cells)| {
                let mut order: Vec<usize> = (0..cells.len()).collect();
                order.sort_by_key(|&k| cells[k]);
                let points = order.iter().map(|&k| s.points[k]).collect();
                let line = plot::Series { label: s.label.clone(), points, dashed: s.dashed };
                (line, order.iter().map(|&k| format!(" {}³", cells[k])).collect())
            })
            .unzip();
        let layout = plot::ChartLayout {
            log_x: true,
            log_y: true,
            legend: SeriesLabelPosition::LowerRight,
            notes: &notes,
            target: nusselt.at_most.map(|limit| (limit, target_label.as_str())),
        };
        let name = chart_name(ra);
        plot::line_chart_with(
            &dir.join(&name),
            &format!("Heated cube, Ra = {ra:.0e}: hot-wall Nu against Tric et al. (2000)"),
            "wall time (s) (threads and load as each run's row says)",
            "|Nu / Nu_Tric − 1|",
            &lines,
            &layout,
        )?;
        writeln!(md, "\n![Ra = {ra:.0e}: error against wall time]({name})")?;
    }
    md.push('\n');

    for v in &records {
        let run = record_run(v)?;
        for name in [picture_name(&run), view_name(&run)] {
            if dir.join(&name).exists() {
                writeln!(md, "![{name}]({name})")?;
            }
        }
    }
    let path = dir.join("cavity3d.md");
    std::fs::write(&path, md)?;
    println!("cavity3d report written to {}", path.display());
    Ok(())
}

/// The `cargo xtask verify` section: Ra = 1e4, both models, at `VERIFY_CELLS`³,
/// judged by the folder's checks with the tolerance that fits that resolution.
pub fn verify(report: &mut Report) -> Result<()> {
    println!("cube: the differentially heated cube, Ra = 1e4, both buoyancy models, {VERIFY_CELLS}³");
    let folder = report.case(heated_cube::FOLDER);
    let checks = folder.checks()?;
    let r = heated_cube::reference(&folder, 1e4)?;
    let mut body = format!(
        "\n## The differentially heated cube (Ra = 1e4, {VERIFY_CELLS}³)\n\n\
         `cases/vahl-davis-cube/vahl-davis-cube.toml` at {VERIFY_CELLS}³ (`cargo xtask cavity3d` runs the resolution \
         study). Hot-wall Nu against Tric et al. (2000) {}, Fusegi et al. (1991) {}:\n\n\
         | model | steps | wall s | Nu hot | Nu cold | vs Tric |\n|---|---|---|---|---|---|\n",
        r.tric, r.fusegi
    );
    // Both models side by side (bits do not depend on the threads a run gets).
    let outcomes = Model::BOTH
        .par_iter()
        .map(|&model| run(&folder, cube_run(1e4, model, VERIFY_CELLS, Gradient::Symmetric)?))
        .collect::<Result<Vec<_>>>()?;
    for (model, o) in Model::BOTH.into_iter().zip(outcomes) {
        report.extend(o.checks(&r, &checks, true))?;
        writeln!(
            body,
            "| {} | {} | {:.0} | {:.4} | {:.4} | {:+.2} % |",
            model.label(),
            o.steps,
            o.wall_seconds,
            o.nusselt_hot,
            o.nusselt_cold,
            100.0 * o.errors(&r).0
        )?;
        let (name, view) = (picture_name(&o.run), view_name(&o.run));
        picture(&o, &report.dir.join(&name))?;
        view_3d(&o, &report.dir.join(&view))?;
        writeln!(body, "\n![{name}]({name}) ![{view}]({view})\n")?;
    }
    report.body.push_str(&body);
    Ok(())
}
