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
use toml::Spanned;
use toml::de::{DeTable, DeValue, ValueDeserializer};

use super::diagnostic::{Diagnostic, ScenarioError};
use super::spec::{
    BacksteppingSpec, Common, ComputedTorqueSpec, ControllerSpec, PdSpec, PlantSpec, Scenario,
};

/// A section whose parameters depend on its `kind`.
trait Kinded: Sized {
    /// The section's name in the file.
    const SECTION: &'static str;
    /// The kinds there are.
    const KINDS: &'static [&'static str];
    /// The section of kind `kind` (one of [`Kinded::KINDS`]) from the rest
    /// of its table.
    fn from_kind(kind: &str, table: ValueDeserializer<'_>) -> Result<Self, toml::de::Error>;
}

impl Kinded for PlantSpec {
    const SECTION: &'static str = "plant";
    const KINDS: &'static [&'static str] = &[
        "flexible_joint",
        "flexible_joint_arm",
        "rapier.flexible_joint_arm",
        "rapier.flexible_link_arm",
        "fmu",
    ];
    fn from_kind(kind: &str, table: ValueDeserializer<'_>) -> Result<Self, toml::de::Error> {
        match kind {
            "flexible_joint" => Deserialize::deserialize(table).map(PlantSpec::FlexibleJoint),
            "flexible_joint_arm" => {
                Deserialize::deserialize(table).map(PlantSpec::FlexibleJointArm)
            }
            "rapier.flexible_joint_arm" => {
                Deserialize::deserialize(table).map(PlantSpec::RapierFlexibleJointArm)
            }
            "rapier.flexible_link_arm" => {
                Deserialize::deserialize(table).map(PlantSpec::RapierFlexibleLinkArm)
            }
            "fmu" => Deserialize::deserialize(table).map(PlantSpec::Fmu),
            _ => unreachable!("kind checked against KINDS"),
        }
    }
}

impl Kinded for ControllerSpec {
    const SECTION: &'static str = "controller";
    const KINDS: &'static [&'static str] = &[
        "pd",
        "computed_torque",
        "backstepping",
        "neuroadaptive_backstepping",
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
        plan: common.plan,
    })
}

/// Parses a document holding a `[plant]` table (read from `file`, for the
/// messages), without validating values: what settle's exported FMUs read
/// from their resources.
pub(super) fn parse_plant(file: &Path, source: &str) -> Result<PlantSpec, ScenarioError> {
    let fail = |span: Range<usize>, message: String, allowed: Option<String>| {
        ScenarioError::Invalid(vec![Diagnostic::at(
            file,
            source,
            span,
            "plant".into(),
            message,
            allowed,
        )])
    };
    let mut doc = DeTable::parse(source)
        .map_err(|e| fail(e.span().unwrap_or(0..0), e.message().to_string(), None))?;
    let whole = doc.span();
    take_kinded::<PlantSpec>(doc.get_mut(), whole).map_err(|e| e.into_error(&fail))
}

/// An error found while taking a kinded section out of the document.
enum KindError {
    Toml(toml::de::Error),
    At {
        span: Range<usize>,
        message: String,
        allowed: Option<String>,
    },
}

impl KindError {
    fn into_error(
        self,
        fail: &impl Fn(Range<usize>, String, Option<String>) -> ScenarioError,
    ) -> ScenarioError {
        match self {
            KindError::Toml(e) => fail(e.span().unwrap_or(0..0), e.message().to_string(), None),
            KindError::At {
                span,
                message,
                allowed,
            } => fail(span, message, allowed),
        }
    }
}

/// Removes section `S::SECTION` from `doc` and reads it by its `kind`.
fn take_kinded<S: Kinded>(doc: &mut DeTable<'_>, whole: Range<usize>) -> Result<S, KindError> {
    let kinds = || Some(format!("kind = one of {}", quoted(S::KINDS)));
    let Some(section) = doc.remove(S::SECTION) else {
        return Err(KindError::At {
            span: whole.start..whole.start,
            message: format!("missing table `[{}]`", S::SECTION),
            allowed: kinds(),
        });
    };
    let span = section.span();
    let DeValue::Table(mut table) = section.into_inner() else {
        return Err(KindError::At {
            span,
            message: format!("`{}` must be a table", S::SECTION),
            allowed: kinds(),
        });
    };
    let kind = match table.remove("kind") {
        None => {
            return Err(KindError::At {
                span,
                message: format!("missing field `kind` in `[{}]`", S::SECTION),
                allowed: kinds(),
            });
        }
        Some(kind) => kind,
    };
    let kind_span = kind.span();
    let name = match kind.get_ref().as_str() {
        Some(name) if S::KINDS.contains(&name) => name.to_string(),
        Some(name) => {
            return Err(KindError::At {
                span: kind_span,
                message: format!("unknown {} kind `{name}`", S::SECTION),
                allowed: kinds(),
            });
        }
        None => {
            return Err(KindError::At {
                span: kind_span,
                message: "`kind` must be a string".into(),
                allowed: kinds(),
            });
        }
    };
    let rest = Spanned::new(span, DeValue::Table(table));
    S::from_kind(&name, ValueDeserializer::from(rest)).map_err(KindError::Toml)
}

/// `"a"`, `"b"` or `"c"`.
fn quoted(names: &[&str]) -> String {
    let names: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
    names.join(", ")
}

/// The dotted path of the field an error at byte `span` is about: the
/// deepest key whose key or value holds the span's start; for "missing
/// field `x`" errors, which point at the table that lacks it, that table's
/// path and `x`. Empty when the span is the whole document.
pub(super) fn field_of_error(
    doc: &DeTable<'_>,
    span: Range<usize>,
    message: &str,
    len: usize,
) -> String {
    let whole = span.start == 0 && (span.is_empty() || span.end >= len);
    let mut path = if whole {
        Vec::new()
    } else {
        path_at(doc, span.start)
    };
    if let Some(missing) = message
        .strip_prefix("missing field `")
        .and_then(|m| m.split('`').next())
    {
        path.push(missing.to_string());
    }
    path.join(".")
}

/// Keys down to the deepest one whose key or value holds byte `offset`.
fn path_at(table: &DeTable<'_>, offset: usize) -> Vec<String> {
    for (key, value) in table.iter() {
        if let DeValue::Table(inner) = value.get_ref() {
            let mut inside = path_at(inner, offset);
            if !inside.is_empty() || value.span().contains(&offset) || key.span().contains(&offset)
            {
                inside.insert(0, key.get_ref().to_string());
                return inside;
            }
        } else if key.span().contains(&offset) || value.span().contains(&offset) {
            return vec![key.get_ref().to_string()];
        }
    }
    Vec::new()
}

/// The span of the value at dotted `path` (or of the deepest table on the
/// way that exists), for errors found after parsing.
pub(super) fn span_of(doc: &DeTable<'_>, path: &str) -> Option<Range<usize>> {
    let mut table = doc;
    let mut found = None;
    for part in path.split('.') {
        let (key, value) = table.get_key_value(part)?;
        found = Some(if matches!(value.get_ref(), DeValue::Table(_)) {
            key.span()
        } else {
            value.span()
        });
        match value.get_ref() {
            DeValue::Table(inner) => table = inner,
            _ => break,
        }
    }
    found
}
