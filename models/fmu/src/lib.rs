//! # settle-fmu — settle's plants as FMI 2.0 and 3.0 co-simulation FMUs
//!
//! This crate is the binary inside every FMU that `scenario fmu export`
//! makes: the 34 `fmi2*` functions of FMI 2.0 co-simulation (all that
//! fmpy's `FMU2Slave` looks up) and, in [`fmi3`], every `fmi3*` function
//! of FMI 3.0, each translating C arguments to a call on an
//! [`instance::Instance`], which builds the plant named in the FMU's
//! `resources/plant.toml`; the model description says which standard an
//! FMU follows. What settle's plants cannot do — FMU state, directional
//! derivatives, input derivatives, asynchronous steps — is declared so in
//! the model description and returns `fmi2Error` (`fmi3Error`) here.
//!
//! No panic crosses the C boundary: every function catches it and returns
//! `fmi2Fatal`.
#![allow(clippy::missing_safety_doc)]

pub mod fmi3;
pub mod instance;

use std::ffi::{CStr, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

use instance::{Instance, Logger};
use settle_plant::fmi2::*;

/// `fmi2FMUstate`.
type Fmi2FmuState = *mut c_void;
/// `fmi2Byte`.
type Fmi2Byte = c_char;
/// `fmi2StatusKind`.
type Fmi2StatusKind = c_int;

/// Runs `f` on the instance behind `c`, reporting its error to the
/// environment's logger as `fmi2Error` and a panic as `fmi2Fatal`.
///
/// # Safety
///
/// `c` is null or a pointer that `fmi2Instantiate` returned and
/// `fmi2FreeInstance` has not freed.
pub(crate) unsafe fn with(
    c: fmi2Component,
    call: &str,
    f: impl FnOnce(&mut Instance) -> Result<(), String>,
) -> fmi2Status {
    if c.is_null() {
        return FMI2_ERROR;
    }
    // SAFETY: by the caller.
    let instance = unsafe { &mut *c.cast::<Instance>() };
    match catch_unwind(AssertUnwindSafe(|| f(instance))) {
        Ok(Ok(())) => FMI2_OK,
        Ok(Err(message)) => {
            instance
                .logger
                .log(FMI2_ERROR, &format!("{call}: {message}"));
            FMI2_ERROR
        }
        Err(_) => {
            instance
                .logger
                .log(FMI2_FATAL, &format!("{call}: settle panicked"));
            FMI2_FATAL
        }
    }
}

/// `n` elements at `p`, or none when `n` is 0 (then `p` may be null).
///
/// # Safety
///
/// When `n > 0`, `p` points to `n` valid elements.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> &'a [T] {
    if n == 0 {
        &[]
    } else {
        unsafe { std::slice::from_raw_parts(p, n) }
    }
}

/// `n` writable elements at `p`, or none when `n` is 0.
///
/// # Safety
///
/// When `n > 0`, `p` points to `n` writable elements.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> &'a mut [T] {
    if n == 0 {
        &mut []
    } else {
        unsafe { std::slice::from_raw_parts_mut(p, n) }
    }
}

/// A C string argument as text.
///
/// # Safety
///
/// `s` is null or NUL-terminated.
pub(crate) unsafe fn text(s: fmi2String) -> String {
    if s.is_null() {
        String::new()
    } else {
        unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned()
    }
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// Logging categories are not filtered: every message is reported.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    _logging_on: fmi2Boolean,
    _n_categories: usize,
    _categories: *const fmi2String,
) -> fmi2Status {
    unsafe { with(c, "fmi2SetDebugLogging", |_| Ok(())) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    _logging_on: fmi2Boolean,
) -> fmi2Component {
    // SAFETY: the arguments are as FMI 2.0 §2.1.5 defines them.
    let (name, guid, resources) =
        unsafe { (text(instance_name), text(guid), text(resource_location)) };
    let callbacks = unsafe { functions.as_ref() };
    let logger = || {
        Logger::fmi2(
            callbacks.and_then(|f| f.logger),
            callbacks.map_or(std::ptr::null_mut(), |f| f.component_environment),
            &name,
        )
    };
    let made = catch_unwind(AssertUnwindSafe(|| {
        if fmu_type != FMI2_CO_SIMULATION {
            return Err(
                "settle's FMUs are co-simulation FMUs only (fmuType = fmi2CoSimulation)".into(),
            );
        }
        Instance::new(&guid, &instance::resources_dir(&resources)?, logger())
    }));
    let failure = match made {
        Ok(Ok(instance)) => return Box::into_raw(Box::new(instance)).cast(),
        Ok(Err(message)) => message,
        Err(_) => "settle panicked".to_string(),
    };
    logger().log(FMI2_ERROR, &format!("fmi2Instantiate: {failure}"));
    std::ptr::null_mut()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if !c.is_null() {
        // SAFETY: `c` came from `Box::into_raw` in `fmi2Instantiate`.
        drop(unsafe { Box::from_raw(c.cast::<Instance>()) });
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _tolerance_defined: fmi2Boolean,
    _tolerance: fmi2Real,
    start_time: fmi2Real,
    _stop_time_defined: fmi2Boolean,
    _stop_time: fmi2Real,
) -> fmi2Status {
    unsafe { with(c, "fmi2SetupExperiment", |i| i.setup_experiment(start_time)) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    unsafe {
        with(
            c,
            "fmi2EnterInitializationMode",
            Instance::enter_initialization,
        )
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    unsafe {
        with(
            c,
            "fmi2ExitInitializationMode",
            Instance::exit_initialization,
        )
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    unsafe { with(c, "fmi2Terminate", Instance::terminate) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    unsafe { with(c, "fmi2Reset", Instance::reset) }
}

/// Reads `n` values of value references `vr` with `get` into `value`.
pub(crate) unsafe fn get_each<T>(
    c: fmi2Component,
    call: &str,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut T,
    get: fn(&Instance, u32) -> Result<T, String>,
) -> fmi2Status {
    unsafe {
        with(c, call, |i| {
            let (vr, value) = (slice(vr, n), slice_mut(value, n));
            for (r, v) in vr.iter().zip(value) {
                *v = get(i, *r)?;
            }
            Ok(())
        })
    }
}

/// Writes `n` values from `value` to value references `vr` with `set`.
pub(crate) unsafe fn set_each<T: Copy>(
    c: fmi2Component,
    call: &str,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const T,
    set: fn(&mut Instance, u32, T) -> Result<(), String>,
) -> fmi2Status {
    unsafe {
        with(c, call, |i| {
            for (r, v) in slice(vr, n).iter().zip(slice(value, n)) {
                set(i, *r, *v)?;
            }
            Ok(())
        })
    }
}

/// Fails for any value reference: settle's FMUs have no variables of the
/// type `call` reads or writes.
pub(crate) unsafe fn none_of_type(c: fmi2Component, call: &str, n: usize) -> fmi2Status {
    unsafe {
        with(c, call, |_| {
            if n == 0 {
                Ok(())
            } else {
                Err("this FMU has no variables of this type".into())
            }
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe { get_each(c, "fmi2GetReal", vr, n, value, Instance::real) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe { get_each(c, "fmi2GetInteger", vr, n, value, Instance::integer) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    n: usize,
    _value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe { none_of_type(c, "fmi2GetBoolean", n) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    n: usize,
    _value: *mut fmi2String,
) -> fmi2Status {
    unsafe { none_of_type(c, "fmi2GetString", n) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    unsafe { set_each(c, "fmi2SetReal", vr, n, value, Instance::set_real) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    unsafe { set_each(c, "fmi2SetInteger", vr, n, value, Instance::set_integer) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    n: usize,
    _value: *const fmi2Boolean,
) -> fmi2Status {
    unsafe { none_of_type(c, "fmi2SetBoolean", n) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    n: usize,
    _value: *const fmi2String,
) -> fmi2Status {
    unsafe { none_of_type(c, "fmi2SetString", n) }
}

/// Fails with `fmi2Error`: the model description declares `call`'s
/// capability absent.
pub(crate) unsafe fn unsupported(c: fmi2Component, call: &str) -> fmi2Status {
    unsafe { with(c, call, |_| Err("not supported by settle's FMUs".into())) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: fmi2Component,
    _state: *mut Fmi2FmuState,
) -> fmi2Status {
    unsafe { unsupported(c, "fmi2GetFMUstate") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, _state: Fmi2FmuState) -> fmi2Status {
    unsafe { unsupported(c, "fmi2SetFMUstate") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    _state: *mut Fmi2FmuState,
) -> fmi2Status {
    unsafe { unsupported(c, "fmi2FreeFMUstate") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    _state: Fmi2FmuState,
    _size: *mut usize,
) -> fmi2Status {
    unsafe { unsupported(c, "fmi2SerializedFMUstateSize") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    _state: Fmi2FmuState,
    _bytes: *mut Fmi2Byte,
    _size: usize,
) -> fmi2Status {
    unsafe { unsupported(c, "fmi2SerializeFMUstate") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    _bytes: *const Fmi2Byte,
    _size: usize,
    _state: *mut Fmi2FmuState,
) -> fmi2Status {
    unsafe { unsupported(c, "fmi2DeSerializeFMUstate") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _unknown: *const fmi2ValueReference,
    _n_unknown: usize,
    _known: *const fmi2ValueReference,
    _n_known: usize,
    _dv_known: *const fmi2Real,
    _dv_unknown: *mut fmi2Real,
) -> fmi2Status {
    unsafe { unsupported(c, "fmi2GetDirectionalDerivative") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _n: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    unsafe { unsupported(c, "fmi2SetRealInputDerivatives") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _n: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    unsafe { unsupported(c, "fmi2GetRealOutputDerivatives") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    current_communication_point: fmi2Real,
    communication_step_size: fmi2Real,
    _no_set_fmu_state_prior: fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with(c, "fmi2DoStep", |i| {
            i.do_step(current_communication_point, communication_step_size)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    unsafe { unsupported(c, "fmi2CancelStep (steps are synchronous)") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    _kind: Fmi2StatusKind,
    _value: *mut fmi2Status,
) -> fmi2Status {
    unsafe { unsupported(c, "fmi2GetStatus (steps are synchronous)") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    kind: Fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    /// `fmi2LastSuccessfulTime` (FMI 2.0 §4.2.3).
    const LAST_SUCCESSFUL_TIME: Fmi2StatusKind = 2;
    unsafe {
        with(c, "fmi2GetRealStatus", |i| {
            if kind != LAST_SUCCESSFUL_TIME || value.is_null() {
                return Err("only fmi2LastSuccessfulTime is reported".into());
            }
            *value = i.time_s();
            Ok(())
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    _kind: Fmi2StatusKind,
    _value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe { unsupported(c, "fmi2GetIntegerStatus (steps are synchronous)") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    _kind: Fmi2StatusKind,
    _value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe { unsupported(c, "fmi2GetBooleanStatus (steps are synchronous)") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    _kind: Fmi2StatusKind,
    _value: *mut fmi2String,
) -> fmi2Status {
    unsafe { unsupported(c, "fmi2GetStringStatus (steps are synchronous)") }
}
