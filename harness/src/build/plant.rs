//! The plant of a scenario: the one place where a plant kind is mapped to
//! its builder.

use models::Plant;
use models::plant::rapier::{RapierFlexibleJointArm, RapierFlexibleLinkArm};
use models::plant::{FlexibleJoint, FlexibleJointArm, InvalidParameter};

use super::problem;
use crate::fmu::FmuPlant;
use crate::scenario::{ModelErrorSpec, PlantSpec, Problem, Scenario};

/// The plant of `scenario`, as its `[model_error]` makes it, with enough
/// substeps for its stiffest explicit spring.
pub(super) fn plant(scenario: &Scenario) -> Result<Box<dyn Plant>, Vec<Problem>> {
    if let PlantSpec::Fmu(fmu) = &scenario.plant {
        return Ok(Box::new(FmuPlant::start(fmu)?));
    }
    let timing = &scenario.timing;
    let plant = model_plant(&scenario.plant, scenario.model_error.as_ref()).map_err(|p| vec![p])?;
    let needed = plant.substeps_for(timing.step_s);
    if (timing.plant_substeps as usize) < needed {
        let substep = timing.step_s / f64::from(timing.plant_substeps);
        return Err(vec![problem(
            "timing.plant_substeps",
            format!(
                "{} substep(s) of {substep:.2e} s are too long for the plant's stiffest spring",
                timing.plant_substeps
            ),
            format!("at least {needed} substeps at this step (ω_max·h ≤ 1)"),
        )]);
    }
    Ok(plant)
}

/// A plant of settle's own models (every kind but an FMU), the robot
/// changed by `error` where given.
///
/// # Errors
///
/// A parameter the model refuses, at its field.
pub fn model_plant(spec: &PlantSpec, error: Option<&ModelErrorSpec>) -> Result<Box<dyn Plant>, Problem> {
    fn boxed(plant: impl Plant + 'static) -> Box<dyn Plant> {
        Box::new(plant)
    }
    match (spec, error) {
        (PlantSpec::FlexibleJointArm(arm), Some(error)) => {
            let robot = error.apply(arm.robot(), arm.tool_m)?;
            FlexibleJointArm::new(&robot, &arm.initial_q_rad)
                .map(|p| boxed(p.with_tool_offset(arm.tool_m)))
                .map_err(|e| {
                    problem(
                        "model_error",
                        format!("makes the plant's {} {}", e.field, e.value),
                        format!("settings that leave it a valid robot: {}", e.allowed),
                    )
                })
        }
        (_, Some(_)) => Err(problem(
            "model_error",
            "a model error applies to the Spong arm plant only",
            "plant kind = \"flexible_joint_arm\", or remove [model_error]",
        )),
        (PlantSpec::FlexibleJoint(p), None) => FlexibleJoint::new(p.clone()).map(boxed).map_err(at_plant),
        (PlantSpec::FlexibleJointArm(arm), None) => FlexibleJointArm::new(&arm.robot(), &arm.initial_q_rad)
            .map(|p| boxed(p.with_tool_offset(arm.tool_m)))
            .map_err(at_plant),
        (PlantSpec::RapierFlexibleJointArm(arm), None) => {
            RapierFlexibleJointArm::new(&arm.params()).map(boxed).map_err(at_plant)
        }
        (PlantSpec::RapierFlexibleLinkArm(arm), None) => {
            RapierFlexibleLinkArm::new(arm).map(boxed).map_err(at_plant)
        }
        (PlantSpec::Fmu(_), None) => Err(problem(
            "plant.kind",
            "an FMU is not one of settle's own models",
            "flexible_joint, flexible_joint_arm, rapier.flexible_joint_arm or rapier.flexible_link_arm",
        )),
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
    problem(
        format!("plant.{field}"),
        format!("{} is not allowed", e.value),
        e.allowed.trim_start_matches("must be "),
    )
}
