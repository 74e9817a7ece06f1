//! The 34 FMI 2.0 Co-Simulation functions with C ABI: a thin `unsafe` layer that checks pointers, catches
//! panics and hands every call to the safe [`Instance`].

#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]
// Each function is the one of the same name in the FMI 2.0 standard (fmi2Functions.h); see it for the contract.
#![allow(missing_docs)]

use crate::instance::{Instance, Logger, Snapshot, Status, allowed};
use crate::model::CpgModel;
use fmi_sys::fmi2::*;
use std::ffi::{CStr, CString, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::ptr;

type Cpg = Instance<CpgModel, HostLogger>;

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
unsafe fn with<F>(c: fmi2Component, f: F) -> fmi2Status
where
    F: FnOnce(&mut Cpg) -> Status,
{
    if c.is_null() {
        return fmi2Status_fmi2Error;
    }
    let inst = unsafe { &mut *(c as *mut Cpg) };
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

fn null_argument(inst: &Cpg, function: &str) -> Status {
    inst.error(&format!("{function}: a required pointer argument is NULL"))
}

// ---------------------------------------------------------------------------------------------------------
// Inquire platform and version

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    unsafe {
        with(c, |inst| {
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

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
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
        match Cpg::new(&name, guid, logger, loggingOn != 0, resources) {
            Some(inst) => Box::into_raw(Box::new(inst)) as fmi2Component,
            None => ptr::null_mut(),
        }
    });
    result.unwrap_or(ptr::null_mut())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if !c.is_null() {
        let _ = catch_unwind(|| drop(unsafe { Box::from_raw(c as *mut Cpg) }));
    }
}

// ---------------------------------------------------------------------------------------------------------
// Initialization, termination, reset

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    unsafe {
        with(c, |inst| {
            inst.setup_experiment(startTime, (stopTimeDefined != 0).then_some(stopTime))
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    unsafe { with(c, |inst| inst.enter_initialization_mode()) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    unsafe { with(c, |inst| inst.exit_initialization_mode()) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    unsafe { with(c, |inst| inst.terminate()) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    unsafe { with(c, |inst| inst.reset()) }
}

// ---------------------------------------------------------------------------------------------------------
// Getting and setting variable values

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        with(c, |inst| match (slice(vr, nvr), slice_mut(value, nvr)) {
            (Some(vr), Some(value)) => inst.get_real(vr, value),
            _ => null_argument(inst, "fmi2GetReal"),
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe {
        with(c, |inst| match slice(vr, nvr) {
            Some(vr) => inst.no_variables_of_type("fmi2GetInteger", allowed::GET, vr),
            None => null_argument(inst, "fmi2GetInteger"),
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with(c, |inst| match (slice(vr, nvr), slice_mut(value, nvr)) {
            (Some(vr), Some(value)) => {
                let mut flags = vec![false; vr.len()];
                let s = inst.get_boolean(vr, &mut flags);
                for (v, f) in value.iter_mut().zip(flags) {
                    *v = f as fmi2Boolean;
                }
                s
            }
            _ => null_argument(inst, "fmi2GetBoolean"),
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *mut fmi2String,
) -> fmi2Status {
    unsafe {
        with(c, |inst| match slice(vr, nvr) {
            Some(vr) => inst.no_variables_of_type("fmi2GetString", allowed::GET, vr),
            None => null_argument(inst, "fmi2GetString"),
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    unsafe {
        with(c, |inst| match (slice(vr, nvr), slice(value, nvr)) {
            (Some(vr), Some(value)) => inst.set_real(vr, value),
            _ => null_argument(inst, "fmi2SetReal"),
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *const fmi2Integer,
) -> fmi2Status {
    unsafe {
        with(c, |inst| match slice(vr, nvr) {
            Some(vr) => inst.no_variables_of_type("fmi2SetInteger", allowed::SET, vr),
            None => null_argument(inst, "fmi2SetInteger"),
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with(c, |inst| match (slice(vr, nvr), slice(value, nvr)) {
            (Some(vr), Some(value)) => {
                let flags: Vec<bool> = value.iter().map(|v| *v != 0).collect();
                inst.set_boolean(vr, &flags)
            }
            _ => null_argument(inst, "fmi2SetBoolean"),
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *const fmi2String,
) -> fmi2Status {
    unsafe {
        with(c, |inst| match slice(vr, nvr) {
            Some(vr) => inst.no_variables_of_type("fmi2SetString", allowed::SET, vr),
            None => null_argument(inst, "fmi2SetString"),
        })
    }
}

// ---------------------------------------------------------------------------------------------------------
// FMU state

type Snap = Snapshot<CpgModel>;

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        with(c, |inst| {
            if state.is_null() {
                return null_argument(inst, "fmi2GetFMUstate");
            }
            let snap = match inst.snapshot() {
                Ok(s) => s,
                Err(s) => return s,
            };
            if (*state).is_null() {
                *state = Box::into_raw(Box::new(snap)) as fmi2FMUstate;
            } else {
                // The master passes a state it got before: overwrite it in place.
                *((*state) as *mut Snap) = snap;
            }
            Status::Ok
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    unsafe {
        with(c, |inst| {
            if state.is_null() {
                return null_argument(inst, "fmi2SetFMUstate");
            }
            inst.restore(&*(state as *const Snap))
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    unsafe {
        with(c, |_inst| {
            if !state.is_null() && !(*state).is_null() {
                drop(Box::from_raw((*state) as *mut Snap));
                *state = ptr::null_mut();
            }
            Status::Ok
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    unsafe {
        with(c, |inst| {
            if state.is_null() || size.is_null() {
                return null_argument(inst, "fmi2SerializedFMUstateSize");
            }
            *size = (*(state as *const Snap)).to_bytes().len();
            Status::Ok
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    state: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    unsafe {
        with(c, |inst| {
            if state.is_null() {
                return null_argument(inst, "fmi2SerializeFMUstate");
            }
            let bytes = (*(state as *const Snap)).to_bytes();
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

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    unsafe {
        with(c, |inst| {
            let Some(bytes) = slice(serializedState as *const u8, size) else {
                return null_argument(inst, "fmi2DeSerializeFMUstate");
            };
            if state.is_null() {
                return null_argument(inst, "fmi2DeSerializeFMUstate");
            }
            match Snap::from_bytes(bytes) {
                Ok(snap) => {
                    if (*state).is_null() {
                        *state = Box::into_raw(Box::new(snap)) as fmi2FMUstate;
                    } else {
                        *((*state) as *mut Snap) = snap;
                    }
                    Status::Ok
                }
                Err(e) => inst.error(&format!("fmi2DeSerializeFMUstate: {e}")),
            }
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        with(c, |inst| {
            inst.error(
                "fmi2GetDirectionalDerivative: not provided by this FMU \
                 (providesDirectionalDerivative=\"false\")",
            )
        })
    }
}

// ---------------------------------------------------------------------------------------------------------
// Co-Simulation

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    unsafe {
        with(c, |inst| match slice(vr, nvr) {
            Some(vr) => inst.no_variables_of_type(
                "fmi2SetRealInputDerivatives (this FMU has no inputs)",
                allowed::SET_INPUT_DERIVATIVES,
                vr,
            ),
            None => null_argument(inst, "fmi2SetRealInputDerivatives"),
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        with(c, |inst| match slice(vr, nvr) {
            Some(vr) => inst.no_variables_of_type(
                "fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder=\"0\")",
                allowed::GET_OUTPUT_DERIVATIVES,
                vr,
            ),
            None => null_argument(inst, "fmi2GetRealOutputDerivatives"),
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with(c, |inst| {
            inst.do_step(currentCommunicationPoint, communicationStepSize)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    unsafe {
        with(c, |inst| {
            inst.error(
                "fmi2CancelStep: this FMU never returns fmi2Pending, so there is no step to cancel",
            )
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    unsafe {
        with(c, |inst| {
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

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        with(c, |inst| {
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

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    _s: fmi2StatusKind,
    _value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe {
        with(c, |inst| {
            match inst.allow("fmi2GetIntegerStatus", allowed::GET_STATUS) {
                Ok(()) => Status::Discard,
                Err(st) => st,
            }
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with(c, |inst| {
            if let Err(st) = inst.allow("fmi2GetBooleanStatus", allowed::GET_STATUS) {
                return st;
            }
            if s == fmi2StatusKind_fmi2Terminated && !value.is_null() {
                // The CPG never asks the master to stop.
                *value = fmi2False as fmi2Boolean;
                Status::Ok
            } else {
                Status::Discard
            }
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    _s: fmi2StatusKind,
    _value: *mut fmi2String,
) -> fmi2Status {
    unsafe {
        with(c, |inst| {
            match inst.allow("fmi2GetStringStatus", allowed::GET_STATUS) {
                Ok(()) => Status::Discard,
                Err(st) => st,
            }
        })
    }
}
