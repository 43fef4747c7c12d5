//! The sections of a scenario file, as typed values.
//!
//! Every table is optional except `[plant]`, `[controller]` and
//! `[reference]`; units are in the field names. `[plant]` and
//! `[controller]` are chosen by their `kind` and hold that kind's
//! parameters (see [`super::load`] for how they are read).

use models::planning::ArmTask;
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;

pub use settle_plant::{
    ArmSpec, FmuBackend, FmuPlantSpec, PlantSpec, RapierArmSpec, RobotPreset, StartValue,
};

/// A whole scenario: one file says everything about a run.
#[derive(Debug, Clone, Serialize)]
pub struct Scenario {
    /// Short identifier, used in file names and tables.
    pub name: String,
    /// One sentence on what the scenario shows.
    pub description: String,
    /// Simulated duration (s).
    pub duration_s: f64,
    /// Seed of every random number in the run (sensor noise, …).
    pub seed: u64,
    /// Communication step, plant substeps, controller rate.
    pub timing: Timing,
    /// The plant.
    pub plant: PlantSpec,
    /// The controller.
    pub controller: ControllerSpec,
    /// The desired motion (none for an open-loop run that names none).
    pub reference: Option<ReferenceSpec>,
    /// Sensor models between plant and controller.
    pub sensors: SensorSpec,
    /// Actuator models between controller and plant.
    pub actuators: ActuatorSpec,
    /// What is scored.
    pub score: ScoreSettings,
    /// Gate tolerances per score name.
    pub gate: BTreeMap<String, Tolerance>,
    /// When a run is declared diverged.
    pub limits: Limits,
    /// How the simulated robot differs from the nominal one.
    pub model_error: Option<ModelErrorSpec>,
    /// `[model]`: the arm model-based controllers and the planner use.
    pub model: Option<ModelSpec>,
    /// `[plan]`: the planning task of a `planned` reference (seed ch. 5).
    pub plan: Option<ArmTask>,
}

/// Every section but the `kind`-chosen ones, read directly.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Common {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub duration_s: f64,
    #[serde(default)]
    pub seed: u64,
    #[serde(default)]
    pub timing: Timing,
    pub reference: Option<ReferenceSpec>,
    #[serde(default)]
    pub sensors: SensorSpec,
    #[serde(default)]
    pub actuators: ActuatorSpec,
    #[serde(default)]
    pub score: ScoreSettings,
    #[serde(default)]
    pub gate: BTreeMap<String, Tolerance>,
    #[serde(default)]
    pub limits: Limits,
    pub model_error: Option<ModelErrorSpec>,
    pub model: Option<ModelSpec>,
    pub plan: Option<ArmTask>,
}

/// `[timing]`: the co-simulation clock.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Timing {
    /// Communication step h (s): a whole number of nanoseconds.
    pub step_s: f64,
    /// Plant integration substeps per communication step.
    pub plant_substeps: u32,
    /// Controller period (s): a whole multiple of `step_s`; `step_s` if
    /// absent.
    pub controller_period_s: Option<f64>,
    /// Apply each command one controller period late (a one-sample
    /// computational delay).
    pub computation_delay: bool,
}

impl Default for Timing {
    fn default() -> Self {
        Timing {
            step_s: 0.001,
            plant_substeps: 1,
            controller_period_s: None,
            computation_delay: false,
        }
    }
}

/// `[controller]`, chosen by `kind`.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ControllerSpec {
    /// Motor-side PD, optionally with gravity compensation.
    Pd(PdSpec),
    /// Computed torque on the rigid model, motor-side feedback.
    ComputedTorque(ComputedTorqueSpec),
    /// Backstepping on the nominal Spong model (seed eq. 2.6).
    Backstepping(BacksteppingSpec),
    /// Backstepping with RBF auxiliary models (seed eq. 2.7–2.10).
    #[serde(rename = "neuroadaptive_backstepping")]
    Neuroadaptive(BacksteppingSpec),
    /// No controller: the plant runs open loop (no inputs; `[reference]`
    /// optional).
    None(OpenLoopSpec),
}

/// `[controller] kind = "none"`: nothing to set.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenLoopSpec {}

/// `[controller] kind = "computed_torque"`: the rigid error dynamics
/// ë + K_d ė + K_p e = 0.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComputedTorqueSpec {
    /// K_p (1/s²): one number, or one per joint.
    pub kp: PerJoint,
    /// K_d (1/s): one number, or one per joint.
    pub kd: PerJoint,
}

/// `[controller] kind = "backstepping"` or `"neuroadaptive_backstepping"`
/// (`models::control::Backstepping`, `Neuroadaptive`): the gains, one
/// number or one per joint; the neuroadaptive law also has a `network`
/// and an `adaptation`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BacksteppingSpec {
    /// Λ (1/s) of the filtered link error r = ė + Λe.
    pub lambda: PerJoint,
    /// K_r (N·m·s/rad), the link stage.
    pub kr: PerJoint,
    /// K_ζ (1/s), the spring stage.
    pub kz: PerJoint,
    /// K_s (N·m·s/rad), the motor stage.
    pub ks: PerJoint,
    /// `[controller.network]`: the RBF units (neuroadaptive only).
    pub network: Option<NetworkSpec>,
    /// `[controller.adaptation]`: κ₁, κ₂, f₁, f₂, γ₁, γ₂ (neuroadaptive only).
    pub adaptation: Option<AdaptationSpec>,
}

/// `[controller.adaptation]`: the auxiliary models' scales and adaptive
/// laws (seed eq. 2.8, 2.10; `models::control::AdaptationGains`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptationSpec {
    /// κ₁ (N·m) of f̃: one number, or one per joint.
    pub kappa1: PerJoint,
    /// κ₂ (N·m) of h̃: one number, or one per joint.
    pub kappa2: PerJoint,
    /// F₁ = f₁·I.
    pub f1: f64,
    /// F₂ = f₂·I.
    pub f2: f64,
    /// γ₁, the leakage of Ŵ₁.
    pub gamma1: f64,
    /// γ₂, the leakage of Ŵ₂.
    pub gamma2: f64,
    /// ω_f (rad/s) of the command filter on f̃ (default
    /// `models::control::DEFAULT_FILTER_RAD_S`).
    pub filter_rad_s: Option<f64>,
}

/// `[controller.network]`: the centres and widths of the RBF units, from
/// a file `scenario train` wrote, or placed by the initial training stage
/// (seed §2.3) along the motion the reference plans.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkSpec {
    /// A network file of `scenario train`, relative to the scenario file.
    pub file: Option<std::path::PathBuf>,
    /// Without a file: U (default 64).
    pub neurons: Option<usize>,
    /// Without a file: the fraction of Σρ² the plane keeps (default 0.999).
    pub energy: Option<f64>,
    /// Without a file: the plane's dimension k instead of by `energy`.
    pub rank: Option<usize>,
    /// Without a file: `uniform` (default) or `kmeans`.
    pub placement: Option<models::control::Placement>,
    /// Without a file: σ as a multiple of the largest spacing (default 1).
    pub width_scale: Option<f64>,
}

impl NetworkSpec {
    /// The initial training stage's settings, defaults filled in.
    pub fn training(&self) -> models::control::TrainingOptions {
        let default = models::control::TrainingOptions::default();
        models::control::TrainingOptions {
            neurons: self.neurons.unwrap_or(default.neurons),
            energy: self.energy.unwrap_or(default.energy),
            rank: self.rank,
            placement: self.placement.unwrap_or(default.placement),
            width_scale: self.width_scale.unwrap_or(default.width_scale),
        }
    }
}

/// The [`RobotChanges`] of table `section` read into `spec`, a struct with
/// the fields [`CHANGE_NAMES`] and `payload_kg` (`[model_error]`, `[model]`).
macro_rules! robot_changes {
    ($section:literal, $spec:expr) => {
        RobotChanges::new(
            $section,
            [
                &$spec.stiffness_scale,
                &$spec.link_inertia_scale,
                &$spec.rotor_inertia_scale,
                &$spec.coulomb_friction_nm,
                &$spec.viscous_friction_nms_per_rad,
            ],
            $spec.payload_kg,
        )
    };
}

/// `[model_error]`: how the simulated robot differs from the nominal one
/// that `[plant]` names, which every controller's model is built from
/// unless a `[model]` says otherwise (plant kind `flexible_joint_arm`).
/// Each setting is one number for every joint or one per joint; a scale
/// multiplies the nominal value.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelErrorSpec {
    /// The plant's joint stiffnesses K are these times the nominal.
    pub stiffness_scale: Option<PerJoint>,
    /// The plant's link masses and inertia tensors are these times the nominal.
    pub link_inertia_scale: Option<PerJoint>,
    /// The plant's rotor inertias J are these times the nominal.
    pub rotor_inertia_scale: Option<PerJoint>,
    /// A point mass (kg) at the tool-centre point that the plant carries
    /// and the nominal model does not.
    #[serde(default)]
    pub payload_kg: f64,
    /// Coulomb friction on the plant's rotors (N·m), not in the model.
    pub coulomb_friction_nm: Option<PerJoint>,
    /// Viscous friction on the plant's rotors (N·m·s/rad), not in the model.
    pub viscous_friction_nms_per_rad: Option<PerJoint>,
}

impl ModelErrorSpec {
    /// The changes it makes to the nominal robot.
    pub fn changes(&self) -> RobotChanges<'_> {
        robot_changes!("model_error", self)
    }
}

/// `[model]`: the arm that the model-based controllers (computed torque,
/// backstepping, neuroadaptive backstepping, PD's gravity compensation)
/// invert and a `planned` reference is planned on. Without it they use the
/// plant's nominal model; a plant that has none (an FMU) needs it. A plant
/// that differs from this model is a model error of any plant kind.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// The robot preset the model starts from.
    pub robot: RobotPreset,
    /// Gravity on (the preset's) or off.
    #[serde(default = "yes")]
    pub gravity: bool,
    /// The tool-centre point in the last link frame (m).
    #[serde(default)]
    pub tool_m: [f64; 3],
    /// The model's joint stiffnesses K are these times the preset's.
    pub stiffness_scale: Option<PerJoint>,
    /// The model's link masses and inertia tensors are these times the preset's.
    pub link_inertia_scale: Option<PerJoint>,
    /// The model's rotor inertias J are these times the preset's.
    pub rotor_inertia_scale: Option<PerJoint>,
    /// A point mass (kg) at the tool-centre point that the model carries.
    #[serde(default)]
    pub payload_kg: f64,
    /// Coulomb friction the model compensates on each rotor (N·m), added to
    /// the preset's.
    pub coulomb_friction_nm: Option<PerJoint>,
    /// Viscous friction the model compensates on each rotor (N·m·s/rad),
    /// added to the preset's.
    pub viscous_friction_nms_per_rad: Option<PerJoint>,
}

fn yes() -> bool {
    true
}

impl ModelSpec {
    /// The changes it makes to the preset.
    pub fn changes(&self) -> RobotChanges<'_> {
        robot_changes!("model", self)
    }

    /// The model's robot: the preset, gravity switched, with its changes.
    ///
    /// # Errors
    ///
    /// A setting that does not fit the robot's joints, at its field.
    pub fn robot(&self) -> Result<models::robot::Robot, super::Problem> {
        self.changes()
            .apply(self.robot.robot_with_gravity(self.gravity), self.tool_m)
    }
}

/// Changes to a robot's parameters as `[model_error]` or `[model]` give
/// them: scales of the stiffnesses, link inertias and rotor inertias,
/// rotor friction added, a point mass at the tool-centre point.
#[derive(Debug, Clone, Copy)]
pub struct RobotChanges<'a> {
    /// The table they are read from.
    pub section: &'static str,
    /// The per-joint settings with their names in the file, `None` where absent.
    pub per_joint: [(&'static str, Option<&'a PerJoint>); 5],
    /// The point mass (kg).
    pub payload_kg: f64,
}

/// The names of [`RobotChanges::per_joint`]'s settings, in its order.
const CHANGE_NAMES: [&str; 5] = [
    "stiffness_scale",
    "link_inertia_scale",
    "rotor_inertia_scale",
    "coulomb_friction_nm",
    "viscous_friction_nms_per_rad",
];

impl<'a> RobotChanges<'a> {
    /// The changes of table `section`: the settings named [`CHANGE_NAMES`],
    /// in that order, and the point mass.
    fn new(section: &'static str, values: [&'a Option<PerJoint>; 5], payload_kg: f64) -> Self {
        RobotChanges {
            section,
            per_joint: std::array::from_fn(|k| (CHANGE_NAMES[k], values[k].as_ref())),
            payload_kg,
        }
    }

    /// `robot` with these changes, the payload at `tool_m` in the last
    /// link frame.
    ///
    /// # Errors
    ///
    /// A setting that does not fit the robot's joints, at its field.
    pub fn apply(
        &self,
        mut robot: models::robot::Robot,
        tool_m: [f64; 3],
    ) -> Result<models::robot::Robot, super::Problem> {
        let n = robot.dof();
        let values = |(name, v): (&str, Option<&PerJoint>), default: f64| {
            v.map_or(Some(vec![default; n]), |v| v.for_joints(n))
                .ok_or_else(|| super::Problem {
                    path: format!("{}.{name}", self.section),
                    message: format!("does not fit the robot's {n} joints"),
                    allowed: format!("one number, or an array of {n}"),
                })
        };
        let [stiffness, inertia, rotor, coulomb, viscous] = self.per_joint;
        let (stiffness, inertia, rotor) = (
            values(stiffness, 1.0)?,
            values(inertia, 1.0)?,
            values(rotor, 1.0)?,
        );
        let (coulomb, viscous) = (values(coulomb, 0.0)?, values(viscous, 0.0)?);
        for (i, joint) in robot.joints.iter_mut().enumerate() {
            joint.drive.stiffness_nm_per_rad *= stiffness[i];
            joint.drive.motor_inertia_kgm2 *= rotor[i];
            joint.drive.coulomb_friction_nm += coulomb[i];
            joint.drive.viscous_friction_nms_per_rad += viscous[i];
            joint.link.mass_kg *= inertia[i];
            joint
                .link
                .inertia_kgm2
                .iter_mut()
                .for_each(|v| *v *= inertia[i]);
        }
        if self.payload_kg > 0.0
            && let Some(last) = robot.joints.last_mut()
        {
            last.link = last.link.with_point_mass(self.payload_kg, tool_m);
        }
        Ok(robot)
    }
}

/// `[controller] kind = "pd"`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdSpec {
    /// Proportional gain (N·m/rad): one number for every joint, or one per joint.
    pub kp: PerJoint,
    /// Derivative gain (N·m·s/rad): one number, or one per joint.
    pub kd: PerJoint,
    /// Compensate gravity with the plant's nominal model.
    #[serde(default)]
    pub gravity_compensation: bool,
}

/// `[reference]`: a rest-to-rest motion.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// The profile's shape.
    pub kind: ReferenceKind,
    /// Start position per joint (rad); not with a `path`.
    pub from: Option<Vec<f64>>,
    /// End position per joint (rad); not with a `path`.
    pub to: Option<Vec<f64>>,
    /// A straight line of the tool point instead of a joint motion (arms
    /// only): the profile times the normalized arc length (seed eq. 3.10).
    pub path: Option<PathSpec>,
    /// When the motion starts (s).
    #[serde(default)]
    pub start_s: f64,
    /// Duration of the motion (s); not for a step.
    pub duration_s: Option<f64>,
    /// Trapezoid and S-curve: acceleration phase as a fraction of the
    /// duration, in (0, 0.5] (default 0.25).
    pub accel_fraction: Option<f64>,
    /// S-curve: jerk phase as a fraction of the acceleration phase, in
    /// (0, 0.5] (default 0.25).
    pub jerk_fraction: Option<f64>,
    /// An input shaper applied to the motion (seed ch. 3–4).
    pub shaper: Option<ShaperSpec>,
}

/// `[reference.path]`: a straight line of the tool point, in the base frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSpec {
    /// Where the line starts (m), the arm's initial angles seeding the IK;
    /// by default where the tool is at those angles, so that the motion
    /// starts from rest without a step.
    pub from_m: Option<[f64; 3]>,
    /// Where it ends (m).
    pub to_m: [f64; 3],
}

impl PathSpec {
    /// Where the line of `arm` starts (m).
    pub fn start_m(&self, arm: &ArmSpec) -> [f64; 3] {
        self.from_m.unwrap_or_else(|| arm.initial_tool_point())
    }
}

/// `[reference.shaper]`: an input shaper for one mode, and how it is
/// applied to the reference's profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShaperSpec {
    /// The design.
    pub kind: ShaperKind,
    /// Natural frequency of the mode (Hz).
    pub freq_hz: f64,
    /// Damping ratio of the mode.
    pub damping: f64,
    /// How the shaper is applied (default `plain`).
    #[serde(default)]
    pub method: ShapingMethod,
    /// For a `path`: shape the arc length (default, keeps the path) or each
    /// joint of the IK solution (leaves the path, seed Fig. 3.3).
    #[serde(default)]
    pub space: ShapingSpace,
    /// EI: vibration limit at the design frequency (default 0.05).
    pub vtol: Option<f64>,
    /// SI: the band of natural frequencies [lo, hi] (Hz; default ±20 %).
    pub band_hz: Option<[f64; 2]>,
    /// SI: vibration limit over the band (default 0.05).
    pub vmax: Option<f64>,
    /// SI: number of impulses (default 5).
    pub impulses: Option<usize>,
    /// SI: number of frequency samples over the band (default 50).
    pub samples: Option<usize>,
}

/// The shaper designs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShaperKind {
    /// Zero vibration.
    Zv,
    /// Zero vibration and derivative.
    Zvd,
    /// Extra-insensitive.
    Ei,
    /// Specified insensitivity.
    Si,
}

/// What a shaper of a Cartesian motion shapes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapingSpace {
    /// The normalized arc length along the path (seed §3.3).
    #[default]
    ArcLength,
    /// Every joint's trajectory.
    Joints,
}

/// How a shaper is applied to a profile of duration T.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapingMethod {
    /// Convolution: the motion ends Δₙ later.
    #[default]
    Plain,
    /// Accelerate by α = (T − Δₙ)/T, then shape: ends at T (seed §3.3).
    ZeroTimeDelay,
    /// Accelerate by α′ = T/(T + Δₙ), compensate, shape with times scaled
    /// by α′: ends at T, smoother (seed §4.3).
    ModifiedZeroTimeDelay,
}

impl ShaperSpec {
    /// The mode the shaper is designed for.
    pub fn mode(&self) -> models::shaping::Mode {
        models::shaping::Mode::from_hz(self.freq_hz, self.damping)
    }

    /// Designs the shaper.
    pub fn design(&self) -> Result<models::shaping::Shaper, models::shaping::design::DesignError> {
        use models::shaping::design;
        let mode = self.mode();
        match self.kind {
            ShaperKind::Zv => design::zv(mode),
            ShaperKind::Zvd => design::zvd(mode),
            ShaperKind::Ei => design::ei(mode, self.vtol.unwrap_or(0.05)),
            ShaperKind::Si => {
                let [lo, hi] = self
                    .band_hz
                    .unwrap_or([0.8 * self.freq_hz, 1.2 * self.freq_hz]);
                let hz = 2.0 * std::f64::consts::PI;
                design::si(&design::SiSpec {
                    band_rad_s: (hz * lo, hz * hi),
                    damping: self.damping,
                    v_max: self.vmax.unwrap_or(0.05),
                    impulses: self.impulses.unwrap_or(5),
                    samples: self.samples.unwrap_or(50),
                })
            }
        }
    }
}

/// The shapes of rest-to-rest references.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceKind {
    /// A jump at `start_s`.
    Step,
    /// Trapezoidal velocity.
    Trapezoid,
    /// Jerk-limited double-S.
    SCurve,
    /// Minimum-jerk quintic polynomial.
    Quintic,
    /// Time-optimal, planned by `[plan]` (seed ch. 5).
    Planned,
}

/// `[sensors]`: what the controller sees of the plant outputs.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Applies to every angle output (unit rad).
    pub encoder: Option<EncoderSpec>,
    /// Applies to every angular-velocity output (unit rad/s).
    pub velocity: Option<VelocitySensorSpec>,
}

/// `[sensors.encoder]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EncoderSpec {
    /// Quantization: counts per revolution (none if absent).
    pub counts_per_rev: Option<u32>,
    /// Standard deviation of additive Gaussian noise (rad), before quantization.
    pub noise_std_rad: f64,
    /// Delay in communication steps.
    pub delay_steps: u32,
}

/// `[sensors.velocity]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VelocitySensorSpec {
    /// Standard deviation of additive Gaussian noise (rad/s).
    pub noise_std_rad_per_s: f64,
    /// Delay in communication steps.
    pub delay_steps: u32,
}

/// `[actuators]`: what the plant receives of the commands (N·m ports).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSpec {
    /// Torque saturation |τ| ≤ limit (N·m): one number or one per joint.
    pub torque_limit_nm: Option<PerJoint>,
    /// Torque-rate saturation |dτ/dt| ≤ limit (N·m/s).
    pub torque_rate_limit_nm_per_s: Option<PerJoint>,
}

/// `[score]`: the scored signal and its target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScoreSettings {
    /// The scored signal, as a plot path `GROUP.PORT[INDEX]`.
    pub signal: String,
    /// What it should follow: a plot path, or a constant (`target = 0.0`
    /// for a deflection or an acceleration that should die out);
    /// `/tick.reference.q[INDEX]` of the same index if absent.
    pub target: Option<Target>,
    /// Settling band as a fraction of the step, in (0, 1).
    pub settling_band: f64,
}

impl Default for ScoreSettings {
    fn default() -> Self {
        ScoreSettings {
            signal: "/tick.plant.q[0]".into(),
            target: None,
            settling_band: 0.02,
        }
    }
}

/// What a scored signal should follow.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Target {
    /// A recorded element, `GROUP.PORT[INDEX]`.
    Signal(String),
    /// A constant value.
    Value(f64),
    /// The scored signal's own last sample: what a run without a reference
    /// and without a `target` scores against, so that its scores are of
    /// the signal alone (settling to where it ends, overshoot beyond it, …).
    /// Not written in a scenario file; `null` in JSON.
    Final,
}

impl std::fmt::Display for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Target::Signal(path) => f.write_str(path),
            Target::Value(v) => write!(f, "{v}"),
            Target::Final => f.write_str("its final value"),
        }
    }
}

/// `[gate.SCORE]`: how far a score may move before the gate calls it a
/// regression: |now − baseline| ≤ abs + rel·|baseline|.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Tolerance {
    /// Absolute tolerance, in the score's unit.
    pub abs: f64,
    /// Relative tolerance, a fraction of the baseline.
    pub rel: f64,
}

/// `[limits]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// A run has diverged when any plant output exceeds this magnitude.
    pub max_abs_output: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_abs_output: 1.0e6,
        }
    }
}

/// A per-joint setting written as one number for all joints or as an
/// array with one number per joint.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(transparent)]
pub struct PerJoint(pub Vec<f64>);

impl PerJoint {
    /// The values for `joints` joints: a single number broadcast, or the
    /// array if it has exactly `joints` entries.
    pub fn for_joints(&self, joints: usize) -> Option<Vec<f64>> {
        match self.0.len() {
            1 => Some(vec![self.0[0]; joints]),
            n if n == joints => Some(self.0.clone()),
            _ => None,
        }
    }
}

impl<'de> Deserialize<'de> for PerJoint {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = PerJoint;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or an array of numbers (one per joint)")
            }
            fn visit_f64<E>(self, v: f64) -> Result<PerJoint, E> {
                Ok(PerJoint(vec![v]))
            }
            fn visit_i64<E>(self, v: i64) -> Result<PerJoint, E> {
                Ok(PerJoint(vec![v as f64]))
            }
            fn visit_u64<E>(self, v: u64) -> Result<PerJoint, E> {
                Ok(PerJoint(vec![v as f64]))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<PerJoint, A::Error> {
                let mut values = Vec::new();
                while let Some(v) = seq.next_element::<f64>()? {
                    values.push(v);
                }
                if values.is_empty() {
                    return Err(serde::de::Error::invalid_length(0, &self));
                }
                Ok(PerJoint(values))
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}
