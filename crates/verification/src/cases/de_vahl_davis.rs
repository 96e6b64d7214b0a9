//! The differentially heated square cavity of de Vahl Davis (1983) with both buoyancy
//! models, against `cases/vahl-davis-cavity/de_vahl_davis_1983.tsv`.
//!
//! Each run is `cases/vahl-davis-cavity/vahl-davis-cavity.toml` with Ra, the buoyancy
//! model and the resolution set through `--set` overrides ([`CavityRun::overrides`]).
//! In the case's units (L = 1 m, ΔT = 1 °C, α = 1 m²/s) a speed in m/s is de Vahl
//! Davis' u L/α, so the measurements compare directly with his table:
//! - Nu: the hot wall's conduction heat rate Q L/(A κ ΔT), averaged over the steady window;
//! - u_max and its height on the vertical centreline x = 0.5, v_max and its position
//!   on the horizontal centreline y = 0.5: quadratic MLS samples of the velocity (wall
//!   ghosts carrying their no-slip velocity) every L/400, refined by a parabola
//!   through the largest sample and its neighbours ([`crate::analysis::sampling`]);
//! - ψ at the centre: ∫_0^½ u(½, y) dy (ψ = 0 on the walls).
//!
//! Steady state: the run stops once the mean Nusselt number of each wall over the
//! last 0.05 diffusion times differs by less than 0.1 % from its mean over the 0.05
//! before (`time.steady_tolerance`), and the mean kinetic energy by less than 1 %
//! (`time.steady_kinetic_energy_tolerance`): a drift test, since the moving particles
//! keep a noise of about ±0.15 % in Nu about the settled value. A run that reaches its
//! end time first is reported as not steady.

use std::time::Instant;

use anyhow::{Context, Result};
use sph_core::Real;
use sph_integrate::{Diagnostics, Observer, Simulation};
use sph_setup::SteadyTest;

use crate::analysis::sampling::{VelocityField, refined_maximum, refined_minimum, stream_function_at_centre};
use crate::{CaseFolder, Check, Checks};

/// The case folder's name.
pub const FOLDER: &str = "vahl-davis-cavity";
/// Prandtl number of the benchmark (air).
pub const PRANDTL: Real = 0.71;
/// β ΔT: small, so the EOS-driven fluid is nearly Boussinesq (density swings of 10 %,
/// non-Boussinesq effects of order 5 %), and as large as that allows: the EOS-driven
/// error grows as 1/(β ΔT) (cases/README.md, "The de Vahl Davis cavity").
pub const EXPANSION: Real = 0.1;
/// The compression δ the largest pressure difference makes, which sets c0: for the
/// EOS-driven model the hydrostatic column, δ = g L/c0² (5 %, so the column weighs
/// 20 × the buoyancy and c0² ≫ g L is what it costs)…
pub const EOS_COMPRESSION: Real = 0.05;
/// …for the Boussinesq model (reduced pressure) only the buoyancy pressures,
/// δ = g β ΔT L/c0² (1 %).
pub const BOUSSINESQ_COMPRESSION: Real = 0.01;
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

/// The steady-state test the runs use.
pub fn steady_test() -> SteadyTest {
    SteadyTest {
        tolerance: STEADY_TOLERANCE,
        window: STEADY_WINDOW,
        kinetic_energy_tolerance: Some(STEADY_KINETIC_TOLERANCE),
    }
}

/// Which term makes the buoyancy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Model {
    Boussinesq,
    EquationOfState,
}

impl Model {
    pub const BOTH: [Model; 2] = [Model::Boussinesq, Model::EquationOfState];

    pub fn parse(name: &str) -> Option<Model> {
        Model::BOTH.into_iter().find(|m| m.key() == name)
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

    /// The compression δ that sets c0 by default.
    pub fn compression(self) -> Real {
        match self {
            Model::EquationOfState => EOS_COMPRESSION,
            Model::Boussinesq => BOUSSINESQ_COMPRESSION,
        }
    }
}

/// The discrete pressure gradient of a run, with what it needs beside it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Gradient {
    /// The symmetric form (`fluid.pressure_gradient = "symmetric"`) at h = [`SMOOTHING_RATIO`] dx.
    #[default]
    Symmetric,
    /// The renormalised gradient (Bonet & Lok 1999) with particle shifting A =
    /// [`RENORMALISED_SHIFTING`], at h = [`RENORMALISED_SMOOTHING_RATIO`] dx: it removes the
    /// gradient error the EOS-driven buoyancy magnifies, so half the neighbours suffice.
    Renormalised,
}

/// h/dx of the renormalised runs (Wendland C2): 2 dx, about 50 neighbours against 113.
pub const RENORMALISED_SMOOTHING_RATIO: Real = 2.0;

/// A of the particle shifting beside the renormalised gradient, which has no background
/// pressure to keep particles apart (without it the closest pairs fell to 0.23 dx).
pub const RENORMALISED_SHIFTING: Real = 2.0;

impl Gradient {
    pub fn key(self) -> &'static str {
        match self {
            Gradient::Symmetric => "symmetric",
            Gradient::Renormalised => "renormalised",
        }
    }

    pub fn parse(name: &str) -> Option<Gradient> {
        [Gradient::Symmetric, Gradient::Renormalised].into_iter().find(|g| g.key() == name)
    }

    /// The case overrides the variant adds (none for the symmetric form, the case's own).
    pub fn overrides(self) -> Vec<String> {
        match self {
            Gradient::Symmetric => Vec::new(),
            Gradient::Renormalised => vec![
                "fluid.pressure_gradient=\"renormalised\"".into(),
                format!("fluid.particle_shifting={RENORMALISED_SHIFTING}"),
            ],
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

/// Every row of `de_vahl_davis_1983.tsv`.
pub fn references(folder: &CaseFolder) -> Result<Vec<Reference>> {
    let t = folder.reference("de_vahl_davis_1983.tsv")?;
    (0..t.len())
        .map(|k| {
            Ok(Reference {
                rayleigh: t.value(k, "Ra")?,
                psi_mid: t.value(k, "psi_mid")?,
                u_max: t.value(k, "u_max")?,
                y_umax: t.value(k, "y_umax")?,
                v_max: t.value(k, "v_max")?,
                x_vmax: t.value(k, "x_vmax")?,
                nusselt: t.value(k, "Nu_avg")?,
            })
        })
        .collect()
}

/// The row for `rayleigh`.
pub fn reference(folder: &CaseFolder, rayleigh: Real) -> Result<Reference> {
    references(folder)?
        .into_iter()
        .find(|r| (r.rayleigh / rayleigh - 1.0).abs() < 1e-9)
        .with_context(|| format!("no de Vahl Davis row for Ra = {rayleigh}"))
}

/// One run of the study: Ra, the model, particles per side, δ and β ΔT.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CavityRun {
    pub rayleigh: Real,
    pub model: Model,
    pub cells: usize,
    /// δ of [`CavityRun::sound_speed`].
    pub compression: Real,
    /// β ΔT.
    pub expansion: Real,
    pub gradient: Gradient,
}

impl CavityRun {
    /// Ra, the model and the resolution, at the model's default δ and [`EXPANSION`].
    pub fn new(rayleigh: Real, model: Model, cells: usize) -> Self {
        CavityRun {
            rayleigh,
            model,
            cells,
            compression: model.compression(),
            expansion: EXPANSION,
            gradient: Gradient::Symmetric,
        }
    }

    /// The model as reports name it, with the pressure gradient where it is not the
    /// symmetric default.
    pub fn label(&self) -> String {
        match self.gradient {
            Gradient::Symmetric => self.model.label().into(),
            Gradient::Renormalised => format!("{}, renormalised ∇p", self.model.label()),
        }
    }

    /// The model's key for file names, with the gradient's where it is not the default.
    pub fn key(&self) -> String {
        match self.gradient {
            Gradient::Symmetric => self.model.key().into(),
            Gradient::Renormalised => format!("{}-renormalised", self.model.key()),
        }
    }

    /// h/dx of the 2D cavity: [`SMOOTHING_RATIO`], or [`RENORMALISED_SMOOTHING_RATIO`].
    pub fn smoothing_ratio(&self) -> Real {
        match self.gradient {
            Gradient::Symmetric => SMOOTHING_RATIO,
            Gradient::Renormalised => RENORMALISED_SMOOTHING_RATIO,
        }
    }

    /// Simulated time allowed to reach steady state, diffusion times (the runs reach it
    /// at 0.25-0.4; at Ra = 1e5 the thinner layers settle sooner).
    pub fn end_time(&self) -> Real {
        if self.rayleigh <= 1e4 { 0.4 } else { 0.3 }
    }

    /// g = Ra ν α/(β ΔT L³), m/s².
    pub fn gravity(&self) -> Real {
        self.rayleigh * PRANDTL / self.expansion
    }

    /// The pressure scale c0 must hold, Pa (ρ0 = 1, L = 1): the column's weight ρ0 g L
    /// for the EOS-driven model, the buoyancy ρ0 g β ΔT L for Boussinesq with reduced
    /// pressure.
    pub fn pressure_scale(&self) -> Real {
        match self.model {
            Model::EquationOfState => self.gravity(),
            Model::Boussinesq => self.gravity() * self.expansion,
        }
    }

    /// The background pressure p_b, Pa: enough to keep every pressure positive (no
    /// tensile instability) and no more, since the error of the discrete pressure
    /// gradient grows with the pressure level (cases/README.md, "Cavity"). The
    /// EOS-driven column spans p_b ± ρ0 g L/2: p_b = 0.55 ρ0 g L leaves 0.05 ρ0 g L at
    /// the top. The Boussinesq reduced pressure spans about ± ρ0 g β ΔT L/2:
    /// p_b = ρ0 g β ΔT L.
    pub fn background_pressure(&self) -> Real {
        match self.model {
            Model::EquationOfState => 0.55 * self.pressure_scale(),
            Model::Boussinesq => self.pressure_scale(),
        }
    }

    /// c0 = sqrt(pressure scale/(ρ0 δ)), m/s.
    pub fn sound_speed(&self) -> Real {
        (self.pressure_scale() / self.compression).sqrt()
    }

    /// The case overrides: g from Ra, c0 from δ, p_b, the resolution and the steady test.
    pub fn overrides(&self) -> Vec<String> {
        self.overrides_with(&format!("[0.0, {}]", -self.gravity()), self.smoothing_ratio())
    }

    /// [`CavityRun::overrides`] with the gravity vector (a TOML array, m/s²) and h/dx
    /// given: the 3D cube's, whose gravity points along −z.
    pub fn overrides_with(&self, gravity: &str, smoothing_ratio: Real) -> Vec<String> {
        let mut list = vec![
            format!("resolution.spacing={}", 1.0 / self.cells as Real),
            format!("resolution.smoothing_length_ratio={smoothing_ratio}"),
            format!("fluid.gravity={gravity}"),
            format!(
                "fluid.equation_of_state={{kind=\"linear\", sound_speed={}, background_pressure={}}}",
                self.sound_speed(),
                self.background_pressure()
            ),
            format!("fluid.buoyancy.model=\"{}\"", self.model.key()),
            format!("fluid.buoyancy.reduced_pressure={}", self.model == Model::Boussinesq),
            format!("fluid.buoyancy.expansion_coefficient={}", self.expansion),
            format!("time.end={}", self.end_time()),
            "time.output_interval=0.005".into(),
            format!("time.steady_tolerance={STEADY_TOLERANCE}"),
            format!("time.steady_window={STEADY_WINDOW}"),
            format!("time.steady_kinetic_energy_tolerance={STEADY_KINETIC_TOLERANCE}"),
        ];
        list.extend(self.gradient.overrides());
        list
    }
}

/// Runs the case folder's case with `overrides`, then `extra`, in `D` dimensions under
/// `observers`: the finished simulation, why it stopped early if it did (a failed run
/// is a result to report, not an error), and the wall seconds. Shared with the 3D cube.
pub fn run_case<const D: usize>(
    folder: &CaseFolder,
    mut overrides: Vec<String>,
    extra: &[String],
    observers: &mut [&mut dyn Observer<D>],
) -> Result<(Simulation<D>, Option<String>, Real)> {
    overrides.extend_from_slice(extra);
    let case = folder.load(&overrides)?;
    let mut sim = crate::simulation::<D>(&case)?;
    let started = Instant::now();
    sim.run(observers).map_err(|e| anyhow::anyhow!("{e}"))?;
    let failure = (!sim.status.is_completed()).then(|| sim.status.describe());
    Ok((sim, failure, started.elapsed().as_secs_f64()))
}

/// The mean Nusselt number of `face` over the steady window ending at `end` (the last
/// records, when the run did not become steady).
pub fn window_mean(diagnostics: &[Diagnostics], end: Real, face: &str) -> Real {
    let recent: Vec<Real> = diagnostics
        .iter()
        .filter(|d| d.time >= end - STEADY_WINDOW)
        .filter_map(|d| d.nusselt.get(face).copied())
        .collect();
    recent.iter().sum::<Real>() / recent.len().max(1) as Real
}

/// How a run ended, for a report: its failure, the time it became steady, or that it
/// did not by `time`.
pub fn settled_state(failure: &Option<String>, steady_time: Option<Real>, time: Real) -> String {
    match (failure, steady_time) {
        (Some(f), _) => f.clone(),
        (None, Some(t)) => format!("steady at t = {t:.3}"),
        (None, None) => format!("not steady by t = {time:.2}"),
    }
}

/// What one run measured.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub run: CavityRun,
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
    /// Sampled (x, y, u, v) on a 16 × 16 grid, for arrows.
    pub arrows: Vec<(Real, Real, Real, Real)>,
    pub diagnostics: Vec<Diagnostics>,
}

/// Runs one cavity and measures it; `extra` overrides apply after the run's own, and
/// `observers` watch the run (progress).
pub fn run(
    folder: &CaseFolder,
    run: CavityRun,
    extra: &[String],
    observers: &mut [&mut dyn Observer<2>],
) -> Result<Outcome> {
    let (sim, failure, wall_seconds) = run_case::<2>(folder, run.overrides(), extra, observers)?;
    let field = VelocityField::of(&sim).context("the cavity is a fluid case")?;
    let n = 400;
    let u_line = field.u_along_vertical(0.5, n);
    let v_line = field.v_along_horizontal(0.5, n);
    let ((y_umax, u_max), (x_vmax, v_max)) = (refined_maximum(&u_line), refined_maximum(&v_line));
    let ((y_umin, u_min), (x_vmin, v_min)) = (refined_minimum(&u_line), refined_minimum(&v_line));
    let mean = |face: &str| window_mean(&sim.diagnostics, sim.time, face);
    let grid = 16;
    let arrows = (0..grid * grid)
        .map(|k| {
            let (x, y) = (((k % grid) as Real + 0.5) / grid as Real, ((k / grid) as Real + 0.5) / grid as Real);
            let (u, v) = field.at(x, y);
            (x, y, u, v)
        })
        .collect();
    let (p, mc) = (sim.particles(), sim.scene().material_count);
    Ok(Outcome {
        run,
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
        psi_mid: stream_function_at_centre(&u_line),
        mach: sim.max_speed() / run.sound_speed(),
        density_deviation: crate::analysis::mean_flow::Extremes::density_deviation_now(&sim),
        positions: (0..mc).map(|i| (p.position[i].x, p.position[i].y)).collect(),
        temperature: p.temperature[..mc].to_vec(),
        arrows,
        diagnostics: sim.diagnostics.clone(),
    })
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
        match self.run.model {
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

    /// This run judged against `r` by the case folder's `checks`: completion and steady
    /// state, then (if it completed) Nu, u_max and v_max with their positions.
    pub fn checks(&self, r: &Reference, checks: &Checks) -> Result<Vec<Check>> {
        let name = format!("cavity Ra = {:.0e}, {}, {}²", self.run.rayleigh, self.run.label(), self.run.cells);
        // The EOS-driven maxima are compared through their centro-symmetric means.
        let (u_item, v_item) = match self.run.model {
            Model::Boussinesq => ("u_max on x = ½", "v_max on y = ½"),
            Model::EquationOfState => ("(u_max + |u_min|)/2 on x = ½", "(v_max + |v_min|)/2 on y = ½"),
        };
        let fill = [("name", name.as_str()), ("u", u_item), ("v", v_item)];
        let steady = settled_state(&self.failure, self.steady_time, self.time);
        let mut list =
            vec![checks.judge_flag("steady", &fill, self.failure.is_none() && self.steady_time.is_some(), steady)?];
        if self.failure.is_some() {
            return Ok(list);
        }
        let e = self.errors(r);
        let (u, y_u, v, x_v) = self.compared();
        let percent = |e: Real| format!("{:+.2} %", 100.0 * e);
        list.push(checks.judge_in(
            "nusselt",
            &fill,
            e[0].abs(),
            format!("{:.4} vs {} ({})", self.nusselt_hot, r.nusselt, percent(e[0])),
        )?);
        list.push(checks.judge_in("u_max", &fill, e[1].abs(), format!("{u:.3} vs {} ({})", r.u_max, percent(e[1])))?);
        list.push(checks.judge_in("u_max_position", &fill, e[3].abs(), format!("y = {y_u:.3} vs {}", r.y_umax))?);
        list.push(checks.judge_in("v_max", &fill, e[2].abs(), format!("{v:.3} vs {} ({})", r.v_max, percent(e[2])))?);
        list.push(checks.judge_in("v_max_position", &fill, e[4].abs(), format!("x = {x_v:.3} vs {}", r.x_vmax))?);
        Ok(list)
    }

    /// Whether every check of [`Outcome::checks`] passes.
    pub fn passes(&self, r: &Reference, checks: &Checks) -> Result<bool> {
        Ok(self.checks(r, checks)?.iter().all(|c| c.pass))
    }

    /// A run read back from a study's `cavity-runs.json` record. Fields that older files
    /// lack read as NaN (numbers), 0 (steps) or the last record's time; the particle
    /// fields (positions, temperature, arrows) are not stored. A run that stopped as
    /// steady under an earlier, weaker rule (Nu alone) is judged again on its records
    /// by today's ([`steady_test`]) and, if it fails, reported as not steady.
    pub fn from_json(v: &serde_json::Value, file: &std::path::Path) -> Result<Outcome> {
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
        let run = CavityRun {
            rayleigh: number("rayleigh"),
            model,
            cells: cells as usize,
            compression: number("compression"),
            expansion: v.get("expansion").and_then(|e| e.as_f64()).unwrap_or(EXPANSION),
            gradient: match v.get("gradient").and_then(|g| g.as_str()) {
                None => Gradient::Symmetric,
                Some(g) => Gradient::parse(g)
                    .with_context(|| format!("{}: a run with an unknown `gradient` {g:?}", file.display()))?,
            },
        };
        Ok(Outcome {
            run,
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

    /// The record [`Outcome::from_json`] reads back.
    pub fn to_json(&self) -> serde_json::Value {
        let r = &self.run;
        serde_json::json!({
            "rayleigh": r.rayleigh, "model": r.model.key(), "cells": r.cells, "compression": r.compression,
            "expansion": r.expansion, "gradient": r.gradient.key(),
            "failure": self.failure, "time": self.time, "steps": self.steps,
            "steady_time": self.steady_time, "wall_seconds": self.wall_seconds, "nusselt_hot": self.nusselt_hot,
            "nusselt_cold": self.nusselt_cold,
            "u_max": self.u_max, "y_umax": self.y_umax, "v_max": self.v_max, "x_vmax": self.x_vmax,
            "u_min": self.u_min, "y_umin": self.y_umin, "v_min": self.v_min, "x_vmin": self.x_vmin,
            "psi_mid": self.psi_mid, "mach": self.mach, "density_deviation": self.density_deviation,
            "diagnostics": self.diagnostics,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;
    use std::path::Path;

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
            probes: Vec::new(),
        }
    }

    /// Runs read back from a study: missing fields as NaN, and a steady claim made
    /// under a weaker rule judged again by today's (Nu flat, kinetic energy swinging:
    /// not steady).
    #[test]
    fn runs_are_read_back_and_judged_by_the_current_steady_test() {
        let settled: Vec<Diagnostics> = (0..=20).map(|k| record(k as Real * 0.005, 4.5, 400.0)).collect();
        let sloshing: Vec<Diagnostics> =
            (0..=20).map(|k| record(k as Real * 0.005, 4.5, 400.0 * (1.0 + 0.01 * k as Real))).collect();
        let file = Path::new("cavity-runs.json");
        let run = |diagnostics: &[Diagnostics]| {
            serde_json::json!({
                "rayleigh": 1e5, "model": "boussinesq", "cells": 80, "compression": 0.01, "steady_time": 0.1,
                "nusselt_hot": 4.5, "u_max": 34.6, "diagnostics": diagnostics,
            })
        };
        let o = Outcome::from_json(&run(&settled), file).unwrap();
        assert_eq!((o.run.rayleigh, o.run.model, o.run.cells, o.steady_time), (1e5, Model::Boussinesq, 80, Some(0.1)));
        assert_eq!((o.nusselt_hot, o.u_max, o.steps, o.time), (4.5, 34.6, 0, 0.1));
        assert!(o.nusselt_cold.is_nan() && o.mach.is_nan() && o.failure.is_none());
        // Kinetic energy rising 1 % a record, 5 % a window: no longer steady.
        assert_eq!(Outcome::from_json(&run(&sloshing), file).unwrap().steady_time, None);
        let unknown = serde_json::json!({ "model": "magic", "cells": 20 });
        assert!(Outcome::from_json(&unknown, file).unwrap_err().to_string().contains("model"));
        // What a study writes reads back, its pressure gradient included (a record from
        // before the choice is a symmetric run).
        assert_eq!(o.run.gradient, Gradient::Symmetric);
        let again = Outcome::from_json(&o.to_json(), file).unwrap();
        assert_eq!((again.run, again.nusselt_hot, again.steady_time), (o.run, o.nusselt_hot, o.steady_time));
        let mut renormalised = o.clone();
        renormalised.run.gradient = Gradient::Renormalised;
        assert_eq!(Outcome::from_json(&renormalised.to_json(), file).unwrap().run.gradient, Gradient::Renormalised);
        let mut odd = run(&settled);
        odd["gradient"] = "corrected".into();
        assert!(Outcome::from_json(&odd, file).unwrap_err().to_string().contains("gradient"));
    }

    /// The renormalised variant's overrides: its gradient, the shifting it needs and
    /// h = 2 dx in 2D; the symmetric run adds none of them.
    #[test]
    fn the_renormalised_variant_sets_its_gradient_shifting_and_support() {
        let symmetric = CavityRun::new(1e3, Model::EquationOfState, 40);
        let renormalised = CavityRun { gradient: Gradient::Renormalised, ..symmetric };
        let has = |run: &CavityRun, item: &str| run.overrides().iter().any(|o| o == item);
        assert!(has(&renormalised, "fluid.pressure_gradient=\"renormalised\""));
        assert!(has(&renormalised, "fluid.particle_shifting=2"));
        assert!(has(&renormalised, "resolution.smoothing_length_ratio=2"));
        assert!(has(&symmetric, "resolution.smoothing_length_ratio=3"));
        assert!(!symmetric.overrides().iter().any(|o| o.contains("pressure_gradient") || o.contains("shifting")));
        assert_eq!(
            (renormalised.label(), renormalised.key()),
            ("EOS-driven, renormalised ∇p".into(), "equation_of_state-renormalised".into())
        );
    }

    /// The parameterisation: Ra = g β ΔT L³/(ν α) with ν = Pr, c0 from δ.
    #[test]
    fn rayleigh_number_sets_gravity_and_the_sound_speed() {
        let run = CavityRun::new(1e4, Model::EquationOfState, 40);
        assert!((run.gravity() * run.expansion / PRANDTL - 1e4).abs() < 1e-9);
        assert!((run.sound_speed().powi(2) * EOS_COMPRESSION - run.gravity()).abs() < 1e-6 * run.gravity());
        let boussinesq = CavityRun::new(1e4, Model::Boussinesq, 40);
        assert!((boussinesq.pressure_scale() - run.gravity() * EXPANSION).abs() < 1e-9);
    }
}
