//! PNG charts for the verification report (plotters, bitmap backend, with the
//! font shipped in `assets/` so no system font library is needed).

use std::path::Path;

use anyhow::{Context, Result};
use plotters::prelude::*;

use sph_core::Real;
use sph_integrate::Simulation;
use sph_io::picture::bounds;
pub use sph_io::picture::{PLANE_XY, draw_field_with_arrows, field_picture, register_font};

/// Distinct colours for series.
pub fn palette(i: usize) -> RGBColor {
    [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(23, 190, 207),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(0, 0, 0),
        RGBColor(255, 187, 120),
    ][i % 12]
}

/// DIR/FILE: the material particles of `sim` (ghosts left out) coloured by `field`.
pub fn material_picture(
    dir: &Path,
    sim: &Simulation<2>,
    file: &str,
    title: &str,
    field: &[Real],
    unit: &str,
) -> Result<()> {
    let n = sim.scene().material_count;
    let positions: Vec<(Real, Real)> = sim.particles().position[..n].iter().map(|p| (p.x, p.y)).collect();
    Ok(field_picture(&dir.join(file), title, &positions, &field[..n], sim.scene().spacing, unit)?)
}

pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub dashed: bool,
}

/// An axis label to 6 significant digits (enough for a linear axis's close ticks),
/// without the float noise of a log axis's ticks (0.30000000000000004) or a trailing ".0".
fn tidy(v: f64) -> String {
    format!("{v:.5e}").parse::<f64>().map_or_else(|_| v.to_string(), |r| r.to_string())
}

/// Light grid lines per label on a log axis (see [`line_chart_with`]).
const LOG_LIGHT_LINES: usize = 9;

/// A log axis's label: only at 1, 2 and 5 times a power of ten, so that the ticks of a
/// decade's upper end (6000, 7000, 8000, 9000) do not print over each other.
fn log_label(v: f64) -> String {
    // In [1, 10), or just under 10 where log10 rounds a power of ten down (2.9999999999999996).
    let mut mantissa = v / 10f64.powf(v.log10().floor());
    if mantissa > 10.0 * (1.0 - 1e-6) {
        mantissa /= 10.0;
    }
    if [1.0, 2.0, 5.0].into_iter().any(|m| (mantissa - m).abs() < 1e-6 * m) { tidy(v) } else { String::new() }
}

/// A log axis's range: the lower end just below a power of ten, because plotters places a
/// log axis's first tick at the first power of ten above it (0.015 to 0.6 would have no
/// label below 0.1); just below, so that rounding cannot put that power above the end
/// (nor a power's own log10, -2.9999999999999996, drop a decade lower).
fn log_range(low: f64, high: f64) -> (f64, f64) {
    (10f64.powf((low.log10() + 1e-9).floor()) * (1.0 - 1e-9), high)
}

/// How [`line_chart_with`] draws: log scales, where the legend sits, a note beside each
/// point (`notes[series][point]`, such as its resolution; none where empty) and a
/// horizontal reference line (a target, with its legend label).
pub struct ChartLayout<'a> {
    pub log_x: bool,
    pub log_y: bool,
    pub legend: SeriesLabelPosition,
    pub notes: &'a [Vec<String>],
    pub target: Option<(f64, &'a str)>,
}

/// A chart of several series; log scales on request.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log_x: bool,
    log_y: bool,
) -> Result<()> {
    let layout = ChartLayout { log_x, log_y, legend: SeriesLabelPosition::UpperLeft, notes: &[], target: None };
    line_chart_with(path, title, x_label, y_label, series, &layout)
}

/// [`line_chart`] laid out by `layout`.
pub fn line_chart_with(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    layout: &ChartLayout,
) -> Result<()> {
    let (log_x, log_y) = (layout.log_x, layout.log_y);
    let all: Vec<(f64, f64)> = series.iter().flat_map(|s| s.points.iter().copied()).collect();
    let (mut x0, mut x1) = bounds(all.iter().map(|p| p.0));
    let target = layout.target.iter().map(|t| t.0);
    let (mut y0, mut y1) = bounds(all.iter().map(|p| p.1).chain(target));
    if log_x {
        (x0, x1) = log_range(x0 / 1.5, x1 * 1.5);
    } else {
        let pad = 0.05 * (x1 - x0).max(1e-12);
        (x0, x1) = (x0 - pad, x1 + pad);
    }
    if log_y {
        (y0, y1) = log_range(y0 / 2.0, y1 * 2.0);
    } else {
        let pad = 0.08 * (y1 - y0).max(1e-12);
        (y0, y1) = (y0 - pad, y1 + pad);
    }
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    macro_rules! draw {
        ($xr:expr, $yr:expr) => {{
            let mut chart = ChartBuilder::on(&root)
                .caption(title, ("sans-serif", 24))
                .margin(16)
                .x_label_area_size(50)
                .y_label_area_size(80)
                .build_cartesian_2d($xr, $yr)?;
            let x_format = |v: &f64| if log_x { log_label(*v) } else { tidy(*v) };
            let y_format = |v: &f64| if log_y { log_label(*v) } else { tidy(*v) };
            let mut mesh = chart.configure_mesh();
            mesh.x_desc(x_label)
                .y_desc(y_label)
                .x_label_formatter(&x_format)
                .y_label_formatter(&y_format)
                .label_style(("sans-serif", 15));
            // Plotters' log axis asks for up to 10 light lines per label; above 9 it draws
            // a decade's lines on past the next power of ten (a dark band at 0.1 to 0.11).
            if log_x {
                mesh.x_max_light_lines(LOG_LIGHT_LINES);
            }
            if log_y {
                mesh.y_max_light_lines(LOG_LIGHT_LINES);
            }
            mesh.draw()?;
            for (i, s) in series.iter().enumerate() {
                let color = palette(i);
                let style = color.stroke_width(2);
                if s.dashed {
                    chart
                        .draw_series(DashedLineSeries::new(s.points.iter().copied(), 8, 6, style))?
                        .label(s.label.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
                    if !layout.notes.is_empty() {
                        chart.draw_series(s.points.iter().map(|&p| Circle::new(p, 4, color.stroke_width(2))))?;
                    }
                } else {
                    chart
                        .draw_series(LineSeries::new(s.points.iter().copied(), style))?
                        .label(s.label.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
                    chart.draw_series(s.points.iter().map(|&p| Circle::new(p, 4, color.filled())))?;
                }
            }
            if let Some((value, label)) = layout.target {
                let grey = RGBColor(90, 90, 90);
                chart
                    .draw_series(DashedLineSeries::new([(x0, value), (x1, value)], 4, 4, grey.stroke_width(1)))?
                    .label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey));
            }
            for (s, notes) in series.iter().zip(layout.notes) {
                chart.draw_series(
                    s.points
                        .iter()
                        .zip(notes)
                        .map(|(&p, note)| Text::new(note.clone(), p, ("sans-serif", 13).into_font().color(&BLACK))),
                )?;
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 15))
                .position(layout.legend.clone())
                .draw()?;
        }};
    }
    match (log_x, log_y) {
        (true, true) => draw!((x0..x1).log_scale(), (y0..y1).log_scale()),
        (false, false) => draw!(x0..x1, y0..y1),
        (true, false) => draw!((x0..x1).log_scale(), y0..y1),
        (false, true) => draw!(x0..x1, (y0..y1).log_scale()),
    }
    root.present().with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{log_label, log_range, tidy};

    /// Log-axis ticks lose their float noise; close linear ticks keep their digits.
    #[test]
    fn axis_labels_are_tidy() {
        assert_eq!(tidy(0.1 + 0.2), "0.3");
        assert_eq!(tidy(1000.0), "1000");
        assert_eq!(tidy(182.12), "182.12");
        assert_eq!(tidy(1e-4), "0.0001");
    }

    /// A log axis labels 1, 2 and 5 of each decade only, and starts at a power of ten.
    #[test]
    fn log_axes_label_1_2_5() {
        let labels: Vec<String> = [0.02, 0.03, 0.05, 0.1, 6000.0, 7000.0, 1e4].map(log_label).to_vec();
        assert_eq!(labels, ["0.02", "", "0.05", "0.1", "", "", "10000"]);
        // A tick a rounding below a power of ten is that power; 9,900 is no label.
        assert_eq!([1e-3 * (1.0 - 1e-9), 9900.0].map(log_label), ["0.001", ""]);
        for (low, power) in [(0.015, 0.01), (300.0, 100.0), (0.001, 0.001)] {
            let (start, end) = log_range(low, 0.6);
            assert!(start < power && start > power * (1.0 - 1e-8) && end == 0.6, "{low}: {start}");
        }
    }
}
