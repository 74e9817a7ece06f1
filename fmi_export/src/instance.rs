//! One FMU instance: the FMI 2.0 Co-Simulation state machine, time keeping, logging and snapshots, in safe
//! Rust and generic over the [`Model`]; [`crate::fmi2`] wraps it in the C ABI.
//!
//! Calls in a state the standard does not allow, and bad arguments, return `Error` with a logged reason and
//! leave the instance as it was (as the FMI Reference FMUs do), so a master can correct itself. A failure of
//! the model itself (a non-finite state, a panic) moves the instance to the `Error` state, from which only
//! `fmi2Reset`, `fmi2FreeInstance` and the getters are possible. `fmi2Reset` returns to the start values,
//! which are those of the shipped `modelDescription.xml` when the FMU finds it (see [`crate::start_values`]).
//!
//! Every value a master sets is checked here against the variable table (type, causality, variability, the
//! state, min/max), all values of one call before any is stored (a refused `fmi2Set*` changes nothing), so
//! models only store values. Limits on work the caller sizes: one `fmi2DoStep` may take
//! at most the model's `max_internal_steps` parameter's internal steps (refused before it starts, never a
//! hang); the tolerance of `fmi2SetupExperiment` sizes no loop. FMU states: the instance owns every state it
//! hands out (`fmi2FreeInstance` frees those the host did not), accepts in `fmi2SetFMUstate` and
//! `fmi2FreeFMUstate` only states it handed out itself (handles are tokens, unique in the process and never
//! reused, not addresses; a state of another instance or another FMU, or one freed already, is refused and
//! never dereferenced: move states between instances with serialization), and reads serialized
//! states only with its own format version, GUID and a matching checksum, validated like `fmi2Set*` input.

use std::path::Path;

use crate::model::Model;
use crate::model_description;
use crate::start_values;
use crate::variables::{Kind, LOG_CATEGORIES, VarType, Variable, check_set};

/// Status codes, in the order of `fmi2Status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    /// All well.
    Ok,
    /// Done, with something to tell.
    Warning,
    /// Not done, the instance is fine.
    Discard,
    /// Not done; see the log.
    Error,
    /// The instance is unusable.
    Fatal,
}

/// Where messages go (the host's logger callback, in the C layer).
pub trait Logger: Send {
    /// Sends one message.
    fn log(&self, instance: &str, status: Status, category: &str, message: &str);
}

/// States of the FMI 2.0 Co-Simulation state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// After `fmi2Instantiate` or `fmi2Reset`.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    InitializationMode,
    /// Ready for `fmi2DoStep`.
    StepComplete,
    /// A step failed.
    StepFailed,
    /// After `fmi2Terminate`.
    Terminated,
    /// After an error of the model.
    Error,
}

impl State {
    fn bit(self) -> u32 {
        1 << (self as u32)
    }

    fn name(self) -> &'static str {
        match self {
            State::Instantiated => "instantiated",
            State::InitializationMode => "initialization mode",
            State::StepComplete => "step mode",
            State::StepFailed => "step failed",
            State::Terminated => "terminated",
            State::Error => "error",
        }
    }
}

const INST: u32 = 1 << State::Instantiated as u32;
const INIT: u32 = 1 << State::InitializationMode as u32;
const STEP: u32 = 1 << State::StepComplete as u32;
const FAILED: u32 = 1 << State::StepFailed as u32;
const TERM: u32 = 1 << State::Terminated as u32;
const ERR: u32 = 1 << State::Error as u32;

/// In which states each function may be called (FMI 2.0 section 4.2.4, Co-Simulation state machine).
pub mod allowed {
    use super::*;
    /// `fmi2SetDebugLogging`.
    pub const SET_DEBUG_LOGGING: u32 = INST | INIT | STEP | FAILED | TERM | ERR;
    /// `fmi2SetupExperiment`.
    pub const SETUP_EXPERIMENT: u32 = INST;
    /// `fmi2EnterInitializationMode`.
    pub const ENTER_INIT: u32 = INST;
    /// `fmi2ExitInitializationMode`.
    pub const EXIT_INIT: u32 = INIT;
    /// `fmi2Terminate`.
    pub const TERMINATE: u32 = STEP | FAILED;
    /// `fmi2Reset`.
    pub const RESET: u32 = INST | INIT | STEP | FAILED | TERM | ERR;
    /// `fmi2GetReal` and the other getters.
    pub const GET: u32 = INIT | STEP | FAILED | TERM | ERR;
    /// `fmi2SetReal` and the other setters.
    pub const SET: u32 = INST | INIT | STEP;
    /// `fmi2GetFMUstate`, serialization.
    pub const GET_STATE: u32 = INST | INIT | STEP | FAILED | TERM | ERR;
    /// `fmi2SetFMUstate`, deserialization.
    pub const SET_STATE: u32 = INST | INIT | STEP | FAILED | TERM | ERR;
    /// `fmi2DoStep`.
    pub const DO_STEP: u32 = STEP;
    /// `fmi2GetStatus` and friends.
    pub const GET_STATUS: u32 = STEP | FAILED | TERM;
    /// `fmi2SetRealInputDerivatives`.
    pub const SET_INPUT_DERIVATIVES: u32 = INST | INIT | STEP;
    /// `fmi2GetRealOutputDerivatives`.
    pub const GET_OUTPUT_DERIVATIVES: u32 = STEP | FAILED | TERM | ERR;
}

/// A complete copy of an instance's changeable data (an `fmi2FMUstate`).
pub struct Snapshot<M: Model> {
    state: State,
    start_time: f64,
    time: f64,
    stop_time: Option<f64>,
    model: M::State,
}

/// Opaque handle of an FMU state handed to the host: a token naming a snapshot the instance owns (never an
/// address, so nothing a host passes is dereferenced).
pub type StateHandle = *mut std::ffi::c_void;

/// Counts the FMU states made in this process: state `n`'s token is `STATE_TOKEN_BASE + 16 n`. Tokens are
/// unique and never reused, so a freed state, or one of another instance, is refused even when a newer
/// state lives at the address the old one had (which the fuzzer found with address handles: a double free
/// then freed the newer state). The only process-wide value of the layer; it holds no instance data.
static STATES_MADE: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Above every user-space address on 64-bit Linux (2^47) and odd: a token is never the address of anything,
/// and a host that dereferenced one would fault at once instead of corrupting memory.
const STATE_TOKEN_BASE: usize = 0x00F0_0000_0000_0001;

/// An FMU instance.
pub struct Instance<M: Model, L: Logger> {
    name: String,
    logger: L,
    logging_on: bool,
    categories: [bool; LOG_CATEGORIES.len()],
    state: State,
    start_time: f64,
    time: f64,
    stop_time: Option<f64>,
    model: M,
    /// The shipped start values applied after instantiation and every reset: (value reference, type family
    /// (Real or Integer), value).
    shipped_starts: Vec<(u32, VarType, f64)>,
    guid: String,
    /// Every FMU state handed out and not yet freed; dropped with the instance.
    states: Vec<(usize, Box<Snapshot<M>>)>,
}

/// Checks an `fmi2SetInteger` value like [`check_set`], and that an enumeration's value is one of its items.
fn check_integer<M: Model>(
    var: &Variable<M::Quantity>,
    v: i32,
    initializing: bool,
) -> Result<(), String> {
    check_set(var, v as f64, initializing)?;
    match var.ty {
        VarType::Enumeration(t) => {
            let e = &M::INFO.enumerations[t];
            if v >= 1 && (v as usize) <= e.items.len() {
                Ok(())
            } else {
                let items: Vec<String> = e
                    .items
                    .iter()
                    .enumerate()
                    .map(|(i, (n, _))| format!("{} = {n}", i + 1))
                    .collect();
                Err(format!(
                    "{} = {v} is not an item of {} ({})",
                    var.name,
                    e.name,
                    items.join(", ")
                ))
            }
        }
        _ => Ok(()),
    }
}

/// Relative tolerance when comparing the master's communication point with the FMU's time.
const TIME_TOLERANCE: f64 = 1e-9;

impl<M: Model, L: Logger> Instance<M, L> {
    /// Checks the GUID and creates an instance; `None` (with the reason logged) if the GUID is wrong, the model
    /// cannot be built, or the shipped `modelDescription.xml` / `resources/start_values.txt` (found from
    /// `resource_location`, see [`crate::start_values`]) has a start value the model rejects.
    pub fn new(
        name: &str,
        guid: &str,
        logger: L,
        logging_on: bool,
        resource_location: Option<&str>,
    ) -> Option<Self> {
        let expected = model_description::guid(&M::INFO);
        let id = M::INFO.model_identifier;
        if guid != expected {
            logger.log(
                name,
                Status::Error,
                "logStatusError",
                &format!(
                    "fmi2Instantiate: GUID {guid} does not match this binary's {expected}: the \
                     modelDescription.xml and binaries/linux64/{id}.so come from different builds"
                ),
            );
            return None;
        }
        let root = resource_location.and_then(start_values::fmu_root_from_resource_uri);
        let resources = root
            .as_ref()
            .map(|r| r.join("resources"))
            .filter(|r| r.is_dir());
        let model = match M::new(resources.as_deref()) {
            Ok(m) => m,
            Err(e) => {
                logger.log(
                    name,
                    Status::Error,
                    "logStatusError",
                    &format!("fmi2Instantiate: {e}"),
                );
                return None;
            }
        };
        let mut inst = Instance {
            name: name.to_string(),
            logger,
            logging_on,
            categories: [true; LOG_CATEGORIES.len()],
            state: State::Instantiated,
            start_time: 0.0,
            time: 0.0,
            stop_time: None,
            model,
            shipped_starts: vec![],
            guid: expected,
            states: vec![],
        };
        let source = match root.as_deref().map(|r| inst.read_shipped_starts(r)) {
            Some(Err(e)) => {
                inst.error(&format!("fmi2Instantiate: {e}"));
                return None;
            }
            Some(Ok(s)) => s,
            None => "the compiled defaults".to_string(),
        };
        if let Err(e) = inst.apply_shipped_starts() {
            inst.error(&format!("fmi2Instantiate: {e}"));
            return None;
        }
        inst.trace(|| {
            format!("fmi2Instantiate: instance {name} created, start values from {source}")
        });
        Some(inst)
    }

    /// Reads the start values of the shipped `modelDescription.xml` and `resources/start_values.txt` below
    /// `root` (those that exist) into `shipped_starts`, checking each like `fmi2SetReal` does. Returns where
    /// they came from.
    fn read_shipped_starts(&mut self, root: &Path) -> Result<String, String> {
        let xml_path = root.join("modelDescription.xml");
        let txt_path = root.join("resources").join("start_values.txt");
        let mut sources = vec![];
        let mut starts = vec![];
        let mut check = |vr: u32, family: VarType, v: f64, file: &Path| -> Result<(), String> {
            let unusable =
                |e: String| format!("a start value in {} is unusable: {e}", file.display());
            let var = M::INFO
                .lookup(vr, family)
                .filter(|v| v.kind != Kind::Output)
                .ok_or_else(|| {
                    unusable(format!(
                        "value reference {vr} is not a {} parameter",
                        family.family()
                    ))
                })?;
            if family == VarType::Real {
                check_set(var, v, true).map_err(unusable)?;
            } else if v.fract() != 0.0 || v.abs() > f64::from(i32::MAX) {
                return Err(unusable(format!(
                    "{} = {v}: an {} takes whole numbers",
                    var.name,
                    family.family()
                )));
            } else {
                check_integer::<M>(var, v as i32, true).map_err(unusable)?;
            }
            starts.push((vr, family, v));
            Ok(())
        };
        let unusable = |e: String| format!("a start value is unusable: {e}");
        if let Some(xml) =
            start_values::read_resource(&xml_path, start_values::MODEL_DESCRIPTION_LIMIT)
                .map_err(unusable)?
        {
            let pairs = start_values::parameter_starts(&xml)
                .map_err(|e| format!("a start value in {} is unusable: {e}", xml_path.display()))?;
            for (vr, family, v) in pairs {
                check(vr, family, v, &xml_path)?;
            }
            sources.push(xml_path.display().to_string());
        }
        if let Some(txt) = start_values::read_resource(&txt_path, start_values::START_VALUES_LIMIT)
            .map_err(unusable)?
        {
            let pairs = start_values::parse_start_values_txt(&txt)
                .map_err(|e| format!("a start value in {} is unusable: {e}", txt_path.display()))?;
            for (n, v) in pairs {
                let var = M::INFO
                    .parameter(&n)
                    .filter(|v| v.ty == VarType::Real || v.ty.is_integer_like())
                    .ok_or_else(|| {
                        format!(
                            "a start value in {} is unusable: '{n}' is not a Real, Integer or Enumeration \
                             parameter of this FMU",
                            txt_path.display()
                        )
                    })?;
                let family = if var.ty == VarType::Real {
                    VarType::Real
                } else {
                    VarType::Integer
                };
                check(var.vr, family, v, &txt_path)?;
            }
            sources.push(txt_path.display().to_string());
        }
        self.shipped_starts = starts;
        Ok(if sources.is_empty() {
            "the compiled defaults".to_string()
        } else {
            sources.join(" and ")
        })
    }

    fn apply_shipped_starts(&mut self) -> Result<(), String> {
        for &(vr, family, v) in &self.shipped_starts {
            let var = M::INFO
                .lookup(vr, family)
                .ok_or_else(|| format!("no {} variable {vr}", family.family()))?;
            if family == VarType::Real {
                self.model.set_real(var, v, true)?;
            } else {
                self.model.set_integer(var, v as i32, true)?;
            }
        }
        Ok(())
    }

    /// The model (for tests and tools in Rust).
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The instance name given at instantiation.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The state-machine state.
    pub fn state(&self) -> State {
        self.state
    }

    /// The model's current time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    fn category_on(&self, category: &str) -> bool {
        LOG_CATEGORIES
            .iter()
            .position(|(c, _)| *c == category)
            .map(|i| self.categories[i])
            .unwrap_or(true)
    }

    /// Logs an error (always, whatever the debug-logging settings) and returns `Status::Error`.
    pub fn error(&self, message: &str) -> Status {
        self.logger
            .log(&self.name, Status::Error, "logStatusError", message);
        Status::Error
    }

    /// Logs a warning if warnings are enabled and returns `Status::Warning`.
    pub fn warning(&self, message: &str) -> Status {
        if self.logging_on && self.category_on("logStatusWarning") {
            self.logger
                .log(&self.name, Status::Warning, "logStatusWarning", message);
        }
        Status::Warning
    }

    /// Logs a call trace if debug logging of calls is on; the message is built only then.
    pub fn trace(&self, message: impl FnOnce() -> String) {
        if self.logging_on && self.category_on("logCalls") {
            self.logger
                .log(&self.name, Status::Ok, "logCalls", &message());
        }
    }

    /// Checks that `function` may be called now.
    pub fn allow(&self, function: &str, mask: u32) -> Result<(), Status> {
        if mask & self.state.bit() != 0 {
            Ok(())
        } else {
            let allowed: Vec<&str> = [
                State::Instantiated,
                State::InitializationMode,
                State::StepComplete,
                State::StepFailed,
                State::Terminated,
                State::Error,
            ]
            .into_iter()
            .filter(|s| mask & s.bit() != 0)
            .map(|s| s.name())
            .collect();
            Err(self.error(&format!(
                "{function} may not be called in state '{}' (allowed in: {})",
                self.state.name(),
                allowed.join(", ")
            )))
        }
    }

    /// Moves the instance to the error state after a model failure.
    pub fn fail(&mut self, message: &str) -> Status {
        self.state = State::Error;
        self.error(message)
    }

    /// `fmi2SetDebugLogging`.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Status {
        if let Err(s) = self.allow("fmi2SetDebugLogging", allowed::SET_DEBUG_LOGGING) {
            return s;
        }
        for c in categories {
            if !LOG_CATEGORIES.iter().any(|(name, _)| name == c) {
                let known: Vec<&str> = LOG_CATEGORIES.iter().map(|(n, _)| *n).collect();
                return self.error(&format!(
                    "fmi2SetDebugLogging: unknown log category '{c}' (known: {})",
                    known.join(", ")
                ));
            }
        }
        self.logging_on = on;
        if categories.is_empty() {
            self.categories = [on; LOG_CATEGORIES.len()];
        } else {
            for (i, (name, _)) in LOG_CATEGORIES.iter().enumerate() {
                if categories.contains(name) {
                    self.categories[i] = on;
                }
            }
        }
        Status::Ok
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Status {
        if let Err(s) = self.allow("fmi2SetupExperiment", allowed::SETUP_EXPERIMENT) {
            return s;
        }
        if !start.is_finite() {
            return self.error(&format!(
                "fmi2SetupExperiment: startTime {start} is not finite"
            ));
        }
        if let Some(stop) = stop
            && (stop.is_nan() || stop < start)
        {
            return self.error(&format!(
                "fmi2SetupExperiment: stopTime {stop} is before startTime {start}"
            ));
        }
        self.trace(|| format!("fmi2SetupExperiment: start {start}, stop {stop:?}"));
        self.start_time = start;
        self.time = start;
        self.stop_time = stop;
        Status::Ok
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.allow("fmi2EnterInitializationMode", allowed::ENTER_INIT) {
            return s;
        }
        self.state = State::InitializationMode;
        Status::Ok
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.allow("fmi2ExitInitializationMode", allowed::EXIT_INIT) {
            return s;
        }
        match self.model.initialize() {
            Ok(()) => {
                self.state = State::StepComplete;
                Status::Ok
            }
            Err(e) => self.error(&format!("fmi2ExitInitializationMode: {e}")),
        }
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Status {
        if let Err(s) = self.allow("fmi2Terminate", allowed::TERMINATE) {
            return s;
        }
        self.state = State::Terminated;
        Status::Ok
    }

    /// `fmi2Reset`: back to the state right after instantiation, start values restored.
    pub fn reset(&mut self) -> Status {
        if let Err(s) = self.allow("fmi2Reset", allowed::RESET) {
            return s;
        }
        if let Err(e) = self
            .model
            .reset()
            .and_then(|()| self.apply_shipped_starts())
        {
            return self.fail(&format!("fmi2Reset: {e}"));
        }
        self.state = State::Instantiated;
        self.start_time = 0.0;
        self.time = 0.0;
        self.stop_time = None;
        Status::Ok
    }

    fn initializing(&self) -> bool {
        matches!(self.state, State::Instantiated | State::InitializationMode)
    }

    fn variable(
        &self,
        function: &str,
        vr: u32,
        family: VarType,
    ) -> Result<&'static Variable<M::Quantity>, Status> {
        M::INFO.lookup(vr, family).ok_or_else(|| {
            self.error(&format!(
                "{function}: there is no {} variable with value reference {vr}",
                family.family()
            ))
        })
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Status {
        if let Err(s) = self.allow("fmi2GetReal", allowed::GET) {
            return s;
        }
        for (vr, v) in vrs.iter().zip(values.iter_mut()) {
            match self.variable("fmi2GetReal", *vr, VarType::Real) {
                Ok(var) => *v = self.model.get_real(var),
                Err(s) => return s,
            }
        }
        Status::Ok
    }

    /// `fmi2SetReal`. Every value is checked before any is stored, so a refused call changes nothing.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        if let Err(s) = self.allow("fmi2SetReal", allowed::SET) {
            return s;
        }
        let init = self.initializing();
        for (vr, v) in vrs.iter().zip(values.iter()) {
            let var = match self.variable("fmi2SetReal", *vr, VarType::Real) {
                Ok(var) => var,
                Err(s) => return s,
            };
            if let Err(e) = check_set(var, *v, init) {
                return self.error(&format!("fmi2SetReal: {e}"));
            }
        }
        for (vr, v) in vrs.iter().zip(values.iter()) {
            let Some(var) = M::INFO.lookup(*vr, VarType::Real) else {
                continue; // not reached: every reference was looked up above
            };
            if let Err(e) = self.model.set_real(var, *v, init) {
                return self.error(&format!("fmi2SetReal: {e}"));
            }
            self.trace(|| format!("fmi2SetReal: vr {vr} = {v}"));
        }
        Status::Ok
    }

    /// `fmi2GetInteger` (Integers and Enumerations).
    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Status {
        if let Err(s) = self.allow("fmi2GetInteger", allowed::GET) {
            return s;
        }
        for (vr, v) in vrs.iter().zip(values.iter_mut()) {
            match self.variable("fmi2GetInteger", *vr, VarType::Integer) {
                Ok(var) => *v = self.model.get_integer(var),
                Err(s) => return s,
            }
        }
        Status::Ok
    }

    /// `fmi2SetInteger` (Integers and Enumerations; an enumeration takes only its items' values). Every value
    /// is checked before any is stored.
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        if let Err(s) = self.allow("fmi2SetInteger", allowed::SET) {
            return s;
        }
        let init = self.initializing();
        for (vr, v) in vrs.iter().zip(values.iter()) {
            let var = match self.variable("fmi2SetInteger", *vr, VarType::Integer) {
                Ok(var) => var,
                Err(s) => return s,
            };
            if let Err(e) = check_integer::<M>(var, *v, init) {
                return self.error(&format!("fmi2SetInteger: {e}"));
            }
        }
        for (vr, v) in vrs.iter().zip(values.iter()) {
            let Some(var) = M::INFO.lookup(*vr, VarType::Integer) else {
                continue; // not reached: every reference was looked up above
            };
            if let Err(e) = self.model.set_integer(var, *v, init) {
                return self.error(&format!("fmi2SetInteger: {e}"));
            }
            self.trace(|| format!("fmi2SetInteger: vr {vr} = {v}"));
        }
        Status::Ok
    }

    /// `fmi2GetBoolean`.
    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [i32]) -> Status {
        if let Err(s) = self.allow("fmi2GetBoolean", allowed::GET) {
            return s;
        }
        for (vr, v) in vrs.iter().zip(values.iter_mut()) {
            match self.variable("fmi2GetBoolean", *vr, VarType::Boolean) {
                Ok(var) => *v = self.model.get_boolean(var) as i32,
                Err(s) => return s,
            }
        }
        Status::Ok
    }

    /// `fmi2SetBoolean`. Every value is checked before any is stored.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        if let Err(s) = self.allow("fmi2SetBoolean", allowed::SET) {
            return s;
        }
        let init = self.initializing();
        for (vr, v) in vrs.iter().zip(values.iter()) {
            let var = match self.variable("fmi2SetBoolean", *vr, VarType::Boolean) {
                Ok(var) => var,
                Err(s) => return s,
            };
            if let Err(e) = check_set(var, (*v != 0) as i32 as f64, init) {
                return self.error(&format!("fmi2SetBoolean: {e}"));
            }
        }
        for (vr, v) in vrs.iter().zip(values.iter()) {
            let Some(var) = M::INFO.lookup(*vr, VarType::Boolean) else {
                continue; // not reached: every reference was looked up above
            };
            if let Err(e) = self.model.set_boolean(var, *v != 0, init) {
                return self.error(&format!("fmi2SetBoolean: {e}"));
            }
        }
        Status::Ok
    }

    /// Getters and setters of a type no FMU of this layer has (String): only empty calls succeed.
    pub fn no_variables_of_type(&mut self, function: &str, mask: u32, vrs: &[u32]) -> Status {
        if let Err(s) = self.allow(function, mask) {
            return s;
        }
        match vrs.first() {
            None => Status::Ok,
            Some(vr) => self.error(&format!(
                "{function}: this FMU has no variable of that type (value reference {vr})"
            )),
        }
    }

    /// The bound on internal steps per `fmi2DoStep` (the model's `max_internal_steps` parameter).
    fn max_internal_steps(&self) -> f64 {
        M::INFO
            .parameter(M::INFO.max_steps_parameter)
            .map(|v| self.model.get_real(v))
            .unwrap_or(f64::INFINITY)
    }

    /// `fmi2DoStep`.
    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        if let Err(s) = self.allow("fmi2DoStep", allowed::DO_STEP) {
            return s;
        }
        let tol = TIME_TOLERANCE * self.time.abs().max(1.0);
        if !(t - self.time).is_finite() || (t - self.time).abs() > tol {
            return self.error(&format!(
                "fmi2DoStep: currentCommunicationPoint {t} does not match the FMU's time {}: \
                 call doStep with the time the previous step ended at",
                self.time
            ));
        }
        if !(h > 0.0 && h.is_finite()) {
            return self.error(&format!(
                "fmi2DoStep: communicationStepSize must be positive and finite, got {h}"
            ));
        }
        if let Some(stop) = self.stop_time
            && t + h > stop + TIME_TOLERANCE * stop.abs().max(1.0)
        {
            return self.error(&format!(
                "fmi2DoStep: the step from {t} by {h} s ends past the stop time {stop} given in \
                 fmi2SetupExperiment"
            ));
        }
        if let Err(e) = self.model.check_step(h) {
            return self.error(&format!("fmi2DoStep: {e}"));
        }
        let needed = self.model.internal_steps(h);
        let limit = self.max_internal_steps();
        if needed.is_nan() || needed > limit {
            return self.error(&format!(
                "fmi2DoStep: a communication step of {h} s needs {needed:.3e} internal steps, more than \
                 the limit {name} = {limit} (it keeps one call from blocking the master): take smaller \
                 communication steps, or raise the fixed parameter {name} before \
                 fmi2ExitInitializationMode",
                name = M::INFO.max_steps_parameter
            ));
        }
        match self.model.do_step(h) {
            Ok(()) => {
                self.time = t + h;
                Status::Ok
            }
            Err(e) => {
                self.state = State::StepFailed;
                self.error(&format!("fmi2DoStep at t = {t}: {e}"))
            }
        }
    }

    fn snapshot(&self) -> Result<Snapshot<M>, String> {
        Ok(Snapshot {
            state: self.state,
            start_time: self.start_time,
            time: self.time,
            stop_time: self.stop_time,
            model: self.model.get_state()?,
        })
    }

    fn owned_state(&self, handle: StateHandle) -> Option<usize> {
        self.states.iter().position(|(t, _)| *t == handle as usize)
    }

    fn state_support(&self, function: &str) -> Result<(), Status> {
        if M::INFO.can_get_and_set_state {
            Ok(())
        } else {
            Err(self.error(&format!(
                "{function}: this FMU does not support FMU states (canGetAndSetFMUstate=\"false\")"
            )))
        }
    }

    /// `fmi2GetFMUstate`: a new state owned by this instance, or `handle` (one of ours) updated in place.
    pub fn get_fmu_state(&mut self, handle: StateHandle) -> Result<StateHandle, Status> {
        self.allow("fmi2GetFMUstate", allowed::GET_STATE)?;
        self.state_support("fmi2GetFMUstate")?;
        let snap = self
            .snapshot()
            .map_err(|e| self.error(&format!("fmi2GetFMUstate: {e}")))?;
        if !handle.is_null() {
            let Some(i) = self.owned_state(handle) else {
                return Err(self.foreign_state("fmi2GetFMUstate"));
            };
            *self.states[i].1 = snap;
            return Ok(handle);
        }
        Ok(self.adopt(snap))
    }

    fn adopt(&mut self, snap: Snapshot<M>) -> StateHandle {
        let n = STATES_MADE.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let token = STATE_TOKEN_BASE.wrapping_add(n.wrapping_mul(16));
        self.states.push((token, Box::new(snap)));
        token as StateHandle
    }

    fn foreign_state(&self, function: &str) -> Status {
        self.error(&format!(
            "{function}: the FMU state was not handed out by this instance (or was freed already): states \
             belong to the instance that made them; move one to another instance with \
             fmi2SerializeFMUstate and fmi2DeSerializeFMUstate"
        ))
    }

    /// `fmi2SetFMUstate`: only a state this instance handed out.
    pub fn set_fmu_state(&mut self, handle: StateHandle) -> Status {
        if let Err(st) = self.allow("fmi2SetFMUstate", allowed::SET_STATE) {
            return st;
        }
        if let Err(st) = self.state_support("fmi2SetFMUstate") {
            return st;
        }
        let Some(i) = self.owned_state(handle) else {
            return self.foreign_state("fmi2SetFMUstate");
        };
        let s = &self.states[i].1;
        if let Err(e) = self.model.set_state(&s.model) {
            return self.error(&format!("fmi2SetFMUstate: {e}"));
        }
        self.state = s.state;
        self.start_time = s.start_time;
        self.time = s.time;
        self.stop_time = s.stop_time;
        Status::Ok
    }

    /// `fmi2FreeFMUstate`: frees a state this instance handed out.
    pub fn free_fmu_state(&mut self, handle: StateHandle) -> Status {
        if handle.is_null() {
            return Status::Ok;
        }
        match self.owned_state(handle) {
            Some(i) => {
                self.states.swap_remove(i);
                Status::Ok
            }
            None => self.foreign_state("fmi2FreeFMUstate"),
        }
    }

    /// Number of FMU states handed out and not freed (for tests).
    pub fn outstanding_states(&self) -> usize {
        self.states.len()
    }

    /// `fmi2SerializeFMUstate` (and its size): the byte form of one of our states.
    pub fn serialize_fmu_state(&self, handle: StateHandle) -> Result<Vec<u8>, Status> {
        self.allow("fmi2SerializeFMUstate", allowed::GET_STATE)?;
        self.state_support("fmi2SerializeFMUstate")?;
        if !M::INFO.can_serialize_state {
            return Err(self.error(
                "fmi2SerializeFMUstate: this FMU cannot serialize states (canSerializeFMUstate=\"false\")",
            ));
        }
        let Some(i) = self.owned_state(handle) else {
            return Err(self.foreign_state("fmi2SerializeFMUstate"));
        };
        Ok(self.states[i].1.to_bytes(&self.guid))
    }

    /// `fmi2DeSerializeFMUstate`: a new state of this instance from bytes, refused unless format version,
    /// GUID and checksum match and every value is valid.
    pub fn deserialize_fmu_state(&mut self, bytes: &[u8]) -> Result<StateHandle, Status> {
        self.allow("fmi2DeSerializeFMUstate", allowed::SET_STATE)?;
        self.state_support("fmi2DeSerializeFMUstate")?;
        match Snapshot::<M>::from_bytes(bytes, &self.guid) {
            Ok(snap) => Ok(self.adopt(snap)),
            Err(e) => Err(self.error(&format!("fmi2DeSerializeFMUstate: {e}"))),
        }
    }

    /// Last successful time, for `fmi2GetRealStatus(fmi2LastSuccessfulTime)`.
    pub fn last_successful_time(&self) -> Result<f64, Status> {
        self.allow("fmi2GetRealStatus", allowed::GET_STATUS)?;
        Ok(self.time)
    }
}

/// Format version of serialized FMU states; bumped whenever the layout changes.
pub const SNAPSHOT_VERSION: u32 = 2;
const MAGIC: &[u8; 8] = b"FMI2SNAP";

/// FNV-1a (64 bit) over `bytes`: the checksum of serialized states.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

impl<M: Model> Snapshot<M> {
    /// The byte form for `fmi2SerializeFMUstate`: magic, format version, GUID, state machine, times, the
    /// model's bytes, and an FNV-1a checksum over all of it.
    pub fn to_bytes(&self, guid: &str) -> Vec<u8> {
        let mut model = vec![];
        M::serialize_state(&self.model, &mut model);
        let mut out = Vec::with_capacity(64 + guid.len() + model.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&SNAPSHOT_VERSION.to_le_bytes());
        out.extend_from_slice(&(guid.len() as u32).to_le_bytes());
        out.extend_from_slice(guid.as_bytes());
        out.extend_from_slice(&(self.state as u32).to_le_bytes());
        out.extend_from_slice(&self.start_time.to_le_bytes());
        out.extend_from_slice(&self.time.to_le_bytes());
        out.extend_from_slice(&self.stop_time.unwrap_or(f64::NAN).to_le_bytes());
        out.extend_from_slice(&(model.len() as u64).to_le_bytes());
        out.extend_from_slice(&model);
        let sum = fnv1a64(&out);
        out.extend_from_slice(&sum.to_le_bytes());
        out
    }

    /// Parses [`Snapshot::to_bytes`], refusing anything that is not exactly a state of this FMU (`guid`).
    pub fn from_bytes(bytes: &[u8], guid: &str) -> Result<Self, String> {
        let not_ours = "the bytes are not a serialized FMU state of this FMU";
        if bytes.len() < 8 + 4 + 4 || &bytes[..8] != MAGIC {
            return Err(not_ours.into());
        }
        let mut r = Reader { bytes, at: 8 };
        let version = r.u32()?;
        if version != SNAPSHOT_VERSION {
            return Err(format!(
                "serialized FMU state has format version {version}, this binary reads version \
                 {SNAPSHOT_VERSION}: serialize it again with this FMU"
            ));
        }
        let n = r.u32()? as usize;
        let their_guid = r.take(n)?;
        if their_guid != guid.as_bytes() {
            return Err(format!(
                "serialized FMU state belongs to the FMU with GUID {}, not to this one ({guid})",
                String::from_utf8_lossy(their_guid)
            ));
        }
        if bytes.len() < 8 {
            return Err(not_ours.into());
        }
        let (body, sum) = bytes.split_at(bytes.len() - 8);
        let sum = u64::from_le_bytes(sum.try_into().map_err(|_| not_ours.to_string())?);
        if fnv1a64(body) != sum {
            return Err(
                "serialized FMU state is corrupted (its checksum does not match its contents)"
                    .into(),
            );
        }
        let mut r = Reader {
            bytes: body,
            at: r.at,
        };
        let state = match r.u32()? {
            0 => State::Instantiated,
            1 => State::InitializationMode,
            2 => State::StepComplete,
            3 => State::StepFailed,
            4 => State::Terminated,
            5 => State::Error,
            other => return Err(format!("serialized FMU state has unknown state {other}")),
        };
        let start_time = r.f64()?;
        let time = r.f64()?;
        let stop = r.f64()?;
        if !(start_time.is_finite() && time.is_finite() && time >= start_time) {
            return Err(format!(
                "serialized FMU state has unusable times (start {start_time}, time {time})"
            ));
        }
        if !(stop.is_nan() || stop >= start_time) {
            return Err(format!(
                "serialized FMU state has stop time {stop} before its start time {start_time}"
            ));
        }
        let len = r.u64()? as usize;
        let model_bytes = r.take(len)?;
        if r.at != body.len() {
            return Err(format!(
                "serialized FMU state has {} bytes after its end",
                body.len() - r.at
            ));
        }
        Ok(Snapshot {
            state,
            start_time,
            time,
            stop_time: if stop.is_nan() { None } else { Some(stop) },
            model: M::deserialize_state(model_bytes)?,
        })
    }
}

/// Bounds-checked little-endian reads.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|e| *e <= self.bytes.len());
        match end {
            Some(end) => {
                let s = &self.bytes[self.at..end];
                self.at = end;
                Ok(s)
            }
            None => Err("serialized FMU state is truncated".into()),
        }
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
}
