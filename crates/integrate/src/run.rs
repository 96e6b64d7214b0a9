//! The one run loop: [`Simulation::run`] steps a scene to its end time (or
//! [`Simulation::run_until`] to an earlier one), and everything that watches a run, the
//! progress bar, the MCAP writer, the summary, the steady-state stop and the
//! verification's analyses, is an [`Observer`] of it. Nothing else loops over steps.
//!
//! Each step, the loop calls every observer's [`Observer::step`] in order, with the
//! diagnostics record the step took (if one was due). The steady-state stop goes
//! first, so the others see a run that has become steady as finished. A stop that an
//! observer asks for takes effect once every observer has seen the step. When the loop
//! ends, every observer's [`Observer::finish`] is called with how it ended.

use sph_core::Real;

use crate::steady::SteadyState;
use crate::{Diagnostics, Simulation, Status};

/// An observer's error (an output it could not write), passed on by the loop.
pub type ObserverError = Box<dyn std::error::Error + Send + Sync>;

/// What an observer asks of the loop after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    Continue,
    Stop(Stop),
}

/// Why a run stopped before its stop time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The diagnostics stopped drifting (`time.steady_*`): the run is done.
    Steady,
    /// Ctrl-C: the run can be resumed from its last frame.
    Interrupted,
    /// An observer had what it needed (a benchmark's step count, an analysis).
    Requested,
}

/// How a run loop ended.
#[derive(Clone, Debug, PartialEq)]
pub enum End {
    /// It reached its stop time, became steady, or failed (see the simulation's status).
    Finished,
    /// An observer stopped it.
    Stopped(Stop),
}

/// Something that watches a run. Every hook has a default that does nothing.
pub trait Observer<const D: usize> {
    /// Before the first step of this loop (a fresh or a resumed run).
    fn start(&mut self, _sim: &Simulation<D>) -> Result<(), ObserverError> {
        Ok(())
    }

    /// After every step; `record` is the diagnostics record it took, if one was due.
    fn step(&mut self, _sim: &Simulation<D>, _record: Option<&Diagnostics>) -> Result<Control, ObserverError> {
        Ok(Control::Continue)
    }

    /// Once, when the loop ends.
    fn finish(&mut self, _sim: &Simulation<D>, _end: &End) -> Result<(), ObserverError> {
        Ok(())
    }
}

/// An observer from a closure called after every step.
pub struct OnStep<F>(pub F);

impl<const D: usize, F> Observer<D> for OnStep<F>
where
    F: FnMut(&Simulation<D>, Option<&Diagnostics>) -> Control,
{
    fn step(&mut self, sim: &Simulation<D>, record: Option<&Diagnostics>) -> Result<Control, ObserverError> {
        Ok((self.0)(sim, record))
    }
}

impl<const D: usize> Simulation<D> {
    /// Steps to the scene's end time, until the run fails or becomes steady, or until an
    /// observer stops it.
    pub fn run(&mut self, observers: &mut [&mut dyn Observer<D>]) -> Result<End, ObserverError> {
        self.run_until(self.scene().time.end, observers)
    }

    /// [`Simulation::run`] to `time` (s, at most the end time): the last step is
    /// shortened to land on it, and a record is taken there. A later call continues.
    pub fn run_until(&mut self, time: Real, observers: &mut [&mut dyn Observer<D>]) -> Result<End, ObserverError> {
        self.stop_time = time.min(self.scene().time.end);
        let mut steady = self.scene().time.steady.map(SteadyState::new);
        for o in observers.iter_mut() {
            o.start(self)?;
        }
        let mut stopped = None;
        while stopped.is_none() && !self.finished() {
            let recorded = self.diagnostics.len();
            self.step();
            let record = (self.diagnostics.len() > recorded).then(|| self.diagnostics.last().cloned()).flatten();
            if let Some(s) = steady.as_mut()
                && Observer::<D>::step(s, self, record.as_ref())? == Control::Stop(Stop::Steady)
            {
                self.steady_time = Some(self.time);
            }
            for o in observers.iter_mut() {
                if let Control::Stop(why) = o.step(self, record.as_ref())? {
                    stopped.get_or_insert(why);
                }
            }
        }
        let end = match stopped {
            Some(why) => End::Stopped(why),
            None => End::Finished,
        };
        if end == End::Stopped(Stop::Interrupted) {
            self.status = Status::Interrupted { time: self.time, step: self.step_count };
        }
        for o in observers.iter_mut() {
            o.finish(self, &end)?;
        }
        Ok(end)
    }
}
