//! `modelDescription.xml` of an FMI 2.0 FMU, co-simulation or model
//! exchange: what the harness needs of it, read with limits.
//!
//! An FMU is untrusted input, so the text is bounded in size
//! ([`MAX_XML_BYTES`]) and nodes ([`MAX_XML_NODES`]) and DTDs are refused.
//! Only what a co-simulation run uses is kept: the identity (GUID, model
//! identifier), the generating tool (to recognise FMUs that need a Python
//! host) and the scalar variables.

use std::fmt;

/// Largest `modelDescription.xml` read (bytes).
pub const MAX_XML_BYTES: u64 = 16 << 20;
/// Largest number of XML nodes parsed.
pub const MAX_XML_NODES: u32 = 1_000_000;

/// Why a model description is not usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DescriptionError {
    /// Not well-formed XML, or over the node limit.
    #[error("modelDescription.xml is not well-formed XML: {0}")]
    Xml(String),
    /// Well-formed but not what FMI 2.0 co-simulation requires.
    #[error("modelDescription.xml: {0}")]
    Invalid(String),
}

/// The root attributes and variables of a model description.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    /// `fmiVersion` (always `2.0` once parsed).
    pub fmi_version: String,
    /// `modelName`.
    pub model_name: String,
    /// `guid`, passed back to `fmi2Instantiate`.
    pub guid: String,
    /// `generationTool`, if given.
    pub generation_tool: Option<String>,
    /// The `modelIdentifier` of the interface settle runs: the binary's
    /// file stem.
    pub model_identifier: String,
    /// Which interface settle runs the FMU through.
    pub interface: Interface,
    /// `DefaultExperiment/@stepSize`, if given (s).
    pub default_step_s: Option<f64>,
    /// `ModelVariables`, in file order.
    pub variables: Vec<ScalarVariable>,
}

/// The FMI 2.0 interface an FMU is run through: co-simulation where it has
/// one, else model exchange.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interface {
    /// `<CoSimulation>`: the FMU integrates itself in `fmi2DoStep`.
    CoSimulation,
    /// `<ModelExchange>` only: settle integrates its continuous states.
    ModelExchange {
        /// How many continuous states (the `Derivatives` of
        /// `ModelStructure`).
        states: usize,
        /// `numberOfEventIndicators`.
        event_indicators: usize,
    },
}

/// One `ScalarVariable`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarVariable {
    /// `name`, unique within the FMU.
    pub name: String,
    /// `valueReference`.
    pub value_reference: u32,
    /// `causality`.
    pub causality: Causality,
    /// `variability`.
    pub variability: Variability,
    /// The type element's name.
    pub kind: VariableType,
    /// The type element's `start`, as written.
    pub start: Option<String>,
    /// The type element's `unit`, if given.
    pub unit: Option<String>,
}

/// `ScalarVariable/@causality` (FMI 2.0 §2.2.7).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set before initialization, fixed or tunable.
    Parameter,
    /// Computed from parameters.
    CalculatedParameter,
    /// Set by the environment during simulation.
    Input,
    /// Read by the environment.
    Output,
    /// Internal.
    Local,
    /// The independent variable (time).
    Independent,
}

/// `ScalarVariable/@variability` (FMI 2.0 §2.2.7).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    /// Never changes.
    Constant,
    /// Fixed after initialization.
    Fixed,
    /// Changes only at events, set by the environment.
    Tunable,
    /// Changes only at events.
    Discrete,
    /// Changes continuously.
    Continuous,
}

/// The type of a variable: the child element of `ScalarVariable`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VariableType {
    /// `<Real>`: f64.
    Real,
    /// `<Integer>`: i32.
    Integer,
    /// `<Boolean>`.
    Boolean,
    /// `<String>`.
    String,
    /// `<Enumeration>` (set as an integer).
    Enumeration,
}

impl fmt::Display for Causality {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
        })
    }
}

impl fmt::Display for VariableType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            VariableType::Real => "Real",
            VariableType::Integer => "Integer",
            VariableType::Boolean => "Boolean",
            VariableType::String => "String",
            VariableType::Enumeration => "Enumeration",
        })
    }
}

impl ModelDescription {
    /// Parses the text of a `modelDescription.xml`.
    ///
    /// # Errors
    ///
    /// When the text is larger than [`MAX_XML_BYTES`], not well-formed, has
    /// more than [`MAX_XML_NODES`] nodes, is not FMI 2.0, declares no
    /// co-simulation interface, or has a variable without a valid name,
    /// value reference, causality, variability or type.
    pub fn parse(text: &str) -> Result<Self, DescriptionError> {
        if text.len() as u64 > MAX_XML_BYTES {
            return Err(DescriptionError::Invalid(format!(
                "{} bytes, more than the {MAX_XML_BYTES} allowed",
                text.len()
            )));
        }
        let options = roxmltree::ParsingOptions {
            allow_dtd: false,
            nodes_limit: MAX_XML_NODES,
            ..roxmltree::ParsingOptions::default()
        };
        let doc = roxmltree::Document::parse_with_options(text, options)
            .map_err(|e| DescriptionError::Xml(e.to_string()))?;
        let root = doc.root_element();
        if root.tag_name().name() != "fmiModelDescription" {
            return invalid(format!(
                "the root element is <{}>, not <fmiModelDescription>",
                root.tag_name().name()
            ));
        }
        let fmi_version = required(root, "fmiVersion")?;
        if fmi_version != "2.0" {
            return invalid(format!(
                "fmiVersion is \"{fmi_version}\"; settle runs FMI 2.0 FMUs only"
            ));
        }
        let (interface, element) = match (child(root, "CoSimulation"), child(root, "ModelExchange"))
        {
            (Some(cs), _) => (Interface::CoSimulation, cs),
            (None, Some(me)) => (model_exchange(root)?, me),
            (None, None) => {
                return invalid(
                    "neither <CoSimulation> nor <ModelExchange>: no interface to run".to_string(),
                );
            }
        };
        let default_step_s =
            match child(root, "DefaultExperiment").and_then(|e| e.attribute("stepSize")) {
                Some(s) => Some(number(s, "DefaultExperiment/@stepSize")?),
                None => None,
            };
        let variables = match child(root, "ModelVariables") {
            Some(list) => list
                .children()
                .filter(|n| n.has_tag_name("ScalarVariable"))
                .map(scalar_variable)
                .collect::<Result<_, _>>()?,
            None => Vec::new(),
        };
        Ok(ModelDescription {
            fmi_version: fmi_version.to_string(),
            model_name: required(root, "modelName")?.to_string(),
            guid: required(root, "guid")?.to_string(),
            generation_tool: root.attribute("generationTool").map(str::to_string),
            model_identifier: required(element, "modelIdentifier")?.to_string(),
            interface,
            default_step_s,
            variables,
        })
    }

    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Option<&ScalarVariable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// Whether the FMU was made by PythonFMU, whose binary runs the model in
    /// the host process's Python interpreter.
    pub fn needs_python_host(&self) -> bool {
        self.generation_tool
            .as_deref()
            .is_some_and(|tool| tool.to_ascii_lowercase().starts_with("pythonfmu"))
    }
}

/// The model-exchange interface of `root`: its states (the `Derivatives`
/// unknowns of `ModelStructure`) and event indicators.
fn model_exchange(root: roxmltree::Node<'_, '_>) -> Result<Interface, DescriptionError> {
    let states = child(root, "ModelStructure")
        .and_then(|s| child(s, "Derivatives"))
        .map_or(0, |d| {
            d.children().filter(|n| n.has_tag_name("Unknown")).count()
        });
    let event_indicators = match root.attribute("numberOfEventIndicators") {
        Some(n) => n.parse::<usize>().map_err(|_| {
            DescriptionError::Invalid(format!("numberOfEventIndicators is \"{n}\", not a count"))
        })?,
        None => 0,
    };
    Ok(Interface::ModelExchange {
        states,
        event_indicators,
    })
}

/// One `ScalarVariable` element.
fn scalar_variable(node: roxmltree::Node<'_, '_>) -> Result<ScalarVariable, DescriptionError> {
    let name = required(node, "name")?;
    let at = |what: &str| format!("variable \"{name}\": {what}");
    let value_reference = required(node, "valueReference")?
        .parse::<u32>()
        .map_err(|_| DescriptionError::Invalid(at("valueReference is not a u32")))?;
    let causality = match node.attribute("causality").unwrap_or("local") {
        "parameter" => Causality::Parameter,
        "calculatedParameter" => Causality::CalculatedParameter,
        "input" => Causality::Input,
        "output" => Causality::Output,
        "local" => Causality::Local,
        "independent" => Causality::Independent,
        other => return invalid(at(&format!("unknown causality \"{other}\""))),
    };
    let variability = match node.attribute("variability").unwrap_or("continuous") {
        "constant" => Variability::Constant,
        "fixed" => Variability::Fixed,
        "tunable" => Variability::Tunable,
        "discrete" => Variability::Discrete,
        "continuous" => Variability::Continuous,
        other => return invalid(at(&format!("unknown variability \"{other}\""))),
    };
    let Some(element) = node.children().find(roxmltree::Node::is_element) else {
        return invalid(at("no type element (<Real>, <Integer>, …)"));
    };
    let kind = match element.tag_name().name() {
        "Real" => VariableType::Real,
        "Integer" => VariableType::Integer,
        "Boolean" => VariableType::Boolean,
        "String" => VariableType::String,
        "Enumeration" => VariableType::Enumeration,
        other => return invalid(at(&format!("unknown type element <{other}>"))),
    };
    Ok(ScalarVariable {
        name: name.to_string(),
        value_reference,
        causality,
        variability,
        kind,
        start: element.attribute("start").map(str::to_string),
        unit: element.attribute("unit").map(str::to_string),
    })
}

/// The first child element of `node` called `name`.
fn child<'a, 'input>(
    node: roxmltree::Node<'a, 'input>,
    name: &str,
) -> Option<roxmltree::Node<'a, 'input>> {
    node.children().find(|n| n.has_tag_name(name))
}

/// Attribute `name` of `node`, which must be there.
fn required<'a>(node: roxmltree::Node<'a, '_>, name: &str) -> Result<&'a str, DescriptionError> {
    node.attribute(name).ok_or_else(|| {
        DescriptionError::Invalid(format!(
            "<{}> has no attribute `{name}`",
            node.tag_name().name()
        ))
    })
}

/// A number written in the XML.
fn number(text: &str, what: &str) -> Result<f64, DescriptionError> {
    text.trim()
        .parse()
        .map_err(|_| DescriptionError::Invalid(format!("{what} = \"{text}\" is not a number")))
}

fn invalid<T>(message: String) -> Result<T, DescriptionError> {
    Err(DescriptionError::Invalid(message))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPRING: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="spring" guid="{abc}"
    generationTool="PythonFMU 0.7.0">
  <CoSimulation modelIdentifier="Spring" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous"><Real/></ScalarVariable>
    <ScalarVariable name="force" valueReference="1" causality="input" variability="continuous"><Real start="0" unit="N"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="2" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="steps" valueReference="3" causality="parameter" variability="fixed"><Integer start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>"#;

    #[test]
    fn reads_identity_and_variables() {
        let md = ModelDescription::parse(SPRING).unwrap();
        assert_eq!(md.guid, "{abc}");
        assert_eq!(md.model_identifier, "Spring");
        assert_eq!(md.default_step_s, Some(0.001));
        assert_eq!(md.variables.len(), 4);
        let force = md.variable("force").unwrap();
        assert_eq!(
            (force.value_reference, force.causality, force.kind),
            (1, Causality::Input, VariableType::Real)
        );
        assert_eq!(force.unit.as_deref(), Some("N"));
        // Defaults of FMI 2.0: causality local, variability continuous.
        let x = md.variable("x").unwrap();
        assert_eq!(x.variability, Variability::Continuous);
        let steps = md.variable("steps").unwrap();
        assert_eq!(
            (steps.kind, steps.start.as_deref()),
            (VariableType::Integer, Some("1"))
        );
        assert!(md.needs_python_host());
    }

    #[test]
    fn a_model_exchange_fmu_is_read_with_its_states_and_event_indicators() {
        let me = SPRING
            .replace("<CoSimulation", "<ModelExchange")
            .replace(
                "<ModelStructure/>",
                "<ModelStructure><Derivatives><Unknown index=\"1\"/><Unknown index=\"2\"/>\
                 </Derivatives></ModelStructure>",
            )
            .replace(
                "guid=\"{abc}\"",
                "guid=\"{abc}\" numberOfEventIndicators=\"1\"",
            );
        let md = ModelDescription::parse(&me).unwrap();
        assert_eq!(
            md.interface,
            Interface::ModelExchange {
                states: 2,
                event_indicators: 1
            }
        );
        assert_eq!(md.model_identifier, "Spring");
        let both = SPRING.replace(
            "<CoSimulation",
            "<ModelExchange modelIdentifier=\"SpringME\"/>\n  <CoSimulation",
        );
        let md = ModelDescription::parse(&both).unwrap();
        assert_eq!(
            (md.interface, md.model_identifier.as_str()),
            (Interface::CoSimulation, "Spring")
        );
    }

    #[test]
    fn refuses_what_is_not_fmi2_co_simulation() {
        let fmi3 = SPRING.replace("fmiVersion=\"2.0\"", "fmiVersion=\"3.0\"");
        assert!(
            ModelDescription::parse(&fmi3)
                .unwrap_err()
                .to_string()
                .contains("FMI 2.0")
        );
        let none = SPRING.replace("<CoSimulation", "<Other");
        assert!(
            ModelDescription::parse(&none)
                .unwrap_err()
                .to_string()
                .contains("no interface")
        );
        let bad_vr = SPRING.replace("valueReference=\"2\"", "valueReference=\"-2\"");
        let err = ModelDescription::parse(&bad_vr).unwrap_err().to_string();
        assert!(
            err.contains("\"x\"") && err.contains("valueReference"),
            "{err}"
        );
        assert!(matches!(
            ModelDescription::parse("<fmiModelDescription"),
            Err(DescriptionError::Xml(_))
        ));
    }

    #[test]
    fn refuses_entity_tricks_and_node_floods() {
        let billion_laughs = r#"<?xml version="1.0"?><!DOCTYPE l [<!ENTITY a "aaaa">]>
<fmiModelDescription fmiVersion="2.0" modelName="&a;" guid="g"/>"#;
        assert!(matches!(
            ModelDescription::parse(billion_laughs),
            Err(DescriptionError::Xml(_))
        ));
        let flood = format!(
            "<fmiModelDescription>{}</fmiModelDescription>",
            "<a/>".repeat(MAX_XML_NODES as usize + 1)
        );
        assert!(matches!(
            ModelDescription::parse(&flood),
            Err(DescriptionError::Xml(_))
        ));
    }
}
