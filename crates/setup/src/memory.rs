//! The peak memory of a run, estimated from its case alone, before anything is
//! allocated: `sph-cli check` prints it, and `run` and `check` refuse a case whose
//! estimate exceeds the memory available.
//!
//! Memory grows with the particles (their fields, the ghosts, the output buffers) and
//! with the neighbour pairs (the lists, and for a static scene the conduction
//! operator's weights). The pairs are counted on the lattice: every material
//! particle has the lattice points within the kernel support (widened by the Verlet
//! skin for a moving scene) as neighbours, which overcounts only near free surfaces
//! and at walls. The bytes per particle and per pair were fitted to the peak
//! resident memory of whole runs of this code (`/usr/bin/time`, release build, 2
//! threads), and a margin added. Static: refitted when the conduction operator came to
//! be assembled in place (16 bytes a pair at the peak: the 12-byte operator and the
//! 4-byte lists it is built from); the estimate lies 0-18 % above the peak of `check`
//! or a run of the plate (10k, 40k, 160k particles) and the cube (20³, 40³, 50³; 60 MB
//! to 800 MB). Moving: refitted (issue 18) by weighted least squares to the peak of
//! whole `sph-cli run` calls with output, 2 threads, of eleven scenes from 8k to 190k
//! particles: the Peacock cavity (40k, 160k) and the de Vahl Davis cavity (80², 160²)
//! with summation density, the bench's dam break (40k, 160k), the shipped dam break
//! with shifting and δ-SPH (5k, 80k) and the 3D hydrostatic tank (30³) with
//! continuity density, and the 3D cube (20³, 30³). A pair costs its list entry and,
//! with continuity density, its stored gradient (8 bytes, `sph_physics::geometry`);
//! a particle costs more in 3D (its vectors). With the margin the estimate lies 1-21 %
//! above every measured peak (it had lain 1.5-2.1 times above the summation-density
//! runs and 7 % below the shipped dam break).

use sph_core::{OperatorStorage, Real};

use crate::case::{Case, DensityModel};

/// The process's own memory before a scene: code, thread stacks, allocator, bytes.
const BASE_BYTES: Real = 8e6;
/// A static (conduction-only) scene: per particle, per neighbour pair, bytes; its
/// operator stored, and computed at every step (`conduction.operator`: no pairs; the
/// particles' fields, the cell list, and each step's rates in the cell list's order,
/// fitted to the plate at 160k and the cube at 125k and 1M, `cargo xtask bench check`:
/// 143-205 bytes a particle beyond the base, before the margin).
const STATIC_BYTES: (Real, Real) = (125.0, 16.0);
const COMPUTED_STATIC_BYTES: (Real, Real) = (215.0, 0.0);
/// A moving (fluid) scene, bytes: per particle in 2D and in 3D, per Verlet-list pair,
/// and per pair again where continuity density stores the pair's kernel gradient.
const FLUID_PARTICLE_BYTES: [Real; 2] = [650.0, 866.0];
const FLUID_PAIR_BYTES: Real = 6.1;
const STORED_GRADIENT_BYTES: Real = 8.0;
/// What the fit may miss (other kernels, thread counts, the output queue).
const MARGIN: Real = 1.15;

/// What a case will hold at its peak.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MemoryEstimate {
    /// Material particles and wall ghosts.
    pub material: Real,
    pub ghosts: Real,
    /// Neighbour pairs held in the lists (ordered, self pairs excluded).
    pub pairs: Real,
    /// Peak resident memory, bytes.
    pub bytes: Real,
}

/// The estimate for a validated case; in f64 throughout, so a case of 1e15
/// particles is an estimate too, not an overflow.
pub fn estimate(case: &Case) -> MemoryEstimate {
    let cells = case.cells_per_axis();
    let periodic = case.periodic_axes();
    let layers = case.wall_layers() as Real;
    let (fill_min, fill_max) = case.fill_box();
    let dx = case.resolution.spacing;
    let material: Real = (0..cells.len()).map(|a| ((fill_max[a] - fill_min[a]) / dx).round().max(1.0)).product();
    let boxed: Real =
        cells.iter().enumerate().map(|(a, &n)| n as Real + if periodic[a] { 0.0 } else { 2.0 * layers }).product();
    let all_cells: Real = cells.iter().map(|&n| n as Real).product();
    let ghosts = boxed - all_cells;
    let moving = case.fluid.is_some();
    let skin = if moving { 1.0 + case.resolution.neighbour_skin } else { 1.0 };
    let neighbours = lattice_neighbours(case.support_radius() * skin / dx, cells.len());
    let pairs = material * neighbours;
    let (per_particle, per_pair) = match &case.fluid {
        None if case.conduction.operator == Some(OperatorStorage::Computed) => COMPUTED_STATIC_BYTES,
        None => STATIC_BYTES,
        Some(fluid) => {
            let gradients = if fluid.density == DensityModel::Continuity { STORED_GRADIENT_BYTES } else { 0.0 };
            (FLUID_PARTICLE_BYTES[usize::from(cells.len() == 3)], FLUID_PAIR_BYTES + gradients)
        }
    };
    let bytes = BASE_BYTES + MARGIN * (per_particle * (material + ghosts) + per_pair * pairs);
    MemoryEstimate { material, ghosts, pairs, bytes }
}

/// Lattice points strictly within `radius` spacings of a lattice point, itself excluded.
fn lattice_neighbours(radius: Real, dimension: usize) -> Real {
    let reach = radius.floor() as i64;
    let squared = radius * radius;
    let mut count = 0u64;
    let span = -reach..=reach;
    let third = if dimension == 3 { span.clone() } else { 0..=0 };
    for i in span.clone() {
        for j in span.clone() {
            for k in third.clone() {
                let r2 = (i * i + j * j + k * k) as Real;
                if r2 > 0.0 && r2 < squared {
                    count += 1;
                }
            }
        }
    }
    count as Real
}

/// A byte count for people: `1.23 GB`.
pub fn human_bytes(bytes: Real) -> String {
    let units = [("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)];
    match units.iter().find(|u| bytes >= u.1) {
        Some((name, size)) => format!("{:.3} {name}", bytes / size),
        None => format!("{bytes:.0} B"),
    }
}

/// Reads a byte count with its unit: `8GB`, `500 MB`, `24GiB`, `1e9` (bytes).
pub fn parse_bytes(text: &str) -> Result<Real, String> {
    let text = text.trim();
    let split = text.find(|c: char| c.is_ascii_alphabetic() && c != 'e' && c != 'E').unwrap_or(text.len());
    let (number, unit) = text.split_at(split);
    let value: Real = number.trim().parse().map_err(|_| format!("`{text}` is not a byte count like 8GB or 512MiB"))?;
    let scale = match unit.trim() {
        "" | "B" => 1.0,
        "kB" | "KB" => 1e3,
        "MB" => 1e6,
        "GB" => 1e9,
        "TB" => 1e12,
        "KiB" => 1024.0,
        "MiB" => 1024.0 * 1024.0,
        "GiB" => 1024.0 * 1024.0 * 1024.0,
        "TiB" => 1024.0_f64.powi(4),
        other => return Err(format!("unknown unit `{other}`: use B, kB, MB, GB, TB, KiB, MiB, GiB or TiB")),
    };
    let bytes = value * scale;
    if !(bytes.is_finite() && bytes > 0.0) {
        return Err(format!("`{text}` must be a positive, finite byte count"));
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_neighbours_count_the_points_inside_the_support() {
        // Radius 2 in 2D: the 8 points of the 3 x 3 block, and (±1, ±1) within √2 < 2,
        // plus (0, ±2) and (±2, 0) at exactly 2, outside: 8.
        assert_eq!(lattice_neighbours(2.0, 2), 8.0);
        // Gauss's circle and sphere counts (OEIS A000328: 317 points with |k| ≤ 10 in
        // 2D, 12 of them on the circle; A000605: 925 with |k| ≤ 6 in 3D, 30 on the
        // sphere), less the centre.
        assert_eq!(lattice_neighbours(10.0, 2), 317.0 - 12.0 - 1.0);
        assert_eq!(lattice_neighbours(6.0, 3), 925.0 - 30.0 - 1.0);
    }

    #[test]
    fn byte_counts_read_with_their_units() {
        assert_eq!(parse_bytes("8GB").unwrap(), 8e9);
        assert_eq!(parse_bytes("512 MiB").unwrap(), 512.0 * 1024.0 * 1024.0);
        assert_eq!(parse_bytes("1e9").unwrap(), 1e9);
        assert!(parse_bytes("8 parsecs").unwrap_err().contains("unknown unit"));
        assert!(parse_bytes("-1GB").is_err() && parse_bytes("nanGB").is_err());
        assert_eq!(human_bytes(1.5e9), "1.500 GB");
    }
}
