//! `cargo xtask chart` (also a section of `cargo xtask verify`): speed against accuracy.
//!
//! The plate of paper section 2.1 over spacing × kernel × h/dx × conduction form:
//! probe and RMS errors against the exact series at 190 s, against the wall time of
//! the time loop, on log-log axes, with the Pareto front (no other setting is both
//! faster and more accurate) and the cheapest setting that reaches 0.1 % probe error.
//! The cavity's Nusselt-number chart waits for the cavity issue (de Vahl Davis,
//! issue 5) to land.

use std::fmt::Write as _;
use std::time::Instant;

use anyhow::{Context, Result};
use sph_core::{KernelChoice, Real};
use sph_verification::analysis::statistics;
use sph_verification::{CaseFolder, run_completed, set, simulation};

use crate::plot::{self, Series};
use crate::report::Report;

/// One plate run of the sweep.
#[derive(Clone, Debug)]
pub struct Point {
    pub kernel: KernelChoice,
    pub ratio: Real,
    pub form: &'static str,
    pub spacing_mm: Real,
    pub particles: usize,
    pub steps: u64,
    /// Time loop, s (setup excluded).
    pub seconds: Real,
    /// |T − T_exact| at the probe over T_exact (182.13 °C at 190 s).
    pub probe_error: Real,
    /// RMS error over the plate over the wall-to-initial difference (1000 °C).
    pub rms_error: Real,
}

impl Point {
    fn label(&self) -> String {
        format!("{} h = {} dx, {}, {} mm", self.kernel.name(), self.ratio, self.form, self.spacing_mm)
    }
}

pub const KERNELS: [KernelChoice; 3] =
    [KernelChoice::CubicSpline, KernelChoice::QuinticSpline, KernelChoice::WendlandC2];
pub const RATIOS: [Real; 3] = [1.2, 1.5, 2.0];
pub const FORMS: [&str; 2] = ["nform", "standard"];
pub const SPACINGS_MM: [Real; 4] = [20.0, 10.0, 5.0, 2.5];

/// Runs the whole sweep (72 plate runs, about two minutes on 2 cores).
pub fn sweep(folder: &CaseFolder) -> Result<Vec<Point>> {
    let mut points = Vec::new();
    for kernel in KERNELS {
        for ratio in RATIOS {
            for form in FORMS {
                for spacing_mm in SPACINGS_MM {
                    let case = folder.load(&set(&[
                        ("resolution.spacing", (spacing_mm / 1000.0).to_string()),
                        ("resolution.kernel", kernel.name().into()),
                        ("resolution.smoothing_length_ratio", ratio.to_string()),
                        ("conduction.form", form.into()),
                    ]))?;
                    let mut sim = simulation::<2>(&case)?;
                    let started = Instant::now();
                    run_completed(&mut sim)?;
                    let seconds = started.elapsed().as_secs_f64();
                    let reading = &sim.probe_readings()[0];
                    let (value, exact) = (reading.value.unwrap_or(Real::NAN), reading.reference.unwrap_or(Real::NAN));
                    let point = Point {
                        kernel,
                        ratio,
                        form,
                        spacing_mm,
                        particles: sim.scene().material_count,
                        steps: sim.step_count,
                        seconds,
                        probe_error: (value - exact).abs() / exact,
                        rms_error: sim.rms_error().unwrap_or(Real::NAN) / 1000.0,
                    };
                    println!(
                        "  {}: {:.3} s, probe {:.3e}, RMS {:.3e}",
                        point.label(),
                        point.seconds,
                        point.probe_error,
                        point.rms_error
                    );
                    points.push(point);
                }
            }
        }
    }
    Ok(points)
}

/// Indices of the points no other point beats in both time and `error`, by time
/// ([`statistics::pareto_front`]).
pub fn pareto_front(points: &[Point], error: impl Fn(&Point) -> Real) -> Vec<usize> {
    statistics::pareto_front(&points.iter().map(|p| (p.seconds, error(p))).collect::<Vec<_>>())
}

/// The chart section: sweep, charts, front, cheapest settings; checks that the front
/// is consistent and that the 0.1 % target is reachable.
pub fn section(report: &mut Report) -> Result<()> {
    println!("speed against accuracy: the plate");
    let folder = report.case("plate-conduction");
    let checks = folder.checks()?;
    // The target of the chart is the tolerance of its check.
    let target = checks.spec("chart_target")?.at_most.context("chart_target is an at_most check")?;
    let points = sweep(&folder)?;
    let mut body = String::from(
        "## Speed against accuracy: the plate\n\n`cargo xtask chart`: the plate (section 1) to 190 s over spacing \
         (20, 10, 5, 2.5 mm) × kernel × h/dx (1.2, 1.5, 2.0) × form (NForm eq. 6, standard eq. 7); wall time of the \
         time loop on the rayon pool. Probe error is |T − T_exact| / T_exact at (0.4, 0.3) m (T_exact = 182.13 °C); \
         the L2 error is the RMS error over the plate over the 1000 °C wall-to-initial difference. Lines join the \
         spacings of one setting (NForm; the standard form lies on top of it on this one-material plate, within \
         1e-9 relative); the dashed line is the Pareto front over all 72 runs.\n\n",
    );
    for (name, error, file) in [
        ("probe", (|p: &Point| p.probe_error) as fn(&Point) -> Real, "pareto-plate-probe.png"),
        ("L2", |p: &Point| p.rms_error, "pareto-plate-l2.png"),
    ] {
        let mut series: Vec<Series> = Vec::new();
        for kernel in KERNELS {
            for ratio in RATIOS {
                let mut line: Vec<(Real, Real)> = points
                    .iter()
                    .filter(|p| p.kernel == kernel && p.ratio == ratio && p.form == "nform")
                    .map(|p| (p.seconds, error(p).max(1e-7)))
                    .collect();
                line.sort_by(|a, b| a.0.total_cmp(&b.0));
                series.push(Series { label: format!("{} h = {ratio} dx", kernel.name()), points: line, dashed: false });
            }
        }
        let front = pareto_front(&points, error);
        series.push(Series {
            label: "Pareto front".into(),
            points: front.iter().map(|&i| (points[i].seconds, error(&points[i]).max(1e-7))).collect(),
            dashed: true,
        });
        plot::line_chart(
            &report.dir.join(file),
            &format!("Plate: {name} error against wall time"),
            "wall time of the time loop (s)",
            &format!("{name} error (relative)"),
            &series,
            true,
            true,
        )?;
        writeln!(
            body,
            "### {name} error\n\n![{name}]({file})\n\nPareto front ({name} error):\n\n\
             | setting | particles | steps | wall s | probe error | L2 error |\n|---|---|---|---|---|---|"
        )?;
        for &i in &front {
            let p = &points[i];
            writeln!(
                body,
                "| {} | {} | {} | {:.3} | {:.2e} | {:.2e} |",
                p.label(),
                p.particles,
                p.steps,
                p.seconds,
                p.probe_error,
                p.rms_error
            )?;
        }
        // The cheapest run that reaches the target: the first front point under it.
        let cheapest = front.iter().map(|&i| &points[i]).find(|p| error(p) <= target);
        match cheapest {
            Some(p) => writeln!(
                body,
                "\nCheapest setting with {name} error ≤ {:.1} %: **{}**, {:.3} s ({:.2e}).\n",
                100.0 * target,
                p.label(),
                p.seconds,
                error(p)
            )?,
            None => writeln!(body, "\nNo setting of the sweep reaches {name} error ≤ {:.1} %.\n", 100.0 * target)?,
        }
        let measured =
            cheapest.map_or("none".into(), |p| format!("{} in {:.3} s ({:.2e})", p.label(), p.seconds, error(p)));
        let best = cheapest.map_or(Real::INFINITY, error);
        report.push(checks.judge_in("chart_target", &[("name", name)], best, measured)?);
    }
    // Both forms on the one-material plate agree (the NForm's advantage is at interfaces).
    let largest = points
        .iter()
        .filter(|p| p.form == "nform")
        .filter_map(|a| {
            let b = points.iter().find(|b| {
                b.form == "standard" && b.kernel == a.kernel && b.ratio == a.ratio && b.spacing_mm == a.spacing_mm
            })?;
            Some((a.probe_error - b.probe_error).abs())
        })
        .fold(0.0, Real::max);
    report.push(checks.judge("chart_forms_agree", largest, format!("largest difference {largest:.1e}"))?);
    writeln!(
        body,
        "All runs:\n\n| kernel | h/dx | form | spacing (mm) | particles | steps | wall s | probe error | L2 error |\n|---|---|---|---|---|---|---|---|---|"
    )?;
    for p in &points {
        writeln!(
            body,
            "| {} | {} | {} | {} | {} | {} | {:.3} | {:.2e} | {:.2e} |",
            p.kernel.name(),
            p.ratio,
            p.form,
            p.spacing_mm,
            p.particles,
            p.steps,
            p.seconds,
            p.probe_error,
            p.rms_error
        )?;
    }
    report.body.push_str(&body);
    report.body.push('\n');
    Ok(())
}
