//! A scenario's mapping of ports to FMU variables, checked against the
//! FMU's model description: every name exists, inputs are float inputs
//! (FMI 2.0 Real, FMI 3.0 Float64), outputs are numeric outputs (or
//! locals) of any type, events are scalar String outputs (or locals),
//! start values fit their scalar variable's type and range. A name that
//! does not exist is reported with the closest names there are. An FMI 3.0
//! array variable maps to as many elements of its port as it holds.

use super::description::{
    Causality, FmiVersion, ModelDescription, Variability, Variable, VariableType,
};
use std::path::Path;

use super::{Start, Value, archive};
use crate::scenario::{FmuBackend, FmuPlantSpec, Problem, StartValue};

/// A port and the value references of its elements, with their unit.
#[derive(Debug, Clone, PartialEq)]
pub struct PortMap {
    /// The port's name.
    pub port: String,
    /// One value reference per element.
    pub value_references: Vec<u32>,
    /// The type of each variable.
    pub types: Vec<VariableType>,
    /// How many values each variable holds (1 but for FMI 3.0 arrays).
    pub sizes: Vec<usize>,
    /// The unit of the first variable (empty if none).
    pub unit: String,
}

impl PortMap {
    /// How many elements the port has: the values of its variables.
    pub fn size(&self) -> usize {
        self.sizes.iter().sum()
    }
}

/// A checked mapping.
#[derive(Debug, Clone, PartialEq)]
pub struct Mapping {
    /// Input ports, in the spec's (sorted) order.
    pub inputs: Vec<PortMap>,
    /// Output ports, in the spec's (sorted) order.
    pub outputs: Vec<PortMap>,
    /// The String variables whose changes are logged, name and value
    /// reference, in the spec's order.
    pub events: Vec<(String, u32)>,
    /// Start values.
    pub values: Vec<Start>,
}

/// The mapping of `spec` on the FMU at `fmu` (the file `spec` names, or
/// settle's export of the plant it names), with everything about the
/// FMU's fit to its backend.
///
/// # Errors
///
/// An FMU that cannot be read, a backend that cannot run it, and every
/// name that does not exist or does not fit, as problems at their fields.
pub fn fit(spec: &FmuPlantSpec, fmu: &Path) -> Result<Mapping, Vec<Problem>> {
    let field = if spec.file.is_some() {
        "plant.file"
    } else {
        "plant.export"
    };
    let description = archive::read_description(fmu).map_err(|e| {
        vec![problem(
            field,
            e.to_string(),
            "an FMI 2.0 FMU (co-simulation or model exchange) or an FMI 3.0 co-simulation FMU",
        )]
    })?;
    let mut problems = Vec::new();
    if let Err(e) = archive::check_binary(fmu, &description) {
        problems.push(problem(
            field,
            e.to_string(),
            format!(
                "an FMU with a binary for this platform (binaries/{}/)",
                description.version.platform()
            ),
        ));
    }
    if spec.python.is_some() && spec.backend == FmuBackend::Native {
        problems.push(problem(
            "plant.python",
            "an interpreter for the native backend",
            "`python` with backend = \"fmpy\" only",
        ));
    }
    if spec.backend == FmuBackend::Native && description.needs_python_host() {
        problems.push(problem(
            "plant.backend",
            format!(
                "the FMU was made by {}, whose binary runs its model in the host's \
                 Python; the native backend cannot run it",
                description
                    .generation_tool
                    .as_deref()
                    .unwrap_or("PythonFMU")
            ),
            "backend = \"fmpy\" for this FMU",
        ));
    }
    match map(spec, &description) {
        Ok(mapping) if problems.is_empty() => Ok(mapping),
        Ok(_) => Err(problems),
        Err(found) => {
            problems.extend(found);
            Err(problems)
        }
    }
}

/// The mapping of `spec` on `description`.
///
/// # Errors
///
/// Every name that does not exist or does not fit, as problems at its
/// field (`plant.outputs.q`, `plant.start.mass_kg`, …).
pub fn map(spec: &FmuPlantSpec, description: &ModelDescription) -> Result<Mapping, Vec<Problem>> {
    let mut problems = Vec::new();
    let mut ports = |section: &str,
                     table: &std::collections::BTreeMap<String, Vec<String>>,
                     want: &[Causality],
                     types: &[VariableType]| {
        table
            .iter()
            .map(|(port, names)| {
                let path = format!("plant.{section}.{port}");
                if names.is_empty() {
                    problems.push(problem(
                        &path,
                        "no variables",
                        "one FMU variable per element",
                    ));
                }
                let vars: Vec<_> = names
                    .iter()
                    .filter_map(|name| lookup(description, name, &path, want, types, &mut problems))
                    .collect();
                PortMap {
                    port: port.clone(),
                    value_references: vars.iter().map(|v| v.value_reference).collect(),
                    types: vars.iter().map(|v| v.kind).collect(),
                    sizes: vars.iter().map(|v| v.size()).collect(),
                    unit: vars
                        .first()
                        .and_then(|v| v.unit.clone())
                        .unwrap_or_default(),
                }
            })
            .collect::<Vec<_>>()
    };
    let (floats, numbers): (&[VariableType], &[VariableType]) = match description.version {
        FmiVersion::Fmi2 => (
            &[VariableType::Real],
            &[
                VariableType::Real,
                VariableType::Integer,
                VariableType::Enumeration,
                VariableType::Boolean,
            ],
        ),
        FmiVersion::Fmi3 => (&[VariableType::Float64], &VariableType::FMI3_NUMBERS),
    };
    let inputs = ports("inputs", &spec.inputs, &[Causality::Input], floats);
    let outputs = ports(
        "outputs",
        &spec.outputs,
        &[Causality::Output, Causality::Local],
        numbers,
    );
    let events = spec
        .events
        .iter()
        .enumerate()
        .filter_map(|(k, name)| {
            let path = format!("plant.events[{k}]");
            let found = lookup(
                description,
                name,
                &path,
                &[Causality::Output, Causality::Local],
                &[VariableType::String],
                &mut problems,
            );
            let scalar = found.filter(|v| {
                v.size() == 1 || {
                    problems.push(problem(
                        &path,
                        format!("\"{name}\" is an array of {} strings", v.size()),
                        "a scalar String output or local",
                    ));
                    false
                }
            });
            scalar.map(|v| (name.clone(), v.value_reference))
        })
        .collect();
    let values = spec
        .start
        .iter()
        .filter_map(|(name, value)| start_value(description, name, value, &mut problems))
        .collect();
    if problems.is_empty() {
        Ok(Mapping {
            inputs,
            outputs,
            events,
            values,
        })
    } else {
        Err(problems)
    }
}

/// The variable `name` of one of the causalities `want` and one of the
/// types `types`.
fn lookup<'a>(
    description: &'a ModelDescription,
    name: &str,
    path: &str,
    want: &[Causality],
    types: &[VariableType],
    problems: &mut Vec<Problem>,
) -> Option<&'a Variable> {
    let or = |mut words: Vec<String>| {
        let last = words.pop().unwrap_or_default();
        match words.is_empty() {
            true => last,
            false => format!("{} or {last}", words.join(", ")),
        }
    };
    let wanted = format!(
        "a {} {}",
        or(types.iter().map(ToString::to_string).collect()),
        or(want.iter().map(ToString::to_string).collect())
    );
    let Some(var) = description.variable(name) else {
        problems.push(unknown(
            description,
            name,
            path,
            &format!("{wanted} of the FMU"),
        ));
        return None;
    };
    if !want.contains(&var.causality) || !types.contains(&var.kind) {
        problems.push(problem(
            path,
            format!("\"{name}\" is a {} {}", var.kind, var.causality),
            wanted,
        ));
        return None;
    }
    Some(var)
}

/// The start value of variable `name`, typed as the variable.
fn start_value(
    description: &ModelDescription,
    name: &str,
    value: &StartValue,
    problems: &mut Vec<Problem>,
) -> Option<Start> {
    let path = format!("plant.start.{name}");
    let settable = "a scalar parameter, input or variable with a start value, not a constant";
    let Some(var) = description.variable(name) else {
        problems.push(unknown(description, name, &path, settable));
        return None;
    };
    let can_set = var.variability != Variability::Constant
        && var.size() == 1
        && (matches!(var.causality, Causality::Parameter | Causality::Input)
            || var.start.is_some());
    if !can_set {
        let what = match var.size() {
            1 => format!("a {} {:?} variable", var.causality, var.variability),
            n => format!("an array of {n} values"),
        };
        problems.push(problem(&path, format!("\"{name}\" is {what}"), settable));
        return None;
    }
    let typed = typed(var.kind, value);
    if typed.is_none() {
        problems.push(problem(
            &path,
            format!("{value:?} does not fit \"{name}\", a {} variable", var.kind),
            allowed_value(var.kind),
        ));
    }
    typed.map(|value| Start {
        value_reference: var.value_reference,
        kind: var.kind,
        value,
    })
}

/// `value` as a value of type `kind`, if it is one (an integer within the
/// type's range).
fn typed(kind: VariableType, value: &StartValue) -> Option<Value> {
    use VariableType as T;
    match (kind, value) {
        (T::Real | T::Float64 | T::Float32, StartValue::Real(x)) => Some(Value::Real(*x)),
        (T::Real | T::Float64 | T::Float32, StartValue::Integer(i)) => Some(Value::Real(*i as f64)),
        (_, StartValue::Integer(i)) => {
            let (low, high) = kind.integer_range()?;
            (low..=high)
                .contains(&i128::from(*i))
                .then_some(Value::Integer(*i))
        }
        (T::Boolean, StartValue::Boolean(b)) => Some(Value::Boolean(*b)),
        (T::String, StartValue::String(s)) => Some(Value::String(s.clone())),
        _ => None,
    }
}

/// What a start value of type `kind` may be.
fn allowed_value(kind: VariableType) -> String {
    use VariableType as T;
    match kind {
        T::Real | T::Float64 | T::Float32 => "a number".into(),
        T::Integer | T::Enumeration => "a 32-bit integer".into(),
        T::Boolean => "true or false".into(),
        T::String => "a string".into(),
        T::Binary | T::Clock => format!("nothing: settle sets no {kind} variable"),
        _ => match kind.integer_range() {
            Some((low, high)) => format!("an integer from {low} to {high}"),
            None => format!("a {kind} value"),
        },
    }
}

/// A problem for a name the FMU does not have, with its closest names.
fn unknown(description: &ModelDescription, name: &str, path: &str, allowed: &str) -> Problem {
    let hint = crate::similar::hint(name, description.variables.iter().map(|v| v.name.as_str()));
    problem(
        path,
        format!("the FMU has no variable \"{name}\"{hint}"),
        allowed,
    )
}

fn problem(path: &str, message: impl Into<String>, allowed: impl Into<String>) -> Problem {
    Problem {
        path: path.to_string(),
        message: message.into(),
        allowed: allowed.into(),
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;

    const DESCRIPTION: &str = r#"<fmiModelDescription fmiVersion="2.0" modelName="m" guid="g">
  <CoSimulation modelIdentifier="m"/>
  <ModelVariables>
    <ScalarVariable name="force" valueReference="0" causality="input"><Real start="0" unit="N"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="v" valueReference="2" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="mass_kg" valueReference="3" causality="parameter" variability="fixed"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="steps" valueReference="4" causality="parameter" variability="fixed"><Integer start="1"/></ScalarVariable>
    <ScalarVariable name="g" valueReference="5" causality="local" variability="constant"><Real start="9.81"/></ScalarVariable>
    <ScalarVariable name="phase" valueReference="0" causality="output"><String/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>"#;

    fn spec(
        inputs: &[(&str, &[&str])],
        outputs: &[(&str, &[&str])],
        start: &[(&str, StartValue)],
    ) -> FmuPlantSpec {
        let table = |pairs: &[(&str, &[&str])]| -> BTreeMap<String, Vec<String>> {
            pairs
                .iter()
                .map(|(k, v)| (k.to_string(), v.iter().map(|s| s.to_string()).collect()))
                .collect()
        };
        FmuPlantSpec {
            file: Some("m.fmu".into()),
            export: None,
            backend: FmuBackend::Native,
            python: None,
            step_timeout_s: 1.0,
            inputs: table(inputs),
            outputs: table(outputs),
            events: Vec::new(),
            start: start
                .iter()
                .map(|(k, v)| (k.to_string(), v.clone()))
                .collect(),
        }
    }

    fn description() -> ModelDescription {
        ModelDescription::parse(DESCRIPTION).unwrap()
    }

    #[test]
    fn maps_ports_to_value_references_and_types_start_values() {
        let s = spec(
            &[("tau", &["force"])],
            &[("q", &["x"]), ("qd", &["v"])],
            &[
                ("mass_kg", StartValue::Integer(2)),
                ("steps", StartValue::Integer(4)),
            ],
        );
        let m = map(&s, &description()).unwrap();
        assert_eq!(m.inputs[0].value_references, [0]);
        assert_eq!(m.inputs[0].unit, "N");
        assert_eq!(
            m.outputs
                .iter()
                .map(|p| (p.port.as_str(), p.value_references[0]))
                .collect::<Vec<_>>(),
            [("q", 1), ("qd", 2)]
        );
        let values: Vec<_> = m
            .values
            .iter()
            .map(|s| (s.value_reference, s.value.clone()))
            .collect();
        assert_eq!(values, [(3, Value::Real(2.0)), (4, Value::Integer(4))]);
    }

    #[test]
    fn events_are_string_outputs_and_nothing_else() {
        let mut s = spec(&[], &[("q", &["x"])], &[]);
        s.events = vec!["phase".into(), "x".into(), "phse".into()];
        let problems = map(&s, &description()).unwrap_err();
        assert_eq!(problems.len(), 2, "{problems:?}");
        assert_eq!(problems[0].path, "plant.events[1]");
        assert_eq!(problems[0].message, r#""x" is a Real output"#);
        assert_eq!(problems[0].allowed, "a String output or local");
        assert_eq!(problems[1].path, "plant.events[2]");
        assert!(problems[1].message.contains(r#""phase""#), "{problems:?}");
        s.events.truncate(1);
        assert_eq!(
            map(&s, &description()).unwrap().events,
            [("phase".to_string(), 0)]
        );
    }

    #[test]
    fn fmi3_maps_arrays_to_their_size_and_holds_integers_to_their_type() {
        let description = ModelDescription::parse(
            r#"<fmiModelDescription fmiVersion="3.0" modelName="m" instantiationToken="t">
  <CoSimulation modelIdentifier="m"/>
  <ModelVariables>
    <Float64 name="u" valueReference="1" causality="input" start="0"/>
    <Float32 name="w" valueReference="2" causality="input" start="0"/>
    <Float32 name="y" valueReference="3" causality="output"><Dimension start="3"/></Float32>
    <UInt8 name="n" valueReference="4" causality="parameter" variability="fixed" start="1"/>
    <Int16 name="grid" valueReference="5" causality="parameter" variability="fixed" start="0 0"><Dimension start="2"/></Int16>
  </ModelVariables>
</fmiModelDescription>"#,
        )
        .unwrap();
        let s = spec(
            &[("tau", &["u"])],
            &[("q", &["y"])],
            &[("n", StartValue::Integer(255))],
        );
        let m = map(&s, &description).unwrap();
        assert_eq!(
            (m.outputs[0].size(), m.outputs[0].types[0]),
            (3, VariableType::Float32)
        );
        assert_eq!(m.values[0].kind, VariableType::UInt8);
        let s = spec(
            &[("tau", &["w"])],
            &[("q", &["y"])],
            &[
                ("n", StartValue::Integer(256)),
                ("grid", StartValue::Integer(1)),
            ],
        );
        let problems = map(&s, &description).unwrap_err();
        let at = |path: &str| problems.iter().find(|p| p.path == path).unwrap();
        assert_eq!(at("plant.inputs.tau").allowed, "a Float64 input");
        assert_eq!(at("plant.start.n").allowed, "an integer from 0 to 255");
        assert!(
            at("plant.start.grid")
                .message
                .contains("an array of 2 values")
        );
        assert_eq!(problems.len(), 3, "{problems:?}");
    }

    #[test]
    fn every_bad_name_is_a_problem_at_its_field_with_close_matches() {
        let s = spec(
            &[("tau", &["forse"])],
            &[("q", &["x"]), ("qd", &["force"])],
            &[
                ("mas_kg", StartValue::Real(1.0)),
                ("steps", StartValue::Real(1.5)),
                ("g", StartValue::Real(1.0)),
            ],
        );
        let problems = map(&s, &description()).unwrap_err();
        let at = |path: &str| {
            problems
                .iter()
                .find(|p| p.path == path)
                .unwrap_or_else(|| panic!("no problem at {path}: {problems:?}"))
        };
        let typo = at("plant.inputs.tau");
        assert!(typo.message.contains(r#"no variable "forse""#), "{typo:?}");
        assert!(typo.message.contains(r#""force""#), "{typo:?}");
        assert!(at("plant.outputs.qd").message.contains("is a Real input"));
        assert!(at("plant.start.mas_kg").message.contains(r#""mass_kg""#));
        assert_eq!(at("plant.start.steps").allowed, "a 32-bit integer");
        assert!(at("plant.start.g").message.contains("Constant"));
        assert_eq!(problems.len(), 5, "{problems:?}");
    }
}
