//! `modelDescription.xml` (FMI 2.0) parsed with quick-xml into plain typed structs.

use quick_xml::events::{BytesStart, Event};

use super::FmiError;
use xml_bounds::line_column;

/// The parsed content of an FMI 2.0 `modelDescription.xml`.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    /// `fmiVersion` (always "2.0" after a successful parse).
    pub fmi_version: String,
    /// `modelName`.
    pub model_name: String,
    /// `guid`: passed to `fmi2Instantiate`, which checks it against the binary.
    pub guid: String,
    /// `description`.
    pub description: Option<String>,
    /// `author`.
    pub author: Option<String>,
    /// `version` (of the model).
    pub version: Option<String>,
    /// `generationTool`.
    pub generation_tool: Option<String>,
    /// `generationDateAndTime`.
    pub generation_date_and_time: Option<String>,
    /// `variableNamingConvention` ("flat" or "structured"; `None` = flat).
    pub variable_naming_convention: Option<String>,
    /// `numberOfEventIndicators` (0 when absent).
    pub number_of_event_indicators: u32,
    /// The `<CoSimulation>` element, if any.
    pub co_simulation: Option<CoSimulation>,
    /// Whether a `<ModelExchange>` element is present.
    pub model_exchange: bool,
    /// `<UnitDefinitions>`.
    pub unit_definitions: Vec<Unit>,
    /// `<TypeDefinitions>`.
    pub type_definitions: Vec<SimpleType>,
    /// `<LogCategories>`.
    pub log_categories: Vec<LogCategory>,
    /// `<DefaultExperiment>`.
    pub default_experiment: Option<DefaultExperiment>,
    /// `<ModelVariables>`, in document order (ModelStructure indices are 1-based positions in it).
    pub model_variables: Vec<ScalarVariable>,
    /// `<ModelStructure>`.
    pub model_structure: ModelStructure,
}

/// Capabilities from the `<CoSimulation>` element.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CoSimulation {
    /// `modelIdentifier`: the binary is `binaries/linux64/<modelIdentifier>.so`.
    pub model_identifier: String,
    /// `needsExecutionTool`.
    pub needs_execution_tool: bool,
    /// `canHandleVariableCommunicationStepSize`.
    pub can_handle_variable_step: bool,
    /// `canInterpolateInputs`.
    pub can_interpolate_inputs: bool,
    /// `maxOutputDerivativeOrder`.
    pub max_output_derivative_order: u32,
    /// `canRunAsynchronuously` (sic, as spelled by the standard).
    pub can_run_asynchronously: bool,
    /// `canBeInstantiatedOnlyOncePerProcess`.
    pub can_be_instantiated_only_once_per_process: bool,
    /// `canNotUseMemoryManagementFunctions`.
    pub can_not_use_memory_management_functions: bool,
    /// `canGetAndSetFMUstate`.
    pub can_get_and_set_state: bool,
    /// `canSerializeFMUstate`.
    pub can_serialize: bool,
    /// `providesDirectionalDerivative`.
    pub provides_directional_derivative: bool,
}

/// Exponents of the SI base units plus factor and offset: `value_SI = factor * value + offset`.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseUnit {
    /// Exponent of kilogram.
    pub kg: i32,
    /// Exponent of metre.
    pub m: i32,
    /// Exponent of second.
    pub s: i32,
    /// Exponent of ampere.
    pub a: i32,
    /// Exponent of kelvin.
    pub k: i32,
    /// Exponent of mole.
    pub mol: i32,
    /// Exponent of candela.
    pub cd: i32,
    /// Exponent of radian.
    pub rad: i32,
    /// Factor to SI (default 1).
    pub factor: f64,
    /// Offset to SI (default 0).
    pub offset: f64,
}

impl BaseUnit {
    /// Whether `value_SI = factor * value + offset` converts both ways: `Err` says what is wrong when the
    /// factor is zero or not finite, or the offset is not finite.
    pub fn check_conversion(&self) -> Result<(), String> {
        if !(self.factor.is_finite() && self.factor != 0.0) {
            return Err(format!(
                "factor = {} is not a finite, non-zero number, so values in this unit cannot be converted to SI and back (value_SI = factor * value + offset); fix the factor",
                self.factor
            ));
        }
        if !self.offset.is_finite() {
            return Err(format!(
                "offset = {} is not a finite number (value_SI = factor * value + offset); fix the offset",
                self.offset
            ));
        }
        Ok(())
    }
}

/// One `<Unit>` of `<UnitDefinitions>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// The unit's name, as used in `unit` attributes.
    pub name: String,
    /// Its relation to SI, if given.
    pub base_unit: Option<BaseUnit>,
}

/// One `<SimpleType>` of `<TypeDefinitions>`.
#[derive(Debug, Clone, PartialEq)]
pub struct SimpleType {
    /// Its name, as used in `declaredType`.
    pub name: String,
    /// `description`.
    pub description: Option<String>,
    /// Real, Integer, Boolean, String or Enumeration.
    pub var_type: VariableType,
    /// `unit` (Real only).
    pub unit: Option<String>,
    /// `min`.
    pub min: Option<f64>,
    /// `max`.
    pub max: Option<f64>,
    /// The `<Item>`s of an Enumeration type, in document order (empty for the other types).
    pub items: Vec<EnumerationItem>,
}

/// One `<Item>` of an Enumeration `<SimpleType>`: a name for an Integer value.
#[derive(Debug, Clone, PartialEq)]
pub struct EnumerationItem {
    /// `name`.
    pub name: String,
    /// `value`.
    pub value: i32,
    /// `description`.
    pub description: Option<String>,
}

/// One `<Category>` of `<LogCategories>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogCategory {
    /// Category name.
    pub name: String,
    /// `description`.
    pub description: Option<String>,
}

/// `<DefaultExperiment>`.
#[derive(Debug, Clone, PartialEq)]
pub struct DefaultExperiment {
    /// `startTime`.
    pub start_time: Option<f64>,
    /// `stopTime`.
    pub stop_time: Option<f64>,
    /// `tolerance`.
    pub tolerance: Option<f64>,
    /// `stepSize`.
    pub step_size: Option<f64>,
}

impl DefaultExperiment {
    /// Whether the experiment is possible: finite times with the stop after the start (0 when absent), a
    /// positive finite tolerance and step size; `Err` says what is wrong.
    pub fn check(&self) -> Result<(), String> {
        for (key, value) in [
            ("startTime", self.start_time),
            ("stopTime", self.stop_time),
            ("tolerance", self.tolerance),
            ("stepSize", self.step_size),
        ] {
            if let Some(v) = value.filter(|v| !v.is_finite()) {
                return Err(format!("{key} = {v} is not a finite number"));
            }
        }
        if let Some(stop) = self.stop_time {
            let start = self.start_time.unwrap_or(0.0);
            if stop <= start {
                return Err(format!(
                    "stopTime = {stop} s is not after startTime = {start} s{}: an experiment must stop after it starts",
                    if self.start_time.is_none() {
                        " (its value when absent)"
                    } else {
                        ""
                    }
                ));
            }
        }
        for (key, value) in [("tolerance", self.tolerance), ("stepSize", self.step_size)] {
            if let Some(v) = value.filter(|v| *v <= 0.0) {
                return Err(format!("{key} = {v} is not positive"));
            }
        }
        Ok(())
    }
}

/// The type element of a ScalarVariable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VariableType {
    /// `<Real>`: fmi2GetReal/fmi2SetReal.
    Real,
    /// `<Integer>`: fmi2GetInteger/fmi2SetInteger.
    Integer,
    /// `<Boolean>`: fmi2GetBoolean/fmi2SetBoolean.
    Boolean,
    /// `<String>`: fmi2GetString/fmi2SetString.
    String,
    /// `<Enumeration>`: accessed with the Integer functions.
    Enumeration,
}

impl VariableType {
    /// The element name ("Real", ...).
    pub fn as_str(self) -> &'static str {
        match self {
            VariableType::Real => "Real",
            VariableType::Integer => "Integer",
            VariableType::Boolean => "Boolean",
            VariableType::String => "String",
            VariableType::Enumeration => "Enumeration",
        }
    }
}

/// A `start` attribute, typed after the variable.
#[derive(Debug, Clone, PartialEq)]
pub enum StartValue {
    /// Real start.
    Real(f64),
    /// Integer or Enumeration start.
    Integer(i32),
    /// Boolean start.
    Boolean(bool),
    /// String start.
    String(String),
}

/// `causality` of a ScalarVariable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// `parameter`.
    Parameter,
    /// `calculatedParameter`.
    CalculatedParameter,
    /// `input`.
    Input,
    /// `output`.
    Output,
    /// `local` (the default).
    Local,
    /// `independent`.
    Independent,
}

impl Causality {
    /// The attribute value ("parameter", ...).
    pub fn as_str(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
        }
    }
}

/// `variability` of a ScalarVariable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    /// `constant`.
    Constant,
    /// `fixed`.
    Fixed,
    /// `tunable`.
    Tunable,
    /// `discrete`.
    Discrete,
    /// `continuous` (the default).
    Continuous,
}

/// `initial` of a ScalarVariable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initial {
    /// `exact`.
    Exact,
    /// `approx`.
    Approx,
    /// `calculated`.
    Calculated,
}

/// One `<ScalarVariable>`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarVariable {
    /// `name` (unique).
    pub name: String,
    /// `valueReference`.
    pub value_reference: u32,
    /// `description`.
    pub description: Option<String>,
    /// `causality` (default local).
    pub causality: Causality,
    /// `variability` (default continuous).
    pub variability: Variability,
    /// `initial` as declared (`None` when the attribute is absent).
    pub initial: Option<Initial>,
    /// Which type element the variable has.
    pub var_type: VariableType,
    /// `start`, typed.
    pub start: Option<StartValue>,
    /// `min` (Real, Integer, Enumeration).
    pub min: Option<f64>,
    /// `max` (Real, Integer, Enumeration).
    pub max: Option<f64>,
    /// `nominal` (Real).
    pub nominal: Option<f64>,
    /// `unit` (Real).
    pub unit: Option<String>,
    /// `displayUnit` (Real).
    pub display_unit: Option<String>,
    /// `declaredType`.
    pub declared_type: Option<String>,
    /// `derivative`: 1-based index of the state this is the derivative of.
    pub derivative: Option<usize>,
}

/// One `<Unknown>` of `<ModelStructure>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unknown {
    /// 1-based index into `model_variables`.
    pub index: usize,
    /// `dependencies` (1-based indices); `None` = attribute absent (depends on everything).
    pub dependencies: Option<Vec<usize>>,
    /// `dependenciesKind`, one per dependency.
    pub dependencies_kind: Option<Vec<String>>,
}

/// `<ModelStructure>`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ModelStructure {
    /// `<Outputs>`.
    pub outputs: Vec<Unknown>,
    /// `<Derivatives>`.
    pub derivatives: Vec<Unknown>,
    /// `<InitialUnknowns>`.
    pub initial_unknowns: Vec<Unknown>,
}

impl ModelDescription {
    /// Parses and checks an FMI 2.0 `modelDescription.xml`, after the bounds of [`xml_bounds::check`]
    /// (nesting depth, attributes per element), in time linear in its length.
    pub fn parse(xml: &str) -> Result<ModelDescription, FmiError> {
        xml_bounds::check(xml).map_err(|e| {
            let (line, column) = e.position();
            match e {
                xml_bounds::BoundError::Malformed { message, .. } => FmiError::MalformedXml {
                    line,
                    column,
                    message,
                },
                bound => FmiError::XmlBound {
                    line,
                    column,
                    problem: bound.to_string(),
                },
            }
        })?;
        Parser::default().run(xml)
    }

    /// The variable with this name.
    pub fn variable(&self, name: &str) -> Option<&ScalarVariable> {
        self.model_variables.iter().find(|v| v.name == name)
    }

    /// The variable with this name, or [`FmiError::UnknownVariable`] listing similar names.
    pub fn require_variable(&self, name: &str) -> Result<&ScalarVariable, FmiError> {
        self.variable(name)
            .ok_or_else(|| FmiError::UnknownVariable {
                name: name.to_string(),
                close: self.close_names(name),
            })
    }

    /// Up to five variable names close to `name` (edit distance or case-insensitive substring); none for a
    /// name longer than 256 characters.
    pub fn close_names(&self, name: &str) -> Vec<String> {
        if name.chars().count() > SUGGEST_MAX_CHARS {
            return vec![];
        }
        let lower = name.to_lowercase();
        let limit = (name.chars().count() / 3).max(2);
        let mut scored: Vec<(usize, &str)> = self
            .model_variables
            .iter()
            .filter_map(|v| {
                let d = edit_distance(&lower, &v.name.to_lowercase());
                let other = v.name.to_lowercase();
                let contains = lower.len().min(other.len()) >= 3
                    && (other.contains(&lower) || lower.contains(&other));
                (d <= limit || contains).then_some((d, v.name.as_str()))
            })
            .collect();
        scored.sort();
        scored
            .into_iter()
            .take(5)
            .map(|(_, n)| n.to_string())
            .collect()
    }

    /// The `n` variable names nearest to `name` by edit distance (ignoring case), however far: for
    /// messages when [`ModelDescription::close_names`] finds none. None for a name longer than
    /// 256 characters.
    pub fn nearest_names(&self, name: &str, n: usize) -> Vec<String> {
        if name.chars().count() > SUGGEST_MAX_CHARS {
            return vec![];
        }
        let lower = name.to_lowercase();
        let mut scored: Vec<(usize, &str)> = self
            .model_variables
            .iter()
            .map(|v| {
                (
                    edit_distance(&lower, &v.name.to_lowercase()),
                    v.name.as_str(),
                )
            })
            .collect();
        scored.sort();
        scored
            .into_iter()
            .take(n)
            .map(|(_, n)| n.to_string())
            .collect()
    }

    /// The items of an Enumeration variable's `declaredType` (empty for other variables, or a type without
    /// items).
    pub fn enumeration_items(&self, var: &ScalarVariable) -> &[EnumerationItem] {
        var.declared_type
            .as_deref()
            .and_then(|d| self.type_definitions.iter().find(|t| t.name == d))
            .filter(|t| t.var_type == VariableType::Enumeration)
            .map_or(&[], |t| t.items.as_slice())
    }

    /// The unit of a variable: its own `unit`, else that of its `declaredType`.
    pub fn unit_of<'a>(&'a self, var: &'a ScalarVariable) -> Option<&'a str> {
        var.unit.as_deref().or_else(|| {
            let declared = var.declared_type.as_deref()?;
            self.type_definitions
                .iter()
                .find(|t| t.name == declared)
                .and_then(|t| t.unit.as_deref())
        })
    }

    /// `(factor, offset)` such that `value_SI = factor * value + offset`, from UnitDefinitions.
    /// A Real variable without unit gives `(1, 0)`; a unit not defined, or defined without BaseUnit, is an
    /// error.
    pub fn si_factor(&self, var: &ScalarVariable) -> Result<(f64, f64), FmiError> {
        if var.var_type != VariableType::Real {
            return Err(FmiError::WrongType {
                name: var.name.clone(),
                expected: "Real",
                found: var.var_type.as_str(),
            });
        }
        let Some(unit) = self.unit_of(var) else {
            return Ok((1.0, 0.0));
        };
        let def = self
            .unit_definitions
            .iter()
            .find(|u| u.name == unit)
            .ok_or_else(|| FmiError::UnitNotConvertible {
                name: var.name.clone(),
                unit: unit.to_string(),
                problem: "is not defined in <UnitDefinitions>",
            })?;
        let base = def
            .base_unit
            .as_ref()
            .ok_or_else(|| FmiError::UnitNotConvertible {
                name: var.name.clone(),
                unit: unit.to_string(),
                problem: "has no <BaseUnit>, so its relation to SI is unknown",
            })?;
        Ok((base.factor, base.offset))
    }
}

/// Names longer than this get no suggestions: the edit distance costs the product of the two lengths, and a
/// name in a hostile file can be megabytes long.
const SUGGEST_MAX_CHARS: usize = 256;

/// Levenshtein distance on chars.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The attributes of one element, unescaped.
struct Attrs {
    element: String,
    list: Vec<(String, String)>,
}

impl Attrs {
    fn read(e: &BytesStart<'_>, xml: &str, pos: usize) -> Result<Attrs, FmiError> {
        let element = String::from_utf8_lossy(e.name().as_ref()).into_owned();
        let mut list = Vec::new();
        for attr in e.attributes() {
            let attr = attr.map_err(|err| malformed(xml, pos, err.to_string()))?;
            let key = String::from_utf8_lossy(attr.key.as_ref()).into_owned();
            let value = attr
                .unescape_value()
                .map_err(|err| malformed(xml, pos, err.to_string()))?
                .into_owned();
            list.push((key, value));
        }
        Ok(Attrs { element, list })
    }

    fn get(&self, key: &str) -> Option<&str> {
        self.list
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    fn string(&self, key: &str) -> Option<String> {
        self.get(key).map(str::to_string)
    }

    fn required(&self, key: &str) -> Result<String, FmiError> {
        self.string(key).ok_or_else(|| {
            FmiError::InvalidModelDescription(format!(
                "<{}> lacks the required attribute {key}",
                self.element
            ))
        })
    }

    fn invalid(&self, key: &str, value: &str, expected: &str) -> FmiError {
        FmiError::InvalidModelDescription(format!(
            "<{}> attribute {key}=\"{value}\" is not {expected}",
            self.element
        ))
    }

    fn bool(&self, key: &str) -> Result<bool, FmiError> {
        match self.get(key).map(str::trim) {
            None => Ok(false),
            Some("true") | Some("1") => Ok(true),
            Some("false") | Some("0") => Ok(false),
            Some(v) => Err(self.invalid(key, v, "a boolean (true/false)")),
        }
    }

    fn f64(&self, key: &str) -> Result<Option<f64>, FmiError> {
        self.get(key)
            .map(|v| {
                parse_xs_double(v).ok_or_else(|| self.invalid(key, v, "a floating-point number"))
            })
            .transpose()
    }

    fn parse<T: std::str::FromStr>(&self, key: &str, what: &str) -> Result<Option<T>, FmiError> {
        self.get(key)
            .map(|v| {
                v.trim()
                    .parse::<T>()
                    .map_err(|_| self.invalid(key, v, what))
            })
            .transpose()
    }

    fn indices(&self, key: &str) -> Result<Option<Vec<usize>>, FmiError> {
        self.get(key)
            .map(|v| {
                v.split_whitespace()
                    .map(|s| {
                        s.parse::<usize>()
                            .map_err(|_| self.invalid(key, v, "a list of variable indices"))
                    })
                    .collect()
            })
            .transpose()
    }
}

/// xs:double, including INF/-INF/NaN spellings.
fn parse_xs_double(v: &str) -> Option<f64> {
    match v.trim() {
        "INF" => Some(f64::INFINITY),
        "-INF" => Some(f64::NEG_INFINITY),
        "NaN" => Some(f64::NAN),
        s => s.parse::<f64>().ok(),
    }
}

fn malformed(xml: &str, pos: usize, message: String) -> FmiError {
    let (line, column) = line_column(xml, pos);
    FmiError::MalformedXml {
        line,
        column,
        message,
    }
}

/// The longest parent path [`Parser::open`] matches (`fmiModelDescription/TypeDefinitions/SimpleType/
/// Enumeration`, whose `<Item>`s it reads): the elements it reads are at most this many levels below the root.
const READ_DEPTH: usize = 4;

#[derive(Default)]
struct Parser {
    md: Option<ModelDescription>,
    /// The open elements, down to one level below [`READ_DEPTH`].
    stack: Vec<String>,
    /// Open elements below those, which nothing reads.
    skipped: usize,
    /// The variable being read (between <ScalarVariable> and its end).
    var: Option<(Attrs, Option<ScalarVariable>)>,
    /// The SimpleType being read.
    simple_type: Option<(String, Option<String>)>,
}

impl Parser {
    fn run(mut self, xml: &str) -> Result<ModelDescription, FmiError> {
        let mut reader = quick_xml::Reader::from_str(xml);
        let config = reader.config_mut();
        config.trim_text(true);
        config.check_end_names = true;
        loop {
            let pos = reader.buffer_position() as usize;
            let event = reader
                .read_event()
                .map_err(|err| malformed(xml, reader.error_position() as usize, err.to_string()))?;
            // Elements deeper than any the parser reads (inside VendorAnnotations, say) are only counted, so
            // an element costs the same at any depth.
            let deep = self.stack.len() > READ_DEPTH;
            match event {
                Event::Start(_) if deep => self.skipped += 1,
                Event::Empty(_) if deep => {}
                Event::End(_) if self.skipped > 0 => self.skipped -= 1,
                Event::Start(e) => {
                    let attrs = Attrs::read(&e, xml, pos)?;
                    self.open(attrs)?;
                }
                Event::Empty(e) => {
                    let attrs = Attrs::read(&e, xml, pos)?;
                    let name = attrs.element.clone();
                    self.open(attrs)?;
                    self.close(&name)?;
                }
                Event::End(e) => {
                    let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                    self.close(&name)?;
                }
                Event::Eof => break,
                _ => {}
            }
        }
        let md = self.md.ok_or_else(|| {
            FmiError::InvalidModelDescription(
                "no <fmiModelDescription> root element: this is not an FMI model description"
                    .to_string(),
            )
        })?;
        validate(&md)?;
        Ok(md)
    }

    fn path_is(&self, expected: &[&str]) -> bool {
        self.stack.len() == expected.len() && self.stack.iter().zip(expected).all(|(a, b)| a == b)
    }

    fn md(&mut self) -> &mut ModelDescription {
        self.md
            .as_mut()
            .expect("root element parsed before children")
    }

    fn open(&mut self, a: Attrs) -> Result<(), FmiError> {
        let name = a.element.clone();
        if self.stack.is_empty() {
            if name != "fmiModelDescription" {
                return Err(FmiError::InvalidModelDescription(format!(
                    "root element is <{name}>, expected <fmiModelDescription>"
                )));
            }
            let fmi_version = a.required("fmiVersion")?;
            if fmi_version.trim() != "2.0" {
                return Err(FmiError::UnsupportedVersion { found: fmi_version });
            }
            self.md = Some(ModelDescription {
                fmi_version,
                model_name: a.required("modelName")?,
                guid: a.required("guid")?,
                description: a.string("description"),
                author: a.string("author"),
                version: a.string("version"),
                generation_tool: a.string("generationTool"),
                generation_date_and_time: a.string("generationDateAndTime"),
                variable_naming_convention: a.string("variableNamingConvention"),
                number_of_event_indicators: a
                    .parse("numberOfEventIndicators", "a non-negative integer")?
                    .unwrap_or(0),
                co_simulation: None,
                model_exchange: false,
                unit_definitions: Vec::new(),
                type_definitions: Vec::new(),
                log_categories: Vec::new(),
                default_experiment: None,
                model_variables: Vec::new(),
                model_structure: ModelStructure::default(),
            });
            self.stack.push(name);
            return Ok(());
        }
        let stack = self.stack.clone();
        let parent: Vec<&str> = stack.iter().map(String::as_str).collect();
        match (parent.as_slice(), name.as_str()) {
            (["fmiModelDescription"], "CoSimulation") => {
                let cs = CoSimulation {
                    model_identifier: a.required("modelIdentifier")?,
                    needs_execution_tool: a.bool("needsExecutionTool")?,
                    can_handle_variable_step: a.bool("canHandleVariableCommunicationStepSize")?,
                    can_interpolate_inputs: a.bool("canInterpolateInputs")?,
                    max_output_derivative_order: a
                        .parse("maxOutputDerivativeOrder", "a non-negative integer")?
                        .unwrap_or(0),
                    can_run_asynchronously: a.bool("canRunAsynchronuously")?,
                    can_be_instantiated_only_once_per_process: a
                        .bool("canBeInstantiatedOnlyOncePerProcess")?,
                    can_not_use_memory_management_functions: a
                        .bool("canNotUseMemoryManagementFunctions")?,
                    can_get_and_set_state: a.bool("canGetAndSetFMUstate")?,
                    can_serialize: a.bool("canSerializeFMUstate")?,
                    provides_directional_derivative: a.bool("providesDirectionalDerivative")?,
                };
                let id = &cs.model_identifier;
                if id.is_empty() || id.contains(['/', '\\']) || id.contains("..") {
                    return Err(a.invalid("modelIdentifier", id, "a plain file name"));
                }
                self.md().co_simulation = Some(cs);
            }
            (["fmiModelDescription"], "ModelExchange") => self.md().model_exchange = true,
            (["fmiModelDescription", "UnitDefinitions"], "Unit") => {
                let unit = Unit {
                    name: a.required("name")?,
                    base_unit: None,
                };
                self.md().unit_definitions.push(unit);
            }
            (["fmiModelDescription", "UnitDefinitions", "Unit"], "BaseUnit") => {
                let int = |k: &str| -> Result<i32, FmiError> {
                    Ok(a.parse(k, "an integer exponent")?.unwrap_or(0))
                };
                let base = BaseUnit {
                    kg: int("kg")?,
                    m: int("m")?,
                    s: int("s")?,
                    a: int("A")?,
                    k: int("K")?,
                    mol: int("mol")?,
                    cd: int("cd")?,
                    rad: int("rad")?,
                    factor: a.f64("factor")?.unwrap_or(1.0),
                    offset: a.f64("offset")?.unwrap_or(0.0),
                };
                if let Some(u) = self.md().unit_definitions.last_mut() {
                    base.check_conversion().map_err(|problem| {
                        FmiError::InvalidModelDescription(format!(
                            "<BaseUnit> of unit '{}': {problem}",
                            u.name
                        ))
                    })?;
                    u.base_unit = Some(base);
                }
            }
            (["fmiModelDescription", "TypeDefinitions"], "SimpleType") => {
                self.simple_type = Some((a.required("name")?, a.string("description")));
            }
            (["fmiModelDescription", "TypeDefinitions", "SimpleType"], kind) => {
                if let Some(var_type) = type_of(kind) {
                    let (name, description) = self.simple_type.take().unwrap_or_default();
                    let st = SimpleType {
                        name,
                        description,
                        var_type,
                        unit: a.string("unit"),
                        min: a.f64("min")?,
                        max: a.f64("max")?,
                        items: vec![],
                    };
                    self.md().type_definitions.push(st);
                }
            }
            (
                [
                    "fmiModelDescription",
                    "TypeDefinitions",
                    "SimpleType",
                    "Enumeration",
                ],
                "Item",
            ) => {
                let item = EnumerationItem {
                    name: a.required("name")?,
                    value: a.parse("value", "an integer")?.ok_or_else(|| {
                        FmiError::InvalidModelDescription(
                            "an <Item> of an Enumeration has no value attribute".into(),
                        )
                    })?,
                    description: a.string("description"),
                };
                if let Some(t) = self.md().type_definitions.last_mut() {
                    t.items.push(item);
                }
            }
            (["fmiModelDescription", "LogCategories"], "Category") => {
                let cat = LogCategory {
                    name: a.required("name")?,
                    description: a.string("description"),
                };
                self.md().log_categories.push(cat);
            }
            (["fmiModelDescription"], "DefaultExperiment") => {
                let de = DefaultExperiment {
                    start_time: a.f64("startTime")?,
                    stop_time: a.f64("stopTime")?,
                    tolerance: a.f64("tolerance")?,
                    step_size: a.f64("stepSize")?,
                };
                de.check().map_err(|problem| {
                    FmiError::InvalidModelDescription(format!("<DefaultExperiment>: {problem}"))
                })?;
                self.md().default_experiment = Some(de);
            }
            (["fmiModelDescription", "ModelVariables"], "ScalarVariable") => {
                self.var = Some((a, None));
            }
            (["fmiModelDescription", "ModelVariables", "ScalarVariable"], kind) => {
                if let Some(var_type) = type_of(kind) {
                    let Some((sv, slot)) = self.var.as_mut() else {
                        return Ok(());
                    };
                    if slot.is_some() {
                        return Err(FmiError::InvalidModelDescription(format!(
                            "ScalarVariable '{}' has more than one type element",
                            sv.get("name").unwrap_or("?")
                        )));
                    }
                    *slot = Some(scalar_variable(sv, &a, var_type)?);
                }
            }
            (["fmiModelDescription", "ModelStructure", list], "Unknown") => {
                let unknown = Unknown {
                    index: a
                        .parse("index", "a 1-based variable index")?
                        .ok_or_else(|| a.required("index").unwrap_err())?,
                    dependencies: a.indices("dependencies")?,
                    dependencies_kind: a
                        .get("dependenciesKind")
                        .map(|v| v.split_whitespace().map(str::to_string).collect()),
                };
                let list = list.to_string();
                let ms = &mut self.md().model_structure;
                match list.as_str() {
                    "Outputs" => ms.outputs.push(unknown),
                    "Derivatives" => ms.derivatives.push(unknown),
                    "InitialUnknowns" => ms.initial_unknowns.push(unknown),
                    _ => {}
                }
            }
            _ => {}
        }
        self.stack.push(name);
        Ok(())
    }

    fn close(&mut self, name: &str) -> Result<(), FmiError> {
        if self.path_is(&["fmiModelDescription", "ModelVariables", "ScalarVariable"])
            && name == "ScalarVariable"
            && let Some((attrs, var)) = self.var.take()
        {
            let var = var.ok_or_else(|| {
                FmiError::InvalidModelDescription(format!(
                    "ScalarVariable '{}' has no type element (Real, Integer, Boolean, String or Enumeration)",
                    attrs.get("name").unwrap_or("?")
                ))
            })?;
            self.md().model_variables.push(var);
        }
        self.stack.pop();
        Ok(())
    }
}

fn type_of(element: &str) -> Option<VariableType> {
    Some(match element {
        "Real" => VariableType::Real,
        "Integer" => VariableType::Integer,
        "Boolean" => VariableType::Boolean,
        "String" => VariableType::String,
        "Enumeration" => VariableType::Enumeration,
        _ => return None,
    })
}

fn scalar_variable(
    sv: &Attrs,
    t: &Attrs,
    var_type: VariableType,
) -> Result<ScalarVariable, FmiError> {
    let name = sv.required("name")?;
    let value_reference = sv
        .parse::<u32>("valueReference", "an unsigned 32-bit integer")?
        .ok_or_else(|| sv.required("valueReference").unwrap_err())?;
    let causality = match sv.get("causality") {
        None | Some("local") => Causality::Local,
        Some("parameter") => Causality::Parameter,
        Some("calculatedParameter") => Causality::CalculatedParameter,
        Some("input") => Causality::Input,
        Some("output") => Causality::Output,
        Some("independent") => Causality::Independent,
        Some(v) => return Err(sv.invalid("causality", v, "a valid FMI 2.0 causality")),
    };
    let variability = match sv.get("variability") {
        None | Some("continuous") => Variability::Continuous,
        Some("constant") => Variability::Constant,
        Some("fixed") => Variability::Fixed,
        Some("tunable") => Variability::Tunable,
        Some("discrete") => Variability::Discrete,
        Some(v) => return Err(sv.invalid("variability", v, "a valid FMI 2.0 variability")),
    };
    let initial = match sv.get("initial") {
        None => None,
        Some("exact") => Some(Initial::Exact),
        Some("approx") => Some(Initial::Approx),
        Some("calculated") => Some(Initial::Calculated),
        Some(v) => return Err(sv.invalid("initial", v, "exact, approx or calculated")),
    };
    let start = match t.get("start") {
        None => None,
        Some(v) => Some(match var_type {
            VariableType::Real => StartValue::Real(
                parse_xs_double(v)
                    .ok_or_else(|| t.invalid("start", v, "a floating-point number"))?,
            ),
            VariableType::Integer | VariableType::Enumeration => StartValue::Integer(
                v.trim()
                    .parse()
                    .map_err(|_| t.invalid("start", v, "a 32-bit integer"))?,
            ),
            VariableType::Boolean => StartValue::Boolean(t.bool("start")?),
            VariableType::String => StartValue::String(v.to_string()),
        }),
    };
    Ok(ScalarVariable {
        name,
        value_reference,
        description: sv.string("description"),
        causality,
        variability,
        initial,
        var_type,
        start,
        min: t.f64("min")?,
        max: t.f64("max")?,
        nominal: t.f64("nominal")?,
        unit: t.string("unit"),
        display_unit: t.string("displayUnit"),
        declared_type: t.string("declaredType"),
        derivative: t.parse("derivative", "a 1-based variable index")?,
    })
}

/// Checks beyond well-formedness: unique names, ModelStructure indices in range.
fn validate(md: &ModelDescription) -> Result<(), FmiError> {
    let mut names: Vec<&str> = md.model_variables.iter().map(|v| v.name.as_str()).collect();
    names.sort_unstable();
    if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
        return Err(FmiError::InvalidModelDescription(format!(
            "two ScalarVariables are named '{}'; names must be unique",
            w[0]
        )));
    }
    let n = md.model_variables.len();
    let ms = &md.model_structure;
    for (list, unknowns) in [
        ("Outputs", &ms.outputs),
        ("Derivatives", &ms.derivatives),
        ("InitialUnknowns", &ms.initial_unknowns),
    ] {
        for u in unknowns {
            let deps = u.dependencies.iter().flatten();
            if let Some(bad) = std::iter::once(&u.index)
                .chain(deps)
                .find(|&&i| i == 0 || i > n)
            {
                return Err(FmiError::InvalidModelDescription(format!(
                    "ModelStructure/{list} refers to variable index {bad}, but indices are 1-based positions in ModelVariables (1..={n})"
                )));
            }
        }
    }
    for u in &ms.outputs {
        let v = &md.model_variables[u.index - 1];
        if v.causality != Causality::Output {
            return Err(FmiError::InvalidModelDescription(format!(
                "ModelStructure/Outputs lists index {} ('{}'), which has causality {}, not output",
                u.index,
                v.name,
                v.causality.as_str()
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const XML: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{abc}" generationTool="hand" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="m" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true" canSerializeFMUstate="false"/>
  <UnitDefinitions>
    <Unit name="deg"><BaseUnit rad="1" factor="0.017453292519943295"/></Unit>
    <Unit name="degC"><BaseUnit K="1" offset="273.15"/></Unit>
    <Unit name="bare"/>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Angle"><Real unit="deg"/></SimpleType>
  </TypeDefinitions>
  <LogCategories><Category name="logAll" description="everything"/></LogCategories>
  <DefaultExperiment startTime="0" stopTime="12" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="k" valueReference="0" causality="parameter" variability="fixed" initial="exact" description="gain &amp; more">
      <Real start="2.5" min="0" max="10"/>
    </ScalarVariable>
    <ScalarVariable name="angle" valueReference="1" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle"/>
    </ScalarVariable>
    <ScalarVariable name="n" valueReference="0" causality="parameter" variability="tunable"><Integer start="-3"/></ScalarVariable>
    <ScalarVariable name="on" valueReference="0" causality="input"><Boolean start="true"/></ScalarVariable>
    <ScalarVariable name="temp" valueReference="2" causality="output"><Real unit="degC"/></ScalarVariable>
    <ScalarVariable name="weird" valueReference="3"><Real unit="bare"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2" dependencies="1" dependenciesKind="dependent"/><Unknown index="5"/></Outputs>
    <InitialUnknowns><Unknown index="2"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>"#;

    #[test]
    fn parses_all_parts() {
        let md = ModelDescription::parse(XML).unwrap();
        assert_eq!(md.guid, "{abc}");
        assert_eq!(md.generation_tool.as_deref(), Some("hand"));
        let cs = md.co_simulation.as_ref().unwrap();
        assert!(cs.can_handle_variable_step && cs.can_get_and_set_state && !cs.can_serialize);
        assert_eq!(md.unit_definitions.len(), 3);
        assert_eq!(md.log_categories[0].name, "logAll");
        assert_eq!(
            md.default_experiment.as_ref().unwrap().stop_time,
            Some(12.0)
        );
        assert_eq!(md.model_variables.len(), 6);
        let k = md.variable("k").unwrap();
        assert_eq!(k.start, Some(StartValue::Real(2.5)));
        assert_eq!(k.max, Some(10.0));
        assert_eq!(k.description.as_deref(), Some("gain & more"));
        assert_eq!(k.initial, Some(Initial::Exact));
        assert_eq!(
            md.variable("n").unwrap().start,
            Some(StartValue::Integer(-3))
        );
        assert_eq!(
            md.variable("on").unwrap().start,
            Some(StartValue::Boolean(true))
        );
        assert_eq!(md.variable("on").unwrap().causality, Causality::Input);
        assert_eq!(md.model_structure.outputs[0].dependencies, Some(vec![1]));
        assert_eq!(md.model_structure.outputs[1].index, 5);
        assert_eq!(md.model_structure.initial_unknowns.len(), 1);
    }

    #[test]
    fn enumeration_items_are_read_by_type() {
        let xml = XML
            .replace(
                "</TypeDefinitions>",
                r#"<SimpleType name="Gait"><Enumeration><Item name="walk" value="1" description="slow"/><Item name="trot" value="2"/></Enumeration></SimpleType></TypeDefinitions>"#,
            )
            .replace(
                "</ModelVariables>",
                r#"<ScalarVariable name="gait" valueReference="9" causality="parameter" variability="fixed"><Enumeration declaredType="Gait" start="1"/></ScalarVariable></ModelVariables>"#,
            );
        let md = ModelDescription::parse(&xml).unwrap();
        let items = md.enumeration_items(md.variable("gait").unwrap());
        let named: Vec<(&str, i32)> = items.iter().map(|i| (i.name.as_str(), i.value)).collect();
        assert_eq!(named, [("walk", 1), ("trot", 2)]);
        assert_eq!(items[0].description.as_deref(), Some("slow"));
        assert!(md.enumeration_items(md.variable("k").unwrap()).is_empty());
        let no_value = xml.replace(r#"<Item name="trot" value="2"/>"#, r#"<Item name="trot"/>"#);
        let e = ModelDescription::parse(&no_value).unwrap_err().to_string();
        assert!(e.contains("no value"), "{e}");
    }

    #[test]
    fn si_factors() {
        let md = ModelDescription::parse(XML).unwrap();
        let (f, o) = md.si_factor(md.variable("angle").unwrap()).unwrap();
        assert_eq!((f, o), (std::f64::consts::PI / 180.0, 0.0));
        assert_eq!(md.si_factor(md.variable("k").unwrap()).unwrap(), (1.0, 0.0));
        assert_eq!(
            md.si_factor(md.variable("temp").unwrap()).unwrap(),
            (1.0, 273.15)
        );
        assert!(matches!(
            md.si_factor(md.variable("weird").unwrap()),
            Err(FmiError::UnitNotConvertible { .. })
        ));
        assert!(matches!(
            md.si_factor(md.variable("n").unwrap()),
            Err(FmiError::WrongType { .. })
        ));
    }

    #[test]
    fn units_that_cannot_convert_are_refused_naming_the_unit() {
        let deg = r#"<BaseUnit rad="1" factor="0.017453292519943295"/>"#;
        for bad in [
            r#"<BaseUnit rad="1" factor="0"/>"#,
            r#"<BaseUnit rad="1" factor="-INF"/>"#,
            r#"<BaseUnit rad="1" factor="NaN"/>"#,
            r#"<BaseUnit rad="1" offset="INF"/>"#,
        ] {
            match ModelDescription::parse(&XML.replace(deg, bad)) {
                Err(FmiError::InvalidModelDescription(m)) => {
                    assert!(
                        m.contains("unit 'deg'") && m.contains("not a finite"),
                        "{m}"
                    )
                }
                other => panic!("{bad}: {other:?}"),
            }
        }
    }

    #[test]
    fn impossible_default_experiments_are_refused() {
        let ok = r#"<DefaultExperiment startTime="0" stopTime="12" stepSize="0.001"/>"#;
        for (bad, says) in [
            (
                r#"startTime="3" stopTime="1""#,
                "stopTime = 1 s is not after startTime = 3 s",
            ),
            (r#"stopTime="-2""#, "(its value when absent)"),
            (r#"stopTime="NaN""#, "stopTime = NaN is not a finite number"),
            (r#"stepSize="0""#, "stepSize = 0 is not positive"),
            (
                r#"tolerance="-1e-6""#,
                "tolerance = -0.000001 is not positive",
            ),
        ] {
            let xml = XML.replace(ok, &format!("<DefaultExperiment {bad}/>"));
            match ModelDescription::parse(&xml) {
                Err(FmiError::InvalidModelDescription(m)) => {
                    assert!(m.contains("<DefaultExperiment>") && m.contains(says), "{m}")
                }
                other => panic!("{bad}: {other:?}"),
            }
        }
    }

    #[test]
    fn nearest_names_are_given_however_far() {
        let md = ModelDescription::parse(XML).unwrap();
        assert!(md.close_names("zzzzzzzz").is_empty());
        assert_eq!(md.nearest_names("zzzzzzzz", 2).len(), 2);
        assert_eq!(md.nearest_names("tempp", 1), vec!["temp".to_string()]);
        // A hostile, megabyte-long name gets no suggestions (the distance would cost its length squared).
        assert!(md.nearest_names(&"x".repeat(1_000_000), 3).is_empty());
        assert!(md.close_names(&"x".repeat(1_000_000)).is_empty());
    }

    #[test]
    fn close_names_suggests() {
        let md = ModelDescription::parse(XML).unwrap();
        let close = md.close_names("angel");
        assert_eq!(close.first().map(String::as_str), Some("angle"));
        assert!(md.close_names("completely_different_thing").is_empty());
    }

    #[test]
    fn rejects_bad_versions_and_xml() {
        let v1 = XML.replace("fmiVersion=\"2.0\"", "fmiVersion=\"1.0\"");
        assert!(matches!(
            ModelDescription::parse(&v1),
            Err(FmiError::UnsupportedVersion { found }) if found == "1.0"
        ));
        let broken = XML.replace("</ModelVariables>", "</ModelVariable>");
        match ModelDescription::parse(&broken) {
            Err(FmiError::MalformedXml { line, .. }) => {
                let want = broken
                    .lines()
                    .position(|l| l.contains("</ModelVariable>"))
                    .unwrap()
                    + 1;
                assert_eq!(line, want);
            }
            other => panic!("expected MalformedXml, got {other:?}"),
        }
        let bad_index = XML.replace("<Unknown index=\"5\"/>", "<Unknown index=\"7\"/>");
        assert!(matches!(
            ModelDescription::parse(&bad_index),
            Err(FmiError::InvalidModelDescription(_))
        ));
        let not_output = XML.replace("<Unknown index=\"5\"/>", "<Unknown index=\"1\"/>");
        assert!(matches!(
            ModelDescription::parse(&not_output),
            Err(FmiError::InvalidModelDescription(_))
        ));
    }
}
