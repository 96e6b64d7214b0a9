//! Wall time per stage of the step, for `cargo xtask bench` to name the most
//! expensive stages of each scene. A handful of `Instant::now()` calls per step
//! (tens of nanoseconds each) cost nothing measurable next to a step.

use std::time::Instant;

/// The stages of a step, in pipeline order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Kick-drift and the closing kick, temperature update.
    Integrate,
    /// Cell binning and neighbour lists.
    Neighbours,
    /// Number density, EOS temperature smoothing, pressure, the ghost-weight energy and
    /// ∇·v for the artificial-viscosity switch.
    Density,
    /// Wall ghost states (pressure extrapolation, mirror-point fits).
    Walls,
    /// The fused interaction pass of a moving scene: pressure, viscous and
    /// artificial-viscosity forces, and the conduction heat of the same pairs.
    Forces,
    /// Conduction of a static scene: the sparse product of its assembled operator.
    Conduction,
    /// Time-step limits, stability checks and diagnostics records.
    Bookkeeping,
    /// Across ranks (`mpirun`): halo exchanges, gathers for records, agreeing on stops.
    Exchange,
}

impl Stage {
    pub const ALL: [Stage; 8] = [
        Stage::Integrate,
        Stage::Neighbours,
        Stage::Density,
        Stage::Walls,
        Stage::Forces,
        Stage::Conduction,
        Stage::Bookkeeping,
        Stage::Exchange,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Stage::Integrate => "integrate",
            Stage::Neighbours => "neighbours",
            Stage::Density => "density",
            Stage::Walls => "walls",
            Stage::Forces => "forces",
            Stage::Conduction => "conduction",
            Stage::Bookkeeping => "bookkeeping",
            Stage::Exchange => "exchange",
        }
    }
}

/// Accumulated wall time of each [`Stage`], s.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StageTimes {
    seconds: [f64; 8],
}

impl StageTimes {
    /// Books the time since `since` to `stage` and returns now, for the next stage.
    #[inline]
    pub fn lap(&mut self, stage: Stage, since: Instant) -> Instant {
        let now = Instant::now();
        self.seconds[stage as usize] += (now - since).as_secs_f64();
        now
    }

    /// Moves `seconds` already booked to `from` over to `to` (the gathers inside a pass
    /// go to [`Stage::Exchange`]).
    pub fn rebook(&mut self, seconds: f64, from: Stage, to: Stage) {
        self.seconds[from as usize] -= seconds;
        self.seconds[to as usize] += seconds;
    }

    /// Seconds spent in `stage` so far.
    pub fn seconds(&self, stage: Stage) -> f64 {
        self.seconds[stage as usize]
    }

    /// Stages by time spent, most expensive first, with their seconds.
    pub fn ranked(&self) -> Vec<(Stage, f64)> {
        let mut v: Vec<(Stage, f64)> = Stage::ALL.iter().map(|&s| (s, self.seconds(s))).collect();
        v.sort_by(|a, b| b.1.total_cmp(&a.1));
        v
    }
}
