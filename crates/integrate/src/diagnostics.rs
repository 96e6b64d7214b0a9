//! Scalar diagnostics recorded every output interval (`time.output_interval`):
//! what the Table 1 verdicts, the reports, the steady-state test and the diagnostics
//! stream read.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use sph_core::Real;

use crate::{Limiter, ProbeSample, Simulation};

/// One record of a run's scalar state.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Diagnostics {
    /// s.
    pub time: Real,
    /// The step that led here, s, and what limited it.
    pub dt: Real,
    pub limiter: Limiter,
    /// Σ m c T over material particles, J (2D: J/m).
    pub thermal_energy: Real,
    /// Heat into the material through the walls since t = 0, J (2D: J/m).
    pub wall_heat: Real,
    /// Fluid scenes only (null for conduction): Σ ½ m v², J (2D: J/m).
    pub kinetic_energy: Option<Real>,
    /// Largest particle speed, m/s.
    pub max_speed: Option<Real>,
    /// Smallest and largest (ρ − ρ0)/ρ0 over fluid particles (fractions, not %).
    pub density_deviation_min: Option<Real>,
    pub density_deviation_max: Option<Real>,
    /// Closest pair distance / lattice spacing dx.
    pub min_spacing_ratio: Option<Real>,
    /// How far the deepest particle lies beyond a wall face, in units of dx (0: none).
    pub wall_penetration_ratio: Option<Real>,
    /// Nusselt number of each fixed-temperature face, by face name, heat into the
    /// fluid positive: Nu = Q L / (A κ ΔT) with Q the conduction heat through the face
    /// (W, 2D: W/m), A its area (2D: length), L the domain's extent across it, κ the
    /// initial material's conductivity and ΔT the spread of the fixed wall temperatures.
    pub nusselt: BTreeMap<String, Real>,
    /// Every probe's samples at this record, in the case's order: the probe histories.
    pub probes: Vec<ProbeSample>,
}

impl<const D: usize> Simulation<D> {
    /// The diagnostics of the current state.
    pub fn diagnostics(&self) -> Diagnostics {
        let scene = self.scene();
        let mut record = Diagnostics {
            time: self.time,
            dt: self.last_step.0,
            limiter: self.last_step.1,
            thermal_energy: self.thermal_energy(),
            wall_heat: self.wall_heat,
            kinetic_energy: None,
            max_speed: None,
            density_deviation_min: None,
            density_deviation_max: None,
            min_spacing_ratio: None,
            wall_penetration_ratio: None,
            nusselt: BTreeMap::new(),
            probes: self.probe_samples(),
        };
        let Some(fluid) = self.fluid() else {
            if let Some(st) = self.static_conduction() {
                let rates = st.face_heat_rates(self.particles(), scene.material_count, &scene.walls.heat_face);
                record.nusselt = self.nusselt_numbers(&rates);
            }
            return record;
        };
        let p = self.particles();
        let (mut low, mut high) = (Real::INFINITY, Real::NEG_INFINITY);
        for i in 0..scene.material_count {
            let rho0 = scene.materials[p.material[i] as usize].density;
            let deviation = fluid.density[i] / rho0 - 1.0;
            low = low.min(deviation);
            high = high.max(deviation);
        }
        record.kinetic_energy = Some(self.kinetic_energy());
        record.max_speed = Some(self.max_speed());
        record.density_deviation_min = Some(low);
        record.density_deviation_max = Some(high);
        record.min_spacing_ratio = Some(fluid.nearest.0 / scene.spacing);
        record.wall_penetration_ratio = Some(self.wall_penetration() / scene.spacing);
        record.nusselt = self.nusselt_numbers(&fluid.face_heat_rate);
        record
    }

    /// Nusselt numbers of the fixed-temperature faces from their heat rates (see [`Diagnostics::nusselt`]).
    fn nusselt_numbers(&self, face_heat_rate: &[Real; 6]) -> BTreeMap<String, Real> {
        let scene = self.scene();
        let faces: Vec<(usize, Real)> = (0..2 * D).filter_map(|f| scene.face_temperature[f].map(|t| (f, t))).collect();
        let hottest = faces.iter().map(|f| f.1).fold(Real::NEG_INFINITY, Real::max);
        let coldest = faces.iter().map(|f| f.1).fold(Real::INFINITY, Real::min);
        let spread = hottest - coldest;
        let kappa = scene.materials.first().map_or(0.0, |m| m.thermal_conductivity);
        if !(spread > 0.0 && kappa > 0.0) {
            return BTreeMap::new();
        }
        let extent = |a: usize| scene.domain_max[a] - scene.domain_min[a];
        faces
            .into_iter()
            .map(|(f, _)| {
                let axis = f / 2;
                let area: Real = (0..D).filter(|&a| a != axis).map(extent).product();
                let nu = face_heat_rate[f] * extent(axis) / (area * kappa * spread);
                (sph_setup::FACE_NAMES[f].to_string(), nu)
            })
            .collect()
    }
}
