//! What a natural-convection run did: the time-averaged flow over spatial bins, whether
//! it turns the way the walls drive it, and the extremes of density and wall contact
//! over the run. Both are observers of the run loop.

use sph_core::Real;
use sph_integrate::{Control, Diagnostics, Observer, ObserverError, Simulation};

/// The velocity of each of `bins` × `bins` spatial bins of the domain, averaged over
/// time from `from` s on (2D).
pub struct MeanFlow {
    bins: usize,
    from: Real,
    last_time: Real,
    /// Per bin: Σ u dt, Σ v dt, Σ dt.
    sums: Vec<(Real, Real, Real)>,
}

/// The mean flow's measures.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MeanFlowMeasures {
    /// Largest and RMS bin speed, m/s.
    pub max: Real,
    pub rms: Real,
    /// Mean tangential speed about the box centre, positive in the sense a hot x_min
    /// wall drives (up the hot wall, down the cold one), m/s.
    pub circulation: Real,
}

impl MeanFlowMeasures {
    /// Circulation / RMS mean-flow speed: near 1 for one coherent cell, near 0 for
    /// noise, whose bins point every way.
    pub fn coherence(&self) -> Real {
        if self.rms > 0.0 { self.circulation / self.rms } else { 0.0 }
    }
}

impl MeanFlow {
    pub fn new(bins: usize, from: Real) -> Self {
        MeanFlow { bins, from, last_time: 0.0, sums: vec![(0.0, 0.0, 0.0); bins * bins] }
    }

    /// The measures of the flow averaged so far over the domain of `sim`.
    pub fn measures(&self, sim: &Simulation<2>) -> MeanFlowMeasures {
        let (min, max) = (sim.scene().domain_min, sim.scene().domain_max);
        let n = self.bins;
        let centre = (min + max) * 0.5;
        let (mut speed2, mut speed_max, mut moment, mut arm, mut bins) = (0.0, 0.0 as Real, 0.0, 0.0, 0);
        for (b, &(u, v, weight)) in self.sums.iter().enumerate() {
            if weight <= 0.0 {
                continue;
            }
            let (u, v) = (u / weight, v / weight);
            let x = min.x + (b % n) as Real * (max.x - min.x) / n as Real + 0.5 * (max.x - min.x) / n as Real;
            let y = min.y + (b / n) as Real * (max.y - min.y) / n as Real + 0.5 * (max.y - min.y) / n as Real;
            let (rx, ry) = (x - centre.x, y - centre.y);
            // Hot wall at x_min: up the hot wall, down the cold one is clockwise, (r × u)_z < 0.
            moment -= rx * v - ry * u;
            arm += (rx * rx + ry * ry).sqrt();
            speed2 += u * u + v * v;
            speed_max = speed_max.max((u * u + v * v).sqrt());
            bins += 1;
        }
        MeanFlowMeasures {
            max: speed_max,
            rms: if bins > 0 { (speed2 / bins as Real).sqrt() } else { 0.0 },
            circulation: if arm > 0.0 { moment / arm } else { 0.0 },
        }
    }
}

impl Observer<2> for MeanFlow {
    fn step(&mut self, s: &Simulation<2>, _: Option<&Diagnostics>) -> Result<Control, ObserverError> {
        let dt = s.time - self.last_time;
        self.last_time = s.time;
        if s.time > self.from {
            let (min, max) = (s.scene().domain_min, s.scene().domain_max);
            let p = s.particles();
            let n = self.bins;
            for i in 0..s.scene().material_count {
                let x = p.position[i];
                let bin = |a: usize| (((x[a] - min[a]) / (max[a] - min[a]) * n as Real) as usize).min(n - 1);
                let cell = &mut self.sums[bin(1) * n + bin(0)];
                cell.0 += p.velocity[i].x * dt;
                cell.1 += p.velocity[i].y * dt;
                cell.2 += dt;
            }
        }
        Ok(Control::Continue)
    }
}

/// The largest |ρ/ρ0 − 1| over every fluid particle and step, and the deepest
/// excursion of a particle beyond a wall face, m.
#[derive(Clone, Copy, Debug, Default)]
pub struct Extremes {
    pub density_deviation: Real,
    pub wall_penetration: Real,
}

impl Extremes {
    /// |ρ/ρ0 − 1| of the state's particles, the largest.
    pub fn density_deviation_now<const D: usize>(s: &Simulation<D>) -> Real {
        let (Some(f), p) = (s.fluid(), s.particles()) else { return 0.0 };
        let rho0 = &s.scene().materials;
        (0..s.scene().material_count)
            .map(|i| (f.density[i] / rho0[p.material[i] as usize].density - 1.0).abs())
            .fold(0.0, Real::max)
    }
}

impl<const D: usize> Observer<D> for Extremes {
    fn step(&mut self, s: &Simulation<D>, _: Option<&Diagnostics>) -> Result<Control, ObserverError> {
        self.density_deviation = self.density_deviation.max(Self::density_deviation_now(s));
        self.wall_penetration = self.wall_penetration.max(s.wall_penetration());
        Ok(Control::Continue)
    }
}
