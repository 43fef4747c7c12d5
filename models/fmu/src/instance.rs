//! One FMU instance: a settle plant behind FMI 2.0's value references,
//! in plain safe Rust (the C functions in `api` only translate).
//!
//! Value references follow [`ValueReferences`]: the inputs' elements, then
//! the outputs', then `internal_steps`, the number of plant steps one
//! communication step takes (1 by default, so that an FMU stepped at the
//! master's substep reproduces the native plant exactly).

use std::ffi::{CStr, CString};
use std::path::{Path, PathBuf};

use models::Plant;
use settle_plant::PlantSpec;
use settle_plant::export::{INTERNAL_STEPS, PLANT_RESOURCE, ValueReferences};
use settle_plant::fmi2::*;
use settle_plant::fmi3::{fmi3InstanceEnvironment, fmi3LogMessageCallback};

/// Where an instance is in FMI 2.0's co-simulation state machine
/// (§4.2.4), as far as settle checks it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// After `fmi2Instantiate` (and `fmi2SetupExperiment`).
    Instantiated,
    /// Between enter and exit initialization mode.
    Initialization,
    /// Stepping.
    StepComplete,
    /// After `fmi2Terminate`.
    Terminated,
    /// A step failed: only free, reset or read from here.
    Failed,
}

/// The logger of the environment that instantiated the FMU.
pub enum Logger {
    /// FMI 2.0's: printf-style, with the instance's name.
    Fmi2 {
        /// The callback, if the environment gave one.
        callback: Option<fmi2CallbackLogger>,
        /// Handed back to the callback.
        environment: fmi2ComponentEnvironment,
        /// The instance's name.
        instance: CString,
    },
    /// FMI 3.0's: the message as it is.
    Fmi3 {
        /// The callback, if the environment gave one.
        callback: Option<fmi3LogMessageCallback>,
        /// Handed back to the callback.
        environment: fmi3InstanceEnvironment,
    },
}

impl Logger {
    /// The FMI 2.0 environment's logger, for instance `instance`.
    pub fn fmi2(
        callback: Option<fmi2CallbackLogger>,
        environment: fmi2ComponentEnvironment,
        instance: &str,
    ) -> Self {
        Logger::Fmi2 {
            callback,
            environment,
            instance: CString::new(instance.replace('\0', "")).expect("NULs removed"),
        }
    }

    /// Reports `message` with `status` (FMI 2.0 and 3.0 number statuses
    /// alike) to the environment; FMI 2.0 takes the message as the printf
    /// format, with every `%` doubled, and no arguments.
    pub fn log(&self, status: fmi2Status, message: &str) {
        let category: &CStr = if status >= FMI2_ERROR {
            c"logStatusError"
        } else {
            c"logAll"
        };
        let text = |s: String| CString::new(s.replace('\0', "")).expect("NULs removed");
        match self {
            Logger::Fmi2 {
                callback: Some(callback),
                environment,
                instance,
            } => {
                let format = text(message.replace('%', "%%"));
                // SAFETY: the environment gave the callback for exactly
                // this; every string is NUL-terminated and outlives the call.
                unsafe {
                    callback(
                        *environment,
                        instance.as_ptr(),
                        status,
                        category.as_ptr(),
                        format.as_ptr(),
                    );
                }
            }
            Logger::Fmi3 {
                callback: Some(callback),
                environment,
            } => {
                let message = text(message.to_string());
                // SAFETY: as above.
                unsafe { callback(*environment, status, category.as_ptr(), message.as_ptr()) };
            }
            _ => {}
        }
    }
}

/// A settle plant as an FMU instance.
pub struct Instance {
    spec: PlantSpec,
    plant: Box<dyn Plant>,
    vr: ValueReferences,
    inputs: Vec<f64>,
    outputs: Vec<f64>,
    internal_steps: u32,
    time_s: f64,
    mode: Mode,
    /// Where messages go.
    pub logger: Logger,
}

impl Instance {
    /// The plant described in the FMU's resources folder `resources`,
    /// checked against `guid` (FMI 3.0's instantiation token).
    ///
    /// # Errors
    ///
    /// When the resources cannot be read, the plant is invalid or the GUID
    /// is not the FMU's.
    pub fn new(guid: &str, resources: &Path, logger: Logger) -> Result<Self, String> {
        let file = resources.join(PLANT_RESOURCE);
        let text = std::fs::read_to_string(&file)
            .map_err(|e| format!("cannot read {}: {e}", file.display()))?;
        let written_guid = toml::from_str::<toml::Table>(&text)
            .ok()
            .and_then(|t| t.get("guid").and_then(|g| g.as_str().map(str::to_string)))
            .ok_or_else(|| format!("{} has no guid", file.display()))?;
        if written_guid != guid {
            return Err(format!(
                "GUID {guid} is not this FMU's ({written_guid}): the model description and the \
                 resources do not belong together"
            ));
        }
        let spec = settle_plant::parse_plant(&file, &text).map_err(|e| e.to_string())?;
        if matches!(spec, PlantSpec::Fmu(_)) {
            return Err("an exported plant cannot itself be an FMU".into());
        }
        let plant = built(&spec)?;
        let vr = ValueReferences::of(plant.as_ref());
        let mut instance = Instance {
            inputs: vec![0.0; vr.inputs as usize],
            outputs: vec![0.0; vr.outputs as usize],
            spec,
            plant,
            vr,
            internal_steps: 1,
            time_s: 0.0,
            mode: Mode::Instantiated,
            logger,
        };
        instance.plant.output(&mut instance.outputs);
        Ok(instance)
    }

    /// `fmi2SetupExperiment`: the start time.
    pub fn setup_experiment(&mut self, start_time_s: f64) -> Result<(), String> {
        self.expect(&[Mode::Instantiated], "fmi2SetupExperiment")?;
        self.time_s = start_time_s;
        Ok(())
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization(&mut self) -> Result<(), String> {
        self.expect(&[Mode::Instantiated], "fmi2EnterInitializationMode")?;
        self.mode = Mode::Initialization;
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: outputs at the start time.
    pub fn exit_initialization(&mut self) -> Result<(), String> {
        self.expect(&[Mode::Initialization], "fmi2ExitInitializationMode")?;
        self.plant.output(&mut self.outputs);
        self.mode = Mode::StepComplete;
        Ok(())
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Result<(), String> {
        self.expect(&[Mode::StepComplete, Mode::Failed], "fmi2Terminate")?;
        self.mode = Mode::Terminated;
        Ok(())
    }

    /// `fmi2Reset`: the plant as instantiated.
    pub fn reset(&mut self) -> Result<(), String> {
        self.plant = built(&self.spec)?;
        self.inputs.fill(0.0);
        self.plant.output(&mut self.outputs);
        self.internal_steps = 1;
        self.time_s = 0.0;
        self.mode = Mode::Instantiated;
        Ok(())
    }

    /// `fmi2GetReal` of one value reference.
    pub fn real(&self, vr: u32) -> Result<f64, String> {
        let i = vr as usize;
        if vr < self.vr.inputs {
            Ok(self.inputs[i])
        } else if vr < self.vr.internal_steps() {
            Ok(self.outputs[i - self.vr.inputs as usize])
        } else if vr == self.vr.time() {
            Ok(self.time_s)
        } else {
            Err(format!("value reference {vr} is not a Real variable"))
        }
    }

    /// `fmi2SetReal` of one value reference (inputs only).
    pub fn set_real(&mut self, vr: u32, value: f64) -> Result<(), String> {
        if vr >= self.vr.inputs {
            return Err(format!("value reference {vr} is not a Real input"));
        }
        self.inputs[vr as usize] = value;
        Ok(())
    }

    /// `fmi2GetInteger` of one value reference.
    pub fn integer(&self, vr: u32) -> Result<i32, String> {
        if vr == self.vr.internal_steps() {
            Ok(i32::try_from(self.internal_steps).unwrap_or(i32::MAX))
        } else {
            Err(format!("value reference {vr} is not an Integer variable"))
        }
    }

    /// `fmi2SetInteger` of one value reference: `internal_steps` ≥ 1,
    /// before the first step.
    pub fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), String> {
        if vr != self.vr.internal_steps() {
            return Err(format!("value reference {vr} is not an Integer parameter"));
        }
        self.expect(&[Mode::Instantiated, Mode::Initialization], INTERNAL_STEPS)?;
        self.internal_steps = u32::try_from(value)
            .ok()
            .filter(|n| *n >= 1)
            .ok_or_else(|| format!("{INTERNAL_STEPS} = {value}: must be an integer ≥ 1"))?;
        Ok(())
    }

    /// `fmi2DoStep`: `internal_steps` plant steps over `h_s` with the
    /// inputs held.
    pub fn do_step(&mut self, t_s: f64, h_s: f64) -> Result<(), String> {
        self.expect(&[Mode::StepComplete], "fmi2DoStep")?;
        if !(h_s.is_finite() && h_s > 0.0) {
            return Err(format!("communication step {h_s} s: must be > 0"));
        }
        let step = h_s / f64::from(self.internal_steps);
        for _ in 0..self.internal_steps {
            if let Err(e) = self.plant.step(&self.inputs, step) {
                self.mode = Mode::Failed;
                return Err(format!("the plant failed at t = {t_s} s: {e}"));
            }
        }
        self.plant.output(&mut self.outputs);
        self.time_s = t_s + h_s;
        Ok(())
    }

    /// The time the instance has been stepped to (s).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    fn expect(&self, modes: &[Mode], call: &str) -> Result<(), String> {
        if modes.contains(&self.mode) {
            Ok(())
        } else {
            Err(format!("{call} is not allowed in state {:?}", self.mode))
        }
    }
}

/// The folder a `file:` resource URI names (percent-decoded).
///
/// # Errors
///
/// When `uri` is not a UTF-8 `file:` URI.
pub fn resources_dir(uri: &str) -> Result<PathBuf, String> {
    let path = uri
        .strip_prefix("file://")
        .or_else(|| uri.strip_prefix("file:"))
        .ok_or_else(|| format!("resource location {uri:?} is not a file: URI"))?;
    // `file://localhost/…` names this host too (RFC 8089).
    let path = path.strip_prefix("localhost").unwrap_or(path);
    let decoded = percent_encoding::percent_decode_str(path)
        .decode_utf8()
        .map_err(|_| format!("resource location {uri:?} is not UTF-8"))?;
    Ok(Path::new(decoded.as_ref()).to_path_buf())
}

/// The plant of `spec`, as instantiated.
fn built(spec: &PlantSpec) -> Result<Box<dyn Plant>, String> {
    spec.build(None)
        .map_err(|p| format!("`{}`: {}; allowed: {}", p.path, p.message, p.allowed))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resource_uris_of_every_spelling_name_the_same_folder() {
        for uri in [
            "file:///tmp/a%20b/resources/",
            "file:/tmp/a%20b/resources/",
            "file://localhost/tmp/a%20b/resources/",
        ] {
            assert_eq!(
                resources_dir(uri).unwrap(),
                Path::new("/tmp/a b/resources/"),
                "{uri}"
            );
        }
        assert!(resources_dir("/tmp/x").is_err());
    }
}
