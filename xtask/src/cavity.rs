//! `cargo xtask cavity`: the differentially heated square cavity of de Vahl Davis
//! (1983) with both buoyancy models, against `cases/reference/de_vahl_davis_1983.tsv`.
//!
//! Each run is `cases/vahl-davis-cavity.toml` with Ra, the buoyancy model and the
//! resolution set through `--set` overrides ([`overrides`]). In the case's units
//! (L = 1 m, ΔT = 1 °C, α = 1 m²/s) a speed in m/s is de Vahl Davis' u L/α, so the
//! measurements below compare directly with his table:
//! - Nu: the hot wall's conduction heat rate Q L/(A κ ΔT), averaged over the steady window;
//! - u_max and its height on the vertical centreline x = 0.5, v_max and its position
//!   on the horizontal centreline y = 0.5: quadratic MLS samples of the velocity (wall
//!   ghosts carrying their no-slip velocity) every L/400, refined by a parabola
//!   through the largest sample and its neighbours;
//! - ψ at the centre: ∫_0^½ u(½, y) dy (ψ = 0 on the walls).
//!
//! Steady state: the run stops once the mean Nusselt number of each wall over the
//! last 0.05 diffusion times differs by less than 0.1 % from its mean over the 0.05
//! before (`time.steady_tolerance`), and the mean kinetic energy by less than 1 %
//! (`time.steady_kinetic_energy_tolerance`): a drift test, since the moving particles
//! keep a noise of about ±0.15 % in Nu about the settled value. A run that reaches its
//! end time first is reported as not steady. The report also gives the hot/cold imbalance, which vanishes at a true
//! steady state (what enters leaves).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use plotters::prelude::*;
use sph_core::{Real, Vector};
use sph_integrate::run::OnStep;
use sph_integrate::{Control, Diagnostics, Simulation};
use sph_neighbours::CellList;
use sph_physics::interpolate;
use sph_setup::{SteadyTest, build_scene};

use crate::plot;
use crate::verify::{case_path, load};

/// Prandtl number of the benchmark (air).
pub const PRANDTL: Real = 0.71;
/// β ΔT: small, so the EOS-driven fluid is nearly Boussinesq (density swings of 10 %,
/// non-Boussinesq effects of order 5 %), and as large as that allows: the EOS-driven
/// error grows as 1/(β ΔT) (cases/README.md, "The de Vahl Davis cavity");
/// `CAVITY_EXPANSION` overrides it for a study of its effect.
pub fn expansion() -> Real {
    std::env::var("CAVITY_EXPANSION").ok().and_then(|v| v.parse().ok()).unwrap_or(0.1)
}
/// The compression δ the largest pressure difference makes, which sets c0: for the
/// EOS-driven model the hydrostatic column, δ = g L/c0² (5 %, so the column weighs
/// 20 × the buoyancy and c0² ≫ g L is what it costs)…
pub const EOS_COMPRESSION: Real = 0.05;
/// …for the Boussinesq model (reduced pressure) only the buoyancy pressures,
/// δ = g β ΔT L/c0² (1 %).
pub const BOUSSINESQ_COMPRESSION: Real = 0.01;
/// The steady-state test the runs use (`time.steady_*` of [`overrides`]).
pub fn steady_test() -> SteadyTest {
    SteadyTest {
        tolerance: STEADY_TOLERANCE,
        window: STEADY_WINDOW,
        kinetic_energy_tolerance: Some(STEADY_KINETIC_TOLERANCE),
    }
}

/// Steady when the window means of the Nusselt numbers move by less than this…
pub const STEADY_TOLERANCE: Real = 1e-3;
/// …over this window, diffusion times…
pub const STEADY_WINDOW: Real = 0.05;
/// …and the kinetic energy's by less than this (speeds by about half of it): with Nu
/// alone the Ra = 1e5 runs at 60² were called steady while their kinetic energy still
/// swung by 25 % (Boussinesq) and 100 % (EOS-driven) within a window.
pub const STEADY_KINETIC_TOLERANCE: Real = 0.01;

/// h/dx of the Wendland C2 kernel. With moving, slightly disordered particles the
/// discrete viscous and conduction operators carry an error that does not shrink
/// with dx at fixed h/dx, only with more neighbours: at 40², Ra = 1e3 (Boussinesq) the
/// hot-wall Nu is 1.3 % low at h = 2 dx (1.4 % at 80²), 0.24 % low at 2.5 dx and
/// 0.16 % high at 3 dx; the EOS-driven v_max is 3.2 % low at 2.5 dx, 0.3 % high at 3.
pub const SMOOTHING_RATIO: Real = 3.0;

/// Particles per side in `cargo xtask verify` (CI).
pub const VERIFY_CELLS: usize = 40;

/// Which term makes the buoyancy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Model {
    Boussinesq,
    EquationOfState,
}

impl Model {
    pub fn parse(name: &str) -> Option<Model> {
        [Model::Boussinesq, Model::EquationOfState].into_iter().find(|m| m.key() == name)
    }

    pub fn key(self) -> &'static str {
        match self {
            Model::Boussinesq => "boussinesq",
            Model::EquationOfState => "equation_of_state",
        }
    }
    pub fn label(self) -> &'static str {
        match self {
            Model::Boussinesq => "Boussinesq",
            Model::EquationOfState => "EOS-driven",
        }
    }
}

/// One row of de Vahl Davis' table, in his scaling.
#[derive(Clone, Copy, Debug)]
pub struct Reference {
    pub rayleigh: Real,
    pub psi_mid: Real,
    pub u_max: Real,
    pub y_umax: Real,
    pub v_max: Real,
    pub x_vmax: Real,
    pub nusselt: Real,
}

pub fn references() -> Result<Vec<Reference>> {
    let path = case_path("reference/de_vahl_davis_1983.tsv");
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let mut rows = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#') && !l.starts_with("Ra")) {
        let v: Vec<Real> = line.split('\t').map(|c| c.trim().parse::<Real>()).collect::<Result<_, _>>()?;
        anyhow::ensure!(v.len() == 7, "{}: expected 7 columns in `{line}`", path.display());
        rows.push(Reference {
            rayleigh: v[0],
            psi_mid: v[1],
            u_max: v[2],
            y_umax: v[3],
            v_max: v[4],
            x_vmax: v[5],
            nusselt: v[6],
        });
    }
    Ok(rows)
}

pub fn reference(rayleigh: Real) -> Result<Reference> {
    references()?
        .into_iter()
        .find(|r| (r.rayleigh / rayleigh - 1.0).abs() < 1e-9)
        .with_context(|| format!("no de Vahl Davis row for Ra = {rayleigh}"))
}

/// Simulated time allowed to reach steady state, diffusion times (the runs reach it
/// at 0.25-0.4; at Ra = 1e5 the thinner layers settle sooner).
pub fn end_time(rayleigh: Real) -> Real {
    if rayleigh <= 1e4 { 0.4 } else { 0.3 }
}

/// g = Ra ν α/(β ΔT L³), m/s².
pub fn gravity(rayleigh: Real) -> Real {
    rayleigh * PRANDTL / expansion()
}

/// The pressure scale c0 must hold, Pa (ρ0 = 1, L = 1): the column's weight ρ0 g L for
/// the EOS-driven model, the buoyancy ρ0 g β ΔT L for Boussinesq with reduced pressure.
pub fn pressure_scale(rayleigh: Real, model: Model) -> Real {
    match model {
        Model::EquationOfState => gravity(rayleigh),
        Model::Boussinesq => gravity(rayleigh) * expansion(),
    }
}

/// The background pressure p_b, Pa: enough to keep every pressure positive (no
/// tensile instability) and no more, since the error of the discrete pressure gradient
/// grows with the pressure level (cases/README.md, "Cavity"). The EOS-driven column
/// spans p_b ± ρ0 g L/2: p_b = 0.55 ρ0 g L leaves 0.05 ρ0 g L at the top. The
/// Boussinesq reduced pressure spans about ± ρ0 g β ΔT L/2: p_b = ρ0 g β ΔT L.
pub fn background_pressure(rayleigh: Real, model: Model) -> Real {
    match model {
        Model::EquationOfState => 0.55 * pressure_scale(rayleigh, model),
        Model::Boussinesq => pressure_scale(rayleigh, model),
    }
}

/// c0 = sqrt(pressure scale/(ρ0 δ)), m/s.
pub fn sound_speed(rayleigh: Real, model: Model, compression: Real) -> Real {
    (pressure_scale(rayleigh, model) / compression).sqrt()
}

pub fn default_compression(model: Model) -> Real {
    match model {
        Model::EquationOfState => EOS_COMPRESSION,
        Model::Boussinesq => BOUSSINESQ_COMPRESSION,
    }
}

/// The case overrides for Ra, the model and `cells` particles per side: g from Ra,
/// c0 from the compression δ ([`sound_speed`]), p_b from [`background_pressure`].
pub fn overrides(rayleigh: Real, model: Model, cells: usize, compression: Real) -> Vec<String> {
    let gravity = gravity(rayleigh);
    let sound_speed = sound_speed(rayleigh, model, compression);
    let background = background_pressure(rayleigh, model);
    vec![
        format!("resolution.spacing={}", 1.0 / cells as Real),
        format!("resolution.smoothing_length_ratio={SMOOTHING_RATIO}"),
        format!("fluid.gravity=[0.0, {}]", -gravity),
        format!(
            "fluid.equation_of_state={{kind=\"linear\", sound_speed={sound_speed}, background_pressure={background}}}"
        ),
        format!("fluid.buoyancy.model=\"{}\"", model.key()),
        format!("fluid.buoyancy.reduced_pressure={}", model == Model::Boussinesq),
        format!("fluid.buoyancy.expansion_coefficient={}", expansion()),
        format!("time.end={}", end_time(rayleigh)),
        "time.output_interval=0.005".into(),
        format!("time.steady_tolerance={STEADY_TOLERANCE}"),
        format!("time.steady_window={STEADY_WINDOW}"),
        format!("time.steady_kinetic_energy_tolerance={STEADY_KINETIC_TOLERANCE}"),
    ]
}

/// What one run measured.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub rayleigh: Real,
    pub model: Model,
    pub cells: usize,
    /// δ of [`sound_speed`].
    pub compression: Real,
    /// Why the run stopped early, if it did.
    pub failure: Option<String>,
    pub steady_time: Option<Real>,
    pub time: Real,
    pub steps: u64,
    pub wall_seconds: Real,
    /// Hot- and cold-wall Nusselt numbers, mean over the steady window.
    pub nusselt_hot: Real,
    pub nusselt_cold: Real,
    pub u_max: Real,
    pub y_umax: Real,
    pub v_max: Real,
    pub x_vmax: Real,
    /// The centro-symmetric partners: the largest leftward speed |u| on x = ½ and its
    /// height, the largest downward |v| on y = ½ and its position.
    pub u_min: Real,
    pub y_umin: Real,
    pub v_min: Real,
    pub x_vmin: Real,
    pub psi_mid: Real,
    /// Largest speed / c0 at the end.
    pub mach: Real,
    /// Largest |ρ − ρ0|/ρ0 at the end.
    pub density_deviation: Real,
    pub positions: Vec<(Real, Real)>,
    pub temperature: Vec<Real>,
    /// Sampled (x, y, u, v) on a grid, for arrows.
    pub arrows: Vec<(Real, Real, Real, Real)>,
    pub diagnostics: Vec<Diagnostics>,
}

impl Outcome {
    /// (u_max, its height, v_max, its position) as compared with de Vahl Davis. The
    /// Boussinesq problem is centro-symmetric (x → 1 − x, y → 1 − y, T → 1 − T maps the
    /// flow onto itself, the rising hot layer onto the falling cold one). With the
    /// density varying by ±ε = β ΔT/2 that symmetry breaks at first order: the same
    /// mass flux moves the lighter hot fluid faster, so u_max (hot, at the top) rises by
    /// about ε and its partner |u_min| (cold, at the bottom) falls by as much, while
    /// their mean differs from the Boussinesq limit only at O(ε²). The EOS-driven model
    /// is therefore compared through these means, the Boussinesq model (symmetric
    /// already) through its raw maxima; the tables give both.
    pub fn compared(&self) -> (Real, Real, Real, Real) {
        match self.model {
            Model::Boussinesq => (self.u_max, self.y_umax, self.v_max, self.x_vmax),
            Model::EquationOfState => (
                0.5 * (self.u_max + self.u_min),
                0.5 * (self.y_umax + 1.0 - self.y_umin),
                0.5 * (self.v_max + self.v_min),
                0.5 * (self.x_vmax + 1.0 - self.x_vmin),
            ),
        }
    }

    /// Relative errors of Nu, u_max, v_max (fractions) and absolute errors of the
    /// positions (in L), against `r`, for the values of [`Outcome::compared`].
    pub fn errors(&self, r: &Reference) -> [Real; 5] {
        let (u, y_u, v, x_v) = self.compared();
        [self.nusselt_hot / r.nusselt - 1.0, u / r.u_max - 1.0, v / r.v_max - 1.0, y_u - r.y_umax, x_v - r.x_vmax]
    }

    /// Whether every error is inside the tolerances (2 %, 3 %, 0.02 L) and the run steady.
    pub fn passes(&self, r: &Reference) -> bool {
        let e = self.errors(r);
        self.failure.is_none()
            && self.steady_time.is_some()
            && e[0].abs() <= 0.02
            && e[1].abs() <= 0.03
            && e[2].abs() <= 0.03
            && e[3].abs() <= 0.02
            && e[4].abs() <= 0.02
    }
}

/// Largest of samples f(s_k) at s_k = k/n, refined by the parabola through it and its
/// neighbours: (position, value).
fn refined_maximum(samples: &[Real]) -> (Real, Real) {
    let n = samples.len() - 1;
    let k = (0..=n).max_by(|&a, &b| samples[a].total_cmp(&samples[b])).unwrap_or(0);
    let step = 1.0 / n as Real;
    if k == 0 || k == n {
        return (k as Real * step, samples[k]);
    }
    let (a, b, c) = (samples[k - 1], samples[k], samples[k + 1]);
    let curvature = a - 2.0 * b + c;
    if curvature >= 0.0 {
        return (k as Real * step, b);
    }
    let shift = 0.5 * (a - c) / curvature;
    (((k as Real) + shift) * step, b - 0.25 * (a - c) * shift)
}

/// Runs one cavity and measures it.
pub fn run(rayleigh: Real, model: Model, cells: usize, compression: Real) -> Result<Outcome> {
    let mut all = overrides(rayleigh, model, cells, compression);
    // Experiments: extra `KEY=VALUE` overrides, `;`-separated, for every run.
    if let Ok(extra) = std::env::var("CAVITY_SET") {
        all.extend(extra.split(';').filter(|s| !s.trim().is_empty()).map(String::from));
    }
    let case = load("vahl-davis-cavity.toml", &all)?;
    let scene = build_scene::<2>(&case, "cases/vahl-davis-cavity.toml")?;
    let mut sim = Simulation::<2>::new(scene);
    let started = Instant::now();
    // A line every tenth of the end time: the Ra = 1e5 runs take an hour or more.
    let tenth = 0.1 * sim.scene().time.end;
    let mut next = tenth;
    let mut progress = OnStep(|s: &Simulation<2>, _: Option<&Diagnostics>| {
        if s.step_count.is_multiple_of(200) && s.time >= next && !s.finished() {
            let nusselt = s.diagnostics.last().and_then(|d| d.nusselt.get("x_min").copied()).unwrap_or(Real::NAN);
            eprintln!(
                "  t = {:.3} of {:.3} diffusion times, step {}, hot-wall Nu {nusselt:.4}, {:.0} s",
                s.time,
                s.scene().time.end,
                s.step_count,
                started.elapsed().as_secs_f64()
            );
            next = (s.time / tenth).floor() * tenth + tenth;
        }
        Control::Continue
    });
    sim.run(&mut [&mut progress]).map_err(|e| anyhow::anyhow!("{e}"))?;
    // A failed run is a result (reported, with NaN measurements), not an error.
    let failure = (!sim.status.is_completed()).then(|| sim.status.describe());
    let wall_seconds = started.elapsed().as_secs_f64();
    let fluid = sim.fluid().context("the cavity is a fluid case")?;
    let mc = sim.scene().material_count;
    let p = &sim.particles();
    let kernel = *sim.kernel();
    let cells_all = CellList::build_in(&p.position, kernel.support_radius(), sim.scene().space);
    let velocity = &fluid.viscous_velocity;
    let u: Vec<Real> = velocity.iter().map(|v| v.x).collect();
    let v: Vec<Real> = velocity.iter().map(|v| v.y).collect();
    let at = |field: &[Real], x: Real, y: Real| {
        interpolate::sample(field, &cells_all, &kernel, &Vector::<2>::new(x, y)).unwrap_or(Real::NAN)
    };
    let n = 400;
    let u_line: Vec<Real> = (0..=n).map(|k| at(&u, 0.5, k as Real / n as Real)).collect();
    let v_line: Vec<Real> = (0..=n).map(|k| at(&v, k as Real / n as Real, 0.5)).collect();
    let (y_umax, u_max) = refined_maximum(&u_line);
    let (x_vmax, v_max) = refined_maximum(&v_line);
    let negated = |line: &[Real]| line.iter().map(|x| -x).collect::<Vec<Real>>();
    let (y_umin, u_min) = refined_maximum(&negated(&u_line));
    let (x_vmin, v_min) = refined_maximum(&negated(&v_line));
    // ψ(½, ½) = ∫_0^½ u dy by the trapezoidal rule; |ψ| as de Vahl Davis tabulates it.
    let half = n / 2;
    let psi_mid = ((0..half).map(|k| 0.5 * (u_line[k] + u_line[k + 1])).sum::<Real>() / n as Real).abs();
    // Means over the steady window (the last records when not steady).
    let window_start = sim.time - STEADY_WINDOW;
    let recent: Vec<&Diagnostics> = sim.diagnostics.iter().filter(|d| d.time >= window_start).collect();
    let mean =
        |face: &str| recent.iter().filter_map(|d| d.nusselt.get(face)).sum::<Real>() / recent.len().max(1) as Real;
    let rho0 = sim.scene().materials[0].density;
    let sound_speed = sound_speed(rayleigh, model, compression);
    let grid = 16;
    let arrows = (0..grid * grid)
        .map(|k| {
            let (x, y) = (((k % grid) as Real + 0.5) / grid as Real, ((k / grid) as Real + 0.5) / grid as Real);
            (x, y, at(&u, x, y), at(&v, x, y))
        })
        .collect();
    Ok(Outcome {
        rayleigh,
        model,
        cells,
        compression,
        failure,
        steady_time: sim.steady_time,
        time: sim.time,
        steps: sim.step_count,
        wall_seconds,
        nusselt_hot: mean("x_min"),
        nusselt_cold: -mean("x_max"),
        u_max,
        y_umax,
        v_max,
        x_vmax,
        u_min,
        y_umin,
        v_min,
        x_vmin,
        psi_mid,
        mach: sim.max_speed() / sound_speed,
        density_deviation: (0..mc).map(|i| (fluid.density[i] / rho0 - 1.0).abs()).fold(0.0, Real::max),
        positions: (0..mc).map(|i| (p.position[i].x, p.position[i].y)).collect(),
        temperature: p.temperature[..mc].to_vec(),
        arrows,
        diagnostics: sim.diagnostics.clone(),
    })
}

/// `x` to `digits` decimals, or "–" where a run read back from an older
/// cavity-runs.json lacks it (NaN).
fn fixed(x: Real, digits: usize) -> String {
    if x.is_nan() { "–".into() } else { format!("{x:.digits$}") }
}

fn percent(e: Real) -> String {
    format!("{:+.2} %", 100.0 * e)
}

/// Our rows beside de Vahl Davis' for each Ra: the raw maxima with their
/// centro-symmetric partners, then the values compared ([`Outcome::compared`]) with
/// their errors in brackets.
pub fn table(outcomes: &[Outcome]) -> Result<String> {
    let mut s = String::new();
    writeln!(
        s,
        "| Ra | model | particles | Nu (hot / cold) | u_max at y; \\|u_min\\| at y | compared u_max at y | v_max at x; \\|v_min\\| at x | compared v_max at x | ψ_mid | steady at | steps | wall s | Mach | max \\|ρ/ρ0 − 1\\| |"
    )?;
    writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")?;
    let mut last_ra = 0.0;
    for o in outcomes {
        let r = reference(o.rayleigh)?;
        if o.rayleigh != last_ra {
            writeln!(
                s,
                "| {:.0e} | **de Vahl Davis** | | **{}** | | **{} at {}** | | **{} at {}** | **{}** | | | | | |",
                r.rayleigh, r.nusselt, r.u_max, r.y_umax, r.v_max, r.x_vmax, r.psi_mid
            )?;
            last_ra = o.rayleigh;
        }
        let e = o.errors(&r);
        let (u, y_u, v, x_v) = o.compared();
        writeln!(
            s,
            "| {:.0e} | {} | {}² | {:.4} / {} ({}) | {:.3} at {:.3}; {:.3} at {:.3} | {:.3} ({}) at {:.3} ({:+.3}) | {:.3} at {:.3}; {:.3} at {:.3} | {:.3} ({}) at {:.3} ({:+.3}) | {:.3} ({}) | {} | {} | {:.0} | {} | {} |",
            o.rayleigh,
            o.model.label(),
            o.cells,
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
    let root = BitMapBackend::new(path, (760, 640)).into_drawing_area();
    root.fill(&WHITE)?;
    let state = match (&o.failure, o.steady_time) {
        (Some(_), _) => format!("T and velocity at failure, t = {:.3}", o.time),
        (None, Some(_)) => "steady T and velocity".to_string(),
        (None, None) => format!("T and velocity at t = {:.2}, not steady", o.time),
    };
    let title = format!("Ra = {:.0e}, {}, {}², {state}", o.rayleigh, o.model.label(), o.cells);
    let longest = o.arrows.iter().map(|a| a.2.hypot(a.3)).fold(0.0, Real::max).max(1e-300);
    let scale = 0.9 / 16.0 / longest;
    let arrows: Vec<(Real, Real, Real, Real)> =
        o.arrows.iter().map(|&(x, y, u, v)| (x, y, u * scale, v * scale)).collect();
    plot::draw_field_with_arrows(
        &root,
        &title,
        &o.positions,
        &o.temperature,
        1.0 / o.cells as Real,
        "T (°C)",
        Some((0.0, 1.0)),
        &arrows,
    )?;
    root.present().with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// The largest relative error of Nu, u_max and v_max (what decides pass or fail)
/// against particles per side and against wall time, both models, for each Ra; runs
/// that failed are left out (they measured nothing).
pub fn error_charts(outcomes: &[Outcome], dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let mut series_cells = Vec::new();
    let mut series_time = Vec::new();
    let mut ras: Vec<Real> = outcomes.iter().map(|o| o.rayleigh).collect();
    ras.dedup();
    for &ra in &ras {
        let r = reference(ra)?;
        for model in [Model::Boussinesq, Model::EquationOfState] {
            let runs: Vec<&Outcome> =
                outcomes.iter().filter(|o| o.rayleigh == ra && o.model == model && o.failure.is_none()).collect();
            if runs.is_empty() {
                continue;
            }
            let label = format!("Ra = {ra:.0e}, {}", model.label());
            let error = |o: &Outcome| {
                let e = o.errors(&r);
                e[0].abs().max(e[1].abs()).max(e[2].abs()).max(1e-5)
            };
            series_cells.push(plot::Series {
                label: label.clone(),
                points: runs.iter().map(|o| (o.cells as Real, error(o))).collect(),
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
            label: format!("Ra = {:.0e}, {}, {}²", o.rayleigh, o.model.label(), o.cells),
            points: o.diagnostics.iter().filter_map(|d| d.nusselt.get("x_min").map(|&n| (d.time, n))).collect(),
            dashed: o.model == Model::EquationOfState,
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

/// The full study: each Ra × both models × `resolutions` (empty: [`DEFAULT_CELLS`]).
/// Writes DIR/cavity.md, pictures and DIR/cavity-runs.json.
pub fn main(dir: &Path, resolutions: &[usize], rayleighs: &[Real], models: &[Model]) -> Result<i32> {
    std::fs::create_dir_all(dir)?;
    plot::register_font()?;
    let mut outcomes = Vec::new();
    for &ra in rayleighs {
        let cells_here = if resolutions.is_empty() { DEFAULT_CELLS.to_vec() } else { resolutions.to_vec() };
        for &cells in &cells_here {
            for &model in models {
                eprintln!("cavity: Ra = {ra:.0e}, {}, {cells}² ...", model.label());
                let o = run(ra, model, cells, default_compression(model))?;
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
    write_report(dir, &outcomes, &threads, |o, path| picture(o, path).map(|()| true))?;
    Ok(0)
}

/// Writes DIR/cavity.md (the table, pass count, pictures, charts), the Nusselt
/// history and DIR/cavity-runs.json for `outcomes`; `draw` puts each run's picture at
/// the path given. `threads` says where the wall times come from.
fn write_report(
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
        "`cargo xtask cavity`: cases/vahl-davis-cavity.toml, Pr = {PRANDTL}, β ΔT = {}, c0 from the \
         compression δ = g L/c0² = {EOS_COMPRESSION} (EOS-driven) and δ = g β ΔT L/c0² = {BOUSSINESQ_COMPRESSION} \
         (Boussinesq, reduced pressure), Wendland C2 at h = {SMOOTHING_RATIO} dx, {threads}. In brackets: the error \
         against de Vahl Davis (relative for Nu, u_max, v_max, ψ; in L for the positions). Steady: the mean Nu of each wall \
         over the last {STEADY_WINDOW} diffusion times within {steady_percent} % of its mean over the {STEADY_WINDOW} before, and \
         the mean kinetic energy within {kinetic_percent} %. Targets: Nu 2 %, velocity maxima 3 %, \
         positions 0.02 L.\n",
        expansion(),
    )?;
    report.push_str(&table(outcomes)?);
    let mut failed = 0;
    for o in outcomes {
        if !o.passes(&reference(o.rayleigh)?) {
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
    for path in error_charts(outcomes, dir)? {
        writeln!(report, "\n![chart]({})", path.file_name().unwrap_or_default().to_string_lossy())?;
    }
    let history = dir.join("cavity-nusselt-history.png");
    history_chart(outcomes, &history)?;
    writeln!(report, "\n![history]({})", history.file_name().unwrap_or_default().to_string_lossy())?;
    // Every run's diagnostics records, for a closer look at the approach to steady
    // state, and what `--merge` reads back.
    let records: Vec<serde_json::Value> = outcomes
        .iter()
        .map(|o| {
            serde_json::json!({
                "rayleigh": o.rayleigh, "model": o.model.key(), "cells": o.cells, "compression": o.compression,
                "failure": o.failure, "time": o.time, "steps": o.steps,
                "steady_time": o.steady_time, "wall_seconds": o.wall_seconds, "nusselt_hot": o.nusselt_hot,
                "nusselt_cold": o.nusselt_cold,
                "u_max": o.u_max, "y_umax": o.y_umax, "v_max": o.v_max, "x_vmax": o.x_vmax,
                "u_min": o.u_min, "y_umin": o.y_umin, "v_min": o.v_min, "x_vmin": o.x_vmin, "psi_mid": o.psi_mid,
                "mach": o.mach, "density_deviation": o.density_deviation,
                "diagnostics": o.diagnostics,
            })
        })
        .collect();
    std::fs::write(dir.join("cavity-runs.json"), serde_json::to_string_pretty(&records)?)?;
    let path = dir.join("cavity.md");
    std::fs::write(&path, report)?;
    println!("cavity report written to {}", path.display());
    Ok(())
}

fn picture_name(o: &Outcome) -> String {
    format!("cavity-ra{:.0e}-{}-{}.png", o.rayleigh, o.model.key(), o.cells)
}

/// One run read back from a cavity-runs.json record. Fields that older files lack
/// read as NaN (numbers), 0 (steps) or the last record's time; the particle fields
/// (positions, temperature, arrows) are not stored, so the picture comes from the
/// run's own directory. A run that stopped as steady under an earlier, weaker rule
/// (Nu alone) is judged again on its records by today's ([`steady_test`]) and, if it
/// fails, reported as not steady when it stopped.
fn outcome_from_json(v: &serde_json::Value, file: &Path) -> Result<Outcome> {
    let number = |key: &str| v.get(key).and_then(serde_json::Value::as_f64).unwrap_or(Real::NAN);
    let model = v
        .get("model")
        .and_then(|m| m.as_str())
        .and_then(Model::parse)
        .with_context(|| format!("{}: a run without a known `model`", file.display()))?;
    let diagnostics: Vec<Diagnostics> = serde_json::from_value(v.get("diagnostics").cloned().unwrap_or_default())
        .with_context(|| format!("{}: unreadable `diagnostics`", file.display()))?;
    let cells = v
        .get("cells")
        .and_then(|c| c.as_u64())
        .with_context(|| format!("{}: a run without `cells`", file.display()))?;
    let time =
        v.get("time").and_then(|t| t.as_f64()).or_else(|| diagnostics.last().map(|d| d.time)).unwrap_or(Real::NAN);
    let steady_time = v
        .get("steady_time")
        .and_then(|t| t.as_f64())
        .filter(|_| sph_integrate::steady::is_steady(&diagnostics, &steady_test()));
    Ok(Outcome {
        rayleigh: number("rayleigh"),
        model,
        cells: cells as usize,
        compression: number("compression"),
        failure: v.get("failure").and_then(|f| f.as_str()).map(String::from),
        steady_time,
        time,
        steps: v.get("steps").and_then(|s| s.as_u64()).unwrap_or(0),
        wall_seconds: number("wall_seconds"),
        nusselt_hot: number("nusselt_hot"),
        nusselt_cold: number("nusselt_cold"),
        u_max: number("u_max"),
        y_umax: number("y_umax"),
        v_max: number("v_max"),
        x_vmax: number("x_vmax"),
        u_min: number("u_min"),
        y_umin: number("y_umin"),
        v_min: number("v_min"),
        x_vmin: number("x_vmin"),
        psi_mid: number("psi_mid"),
        mach: number("mach"),
        density_deviation: number("density_deviation"),
        positions: Vec::new(),
        temperature: Vec::new(),
        arrows: Vec::new(),
        diagnostics,
    })
}

/// `cargo xtask cavity --merge DIR,DIR…`: one report from earlier studies' DIR/cavity-runs.json
/// (a run of the same Ra, model and resolution in a later DIR replaces an earlier one),
/// ordered by Ra, resolution and model, with each run's picture copied from its DIR.
/// The long runs (Ra = 1e5 at 80², an hour each) can so be made one at a time.
pub fn merge(dir: &Path, sources: &[PathBuf]) -> Result<i32> {
    std::fs::create_dir_all(dir)?;
    plot::register_font()?;
    let mut outcomes: Vec<(Outcome, PathBuf)> = Vec::new();
    for source in sources {
        let file = source.join("cavity-runs.json");
        let text = std::fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
        let runs: Vec<serde_json::Value> =
            serde_json::from_str(&text).with_context(|| format!("{}: not a list of runs", file.display()))?;
        for v in &runs {
            let o = outcome_from_json(v, &file)?;
            outcomes.retain(|(p, _)| (p.rayleigh, p.model, p.cells) != (o.rayleigh, o.model, o.cells));
            outcomes.push((o, source.clone()));
        }
    }
    // total_cmp: a run read back without its Ra (NaN) sorts last instead of panicking.
    outcomes.sort_by(|(a, _), (b, _)| {
        a.rayleigh.total_cmp(&b.rayleigh).then(a.cells.cmp(&b.cells)).then((a.model as u8).cmp(&(b.model as u8)))
    });
    // Pictures first, so the report links exactly those that exist in DIR.
    for (o, source) in &outcomes {
        let (from, to) = (source.join(picture_name(o)), dir.join(picture_name(o)));
        if from.exists() && from.canonicalize()? != to.canonicalize().unwrap_or_default() {
            std::fs::copy(&from, &to).with_context(|| format!("copying {}", from.display()))?;
        }
    }
    let outcomes: Vec<Outcome> = outcomes.into_iter().map(|(o, _)| o).collect();
    write_report(dir, &outcomes, "wall times as each study measured them", |_, path| Ok(path.exists()))?;
    Ok(0)
}

/// The `cargo xtask verify` section: Ra = 1e3 and 1e4, both models, at the CI
/// resolution `VERIFY_CELLS`², each measured quantity against de Vahl Davis with the
/// issue's tolerances (Nu 2 %, velocity maxima 3 %, positions 0.02 L); the EOS-driven
/// maxima through their centro-symmetric means ([`Outcome::compared`]).
pub fn verify(report: &mut crate::verify::Report) -> Result<()> {
    println!("cavity: de Vahl Davis (1983), Ra = 1e3 and 1e4, both buoyancy models, {VERIFY_CELLS}²");
    let mut outcomes = Vec::new();
    for ra in [1e3, 1e4] {
        let r = reference(ra)?;
        for model in [Model::Boussinesq, Model::EquationOfState] {
            let o = run(ra, model, VERIFY_CELLS, default_compression(model))?;
            let e = o.errors(&r);
            let (u, y_u, v, x_v) = o.compared();
            let name = format!("cavity Ra = {ra:.0e}, {}, {VERIFY_CELLS}²", model.label());
            // The EOS-driven maxima are compared through their centro-symmetric means
            // (`Outcome::compared`).
            let (u_item, v_item) = match model {
                Model::Boussinesq => ("u_max on x = ½", "v_max on y = ½"),
                Model::EquationOfState => ("(u_max + |u_min|)/2 on x = ½", "(v_max + |v_min|)/2 on y = ½"),
            };
            let mut check = |item: String, measured: String, tolerance: &str, pass: bool| {
                report.check(&item, measured, tolerance, pass);
            };
            check(
                format!("{name}: completes and reaches steady state"),
                match (&o.failure, o.steady_time) {
                    (Some(f), _) => f.clone(),
                    (None, Some(t)) => format!("steady at t = {t:.3}"),
                    (None, None) => format!("not steady by t = {:.2}", o.time),
                },
                "window means of Nu within 0.1 %, of the kinetic energy within 1 %",
                o.failure.is_none() && o.steady_time.is_some(),
            );
            if o.failure.is_none() {
                check(
                    format!("{name}: hot-wall Nu"),
                    format!("{:.4} vs {} ({})", o.nusselt_hot, r.nusselt, percent(e[0])),
                    "2 %",
                    e[0].abs() <= 0.02,
                );
                check(
                    format!("{name}: {u_item}"),
                    format!("{u:.3} vs {} ({}) at y = {y_u:.3} vs {}", r.u_max, percent(e[1]), r.y_umax),
                    "3 %, 0.02 L",
                    e[1].abs() <= 0.03 && e[3].abs() <= 0.02,
                );
                check(
                    format!("{name}: {v_item}"),
                    format!("{v:.3} vs {} ({}) at x = {x_v:.3} vs {}", r.v_max, percent(e[2]), r.x_vmax),
                    "3 %, 0.02 L",
                    e[2].abs() <= 0.03 && e[4].abs() <= 0.02,
                );
            }
            outcomes.push(o);
        }
    }
    let mut body = String::from("\n## The de Vahl Davis cavity (Ra = 1e3, 1e4)\n\n");
    body.push_str(&table(&outcomes)?);
    for o in &outcomes {
        let name = format!("cavity-ra{:.0e}-{}-{}.png", o.rayleigh, o.model.key(), o.cells);
        picture(o, &report.dir.join(&name))?;
        writeln!(body, "\n![{name}]({name})")?;
    }
    report.body.push_str(&body);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn record(time: Real, nusselt: Real, kinetic_energy: Real) -> Diagnostics {
        Diagnostics {
            time,
            dt: 1e-5,
            limiter: sph_integrate::Limiter::Cfl,
            thermal_energy: 0.0,
            wall_heat: 0.0,
            kinetic_energy: Some(kinetic_energy),
            max_speed: None,
            density_deviation_min: None,
            density_deviation_max: None,
            min_spacing_ratio: None,
            wall_penetration_ratio: None,
            nusselt: BTreeMap::from([("x_min".to_string(), nusselt), ("x_max".to_string(), -nusselt)]),
        }
    }

    /// `--merge` reads runs back: missing fields as NaN, and a steady claim made under
    /// a weaker rule judged again by today's (Nu flat, kinetic energy swinging: not steady).
    #[test]
    fn merged_runs_are_read_back_and_judged_by_the_current_steady_test() {
        let settled: Vec<Diagnostics> = (0..=20).map(|k| record(k as Real * 0.005, 4.5, 400.0)).collect();
        let sloshing: Vec<Diagnostics> =
            (0..=20).map(|k| record(k as Real * 0.005, 4.5, 400.0 * (1.0 + 0.01 * k as Real))).collect();
        let file = Path::new("cavity-runs.json");
        let run = |diagnostics: &[Diagnostics]| {
            serde_json::json!({
                "rayleigh": 1e5, "model": "boussinesq", "cells": 80, "steady_time": 0.1,
                "nusselt_hot": 4.5, "u_max": 34.6, "diagnostics": diagnostics,
            })
        };
        let o = outcome_from_json(&run(&settled), file).unwrap();
        assert_eq!((o.rayleigh, o.model, o.cells, o.steady_time), (1e5, Model::Boussinesq, 80, Some(0.1)));
        assert_eq!((o.nusselt_hot, o.u_max, o.steps, o.time), (4.5, 34.6, 0, 0.1));
        assert!(o.nusselt_cold.is_nan() && o.mach.is_nan() && o.failure.is_none());
        // Kinetic energy rising 1 % a record, 5 % a window: no longer steady.
        assert_eq!(outcome_from_json(&run(&sloshing), file).unwrap().steady_time, None);
        let unknown = serde_json::json!({ "model": "magic", "cells": 20 });
        assert!(outcome_from_json(&unknown, file).unwrap_err().to_string().contains("model"));
    }
}
