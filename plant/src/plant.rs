//! The `[plant]` table: one place for every plant kind — its parameters,
//! its name in the file, its joint count, its rigid model and its builder.
//! A new kind is its parameters' type implementing [`Kind`] and one line of
//! the [`plant_kinds!`] table.

use std::collections::BTreeMap;

use models::Plant;
use models::plant::rapier::{FlexibleLinkArmParams, RapierFlexibleJointArm, RapierFlexibleLinkArm};
use models::plant::{FlexibleJoint, FlexibleJointArm, FlexibleJointParams, InvalidParameter};
use models::robot::Robot;
use serde::{Deserialize, Serialize};
use toml::de::ValueDeserializer;

use crate::Problem;
use crate::located::Kinded;

/// What a plant kind's parameters say of the plant: every kind of the
/// [`plant_kinds!`] table implements it.
pub trait Kind {
    /// The number of joints.
    fn joints(&self) -> usize;

    /// The rigid-arm model of the plant, where it has one: what model-based
    /// controllers compensate with and the inverse kinematics of a path uses.
    fn arm(&self) -> Option<ArmSpec> {
        None
    }

    /// The robot that model-based controllers compensate with: by default
    /// the arm's rigid model.
    fn nominal_robot(&self) -> Option<Robot> {
        self.arm().map(|arm| arm.robot())
    }

    /// The plant, one of settle's own models, its arm's robot replaced by
    /// `robot` where given (a scenario's model error).
    ///
    /// # Errors
    ///
    /// A parameter the model refuses, at its field of `[plant]`.
    fn build(&self, robot: Option<Robot>) -> Result<Box<dyn Plant>, Problem>;
}

/// Declares the plant kinds from one table, a line each: the name a file
/// gives the kind, the variant of [`PlantSpec`] and the parameters' type
/// (which implements [`Kind`]). Makes the enum, its serialization by
/// `kind`, the list of kinds and the reading of each.
macro_rules! plant_kinds {
    ($($(#[doc = $doc:literal])+ $name:literal => $variant:ident($params:ty),)+) => {
        /// `[plant]`, chosen by `kind`.
        #[derive(Debug, Clone, Serialize)]
        #[serde(tag = "kind")]
        pub enum PlantSpec {
            $($(#[doc = $doc])+ #[serde(rename = $name)] $variant($params),)+
        }

        impl PlantSpec {
            /// What the parameters of this kind say of the plant.
            fn kind(&self) -> &dyn Kind {
                match self {
                    $(PlantSpec::$variant(params) => params,)+
                }
            }
        }

        impl Kinded for PlantSpec {
            const SECTION: &'static str = "plant";
            const KINDS: &'static [&'static str] = &[$($name),+];
            fn from_kind(kind: &str, table: ValueDeserializer<'_>) -> Result<Self, toml::de::Error> {
                match kind {
                    $($name => Deserialize::deserialize(table).map(PlantSpec::$variant),)+
                    _ => unreachable!("kind checked against KINDS"),
                }
            }
        }
    };
}

plant_kinds! {
    /// One motor and one link on a torsional spring-damper, analytic (Rk84).
    "flexible_joint" => FlexibleJoint(FlexibleJointParams),
    /// A serial arm with flexible joints, Spong's model, analytic (Rk84).
    "flexible_joint_arm" => FlexibleJointArm(ArmSpec),
    /// The same arm on rapier3d, optionally carrying a flexible payload.
    "rapier.flexible_joint_arm" => RapierFlexibleJointArm(RapierArmSpec),
    /// A planar arm of flexible (lumped Euler–Bernoulli) links on rapier3d.
    "rapier.flexible_link_arm" => RapierFlexibleLinkArm(FlexibleLinkArmParams),
    /// An FMI 2.0 co-simulation FMU, its variables mapped to ports.
    "fmu" => Fmu(FmuPlantSpec),
}

impl PlantSpec {
    /// The number of joints: of the robot, of the links, or of the FMU's
    /// input elements.
    pub fn joints(&self) -> usize {
        self.kind().joints()
    }

    /// The rigid-arm model of the plant, where it has one ([`Kind::arm`]).
    pub fn arm(&self) -> Option<ArmSpec> {
        self.kind().arm()
    }

    /// The robot that model-based controllers compensate with
    /// ([`Kind::nominal_robot`]).
    pub fn nominal_robot(&self) -> Option<Robot> {
        self.kind().nominal_robot()
    }

    /// The plant ([`Kind::build`]).
    ///
    /// # Errors
    ///
    /// A parameter the model refuses, at its field of `[plant]`.
    pub fn build(&self, robot: Option<Robot>) -> Result<Box<dyn Plant>, Problem> {
        self.kind().build(robot)
    }
}

/// `[plant] kind = "fmu"`: an FMU as the plant.
///
/// The FMU is either a file or settle's own export of another scenario's
/// plant, made before the run. `inputs` maps each input port the
/// controller's command is laid into (`tau`) to the FMU's Real inputs, one
/// per element; `outputs` maps each measured port (`q`, `theta`, …) to
/// the FMU's Real, Integer, Enumeration or Boolean outputs; `events` names
/// String outputs whose changes go to the run's log; `start` sets
/// parameters and start values by name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmuPlantSpec {
    /// The FMU file (relative paths are from the scenario file).
    pub file: Option<std::path::PathBuf>,
    /// A scenario whose plant settle exports as the FMU (relative paths
    /// are from the scenario file).
    pub export: Option<std::path::PathBuf>,
    /// Who runs the FMU.
    pub backend: FmuBackend,
    /// fmpy backend: the Python interpreter (default `$SETTLE_PYTHON`, or
    /// the project's own `.venv`, made on first use).
    pub python: Option<std::path::PathBuf>,
    /// fmpy backend: how long one step may take before the worker is
    /// stopped and the run fails (s).
    #[serde(default = "default_step_timeout_s")]
    pub step_timeout_s: f64,
    /// Input port → the FMU's Real inputs, one per element (none for an
    /// FMU that runs open loop).
    #[serde(default)]
    pub inputs: BTreeMap<String, Vec<String>>,
    /// Output port → the FMU's outputs, one per element.
    pub outputs: BTreeMap<String, Vec<String>>,
    /// String outputs (or locals) written to the run's `/events` as
    /// `name = "value"` at the first tick and whenever they change.
    #[serde(default)]
    pub events: Vec<String>,
    /// Parameters and start values by variable name.
    #[serde(default)]
    pub start: BTreeMap<String, StartValue>,
}

/// Who runs an FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FmuBackend {
    /// A Python worker process running fmpy.
    Fmpy,
    /// The binary loaded into the harness.
    Native,
}

/// A start value as written in the scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum StartValue {
    /// `true` / `false`.
    Boolean(bool),
    /// An integer (also accepted for Real variables).
    Integer(i64),
    /// A number.
    Real(f64),
    /// A string.
    String(String),
}

fn default_step_timeout_s() -> f64 {
    10.0
}

/// `[plant] kind = "rapier.flexible_joint_arm"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RapierArmSpec {
    /// The robot.
    pub robot: RobotPreset,
    /// Initial joint angles (rad), at rest, springs holding gravity.
    pub initial_q_rad: Vec<f64>,
    /// Gravity on (the preset's) or off.
    #[serde(default = "yes")]
    pub gravity: bool,
    /// A flexible payload on the flange: a mass on a spring-damper.
    pub payload: Option<models::plant::rapier::PayloadParams>,
}

impl RapierArmSpec {
    /// The arm as an [`ArmSpec`] (the rapier arm's TCP is the flange).
    pub fn arm(&self) -> ArmSpec {
        ArmSpec {
            robot: self.robot,
            initial_q_rad: self.initial_q_rad.clone(),
            gravity: self.gravity,
            tool_m: [0.0; 3],
        }
    }

    /// The parameters of the rapier plant.
    pub fn params(&self) -> models::plant::rapier::FlexibleJointArmParams {
        models::plant::rapier::FlexibleJointArmParams {
            robot: self.robot.robot(),
            gravity: self.gravity,
            initial_q_rad: Some(self.initial_q_rad.clone()),
            payload: self.payload.clone(),
        }
    }
}

/// `[plant] kind = "flexible_joint_arm"`: a robot preset in Spong's model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSpec {
    /// The robot.
    pub robot: RobotPreset,
    /// Initial joint angles (rad), at rest, springs holding gravity.
    pub initial_q_rad: Vec<f64>,
    /// Gravity on (the preset's) or off.
    #[serde(default = "yes")]
    pub gravity: bool,
    /// The tool-centre point in the last link frame (m).
    #[serde(default)]
    pub tool_m: [f64; 3],
}

fn yes() -> bool {
    true
}

/// The robots settle ships (`models::robot::presets`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RobotPreset {
    /// A planar 2-link arm in a vertical plane.
    #[serde(rename = "planar_2link")]
    Planar2link,
    /// Universal Robots UR16e (16 kg payload), flexible joints.
    Ur16e,
    /// The planar 3-DOF wafer-handling robot of seed ch. 5.
    WaferRobot,
}

impl RobotPreset {
    /// The robot, gravity on.
    pub fn robot(self) -> models::robot::Robot {
        use models::robot::presets;
        match self {
            RobotPreset::Planar2link => presets::planar_2link(),
            RobotPreset::Ur16e => presets::ur16e(),
            RobotPreset::WaferRobot => presets::wafer_robot(),
        }
    }

    /// The robot, gravity (the preset's) on or off.
    pub fn robot_with_gravity(self, gravity: bool) -> models::robot::Robot {
        let mut robot = self.robot();
        if !gravity {
            robot.gravity_mps2 = [0.0; 3];
        }
        robot
    }
}

impl ArmSpec {
    /// The robot as simulated: the preset, with gravity switched as asked.
    pub fn robot(&self) -> models::robot::Robot {
        self.robot.robot_with_gravity(self.gravity)
    }

    /// Where the tool point is at the initial angles (m, base frame).
    pub fn initial_tool_point(&self) -> [f64; 3] {
        models::dynamics::tcp_position(&self.robot(), &self.initial_q_rad, &self.tool_m).into()
    }
}

/// A parameter the model refused, at its field of `[plant]` (the models
/// name the initial angles `initial_q`, the file `initial_q_rad`).
fn at_plant(e: InvalidParameter) -> Problem {
    let field = if e.field == "initial_q" {
        "initial_q_rad"
    } else {
        e.field
    };
    Problem::new(
        format!("plant.{field}"),
        format!("{} is not allowed", e.value),
        e.allowed.trim_start_matches("must be "),
    )
}

fn boxed(plant: impl Plant + 'static) -> Box<dyn Plant> {
    Box::new(plant)
}

impl Kind for FlexibleJointParams {
    fn joints(&self) -> usize {
        1
    }

    fn build(&self, _robot: Option<Robot>) -> Result<Box<dyn Plant>, Problem> {
        FlexibleJoint::new(self.clone())
            .map(boxed)
            .map_err(at_plant)
    }
}

impl Kind for ArmSpec {
    fn joints(&self) -> usize {
        self.robot.robot().dof()
    }

    fn arm(&self) -> Option<ArmSpec> {
        Some(self.clone())
    }

    fn build(&self, robot: Option<Robot>) -> Result<Box<dyn Plant>, Problem> {
        FlexibleJointArm::new(&robot.unwrap_or_else(|| self.robot()), &self.initial_q_rad)
            .map(|p| boxed(p.with_tool_offset(self.tool_m)))
            .map_err(at_plant)
    }
}

impl Kind for RapierArmSpec {
    fn joints(&self) -> usize {
        self.robot.robot().dof()
    }

    fn arm(&self) -> Option<ArmSpec> {
        Some(RapierArmSpec::arm(self))
    }

    /// The arm's rigid model with the payload's mass held rigidly at its
    /// relaxed position — what an industrial controller is told of the
    /// payload it carries. Gravity pulls the mass straight down off that
    /// position, which leaves every gravity torque exact at rest.
    fn nominal_robot(&self) -> Option<Robot> {
        let mut robot = RapierArmSpec::arm(self).robot();
        if let (Some(payload), Some(last)) = (&self.payload, robot.joints.last_mut()) {
            last.link = last.link.with_point_mass(payload.mass_kg, payload.offset_m);
        }
        Some(robot)
    }

    fn build(&self, robot: Option<Robot>) -> Result<Box<dyn Plant>, Problem> {
        let mut params = self.params();
        params.robot = robot.unwrap_or(params.robot);
        RapierFlexibleJointArm::new(&params)
            .map(boxed)
            .map_err(at_plant)
    }
}

impl Kind for FlexibleLinkArmParams {
    fn joints(&self) -> usize {
        self.links.len()
    }

    fn build(&self, _robot: Option<Robot>) -> Result<Box<dyn Plant>, Problem> {
        RapierFlexibleLinkArm::new(self)
            .map(boxed)
            .map_err(at_plant)
    }
}

impl Kind for FmuPlantSpec {
    fn joints(&self) -> usize {
        self.inputs.values().map(Vec::len).sum()
    }

    fn build(&self, _robot: Option<Robot>) -> Result<Box<dyn Plant>, Problem> {
        Err(Problem::new(
            "plant.kind",
            "an FMU is not one of settle's own models: the harness runs it",
            "flexible_joint, flexible_joint_arm, rapier.flexible_joint_arm or \
             rapier.flexible_link_arm",
        ))
    }
}
