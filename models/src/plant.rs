//! Plants: what the controllers act on.
//!
//! A [`Plant`] is stepped by the co-simulation master and never reads a
//! clock: the master owns time, holds the inputs over a step (zero-order
//! hold) and asks for the outputs between steps.

mod flexible_joint;
mod flexible_joint_arm;
#[cfg(feature = "rapier")]
pub mod rapier;

pub use flexible_joint::{FlexibleJoint, FlexibleJointParams};
pub use flexible_joint_arm::{
    ArmEnergy, ArmGravity, COULOMB_SMOOTHING_RAD_S, DEFAULT_MAX_OMEGA_H, FlexibleJointArm,
};

use crate::port::Layout;

/// Why a plant could not take a step.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The state left the finite numbers (NaN or ±∞).
    #[error("state is not finite: {0}")]
    NotFinite(String),
    /// Anything else the plant reports (a failed external solver, an FMU
    /// error status, …).
    #[error("{0}")]
    Other(String),
    /// The plant ended the simulation itself at `t_s`, where its outputs
    /// now are (an FMU that terminated): the end of the run, not a failure.
    #[error("{reason} at t = {t_s} s")]
    Ended {
        /// The last time the plant reached (s).
        t_s: f64,
        /// Who ended it, and how.
        reason: String,
    },
}

/// A simulated system with named input and output ports, in SI units.
pub trait Plant: Send {
    /// The inputs the plant is driven by (`tau`, …).
    fn inputs(&self) -> &Layout;
    /// The outputs the plant gives (`q`, `qd`, `theta`, `thetad`, …).
    fn outputs(&self) -> &Layout;
    /// Advances the plant by `dt_s` seconds with `input` (laid out as
    /// [`Plant::inputs`]) held constant over the step.
    fn step(&mut self, input: &[f64], dt_s: f64) -> Result<(), PlantError>;
    /// Writes the current outputs, laid out as [`Plant::outputs`].
    fn output(&self, out: &mut [f64]);
    /// The bodies of the plant's 3D picture (none by default).
    fn bodies(&self) -> &[Body] {
        &[]
    }
    /// Writes the current world pose of each of [`Plant::bodies`], in order.
    fn poses(&self, _out: &mut [Pose]) {}
    /// Whether the plant is running: a plant that could not start (an FMU
    /// that would not instantiate) says why, and the run fails before its
    /// first sample. Every plant built in-process is running.
    fn started(&self) -> Result<(), PlantError> {
        Ok(())
    }
    /// Appends to `out` what the plant has to say since it was last asked,
    /// for the run's log (an FMU's String output that changed); plants
    /// built in-process say nothing.
    fn notices(&mut self, _out: &mut Vec<String>) {}
    /// The substeps a communication step of `step_s` needs for the plant's
    /// integration to be stable and accurate (one for a plant that chooses
    /// its own integration steps).
    fn substeps_for(&self, _step_s: f64) -> usize {
        1
    }
}

/// A rigid pose: where a body's frame is in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Position of the frame's origin (m).
    pub translation_m: [f64; 3],
    /// Orientation as a unit quaternion [x, y, z, w].
    pub rotation_xyzw: [f64; 4],
}

impl Pose {
    /// The world frame itself.
    pub const IDENTITY: Pose = Pose {
        translation_m: [0.0; 3],
        rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };
}

/// The shape of a body in its own frame, for the 3D picture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A box centred on `center_m`, edges along the frame's axes.
    Cuboid {
        /// Edge lengths (m).
        size_m: [f64; 3],
        /// Centre in the body frame (m).
        center_m: [f64; 3],
    },
    /// A cylinder along the frame's z axis, centred on `center_m`.
    Cylinder {
        /// Radius (m).
        radius_m: f64,
        /// Length (m).
        length_m: f64,
        /// Centre in the body frame (m).
        center_m: [f64; 3],
    },
    /// A sphere centred on `center_m`.
    Sphere {
        /// Radius (m).
        radius_m: f64,
        /// Centre in the body frame (m).
        center_m: [f64; 3],
    },
}

/// A body of a plant's 3D picture: a named frame and what it looks like.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Frame name, unique within the plant (`link1`, `rotor1`, `beam3` …).
    pub name: String,
    /// Its shapes, in its own frame.
    pub shapes: Vec<Shape>,
    /// RGBA colour, each in [0, 1].
    pub color_rgba: [f64; 4],
}

/// The gravity torque on the links as a function of the link angles: the
/// term g(q) of the robot model, for controllers that compensate it.
pub trait Gravity: Send + Sync {
    /// Writes g(q) (N·m per joint).
    fn torque(&self, q: &[f64], out: &mut [f64]);
}

/// A parameter value that a plant cannot be built with.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {allowed}, got {value}")]
pub struct InvalidParameter {
    /// The parameter's name as it is spelled in a scenario file.
    pub field: &'static str,
    /// What values are allowed.
    pub allowed: &'static str,
    /// The value given.
    pub value: f64,
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(field: &'static str, value: f64) -> Result<(), InvalidParameter> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(InvalidParameter {
            field,
            allowed: "must be a finite number > 0",
            value,
        })
    }
}

/// Checks that `value` is finite and not negative.
pub(crate) fn non_negative(field: &'static str, value: f64) -> Result<(), InvalidParameter> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(InvalidParameter {
            field,
            allowed: "must be a finite number ≥ 0",
            value,
        })
    }
}

/// Checks that `value` is finite.
pub(crate) fn finite(field: &'static str, value: f64) -> Result<(), InvalidParameter> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(InvalidParameter {
            field,
            allowed: "must be a finite number",
            value,
        })
    }
}
