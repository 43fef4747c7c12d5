//! FMUs as plants — FMI 2.0 co-simulation, FMI 2.0 model exchange
//! integrated by settle, FMI 3.0 co-simulation — and settle's plants as
//! FMUs.
//!
//! - [`description`]: `modelDescription.xml`, read with limits;
//! - [`archive`]: the zip, unpacked with path checks;
//! - [`mapping`]: a scenario's variable mapping checked against the FMU;
//! - [`native`] and [`worker`]: the two [`Backend`]s, the binary loaded
//!   in-process and fmpy in a Python worker process;
//! - [`plant`]: the [`models::Plant`] over a backend;
//! - [`export`]: settle's own plants packaged as FMUs (the binary is the
//!   `settle-fmu` crate, `models/fmu`);
//! - [`fmi2`]: the C interface both sides speak.
//!
//! Both backends run the same FMU through the same calls — instantiate,
//! setup experiment, initialization mode with the start values, then per
//! communication step set inputs, `fmi2DoStep` (a model-exchange FMU: the
//! same RK4 step and event handling, [`native`]'s `exchange` and the
//! worker's `Exchange`), get outputs — so that the same FMU gives the same
//! trajectory on either.

mod affinity;
pub mod archive;
pub mod description;
pub mod export;
pub use settle_plant::fmi2;
pub mod mapping;
pub mod native;
pub mod plant;
pub mod worker;

use std::path::{Path, PathBuf};
use std::time::Duration;

pub use mapping::fit;
pub use plant::FmuPlant;

use crate::scenario::FmuBackend;
use description::VariableType;

/// Why an FMU cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FmuError {
    /// The archive is not a usable zip.
    #[error("{}: {reason}", file.display())]
    Archive {
        /// The FMU.
        file: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Its model description is not usable.
    #[error("{}: {source}", file.display())]
    Description {
        /// The FMU.
        file: PathBuf,
        /// What is wrong.
        source: description::DescriptionError,
    },
    /// There is no binary for this platform.
    #[error(
        "{}: no binary for this platform: {expected} is missing (the FMU has binaries for: {})",
        file.display(),
        if platforms.is_empty() { "none".to_string() } else { platforms.join(", ") }
    )]
    MissingBinary {
        /// The FMU.
        file: PathBuf,
        /// The path in the archive that would be loaded.
        expected: String,
        /// The platform folders the archive has.
        platforms: Vec<String>,
    },
    /// A PythonFMU FMU asked of the native backend.
    #[error(
        "{}: made by {tool}, whose binary runs the model in the host process's Python \
         interpreter, which the native backend does not have: use backend = \"fmpy\"",
        file.display()
    )]
    NeedsPythonHost {
        /// The FMU.
        file: PathBuf,
        /// Its `generationTool`.
        tool: String,
    },
    /// The binary could not be loaded or lacks a function.
    #[error("{}: {reason}", file.display())]
    Load {
        /// The FMU.
        file: PathBuf,
        /// What failed.
        reason: String,
    },
    /// A call into the FMU failed while starting it.
    #[error("{}: {reason}", file.display())]
    Call {
        /// The FMU.
        file: PathBuf,
        /// Which call, its status and what the FMU logged.
        reason: String,
    },
    /// The fmpy worker failed while starting it.
    #[error("{}: {reason}", file.display())]
    Worker {
        /// The FMU.
        file: PathBuf,
        /// What failed.
        reason: String,
    },
}

/// A parameter or start value, as the scenario gave it once checked
/// against its variable's type ([`Start`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A float (FMI 2.0 Real, FMI 3.0 Float64 and Float32).
    Real(f64),
    /// An integer within its variable's range (Integer, Enumeration,
    /// FMI 3.0's Int* and UInt*).
    Integer(i64),
    /// A Boolean.
    Boolean(bool),
    /// A String.
    String(String),
}

/// A value set in initialization mode: the variable, its type (which
/// picks the function that sets it) and the value.
#[derive(Debug, Clone, PartialEq)]
pub struct Start {
    /// The variable's value reference.
    pub value_reference: u32,
    /// The variable's type.
    pub kind: VariableType,
    /// The value.
    pub value: Value,
}

/// Variables of one type, got together by that type's function.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Their type.
    pub kind: VariableType,
    /// Their value references, in order.
    pub value_references: Vec<u32>,
    /// How many values they hold together (more than value references
    /// where some are FMI 3.0 arrays).
    pub values: usize,
}

/// What a backend needs to start an FMU.
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    /// The FMU file.
    pub fmu: PathBuf,
    /// The instance name.
    pub instance: String,
    /// The experiment's start time (s).
    pub start_time_s: f64,
    /// Parameters and start values, set in initialization mode.
    pub values: Vec<Start>,
    /// The float inputs (FMI 2.0 Real, FMI 3.0 Float64, scalar or array)
    /// set before every step, in order.
    pub inputs: Vec<u32>,
    /// How many values the inputs hold (more than `inputs` where some are
    /// FMI 3.0 arrays).
    pub input_values: usize,
    /// The outputs got after every step.
    pub outputs: Outputs,
}

/// The outputs got after every step, a group per type. A backend writes
/// their values in this order, each as an f64 (a Boolean as 1 or 0).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Outputs {
    /// The numeric outputs, each group got by one call.
    pub numbers: Vec<Group>,
    /// The String outputs (scalars), kept as text beside the numbers
    /// ([`Backend::strings`]).
    pub string: Vec<u32>,
}

impl Outputs {
    /// How many numbers a step gets (the strings apart).
    pub fn len(&self) -> usize {
        self.numbers.iter().map(|g| g.values).sum()
    }

    /// Whether a step gets no numbers.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// An initialized FMU that takes communication steps.
pub trait Backend: Send {
    /// Sets `inputs`, steps from `t_s` by `h_s` and writes the outputs at
    /// the end of the step into `outputs`; an error names the failing call.
    fn step(
        &mut self,
        t_s: f64,
        h_s: f64,
        inputs: &[f64],
        outputs: &mut [f64],
    ) -> Result<Stepped, String>;

    /// The String outputs ([`Outputs::string`]) got after the last step,
    /// or at the start before any, in order.
    fn strings(&self) -> &[String];
}

/// Where a communication step ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stepped {
    /// At `t_s + h_s`, as asked.
    Done,
    /// At `t_s`: the FMU ended the simulation itself there, and may not
    /// be stepped again.
    Terminated {
        /// The last time the FMU reached (s).
        t_s: f64,
        /// How it said so.
        how: Termination,
    },
}

/// How an FMU ends the simulation itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// Co-simulation: `fmi2DoStep` returned `fmi2Discard` and
    /// `fmi2Terminated` is true (the time is its `fmi2LastSuccessfulTime`).
    Discarded,
    /// Model exchange: an event iteration or a completed integrator step
    /// set `terminateSimulation`.
    Asked,
}

impl Termination {
    /// What the run's outcome says of it.
    pub fn reason(self) -> &'static str {
        match self {
            Termination::Discarded => {
                "the FMU ended the simulation (fmi2Discard, then fmi2Terminated)"
            }
            Termination::Asked => "the FMU ended the simulation (terminateSimulation)",
        }
    }
}

/// Starts the FMU of `setup` on `backend`, returning it with its outputs
/// at the start time. The fmpy worker runs on `python` if given, else on
/// `$SETTLE_PYTHON`, else on the project's `.venv` (built on first use,
/// saying so); each of its steps may take `step_timeout`.
///
/// # Errors
///
/// What stopped the FMU from starting, as text for a run's failure.
pub fn start(
    backend: FmuBackend,
    setup: &Setup,
    python: Option<&Path>,
    step_timeout: Duration,
) -> Result<(Box<dyn Backend>, Vec<f64>), String> {
    match backend {
        FmuBackend::Native => native::start(setup).map_err(|e| e.to_string()),
        FmuBackend::Fmpy => {
            archive::check(&setup.fmu).map_err(|e| e.to_string())?;
            let python = match python {
                Some(python) => python.to_path_buf(),
                None => crate::pyenv::python(&crate::pyenv::default_venv())
                    .map_err(|e| e.to_string())?,
            };
            let (worker, initial) =
                worker::Worker::start(&python, setup, step_timeout).map_err(|e| e.to_string())?;
            Ok((Box::new(worker), initial))
        }
    }
}
