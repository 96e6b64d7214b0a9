//! PNG charts for the verification report (plotters, bitmap backend, with the
//! font shipped in `assets/` so no system font library is needed).

use std::path::Path;

use anyhow::{Context, Result, anyhow};
use plotters::prelude::*;

const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

pub fn register_font() -> Result<()> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| anyhow!("the shipped font assets/DejaVuSans.ttf could not be loaded"))
}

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

pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub dashed: bool,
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
    let all: Vec<(f64, f64)> = series.iter().flat_map(|s| s.points.iter().copied()).collect();
    let (mut x0, mut x1) = bounds(all.iter().map(|p| p.0));
    let (mut y0, mut y1) = bounds(all.iter().map(|p| p.1));
    if log_x {
        (x0, x1) = (x0 / 1.5, x1 * 1.5);
    } else {
        let pad = 0.05 * (x1 - x0).max(1e-12);
        (x0, x1) = (x0 - pad, x1 + pad);
    }
    if log_y {
        (y0, y1) = (y0 / 2.0, y1 * 2.0);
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
            chart.configure_mesh().x_desc(x_label).y_desc(y_label).label_style(("sans-serif", 15)).draw()?;
            for (i, s) in series.iter().enumerate() {
                let color = palette(i);
                let style = color.stroke_width(2);
                if s.dashed {
                    chart
                        .draw_series(DashedLineSeries::new(s.points.iter().copied(), 8, 6, style))?
                        .label(s.label.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
                } else {
                    chart
                        .draw_series(LineSeries::new(s.points.iter().copied(), style))?
                        .label(s.label.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
                    chart.draw_series(s.points.iter().map(|&p| Circle::new(p, 4, color.filled())))?;
                }
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 15))
                .position(SeriesLabelPosition::UpperLeft)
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

fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)))
}

/// A perceptually ordered colour map (anchors of matplotlib's "inferno").
pub fn colour_map(t: f64) -> RGBColor {
    const ANCHORS: [(u8, u8, u8); 6] =
        [(0, 0, 4), (66, 10, 104), (147, 38, 103), (221, 81, 58), (252, 165, 10), (252, 255, 164)];
    let t = t.clamp(0.0, 1.0) * (ANCHORS.len() - 1) as f64;
    let i = (t.floor() as usize).min(ANCHORS.len() - 2);
    let f = t - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
    let (a, b) = (ANCHORS[i], ANCHORS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Particles of a 2D field drawn as squares of side `spacing`, coloured by value, with a colour bar.
pub fn field_picture(
    path: &Path,
    title: &str,
    positions: &[(f64, f64)],
    values: &[f64],
    spacing: f64,
    unit: &str,
) -> Result<()> {
    let root = BitMapBackend::new(path, (1000, 640)).into_drawing_area();
    root.fill(&WHITE)?;
    draw_field(&root, title, positions, values, spacing, unit, None)?;
    root.present().with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// [`field_picture`] onto any drawing area (a panel of a contact sheet), with the
/// colour range fixed by `range` (else the data's own).
pub fn draw_field<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    positions: &[(f64, f64)],
    values: &[f64],
    spacing: f64,
    unit: &str,
    range: Option<(f64, f64)>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    draw_field_with_arrows(area, title, positions, values, spacing, unit, range, &[])
}

/// [`draw_field`] with arrows (x, y, dx, dy) in plot units drawn over it (a velocity field).
#[allow(clippy::too_many_arguments)]
pub fn draw_field_with_arrows<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    positions: &[(f64, f64)],
    values: &[f64],
    spacing: f64,
    unit: &str,
    range: Option<(f64, f64)>,
    arrows: &[(f64, f64, f64, f64)],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (x0, mut x1) = bounds(positions.iter().map(|p| p.0));
    let (y0, mut y1) = bounds(positions.iter().map(|p| p.1));
    let (width, height) = area.dim_in_pixel();
    let bar_width = (width as f64 * 0.16) as u32;
    // Equal scales on both axes: widen the shorter range to the plot's aspect ratio.
    let aspect = (width - bar_width) as f64 / height as f64 * 0.93;
    if (x1 - x0) > aspect * (y1 - y0) {
        y1 = y0 + (x1 - x0) / aspect;
    } else {
        x1 = x0 + (y1 - y0) * aspect;
    }
    let (v0, v1) = range.unwrap_or_else(|| bounds(values.iter().copied()));
    let span = (v1 - v0).max(1e-300);
    let (plot, bar) = area.split_horizontally(width - bar_width);
    let half = spacing / 2.0;
    let font = (height as f64 / 29.0).clamp(10.0, 22.0) as u32;
    let mut chart = ChartBuilder::on(&plot)
        .caption(title, ("sans-serif", font))
        .margin(8)
        .x_label_area_size(font * 2)
        .y_label_area_size(font * 3)
        .build_cartesian_2d(x0 - half..x1 + half, y0 - half..y1 + half)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", font * 2 / 3))
        .draw()?;
    chart.draw_series(positions.iter().zip(values).map(|(&(x, y), &v)| {
        Rectangle::new([(x - half, y - half), (x + half, y + half)], colour_map((v - v0) / span).filled())
    }))?;
    // Arrows: a shaft and a two-stroke head at a quarter of its length.
    let style = ShapeStyle::from(&RGBColor(40, 200, 255)).stroke_width(2);
    for &(x, y, dx, dy) in arrows.iter().filter(|a| a.2.is_finite() && a.3.is_finite()) {
        let tip = (x + dx, y + dy);
        chart.draw_series(std::iter::once(PathElement::new(vec![(x, y), tip], style)))?;
        let (hx, hy) = (-0.25 * dx, -0.25 * dy);
        for (c, s) in [(0.866, 0.5), (0.866, -0.5)] {
            let head = (tip.0 + c * hx - s * hy, tip.1 + s * hx + c * hy);
            chart.draw_series(std::iter::once(PathElement::new(vec![tip, head], style)))?;
        }
    }
    let mut scale = ChartBuilder::on(&bar)
        .margin_top(font * 2)
        .margin_bottom(font * 3)
        .margin_right(6)
        .y_label_area_size(bar_width * 3 / 5)
        .build_cartesian_2d(0.0..1.0, v0..v1.max(v0 + 1e-300))?;
    scale
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(unit)
        .label_style(("sans-serif", font * 2 / 3))
        .draw()?;
    let steps = 200;
    scale.draw_series((0..steps).map(|k| {
        let a = v0 + span * k as f64 / steps as f64;
        let b = v0 + span * (k + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], colour_map((k as f64 + 0.5) / steps as f64).filled())
    }))?;
    Ok(())
}
