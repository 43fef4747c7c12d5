//! How settle lays out the FMUs it exports: the binary (crate
//! `settle-fmu`) and the harness that writes them agree on these.

use models::Plant;

/// Where in the FMU the plant is described.
pub const PLANT_RESOURCE: &str = "plant.toml";
/// The name of the one parameter: plant steps per communication step.
pub const INTERNAL_STEPS: &str = "internal_steps";

/// Value references of an exported plant: the inputs' elements from 0,
/// then the outputs', then [`INTERNAL_STEPS`], then `time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ValueReferences {
    /// Number of input elements.
    pub inputs: u32,
    /// Number of output elements.
    pub outputs: u32,
}

impl ValueReferences {
    /// The layout of `plant`.
    pub fn of(plant: &dyn Plant) -> Self {
        let count = |n: usize| u32::try_from(n).expect("fewer than 2³² elements");
        ValueReferences {
            inputs: count(plant.inputs().len()),
            outputs: count(plant.outputs().len()),
        }
    }

    /// The value reference of [`INTERNAL_STEPS`].
    pub fn internal_steps(self) -> u32 {
        self.inputs + self.outputs
    }

    /// The value reference of the independent variable, `time` (declared
    /// in FMI 3.0, where one is required).
    pub fn time(self) -> u32 {
        self.internal_steps() + 1
    }
}
