//! `cargo xtask dambreak`: the dam break at water viscosity (ν = 1e-6 m²/s) over
//! resolutions and free-surface terms, against Martin & Moyce (1952). Each variant is a
//! set of case overrides; each run reports the front error (as run, and with the
//! experiment's gate delay [`GATE_DELAY`]), the delay that would fit this run best, the
//! closest pair, the deepest wall excursion and its cost.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use serde_json::json;
use sph_core::Real;
use sph_verification::CaseFolder;
use sph_verification::analysis::hydrostatic::density_and_gravity;
use sph_verification::analysis::pressure_noise::pressure_noise;
use sph_verification::analysis::surge_front::{beside_delayed, fit_delay};
use sph_verification::cases::dam_break::{self, GATE_DELAY};

use crate::plot;

/// Column width a of the shipped case, m.
const WIDTH: Real = 0.05715;

/// A named set of overrides on top of the water viscosity.
pub struct Variant {
    pub name: &'static str,
    pub overrides: &'static [&'static str],
}

/// T = t √(2g/a) of the pressure pictures and noise measurements.
const PICTURE_TIMES: [Real; 2] = [2.0, 6.0];

/// What every variant starts from: the shipped case at water viscosity (μ = 1e-3 Pa s
/// at ρ0 = 1000 kg/m³) with its free-surface terms off, and δ-SPH, where a variant
/// switches it on, in its original form unless the variant names the renormalised one
/// (the case ships the renormalised form, which the case check refuses beside δ = 0).
const BASE: [&str; 4] = [
    "material.0.viscosity=0.001",
    "fluid.density_diffusion=0",
    "fluid.density_diffusion_form=\"original\"",
    "fluid.particle_shifting=0",
];

/// The variants the study compares by default.
pub const VARIANTS: &[Variant] = &[
    Variant { name: "water viscosity alone", overrides: &[] },
    Variant { name: "δ-SPH 0.1", overrides: &["fluid.density_diffusion=0.1"] },
    Variant {
        name: "δ-SPH 0.1, α 0.02",
        overrides: &["fluid.density_diffusion=0.1", "fluid.artificial_viscosity=0.02"],
    },
    Variant { name: "shifting 2", overrides: &["fluid.particle_shifting=2"] },
    Variant {
        name: "δ-SPH 0.1, shifting 2", overrides: &["fluid.density_diffusion=0.1", "fluid.particle_shifting=2"]
    },
    Variant {
        name: "renormalised δ-SPH 0.1, shifting 2",
        overrides: &[
            "fluid.density_diffusion=0.1",
            "fluid.density_diffusion_form=\"renormalised\"",
            "fluid.particle_shifting=2",
        ],
    },
];

/// Runs every variant whose name contains `only` (all if `None`) at each a/dx of
/// `columns` (default 25, 50), with `extra` overrides; writes DIR/dambreak.md and
/// DIR/dambreak.json.
pub fn main(root: &Path, dir: &Path, columns: &[usize], only: Option<&str>, extra: &[String]) -> Result<i32> {
    std::fs::create_dir_all(dir)?;
    plot::register_font()?;
    let folder = CaseFolder::new(root, dam_break::FOLDER);
    let columns = if columns.is_empty() { vec![25, 50] } else { columns.to_vec() };
    let mut table = format!(
        "| variant | a/dx | fluid particles | outcome | front mean / worst | with ΔT = {GATE_DELAY} | best ΔT (mean) | closest pair (dx) | deepest wall excursion (dx) | pressure noise / (ρ0 g 2a) | steps | wall s |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut rows = Vec::new();
    // An exact name picks that variant alone; otherwise every name containing `only`.
    let exact = VARIANTS.iter().any(|v| Some(v.name) == only);
    let picked = |v: &&Variant| only.is_none_or(|o| if exact { v.name == o } else { v.name.contains(o) });
    for (index, variant) in VARIANTS.iter().enumerate().filter(|(_, v)| picked(v)) {
        for &n in &columns {
            let mut overrides: Vec<String> = BASE.iter().map(|s| s.to_string()).collect();
            overrides.push(format!("resolution.spacing={}", WIDTH / n as Real));
            overrides.extend(variant.overrides.iter().map(|s| s.to_string()));
            overrides.extend(extra.iter().cloned());
            eprintln!("dambreak: {} at a/dx = {n}", variant.name);
            // Pressure pictures and noise at T = 2 and 6, the first frame at or after each.
            let mut noise = Vec::new();
            let (sim, o) = dam_break::run(&folder, &overrides, |sim, t| {
                for mark in PICTURE_TIMES {
                    if t >= mark && !noise.iter().any(|&(m, _)| m == mark) {
                        let (rho, g) = density_and_gravity(sim).context("the dam break needs a fluid")?;
                        let scale = rho * g * 2.0 * WIDTH;
                        noise.push((mark, pressure_noise(sim) / scale));
                        let file = format!("dambreak-v{index}-{n}-T{mark}.png");
                        let title = format!("{} at a/dx = {n}, T = {t:.2}: pressure", variant.name);
                        let pressure = &sim.fluid().expect("a fluid").pressure;
                        plot::material_picture(dir, sim, &file, &title, pressure, "p (Pa)")?;
                    }
                }
                Ok(())
            })?;
            let noise_text: Vec<String> = noise.iter().map(|(m, v)| format!("T {m}: {v:.2e}")).collect();
            let outcome = match &o.stopped {
                None => "completed".to_string(),
                Some((t, why)) => format!("stopped at T = {t:.2}: {why}"),
            };
            let percent = |x: Real| 100.0 * x;
            let pair = |points: usize, mean: Real, worst: Real| {
                if points == 0 { "-".to_string() } else { format!("{:.1} / {:.1} %", percent(mean), percent(worst)) }
            };
            let delayed_points = beside_delayed(&o.front, &o.reference, GATE_DELAY).len();
            let best = fit_delay(&o.front, &o.reference, 1.0, 0.01, 8);
            let best_text = best.map_or("-".into(), |(d, m)| format!("{d:.2} ({:.1} %)", percent(m)));
            let line = format!(
                "| {} | {n} | {} | {outcome} | {} | {} | {best_text} | {:.3} | {:.3} | {} | {} | {:.0} |",
                variant.name,
                sim.scene().material_count,
                pair(o.beside.len(), o.mean_deviation, o.worst_deviation),
                pair(delayed_points, o.delayed_mean_deviation, o.delayed_worst_deviation),
                o.closest_pair,
                o.wall_penetration,
                noise_text.join(", "),
                o.steps,
                o.wall_seconds
            );
            eprintln!("{line}");
            writeln!(table, "{line}")?;
            rows.push(json!({
                "variant": variant.name, "overrides": overrides, "column_over_spacing": n,
                "fluid_particles": sim.scene().material_count, "stopped": o.stopped.as_ref().map(|s| s.1.clone()),
                "stopped_at_T": o.stopped.as_ref().map(|s| s.0),
                "mean_deviation": o.mean_deviation, "worst_deviation": o.worst_deviation,
                "delayed_mean_deviation": o.delayed_mean_deviation, "delayed_worst_deviation": o.delayed_worst_deviation,
                "best_delay": best.map(|b| b.0), "best_delay_mean_deviation": best.map(|b| b.1),
                "closest_pair_dx": o.closest_pair, "wall_penetration_dx": o.wall_penetration,
                "pressure_noise": noise, "front": o.front, "steps": o.steps, "wall_seconds": o.wall_seconds,
            }));
        }
    }
    let threads = rayon::current_num_threads();
    let text = format!(
        "# Dam break at water viscosity\n\n`cases/dam-break/dam-break.toml` at ν = 1e-6 m²/s against Martin & Moyce (1952), {threads} thread(s). \
         The front is the farthest particle plus dx/2; \"with ΔT\" compares each experimental point (T, Z) with the simulated front at T − ΔT, \
         the delay of the experiment's gate (`GATE_DELAY` in sph_verification::cases::dam_break, fitted once on the finest run), the same at every resolution.\n\n{table}"
    );
    std::fs::write(dir.join("dambreak.md"), &text)?;
    std::fs::write(dir.join("dambreak.json"), serde_json::to_string_pretty(&rows)?)?;
    println!("{text}");
    Ok(0)
}
