//! The 34 FMI 2.0 Co-Simulation functions: a thin `unsafe` layer that checks pointers, catches panics and
//! hands every call to the safe [`Instance`]. Each is generic over the [`Model`]; [`crate::export_fmi2!`]
//! instantiates them for one model as the `extern "C"` symbols of its shared library.

#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]
// Each function is the one of the same name in the FMI 2.0 standard (fmi2Functions.h); see it for the contract.
#![allow(missing_docs)]

use crate::instance::{Instance, Logger, Status, allowed};
use crate::model::Model;
pub use fmi_sys::fmi2::*;
use std::ffi::{CStr, CString, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::ptr;

/// The instance behind an `fmi2Component`.
pub type Inst<M> = Instance<M, HostLogger>;

/// The host's logger callback, copied at instantiation.
pub struct HostLogger {
    logger: fmi2CallbackLogger,
    environment: fmi2ComponentEnvironment,
}

// SAFETY: FMI 2.0 lets the master call an instance from any thread (one at a time); the callback and its
// environment are the master's and are called only from within calls the master makes.
unsafe impl Send for HostLogger {}

fn cstring(s: &str) -> CString {
    CString::new(s.replace('\0', " ")).unwrap_or_default()
}

impl Logger for HostLogger {
    fn log(&self, instance: &str, status: Status, category: &str, message: &str) {
        if let Some(f) = self.logger {
            // The message is a printf format for the host: escape '%' and pass no arguments, so hosts that
            // print it as-is (Python's ctypes loggers, for one) show the text too.
            let (name, cat) = (cstring(instance), cstring(category));
            let msg = cstring(&message.replace('%', "%%"));
            unsafe {
                f(
                    self.environment,
                    name.as_ptr(),
                    to_c(status),
                    cat.as_ptr(),
                    msg.as_ptr(),
                )
            };
        }
    }
}

fn to_c(s: Status) -> fmi2Status {
    match s {
        Status::Ok => fmi2Status_fmi2OK,
        Status::Warning => fmi2Status_fmi2Warning,
        Status::Discard => fmi2Status_fmi2Discard,
        Status::Error => fmi2Status_fmi2Error,
        Status::Fatal => fmi2Status_fmi2Fatal,
    }
}

unsafe fn str_arg<'a>(p: fmi2String) -> Option<&'a str> {
    if p.is_null() {
        None
    } else {
        unsafe { CStr::from_ptr(p) }.to_str().ok()
    }
}

/// Runs `f` on the instance behind `c`, catching panics (which would abort the host).
unsafe fn with<M: Model, F>(c: fmi2Component, f: F) -> fmi2Status
where
    F: FnOnce(&mut Inst<M>) -> Status,
{
    if c.is_null() {
        return fmi2Status_fmi2Error;
    }
    let inst = unsafe { &mut *(c as *mut Inst<M>) };
    match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(s) => to_c(s),
        Err(_) => {
            let _ = catch_unwind(AssertUnwindSafe(|| {
                inst.fail("internal error (panic) in the FMU: please report this as a bug")
            }));
            fmi2Status_fmi2Fatal
        }
    }
}

/// Checks an array argument: `n` elements at `p` (NULL is fine when `n == 0`).
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        Some(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

fn null_argument<M: Model>(inst: &Inst<M>, function: &str) -> Status {
    inst.error(&format!("{function}: a required pointer argument is NULL"))
}

// ---------------------------------------------------------------------------------------------------------
// Inquire platform and version

pub fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

pub fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

pub unsafe fn fmi2SetDebugLogging<M: Model>(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            let Some(cats) = slice(categories, nCategories) else {
                return null_argument(inst, "fmi2SetDebugLogging");
            };
            let mut names = Vec::with_capacity(cats.len());
            for p in cats {
                match str_arg(*p) {
                    Some(s) => names.push(s),
                    None => {
                        return inst.error("fmi2SetDebugLogging: a category is NULL or not UTF-8");
                    }
                }
            }
            inst.set_debug_logging(loggingOn != 0, &names)
        })
    }
}

// ---------------------------------------------------------------------------------------------------------
// Creation and destruction

pub unsafe fn fmi2Instantiate<M: Model>(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    let result = catch_unwind(|| {
        let logger = if functions.is_null() {
            HostLogger {
                logger: None,
                environment: ptr::null_mut(),
            }
        } else {
            let f = unsafe { &*functions };
            HostLogger {
                logger: f.logger,
                environment: f.componentEnvironment,
            }
        };
        let name = match unsafe { str_arg(instanceName) } {
            Some(n) if !n.is_empty() => n.to_string(),
            _ => {
                logger.log(
                    "?",
                    Status::Error,
                    "logStatusError",
                    "fmi2Instantiate: instanceName is NULL, empty or not UTF-8",
                );
                return ptr::null_mut();
            }
        };
        if fmuType != fmi2Type_fmi2CoSimulation {
            logger.log(
                &name,
                Status::Error,
                "logStatusError",
                "fmi2Instantiate: this FMU supports Co-Simulation only, not Model Exchange",
            );
            return ptr::null_mut();
        }
        let Some(guid) = (unsafe { str_arg(fmuGUID) }) else {
            logger.log(
                &name,
                Status::Error,
                "logStatusError",
                "fmi2Instantiate: fmuGUID is NULL",
            );
            return ptr::null_mut();
        };
        let resources = unsafe { str_arg(fmuResourceLocation) };
        match Inst::<M>::new(&name, guid, logger, loggingOn != 0, resources) {
            Some(inst) => Box::into_raw(Box::new(inst)) as fmi2Component,
            None => ptr::null_mut(),
        }
    });
    result.unwrap_or(ptr::null_mut())
}

pub unsafe fn fmi2FreeInstance<M: Model>(c: fmi2Component) {
    if !c.is_null() {
        let _ = catch_unwind(|| drop(unsafe { Box::from_raw(c as *mut Inst<M>) }));
    }
}

// ---------------------------------------------------------------------------------------------------------
// Initialization, termination, reset

pub unsafe fn fmi2SetupExperiment<M: Model>(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            inst.setup_experiment(startTime, (stopTimeDefined != 0).then_some(stopTime))
        })
    }
}

pub unsafe fn fmi2EnterInitializationMode<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe { with::<M, _>(c, |inst| inst.enter_initialization_mode()) }
}

pub unsafe fn fmi2ExitInitializationMode<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe { with::<M, _>(c, |inst| inst.exit_initialization_mode()) }
}

pub unsafe fn fmi2Terminate<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe { with::<M, _>(c, |inst| inst.terminate()) }
}

pub unsafe fn fmi2Reset<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe { with::<M, _>(c, |inst| inst.reset()) }
}

// ---------------------------------------------------------------------------------------------------------
// Getting and setting variable values

pub unsafe fn fmi2GetReal<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| match (slice(vr, nvr), slice_mut(value, nvr)) {
            (Some(vr), Some(value)) => inst.get_real(vr, value),
            _ => null_argument(inst, "fmi2GetReal"),
        })
    }
}

pub unsafe fn fmi2GetInteger<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| match (slice(vr, nvr), slice_mut(value, nvr)) {
            (Some(vr), Some(value)) => inst.get_integer(vr, value),
            _ => null_argument(inst, "fmi2GetInteger"),
        })
    }
}

pub unsafe fn fmi2GetBoolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| match (slice(vr, nvr), slice_mut(value, nvr)) {
            (Some(vr), Some(value)) => inst.get_boolean(vr, value),
            _ => null_argument(inst, "fmi2GetBoolean"),
        })
    }
}

pub unsafe fn fmi2GetString<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *mut fmi2String,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| match slice(vr, nvr) {
            Some(vr) => inst.no_variables_of_type("fmi2GetString", allowed::GET, vr),
            None => null_argument(inst, "fmi2GetString"),
        })
    }
}

pub unsafe fn fmi2SetReal<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| match (slice(vr, nvr), slice(value, nvr)) {
            (Some(vr), Some(value)) => inst.set_real(vr, value),
            _ => null_argument(inst, "fmi2SetReal"),
        })
    }
}

pub unsafe fn fmi2SetInteger<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| match (slice(vr, nvr), slice(value, nvr)) {
            (Some(vr), Some(value)) => inst.set_integer(vr, value),
            _ => null_argument(inst, "fmi2SetInteger"),
        })
    }
}

pub unsafe fn fmi2SetBoolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| match (slice(vr, nvr), slice(value, nvr)) {
            (Some(vr), Some(value)) => inst.set_boolean(vr, value),
            _ => null_argument(inst, "fmi2SetBoolean"),
        })
    }
}

pub unsafe fn fmi2SetString<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *const fmi2String,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| match slice(vr, nvr) {
            Some(vr) => inst.no_variables_of_type("fmi2SetString", allowed::SET, vr),
            None => null_argument(inst, "fmi2SetString"),
        })
    }
}

// ---------------------------------------------------------------------------------------------------------
// FMU state

pub unsafe fn fmi2GetFMUstate<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            if state.is_null() {
                return null_argument(inst, "fmi2GetFMUstate");
            }
            // A non-NULL *state is a state the master got before: it is updated in place (if it is ours).
            match inst.get_fmu_state(*state) {
                Ok(h) => {
                    *state = h;
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

pub unsafe fn fmi2SetFMUstate<M: Model>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            if state.is_null() {
                return null_argument(inst, "fmi2SetFMUstate");
            }
            inst.set_fmu_state(state)
        })
    }
}

pub unsafe fn fmi2FreeFMUstate<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            if state.is_null() {
                return Status::Ok;
            }
            let s = inst.free_fmu_state(*state);
            if s == Status::Ok {
                *state = ptr::null_mut();
            }
            s
        })
    }
}

pub unsafe fn fmi2SerializedFMUstateSize<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            if state.is_null() || size.is_null() {
                return null_argument(inst, "fmi2SerializedFMUstateSize");
            }
            match inst.serialize_fmu_state(state) {
                Ok(bytes) => {
                    *size = bytes.len();
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

pub unsafe fn fmi2SerializeFMUstate<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            if state.is_null() {
                return null_argument(inst, "fmi2SerializeFMUstate");
            }
            let bytes = match inst.serialize_fmu_state(state) {
                Ok(b) => b,
                Err(s) => return s,
            };
            if size < bytes.len() || serializedState.is_null() {
                return inst.error(&format!(
                    "fmi2SerializeFMUstate: the buffer holds {size} bytes, the state needs {} \
                     (ask fmi2SerializedFMUstateSize first)",
                    bytes.len()
                ));
            }
            ptr::copy_nonoverlapping(bytes.as_ptr(), serializedState as *mut u8, bytes.len());
            Status::Ok
        })
    }
}

pub unsafe fn fmi2DeSerializeFMUstate<M: Model>(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            let Some(bytes) = slice(serializedState as *const u8, size) else {
                return null_argument(inst, "fmi2DeSerializeFMUstate");
            };
            if state.is_null() {
                return null_argument(inst, "fmi2DeSerializeFMUstate");
            }
            match inst.deserialize_fmu_state(bytes) {
                Ok(h) => {
                    // A state the master passes in to be overwritten is freed first (if it is ours).
                    if !(*state).is_null() {
                        let _ = inst.free_fmu_state(*state);
                    }
                    *state = h;
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

pub unsafe fn fmi2GetDirectionalDerivative<M: Model>(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            inst.error(
                "fmi2GetDirectionalDerivative: not provided by this FMU \
                 (providesDirectionalDerivative=\"false\")",
            )
        })
    }
}

// ---------------------------------------------------------------------------------------------------------
// Co-Simulation

pub unsafe fn fmi2SetRealInputDerivatives<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| match slice(vr, nvr) {
            Some(vr) => inst.no_variables_of_type(
                "fmi2SetRealInputDerivatives (canInterpolateInputs=\"false\")",
                allowed::SET_INPUT_DERIVATIVES,
                vr,
            ),
            None => null_argument(inst, "fmi2SetRealInputDerivatives"),
        })
    }
}

pub unsafe fn fmi2GetRealOutputDerivatives<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| match slice(vr, nvr) {
            Some(vr) => inst.no_variables_of_type(
                "fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder=\"0\")",
                allowed::GET_OUTPUT_DERIVATIVES,
                vr,
            ),
            None => null_argument(inst, "fmi2GetRealOutputDerivatives"),
        })
    }
}

pub unsafe fn fmi2DoStep<M: Model>(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            inst.do_step(currentCommunicationPoint, communicationStepSize)
        })
    }
}

pub unsafe fn fmi2CancelStep<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            inst.error(
                "fmi2CancelStep: this FMU never returns fmi2Pending, so there is no step to cancel",
            )
        })
    }
}

pub unsafe fn fmi2GetStatus<M: Model>(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            if let Err(st) = inst.allow("fmi2GetStatus", allowed::GET_STATUS) {
                return st;
            }
            if value.is_null() {
                return null_argument(inst, "fmi2GetStatus");
            }
            if s == fmi2StatusKind_fmi2DoStepStatus {
                *value = fmi2Status_fmi2OK;
                Status::Ok
            } else {
                Status::Discard
            }
        })
    }
}

pub unsafe fn fmi2GetRealStatus<M: Model>(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            if value.is_null() {
                return null_argument(inst, "fmi2GetRealStatus");
            }
            match inst.last_successful_time() {
                Ok(t) if s == fmi2StatusKind_fmi2LastSuccessfulTime => {
                    *value = t;
                    Status::Ok
                }
                Ok(_) => Status::Discard,
                Err(st) => st,
            }
        })
    }
}

pub unsafe fn fmi2GetIntegerStatus<M: Model>(
    c: fmi2Component,
    _s: fmi2StatusKind,
    _value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            match inst.allow("fmi2GetIntegerStatus", allowed::GET_STATUS) {
                Ok(()) => Status::Discard,
                Err(st) => st,
            }
        })
    }
}

pub unsafe fn fmi2GetBooleanStatus<M: Model>(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            if let Err(st) = inst.allow("fmi2GetBooleanStatus", allowed::GET_STATUS) {
                return st;
            }
            if s == fmi2StatusKind_fmi2Terminated && !value.is_null() {
                // No FMU of this layer asks the master to stop.
                *value = fmi2False as fmi2Boolean;
                Status::Ok
            } else {
                Status::Discard
            }
        })
    }
}

pub unsafe fn fmi2GetStringStatus<M: Model>(
    c: fmi2Component,
    _s: fmi2StatusKind,
    _value: *mut fmi2String,
) -> fmi2Status {
    unsafe {
        with::<M, _>(c, |inst| {
            match inst.allow("fmi2GetStringStatus", allowed::GET_STATUS) {
                Ok(()) => Status::Discard,
                Err(st) => st,
            }
        })
    }
}

/// Exports a [`Model`] as the 34 FMI 2.0 Co-Simulation functions of the shared library (`extern "C"`,
/// unmangled). Use it once, at the root of an FMU crate built as a `cdylib`:
///
/// ```ignore
/// fmi_export::export_fmi2!(crate::model::CpgModel);
/// ```
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty) => {
        /// The FMI 2.0 functions of this FMU (each the one of the same name in `fmi2Functions.h`).
        #[allow(non_snake_case, clippy::missing_safety_doc, missing_docs)]
        pub mod fmi2_exports {
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const ::std::ffi::c_char {
                $crate::fmi2::fmi2GetTypesPlatform()
            }

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetVersion() -> *const ::std::ffi::c_char {
                $crate::fmi2::fmi2GetVersion()
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: $crate::fmi2::fmi2Component,
                loggingOn: $crate::fmi2::fmi2Boolean,
                nCategories: usize,
                categories: *const $crate::fmi2::fmi2String,
            ) -> $crate::fmi2::fmi2Status {
                unsafe {
                    $crate::fmi2::fmi2SetDebugLogging::<$model>(
                        c,
                        loggingOn,
                        nCategories,
                        categories,
                    )
                }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Instantiate(
                instanceName: $crate::fmi2::fmi2String,
                fmuType: $crate::fmi2::fmi2Type,
                fmuGUID: $crate::fmi2::fmi2String,
                fmuResourceLocation: $crate::fmi2::fmi2String,
                functions: *const $crate::fmi2::fmi2CallbackFunctions,
                _visible: $crate::fmi2::fmi2Boolean,
                loggingOn: $crate::fmi2::fmi2Boolean,
            ) -> $crate::fmi2::fmi2Component {
                unsafe {
                    $crate::fmi2::fmi2Instantiate::<$model>(
                        instanceName,
                        fmuType,
                        fmuGUID,
                        fmuResourceLocation,
                        functions,
                        _visible,
                        loggingOn,
                    )
                }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeInstance(c: $crate::fmi2::fmi2Component) {
                unsafe { $crate::fmi2::fmi2FreeInstance::<$model>(c) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: $crate::fmi2::fmi2Component,
                _toleranceDefined: $crate::fmi2::fmi2Boolean,
                _tolerance: $crate::fmi2::fmi2Real,
                startTime: $crate::fmi2::fmi2Real,
                stopTimeDefined: $crate::fmi2::fmi2Boolean,
                stopTime: $crate::fmi2::fmi2Real,
            ) -> $crate::fmi2::fmi2Status {
                unsafe {
                    $crate::fmi2::fmi2SetupExperiment::<$model>(
                        c,
                        _toleranceDefined,
                        _tolerance,
                        startTime,
                        stopTimeDefined,
                        stopTime,
                    )
                }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(
                c: $crate::fmi2::fmi2Component,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2EnterInitializationMode::<$model>(c) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(
                c: $crate::fmi2::fmi2Component,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2ExitInitializationMode::<$model>(c) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Terminate(
                c: $crate::fmi2::fmi2Component,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2Terminate::<$model>(c) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Reset(
                c: $crate::fmi2::fmi2Component,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2Reset::<$model>(c) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetReal(
                c: $crate::fmi2::fmi2Component,
                vr: *const $crate::fmi2::fmi2ValueReference,
                nvr: usize,
                value: *mut $crate::fmi2::fmi2Real,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2GetReal::<$model>(c, vr, nvr, value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: $crate::fmi2::fmi2Component,
                vr: *const $crate::fmi2::fmi2ValueReference,
                nvr: usize,
                value: *mut $crate::fmi2::fmi2Integer,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2GetInteger::<$model>(c, vr, nvr, value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: $crate::fmi2::fmi2Component,
                vr: *const $crate::fmi2::fmi2ValueReference,
                nvr: usize,
                value: *mut $crate::fmi2::fmi2Boolean,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2GetBoolean::<$model>(c, vr, nvr, value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetString(
                c: $crate::fmi2::fmi2Component,
                vr: *const $crate::fmi2::fmi2ValueReference,
                nvr: usize,
                _value: *mut $crate::fmi2::fmi2String,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2GetString::<$model>(c, vr, nvr, _value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetReal(
                c: $crate::fmi2::fmi2Component,
                vr: *const $crate::fmi2::fmi2ValueReference,
                nvr: usize,
                value: *const $crate::fmi2::fmi2Real,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2SetReal::<$model>(c, vr, nvr, value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: $crate::fmi2::fmi2Component,
                vr: *const $crate::fmi2::fmi2ValueReference,
                nvr: usize,
                value: *const $crate::fmi2::fmi2Integer,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2SetInteger::<$model>(c, vr, nvr, value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: $crate::fmi2::fmi2Component,
                vr: *const $crate::fmi2::fmi2ValueReference,
                nvr: usize,
                value: *const $crate::fmi2::fmi2Boolean,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2SetBoolean::<$model>(c, vr, nvr, value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetString(
                c: $crate::fmi2::fmi2Component,
                vr: *const $crate::fmi2::fmi2ValueReference,
                nvr: usize,
                _value: *const $crate::fmi2::fmi2String,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2SetString::<$model>(c, vr, nvr, _value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetFMUstate(
                c: $crate::fmi2::fmi2Component,
                state: *mut $crate::fmi2::fmi2FMUstate,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2GetFMUstate::<$model>(c, state) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetFMUstate(
                c: $crate::fmi2::fmi2Component,
                state: $crate::fmi2::fmi2FMUstate,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2SetFMUstate::<$model>(c, state) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeFMUstate(
                c: $crate::fmi2::fmi2Component,
                state: *mut $crate::fmi2::fmi2FMUstate,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2FreeFMUstate::<$model>(c, state) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: $crate::fmi2::fmi2Component,
                state: $crate::fmi2::fmi2FMUstate,
                size: *mut usize,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2SerializedFMUstateSize::<$model>(c, state, size) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: $crate::fmi2::fmi2Component,
                state: $crate::fmi2::fmi2FMUstate,
                serializedState: *mut $crate::fmi2::fmi2Byte,
                size: usize,
            ) -> $crate::fmi2::fmi2Status {
                unsafe {
                    $crate::fmi2::fmi2SerializeFMUstate::<$model>(c, state, serializedState, size)
                }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: $crate::fmi2::fmi2Component,
                serializedState: *const $crate::fmi2::fmi2Byte,
                size: usize,
                state: *mut $crate::fmi2::fmi2FMUstate,
            ) -> $crate::fmi2::fmi2Status {
                unsafe {
                    $crate::fmi2::fmi2DeSerializeFMUstate::<$model>(c, serializedState, size, state)
                }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: $crate::fmi2::fmi2Component,
                _vUnknown_ref: *const $crate::fmi2::fmi2ValueReference,
                _nUnknown: usize,
                _vKnown_ref: *const $crate::fmi2::fmi2ValueReference,
                _nKnown: usize,
                _dvKnown: *const $crate::fmi2::fmi2Real,
                _dvUnknown: *mut $crate::fmi2::fmi2Real,
            ) -> $crate::fmi2::fmi2Status {
                unsafe {
                    $crate::fmi2::fmi2GetDirectionalDerivative::<$model>(
                        c,
                        _vUnknown_ref,
                        _nUnknown,
                        _vKnown_ref,
                        _nKnown,
                        _dvKnown,
                        _dvUnknown,
                    )
                }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: $crate::fmi2::fmi2Component,
                vr: *const $crate::fmi2::fmi2ValueReference,
                nvr: usize,
                _order: *const $crate::fmi2::fmi2Integer,
                _value: *const $crate::fmi2::fmi2Real,
            ) -> $crate::fmi2::fmi2Status {
                unsafe {
                    $crate::fmi2::fmi2SetRealInputDerivatives::<$model>(c, vr, nvr, _order, _value)
                }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: $crate::fmi2::fmi2Component,
                vr: *const $crate::fmi2::fmi2ValueReference,
                nvr: usize,
                _order: *const $crate::fmi2::fmi2Integer,
                _value: *mut $crate::fmi2::fmi2Real,
            ) -> $crate::fmi2::fmi2Status {
                unsafe {
                    $crate::fmi2::fmi2GetRealOutputDerivatives::<$model>(c, vr, nvr, _order, _value)
                }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DoStep(
                c: $crate::fmi2::fmi2Component,
                currentCommunicationPoint: $crate::fmi2::fmi2Real,
                communicationStepSize: $crate::fmi2::fmi2Real,
                _noSetFMUStatePriorToCurrentPoint: $crate::fmi2::fmi2Boolean,
            ) -> $crate::fmi2::fmi2Status {
                unsafe {
                    $crate::fmi2::fmi2DoStep::<$model>(
                        c,
                        currentCommunicationPoint,
                        communicationStepSize,
                        _noSetFMUStatePriorToCurrentPoint,
                    )
                }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2CancelStep(
                c: $crate::fmi2::fmi2Component,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2CancelStep::<$model>(c) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: $crate::fmi2::fmi2Component,
                s: $crate::fmi2::fmi2StatusKind,
                value: *mut $crate::fmi2::fmi2Status,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2GetStatus::<$model>(c, s, value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: $crate::fmi2::fmi2Component,
                s: $crate::fmi2::fmi2StatusKind,
                value: *mut $crate::fmi2::fmi2Real,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2GetRealStatus::<$model>(c, s, value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: $crate::fmi2::fmi2Component,
                _s: $crate::fmi2::fmi2StatusKind,
                _value: *mut $crate::fmi2::fmi2Integer,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2GetIntegerStatus::<$model>(c, _s, _value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: $crate::fmi2::fmi2Component,
                s: $crate::fmi2::fmi2StatusKind,
                value: *mut $crate::fmi2::fmi2Boolean,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2GetBooleanStatus::<$model>(c, s, value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: $crate::fmi2::fmi2Component,
                _s: $crate::fmi2::fmi2StatusKind,
                _value: *mut $crate::fmi2::fmi2String,
            ) -> $crate::fmi2::fmi2Status {
                unsafe { $crate::fmi2::fmi2GetStringStatus::<$model>(c, _s, _value) }
            }
        }
    };
}
