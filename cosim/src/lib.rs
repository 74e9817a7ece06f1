//! `cosim`: the co-simulation master, any FMI 2.0 CPG FMU driving the ERS-7 plant at 1 ms.
//!
//! Every communication step `t -> t + h` (h = the plant's step, 1 ms by default): read the FMU's eight joint
//! outputs at `t`, convert them to radians with the unit the FMU declares, hand them to the plant as servo
//! targets (abductors held at 0), step the plant, then `fmi2DoStep(t, h)`. Sensors are sampled every 30 ms
//! into the gait metrics; a fall ends the evaluation early. One evaluation = `fmi2Reset` + experiment setup +
//! parameters + initialization of the FMU, and `reset()` of the plant, so one [`CoSimulation`] serves any
//! number of evaluations without reloading anything. The 1 ms loop does no file I/O and no allocation.
//!
//! An [`InputSchedule`] ([`schedule`]) drives the FMU's inputs over the evaluation (a drive ramp, a turn);
//! without one the loop makes no input calls at all. After an evaluation, [`CoSimulation::path_metrics`] and
//! [`CoSimulation::contact_phases`] say where the robot went and how its paws stepped.
//!
//! The plant does not know this module exists; the FMU is reached only through [`fmi_import`].

use std::sync::Arc;

pub mod schedule;

pub use schedule::{InputSchedule, Profile, ProfileError};

use fmi_import::{Causality, FmiError, Fmu, Instance, ModelDescription, VariableType};
use plant::metrics::{ContactPhases, GaitMetrics, MetricsConfig, MetricsRecorder, PathMetrics};
use plant::{JointTargets, LEGS, Plant, PlantError, Sensors};

/// The eight outputs a CPG FMU must have: hips then knees, legs in [`LEGS`] order.
pub const JOINT_OUTPUTS: [&str; 8] = [
    "hip_FL", "hip_FR", "hip_HL", "hip_HR", "knee_FL", "knee_FR", "knee_HL", "knee_HR",
];

/// The CPG's optional Boolean outputs saying which legs it commands in stance, legs in [`LEGS`] order.
pub const STANCE_OUTPUTS: [&str; 4] = ["stance_FL", "stance_FR", "stance_HL", "stance_HR"];
/// The Integer (Enumeration) output of the CPG naming the gait it is in or moving to, read for observers
/// when the FMU has it (see [`Frame::gait`]).
pub const GAIT_OUTPUT: &str = "gait_active";

/// Everything that can stop an evaluation.
#[derive(Debug, thiserror::Error)]
pub enum MasterError {
    /// The FMU failed (its logged text is in the error).
    #[error(transparent)]
    Fmi(#[from] FmiError),
    /// The plant failed (e.g. a non-finite state).
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// The FMU lacks one of the eight joint outputs.
    #[error(
        "the FMU has no output '{name}': a CPG FMU for this master needs the Real outputs {}",
        JOINT_OUTPUTS.join(", ")
    )]
    MissingOutput {
        /// The missing name.
        name: String,
    },
    /// A joint variable exists but is not a Real output.
    #[error("'{name}' must be a Real variable with causality=\"output\", it is a {ty} {causality}")]
    NotARealOutput {
        /// The variable.
        name: String,
        /// Its type.
        ty: &'static str,
        /// Its causality.
        causality: &'static str,
    },
    /// A joint output's unit is not an angle.
    #[error("output '{name}' has unit '{unit}', which is not an angle (its base unit must be rad)")]
    NotAnAngle {
        /// The variable.
        name: String,
        /// Its unit.
        unit: String,
    },
    /// A parameter name the FMU does not have (or that is not a parameter).
    #[error("'{name}' is not a settable Real parameter of this FMU; valid parameters: {valid}")]
    UnknownParameter {
        /// The name given.
        name: String,
        /// The valid names with their ranges.
        valid: String,
    },
    /// A parameter value outside the range the FMU declares.
    #[error("{name} = {value} is outside its range [{min}, {max}] declared by the FMU")]
    OutOfRange {
        /// The parameter.
        name: String,
        /// The value given.
        value: f64,
        /// Declared minimum.
        min: f64,
        /// Declared maximum.
        max: f64,
    },
    /// The FMU produced a NaN or infinite joint set point.
    #[error(
        "the FMU output {name} is {value} at t = {time} s: the CPG diverged (check its parameters)"
    )]
    NonFiniteOutput {
        /// The output.
        name: &'static str,
        /// Its value.
        value: f64,
        /// Simulation time.
        time: f64,
    },
    /// The evaluation settings are unusable.
    #[error("invalid co-simulation settings: {0}")]
    Config(String),
    /// A scheduled input the FMU does not have (or that is not an input).
    #[error("'{name}' is not a Real or Integer input of this FMU; its inputs: {valid}")]
    UnknownInput {
        /// The name given.
        name: String,
        /// The FMU's Real and Integer inputs with their ranges.
        valid: String,
    },
    /// A scheduled input's profile does not fit the input.
    #[error("the profile for input '{name}' {problem}")]
    InputProfile {
        /// The input.
        name: String,
        /// What is wrong, as the end of a sentence.
        problem: String,
    },
}

/// How the master reaches the CPG: value references of the joint outputs and their conversion to rad.
#[derive(Debug, Clone, PartialEq)]
pub struct CpgPorts {
    /// Value references of [`JOINT_OUTPUTS`].
    pub vrs: [u32; 8],
    /// `rad = factor * value + offset` per output.
    pub to_rad: [(f64, f64); 8],
    /// Value references of [`STANCE_OUTPUTS`] when the FMU has all four as Boolean outputs.
    pub stance_vrs: Option<[u32; 4]>,
    /// Value reference of [`GAIT_OUTPUT`] when the FMU has it as an Integer or Enumeration output.
    pub gait_vr: Option<u32>,
}

impl CpgPorts {
    /// Finds the eight joint outputs in a model description and their conversion to radians.
    pub fn resolve(md: &ModelDescription) -> Result<CpgPorts, MasterError> {
        let mut vrs = [0; 8];
        let mut to_rad = [(1.0, 0.0); 8];
        for (i, name) in JOINT_OUTPUTS.iter().enumerate() {
            let var = md
                .variable(name)
                .ok_or_else(|| MasterError::MissingOutput {
                    name: name.to_string(),
                })?;
            if var.var_type != VariableType::Real || var.causality != Causality::Output {
                return Err(MasterError::NotARealOutput {
                    name: name.to_string(),
                    ty: var.var_type.as_str(),
                    causality: var.causality.as_str(),
                });
            }
            if let Some(unit) = md.unit_of(var) {
                let def = md.unit_definitions.iter().find(|u| u.name == unit);
                let is_angle = def.and_then(|d| d.base_unit.as_ref()).is_some_and(|b| {
                    b.rad == 1
                        && [b.kg, b.m, b.s, b.a, b.k, b.mol, b.cd]
                            .iter()
                            .all(|e| *e == 0)
                });
                if !is_angle {
                    return Err(MasterError::NotAnAngle {
                        name: name.to_string(),
                        unit: unit.to_string(),
                    });
                }
            } else {
                log::warn!("{name} declares no unit: taking its values as radians");
            }
            vrs[i] = var.value_reference;
            to_rad[i] = md.si_factor(var)?;
        }
        let mut stance = [0; 4];
        let mut has_stance = true;
        for (i, name) in STANCE_OUTPUTS.iter().enumerate() {
            match md.variable(name) {
                Some(v)
                    if v.var_type == VariableType::Boolean && v.causality == Causality::Output =>
                {
                    stance[i] = v.value_reference
                }
                _ => has_stance = false,
            }
        }
        let gait_vr =
            integer_variable(md, GAIT_OUTPUT, Causality::Output).map(|v| v.value_reference);
        Ok(CpgPorts {
            vrs,
            to_rad,
            stance_vrs: has_stance.then_some(stance),
            gait_vr,
        })
    }
}

/// A Real parameter of the FMU resolved by name, with its declared range.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterSpec {
    /// Name.
    pub name: String,
    /// Value reference.
    pub vr: u32,
    /// Declared minimum (or -inf).
    pub min: f64,
    /// Declared maximum (or +inf).
    pub max: f64,
    /// Declared start value.
    pub start: Option<f64>,
}

impl ParameterSpec {
    /// The declared start value, else the middle of the declared range: the value a simulation uses when
    /// nothing else is given (an optimizer's hand-tuned gait is the FMU's start values).
    pub fn start_or_middle(&self) -> f64 {
        self.start.unwrap_or(0.5 * (self.min + self.max))
    }
}

/// The FMU's settable Real parameters (causality parameter, variability fixed or tunable).
pub fn real_parameters(md: &ModelDescription) -> Vec<ParameterSpec> {
    md.model_variables
        .iter()
        .filter(|v| v.causality == Causality::Parameter && v.var_type == VariableType::Real)
        .map(|v| ParameterSpec {
            name: v.name.clone(),
            vr: v.value_reference,
            min: v.min.unwrap_or(f64::NEG_INFINITY),
            max: v.max.unwrap_or(f64::INFINITY),
            start: match &v.start {
                Some(fmi_import::StartValue::Real(x)) => Some(*x),
                _ => None,
            },
        })
        .collect()
}

/// Resolves `name = value` pairs to value references, checking names and declared ranges, so bad input is
/// rejected with the valid names and ranges before any simulation.
pub fn resolve_parameters(
    md: &ModelDescription,
    values: &[(String, f64)],
) -> Result<Vec<(u32, f64)>, MasterError> {
    let specs = real_parameters(md);
    let mut out = Vec::with_capacity(values.len());
    for (name, value) in values {
        let Some(spec) = specs.iter().find(|s| &s.name == name) else {
            let valid: Vec<String> = specs
                .iter()
                .map(|s| format!("{} [{}, {}]", s.name, s.min, s.max))
                .collect();
            return Err(MasterError::UnknownParameter {
                name: name.clone(),
                valid: valid.join(", "),
            });
        };
        if !(*value >= spec.min && *value <= spec.max) {
            return Err(MasterError::OutOfRange {
                name: name.clone(),
                value: *value,
                min: spec.min,
                max: spec.max,
            });
        }
        out.push((spec.vr, *value));
    }
    Ok(out)
}

/// Variable `name` of `md` if it is an Integer or Enumeration of this causality.
fn integer_variable<'a>(
    md: &'a ModelDescription,
    name: &str,
    causality: Causality,
) -> Option<&'a fmi_import::ScalarVariable> {
    md.variable(name).filter(|v| {
        v.causality == causality
            && matches!(
                v.var_type,
                VariableType::Integer | VariableType::Enumeration
            )
    })
}

/// The value reference and value of Integer or Enumeration parameter `name` set to `value`: an item name of
/// its Enumeration type (`trot`) or a whole number, within the range the FMU declares.
pub fn resolve_enumeration(
    md: &ModelDescription,
    name: &str,
    value: &str,
) -> Result<(u32, i32), MasterError> {
    let var = integer_variable(md, name, Causality::Parameter).ok_or_else(|| {
        MasterError::Config(format!(
            "this FMU has no Integer or Enumeration parameter '{name}'"
        ))
    })?;
    let items = md.enumeration_items(var);
    let number = items
        .iter()
        .find(|i| i.name == value.trim())
        .map(|i| i.value)
        .or_else(|| value.trim().parse::<i32>().ok());
    let (min, max) = (
        var.min.unwrap_or(f64::from(i32::MIN)),
        var.max.unwrap_or(f64::from(i32::MAX)),
    );
    match number {
        Some(n) if f64::from(n) >= min && f64::from(n) <= max => Ok((var.value_reference, n)),
        _ => {
            let names: Vec<String> = items
                .iter()
                .map(|i| format!("{} ({})", i.name, i.value))
                .collect();
            Err(MasterError::Config(format!(
                "'{value}' is not a value of the parameter '{name}': give {}",
                if names.is_empty() {
                    format!("a whole number from {min} to {max}")
                } else {
                    format!("one of {}", names.join(", "))
                }
            )))
        }
    }
}

/// Settings of one evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MasterConfig {
    /// Simulated time (s). Default 12, the paper's evaluation.
    pub duration: f64,
    /// Sampling and fall detection.
    pub metrics: MetricsConfig,
}

impl Default for MasterConfig {
    fn default() -> Self {
        MasterConfig {
            duration: 12.0,
            metrics: MetricsConfig::default(),
        }
    }
}

/// What the master sees at each 1 ms step, for trajectory recording (see [`CoSimulation::evaluate_observed`]).
#[derive(Clone, Copy)]
pub struct Frame<'a> {
    /// Time at the start of the step (s).
    pub time: f64,
    /// Servo targets sent to the plant (rad).
    pub targets: &'a JointTargets,
    /// The plant's state before the step.
    pub sensors: &'a Sensors,
    /// Measured joint angles before the step (rad).
    pub angles: &'a JointTargets,
    /// The CPG's commanded stance per leg at this time (its Boolean outputs [`STANCE_OUTPUTS`]),
    /// `None` if the FMU has no such outputs.
    pub stance: Option<&'a [bool; 4]>,
    /// The gait the CPG is in or moving to at this time (its output [`GAIT_OUTPUT`]), `None` if the FMU has
    /// no such output.
    pub gait: Option<i32>,
    /// The plant, for further read-outs (e.g. [`Plant::link_poses`]).
    pub plant: &'a Plant,
}

impl std::fmt::Debug for Frame<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Frame")
            .field("time", &self.time)
            .field("targets", self.targets)
            .field("sensors", self.sensors)
            .field("angles", self.angles)
            .field("stance", &self.stance)
            .field("gait", &self.gait)
            .finish_non_exhaustive()
    }
}

/// A scheduled input resolved against the FMU.
#[derive(Debug, Clone)]
struct ScheduledInput {
    vr: u32,
    integer: bool,
    profile: Profile,
    /// The value last set, to set it again only when it changes.
    last: Option<f64>,
}

/// One CPG FMU instance and one plant, evaluated together.
pub struct CoSimulation {
    instance: Instance,
    plant: Plant,
    ports: CpgPorts,
    config: MasterConfig,
    recorder: MetricsRecorder,
    outputs: [f64; 8],
    stance: [bool; 4],
    schedule: Vec<ScheduledInput>,
    /// Integer (Enumeration) parameters set before every evaluation, after the Real ones.
    integer_parameters: Vec<(u32, i32)>,
}

impl CoSimulation {
    /// Instantiates the FMU (instance `name`) and checks it offers the CPG interface.
    pub fn new(
        fmu: &Arc<Fmu>,
        plant: Plant,
        config: MasterConfig,
        name: &str,
    ) -> Result<CoSimulation, MasterError> {
        if !(config.duration > 0.0 && config.duration.is_finite()) {
            return Err(MasterError::Config(format!(
                "duration must be a positive number of seconds, got {}",
                config.duration
            )));
        }
        let ports = CpgPorts::resolve(fmu.model_description())?;
        let instance = fmu.instantiate(name)?;
        Ok(CoSimulation {
            instance,
            plant,
            ports,
            recorder: MetricsRecorder::new(config.metrics),
            config,
            outputs: [0.0; 8],
            stance: [false; 4],
            schedule: Vec::new(),
            integer_parameters: Vec::new(),
        })
    }

    /// The settings.
    pub fn config(&self) -> &MasterConfig {
        &self.config
    }

    /// Changes the settings (e.g. the duration) for the next evaluations.
    pub fn set_config(&mut self, config: MasterConfig) {
        self.recorder = MetricsRecorder::new(config.metrics);
        self.config = config;
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Drives the FMU's inputs by `schedule` in the next evaluations (an empty one: the start values hold).
    /// Every input is checked first: it must be a Real or Integer (Enumeration) input of the FMU, the profile
    /// within its declared range, and whole numbers for an Integer.
    pub fn set_schedule(&mut self, schedule: &InputSchedule) -> Result<(), MasterError> {
        let md = self.instance.fmu().model_description();
        let inputs: Vec<_> = md
            .model_variables
            .iter()
            .filter(|v| v.causality == Causality::Input)
            .filter(|v| {
                matches!(
                    v.var_type,
                    VariableType::Real | VariableType::Integer | VariableType::Enumeration
                )
            })
            .collect();
        let mut resolved = Vec::with_capacity(schedule.entries().len());
        for (name, profile) in schedule.entries() {
            let Some(var) = inputs.iter().find(|v| &v.name == name) else {
                let valid: Vec<String> = inputs
                    .iter()
                    .map(|v| {
                        let (lo, hi) = (
                            v.min.unwrap_or(f64::NEG_INFINITY),
                            v.max.unwrap_or(f64::INFINITY),
                        );
                        format!("{} [{lo}, {hi}]", v.name)
                    })
                    .collect();
                return Err(MasterError::UnknownInput {
                    name: name.clone(),
                    valid: if valid.is_empty() {
                        "none".into()
                    } else {
                        valid.join(", ")
                    },
                });
            };
            let (lo, hi) = profile.range();
            let (min, max) = (
                var.min.unwrap_or(f64::NEG_INFINITY),
                var.max.unwrap_or(f64::INFINITY),
            );
            if lo < min || hi > max {
                return Err(MasterError::InputProfile {
                    name: name.clone(),
                    problem: format!(
                        "takes values from {lo} to {hi}, outside the range [{min}, {max}] the FMU declares"
                    ),
                });
            }
            let integer = var.var_type != VariableType::Real;
            if integer && !profile.is_integral() {
                return Err(MasterError::InputProfile {
                    name: name.clone(),
                    problem: "has a value that is not a whole number, and the input is an Integer"
                        .into(),
                });
            }
            resolved.push(ScheduledInput {
                vr: var.value_reference,
                integer,
                profile: profile.clone(),
                last: None,
            });
        }
        self.schedule = resolved;
        Ok(())
    }

    /// Sets these Integer or Enumeration parameters (value reference, value; see [`resolve_enumeration`])
    /// before every evaluation from now on, in initialization mode after the Real parameters (e.g. the
    /// gait a CPG starts in).
    pub fn set_integer_parameters(&mut self, values: Vec<(u32, i32)>) {
        self.integer_parameters = values;
    }

    /// Sets the scheduled inputs whose value at `t` differs from the one set last (all of them when `fresh`).
    fn apply_schedule(&mut self, t: f64, fresh: bool) -> Result<(), MasterError> {
        for input in &mut self.schedule {
            let v = if input.integer {
                input.profile.held_at(t)
            } else {
                input.profile.value_at(t)
            };
            if !fresh && input.last == Some(v) {
                continue;
            }
            if input.integer {
                self.instance.set_integer(&[input.vr], &[v as i32])?;
            } else {
                self.instance.set_real(&[input.vr], &[v])?;
            }
            input.last = Some(v);
        }
        Ok(())
    }

    /// Heading, yaw rate, drift and turning radius of the last evaluation (up to its fall, if any).
    pub fn path_metrics(&self) -> PathMetrics {
        self.recorder.path()
    }

    /// Stride period and phase relations the paws made in the last evaluation.
    pub fn contact_phases(&self) -> ContactPhases {
        self.recorder.contact_phases()
    }

    /// Runs one evaluation with the given parameters (value reference, value; see [`resolve_parameters`]).
    pub fn evaluate(&mut self, params: &[(u32, f64)]) -> Result<GaitMetrics, MasterError> {
        self.run(params, None)
    }

    /// Like [`CoSimulation::evaluate`], calling `observer` at every step (for trajectory files).
    pub fn evaluate_observed(
        &mut self,
        params: &[(u32, f64)],
        observer: &mut dyn FnMut(&Frame),
    ) -> Result<GaitMetrics, MasterError> {
        self.run(params, Some(observer))
    }

    fn start_fmu(&mut self, params: &[(u32, f64)]) -> Result<(), MasterError> {
        let inst = &mut self.instance;
        inst.reset()?;
        inst.setup_experiment(None, 0.0, Some(self.config.duration))?;
        inst.enter_initialization_mode()?;
        for (vr, value) in params {
            inst.set_real(&[*vr], &[*value])?;
        }
        for (vr, value) in &self.integer_parameters {
            inst.set_integer(&[*vr], &[*value])?;
        }
        // The inputs' values at t = 0, before initialization ends: the FMU starts with them.
        self.apply_schedule(0.0, true)?;
        self.instance.exit_initialization_mode()?;
        Ok(())
    }

    fn read_targets(&mut self, t: f64, targets: &mut JointTargets) -> Result<(), MasterError> {
        self.instance.get_real(&self.ports.vrs, &mut self.outputs)?;
        for (i, v) in self.outputs.iter().enumerate() {
            if !v.is_finite() {
                return Err(MasterError::NonFiniteOutput {
                    name: JOINT_OUTPUTS[i],
                    value: *v,
                    time: t,
                });
            }
            let (factor, offset) = self.ports.to_rad[i];
            let rad = factor * v + offset;
            if i < 4 {
                targets.hip[i] = rad;
            } else {
                targets.knee[i - 4] = rad;
            }
        }
        Ok(())
    }

    fn run(
        &mut self,
        params: &[(u32, f64)],
        mut observer: Option<&mut dyn FnMut(&Frame)>,
    ) -> Result<GaitMetrics, MasterError> {
        self.start_fmu(params)?;
        self.plant.reset();
        self.recorder.reset();
        let dt = self.plant.config().dt;
        let steps = (self.config.duration / dt).round() as u64;
        let mut targets = JointTargets {
            abductor: [0.0; LEGS.len()],
            ..JointTargets::default()
        };
        for k in 0..=steps {
            let t = k as f64 * dt;
            if self.recorder.is_due(k, dt) && self.recorder.record(&self.plant.sense()).is_some() {
                break;
            }
            if k == steps {
                break;
            }
            if !self.schedule.is_empty() {
                self.apply_schedule(t, false)?;
            }
            self.read_targets(t, &mut targets)?;
            if let Some(obs) = observer.as_deref_mut() {
                // The stance outputs are read only for an observer: evaluations do not need them.
                let stance = match self.ports.stance_vrs {
                    Some(vrs) => {
                        self.instance.get_boolean(&vrs, &mut self.stance)?;
                        Some(&self.stance)
                    }
                    None => None,
                };
                let gait = match self.ports.gait_vr {
                    Some(vr) => {
                        let mut g = [0];
                        self.instance.get_integer(&[vr], &mut g)?;
                        Some(g[0])
                    }
                    None => None,
                };
                let (sensors, angles) = (self.plant.sense(), self.plant.joint_angles());
                obs(&Frame {
                    time: t,
                    targets: &targets,
                    sensors: &sensors,
                    angles: &angles,
                    stance,
                    gait,
                    plant: &self.plant,
                });
            }
            self.plant.set_targets(&targets)?;
            self.plant.step()?;
            self.instance.do_step(t, dt)?;
        }
        Ok(self.recorder.finish())
    }
}
