//! `cargo xtask verify`, fluid part: classic flows with exact or experimental
//! references. Each section runs its case folder's case and judges it by the folder's
//! `checks.toml`.

use std::fmt::Write as _;
use std::time::Instant;

use anyhow::{Context, Result};
use sph_core::Real;
use sph_integrate::Simulation;
use sph_physics::exact;
use sph_verification::analysis::hydrostatic::{density_and_gravity, mid_depth_row};
use sph_verification::analysis::profiles::row_velocity;
use sph_verification::analysis::surge_front::beside_delayed;
use sph_verification::cases::dam_break::{self, GATE_DELAY};
use sph_verification::cases::lid_cavity;
use sph_verification::{run_sampled, run_to, simulation};

use crate::plot::{self, Series};
use crate::report::Report;

pub fn poiseuille(report: &mut Report) -> Result<()> {
    startup_flow(report, "poiseuille", "Poiseuille")
}

pub fn couette(report: &mut Report) -> Result<()> {
    startup_flow(report, "couette", "Couette")
}

/// What a still column settled to: the mid-depth row against the weight above it.
struct Settled {
    depth: Real,
    mid_y: Real,
    row: usize,
    mid: Real,
    expected: Real,
    nominal: Real,
    speed: Real,
    steps: u64,
    seconds: f64,
}

/// Runs the still column of case folder `name` to its end and judges it by the
/// folder's `pressure` and `residual_speed` checks; the run, for pictures.
fn still_column<const D: usize>(report: &mut Report, name: &str) -> Result<(Simulation<D>, Settled)> {
    let folder = report.case(name);
    let case = folder.load(&[])?;
    let mut sim = simulation::<D>(&case)?;
    let started = Instant::now();
    let end = sim.scene().time.end;
    advance(&mut sim, end)?;
    let seconds = started.elapsed().as_secs_f64();
    let up = D - 1;
    let depth = case.domain.fill_max.as_ref().map_or(0.1, |f| f[up]);
    let (rho, g) = density_and_gravity(&sim).context("a still column needs a fluid")?;
    let scale = rho * g * depth;
    let (min, max) = (sim.scene().domain_min, sim.scene().domain_max);
    let section: Real = (0..up).map(|a| max[a] - min[a]).product();
    let row = mid_depth_row(&sim, depth, g, section).expect("a fluid case");
    let pressure_error = (row.pressure - row.weight).abs() / scale;
    let speed = sim.max_speed();
    let free_fall = (g * depth).sqrt();
    let checks = folder.checks()?;
    let measured = format!(
        "{:.2} Pa vs the weight above, {:.2} Pa ({:.3} % of ρ g H)",
        row.pressure,
        row.weight,
        100.0 * pressure_error
    );
    report.push(checks.judge("pressure", pressure_error, measured)?);
    let measured = format!("{speed:.3e} m/s ({:.2e} √(g H))", speed / free_fall);
    report.push(checks.judge("residual_speed", speed / free_fall, measured)?);
    let settled = Settled {
        depth,
        mid_y: row.y,
        row: row.count,
        mid: row.pressure,
        expected: row.weight,
        nominal: rho * g * (depth - row.y),
        speed,
        steps: sim.step_count,
        seconds,
    };
    Ok((sim, settled))
}

/// Item 1: a still column settles to hydrostatic pressure.
pub fn hydrostatic(report: &mut Report) -> Result<()> {
    println!("fluid: hydrostatic tank");
    let (sim, s) = still_column::<2>(report, "hydrostatic-tank")?;
    let pressure = sim.fluid().expect("a fluid case").pressure.clone();
    plot::material_picture(
        &report.dir,
        &sim,
        "hydrostatic.png",
        "Hydrostatic tank after 2 s: pressure",
        &pressure,
        "p (Pa)",
    )?;
    writeln!(
        report.body,
        "## Fluid 1. Hydrostatic tank\n\n`cases/hydrostatic-tank/hydrostatic-tank.toml`: H = {} m of water (Tait, c0 = 10 √(gH), continuity density, \
         free surface), ν = 5e-3 m²/s to damp the start-up waves; {} steps in {:.1} s. Mean pressure of the \
         mid-depth row (y = {:.4} m): {:.2} Pa against the weight of the fluid above it per unit width, {:.2} Pa \
         (ρ0 g (H − y) with the unstrained depth would be {:.2} Pa; the column has compressed by about g H/(2 c0²) = 0.5 %); \
         largest speed {:.2e} m/s.\n\n![hydrostatic](hydrostatic.png)\n",
        s.depth, s.steps, s.seconds, s.mid_y, s.mid, s.expected, s.nominal, s.speed
    )?;
    Ok(())
}

/// Item 1 in 3D: the same column in a box, gravity along −z (issue 21's first check
/// of the 3D fluid paths: walls, pressure, viscosity, gravity).
pub fn hydrostatic_3d(report: &mut Report) -> Result<()> {
    println!("fluid: hydrostatic tank, 3D");
    let (sim, s) = still_column::<3>(report, "hydrostatic-tank-3d")?;
    let (material, walls) = sim.counts();
    writeln!(
        report.body,
        "## Fluid 1, 3D. Hydrostatic tank\n\n`cases/hydrostatic-tank-3d/hydrostatic-tank-3d.toml`: H = {} m of water in a \
         0.1 m x 0.1 m box (Tait, c0 = 10 √(gH), continuity density, free surface, Wendland C2 at h = 1.3 dx), \
         {material} fluid particles and {walls} wall ghosts; {} steps in {:.1} s. Mean pressure of the mid-depth \
         layer ({} particles, z = {:.4} m): {:.2} Pa against the weight of the fluid above it per unit area, {:.2} Pa \
         (ρ0 g (H − z) with the unstrained depth: {:.2} Pa); largest speed {:.2e} m/s.\n",
        s.depth, s.steps, s.seconds, s.row, s.mid_y, s.mid, s.expected, s.nominal, s.speed
    )?;
    Ok(())
}

/// Item 7: the lid-driven cavity at Re = 100 against Ghia, Ghia & Shin (1982).
pub fn lid_cavity(report: &mut Report) -> Result<()> {
    println!("fluid: lid-driven cavity");
    let folder = report.case(lid_cavity::FOLDER);
    let (sim, o) = lid_cavity::run(&folder, &[])?;
    if let Some(why) = &o.stopped {
        anyhow::bail!("lid cavity stopped: {why}");
    }
    let speed: Vec<Real> = sim.particles().velocity.iter().map(|v| v.norm()).collect();
    plot::material_picture(
        &report.dir,
        &sim,
        "lid-cavity.png",
        "Lid-driven cavity, Re = 100, t = 10 L/U: speed",
        &speed,
        "|v| (m/s)",
    )?;
    let profile = |points: &[(Real, Real, Real)], sph: bool| -> Vec<(Real, Real)> {
        points.iter().map(|p| if sph { (p.0, p.2) } else { (p.0, p.1) }).collect()
    };
    plot::line_chart(
        &report.dir.join("lid-cavity-profiles.png"),
        "Lid cavity, Re = 100: centreline velocities",
        "y/L (u) or x/L (v)",
        "u/U on x = L/2, v/U on y = L/2",
        &[
            Series { label: "u, SPH".into(), points: profile(&o.u_vertical, true), dashed: false },
            Series { label: "u, Ghia et al. (1982)".into(), points: profile(&o.u_vertical, false), dashed: true },
            Series { label: "v, SPH".into(), points: profile(&o.v_horizontal, true), dashed: false },
            Series { label: "v, Ghia et al. (1982)".into(), points: profile(&o.v_horizontal, false), dashed: true },
        ],
        false,
        false,
    )?;
    let mut table = "| line | coordinate | Ghia | SPH | difference (U) |\n|---|---|---|---|---|\n".to_string();
    for (line, points) in [("u on x = L/2", &o.u_vertical), ("v on y = L/2", &o.v_horizontal)] {
        for &(s, reference, sph) in points.iter() {
            writeln!(table, "| {line} | {s:.4} | {reference:.5} | {sph:.5} | {:+.4} |", sph - reference)?;
        }
    }
    let checks = folder.checks()?;
    report.push(checks.judge("u_vertical", o.worst_u, format!("largest |Δu| {:.2} % of U", 100.0 * o.worst_u))?);
    report.push(checks.judge("v_horizontal", o.worst_v, format!("largest |Δv| {:.2} % of U", 100.0 * o.worst_v))?);
    report.push(checks.judge(
        "steady",
        o.unsteadiness,
        format!("mean kinetic energy moved {:.2} % from 8.1-9 to 9.1-10 L/U", 100.0 * o.unsteadiness),
    )?);
    let (material, walls) = sim.counts();
    writeln!(
        report.body,
        "## Fluid 7. Lid-driven cavity\n\n`cases/lid-cavity/lid-cavity.toml`: Re = U L/ν = 100, {material} fluid particles and {walls} wall ghosts \
         (Wendland C2, h = 1.3 dx, linear EOS with c0 = 10 U, particle shifting A = 2), run to 10 L/U: {} steps in {:.1} s. \
         Centreline velocities sampled by MLS against Ghia, Ghia & Shin (1982), Tables I and II.\n\n{table}\n\
         ![profiles](lid-cavity-profiles.png)\n![lid cavity](lid-cavity.png)\n",
        o.steps, o.wall_seconds
    )?;
    Ok(())
}

/// Item 4: dam break surge front against Martin & Moyce (1952).
pub fn dam_break(report: &mut Report) -> Result<()> {
    println!("fluid: dam break");
    let folder = report.case(dam_break::FOLDER);
    let mut snapshot = None;
    let (sim, o) = dam_break::run(&folder, &[], |sim, t| {
        if snapshot.is_none() && t >= 2.5 {
            let speed: Vec<Real> = sim.particles().velocity.iter().map(|v| v.norm()).collect();
            plot::material_picture(
                &report.dir,
                sim,
                "dam-break.png",
                &format!("Dam break at T = {t:.2}: speed"),
                &speed,
                "|v| (m/s)",
            )?;
            snapshot = Some(t);
        }
        Ok(())
    })?;
    if let Some((t, why)) = &o.stopped {
        anyhow::bail!("dam break stopped at T = {t:.2}: {why}");
    }
    let rate = sim.scene().material_count as Real * sim.step_count as Real / o.wall_seconds;
    let delayed = beside_delayed(&o.front, &o.reference, GATE_DELAY);
    let mut table = format!(
        "| T | Z experiment | Z SPH at T | difference | Z SPH at T − {GATE_DELAY} | difference |\n|---|---|---|---|---|---|\n"
    );
    for &(t, z, zs) in &delayed {
        let at_t = o.beside.iter().find(|p| p.0 == t).map(|p| p.2);
        let (zt, dt) =
            at_t.map_or(("-".into(), "-".into()), |v| (format!("{v:.3}"), format!("{:+.1} %", 100.0 * (v - z) / z)));
        writeln!(table, "| {t:.3} | {z:.3} | {zt} | {dt} | {zs:.3} | {:+.1} % |", 100.0 * (zs - z) / z)?;
    }
    let delayed_curve: Vec<(Real, Real)> = o.front.iter().map(|&(t, z)| (t + GATE_DELAY, z)).collect();
    plot::line_chart(
        &report.dir.join("dam-break-front.png"),
        "Dam break surge front",
        "T = t √(2g/a)",
        "Z = z/a",
        &[
            Series { label: "SPH".into(), points: o.front.clone(), dashed: false },
            Series {
                label: format!("SPH, clock started ΔT = {GATE_DELAY} later"),
                points: delayed_curve,
                dashed: false,
            },
            Series { label: "Martin & Moyce (1952)".into(), points: o.reference.clone(), dashed: true },
        ],
        false,
        false,
    )?;
    let checks = folder.checks()?;
    let (mean, worst, points) = (o.delayed_mean_deviation, o.delayed_worst_deviation, delayed.len());
    let measured = format!(
        "mean |ΔZ|/Z {:.1} %, worst {:.1} % over {points} points (without the delay: mean {:.1} %, worst {:.1} %)",
        100.0 * mean,
        100.0 * worst,
        100.0 * o.mean_deviation,
        100.0 * o.worst_deviation
    );
    report.push(checks.judge("front", mean, measured)?);
    report.push(checks.judge("front_points", points as Real, format!("{points}"))?);
    report.push(checks.judge("closest_pair", o.closest_pair, format!("{:.3} dx", o.closest_pair))?);
    report.push(checks.judge("wall_crossing", o.wall_penetration, format!("{:.3} dx", o.wall_penetration))?);
    let threads = rayon::current_num_threads();
    writeln!(
        report.body,
        "## Fluid 4. Dam break\n\n`cases/dam-break/dam-break.toml`: column a = {} m by 2a, {} fluid particles (Wendland C2, h = 1.3 dx), Tait γ = 7, \
         continuity density, free-slip walls, water viscosity with particle shifting (A = 2) and renormalised δ-SPH (0.1). {} steps in {:.1} s on {threads} thread(s): {rate:.3e} particle-steps/s. \
         Front position z (farthest particle + dx/2) against the experiment. SPH fronts lead the experiment because the \
         real gate took time to lift: the comparison starts the simulated clock ΔT = {GATE_DELAY} later (fitted once on the a/dx = 100 run \
         of `cargo xtask dambreak`, applied alike at every resolution).\n\n{table}\n![front](dam-break-front.png)\n![dam break](dam-break.png)\n",
        o.width,
        sim.scene().material_count,
        sim.step_count,
        o.wall_seconds
    )?;
    Ok(())
}

/// Item 5: momentum in a periodic box.
pub fn momentum(report: &mut Report) -> Result<()> {
    println!("fluid: momentum conservation");
    let (worst, steps) = momentum_drift::<2>(report, "periodic-shear")?;
    writeln!(
        report.body,
        "## Fluid 5. Momentum\n\n`cases/periodic-shear/periodic-shear.toml`: a band moving through a periodic box, {steps} steps; largest |P(t) − P(0)|/|P(0)| = {worst:.2e}.\n",
    )?;
    Ok(())
}

/// Item 5 in 3D: the same band in a box periodic along all three axes.
pub fn momentum_3d(report: &mut Report) -> Result<()> {
    println!("fluid: momentum conservation, 3D");
    let (worst, steps) = momentum_drift::<3>(report, "periodic-shear-3d")?;
    writeln!(
        report.body,
        "## Fluid 5, 3D. Momentum\n\n`cases/periodic-shear-3d/periodic-shear-3d.toml`: a band moving through a box \
         periodic along x, y and z (1,000 particles, cubic spline at h = 1.3 dx), {steps} steps; largest \
         |P(t) − P(0)|/|P(0)| = {worst:.2e}.\n",
    )?;
    Ok(())
}

/// Runs the periodic box of case folder `name`, sampling the total momentum 100 times,
/// and judges the largest relative drift and the steps run by the folder's checks.
fn momentum_drift<const D: usize>(report: &mut Report, name: &str) -> Result<(Real, u64)> {
    let folder = report.case(name);
    let mut sim = simulation::<D>(&folder.load(&[])?)?;
    let p0 = sim.momentum();
    let mut worst: Real = 0.0;
    run_sampled(&mut sim, 100, |s| {
        let p = s.momentum();
        worst = worst.max((p - p0).norm() / p0.norm());
    })?;
    anyhow::ensure!(sim.status.is_completed(), "{}", sim.status.describe());
    let checks = folder.checks()?;
    report.push(checks.judge("drift", worst, format!("{worst:.2e} over {} steps", sim.step_count))?);
    report.push(checks.judge("steps", sim.step_count as Real, format!("{}", sim.step_count))?);
    Ok((worst, sim.step_count))
}

/// What the closed box's energy bookkeeping measured.
struct Balance {
    /// Largest |E(t) − E(0) − W_walls(t)| / KE(0).
    worst: Real,
    /// Largest |W_walls| / KE(0).
    worst_wall: Real,
    /// KE at the end over KE(0).
    kinetic_left: Real,
    /// Internal energy gained, J (J/m in 2D).
    internal_gained: Real,
    steps: u64,
    seconds: f64,
}

/// Runs the closed box of case folder `name` at time.safety = 0.1, charts its energy
/// into `picture` and judges the balance by the folder's `energy` check.
fn energy_balance<const D: usize>(report: &mut Report, name: &str, picture: &str) -> Result<Balance> {
    // The walls' weights lag one step behind the fluid (fluid module docs), which makes
    // the bookkeeping of their work first order in dt: 15.8 % of KE(0) at the default
    // step, 3.4 % at a quarter of it, 1.3 % at a tenth (measured in 2D). A tenth it is.
    let folder = report.case(name);
    let mut sim = simulation::<D>(&folder.load(&["time.safety=0.1".to_string()])?)?;
    let parts = |s: &Simulation<D>| {
        let wall_work = s.fluid().map_or(0.0, |f| f.wall_work);
        (s.kinetic_energy(), s.potential_energy(), s.elastic_energy(), s.thermal_energy(), wall_work)
    };
    let (k0, v0, e0, u0, _) = parts(&sim);
    let total0 = k0 + v0 + e0 + u0;
    let mut history = Vec::new();
    let (mut worst, mut worst_wall): (Real, Real) = (0.0, 0.0);
    let started = Instant::now();
    run_sampled(&mut sim, 50, |s| {
        let (k, v, e, u, w) = parts(s);
        let change = (k + v + e + u - total0) / k0;
        let balance = change - w / k0;
        worst = worst.max(balance.abs());
        worst_wall = worst_wall.max((w / k0).abs());
        history.push((s.time, k / k0, (u - u0) / k0, change, w / k0));
    })?;
    let seconds = started.elapsed().as_secs_f64();
    anyhow::ensure!(sim.status.is_completed(), "{}", sim.status.describe());
    let (k, _, _, u, _) = parts(&sim);
    let curve = |label: &str, pick: fn(&(Real, Real, Real, Real, Real)) -> Real| Series {
        label: label.into(),
        points: history.iter().map(|h| (h.0, pick(h))).collect(),
        dashed: false,
    };
    plot::line_chart(
        &report.dir.join(picture),
        &format!("Closed box ({D}D): energy / initial kinetic energy"),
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
    let measured = format!(
        "largest |ΔE − W_walls| = {:.2} % of KE(0); wall-pressure work up to {:.0} % of KE(0)",
        100.0 * worst,
        100.0 * worst_wall
    );
    report.push(folder.checks()?.judge("energy", worst, measured)?);
    Ok(Balance { worst, worst_wall, kinetic_left: k / k0, internal_gained: u - u0, steps: sim.step_count, seconds })
}

/// Item 6: total energy of a moving, conducting fluid in a closed adiabatic box.
pub fn energy(report: &mut Report) -> Result<()> {
    println!("fluid: energy with conduction");
    let b = energy_balance::<2>(report, "heated-box", "energy-fluid.png")?;
    writeln!(
        report.body,
        "## Fluid 6. Energy with conduction\n\n`cases/heated-box/heated-box.toml`: a hot band stirring a closed box with adiabatic no-slip walls, gravity \
         and conduction on, viscous heating included. E = kinetic + potential + elastic (Σ m e(ρ)) + internal (Σ m c T). \
         Fixed walls should do no work, but Adami's wall pressure is extrapolated from the fluid rather than derived from an energy, \
         so the walls' pressure forces do net work W_walls on the fluid (here mostly while the unstrained start settles under gravity, \
         up to {:.0} % of the initial kinetic energy), and a change of a ghost's weight (w = ρ_w/ρ0, cases/README.md \"Walls\") \
         changes the fluid's summation density and elastic energy with no force doing work; both are booked in W_walls. Tracked \
         as a term of its own, the balance E(t) − E(0) − W_walls(t) stays within {:.2} % of KE(0) at time.safety = 0.1 (the \
         weights lag a step behind the fluid, which makes their bookkeeping first order in dt: 15.8 % at the default step, \
         3.4 % at a quarter); KE fell to {:.1} % of its start and the internal energy gained {:.3e} J/m.\n\n\
         ![energy](energy-fluid.png)\n",
        100.0 * b.worst_wall,
        100.0 * b.worst,
        100.0 * b.kinetic_left,
        b.internal_gained
    )?;
    Ok(())
}

/// Item 6 in 3D: the same bookkeeping in a closed box, gravity along −z.
pub fn energy_3d(report: &mut Report) -> Result<()> {
    println!("fluid: energy with conduction, 3D");
    let b = energy_balance::<3>(report, "heated-box-3d", "energy-fluid-3d.png")?;
    writeln!(
        report.body,
        "## Fluid 6, 3D. Energy with conduction\n\n`cases/heated-box-3d/heated-box-3d.toml`: a hot slab stirring a closed \
         0.1 m box (12³ particles, cubic spline at h = 1.3 dx), adiabatic no-slip walls, gravity along −z, conduction and \
         viscous heating on; the same terms as in 2D. {} steps in {:.1} s at time.safety = 0.1: the balance \
         E(t) − E(0) − W_walls(t) stays within {:.2} % of KE(0), the walls' pressure work reaches {:.0} % of KE(0); KE fell \
         to {:.1} % of its start and the internal energy gained {:.3e} J.\n\n![energy 3D](energy-fluid-3d.png)\n",
        b.steps,
        b.seconds,
        100.0 * b.worst,
        100.0 * b.worst_wall,
        100.0 * b.kinetic_left,
        b.internal_gained
    )?;
    Ok(())
}

/// Runs `sim` up to time `t` (s).
fn advance<const D: usize>(sim: &mut Simulation<D>, t: Real) -> Result<()> {
    run_to(sim, t)?;
    anyhow::ensure!(sim.status.is_completed(), "{}: {}", sim.scene().name, sim.status.describe());
    Ok(())
}

/// A start-up profile at `time` for the chart: the SPH rows (distance from the wall in
/// m, u / steady peak) and the exact profile `exact(distance)` across `width`, the
/// exact curve labelled on the `first` time only.
fn profile_series(
    first: bool,
    time: Real,
    rows: Vec<(Real, Real)>,
    exact: impl Fn(Real) -> Real,
    width: Real,
) -> [Series; 2] {
    let sph = Series {
        label: format!("SPH t = {time:.3} s"),
        points: rows.into_iter().map(|(y, u)| (y * 1000.0, u)).collect(),
        dashed: false,
    };
    let points = (0..=100).map(|j| j as Real / 100.0 * width).map(|y| (y * 1000.0, exact(y))).collect();
    [sph, Series { label: if first { "exact".into() } else { String::new() }, points, dashed: true }]
}

/// The start-up profiles of [`profile_series`] in one chart, `file` in the report's folder.
fn profile_chart(report: &Report, file: &str, title: &str, series: &[Series]) -> Result<()> {
    plot::line_chart(&report.dir.join(file), title, "y (mm)", "u / steady peak", series, false, false)
}

/// Items 2 and 3: start-up flows between plates against their series solutions.
fn startup_flow(report: &mut Report, name: &str, title: &str) -> Result<()> {
    println!("fluid: {title} start-up flow");
    let folder = report.case(name);
    let case = folder.load(&[])?;
    let mut sim = simulation::<2>(&case)?;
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
        let rows = row_velocity(&sim).into_iter().map(|(y, u)| (y, u / peak)).collect();
        series.extend(profile_series(k == 0, sim.time, rows, |y| exact(y, sim.time) / peak, width));
    }
    let seconds = started.elapsed().as_secs_f64();
    let picture = format!("{}.png", title.to_lowercase());
    profile_chart(report, &picture, &format!("{title} start-up flow"), &series)?;
    let measured = format!("{:.3} % of the steady peak (worst of 5 times)", 100.0 * worst);
    report.push(folder.checks()?.judge("linf", worst, measured)?);
    let (material, walls) = sim.counts();
    writeln!(
        report.body,
        "## Fluid: {title} start-up flow\n\n`cases/{name}/{name}.toml`: plates {width} m apart, ν = {nu:.3e} m²/s, steady peak {peak:.4e} m/s; \
         {material} fluid + {walls} wall particles, {} steps in {seconds:.2} s. Velocity of every particle against the series \
         solution (Morris, Fox & Zhu 1997):\n\n{table}\n![{title}]({picture})\n",
        sim.step_count
    )?;
    Ok(())
}

/// Fluid 2, 3D: start-up flow in a square duct against the rectangular-duct series
/// (issue 21): every particle's velocity at five times, the last one steady.
pub fn duct_3d(report: &mut Report) -> Result<()> {
    println!("fluid: square duct, 3D");
    let folder = report.case("duct-flow-3d");
    let case = folder.load(&[])?;
    let mut sim = simulation::<3>(&case)?;
    let (min, max) = (sim.scene().domain_min, sim.scene().domain_max);
    let (width, height) = (max.y - min.y, max.z - min.z);
    let water = &sim.scene().materials[0];
    let nu = water.viscosity / water.density;
    let force = case.fluid.as_ref().map_or(0.0, |f| f.gravity[0]);
    let exact = |y: Real, z: Real, t: Real| exact::duct_startup(y - min.y, z - min.z, width, height, force, nu, t);
    let peak = exact(min.y + width / 2.0, min.z + height / 2.0, 1e3 * width * width / nu);
    let viscous_time = width * width / nu;
    let end = sim.scene().time.end;
    let started = Instant::now();
    let mut table = String::from("| t (s) | t ν/a² | L∞ error / steady peak |\n|---|---|---|\n");
    let (mut series, mut startup, mut steady) = (Vec::new(), 0.0 as Real, 0.0 as Real);
    // The layer of particles just below the duct's middle, z = (n/2 − ½) dx.
    let dx = sim.scene().spacing;
    let layer_z = min.z + ((height / dx / 2.0).floor() - 0.5) * dx;
    let fractions = [0.0225, 0.045, 0.1125, 0.225, end / viscous_time];
    for (k, fraction) in fractions.into_iter().enumerate() {
        advance(&mut sim, fraction * viscous_time)?;
        let p = sim.particles();
        let error = (0..sim.scene().material_count)
            .map(|i| (p.velocity[i].x - exact(p.position[i].y, p.position[i].z, sim.time)).abs())
            .fold(0.0, Real::max)
            / peak;
        if k + 1 < fractions.len() {
            startup = startup.max(error)
        } else {
            steady = error
        }
        writeln!(table, "| {:.4} | {fraction:.4} | {:.3} % |", sim.time, 100.0 * error)?;
        let mut rows: std::collections::BTreeMap<i64, (Real, Real, usize)> = Default::default();
        for i in (0..sim.scene().material_count).filter(|&i| (p.position[i].z - layer_z).abs() < 0.25 * dx) {
            let row = rows.entry(((p.position[i].y - min.y) / dx).floor() as i64).or_insert((p.position[i].y, 0.0, 0));
            row.1 += p.velocity[i].x;
            row.2 += 1;
        }
        let rows = rows.values().map(|&(y, u, n)| (y - min.y, u / n as Real / peak)).collect();
        series.extend(profile_series(k == 0, sim.time, rows, |y| exact(min.y + y, layer_z, sim.time) / peak, width));
    }
    let seconds = started.elapsed().as_secs_f64();
    profile_chart(report, "duct-3d.png", "Square duct start-up flow (3D), layer below the middle", &series)?;
    let checks = folder.checks()?;
    report.push(checks.judge("steady", steady, format!("{:.3} % of the steady peak", 100.0 * steady))?);
    report.push(checks.judge(
        "startup",
        startup,
        format!("{:.3} % of the steady peak (worst of 4 times)", 100.0 * startup),
    )?);
    let (material, walls) = sim.counts();
    writeln!(
        report.body,
        "## Fluid 2, 3D. Square duct\n\n`cases/duct-flow-3d/duct-flow-3d.toml`: a duct {width} m x {height} m across, periodic \
         along x, driven by F = {force} m/s², ν = {nu:.3e} m²/s, steady centre speed {peak:.4e} m/s (0.0737 F a²/ν); \
         {material} fluid particles and {walls} wall ghosts (cubic spline, h = 1.3 dx), {} steps in {seconds:.2} s. \
         Velocity of every particle against the rectangular-duct series with its start-up transient \
         (White 2006, § 3-3.3; `sph_physics::exact::duct_startup`):\n\n{table}\n![duct](duct-3d.png)\n",
        sim.step_count
    )?;
    Ok(())
}
