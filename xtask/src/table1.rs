//! `cargo xtask table1`: the paper's Table 1 (Peacock & Holmes, section 3), twelve
//! runs of `cases/peacock-cavity.toml` with the temperature EOS of eq. 10, our
//! values beside the paper's, the trends the paper states, and the verdicts.
//!
//! Verdicts come from three documented measures (see [`verdict`]):
//! - clumping: the fraction of fluid particles whose nearest neighbour is closer
//!   than half the lattice spacing at the end;
//! - how far the flow has carried heat: the RMS difference, as a fraction of the
//!   wall temperature difference, between the run's temperature field at the end and
//!   a conduction-only run of the same box (same particles and kernel, nothing
//!   moving) — what the paper's temperature pictures show;
//! - whether that flow is convection: the mean flow (velocity averaged over 10 × 10
//!   spatial bins and the last 100 s), its circulation in the sense a hot left wall
//!   drives (up the hot wall, down the cold one) against its root-mean-square speed.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use plotters::prelude::*;
use sph_core::Real;
use sph_integrate::run::OnStep;
use sph_integrate::{Control, Diagnostics, Observer, Simulation};
use sph_setup::build_scene;

use crate::plot;
use crate::verify::load;

/// One of the paper's twelve configurations, with the paper's numbers.
#[derive(Clone, Debug)]
pub struct PaperRow {
    pub gamma: Real,
    /// c0² of eq. 10, Pa/°C.
    pub coefficient: Real,
    /// Largest |ρ − ρ0|/ρ0 over the run, %; the γ = 2 value is unreadable in the source.
    pub max_density_deviation: Option<Real>,
    /// |ρ − ρ0|/ρ0 at 500 s, %.
    pub end_density_deviation: Real,
    /// Largest speed at 500 s, m/s.
    pub end_max_speed: Real,
    pub convection: String,
    pub figure: String,
}

/// The paper's Table 1, from `cases/reference/paper_table1.tsv`.
pub fn paper_table() -> Result<Vec<PaperRow>> {
    let path = crate::workspace_root().join("cases/reference/paper_table1.tsv");
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let mut rows = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let f: Vec<&str> = line.split('\t').collect();
        anyhow::ensure!(f.len() == 7, "{}: expected 7 columns in `{line}`", path.display());
        let number = |s: &str| s.parse::<Real>().with_context(|| format!("{}: `{s}` is not a number", path.display()));
        rows.push(PaperRow {
            gamma: number(f[0])?,
            coefficient: number(f[1])?,
            max_density_deviation: if f[2] == "NA" { None } else { Some(number(f[2])?) },
            end_density_deviation: number(f[3])?,
            end_max_speed: number(f[4])?,
            convection: f[5].to_string(),
            figure: f[6].to_string(),
        });
    }
    anyhow::ensure!(rows.len() == 12, "{}: expected the paper's 12 rows, found {}", path.display(), rows.len());
    Ok(rows)
}

/// Bins per axis of the mean-flow average.
const BINS: usize = 10;
/// The mean flow averages over this last part of the run, s.
const MEAN_FLOW_WINDOW: Real = 100.0;
/// A particle whose nearest neighbour is closer than this fraction of dx counts as clumped.
const CLUMP_DISTANCE: Real = 0.5;

/// What one run measured.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub gamma: Real,
    pub coefficient: Real,
    pub status: String,
    pub time: Real,
    pub steps: u64,
    pub particles: usize,
    pub wall_seconds: Real,
    /// Largest |ρ − ρ0|/ρ0 over all particles and steps, %.
    pub max_density_deviation: Real,
    /// Largest |ρ − ρ0|/ρ0 at the end, %.
    pub end_density_deviation: Real,
    /// Largest speed at the end, m/s.
    pub end_max_speed: Real,
    /// Largest and RMS bin speed of the mean flow, m/s.
    pub mean_flow_max: Real,
    pub mean_flow_rms: Real,
    /// Mean tangential speed of the mean flow about the box centre, positive in the
    /// hot-wall-rises sense, m/s.
    pub circulation: Real,
    /// Fraction of particles with a neighbour closer than 0.5 dx at the end.
    pub clumped_fraction: Real,
    /// RMS difference between the temperature at the end and that of a conduction-only
    /// run of the same box, over the wall temperature difference.
    pub thermal_departure: Real,
    /// Closest pair at the end / dx.
    pub min_spacing_ratio: Real,
    /// Deepest excursion of a particle beyond a wall face over the run / dx.
    pub wall_penetration: Real,
    /// Hot- and cold-wall Nusselt numbers at the end (heat into the fluid positive).
    pub nusselt_hot: Real,
    /// The hot-wall Nusselt number of the conduction-only run at the end.
    pub nusselt_conduction: Real,
    pub nusselt_cold: Real,
    pub verdict: String,
    pub diagnostics: Vec<Diagnostics>,
    /// The run's MCAP file, which the pictures replay.
    pub output: Option<PathBuf>,
}

impl Outcome {
    /// Circulation / RMS mean-flow speed: near 1 for one coherent cell, near 0 for noise.
    pub fn coherence(&self) -> Real {
        if self.mean_flow_rms > 0.0 { self.circulation / self.mean_flow_rms } else { 0.0 }
    }
}

/// Runs the cavity at (γ, c0²) with extra `--set` overrides; with `output`, the run
/// is written there as an MCAP file (ten frames), which the pictures are drawn from.
pub fn run_config(gamma: Real, coefficient: Real, overrides: &[String], output: Option<&Path>) -> Result<Outcome> {
    let mut all = vec![
        format!("fluid.equation_of_state.gamma={gamma}"),
        format!("fluid.equation_of_state.coefficient={coefficient}"),
    ];
    all.extend_from_slice(overrides);
    let case = load("peacock-cavity.toml", &all)?;
    let scene = build_scene::<2>(&case, "cases/peacock-cavity.toml")?;
    let mut sim = Simulation::<2>::new(scene);
    let end = sim.scene().time.end;
    let mut writer = match output {
        Some(path) => {
            let meta = sph_io::RunMetadata {
                case_name: sim.scene().name.clone(),
                case_file: "cases/peacock-cavity.toml".into(),
                case_toml: case.resolved_toml.clone(),
                threads: rayon::current_num_threads(),
                dimension: 2,
                spacing: sim.scene().spacing,
                temperature_range: (40.0, 80.0),
                resumed_from: None,
            };
            let mut w = sph_io::RunWriter::create(path, &meta)?;
            w.set_frame_interval(end / 10.0);
            Some(w)
        }
        None => None,
    };
    let (min, max) = (sim.scene().domain_min, sim.scene().domain_max);
    let rho0: Vec<Real> = sim.scene().materials.iter().map(|m| m.density).collect();
    let mut max_deviation: Real = 0.0;
    let mut penetration: Real = 0.0;
    let mut sums = vec![(0.0, 0.0, 0.0); BINS * BINS];
    let started = Instant::now();
    let mut last_time = 0.0;
    let mut measure = OnStep(|s: &Simulation<2>, _: Option<&Diagnostics>| {
        let f = s.fluid().expect("a fluid case");
        let p = &s.particles();
        let dt = s.time - last_time;
        last_time = s.time;
        for i in 0..s.scene().material_count {
            max_deviation = max_deviation.max((f.density[i] / rho0[p.material[i] as usize] - 1.0).abs());
        }
        penetration = penetration.max(s.wall_penetration());
        if s.time > end - MEAN_FLOW_WINDOW {
            for i in 0..s.scene().material_count {
                let x = p.position[i];
                let bin = |a: usize| (((x[a] - min[a]) / (max[a] - min[a]) * BINS as Real) as usize).min(BINS - 1);
                let cell = &mut sums[bin(1) * BINS + bin(0)];
                cell.0 += s.particles().velocity[i].x * dt;
                cell.1 += s.particles().velocity[i].y * dt;
                cell.2 += dt;
            }
        }
        Control::Continue
    });
    let mut observers: Vec<&mut dyn Observer<2>> = vec![&mut measure];
    if let Some(w) = writer.as_mut() {
        observers.insert(0, w);
    }
    sim.run(&mut observers).map_err(|e| anyhow::anyhow!("{e}"))?;
    drop(observers);
    let wall_seconds = started.elapsed().as_secs_f64();
    let output = match writer {
        Some(w) => Some(w.finish()?),
        None => None,
    };
    let f = sim.fluid().expect("a fluid case");
    let mc = sim.scene().material_count;
    let p = &sim.particles();
    let end_deviation = (0..mc).map(|i| (f.density[i] / rho0[p.material[i] as usize] - 1.0).abs()).fold(0.0, Real::max);
    // Mean flow and its circulation about the centre.
    let centre = (min + max) * 0.5;
    let (mut speed2, mut speed_max, mut moment, mut arm, mut bins) = (0.0, 0.0 as Real, 0.0, 0.0, 0);
    for (b, &(u, v, weight)) in sums.iter().enumerate() {
        if weight <= 0.0 {
            continue;
        }
        let (u, v) = (u / weight, v / weight);
        let x = min.x + (b % BINS) as Real * (max.x - min.x) / BINS as Real + 0.5 * (max.x - min.x) / BINS as Real;
        let y = min.y + (b / BINS) as Real * (max.y - min.y) / BINS as Real + 0.5 * (max.y - min.y) / BINS as Real;
        let (rx, ry) = (x - centre.x, y - centre.y);
        // Hot wall at x_min: up the hot wall, down the cold one is clockwise, (r × u)_z < 0.
        moment -= rx * v - ry * u;
        arm += (rx * rx + ry * ry).sqrt();
        speed2 += u * u + v * v;
        speed_max = speed_max.max((u * u + v * v).sqrt());
        bins += 1;
    }
    let nearest = f.nearest_distance.clone();
    let clumped = nearest.iter().filter(|&&d| d < CLUMP_DISTANCE * sim.scene().spacing).count();
    let last = sim.diagnostics.last().cloned().expect("a final record");
    // The conduction-only run of the same box, sampled where the fluid particles ended.
    let mut still = case.clone();
    still.fluid = None;
    let mut conduction = Simulation::<2>::new(build_scene::<2>(&still, "cases/peacock-cavity.toml")?);
    crate::verify::run_to(&mut conduction, sim.time)?;
    let walls: Vec<Real> = sim.scene().face_temperature.iter().flatten().copied().collect();
    let spread = walls.iter().copied().fold(Real::NEG_INFINITY, Real::max)
        - walls.iter().copied().fold(Real::INFINITY, Real::min);
    anyhow::ensure!(spread > 0.0, "the cavity needs walls at two different temperatures");
    let mut sum2 = 0.0;
    for i in 0..mc {
        let reference = conduction.sample_temperature(&p.position[i]).unwrap_or(p.temperature[i]);
        sum2 += (p.temperature[i] - reference).powi(2);
    }
    let thermal_departure = (sum2 / mc as Real).sqrt() / spread;
    let nusselt_conduction = conduction.diagnostics().nusselt.get("x_min").copied().unwrap_or(Real::NAN);
    let nusselt = |face: &str| last.nusselt.get(face).copied().unwrap_or(Real::NAN);
    let mut outcome = Outcome {
        gamma,
        coefficient,
        status: sim.status.word().to_string(),
        time: sim.time,
        steps: sim.step_count,
        particles: mc,
        wall_seconds,
        max_density_deviation: 100.0 * max_deviation,
        end_density_deviation: 100.0 * end_deviation,
        end_max_speed: sim.max_speed(),
        mean_flow_max: speed_max,
        mean_flow_rms: if bins > 0 { (speed2 / bins as Real).sqrt() } else { 0.0 },
        circulation: if arm > 0.0 { moment / arm } else { 0.0 },
        clumped_fraction: clumped as Real / mc as Real,
        thermal_departure,
        min_spacing_ratio: last.min_spacing_ratio.unwrap_or(Real::NAN),
        wall_penetration: penetration / sim.scene().spacing,
        nusselt_hot: nusselt("x_min"),
        nusselt_conduction,
        nusselt_cold: nusselt("x_max"),
        verdict: String::new(),
        diagnostics: sim.diagnostics.clone(),
        output,
    };
    outcome.verdict =
        if sim.status.is_completed() { verdict(&outcome) } else { format!("failed: {}", sim.status.describe()) };
    Ok(outcome)
}

/// The verdict, in the paper's words, from three measures (module docs):
/// - "clump" if more than 5 % of particles have a neighbour closer than 0.5 dx,
///   ", minor clumping" appended if more than 0.5 % do (fixed before any run);
/// - "no" convection unless the mean flow turns the way the walls drive it, with
///   coherence κ = circulation / RMS speed of the mean flow ≥ 0.5 (1 for a single
///   cell, about 0 for noise, whose bins point every way);
/// - otherwise by the thermal departure D from the conduction-only field, in steps
///   of 2 from D = 0.1 (a tenth of the wall temperature difference, RMS): "yes" for
///   D ≥ 0.1, "minor" for 0.05 ≤ D < 0.1, "restricted" for 0.025 ≤ D < 0.05, "no"
///   below. These three thresholds were set after a first look at the sweep.
pub fn verdict(o: &Outcome) -> String {
    if o.clumped_fraction > 0.05 {
        return "clump".into();
    }
    let d = o.thermal_departure;
    let convection = if o.coherence() < 0.5 {
        "no"
    } else if d >= 0.1 {
        "yes"
    } else if d >= 0.05 {
        "minor"
    } else if d >= 0.025 {
        "restricted"
    } else {
        "no"
    };
    if o.clumped_fraction > 0.005 { format!("{convection}, minor clumping") } else { convection.to_string() }
}

/// Picture of the temperature field at the end, like the paper's Figures 2 and 3.
fn title(o: &Outcome) -> String {
    format!("γ = {}, c0² = {} Pa/°C, t = {:.0} s", o.gamma, o.coefficient, o.time)
}

/// The pictures are drawn from each run's MCAP file, by the same path as
/// `sph-cli replay FILE --png OUT` (its last frame, fluid only, 40-80 °C).
pub fn pictures(outcomes: &[Outcome], dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let mut frames = Vec::new();
    for o in outcomes {
        let Some(run) = &o.output else { continue };
        let file = sph_io::RunFile::open(run)?;
        let last = file.frame_times().len().checked_sub(1).context("a run file without frames")?;
        let style = sph_io::picture::FrameStyle {
            field: "temperature".into(),
            range: Some((40.0, 80.0)),
            walls: false,
            spacing: file.metadata_number("spacing").context("the run file names its spacing")?,
            title: title(o),
        };
        frames.push((file.particle_frame(last)?, style));
    }
    for (o, (frame, style)) in outcomes.iter().zip(&frames) {
        let path = dir.join(format!("table1-gamma{}-c{}.png", o.gamma, o.coefficient));
        sph_io::picture::frame_picture(&path, frame, style, (760, 640))?;
        files.push(path);
    }
    // Histories from the diagnostics records.
    let series = |pick: fn(&Diagnostics) -> Option<Real>| -> Vec<plot::Series> {
        outcomes
            .iter()
            .map(|o| plot::Series {
                label: format!("γ = {}, c0² = {}", o.gamma, o.coefficient),
                points: o.diagnostics.iter().filter_map(|d| pick(d).map(|v| (d.time, v))).collect(),
                dashed: o.coefficient != 0.01,
            })
            .collect()
    };
    let history = dir.join("table1-density-history.png");
    plot::line_chart(
        &history,
        "Largest density deviation (ρ − ρ0)/ρ0 over time",
        "t (s)",
        "(ρ − ρ0)/ρ0",
        &series(|d| d.density_deviation_max),
        false,
        false,
    )?;
    files.push(history);
    let history = dir.join("table1-nusselt-history.png");
    plot::line_chart(
        &history,
        "Hot-wall Nusselt number over time",
        "t (s)",
        "Nu (hot wall)",
        &series(|d| d.nusselt.get("x_min").copied()),
        false,
        true,
    )?;
    files.push(history);
    let sheet = dir.join("table1-contact-sheet.png");
    let columns = 4;
    let rows = outcomes.len().div_ceil(columns);
    let root = BitMapBackend::new(&sheet, (columns as u32 * 480, rows as u32 * 400)).into_drawing_area();
    root.fill(&WHITE)?;
    for (panel, (frame, style)) in root.split_evenly((rows, columns)).iter().zip(&frames) {
        sph_io::picture::draw_frame(panel, frame, style)?;
    }
    root.present().with_context(|| format!("writing {}", sheet.display()))?;
    drop(root);
    files.push(sheet);
    Ok(files)
}

/// Rounds to 3 significant figures for the snapshot.
pub fn sig3(v: Real) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = 2 - v.abs().log10().floor() as i32;
    let scale = 10f64.powi(digits);
    let rounded = (v * scale).round() / scale;
    if digits > 0 { format!("{rounded:.*}", digits as usize) } else { format!("{rounded:.0}") }
}

/// The markdown table: ours beside the paper's.
pub fn table(outcomes: &[Outcome], paper: &[PaperRow]) -> String {
    let mut t = String::from(
        "| γ | c0² | max ρ dev % (ours / paper) | 500 s ρ dev % | 500 s max speed m/s | mean-flow speed m/s (max / rms) | \
         circulation m/s | coherence | thermal departure | clumped | closest pair / dx | hot-wall Nu (conduction only) | \
         convection (ours / paper) | paper figure | steps | wall s |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (o, r) in outcomes.iter().zip(paper) {
        let _ = writeln!(
            t,
            "| {} | {} | {} / {} | {} / {} | {} / {} | {} / {} | {} | {:.2} | {:.3} | {:.1} % | {:.2} | {:.2} ({:.2}) | {} / {} | {} | {} | {:.1} |",
            o.gamma,
            o.coefficient,
            sig3(o.max_density_deviation),
            r.max_density_deviation.map_or("n/a".into(), sig3),
            sig3(o.end_density_deviation),
            sig3(r.end_density_deviation),
            sig3(o.end_max_speed),
            sig3(r.end_max_speed),
            sig3(o.mean_flow_max),
            sig3(o.mean_flow_rms),
            sig3(o.circulation),
            o.coherence(),
            o.thermal_departure,
            100.0 * o.clumped_fraction,
            o.min_spacing_ratio,
            o.nusselt_hot,
            o.nusselt_conduction,
            o.verdict,
            r.convection,
            r.figure,
            o.steps,
            o.wall_seconds
        );
    }
    t
}

/// The snapshot text: our Table 1 rounded to 3 significant figures, verdicts verbatim.
pub fn snapshot(outcomes: &[Outcome], label: &str) -> String {
    let mut t = format!(
        "{label}\ngamma\tc0_squared\tmax_density_deviation_pct\tdensity_deviation_end_pct\tmax_speed_end\t\
         mean_flow_max\tcoherence\tthermal_departure\tclumped_pct\tstatus\tverdict\n"
    );
    for o in outcomes {
        let _ = writeln!(
            t,
            "{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}",
            o.gamma,
            o.coefficient,
            sig3(o.max_density_deviation),
            sig3(o.end_density_deviation),
            sig3(o.end_max_speed),
            sig3(o.mean_flow_max),
            sig3(o.coherence()),
            sig3(o.thermal_departure),
            sig3(100.0 * o.clumped_fraction),
            o.status,
            o.verdict
        );
    }
    t
}

/// Kendall's rank correlation τ of the pairs (ties count zero).
pub fn kendall_tau(points: &[(Real, Real)]) -> Real {
    let n = points.len();
    let mut score = 0.0;
    for a in 0..n {
        for b in a + 1..n {
            let s = (points[b].0 - points[a].0).signum() * (points[b].1 - points[a].1).signum();
            score += if s.is_nan() { 0.0 } else { s };
        }
    }
    if n < 2 { 0.0 } else { score / (n * (n - 1) / 2) as Real }
}

/// A trend the paper states, checked on our table.
pub struct Trend {
    pub claim: String,
    pub measured: String,
    pub pass: bool,
}

/// The paper's trends (section 3): raising γ lowers compression and speed; raising
/// c0² lowers compression and restricts convection, none at c0² = 1. "Lowers" means a
/// Kendall rank correlation τ ≤ −0.6 over the rows (a strong monotone trend that
/// still allows one inversion among neighbours, as the paper's own γ = 7, 8 rows have).
pub fn trends(outcomes: &[Outcome]) -> Vec<Trend> {
    let gamma_rows: Vec<&Outcome> = outcomes.iter().filter(|o| o.coefficient == 0.01).collect();
    let c_rows: Vec<&Outcome> = outcomes.iter().filter(|o| o.gamma == 1.0).collect();
    let mut list = Vec::new();
    let mut falls = |claim: &str, rows: &[&Outcome], x: fn(&Outcome) -> Real, y: fn(&Outcome) -> Real| {
        let tau = kendall_tau(&rows.iter().map(|o| (x(o), y(o))).collect::<Vec<_>>());
        list.push(Trend {
            claim: claim.to_string(),
            measured: format!("τ = {tau:.2} over {} rows", rows.len()),
            pass: rows.len() >= 3 && tau <= -0.6,
        });
    };
    falls("raising γ lowers the largest compression", &gamma_rows, |o| o.gamma, |o| o.max_density_deviation);
    falls("raising γ lowers the compression at 500 s", &gamma_rows, |o| o.gamma, |o| o.end_density_deviation);
    falls("raising γ lowers the speed at 500 s", &gamma_rows, |o| o.gamma, |o| o.end_max_speed);
    falls("raising c0² lowers the largest compression", &c_rows, |o| o.coefficient, |o| o.max_density_deviation);
    falls(
        "raising c0² restricts convection (thermal departure falls)",
        &c_rows,
        |o| o.coefficient,
        |o| o.thermal_departure,
    );
    if let Some(top) = c_rows.iter().find(|o| o.coefficient == 1.0) {
        list.push(Trend {
            claim: "no convection at c0² = 1".into(),
            measured: format!("verdict `{}`", top.verdict),
            pass: top.verdict.starts_with("no"),
        });
    }
    list
}

/// `cargo xtask table1 --convergence`: two rows of the table at 20², 40², 60² and 80²
/// particles, to choose the default resolution.
pub fn convergence(dir: &Path) -> Result<i32> {
    std::fs::create_dir_all(dir)?;
    let mut text = String::from(
        "# Table 1: resolution study\n\n| γ | c0² | particles | max ρ dev % | 500 s ρ dev % | 500 s max speed m/s | \
         mean-flow max m/s | thermal departure | hot-wall Nu | verdict | wall s |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (gamma, coefficient) in [(3.0, 0.01), (1.0, 0.1)] {
        for spacing in [0.05, 0.025, 1.0 / 60.0, 0.0125] {
            let o = run_config(gamma, coefficient, &[format!("resolution.spacing={spacing}")], None)?;
            let line = format!(
                "| {gamma} | {coefficient} | {} | {} | {} | {} | {} | {:.3} | {:.2} | {} | {:.0} |",
                o.particles,
                sig3(o.max_density_deviation),
                sig3(o.end_density_deviation),
                sig3(o.end_max_speed),
                sig3(o.mean_flow_max),
                o.thermal_departure,
                o.nusselt_hot,
                o.verdict,
                o.wall_seconds
            );
            println!("{line}");
            text.push_str(&line);
            text.push('\n');
        }
    }
    std::fs::write(dir.join("table1-convergence.md"), &text)?;
    println!("report: {}", dir.join("table1-convergence.md").display());
    Ok(0)
}

/// The snapshot files live beside this source file.
fn snapshot_settings() -> insta::Settings {
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path(crate::workspace_root().join("xtask/snapshots"));
    settings.set_prepend_module_to_snapshot(false);
    settings
}

/// `cargo xtask table1 [--out DIR] [--set KEY=VALUE]... [--config GAMMA,C0SQ]... [--check]`.
pub fn main(dir: &Path, overrides: &[String], configs: &[(Real, Real)], check: bool) -> Result<i32> {
    std::fs::create_dir_all(dir)?;
    plot::register_font()?;
    let paper: Vec<PaperRow> = paper_table()?
        .into_iter()
        .filter(|r| configs.is_empty() || configs.iter().any(|&(g, c)| g == r.gamma && c == r.coefficient))
        .collect();
    let mut outcomes = Vec::new();
    let started = Instant::now();
    for r in &paper {
        let run = dir.join(format!("table1-gamma{}-c{}.mcap", r.gamma, r.coefficient));
        let o = run_config(r.gamma, r.coefficient, overrides, Some(&run))?;
        println!(
            "γ = {}, c0² = {}: {} at t = {:.1} s, {} steps, {:.1} s; max ρ dev {:.1} % (paper {}), 500 s {:.1} % (paper {}), \
             max speed {:.2e} (paper {:.2e}), mean flow {:.2e}, coherence {:.2}, clumped {:.2} %, thermal departure {:.4}, \
             Nu hot {:.2} cold {:.2}, deepest wall excursion {:.2} dx: {} (paper: {})",
            o.gamma,
            o.coefficient,
            o.status,
            o.time,
            o.steps,
            o.wall_seconds,
            o.max_density_deviation,
            r.max_density_deviation.map_or("n/a".into(), |v| format!("{v}")),
            o.end_density_deviation,
            r.end_density_deviation,
            o.end_max_speed,
            r.end_max_speed,
            o.mean_flow_max,
            o.coherence(),
            100.0 * o.clumped_fraction,
            o.thermal_departure,
            o.nusselt_hot,
            o.nusselt_cold,
            o.wall_penetration,
            o.verdict,
            r.convection
        );
        outcomes.push(o);
    }
    let total = started.elapsed().as_secs_f64();
    pictures(&outcomes, dir)?;
    let trend_list = trends(&outcomes);
    let mut text = format!(
        "# Table 1 of Peacock & Holmes, reproduced\n\n`cargo xtask table1`{}: {} runs of `cases/peacock-cavity.toml` \
         ({} particles each) in {total:.0} s on {} thread(s). Paper values after the slash; \
         deviations are |ρ − ρ0|/ρ0 over all particles.\n\n{}\n## Trends the paper states\n\n\
         | claim | measured | reproduced |\n|---|---|---|\n",
        if overrides.is_empty() { String::new() } else { format!(" with `--set {}`", overrides.join(" --set ")) },
        outcomes.len(),
        outcomes.first().map_or(0, |o| o.particles),
        rayon::current_num_threads(),
        table(&outcomes, &paper)
    );
    for t in &trend_list {
        let _ = writeln!(text, "| {} | {} | {} |", t.claim, t.measured, if t.pass { "yes" } else { "**no**" });
    }
    let _ = writeln!(
        text,
        "\n## Wall contact\n\nDeepest excursion of any particle past a wall face over each run, in dx \
         (a run stops as `left_domain` past 0.5 dx, the first ghost layer):\n"
    );
    for o in &outcomes {
        let _ = writeln!(text, "- γ = {}, c0² = {}: {:.2} dx", o.gamma, o.coefficient, o.wall_penetration);
    }
    let _ = writeln!(
        text,
        "\n![contact sheet](table1-contact-sheet.png)\n\n![density](table1-density-history.png)\n\n\
         ![Nusselt](table1-nusselt-history.png)\n"
    );
    std::fs::write(dir.join("table1.md"), &text)?;
    println!("report: {}", dir.join("table1.md").display());
    for t in &trend_list {
        println!("trend: {}: {} ({})", t.claim, t.measured, if t.pass { "reproduced" } else { "NOT reproduced" });
    }
    if check {
        anyhow::ensure!(
            overrides.is_empty() && configs.is_empty(),
            "--check compares the full default sweep; drop --set and --config"
        );
        let snap = snapshot(&outcomes, "Table 1, cases/peacock-cavity.toml as shipped (60 x 60 particles), 500 s");
        let matched = std::panic::catch_unwind(|| {
            snapshot_settings().bind(|| insta::assert_snapshot!("table1_full", snap));
        });
        if matched.is_err() {
            eprintln!(
                "the Table 1 snapshot changed: review with `cargo insta review` or rerun with INSTA_UPDATE=always"
            );
            return Ok(1);
        }
        println!("snapshot xtask/snapshots/table1_full.snap matches");
    }
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kendall_tau_and_rounding() {
        assert_eq!(kendall_tau(&[(1.0, 3.0), (2.0, 2.0), (3.0, 1.0)]), -1.0);
        assert_eq!(kendall_tau(&[(1.0, 1.0), (2.0, 3.0), (3.0, 2.0)]), 1.0 / 3.0);
        assert_eq!(sig3(241.86), "242");
        assert_eq!(sig3(0.0161349), "0.0161");
        assert_eq!(sig3(1.0), "1.00");
    }

    /// The reduced sweep, locked: all twelve configurations on a 20 × 20 lattice (the
    /// full 60 × 60 sweep runs in `.ci/run` through `cargo xtask table1 --check`).
    #[test]
    fn reduced_table1_matches_snapshot() {
        let rows = paper_table().unwrap();
        let reduced = ["resolution.spacing=0.05".to_string()];
        let outcomes: Vec<Outcome> =
            rows.iter().map(|r| run_config(r.gamma, r.coefficient, &reduced, None).unwrap()).collect();
        for o in &outcomes {
            assert_eq!(o.status, "completed", "γ = {}, c0² = {}: {}", o.gamma, o.coefficient, o.verdict);
        }
        let snap = snapshot(&outcomes, "Table 1, REDUCED: 20 x 20 particles (spacing 0.05 m), 500 s");
        snapshot_settings().bind(|| insta::assert_snapshot!("table1_reduced", snap));
    }
}
