//! # settle-plant — the `[plant]` table and the exported FMUs' interface
//!
//! What both the harness and the binary inside settle's exported FMUs need,
//! and nothing else of the harness:
//!
//! - [`plant`]: the `[plant]` table, the one place for every plant kind —
//!   its parameters, its joint count, its rigid model and its builder;
//! - [`located`]: reading a section chosen by its `kind` with every error
//!   located; [`diagnostic`]: such errors, with file, line, column and field;
//! - [`fmi2`] and [`fmi3`]: the FMI 2.0 and 3.0 C interfaces; [`export`]: how settle lays out the
//!   FMUs it exports (value references, resources).
//!
//! Arrows go one way: `settle-plant → models`.
#![warn(missing_docs)]

pub mod diagnostic;
pub mod export;
pub mod fmi2;
pub mod fmi3;
pub mod located;
pub mod plant;

pub use diagnostic::{Diagnostic, ScenarioError};
pub use located::parse_plant;
pub use plant::{
    ArmSpec, FmuBackend, FmuPlantSpec, PlantSpec, RapierArmSpec, RobotPreset, StartValue,
};

/// One value of a scenario that is not allowed.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// Dotted path of the field.
    pub path: String,
    /// What is wrong.
    pub message: String,
    /// What is allowed.
    pub allowed: String,
}

impl Problem {
    /// The problem at `path`.
    pub fn new(
        path: impl Into<String>,
        message: impl Into<String>,
        allowed: impl Into<String>,
    ) -> Self {
        Problem {
            path: path.into(),
            message: message.into(),
            allowed: allowed.into(),
        }
    }
}
