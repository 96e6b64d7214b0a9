//! Probes: temperature, velocity, pressure and density sampled at named points, or
//! along lines of points, by quadratic moving least squares (exact for quadratic
//! fields), at every diagnostics record (the histories) and at the end beside the
//! scene's exact solution where it has one.
//!
//! Temperature is fitted over every particle within the support, wall ghosts
//! included: their mirrored temperatures carry the wall's condition to the probe.
//! The fluid fields are fitted over the material particles alone: a ghost's velocity
//! and pressure are the wall model's devices, not the flow's, and the quadratic fit
//! is exact near a wall from one side as well.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use sph_core::{Real, Vector};
use sph_neighbours::CellList;
use sph_physics::{exact, interpolate};
use sph_setup::case::ProbeQuantity;
use sph_setup::{Reference, Scene};

use crate::Simulation;

/// One probe's samples at one diagnostics record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProbeSample {
    pub name: String,
    /// By field: `temperature` (°C), `velocity_x`, `velocity_y`, `velocity_z` (m/s),
    /// `pressure` (Pa), `density` (kg/m^D); one value per point of the probe (one for
    /// a point, `samples` for a line, in order from `from` to `to`), null where no
    /// particle is near.
    pub values: BTreeMap<String, Vec<Option<Real>>>,
}

/// The axis names of the velocity components.
const AXES: [&str; 3] = ["x", "y", "z"];

/// A probe's simulated value beside the exact one.
#[derive(Clone, Debug, Serialize)]
pub struct ProbeReading {
    pub name: String,
    /// m.
    pub position: Vec<Real>,
    /// s.
    pub time: Real,
    /// °C; null if no particle is near the point.
    pub value: Option<Real>,
    /// Exact value, °C; null without an exact solution.
    pub reference: Option<Real>,
    /// value − reference, °C.
    pub error: Option<Real>,
}

impl<const D: usize> Simulation<D> {
    /// Temperature at a point by quadratic moving least squares, °C.
    pub fn sample_temperature(&self, point: &Vector<D>) -> Option<Real> {
        let p = self.particles();
        let kernel = self.kernel();
        match self.static_conduction() {
            Some(st) => interpolate::sample(&p.temperature, &st.cells, kernel, point),
            None => {
                let cells = CellList::build_in(&p.position, kernel.support_radius(), self.scene().space);
                interpolate::sample(&p.temperature, &cells, kernel, point)
            }
        }
    }

    /// Every probe's samples of the current state (see [`ProbeSample`]).
    pub fn probe_samples(&self) -> Vec<ProbeSample> {
        let probes = &self.scene().probes;
        if probes.is_empty() {
            return Vec::new();
        }
        let p = self.particles();
        let kernel = self.kernel();
        let space = self.scene().space;
        let wants = |q: ProbeQuantity| probes.iter().any(|probe| probe.quantities.contains(&q));
        // Cell lists built once per record: over every particle for temperature, over
        // the material for the fluid fields.
        let built;
        let all_cells = match self.static_conduction() {
            Some(st) => Some(&st.cells),
            None if wants(ProbeQuantity::Temperature) => {
                built = CellList::build_in(&p.position, kernel.support_radius(), space);
                Some(&built)
            }
            None => None,
        };
        let n = self.scene().material_count;
        let fluid = self.fluid();
        let material_cells = fluid.map(|_| CellList::build_in(&p.position[..n], kernel.support_radius(), space));
        let velocity: Vec<Vec<Real>> = if wants(ProbeQuantity::Velocity) {
            (0..D).map(|a| (0..n).map(|i| p.velocity[i][a]).collect()).collect()
        } else {
            Vec::new()
        };
        probes
            .iter()
            .map(|probe| {
                let mut values = BTreeMap::new();
                let mut put = |name: String, field: &[Real], cells: Option<&CellList<D>>| {
                    let sampled = probe
                        .points
                        .iter()
                        .map(|x| cells.and_then(|c| interpolate::sample(field, c, kernel, x)))
                        .collect();
                    values.insert(name, sampled);
                };
                for q in &probe.quantities {
                    match (q, fluid) {
                        (ProbeQuantity::Temperature, _) => put("temperature".into(), &p.temperature, all_cells),
                        (ProbeQuantity::Velocity, Some(_)) => {
                            for (a, component) in velocity.iter().enumerate() {
                                put(format!("velocity_{}", AXES[a]), component, material_cells.as_ref());
                            }
                        }
                        (ProbeQuantity::Pressure, Some(f)) => {
                            put("pressure".into(), &f.pressure[..n], material_cells.as_ref())
                        }
                        (ProbeQuantity::Density, Some(f)) => {
                            put("density".into(), &f.density[..n], material_cells.as_ref())
                        }
                        // Validation keeps fluid quantities off static scenes.
                        (_, None) => {}
                    }
                }
                ProbeSample { name: probe.name.clone(), values }
            })
            .collect()
    }

    /// The exact temperature at a point and the current time, if the scene has one.
    pub fn reference_temperature(&self, point: &Vector<D>) -> Option<Real> {
        reference_temperature(self.scene(), point, self.time)
    }

    /// The temperature probes' current readings beside the exact solution: one per
    /// point (a line's points named `name[k]`).
    pub fn probe_readings(&self) -> Vec<ProbeReading> {
        let mut readings = Vec::new();
        for probe in self.scene().probes.iter().filter(|p| p.quantities.contains(&ProbeQuantity::Temperature)) {
            for (k, point) in probe.points.iter().enumerate() {
                let value = self.sample_temperature(point);
                let reference = self.reference_temperature(point);
                readings.push(ProbeReading {
                    name: if probe.line { format!("{}[{k}]", probe.name) } else { probe.name.clone() },
                    position: point.iter().copied().collect(),
                    time: self.time,
                    value,
                    reference,
                    error: value.zip(reference).map(|(v, r)| v - r),
                });
            }
        }
        readings
    }

    /// Root-mean-square difference between material-particle temperatures and the
    /// exact field, °C; `None` without an exact solution.
    pub fn rms_error(&self) -> Option<Real> {
        let p = self.particles();
        let n = self.scene().material_count;
        let mut sum = 0.0;
        for i in 0..n {
            let exact = reference_temperature(self.scene(), &p.position[i], self.time)?;
            sum += (p.temperature[i] - exact).powi(2);
        }
        Some((sum / n as Real).sqrt())
    }
}

/// The exact temperature of `scene`'s reference problem at `point` and time `t`.
pub fn reference_temperature<const D: usize>(scene: &Scene<D>, point: &Vector<D>, t: Real) -> Option<Real> {
    match scene.reference {
        Reference::None => None,
        Reference::FixedEdgeBox { initial, wall, diffusivity } => {
            let x: Vec<Real> = (0..D).map(|a| point[a] - scene.domain_min[a]).collect();
            let lengths: Vec<Real> = (0..D).map(|a| scene.domain_max[a] - scene.domain_min[a]).collect();
            Some(exact::fixed_edge_box(&x, &lengths, diffusivity, t, initial, wall))
        }
        Reference::SteadyTwoMaterialBar { x_interface, kappa_left, kappa_right, t_left, t_right } => {
            let bar = exact::TwoMaterialBar {
                x_left: scene.domain_min[0],
                x_interface,
                x_right: scene.domain_max[0],
                kappa_left,
                kappa_right,
                t_left,
                t_right,
            };
            Some(bar.temperature(point[0]))
        }
    }
}
