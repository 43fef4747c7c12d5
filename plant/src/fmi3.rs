//! The FMI 3.0 C interface (`fmi3PlatformTypes.h`, `fmi3FunctionTypes.h`)
//! as far as a co-simulation host calls it: the types and the signatures
//! of the functions the native host loads.
//!
//! Written by hand from the standard's headers rather than generated with
//! bindgen, which would need libclang on every machine that builds settle.
//! Unlike FMI 2.0, one getter and one setter exist per type, each taking
//! the number of values beside the number of value references (an array
//! variable has one value reference and many values).

#![allow(non_camel_case_types)]

use std::ffi::{c_char, c_int, c_void};

/// `fmi3Instance`: an FMU instance.
pub type fmi3Instance = *mut c_void;
/// `fmi3InstanceEnvironment`: the host's pointer handed back to callbacks.
pub type fmi3InstanceEnvironment = *mut c_void;
/// `fmi3String`.
pub type fmi3String = *const c_char;
/// `fmi3Boolean`: C's `bool`.
pub type fmi3Boolean = bool;
/// `fmi3Float64`.
pub type fmi3Float64 = f64;
/// `fmi3ValueReference`.
pub type fmi3ValueReference = u32;
/// `fmi3Status` (an enum in C, an int on every platform settle runs on).
pub type fmi3Status = c_int;

/// `fmi3OK`.
pub const FMI3_OK: fmi3Status = 0;
/// `fmi3Warning`.
pub const FMI3_WARNING: fmi3Status = 1;
/// `fmi3Discard`.
pub const FMI3_DISCARD: fmi3Status = 2;
/// `fmi3Error`.
pub const FMI3_ERROR: fmi3Status = 3;
/// `fmi3Fatal`.
pub const FMI3_FATAL: fmi3Status = 4;

/// The name of a status, as the standard spells it.
pub fn status_name(status: fmi3Status) -> &'static str {
    match status {
        FMI3_OK => "fmi3OK",
        FMI3_WARNING => "fmi3Warning",
        FMI3_DISCARD => "fmi3Discard",
        FMI3_ERROR => "fmi3Error",
        FMI3_FATAL => "fmi3Fatal",
        _ => "an unknown fmi3Status",
    }
}

/// `fmi3LogMessageCallback`.
pub type fmi3LogMessageCallback =
    unsafe extern "C" fn(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String);
/// `fmi3IntermediateUpdateCallback` (settle passes none).
pub type fmi3IntermediateUpdateCallback = unsafe extern "C" fn(
    fmi3InstanceEnvironment,
    fmi3Float64,
    fmi3Boolean,
    fmi3Boolean,
    fmi3Boolean,
    fmi3Boolean,
    *mut fmi3Boolean,
    *mut fmi3Float64,
);

/// `fmi3InstantiateCoSimulationTYPE`.
pub type fmi3InstantiateCoSimulation = unsafe extern "C" fn(
    fmi3String,
    fmi3String,
    fmi3String,
    fmi3Boolean,
    fmi3Boolean,
    fmi3Boolean,
    fmi3Boolean,
    *const fmi3ValueReference,
    usize,
    fmi3InstanceEnvironment,
    Option<fmi3LogMessageCallback>,
    Option<fmi3IntermediateUpdateCallback>,
) -> fmi3Instance;
/// `fmi3FreeInstanceTYPE`.
pub type fmi3FreeInstance = unsafe extern "C" fn(fmi3Instance);
/// `fmi3EnterInitializationModeTYPE`.
pub type fmi3EnterInitializationMode = unsafe extern "C" fn(
    fmi3Instance,
    fmi3Boolean,
    fmi3Float64,
    fmi3Float64,
    fmi3Boolean,
    fmi3Float64,
) -> fmi3Status;
/// `fmi3ExitInitializationModeTYPE`, `fmi3TerminateTYPE`: a call on the
/// instance alone.
pub type fmi3InstanceCall = unsafe extern "C" fn(fmi3Instance) -> fmi3Status;
/// `fmi3Get<T>TYPE` for the numeric types and Boolean: instance, value
/// references and their count, the values and their count.
pub type fmi3Get<T> = unsafe extern "C" fn(
    fmi3Instance,
    *const fmi3ValueReference,
    usize,
    *mut T,
    usize,
) -> fmi3Status;
/// `fmi3Set<T>TYPE`, as [`fmi3Get`] with the values read.
pub type fmi3Set<T> = unsafe extern "C" fn(
    fmi3Instance,
    *const fmi3ValueReference,
    usize,
    *const T,
    usize,
) -> fmi3Status;
/// `fmi3DoStepTYPE`: instance, current communication point, step size,
/// noSetFMUStatePriorToCurrentPoint, then what the step says back:
/// eventHandlingNeeded, terminateSimulation, earlyReturn,
/// lastSuccessfulTime.
pub type fmi3DoStep = unsafe extern "C" fn(
    fmi3Instance,
    fmi3Float64,
    fmi3Float64,
    fmi3Boolean,
    *mut fmi3Boolean,
    *mut fmi3Boolean,
    *mut fmi3Boolean,
    *mut fmi3Float64,
) -> fmi3Status;
