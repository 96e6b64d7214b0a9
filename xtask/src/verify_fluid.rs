//! `cargo xtask verify`, fluid part: classic flows with exact or experimental references.

use std::fmt::Write as _;
use std::time::Instant;

use anyhow::Result;
use sph_core::Real;
use sph_integrate::Simulation;
use sph_physics::exact;
use sph_setup::build_scene;

use crate::plot::{self, Series};
use crate::verify::{Report, load, set};

pub fn all(report: &mut Report) -> Result<()> {
    startup_flow(report, "poiseuille.toml", "Poiseuille")?;
    startup_flow(report, "couette.toml", "Couette")?;
    Ok(())
}

/// Runs `sim` up to time `t` (s).
fn advance<const D: usize>(sim: &mut Simulation<D>, t: Real) -> Result<()> {
    sim.scene.end_time = t;
    sim.run(u64::MAX, |_| {});
    anyhow::ensure!(sim.status.is_completed(), "{}: {}", sim.scene.name, sim.status.describe());
    Ok(())
}

/// Items 2 and 3: start-up flows between plates against their series solutions.
fn startup_flow(report: &mut Report, file: &str, title: &str) -> Result<()> {
    println!("fluid: {title} start-up flow");
    let case = load(file, &[])?;
    let mut sim = Simulation::<2>::new(build_scene::<2>(&case, file)?);
    let width = sim.scene.domain_max.y - sim.scene.domain_min.y;
    let water = &sim.scene.materials[0];
    let nu = water.viscosity / water.density;
    let poiseuille = title == "Poiseuille";
    let force = case.fluid.as_ref().map_or(0.0, |f| f.gravity[0]);
    let lid = case.walls.y_max.as_ref().and_then(|f| f.wall_velocity.as_ref()).map_or(0.0, |v| v[0]);
    let exact = |y: Real, t: Real| {
        if poiseuille { exact::poiseuille_startup(y, width, force, nu, t) } else { exact::couette_startup(y, width, lid, nu, t) }
    };
    let peak = if poiseuille { force * width * width / (8.0 * nu) } else { lid };
    let viscous_time = width * width / nu;
    let end = sim.scene.end_time;
    let started = Instant::now();
    let mut table = String::from("| t (s) | t ν/L² | L∞ error / steady peak |\n|---|---|---|\n");
    let (mut series, mut worst) = (Vec::new(), 0.0 as Real);
    for (k, fraction) in [0.0225, 0.045, 0.1125, 0.225, end / viscous_time].into_iter().enumerate() {
        let t = fraction * viscous_time;
        advance(&mut sim, t)?;
        let p = &sim.scene.particles;
        let error = (0..sim.scene.material_count)
            .map(|i| (sim.scene.velocity[i].x - exact(p.position[i].y - sim.scene.domain_min.y, sim.time)).abs())
            .fold(0.0, Real::max)
            / peak;
        worst = worst.max(error);
        writeln!(table, "| {:.4} | {fraction:.4} | {:.3} % |", sim.time, 100.0 * error)?;
        // Row averages for the chart.
        let mut rows: std::collections::BTreeMap<i64, (Real, Real, usize)> = Default::default();
        for i in 0..sim.scene.material_count {
            let y = p.position[i].y;
            let e = rows.entry((y / sim.scene.spacing).floor() as i64).or_insert((y, 0.0, 0));
            e.1 += sim.scene.velocity[i].x;
            e.2 += 1;
        }
        series.push(Series {
            label: format!("SPH t = {:.3} s", sim.time),
            points: rows.values().map(|&(y, u, n)| (y * 1000.0, u / n as Real / peak)).collect(),
            dashed: false,
        });
        series.push(Series {
            label: if k == 0 { "exact".into() } else { String::new() },
            points: (0..=100).map(|j| j as Real / 100.0 * width).map(|y| (y * 1000.0, exact(y, sim.time) / peak)).collect(),
            dashed: true,
        });
    }
    let seconds = started.elapsed().as_secs_f64();
    let picture = format!("{}.png", title.to_lowercase());
    plot::line_chart(&report.dir.join(&picture), &format!("{title} start-up flow"), "y (mm)", "u / steady peak", &series, false, false)?;
    report.check(
        &format!("fluid. {title} start-up, L∞ velocity error"),
        format!("{:.3} % of the steady peak (worst of 5 times)", 100.0 * worst),
        "2 %",
        worst < 0.02,
    );
    let (material, walls) = sim.counts();
    writeln!(
        report.body,
        "## Fluid: {title} start-up flow\n\n`cases/{file}`: plates {width} m apart, ν = {nu:.3e} m²/s, steady peak {peak:.4e} m/s; \
         {material} fluid + {walls} wall particles, {} steps in {seconds:.2} s. Velocity of every particle against the series \
         solution (Morris, Fox & Zhu 1997):\n\n{table}\n![{title}]({picture})\n",
        sim.step_count
    )?;
    Ok(())
}
