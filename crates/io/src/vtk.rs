//! VTK export for ParaView: one PolyData file (`.vtp`) per frame plus a `.pvd` time
//! index (`sph-cli export FILE --vtk DIR`).
//!
//! Points and velocities are float64: from the frame's full state for a moving scene,
//! and for a static one (whose state leaves out the positions that never change)
//! the positions rebuilt from the stored case and zero velocities; the scalar fields
//! come from the particle cloud (float32, as written). The material particles only,
//! as on `/particles`. ASCII
//! XML: larger than binary, but readable by any VTK version and by eye, and the
//! shortest round-trip decimal form reads back to the same bits.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::OutputError;
use crate::claim::Existing;
use crate::read::{ParticleFrame, ReadError, RunFile};

#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error(transparent)]
    Write(#[from] OutputError),
}

fn array<T: std::fmt::Display>(out: &mut String, kind: &str, name: &str, components: usize, values: &[T]) {
    let _ = write!(
        out,
        "        <DataArray type=\"{kind}\" Name=\"{name}\" NumberOfComponents=\"{components}\" format=\"ascii\">"
    );
    for (k, v) in values.iter().enumerate() {
        out.push(if k % (3 * components.max(1)) == 0 { '\n' } else { ' ' });
        let _ = write!(out, "{v}");
    }
    out.push_str("\n        </DataArray>\n");
}

/// The `.vtp` text of one frame; `state` gives float64 positions and velocities (flattened, `dimension` a particle).
pub fn polydata(frame: &ParticleFrame, state: Option<(&[f64], &[f64], usize)>) -> String {
    let n = frame.position.len();
    let mut out = String::with_capacity(n * 120);
    out.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PolyData>\n");
    let _ = writeln!(
        out,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    out.push_str("      <PointData Scalars=\"temperature\">\n");
    array(&mut out, "Float32", "temperature", 1, &frame.temperature);
    array(&mut out, "Float32", "density", 1, &frame.density);
    array(&mut out, "Float32", "pressure", 1, &frame.pressure);
    array(&mut out, "Float32", "speed", 1, &frame.speed);
    array(&mut out, "UInt8", "kind", 1, &frame.kind);
    let padded = |flat: &[f64], d: usize| -> Vec<f64> {
        flat.chunks_exact(d.max(1)).flat_map(|c| (0..3).map(move |a| c.get(a).copied().unwrap_or(0.0))).collect()
    };
    let state = state.filter(|(x, v, d)| x.len() == n * d && v.len() == n * d);
    if let Some((_, velocity, d)) = state {
        array(&mut out, "Float64", "velocity", 3, &padded(velocity, d));
    }
    out.push_str("      </PointData>\n      <Points>\n");
    match state {
        Some((position, _, d)) => array(&mut out, "Float64", "position", 3, &padded(position, d)),
        None => {
            let flat: Vec<f32> = frame.position.iter().flatten().copied().collect();
            array(&mut out, "Float32", "position", 3, &flat);
        }
    }
    out.push_str("      </Points>\n      <Verts>\n");
    let connectivity: Vec<usize> = (0..n).collect();
    let offsets: Vec<usize> = (1..=n).collect();
    array(&mut out, "Int64", "connectivity", 1, &connectivity);
    array(&mut out, "Int64", "offsets", 1, &offsets);
    out.push_str("      </Verts>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
    out
}

/// Writes every frame of `file` into `dir` as `frame_NNNNN.vtp` and the index
/// `<stem>.pvd`; returns the index's path and the frame count. With
/// [`Existing::Refuse`], nothing is written if any of those files exists already.
pub fn export_vtk(file: &RunFile, dir: &Path, existing: Existing) -> Result<(PathBuf, usize), ExportError> {
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |cause| OutputError::Write { path, cause }
    };
    let stem = file.path.file_stem().map_or("run".into(), |s| s.to_string_lossy().to_string());
    let frame_name = |k: usize| format!("frame_{k:05}.vtp");
    if existing == Existing::Refuse {
        let names = std::iter::once(format!("{stem}.pvd")).chain((0..file.frame_times().len()).map(frame_name));
        if let Some(name) = names.map(|n| dir.join(n)).find(|p| p.exists()) {
            return Err(OutputError::Exists { path: name.display().to_string() }.into());
        }
    }
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let mut index = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    let times = file.frame_times();
    let mut layout = None; // a static scene's positions, rebuilt once
    for (k, &nanos) in times.iter().enumerate() {
        let frame = file.particle_frame(k)?;
        let n = frame.position.len();
        let saved = file.checkpoint_at(nanos).ok();
        if saved.as_ref().is_some_and(|c| c.position.is_empty()) && layout.is_none() {
            layout = Some(file.static_layout()?);
        }
        let zeros: Vec<f64>;
        let state = match (&saved, &layout) {
            (Some(c), _) if !c.position.is_empty() => Some((c.position.as_slice(), c.velocity.as_slice(), c.dimension)),
            (Some(c), Some(l)) => {
                zeros = vec![0.0; n * c.dimension];
                Some((l.position.as_slice(), zeros.as_slice(), c.dimension))
            }
            _ => None,
        };
        // The material particles come first in every array.
        let state = state
            .filter(|(x, v, d)| x.len() >= n * d && v.len() >= n * d)
            .map(|(x, v, d)| (&x[..n * d], &v[..n * d], d));
        let name = frame_name(k);
        let path = dir.join(&name);
        std::fs::write(&path, polydata(&frame, state)).map_err(io(&path))?;
        let _ = writeln!(index, "    <DataSet timestep=\"{}\" part=\"0\" file=\"{name}\"/>", frame.time);
    }
    index.push_str("  </Collection>\n</VTKFile>\n");
    let path = dir.join(format!("{stem}.pvd"));
    std::fs::write(&path, index).map_err(io(&path))?;
    Ok((path, times.len()))
}
