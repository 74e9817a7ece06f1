//! The vocabulary of a model's variable table: types, causality, units, enumerations, and the static
//! description of an FMU ([`ModelInfo`]) that `modelDescription.xml` is generated from.
//!
//! A model states every variable once, in a `const` table; the export layer renders the XML from it, checks
//! every `fmi2Set*` against it (type, causality, variability, the state, min/max, finiteness), and reads start
//! values back through it, so the XML and the binary cannot disagree.

/// FMI type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// `fmi2Real`.
    Real,
    /// `fmi2Integer`.
    Integer,
    /// `fmi2Boolean`.
    Boolean,
    /// An `Enumeration` of the type with this index in [`ModelInfo::enumerations`] (read and written as
    /// `fmi2Integer`).
    Enumeration(usize),
}

impl VarType {
    /// Whether `fmi2GetInteger`/`fmi2SetInteger` address this type.
    pub fn is_integer_like(self) -> bool {
        matches!(self, VarType::Integer | VarType::Enumeration(_))
    }

    /// The C function family name ("Real", "Integer", "Boolean").
    pub fn family(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer | VarType::Enumeration(_) => "Integer",
            VarType::Boolean => "Boolean",
        }
    }
}

/// Role of a variable (FMI causality plus variability).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A parameter the master may change between communication steps (`causality="parameter"
    /// variability="tunable"`).
    Tunable,
    /// A parameter fixed after initialization (`causality="parameter" variability="fixed"`).
    Fixed,
    /// An input (`causality="input"`, continuous for Reals, discrete otherwise): set any time before a step.
    Input,
    /// A computed output (`causality="output"`, continuous for Reals, discrete otherwise).
    Output,
}

/// One row of a variable table. `Q` is the model's own name for what the variable is (the model maps value
/// references to its data through it; the layer never looks at it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable<Q> {
    /// Name in `modelDescription.xml`.
    pub name: &'static str,
    /// Value reference (unique within its type family).
    pub vr: u32,
    /// FMI type.
    pub ty: VarType,
    /// Role.
    pub kind: Kind,
    /// What it is, for the model.
    pub quantity: Q,
    /// Declared unit (a name from [`ModelInfo::units`]), if any.
    pub unit: Option<&'static str>,
    /// Start value of parameters and inputs (Booleans: 0 or 1; enumerations: the item's value).
    pub start: Option<f64>,
    /// Lower bound.
    pub min: Option<f64>,
    /// Upper bound.
    pub max: Option<f64>,
    /// Human-readable description.
    pub description: &'static str,
}

impl<Q> Variable<Q> {
    /// The allowed range, unbounded where no bound is declared.
    pub fn range(&self) -> (f64, f64) {
        (
            self.min.unwrap_or(f64::NEG_INFINITY),
            self.max.unwrap_or(f64::INFINITY),
        )
    }
}

/// A unit definition: exponents of the SI base units (plus rad), and `value_in_base = factor * value +
/// offset`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitDef {
    /// Unit name as used in `unit="..."`.
    pub name: &'static str,
    /// Exponents of kg, m, s, A, K, mol, cd, rad.
    pub exponents: [i32; 8],
    /// Factor to the base unit.
    pub factor: f64,
    /// Offset to the base unit.
    pub offset: f64,
}

/// Names of the base units in [`UnitDef::exponents`] order, as FMI 2.0 spells the attributes.
pub const BASE_UNITS: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];

impl UnitDef {
    /// A unit from its base-unit exponents (kg, m, s, A, K, mol, cd, rad) and factor.
    pub const fn new(name: &'static str, exponents: [i32; 8], factor: f64) -> Self {
        UnitDef {
            name,
            exponents,
            factor,
            offset: 0.0,
        }
    }
}

/// An enumeration type (`TypeDefinitions/SimpleType/Enumeration`): items with their values, 1-based.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnumType {
    /// The type's name (`declaredType` of its variables).
    pub name: &'static str,
    /// Description of the type.
    pub description: &'static str,
    /// `(name, description)` of the items; the item at index `i` has value `i + 1`.
    pub items: &'static [(&'static str, &'static str)],
}

/// The default experiment an FMU declares.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefaultExperiment {
    /// Start time (s).
    pub start_time: f64,
    /// Stop time (s).
    pub stop_time: f64,
    /// Communication step (s).
    pub step_size: f64,
}

/// Log categories every FMU of this layer understands in `fmi2SetDebugLogging`.
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    (
        "logStatusError",
        "Calls that fail: wrong state, bad arguments, values out of range (always logged)",
    ),
    ("logStatusWarning", "Calls that succeed with a warning"),
    ("logCalls", "Every fmi2 function call with its arguments"),
];

/// Everything static about an FMU: what `modelDescription.xml` says, in Rust.
#[derive(Debug, Clone, Copy)]
pub struct ModelInfo<Q: 'static> {
    /// `modelName`.
    pub model_name: &'static str,
    /// `modelIdentifier`: the binary is `binaries/linux64/<identifier>.so`.
    pub model_identifier: &'static str,
    /// `description`.
    pub description: &'static str,
    /// `generationTool`.
    pub generation_tool: &'static str,
    /// `version` of the model.
    pub version: &'static str,
    /// The variable table, in `ModelVariables` order (ModelStructure indices are positions + 1).
    pub variables: &'static [Variable<Q>],
    /// Every unit the variables use.
    pub units: &'static [UnitDef],
    /// Enumeration types.
    pub enumerations: &'static [EnumType],
    /// The default experiment.
    pub default_experiment: DefaultExperiment,
    /// Whether `fmi2GetFMUstate`/`fmi2SetFMUstate`/`fmi2FreeFMUstate` work (`canGetAndSetFMUstate`).
    pub can_get_and_set_state: bool,
    /// Whether FMU states serialize (`canSerializeFMUstate`).
    pub can_serialize_state: bool,
    /// Name of the fixed Real parameter that bounds the internal steps of one `fmi2DoStep` (see
    /// [`crate::Model::internal_steps`]).
    pub max_steps_parameter: &'static str,
    /// Whether an output may change with an input within the same communication point (direct
    /// feedthrough). When false, `ModelStructure/Outputs` says `dependencies=""` for every output, so a
    /// master may close a loop through this FMU without an algebraic loop (a plant whose outputs are
    /// its state, say). When true nothing is declared, which by FMI 2.0 means "depends on every input".
    pub outputs_depend_on_inputs: bool,
}

impl<Q> ModelInfo<Q> {
    /// The variable with this value reference in the type family of `ty`.
    pub fn lookup(&self, vr: u32, family: VarType) -> Option<&'static Variable<Q>> {
        self.variables
            .iter()
            .find(|v| v.vr == vr && v.ty.family() == family.family())
    }

    /// The settable (non-output) variable of this name.
    pub fn parameter(&self, name: &str) -> Option<&'static Variable<Q>> {
        self.variables
            .iter()
            .find(|v| v.name == name && v.kind != Kind::Output)
    }
}

/// Checks a value for `fmi2Set*` against the variable's causality, variability, the state (`initializing`:
/// before `fmi2ExitInitializationMode`) and range. The messages name the variable.
pub fn check_set<Q>(var: &Variable<Q>, value: f64, initializing: bool) -> Result<(), String> {
    match var.kind {
        Kind::Output => {
            return Err(format!(
                "{} is an output: it cannot be set (only parameters and inputs can)",
                var.name
            ));
        }
        Kind::Fixed if !initializing => {
            return Err(format!(
                "{} is a fixed parameter: set it before fmi2ExitInitializationMode",
                var.name
            ));
        }
        _ => {}
    }
    let (min, max) = var.range();
    if !(value.is_finite() && value >= min && value <= max) {
        let what = if value.is_finite() {
            ""
        } else {
            "not a finite number, "
        };
        return Err(format!(
            "{} = {value} is {what}outside its range [{min}, {max}]{}",
            var.name,
            var.unit.map(|u| format!(" {u}")).unwrap_or_default()
        ));
    }
    Ok(())
}

/// Checks a table: unique value references per type family and names, starts within min/max, every unit
/// and enumeration defined. For unit tests of each model.
pub fn check_table<Q>(info: &ModelInfo<Q>) -> Result<(), String> {
    let vars = info.variables;
    for (i, a) in vars.iter().enumerate() {
        for b in &vars[i + 1..] {
            if a.name == b.name {
                return Err(format!("two variables are named {}", a.name));
            }
            if a.vr == b.vr && a.ty.family() == b.ty.family() {
                return Err(format!(
                    "{} and {} share value reference {}",
                    a.name, b.name, a.vr
                ));
            }
        }
        if let Some(u) = a.unit
            && !info.units.iter().any(|d| d.name == u)
        {
            return Err(format!("{}: unit {u} is not defined", a.name));
        }
        if let VarType::Enumeration(t) = a.ty
            && t >= info.enumerations.len()
        {
            return Err(format!("{}: enumeration type {t} is not defined", a.name));
        }
        if a.kind != Kind::Output {
            let Some(s) = a.start else {
                return Err(format!("{} has no start value", a.name));
            };
            let (lo, hi) = a.range();
            if !(lo <= s && s <= hi) {
                return Err(format!("{}: start {s} is outside [{lo}, {hi}]", a.name));
            }
        }
    }
    match info.parameter(info.max_steps_parameter) {
        Some(v) if v.kind == Kind::Fixed && v.ty == VarType::Real => Ok(()),
        _ => Err(format!(
            "the step bound parameter {} must be a fixed Real parameter",
            info.max_steps_parameter
        )),
    }
}
