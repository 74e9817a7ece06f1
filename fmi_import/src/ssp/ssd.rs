//! `SystemStructure.ssd` and `.ssv` parameter sets (SSP 1.0) as plain typed structs.
//!
//! Only what a co-simulation master needs is kept: the system's components with their connectors and
//! parameter bindings, the connections with their transformations, the units and the default
//! experiment. Graphical information and annotations are skipped.

use super::SspError;
use super::xml::{self, Node};
use crate::BaseUnit;

/// The content of a `SystemStructure.ssd`.
#[derive(Debug, Clone, PartialEq)]
pub struct SystemStructure {
    /// `name` of the root element.
    pub name: String,
    /// `version` (1.0 for SSP 1.0).
    pub version: String,
    /// The top-level `<ssd:System>`.
    pub system: System,
    /// `<ssd:Units>`.
    pub units: Vec<SspUnit>,
    /// `<ssd:DefaultExperiment>`.
    pub default_experiment: Option<SspDefaultExperiment>,
}

/// `<ssd:DefaultExperiment>`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SspDefaultExperiment {
    /// `startTime`.
    pub start_time: Option<f64>,
    /// `stopTime`.
    pub stop_time: Option<f64>,
}

/// A unit of `<ssd:Units>` or of a parameter set.
#[derive(Debug, Clone, PartialEq)]
pub struct SspUnit {
    /// The name connectors and parameters use.
    pub name: String,
    /// Its relation to SI.
    pub base_unit: BaseUnit,
}

/// `<ssd:System>` (only flat systems of components are supported).
#[derive(Debug, Clone, PartialEq)]
pub struct System {
    /// `name`.
    pub name: String,
    /// The system's own connectors.
    pub connectors: Vec<Connector>,
    /// Parameter bindings at system level (names are `component.variable`).
    pub parameter_bindings: Vec<ParameterBinding>,
    /// `<ssd:Elements>`: the components.
    pub components: Vec<Component>,
    /// `<ssd:Connections>`.
    pub connections: Vec<Connection>,
}

/// `<ssd:Component>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Component {
    /// `name` (unique in the system).
    pub name: String,
    /// `type` (MIME type; default `application/x-fmu-sharedlibrary`).
    pub component_type: String,
    /// `source`: URI of the FMU relative to the SSD, e.g. `resources/cpg.fmu`.
    pub source: String,
    /// Declared connectors.
    pub connectors: Vec<Connector>,
    /// Parameter bindings of this component (names are its variables' names).
    pub parameter_bindings: Vec<ParameterBinding>,
}

/// `kind` of a connector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConnectorKind {
    /// `input`.
    Input,
    /// `output`.
    Output,
    /// `parameter`.
    Parameter,
    /// `calculatedParameter`.
    CalculatedParameter,
    /// `inout`.
    Inout,
}

impl ConnectorKind {
    /// The attribute value.
    pub fn as_str(self) -> &'static str {
        match self {
            ConnectorKind::Input => "input",
            ConnectorKind::Output => "output",
            ConnectorKind::Parameter => "parameter",
            ConnectorKind::CalculatedParameter => "calculatedParameter",
            ConnectorKind::Inout => "inout",
        }
    }
}

/// The type element of a connector.
#[derive(Debug, Clone, PartialEq)]
pub enum ConnectorType {
    /// `<ssc:Real unit=...>`.
    Real {
        /// Declared unit (defined in `<ssd:Units>`).
        unit: Option<String>,
    },
    /// `<ssc:Integer>`.
    Integer,
    /// `<ssc:Boolean>`.
    Boolean,
    /// `<ssc:String>`.
    String,
    /// `<ssc:Enumeration name=...>`.
    Enumeration,
    /// `<ssc:Binary>`.
    Binary,
}

/// `<ssd:Connector>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Connector {
    /// `name`: for a component, the FMU variable's name.
    pub name: String,
    /// `kind`.
    pub kind: ConnectorKind,
    /// The declared type, if any (else the FMU variable's).
    pub connector_type: Option<ConnectorType>,
}

/// `<ssd:Connection>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Connection {
    /// `startElement` (absent = the system itself).
    pub start_element: Option<String>,
    /// `startConnector`.
    pub start_connector: String,
    /// `endElement` (absent = the system itself).
    pub end_element: Option<String>,
    /// `endConnector`.
    pub end_connector: String,
    /// `suppressUnitConversion`.
    pub suppress_unit_conversion: bool,
    /// `<ssc:LinearTransformation factor offset>` applied after unit conversion.
    pub linear_transformation: Option<(f64, f64)>,
}

impl Connection {
    /// `start.connector -> end.connector`, as messages name a connection.
    pub fn label(&self) -> String {
        let side = |e: &Option<String>, c: &str| match e {
            Some(e) => format!("{e}.{c}"),
            None => c.to_string(),
        };
        format!(
            "{} -> {}",
            side(&self.start_element, &self.start_connector),
            side(&self.end_element, &self.end_connector)
        )
    }
}

/// `<ssd:ParameterBinding>`.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterBinding {
    /// `source`: URI of a `.ssv` relative to the SSD (`None` = inline values).
    pub source: Option<String>,
    /// `prefix` prepended to every name of the set.
    pub prefix: String,
    /// Inline `<ssd:ParameterValues><ssv:ParameterSet>`.
    pub inline: Option<ParameterSet>,
}

/// An SSV `<ssv:ParameterSet>`.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterSet {
    /// `name`.
    pub name: String,
    /// The parameters, in document order.
    pub parameters: Vec<Parameter>,
    /// Units the parameters use.
    pub units: Vec<SspUnit>,
}

/// One `<ssv:Parameter>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// `name`.
    pub name: String,
    /// The typed value.
    pub value: ParameterValue,
}

/// The value of a parameter.
#[derive(Debug, Clone, PartialEq)]
pub enum ParameterValue {
    /// `<ssv:Real value unit>`.
    Real {
        /// The value.
        value: f64,
        /// Its unit, if given.
        unit: Option<String>,
    },
    /// `<ssv:Integer value>`.
    Integer(i32),
    /// `<ssv:Boolean value>`.
    Boolean(bool),
    /// `<ssv:String value>`.
    String(String),
    /// `<ssv:Enumeration value>`: an item name.
    Enumeration(String),
}

fn xml_error(file: &str, e: xml::XmlError) -> SspError {
    if e.bound {
        return SspError::XmlBound {
            file: file.to_string(),
            line: e.line,
            column: e.column,
            problem: e.message,
        };
    }
    SspError::MalformedXml {
        file: file.to_string(),
        line: e.line,
        column: e.column,
        message: e.message,
    }
}

struct Ctx<'a> {
    file: &'a str,
}

impl Ctx<'_> {
    fn invalid(&self, node: &Node, what: String) -> SspError {
        SspError::Invalid {
            file: self.file.to_string(),
            line: node.line,
            message: format!("<{}>: {what}", node.name),
        }
    }

    fn required<'n>(&self, node: &'n Node, key: &str) -> Result<&'n str, SspError> {
        node.attr(key)
            .ok_or_else(|| self.invalid(node, format!("the required attribute {key} is missing")))
    }

    fn f64(&self, node: &Node, key: &str) -> Result<Option<f64>, SspError> {
        node.attr(key)
            .map(|v| {
                let t = v.trim();
                match t {
                    "INF" => Ok(f64::INFINITY),
                    "-INF" => Ok(f64::NEG_INFINITY),
                    _ => t
                        .parse::<f64>()
                        .map_err(|_| self.invalid(node, format!("{key}=\"{v}\" is not a number"))),
                }
            })
            .transpose()
    }

    fn int(&self, node: &Node, key: &str) -> Result<Option<i32>, SspError> {
        node.attr(key)
            .map(|v| {
                v.trim()
                    .parse::<i32>()
                    .map_err(|_| self.invalid(node, format!("{key}=\"{v}\" is not an integer")))
            })
            .transpose()
    }

    fn bool(&self, node: &Node, key: &str) -> Result<Option<bool>, SspError> {
        node.attr(key)
            .map(|v| match v.trim() {
                "true" | "1" => Ok(true),
                "false" | "0" => Ok(false),
                _ => Err(self.invalid(node, format!("{key}=\"{v}\" is not true or false"))),
            })
            .transpose()
    }

    fn units(&self, node: Option<&Node>) -> Result<Vec<SspUnit>, SspError> {
        let Some(node) = node else {
            return Ok(vec![]);
        };
        node.children_named("Unit")
            .map(|u| {
                let name = self.required(u, "name")?.to_string();
                let b = u.child("BaseUnit").ok_or_else(|| {
                    self.invalid(u, format!("unit '{name}' has no <ssc:BaseUnit>"))
                })?;
                let e = |k: &str| -> Result<i32, SspError> { Ok(self.int(b, k)?.unwrap_or(0)) };
                let base_unit = BaseUnit {
                    kg: e("kg")?,
                    m: e("m")?,
                    s: e("s")?,
                    a: e("A")?,
                    k: e("K")?,
                    mol: e("mol")?,
                    cd: e("cd")?,
                    rad: e("rad")?,
                    factor: self.f64(b, "factor")?.unwrap_or(1.0),
                    offset: self.f64(b, "offset")?.unwrap_or(0.0),
                };
                base_unit
                    .check_conversion()
                    .map_err(|problem| self.invalid(b, format!("unit '{name}': {problem}")))?;
                Ok(SspUnit { base_unit, name })
            })
            .collect()
    }

    /// `<ssc:LinearTransformation factor offset>`, both finite.
    fn linear_transformation(&self, t: &Node) -> Result<(f64, f64), SspError> {
        let factor = self.f64(t, "factor")?.unwrap_or(1.0);
        let offset = self.f64(t, "offset")?.unwrap_or(0.0);
        if !(factor.is_finite() && offset.is_finite()) {
            return Err(self.invalid(
                t,
                format!(
                    "factor {factor} and offset {offset}: both must be finite numbers (the connection computes factor * value + offset)"
                ),
            ));
        }
        Ok((factor, offset))
    }

    /// `<ssd:DefaultExperiment startTime stopTime>`: finite times, the stop after the start (0 when
    /// absent, as SSP 1.0 defines it), checked as an FMU's is ([`crate::DefaultExperiment::check`]).
    fn default_experiment(&self, d: &Node) -> Result<SspDefaultExperiment, SspError> {
        let de = SspDefaultExperiment {
            start_time: self.f64(d, "startTime")?,
            stop_time: self.f64(d, "stopTime")?,
        };
        crate::DefaultExperiment {
            start_time: de.start_time,
            stop_time: de.stop_time,
            tolerance: None,
            step_size: None,
        }
        .check()
        .map_err(|problem| {
            self.invalid(
                d,
                format!("{problem}; fix the experiment or remove the element"),
            )
        })?;
        Ok(de)
    }

    fn connectors(&self, node: &Node) -> Result<Vec<Connector>, SspError> {
        let Some(list) = node.child("Connectors") else {
            return Ok(vec![]);
        };
        list.children_named("Connector")
            .map(|c| {
                let name = self.required(c, "name")?.to_string();
                let kind = match self.required(c, "kind")? {
                    "input" => ConnectorKind::Input,
                    "output" => ConnectorKind::Output,
                    "parameter" => ConnectorKind::Parameter,
                    "calculatedParameter" => ConnectorKind::CalculatedParameter,
                    "inout" => ConnectorKind::Inout,
                    other => {
                        return Err(self.invalid(
                            c,
                            format!(
                                "kind=\"{other}\" of connector '{name}' is not input, output, parameter, calculatedParameter or inout"
                            ),
                        ));
                    }
                };
                let connector_type = c.children.iter().find_map(|t| match t.name.as_str() {
                    "Real" => Some(ConnectorType::Real {
                        unit: t.attr("unit").map(str::to_string),
                    }),
                    "Integer" => Some(ConnectorType::Integer),
                    "Boolean" => Some(ConnectorType::Boolean),
                    "String" => Some(ConnectorType::String),
                    "Enumeration" => Some(ConnectorType::Enumeration),
                    "Binary" => Some(ConnectorType::Binary),
                    _ => None,
                });
                Ok(Connector {
                    name,
                    kind,
                    connector_type,
                })
            })
            .collect()
    }

    fn bindings(&self, node: &Node) -> Result<Vec<ParameterBinding>, SspError> {
        let Some(list) = node.child("ParameterBindings") else {
            return Ok(vec![]);
        };
        list.children_named("ParameterBinding")
            .map(|b| {
                if let Some(t) = b.attr("type")
                    && t != "application/x-ssp-parameter-set"
                {
                    return Err(self.invalid(
                        b,
                        format!("parameter binding of type '{t}': only application/x-ssp-parameter-set (.ssv) is supported"),
                    ));
                }
                if b.attr("sourceBase") == Some("component") {
                    return Err(self.invalid(
                        b,
                        "sourceBase=\"component\" (a parameter file inside the FMU) is not supported: put the .ssv in the SSP".into(),
                    ));
                }
                if b.child("ParameterMapping").is_some() {
                    return Err(self.invalid(
                        b,
                        "parameter mappings (.ssm) are not supported: name the parameters as the FMU does".into(),
                    ));
                }
                let inline = match b.child("ParameterValues") {
                    Some(v) => match v.child("ParameterSet") {
                        Some(set) => Some(self.parameter_set(set)?),
                        None => None,
                    },
                    None => None,
                };
                let source = b.attr("source").map(str::to_string);
                if source.is_none() && inline.is_none() {
                    return Err(self.invalid(
                        b,
                        "a parameter binding needs a source=\"....ssv\" or inline <ssd:ParameterValues>".into(),
                    ));
                }
                Ok(ParameterBinding {
                    source,
                    prefix: b.attr("prefix").unwrap_or("").to_string(),
                    inline,
                })
            })
            .collect()
    }

    fn parameter_set(&self, node: &Node) -> Result<ParameterSet, SspError> {
        if node.name != "ParameterSet" {
            return Err(self.invalid(node, "the root element must be <ssv:ParameterSet>".into()));
        }
        let params = node
            .child("Parameters")
            .ok_or_else(|| self.invalid(node, "<ssv:Parameters> is missing".into()))?;
        let mut parameters = vec![];
        for p in params.children_named("Parameter") {
            let name = self.required(p, "name")?.to_string();
            let Some(t) = p.children.first() else {
                return Err(self.invalid(p, format!("parameter '{name}' has no value element")));
            };
            let value_attr = || self.required(t, "value");
            let value = match t.name.as_str() {
                "Real" => ParameterValue::Real {
                    value: self.f64(t, "value")?.ok_or_else(|| {
                        self.invalid(t, format!("parameter '{name}' has no value"))
                    })?,
                    unit: t.attr("unit").map(str::to_string),
                },
                "Integer" => {
                    ParameterValue::Integer(self.int(t, "value")?.ok_or_else(|| {
                        self.invalid(t, format!("parameter '{name}' has no value"))
                    })?)
                }
                "Boolean" => {
                    ParameterValue::Boolean(self.bool(t, "value")?.ok_or_else(|| {
                        self.invalid(t, format!("parameter '{name}' has no value"))
                    })?)
                }
                "String" => ParameterValue::String(value_attr()?.to_string()),
                "Enumeration" => ParameterValue::Enumeration(value_attr()?.to_string()),
                other => {
                    return Err(self.invalid(
                        t,
                        format!("parameter '{name}': value type <{other}> is not supported"),
                    ));
                }
            };
            parameters.push(Parameter { name, value });
        }
        Ok(ParameterSet {
            name: node.attr("name").unwrap_or("").to_string(),
            parameters,
            units: self.units(node.child("Units"))?,
        })
    }
}

impl SystemStructure {
    /// Parses `SystemStructure.ssd` text (`file` names it in messages).
    pub fn parse(text: &str, file: &str) -> Result<SystemStructure, SspError> {
        let root = xml::parse(text).map_err(|e| xml_error(file, e))?;
        let cx = Ctx { file };
        if root.name != "SystemStructureDescription" {
            return Err(cx.invalid(
                &root,
                "the root element must be <ssd:SystemStructureDescription>".into(),
            ));
        }
        let version = cx.required(&root, "version")?.to_string();
        if !version.starts_with("1.") {
            return Err(SspError::UnsupportedVersion { found: version });
        }
        let name = cx.required(&root, "name")?.to_string();
        let sys = root
            .child("System")
            .ok_or_else(|| cx.invalid(&root, "the <ssd:System> element is missing".into()))?;
        let mut components = vec![];
        if let Some(elements) = sys.child("Elements") {
            for e in &elements.children {
                match e.name.as_str() {
                    "Component" => {
                        let component_type = e
                            .attr("type")
                            .unwrap_or("application/x-fmu-sharedlibrary")
                            .to_string();
                        components.push(Component {
                            name: cx.required(e, "name")?.to_string(),
                            source: cx.required(e, "source")?.to_string(),
                            component_type,
                            connectors: cx.connectors(e)?,
                            parameter_bindings: cx.bindings(e)?,
                        });
                    }
                    "System" => {
                        return Err(cx.invalid(
                            e,
                            "nested systems are not supported: flatten the system so that every element is a component".into(),
                        ));
                    }
                    "SignalDictionaryReference" => {
                        return Err(cx.invalid(e, "signal dictionaries are not supported".into()));
                    }
                    _ => {}
                }
            }
        }
        let mut connections = vec![];
        if let Some(list) = sys.child("Connections") {
            for c in list.children_named("Connection") {
                let linear = match c.child("LinearTransformation") {
                    Some(t) => Some(cx.linear_transformation(t)?),
                    None => None,
                };
                for other in [
                    "BooleanMappingTransformation",
                    "IntegerMappingTransformation",
                    "EnumerationMappingTransformation",
                ] {
                    if c.child(other).is_some() {
                        return Err(cx.invalid(
                            c,
                            format!("<ssc:{other}> is not supported (only LinearTransformation)"),
                        ));
                    }
                }
                connections.push(Connection {
                    start_element: c.attr("startElement").map(str::to_string),
                    start_connector: cx.required(c, "startConnector")?.to_string(),
                    end_element: c.attr("endElement").map(str::to_string),
                    end_connector: cx.required(c, "endConnector")?.to_string(),
                    suppress_unit_conversion: cx
                        .bool(c, "suppressUnitConversion")?
                        .unwrap_or(false),
                    linear_transformation: linear,
                });
            }
        }
        let default_experiment = match root.child("DefaultExperiment") {
            Some(d) => Some(cx.default_experiment(d)?),
            None => None,
        };
        Ok(SystemStructure {
            name,
            version,
            system: System {
                name: cx.required(sys, "name")?.to_string(),
                connectors: cx.connectors(sys)?,
                parameter_bindings: cx.bindings(sys)?,
                components,
                connections,
            },
            units: cx.units(root.child("Units"))?,
            default_experiment,
        })
    }
}

impl ParameterSet {
    /// Parses an `.ssv` file's text (`file` names it in messages).
    pub fn parse(text: &str, file: &str) -> Result<ParameterSet, SspError> {
        let root = xml::parse(text).map_err(|e| xml_error(file, e))?;
        Ctx { file }.parameter_set(&root)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SSD: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="t">
  <ssd:System name="root">
    <ssd:ParameterBindings><ssd:ParameterBinding source="resources/p.ssv"/></ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="a" source="resources/a.fmu">
        <ssd:Connectors>
          <ssd:Connector name="y" kind="output"><ssc:Real unit="rad"/></ssd:Connector>
          <ssd:Connector name="flag" kind="output"><ssc:Boolean/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="b" source="resources/b.fmu">
        <ssd:Connectors><ssd:Connector name="u" kind="input"/></ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="inline"><ssv:Parameters>
            <ssv:Parameter name="k"><ssv:Real value="3" unit="deg"/></ssv:Parameter>
            <ssv:Parameter name="n"><ssv:Integer value="-2"/></ssv:Parameter>
            <ssv:Parameter name="on"><ssv:Boolean value="true"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u">
        <ssc:LinearTransformation factor="2" offset="0.5"/>
      </ssd:Connection>
    </ssd:Connections>
  </ssd:System>
  <ssd:Units><ssc:Unit name="rad"><ssc:BaseUnit rad="1"/></ssc:Unit>
    <ssc:Unit name="deg"><ssc:BaseUnit rad="1" factor="0.017453292519943295"/></ssc:Unit></ssd:Units>
  <ssd:DefaultExperiment startTime="0" stopTime="12"/>
</ssd:SystemStructureDescription>"#;

    #[test]
    fn parses_components_connections_units_and_bindings() {
        let s = SystemStructure::parse(SSD, "SystemStructure.ssd").unwrap();
        assert_eq!(s.name, "t");
        assert_eq!(s.system.components.len(), 2);
        let a = &s.system.components[0];
        assert_eq!(a.source, "resources/a.fmu");
        assert_eq!(a.component_type, "application/x-fmu-sharedlibrary");
        assert_eq!(
            a.connectors[0].connector_type,
            Some(ConnectorType::Real {
                unit: Some("rad".into())
            })
        );
        assert_eq!(a.connectors[1].connector_type, Some(ConnectorType::Boolean));
        let c = &s.system.connections[0];
        assert_eq!(c.label(), "a.y -> b.u");
        assert_eq!(c.linear_transformation, Some((2.0, 0.5)));
        assert_eq!(s.units[1].base_unit.factor, 0.017453292519943295);
        assert_eq!(s.default_experiment.unwrap().stop_time, Some(12.0));
        assert_eq!(
            s.system.parameter_bindings[0].source.as_deref(),
            Some("resources/p.ssv")
        );
        let set = s.system.components[1].parameter_bindings[0]
            .inline
            .as_ref()
            .unwrap();
        assert_eq!(
            set.parameters[0].value,
            ParameterValue::Real {
                value: 3.0,
                unit: Some("deg".into())
            }
        );
        assert_eq!(set.parameters[1].value, ParameterValue::Integer(-2));
        assert_eq!(set.parameters[2].value, ParameterValue::Boolean(true));
    }

    #[test]
    fn refuses_bad_documents_with_their_position() {
        let e = SystemStructure::parse(&SSD.replace("</ssd:Elements>", "</ssd:Element>"), "x.ssd")
            .unwrap_err();
        assert!(matches!(e, SspError::MalformedXml { .. }), "{e}");
        assert!(e.to_string().contains("x.ssd"), "{e}");
        let e = SystemStructure::parse(
            &SSD.replace(r#"kind="input""#, r#"kind="sideways""#),
            "x.ssd",
        )
        .unwrap_err();
        assert!(e.to_string().contains("sideways"), "{e}");
        let e = SystemStructure::parse(
            &SSD.replace(r#"version="1.0" name="t""#, r#"version="2.0" name="t""#),
            "x.ssd",
        )
        .unwrap_err();
        assert!(matches!(e, SspError::UnsupportedVersion { .. }), "{e}");
        let e = SystemStructure::parse(&SSD.replace(r#" source="resources/a.fmu""#, ""), "x.ssd")
            .unwrap_err();
        assert!(e.to_string().contains("source"), "{e}");
    }
}
