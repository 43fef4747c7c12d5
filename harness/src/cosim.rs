//! The co-simulation master.
//!
//! The master owns time (integer nanoseconds) and the order of a step; the
//! components never read a clock. With communication step h, controller
//! period k·h and n plant substeps, each tick t_j = j·h does, in this order:
//!
//! ```text
//! if the plant did not start: Failed { 0, reason }, before any sample
//! for j = 0, 1, …, J (J·h = duration):
//!     y  ← plant.output()                      // the plant's state at t_j
//!     notices ← plant.notices()                // logged as events at t_j
//!     if observer.wants_poses(t_j): poses ← plant.poses()
//!     if y is not finite or |y| > limit: Failed { t_j, reason }
//!     m  ← sensors.measure(y)                  // noise, quantization, delay
//!     r  ← reference.sample(t_j)             // or Failed { t_j, reason }
//!     if j mod k = 0:                          // a controller sample
//!         u_c ← controller.update(t_j, r, m)
//!         u_hold ← computation_delay ? u_pending : u_c;  u_pending ← u_c
//!     u  ← actuators.apply(u_hold, h)          // rate limit, then saturation
//!     observer.frame(t_j; r, y, m, u_hold, u, internals, body poses)
//!     if j = J: Completed
//!     if a stop is requested: Interrupted { t_j }
//!     repeat n times: plant.step(u, h/n)       // u held: zero-order hold
//! ```
//!
//! Expected stops are an [`Outcome`], not an error: a run that diverges is
//! a result to record, and the observer has seen every tick up to it.

mod actuators;
mod sensors;

pub use actuators::{ActuatorChannel, Actuators};
pub use sensors::{SensorChannel, Sensors};

use std::sync::{Arc, OnceLock};

use models::plant::{PlantError, Pose};
use models::port::{Layout, Port, Signals};
use models::{Controller, Plant, Reference, ReferenceSample};

/// Nanoseconds per second.
pub const NS_PER_S: u64 = 1_000_000_000;

/// `seconds` as a whole number of nanoseconds ≥ 1, if it is one (to within
/// 1e-6 ns, the rounding of a decimal in a file).
pub fn whole_nanoseconds(seconds: f64) -> Option<u64> {
    let ns = seconds * NS_PER_S as f64;
    let rounded = ns.round();
    (rounded >= 1.0 && rounded < u64::MAX as f64 && (ns - rounded).abs() < 1e-6)
        .then_some(rounded as u64)
}

/// Seconds of `t_ns` nanoseconds.
pub fn seconds(t_ns: u64) -> f64 {
    t_ns as f64 / NS_PER_S as f64
}

/// The master's clock settings, all in whole nanoseconds or counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Clock {
    /// Communication step h.
    pub step_ns: u64,
    /// Run length; the last tick is at the largest multiple of h not past it.
    pub duration_ns: u64,
    /// Plant substeps per communication step.
    pub plant_substeps: u32,
    /// The controller runs every k-th tick.
    pub controller_every: u64,
    /// Apply each command one controller period late.
    pub computation_delay: bool,
}

/// Everything a run is made of, assembled.
pub struct Run {
    /// The clock.
    pub clock: Clock,
    /// The plant.
    pub plant: Box<dyn Plant>,
    /// The controller, with its state.
    pub controller: Box<dyn Controller>,
    /// The desired motion.
    pub reference: Box<dyn Reference>,
    /// Between plant outputs and controller.
    pub sensors: Sensors,
    /// Between controller and plant.
    pub actuators: Actuators,
    /// Divergence: any plant output beyond this magnitude fails the run.
    pub max_abs_output: f64,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The run reached its duration.
    Completed,
    /// The run stopped early at `t_s`.
    Failed {
        /// Simulation time of the failure (s).
        t_s: f64,
        /// Why: NaN, divergence, a component's error, a recording error.
        reason: String,
    },
    /// The run was asked to stop ([`Stop`]) and ended after the tick at
    /// `t_s`.
    Interrupted {
        /// Simulation time of the last tick (s).
        t_s: f64,
        /// Who asked: the signal, or what else stopped it.
        reason: String,
    },
    /// The plant ended the simulation itself (an FMU that terminated) and
    /// the run with it, after the tick at `t_s`: a completed run, shorter
    /// than its duration.
    Ended {
        /// Simulation time of the last tick (s).
        t_s: f64,
        /// When and how the plant ended it.
        reason: String,
    },
}

impl Outcome {
    /// The outcome's name, as recorded: `completed`, `failed` or
    /// `interrupted`.
    pub fn status(&self) -> &'static str {
        match self {
            Outcome::Completed | Outcome::Ended { .. } => "completed",
            Outcome::Failed { .. } => "failed",
            Outcome::Interrupted { .. } => "interrupted",
        }
    }

    /// When and why the run ended before its duration, if it did.
    pub fn early_end(&self) -> Option<(f64, &str)> {
        match self {
            Outcome::Completed => None,
            Outcome::Failed { t_s, reason }
            | Outcome::Interrupted { t_s, reason }
            | Outcome::Ended { t_s, reason } => Some((*t_s, reason)),
        }
    }

    /// When and why the run failed or was stopped, if it was: an early end
    /// that is not the plant's own.
    pub fn failure(&self) -> Option<(f64, &str)> {
        match self {
            Outcome::Completed | Outcome::Ended { .. } => None,
            Outcome::Failed { .. } | Outcome::Interrupted { .. } => self.early_end(),
        }
    }
}

/// A request to end a run early, shared between the master and whoever may
/// make it (a signal handler on another thread): the master looks at it
/// after each tick is recorded, and the first request's reason is kept.
#[derive(Debug, Clone, Default)]
pub struct Stop(Arc<OnceLock<String>>);

impl Stop {
    /// Asks the runs that share this stop to end at their next tick;
    /// whether this was the first request.
    pub fn request(&self, reason: impl Into<String>) -> bool {
        self.0.set(reason.into()).is_ok()
    }

    /// Why a stop was requested, if it was.
    pub fn requested(&self) -> Option<&str> {
        self.0.get().map(String::as_str)
    }
}

/// What the observer sees at each tick.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// Simulation time (ns).
    pub t_ns: u64,
    /// The reference, flat: ports `q`, `qd`, `qdd`, `qddd`.
    pub reference: Signals<'a>,
    /// True plant outputs.
    pub plant: Signals<'a>,
    /// Plant outputs as sensed.
    pub sensed: Signals<'a>,
    /// Controller command (held between controller samples).
    pub command: Signals<'a>,
    /// Command after the actuators: what the plant receives.
    pub applied: Signals<'a>,
    /// Controller internal signals of the latest controller sample.
    pub internal: Signals<'a>,
    /// World poses of the plant's bodies ([`Plant::bodies`]), if it has any, as of
    /// the last tick whose observer [wanted them](Observer::wants_poses).
    pub poses: &'a [Pose],
}

impl<'a> Frame<'a> {
    /// The six signal groups, in the order of the fields (and of
    /// [`crate::record::topics::FRAME`]).
    pub fn signals(&self) -> [Signals<'a>; 6] {
        [
            self.reference,
            self.plant,
            self.sensed,
            self.command,
            self.applied,
            self.internal,
        ]
    }
}

/// Severity of an [`Observer::event`], as foxglove.Log levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// Routine: start, motion start and end.
    Info = 2,
    /// Worth a look: saturation.
    Warning = 3,
    /// The run failed.
    Error = 4,
}

/// Receives every tick of a run (a recorder, a trace collector, …).
pub trait Observer {
    /// One tick. An error stops the run as failed.
    fn frame(&mut self, frame: &Frame) -> Result<(), String>;
    /// Something happened at `t_ns`.
    fn event(&mut self, t_ns: u64, level: Level, message: &str) -> Result<(), String>;
    /// Whether the frame of the tick at `t_ns` should carry fresh body
    /// poses: the master asks the plant for them only then (they cost a
    /// pass of forward kinematics), and otherwise the frame's poses are
    /// those of the last tick that asked.
    fn wants_poses(&self, _t_ns: u64) -> bool {
        false
    }
}

/// Observes nothing.
impl Observer for () {
    fn frame(&mut self, _: &Frame) -> Result<(), String> {
        Ok(())
    }
    fn event(&mut self, _: u64, _: Level, _: &str) -> Result<(), String> {
        Ok(())
    }
}

/// An observer lent.
impl<O: Observer + ?Sized> Observer for &mut O {
    fn frame(&mut self, frame: &Frame) -> Result<(), String> {
        (**self).frame(frame)
    }
    fn event(&mut self, t_ns: u64, level: Level, message: &str) -> Result<(), String> {
        (**self).event(t_ns, level, message)
    }
    fn wants_poses(&self, t_ns: u64) -> bool {
        (**self).wants_poses(t_ns)
    }
}

/// Observers in sequence.
impl<A: Observer, B: Observer> Observer for (A, B) {
    fn frame(&mut self, frame: &Frame) -> Result<(), String> {
        self.0.frame(frame)?;
        self.1.frame(frame)
    }
    fn event(&mut self, t_ns: u64, level: Level, message: &str) -> Result<(), String> {
        self.0.event(t_ns, level, message)?;
        self.1.event(t_ns, level, message)
    }
    fn wants_poses(&self, t_ns: u64) -> bool {
        self.0.wants_poses(t_ns) || self.1.wants_poses(t_ns)
    }
}

/// The layout of a reference for `n` joints, as recorded in `/tick.reference`.
pub fn reference_layout(n: usize) -> Layout {
    Layout::new(vec![
        Port::new("q", "rad", n, "desired position"),
        Port::new("qd", "rad/s", n, "desired velocity"),
        Port::new("qdd", "rad/s²", n, "desired acceleration"),
        Port::new("qddd", "rad/s³", n, "desired jerk"),
    ])
}

/// The buffers of one run.
struct Buffers {
    reference: ReferenceSample,
    reference_flat: Vec<f64>,
    output: Vec<f64>,
    sensed: Vec<f64>,
    command: Vec<f64>,
    pending: Vec<f64>,
    held: Vec<f64>,
    applied: Vec<f64>,
    internal: Vec<f64>,
    poses: Vec<Pose>,
    notices: Vec<String>,
}

/// Runs `run` to its end or its failure, showing every tick to `observer`
/// (the step order is in the module doc).
pub fn simulate(run: &mut Run, observer: &mut dyn Observer) -> Outcome {
    simulate_until(run, observer, &Stop::default())
}

/// [`simulate`], ending the run as [`Outcome::Interrupted`] after the
/// first tick recorded once `stop` is requested.
pub fn simulate_until(run: &mut Run, observer: &mut dyn Observer, stop: &Stop) -> Outcome {
    let clock = run.clock;
    let joints = run.reference.dim();
    let reference_layout = reference_layout(joints);
    let plant_layout = run.plant.outputs().clone();
    let command_layout = run.controller.command_layout().clone();
    let internal_layout = run.controller.internal_layout().clone();
    let mut b = Buffers {
        reference: ReferenceSample::zeros(joints),
        reference_flat: reference_layout.zeros(),
        output: plant_layout.zeros(),
        sensed: plant_layout.zeros(),
        command: command_layout.zeros(),
        pending: command_layout.zeros(),
        held: command_layout.zeros(),
        applied: command_layout.zeros(),
        internal: internal_layout.zeros(),
        poses: vec![Pose::IDENTITY; run.plant.bodies().len()],
        notices: Vec::new(),
    };
    let ticks = clock.duration_ns / clock.step_ns;
    let substep_s = seconds(clock.step_ns) / f64::from(clock.plant_substeps);
    let motion = [
        (run.reference.start_s(), "motion start"),
        (run.reference.end_s(), "motion end"),
    ];
    let fail = |observer: &mut dyn Observer, t_ns: u64, reason: String| {
        // The failure is recorded if the observer still can; the outcome says it either way.
        let _ = observer.event(t_ns, Level::Error, &format!("run failed: {reason}"));
        Outcome::Failed {
            t_s: seconds(t_ns),
            reason,
        }
    };
    if let Err(e) = observer.event(0, Level::Info, "start") {
        return fail(observer, 0, format!("recording: {e}"));
    }
    if let Err(e) = run.plant.started() {
        return fail(observer, 0, format!("plant: {e}"));
    }
    // The plant's own end, once the tick it reached is recorded.
    let mut ended: Option<String> = None;
    for j in 0..=ticks {
        let t_ns = j * clock.step_ns;
        let t_s = seconds(t_ns);
        run.plant.output(&mut b.output);
        run.plant.notices(&mut b.notices);
        if observer.wants_poses(t_ns) {
            run.plant.poses(&mut b.poses);
        }
        if let Some(reason) = check_outputs(&plant_layout, &b.output, run.max_abs_output) {
            return fail(observer, t_ns, reason);
        }
        run.sensors.measure(&b.output, &mut b.sensed);
        if let Err(e) = run.reference.sample(t_s, &mut b.reference) {
            return fail(observer, t_ns, format!("reference: {e}"));
        }
        flatten(&b.reference, &mut b.reference_flat);
        if j % clock.controller_every == 0 {
            let input = models::ControlInput {
                t_s,
                reference: &b.reference,
                measurement: Signals::new(&plant_layout, &b.sensed),
            };
            if let Err(e) = run
                .controller
                .update(&input, &mut b.command, &mut b.internal)
            {
                return fail(observer, t_ns, format!("controller: {e}"));
            }
            if clock.computation_delay {
                b.held.copy_from_slice(&b.pending);
                b.pending.copy_from_slice(&b.command);
            } else {
                b.held.copy_from_slice(&b.command);
            }
        }
        let changes = run
            .actuators
            .apply(&b.held, seconds(clock.step_ns), &mut b.applied);
        let frame = Frame {
            t_ns,
            reference: Signals::new(&reference_layout, &b.reference_flat),
            plant: Signals::new(&plant_layout, &b.output),
            sensed: Signals::new(&plant_layout, &b.sensed),
            command: Signals::new(&command_layout, &b.held),
            applied: Signals::new(&command_layout, &b.applied),
            internal: Signals::new(&internal_layout, &b.internal),
            poses: &b.poses,
        };
        let events = motion
            .iter()
            .filter(|(at, _)| crossed(*at, t_ns, clock.step_ns))
            .map(|(_, what)| (Level::Info, what.to_string()))
            .chain(
                b.notices
                    .drain(..)
                    .map(|n| (Level::Info, format!("plant: {n}"))),
            )
            .chain(changes.into_iter().map(|c| (Level::Warning, c)));
        for (level, message) in events {
            if let Err(e) = observer.event(t_ns, level, &message) {
                return fail(observer, t_ns, format!("recording: {e}"));
            }
        }
        if let Err(e) = observer.frame(&frame) {
            return fail(observer, t_ns, format!("recording: {e}"));
        }
        if let Some(reason) = ended.take() {
            return end(observer, t_ns, reason);
        }
        if j == ticks {
            break;
        }
        if let Some(reason) = stop.requested() {
            let _ = observer.event(t_ns, Level::Warning, &format!("run interrupted: {reason}"));
            return Outcome::Interrupted {
                t_s,
                reason: reason.to_string(),
            };
        }
        for k in 1..=clock.plant_substeps {
            match run.plant.step(&b.applied, substep_s) {
                Ok(()) => {}
                Err(PlantError::Ended { t_s: at_s, reason }) => {
                    let next_ns = t_ns + clock.step_ns;
                    let at_ns = (at_s * NS_PER_S as f64).round() as u64;
                    let reason = format!("{reason} at t = {at_s} s");
                    if k == clock.plant_substeps && at_ns == next_ns {
                        // The plant reached the next tick: it is recorded, then the run ends.
                        ended = Some(reason);
                        break;
                    }
                    let reason = match at_ns == t_ns {
                        true => reason,
                        false => format!(
                            "{reason}, inside the step after the last tick recorded (t = {t_s} s)"
                        ),
                    };
                    return end(observer, t_ns, reason);
                }
                Err(e) => return fail(observer, t_ns + clock.step_ns, format!("plant: {e}")),
            }
        }
    }
    Outcome::Completed
}

/// The end of a run the plant ended itself, after the tick at `t_ns`: an
/// event saying so, and the outcome.
fn end(observer: &mut dyn Observer, t_ns: u64, reason: String) -> Outcome {
    // Recorded if the observer still can; the outcome says it either way.
    let _ = observer.event(
        t_ns,
        Level::Info,
        &format!("run ended by the plant: {reason}"),
    );
    Outcome::Ended {
        t_s: seconds(t_ns),
        reason,
    }
}

/// Whether time `at_s` falls in the tick (t − h, t] (the first tick for
/// times ≤ 0).
fn crossed(at_s: f64, t_ns: u64, step_ns: u64) -> bool {
    let at_ns = (at_s * NS_PER_S as f64).round().max(0.0) as u64;
    at_ns <= t_ns && (t_ns == 0 || at_ns > t_ns - step_ns)
}

/// Why the plant outputs end the run, if they do.
fn check_outputs(layout: &Layout, y: &[f64], limit: f64) -> Option<String> {
    for (port, range) in layout.ranges() {
        for (i, &v) in y[range].iter().enumerate() {
            if !v.is_finite() {
                return Some(format!("plant output {}[{i}] is {v}", port.name));
            }
            if v.abs() > limit {
                return Some(format!(
                    "diverged: plant output {}[{i}] = {v:e} {} beyond the limit {limit:e}",
                    port.name, port.unit
                ));
            }
        }
    }
    None
}

/// The reference sample into its flat layout ([`reference_layout`]).
fn flatten(r: &ReferenceSample, out: &mut [f64]) {
    let n = r.q.len();
    for (k, part) in [&r.q, &r.qd, &r.qdd, &r.qddd].into_iter().enumerate() {
        out[k * n..(k + 1) * n].copy_from_slice(part);
    }
}

#[cfg(test)]
mod tests;
