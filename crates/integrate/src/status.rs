//! Why a run stopped, for people ([`Status::describe`]) and for programs (the summary's
//! `status` word and its `failure` details).

use serde::{Deserialize, Serialize};
use sph_core::Real;

use crate::Limiter;

/// Why a run stopped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Status {
    Completed,
    /// Stopped on request (Ctrl-C) after a complete step; the run can be resumed.
    Interrupted {
        time: Real,
        step: u64,
    },
    /// A temperature, position or velocity became NaN or infinite.
    NonFinite {
        quantity: String,
        particle: usize,
        position: Vec<Real>,
        time: Real,
        step: u64,
        limiter: Limiter,
    },
    /// A fluid particle left the domain, i.e. crossed a wall.
    LeftDomain {
        particle: usize,
        position: Vec<Real>,
        face: String,
        time: Real,
        step: u64,
        limiter: Limiter,
    },
    /// Conduction alone (a static scene) took a temperature outside the range of the
    /// initial and wall temperatures by more than 1 % of that range: the maximum
    /// principle of the heat equation is broken, so the step is too large (unstable, or
    /// oscillating past the bounds).
    OutOfRange {
        particle: usize,
        temperature: Real,
        /// The allowed range, °C.
        range: [Real; 2],
        position: Vec<Real>,
        time: Real,
        step: u64,
        limiter: Limiter,
    },
    /// The run took `time.max_steps` steps before its end time.
    StepLimit {
        max_steps: u64,
        time: Real,
        end: Real,
        limiter: Limiter,
    },
    /// Two particles came closer than `fluid.collapse_fraction` of the spacing (default 0.1).
    Collapsed {
        particle: usize,
        other: usize,
        distance: Real,
        position: Vec<Real>,
        time: Real,
        step: u64,
        limiter: Limiter,
    },
}

impl Status {
    pub fn is_completed(&self) -> bool {
        matches!(self, Status::Completed)
    }

    /// One line for people.
    pub fn describe(&self) -> String {
        match self {
            Status::Completed => "completed".into(),
            Status::Interrupted { time, step } => {
                format!("interrupted at t = {time} s (step {step}); continue with `sph-cli run CASE --resume FILE`")
            }
            Status::NonFinite { quantity, particle, position, time, step, limiter } => format!(
                "{quantity} of particle {particle} at {position:?} m became non-finite at t = {time} s (step {step}, \
                 time step limited by {}); reduce time.dt, time.safety or time.diffusion_number",
                limiter.name()
            ),
            Status::LeftDomain { particle, position, face, time, step, limiter } => format!(
                "particle {particle} crossed the {face} wall to {position:?} m at t = {time} s (step {step}, \
                 time step limited by {})",
                limiter.name()
            ),
            Status::OutOfRange { particle, temperature, range, position, time, step, limiter } => format!(
                "temperature {temperature:.6e} °C of particle {particle} at {position:?} m left the range \
                 [{}, {}] °C of the initial and wall temperatures at t = {time} s (step {step}, time step limited by \
                 {}): conduction cannot do that, so the step is too large for forward Euler (unstable, or \
                 oscillating past the maximum principle); reduce time.dt, time.step_factor or time.diffusion_number",
                range[0],
                range[1],
                limiter.name()
            ),
            Status::StepLimit { max_steps, time, end, limiter } => format!(
                "stopped after time.max_steps = {max_steps} steps at t = {time} s of {end} s (time step limited by \
                 {}); raise time.max_steps, or coarsen the case, and run again",
                limiter.name()
            ),
            Status::Collapsed { particle, other, distance, position, time, step, limiter } => format!(
                "particles {particle} and {other} collapsed to {distance:.3e} m apart at {position:?} m, t = {time} s \
                 (step {step}, time step limited by {})",
                limiter.name()
            ),
        }
    }

    /// The word the summary's `status` field carries.
    pub fn word(&self) -> &'static str {
        match self {
            Status::Completed => "completed",
            Status::Interrupted { .. } => "interrupted",
            Status::NonFinite { .. } => "non_finite",
            Status::LeftDomain { .. } => "left_domain",
            Status::OutOfRange { .. } => "out_of_range",
            Status::Collapsed { .. } => "collapsed",
            Status::StepLimit { .. } => "step_limit",
        }
    }
}
