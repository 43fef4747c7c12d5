//! `modelDescription.xml` of an FMU — FMI 2.0 co-simulation or model
//! exchange, FMI 3.0 co-simulation — what the harness needs of it, read
//! with limits.
//!
//! An FMU is untrusted input, so the text is bounded in size
//! ([`MAX_XML_BYTES`]) and nodes ([`MAX_XML_NODES`]) and DTDs are refused.
//! Only what a run uses is kept: the identity (GUID or instantiation
//! token, model identifier), the generating tool (to recognise FMUs that
//! need a Python host) and the variables, FMI 3.0's arrays with their
//! sizes.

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
    /// Well-formed but not an FMU settle can run.
    #[error("modelDescription.xml: {0}")]
    Invalid(String),
}

/// The root attributes and variables of a model description.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    /// `fmiVersion`.
    pub version: FmiVersion,
    /// `modelName`.
    pub model_name: String,
    /// FMI 2.0's `guid` or FMI 3.0's `instantiationToken`, passed back
    /// when instantiating.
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
    pub variables: Vec<Variable>,
}

/// The FMI standard an FMU follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0: `fmi2*` functions, `ScalarVariable` elements.
    Fmi2,
    /// FMI 3.0: `fmi3*` functions, a typed element per variable, arrays.
    Fmi3,
}

impl FmiVersion {
    /// The folder of `binaries/` that holds this platform's binary.
    pub fn platform(self) -> &'static str {
        match self {
            FmiVersion::Fmi2 => "linux64",
            FmiVersion::Fmi3 => "x86_64-linux",
        }
    }
}

impl fmt::Display for FmiVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            FmiVersion::Fmi2 => "FMI 2.0",
            FmiVersion::Fmi3 => "FMI 3.0",
        })
    }
}

/// The interface an FMU is run through: co-simulation where it has one,
/// else (FMI 2.0 only) model exchange.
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

/// One variable: an FMI 2.0 `ScalarVariable`, or an FMI 3.0 typed
/// element, scalar or array.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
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
    /// The `start` value, as written.
    pub start: Option<String>,
    /// The `unit`, if given.
    pub unit: Option<String>,
    /// An FMI 3.0 array's sizes, one per `Dimension` (empty: a scalar).
    pub dimensions: Vec<usize>,
}

impl Variable {
    /// How many values the variable holds: 1 for a scalar, the product of
    /// the sizes for an array.
    pub fn size(&self) -> usize {
        self.dimensions.iter().product()
    }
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
    /// FMI 3.0: a parameter that sets an array's size.
    StructuralParameter,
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

/// The type of a variable, named as its element: FMI 2.0's child of
/// `ScalarVariable` (`Real`, `Integer`, `Boolean`, `String`,
/// `Enumeration`), or FMI 3.0's variable element (`Float64`, …,
/// `Boolean`, `String`, `Enumeration`, `Binary`, `Clock`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VariableType {
    /// FMI 2.0 `<Real>`: f64.
    Real,
    /// FMI 2.0 `<Integer>`: i32.
    Integer,
    /// `<Boolean>`: FMI 2.0's int, FMI 3.0's C `bool`.
    Boolean,
    /// `<String>`.
    String,
    /// `<Enumeration>`: set as FMI 2.0's Integer or FMI 3.0's Int64.
    Enumeration,
    /// FMI 3.0 `<Float64>`.
    Float64,
    /// FMI 3.0 `<Float32>`.
    Float32,
    /// FMI 3.0 `<Int8>`.
    Int8,
    /// FMI 3.0 `<UInt8>`.
    UInt8,
    /// FMI 3.0 `<Int16>`.
    Int16,
    /// FMI 3.0 `<UInt16>`.
    UInt16,
    /// FMI 3.0 `<Int32>`.
    Int32,
    /// FMI 3.0 `<UInt32>`.
    UInt32,
    /// FMI 3.0 `<Int64>`.
    Int64,
    /// FMI 3.0 `<UInt64>`.
    UInt64,
    /// FMI 3.0 `<Binary>`.
    Binary,
    /// FMI 3.0 `<Clock>`.
    Clock,
}

impl VariableType {
    /// Every FMI 3.0 type whose values are numbers (Boolean as 1 or 0).
    pub const FMI3_NUMBERS: [VariableType; 12] = [
        VariableType::Float64,
        VariableType::Float32,
        VariableType::Int8,
        VariableType::UInt8,
        VariableType::Int16,
        VariableType::UInt16,
        VariableType::Int32,
        VariableType::UInt32,
        VariableType::Int64,
        VariableType::UInt64,
        VariableType::Boolean,
        VariableType::Enumeration,
    ];

    /// The range of an integer type's values, as i128 (None: not an integer
    /// type). Enumerations are held to 32 bits, FMI 2.0's Integer.
    pub fn integer_range(self) -> Option<(i128, i128)> {
        Some(match self {
            VariableType::Integer | VariableType::Int32 | VariableType::Enumeration => {
                (i32::MIN.into(), i32::MAX.into())
            }
            VariableType::Int8 => (i8::MIN.into(), i8::MAX.into()),
            VariableType::UInt8 => (0, u8::MAX.into()),
            VariableType::Int16 => (i16::MIN.into(), i16::MAX.into()),
            VariableType::UInt16 => (0, u16::MAX.into()),
            VariableType::UInt32 => (0, u32::MAX.into()),
            VariableType::Int64 => (i64::MIN.into(), i64::MAX.into()),
            VariableType::UInt64 => (0, u64::MAX.into()),
            _ => return None,
        })
    }

    /// The element name of this type.
    pub fn name(self) -> &'static str {
        match self {
            VariableType::Real => "Real",
            VariableType::Integer => "Integer",
            VariableType::Boolean => "Boolean",
            VariableType::String => "String",
            VariableType::Enumeration => "Enumeration",
            VariableType::Float64 => "Float64",
            VariableType::Float32 => "Float32",
            VariableType::Int8 => "Int8",
            VariableType::UInt8 => "UInt8",
            VariableType::Int16 => "Int16",
            VariableType::UInt16 => "UInt16",
            VariableType::Int32 => "Int32",
            VariableType::UInt32 => "UInt32",
            VariableType::Int64 => "Int64",
            VariableType::UInt64 => "UInt64",
            VariableType::Binary => "Binary",
            VariableType::Clock => "Clock",
        }
    }

    /// The type of an FMI 3.0 variable element called `name`.
    fn fmi3(name: &str) -> Option<Self> {
        Self::FMI3_NUMBERS
            .into_iter()
            .chain([
                VariableType::String,
                VariableType::Binary,
                VariableType::Clock,
            ])
            .find(|t| t.name() == name)
    }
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
            Causality::StructuralParameter => "structuralParameter",
        })
    }
}

impl fmt::Display for VariableType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl ModelDescription {
    /// Parses the text of a `modelDescription.xml`.
    ///
    /// # Errors
    ///
    /// When the text is larger than [`MAX_XML_BYTES`], not well-formed, has
    /// more than [`MAX_XML_NODES`] nodes, is neither FMI 2.0 nor FMI 3.0,
    /// declares no interface settle runs, or has a variable without a valid
    /// name, value reference, causality, variability, type or size.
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
        let version = match required(root, "fmiVersion")? {
            "2.0" => FmiVersion::Fmi2,
            v if v.starts_with("3.") => FmiVersion::Fmi3,
            v => {
                return invalid(format!(
                    "fmiVersion is \"{v}\"; settle runs FMI 2.0 and FMI 3.0 FMUs"
                ));
            }
        };
        let (interface, element) = interface(root, version)?;
        let default_step_s =
            match child(root, "DefaultExperiment").and_then(|e| e.attribute("stepSize")) {
                Some(s) => Some(number(s, "DefaultExperiment/@stepSize")?),
                None => None,
            };
        let list = child(root, "ModelVariables");
        let variables = match (version, list) {
            (_, None) => Vec::new(),
            (FmiVersion::Fmi2, Some(list)) => list
                .children()
                .filter(|n| n.has_tag_name("ScalarVariable"))
                .map(scalar_variable)
                .collect::<Result<_, _>>()?,
            (FmiVersion::Fmi3, Some(list)) => fmi3_variables(list)?,
        };
        let token = match version {
            FmiVersion::Fmi2 => "guid",
            FmiVersion::Fmi3 => "instantiationToken",
        };
        Ok(ModelDescription {
            version,
            model_name: required(root, "modelName")?.to_string(),
            guid: required(root, token)?.to_string(),
            generation_tool: root.attribute("generationTool").map(str::to_string),
            model_identifier: required(element, "modelIdentifier")?.to_string(),
            interface,
            default_step_s,
            variables,
        })
    }

    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Option<&Variable> {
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

/// The interface `root` is run through and its element: co-simulation
/// where there is one, else FMI 2.0 model exchange.
fn interface<'a, 'input>(
    root: roxmltree::Node<'a, 'input>,
    version: FmiVersion,
) -> Result<(Interface, roxmltree::Node<'a, 'input>), DescriptionError> {
    match (child(root, "CoSimulation"), child(root, "ModelExchange")) {
        (Some(cs), _) => Ok((Interface::CoSimulation, cs)),
        (None, Some(me)) if version == FmiVersion::Fmi2 => Ok((model_exchange(root)?, me)),
        (None, Some(_)) => invalid(
            "an FMI 3.0 FMU for model exchange only: settle runs FMI 3.0 FMUs through \
             <CoSimulation> (model exchange in FMI 2.0 only)"
                .to_string(),
        ),
        (None, None) => invalid(format!(
            "{} without <CoSimulation> or <ModelExchange>: no interface to run",
            version
        )),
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
fn scalar_variable(node: roxmltree::Node<'_, '_>) -> Result<Variable, DescriptionError> {
    let (name, value_reference, causality) = identity(node)?;
    let at = |what: &str| format!("variable \"{name}\": {what}");
    let variability = variability(node, name, "continuous")?;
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
    Ok(Variable {
        name: name.to_string(),
        value_reference,
        causality,
        variability,
        kind,
        start: element.attribute("start").map(str::to_string),
        unit: element.attribute("unit").map(str::to_string),
        dimensions: Vec::new(),
    })
}

/// The variables of an FMI 3.0 `ModelVariables`: one element per
/// variable, named for its type; an array's `Dimension`s give its sizes,
/// each a number or the start of a structural parameter.
fn fmi3_variables(list: roxmltree::Node<'_, '_>) -> Result<Vec<Variable>, DescriptionError> {
    let mut variables = list
        .children()
        .filter(roxmltree::Node::is_element)
        .map(fmi3_variable)
        .collect::<Result<Vec<_>, _>>()?;
    let sizes: Vec<Vec<usize>> = list
        .children()
        .filter(roxmltree::Node::is_element)
        .map(|node| dimensions(node, &variables))
        .collect::<Result<_, _>>()?;
    for (variable, sizes) in variables.iter_mut().zip(sizes) {
        variable.dimensions = sizes;
    }
    Ok(variables)
}

/// One FMI 3.0 variable element, its sizes left to [`dimensions`].
fn fmi3_variable(node: roxmltree::Node<'_, '_>) -> Result<Variable, DescriptionError> {
    let (name, value_reference, causality) = identity(node)?;
    let Some(kind) = VariableType::fmi3(node.tag_name().name()) else {
        return invalid(format!(
            "variable \"{name}\": unknown variable element <{}>",
            node.tag_name().name()
        ));
    };
    let default = match kind {
        VariableType::Float64 | VariableType::Float32 => "continuous",
        _ => "discrete",
    };
    // A String's and a Binary's start values are child elements.
    let start = node
        .attribute("start")
        .map(str::to_string)
        .or_else(|| child(node, "Start").and_then(|s| s.attribute("value").map(str::to_string)));
    Ok(Variable {
        name: name.to_string(),
        value_reference,
        causality,
        variability: variability(node, name, default)?,
        kind,
        start,
        unit: node.attribute("unit").map(str::to_string),
        dimensions: Vec::new(),
    })
}

/// The sizes of the `Dimension`s of `node`, a structural parameter's
/// size read from its start value in `variables`.
fn dimensions(
    node: roxmltree::Node<'_, '_>,
    variables: &[Variable],
) -> Result<Vec<usize>, DescriptionError> {
    let name = node.attribute("name").unwrap_or_default();
    let at = |what: String| DescriptionError::Invalid(format!("variable \"{name}\": {what}"));
    let size = |text: &str, what: &str| {
        text.trim()
            .parse::<usize>()
            .map_err(|_| at(format!("{what} = \"{text}\" is not a size")))
    };
    node.children()
        .filter(|n| n.has_tag_name("Dimension"))
        .map(
            |d| match (d.attribute("start"), d.attribute("valueReference")) {
                (Some(start), _) => size(start, "Dimension/@start"),
                (None, Some(vr)) => {
                    let parameter = variables
                        .iter()
                        .find(|v| v.value_reference.to_string() == vr.trim())
                        .ok_or_else(|| {
                            at(format!(
                                "its Dimension names valueReference {vr}, which no variable has"
                            ))
                        })?;
                    let start = parameter.start.as_deref().ok_or_else(|| {
                        at(format!(
                            "its Dimension is \"{}\", which has no start value",
                            parameter.name
                        ))
                    })?;
                    size(start, &format!("the start of \"{}\"", parameter.name))
                }
                (None, None) => Err(at("a Dimension without start or valueReference".into())),
            },
        )
        .collect()
}

/// The name, value reference and causality of a variable element.
fn identity<'a>(
    node: roxmltree::Node<'a, '_>,
) -> Result<(&'a str, u32, Causality), DescriptionError> {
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
        "structuralParameter" => Causality::StructuralParameter,
        other => return invalid(at(&format!("unknown causality \"{other}\""))),
    };
    Ok((name, value_reference, causality))
}

/// The `variability` of a variable element, `default` when not given.
fn variability(
    node: roxmltree::Node<'_, '_>,
    name: &str,
    default: &str,
) -> Result<Variability, DescriptionError> {
    Ok(match node.attribute("variability").unwrap_or(default) {
        "constant" => Variability::Constant,
        "fixed" => Variability::Fixed,
        "tunable" => Variability::Tunable,
        "discrete" => Variability::Discrete,
        "continuous" => Variability::Continuous,
        other => {
            return invalid(format!(
                "variable \"{name}\": unknown variability \"{other}\""
            ));
        }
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
    fn refuses_what_it_cannot_run() {
        let fmi1 = SPRING.replace("fmiVersion=\"2.0\"", "fmiVersion=\"1.0\"");
        assert!(
            ModelDescription::parse(&fmi1)
                .unwrap_err()
                .to_string()
                .contains("FMI 2.0 and FMI 3.0")
        );
        let fmi3_me = FMI3.replace("<CoSimulation", "<ModelExchange");
        assert!(
            ModelDescription::parse(&fmi3_me)
                .unwrap_err()
                .to_string()
                .contains("model exchange only")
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

    const FMI3: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="arrays" instantiationToken="{tok}">
  <CoSimulation modelIdentifier="Arrays"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <UInt64 name="n" valueReference="1" causality="structuralParameter" variability="fixed" start="3"/>
    <Float64 name="u" valueReference="2" causality="input" start="0" unit="N"/>
    <Float32 name="y" valueReference="3" causality="output"><Dimension valueReference="1"/></Float32>
    <Int16 name="grid" valueReference="4" causality="output"><Dimension start="2"/><Dimension start="3"/></Int16>
    <Boolean name="on" valueReference="5" causality="output"/>
    <String name="label" valueReference="6" causality="parameter" variability="fixed"><Start value="hi"/></String>
  </ModelVariables>
  <ModelStructure><Output valueReference="3"/></ModelStructure>
</fmiModelDescription>"#;

    #[test]
    fn reads_fmi3_typed_elements_and_array_sizes() {
        let md = ModelDescription::parse(FMI3).unwrap();
        assert_eq!(
            (md.version, md.guid.as_str(), md.interface),
            (FmiVersion::Fmi3, "{tok}", Interface::CoSimulation)
        );
        let of = |name: &str| md.variable(name).unwrap();
        assert_eq!((of("u").kind, of("u").size()), (VariableType::Float64, 1));
        assert_eq!(of("u").unit.as_deref(), Some("N"));
        // A size given by a structural parameter's start value.
        assert_eq!(
            (of("y").kind, of("y").dimensions.as_slice()),
            (VariableType::Float32, &[3][..])
        );
        assert_eq!(
            (of("grid").kind, of("grid").size()),
            (VariableType::Int16, 6)
        );
        // FMI 3.0's default variability is discrete but for floats.
        assert_eq!(of("on").variability, Variability::Discrete);
        assert_eq!(of("y").variability, Variability::Continuous);
        assert_eq!(of("label").start.as_deref(), Some("hi"));
        assert_eq!(of("n").causality, Causality::StructuralParameter);
        let dangling = FMI3.replace(
            "<Dimension valueReference=\"1\"/>",
            "<Dimension valueReference=\"9\"/>",
        );
        let err = ModelDescription::parse(&dangling).unwrap_err().to_string();
        assert!(
            err.contains("\"y\"") && err.contains("valueReference 9"),
            "{err}"
        );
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
