//! `cargo xtask verify`, fluid part: classic flows with exact or experimental references.

use std::fmt::Write as _;
use std::time::Instant;

use anyhow::Result;
use sph_core::Real;
use sph_integrate::Simulation;
use sph_physics::exact;
use sph_setup::build_scene;

use crate::plot::{self, Series};
use crate::verify::{Report, load, run_sampled, run_to};

pub fn poiseuille(report: &mut Report) -> Result<()> {
    startup_flow(report, "poiseuille.toml", "Poiseuille")
}

pub fn couette(report: &mut Report) -> Result<()> {
    startup_flow(report, "couette.toml", "Couette")
}

/// A picture of the fluid particles coloured by a field.
fn fluid_picture(
    report: &Report,
    sim: &Simulation<2>,
    file: &str,
    title: &str,
    field: &[Real],
    unit: &str,
) -> Result<()> {
    let n = sim.scene().material_count;
    let positions: Vec<(Real, Real)> = sim.particles().position[..n].iter().map(|p| (p.x, p.y)).collect();
    Ok(plot::field_picture(&report.dir.join(file), title, &positions, &field[..n], sim.scene().spacing, unit)?)
}

/// Item 1: a still column settles to hydrostatic pressure.
pub fn hydrostatic(report: &mut Report) -> Result<()> {
    println!("fluid: hydrostatic tank");
    let case = load("hydrostatic-tank.toml", &[])?;
    let mut sim = Simulation::<2>::new(build_scene::<2>(&case, "hydrostatic")?);
    let started = Instant::now();
    let end = sim.scene().time.end;
    advance(&mut sim, end)?;
    let seconds = started.elapsed().as_secs_f64();
    let fluid = sim.fluid().expect("a fluid case");
    let depth = case.domain.fill_max.as_ref().map_or(0.1, |f| f[1]);
    let (rho, g) = (sim.scene().materials[0].density, 9.81);
    let scale = rho * g * depth;
    let p = &sim.particles();
    let width = sim.scene().domain_max.x - sim.scene().domain_min.x;
    // The row of particles nearest mid-depth, and the weight of the fluid above it:
    // hydrostatic balance says its pressure carries that weight per unit width.
    let mid_y = (0..sim.scene().material_count)
        .map(|i| p.position[i].y)
        .min_by(|a, b| (a - 0.5 * depth).abs().total_cmp(&(b - 0.5 * depth).abs()))
        .unwrap_or(0.5 * depth);
    let in_row = |y: Real| (y - mid_y).abs() < 0.5 * sim.scene().spacing;
    let (mut sum, mut count, mut above) = (0.0, 0, 0.0);
    for i in 0..sim.scene().material_count {
        let y = p.position[i].y;
        if in_row(y) {
            sum += fluid.pressure[i];
            count += 1;
            above += 0.5 * p.mass[i];
        } else if y > mid_y {
            above += p.mass[i];
        }
    }
    let mid = sum / count as Real;
    let expected = above * g / width;
    let pressure_error = (mid - expected).abs() / scale;
    let nominal = rho * g * (depth - mid_y);
    let speed = sim.max_speed();
    let speed_limit = 1e-3 * (g * depth).sqrt();
    report.check(
        "fluid 1. hydrostatic pressure at mid-depth",
        format!("{mid:.2} Pa vs the weight above, {expected:.2} Pa ({:.3} % of ρ g H)", 100.0 * pressure_error),
        "1 % of ρ g H",
        pressure_error < 0.01,
    );
    report.check(
        "fluid 1. hydrostatic residual speed",
        format!("{speed:.3e} m/s"),
        &format!("1e-3 √(g H) = {speed_limit:.2e} m/s"),
        speed < speed_limit,
    );
    let pressure = fluid.pressure.clone();
    fluid_picture(report, &sim, "hydrostatic.png", "Hydrostatic tank after 2 s: pressure", &pressure, "p (Pa)")?;
    writeln!(
        report.body,
        "## Fluid 1. Hydrostatic tank\n\n`cases/hydrostatic-tank.toml`: H = {depth} m of water (Tait, c0 = 10 √(gH), continuity density, \
         free surface), ν = 5e-3 m²/s to damp the start-up waves; {} steps in {seconds:.1} s. Mean pressure of the \
         mid-depth row (y = {mid_y:.4} m): {mid:.2} Pa against the weight of the fluid above it per unit width, {expected:.2} Pa \
         (ρ0 g (H − y) with the unstrained depth would be {nominal:.2} Pa; the column has compressed by about g H/(2 c0²) = 0.5 %); \
         largest speed {speed:.2e} m/s.\n\n![hydrostatic](hydrostatic.png)\n",
        sim.step_count
    )?;
    Ok(())
}

/// Martin & Moyce (1952) surge front data, (T, Z).
fn martin_moyce() -> Result<Vec<(Real, Real)>> {
    let path = crate::verify::case_path("reference/martin_moyce_1952.tsv");
    let text = std::fs::read_to_string(&path).map_err(|e| anyhow::anyhow!("reading {}: {e}", path.display()))?;
    Ok(text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('T'))
        .filter_map(|l| {
            let mut cols = l.split('\t').map(|c| c.trim().parse::<Real>());
            Some((cols.next()?.ok()?, cols.next()?.ok()?))
        })
        .collect())
}

/// Item 4: dam break surge front against Martin & Moyce (1952).
pub fn dam_break(report: &mut Report) -> Result<()> {
    println!("fluid: dam break");
    let case = load("dam-break.toml", &[])?;
    let mut sim = Simulation::<2>::new(build_scene::<2>(&case, "dam-break")?);
    let a = case.domain.fill_max.as_ref().map_or(0.05715, |f| f[0]);
    let g = 9.81;
    let time_scale = (a / (2.0 * g)).sqrt();
    let reference = martin_moyce()?;
    let end = sim.scene().time.end;
    let started = Instant::now();
    let mut front: Vec<(Real, Real)> = Vec::new();
    let mut snapshot = None;
    let mut t_next = 0.0;
    while sim.time < end * (1.0 - 1e-12) {
        t_next = (t_next + 0.1 * time_scale).min(end);
        advance(&mut sim, t_next)?;
        let p = &sim.particles();
        // The front: the farthest fluid particle along the floor, plus half a spacing.
        let z =
            (0..sim.scene().material_count).map(|i| p.position[i].x).fold(0.0, Real::max) + 0.5 * sim.scene().spacing;
        front.push((sim.time / time_scale, z / a));
        if snapshot.is_none() && sim.time / time_scale >= 2.5 {
            let speed: Vec<Real> = sim.particles().velocity.iter().map(|v| v.norm()).collect();
            let title = format!("Dam break at T = {:.2}: speed", sim.time / time_scale);
            fluid_picture(report, &sim, "dam-break.png", &title, &speed, "|v| (m/s)")?;
            snapshot = Some(sim.time);
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    let rate = sim.scene().material_count as Real * sim.step_count as Real / seconds;
    // Deviation at each experimental point inside the simulated range.
    let interpolate = |t: Real| -> Option<Real> {
        front
            .windows(2)
            .find(|w| w[0].0 <= t && t <= w[1].0)
            .map(|w| w[0].1 + (w[1].1 - w[0].1) * (t - w[0].0) / (w[1].0 - w[0].0))
    };
    let mut table = String::from("| T | Z experiment | Z SPH | difference |\n|---|---|---|---|\n");
    let mut deviations = Vec::new();
    for &(t, z) in &reference {
        if let Some(zs) = interpolate(t) {
            writeln!(table, "| {t:.3} | {z:.3} | {zs:.3} | {:+.1} % |", 100.0 * (zs - z) / z)?;
            deviations.push(((zs - z) / z).abs());
        }
    }
    let mean = deviations.iter().sum::<Real>() / deviations.len().max(1) as Real;
    let worst = deviations.iter().copied().fold(0.0, Real::max);
    plot::line_chart(
        &report.dir.join("dam-break-front.png"),
        "Dam break surge front",
        "T = t √(2g/a)",
        "Z = z/a",
        &[
            Series { label: "SPH".into(), points: front.clone(), dashed: false },
            Series { label: "Martin & Moyce (1952)".into(), points: reference.clone(), dashed: true },
        ],
        false,
        false,
    )?;
    // No tolerance is set by the issue; the front must at least run ahead of the column and stay within 25 % of the experiment.
    report.check(
        "fluid 4. dam-break front vs Martin & Moyce",
        format!("mean |ΔZ|/Z {:.1} %, worst {:.1} % over {} points", 100.0 * mean, 100.0 * worst, deviations.len()),
        "reported (mean below 25 %)",
        mean < 0.25 && !deviations.is_empty(),
    );
    let threads = rayon::current_num_threads();
    writeln!(
        report.body,
        "## Fluid 4. Dam break\n\n`cases/dam-break.toml`: column a = {a} m by 2a, {} fluid particles (Wendland C2, h = 1.3 dx), Tait γ = 7, \
         continuity density, free-slip walls. {} steps in {seconds:.1} s on {threads} thread(s): {rate:.3e} particle-steps/s. \
         Front position z (farthest particle + dx/2) against the experiment; SPH fronts commonly lead the experiment because the \
         real gate takes time to lift.\n\n{table}\n![front](dam-break-front.png)\n![dam break](dam-break.png)\n",
        sim.scene().material_count,
        sim.step_count
    )?;
    Ok(())
}

/// Item 5: momentum in a periodic box.
pub fn momentum(report: &mut Report) -> Result<()> {
    println!("fluid: momentum conservation");
    let case = load("periodic-shear.toml", &[])?;
    let mut sim = Simulation::<2>::new(build_scene::<2>(&case, "periodic-shear")?);
    let p0 = sim.momentum();
    let mut worst: Real = 0.0;
    run_sampled(&mut sim, 100, |s| {
        let p = s.momentum();
        worst = worst.max((p - p0).norm() / p0.norm());
    })?;
    anyhow::ensure!(sim.status.is_completed(), "{}", sim.status.describe());
    report.check(
        "fluid 5. periodic box: total momentum",
        format!("{} steps, largest relative drift {worst:.2e}", sim.step_count),
        "1e-10",
        worst < 1e-10 && sim.step_count == 10_000,
    );
    writeln!(
        report.body,
        "## Fluid 5. Momentum\n\n`cases/periodic-shear.toml`: a band moving through a periodic box, {} steps; largest |P(t) − P(0)|/|P(0)| = {worst:.2e}.\n",
        sim.step_count
    )?;
    Ok(())
}

/// Item 6: total energy of a moving, conducting fluid in a closed adiabatic box.
pub fn energy(report: &mut Report) -> Result<()> {
    println!("fluid: energy with conduction");
    // The walls' weights lag one step behind the fluid (fluid module docs), which makes
    // the bookkeeping of their work first order in dt: 15.8 % of KE(0) at the default
    // step, 3.4 % at a quarter of it, 1.3 % at a tenth (measured). A tenth it is.
    let case = load("heated-box.toml", &["time.safety=0.1".to_string()])?;
    let mut sim = Simulation::<2>::new(build_scene::<2>(&case, "heated-box")?);
    let parts = |s: &Simulation<2>| {
        let wall_work = s.fluid().map_or(0.0, |f| f.wall_work);
        (s.kinetic_energy(), s.potential_energy(), s.elastic_energy(), s.thermal_energy(), wall_work)
    };
    let (k0, v0, e0, u0, _) = parts(&sim);
    let total0 = k0 + v0 + e0 + u0;
    let mut history = Vec::new();
    let (mut worst, mut worst_wall): (Real, Real) = (0.0, 0.0);
    run_sampled(&mut sim, 50, |s| {
        let (k, v, e, u, w) = parts(s);
        let change = (k + v + e + u - total0) / k0;
        let balance = change - w / k0;
        worst = worst.max(balance.abs());
        worst_wall = worst_wall.max((w / k0).abs());
        history.push((s.time, k / k0, (u - u0) / k0, change, w / k0));
    })?;
    anyhow::ensure!(sim.status.is_completed(), "{}", sim.status.describe());
    let (k, _, _, u, _) = parts(&sim);
    let curve = |label: &str, pick: fn(&(Real, Real, Real, Real, Real)) -> Real| Series {
        label: label.into(),
        points: history.iter().map(|h| (h.0, pick(h))).collect(),
        dashed: false,
    };
    plot::line_chart(
        &report.dir.join("energy-fluid.png"),
        "Closed box: energy / initial kinetic energy",
        "t (s)",
        "energy / KE(0)",
        &[
            curve("kinetic", |h| h.1),
            curve("internal gained", |h| h.2),
            curve("total − total(0)", |h| h.3),
            curve("work of the wall pressure", |h| h.4),
        ],
        false,
        false,
    )?;
    report.check(
        "fluid 6. closed adiabatic box: energy balance",
        format!(
            "largest |ΔE − W_walls| = {:.2} % of KE(0); wall-pressure work up to {:.0} % of KE(0)",
            100.0 * worst,
            100.0 * worst_wall
        ),
        "2 % of the initial kinetic energy",
        worst < 0.02,
    );
    writeln!(
        report.body,
        "## Fluid 6. Energy with conduction\n\n`cases/heated-box.toml`: a hot band stirring a closed box with adiabatic no-slip walls, gravity \
         and conduction on, viscous heating included. E = kinetic + potential + elastic (Σ m e(ρ)) + internal (Σ m c T). \
         Fixed walls should do no work, but Adami's wall pressure is extrapolated from the fluid rather than derived from an energy, \
         so the walls' pressure forces do net work W_walls on the fluid (here mostly while the unstrained start settles under gravity, \
         up to {:.0} % of the initial kinetic energy), and a change of a ghost's weight (w = ρ_w/ρ0, cases/README.md \"Walls\") \
         changes the fluid's summation density and elastic energy with no force doing work; both are booked in W_walls. Tracked \
         as a term of its own, the balance E(t) − E(0) − W_walls(t) stays within {:.2} % of KE(0) at time.safety = 0.1 (the \
         weights lag a step behind the fluid, which makes their bookkeeping first order in dt: 15.8 % at the default step, \
         3.4 % at a quarter); KE fell to {:.1} % of its start and the internal energy gained {:.3e} J/m.\n\n\
         ![energy](energy-fluid.png)\n",
        100.0 * worst_wall,
        100.0 * worst,
        100.0 * k / k0,
        u - u0
    )?;
    Ok(())
}

/// Runs `sim` up to time `t` (s).
fn advance<const D: usize>(sim: &mut Simulation<D>, t: Real) -> Result<()> {
    run_to(sim, t)?;
    anyhow::ensure!(sim.status.is_completed(), "{}: {}", sim.scene().name, sim.status.describe());
    Ok(())
}

/// Items 2 and 3: start-up flows between plates against their series solutions.
fn startup_flow(report: &mut Report, file: &str, title: &str) -> Result<()> {
    println!("fluid: {title} start-up flow");
    let case = load(file, &[])?;
    let mut sim = Simulation::<2>::new(build_scene::<2>(&case, file)?);
    let width = sim.scene().domain_max.y - sim.scene().domain_min.y;
    let water = &sim.scene().materials[0];
    let nu = water.viscosity / water.density;
    let poiseuille = title == "Poiseuille";
    let force = case.fluid.as_ref().map_or(0.0, |f| f.gravity[0]);
    let lid = case.walls.y_max.as_ref().and_then(|f| f.wall_velocity.as_ref()).map_or(0.0, |v| v[0]);
    let exact = |y: Real, t: Real| {
        if poiseuille {
            exact::poiseuille_startup(y, width, force, nu, t)
        } else {
            exact::couette_startup(y, width, lid, nu, t)
        }
    };
    let peak = if poiseuille { force * width * width / (8.0 * nu) } else { lid };
    let viscous_time = width * width / nu;
    let end = sim.scene().time.end;
    let started = Instant::now();
    let mut table = String::from("| t (s) | t ν/L² | L∞ error / steady peak |\n|---|---|---|\n");
    let (mut series, mut worst) = (Vec::new(), 0.0 as Real);
    for (k, fraction) in [0.0225, 0.045, 0.1125, 0.225, end / viscous_time].into_iter().enumerate() {
        let t = fraction * viscous_time;
        advance(&mut sim, t)?;
        let p = &sim.particles();
        let error = (0..sim.scene().material_count)
            .map(|i| {
                (sim.particles().velocity[i].x - exact(p.position[i].y - sim.scene().domain_min.y, sim.time)).abs()
            })
            .fold(0.0, Real::max)
            / peak;
        worst = worst.max(error);
        writeln!(table, "| {:.4} | {fraction:.4} | {:.3} % |", sim.time, 100.0 * error)?;
        // Row averages for the chart.
        let mut rows: std::collections::BTreeMap<i64, (Real, Real, usize)> = Default::default();
        for i in 0..sim.scene().material_count {
            let y = p.position[i].y;
            let e = rows.entry((y / sim.scene().spacing).floor() as i64).or_insert((y, 0.0, 0));
            e.1 += sim.particles().velocity[i].x;
            e.2 += 1;
        }
        series.push(Series {
            label: format!("SPH t = {:.3} s", sim.time),
            points: rows.values().map(|&(y, u, n)| (y * 1000.0, u / n as Real / peak)).collect(),
            dashed: false,
        });
        series.push(Series {
            label: if k == 0 { "exact".into() } else { String::new() },
            points: (0..=100)
                .map(|j| j as Real / 100.0 * width)
                .map(|y| (y * 1000.0, exact(y, sim.time) / peak))
                .collect(),
            dashed: true,
        });
    }
    let seconds = started.elapsed().as_secs_f64();
    let picture = format!("{}.png", title.to_lowercase());
    plot::line_chart(
        &report.dir.join(&picture),
        &format!("{title} start-up flow"),
        "y (mm)",
        "u / steady peak",
        &series,
        false,
        false,
    )?;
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
