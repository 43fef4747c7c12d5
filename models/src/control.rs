//! Controllers: a [`ControlLaw`] is the mathematics, its state explicit;
//! a [`Controller`] is a law together with its state, as the master runs it.
//!
//! Keeping the state a separate `Clone` value means a snapshot of a
//! controller is a clone of its state, and that the law itself, once built,
//! never changes.

mod backstepping;
mod computed_torque;
mod friction;
mod neuroadaptive;
mod open_loop;
mod pd;
mod rbf;
#[cfg(test)]
mod testing;
mod training;

pub use backstepping::{Backstepping, BacksteppingGains, BacksteppingState};
pub use computed_torque::{ComputedTorque, ComputedTorqueGains};
pub use neuroadaptive::{
    AdaptationGains, DEFAULT_FILTER_RAD_S, Neuroadaptive, NeuroadaptiveState, augmented_state,
    planned_augmented_state,
};
pub use open_loop::OpenLoop;
pub use pd::{GravityCompensation, Pd, PdGains};
pub use rbf::{RbfError, RbfNetwork};
pub use training::{Placement, Trained, TrainingError, TrainingOptions, TrainingReport, train};

use crate::port::{Layout, Port, Signals};
use crate::reference::ReferenceSample;

/// What a law reads and writes: the plant outputs it measures, the
/// commands it writes and the internal signals it records.
#[derive(Debug, Clone)]
pub struct LawPorts {
    /// The plant output ports the law reads (checked when a run is built).
    pub measured: &'static [&'static str],
    /// The command ports the law writes (`tau`, …).
    pub command: Layout,
    /// Internal signals worth recording (errors, virtual controls, weight
    /// norms …), written on each update.
    pub internal: Layout,
}

impl LawPorts {
    /// The ports of a law for `n` joints that measures `measured`, commands
    /// one motor torque `tau` per joint and records `internal`.
    pub fn motor_torque(measured: &'static [&'static str], n: usize, internal: Vec<Port>) -> Self {
        LawPorts {
            measured,
            command: Layout::new(vec![Port::new("tau", "N·m", n, "motor torque command")]),
            internal: Layout::new(internal),
        }
    }
}

/// What a controller sees at one sample.
#[derive(Debug, Clone, Copy)]
pub struct ControlInput<'a> {
    /// Simulation time of the sample (s), as given by the master.
    pub t_s: f64,
    /// The desired motion at this sample.
    pub reference: &'a ReferenceSample,
    /// The sensed plant outputs (after quantization, noise and delay).
    pub measurement: Signals<'a>,
}

/// Why a controller could not compute a command.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ControlError(pub String);

/// A control law with explicit state.
pub trait ControlLaw: Send {
    /// The law's internal state (integrators, filters, adaptive weights …).
    type State: Clone + std::fmt::Debug + Send;

    /// The state at the start of a run.
    fn initial_state(&self) -> Self::State;
    /// What the law measures, commands and records.
    fn ports(&self) -> &LawPorts;
    /// One controller sample: advances `state` and writes the command and
    /// the internal signals.
    fn update(
        &self,
        state: &mut Self::State,
        input: &ControlInput,
        command: &mut [f64],
        internal: &mut [f64],
    ) -> Result<(), ControlError>;
}

/// A running controller: a law and its current state.
pub trait Controller: Send {
    /// The plant output ports the controller reads.
    fn required_measurements(&self) -> &'static [&'static str];
    /// The command ports it writes.
    fn command_layout(&self) -> &Layout;
    /// The internal signals it records.
    fn internal_layout(&self) -> &Layout;
    /// One controller sample (see [`ControlLaw::update`]).
    fn update(
        &mut self,
        input: &ControlInput,
        command: &mut [f64],
        internal: &mut [f64],
    ) -> Result<(), ControlError>;
}

/// A law with its state: the one implementation of [`Controller`].
#[derive(Debug, Clone)]
pub struct Stateful<L: ControlLaw> {
    law: L,
    state: L::State,
}

impl<L: ControlLaw> Stateful<L> {
    /// `law` in its initial state.
    pub fn new(law: L) -> Self {
        let state = law.initial_state();
        Stateful { law, state }
    }

    /// The current state.
    pub fn state(&self) -> &L::State {
        &self.state
    }
}

impl<L: ControlLaw> Controller for Stateful<L> {
    fn required_measurements(&self) -> &'static [&'static str] {
        self.law.ports().measured
    }

    fn command_layout(&self) -> &Layout {
        &self.law.ports().command
    }

    fn internal_layout(&self) -> &Layout {
        &self.law.ports().internal
    }

    fn update(
        &mut self,
        input: &ControlInput,
        command: &mut [f64],
        internal: &mut [f64],
    ) -> Result<(), ControlError> {
        self.law.update(&mut self.state, input, command, internal)
    }
}
