//! Writing SSP files: the typed structs of [`super::ssd`] back to XML (quick-xml does the escaping),
//! `.ssp` archives, and a copy of an `.ssp` with some parameter values and resources replaced.

use std::collections::HashMap;
use std::io::{Read, Write};
use std::path::Path;

use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};

use super::ssd::{
    Component, Connection, Connector, ConnectorType, ParameterBinding, ParameterSet,
    ParameterValue, SspUnit, SystemStructure,
};
use super::{SSD_NAME, SspError};
use crate::FmiError;
use crate::xml_edit::{AttributeEdit, VALUE_ELEMENTS};

const NS_SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const NS_SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
const NS_SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";

/// Shortest text that parses back to exactly `v` (xs:double).
pub fn format_f64(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else if v == f64::INFINITY {
        "INF".into()
    } else if v == f64::NEG_INFINITY {
        "-INF".into()
    } else {
        format!("{v:?}")
    }
}

struct Xml {
    w: quick_xml::Writer<Vec<u8>>,
}

impl Xml {
    fn new() -> Xml {
        let mut w = quick_xml::Writer::new_with_indent(Vec::new(), b' ', 2);
        w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))
            .expect("writing to a Vec cannot fail");
        Xml { w }
    }

    fn start(&mut self, name: &str, attrs: &[(&str, &str)]) {
        let e = BytesStart::new(name).with_attributes(attrs.iter().copied());
        self.w
            .write_event(Event::Start(e))
            .expect("writing to a Vec cannot fail");
    }

    fn empty(&mut self, name: &str, attrs: &[(&str, &str)]) {
        let e = BytesStart::new(name).with_attributes(attrs.iter().copied());
        self.w
            .write_event(Event::Empty(e))
            .expect("writing to a Vec cannot fail");
    }

    fn end(&mut self, name: &str) {
        self.w
            .write_event(Event::End(BytesEnd::new(name)))
            .expect("writing to a Vec cannot fail");
    }

    fn finish(self) -> String {
        let mut s = String::from_utf8(self.w.into_inner()).expect("we wrote UTF-8");
        s.push('\n');
        s
    }

    fn units(&mut self, element: &str, units: &[SspUnit]) {
        if units.is_empty() {
            return;
        }
        self.start(element, &[]);
        for u in units {
            self.start("ssc:Unit", &[("name", &u.name)]);
            let b = &u.base_unit;
            let mut attrs: Vec<(&str, String)> = vec![];
            for (k, e) in [
                ("kg", b.kg),
                ("m", b.m),
                ("s", b.s),
                ("A", b.a),
                ("K", b.k),
                ("mol", b.mol),
                ("cd", b.cd),
                ("rad", b.rad),
            ] {
                if e != 0 {
                    attrs.push((k, e.to_string()));
                }
            }
            if b.factor != 1.0 {
                attrs.push(("factor", format_f64(b.factor)));
            }
            if b.offset != 0.0 {
                attrs.push(("offset", format_f64(b.offset)));
            }
            let refs: Vec<(&str, &str)> = attrs.iter().map(|(k, v)| (*k, v.as_str())).collect();
            self.empty("ssc:BaseUnit", &refs);
            self.end("ssc:Unit");
        }
        self.end(element);
    }

    fn connectors(&mut self, list: &[Connector]) {
        if list.is_empty() {
            return;
        }
        self.start("ssd:Connectors", &[]);
        for c in list {
            let attrs = [("name", c.name.as_str()), ("kind", c.kind.as_str())];
            match &c.connector_type {
                None => self.empty("ssd:Connector", &attrs),
                Some(t) => {
                    self.start("ssd:Connector", &attrs);
                    match t {
                        ConnectorType::Real { unit: Some(u) } => {
                            self.empty("ssc:Real", &[("unit", u)])
                        }
                        ConnectorType::Real { unit: None } => self.empty("ssc:Real", &[]),
                        ConnectorType::Integer => self.empty("ssc:Integer", &[]),
                        ConnectorType::Boolean => self.empty("ssc:Boolean", &[]),
                        ConnectorType::String => self.empty("ssc:String", &[]),
                        ConnectorType::Enumeration => {
                            // The schema requires the enumeration's name; we do not keep it, so the
                            // FMU's type applies (a connector may omit its type).
                        }
                        ConnectorType::Binary => self.empty("ssc:Binary", &[]),
                    }
                    self.end("ssd:Connector");
                }
            }
        }
        self.end("ssd:Connectors");
    }

    fn bindings(&mut self, list: &[ParameterBinding]) {
        if list.is_empty() {
            return;
        }
        self.start("ssd:ParameterBindings", &[]);
        for b in list {
            let mut attrs: Vec<(&str, &str)> = vec![];
            if let Some(s) = &b.source {
                attrs.push(("source", s));
            }
            if !b.prefix.is_empty() {
                attrs.push(("prefix", &b.prefix));
            }
            match &b.inline {
                None => self.empty("ssd:ParameterBinding", &attrs),
                Some(set) => {
                    self.start("ssd:ParameterBinding", &attrs);
                    self.start("ssd:ParameterValues", &[]);
                    self.parameter_set(set, false);
                    self.end("ssd:ParameterValues");
                    self.end("ssd:ParameterBinding");
                }
            }
        }
        self.end("ssd:ParameterBindings");
    }

    fn parameter_set(&mut self, set: &ParameterSet, root: bool) {
        let mut attrs = vec![("version", "1.0"), ("name", set.name.as_str())];
        if root {
            attrs.splice(0..0, [("xmlns:ssc", NS_SSC), ("xmlns:ssv", NS_SSV)]);
        }
        self.start("ssv:ParameterSet", &attrs);
        self.start("ssv:Parameters", &[]);
        for p in &set.parameters {
            self.start("ssv:Parameter", &[("name", &p.name)]);
            match &p.value {
                ParameterValue::Real { value, unit } => {
                    let v = format_f64(*value);
                    match unit {
                        Some(u) => self.empty("ssv:Real", &[("value", &v), ("unit", u)]),
                        None => self.empty("ssv:Real", &[("value", &v)]),
                    }
                }
                ParameterValue::Integer(i) => {
                    self.empty("ssv:Integer", &[("value", &i.to_string())])
                }
                ParameterValue::Boolean(b) => self.empty(
                    "ssv:Boolean",
                    &[("value", if *b { "true" } else { "false" })],
                ),
                ParameterValue::String(s) => self.empty("ssv:String", &[("value", s)]),
                ParameterValue::Enumeration(s) => self.empty("ssv:Enumeration", &[("value", s)]),
            }
            self.end("ssv:Parameter");
        }
        self.end("ssv:Parameters");
        self.units("ssv:Units", &set.units);
        self.end("ssv:ParameterSet");
    }

    fn component(&mut self, c: &Component) {
        self.start(
            "ssd:Component",
            &[
                ("name", &c.name),
                ("type", &c.component_type),
                ("source", &c.source),
            ],
        );
        self.connectors(&c.connectors);
        self.bindings(&c.parameter_bindings);
        self.end("ssd:Component");
    }

    fn connection(&mut self, c: &Connection) {
        let mut attrs: Vec<(&str, &str)> = vec![];
        if let Some(e) = &c.start_element {
            attrs.push(("startElement", e));
        }
        attrs.push(("startConnector", &c.start_connector));
        if let Some(e) = &c.end_element {
            attrs.push(("endElement", e));
        }
        attrs.push(("endConnector", &c.end_connector));
        if c.suppress_unit_conversion {
            attrs.push(("suppressUnitConversion", "true"));
        }
        match c.linear_transformation {
            None => self.empty("ssd:Connection", &attrs),
            Some((f, o)) => {
                self.start("ssd:Connection", &attrs);
                let (f, o) = (format_f64(f), format_f64(o));
                self.empty(
                    "ssc:LinearTransformation",
                    &[("factor", &f), ("offset", &o)],
                );
                self.end("ssd:Connection");
            }
        }
    }
}

impl SystemStructure {
    /// The SSP 1.0 `SystemStructure.ssd` text (schema element order; valid against the SSP 1.0 XSD).
    pub fn to_xml(&self) -> String {
        let mut x = Xml::new();
        x.start(
            "ssd:SystemStructureDescription",
            &[
                ("xmlns:ssc", NS_SSC),
                ("xmlns:ssd", NS_SSD),
                ("xmlns:ssv", NS_SSV),
                ("version", &self.version),
                ("name", &self.name),
                ("generationTool", "gaitfmu"),
            ],
        );
        let s = &self.system;
        x.start("ssd:System", &[("name", &s.name)]);
        x.connectors(&s.connectors);
        x.bindings(&s.parameter_bindings);
        if !s.components.is_empty() {
            x.start("ssd:Elements", &[]);
            for c in &s.components {
                x.component(c);
            }
            x.end("ssd:Elements");
        }
        if !s.connections.is_empty() {
            x.start("ssd:Connections", &[]);
            for c in &s.connections {
                x.connection(c);
            }
            x.end("ssd:Connections");
        }
        x.end("ssd:System");
        x.units("ssd:Units", &self.units);
        if let Some(d) = &self.default_experiment {
            let (a, b) = (d.start_time.map(format_f64), d.stop_time.map(format_f64));
            let mut attrs = vec![];
            if let Some(a) = &a {
                attrs.push(("startTime", a.as_str()));
            }
            if let Some(b) = &b {
                attrs.push(("stopTime", b.as_str()));
            }
            x.empty("ssd:DefaultExperiment", &attrs);
        }
        x.end("ssd:SystemStructureDescription");
        x.finish()
    }
}

impl ParameterSet {
    /// The `.ssv` text of this parameter set (valid against the SSP 1.0 SSV schema).
    pub fn to_xml(&self) -> String {
        let mut x = Xml::new();
        x.parameter_set(self, true);
        x.finish()
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SspError + '_ {
    move |error| SspError::Io {
        path: path.to_path_buf(),
        error,
    }
}

fn zip_err(path: &Path) -> impl Fn(zip::result::ZipError) -> SspError + '_ {
    move |e| SspError::Io {
        path: path.to_path_buf(),
        error: std::io::Error::other(e),
    }
}

/// Writes an `.ssp` archive: `SystemStructure.ssd` first, then `files` (name inside the archive, bytes),
/// deflated, through a temporary file renamed into place.
pub fn write_archive(dst: &Path, ssd: &str, files: &[(String, Vec<u8>)]) -> Result<(), SspError> {
    let dir = match dst.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let tmp = tempfile::NamedTempFile::new_in(&dir).map_err(io(&dir))?;
    let mut w = zip::ZipWriter::new(tmp);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .unix_permissions(0o644);
    w.start_file(SSD_NAME, opts).map_err(zip_err(dst))?;
    w.write_all(ssd.as_bytes()).map_err(io(dst))?;
    let mut dirs: Vec<String> = vec![];
    for (name, bytes) in files {
        if let Some((d, _)) = name.rsplit_once('/')
            && !dirs.iter().any(|x| x == d)
        {
            w.add_directory(format!("{d}/"), opts)
                .map_err(zip_err(dst))?;
            dirs.push(d.to_string());
        }
        w.start_file(name.as_str(), opts).map_err(zip_err(dst))?;
        w.write_all(bytes).map_err(io(dst))?;
    }
    let tmp = w.finish().map_err(zip_err(dst))?;
    tmp.persist(dst).map_err(|e| SspError::Io {
        path: dst.to_path_buf(),
        error: e.error,
    })?;
    Ok(())
}

/// Rewrites the `value` of the named parameters in a parameter-set text, event by event (everything
/// else is kept). `values` maps a parameter's name in this file to its new value text.
fn rewrite_ssv(
    text: &str,
    file: &str,
    values: &HashMap<String, String>,
) -> Result<String, SspError> {
    crate::xml_edit::edit_attribute(
        text,
        &AttributeEdit {
            owner: b"Parameter",
            children: VALUE_ELEMENTS,
            attribute: "value",
            new_value: &|name| values.get(name).map(String::as_str),
        },
    )
    .map_err(|e| {
        let (line, column) = e.line_column(text);
        SspError::MalformedXml {
            file: file.to_string(),
            line,
            column,
            message: e.message,
        }
    })
}

/// Writes `dst`: a copy of the `.ssp` `src` in which the entries named in `replace` get new bytes, and
/// every `.ssv` the SSD binds gets the new `values` (`component.variable` -> value, Reals written in the
/// unit the file already uses for them are converted by the caller) for the parameters it sets. Entries
/// are otherwise copied byte for byte.
pub fn write_with_parameters(
    src: &Path,
    dst: &Path,
    replace: &[(String, Vec<u8>)],
    values: &[(String, f64)],
) -> Result<(), SspError> {
    let ssp = super::Ssp::open(src)?;
    // Which file sets which full name under which local name.
    let mut per_file: HashMap<String, HashMap<String, String>> = HashMap::new();
    let sys = &ssp.structure().system;
    let owners = std::iter::once((None, &sys.parameter_bindings)).chain(
        sys.components
            .iter()
            .map(|c| (Some(c.name.as_str()), &c.parameter_bindings)),
    );
    for (owner, bindings) in owners {
        for b in bindings {
            let Some(source) = &b.source else {
                if let Some(set) = &b.inline {
                    for p in &set.parameters {
                        let full = match owner {
                            Some(o) => format!("{o}.{}{}", b.prefix, p.name),
                            None => format!("{}{}", b.prefix, p.name),
                        };
                        if values.iter().any(|(n, _)| *n == full) {
                            return Err(SspError::Parameter {
                                name: full,
                                problem: "is set inline in SystemStructure.ssd; only .ssv files can be rewritten (move it into an .ssv)".into(),
                            });
                        }
                    }
                }
                continue;
            };
            let file = ssp
                .extracted_dir()
                .join(source.strip_prefix("./").unwrap_or(source));
            let text = std::fs::read_to_string(&file).map_err(io(&file))?;
            let set = ParameterSet::parse(&text, source)?;
            for p in &set.parameters {
                let full = match owner {
                    Some(o) => format!("{o}.{}{}", b.prefix, p.name),
                    None => format!("{}{}", b.prefix, p.name),
                };
                if let Some((_, v)) = values.iter().find(|(n, _)| *n == full) {
                    if let ParameterValue::Real { unit: Some(u), .. } = &p.value {
                        let (ci, var) = ssp.variable(&full)?;
                        let md = ssp.components()[ci].fmu.model_description();
                        if md.unit_of(var) != Some(u.as_str()) {
                            return Err(SspError::Parameter {
                                name: full,
                                problem: format!(
                                    "{source} gives it in '{u}', not in the FMU's unit: cannot rewrite it"
                                ),
                            });
                        }
                    }
                    per_file
                        .entry(source.strip_prefix("./").unwrap_or(source).to_string())
                        .or_default()
                        .insert(p.name.clone(), format_f64(*v));
                }
            }
        }
    }
    let mut zip =
        zip::ZipArchive::new(std::fs::File::open(src).map_err(io(src))?).map_err(zip_err(src))?;
    let dir = match dst.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let tmp = tempfile::NamedTempFile::new_in(&dir).map_err(io(&dir))?;
    let mut w = zip::ZipWriter::new(tmp);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .unix_permissions(0o644);
    for i in 0..zip.len() {
        let name = zip
            .by_index_raw(i)
            .map_err(zip_err(src))?
            .name()
            .to_string();
        if let Some((_, bytes)) = replace.iter().find(|(n, _)| *n == name) {
            w.start_file(name.as_str(), opts).map_err(zip_err(dst))?;
            w.write_all(bytes).map_err(io(dst))?;
        } else if let Some(map) = per_file.get(&name) {
            let mut text = String::new();
            // Bounded as opening bounds the whole archive: a deflated entry can claim any size.
            let limit = crate::DEFAULT_MAX_EXTRACTED_BYTES;
            zip.by_index(i)
                .map_err(zip_err(src))?
                .take(limit + 1)
                .read_to_string(&mut text)
                .map_err(io(src))?;
            if text.len() as u64 > limit {
                return Err(SspError::Archive {
                    archive: src.to_path_buf(),
                    error: FmiError::TooLarge {
                        archive: src.to_path_buf(),
                        limit,
                    },
                });
            }
            let new = rewrite_ssv(&text, &name, map)?;
            w.start_file(name.as_str(), opts).map_err(zip_err(dst))?;
            w.write_all(new.as_bytes()).map_err(io(dst))?;
        } else {
            let entry = zip.by_index_raw(i).map_err(zip_err(src))?;
            w.raw_copy_file(entry).map_err(zip_err(dst))?;
        }
    }
    let tmp = w.finish().map_err(zip_err(dst))?;
    tmp.persist(dst).map_err(|e| SspError::Io {
        path: dst.to_path_buf(),
        error: e.error,
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ssp::ssd::{ConnectorKind, Parameter, SspDefaultExperiment, System};

    #[test]
    fn ssd_and_ssv_round_trip_through_the_parser() {
        let s = SystemStructure {
            name: "n & m".into(),
            version: "1.0".into(),
            system: System {
                name: "sys".into(),
                connectors: vec![],
                parameter_bindings: vec![ParameterBinding {
                    source: Some("resources/p.ssv".into()),
                    prefix: String::new(),
                    inline: None,
                }],
                components: vec![Component {
                    name: "a".into(),
                    component_type: "application/x-fmu-sharedlibrary".into(),
                    source: "resources/a.fmu".into(),
                    connectors: vec![
                        Connector {
                            name: "y".into(),
                            kind: ConnectorKind::Output,
                            connector_type: Some(ConnectorType::Real {
                                unit: Some("deg".into()),
                            }),
                        },
                        Connector {
                            name: "b".into(),
                            kind: ConnectorKind::Output,
                            connector_type: Some(ConnectorType::Boolean),
                        },
                    ],
                    parameter_bindings: vec![],
                }],
                connections: vec![Connection {
                    start_element: Some("a".into()),
                    start_connector: "y".into(),
                    end_element: Some("a".into()),
                    end_connector: "u".into(),
                    suppress_unit_conversion: true,
                    linear_transformation: Some((2.0, -0.1)),
                }],
            },
            units: vec![SspUnit {
                name: "deg".into(),
                base_unit: crate::BaseUnit {
                    kg: 0,
                    m: 0,
                    s: 0,
                    a: 0,
                    k: 0,
                    mol: 0,
                    cd: 0,
                    rad: 1,
                    factor: 0.017453292519943295,
                    offset: 0.0,
                },
            }],
            default_experiment: Some(SspDefaultExperiment {
                start_time: Some(0.0),
                stop_time: Some(12.0),
            }),
        };
        let text = s.to_xml();
        assert_eq!(SystemStructure::parse(&text, "x").unwrap(), s, "{text}");
        let set = ParameterSet {
            name: "p".into(),
            parameters: vec![
                Parameter {
                    name: "a.k".into(),
                    value: ParameterValue::Real {
                        value: 0.1 + 0.2,
                        unit: Some("deg".into()),
                    },
                },
                Parameter {
                    name: "a.e".into(),
                    value: ParameterValue::Enumeration("tree".into()),
                },
                Parameter {
                    name: "a.n".into(),
                    value: ParameterValue::Integer(-3),
                },
            ],
            units: vec![],
        };
        let text = set.to_xml();
        assert_eq!(ParameterSet::parse(&text, "p.ssv").unwrap(), set, "{text}");
        let mut map = HashMap::new();
        map.insert("a.k".to_string(), "7.5".to_string());
        let new =
            ParameterSet::parse(&rewrite_ssv(&text, "p.ssv", &map).unwrap(), "p.ssv").unwrap();
        assert_eq!(
            new.parameters[0].value,
            ParameterValue::Real {
                value: 7.5,
                unit: Some("deg".into())
            }
        );
        assert_eq!(new.parameters[1..], set.parameters[1..]);
    }
}
