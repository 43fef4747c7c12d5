//! An FMI 3.0 co-simulation FMU loaded natively: instantiated by
//! `fmi3InstantiateCoSimulation` (no event mode, no early return, no
//! intermediate updates), stepped by `fmi3DoStep`, its values got and set
//! by the typed functions of FMI 3.0, scalars and arrays alike.
//!
//! The same trust and status rules as the FMI 2.0 host ([`super`]): every
//! status is checked, anything worse than `fmi3Warning` fails the call
//! with the function's name, the time and what the FMU logged.

use std::ffi::CString;
use std::mem::ManuallyDrop;

use libloading::Library;
use settle_plant::fmi3::*;

use super::super::archive::Unpacked;
use super::super::description::VariableType;
use super::super::{Backend, FmuError, Setup, Start, Stepped, Termination, Value};
use super::{Checker, LogSink, keep_strings, release, symbol, text};

/// A numeric type of FMI 3.0 as the host holds it: got into a buffer of
/// its own and written out as f64.
trait Number: Copy + Default + Send + 'static {
    /// The value as the f64 a port holds (64-bit integers beyond 2⁵³
    /// rounded).
    fn to_f64(self) -> f64;
}

/// Implements [`Number`] for types that convert to f64 with `as`.
macro_rules! number_by_cast {
    ($($t:ty),*) => {$(
        impl Number for $t {
            #[allow(clippy::cast_precision_loss, clippy::cast_lossless)]
            fn to_f64(self) -> f64 {
                self as f64
            }
        }
    )*};
}
number_by_cast!(f32, i8, u8, i16, u16, i32, u32, i64, u64);

impl Number for bool {
    fn to_f64(self) -> f64 {
        f64::from(u8::from(self))
    }
}

/// One output group: its getter, value references and buffer.
trait Read: Send {
    /// Gets the group's values and writes them into `out` as f64, returning
    /// the getter's name and status.
    fn read(&mut self, instance: fmi3Instance, out: &mut [f64]) -> (&'static str, fmi3Status);
}

/// The Float64 group, got straight into the outputs.
struct Float64s {
    get: fmi3Get<f64>,
    vrs: Vec<fmi3ValueReference>,
}

impl Read for Float64s {
    fn read(&mut self, instance: fmi3Instance, out: &mut [f64]) -> (&'static str, fmi3Status) {
        ("fmi3GetFloat64", get(self.get, instance, &self.vrs, out))
    }
}

/// A group of another numeric type or Boolean, got into a buffer of that
/// type and copied out as f64.
struct Typed<T> {
    name: &'static str,
    get: fmi3Get<T>,
    vrs: Vec<fmi3ValueReference>,
    buffer: Vec<T>,
}

impl<T: Number> Read for Typed<T> {
    fn read(&mut self, instance: fmi3Instance, out: &mut [f64]) -> (&'static str, fmi3Status) {
        let status = get(self.get, instance, &self.vrs, &mut self.buffer);
        for (x, v) in out.iter_mut().zip(&self.buffer) {
            *x = v.to_f64();
        }
        (self.name, status)
    }
}

/// Calls the getter `get` of the variables `vrs` into `values`, which
/// holds as many values as they have.
fn get<T>(
    get: fmi3Get<T>,
    instance: fmi3Instance,
    vrs: &[fmi3ValueReference],
    values: &mut [T],
) -> fmi3Status {
    // SAFETY: both buffers live for the call and hold the counts passed.
    unsafe {
        get(
            instance,
            vrs.as_ptr(),
            vrs.len(),
            values.as_mut_ptr(),
            values.len(),
        )
    }
}

/// The getter of the group of `kind` and its name (Enumerations are got as
/// Int64, FMI 3.0 §2.4.7.5).
fn reader(
    library: &Library,
    kind: VariableType,
    vrs: Vec<u32>,
    values: usize,
) -> Result<Box<dyn Read>, String> {
    fn typed<T: Number>(
        library: &Library,
        name: &'static str,
        vrs: Vec<u32>,
        values: usize,
    ) -> Result<Box<dyn Read>, String> {
        Ok(Box::new(Typed::<T> {
            name,
            get: symbol(library, name)?,
            vrs,
            buffer: vec![T::default(); values],
        }))
    }
    use VariableType as T;
    match kind {
        T::Float64 => Ok(Box::new(Float64s {
            get: symbol(library, "fmi3GetFloat64")?,
            vrs,
        })),
        T::Float32 => typed::<f32>(library, "fmi3GetFloat32", vrs, values),
        T::Int8 => typed::<i8>(library, "fmi3GetInt8", vrs, values),
        T::UInt8 => typed::<u8>(library, "fmi3GetUInt8", vrs, values),
        T::Int16 => typed::<i16>(library, "fmi3GetInt16", vrs, values),
        T::UInt16 => typed::<u16>(library, "fmi3GetUInt16", vrs, values),
        T::Int32 => typed::<i32>(library, "fmi3GetInt32", vrs, values),
        T::UInt32 => typed::<u32>(library, "fmi3GetUInt32", vrs, values),
        T::Int64 | T::Enumeration => typed::<i64>(library, "fmi3GetInt64", vrs, values),
        T::UInt64 => typed::<u64>(library, "fmi3GetUInt64", vrs, values),
        T::Boolean => typed::<bool>(library, "fmi3GetBoolean", vrs, values),
        other => Err(format!("settle gets no {other} outputs of an FMI 3.0 FMU")),
    }
}

/// The functions every instance calls, copied out of the library.
#[derive(Clone, Copy)]
struct Api {
    free_instance: fmi3FreeInstance,
    enter_initialization_mode: fmi3EnterInitializationMode,
    exit_initialization_mode: fmi3InstanceCall,
    terminate: fmi3InstanceCall,
    do_step: fmi3DoStep,
    set_float64: fmi3Set<f64>,
    get_string: fmi3Get<fmi3String>,
}

impl Api {
    fn load(library: &Library) -> Result<Self, String> {
        Ok(Api {
            free_instance: symbol(library, "fmi3FreeInstance")?,
            enter_initialization_mode: symbol(library, "fmi3EnterInitializationMode")?,
            exit_initialization_mode: symbol(library, "fmi3ExitInitializationMode")?,
            terminate: symbol(library, "fmi3Terminate")?,
            do_step: symbol(library, "fmi3DoStep")?,
            set_float64: symbol(library, "fmi3SetFloat64")?,
            get_string: symbol(library, "fmi3GetString")?,
        })
    }
}

/// A running FMI 3.0 co-simulation instance loaded natively.
pub struct Native3 {
    api: Api,
    instance: fmi3Instance,
    inputs: Vec<fmi3ValueReference>,
    /// The output groups, in [`super::super::Outputs`]' order, and how
    /// many values each holds.
    readers: Vec<(Box<dyn Read>, usize)>,
    string_vrs: Vec<fmi3ValueReference>,
    string_pointers: Vec<fmi3String>,
    strings: Vec<String>,
    /// The statuses the calls returned (as in FMI 2.0: after `fmi3Error`
    /// only free, after `fmi3Fatal` nothing) and what the FMU logged.
    checker: Checker,
    // Dropped after the instance is freed (see `Drop`).
    library: ManuallyDrop<Library>,
    _unpacked: Unpacked,
}

// SAFETY: an FMI 3.0 instance may be called from any thread as long as
// calls are not concurrent; `Native3` is used through `&mut self` only.
unsafe impl Send for Native3 {}

impl Native3 {
    /// Loads, instantiates and initializes the unpacked FMI 3.0 FMU of
    /// `setup`, returning the instance and its outputs at the start time.
    ///
    /// # Errors
    ///
    /// When the binary cannot be loaded, lacks a function, or a call
    /// during instantiation and initialization fails.
    pub fn start(setup: &Setup, unpacked: Unpacked) -> Result<(Self, Vec<f64>), FmuError> {
        let load_error = |reason: String| FmuError::Load {
            file: setup.fmu.clone(),
            reason,
        };
        let binary = unpacked.binary(&setup.fmu)?;
        // SAFETY: loading runs the library's initializers: the FMU is
        // trusted to the extent of running in this process.
        let library = unsafe { Library::new(&binary) }
            .map_err(|e| load_error(format!("cannot load {}: {e}", binary.display())))?;
        let api = Api::load(&library).map_err(load_error)?;
        let instantiate: fmi3InstantiateCoSimulation =
            symbol(&library, "fmi3InstantiateCoSimulation").map_err(load_error)?;
        let readers = setup
            .outputs
            .numbers
            .iter()
            .map(|g| {
                reader(&library, g.kind, g.value_references.clone(), g.values)
                    .map(|r| (r, g.values))
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(load_error)?;
        let c_string =
            |s: &str| CString::new(s).map_err(|_| load_error(format!("{s:?} has a NUL")));
        let name = c_string(&setup.instance)?;
        let token = c_string(&unpacked.description.guid)?;
        let resources = c_string(&unpacked.resources_path().to_string_lossy())?;
        let checker = Checker::new(status_name);
        // SAFETY: the strings outlive the call; the log outlives the
        // instance (it is dropped after `Drop` frees the instance).
        let instance = unsafe {
            instantiate(
                name.as_ptr(),
                token.as_ptr(),
                resources.as_ptr(),
                false,
                false,
                false,
                false,
                std::ptr::null(),
                0,
                checker.sink(),
                Some(log_message),
                None,
            )
        };
        if instance.is_null() {
            return Err(FmuError::Call {
                file: setup.fmu.clone(),
                reason: format!(
                    "fmi3InstantiateCoSimulation returned NULL; the FMU logged: {}",
                    checker.log.drain()
                ),
            });
        }
        let mut native = Native3 {
            api,
            instance,
            inputs: setup.inputs.clone(),
            readers,
            string_vrs: setup.outputs.string.clone(),
            string_pointers: vec![std::ptr::null(); setup.outputs.string.len()],
            strings: vec![String::new(); setup.outputs.string.len()],
            checker,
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

    /// Initialization mode with the start values, and the first outputs.
    fn initialize(&mut self, setup: &Setup, outputs: &mut [f64]) -> Result<(), String> {
        let (api, c) = (self.api, self.instance);
        let t0 = setup.start_time_s;
        // SAFETY: `c` is a live instance of this library.
        self.check("fmi3EnterInitializationMode", t0, unsafe {
            (api.enter_initialization_mode)(c, false, 0.0, t0, false, 0.0)
        })?;
        for start in &setup.values {
            let (function, status) = self.set(start)?;
            self.check(function, t0, status)?;
        }
        self.check("fmi3ExitInitializationMode", t0, unsafe {
            (api.exit_initialization_mode)(c)
        })?;
        self.get_outputs(t0, outputs)
    }

    /// Sets one start value through the setter of its variable's type,
    /// returning the setter's name and status.
    fn set(&self, start: &Start) -> Result<(&'static str, fmi3Status), String> {
        fn one<T>(
            library: &Library,
            c: fmi3Instance,
            name: &'static str,
            vr: u32,
            value: T,
        ) -> Result<(&'static str, fmi3Status), String> {
            let set: fmi3Set<T> = symbol(library, name)?;
            // SAFETY: one value reference, one value, both live for the call.
            Ok((name, unsafe { set(c, &vr, 1, &value, 1) }))
        }
        let (l, c, vr) = (&*self.library, self.instance, start.value_reference);
        use VariableType as T;
        // The mapping checked each integer against its type's range.
        match (&start.value, start.kind) {
            (Value::Real(x), T::Float32) => one(l, c, "fmi3SetFloat32", vr, *x as f32),
            (Value::Real(x), _) => one(l, c, "fmi3SetFloat64", vr, *x),
            (Value::Boolean(b), _) => one(l, c, "fmi3SetBoolean", vr, *b),
            (Value::String(s), _) => {
                let s = CString::new(s.as_str()).map_err(|_| format!("{s:?} has a NUL"))?;
                one(l, c, "fmi3SetString", vr, s.as_ptr())
            }
            (Value::Integer(i), kind) => {
                let i = *i;
                match kind {
                    T::Int8 => one(l, c, "fmi3SetInt8", vr, int::<i8>(i, kind)?),
                    T::UInt8 => one(l, c, "fmi3SetUInt8", vr, int::<u8>(i, kind)?),
                    T::Int16 => one(l, c, "fmi3SetInt16", vr, int::<i16>(i, kind)?),
                    T::UInt16 => one(l, c, "fmi3SetUInt16", vr, int::<u16>(i, kind)?),
                    T::Int32 => one(l, c, "fmi3SetInt32", vr, int::<i32>(i, kind)?),
                    T::UInt32 => one(l, c, "fmi3SetUInt32", vr, int::<u32>(i, kind)?),
                    T::UInt64 => one(l, c, "fmi3SetUInt64", vr, int::<u64>(i, kind)?),
                    _ => one(l, c, "fmi3SetInt64", vr, i),
                }
            }
        }
    }

    /// The outputs at `t_s`, group by group, and the String outputs.
    fn get_outputs(&mut self, t_s: f64, outputs: &mut [f64]) -> Result<(), String> {
        let mut rest = outputs;
        for k in 0..self.readers.len() {
            let values = self.readers[k].1;
            let (out, after) = rest.split_at_mut(values);
            rest = after;
            let (function, status) = self.readers[k].0.read(self.instance, out);
            self.check(function, t_s, status)?;
        }
        self.get_strings(t_s)
    }

    /// The String outputs at `t_s` into `self.strings`, each copied only
    /// when it changed.
    fn get_strings(&mut self, t_s: f64) -> Result<(), String> {
        let vrs = &self.string_vrs;
        if vrs.is_empty() {
            return Ok(());
        }
        // SAFETY: the buffer has as many elements as (scalar) variables.
        let status = unsafe {
            (self.api.get_string)(
                self.instance,
                vrs.as_ptr(),
                vrs.len(),
                self.string_pointers.as_mut_ptr(),
                vrs.len(),
            )
        };
        self.check("fmi3GetString", t_s, status)?;
        keep_strings(
            "fmi3GetString",
            t_s,
            vrs,
            &self.string_pointers,
            &mut self.strings,
        )
    }

    /// Fails unless `status` is `fmi3OK` or `fmi3Warning`.
    fn check(&self, function: &str, t_s: f64, status: fmi3Status) -> Result<(), String> {
        self.checker.check(function, t_s, status)
    }
}

impl Backend for Native3 {
    fn step(
        &mut self,
        t_s: f64,
        h_s: f64,
        inputs: &[f64],
        outputs: &mut [f64],
    ) -> Result<Stepped, String> {
        let (api, c) = (self.api, self.instance);
        if !self.inputs.is_empty() {
            // SAFETY: `inputs` holds as many values as the input variables.
            let status = unsafe {
                (api.set_float64)(
                    c,
                    self.inputs.as_ptr(),
                    self.inputs.len(),
                    inputs.as_ptr(),
                    inputs.len(),
                )
            };
            self.check("fmi3SetFloat64", t_s, status)?;
        }
        let (mut event, mut terminate, mut early) = (false, false, false);
        let mut last_s = t_s + h_s;
        // SAFETY: the flags and the time are written through valid pointers.
        let status = unsafe {
            (api.do_step)(
                c,
                t_s,
                h_s,
                true,
                &raw mut event,
                &raw mut terminate,
                &raw mut early,
                &raw mut last_s,
            )
        };
        if terminate && (status == FMI3_OK || status == FMI3_WARNING || status == FMI3_DISCARD) {
            self.checker.note(status);
            self.get_outputs(last_s, outputs)?;
            return Ok(Stepped::Terminated {
                t_s: last_s,
                how: Termination::Asked,
            });
        }
        if status == FMI3_DISCARD {
            self.checker.note(FMI3_DISCARD);
            return Err(format!(
                "fmi3DoStep at t = {t_s} s returned fmi3Discard without terminateSimulation: \
                 the step was not taken, and settle does not retry it{}",
                self.checker.logged()
            ));
        }
        self.check("fmi3DoStep", t_s, status)?;
        if early {
            return Err(format!(
                "fmi3DoStep at t = {t_s} s returned early at t = {last_s} s, which settle \
                 did not allow (earlyReturnAllowed = false){}",
                self.checker.logged()
            ));
        }
        self.get_outputs(t_s + h_s, outputs)?;
        Ok(Stepped::Done)
    }

    fn strings(&self) -> &[String] {
        &self.strings
    }
}

impl Drop for Native3 {
    fn drop(&mut self) {
        let (api, c) = (self.api, self.instance);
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

/// `i` as an integer of type `T`, which the mapping checked it fits.
fn int<T: TryFrom<i64>>(i: i64, kind: VariableType) -> Result<T, String> {
    T::try_from(i).map_err(|_| format!("{i} is out of the range of a {kind}"))
}

/// Keeps a message the FMU logged.
unsafe extern "C" fn log_message(
    environment: fmi3InstanceEnvironment,
    status: fmi3Status,
    category: fmi3String,
    message: fmi3String,
) {
    if environment.is_null() {
        return;
    }
    // SAFETY: the environment is the instance's `LogSink`, alive while the
    // instance is; the strings are NUL-terminated or null.
    let (sink, category, message) = unsafe {
        (
            &*environment.cast::<LogSink>().cast_const(),
            text(category),
            text(message),
        )
    };
    sink.push(format!("[{}] {category}: {message}", status_name(status)));
}
