//! `modelDescription.xml`, generated from the variable table so the XML and the binary never disagree.

use crate::variables::{Kind, UNITS, VARIABLES, VarType};
use std::fmt::Write;

/// The FMU's model identifier: the binary is `binaries/linux64/cpg.so`.
pub const MODEL_IDENTIFIER: &str = "cpg";

/// Log categories the FMU understands in `fmi2SetDebugLogging`.
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    (
        "logStatusError",
        "Calls that fail: wrong state, bad arguments, values out of range (always logged)",
    ),
    ("logStatusWarning", "Calls that succeed with a warning"),
    ("logCalls", "Every fmi2 function call with its arguments"),
];

/// Default experiment: 12 s at 1 ms communication steps, the paper's evaluation.
pub const DEFAULT_STOP_TIME: f64 = 12.0;
/// Default communication step (s).
pub const DEFAULT_COMMUNICATION_STEP: f64 = 1e-3;

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn render(guid: &str) -> String {
    let mut x = String::new();
    let w = &mut x;
    // Writing to a String cannot fail.
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="cpg" guid="{guid}" description="Central Pattern Generator for a quadruped crawl: four coupled Hopf oscillators driving the hips and knees of a Sony AIBO ERS-7" author="gaitfmu" version="{}" generationTool="gaitfmu cpg_fmu {}" variableNamingConvention="flat" numberOfEventIndicators="0">"#,
        env!("CARGO_PKG_VERSION"),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        w,
        r#"  <CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>"#
    );
    let _ = writeln!(w, "  <UnitDefinitions>");
    for u in UNITS {
        let mut base = String::new();
        if u.rad != 0 {
            let _ = write!(base, r#" rad="{}""#, u.rad);
        }
        if u.s != 0 {
            let _ = write!(base, r#" s="{}""#, u.s);
        }
        if u.factor != 1.0 {
            let _ = write!(base, r#" factor="{}""#, u.factor);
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
        r#"  <DefaultExperiment startTime="0" stopTime="{DEFAULT_STOP_TIME}" stepSize="{DEFAULT_COMMUNICATION_STEP}"/>"#
    );
    let _ = writeln!(w, "  <ModelVariables>");
    for (i, v) in VARIABLES.iter().enumerate() {
        let (causality, variability, initial) = match (v.kind, v.ty) {
            (Kind::Tunable, _) => ("parameter", "tunable", "exact"),
            (Kind::Fixed, _) => ("parameter", "fixed", "exact"),
            (Kind::Output, VarType::Real) => ("output", "continuous", "calculated"),
            (Kind::Output, VarType::Boolean) => ("output", "discrete", "calculated"),
        };
        let _ = writeln!(w, "    <!-- index {} -->", i + 1);
        let _ = writeln!(
            w,
            r#"    <ScalarVariable name="{}" valueReference="{}" description="{}" causality="{causality}" variability="{variability}" initial="{initial}">"#,
            escape(v.name),
            v.vr,
            escape(v.description)
        );
        let mut attrs = String::new();
        if let Some(u) = v.unit {
            let _ = write!(attrs, r#" unit="{}""#, escape(u));
        }
        if let Some(s) = v.start {
            match v.ty {
                VarType::Real => {
                    let _ = write!(attrs, r#" start="{s}""#);
                }
                VarType::Boolean => {
                    let _ = write!(attrs, r#" start="{}""#, s != 0.0);
                }
            }
        }
        if let Some(m) = v.min {
            let _ = write!(attrs, r#" min="{m}""#);
        }
        if let Some(m) = v.max {
            let _ = write!(attrs, r#" max="{m}""#);
        }
        let tag = match v.ty {
            VarType::Real => "Real",
            VarType::Boolean => "Boolean",
        };
        let _ = writeln!(w, "      <{tag}{attrs}/>");
        let _ = writeln!(w, "    </ScalarVariable>");
    }
    let _ = writeln!(w, "  </ModelVariables>");
    let _ = writeln!(w, "  <ModelStructure>");
    let outputs: Vec<usize> = VARIABLES
        .iter()
        .enumerate()
        .filter(|(_, v)| v.kind == Kind::Output)
        .map(|(i, _)| i + 1)
        .collect();
    for section in ["Outputs", "InitialUnknowns"] {
        let _ = writeln!(w, "    <{section}>");
        for i in &outputs {
            let _ = writeln!(w, r#"      <Unknown index="{i}"/>"#);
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
pub fn guid() -> String {
    let body = render("");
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
pub fn xml() -> String {
    render(&guid())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn committed_model_description_is_the_generated_one() {
        let committed = include_str!("../../modelDescription/modelDescription.xml");
        assert!(
            committed == xml(),
            "modelDescription/modelDescription.xml is out of date with cpg_fmu/src/variables.rs: \
             run `cargo xtask fmu` to regenerate it"
        );
    }

    #[test]
    fn guid_is_stable_and_well_formed() {
        let g = guid();
        assert_eq!(g, guid());
        assert_eq!(g.len(), 38);
        assert!(g.starts_with('{') && g.ends_with('}'));
        assert!(xml().contains(&format!(r#"guid="{g}""#)));
    }
}
