//! A generic SSP 1.0 system master: any system of FMI 2.0 Co-Simulation FMUs described by an `.ssp`.
//!
//! [`Ssp::open`] unpacks the archive with the importer's checks (no `../`, no absolute paths, no links,
//! bounded size), parses `SystemStructure.ssd` (and every `.ssv` it binds) into the plain structs of
//! [`ssd`], opens each component's FMU through [`crate`] and resolves every connection: both ends
//! must exist as declared connectors and FMU variables of the right causality and of the same type; Real
//! connections between different units that share a base unit are converted (rad <-> deg, m <-> mm),
//! then the connection's `LinearTransformation` is applied; incompatible units, a missing variable, a
//! type mismatch or an algebraic loop are refused with a message naming the connection.
//!
//! [`Ssp::instantiate`] gives a [`SystemInstance`] (one FMU instance per component) that runs any number
//! of fixed-step evaluations ([`SystemInstance::run`]), each one `fmi2Reset` + setup + parameters
//! (`.ssv` values, then the caller's, e.g. `--set cpg.muFL=400`) + initialization of every component.
//!
//! # Step order
//!
//! Every communication step `t -> t + h` (`t = start + k h`, computed, not accumulated):
//!
//! - [`Exchange::Jacobi`] (default): every connection hands its producer's output *at `t`* to its
//!   consumer (in dependency order, so an output that depends directly on an input is read after that
//!   input is set; a cycle of such dependencies is the algebraic loop refused at open), then every
//!   component does `fmi2DoStep(t, h)`, in SSD order. No component sees another's output from `t + h`,
//!   so the result does not depend on the component order; this is what the `cosim` crate does with the
//!   CPG and the plant (CPG outputs at `t` -> plant step -> CPG step), and it reproduces it exactly.
//!   fmpy's `simulate_ssp` is Jacobi too, but its connections start at 0 instead of the outputs at the
//!   start time (its first step sees zero inputs).
//! - [`Exchange::GaussSeidel`]: components in connection order (producers before consumers; a cycle is
//!   cut in SSD order); each one takes its inputs from the latest outputs, then steps, so a consumer
//!   sees the output its producer computed at `t + h` in the same step.
//!
//! The loop does no allocation and no I/O: value references, conversions and buffers are laid out
//! when the instance is made.

mod error;
mod run;
pub mod ssd;
mod write;
mod xml;

use std::collections::HashMap;
use std::path::{Component as PathComponent, Path, PathBuf};
use std::sync::Arc;

pub use error::SspError;
pub use run::{Exchange, Observer, Probe, RunConfig, RunOutcome, SystemInstance};
pub use ssd::{
    Component, Connection, Connector, ConnectorKind, ConnectorType, Parameter, ParameterBinding,
    ParameterSet, ParameterValue, SspUnit, SystemStructure,
};
pub use write::{format_f64, write_archive, write_with_parameters};

use crate::{
    BaseUnit, Causality, Fmu, ModelDescription, OpenOptions, ScalarVariable, StartValue,
    Variability, VariableType,
};

/// Name of the system description at the root of an `.ssp`.
pub const SSD_NAME: &str = "SystemStructure.ssd";

/// The kind of value a connection or probe carries (Enumerations travel as Integers).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueKind {
    /// fmi2Real.
    Real,
    /// fmi2Integer (Integer and Enumeration variables).
    Integer,
    /// fmi2Boolean.
    Boolean,
}

/// One end of a connection, resolved to an FMU variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Endpoint {
    /// Index of the component in [`Ssp::components`].
    pub component: usize,
    /// The variable's value reference.
    pub vr: u32,
    /// Position of the variable in its FMU's ModelVariables (0-based).
    pub index: usize,
    /// Value type.
    pub kind: ValueKind,
}

/// A connection ready to run: `end = factor * start + offset` for Reals (unit conversion, then the
/// connection's LinearTransformation), a plain copy otherwise.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedConnection {
    /// `a.y -> b.u`.
    pub label: String,
    /// The producing output.
    pub from: Endpoint,
    /// The consuming input.
    pub to: Endpoint,
    /// Factor of the Real conversion.
    pub factor: f64,
    /// Offset of the Real conversion.
    pub offset: f64,
}

/// A typed value for an FMU variable.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// Real.
    Real(f64),
    /// Integer or Enumeration.
    Integer(i32),
    /// Boolean.
    Boolean(bool),
    /// String.
    String(String),
}

/// A parameter value resolved to a component's variable.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedParameter {
    /// `component.variable`.
    pub name: String,
    /// Component index.
    pub component: usize,
    /// Value reference.
    pub vr: u32,
    /// The value, converted to the variable's unit.
    pub value: Value,
}

/// One component of an opened system: its SSD entry and its FMU.
#[derive(Debug)]
pub struct LoadedComponent {
    /// The SSD's description.
    pub ssd: Component,
    /// The opened FMU.
    pub fmu: Arc<Fmu>,
    /// Items of the FMU's Enumeration types: type name -> (item name, value).
    pub enumerations: HashMap<String, Vec<(String, i32)>>,
    /// Position in the FMU's ModelVariables of each variable, by name: resolving the names of a system
    /// costs one lookup each, not a scan of the variables.
    positions: HashMap<String, usize>,
}

impl LoadedComponent {
    fn new(ssd: Component, fmu: Arc<Fmu>) -> Self {
        let positions = fmu
            .model_description()
            .model_variables
            .iter()
            .enumerate()
            .map(|(i, v)| (v.name.clone(), i))
            .collect();
        LoadedComponent {
            ssd,
            enumerations: enumerations(&fmu),
            fmu,
            positions,
        }
    }

    /// The variable with this name and its position in the FMU's ModelVariables.
    pub fn variable(&self, name: &str) -> Option<(usize, &ScalarVariable)> {
        let &i = self.positions.get(name)?;
        Some((i, &self.fmu.model_description().model_variables[i]))
    }

    /// The value of an Enumeration item of `var`'s declared type, by item name.
    pub fn enumeration_value(&self, var: &ScalarVariable, item: &str) -> Option<i32> {
        let items = self.enumerations.get(var.declared_type.as_deref()?)?;
        items.iter().find(|(n, _)| n == item).map(|(_, v)| *v)
    }

    /// The item names of `var`'s declared Enumeration type, for messages.
    pub fn enumeration_items(&self, var: &ScalarVariable) -> String {
        var.declared_type
            .as_deref()
            .and_then(|t| self.enumerations.get(t))
            .map(|items| {
                items
                    .iter()
                    .map(|(n, v)| format!("{n} = {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_else(|| "none declared".into())
    }
}

/// Enumeration types of a model description (the importer's parser keeps no items), read from the
/// extracted `modelDescription.xml`.
fn enumerations(fmu: &Fmu) -> HashMap<String, Vec<(String, i32)>> {
    std::fs::read_to_string(fmu.extracted_dir().join("modelDescription.xml"))
        .map(|text| enumeration_types(&text))
        .unwrap_or_default()
}

/// The Enumeration types of a `modelDescription.xml` text: type name -> (item name, value), in
/// document order (empty if the text does not parse).
pub fn enumeration_types(model_description: &str) -> HashMap<String, Vec<(String, i32)>> {
    let mut out = HashMap::new();
    let Ok(root) = xml::parse(model_description) else {
        return out;
    };
    for types in root.children_named("TypeDefinitions") {
        for t in types.children_named("SimpleType") {
            let (Some(name), Some(e)) = (t.attr("name"), t.child("Enumeration")) else {
                continue;
            };
            let items = e
                .children_named("Item")
                .filter_map(|i| {
                    Some((
                        i.attr("name")?.to_string(),
                        i.attr("value")?.trim().parse().ok()?,
                    ))
                })
                .collect();
            out.insert(name.to_string(), items);
        }
    }
    out
}

/// An opened SSP: extracted, parsed, its FMUs loaded and its connections resolved.
pub struct Ssp {
    // Field order: FMUs (and their libraries) go before the folder they were opened from.
    components: Vec<LoadedComponent>,
    connections: Vec<ResolvedConnection>,
    parameters: Vec<ResolvedParameter>,
    structure: SystemStructure,
    path: PathBuf,
    dir: tempfile::TempDir,
}

impl std::fmt::Debug for Ssp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ssp")
            .field("path", &self.path)
            .field("components", &self.components.len())
            .field("connections", &self.connections.len())
            .finish()
    }
}

fn is_angle_free(b: &BaseUnit) -> [i32; 8] {
    [b.kg, b.m, b.s, b.a, b.k, b.mol, b.cd, b.rad]
}

/// `(factor, offset)` from `from` to `to` units of the same dimension (`None` if they differ).
pub fn unit_conversion(from: &BaseUnit, to: &BaseUnit) -> Option<(f64, f64)> {
    if is_angle_free(from) != is_angle_free(to) {
        return None;
    }
    if from.factor == to.factor && from.offset == to.offset {
        return Some((1.0, 0.0));
    }
    // si = f1 x + o1 = f2 y + o2  =>  y = (f1 / f2) x + (o1 - o2) / f2
    Some((
        from.factor / to.factor,
        (from.offset - to.offset) / to.factor,
    ))
}

fn describe_unit(name: &str, b: &BaseUnit) -> String {
    let mut dims = vec![];
    for (n, e) in ["kg", "m", "s", "A", "K", "mol", "cd", "rad"]
        .iter()
        .zip(is_angle_free(b))
    {
        if e != 0 {
            dims.push(if e == 1 {
                n.to_string()
            } else {
                format!("{n}^{e}")
            });
        }
    }
    let dims = if dims.is_empty() {
        "1".to_string()
    } else {
        dims.join(".")
    };
    format!("'{name}' ({} {dims})", b.factor)
}

/// Checks a relative URI inside the archive and returns the path it names.
fn archive_path(dir: &Path, owner: &str, uri: &str) -> Result<PathBuf, SspError> {
    let bad = |problem| SspError::BadSource {
        component: owner.to_string(),
        source_uri: uri.to_string(),
        problem,
    };
    let rel = uri.strip_prefix("./").unwrap_or(uri);
    if rel.contains("://") || rel.starts_with("file:") || rel.starts_with("http") {
        return Err(bad(
            "is not a relative path: components and parameter files must be inside the SSP",
        ));
    }
    if rel.starts_with('/') || rel.contains('\\') || rel.contains('\0') {
        return Err(bad(
            "is an absolute or non-portable path; use resources/NAME",
        ));
    }
    let rel = rel.replace("%20", " ");
    let mut out = dir.to_path_buf();
    for c in Path::new(&rel).components() {
        match c {
            PathComponent::Normal(p) => out.push(p),
            PathComponent::CurDir => {}
            _ => return Err(bad("leaves the SSP archive ('..' or a root)")),
        }
    }
    if !out.is_file() {
        return Err(SspError::MissingResource {
            component: owner.to_string(),
            source_uri: uri.to_string(),
        });
    }
    Ok(out)
}

fn kind_of(var: &ScalarVariable) -> Option<ValueKind> {
    match var.var_type {
        VariableType::Real => Some(ValueKind::Real),
        VariableType::Integer | VariableType::Enumeration => Some(ValueKind::Integer),
        VariableType::Boolean => Some(ValueKind::Boolean),
        VariableType::String => None,
    }
}

impl Ssp {
    /// Opens an `.ssp` with default [`OpenOptions`] for the archive and its FMUs.
    pub fn open(path: impl AsRef<Path>) -> Result<Ssp, SspError> {
        Self::open_with(path, &OpenOptions::default())
    }

    /// Opens an `.ssp`: unpack, parse, open every FMU, resolve connections and parameter bindings.
    pub fn open_with(path: impl AsRef<Path>, options: &OpenOptions) -> Result<Ssp, SspError> {
        let path = path.as_ref().to_path_buf();
        let dir = crate::extract_archive(&path, options).map_err(|error| SspError::Archive {
            archive: path.clone(),
            error,
        })?;
        let ssd_path = dir.path().join(SSD_NAME);
        if !ssd_path.is_file() {
            return Err(SspError::MissingSsd { archive: path });
        }
        let text = std::fs::read_to_string(&ssd_path).map_err(|error| SspError::Io {
            path: ssd_path.clone(),
            error,
        })?;
        let structure = SystemStructure::parse(&text, SSD_NAME)?;
        let mut components: Vec<LoadedComponent> = vec![];
        for c in &structure.system.components {
            if components.iter().any(|l| l.ssd.name == c.name) {
                return Err(SspError::DuplicateComponent(c.name.clone()));
            }
            if c.component_type != "application/x-fmu-sharedlibrary" {
                return Err(SspError::UnsupportedComponent {
                    component: c.name.clone(),
                    component_type: c.component_type.clone(),
                });
            }
            let file = archive_path(dir.path(), &c.name, &c.source)?;
            let fmu = Fmu::open_with(&file, options).map_err(|error| SspError::Fmi {
                component: c.name.clone(),
                error,
            })?;
            components.push(LoadedComponent::new(c.clone(), fmu));
        }
        let mut ssp = Ssp {
            components,
            connections: vec![],
            parameters: vec![],
            structure,
            path,
            dir,
        };
        ssp.check_connectors()?;
        ssp.connections = ssp.resolve_connections()?;
        run::check_algebraic_loops(&ssp)?;
        ssp.parameters = ssp.resolve_bindings()?;
        Ok(ssp)
    }

    /// The `.ssp` file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The folder the archive was extracted to.
    pub fn extracted_dir(&self) -> &Path {
        self.dir.path()
    }

    /// The parsed `SystemStructure.ssd`.
    pub fn structure(&self) -> &SystemStructure {
        &self.structure
    }

    /// The components, in SSD order.
    pub fn components(&self) -> &[LoadedComponent] {
        &self.components
    }

    /// The resolved connections, in SSD order.
    pub fn connections(&self) -> &[ResolvedConnection] {
        &self.connections
    }

    /// Parameter values of the SSD's bindings (`.ssv` files and inline sets), in the order applied.
    pub fn bound_parameters(&self) -> &[ResolvedParameter] {
        &self.parameters
    }

    /// Index of the component with this name.
    pub fn component_index(&self, name: &str) -> Option<usize> {
        self.components.iter().position(|c| c.ssd.name == name)
    }

    /// The stop time of the SSD's DefaultExperiment, if any.
    pub fn default_stop_time(&self) -> Option<f64> {
        self.structure.default_experiment.and_then(|d| d.stop_time)
    }

    /// The start time of the SSD's DefaultExperiment (0 when absent).
    pub fn default_start_time(&self) -> f64 {
        self.structure
            .default_experiment
            .and_then(|d| d.start_time)
            .unwrap_or(0.0)
    }

    /// A communication step from the FMUs' DefaultExperiments: the smallest `stepSize` any declares.
    pub fn default_step_size(&self) -> Option<f64> {
        self.components
            .iter()
            .filter_map(|c| {
                c.fmu
                    .model_description()
                    .default_experiment
                    .as_ref()?
                    .step_size
            })
            .filter(|h| *h > 0.0 && h.is_finite())
            .min_by(f64::total_cmp)
    }

    /// Makes one FMU instance per component (named `<prefix><component>`).
    pub fn instantiate(&self, prefix: &str) -> Result<SystemInstance, SspError> {
        SystemInstance::new(self, prefix)
    }

    /// Splits `component.variable` (the longest component name that matches wins).
    pub fn split_name<'a>(&self, name: &'a str) -> Result<(usize, &'a str), SspError> {
        let mut best: Option<(usize, usize)> = None;
        for (i, c) in self.components.iter().enumerate() {
            let n = &c.ssd.name;
            if name.len() > n.len() + 1
                && name.starts_with(n.as_str())
                && name.as_bytes()[n.len()] == b'.'
                && best.is_none_or(|(_, len)| n.len() > len)
            {
                best = Some((i, n.len()));
            }
        }
        let (i, len) = best.ok_or_else(|| SspError::UnknownName {
            name: name.to_string(),
            problem: format!(
                "not of the form component.variable with a component of this system ({})",
                self.components
                    .iter()
                    .map(|c| c.ssd.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        })?;
        Ok((i, &name[len + 1..]))
    }

    /// The variable `component.variable`, with a message listing similar names when it does not exist.
    pub fn variable(&self, name: &str) -> Result<(usize, &ScalarVariable), SspError> {
        let (i, var) = self.split_name(name)?;
        let md = self.components[i].fmu.model_description();
        let (_, v) = self.components[i]
            .variable(var)
            .ok_or_else(|| SspError::UnknownName {
                name: name.to_string(),
                problem: format!(
                    "component '{}' ({}) has no variable '{var}'{}",
                    self.components[i].ssd.name,
                    self.components[i].ssd.source,
                    close(md, var)
                ),
            })?;
        Ok((i, v))
    }

    /// An output (or any readable variable) to watch during a run: `component.variable`.
    pub fn probe(&self, name: &str) -> Result<Probe, SspError> {
        let (component, var) = self.variable(name)?;
        let kind = kind_of(var).ok_or_else(|| SspError::UnknownName {
            name: name.to_string(),
            problem: "String variables cannot be probed".into(),
        })?;
        Ok(Probe {
            name: name.to_string(),
            component,
            vr: var.value_reference,
            kind,
        })
    }

    /// Resolves `component.variable = text` (a number, or true/false for Booleans), checking that the
    /// variable can be set and that the value is within its min/max.
    pub fn resolve_assignment(
        &self,
        name: &str,
        text: &str,
    ) -> Result<ResolvedParameter, SspError> {
        let (component, var) = self.variable(name)?;
        let value = match var.var_type {
            VariableType::Real => {
                Value::Real(text.trim().parse().map_err(|_| SspError::Parameter {
                    name: name.into(),
                    problem: format!("'{text}' is not a number"),
                })?)
            }
            VariableType::Integer => {
                Value::Integer(parse_integer(text).ok_or_else(|| SspError::Parameter {
                    name: name.into(),
                    problem: format!("'{text}' is not a whole number (the variable is an Integer)"),
                })?)
            }
            VariableType::Enumeration => {
                let c = &self.components[component];
                let v = parse_integer(text)
                    .or_else(|| c.enumeration_value(var, text.trim()))
                    .ok_or_else(|| SspError::Parameter {
                        name: name.into(),
                        problem: format!(
                            "'{text}' is not an item of this Enumeration ({})",
                            c.enumeration_items(var)
                        ),
                    })?;
                Value::Integer(v)
            }
            VariableType::Boolean => Value::Boolean(match text.trim() {
                "true" | "1" => true,
                "false" | "0" => false,
                _ => {
                    return Err(SspError::Parameter {
                        name: name.into(),
                        problem: format!("'{text}' is not true or false"),
                    });
                }
            }),
            VariableType::String => Value::String(text.to_string()),
        };
        self.check_parameter(name, component, var, value)
    }

    /// Resolves a Real value for `component.variable` (see [`Ssp::resolve_assignment`]).
    pub fn resolve_real(&self, name: &str, value: f64) -> Result<ResolvedParameter, SspError> {
        let (component, var) = self.variable(name)?;
        self.check_parameter(name, component, var, Value::Real(value))
    }

    fn check_parameter(
        &self,
        name: &str,
        component: usize,
        var: &ScalarVariable,
        value: Value,
    ) -> Result<ResolvedParameter, SspError> {
        let err = |problem: String| SspError::Parameter {
            name: name.to_string(),
            problem,
        };
        let settable = var.variability != Variability::Constant
            && match var.causality {
                Causality::Parameter | Causality::Input => true,
                Causality::Output | Causality::Local => var.start.is_some(),
                _ => false,
            };
        if !settable {
            return Err(err(format!(
                "is a {} {} variable and cannot be set; set parameters or inputs",
                match var.variability {
                    Variability::Constant => "constant",
                    Variability::Fixed => "fixed",
                    Variability::Tunable => "tunable",
                    Variability::Discrete => "discrete",
                    Variability::Continuous => "continuous",
                },
                var.causality.as_str()
            )));
        }
        let number = match (&value, var.var_type) {
            (Value::Real(v), VariableType::Real) => Some(*v),
            (Value::Integer(v), VariableType::Integer | VariableType::Enumeration) => {
                Some(f64::from(*v))
            }
            (Value::Boolean(_), VariableType::Boolean)
            | (Value::String(_), VariableType::String) => None,
            (v, t) => {
                return Err(err(format!(
                    "the variable is {}, the value {v:?} is not",
                    t.as_str()
                )));
            }
        };
        if let Some(x) = number {
            if !x.is_finite() {
                return Err(err(format!("{x} is not a finite number")));
            }
            let (lo, hi) = (
                var.min.unwrap_or(f64::NEG_INFINITY),
                var.max.unwrap_or(f64::INFINITY),
            );
            if !(x >= lo && x <= hi) {
                return Err(err(format!(
                    "{x} is outside its range [{lo}, {hi}] declared by the FMU"
                )));
            }
        }
        Ok(ResolvedParameter {
            name: name.to_string(),
            component,
            vr: var.value_reference,
            value,
        })
    }

    fn unit_def<'a>(
        &'a self,
        name: &str,
        extra: &'a [SspUnit],
        md: &'a ModelDescription,
    ) -> Option<&'a BaseUnit> {
        extra
            .iter()
            .chain(self.structure.units.iter())
            .find(|u| u.name == name)
            .map(|u| &u.base_unit)
            .or_else(|| {
                md.unit_definitions
                    .iter()
                    .find(|u| u.name == name)
                    .and_then(|u| u.base_unit.as_ref())
            })
    }

    /// Every declared connector must name an FMU variable of the matching causality and type.
    fn check_connectors(&self) -> Result<(), SspError> {
        for c in &self.components {
            let md = c.fmu.model_description();
            for k in &c.ssd.connectors {
                let full = format!("{}.{}", c.ssd.name, k.name);
                let (_, var) = c.variable(&k.name).ok_or_else(|| SspError::UnknownName {
                    name: full.clone(),
                    problem: format!(
                        "the SSD declares this connector but {} has no variable '{}'{}",
                        c.ssd.source,
                        k.name,
                        close(md, &k.name)
                    ),
                })?;
                let ok = match k.kind {
                    ConnectorKind::Input => var.causality == Causality::Input,
                    ConnectorKind::Output => var.causality == Causality::Output,
                    ConnectorKind::Parameter => var.causality == Causality::Parameter,
                    ConnectorKind::CalculatedParameter => {
                        var.causality == Causality::CalculatedParameter
                    }
                    ConnectorKind::Inout => false,
                };
                if !ok {
                    return Err(SspError::UnknownName {
                        name: full,
                        problem: format!(
                            "the connector's kind is {} but the FMU variable's causality is {}: make them match",
                            k.kind.as_str(),
                            var.causality.as_str()
                        ),
                    });
                }
                let type_ok = match &k.connector_type {
                    None => true,
                    Some(ConnectorType::Real { .. }) => var.var_type == VariableType::Real,
                    Some(ConnectorType::Integer) => var.var_type == VariableType::Integer,
                    Some(ConnectorType::Boolean) => var.var_type == VariableType::Boolean,
                    Some(ConnectorType::String) => var.var_type == VariableType::String,
                    Some(ConnectorType::Enumeration) => var.var_type == VariableType::Enumeration,
                    Some(ConnectorType::Binary) => false,
                };
                if !type_ok {
                    return Err(SspError::UnknownName {
                        name: full,
                        problem: format!(
                            "the connector declares type {:?} but the FMU variable is {}",
                            k.connector_type.as_ref().expect("some"),
                            var.var_type.as_str()
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    fn endpoint(
        &self,
        conn: &Connection,
        element: &Option<String>,
        connector: &str,
        output: bool,
    ) -> Result<(Endpoint, Option<(String, BaseUnit)>), SspError> {
        let fail = |problem: String| SspError::Connection {
            connection: conn.label(),
            problem,
        };
        let side = if output { "start" } else { "end" };
        let Some(element) = element else {
            return Err(fail(format!(
                "its {side} is the system's own connector '{connector}': only connections between components are supported (connect the components directly)"
            )));
        };
        let ci = self.component_index(element).ok_or_else(|| {
            fail(format!(
                "there is no component '{element}' (components: {})",
                self.components
                    .iter()
                    .map(|c| c.ssd.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        let comp = &self.components[ci];
        let k = comp
            .ssd
            .connectors
            .iter()
            .find(|k| k.name == connector)
            .ok_or_else(|| {
                fail(format!(
                    "component '{element}' declares no connector '{connector}' (add <ssd:Connector name=\"{connector}\" kind=\"{}\"/> to it)",
                    if output { "output" } else { "input" }
                ))
            })?;
        let md = comp.fmu.model_description();
        let (index, var) = comp
            .variable(connector)
            .expect("check_connectors verified every connector");
        let wanted = if output {
            Causality::Output
        } else {
            Causality::Input
        };
        if var.causality != wanted {
            return Err(fail(format!(
                "{element}.{connector} is a{} {}; a connection must go from an output to an input",
                if var.causality == Causality::Input || var.causality == Causality::Output {
                    "n"
                } else {
                    ""
                },
                var.causality.as_str()
            )));
        }
        let kind = kind_of(var).ok_or_else(|| {
            fail(format!(
                "{element}.{connector} is a String: String connections are not supported"
            ))
        })?;
        // The unit: the connector's, else the FMU variable's.
        let declared = match &k.connector_type {
            Some(ConnectorType::Real { unit: Some(u) }) => Some(u.clone()),
            _ => None,
        };
        let fmu_unit = md.unit_of(var).map(str::to_string);
        let resolve = |name: &str| -> Result<BaseUnit, SspError> {
            self.unit_def(name, &[], md).cloned().ok_or_else(|| {
                fail(format!(
                    "unit '{name}' of {element}.{connector} is defined neither in the SSD's <ssd:Units> nor in the FMU's <UnitDefinitions>"
                ))
            })
        };
        let unit = match (declared, fmu_unit) {
            (Some(d), Some(f)) if d != f => {
                let (bd, bf) = (resolve(&d)?, resolve(&f)?);
                if unit_conversion(&bf, &bd) != Some((1.0, 0.0)) {
                    return Err(fail(format!(
                        "the connector {element}.{connector} declares unit {} but the FMU variable has unit {}: the connector must describe the variable (fix the SSD)",
                        describe_unit(&d, &bd),
                        describe_unit(&f, &bf)
                    )));
                }
                Some((d, bd))
            }
            (Some(u), _) | (None, Some(u)) => {
                let b = resolve(&u)?;
                Some((u, b))
            }
            (None, None) => None,
        };
        Ok((
            Endpoint {
                component: ci,
                vr: var.value_reference,
                index,
                kind,
            },
            unit,
        ))
    }

    fn resolve_connections(&self) -> Result<Vec<ResolvedConnection>, SspError> {
        let mut out: Vec<ResolvedConnection> = vec![];
        // The connection feeding each input so far, by (component, variable position).
        let mut fed: HashMap<(usize, usize), usize> = HashMap::new();
        for conn in &self.structure.system.connections {
            let fail = |problem: String| SspError::Connection {
                connection: conn.label(),
                problem,
            };
            let (from, from_unit) =
                self.endpoint(conn, &conn.start_element, &conn.start_connector, true)?;
            let (to, to_unit) =
                self.endpoint(conn, &conn.end_element, &conn.end_connector, false)?;
            if from.kind != to.kind {
                let ty = |e: &Endpoint| {
                    self.components[e.component]
                        .fmu
                        .model_description()
                        .model_variables[e.index]
                        .var_type
                        .as_str()
                };
                return Err(fail(format!(
                    "type mismatch: the start is {}, the end is {}; connect variables of the same type",
                    ty(&from),
                    ty(&to)
                )));
            }
            if let Some(&other) = fed.get(&(to.component, to.index)) {
                return Err(fail(format!(
                    "the input already receives {}: an input can have only one incoming connection",
                    out[other].label
                )));
            }
            fed.insert((to.component, to.index), out.len());
            let (mut factor, mut offset) = (1.0, 0.0);
            if from.kind == ValueKind::Real
                && !conn.suppress_unit_conversion
                && let (Some((nf, bf)), Some((nt, bt))) = (&from_unit, &to_unit)
            {
                (factor, offset) = unit_conversion(bf, bt).ok_or_else(|| {
                    fail(format!(
                        "incompatible units: {} cannot be converted to {} (different base units); connect variables of the same quantity",
                        describe_unit(nf, bf),
                        describe_unit(nt, bt)
                    ))
                })?;
            }
            if let Some((a, b)) = conn.linear_transformation {
                if from.kind != ValueKind::Real {
                    return Err(fail(
                        "a LinearTransformation applies only to Real connections".into(),
                    ));
                }
                // target = a * (converted source) + b
                factor *= a;
                offset = a * offset + b;
            }
            out.push(ResolvedConnection {
                label: conn.label(),
                from,
                to,
                factor,
                offset,
            });
        }
        Ok(out)
    }

    /// Values from every ParameterBinding: the system's (names `component.variable`, after `prefix`),
    /// then each component's (names of its variables), each binding's later entries winning.
    fn resolve_bindings(&self) -> Result<Vec<ResolvedParameter>, SspError> {
        let mut out = vec![];
        let sys = &self.structure.system;
        let owners = std::iter::once((None, &sys.parameter_bindings)).chain(
            self.components
                .iter()
                .map(|c| (Some(c.ssd.name.as_str()), &c.ssd.parameter_bindings)),
        );
        let mut cache: HashMap<String, ParameterSet> = HashMap::new();
        for (owner, bindings) in owners {
            for b in bindings {
                let origin = |set: &ParameterSet| match (&b.source, owner) {
                    (Some(src), _) => format!("the parameter set '{}' in {src}", set.name),
                    (None, Some(c)) => {
                        format!("the inline parameter set '{}' of component '{c}'", set.name)
                    }
                    (None, None) => format!("the system's inline parameter set '{}'", set.name),
                };
                let set = match (&b.inline, &b.source) {
                    (Some(set), _) => set.clone(),
                    (None, Some(src)) => match cache.get(src) {
                        Some(s) => s.clone(),
                        None => {
                            let file =
                                archive_path(self.dir.path(), owner.unwrap_or("system"), src)?;
                            let text =
                                std::fs::read_to_string(&file).map_err(|error| SspError::Io {
                                    path: file.clone(),
                                    error,
                                })?;
                            let s = ParameterSet::parse(&text, src)?;
                            cache.insert(src.clone(), s.clone());
                            s
                        }
                    },
                    (None, None) => continue,
                };
                for p in &set.parameters {
                    let local = format!("{}{}", b.prefix, p.name);
                    let name = match owner {
                        Some(c) => format!("{c}.{local}"),
                        None => local,
                    };
                    // A name that matches no variable is refused: ignored, the value the user
                    // believes set (a typo of a real name, say) would be lost without a word.
                    let (component, var) = match self.variable(&name) {
                        Ok(found) => found,
                        Err(SspError::UnknownName { problem, .. }) => {
                            return Err(SspError::Parameter {
                                problem: format!(
                                    "{} sets it, but it names no variable of the system: {problem}; fix the name or remove the entry",
                                    origin(&set)
                                ),
                                name,
                            });
                        }
                        Err(other) => return Err(other),
                    };
                    let value = match &p.value {
                        ParameterValue::Real { value, unit } => {
                            let md = self.components[component].fmu.model_description();
                            let (f, o) = match (unit, md.unit_of(var)) {
                                (Some(pu), Some(vu)) if pu != vu => {
                                    let (Some(bp), Some(bv)) = (
                                        self.unit_def(pu, &set.units, md),
                                        self.unit_def(vu, &set.units, md),
                                    ) else {
                                        return Err(SspError::Parameter {
                                            name,
                                            problem: format!(
                                                "unit '{pu}' or '{vu}' is not defined in the parameter set, the SSD or the FMU"
                                            ),
                                        });
                                    };
                                    unit_conversion(bp, bv).ok_or_else(|| SspError::Parameter {
                                        name: name.clone(),
                                        problem: format!(
                                            "its unit {} cannot be converted to the variable's {}",
                                            describe_unit(pu, bp),
                                            describe_unit(vu, bv)
                                        ),
                                    })?
                                }
                                _ => (1.0, 0.0),
                            };
                            Value::Real(f * value + o)
                        }
                        ParameterValue::Integer(i) => Value::Integer(*i),
                        ParameterValue::Boolean(b) => Value::Boolean(*b),
                        ParameterValue::String(s) => Value::String(s.clone()),
                        ParameterValue::Enumeration(item) => {
                            let c = &self.components[component];
                            let v = c.enumeration_value(var, item).ok_or_else(|| {
                                SspError::Parameter {
                                    name: name.clone(),
                                    problem: format!(
                                        "'{item}' is not an item of its Enumeration ({})",
                                        c.enumeration_items(var)
                                    ),
                                }
                            })?;
                            Value::Integer(v)
                        }
                    };
                    let value = match (value, var.var_type) {
                        (Value::Integer(i), VariableType::Real) => Value::Real(f64::from(i)),
                        (v, _) => v,
                    };
                    out.push(self.check_parameter(&name, component, var, value)?);
                }
            }
        }
        Ok(out)
    }
}

fn parse_integer(text: &str) -> Option<i32> {
    let t = text.trim();
    t.parse::<i32>().ok().or_else(|| {
        let f: f64 = t.parse().ok()?;
        (f.fract() == 0.0 && f.abs() <= f64::from(i32::MAX)).then_some(f as i32)
    })
}

/// " (did you mean a, b?)" with the names close to `name`, else " (the nearest names are x, y, z)".
fn close(md: &ModelDescription, name: &str) -> String {
    let c = md.close_names(name);
    if !c.is_empty() {
        return format!(" (did you mean {}?)", c.join(", "));
    }
    let nearest = md.nearest_names(name, 3);
    if nearest.is_empty() {
        " (the FMU has no variables)".to_string()
    } else {
        format!(" (the nearest names are {})", nearest.join(", "))
    }
}

/// A variable's start value as a [`Value`] (for writing parameter sets).
pub fn start_value(var: &ScalarVariable) -> Option<Value> {
    match &var.start {
        Some(StartValue::Real(x)) => Some(Value::Real(*x)),
        Some(StartValue::Integer(i)) => Some(Value::Integer(*i)),
        Some(StartValue::Boolean(b)) => Some(Value::Boolean(*b)),
        Some(StartValue::String(s)) => Some(Value::String(s.clone())),
        None => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(rad: i32, m: i32, factor: f64, offset: f64) -> BaseUnit {
        BaseUnit {
            kg: 0,
            m,
            s: 0,
            a: 0,
            k: 0,
            mol: 0,
            cd: 0,
            rad,
            factor,
            offset,
        }
    }

    #[test]
    fn unit_conversion_between_compatible_units() {
        let rad = unit(1, 0, 1.0, 0.0);
        let deg = unit(1, 0, std::f64::consts::PI / 180.0, 0.0);
        let (f, o) = unit_conversion(&rad, &deg).unwrap();
        assert!((f - 180.0 / std::f64::consts::PI).abs() < 1e-12 && o == 0.0);
        assert_eq!(unit_conversion(&deg, &deg), Some((1.0, 0.0)));
        assert_eq!(unit_conversion(&rad, &unit(0, 1, 1.0, 0.0)), None);
        // degC -> K -> degF style offsets: y = (f1 x + o1 - o2) / f2
        let c = unit(0, 0, 1.0, 273.15);
        let f = unit(0, 0, 5.0 / 9.0, 273.15 - 32.0 * 5.0 / 9.0);
        let (a, b) = unit_conversion(&c, &f).unwrap();
        assert!((a * 100.0 + b - 212.0).abs() < 1e-9, "{}", a * 100.0 + b);
    }
}
