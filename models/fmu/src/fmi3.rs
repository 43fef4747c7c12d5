//! The FMI 3.0 co-simulation functions of settle's FMUs: the same
//! [`Instance`] behind FMI 3.0's calls. Every variable is a scalar: the
//! inputs and outputs Float64, [`INTERNAL_STEPS`] a UInt32. What settle's
//! plants cannot do — event mode, early return, FMU state, derivatives,
//! clocks, model exchange and scheduled execution — is declared so in the
//! model description and returns `fmi3Error` here; every function of the
//! standard is defined, since hosts such as fmpy bind them all.
//!
//! FMI 3.0 numbers its statuses as FMI 2.0 does and an `fmi3Instance` is
//! the same pointer as an `fmi2Component`, so the translation helpers of
//! the crate root serve both.

use std::ffi::{c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use settle_plant::export::INTERNAL_STEPS;
use settle_plant::fmi3::*;

use crate::instance::{Instance, Logger};
use crate::{get_each, none_of_type, set_each, text, unsupported, with};

#[unsafe(no_mangle)]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

/// Logging categories are not filtered: every message is reported.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: fmi3Instance,
    _logging_on: fmi3Boolean,
    _n_categories: usize,
    _categories: *const fmi3String,
) -> fmi3Status {
    unsafe { with(instance, "fmi3SetDebugLogging", |_| Ok(())) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: fmi3String,
    instantiation_token: fmi3String,
    resource_path: fmi3String,
    _visible: fmi3Boolean,
    _logging_on: fmi3Boolean,
    event_mode_used: fmi3Boolean,
    _early_return_allowed: fmi3Boolean,
    _required_intermediate_variables: *const fmi3ValueReference,
    _n_required_intermediate_variables: usize,
    instance_environment: fmi3InstanceEnvironment,
    log_message: Option<fmi3LogMessageCallback>,
    _intermediate_update: Option<fmi3IntermediateUpdateCallback>,
) -> fmi3Instance {
    // SAFETY: the arguments are as FMI 3.0 §4.3.1 defines them.
    let (_name, token, resources) = unsafe {
        (
            text(instance_name),
            text(instantiation_token),
            text(resource_path),
        )
    };
    let logger = || Logger::Fmi3 {
        callback: log_message,
        environment: instance_environment,
    };
    let made = catch_unwind(AssertUnwindSafe(|| {
        if event_mode_used {
            return Err("settle's FMUs have no event mode (eventModeUsed must be false)".into());
        }
        Instance::new(&token, Path::new(&resources), logger())
    }));
    let failure = match made {
        Ok(Ok(instance)) => return Box::into_raw(Box::new(instance)).cast(),
        Ok(Err(message)) => message,
        Err(_) => "settle panicked".to_string(),
    };
    logger().log(
        FMI3_ERROR,
        &format!("fmi3InstantiateCoSimulation: {failure}"),
    );
    std::ptr::null_mut()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    if !instance.is_null() {
        // SAFETY: `instance` came from `Box::into_raw` when instantiated.
        drop(unsafe { Box::from_raw(instance.cast::<Instance>()) });
    }
}

/// FMI 3.0 has no setup experiment: the start time comes here.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: fmi3Instance,
    _tolerance_defined: fmi3Boolean,
    _tolerance: fmi3Float64,
    start_time: fmi3Float64,
    _stop_time_defined: fmi3Boolean,
    _stop_time: fmi3Float64,
) -> fmi3Status {
    unsafe {
        with(instance, "fmi3EnterInitializationMode", |i| {
            i.setup_experiment(start_time)?;
            i.enter_initialization()
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
    unsafe {
        with(
            instance,
            "fmi3ExitInitializationMode",
            Instance::exit_initialization,
        )
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
    unsafe { with(instance, "fmi3Terminate", Instance::terminate) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
    unsafe { with(instance, "fmi3Reset", Instance::reset) }
}

/// The failure of `call` when there are not as many values as (scalar)
/// variables, logged; `None` when there are.
unsafe fn miscounted(
    instance: fmi3Instance,
    call: &str,
    n_vr: usize,
    n_values: usize,
) -> Option<fmi3Status> {
    (n_vr != n_values).then(|| unsafe {
        with(instance, call, |_| {
            Err(format!(
                "{n_values} values for {n_vr} value references: settle's variables are scalars"
            ))
        })
    })
}

/// Reads the scalar variables `vr` with `get` into `values`: FMI 3.0's
/// getter over [`get_each`], the values counted as the variables.
unsafe fn get_scalars<T>(
    instance: fmi3Instance,
    call: &str,
    (vr, n_vr): (*const fmi3ValueReference, usize),
    (values, n_values): (*mut T, usize),
    get: fn(&Instance, u32) -> Result<T, String>,
) -> fmi3Status {
    unsafe {
        if let Some(failed) = miscounted(instance, call, n_vr, n_values) {
            return failed;
        }
        get_each(instance, call, vr, n_vr, values, get)
    }
}

/// Writes `values` to the scalar variables `vr` with `set`: FMI 3.0's
/// setter over [`set_each`].
unsafe fn set_scalars<T: Copy>(
    instance: fmi3Instance,
    call: &str,
    (vr, n_vr): (*const fmi3ValueReference, usize),
    (values, n_values): (*const T, usize),
    set: fn(&mut Instance, u32, T) -> Result<(), String>,
) -> fmi3Status {
    unsafe {
        if let Some(failed) = miscounted(instance, call, n_vr, n_values) {
            return failed;
        }
        set_each(instance, call, vr, n_vr, values, set)
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    values: *mut fmi3Float64,
    n_values: usize,
) -> fmi3Status {
    unsafe {
        get_scalars(
            instance,
            "fmi3GetFloat64",
            (vr, n_vr),
            (values, n_values),
            Instance::real,
        )
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    values: *const fmi3Float64,
    n_values: usize,
) -> fmi3Status {
    unsafe {
        set_scalars(
            instance,
            "fmi3SetFloat64",
            (vr, n_vr),
            (values, n_values),
            Instance::set_real,
        )
    }
}

/// [`INTERNAL_STEPS`], a UInt32 in FMI 3.0.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetUInt32(
    instance: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    values: *mut u32,
    n_values: usize,
) -> fmi3Status {
    unsafe {
        get_scalars(
            instance,
            "fmi3GetUInt32",
            (vr, n_vr),
            (values, n_values),
            |i, vr| i.integer(vr).map(|n| n.unsigned_abs()),
        )
    }
}

/// [`INTERNAL_STEPS`], a UInt32 in FMI 3.0: at least 1.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetUInt32(
    instance: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    values: *const u32,
    n_values: usize,
) -> fmi3Status {
    unsafe {
        set_scalars(
            instance,
            "fmi3SetUInt32",
            (vr, n_vr),
            (values, n_values),
            |i, vr, n| {
                let n =
                    i32::try_from(n).map_err(|_| format!("{INTERNAL_STEPS} = {n}: too large"))?;
                i.set_integer(vr, n)
            },
        )
    }
}

/// A step with the inputs held; it never ends the simulation, returns
/// early or needs an event.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3DoStep(
    instance: fmi3Instance,
    current_communication_point: fmi3Float64,
    communication_step_size: fmi3Float64,
    _no_set_fmu_state_prior_to_current_point: fmi3Boolean,
    event_handling_needed: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
    early_return: *mut fmi3Boolean,
    last_successful_time: *mut fmi3Float64,
) -> fmi3Status {
    unsafe {
        with(instance, "fmi3DoStep", |i| {
            let stepped = i.do_step(current_communication_point, communication_step_size);
            for flag in [event_handling_needed, terminate_simulation, early_return] {
                if let Some(flag) = flag.as_mut() {
                    *flag = false;
                }
            }
            if let Some(time) = last_successful_time.as_mut() {
                *time = i.time_s();
            }
            stepped
        })
    }
}

/// Defines FMI 3.0 functions that get or set values of a type settle's
/// FMUs have no variables of: an error for any value reference.
macro_rules! no_variables_of_type {
    ($($name:ident($values:ty);)*) => {$(
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(
            instance: fmi3Instance,
            _vr: *const fmi3ValueReference,
            n_vr: usize,
            _values: $values,
            _n_values: usize,
        ) -> fmi3Status {
            unsafe { none_of_type(instance, stringify!($name), n_vr) }
        }
    )*};
}

no_variables_of_type! {
    fmi3GetFloat32(*mut f32);
    fmi3GetInt8(*mut i8);
    fmi3GetUInt8(*mut u8);
    fmi3GetInt16(*mut i16);
    fmi3GetUInt16(*mut u16);
    fmi3GetInt32(*mut i32);
    fmi3GetInt64(*mut i64);
    fmi3GetUInt64(*mut u64);
    fmi3GetBoolean(*mut bool);
    fmi3GetString(*mut fmi3String);
    fmi3SetFloat32(*const f32);
    fmi3SetInt8(*const i8);
    fmi3SetUInt8(*const u8);
    fmi3SetInt16(*const i16);
    fmi3SetUInt16(*const u16);
    fmi3SetInt32(*const i32);
    fmi3SetInt64(*const i64);
    fmi3SetUInt64(*const u64);
    fmi3SetBoolean(*const bool);
    fmi3SetString(*const fmi3String);
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: fmi3Instance,
    _vr: *const fmi3ValueReference,
    n_vr: usize,
    _sizes: *mut usize,
    _values: *mut *const u8,
    _n_values: usize,
) -> fmi3Status {
    unsafe { none_of_type(instance, "fmi3GetBinary", n_vr) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: fmi3Instance,
    _vr: *const fmi3ValueReference,
    n_vr: usize,
    _sizes: *const usize,
    _values: *const *const u8,
    _n_values: usize,
) -> fmi3Status {
    unsafe { none_of_type(instance, "fmi3SetBinary", n_vr) }
}

/// Defines FMI 3.0 functions of capabilities settle's FMUs declare
/// absent: each fails with `fmi3Error`, saying so.
macro_rules! absent {
    ($($name:ident($($arg:ident: $ty:ty),*);)*) => {$(
        #[unsafe(no_mangle)]
        #[allow(unused_variables)]
        pub unsafe extern "C" fn $name(instance: fmi3Instance, $($arg: $ty),*) -> fmi3Status {
            unsafe { unsupported(instance, stringify!($name)) }
        }
    )*};
}

absent! {
    fmi3EnterEventMode();
    fmi3EnterStepMode();
    fmi3EnterConfigurationMode();
    fmi3ExitConfigurationMode();
    fmi3EnterContinuousTimeMode();
    fmi3EvaluateDiscreteStates();
    fmi3GetClock(vr: *const fmi3ValueReference, n_vr: usize, values: *mut bool);
    fmi3SetClock(vr: *const fmi3ValueReference, n_vr: usize, values: *const bool);
    fmi3GetNumberOfVariableDependencies(vr: fmi3ValueReference, n: *mut usize);
    fmi3GetVariableDependencies(
        dependent: fmi3ValueReference,
        element_indices_of_dependent: *mut usize,
        independents: *mut fmi3ValueReference,
        element_indices_of_independents: *mut usize,
        dependency_kinds: *mut c_int,
        n_dependencies: usize
    );
    fmi3GetFMUState(state: *mut *mut c_void);
    fmi3SetFMUState(state: *mut c_void);
    fmi3FreeFMUState(state: *mut *mut c_void);
    fmi3SerializedFMUStateSize(state: *mut c_void, size: *mut usize);
    fmi3SerializeFMUState(state: *mut c_void, bytes: *mut u8, size: usize);
    fmi3DeserializeFMUState(bytes: *const u8, size: usize, state: *mut *mut c_void);
    fmi3GetDirectionalDerivative(
        unknowns: *const fmi3ValueReference,
        n_unknowns: usize,
        knowns: *const fmi3ValueReference,
        n_knowns: usize,
        seed: *const f64,
        n_seed: usize,
        sensitivity: *mut f64,
        n_sensitivity: usize
    );
    fmi3GetAdjointDerivative(
        unknowns: *const fmi3ValueReference,
        n_unknowns: usize,
        knowns: *const fmi3ValueReference,
        n_knowns: usize,
        seed: *const f64,
        n_seed: usize,
        sensitivity: *mut f64,
        n_sensitivity: usize
    );
    fmi3GetIntervalDecimal(
        vr: *const fmi3ValueReference,
        n_vr: usize,
        intervals: *mut f64,
        qualifiers: *mut c_int
    );
    fmi3GetIntervalFraction(
        vr: *const fmi3ValueReference,
        n_vr: usize,
        counters: *mut u64,
        resolutions: *mut u64,
        qualifiers: *mut c_int
    );
    fmi3GetShiftDecimal(vr: *const fmi3ValueReference, n_vr: usize, shifts: *mut f64);
    fmi3GetShiftFraction(
        vr: *const fmi3ValueReference,
        n_vr: usize,
        counters: *mut u64,
        resolutions: *mut u64
    );
    fmi3SetIntervalDecimal(vr: *const fmi3ValueReference, n_vr: usize, intervals: *const f64);
    fmi3SetIntervalFraction(
        vr: *const fmi3ValueReference,
        n_vr: usize,
        counters: *const u64,
        resolutions: *const u64
    );
    fmi3SetShiftDecimal(vr: *const fmi3ValueReference, n_vr: usize, shifts: *const f64);
    fmi3SetShiftFraction(
        vr: *const fmi3ValueReference,
        n_vr: usize,
        counters: *const u64,
        resolutions: *const u64
    );
    fmi3UpdateDiscreteStates(
        discrete_states_need_update: *mut bool,
        terminate_simulation: *mut bool,
        nominals_changed: *mut bool,
        values_changed: *mut bool,
        next_event_time_defined: *mut bool,
        next_event_time: *mut f64
    );
    fmi3CompletedIntegratorStep(
        no_set_fmu_state_prior: bool,
        enter_event_mode: *mut bool,
        terminate_simulation: *mut bool
    );
    fmi3SetTime(time: f64);
    fmi3SetContinuousStates(states: *const f64, n: usize);
    fmi3GetContinuousStateDerivatives(derivatives: *mut f64, n: usize);
    fmi3GetEventIndicators(indicators: *mut f64, n: usize);
    fmi3GetContinuousStates(states: *mut f64, n: usize);
    fmi3GetNominalsOfContinuousStates(nominals: *mut f64, n: usize);
    fmi3GetNumberOfEventIndicators(n: *mut usize);
    fmi3GetNumberOfContinuousStates(n: *mut usize);
    fmi3GetOutputDerivatives(
        vr: *const fmi3ValueReference,
        n_vr: usize,
        orders: *const i32,
        values: *mut f64,
        n_values: usize
    );
    fmi3ActivateModelPartition(clock: fmi3ValueReference, activation_time: f64);
}

/// settle's FMUs are co-simulation FMUs only: no model-exchange instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    _instance_name: fmi3String,
    _instantiation_token: fmi3String,
    _resource_path: fmi3String,
    _visible: fmi3Boolean,
    _logging_on: fmi3Boolean,
    instance_environment: fmi3InstanceEnvironment,
    log_message: Option<fmi3LogMessageCallback>,
) -> fmi3Instance {
    refuse(
        "fmi3InstantiateModelExchange",
        instance_environment,
        log_message,
    )
}

/// settle's FMUs are co-simulation FMUs only: no scheduled execution.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instance_name: fmi3String,
    _instantiation_token: fmi3String,
    _resource_path: fmi3String,
    _visible: fmi3Boolean,
    _logging_on: fmi3Boolean,
    instance_environment: fmi3InstanceEnvironment,
    log_message: Option<fmi3LogMessageCallback>,
    _clock_update: *mut c_void,
    _lock_preemption: *mut c_void,
    _unlock_preemption: *mut c_void,
) -> fmi3Instance {
    refuse(
        "fmi3InstantiateScheduledExecution",
        instance_environment,
        log_message,
    )
}

/// Logs that `call` makes no instance, and returns none.
fn refuse(
    call: &str,
    environment: fmi3InstanceEnvironment,
    callback: Option<fmi3LogMessageCallback>,
) -> fmi3Instance {
    let logger = Logger::Fmi3 {
        callback,
        environment,
    };
    logger.log(
        FMI3_ERROR,
        &format!("{call}: settle's FMUs are co-simulation FMUs only"),
    );
    std::ptr::null_mut()
}
