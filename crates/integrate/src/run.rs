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
            stopped = self.agree(stopped);
        }
        // Observers' last look and the caller see the whole state (on several ranks).
        self.gather();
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{PLATE, setup};

    /// Counts what it sees; asks for a stop after `stop_after` steps.
    #[derive(Default)]
    struct Watcher {
        started: usize,
        steps: u64,
        records: usize,
        finished_in_step: Vec<bool>,
        ended: Vec<End>,
        stop_after: Option<u64>,
    }

    impl Observer<2> for Watcher {
        fn start(&mut self, _: &Simulation<2>) -> Result<(), ObserverError> {
            self.started += 1;
            Ok(())
        }
        fn step(&mut self, sim: &Simulation<2>, record: Option<&Diagnostics>) -> Result<Control, ObserverError> {
            self.steps += 1;
            self.records += usize::from(record.is_some());
            self.finished_in_step.push(sim.finished());
            let stop = self.stop_after.is_some_and(|n| sim.step_count >= n);
            Ok(if stop { Control::Stop(Stop::Requested) } else { Control::Continue })
        }
        fn finish(&mut self, _: &Simulation<2>, end: &End) -> Result<(), ObserverError> {
            self.ended.push(end.clone());
            Ok(())
        }
    }

    /// Every observer sees every step and the records it took, once each; the end
    /// time is met exactly, with a record there.
    #[test]
    fn observers_see_every_step_and_record_and_the_end_is_met() {
        let mut sim = Simulation::new(setup::<2>(PLATE, &[]));
        let mut a = Watcher::default();
        let mut b = Watcher::default();
        let end = sim.run(&mut [&mut a, &mut b]).unwrap();
        assert_eq!(end, End::Finished);
        assert_eq!(sim.time, 20.0);
        for w in [&a, &b] {
            assert_eq!((w.started, w.steps, w.ended.as_slice()), (1, sim.step_count, [End::Finished].as_slice()));
            // A record every 2 s and one at the end, after the one at t = 0 that new() took.
            assert_eq!(w.records, sim.diagnostics.len() - 1);
            assert!(*w.finished_in_step.last().unwrap() && !w.finished_in_step[0]);
        }
        assert_eq!(sim.diagnostics.last().unwrap().time, 20.0);
    }

    /// A stop one observer asks for takes effect once every observer has seen that step:
    /// the observers after it do not see the run as finished. `run_until` lands exactly on
    /// its time, and a later run continues from there.
    #[test]
    fn a_requested_stop_waits_for_every_observer_and_run_until_continues() {
        let mut sim = Simulation::new(setup::<2>(PLATE, &[]));
        let mut stopper = Watcher { stop_after: Some(3), ..Watcher::default() };
        let mut after = Watcher::default();
        let end = sim.run(&mut [&mut stopper, &mut after]).unwrap();
        assert_eq!(end, End::Stopped(Stop::Requested));
        assert_eq!((sim.step_count, after.steps), (3, 3));
        assert!(after.finished_in_step.iter().all(|&f| !f), "the stop came after the step");
        assert_eq!(after.ended, [End::Stopped(Stop::Requested)]);
        assert!(sim.status.is_completed());
        sim.run_until(5.0, &mut []).unwrap();
        assert_eq!((sim.time, sim.last_step.1), (5.0, crate::Limiter::EndTime));
        assert_eq!(sim.diagnostics.last().unwrap().time, 5.0);
        sim.run(&mut []).unwrap();
        assert_eq!(sim.time, 20.0);
    }

    /// Ctrl-C is a stop whose status says the run can be resumed.
    #[test]
    fn an_interrupt_marks_the_status() {
        let mut sim = Simulation::new(setup::<2>(PLATE, &[]));
        let mut interrupt = OnStep(|_: &Simulation<2>, _: Option<&Diagnostics>| Control::Stop(Stop::Interrupted));
        assert_eq!(sim.run(&mut [&mut interrupt]).unwrap(), End::Stopped(Stop::Interrupted));
        assert!(matches!(sim.status, Status::Interrupted { step: 1, .. }), "{:?}", sim.status);
        assert_eq!(sim.status.word(), "interrupted");
    }

    /// A run that reaches time.max_steps before its end stops and says so; the estimate
    /// refuses such a case before its first step, and a case that fits runs to its end.
    #[test]
    fn the_step_limit_stops_a_run_and_the_estimate_refuses_it_first() {
        // The plate's steps are fixed by its stability limit, so the estimate is exact.
        let steps = Simulation::new(setup::<2>(PLATE, &[])).estimated_steps();
        assert!(steps > 10);
        let half = format!("time.max_steps={}", steps / 2);
        let mut sim = Simulation::new(setup::<2>(PLATE, &[&half]));
        let refusal = sim.check_step_estimate("plate.toml").unwrap_err();
        assert!(refusal.key == "time.max_steps" && refusal.reason.contains("above time.max_steps"), "{refusal}");
        sim.run(&mut []).unwrap();
        assert!(matches!(sim.status, Status::StepLimit { .. }), "{:?}", sim.status);
        assert_eq!((sim.step_count, sim.status.word()), (steps / 2, "step_limit"));
        assert!(sim.status.describe().contains(&format!("time.max_steps = {}", steps / 2)));
        let exact = format!("time.max_steps={steps}");
        let mut fits = Simulation::new(setup::<2>(PLATE, &[&exact]));
        fits.check_step_estimate("plate.toml").unwrap();
        fits.run(&mut []).unwrap();
        assert!(fits.status.is_completed() && fits.step_count == steps, "{:?}", fits.status);
    }

    /// The steady-state stop ends a run whose records have stopped drifting, before its
    /// end time, and the observers see that step as finished.
    #[test]
    fn a_steady_run_stops_early() {
        // Hot x_min, cold x_max, adiabatic y faces: the plate settles to its conduction
        // profile within a few diffusion times L²/α ≈ 700 s, its wall heat rates with it.
        let overrides = [
            "walls.x_max.temperature=0.0",
            "walls.y_min={thermal=\"adiabatic\"}",
            "walls.y_max={thermal=\"adiabatic\"}",
            "time.end=8000.0",
            "time.output_interval=50.0",
            "time.steady_tolerance=0.01",
            "time.steady_window=500.0",
        ];
        let mut sim = Simulation::new(setup::<2>(PLATE, &overrides));
        let mut w = Watcher::default();
        assert_eq!(sim.run(&mut [&mut w]).unwrap(), End::Finished);
        let steady = sim.steady_time.expect("steady before the end");
        assert!(steady < 8000.0 && sim.time == steady, "{steady}");
        assert!(*w.finished_in_step.last().unwrap());
    }

    /// An observer's error ends the loop and comes back.
    #[test]
    fn an_observer_error_is_returned() {
        struct Broken;
        impl Observer<2> for Broken {
            fn step(&mut self, _: &Simulation<2>, _: Option<&Diagnostics>) -> Result<Control, ObserverError> {
                Err("disk full".into())
            }
        }
        let mut sim = Simulation::new(setup::<2>(PLATE, &[]));
        let e = sim.run(&mut [&mut Broken]).unwrap_err();
        assert_eq!(e.to_string(), "disk full");
        assert_eq!(sim.step_count, 1);
    }
}
