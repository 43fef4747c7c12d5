//! The native backend: the FMU's binary loaded into this process and
//! called directly: an FMI 2.0 co-simulation FMU stepped by `fmi2DoStep`,
//! a model-exchange one integrated by settle ([`exchange`]), an FMI 3.0
//! co-simulation FMU stepped by `fmi3DoStep` ([`fmi3`]).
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
mod fmi3;

use super::archive::{Unpacked, unpack};
use super::description::{FmiVersion, Interface, VariableType};
use super::fmi2::*;
use super::{Backend, FmuError, Outputs, Setup, Stepped, Termination, Value};
use exchange::Exchange;

/// What the FMU logged since it was last asked.
#[derive(Debug, Default)]
struct LogSink(Mutex<Vec<String>>);

impl LogSink {
    /// Keeps one message.
    fn push(&self, message: String) {
        self.0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .push(message);
    }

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
/// ends an error with what the FMU logged. FMI 2.0 and 3.0 number their
/// statuses alike (OK, Warning, Discard, Error, Fatal); only the names
/// differ.
pub struct Checker {
    /// Boxed: the FMU holds its address for the logger.
    log: Box<LogSink>,
    worst: Cell<fmi2Status>,
    name: fn(fmi2Status) -> &'static str,
}

impl Checker {
    /// A checker that names statuses by `name`, none seen yet.
    fn new(name: fn(fmi2Status) -> &'static str) -> Self {
        Checker {
            log: Box::default(),
            worst: Cell::new(FMI2_OK),
            name,
        }
    }

    /// The log's address, the data the FMU's logger is handed back.
    fn sink(&self) -> *mut c_void {
        std::ptr::from_ref::<LogSink>(&self.log).cast_mut().cast()
    }

    /// The worst status seen.
    fn worst(&self) -> fmi2Status {
        self.worst.get()
    }

    /// Remembers `status` without failing on it.
    fn note(&self, status: fmi2Status) {
        self.worst.set(self.worst.get().max(status));
    }

    /// Fails unless `status` is OK or Warning.
    fn check(&self, function: &str, t_s: f64, status: fmi2Status) -> Result<(), String> {
        if status == FMI2_OK || status == FMI2_WARNING {
            return Ok(());
        }
        self.note(status);
        Err(format!(
            "{function} at t = {t_s} s returned {}{}",
            (self.name)(status),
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
    /// The statuses the calls returned (the worst decides what `Drop`
    /// may still call) and what the FMU logged.
    checker: Checker,
    // Dropped after the instance is freed (see `Drop`): the callbacks and
    // log the FMU may still point at, the library (unloaded in `Drop`),
    // the unpacked folder.
    _callbacks: Box<fmi2CallbackFunctions>,
    _environment: Box<LogEnvironment>,
    library: ManuallyDrop<Library>,
    _unpacked: Unpacked,
}

// SAFETY: an FMI 2.0 instance may be called from any thread as long as
// calls are not concurrent (FMI 2.0 §2.1.5); `Native` is used through
// `&mut self` only.
unsafe impl Send for Native {}

/// Unpacks the FMU of `setup` and starts it on the host of its FMI
/// version, returning the instance and its outputs at the start time.
///
/// # Errors
///
/// When the FMU cannot be unpacked, needs a Python host (PythonFMU), has
/// no binary for this platform, lacks a function, or a call during
/// instantiation and initialization fails.
pub fn start(setup: &Setup) -> Result<(Box<dyn Backend>, Vec<f64>), FmuError> {
    let unpacked = unpack(&setup.fmu)?;
    if let Some(refusal) = refuses(&unpacked.description, &setup.fmu) {
        return Err(refusal);
    }
    match unpacked.description.version {
        FmiVersion::Fmi2 => {
            let (native, initial) = Native::start(setup, unpacked)?;
            Ok((Box::new(native), initial))
        }
        FmiVersion::Fmi3 => {
            let (native, initial) = fmi3::Native3::start(setup, unpacked)?;
            Ok((Box::new(native), initial))
        }
    }
}

impl Native {
    /// Loads, instantiates and initializes the unpacked FMI 2.0 FMU of
    /// `setup`, returning the instance and its outputs at the start time.
    fn start(setup: &Setup, unpacked: Unpacked) -> Result<(Self, Vec<f64>), FmuError> {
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
        let checker = Checker::new(status_name);
        let environment = Box::new(LogEnvironment {
            sink: log_message,
            data: checker.sink(),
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
                    checker.log.drain()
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
                setup
                    .outputs
                    .numbers
                    .iter()
                    .map(|g| g.values)
                    .max()
                    .unwrap_or(0),
            ),
            string_pointers: vec![std::ptr::null(); setup.outputs.string.len()],
            strings: vec![String::new(); setup.outputs.string.len()],
            checker,
            _callbacks: callbacks,
            _environment: environment,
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
        for start in &setup.values {
            let status = self.set(start.value_reference, &start.value)?;
            self.check(start.value.setter(), t0, status)?;
        }
        self.check("fmi2ExitInitializationMode", t0, unsafe {
            (api.exit_initialization_mode)(c)
        })?;
        if let Stepper::ModelExchange(exchange) = &mut self.stepper
            && exchange.initialize(&self.checker, t0)?
        {
            return Err(format!(
                "the model asked to terminate in its initial event iteration at t = {t0} s"
            ));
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
                Value::Integer(i) => {
                    // The mapping held FMI 2.0's integers to 32 bits.
                    let i = fmi2Integer::try_from(*i)
                        .map_err(|_| format!("{i} does not fit an fmi2Integer"))?;
                    (api.set_integer)(c, &vr, 1, &i)
                }
                Value::Boolean(b) => (api.set_boolean)(c, &vr, 1, &fmi2Boolean::from(*b)),
                Value::String(s) => {
                    let s = CString::new(s.as_str()).map_err(|_| format!("{s:?} has a NUL"))?;
                    (api.set_string)(c, &vr, 1, &s.as_ptr())
                }
            }
        })
    }

    /// The outputs at `t_s`, in [`Outputs`]' order: the Real ones
    /// straight in, the Integer, Enumeration and Boolean ones through
    /// `self.integers`.
    fn get_outputs(&mut self, t_s: f64, outputs: &mut [f64]) -> Result<(), String> {
        let mut rest = outputs;
        for group in &self.outputs.numbers {
            let (out, after) = rest.split_at_mut(group.values);
            rest = after;
            let vrs = &group.value_references;
            let (function, status) = if group.kind == VariableType::Real {
                // SAFETY: `out` has as many elements as value references.
                let status = unsafe {
                    (self.api.get_real)(self.component, vrs.as_ptr(), vrs.len(), out.as_mut_ptr())
                };
                ("fmi2GetReal", status)
            } else {
                let (function, get) = match group.kind {
                    VariableType::Boolean => ("fmi2GetBoolean", self.api.get_boolean),
                    _ => ("fmi2GetInteger", self.api.get_integer),
                };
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
                for (x, i) in out.iter_mut().zip(&self.integers) {
                    *x = f64::from(*i);
                }
                (function, status)
            };
            self.check(function, t_s, status)?;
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
        keep_strings(
            "fmi2GetString",
            t_s,
            vrs,
            &self.string_pointers,
            &mut self.strings,
        )
    }

    /// Fails unless `status` is `fmi2OK` or `fmi2Warning`.
    fn check(&self, function: &str, t_s: f64, status: fmi2Status) -> Result<(), String> {
        self.checker.check(function, t_s, status)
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
        self.checker.note(FMI2_DISCARD);
        let discarded = format!("fmi2DoStep at t = {t_s} s returned fmi2Discard");
        let mut terminated = FMI2_FALSE;
        // SAFETY: the instance is live; the value is written through a valid pointer.
        let status =
            unsafe { (cs.get_boolean_status)(self.component, FMI2_TERMINATED, &mut terminated) };
        if status != FMI2_OK && status != FMI2_WARNING {
            return Err(format!(
                "{discarded}, and fmi2GetBooleanStatus(fmi2Terminated) returned {}{}",
                status_name(status),
                self.checker.logged()
            ));
        }
        if terminated == FMI2_FALSE {
            return Err(format!(
                "{discarded} without terminating (fmi2GetBooleanStatus(fmi2Terminated) is \
                 false): the step was not taken, and settle does not retry it{}",
                self.checker.logged()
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
                if let Some(end_s) = exchange.step(&self.checker, t_s, h_s)? {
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
        let (api, c) = (self.api, self.component);
        // SAFETY: the instance is live; nothing uses the library afterwards.
        unsafe {
            release(
                self.checker.worst(),
                || {
                    (api.terminate)(c);
                },
                || (api.free_instance)(c),
                &mut self.library,
            );
        }
    }
}

/// Ends an instance as far as the worst status it returned allows (FMI 2.0
/// §2.1.3, FMI 3.0 §2.2.3, which number their statuses alike): terminates
/// it unless a call returned Error or worse, then frees it and unloads the
/// library unless a call returned Fatal, after which no call is allowed
/// and both are leaked rather than freed under the FMU.
///
/// # Safety
///
/// `terminate` and `free` call a live instance of `library`, which nothing
/// uses after this.
unsafe fn release(
    worst: fmi2Status,
    terminate: impl FnOnce(),
    free: impl FnOnce(),
    library: &mut ManuallyDrop<Library>,
) {
    if worst >= FMI2_FATAL {
        return;
    }
    if worst < FMI2_ERROR {
        terminate();
    }
    free();
    // SAFETY: by the caller, nothing uses the library any more.
    unsafe { ManuallyDrop::drop(library) };
}

/// Copies the strings a `Get*String` call (`function`, at `t_s`) gave for
/// the variables `vrs` at `pointers` into `kept`, each only when it
/// changed (the FMU's pointers live until its next call).
fn keep_strings(
    function: &str,
    t_s: f64,
    vrs: &[u32],
    pointers: &[fmi2String],
    kept: &mut [String],
) -> Result<(), String> {
    for ((&vr, &pointer), kept) in vrs.iter().zip(pointers).zip(kept) {
        if pointer.is_null() {
            return Err(format!(
                "{function} at t = {t_s} s gave no string for value reference {vr}"
            ));
        }
        // SAFETY: a non-null string of the FMU is NUL-terminated, valid
        // until its next call.
        let text = unsafe { CStr::from_ptr(pointer) }.to_string_lossy();
        if *kept != text {
            *kept = text.into_owned();
        }
    }
    Ok(())
}

/// Copies function `name` out of the library.
fn symbol<T: Copy>(library: &Library, name: &str) -> Result<T, String> {
    // SAFETY: `T` is the function's type in the FMI headers.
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
    sink.push(format!("[{}] {category}: {message}", status_name(status)));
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
