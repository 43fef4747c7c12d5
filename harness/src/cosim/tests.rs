//! The master's step order, checked with components that show it.

use models::ControlInput;
use models::control::{ControlError, ControlLaw, LawPorts, Stateful};
use models::plant::PlantError;
use models::reference::{RestToRest, Step};

use super::*;

/// ẋ = u: the plant whose state shows exactly what it was driven with;
/// it ends the simulation itself at `end_s`, as an FMU with a stop time
/// of its own does.
struct Integrator {
    x: f64,
    t_s: f64,
    end_s: f64,
    inputs: Layout,
    outputs: Layout,
}

impl Integrator {
    fn new() -> Self {
        Integrator {
            x: 0.0,
            t_s: 0.0,
            end_s: f64::INFINITY,
            inputs: Layout::new(vec![Port::new("tau", "N·m", 1, "")]),
            outputs: Layout::new(vec![Port::new("q", "rad", 1, "")]),
        }
    }
}

impl Plant for Integrator {
    fn inputs(&self) -> &Layout {
        &self.inputs
    }
    fn outputs(&self) -> &Layout {
        &self.outputs
    }
    fn step(&mut self, input: &[f64], dt_s: f64) -> Result<(), PlantError> {
        let to_s = (self.t_s + dt_s).min(self.end_s);
        self.x += input[0] * (to_s - self.t_s);
        self.t_s = to_s;
        if to_s < self.end_s - 1e-12 {
            return Ok(());
        }
        Err(PlantError::Ended {
            t_s: to_s,
            reason: "the integrator ended the simulation".into(),
        })
    }
    fn output(&self, out: &mut [f64]) {
        out[0] = self.x;
    }
}

/// Commands the number of its own samples so far: 1, 2, 3, …
struct Counter(LawPorts);

impl ControlLaw for Counter {
    type State = f64;
    fn initial_state(&self) -> f64 {
        0.0
    }
    fn ports(&self) -> &LawPorts {
        &self.0
    }
    fn update(
        &self,
        n: &mut f64,
        input: &ControlInput,
        u: &mut [f64],
        internal: &mut [f64],
    ) -> Result<(), ControlError> {
        *n += 1.0;
        u[0] = *n;
        internal[0] = input.t_s;
        Ok(())
    }
}

/// Records every frame's time, held command and controller sample time.
#[derive(Default)]
struct Log {
    t_ns: Vec<u64>,
    held: Vec<f64>,
    sampled_at: Vec<f64>,
    q: Vec<f64>,
    events: Vec<(u64, String)>,
}

impl Observer for Log {
    fn frame(&mut self, f: &Frame) -> Result<(), String> {
        self.t_ns.push(f.t_ns);
        self.held.push(f.command.values()[0]);
        self.sampled_at.push(f.internal.values()[0]);
        self.q.push(f.plant.values()[0]);
        Ok(())
    }
    fn event(&mut self, t_ns: u64, _level: Level, message: &str) -> Result<(), String> {
        self.events.push((t_ns, message.to_string()));
        Ok(())
    }
}

/// The integrator under the counter, the reference stepping at 2 ms.
fn integrator_run(clock: Clock, max_abs_output: f64) -> Run {
    Run {
        clock,
        plant: Box::new(Integrator::new()),
        controller: Box::new(Stateful::new(Counter(LawPorts::motor_torque(
            &["q"],
            1,
            vec![Port::new("t", "s", 1, "")],
        )))),
        reference: Box::new(RestToRest::new(vec![0.0], vec![1.0], 0.002, Step)),
        sensors: Sensors::new(vec![SensorChannel::default()], 0),
        actuators: Actuators::new(vec![ActuatorChannel::default()], vec!["tau[0]".into()]),
        max_abs_output,
    }
}

/// Six 1 ms ticks of the integrator run.
fn run(controller_every: u64, computation_delay: bool, plant_substeps: u32) -> (Outcome, Log) {
    run_ending(
        controller_every,
        computation_delay,
        plant_substeps,
        f64::INFINITY,
    )
}

/// [`run`], the integrator ending the simulation at `end_s`.
fn run_ending(
    controller_every: u64,
    computation_delay: bool,
    plant_substeps: u32,
    end_s: f64,
) -> (Outcome, Log) {
    let clock = Clock {
        step_ns: 1_000_000,
        duration_ns: 6_000_000,
        plant_substeps,
        controller_every,
        computation_delay,
    };
    let mut run = integrator_run(clock, 1e9);
    let mut plant = Integrator::new();
    plant.end_s = end_s;
    run.plant = Box::new(plant);
    let mut log = Log::default();
    let outcome = simulate(&mut run, &mut log);
    (outcome, log)
}

#[test]
fn a_plant_that_ends_the_simulation_at_a_tick_ends_the_run_once_that_tick_is_recorded() {
    let (outcome, log) = run_ending(1, false, 2, 0.003);
    let Outcome::Ended { t_s, reason } = &outcome else {
        panic!("{outcome:?}")
    };
    assert_eq!(*t_s, 0.003);
    assert!(
        reason.contains("ended the simulation at t = 0.003 s"),
        "{reason}"
    );
    assert_eq!(outcome.status(), "completed");
    assert_eq!(outcome.failure(), None);
    assert_eq!(log.t_ns, [0, 1, 2, 3].map(|k| k * 1_000_000));
    assert_eq!(log.events.last().unwrap().0, 3_000_000);
    assert!(
        log.events
            .last()
            .unwrap()
            .1
            .starts_with("run ended by the plant")
    );
}

#[test]
fn a_plant_that_ends_the_simulation_between_ticks_ends_the_run_at_the_last_tick() {
    let (outcome, log) = run_ending(1, false, 1, 0.0025);
    let Outcome::Ended { t_s, reason } = &outcome else {
        panic!("{outcome:?}")
    };
    assert_eq!(*t_s, 0.002);
    assert!(
        reason.contains("at t = 0.0025 s")
            && reason.contains("inside the step after the last tick recorded (t = 0.002 s)"),
        "{reason}"
    );
    assert_eq!(log.t_ns, [0, 1, 2].map(|k| k * 1_000_000));
}

#[test]
fn ticks_are_whole_steps_from_zero_to_the_duration() {
    let (outcome, log) = run(1, false, 1);
    assert_eq!(outcome, Outcome::Completed);
    assert_eq!(log.t_ns, [0, 1, 2, 3, 4, 5, 6].map(|k| k * 1_000_000));
}

#[test]
fn the_controller_runs_every_kth_tick_and_its_command_is_held() {
    let (_, log) = run(3, false, 1);
    assert_eq!(log.held, [1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 3.0]);
    assert_eq!(log.sampled_at, [0.0, 0.0, 0.0, 0.003, 0.003, 0.003, 0.006]);
}

#[test]
fn a_computation_delay_applies_each_command_one_period_late() {
    let (_, log) = run(2, true, 1);
    assert_eq!(log.held, [0.0, 0.0, 1.0, 1.0, 2.0, 2.0, 3.0]);
}

#[test]
fn the_plant_integrates_the_held_command_over_its_substeps() {
    // ẋ = u with u = 1, 1, 2, 2, 3, 3 per 1 ms tick: x(t_j) = Σ u·h.
    let (_, one) = run(2, false, 1);
    let (_, four) = run(2, false, 4);
    let expected = [0.0, 1.0, 2.0, 4.0, 6.0, 9.0, 12.0].map(|x| x * 1e-3);
    for (q, e) in one.q.iter().zip(expected) {
        assert!((q - e).abs() < 1e-15, "{:?}", one.q);
    }
    for (a, b) in one.q.iter().zip(&four.q) {
        assert!((a - b).abs() < 1e-15);
    }
}

#[test]
fn motion_events_fall_on_the_tick_that_reaches_them() {
    let (_, log) = run(1, false, 1);
    let at = |what: &str| log.events.iter().find(|(_, m)| m == what).map(|(t, _)| *t);
    assert_eq!(at("start"), Some(0));
    assert_eq!(at("motion start"), Some(2_000_000));
    assert_eq!(at("motion end"), Some(2_000_000));
}

#[test]
fn divergence_fails_the_run_at_the_tick_it_is_seen() {
    let clock = Clock {
        step_ns: 1_000_000,
        duration_ns: 1_000_000_000,
        plant_substeps: 1,
        controller_every: 1,
        computation_delay: false,
    };
    let mut r = integrator_run(clock, 0.008);
    let mut log = Log::default();
    // u = j + 1 at tick j: x(t_j) = Σ_{i<j} (i+1)·1e-3 = j(j+1)/2·1e-3, which
    // passes 0.008 first at j = 4 (0.006, then 0.010).
    let outcome = simulate(&mut r, &mut log);
    match outcome {
        Outcome::Failed { t_s, reason } => {
            assert_eq!(t_s, 0.004);
            assert!(
                reason.contains("diverged") && reason.contains("q[0]"),
                "{reason}"
            );
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        log.t_ns.len(),
        4,
        "every tick before the failure is observed"
    );
    assert!(log.events.last().unwrap().1.starts_with("run failed"));
}
