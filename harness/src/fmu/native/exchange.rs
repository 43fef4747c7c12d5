//! FMI 2.0 model exchange: settle integrates the FMU's continuous states
//! itself, one classical fourth-order Runge–Kutta step per communication
//! step (the plant's substep), and handles the FMU's events.
//!
//! Per step from t to t + h, with the next time event t_ev if the FMU
//! announced one:
//!
//! ```text
//! while t < t + h:
//!     t₁ ← min(t + h, t_ev);  x₁ ← RK4(t, x, t₁ − t)
//!     if an event indicator changed sign between x and x₁ (z > 0 on one
//!     side, z ≤ 0 on the other):
//!         bisect the step until the first crossing is bracketed within
//!         CROSSING_TOLERANCE_S; go to its far end t_e; event at t_e
//!     else: go to t₁; fmi2CompletedIntegratorStep: the end if it asks to
//!         terminate, an event there if it asks for one or if t₁ = t_ev
//! ```
//!
//! An event is `fmi2EnterEventMode`, `fmi2NewDiscreteStates` until no new
//! discrete states are needed (the event iteration), then
//! `fmi2EnterContinuousTimeMode` and the states read again if they were
//! re-initialized. A model that asks to terminate ends the run there.
//!
//! RK4's error per step is O(h⁵) in the states' smoothness; between events
//! a model whose states are polynomials of degree ≤ 4 in time (a falling
//! body) is integrated exactly up to rounding. A crossing is located to
//! within [`CROSSING_TOLERANCE_S`] of time, after it, never before.

use super::{Checker, Library, symbol};
use crate::fmu::fmi2::*;

/// How closely a state event's time is located (s): the event is handled
/// at most this long after the indicator's zero.
pub const CROSSING_TOLERANCE_S: f64 = 1e-12;

/// The model-exchange functions, copied out of the library.
#[derive(Clone, Copy)]
struct Api {
    set_time: fmi2SetTime,
    set_continuous_states: fmi2SetContinuousStates,
    get_derivatives: fmi2GetVector,
    get_event_indicators: fmi2GetVector,
    get_continuous_states: fmi2GetVector,
    completed_integrator_step: fmi2CompletedIntegratorStep,
    enter_event_mode: fmi2ComponentCall,
    new_discrete_states: fmi2NewDiscreteStates,
    enter_continuous_time_mode: fmi2ComponentCall,
}

/// A model-exchange instance's integrator: its states and buffers.
pub struct Exchange {
    api: Api,
    component: fmi2Component,
    /// The states at the current time.
    x: Vec<f64>,
    /// The states at the start of the step being taken.
    start: Vec<f64>,
    /// A trial's states.
    trial: Vec<f64>,
    /// RK4's stages, and the state each is evaluated at.
    stages: [Vec<f64>; 4],
    stage_state: Vec<f64>,
    /// The event indicators at the current time, and at a trial's end.
    z: Vec<f64>,
    z_trial: Vec<f64>,
    /// The next time event the FMU announced.
    next_time_event: Option<f64>,
}

/// What a model asks for after a completed integrator step.
enum Completed {
    /// Nothing: integration goes on.
    Continue,
    /// A step event.
    Event,
    /// The end of the simulation.
    Terminate,
}

/// Where an event left the model.
enum Event {
    /// Integration goes on.
    Continue,
    /// The model asked to end the simulation.
    Terminate,
}

// SAFETY: as `Native`: one instance, called from one thread at a time.
unsafe impl Send for Exchange {}

impl Exchange {
    /// The integrator of `component`, an instance of `library` with
    /// `states` continuous states and `indicators` event indicators.
    ///
    /// # Errors
    ///
    /// A model-exchange function the binary lacks.
    pub fn load(
        library: &Library,
        component: fmi2Component,
        states: usize,
        indicators: usize,
    ) -> Result<Self, String> {
        let api = Api {
            set_time: symbol(library, "fmi2SetTime")?,
            set_continuous_states: symbol(library, "fmi2SetContinuousStates")?,
            get_derivatives: symbol(library, "fmi2GetDerivatives")?,
            get_event_indicators: symbol(library, "fmi2GetEventIndicators")?,
            get_continuous_states: symbol(library, "fmi2GetContinuousStates")?,
            completed_integrator_step: symbol(library, "fmi2CompletedIntegratorStep")?,
            enter_event_mode: symbol(library, "fmi2EnterEventMode")?,
            new_discrete_states: symbol(library, "fmi2NewDiscreteStates")?,
            enter_continuous_time_mode: symbol(library, "fmi2EnterContinuousTimeMode")?,
        };
        Ok(Exchange {
            api,
            component,
            x: vec![0.0; states],
            start: vec![0.0; states],
            trial: vec![0.0; states],
            stages: std::array::from_fn(|_| vec![0.0; states]),
            stage_state: vec![0.0; states],
            z: vec![0.0; indicators],
            z_trial: vec![0.0; indicators],
            next_time_event: None,
        })
    }

    /// After `fmi2ExitInitializationMode` at `t_s` (the model is in event
    /// mode): the event iteration, continuous-time mode, the states and
    /// indicators. Returns whether the model asked to terminate.
    ///
    /// # Errors
    ///
    /// A call that fails.
    pub fn initialize(&mut self, checker: &Checker, t_s: f64) -> Result<bool, String> {
        let terminate = self.iterate(checker, t_s)?;
        self.read_states(checker, t_s)?;
        self.indicators_at(checker, t_s, false)?;
        Ok(matches!(terminate, Event::Terminate))
    }

    /// Integrates from `t_s` to `t_s + h_s` (the model's inputs set),
    /// handling its events; leaves the model at the end time and states
    /// for its outputs to be read. Returns the time the model asked to
    /// terminate at, if it did.
    ///
    /// # Errors
    ///
    /// A call that fails, naming it and the time.
    pub fn step(&mut self, checker: &Checker, t_s: f64, h_s: f64) -> Result<Option<f64>, String> {
        let end_s = t_s + h_s;
        let mut t = t_s;
        while t < end_s {
            let time_event = self.next_time_event.filter(|&te| te <= end_s && te > t);
            let t1 = time_event.unwrap_or(end_s);
            self.start.copy_from_slice(&self.x);
            self.integrate(checker, t, t1 - t)?;
            let crossed = self.indicators_at(checker, t1, true)?;
            let event = if crossed {
                t = self.locate_crossing(checker, t, t1)?;
                true
            } else {
                t = t1;
                self.x.copy_from_slice(&self.trial);
                match self.completed_step(checker, t)? {
                    Completed::Terminate => return Ok(Some(t)),
                    Completed::Event => true,
                    Completed::Continue => time_event.is_some(),
                }
            };
            if event && matches!(self.event(checker, t)?, Event::Terminate) {
                return Ok(Some(t));
            }
        }
        self.set_state(checker, end_s, StateOf::Current)?;
        Ok(None)
    }

    /// One RK4 step from (`t`, `self.start`) of `dt` into `self.trial`.
    fn integrate(&mut self, checker: &Checker, t: f64, dt: f64) -> Result<(), String> {
        const NODES: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
        for (k, node) in NODES.iter().enumerate() {
            let scale = node * dt;
            for i in 0..self.x.len() {
                let previous = if k == 0 { 0.0 } else { self.stages[k - 1][i] };
                self.stage_state[i] = self.start[i] + scale * previous;
            }
            self.derivatives(checker, t + scale, k)?;
        }
        let [k1, k2, k3, k4] = &self.stages;
        for i in 0..self.x.len() {
            self.trial[i] = self.start[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        Ok(())
    }

    /// The derivatives at (`t`, `self.stage_state`) into stage `k`.
    fn derivatives(&mut self, checker: &Checker, t: f64, k: usize) -> Result<(), String> {
        self.set_state(checker, t, StateOf::Stage)?;
        let out = &mut self.stages[k];
        // SAFETY: the buffer has one element per state.
        let status =
            unsafe { (self.api.get_derivatives)(self.component, out.as_mut_ptr(), out.len()) };
        checker.check("fmi2GetDerivatives", t, status)
    }

    /// Sets the model's time to `t` and its states to `which`.
    fn set_state(&self, checker: &Checker, t: f64, which: StateOf) -> Result<(), String> {
        let x = match which {
            StateOf::Current => &self.x,
            StateOf::Stage => &self.stage_state,
            StateOf::Trial => &self.trial,
        };
        // SAFETY: the instance is live; the buffer has one element per state.
        checker.check("fmi2SetTime", t, unsafe {
            (self.api.set_time)(self.component, t)
        })?;
        if x.is_empty() {
            return Ok(());
        }
        checker.check("fmi2SetContinuousStates", t, unsafe {
            (self.api.set_continuous_states)(self.component, x.as_ptr(), x.len())
        })
    }

    /// The indicators at (`t`, the trial's states if `trial`, else the
    /// current ones): into `self.z_trial` for a trial, returning whether
    /// one changed sign from `self.z`; else into `self.z`.
    fn indicators_at(&mut self, checker: &Checker, t: f64, trial: bool) -> Result<bool, String> {
        if self.z.is_empty() {
            return Ok(false);
        }
        let which = if trial {
            StateOf::Trial
        } else {
            StateOf::Current
        };
        self.set_state(checker, t, which)?;
        let out = if trial {
            &mut self.z_trial
        } else {
            &mut self.z
        };
        // SAFETY: the buffer has one element per indicator.
        let status =
            unsafe { (self.api.get_event_indicators)(self.component, out.as_mut_ptr(), out.len()) };
        checker.check("fmi2GetEventIndicators", t, status)?;
        Ok(trial && crossed(&self.z, &self.z_trial))
    }

    /// Bisects the step from `t0` (states `self.start`) to `t1`, across
    /// which an indicator changed sign, until the first crossing lies
    /// within [`CROSSING_TOLERANCE_S`] before the far end; moves the model
    /// to that end (time and states) and returns the time.
    fn locate_crossing(&mut self, checker: &Checker, t0: f64, t1: f64) -> Result<f64, String> {
        let (mut before, mut after) = (t0, t1);
        let mut after_state = self.trial.clone();
        while after - before > CROSSING_TOLERANCE_S {
            let middle = before + 0.5 * (after - before);
            if middle <= before || middle >= after {
                break;
            }
            self.integrate(checker, t0, middle - t0)?;
            if self.indicators_at(checker, middle, true)? {
                after = middle;
                after_state.copy_from_slice(&self.trial);
            } else {
                before = middle;
            }
        }
        self.x.copy_from_slice(&after_state);
        self.set_state(checker, after, StateOf::Current)?;
        Ok(after)
    }

    /// `fmi2CompletedIntegratorStep` at `t` (the model at its new states):
    /// what the model asks for now.
    fn completed_step(&mut self, checker: &Checker, t: f64) -> Result<Completed, String> {
        self.set_state(checker, t, StateOf::Current)?;
        let (mut enter, mut terminate) = (FMI2_FALSE, FMI2_FALSE);
        // SAFETY: the instance is live; both flags are written through valid pointers.
        let status = unsafe {
            (self.api.completed_integrator_step)(
                self.component,
                FMI2_TRUE,
                &mut enter,
                &mut terminate,
            )
        };
        checker.check("fmi2CompletedIntegratorStep", t, status)?;
        self.indicators_at(checker, t, false)?;
        Ok(match (terminate != FMI2_FALSE, enter != FMI2_FALSE) {
            (true, _) => Completed::Terminate,
            (false, true) => Completed::Event,
            (false, false) => Completed::Continue,
        })
    }

    /// An event at `t`: event mode, the event iteration, continuous-time
    /// mode, the states read again and the indicators.
    fn event(&mut self, checker: &Checker, t: f64) -> Result<Event, String> {
        // SAFETY: the instance is live.
        checker.check("fmi2EnterEventMode", t, unsafe {
            (self.api.enter_event_mode)(self.component)
        })?;
        let event = self.iterate(checker, t)?;
        if let Event::Terminate = event {
            return Ok(event);
        }
        self.read_states(checker, t)?;
        self.indicators_at(checker, t, false)?;
        Ok(event)
    }

    /// `fmi2NewDiscreteStates` until the model needs no more, then
    /// `fmi2EnterContinuousTimeMode`; keeps the next time event.
    fn iterate(&mut self, checker: &Checker, t: f64) -> Result<Event, String> {
        let mut info = fmi2EventInfo {
            new_discrete_states_needed: FMI2_TRUE,
            ..fmi2EventInfo::default()
        };
        while info.new_discrete_states_needed != FMI2_FALSE {
            // SAFETY: the instance is live; `info` is written through a valid pointer.
            let status = unsafe { (self.api.new_discrete_states)(self.component, &mut info) };
            checker.check("fmi2NewDiscreteStates", t, status)?;
            if info.terminate_simulation != FMI2_FALSE {
                return Ok(Event::Terminate);
            }
        }
        self.next_time_event =
            (info.next_event_time_defined != FMI2_FALSE).then_some(info.next_event_time);
        // SAFETY: the instance is live.
        checker.check("fmi2EnterContinuousTimeMode", t, unsafe {
            (self.api.enter_continuous_time_mode)(self.component)
        })?;
        Ok(Event::Continue)
    }

    /// The model's states at `t` into `self.x`.
    fn read_states(&mut self, checker: &Checker, t: f64) -> Result<(), String> {
        if self.x.is_empty() {
            return Ok(());
        }
        // SAFETY: the buffer has one element per state.
        let status = unsafe {
            (self.api.get_continuous_states)(self.component, self.x.as_mut_ptr(), self.x.len())
        };
        checker.check("fmi2GetContinuousStates", t, status)
    }
}

/// Which states [`Exchange::set_state`] gives the model.
#[derive(Clone, Copy)]
enum StateOf {
    Current,
    Stage,
    Trial,
}

/// Whether an indicator is on another side of zero in `after` than in
/// `before` (the sides z > 0 and z ≤ 0).
fn crossed(before: &[f64], after: &[f64]) -> bool {
    before
        .iter()
        .zip(after)
        .any(|(a, b)| (*a > 0.0) != (*b > 0.0))
}
