//! `inspect`, `replay` and `export`: reading a run's MCAP file back.

use std::io::Write;
use std::path::Path;

use sph_io::claim::Existing;

use super::{FrameStyle, RunFile, frame_picture};

/// Prints what a run file holds. A damaged file still lists the frames before the
/// damage, and the command exits 0: reporting damage is its job.
pub fn inspect(path: &Path, out: &mut dyn Write) -> anyhow::Result<i32> {
    let file = RunFile::open(path)?;
    let m = &file.metadata;
    let get = |k: &str| m.get(k).map_or("unknown", String::as_str);
    writeln!(out, "{}: {} bytes", path.display(), file.size)?;
    match &file.damage {
        None => writeln!(out, "  closed cleanly (summary section and footer present)")?,
        Some(d) => writeln!(out, "  DAMAGED: {d}; what comes before it is listed below")?,
    }
    writeln!(
        out,
        "  run: case `{}` ({}D) from {}, {} {} (git {}), {}{} thread(s){}",
        get("case_name"),
        get("dimension"),
        get("case_file"),
        get("program"),
        get("version"),
        get("git_revision"),
        m.get("ranks").filter(|r| *r != "1").map(|r| format!("{r} ranks x ")).unwrap_or_default(),
        get("threads"),
        m.get("resumed_from").map(|r| format!(", resumed from {r}")).unwrap_or_default()
    )?;
    let frames = file.frame_times();
    match file.time_range() {
        Some((a, b)) => {
            writeln!(out, "  time range: {} s to {} s (simulated), {} frames", seconds(a), seconds(b), frames.len())?
        }
        None => writeln!(out, "  no messages, 0 frames")?,
    }
    let complete = file.last_complete_state().ok();
    match &complete {
        Some(c) => writeln!(out, "  last complete frame (resumable): t = {} s, step {}", c.time, c.step_count)?,
        None => writeln!(out, "  no complete frame to resume from")?,
    }
    writeln!(out, "  channels:")?;
    writeln!(
        out,
        "    {:<14} {:<24} {:<16} {:<26} {:>8}",
        "topic", "schema", "schema encoding", "message encoding", "messages"
    )?;
    for c in &file.channels {
        let or_none = |s: &str| if s.is_empty() { "(none)".to_string() } else { s.to_string() };
        writeln!(
            out,
            "    {:<14} {:<24} {:<16} {:<26} {:>8}",
            c.topic,
            or_none(&c.schema_name),
            or_none(&c.schema_encoding),
            c.message_encoding,
            c.messages
        )?;
    }
    if let Some(toml) = m.get("case_toml") {
        writeln!(out, "  stored case (resolved, TOML):")?;
        for line in toml.lines() {
            writeln!(out, "    {line}")?;
        }
    }
    Ok(0)
}

/// The picture `replay` draws.
pub struct Picture<'a> {
    pub path: &'a Path,
    pub field: &'a str,
    pub range: Option<(f64, f64)>,
    pub walls: bool,
    pub size: (u32, u32),
    pub overwrite: bool,
}

pub fn replay(
    path: &Path,
    frame: Option<usize>,
    time: Option<f64>,
    picture: &Picture,
    out: &mut dyn Write,
) -> anyhow::Result<i32> {
    let Picture { path: png, field, range, walls, size, overwrite } = *picture;
    anyhow::ensure!(
        !crate::outputs::same_file(png, path),
        "--png {} is the run file being replayed: an input is never an output",
        png.display()
    );
    anyhow::ensure!(
        overwrite || !png.exists(),
        "{} already exists, and an output is never written over an existing file: pass --overwrite to replace it",
        png.display()
    );
    let file = RunFile::open(path)?;
    let count = file.frame_times().len();
    anyhow::ensure!(
        count > 0,
        "{}: no frames to replay{}",
        path.display(),
        file.damage.as_ref().map(|d| format!(" ({d})")).unwrap_or_default()
    );
    let k = match (frame, time) {
        (Some(k), _) => k,
        (None, Some(t)) => file.frame_at_time(t).unwrap_or(count - 1),
        (None, None) => count - 1,
    };
    let mut particles = file.particle_frame(k)?;
    if walls {
        particles.extend(file.wall_ghost_frame(k)?);
    }
    let range = range.or_else(|| (field == "temperature").then(|| file.temperature_range()).flatten());
    let spacing = file.metadata_number("spacing").unwrap_or(0.01);
    let style = FrameStyle {
        field: field.to_string(),
        range,
        walls,
        spacing,
        title: format!(
            "{}: {field}, t = {:.6} s (frame {k})",
            file.metadata.get("case_name").map_or("run", String::as_str),
            particles.time
        ),
    };
    frame_picture(png, &particles, &style, size)?;
    writeln!(out, "frame {k} of {count} (t = {} s) written to {}", seconds(particles.time), png.display())?;
    if let Some(d) = &file.damage {
        writeln!(out, "note: {} is damaged: {d}", path.display())?;
    }
    Ok(0)
}

/// Seconds to at most nanosecond precision (the files' time resolution), without trailing zeros.
fn seconds(s: f64) -> String {
    let text = format!("{s:.9}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

pub fn export(path: &Path, dir: &Path, overwrite: bool, out: &mut dyn Write) -> anyhow::Result<i32> {
    let file = RunFile::open(path)?;
    let existing = if overwrite { Existing::Replace } else { Existing::Refuse };
    let (index, frames) = sph_io::vtk::export_vtk(&file, dir, existing).map_err(|e| match e {
        sph_io::vtk::ExportError::Write(sph_io::OutputError::Exists { .. }) => {
            anyhow::anyhow!("{e}: pass --overwrite to replace an earlier export")
        }
        other => other.into(),
    })?;
    writeln!(out, "{frames} frames written to {} (open {} in ParaView)", dir.display(), index.display())?;
    if let Some(d) = &file.damage {
        writeln!(out, "note: {} is damaged: {d}; the frames before the damage were exported", path.display())?;
    }
    Ok(0)
}
