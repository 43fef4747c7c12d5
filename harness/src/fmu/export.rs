//! settle's plants as FMI 2.0 or FMI 3.0 co-simulation FMUs.
//!
//! What is exported is the `[plant]` table of a scenario file (or of a
//! file holding only that table). An exported FMU is the one binary of the `settle-fmu` crate
//! (`models/fmu`, `libsettle_fmu.so`) with the plant it runs described in
//! `resources/plant.toml` (the scenario's `[plant]` table and the FMU's
//! GUID) and a `modelDescription.xml` generated from the plant's ports.
//! Variables are named `PORT[i]`; value references are laid out by
//! [`ValueReferences`], which the binary uses too.

use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use models::Plant;
use sha2::{Digest, Sha256};
use zip::write::SimpleFileOptions;

use crate::fmu::description::FmiVersion;
use crate::scenario::{self, PlantSpec};

use crate::xml::escape;
pub use settle_plant::export::{INTERNAL_STEPS, PLANT_RESOURCE, ValueReferences};

/// The binary's file name as cargo builds it.
pub const LIBRARY_FILE: &str = "libsettle_fmu.so";
/// The model identifier of every exported FMU (the binary is
/// `binaries/linux64/settle_fmu.so`).
pub const MODEL_IDENTIFIER: &str = "settle_fmu";
/// Overrides where the binary is looked for.
pub const LIBRARY_ENV: &str = "SETTLE_FMU_LIBRARY";

/// How the archive's entries are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// Uncompressed: fast, for FMUs made for one run.
    Stored,
    /// Deflated: small, for FMUs to hand on.
    Deflated,
}

/// `resources/plant.toml`: what the binary builds its plant from.
#[derive(serde::Serialize)]
struct Resource<'a> {
    guid: &'a str,
    plant: &'a PlantSpec,
}

/// The plant section of `plant` as the binary reads it, and its GUID (a
/// digest of the section, so that the same plant gives the same GUID).
pub fn plant_resource(plant: &PlantSpec) -> Result<(String, String), String> {
    let bare = toml::to_string(&Resource { guid: "", plant })
        .map_err(|e| format!("cannot write the plant as TOML: {e}"))?;
    let digest = Sha256::digest(bare.as_bytes());
    let hex: String = digest.iter().take(16).fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    });
    let guid = format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    );
    let text = toml::to_string(&Resource { guid: &guid, plant })
        .map_err(|e| format!("cannot write the plant as TOML: {e}"))?;
    Ok((text, guid))
}

/// The `[plant]` of the scenario (or plant-only file) at `path`, which
/// must be one settle builds itself (not an FMU) with no model error, and
/// the name the FMU gets: the file's `name`, else its stem.
fn exportable_plant(path: &Path) -> Result<(String, PlantSpec), String> {
    let text = fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let table: toml::Table =
        toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if table.contains_key("model_error") {
        return Err(format!(
            "{}: a [model_error] changes the plant in ways its [plant] table cannot say; \
             export a scenario without one",
            path.display()
        ));
    }
    let kind = table
        .get("plant")
        .and_then(|p| p.get("kind"))
        .and_then(toml::Value::as_str);
    if kind == Some("fmu") {
        return Err(format!("{}: its plant is an FMU already", path.display()));
    }
    let plant = scenario::parse_plant(path, &text).map_err(|e| e.to_string())?;
    let name = match table.get("name").and_then(toml::Value::as_str) {
        Some(name) => name.to_string(),
        None => path
            .file_stem()
            .map_or("plant".into(), |s| s.to_string_lossy().into_owned()),
    };
    Ok((name, plant))
}

/// The `modelDescription.xml` (of FMI `version`) and `resources/plant.toml`
/// of the plant of the scenario at `path`.
fn described(path: &Path, version: FmiVersion) -> Result<(String, String), String> {
    let (name, plant) = exportable_plant(path)?;
    let (resource, guid) = plant_resource(&plant)?;
    let built = crate::build::model_plant(&plant, None).map_err(|p| {
        format!(
            "{}: `{}`: {}; allowed: {}",
            path.display(),
            p.path,
            p.message,
            p.allowed
        )
    })?;
    Ok((
        model_description(&name, built.as_ref(), &guid, version),
        resource,
    ))
}

/// Exports the plant of the scenario at `scenario` as an FMU of FMI
/// `version` at `out` (written to a temporary file beside it, then renamed
/// into place). The one binary serves both standards.
pub fn export_scenario(
    scenario: &Path,
    out: &Path,
    version: FmiVersion,
    compression: Compression,
) -> Result<(), String> {
    let (description, resource) = described(scenario, version)?;
    let library = library()?;
    let binary = fs::read(&library).map_err(|e| format!("reading {}: {e}", library.display()))?;
    let binary_entry = format!("binaries/{}/{MODEL_IDENTIFIER}.so", version.platform());
    let entries: [(&str, &[u8]); 3] = [
        ("modelDescription.xml", description.as_bytes()),
        (&binary_entry, &binary),
        ("resources/plant.toml", resource.as_bytes()),
    ];
    write_zip(out, &entries, compression).map_err(|e| format!("writing {}: {e}", out.display()))
}

/// Writes `entries` as a zip at `out`, atomically.
fn write_zip(
    out: &Path,
    entries: &[(&str, &[u8])],
    compression: Compression,
) -> std::io::Result<()> {
    let dir = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let temporary = tempfile::NamedTempFile::new_in(dir)?;
    let mut zip = zip::ZipWriter::new(temporary.reopen()?);
    let method = match compression {
        Compression::Stored => zip::CompressionMethod::Stored,
        Compression::Deflated => zip::CompressionMethod::Deflated,
    };
    let options = SimpleFileOptions::default()
        .compression_method(method)
        .unix_permissions(0o644);
    for (name, bytes) in entries {
        zip.start_file(*name, options)?;
        zip.write_all(bytes)?;
    }
    zip.finish()?;
    temporary.persist(out).map_err(|e| e.error)?;
    Ok(())
}

/// Where the `settle-fmu` binary is: `$SETTLE_FMU_LIBRARY`, else beside
/// this executable (or in its `deps/`, where cargo puts it when it builds
/// it as a dependency of the `scenario` binary).
pub fn library() -> Result<PathBuf, String> {
    if let Some(path) = std::env::var_os(LIBRARY_ENV) {
        let path = PathBuf::from(path);
        return if path.is_file() {
            Ok(path)
        } else {
            Err(format!("{LIBRARY_ENV} = {} is not a file", path.display()))
        };
    }
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    let candidates = [
        dir.join(LIBRARY_FILE),
        dir.join("deps").join(LIBRARY_FILE),
        dir.parent().unwrap_or(dir).join(LIBRARY_FILE),
    ];
    candidates
        .iter()
        .find(|p| p.is_file())
        .cloned()
        .ok_or_else(|| {
            format!(
                "settle's FMU binary {LIBRARY_FILE} is not beside {} (looked in {}); build it with \
             `cargo build --release -p settle-fmu`, or set {LIBRARY_ENV}",
                exe.display(),
                candidates
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
}

/// The `modelDescription.xml` of `plant` exported as `name`, of FMI
/// `version`.
///
/// Inputs are continuous float inputs (Real, Float64) starting at 0;
/// outputs continuous float outputs, `initial="calculated"` (so listed
/// among the initial unknowns as well as the outputs, FMI 2.0 §2.2.8, FMI
/// 3.0 §2.4.8); [`INTERNAL_STEPS`] a fixed Integer (UInt32) parameter; FMI
/// 3.0 also has its independent variable, `time`.
pub fn model_description(name: &str, plant: &dyn Plant, guid: &str, version: FmiVersion) -> String {
    let vr = ValueReferences::of(plant);
    let mut units: Vec<&str> = plant
        .inputs()
        .ports()
        .iter()
        .chain(plant.outputs().ports())
        .map(|p| p.unit)
        .filter(|u| !u.is_empty())
        .collect();
    if version == FmiVersion::Fmi3 {
        units.push("s"); // `time`'s
    }
    units.sort_unstable();
    units.dedup();
    let tool = format!("settle {}", env!("CARGO_PKG_VERSION"));
    let mut xml = String::new();
    let _ = writeln!(xml, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    match version {
        FmiVersion::Fmi2 => {
            let _ = writeln!(
                xml,
                r#"<fmiModelDescription fmiVersion="2.0" modelName="{}" guid="{guid}" description="settle plant, exported" generationTool="{tool}" variableNamingConvention="structured" numberOfEventIndicators="0">"#,
                escape(name),
            );
            let _ = writeln!(
                xml,
                r#"  <CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" canHandleVariableCommunicationStepSize="true" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false"/>"#
            );
        }
        FmiVersion::Fmi3 => {
            let _ = writeln!(
                xml,
                r#"<fmiModelDescription fmiVersion="3.0" modelName="{}" instantiationToken="{guid}" description="settle plant, exported" generationTool="{tool}" variableNamingConvention="structured">"#,
                escape(name),
            );
            let _ = writeln!(
                xml,
                r#"  <CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUState="false" canSerializeFMUState="false" hasEventMode="false" providesIntermediateUpdate="false" canReturnEarlyAfterIntermediateUpdate="false"/>"#
            );
        }
    }
    xml.push_str("  <UnitDefinitions>\n");
    for unit in &units {
        let _ = writeln!(xml, r#"    <Unit name="{}"/>"#, escape(unit));
    }
    xml.push_str("  </UnitDefinitions>\n");
    xml.push_str(r#"  <DefaultExperiment startTime="0" stepSize="0.001"/>"#);
    xml.push_str("\n  <ModelVariables>\n");
    let float = |name: String, vr: usize, description: &str, causality: &str, unit: &str| {
        let unit = unit_attribute(unit);
        let (initial, start) = match causality {
            "output" => (r#" initial="calculated""#, ""),
            _ => ("", r#" start="0""#),
        };
        let common = format!(
            r#"name="{name}" valueReference="{vr}" description="{}" causality="{causality}" variability="continuous"{initial}"#,
            escape(description)
        );
        match version {
            FmiVersion::Fmi2 => {
                format!("    <ScalarVariable {common}><Real{start}{unit}/></ScalarVariable>\n")
            }
            FmiVersion::Fmi3 => format!("    <Float64 {common}{start}{unit}/>\n"),
        }
    };
    for (port, range) in plant.inputs().ranges() {
        let start = range.start;
        for i in range {
            let name = format!("{}[{}]", port.name, i - start);
            xml.push_str(&float(name, i, port.description, "input", port.unit));
        }
    }
    let first_output = vr.inputs as usize;
    for (port, range) in plant.outputs().ranges() {
        let start = range.start;
        for i in range {
            let name = format!("{}[{}]", port.name, i - start);
            let reference = first_output + i;
            xml.push_str(&float(
                name,
                reference,
                port.description,
                "output",
                port.unit,
            ));
        }
    }
    let steps = format!(
        r#"name="{INTERNAL_STEPS}" valueReference="{}" description="plant steps per communication step" causality="parameter" variability="fixed""#,
        vr.internal_steps()
    );
    let outputs = first_output..vr.internal_steps() as usize;
    match version {
        FmiVersion::Fmi2 => {
            let _ = writeln!(
                xml,
                r#"    <ScalarVariable {steps}><Integer start="1" min="1"/></ScalarVariable>"#
            );
            xml.push_str("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n");
            // FMI 2.0 names the unknowns by their 1-based index in ModelVariables.
            let unknowns: String = outputs
                .map(|k| format!("      <Unknown index=\"{}\"/>\n", k + 1))
                .collect();
            xml.push_str(&unknowns);
            xml.push_str("    </Outputs>\n    <InitialUnknowns>\n");
            xml.push_str(&unknowns);
            xml.push_str("    </InitialUnknowns>\n  </ModelStructure>\n");
        }
        FmiVersion::Fmi3 => {
            let _ = writeln!(xml, r#"    <UInt32 {steps} start="1" min="1"/>"#);
            let _ = writeln!(
                xml,
                r#"    <Float64 name="time" valueReference="{}" description="the independent variable" causality="independent" variability="continuous" unit="s"/>"#,
                vr.time()
            );
            xml.push_str("  </ModelVariables>\n  <ModelStructure>\n");
            for k in outputs.clone() {
                let _ = writeln!(xml, r#"    <Output valueReference="{k}"/>"#);
            }
            for k in outputs {
                let _ = writeln!(xml, r#"    <InitialUnknown valueReference="{k}"/>"#);
            }
            xml.push_str("  </ModelStructure>\n");
        }
    }
    xml.push_str("</fmiModelDescription>\n");
    xml
}

fn unit_attribute(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(r#" unit="{}""#, escape(unit))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmu::description::{Causality, ModelDescription, VariableType};

    #[test]
    fn describes_every_port_element_with_consecutive_value_references() {
        let plant = models::plant::FlexibleJoint::new(models::plant::FlexibleJointParams {
            motor_inertia_kgm2: 0.5,
            link_inertia_kgm2: 2.0,
            stiffness_nm_per_rad: 2000.0,
            damping_nms_per_rad: 1.0,
            gravity_load_nm: 0.0,
            initial_angle_rad: 0.0,
        })
        .unwrap();
        let xml = model_description("joint", &plant, "{g}", FmiVersion::Fmi2);
        let md = ModelDescription::parse(&xml).unwrap();
        let vr = ValueReferences::of(&plant);
        assert_eq!(md.variables.len() as u32, vr.internal_steps() + 1);
        for (k, v) in md.variables.iter().enumerate() {
            assert_eq!(v.value_reference, k as u32, "{}", v.name);
        }
        let tau = md.variable("tau[0]").unwrap();
        assert_eq!(
            (tau.causality, tau.kind),
            (Causality::Input, VariableType::Real)
        );
        assert_eq!(
            md.variable("thetad[0]").unwrap().causality,
            Causality::Output
        );
        let steps = md.variable(INTERNAL_STEPS).unwrap();
        assert_eq!(
            (steps.kind, steps.value_reference),
            (VariableType::Integer, vr.internal_steps())
        );
        assert_eq!(md.model_identifier, MODEL_IDENTIFIER);
    }

    #[test]
    fn an_fmi3_description_has_the_same_layout_in_fmi3_types_and_its_time() {
        let plant = models::plant::FlexibleJoint::new(models::plant::FlexibleJointParams {
            motor_inertia_kgm2: 0.5,
            link_inertia_kgm2: 2.0,
            stiffness_nm_per_rad: 2000.0,
            damping_nms_per_rad: 1.0,
            gravity_load_nm: 0.0,
            initial_angle_rad: 0.0,
        })
        .unwrap();
        let md =
            ModelDescription::parse(&model_description("joint", &plant, "{g}", FmiVersion::Fmi3))
                .unwrap();
        let vr = ValueReferences::of(&plant);
        assert_eq!((md.version, md.guid.as_str()), (FmiVersion::Fmi3, "{g}"));
        let kind = |name: &str| {
            let v = md.variable(name).unwrap();
            (v.value_reference, v.causality, v.kind)
        };
        assert_eq!(kind("tau[0]"), (0, Causality::Input, VariableType::Float64));
        assert_eq!(kind("q[0]").2, VariableType::Float64);
        assert_eq!(
            kind(INTERNAL_STEPS),
            (
                vr.internal_steps(),
                Causality::Parameter,
                VariableType::UInt32
            )
        );
        assert_eq!(
            kind("time"),
            (vr.time(), Causality::Independent, VariableType::Float64)
        );
    }

    #[test]
    fn the_plant_resource_reads_back_as_the_same_plant_with_a_stable_guid() {
        let source = fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../scenarios/rapier_ur16e_payload_unshaped.toml"),
        )
        .unwrap();
        let spec = scenario::parse(Path::new("x.toml"), &source).unwrap().plant;
        let (text, guid) = plant_resource(&spec).unwrap();
        let back = scenario::parse_plant(Path::new(PLANT_RESOURCE), &text).unwrap();
        assert_eq!(format!("{back:?}"), format!("{spec:?}"));
        assert_eq!(plant_resource(&back).unwrap().1, guid);
        assert!(text.contains(&guid));
    }
}
