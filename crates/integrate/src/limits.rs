//! Time-step control: every limit of a scene, and the step chosen from them.

use serde::{Deserialize, Serialize};
use sph_core::Real;

/// What limited the time step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Limiter {
    /// dt = C h² ρ c / κ (diffusion number C).
    Diffusion,
    /// The Gershgorin bound of the assembled conduction operator (static scenes).
    Stability,
    /// CFL: 0.25 h / (c + |v|)_max.
    Cfl,
    /// Viscous: 0.125 h² / ν_max.
    Viscous,
    /// Body force: 0.25 √(h / |a|_max).
    Force,
    /// `time.dt` from the case.
    Fixed,
    /// The last step, shortened to land on the end time.
    EndTime,
}

impl Limiter {
    pub const ALL: [Limiter; 7] = [
        Limiter::Diffusion,
        Limiter::Stability,
        Limiter::Cfl,
        Limiter::Viscous,
        Limiter::Force,
        Limiter::Fixed,
        Limiter::EndTime,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Limiter::Diffusion => "diffusion",
            Limiter::Stability => "stability",
            Limiter::Cfl => "cfl",
            Limiter::Viscous => "viscous",
            Limiter::Force => "force",
            Limiter::Fixed => "fixed",
            Limiter::EndTime => "end_time",
        }
    }

    /// The static name of a limiter written by [`Limiter::name`] ("unknown" if none).
    pub fn static_name(name: &str) -> &'static str {
        Limiter::ALL.iter().map(|l| l.name()).find(|n| *n == name).unwrap_or("unknown")
    }
}

/// Every time-step limit of a scene, s (infinite where a term is absent).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimeStepLimits {
    /// Diffusion limit C min_i h² ρ_i c_i / κ_i ([`sph_physics::conduction::Conduction::diffusion_limit`]);
    /// the default C = 0.1 sits below Morris, Fox & Zhu's 0.125 (0.1-0.15 are common in
    /// the literature). `cargo xtask verify` reports the guaranteed-stable C of each
    /// kernel, measured from the Gershgorin bound.
    pub diffusion: Real,
    /// Guaranteed-stable forward-Euler step of the assembled operator (Gershgorin; static scenes).
    pub stability: Real,
    /// 0.25 h / (c + |v|)_max (Monaghan 1992), c² = ∂p/∂ρ from the equation of state.
    pub cfl: Real,
    /// 0.125 h² / ν_max (Morris, Fox & Zhu 1997).
    pub viscous: Real,
    /// 0.25 √(h / |a|_max) (Monaghan 1992).
    pub force: Real,
    /// `time.dt`, if the case fixes it.
    pub fixed: Option<Real>,
    /// Factor applied to the smallest limit: `time.safety` (1 for static scenes) times
    /// `time.step_factor`.
    pub safety: Real,
    /// The step used.
    pub chosen: Real,
    pub limiter: Limiter,
}

impl TimeStepLimits {
    /// No limit yet, the case's fixed step if any.
    pub fn unlimited(fixed: Option<Real>) -> Self {
        TimeStepLimits {
            diffusion: Real::INFINITY,
            stability: Real::INFINITY,
            cfl: Real::INFINITY,
            viscous: Real::INFINITY,
            force: Real::INFINITY,
            fixed,
            safety: 1.0,
            chosen: 0.0,
            limiter: Limiter::EndTime,
        }
    }

    /// Picks safety × the smallest limit (or the fixed step).
    pub fn choose(mut self, end_time: Real) -> Self {
        let candidates = [
            (self.diffusion, Limiter::Diffusion),
            (self.stability, Limiter::Stability),
            (self.cfl, Limiter::Cfl),
            (self.viscous, Limiter::Viscous),
            (self.force, Limiter::Force),
        ];
        let (smallest, limiter) =
            candidates.into_iter().fold((Real::INFINITY, Limiter::EndTime), |a, b| if b.0 < a.0 { b } else { a });
        (self.chosen, self.limiter) = match self.fixed {
            Some(dt) => (dt, Limiter::Fixed),
            None if smallest.is_finite() => (self.safety * smallest, limiter),
            // Nothing limits the step: one step covers the run.
            None => (end_time, Limiter::EndTime),
        };
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_smallest_limit_wins_scaled_by_the_safety_factor_and_a_fixed_step_overrides() {
        let limits =
            TimeStepLimits { cfl: 2e-3, viscous: 1e-3, force: 5e-3, safety: 0.5, ..TimeStepLimits::unlimited(None) };
        let chosen = limits.choose(10.0);
        assert_eq!((chosen.chosen, chosen.limiter), (0.5e-3, Limiter::Viscous));
        let fixed = TimeStepLimits { fixed: Some(7e-3), ..limits }.choose(10.0);
        assert_eq!((fixed.chosen, fixed.limiter), (7e-3, Limiter::Fixed));
        // Nothing limits a scene without terms: one step covers the run.
        let free = TimeStepLimits::unlimited(None).choose(10.0);
        assert_eq!((free.chosen, free.limiter), (10.0, Limiter::EndTime));
        for l in Limiter::ALL {
            assert_eq!(Limiter::static_name(l.name()), l.name());
        }
        assert_eq!(Limiter::static_name("warp"), "unknown");
    }
}
