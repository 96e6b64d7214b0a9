//! `cargo xtask table1`: the paper's Table 1 (Peacock & Holmes, section 3), twelve
//! runs of `cases/peacock-cavity/peacock-cavity.toml` with the temperature EOS of
//! eq. 10, our values beside the paper's, the trends the paper states, and the
//! verdicts: the sweep, its pictures (replayed from each run's MCAP file), its report
//! and its insta snapshot. The runs, their measures and the verdicts are
//! `sph_verification::cases::peacock`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use plotters::prelude::*;
use rayon::prelude::*;
use sph_core::Real;
use sph_integrate::{Diagnostics, Observer};
use sph_verification::CaseFolder;
use sph_verification::cases::peacock::{self, Outcome, PaperRow, trends};

use crate::plot;

/// Runs the cavity at (γ, c0²) with `extra` overrides; with `output`, the run is written
/// there as an MCAP file (ten frames), which the pictures are drawn from.
pub fn run_config(
    folder: &CaseFolder,
    gamma: Real,
    coefficient: Real,
    extra: &[String],
    output: Option<&Path>,
) -> Result<Outcome> {
    let Some(path) = output else { return peacock::run(folder, gamma, coefficient, extra, &mut []) };
    let case = folder.load(&peacock::overrides(gamma, coefficient, extra))?;
    let meta = sph_io::RunMetadata {
        case_name: case.case.name.clone(),
        case_file: folder.case_file().display().to_string(),
        case_toml: case.resolved_toml.clone(),
        threads: rayon::current_num_threads(),
        ranks: 1,
        dimension: 2,
        spacing: case.resolution.spacing,
        temperature_range: (40.0, 80.0),
        resumed_from: None,
        wall_ghosts: false,
    };
    let mut writer = sph_io::RunWriter::create(path, &meta)?;
    writer.set_frame_interval(case.time.end / 10.0);
    let outcome = peacock::run(folder, gamma, coefficient, extra, &mut [&mut writer as &mut dyn Observer<2>])?;
    writer.finish()?;
    Ok(outcome)
}

/// Picture of the temperature field at the end, like the paper's Figures 2 and 3.
fn title(o: &Outcome) -> String {
    format!("γ = {}, c0² = {} Pa/°C, t = {:.0} s", o.gamma, o.coefficient, o.time)
}

/// The pictures are drawn from each run's MCAP file, by the same path as
/// `sph-cli replay FILE --png OUT` (its last frame, fluid only, 40-80 °C).
pub fn pictures(outcomes: &[Outcome], runs: &[PathBuf], dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let mut frames = Vec::new();
    for (o, run) in outcomes.iter().zip(runs) {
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
            sig3(o.mean_flow.max),
            sig3(o.mean_flow.rms),
            sig3(o.mean_flow.circulation),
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
            sig3(o.mean_flow.max),
            sig3(o.coherence()),
            sig3(o.thermal_departure),
            sig3(100.0 * o.clumped_fraction),
            o.status,
            o.verdict
        );
    }
    t
}

/// `cargo xtask table1 --convergence`: two rows of the table at 20², 40², 60² and 80²
/// particles, to choose the default resolution.
pub fn convergence(root: &Path, dir: &Path) -> Result<i32> {
    std::fs::create_dir_all(dir)?;
    let folder = CaseFolder::new(root, peacock::FOLDER);
    let mut text = String::from(
        "# Table 1: resolution study\n\n| γ | c0² | particles | max ρ dev % | 500 s ρ dev % | 500 s max speed m/s | \
         mean-flow max m/s | thermal departure | hot-wall Nu | verdict | wall s |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (gamma, coefficient) in [(3.0, 0.01), (1.0, 0.1)] {
        for spacing in [0.05, 0.025, 1.0 / 60.0, 0.0125] {
            let o = run_config(&folder, gamma, coefficient, &[format!("resolution.spacing={spacing}")], None)?;
            let line = format!(
                "| {gamma} | {coefficient} | {} | {} | {} | {} | {} | {:.3} | {:.2} | {} | {:.0} |",
                o.particles,
                sig3(o.max_density_deviation),
                sig3(o.end_density_deviation),
                sig3(o.end_max_speed),
                sig3(o.mean_flow.max),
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

/// The line `cargo xtask table1` prints as a row finishes.
fn row_line(o: &Outcome, r: &PaperRow) -> String {
    format!(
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
        o.mean_flow.max,
        o.coherence(),
        100.0 * o.clumped_fraction,
        o.thermal_departure,
        o.nusselt_hot,
        o.nusselt_cold,
        o.wall_penetration,
        o.verdict,
        r.convection
    )
}

/// `cargo xtask table1 [--out DIR] [--set KEY=VALUE]... [--config GAMMA,C0SQ]... [--check]`.
pub fn main(root: &Path, dir: &Path, overrides: &[String], configs: &[(Real, Real)], check: bool) -> Result<i32> {
    std::fs::create_dir_all(dir)?;
    plot::register_font()?;
    let folder = CaseFolder::new(root, peacock::FOLDER);
    let paper: Vec<PaperRow> = peacock::paper_table(&folder)?
        .into_iter()
        .filter(|r| configs.is_empty() || configs.iter().any(|&(g, c)| g == r.gamma && c == r.coefficient))
        .collect();
    let started = Instant::now();
    let runs: Vec<PathBuf> =
        paper.iter().map(|r| dir.join(format!("table1-gamma{}-c{}.mcap", r.gamma, r.coefficient))).collect();
    // The rows run side by side on the one pool: a run's bits do not depend on the
    // threads it gets, and two small runs keep 2 cores busier than one (about 10 %
    // off the sweep); each row's wall time is then its share of the machine.
    let outcomes = paper
        .par_iter()
        .zip(&runs)
        .map(|(r, run)| {
            let o = run_config(&folder, r.gamma, r.coefficient, overrides, Some(run))?;
            println!("{}", row_line(&o, r));
            Ok(o)
        })
        .collect::<Result<Vec<Outcome>>>()?;
    let total = started.elapsed().as_secs_f64();
    pictures(&outcomes, &runs, dir)?;
    let trend_list = trends(&outcomes);
    let mut text = format!(
        "# Table 1 of Peacock & Holmes, reproduced\n\n`cargo xtask table1`{}: {} runs of `cases/peacock-cavity/peacock-cavity.toml` \
         ({} particles each) in {total:.0} s on {} thread(s), the rows side by side. Paper values after the slash; \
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
        // The label is the snapshot's first line, kept as locked (the case file has since
        // moved into cases/peacock-cavity/).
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
    fn rounding_to_three_figures() {
        assert_eq!(sig3(241.86), "242");
        assert_eq!(sig3(0.0161349), "0.0161");
        assert_eq!(sig3(1.0), "1.00");
    }

    /// The reduced sweep, locked: all twelve configurations on a 20 × 20 lattice (the
    /// full 60 × 60 sweep runs in `.ci/run` through `cargo xtask table1 --check`).
    #[test]
    fn reduced_table1_matches_snapshot() {
        let folder = CaseFolder::new(&crate::workspace_root(), peacock::FOLDER);
        let rows = peacock::paper_table(&folder).unwrap();
        let reduced = ["resolution.spacing=0.05".to_string()];
        let outcomes: Vec<Outcome> =
            rows.iter().map(|r| run_config(&folder, r.gamma, r.coefficient, &reduced, None).unwrap()).collect();
        for o in &outcomes {
            assert_eq!(o.status, "completed", "γ = {}, c0² = {}: {}", o.gamma, o.coefficient, o.verdict);
        }
        let snap = snapshot(&outcomes, "Table 1, REDUCED: 20 x 20 particles (spacing 0.05 m), 500 s");
        snapshot_settings().bind(|| insta::assert_snapshot!("table1_reduced", snap));
    }
}
