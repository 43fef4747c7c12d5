//! The FMI 2.0 C interface (`fmi2TypesPlatform.h`, `fmi2FunctionTypes.h`):
//! the types and function signatures that the native host calls and that
//! settle's exported FMUs (`models/fmu`) define.
//!
//! Written by hand from the standard's headers rather than generated with
//! bindgen, which would need libclang on every machine that builds settle.

#![allow(non_camel_case_types)]

use std::ffi::{c_char, c_int, c_uint, c_void};

/// `fmi2Component`: an FMU instance.
pub type fmi2Component = *mut c_void;
/// `fmi2ComponentEnvironment`: the host's pointer handed back to callbacks.
pub type fmi2ComponentEnvironment = *mut c_void;
/// `fmi2String`.
pub type fmi2String = *const c_char;
/// `fmi2Boolean`.
pub type fmi2Boolean = c_int;
/// `fmi2Real`.
pub type fmi2Real = f64;
/// `fmi2Integer`.
pub type fmi2Integer = c_int;
/// `fmi2ValueReference`.
pub type fmi2ValueReference = c_uint;
/// `fmi2Status` (an enum in C, an int on every platform settle runs on).
pub type fmi2Status = c_int;
/// `fmi2Type`.
pub type fmi2Type = c_int;
/// `fmi2StatusKind`: what `fmi2Get*Status` is asked.
pub type fmi2StatusKind = c_int;

/// `fmi2True`.
pub const FMI2_TRUE: fmi2Boolean = 1;
/// `fmi2False`.
pub const FMI2_FALSE: fmi2Boolean = 0;
/// `fmi2OK`.
pub const FMI2_OK: fmi2Status = 0;
/// `fmi2Warning`.
pub const FMI2_WARNING: fmi2Status = 1;
/// `fmi2Discard`.
pub const FMI2_DISCARD: fmi2Status = 2;
/// `fmi2Error`.
pub const FMI2_ERROR: fmi2Status = 3;
/// `fmi2Fatal`.
pub const FMI2_FATAL: fmi2Status = 4;
/// `fmi2Pending`.
pub const FMI2_PENDING: fmi2Status = 5;
/// `fmi2ModelExchange`.
pub const FMI2_MODEL_EXCHANGE: fmi2Type = 0;
/// `fmi2CoSimulation`.
pub const FMI2_CO_SIMULATION: fmi2Type = 1;
/// `fmi2LastSuccessfulTime`, an `fmi2StatusKind`.
pub const FMI2_LAST_SUCCESSFUL_TIME: fmi2StatusKind = 2;
/// `fmi2Terminated`, an `fmi2StatusKind`.
pub const FMI2_TERMINATED: fmi2StatusKind = 3;

/// The name of a status, as the standard spells it.
pub fn status_name(status: fmi2Status) -> &'static str {
    match status {
        FMI2_OK => "fmi2OK",
        FMI2_WARNING => "fmi2Warning",
        FMI2_DISCARD => "fmi2Discard",
        FMI2_ERROR => "fmi2Error",
        FMI2_FATAL => "fmi2Fatal",
        FMI2_PENDING => "fmi2Pending",
        _ => "an undefined fmi2Status",
    }
}

/// `fmi2CallbackLogger`, variadic in C: the message is a printf format.
pub type fmi2CallbackLogger = unsafe extern "C" fn(
    fmi2ComponentEnvironment,
    fmi2String,
    fmi2Status,
    fmi2String,
    fmi2String,
    ...
);
/// `fmi2CallbackAllocateMemory` (calloc's signature).
pub type fmi2CallbackAllocateMemory = unsafe extern "C" fn(usize, usize) -> *mut c_void;
/// `fmi2CallbackFreeMemory`.
pub type fmi2CallbackFreeMemory = unsafe extern "C" fn(*mut c_void);
/// `fmi2StepFinished`.
pub type fmi2StepFinished = unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status);

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct fmi2CallbackFunctions {
    /// Where the FMU reports messages.
    pub logger: Option<fmi2CallbackLogger>,
    /// How the FMU allocates.
    pub allocate_memory: Option<fmi2CallbackAllocateMemory>,
    /// How the FMU frees what it allocated.
    pub free_memory: Option<fmi2CallbackFreeMemory>,
    /// Asynchronous steps only; null here.
    pub step_finished: Option<fmi2StepFinished>,
    /// Handed back as the first argument of the callbacks.
    pub component_environment: fmi2ComponentEnvironment,
}

/// `fmi2InstantiateTYPE`.
pub type fmi2Instantiate = unsafe extern "C" fn(
    fmi2String,
    fmi2Type,
    fmi2String,
    fmi2String,
    *const fmi2CallbackFunctions,
    fmi2Boolean,
    fmi2Boolean,
) -> fmi2Component;
/// `fmi2FreeInstanceTYPE`.
pub type fmi2FreeInstance = unsafe extern "C" fn(fmi2Component);
/// `fmi2SetupExperimentTYPE`.
pub type fmi2SetupExperiment = unsafe extern "C" fn(
    fmi2Component,
    fmi2Boolean,
    fmi2Real,
    fmi2Real,
    fmi2Boolean,
    fmi2Real,
) -> fmi2Status;
/// `fmi2EnterInitializationModeTYPE`, `fmi2ExitInitializationModeTYPE`,
/// `fmi2TerminateTYPE`, `fmi2ResetTYPE`, `fmi2CancelStepTYPE`.
pub type fmi2ComponentCall = unsafe extern "C" fn(fmi2Component) -> fmi2Status;
/// `fmi2GetRealTYPE`.
pub type fmi2GetReal = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *mut fmi2Real,
) -> fmi2Status;
/// `fmi2GetIntegerTYPE`, and `fmi2GetBooleanTYPE` (`fmi2Boolean` is an
/// `int` too).
pub type fmi2GetInteger = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *mut fmi2Integer,
) -> fmi2Status;
/// `fmi2GetStringTYPE`: the FMU writes a pointer to each value, valid
/// until its next call.
pub type fmi2GetString = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *mut fmi2String,
) -> fmi2Status;
/// `fmi2SetRealTYPE`.
pub type fmi2SetReal = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *const fmi2Real,
) -> fmi2Status;
/// `fmi2SetIntegerTYPE` (also for Boolean, whose values are `fmi2Boolean`).
pub type fmi2SetInteger = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *const fmi2Integer,
) -> fmi2Status;
/// `fmi2SetStringTYPE`.
pub type fmi2SetString = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *const fmi2String,
) -> fmi2Status;
/// `fmi2DoStepTYPE`.
pub type fmi2DoStep =
    unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status;
/// `fmi2GetRealStatusTYPE`.
pub type fmi2GetRealStatus =
    unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Real) -> fmi2Status;
/// `fmi2GetBooleanStatusTYPE`.
pub type fmi2GetBooleanStatus =
    unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Boolean) -> fmi2Status;

/// `fmi2EventInfo`: what an event iteration (`fmi2NewDiscreteStates`)
/// says of the model after it.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct fmi2EventInfo {
    /// Another round of `fmi2NewDiscreteStates` is needed.
    pub new_discrete_states_needed: fmi2Boolean,
    /// The model ends the simulation.
    pub terminate_simulation: fmi2Boolean,
    /// The states' nominal values changed.
    pub nominals_of_continuous_states_changed: fmi2Boolean,
    /// The continuous states were re-initialized: read them again.
    pub values_of_continuous_states_changed: fmi2Boolean,
    /// `next_event_time` is a time event ahead.
    pub next_event_time_defined: fmi2Boolean,
    /// The next time event (s), when defined.
    pub next_event_time: fmi2Real,
}

/// `fmi2SetTimeTYPE`.
pub type fmi2SetTime = unsafe extern "C" fn(fmi2Component, fmi2Real) -> fmi2Status;
/// `fmi2SetContinuousStatesTYPE`.
pub type fmi2SetContinuousStates =
    unsafe extern "C" fn(fmi2Component, *const fmi2Real, usize) -> fmi2Status;
/// `fmi2GetDerivativesTYPE`, `fmi2GetEventIndicatorsTYPE`,
/// `fmi2GetContinuousStatesTYPE`.
pub type fmi2GetVector = unsafe extern "C" fn(fmi2Component, *mut fmi2Real, usize) -> fmi2Status;
/// `fmi2CompletedIntegratorStepTYPE`.
pub type fmi2CompletedIntegratorStep = unsafe extern "C" fn(
    fmi2Component,
    fmi2Boolean,
    *mut fmi2Boolean,
    *mut fmi2Boolean,
) -> fmi2Status;
/// `fmi2NewDiscreteStatesTYPE`.
pub type fmi2NewDiscreteStates =
    unsafe extern "C" fn(fmi2Component, *mut fmi2EventInfo) -> fmi2Status;

/// The 34 functions of an FMI 2.0 co-simulation FMU, every one of which
/// fmpy's `FMU2Slave` looks up when it loads a binary.
pub const FUNCTIONS: [&str; 34] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];
