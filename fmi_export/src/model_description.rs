//! `modelDescription.xml`, generated from a model's [`ModelInfo`] so the XML and the binary never disagree.

use crate::variables::{BASE_UNITS, Kind, LOG_CATEGORIES, ModelInfo, VarType};
use std::fmt::Write;

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn render<Q>(info: &ModelInfo<Q>, guid: &str) -> String {
    let mut x = String::new();
    let w = &mut x;
    // Writing to a String cannot fail.
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{}" guid="{guid}" description="{}" author="gaitfmu" version="{}" generationTool="{}" variableNamingConvention="flat" numberOfEventIndicators="0">"#,
        escape(info.model_name),
        escape(info.description),
        escape(info.version),
        escape(info.generation_tool),
    );
    let _ = writeln!(
        w,
        r#"  <CoSimulation modelIdentifier="{}" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="{}" canSerializeFMUstate="{}" providesDirectionalDerivative="false"/>"#,
        escape(info.model_identifier),
        info.can_get_and_set_state,
        info.can_get_and_set_state && info.can_serialize_state,
    );
    let _ = writeln!(w, "  <UnitDefinitions>");
    for u in info.units {
        let mut base = String::new();
        for (name, e) in BASE_UNITS.iter().zip(u.exponents) {
            if e != 0 {
                let _ = write!(base, r#" {name}="{e}""#);
            }
        }
        if u.factor != 1.0 {
            let _ = write!(base, r#" factor="{}""#, u.factor);
        }
        if u.offset != 0.0 {
            let _ = write!(base, r#" offset="{}""#, u.offset);
        }
        let _ = writeln!(
            w,
            r#"    <Unit name="{}">
      <BaseUnit{base}/>
    </Unit>"#,
            escape(u.name)
        );
    }
    let _ = writeln!(w, "  </UnitDefinitions>");
    if !info.enumerations.is_empty() {
        let _ = writeln!(w, "  <TypeDefinitions>");
        for e in info.enumerations {
            let _ = writeln!(
                w,
                r#"    <SimpleType name="{}" description="{}">"#,
                escape(e.name),
                escape(e.description)
            );
            let _ = writeln!(w, "      <Enumeration>");
            for (i, (name, description)) in e.items.iter().enumerate() {
                let _ = writeln!(
                    w,
                    r#"        <Item name="{}" value="{}" description="{}"/>"#,
                    escape(name),
                    i + 1,
                    escape(description)
                );
            }
            let _ = writeln!(w, "      </Enumeration>");
            let _ = writeln!(w, "    </SimpleType>");
        }
        let _ = writeln!(w, "  </TypeDefinitions>");
    }
    let _ = writeln!(w, "  <LogCategories>");
    for (name, description) in LOG_CATEGORIES {
        let _ = writeln!(
            w,
            r#"    <Category name="{name}" description="{}"/>"#,
            escape(description)
        );
    }
    let _ = writeln!(w, "  </LogCategories>");
    let _ = writeln!(
        w,
        r#"  <DefaultExperiment startTime="{}" stopTime="{}" stepSize="{}"/>"#,
        info.default_experiment.start_time,
        info.default_experiment.stop_time,
        info.default_experiment.step_size
    );
    let _ = writeln!(w, "  <ModelVariables>");
    for (i, v) in info.variables.iter().enumerate() {
        let continuous = if v.ty == VarType::Real {
            "continuous"
        } else {
            "discrete"
        };
        let (causality, variability, initial) = match v.kind {
            Kind::Tunable => ("parameter", "tunable", Some("exact")),
            Kind::Fixed => ("parameter", "fixed", Some("exact")),
            Kind::Input => ("input", continuous, None),
            Kind::Output => ("output", continuous, Some("calculated")),
        };
        let initial = initial
            .map(|i| format!(r#" initial="{i}""#))
            .unwrap_or_default();
        let _ = writeln!(w, "    <!-- index {} -->", i + 1);
        let _ = writeln!(
            w,
            r#"    <ScalarVariable name="{}" valueReference="{}" description="{}" causality="{causality}" variability="{variability}"{initial}>"#,
            escape(v.name),
            v.vr,
            escape(v.description)
        );
        let mut attrs = String::new();
        if let VarType::Enumeration(t) = v.ty {
            let _ = write!(
                attrs,
                r#" declaredType="{}""#,
                escape(info.enumerations[t].name)
            );
        }
        if let Some(u) = v.unit {
            let _ = write!(attrs, r#" unit="{}""#, escape(u));
        }
        if let Some(s) = v.start {
            match v.ty {
                VarType::Real => {
                    let _ = write!(attrs, r#" start="{s}""#);
                }
                VarType::Integer | VarType::Enumeration(_) => {
                    let _ = write!(attrs, r#" start="{}""#, s as i64);
                }
                VarType::Boolean => {
                    let _ = write!(attrs, r#" start="{}""#, s != 0.0);
                }
            }
        }
        if v.ty != VarType::Boolean {
            let int = v.ty != VarType::Real;
            for (key, bound) in [("min", v.min), ("max", v.max)] {
                match bound {
                    Some(m) if int => {
                        let _ = write!(attrs, r#" {key}="{}""#, m as i64);
                    }
                    Some(m) => {
                        let _ = write!(attrs, r#" {key}="{m}""#);
                    }
                    None => {}
                }
            }
        }
        let tag = match v.ty {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Enumeration(_) => "Enumeration",
            VarType::Boolean => "Boolean",
        };
        let _ = writeln!(w, "      <{tag}{attrs}/>");
        let _ = writeln!(w, "    </ScalarVariable>");
    }
    let _ = writeln!(w, "  </ModelVariables>");
    let _ = writeln!(w, "  <ModelStructure>");
    let outputs: Vec<usize> = info
        .variables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.kind == Kind::Output)
        .map(|(i, _)| i + 1)
        .collect();
    for section in ["Outputs", "InitialUnknowns"] {
        if outputs.is_empty() {
            continue;
        }
        let _ = writeln!(w, "    <{section}>");
        for i in &outputs {
            let deps = if section == "Outputs" && !info.outputs_depend_on_inputs {
                r#" dependencies="""#
            } else {
                ""
            };
            let _ = writeln!(w, r#"      <Unknown index="{i}"{deps}/>"#);
        }
        let _ = writeln!(w, "    </{section}>");
    }
    let _ = writeln!(w, "  </ModelStructure>");
    let _ = writeln!(w, "</fmiModelDescription>");
    x
}

/// FNV-1a over `bytes` from `seed`.
fn fnv1a(seed: u64, bytes: &[u8]) -> u64 {
    let mut h = seed;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The GUID: a hash of the whole model description (with the GUID left out), so it changes whenever the
/// interface does and a binary never accepts a description it was not built with.
pub fn guid<Q>(info: &ModelInfo<Q>) -> String {
    let body = render(info, "");
    let a = fnv1a(0xcbf2_9ce4_8422_2325, body.as_bytes());
    let b = fnv1a(a ^ 0x9e37_79b9_7f4a_7c15, body.as_bytes());
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// The complete `modelDescription.xml`.
pub fn xml<Q>(info: &ModelInfo<Q>) -> String {
    render(info, &guid(info))
}
