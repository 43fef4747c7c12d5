//! From a checked scenario to the components of a run: the one place where
//! scenario kinds are mapped to models' types.

use std::f64::consts::TAU;
use std::sync::Arc;

use models::control::{
    AdaptationGains, Backstepping, BacksteppingGains, ComputedTorque, ComputedTorqueGains,
    DEFAULT_FILTER_RAD_S, GravityCompensation, Neuroadaptive, Pd, PdGains, RbfNetwork, Stateful,
    Trained, planned_augmented_state, train,
};
use models::plant::rapier::{RapierFlexibleJointArm, RapierFlexibleLinkArm};
use models::plant::{ArmGravity, FlexibleJoint, FlexibleJointArm};
use models::port::Layout;
use models::reference::{
    CartesianLine, Profile, Quintic, ReferenceSample, RestToRest, SCurve, Step, Trapezoid,
};
use models::planning::{ArmPlan, Model, Planned};
use models::robot::Robot;
use models::shaping::apply::{
    BoxedProfile, ModifiedZeroTimeDelay, Shaped, ShapedReference, TimeScaled, time_scales,
    zero_time_delay,
};
use models::{Controller, Plant, Reference};

use crate::cosim::{
    ActuatorChannel, Actuators, Clock, Run, SensorChannel, Sensors, reference_layout,
    whole_nanoseconds,
};
use crate::record::topics;
use crate::scenario::{
    BacksteppingSpec, ControllerSpec, ModelErrorSpec, PathSpec, PlantSpec, ReferenceKind,
    ReferenceSpec, Scenario, ShapingMethod, ShapingSpace, plant_joints,
};

/// Default acceleration fraction of trapezoid and S-curve references.
const DEFAULT_ACCEL_FRACTION: f64 = 0.25;
/// Default jerk fraction of S-curve references.
const DEFAULT_JERK_FRACTION: f64 = 0.25;

/// The plant of `spec`, the Spong arm's robot as `error` makes it.
pub fn plant(spec: &PlantSpec, error: Option<&ModelErrorSpec>) -> Box<dyn Plant> {
    match spec {
        PlantSpec::FlexibleJoint(p) => {
            Box::new(FlexibleJoint::new(p.clone()).expect("checked when loaded"))
        }
        PlantSpec::FlexibleJointArm(arm) => Box::new(
            FlexibleJointArm::new(
                &error.map_or_else(|| arm.robot(), |e| e.apply(arm.robot(), arm.tool_m)),
                &arm.initial_q_rad,
            )
            .expect("checked when loaded")
            .with_tool_offset(arm.tool_m),
        ),
        PlantSpec::RapierFlexibleJointArm(arm) => {
            Box::new(RapierFlexibleJointArm::new(&arm.params()).expect("checked when loaded"))
        }
        PlantSpec::RapierFlexibleLinkArm(arm) => {
            Box::new(RapierFlexibleLinkArm::new(arm).expect("checked when loaded"))
        }
        PlantSpec::Fmu(fmu) => Box::new(crate::fmu::FmuPlant::start(fmu)),
    }
}

/// The controller of `scenario`, in its initial state.
pub fn controller(scenario: &Scenario) -> Box<dyn Controller> {
    let joints = plant_joints(&scenario.plant);
    match &scenario.controller {
        ControllerSpec::Pd(pd) => {
            let gains = PdGains {
                kp: pd.kp.for_joints(joints).expect("checked when loaded"),
                kd: pd.kd.for_joints(joints).expect("checked when loaded"),
            };
            let gravity = pd
                .gravity_compensation
                .then(|| nominal_gravity(&scenario.plant).expect("checked when loaded"));
            Box::new(Stateful::new(Pd::new(gains, gravity)))
        }
        ControllerSpec::ComputedTorque(ct) => {
            let gains = ComputedTorqueGains {
                kp: ct.kp.for_joints(joints).expect("checked when loaded"),
                kd: ct.kd.for_joints(joints).expect("checked when loaded"),
            };
            Box::new(Stateful::new(ComputedTorque::new(
                nominal_arm(&scenario.plant),
                gains,
            )))
        }
        ControllerSpec::Backstepping(b) => {
            Box::new(Stateful::new(backstepping(b, nominal_arm(&scenario.plant))))
        }
        ControllerSpec::Neuroadaptive(b) => {
            let a = b.adaptation.as_ref().expect("checked when loaded");
            let gains = AdaptationGains {
                kappa1: a.kappa1.for_joints(joints).expect("checked when loaded"),
                kappa2: a.kappa2.for_joints(joints).expect("checked when loaded"),
                f1: a.f1,
                f2: a.f2,
                gamma1: a.gamma1,
                gamma2: a.gamma2,
                filter_rad_s: a.filter_rad_s.unwrap_or(DEFAULT_FILTER_RAD_S),
            };
            Box::new(Stateful::new(Neuroadaptive::new(
                backstepping(b, nominal_arm(&scenario.plant)),
                network(scenario).expect("checked when loaded"),
                gains,
            )))
        }
    }
}

/// The nominal model of the plant's arm, which the model-based laws
/// invert (a `[model_error]` changes the plant, not this).
fn nominal_arm(plant: &PlantSpec) -> Robot {
    plant.nominal_robot().expect("checked when loaded")
}

/// The backstepping law of `spec` on `model`.
fn backstepping(spec: &BacksteppingSpec, model: Robot) -> Backstepping {
    let joints = model.dof();
    let gain = |g: &crate::scenario::PerJoint| g.for_joints(joints).expect("checked when loaded");
    let gains = BacksteppingGains {
        lambda: gain(&spec.lambda),
        kr: gain(&spec.kr),
        kz: gain(&spec.kz),
        ks: gain(&spec.ks),
    };
    Backstepping::new(model, gains)
}

/// The RBF units of a neuroadaptive `scenario`: read from its network
/// file, or placed by the initial training stage (seed §2.3) along the
/// augmented state the nominal arm would have following the reference
/// exactly ([`planned_augmented_state`]), sampled at the controller's rate.
pub fn network(scenario: &Scenario) -> Result<RbfNetwork, String> {
    let ControllerSpec::Neuroadaptive(spec) = &scenario.controller else {
        return Err("not a neuroadaptive controller".into());
    };
    let spec = spec.network.clone().unwrap_or_default();
    let model = nominal_arm(&scenario.plant);
    let n = model.dof();
    let network = match &spec.file {
        Some(path) => read_network(path)?,
        None => {
            let clock = clock(scenario);
            let reference = reference(scenario);
            let period_ns = clock.step_ns * clock.controller_every;
            let mut sample = ReferenceSample::zeros(n);
            let samples: Vec<Vec<f64>> = (0..=clock.duration_ns / period_ns)
                .map(|k| {
                    reference.sample(crate::cosim::seconds(k * period_ns), &mut sample);
                    let mut x = vec![0.0; 7 * n];
                    planned_augmented_state(&model, &sample, &mut x);
                    x
                })
                .collect();
            train(&samples, n, &spec.training())
                .map_err(|e| e.to_string())?
                .network
        }
    };
    if network.input_dim() != 7 * n {
        return Err(format!(
            "the network takes {} numbers, but the augmented state X of this {n}-joint arm has {}",
            network.input_dim(),
            7 * n
        ));
    }
    Ok(network)
}

/// The network of a file `scenario train` wrote.
pub fn read_network(path: &std::path::Path) -> Result<RbfNetwork, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str::<Trained>(&text)
        .map(|trained| trained.network)
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// The gravity model a controller compensates with: the plant's nominal
/// robot ([`PlantSpec::nominal_robot`]); `None` for a plant without one
/// (the flexible-link arm).
pub fn nominal_gravity(plant: &PlantSpec) -> Option<GravityCompensation> {
    if let PlantSpec::FlexibleJoint(p) = plant {
        return Some(GravityCompensation {
            stiffness_nm_per_rad: vec![p.stiffness_nm_per_rad],
            gravity: Arc::new(p.clone()),
        });
    }
    let robot = plant.nominal_robot()?;
    Some(GravityCompensation {
        stiffness_nm_per_rad: robot.joints.iter().map(|j| j.drive.stiffness_nm_per_rad).collect(),
        gravity: Arc::new(ArmGravity::new(robot)),
    })
}

/// The unshaped profile of `spec`.
fn profile(spec: &ReferenceSpec) -> BoxedProfile {
    let duration = spec.duration_s.unwrap_or(0.0);
    let accel = spec.accel_fraction.unwrap_or(DEFAULT_ACCEL_FRACTION);
    match spec.kind {
        ReferenceKind::Step => Box::new(Step),
        ReferenceKind::Trapezoid => Box::new(Trapezoid::new(duration, accel)),
        ReferenceKind::SCurve => {
            let jerk = spec.jerk_fraction.unwrap_or(DEFAULT_JERK_FRACTION);
            Box::new(SCurve::new(duration, accel, jerk))
        }
        ReferenceKind::Quintic => Box::new(Quintic::new(duration)),
        ReferenceKind::Planned => unreachable!("a planned reference has no profile"),
    }
}

/// The profile of `spec`, shaped as its `[reference.shaper]` says when
/// the shaper acts on the profile (a joint motion, or the arc length of a
/// path); for joint-space shaping of a path, only the time scaling.
pub fn shaped_profile(spec: &ReferenceSpec) -> Result<BoxedProfile, String> {
    let base = profile(spec);
    let Some(shaping) = &spec.shaper else {
        return Ok(base);
    };
    let shaper = shaping.design().map_err(|e| e.to_string())?;
    let (delay, duration) = (shaper.delay_s(), base.duration_s());
    let too_long =
        || format!("the shaper's delay {delay:.4} s is not shorter than the motion's {duration} s");
    if shaping.space == ShapingSpace::Joints {
        let (alpha, _) = time_scales(duration, delay);
        return Ok(match shaping.method {
            ShapingMethod::ZeroTimeDelay if alpha <= 0.0 => return Err(too_long()),
            ShapingMethod::ZeroTimeDelay => Box::new(TimeScaled::new(base, alpha)),
            _ => base,
        });
    }
    Ok(match shaping.method {
        ShapingMethod::Plain => Box::new(Shaped::new(base, shaper)),
        ShapingMethod::ZeroTimeDelay => {
            Box::new(zero_time_delay(base, shaper).ok_or_else(too_long)?)
        }
        ShapingMethod::ModifiedZeroTimeDelay => {
            Box::new(ModifiedZeroTimeDelay::new(base, &shaper, shaping.mode()))
        }
    })
}

/// When the reference of `spec` would end without shaping (s).
pub fn unshaped_end_s(spec: &ReferenceSpec) -> f64 {
    match &spec.planned {
        Some(plan) => spec.start_s + plan.planned().solution.tf_s,
        None => spec.start_s + profile(spec).duration_s(),
    }
}

/// The Cartesian line of `path` for the arm of `plant`, timed by `profile`.
pub fn line(
    plant: &PlantSpec,
    path: &PathSpec,
    start_s: f64,
    profile: BoxedProfile,
) -> Result<CartesianLine<BoxedProfile>, String> {
    let Some(arm) = plant.arm() else {
        return Err("a Cartesian path needs an arm plant".into());
    };
    let from_m = path.start_m(&arm);
    let line = CartesianLine::new(
        arm.robot(),
        arm.tool_m,
        from_m,
        path.to_m,
        start_s,
        profile,
        &arm.initial_q_rad,
    )
    .ok_or_else(|| {
        format!(
            "the arm cannot reach {from_m:?} from its initial angles"
        )
    })?;
    match line.unreachable_at(200) {
        Some(s) => Err(format!(
            "the line leaves the arm's reach at normalized arc length {s:.3}"
        )),
        None => Ok(line),
    }
}

/// The reference of `scenario`.
pub fn reference(scenario: &Scenario) -> Box<dyn Reference> {
    let spec = &scenario.reference;
    if let Some(plan) = &spec.planned {
        return Box::new(PlannedReference {
            plan: plan.clone(),
            start_s: spec.start_s,
        });
    }
    let profile = shaped_profile(spec).expect("checked when loaded");
    let Some(path) = &spec.path else {
        let (from, to) = (
            spec.from.clone().unwrap_or_default(),
            spec.to.clone().unwrap_or_default(),
        );
        return Box::new(RestToRest::new(from, to, spec.start_s, profile));
    };
    let line = line(&scenario.plant, path, spec.start_s, profile).expect("checked when loaded");
    match spec
        .shaper
        .as_ref()
        .filter(|s| s.space == ShapingSpace::Joints)
    {
        Some(shaping) => Box::new(ShapedReference::new(
            line,
            shaping.design().expect("checked when loaded"),
        )),
        None => Box::new(line),
    }
}

/// A planned reference: the plan's joint motion from `start_s`, the plan
/// solved when the motion is first asked for (checking a scenario needs
/// only its dimension).
struct PlannedReference {
    plan: Arc<ArmPlan>,
    start_s: f64,
}

impl Reference for PlannedReference {
    fn dim(&self) -> usize {
        self.plan.problem().model.dof()
    }

    fn sample(&self, t_s: f64, out: &mut ReferenceSample) {
        self.plan
            .planned()
            .trajectory
            .sample(t_s - self.start_s, out);
    }

    fn start_s(&self) -> f64 {
        self.start_s
    }

    fn end_s(&self) -> f64 {
        self.start_s + self.plan.planned().trajectory.duration_s()
    }
}

/// A plan's summary: `{"tf_s", "iterations", "solve_time_s",
/// "max_violation", "status"}` with the violations at and between the knots
/// (`"violation_at_knots"`, `"violation_between_knots"`, each a fraction of
/// its constraint's scale), what `scenario plan --json` prints and a run's
/// metadata records.
pub fn plan_summary(planned: &Planned) -> serde_json::Value {
    let r = &planned.solution.report;
    serde_json::json!({
        "tf_s": planned.solution.tf_s,
        "iterations": r.iterations,
        "solve_time_s": r.solve_time_s,
        "max_violation": r.max_violation(),
        "violation_at_knots": r.at_knots.max(),
        "violation_between_knots": r.between_knots.max(),
        "status": r.status.as_str(),
    })
}

/// The sensors of `scenario` for plant outputs `outputs`: the encoder on
/// every angle (rad) element, the velocity sensor on every rad/s element.
pub fn sensors(scenario: &Scenario, outputs: &Layout) -> Sensors {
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
pub fn actuators(scenario: &Scenario, command: &Layout) -> Actuators {
    let a = &scenario.actuators;
    let mut channels = Vec::new();
    let mut names = Vec::new();
    for port in command.ports() {
        let per_joint = |v: &Option<crate::scenario::PerJoint>| {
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

/// The clock of `scenario`.
pub fn clock(scenario: &Scenario) -> Clock {
    let t = &scenario.timing;
    let step_ns = whole_nanoseconds(t.step_s).expect("checked when loaded");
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

/// Every component of a run of `scenario`.
pub fn run(scenario: &Scenario) -> Run {
    let plant = plant(&scenario.plant, scenario.model_error.as_ref());
    let controller = controller(scenario);
    let sensors = sensors(scenario, plant.outputs());
    let actuators = actuators(scenario, controller.command_layout());
    Run {
        clock: clock(scenario),
        reference: reference(scenario),
        plant,
        controller,
        sensors,
        actuators,
        max_abs_output: scenario.limits.max_abs_output,
    }
}

/// The layouts of the per-tick topics of a run of `scenario`, in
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

/// The per-tick topics of a run of `scenario` with their layouts.
pub fn recorded_ports(scenario: &Scenario) -> Vec<(&'static str, Layout)> {
    topics::FRAME
        .into_iter()
        .zip(recorded_layouts(&run(scenario)))
        .collect()
}
