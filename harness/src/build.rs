//! From a checked scenario to a run, once: the one fallible build.
//!
//! [`build`] makes every component of a run — plant, controller, reference,
//! sensors, actuators, clock — and what it is scored on. Whatever needs a
//! model, a network, an FMU or a plan to be found wrong is found here, as a
//! [`Problem`] at the field of the file that caused it; validation
//! ([`crate::scenario`]) has already checked types, ranges and units. The
//! FMU is started once, the RBF units placed once, the plan built once.

mod controller;
mod model;
mod plant;
mod reference;

use std::f64::consts::TAU;
use std::sync::Arc;

use models::planning::ArmPlan;
use models::port::Layout;

use crate::cosim::{
    ActuatorChannel, Actuators, Clock, Run, SensorChannel, Sensors, reference_layout,
    whole_nanoseconds,
};
use crate::record::{SignalPath, topics};
use crate::scenario::{PerJoint, Problem, Scenario};
use crate::scoring::ScoringPlan;

pub use model::{ArmModel, arm_model, required_arm_model};
pub use plant::model_plant;
pub use reference::{arm_plan, plan_summary};

/// A run built from a scenario, with what it is scored on.
pub struct Built {
    /// The components the master steps.
    pub run: Run,
    /// Which recorded signals are scored, against what.
    pub scoring: ScoringPlan,
    /// The plan of a `planned` reference.
    pub plan: Option<Arc<ArmPlan>>,
}

/// Every component of a run of `scenario`, or the problems found making
/// them: the plant first, then the reference on it, then the controller
/// for both (a neuroadaptive controller places its units along the
/// reference), then what is scored; what depends on a component that
/// failed is not tried.
pub fn build(scenario: &Scenario) -> Result<Built, Vec<Problem>> {
    let plant = plant::plant(scenario)?;
    let (reference, plan) = reference::reference(scenario)?;
    let controller = controller::controller(scenario, plant.as_ref(), reference.as_ref())?;
    let sensors = sensors(scenario, plant.outputs());
    let actuators = actuators(scenario, controller.command_layout());
    let run = Run {
        clock: clock(scenario),
        reference,
        plant,
        controller,
        sensors,
        actuators,
        max_abs_output: scenario.limits.max_abs_output,
    };
    let unshaped_end_s = reference::unshaped_end_s(scenario, plan.as_deref());
    let scoring = scoring(scenario, &run, unshaped_end_s)?;
    Ok(Built { run, scoring, plan })
}

/// The scoring plan of `run`, its paths checked against the recorded
/// signal groups.
fn scoring(
    scenario: &Scenario,
    run: &Run,
    unshaped_end_s: f64,
) -> Result<ScoringPlan, Vec<Problem>> {
    let groups: Vec<(&str, Layout)> = topics::FRAME
        .into_iter()
        .zip(recorded_layouts(run))
        .collect();
    let recorded = |field: &str, path: &str| {
        SignalPath::parse(path)
            .and_then(|p| p.check(&groups).map(|()| p))
            .map_err(|message| Problem {
                path: format!("score.{field}"),
                message,
                allowed: "GROUP.PORT[INDEX] of a recorded signal group, e.g. \"/tick.plant.q[0]\""
                    .into(),
            })
    };
    let signal = recorded("signal", &scenario.score.signal);
    let target = match &scenario.score.target {
        Some(crate::scenario::Target::Signal(path)) => recorded("target", path).map(Some),
        _ => Ok(None),
    };
    match (signal, target) {
        (Ok(signal), Ok(_)) => {
            let unit = groups
                .iter()
                .find(|(group, _)| *group == signal.group)
                .and_then(|(_, layout)| layout.port(&signal.port))
                .map_or("", |port| port.unit);
            Ok(ScoringPlan::of(
                scenario,
                run,
                &signal,
                unit,
                unshaped_end_s,
            ))
        }
        (s, t) => Err([s.err(), t.err()].into_iter().flatten().collect()),
    }
}

/// The sensors of `scenario` for plant outputs `outputs`: the encoder on
/// every angle (rad) element, the velocity sensor on every rad/s element.
fn sensors(scenario: &Scenario, outputs: &Layout) -> Sensors {
    let s = &scenario.sensors;
    let mut channels = Vec::with_capacity(outputs.len());
    for port in outputs.ports() {
        let channel = match port.unit {
            "rad" => s.encoder.as_ref().map(|e| SensorChannel {
                quantum: e.counts_per_rev.map(|c| TAU / f64::from(c)),
                noise_std: e.noise_std_rad,
                delay_steps: e.delay_steps as usize,
            }),
            "rad/s" => s.velocity.as_ref().map(|v| SensorChannel {
                quantum: None,
                noise_std: v.noise_std_rad_per_s,
                delay_steps: v.delay_steps as usize,
            }),
            _ => None,
        };
        channels.extend(std::iter::repeat_n(channel.unwrap_or_default(), port.len));
    }
    Sensors::new(channels, scenario.seed)
}

/// The actuators of `scenario` for command ports `command`: the torque
/// limits on every N·m element, joint by joint.
fn actuators(scenario: &Scenario, command: &Layout) -> Actuators {
    let a = &scenario.actuators;
    let mut channels = Vec::new();
    let mut names = Vec::new();
    for port in command.ports() {
        let per_joint = |v: &Option<PerJoint>| {
            v.as_ref()
                .filter(|_| port.unit == "N·m")
                .and_then(|v| v.for_joints(port.len))
        };
        let (limit, rate) = (
            per_joint(&a.torque_limit_nm),
            per_joint(&a.torque_rate_limit_nm_per_s),
        );
        for i in 0..port.len {
            channels.push(ActuatorChannel {
                limit: limit.as_ref().map(|l| l[i]),
                rate_limit: rate.as_ref().map(|r| r[i]),
            });
            names.push(format!("{}[{i}]", port.name));
        }
    }
    Actuators::new(channels, names)
}

/// The clock of `scenario`, whose step, period and duration validation
/// has checked to be whole nanoseconds that fit the clock.
pub fn clock(scenario: &Scenario) -> Clock {
    let t = &scenario.timing;
    let step_ns = whole_nanoseconds(t.step_s).unwrap_or(1);
    let period_ns = t
        .controller_period_s
        .map_or(step_ns, |p| (p * 1e9).round() as u64);
    Clock {
        step_ns,
        duration_ns: (scenario.duration_s * 1e9).round() as u64,
        plant_substeps: t.plant_substeps,
        controller_every: (period_ns / step_ns).max(1),
        computation_delay: t.computation_delay,
    }
}

/// The layouts of the signal groups of `run`, in
/// [`crate::cosim::Frame`]'s order.
pub fn recorded_layouts(run: &Run) -> [Layout; 6] {
    let outputs = run.plant.outputs().clone();
    let command = run.controller.command_layout().clone();
    [
        reference_layout(run.reference.dim()),
        outputs.clone(),
        outputs,
        command.clone(),
        command,
        run.controller.internal_layout().clone(),
    ]
}
