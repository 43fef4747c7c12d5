//! The scenario file: schema, loading, validation, errors.
//!
//! A scenario is one TOML file that says everything about a run: plant,
//! controller, reference, timing, sensors, actuators, what is scored and
//! the gate's tolerances. [`load`] reads and checks it; every problem is a
//! [`Diagnostic`] naming the file, line, column, field and what is allowed.
//! What needs a model, a network, an FMU or a plan to be found wrong is
//! found when the run is built ([`crate::build`]) and located here
//! ([`locate`]).

mod load;
mod spec;
mod validate;

use std::path::{Path, PathBuf};

pub use settle_plant::{Diagnostic, Problem, ScenarioError};
pub use spec::*;

/// Reads and checks the scenario file at `path`.
pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
    read(path).map(|(scenario, _)| scenario)
}

/// Reads and checks the scenario file at `path`; the scenario and its text
/// (to locate what building it finds, and to record it).
pub fn read(path: &Path) -> Result<(Scenario, String), ScenarioError> {
    let source = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
        file: path.to_path_buf(),
        source,
    })?;
    Ok((parse(path, &source)?, source))
}

/// Parses and checks scenario `source`, read from `file` (named in errors).
pub fn parse(file: &Path, source: &str) -> Result<Scenario, ScenarioError> {
    let scenario = load::parse(file, source)?;
    located(file, source, validate::check(&scenario))?;
    Ok(scenario)
}

/// Parses and checks a document whose `[plant]` table is all that is read
/// (settle's exported FMUs carry their plant so).
pub fn parse_plant(file: &Path, source: &str) -> Result<PlantSpec, ScenarioError> {
    let plant = settle_plant::parse_plant(file, source)?;
    located(file, source, validate::check_plant_alone(&plant))?;
    Ok(plant)
}

/// `problems` located in `source`, as an error; none is fine.
fn located(file: &Path, source: &str, problems: Vec<Problem>) -> Result<(), ScenarioError> {
    if problems.is_empty() {
        return Ok(());
    }
    Err(locate(file, source, problems))
}

/// `problems` of the scenario `source`, read from `file`, each at the line
/// and column of its field.
pub fn locate(file: &Path, source: &str, problems: Vec<Problem>) -> ScenarioError {
    let doc = toml::de::DeTable::parse(source).ok();
    let diagnostics = problems
        .into_iter()
        .map(|p| {
            let span = doc
                .as_ref()
                .and_then(|doc| settle_plant::located::span_of(doc.get_ref(), &p.path))
                .unwrap_or(0..0);
            Diagnostic::at(file, source, span, p.path, p.message, Some(p.allowed))
        })
        .collect();
    ScenarioError::Invalid(diagnostics)
}

/// The scenario files (`*.toml`) directly in `dir`, sorted by name.
pub fn discover(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml") && p.is_file())
        .collect();
    files.sort();
    Ok(files)
}
