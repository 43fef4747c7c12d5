//! The plant of a scenario: the one place where a plant kind is mapped to
//! its builder.

use models::Plant;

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
        return Err(vec![Problem::new(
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
pub fn model_plant(
    spec: &PlantSpec,
    error: Option<&ModelErrorSpec>,
) -> Result<Box<dyn Plant>, Problem> {
    let (PlantSpec::FlexibleJointArm(arm), Some(error)) = (spec, error) else {
        return match error {
            None => spec.build(None),
            Some(_) => Err(Problem::new(
                "model_error",
                "a model error applies to the Spong arm plant only",
                "plant kind = \"flexible_joint_arm\", or remove [model_error]",
            )),
        };
    };
    let robot = error.changes().apply(arm.robot(), arm.tool_m)?;
    spec.build(Some(robot)).map_err(|p| {
        Problem::new(
            "model_error",
            format!("makes `{}` {}", p.path, p.message),
            format!("settings that leave the plant a valid robot: {}", p.allowed),
        )
    })
}
