//! The controller of a scenario, with the model it compensates or inverts.

use std::sync::Arc;

use models::control::{
    AdaptationGains, Backstepping, BacksteppingGains, ComputedTorque, ComputedTorqueGains,
    DEFAULT_FILTER_RAD_S, GravityCompensation, Neuroadaptive, OpenLoop, Pd, PdGains, RbfNetwork,
    Stateful, Trained, planned_augmented_state, train,
};
use models::plant::ArmGravity;
use models::port::Layout;
use models::reference::ReferenceError;
use models::robot::Robot;
use models::{Controller, Plant, Reference, ReferenceSample};

use super::clock;
use super::model::required_arm_model;
use crate::scenario::{
    BacksteppingSpec, ControllerSpec, NetworkSpec, PerJoint, PlantSpec, Problem, Scenario,
};

/// The most samples of the reference the initial training stage takes.
const MAX_TRAINING_SAMPLES: u64 = 1_000_000;

/// The controller of `scenario` in its initial state, for `plant`
/// following `reference`: it measures outputs the plant has and commands
/// the plant's inputs, all of them.
pub(super) fn controller(
    scenario: &Scenario,
    plant: &dyn Plant,
    reference: &dyn Reference,
) -> Result<Box<dyn Controller>, Vec<Problem>> {
    let joints = scenario.plant.joints();
    let gains =
        |name: &str, value: &PerJoint| per_joint(&format!("controller.{name}"), value, joints);
    let controller: Box<dyn Controller> = match &scenario.controller {
        ControllerSpec::Pd(pd) => {
            let gains = PdGains {
                kp: gains("kp", &pd.kp)?,
                kd: gains("kd", &pd.kd)?,
            };
            let gravity = match pd.gravity_compensation {
                false => None,
                true => Some(gravity_model(scenario)?),
            };
            Box::new(Stateful::new(Pd::new(gains, gravity)))
        }
        ControllerSpec::ComputedTorque(ct) => {
            let gains = ComputedTorqueGains {
                kp: gains("kp", &ct.kp)?,
                kd: gains("kd", &ct.kd)?,
            };
            Box::new(Stateful::new(ComputedTorque::new(
                inverted_arm(scenario)?,
                gains,
            )))
        }
        ControllerSpec::Backstepping(b) => {
            Box::new(Stateful::new(backstepping(b, inverted_arm(scenario)?)?))
        }
        ControllerSpec::Neuroadaptive(b) => {
            let model = inverted_arm(scenario)?;
            let missing = |table: &str| {
                vec![Problem::new(
                    "controller",
                    format!("missing table `[controller.{table}]`"),
                    "kappa1, kappa2, f1, f2, gamma1, gamma2",
                )]
            };
            let a = b.adaptation.as_ref().ok_or_else(|| missing("adaptation"))?;
            let gains = AdaptationGains {
                kappa1: per_joint("controller.adaptation.kappa1", &a.kappa1, joints)?,
                kappa2: per_joint("controller.adaptation.kappa2", &a.kappa2, joints)?,
                f1: a.f1,
                f2: a.f2,
                gamma1: a.gamma1,
                gamma2: a.gamma2,
                filter_rad_s: a.filter_rad_s.unwrap_or(DEFAULT_FILTER_RAD_S),
            };
            let network =
                network(scenario, b.network.as_ref(), &model, reference).map_err(|message| {
                    vec![Problem::new(
                        "controller.network",
                        message,
                        "a network file of `scenario train` for this arm, or settings to place one \
                     along the reference",
                    )]
                })?;
            Box::new(Stateful::new(Neuroadaptive::new(
                backstepping(b, model)?,
                network,
                gains,
            )))
        }
        ControllerSpec::None(_) => Box::new(Stateful::new(OpenLoop::new())),
    };
    measured(
        controller.required_measurements(),
        plant.outputs(),
        joints,
        &scenario.plant,
    )?;
    commanded(controller.command_layout(), plant.inputs())?;
    Ok(controller)
}

/// The controller's command ports are the plant's inputs, port for port
/// (names and sizes).
fn commanded(command: &Layout, inputs: &Layout) -> Result<(), Vec<Problem>> {
    let shape = |layout: &Layout| -> Vec<(&str, usize)> {
        layout.ports().iter().map(|p| (p.name, p.len)).collect()
    };
    if shape(command) == shape(inputs) {
        return Ok(());
    }
    let names = |layout: &Layout| {
        let ports: Vec<String> = layout
            .ports()
            .iter()
            .map(|p| format!("{}[{}]", p.name, p.len))
            .collect();
        match ports.is_empty() {
            true => "none".to_string(),
            false => ports.join(", "),
        }
    };
    let allowed = match command.ports().is_empty() {
        true => "no inputs: an open loop commands nothing (remove `inputs`)".to_string(),
        false => format!("the ports the controller commands: {}", names(command)),
    };
    Err(vec![Problem::new(
        "plant.inputs",
        format!(
            "the plant's inputs are {}, the controller commands {}",
            names(inputs),
            names(command)
        ),
        allowed,
    )])
}

/// Every port the controller measures is a plant output of one element
/// per joint.
fn measured(
    required: &[&str],
    outputs: &Layout,
    joints: usize,
    plant: &PlantSpec,
) -> Result<(), Vec<Problem>> {
    let fmu = matches!(plant, PlantSpec::Fmu(_));
    let problems: Vec<Problem> = required
        .iter()
        .filter_map(
            |port| match outputs.ports().iter().find(|p| p.name == *port) {
                Some(p) if p.len == joints => None,
                Some(p) => Some(Problem::new(
                    if fmu {
                        format!("plant.outputs.{port}")
                    } else {
                        "controller.kind".into()
                    },
                    format!("{} variables for {joints} joint(s)", p.len),
                    format!("one plant output per joint ({joints})"),
                )),
                None if fmu => Some(Problem::new(
                    "plant.outputs",
                    format!("no `{port}`, which the controller measures"),
                    format!("`{port} = [\"<FMU output>\", …]`, one per joint"),
                )),
                None => Some(Problem::new(
                    "controller.kind",
                    format!("the plant has no output `{port}`, which the controller measures"),
                    "a controller that measures what this plant outputs",
                )),
            },
        )
        .collect();
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems)
    }
}

/// The values of a per-joint setting at `path` for `joints` joints.
fn per_joint(path: &str, value: &PerJoint, joints: usize) -> Result<Vec<f64>, Vec<Problem>> {
    value.for_joints(joints).ok_or_else(|| {
        vec![Problem::new(
            path,
            format!("{} values for {joints} joint(s)", value.0.len()),
            format!("one number, or an array of {joints}"),
        )]
    })
}

/// The arm model the model-based laws invert ([`required_arm_model`]; a
/// `[model_error]` changes the plant, not this).
fn inverted_arm(scenario: &Scenario) -> Result<Robot, Vec<Problem>> {
    required_arm_model(
        scenario,
        "controller.kind",
        "this controller inverts an arm model",
    )
    .map(|model| model.robot)
    .map_err(|p| vec![p])
}

/// The backstepping law of `spec` on `model`.
fn backstepping(spec: &BacksteppingSpec, model: Robot) -> Result<Backstepping, Vec<Problem>> {
    let joints = model.dof();
    let gain = |name: &str, g: &PerJoint| per_joint(&format!("controller.{name}"), g, joints);
    let gains = BacksteppingGains {
        lambda: gain("lambda", &spec.lambda)?,
        kr: gain("kr", &spec.kr)?,
        kz: gain("kz", &spec.kz)?,
        ks: gain("ks", &spec.ks)?,
    };
    Ok(Backstepping::new(model, gains))
}

/// The RBF units of a neuroadaptive controller on `model`: read from the
/// network file, or placed by the initial training stage (seed §2.3) along
/// the augmented state the nominal arm would have following `reference`
/// exactly ([`planned_augmented_state`]), sampled at the controller's rate.
fn network(
    scenario: &Scenario,
    spec: Option<&NetworkSpec>,
    model: &Robot,
    reference: &dyn Reference,
) -> Result<RbfNetwork, String> {
    let spec = spec.cloned().unwrap_or_default();
    let n = model.dof();
    let network = match &spec.file {
        Some(path) => read_network(path)?,
        None => {
            let clock = clock(scenario);
            let period_ns = clock.step_ns * clock.controller_every;
            let count = clock.duration_ns / period_ns + 1;
            if count > MAX_TRAINING_SAMPLES {
                return Err(format!(
                    "placing the units samples the reference {count} times at the controller's \
                     rate, more than the {MAX_TRAINING_SAMPLES} allowed: give a network file, or \
                     run for less long"
                ));
            }
            let mut sample = ReferenceSample::zeros(n);
            let samples = (0..=clock.duration_ns / period_ns)
                .map(|k| {
                    reference.sample(crate::cosim::seconds(k * period_ns), &mut sample)?;
                    let mut x = vec![0.0; 7 * n];
                    planned_augmented_state(model, &sample, &mut x);
                    Ok(x)
                })
                .collect::<Result<Vec<Vec<f64>>, ReferenceError>>()
                .map_err(|e| format!("placing the units along the reference: {e}"))?;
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
fn read_network(path: &std::path::Path) -> Result<RbfNetwork, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str::<Trained>(&text)
        .map(|trained| trained.network)
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// The gravity model a controller compensates with: the single joint's
/// own (plant kind `flexible_joint`, no `[model]`), else the arm model's
/// ([`required_arm_model`]).
fn gravity_model(scenario: &Scenario) -> Result<GravityCompensation, Vec<Problem>> {
    if let (PlantSpec::FlexibleJoint(p), None) = (&scenario.plant, &scenario.model) {
        return Ok(GravityCompensation {
            stiffness_nm_per_rad: vec![p.stiffness_nm_per_rad],
            gravity: Arc::new(p.clone()),
        });
    }
    let robot = required_arm_model(
        scenario,
        "controller.gravity_compensation",
        "compensating gravity needs an arm model",
    )
    .map_err(|p| vec![p])?
    .robot;
    Ok(GravityCompensation {
        stiffness_nm_per_rad: robot
            .joints
            .iter()
            .map(|j| j.drive.stiffness_nm_per_rad)
            .collect(),
        gravity: Arc::new(ArmGravity::new(robot)),
    })
}
