//! Probes: the temperature sampled at named points by quadratic moving least squares,
//! beside the scene's exact solution where it has one.

use serde::Serialize;
use sph_core::{Real, Vector};
use sph_neighbours::CellList;
use sph_physics::{exact, interpolate};
use sph_setup::{Reference, Scene};

use crate::Simulation;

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

    /// The exact temperature at a point and the current time, if the scene has one.
    pub fn reference_temperature(&self, point: &Vector<D>) -> Option<Real> {
        reference_temperature(self.scene(), point, self.time)
    }

    /// The probes' current readings.
    pub fn probe_readings(&self) -> Vec<ProbeReading> {
        self.scene()
            .probes
            .iter()
            .map(|probe| {
                let value = self.sample_temperature(&probe.position);
                let reference = self.reference_temperature(&probe.position);
                ProbeReading {
                    name: probe.name.clone(),
                    position: probe.position.iter().copied().collect(),
                    time: self.time,
                    value,
                    reference,
                    error: value.zip(reference).map(|(v, r)| v - r),
                }
            })
            .collect()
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
