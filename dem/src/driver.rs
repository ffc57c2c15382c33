//! The run driver: the schedule of samples, frames and checkpoints of a run, stepped
//! through a [`Backend`], with what each event produces handed to a [`RunSink`].
//!
//! Every command that runs a world to an end time (`krossa run`, the crusher, the
//! validation studies) uses this one schedule, so they agree on when a sample closes,
//! which frame a step belongs to and what a resumed run continues with:
//!
//! - the world is advanced to the next event (sample, frame, checkpoint or the end), one
//!   [`Backend::advance`] per event, so a GPU backend reads back only there;
//! - at a step where several events fall, they are handed over in the order sample
//!   (then [`RunSink::interact`], where a sink may change the world), frame, checkpoint: a checkpoint is always taken with the sample sums just closed;
//! - frame `k` is the state at step `k · frame_every_steps`; frame 0 (the initial state)
//!   is produced only by a run that starts at step 0, so a resumed run continues the
//!   numbering of the run it resumes;
//! - a checkpoint is taken at every checkpoint step and at the end (once, if the end is
//!   a checkpoint step), and when the sink asks to stop ([`RunSink::stop_requested`],
//!   polled after each event, so at most one sample interval late).
//!
//! **Invariant:** the events a run produces depend only on the schedule and the steps,
//! never on where it was interrupted: a run resumed from any of its checkpoints produces
//! the same samples, frames and checkpoints from there on as the uninterrupted run.
//!
//! The driver never prints; progress goes to [`RunSink::progress`].

use glam::DVec3;

use crate::{Backend, DemError, Scenario, WallLoad, World};

/// When samples, frames and checkpoints fall, in steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Schedule {
    /// Steps per wall-load sample interval (1/f_s).
    pub sample_every_steps: u64,
    /// Steps between frames (`None`: no frames).
    pub frame_every_steps: Option<u64>,
    /// Steps between checkpoints (`None`: only at the end and on a stop).
    pub checkpoint_every_steps: Option<u64>,
    /// The step at which the run ends.
    pub end_step: u64,
}

fn steps_of(what: &str, interval_s: f64, time_step_s: f64) -> Result<u64, DemError> {
    if !(interval_s.is_finite() && interval_s > 0.0) {
        return Err(DemError::InvalidConfig(format!(
            "{what} must be positive and finite, got {interval_s}"
        )));
    }
    Ok(((interval_s / time_step_s).round() as u64).max(1))
}

impl Schedule {
    /// A schedule for time step `time_step_s`: a sample each `sample_interval_s`, a frame
    /// each `frame_interval_s`, a checkpoint each `checkpoint_interval_s`, to the end time
    /// `duration_s`. Intervals are rounded to whole steps (at least one).
    ///
    /// # Errors
    /// [`DemError::InvalidConfig`] for a non-positive or non-finite time step, interval or
    /// duration.
    pub fn new(
        time_step_s: f64,
        sample_interval_s: f64,
        frame_interval_s: Option<f64>,
        checkpoint_interval_s: Option<f64>,
        duration_s: f64,
    ) -> Result<Self, DemError> {
        if !(time_step_s.is_finite() && time_step_s > 0.0) {
            return Err(DemError::InvalidConfig(format!(
                "time_step_s must be positive, got {time_step_s}"
            )));
        }
        if !(duration_s.is_finite() && duration_s >= 0.0) {
            return Err(DemError::InvalidConfig(format!(
                "duration_s must be finite and ≥ 0, got {duration_s}"
            )));
        }
        Ok(Self {
            sample_every_steps: steps_of(
                "the sample interval (1 / output.sample_rate_hz)",
                sample_interval_s,
                time_step_s,
            )?,
            frame_every_steps: frame_interval_s
                .map(|s| steps_of("output.vtk_interval_s", s, time_step_s))
                .transpose()?,
            checkpoint_every_steps: checkpoint_interval_s
                .map(|s| steps_of("output.checkpoint_interval_s", s, time_step_s))
                .transpose()?,
            end_step: (duration_s / time_step_s).round() as u64,
        })
    }

    /// The schedule of a scenario: its `[output]` rates, its time step and duration.
    ///
    /// # Errors
    /// As [`Schedule::new`].
    pub fn of_scenario(s: &Scenario) -> Result<Self, DemError> {
        let o = &s.output;
        if !(o.sample_rate_hz.is_finite() && o.sample_rate_hz > 0.0) {
            return Err(DemError::InvalidConfig(format!(
                "output.sample_rate_hz must be positive and finite, got {}",
                o.sample_rate_hz
            )));
        }
        Self::new(
            s.dem.time_step_s,
            1.0 / o.sample_rate_hz,
            Some(o.vtk_interval_s),
            o.checkpoint_interval_s,
            s.duration_s,
        )
    }

    /// The frame a step's state is written as, if a frame falls on it.
    pub fn frame_at(&self, step: u64) -> Option<u64> {
        self.frame_every_steps
            .filter(|&f| step.is_multiple_of(f))
            .map(|f| step / f)
    }

    /// The last frame written by a run that reached `step` (`None` before the first).
    pub fn last_frame_until(&self, step: u64) -> Option<u64> {
        self.frame_every_steps.map(|f| step / f)
    }
}

/// What receives the products of a run. Errors of the sink stop the run and are returned
/// by [`RunDriver::run`]; the sink's error type takes the engine's errors too.
pub trait RunSink {
    /// The error type of the sink (e.g. an I/O error type or `anyhow::Error`).
    type Error: From<DemError>;

    /// A wall-load sample interval closed at `world.time_s()`: `loads` are the averages
    /// over the interval, one per wall. The world is at the sample's instant, for a sink
    /// that records its own quantities (e.g. a crusher's power or discharge).
    ///
    /// # Errors
    /// Whatever the sink reports; it stops the run.
    fn sample(&mut self, world: &World, loads: &[WallLoad]) -> Result<(), Self::Error>;

    /// Called right after each [`RunSink::sample`], with the world to change: where a
    /// sink that drives the world (a crusher's feeder, trigger and discharge) adds,
    /// breaks or removes bodies. It runs before the frame and the checkpoint of the same
    /// step, so a checkpoint holds what it did. A sink that changes the world must store
    /// its own state with each checkpoint for a resumed run to continue identically.
    /// Adding bodies evaluates the forces once more at that instant
    /// ([`World::add_bodies`]), which advances the tangential contact springs by one
    /// extra increment (one step's worth) per call that changes the world.
    ///
    /// # Errors
    /// Whatever the sink reports; it stops the run.
    fn interact(&mut self, _world: &mut World) -> Result<(), Self::Error> {
        Ok(())
    }

    /// Frame `index` (the state at `world.time_s()`): `triangle_forces_n` are, per wall
    /// and triangle, the average force since the previous frame.
    ///
    /// # Errors
    /// Whatever the sink reports; it stops the run.
    fn frame(
        &mut self,
        world: &World,
        index: u64,
        triangle_forces_n: &[Vec<DVec3>],
    ) -> Result<(), Self::Error>;

    /// A checkpoint of the world at `world.time_s()` ([`World::checkpoint_bytes`]), to be
    /// stored so that a run restored from it continues bit for bit.
    ///
    /// # Errors
    /// Whatever the sink reports; it stops the run.
    fn checkpoint(&mut self, world: &World, bytes: &[u8]) -> Result<(), Self::Error>;

    /// Progress: `done_steps` of `total_steps` of this invocation (from the step the run
    /// started or resumed at to the end step). Called after every event.
    fn progress(&mut self, _done_steps: u64, _total_steps: u64) {}

    /// Whether the run should stop now (e.g. after Ctrl-C); polled after every event. A
    /// stopped run writes a checkpoint first.
    fn stop_requested(&mut self) -> bool {
        false
    }
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunOutcome {
    /// The end step was reached.
    Finished,
    /// The sink asked to stop; a checkpoint of the last step was handed to it.
    Stopped,
}

/// What [`RunDriver::run`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunReport {
    /// How the run ended.
    pub outcome: RunOutcome,
    /// The step the run started (or resumed) at.
    pub first_step: u64,
    /// The step it ended at.
    pub last_step: u64,
    /// Simulated time at the end (s).
    pub time_s: f64,
}

/// Runs a world along a [`Schedule`].
#[derive(Clone, Copy, Debug)]
pub struct RunDriver {
    schedule: Schedule,
}

impl RunDriver {
    /// A driver for `schedule`.
    pub fn new(schedule: Schedule) -> Self {
        Self { schedule }
    }

    /// The schedule.
    pub fn schedule(&self) -> &Schedule {
        &self.schedule
    }

    /// Runs `world` from its current step (0 for a fresh world, the checkpoint's step for
    /// a restored one) to the end step, handing every sample, frame and checkpoint to
    /// `sink`.
    ///
    /// # Errors
    /// The backend's errors (e.g. [`DemError::NonFinite`]) and the sink's.
    pub fn run<B: Backend + ?Sized, S: RunSink>(
        &self,
        backend: &mut B,
        world: &mut World,
        sink: &mut S,
    ) -> Result<RunReport, S::Error> {
        let sch = self.schedule;
        let first = world.state().step;
        let end = sch.end_step.max(first);
        let total = end - first;
        let mut step = first;
        let mut last_checkpoint = None;
        if first == 0
            && let Some(index) = sch.frame_at(0)
        {
            let forces = world.take_triangle_forces();
            sink.frame(world, index, &forces)?;
        }
        sink.progress(0, total);
        let next = |step: u64, every: u64| (step / every + 1) * every;
        while step < end {
            if sink.stop_requested() {
                if last_checkpoint != Some(step) {
                    sink.checkpoint(world, &world.checkpoint_bytes()?)?;
                }
                return Ok(RunReport {
                    outcome: RunOutcome::Stopped,
                    first_step: first,
                    last_step: step,
                    time_s: world.time_s(),
                });
            }
            let mut target = next(step, sch.sample_every_steps).min(end);
            if let Some(f) = sch.frame_every_steps {
                target = target.min(next(step, f));
            }
            if let Some(c) = sch.checkpoint_every_steps {
                target = target.min(next(step, c));
            }
            backend.advance(world, target - step)?;
            step = target;
            if step.is_multiple_of(sch.sample_every_steps)
                && let Some(loads) = world.take_wall_samples()
            {
                sink.sample(world, &loads)?;
                sink.interact(world)?;
            }
            if let Some(index) = sch.frame_at(step) {
                let forces = world.take_triangle_forces();
                sink.frame(world, index, &forces)?;
            }
            if sch
                .checkpoint_every_steps
                .is_some_and(|c| step.is_multiple_of(c))
            {
                sink.checkpoint(world, &world.checkpoint_bytes()?)?;
                last_checkpoint = Some(step);
            }
            sink.progress(step - first, total);
        }
        // The end's checkpoint (once; none again for a run resumed at its end).
        if last_checkpoint != Some(step) && (total > 0 || first == 0) {
            sink.checkpoint(world, &world.checkpoint_bytes()?)?;
        }
        Ok(RunReport {
            outcome: RunOutcome::Finished,
            first_step: first,
            last_step: step,
            time_s: world.time_s(),
        })
    }
}
