//! Pictures of particle fields: the colour map every output shares, and the PNG
//! renderer behind `sph-cli replay` and the reports' field pictures (plotters'
//! bitmap backend with the font shipped in `assets/`, so no system font library is
//! needed).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::read::ParticleFrame;

const FONT: &[u8] = include_bytes!("../../../assets/DejaVuSans.ttf");

/// A drawing failed (plotters' message, with the file where there is one).
#[derive(Debug, thiserror::Error)]
#[error("picture: {0}")]
pub struct PictureError(pub String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PictureError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        PictureError(e.to_string())
    }
}

/// Registers the shipped font as "sans-serif" (once per process is enough; repeats are harmless).
pub fn register_font() -> Result<(), PictureError> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| PictureError("the shipped font assets/DejaVuSans.ttf could not be loaded".into()))
}

/// The finite range of some values (infinite bounds if none is finite).
pub fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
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
) -> Result<(), PictureError> {
    let root = BitMapBackend::new(path, (1000, 640)).into_drawing_area();
    root.fill(&WHITE)?;
    draw_field(&root, title, positions, values, spacing, unit, None)?;
    root.present().map_err(|e| PictureError(format!("writing {}: {e}", path.display())))?;
    Ok(())
}

/// [`field_picture`] onto any drawing area (a panel of a contact sheet), with the
/// colour range fixed by `range` (else the data's own).
pub fn draw_field<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    positions: &[(f64, f64)],
    values: &[f64],
    spacing: f64,
    unit: &str,
    range: Option<(f64, f64)>,
) -> Result<(), PictureError>
where
    DB::ErrorType: 'static,
{
    draw_field_with_arrows(area, title, positions, values, spacing, unit, range, &[], PLANE_XY)
}

/// The axis titles of a field in the x-y plane (a vertical section of a 3D case names
/// its own, such as `["x (m)", "z (m)"]`).
pub const PLANE_XY: [&str; 2] = ["x (m)", "y (m)"];

/// [`draw_field`] with arrows (x, y, dx, dy) in plot units drawn over it (a velocity
/// field), the axes titled `axes` (horizontal, vertical).
#[allow(clippy::too_many_arguments)]
pub fn draw_field_with_arrows<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    positions: &[(f64, f64)],
    values: &[f64],
    spacing: f64,
    unit: &str,
    range: Option<(f64, f64)>,
    arrows: &[(f64, f64, f64, f64)],
    axes: [&str; 2],
) -> Result<(), PictureError>
where
    DB::ErrorType: 'static,
{
    let (x0, mut x1) = bounds(positions.iter().map(|p| p.0));
    let (y0, mut y1) = bounds(positions.iter().map(|p| p.1));
    let font = (area.dim_in_pixel().1 as f64 / 29.0).clamp(10.0, 22.0) as u32;
    // The title across the whole picture, colour bar included, its font shrunk until it
    // fits: centred over the plot alone, a long one ran off both edges.
    let area = area.titled(title, ("sans-serif", title_font(title, area.dim_in_pixel().0, font)))?;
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
    let mut chart = ChartBuilder::on(&plot)
        .margin(8)
        .x_label_area_size(font * 2)
        .y_label_area_size(font * 3)
        .build_cartesian_2d(x0 - half..x1 + half, y0 - half..y1 + half)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(axes[0])
        .y_desc(axes[1])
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
    // The bar spans the plot's height: its margins are the plot's and its axis labels'.
    let mut scale = ChartBuilder::on(&bar)
        .margin_top(8)
        .margin_bottom(font * 2 + 8)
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

/// A title's font size, px: `font`, or smaller where the title would not fit in `width`
/// px (DejaVu Sans averages under half its size a character), at least 8.
fn title_font(title: &str, width: u32, font: u32) -> u32 {
    let fits = (width as f64 - 16.0) / (0.5 * title.chars().count().max(1) as f64);
    (fits.floor() as u32).clamp(8, font.max(8))
}

/// The scalar fields a frame carries, with the label its colour bar shows.
pub const FIELDS: [(&str, &str); 4] =
    [("temperature", "T (°C)"), ("density", "ρ (kg/m^D)"), ("pressure", "p (Pa)"), ("speed", "|v| (m/s)")];

/// How to draw a frame: which field, over which colour range, with or without wall ghosts.
#[derive(Clone, Debug)]
pub struct FrameStyle {
    /// One of [`FIELDS`].
    pub field: String,
    /// Colour range; the drawn particles' own range if `None`.
    pub range: Option<(f64, f64)>,
    /// Draw the wall ghosts too.
    pub walls: bool,
    /// Side of each particle's square, m (the lattice spacing).
    pub spacing: f64,
    pub title: String,
}

/// Draws one frame onto an area: particles as squares coloured by the field, with a
/// colour bar. 3D frames are drawn as seen from +z (larger z on top).
pub fn draw_frame<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    frame: &ParticleFrame,
    style: &FrameStyle,
) -> Result<(), PictureError>
where
    DB::ErrorType: 'static,
{
    let (name, unit) = FIELDS.iter().find(|f| f.0 == style.field).ok_or_else(|| {
        PictureError(format!("unknown field `{}`: one of temperature, density, pressure, speed", style.field))
    })?;
    let values = frame.field(name).expect("FIELDS lists the frame's fields");
    let mut order: Vec<usize> = (0..frame.position.len()).filter(|&i| style.walls || !frame.is_wall(i)).collect();
    order.sort_by(|&a, &b| frame.position[a][2].total_cmp(&frame.position[b][2]));
    let positions: Vec<(f64, f64)> =
        order.iter().map(|&i| (frame.position[i][0] as f64, frame.position[i][1] as f64)).collect();
    let values: Vec<f64> = order.iter().map(|&i| values[i] as f64).collect();
    if positions.is_empty() {
        return Err(PictureError("the frame has no particles to draw".into()));
    }
    draw_field(area, &style.title, &positions, &values, style.spacing, unit, style.range)
}

/// [`draw_frame`] into a PNG file of `size` pixels.
pub fn frame_picture(
    path: &Path,
    frame: &ParticleFrame,
    style: &FrameStyle,
    size: (u32, u32),
) -> Result<(), PictureError> {
    register_font()?;
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE)?;
    draw_frame(&root, frame, style)?;
    root.present().map_err(|e| PictureError(format!("writing {}: {e}", path.display())))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A title as long as a 3D study's shrinks to fit its picture, a short one keeps the
    /// picture's font, and a field with such a title and arrows draws.
    #[test]
    fn long_titles_shrink_to_fit_the_picture() {
        let long = "Ra = 1e6, Boussinesq, renormalised ∇p, 16³, mid-plane y = L/2 (up: z), t = 0.30, not steady";
        let font = title_font(long, 760, 22);
        assert!(font < 22 && 0.5 * font as f64 * long.chars().count() as f64 <= 760.0 - 16.0, "{font}");
        assert_eq!(title_font("Plate at 190 s", 1000, 22), 22);
        register_font().unwrap();
        let path = std::env::temp_dir().join(format!("sph-picture-title-{}.png", std::process::id()));
        let positions: Vec<(f64, f64)> = (0..100).map(|k| ((k % 10) as f64 * 0.1, (k / 10) as f64 * 0.1)).collect();
        let values: Vec<f64> = (0..100).map(|k| k as f64 / 99.0).collect();
        let arrows: Vec<(f64, f64, f64, f64)> = positions.iter().map(|&(x, y)| (x, y, 0.03, 0.05)).collect();
        let root = BitMapBackend::new(&path, (760, 640)).into_drawing_area();
        root.fill(&WHITE).unwrap();
        draw_field_with_arrows(&root, long, &positions, &values, 0.1, "T (°C)", None, &arrows, PLANE_XY).unwrap();
        root.present().unwrap();
        drop(root);
        assert!(std::fs::metadata(&path).unwrap().len() > 1000);
        std::fs::remove_file(&path).unwrap();
    }
}
