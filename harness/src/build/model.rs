//! The arm model that model-based controllers invert and a `planned`
//! reference is planned on: `[model]` where the scenario gives one, else
//! the plant's nominal model.

use models::robot::Robot;

use crate::scenario::{Problem, Scenario};

/// A rigid arm model with its tool-centre point.
#[derive(Debug, Clone)]
pub struct ArmModel {
    /// The robot.
    pub robot: Robot,
    /// The tool-centre point in the last link frame (m).
    pub tool_m: [f64; 3],
}

/// The arm model of `scenario`: `[model]`, else the plant's nominal robot
/// and tool point; `None` for a plant without one and no `[model]`.
///
/// # Errors
///
/// A `[model]` setting that does not fit its robot, at its field.
pub fn arm_model(scenario: &Scenario) -> Result<Option<ArmModel>, Problem> {
    if let Some(model) = &scenario.model {
        return Ok(Some(ArmModel {
            robot: model.robot()?,
            tool_m: model.tool_m,
        }));
    }
    Ok(scenario
        .plant
        .nominal_robot()
        .zip(scenario.plant.arm())
        .map(|(robot, arm)| ArmModel {
            robot,
            tool_m: arm.tool_m,
        }))
}

/// The arm model of `scenario`, which what is at `field` (`needs`) cannot
/// do without.
///
/// # Errors
///
/// No `[model]` for a plant without a model of its own, at `field`.
pub fn required_arm_model(
    scenario: &Scenario,
    field: &str,
    needs: &str,
) -> Result<ArmModel, Problem> {
    arm_model(scenario)?.ok_or_else(|| {
        Problem::new(
            field,
            format!("{needs}, and this plant has no model of its own"),
            "a [model] table naming the arm: robot = \"planar_2link\", \"ur16e\" or \
             \"wafer_robot\" (gravity, tool_m, scales, payload_kg and friction optional)",
        )
    })
}
