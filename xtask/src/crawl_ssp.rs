//! `target/fmu/crawl.ssp`: the CPG driving the ERS-7 as an SSP 1.0 system.
//!
//! Built from the two packaged FMUs' model descriptions, nothing is written by hand: components `cpg`
//! and `ers7` with every output of both (and the plant's inputs) declared as connectors so SSP tools
//! record them, one connection per plant input from the CPG output of the same name, the units the
//! connectors use, a DefaultExperiment of 12 s, and `resources/crawl.ssv` holding every parameter's start
//! value (bound at system level, names `component.variable`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use fmi_import::ssp::ssd::{
    Component, Connection, Connector, ConnectorKind, ConnectorType, Parameter, ParameterBinding,
    ParameterSet, ParameterValue, SspDefaultExperiment, SspUnit, System, SystemStructure,
};
use fmi_import::{Causality, ModelDescription, StartValue, VariableType};

fn connectors(md: &ModelDescription, kinds: &[Causality]) -> Vec<Connector> {
    md.model_variables
        .iter()
        .filter(|v| kinds.contains(&v.causality))
        .filter_map(|v| {
            let connector_type = match v.var_type {
                VariableType::Real => ConnectorType::Real {
                    unit: md.unit_of(v).map(str::to_string),
                },
                VariableType::Integer => ConnectorType::Integer,
                VariableType::Boolean => ConnectorType::Boolean,
                _ => return None,
            };
            Some(Connector {
                name: v.name.clone(),
                kind: if v.causality == Causality::Input {
                    ConnectorKind::Input
                } else {
                    ConnectorKind::Output
                },
                connector_type: Some(connector_type),
            })
        })
        .collect()
}

fn parameters(
    component: &str,
    md: &ModelDescription,
    xml: &str,
    out: &mut Vec<Parameter>,
) -> Result<()> {
    let enums = fmi_import::ssp::enumeration_types(xml);
    for v in md
        .model_variables
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        let name = format!("{component}.{}", v.name);
        let value = match (&v.start, v.var_type) {
            (Some(StartValue::Real(x)), _) => ParameterValue::Real {
                value: *x,
                unit: md.unit_of(v).map(str::to_string),
            },
            (Some(StartValue::Integer(i)), VariableType::Enumeration) => {
                let items = v
                    .declared_type
                    .as_deref()
                    .and_then(|t| enums.get(t))
                    .with_context(|| format!("{name}: Enumeration without items"))?;
                let item = items
                    .iter()
                    .find(|(_, x)| x == i)
                    .with_context(|| format!("{name}: start {i} is not an item"))?;
                ParameterValue::Enumeration(item.0.clone())
            }
            (Some(StartValue::Integer(i)), _) => ParameterValue::Integer(*i),
            (Some(StartValue::Boolean(b)), _) => ParameterValue::Boolean(*b),
            (Some(StartValue::String(s)), _) => ParameterValue::String(s.clone()),
            (None, _) => continue,
        };
        out.push(Parameter { name, value });
    }
    Ok(())
}

/// One FMU of a system: its component name, its model description, and which of its variables become
/// connectors.
struct Part<'a> {
    name: &'a str,
    xml: &'a str,
    md: ModelDescription,
    kinds: &'a [Causality],
}

impl<'a> Part<'a> {
    fn new(name: &'a str, xml: &'a str, kinds: &'a [Causality]) -> Result<Part<'a>> {
        let md = ModelDescription::parse(xml)
            .with_context(|| format!("parsing {name}'s modelDescription.xml"))?;
        Ok(Part {
            name,
            xml,
            md,
            kinds,
        })
    }
}

/// The SSD and the SSV of a system of packaged FMUs: every input connector is wired from the output of the
/// same name of another component (one that no component provides stays unconnected, at the FMU's start
/// value), the units the connectors use, every parameter's start value bound at system level.
fn system_of(name: &str, parts: &[Part], stop_time: f64) -> Result<(String, String)> {
    let lists: Vec<Vec<Connector>> = parts.iter().map(|p| connectors(&p.md, p.kinds)).collect();
    let mut connections = vec![];
    for (to, list) in parts.iter().zip(&lists) {
        for input in list.iter().filter(|c| c.kind == ConnectorKind::Input) {
            let from = parts.iter().zip(&lists).find(|(p, l)| {
                p.name != to.name
                    && l.iter()
                        .any(|c| c.kind == ConnectorKind::Output && c.name == input.name)
            });
            let Some((from, _)) = from else {
                continue;
            };
            connections.push(Connection {
                start_element: Some(from.name.into()),
                start_connector: input.name.clone(),
                end_element: Some(to.name.into()),
                end_connector: input.name.clone(),
                suppress_unit_conversion: false,
                linear_transformation: None,
            });
        }
    }
    let mut units: Vec<SspUnit> = vec![];
    for (part, list) in parts.iter().zip(&lists) {
        for c in list.iter() {
            if let Some(ConnectorType::Real { unit: Some(u) }) = &c.connector_type
                && !units.iter().any(|x| &x.name == u)
            {
                let def = part
                    .md
                    .unit_definitions
                    .iter()
                    .find(|d| &d.name == u)
                    .and_then(|d| d.base_unit.clone())
                    .with_context(|| format!("unit {u} has no BaseUnit in the FMU"))?;
                units.push(SspUnit {
                    name: u.clone(),
                    base_unit: def,
                });
            }
        }
    }
    let mut params = vec![];
    for part in parts {
        parameters(part.name, &part.md, part.xml, &mut params)?;
    }
    let mut ssv_units: Vec<SspUnit> = vec![];
    for p in &params {
        if let ParameterValue::Real { unit: Some(u), .. } = &p.value
            && !ssv_units.iter().any(|x| &x.name == u)
        {
            let def = parts
                .iter()
                .flat_map(|part| part.md.unit_definitions.iter())
                .find(|d| &d.name == u)
                .and_then(|d| d.base_unit.clone())
                .with_context(|| format!("unit {u} has no BaseUnit in the FMUs"))?;
            ssv_units.push(SspUnit {
                name: u.clone(),
                base_unit: def,
            });
        }
    }
    let fmus: Vec<String> = parts.iter().map(|p| format!("{}.fmu", p.name)).collect();
    let ssd = SystemStructure {
        name: name.into(),
        version: "1.0".into(),
        system: System {
            name: name.into(),
            connectors: vec![],
            parameter_bindings: vec![ParameterBinding {
                source: Some(ssv_path(name)),
                prefix: String::new(),
                inline: None,
            }],
            components: parts
                .iter()
                .zip(lists)
                .map(|(p, connectors)| Component {
                    name: p.name.into(),
                    component_type: "application/x-fmu-sharedlibrary".into(),
                    source: format!("resources/{}.fmu", p.name),
                    connectors,
                    parameter_bindings: vec![],
                })
                .collect(),
            connections,
        },
        units,
        default_experiment: Some(SspDefaultExperiment {
            start_time: Some(0.0),
            stop_time: Some(stop_time),
        }),
    };
    let ssv = ParameterSet {
        name: match fmus.split_last() {
            Some((last, rest)) if !rest.is_empty() => {
                format!("start values of {} and {last}", rest.join(", "))
            }
            _ => format!("start values of {}", fmus.join("")),
        },
        parameters: params,
        units: ssv_units,
    };
    Ok((ssd.to_xml(), ssv.to_xml()))
}

/// Where a system's parameter set lives inside its archive.
fn ssv_path(system: &str) -> String {
    format!("resources/{system}.ssv")
}

/// The SSD and the SSV of the crawl system.
pub fn system(cpg_xml: &str, ers7_xml: &str) -> Result<(String, String)> {
    let parts = [
        Part::new("cpg", cpg_xml, &[Causality::Output])?,
        Part::new("ers7", ers7_xml, &[Causality::Input, Causality::Output])?,
    ];
    for input in parts[1]
        .md
        .model_variables
        .iter()
        .filter(|v| v.causality == Causality::Input)
    {
        if !parts[0]
            .md
            .model_variables
            .iter()
            .any(|v| v.causality == Causality::Output && v.name == input.name)
        {
            bail!("ers7 input {} has no CPG output of that name", input.name);
        }
    }
    system_of("crawl", &parts, 12.0)
}

/// The SSD and the SSV of the transition system: the commander's drive and turn into the CPG's inputs, the
/// CPG into the plant, 14 s (the commander's default ramp and turn, see `commander_fmu`).
pub fn transition_system(
    commander_xml: &str,
    cpg_xml: &str,
    ers7_xml: &str,
) -> Result<(String, String)> {
    let parts = [
        Part::new("commander", commander_xml, &[Causality::Output])?,
        Part::new("cpg", cpg_xml, &[Causality::Input, Causality::Output])?,
        Part::new("ers7", ers7_xml, &[Causality::Input, Causality::Output])?,
    ];
    system_of("transition", &parts, 14.0)
}

/// Writes `NAME.ssp` from the SSD, the SSV and the FMUs `fmus` in `out_dir`, and checks that our master opens
/// it.
fn write_archive(
    out_dir: &Path,
    name: &str,
    (ssd, ssv): (String, String),
    fmus: &[&str],
) -> Result<PathBuf> {
    let mut files = vec![];
    for fmu in fmus {
        let p = out_dir.join(format!("{fmu}.fmu"));
        let bytes = std::fs::read(&p).with_context(|| format!("reading {}", p.display()))?;
        files.push((format!("resources/{fmu}.fmu"), bytes));
    }
    files.push((ssv_path(name), ssv.into_bytes()));
    let out = out_dir.join(format!("{name}.ssp"));
    fmi_import::ssp::write_archive(&out, &ssd, &files)?;
    let ssp =
        fmi_import::ssp::Ssp::open(&out).with_context(|| format!("checking {}", out.display()))?;
    eprintln!(
        "wrote {} ({} components, {} connections, {} parameter values)",
        out.display(),
        ssp.components().len(),
        ssp.connections().len(),
        ssp.bound_parameters().len()
    );
    Ok(out)
}

/// Writes `transition.ssp` next to the three FMUs.
pub fn write_transition(
    out_dir: &Path,
    commander_xml: &str,
    cpg_xml: &str,
    ers7_xml: &str,
) -> Result<PathBuf> {
    let system = transition_system(commander_xml, cpg_xml, ers7_xml)?;
    write_archive(out_dir, "transition", system, &["commander", "cpg", "ers7"])
}

/// Writes `crawl.ssp` next to the two FMUs and checks that our master opens it.
pub fn write(out_dir: &Path, cpg_xml: &str, ers7_xml: &str) -> Result<PathBuf> {
    write_archive(
        out_dir,
        "crawl",
        system(cpg_xml, ers7_xml)?,
        &["cpg", "ers7"],
    )
}
