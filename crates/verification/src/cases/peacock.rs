//! The paper's Table 1 (Peacock & Holmes, section 3): runs of
//! `cases/peacock-cavity/peacock-cavity.toml` with the temperature EOS of eq. 10 at the
//! paper's (γ, c0²), the measures behind each verdict, and the trends the paper states.
//!
//! Verdicts come from three documented measures (see [`verdict`]):
//! - clumping: the fraction of fluid particles whose nearest neighbour is closer
//!   than half the lattice spacing at the end ([`crate::analysis::clumping`]);
//! - how far the flow has carried heat: the RMS difference, as a fraction of the
//!   wall temperature difference, between the run's temperature field at the end and
//!   a conduction-only run of the same box (same particles and kernel, nothing
//!   moving) — what the paper's temperature pictures show;
//! - whether that flow is convection: the mean flow (velocity averaged over 10 × 10
//!   spatial bins and the last 100 s), its circulation in the sense a hot left wall
//!   drives (up the hot wall, down the cold one) against its root-mean-square speed
//!   ([`crate::analysis::mean_flow`]).

use std::time::Instant;

use anyhow::Result;
use sph_core::Real;
use sph_integrate::{Diagnostics, Observer, Simulation};

use crate::analysis::clumping::clumped_fraction;
use crate::analysis::mean_flow::{Extremes, MeanFlow, MeanFlowMeasures};
use crate::analysis::statistics::kendall_tau;
use crate::{CaseFolder, run_to};

/// The case folder's name.
pub const FOLDER: &str = "peacock-cavity";
/// Bins per axis of the mean-flow average.
const BINS: usize = 10;
/// The mean flow averages over this last part of the run, s.
const MEAN_FLOW_WINDOW: Real = 100.0;
/// A particle whose nearest neighbour is closer than this fraction of dx counts as clumped.
pub const CLUMP_DISTANCE: Real = 0.5;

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

/// The paper's Table 1, from the folder's `paper_table1.tsv`.
pub fn paper_table(folder: &CaseFolder) -> Result<Vec<PaperRow>> {
    let t = folder.reference("paper_table1.tsv")?;
    anyhow::ensure!(t.len() == 12, "{}: expected the paper's 12 rows, found {}", t.path.display(), t.len());
    (0..t.len())
        .map(|k| {
            Ok(PaperRow {
                gamma: t.value(k, "gamma")?,
                coefficient: t.value(k, "c0_or_c0sq")?,
                max_density_deviation: t.number(k, "max_rho_dev_pct")?,
                end_density_deviation: t.value(k, "rho_dev_500s_pct")?,
                end_max_speed: t.value(k, "v_max_500s")?,
                convection: t.text(k, "convection")?.to_string(),
                figure: t.text(k, "figure")?.to_string(),
            })
        })
        .collect()
}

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
    pub mean_flow: MeanFlowMeasures,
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
}

impl Outcome {
    /// Circulation / RMS mean-flow speed: near 1 for one coherent cell, near 0 for noise.
    pub fn coherence(&self) -> Real {
        self.mean_flow.coherence()
    }
}

/// The overrides of a run at (γ, c0²), then `extra`.
pub fn overrides(gamma: Real, coefficient: Real, extra: &[String]) -> Vec<String> {
    let mut all = vec![
        format!("fluid.equation_of_state.gamma={gamma}"),
        format!("fluid.equation_of_state.coefficient={coefficient}"),
    ];
    all.extend_from_slice(extra);
    all
}

/// Runs the cavity at (γ, c0²) with `extra` overrides, `observers` watching (an output
/// writer), and measures it.
pub fn run(
    folder: &CaseFolder,
    gamma: Real,
    coefficient: Real,
    extra: &[String],
    observers: &mut [&mut dyn Observer<2>],
) -> Result<Outcome> {
    let case = folder.load(&overrides(gamma, coefficient, extra))?;
    let mut sim = crate::simulation::<2>(&case)?;
    let end = sim.scene().time.end;
    let mut mean_flow = MeanFlow::new(BINS, end - MEAN_FLOW_WINDOW);
    let mut extremes = Extremes::default();
    let started = Instant::now();
    {
        let mut all: Vec<&mut dyn Observer<2>> = Vec::with_capacity(observers.len() + 2);
        for o in observers.iter_mut() {
            all.push(&mut **o);
        }
        all.push(&mut extremes);
        all.push(&mut mean_flow);
        sim.run(&mut all).map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    let wall_seconds = started.elapsed().as_secs_f64();
    let fluid = sim.fluid().expect("a fluid case");
    let spacing = sim.scene().spacing;
    let last = sim.diagnostics.last().cloned().expect("a final record");
    let (departure, nusselt_conduction) = thermal_departure(folder, &case, &sim)?;
    let nusselt = |face: &str| last.nusselt.get(face).copied().unwrap_or(Real::NAN);
    let mut outcome = Outcome {
        gamma,
        coefficient,
        status: sim.status.word().to_string(),
        time: sim.time,
        steps: sim.step_count,
        particles: sim.scene().material_count,
        wall_seconds,
        max_density_deviation: 100.0 * extremes.density_deviation,
        end_density_deviation: 100.0 * Extremes::density_deviation_now(&sim),
        end_max_speed: sim.max_speed(),
        mean_flow: mean_flow.measures(&sim),
        clumped_fraction: clumped_fraction(&fluid.nearest_distance, spacing, CLUMP_DISTANCE),
        thermal_departure: departure,
        min_spacing_ratio: last.min_spacing_ratio.unwrap_or(Real::NAN),
        wall_penetration: extremes.wall_penetration / spacing,
        nusselt_hot: nusselt("x_min"),
        nusselt_conduction,
        nusselt_cold: nusselt("x_max"),
        verdict: String::new(),
        diagnostics: sim.diagnostics.clone(),
    };
    outcome.verdict =
        if sim.status.is_completed() { verdict(&outcome) } else { format!("failed: {}", sim.status.describe()) };
    Ok(outcome)
}

/// The RMS difference between the run's temperature at its end and a conduction-only
/// run of the same box to the same time, sampled where the fluid particles ended, over
/// the wall temperature difference; and the conduction-only run's hot-wall Nu.
fn thermal_departure(folder: &CaseFolder, case: &sph_setup::Case, sim: &Simulation<2>) -> Result<(Real, Real)> {
    let mut still = case.clone();
    still.fluid = None;
    let mut conduction = crate::simulation::<2>(&still)?;
    run_to(&mut conduction, sim.time)?;
    let walls: Vec<Real> = sim.scene().face_temperature.iter().flatten().copied().collect();
    let spread = walls.iter().copied().fold(Real::NEG_INFINITY, Real::max)
        - walls.iter().copied().fold(Real::INFINITY, Real::min);
    anyhow::ensure!(spread > 0.0, "{}: the cavity needs walls at two different temperatures", folder.name);
    let (p, mc) = (sim.particles(), sim.scene().material_count);
    let mut sum2 = 0.0;
    for i in 0..mc {
        let reference = conduction.sample_temperature(&p.position[i]).unwrap_or(p.temperature[i]);
        sum2 += (p.temperature[i] - reference).powi(2);
    }
    let nusselt = conduction.diagnostics().nusselt.get("x_min").copied().unwrap_or(Real::NAN);
    Ok(((sum2 / mc as Real).sqrt() / spread, nusselt))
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
