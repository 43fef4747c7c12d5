//! Reading a scenario file: TOML to typed sections, every error located.
//!
//! The file is parsed once into toml's spanned document. `[plant]` and
//! `[controller]` are taken out, their `kind` read, and the rest of their
//! table handed to that kind's parameter type with the spans intact; the
//! remaining sections are deserialized directly. (serde's internally tagged
//! enums would buffer the table and lose every span inside it.) A serde
//! error carries a byte span; the field path is recovered from the span by
//! walking the document.

use std::ops::Range;
use std::path::Path;

use serde::Deserialize;
use settle_plant::located::{Kinded, field_of_error, take_kinded};
use settle_plant::{Diagnostic, ScenarioError};
use toml::de::{DeTable, ValueDeserializer};

use super::spec::{
    BacksteppingSpec, Common, ComputedTorqueSpec, ControllerSpec, OpenLoopSpec, PdSpec, PlantSpec,
    Scenario,
};

impl Kinded for ControllerSpec {
    const SECTION: &'static str = "controller";
    const KINDS: &'static [&'static str] = &[
        "pd",
        "computed_torque",
        "backstepping",
        "neuroadaptive_backstepping",
        "none",
    ];
    fn from_kind(kind: &str, table: ValueDeserializer<'_>) -> Result<Self, toml::de::Error> {
        match kind {
            "pd" => PdSpec::deserialize(table).map(ControllerSpec::Pd),
            "computed_torque" => {
                ComputedTorqueSpec::deserialize(table).map(ControllerSpec::ComputedTorque)
            }
            "backstepping" => {
                BacksteppingSpec::deserialize(table).map(ControllerSpec::Backstepping)
            }
            "neuroadaptive_backstepping" => {
                BacksteppingSpec::deserialize(table).map(ControllerSpec::Neuroadaptive)
            }
            "none" => OpenLoopSpec::deserialize(table).map(ControllerSpec::None),
            _ => unreachable!("kind checked against KINDS"),
        }
    }
}

/// Parses scenario `source` (read from `file`, for the messages), without
/// validating values.
pub(super) fn parse(file: &Path, source: &str) -> Result<Scenario, ScenarioError> {
    let fail = |span: Range<usize>, message: String, allowed: Option<String>| {
        let field = DeTable::parse(source)
            .map(|doc| field_of_error(doc.get_ref(), span.clone(), &message, source.len()))
            .unwrap_or_default();
        ScenarioError::Invalid(vec![Diagnostic::at(
            file, source, span, field, message, allowed,
        )])
    };
    let from_toml =
        |e: toml::de::Error| fail(e.span().unwrap_or(0..0), e.message().to_string(), None);

    let mut doc = DeTable::parse(source).map_err(from_toml)?;
    let whole = doc.span();
    let mut plant =
        take_kinded::<PlantSpec>(doc.get_mut(), whole.clone()).map_err(|e| e.into_error(&fail))?;
    // An FMU (or the scenario exported as one) is named relative to the
    // scenario file.
    if let (PlantSpec::Fmu(fmu), Some(dir)) = (&mut plant, file.parent()) {
        for path in [&mut fmu.file, &mut fmu.export].into_iter().flatten() {
            *path = dir.join(&*path);
        }
    }
    let mut controller =
        take_kinded::<ControllerSpec>(doc.get_mut(), whole).map_err(|e| e.into_error(&fail))?;
    // A network file is named relative to the scenario file.
    if let ControllerSpec::Neuroadaptive(BacksteppingSpec {
        network: Some(network),
        ..
    }) = &mut controller
        && let (Some(net), Some(dir)) = (&mut network.file, file.parent())
    {
        *net = dir.join(&*net);
    }
    let common = Common::deserialize(toml::de::Deserializer::from(doc)).map_err(from_toml)?;
    Ok(Scenario {
        name: common.name,
        description: common.description,
        duration_s: common.duration_s,
        seed: common.seed,
        timing: common.timing,
        plant,
        controller,
        reference: common.reference,
        sensors: common.sensors,
        actuators: common.actuators,
        score: common.score,
        gate: common.gate,
        limits: common.limits,
        model_error: common.model_error,
        model: common.model,
        plan: common.plan,
    })
}
