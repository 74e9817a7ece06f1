//! One FMU instance: the FMI 2.0 Co-Simulation state machine, time keeping, logging and snapshots, in safe
//! Rust and generic over the [`Model`]. Knows nothing of Hopf; [`crate::fmi2`] wraps it in the C ABI.
//!
//! Calls in a state the standard does not allow, and bad arguments, return `Error` with a logged reason and
//! leave the instance as it was (as the FMI Reference FMUs do), so a master can correct itself. A failure of
//! the model itself (a non-finite state, a panic) moves the instance to the `Error` state, from which only
//! `fmi2Reset`, `fmi2FreeInstance` and the getters are possible. `fmi2Reset` returns to the start values,
//! which are those of the shipped `modelDescription.xml` when the FMU finds it (see [`crate::start_values`]).

use crate::model::Model;
use crate::model_description::LOG_CATEGORIES;
use crate::start_values;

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
#[derive(Debug, Clone)]
pub struct Snapshot<M> {
    state: State,
    start_time: f64,
    time: f64,
    stop_time: Option<f64>,
    model: M,
}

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
    /// The model at its start values, restored by `fmi2Reset`.
    start_model: M,
}

/// Relative tolerance when comparing the master's communication point with the FMU's time.
const TIME_TOLERANCE: f64 = 1e-9;

impl<M: Model, L: Logger> Instance<M, L> {
    /// Checks the GUID and creates an instance; `None` (with the reason logged) if the GUID is wrong or the
    /// shipped `modelDescription.xml` (found from `resource_location`, see [`crate::start_values`]) has a start
    /// value the model rejects.
    pub fn new(
        name: &str,
        guid: &str,
        logger: L,
        logging_on: bool,
        resource_location: Option<&str>,
    ) -> Option<Self> {
        let expected = M::guid();
        if guid != expected {
            logger.log(
                name,
                Status::Error,
                "logStatusError",
                &format!(
                    "fmi2Instantiate: GUID {guid} does not match this binary's {expected}: the \
                     modelDescription.xml and binaries/linux64/cpg.so come from different builds"
                ),
            );
            return None;
        }
        let mut start_model = M::new();
        let mut sources = vec![];
        if let Some(root) = resource_location.and_then(start_values::fmu_root_from_resource_uri) {
            let xml_path = root.join("modelDescription.xml");
            let txt_path = root.join("resources").join("start_values.txt");
            let mut applied: Result<(), String> = Ok(());
            if let Ok(xml) = std::fs::read_to_string(&xml_path) {
                applied = start_values::real_parameter_starts(&xml).and_then(|starts| {
                    starts
                        .into_iter()
                        .try_for_each(|(vr, v)| start_model.set_real(vr, v, true))
                });
                sources.push(xml_path.clone());
            }
            if applied.is_ok()
                && let Ok(txt) = std::fs::read_to_string(&txt_path)
            {
                applied = start_values::parse_start_values_txt(&txt).and_then(|pairs| {
                    pairs.into_iter().try_for_each(|(n, v)| {
                        let vr = M::parameter_vr(&n)
                            .ok_or_else(|| format!("'{n}' is not a parameter of this FMU"))?;
                        start_model.set_real(vr, v, true)
                    })
                });
                sources.push(txt_path.clone());
            }
            if let Err(e) = applied {
                let file = sources
                    .last()
                    .map(|p| p.display().to_string())
                    .unwrap_or_default();
                logger.log(
                    name,
                    Status::Error,
                    "logStatusError",
                    &format!("fmi2Instantiate: a start value in {file} is unusable: {e}"),
                );
                return None;
            }
        }
        let source = if sources.is_empty() {
            "the compiled defaults".to_string()
        } else {
            sources
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(" and ")
        };
        let inst = Instance {
            name: name.to_string(),
            logger,
            logging_on,
            categories: [true; LOG_CATEGORIES.len()],
            state: State::Instantiated,
            start_time: 0.0,
            time: 0.0,
            stop_time: None,
            model: start_model.clone(),
            start_model,
        };
        inst.trace(|| {
            format!("fmi2Instantiate: instance {name} created, start values from {source}")
        });
        Some(inst)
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
        self.model = self.start_model.clone();
        self.state = State::Instantiated;
        self.start_time = 0.0;
        self.time = 0.0;
        self.stop_time = None;
        Status::Ok
    }

    fn initializing(&self) -> bool {
        matches!(self.state, State::Instantiated | State::InitializationMode)
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Status {
        if let Err(s) = self.allow("fmi2GetReal", allowed::GET) {
            return s;
        }
        for (vr, v) in vrs.iter().zip(values.iter_mut()) {
            match self.model.get_real(*vr) {
                Ok(x) => *v = x,
                Err(e) => return self.error(&format!("fmi2GetReal: {e}")),
            }
        }
        Status::Ok
    }

    /// `fmi2SetReal`.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        if let Err(s) = self.allow("fmi2SetReal", allowed::SET) {
            return s;
        }
        let init = self.initializing();
        for (vr, v) in vrs.iter().zip(values.iter()) {
            if let Err(e) = self.model.set_real(*vr, *v, init) {
                return self.error(&format!("fmi2SetReal: {e}"));
            }
            self.trace(|| format!("fmi2SetReal: vr {vr} = {v}"));
        }
        Status::Ok
    }

    /// `fmi2GetBoolean`.
    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [bool]) -> Status {
        if let Err(s) = self.allow("fmi2GetBoolean", allowed::GET) {
            return s;
        }
        for (vr, v) in vrs.iter().zip(values.iter_mut()) {
            match self.model.get_boolean(*vr) {
                Ok(x) => *v = x,
                Err(e) => return self.error(&format!("fmi2GetBoolean: {e}")),
            }
        }
        Status::Ok
    }

    /// `fmi2SetBoolean`.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Status {
        if let Err(s) = self.allow("fmi2SetBoolean", allowed::SET) {
            return s;
        }
        let init = self.initializing();
        for (vr, v) in vrs.iter().zip(values.iter()) {
            if let Err(e) = self.model.set_boolean(*vr, *v, init) {
                return self.error(&format!("fmi2SetBoolean: {e}"));
            }
        }
        Status::Ok
    }

    /// Getters and setters of a type the model has no variables of (Integer, String): only empty calls succeed.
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

    /// `fmi2GetFMUstate`.
    pub fn snapshot(&self) -> Result<Snapshot<M>, Status> {
        self.allow("fmi2GetFMUstate", allowed::GET_STATE)?;
        Ok(Snapshot {
            state: self.state,
            start_time: self.start_time,
            time: self.time,
            stop_time: self.stop_time,
            model: self.model.clone(),
        })
    }

    /// `fmi2SetFMUstate`.
    pub fn restore(&mut self, s: &Snapshot<M>) -> Status {
        if let Err(st) = self.allow("fmi2SetFMUstate", allowed::SET_STATE) {
            return st;
        }
        self.state = s.state;
        self.start_time = s.start_time;
        self.time = s.time;
        self.stop_time = s.stop_time;
        self.model = s.model.clone();
        Status::Ok
    }

    /// Last successful time, for `fmi2GetRealStatus(fmi2LastSuccessfulTime)`.
    pub fn last_successful_time(&self) -> Result<f64, Status> {
        self.allow("fmi2GetRealStatus", allowed::GET_STATUS)?;
        Ok(self.time)
    }
}

const SNAPSHOT_VERSION: u32 = 1;

impl<M: Model> Snapshot<M> {
    /// The byte form for `fmi2SerializeFMUstate`.
    pub fn to_bytes(&self) -> Vec<u8> {
        let model = self.model.serialize();
        let mut out = Vec::with_capacity(48 + model.len());
        out.extend_from_slice(b"FMI2SNAP");
        out.extend_from_slice(&SNAPSHOT_VERSION.to_le_bytes());
        out.extend_from_slice(&(self.state as u32).to_le_bytes());
        out.extend_from_slice(&self.start_time.to_le_bytes());
        out.extend_from_slice(&self.time.to_le_bytes());
        out.extend_from_slice(&self.stop_time.unwrap_or(f64::NAN).to_le_bytes());
        out.extend_from_slice(&model);
        out
    }

    /// Parses the output of [`Snapshot::to_bytes`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, String> {
        const HEADER: usize = 8 + 4 + 4 + 24;
        if bytes.len() < HEADER || &bytes[..8] != b"FMI2SNAP" {
            return Err("the bytes are not a serialized FMU state of this FMU".into());
        }
        let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().expect("4 bytes"));
        let f64_at = |i: usize| f64::from_le_bytes(bytes[i..i + 8].try_into().expect("8 bytes"));
        if u32_at(8) != SNAPSHOT_VERSION {
            return Err(format!(
                "serialized FMU state has version {}, this binary reads version {SNAPSHOT_VERSION}",
                u32_at(8)
            ));
        }
        let state = match u32_at(12) {
            0 => State::Instantiated,
            1 => State::InitializationMode,
            2 => State::StepComplete,
            3 => State::StepFailed,
            4 => State::Terminated,
            5 => State::Error,
            other => return Err(format!("serialized FMU state has unknown state {other}")),
        };
        let stop = f64_at(32);
        Ok(Snapshot {
            state,
            start_time: f64_at(16),
            time: f64_at(24),
            stop_time: if stop.is_nan() { None } else { Some(stop) },
            model: M::deserialize(&bytes[HEADER..])?,
        })
    }
}
