//! The native backend: an FMI 2.0 binary loaded into this process and
//! called directly: a co-simulation FMU stepped by `fmi2DoStep`, a
//! model-exchange one integrated by settle ([`exchange`]).
//!
//! The binary is untrusted in what it returns, not in what it does: it runs
//! in the harness's process, so a crash of the FMU's code is a crash of the
//! harness and a hang is a hang (use the fmpy backend, a separate process
//! with a step timeout, for FMUs you do not trust that far). Every status
//! is checked; anything worse than `fmi2Warning` fails the step with the
//! function's name, the time and what the FMU logged.

use std::cell::Cell;
use std::ffi::{CStr, CString, c_void};
use std::mem::ManuallyDrop;
use std::path::Path;
use std::sync::Mutex;

use libloading::Library;

mod exchange;

use super::archive::{Unpacked, unpack};
use super::description::Interface;
use super::fmi2::*;
use super::{Backend, FmuError, Outputs, Setup, Stepped, Termination, Value};
use exchange::Exchange;

/// What the FMU logged since it was last asked.
#[derive(Debug, Default)]
struct LogSink(Mutex<Vec<String>>);

impl LogSink {
    /// Takes the messages, joined for an error text.
    fn drain(&self) -> String {
        let mut messages = self
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let text = messages.join("; ");
        messages.clear();
        text
    }
}

/// The component environment the C logger shim (`csrc/fmi2_logger.c`)
/// is given: where it sends each formatted message.
#[repr(C)]
struct LogEnvironment {
    sink: unsafe extern "C" fn(*mut c_void, fmi2Status, fmi2String, fmi2String),
    data: *mut c_void,
}

unsafe extern "C" {
    /// The logger callback: formats the printf-style message and calls the
    /// environment's sink with the text.
    fn settle_fmi2_logger(
        env: fmi2ComponentEnvironment,
        instance: fmi2String,
        status: fmi2Status,
        category: fmi2String,
        message: fmi2String,
        ...
    );
}

/// The FMU's functions, copied out of the library (valid while it is loaded).
#[derive(Clone, Copy)]
struct Api {
    instantiate: fmi2Instantiate,
    free_instance: fmi2FreeInstance,
    setup_experiment: fmi2SetupExperiment,
    enter_initialization_mode: fmi2ComponentCall,
    exit_initialization_mode: fmi2ComponentCall,
    terminate: fmi2ComponentCall,
    get_real: fmi2GetReal,
    get_integer: fmi2GetInteger,
    get_boolean: fmi2GetInteger,
    get_string: fmi2GetString,
    set_real: fmi2SetReal,
    set_integer: fmi2SetInteger,
    set_boolean: fmi2SetInteger,
    set_string: fmi2SetString,
}

/// The co-simulation functions, copied out of the library.
#[derive(Clone, Copy)]
struct CoSimulation {
    do_step: fmi2DoStep,
    get_real_status: fmi2GetRealStatus,
    get_boolean_status: fmi2GetBooleanStatus,
}

/// How an instance advances in time.
enum Stepper {
    /// By its own `fmi2DoStep`.
    CoSimulation(CoSimulation),
    /// By settle's integrator.
    ModelExchange(Box<Exchange>),
}

/// Checks the statuses of an instance's calls: remembers the worst, and
/// ends an error with what the FMU logged.
pub struct Checker<'a> {
    log: &'a LogSink,
    worst: &'a Cell<fmi2Status>,
}

impl Checker<'_> {
    /// Fails unless `status` is `fmi2OK` or `fmi2Warning`.
    fn check(&self, function: &str, t_s: f64, status: fmi2Status) -> Result<(), String> {
        if status == FMI2_OK || status == FMI2_WARNING {
            return Ok(());
        }
        self.worst.set(self.worst.get().max(status));
        Err(format!(
            "{function} at t = {t_s} s returned {}{}",
            status_name(status),
            self.logged()
        ))
    }

    /// What the FMU logged since last asked, as the end of an error.
    fn logged(&self) -> String {
        let logged = self.log.drain();
        if logged.is_empty() {
            String::new()
        } else {
            format!("; the FMU logged: {logged}")
        }
    }
}

/// A running instance of an FMU loaded natively.
pub struct Native {
    api: Api,
    stepper: Stepper,
    component: fmi2Component,
    inputs: Vec<fmi2ValueReference>,
    outputs: Outputs,
    /// Where `fmi2GetInteger` and `fmi2GetBoolean` write, before their
    /// values join the outputs as f64.
    integers: Vec<fmi2Integer>,
    /// Where `fmi2GetString` writes its pointers.
    string_pointers: Vec<fmi2String>,
    /// The String outputs got last, copied out of the FMU.
    strings: Vec<String>,
    /// The worst status a call returned: after `fmi2Error` the instance
    /// may only be freed (no `fmi2Terminate`), after `fmi2Fatal` not even
    /// that (FMI 2.0 §2.1.3).
    worst: Cell<fmi2Status>,
    // Dropped after the instance is freed (see `Drop`): the callbacks and
    // log the FMU may still point at, the library (unloaded in `Drop`),
    // the unpacked folder.
    _callbacks: Box<fmi2CallbackFunctions>,
    _environment: Box<LogEnvironment>,
    log: Box<LogSink>,
    library: ManuallyDrop<Library>,
    _unpacked: Unpacked,
}

// SAFETY: an FMI 2.0 instance may be called from any thread as long as
// calls are not concurrent (FMI 2.0 §2.1.5); `Native` is used through
// `&mut self` only.
unsafe impl Send for Native {}

impl Native {
    /// Unpacks, loads, instantiates and initializes the FMU of `setup`,
    /// returning the instance and its outputs at the start time.
    ///
    /// # Errors
    ///
    /// When the FMU cannot be unpacked, needs a Python host (PythonFMU),
    /// has no binary for this platform, lacks a function, or a call during
    /// instantiation and initialization fails.
    pub fn start(setup: &Setup) -> Result<(Self, Vec<f64>), FmuError> {
        let unpacked = unpack(&setup.fmu)?;
        if let Some(refusal) = refuses(&unpacked.description, &setup.fmu) {
            return Err(refusal);
        }
        let binary = unpacked.binary(&setup.fmu)?;
        let load_error = |reason: String| FmuError::Load {
            file: setup.fmu.clone(),
            reason,
        };
        // SAFETY: loading runs the library's initializers: the FMU is
        // trusted to the extent of running in this process (module docs).
        let library = unsafe { Library::new(&binary) }
            .map_err(|e| load_error(format!("cannot load {}: {e}", binary.display())))?;
        let api = Api::load(&library).map_err(load_error)?;
        let log = Box::<LogSink>::default();
        let environment = Box::new(LogEnvironment {
            sink: log_message,
            data: std::ptr::from_ref::<LogSink>(&log).cast_mut().cast(),
        });
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: Some(settle_fmi2_logger),
            allocate_memory: Some(allocate),
            free_memory: Some(free),
            step_finished: None,
            component_environment: std::ptr::from_ref::<LogEnvironment>(&environment)
                .cast_mut()
                .cast(),
        });
        let c_string =
            |s: &str| CString::new(s).map_err(|_| load_error(format!("{s:?} has a NUL")));
        let instance = c_string(&setup.instance)?;
        let guid = c_string(&unpacked.description.guid)?;
        let resources = c_string(&unpacked.resources_uri())?;
        let kind = match unpacked.description.interface {
            Interface::CoSimulation => FMI2_CO_SIMULATION,
            Interface::ModelExchange { .. } => FMI2_MODEL_EXCHANGE,
        };
        // SAFETY: the strings and callbacks outlive the call; the callbacks
        // box outlives the instance (it is freed in `Drop` first).
        let component = unsafe {
            (api.instantiate)(
                instance.as_ptr(),
                kind,
                guid.as_ptr(),
                resources.as_ptr(),
                &raw const *callbacks,
                FMI2_FALSE,
                FMI2_FALSE,
            )
        };
        if component.is_null() {
            return Err(FmuError::Call {
                file: setup.fmu.clone(),
                reason: format!(
                    "fmi2Instantiate returned NULL; the FMU logged: {}",
                    log.drain()
                ),
            });
        }
        let stepper = match unpacked.description.interface {
            Interface::CoSimulation => CoSimulation::load(&library).map(Stepper::CoSimulation),
            Interface::ModelExchange {
                states,
                event_indicators,
            } => Exchange::load(&library, component, states, event_indicators)
                .map(|e| Stepper::ModelExchange(Box::new(e))),
        };
        let stepper = match stepper {
            Ok(stepper) => stepper,
            Err(reason) => {
                // SAFETY: the instance was just made and is freed once.
                unsafe { (api.free_instance)(component) };
                return Err(load_error(reason));
            }
        };
        let mut native = Native {
            api,
            stepper,
            component,
            inputs: setup.inputs.clone(),
            outputs: setup.outputs.clone(),
            integers: Vec::with_capacity(
                setup.outputs.integer.len().max(setup.outputs.boolean.len()),
            ),
            string_pointers: vec![std::ptr::null(); setup.outputs.string.len()],
            strings: vec![String::new(); setup.outputs.string.len()],
            worst: Cell::new(FMI2_OK),
            _callbacks: callbacks,
            _environment: environment,
            log,
            library: ManuallyDrop::new(library),
            _unpacked: unpacked,
        };
        let mut initial = vec![0.0; setup.outputs.len()];
        native
            .initialize(setup, &mut initial)
            .map_err(|reason| FmuError::Call {
                file: setup.fmu.clone(),
                reason,
            })?;
        Ok((native, initial))
    }

    /// Setup experiment, initialization mode with the start values, and the
    /// first outputs.
    fn initialize(&mut self, setup: &Setup, outputs: &mut [f64]) -> Result<(), String> {
        let (api, c) = (self.api, self.component);
        let t0 = setup.start_time_s;
        // SAFETY: `c` is a live instance of this library.
        self.check("fmi2SetupExperiment", t0, unsafe {
            (api.setup_experiment)(c, FMI2_FALSE, 0.0, t0, FMI2_FALSE, 0.0)
        })?;
        self.check("fmi2EnterInitializationMode", t0, unsafe {
            (api.enter_initialization_mode)(c)
        })?;
        for (vr, value) in &setup.values {
            let status = self.set(*vr, value)?;
            self.check(value.setter(), t0, status)?;
        }
        self.check("fmi2ExitInitializationMode", t0, unsafe {
            (api.exit_initialization_mode)(c)
        })?;
        if let Stepper::ModelExchange(exchange) = &mut self.stepper {
            let checker = Checker {
                log: &self.log,
                worst: &self.worst,
            };
            if exchange.initialize(&checker, t0)? {
                return Err(format!(
                    "the model asked to terminate in its initial event iteration at t = {t0} s"
                ));
            }
        }
        self.get_outputs(t0, outputs)
    }

    /// Sets one start value or parameter.
    fn set(&self, vr: fmi2ValueReference, value: &Value) -> Result<fmi2Status, String> {
        let (api, c) = (self.api, self.component);
        // SAFETY: one value reference, one value, both live for the call.
        Ok(unsafe {
            match value {
                Value::Real(x) => (api.set_real)(c, &vr, 1, x),
                Value::Integer(i) => (api.set_integer)(c, &vr, 1, i),
                Value::Boolean(b) => (api.set_boolean)(c, &vr, 1, &fmi2Boolean::from(*b)),
                Value::String(s) => {
                    let s = CString::new(s.as_str()).map_err(|_| format!("{s:?} has a NUL"))?;
                    (api.set_string)(c, &vr, 1, &s.as_ptr())
                }
            }
        })
    }

    /// The outputs at `t_s`, in [`Outputs`]' order.
    fn get_outputs(&mut self, t_s: f64, outputs: &mut [f64]) -> Result<(), String> {
        let Outputs {
            real,
            integer,
            boolean,
            string: _,
        } = &self.outputs;
        let (reals, rest) = outputs.split_at_mut(real.len());
        let (integers, booleans) = rest.split_at_mut(integer.len());
        // SAFETY: `reals` has as many elements as value references.
        let status = unsafe {
            (self.api.get_real)(
                self.component,
                real.as_ptr(),
                real.len(),
                reals.as_mut_ptr(),
            )
        };
        self.check("fmi2GetReal", t_s, status)?;
        for (function, get, vrs, out) in [
            ("fmi2GetInteger", self.api.get_integer, integer, integers),
            ("fmi2GetBoolean", self.api.get_boolean, boolean, booleans),
        ] {
            if vrs.is_empty() {
                continue;
            }
            self.integers.resize(vrs.len(), 0);
            // SAFETY: the buffer has as many elements as value references.
            let status = unsafe {
                get(
                    self.component,
                    vrs.as_ptr(),
                    vrs.len(),
                    self.integers.as_mut_ptr(),
                )
            };
            self.check(function, t_s, status)?;
            for (x, i) in out.iter_mut().zip(&self.integers) {
                *x = f64::from(*i);
            }
        }
        self.get_strings(t_s)
    }

    /// The String outputs at `t_s` into `self.strings`, each copied only
    /// when it changed (the FMU's pointers live until its next call).
    fn get_strings(&mut self, t_s: f64) -> Result<(), String> {
        let vrs = &self.outputs.string;
        if vrs.is_empty() {
            return Ok(());
        }
        // SAFETY: the buffer has as many elements as value references.
        let status = unsafe {
            (self.api.get_string)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                self.string_pointers.as_mut_ptr(),
            )
        };
        self.check("fmi2GetString", t_s, status)?;
        for (k, (&pointer, kept)) in self
            .string_pointers
            .iter()
            .zip(&mut self.strings)
            .enumerate()
        {
            if pointer.is_null() {
                return Err(format!(
                    "fmi2GetString at t = {t_s} s gave no string for value reference {}",
                    vrs[k]
                ));
            }
            // SAFETY: a non-null fmi2String is a NUL-terminated string,
            // valid until the FMU's next call.
            let text = unsafe { CStr::from_ptr(pointer) }.to_string_lossy();
            if *kept != text {
                *kept = text.into_owned();
            }
        }
        Ok(())
    }

    /// The checker of this instance's calls.
    fn checker(&self) -> Checker<'_> {
        Checker {
            log: &self.log,
            worst: &self.worst,
        }
    }

    /// Fails unless `status` is `fmi2OK` or `fmi2Warning`.
    fn check(&self, function: &str, t_s: f64, status: fmi2Status) -> Result<(), String> {
        self.checker().check(function, t_s, status)
    }

    /// What the FMU logged since last asked, as the end of an error.
    fn logged(&self) -> String {
        self.checker().logged()
    }

    /// After `fmi2DoStep` from `t_s` returned `fmi2Discard`: if the FMU
    /// says it terminated (`fmi2Terminated`), its last successful time and
    /// its outputs there; else the failure, saying that it did not.
    fn ended(
        &mut self,
        cs: CoSimulation,
        t_s: f64,
        outputs: &mut [f64],
    ) -> Result<Stepped, String> {
        self.worst.set(self.worst.get().max(FMI2_DISCARD));
        let discarded = format!("fmi2DoStep at t = {t_s} s returned fmi2Discard");
        let mut terminated = FMI2_FALSE;
        // SAFETY: the instance is live; the value is written through a valid pointer.
        let status =
            unsafe { (cs.get_boolean_status)(self.component, FMI2_TERMINATED, &mut terminated) };
        if status != FMI2_OK && status != FMI2_WARNING {
            return Err(format!(
                "{discarded}, and fmi2GetBooleanStatus(fmi2Terminated) returned {}{}",
                status_name(status),
                self.logged()
            ));
        }
        if terminated == FMI2_FALSE {
            return Err(format!(
                "{discarded} without terminating (fmi2GetBooleanStatus(fmi2Terminated) is \
                 false): the step was not taken, and settle does not retry it{}",
                self.logged()
            ));
        }
        let mut last_s = t_s;
        // SAFETY: as above.
        let status =
            unsafe { (cs.get_real_status)(self.component, FMI2_LAST_SUCCESSFUL_TIME, &mut last_s) };
        self.check("fmi2GetRealStatus", t_s, status)?;
        self.get_outputs(last_s, outputs)?;
        Ok(Stepped::Terminated {
            t_s: last_s,
            how: Termination::Discarded,
        })
    }
}

impl Backend for Native {
    fn step(
        &mut self,
        t_s: f64,
        h_s: f64,
        inputs: &[f64],
        outputs: &mut [f64],
    ) -> Result<Stepped, String> {
        debug_assert_eq!(inputs.len(), self.inputs.len());
        let (api, c) = (self.api, self.component);
        // SAFETY: buffers match the value references in length.
        let status =
            unsafe { (api.set_real)(c, self.inputs.as_ptr(), self.inputs.len(), inputs.as_ptr()) };
        self.check("fmi2SetReal", t_s, status)?;
        match &mut self.stepper {
            Stepper::CoSimulation(cs) => {
                let cs = *cs;
                let status = unsafe { (cs.do_step)(c, t_s, h_s, FMI2_TRUE) };
                if status == FMI2_DISCARD {
                    return self.ended(cs, t_s, outputs);
                }
                self.check("fmi2DoStep", t_s, status)?;
            }
            Stepper::ModelExchange(exchange) => {
                let checker = Checker {
                    log: &self.log,
                    worst: &self.worst,
                };
                if let Some(end_s) = exchange.step(&checker, t_s, h_s)? {
                    self.get_outputs(end_s, outputs)?;
                    return Ok(Stepped::Terminated {
                        t_s: end_s,
                        how: Termination::Asked,
                    });
                }
            }
        }
        self.get_outputs(t_s + h_s, outputs)?;
        Ok(Stepped::Done)
    }

    fn strings(&self) -> &[String] {
        &self.strings
    }
}

impl Drop for Native {
    fn drop(&mut self) {
        let worst = self.worst.get();
        if worst >= FMI2_FATAL {
            // The FMU forbids any further call: its instance and library
            // are leaked rather than freed or unloaded under it.
            return;
        }
        // SAFETY: the instance is live and freed exactly once, before the
        // library is unloaded, which nothing uses afterwards.
        unsafe {
            if worst < FMI2_ERROR {
                (self.api.terminate)(self.component);
            }
            (self.api.free_instance)(self.component);
            ManuallyDrop::drop(&mut self.library);
        }
    }
}

/// Copies function `name` out of the library.
fn symbol<T: Copy>(library: &Library, name: &str) -> Result<T, String> {
    // SAFETY: `T` is the function's type in the FMI 2.0 headers.
    unsafe { library.get::<T>(name.as_bytes()) }
        .map(|s| *s)
        .map_err(|e| format!("the binary has no function {name}: {e}"))
}

impl CoSimulation {
    fn load(library: &Library) -> Result<Self, String> {
        Ok(CoSimulation {
            do_step: symbol(library, "fmi2DoStep")?,
            get_real_status: symbol(library, "fmi2GetRealStatus")?,
            get_boolean_status: symbol(library, "fmi2GetBooleanStatus")?,
        })
    }
}

impl Api {
    fn load(library: &Library) -> Result<Self, String> {
        Ok(Api {
            instantiate: symbol(library, "fmi2Instantiate")?,
            free_instance: symbol(library, "fmi2FreeInstance")?,
            setup_experiment: symbol(library, "fmi2SetupExperiment")?,
            enter_initialization_mode: symbol(library, "fmi2EnterInitializationMode")?,
            exit_initialization_mode: symbol(library, "fmi2ExitInitializationMode")?,
            terminate: symbol(library, "fmi2Terminate")?,
            get_real: symbol(library, "fmi2GetReal")?,
            get_integer: symbol(library, "fmi2GetInteger")?,
            get_boolean: symbol(library, "fmi2GetBoolean")?,
            get_string: symbol(library, "fmi2GetString")?,
            set_real: symbol(library, "fmi2SetReal")?,
            set_integer: symbol(library, "fmi2SetInteger")?,
            set_boolean: symbol(library, "fmi2SetBoolean")?,
            set_string: symbol(library, "fmi2SetString")?,
        })
    }
}

impl Value {
    /// The function that sets a value of this type.
    fn setter(&self) -> &'static str {
        match self {
            Value::Real(_) => "fmi2SetReal",
            Value::Integer(_) => "fmi2SetInteger",
            Value::Boolean(_) => "fmi2SetBoolean",
            Value::String(_) => "fmi2SetString",
        }
    }
}

/// Keeps a message the FMU logged, formatted by the C shim.
unsafe extern "C" fn log_message(
    data: *mut c_void,
    status: fmi2Status,
    category: fmi2String,
    message: fmi2String,
) {
    if data.is_null() {
        return;
    }
    // SAFETY: `data` is the instance's `LogSink`, alive while the instance
    // is; the strings are NUL-terminated or null.
    let (sink, category, message) =
        unsafe { (&*data.cast::<LogSink>(), text(category), text(message)) };
    let mut messages = sink
        .0
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    messages.push(format!("[{}] {category}: {message}", status_name(status)));
}

/// A C string as text (empty when null).
///
/// # Safety
///
/// `s` is null or NUL-terminated.
unsafe fn text(s: fmi2String) -> String {
    if s.is_null() {
        return String::new();
    }
    // SAFETY: by the caller.
    unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned()
}

/// `fmi2CallbackAllocateMemory`: zeroed memory, as calloc.
unsafe extern "C" fn allocate(count: usize, size: usize) -> *mut c_void {
    // SAFETY: calloc is safe to call with any sizes.
    unsafe { libc::calloc(count, size) }
}

/// `fmi2CallbackFreeMemory`.
unsafe extern "C" fn free(ptr: *mut c_void) {
    // SAFETY: `ptr` came from `allocate` (or is null).
    unsafe { libc::free(ptr) }
}

/// Why the FMU at `fmu`, described by `description`, cannot run on this
/// backend at all: a PythonFMU FMU runs its model in the host's Python.
pub fn refuses(description: &super::description::ModelDescription, fmu: &Path) -> Option<FmuError> {
    description
        .needs_python_host()
        .then(|| FmuError::NeedsPythonHost {
            file: fmu.to_path_buf(),
            tool: description.generation_tool.clone().unwrap_or_default(),
        })
}
