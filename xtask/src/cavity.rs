//! `cargo xtask cavity`: the differentially heated square cavity of de Vahl Davis
//! (1983) with both buoyancy models, against the folder's de Vahl Davis table: the
//! study's schedule, its report and pictures, `--merge`, and the `cargo xtask verify`
//! section. The case's parameterisation, the run and its measures are
//! `sph_verification::cases::de_vahl_davis`; the tolerances are the folder's checks.
//!
//! Knobs for studies: `CAVITY_EXPANSION` sets β ΔT (default 0.1), `CAVITY_SET` adds
//! `;`-separated `KEY=VALUE` overrides to every run.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use plotters::prelude::*;
use rayon::prelude::*;
use sph_core::Real;
use sph_integrate::run::OnStep;
use sph_integrate::{Control, Diagnostics, Simulation};
use sph_verification::CaseFolder;
use sph_verification::cases::de_vahl_davis::{
    self, BOUSSINESQ_COMPRESSION, CavityRun, EOS_COMPRESSION, Gradient, Model, Outcome, PRANDTL, RENORMALISED_SHIFTING,
    RENORMALISED_SMOOTHING_RATIO, Reference, SMOOTHING_RATIO, STEADY_KINETIC_TOLERANCE, STEADY_TOLERANCE,
    STEADY_WINDOW,
};

use crate::plot;
use crate::report::Report;

/// Particles per side in `cargo xtask verify` (CI).
pub const VERIFY_CELLS: usize = 40;

/// β ΔT of this study: `CAVITY_EXPANSION`, else the case's default.
fn expansion() -> Real {
    std::env::var("CAVITY_EXPANSION").ok().and_then(|v| v.parse().ok()).unwrap_or(de_vahl_davis::EXPANSION)
}

/// Extra `KEY=VALUE` overrides of every run: `CAVITY_SET`, `;`-separated.
fn extra_overrides() -> Vec<String> {
    env_overrides("CAVITY_SET")
}

/// `KEY=VALUE` overrides from the `;`-separated environment variable `name` (none if unset).
pub fn env_overrides(name: &str) -> Vec<String> {
    std::env::var(name)
        .map(|extra| extra.split(';').filter(|s| !s.trim().is_empty()).map(String::from).collect())
        .unwrap_or_default()
}

/// Runs one cavity of the study, with a progress line every tenth of its end time (the
/// Ra = 1e5 runs take an hour or more).
pub fn run(folder: &CaseFolder, rayleigh: Real, model: Model, cells: usize, gradient: Gradient) -> Result<Outcome> {
    let run = CavityRun { expansion: expansion(), gradient, ..CavityRun::new(rayleigh, model, cells) };
    let label = format!("Ra = {rayleigh:e}, {}, {cells}²", run.label());
    let mut progress = progress::<2>(label, run.end_time());
    de_vahl_davis::run(folder, run, &extra_overrides(), &mut [&mut progress])
}

/// An observer printing a progress line (the run's `label`, time, step, hot-wall Nu,
/// wall seconds) every tenth of `end` (diffusion times): the long cavity runs take an
/// hour or more, and verify runs several side by side.
pub fn progress<const D: usize>(
    label: String,
    end: Real,
) -> OnStep<impl FnMut(&Simulation<D>, Option<&Diagnostics>) -> Control> {
    let started = Instant::now();
    let tenth = 0.1 * end;
    let mut next = tenth;
    OnStep(move |s: &Simulation<D>, _: Option<&Diagnostics>| {
        if s.step_count.is_multiple_of(200) && s.time >= next && !s.finished() {
            let nusselt = s.diagnostics.last().and_then(|d| d.nusselt.get("x_min").copied()).unwrap_or(Real::NAN);
            eprintln!(
                "  {label}: t = {:.3} of {:.3} diffusion times, step {}, hot-wall Nu {nusselt:.4}, {:.0} s",
                s.time,
                s.scene().time.end,
                s.step_count,
                started.elapsed().as_secs_f64()
            );
            next = (s.time / tenth).floor() * tenth + tenth;
        }
        Control::Continue
    })
}

/// `x` to `digits` decimals, or "–" where a run read back from an older runs file (or a
/// record transcribed from a README table) lacks it (NaN).
pub fn fixed(x: Real, digits: usize) -> String {
    if x.is_nan() { "–".into() } else { format!("{x:.digits$}") }
}

fn percent(e: Real) -> String {
    format!("{:+.2} %", 100.0 * e)
}

/// Our rows beside de Vahl Davis' for each Ra: the raw maxima with their
/// centro-symmetric partners, then the values compared ([`Outcome::compared`]) with
/// their errors in brackets.
pub fn table(folder: &CaseFolder, outcomes: &[Outcome]) -> Result<String> {
    let mut s = String::new();
    writeln!(
        s,
        "| Ra | model | particles | Nu (hot / cold) | u_max at y; \\|u_min\\| at y | compared u_max at y | v_max at x; \\|v_min\\| at x | compared v_max at x | ψ_mid | steady at | steps | wall s | Mach | max \\|ρ/ρ0 − 1\\| |"
    )?;
    writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")?;
    let mut last_ra = 0.0;
    for o in outcomes {
        let r = de_vahl_davis::reference(folder, o.run.rayleigh)?;
        if o.run.rayleigh != last_ra {
            writeln!(
                s,
                "| {:.0e} | **de Vahl Davis** | | **{}** | | **{} at {}** | | **{} at {}** | **{}** | | | | | |",
                r.rayleigh, r.nusselt, r.u_max, r.y_umax, r.v_max, r.x_vmax, r.psi_mid
            )?;
            last_ra = o.run.rayleigh;
        }
        let e = o.errors(&r);
        let (u, y_u, v, x_v) = o.compared();
        writeln!(
            s,
            "| {:.0e} | {} | {}² | {:.4} / {} ({}) | {:.3} at {:.3}; {:.3} at {:.3} | {:.3} ({}) at {:.3} ({:+.3}) | {:.3} at {:.3}; {:.3} at {:.3} | {:.3} ({}) at {:.3} ({:+.3}) | {:.3} ({}) | {} | {} | {:.0} | {} | {} |",
            o.run.rayleigh,
            o.run.label(),
            o.run.cells,
            o.nusselt_hot,
            fixed(o.nusselt_cold, 4),
            percent(e[0]),
            o.u_max,
            o.y_umax,
            o.u_min,
            o.y_umin,
            u,
            percent(e[1]),
            y_u,
            e[3],
            o.v_max,
            o.x_vmax,
            o.v_min,
            o.x_vmin,
            v,
            percent(e[2]),
            x_v,
            e[4],
            o.psi_mid,
            percent(o.psi_mid / r.psi_mid - 1.0),
            match (&o.failure, o.steady_time) {
                (Some(f), _) => format!("**failed**: {f}"),
                (None, Some(t)) => format!("{t:.3}"),
                (None, None) => format!("not steady by {:.2}", o.time),
            },
            if o.steps > 0 { o.steps.to_string() } else { "–".into() },
            o.wall_seconds,
            fixed(o.mach, 3),
            fixed(o.density_deviation, 3),
        )?;
    }
    Ok(s)
}

/// The temperature field with velocity arrows.
pub fn picture(o: &Outcome, path: &Path) -> Result<()> {
    let state = match (&o.failure, o.steady_time) {
        (Some(_), _) => format!("T and velocity at failure, t = {:.3}", o.time),
        (None, Some(_)) => "steady T and velocity".to_string(),
        (None, None) => format!("T and velocity at t = {:.2}, not steady", o.time),
    };
    let title = format!("Ra = {:.0e}, {}, {}², {state}", o.run.rayleigh, o.run.label(), o.run.cells);
    let longest = o.arrows.iter().map(|a| a.2.hypot(a.3)).fold(0.0, Real::max).max(1e-300);
    let scale = 0.9 / 16.0 / longest;
    let arrows: Vec<(Real, Real, Real, Real)> =
        o.arrows.iter().map(|&(x, y, u, v)| (x, y, u * scale, v * scale)).collect();
    let spacing = 1.0 / o.run.cells as Real;
    temperature_picture(path, &title, &o.positions, &o.temperature, spacing, &arrows, plot::PLANE_XY)
}

/// A temperature field on the cavities' 0-1 °C scale with velocity arrows (x, y, dx,
/// dy in plot units) over it, the axes titled `axes`, as a 760 x 640 PNG at `path`.
pub fn temperature_picture(
    path: &Path,
    title: &str,
    positions: &[(Real, Real)],
    temperature: &[Real],
    spacing: Real,
    arrows: &[(Real, Real, Real, Real)],
    axes: [&str; 2],
) -> Result<()> {
    let root = BitMapBackend::new(path, (760, 640)).into_drawing_area();
    root.fill(&WHITE)?;
    let range = Some((0.0, 1.0));
    plot::draw_field_with_arrows(&root, title, positions, temperature, spacing, "T (°C)", range, arrows, axes)?;
    root.present().with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// The largest relative error of Nu, u_max and v_max (what decides pass or fail)
/// against particles per side and against wall time, both models, for each Ra; runs
/// that failed are left out (they measured nothing).
pub fn error_charts(folder: &CaseFolder, outcomes: &[Outcome], dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let mut series_cells = Vec::new();
    let mut series_time = Vec::new();
    let mut ras: Vec<Real> = outcomes.iter().map(|o| o.run.rayleigh).collect();
    ras.dedup();
    for &ra in &ras {
        let r = de_vahl_davis::reference(folder, ra)?;
        let variants =
            Model::BOTH.into_iter().flat_map(|m| [Gradient::Symmetric, Gradient::Renormalised].map(|g| (m, g)));
        for (model, gradient) in variants {
            let runs: Vec<&Outcome> = outcomes
                .iter()
                .filter(|o| o.run.rayleigh == ra && (o.run.model, o.run.gradient) == (model, gradient))
                .filter(|o| o.failure.is_none())
                .collect();
            let Some(first) = runs.first() else { continue };
            let label = format!("Ra = {ra:.0e}, {}", first.run.label());
            let error = |o: &Outcome| {
                let e = o.errors(&r);
                e[0].abs().max(e[1].abs()).max(e[2].abs()).max(1e-5)
            };
            series_cells.push(plot::Series {
                label: label.clone(),
                points: runs.iter().map(|o| (o.run.cells as Real, error(o))).collect(),
                dashed: model == Model::EquationOfState,
            });
            series_time.push(plot::Series {
                label,
                points: runs.iter().map(|o| (o.wall_seconds, error(o))).collect(),
                dashed: model == Model::EquationOfState,
            });
        }
    }
    let path = dir.join("cavity-error-vs-resolution.png");
    plot::line_chart(
        &path,
        "Largest error of Nu, u_max, v_max against de Vahl Davis",
        "particles per side",
        "largest relative error",
        &series_cells,
        true,
        true,
    )?;
    files.push(path);
    let path = dir.join("cavity-error-vs-time.png");
    plot::line_chart(
        &path,
        "Largest error of Nu, u_max, v_max against wall time",
        "wall time (s)",
        "largest relative error",
        &series_time,
        true,
        true,
    )?;
    files.push(path);
    Ok(files)
}

/// The Nusselt history of each run, to show how steady state is reached.
pub fn history_chart(outcomes: &[Outcome], path: &Path) -> Result<()> {
    let series: Vec<plot::Series> = outcomes
        .iter()
        .map(|o| plot::Series {
            label: format!("Ra = {:.0e}, {}, {}²", o.run.rayleigh, o.run.label(), o.run.cells),
            points: o.diagnostics.iter().filter_map(|d| d.nusselt.get("x_min").map(|&n| (d.time, n))).collect(),
            dashed: o.run.model == Model::EquationOfState,
        })
        .collect();
    plot::line_chart(
        path,
        "Hot-wall Nusselt number on the way to steady state",
        "t (diffusion times)",
        "Nu (hot wall)",
        &series,
        false,
        true,
    )
}

/// The resolutions of the default study at each Ra: 20² and 40², about 10 minutes
/// on 2 threads (`--cells 20,40,80` adds 80², about 8 times the 40² cost: 3.5 and 4.6
/// min at Ra = 1e3, 7.5 and ~16 min at Ra = 1e4 for Boussinesq and EOS-driven,
/// 30-45 minutes per model at Ra = 1e5).
pub const DEFAULT_CELLS: [usize; 2] = [20, 40];

/// The full study: each Ra × `models` × `gradients` × `resolutions` (empty:
/// [`DEFAULT_CELLS`]). Writes DIR/cavity.md, pictures and DIR/cavity-runs.json.
pub fn main(
    root: &Path,
    dir: &Path,
    resolutions: &[usize],
    rayleighs: &[Real],
    models: &[Model],
    gradients: &[Gradient],
) -> Result<i32> {
    std::fs::create_dir_all(dir)?;
    plot::register_font()?;
    let folder = CaseFolder::new(root, de_vahl_davis::FOLDER);
    let mut outcomes = Vec::new();
    for &ra in rayleighs {
        let cells_here = if resolutions.is_empty() { DEFAULT_CELLS.to_vec() } else { resolutions.to_vec() };
        for &cells in &cells_here {
            for (&model, &gradient) in models.iter().flat_map(|m| gradients.iter().map(move |g| (m, g))) {
                eprintln!("cavity: Ra = {ra:.0e}, {}, {cells}² ...", model.label());
                let o = run(&folder, ra, model, cells, gradient)?;
                if let Some(f) = &o.failure {
                    eprintln!("  failed: {f}");
                }
                eprintln!(
                    "  Nu = {:.4}, u_max = {:.3} at {:.3} (|u_min| {:.3} at {:.3}), v_max = {:.3} at {:.3} (|v_min| {:.3} at {:.3}), {}, {:.0} s",
                    o.nusselt_hot,
                    o.u_max,
                    o.y_umax,
                    o.u_min,
                    o.y_umin,
                    o.v_max,
                    o.x_vmax,
                    o.v_min,
                    o.x_vmin,
                    o.steady_time.map_or("not steady".to_string(), |t| format!("steady at {t:.3}")),
                    o.wall_seconds
                );
                outcomes.push(o);
            }
        }
    }
    let threads = format!("{} rayon threads", rayon::current_num_threads());
    write_report(&folder, dir, &outcomes, &threads, |o, path| picture(o, path).map(|()| true))?;
    Ok(0)
}

/// Writes DIR/cavity.md (the table, pass count, pictures, charts), the Nusselt
/// history and DIR/cavity-runs.json for `outcomes`; `draw` puts each run's picture at
/// the path given. `threads` says where the wall times come from.
fn write_report(
    folder: &CaseFolder,
    dir: &Path,
    outcomes: &[Outcome],
    threads: &str,
    mut draw: impl FnMut(&Outcome, &Path) -> Result<bool>,
) -> Result<()> {
    let mut report = String::new();
    let steady_percent = 100.0 * STEADY_TOLERANCE;
    let kinetic_percent = 100.0 * STEADY_KINETIC_TOLERANCE;
    writeln!(report, "# The differentially heated cavity against de Vahl Davis (1983)\n")?;
    writeln!(
        report,
        "`cargo xtask cavity`: cases/vahl-davis-cavity/vahl-davis-cavity.toml, Pr = {PRANDTL}, β ΔT = {}, c0 from the \
         compression δ = g L/c0² = {EOS_COMPRESSION} (EOS-driven) and δ = g β ΔT L/c0² = {BOUSSINESQ_COMPRESSION} \
         (Boussinesq, reduced pressure), Wendland C2 at h = {SMOOTHING_RATIO} dx (the rows marked \"renormalised ∇p\": \
         the renormalised pressure gradient with particle shifting A = {RENORMALISED_SHIFTING} at h = \
         {RENORMALISED_SMOOTHING_RATIO} dx), {threads}. In brackets: the error \
         against de Vahl Davis (relative for Nu, u_max, v_max, ψ; in L for the positions). Steady: the mean Nu of each wall \
         over the last {STEADY_WINDOW} diffusion times within {steady_percent} % of its mean over the {STEADY_WINDOW} before, and \
         the mean kinetic energy within {kinetic_percent} %. Targets: Nu 2 %, velocity maxima 3 %, \
         positions 0.02 L.\n",
        expansion(),
    )?;
    report.push_str(&table(folder, outcomes)?);
    let checks = folder.checks()?;
    let mut failed = 0;
    for o in outcomes {
        if !o.passes(&de_vahl_davis::reference(folder, o.run.rayleigh)?, &checks)? {
            failed += 1;
        }
    }
    writeln!(report, "\n{} of {} runs inside every tolerance.\n", outcomes.len() - failed, outcomes.len())?;
    for o in outcomes {
        let path = dir.join(picture_name(o));
        if draw(o, &path)? {
            let name = path.file_name().unwrap_or_default().to_string_lossy();
            writeln!(report, "![{name}]({name})")?;
        }
    }
    for path in error_charts(folder, outcomes, dir)? {
        writeln!(report, "\n![chart]({})", path.file_name().unwrap_or_default().to_string_lossy())?;
    }
    let history = dir.join("cavity-nusselt-history.png");
    history_chart(outcomes, &history)?;
    writeln!(report, "\n![history]({})", history.file_name().unwrap_or_default().to_string_lossy())?;
    // Every run's diagnostics records, for a closer look at the approach to steady
    // state, and what `--merge` reads back.
    let records: Vec<serde_json::Value> = outcomes.iter().map(Outcome::to_json).collect();
    std::fs::write(dir.join("cavity-runs.json"), serde_json::to_string_pretty(&records)?)?;
    let path = dir.join("cavity.md");
    std::fs::write(&path, report)?;
    println!("cavity report written to {}", path.display());
    Ok(())
}

fn picture_name(o: &Outcome) -> String {
    format!("cavity-ra{:.0e}-{}-{}.png", o.run.rayleigh, o.run.key(), o.run.cells)
}

/// `cargo xtask cavity --merge DIR,DIR…`: one report from earlier studies' DIR/cavity-runs.json
/// (a run of the same Ra, model and resolution in a later DIR replaces an earlier one),
/// ordered by Ra, resolution and model, with each run's picture copied from its DIR.
/// The long runs (Ra = 1e5 at 80², an hour each) can so be made one at a time.
pub fn merge(root: &Path, dir: &Path, sources: &[PathBuf]) -> Result<i32> {
    std::fs::create_dir_all(dir)?;
    plot::register_font()?;
    let folder = CaseFolder::new(root, de_vahl_davis::FOLDER);
    let mut outcomes: Vec<(Outcome, PathBuf)> = Vec::new();
    for source in sources {
        let file = source.join("cavity-runs.json");
        let text = std::fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
        let runs: Vec<serde_json::Value> =
            serde_json::from_str(&text).with_context(|| format!("{}: not a list of runs", file.display()))?;
        for v in &runs {
            let o = Outcome::from_json(v, &file)?;
            let key = |o: &Outcome| (o.run.rayleigh, o.run.model, o.run.cells, o.run.gradient);
            outcomes.retain(|(p, _)| key(p) != key(&o));
            outcomes.push((o, source.clone()));
        }
    }
    // total_cmp: a run read back without its Ra (NaN) sorts last instead of panicking.
    outcomes.sort_by(|(a, _), (b, _)| {
        let (a, b) = (&a.run, &b.run);
        a.rayleigh
            .total_cmp(&b.rayleigh)
            .then(a.cells.cmp(&b.cells))
            .then((a.model as u8).cmp(&(b.model as u8)))
            .then((a.gradient as u8).cmp(&(b.gradient as u8)))
    });
    // Pictures first, so the report links exactly those that exist in DIR.
    for (o, source) in &outcomes {
        copy_picture(source, dir, &picture_name(o))?;
    }
    let outcomes: Vec<Outcome> = outcomes.into_iter().map(|(o, _)| o).collect();
    write_report(&folder, dir, &outcomes, "wall times as each study measured them", |_, path| Ok(path.exists()))?;
    Ok(0)
}

/// Copies the picture `name` from a study's folder `source` into `dir`, where it exists
/// and is not already that file (a merge into one of its own sources).
pub fn copy_picture(source: &Path, dir: &Path, name: &str) -> Result<()> {
    let (from, to) = (source.join(name), dir.join(name));
    if from.exists() && from.canonicalize()? != to.canonicalize().unwrap_or_default() {
        std::fs::copy(&from, &to).with_context(|| format!("copying {}", from.display()))?;
    }
    Ok(())
}

/// The `cargo xtask verify` section: Ra = 1e3 and 1e4, both models, at the CI
/// resolution `VERIFY_CELLS`², each measured quantity against de Vahl Davis by the
/// folder's checks; the EOS-driven maxima through their centro-symmetric means
/// ([`Outcome::compared`]).
pub fn verify(report: &mut Report) -> Result<()> {
    println!("cavity: de Vahl Davis (1983), Ra = 1e3 and 1e4, both buoyancy models, {VERIFY_CELLS}²");
    let folder = report.case(de_vahl_davis::FOLDER);
    let checks = folder.checks()?;
    // The four runs side by side: their bits do not depend on the threads they get, and
    // two small runs keep 2 cores busier than one.
    // Beside them, the EOS-driven model with the renormalised pressure gradient at
    // h = 2 dx, where the symmetric form settles 2.6 % (Ra = 1e3) and 3.6 % (1e4) low.
    let symmetric = Model::BOTH.map(|m| (m, Gradient::Symmetric));
    let variants = symmetric.into_iter().chain([(Model::EquationOfState, Gradient::Renormalised)]);
    let runs: Vec<(Real, Model, Gradient)> =
        [1e3, 1e4].into_iter().flat_map(|ra| variants.clone().map(move |(m, g)| (ra, m, g))).collect();
    let outcomes = runs
        .par_iter()
        .map(|&(ra, model, gradient)| run(&folder, ra, model, VERIFY_CELLS, gradient))
        .collect::<Result<Vec<_>>>()?;
    for (&(ra, ..), o) in runs.iter().zip(&outcomes) {
        let r: Reference = de_vahl_davis::reference(&folder, ra)?;
        report.extend(o.checks(&r, &checks))?;
    }
    let mut body = String::from("\n## The de Vahl Davis cavity (Ra = 1e3, 1e4)\n\n");
    body.push_str(&table(&folder, &outcomes)?);
    for o in &outcomes {
        let name = picture_name(o);
        picture(o, &report.dir.join(&name))?;
        writeln!(body, "\n![{name}]({name})")?;
    }
    report.body.push_str(&body);
    Ok(())
}
