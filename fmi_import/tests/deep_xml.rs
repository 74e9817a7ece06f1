//! Issue 25: deeply nested XML. A `modelDescription.xml` with 8,000 levels inside `VendorAnnotations` took
//! 3 s to open and one with 50,000 more than 2 minutes; an `.ssd` with 20,000 levels 2.3 s, with 200,000
//! more than a minute. Now every XML file the importer reads is refused past 256 levels (libxml2's
//! limit, see the `xml_bounds` crate) before it is parsed, with the position of the element, and within
//! the limit opening takes time linear in the nesting: the same structure 10 times as deep takes about 10
//! times as long (a ratio of processor times, measured here; no timed assertion on one size). Wide elements
//! too: one with 100,000 attributes (1.5 MB) took 57 s in quick-xml's duplicate check; more than 256 are
//! refused.

use std::path::Path;

use fmi_import::ssp::{ParameterSet, Ssp, SspError, SystemStructure};
use fmi_import::{FmiError, Fmu, ModelDescription};
use test_support::cpu_time::fastest;
use test_support::{CFmuOptions, c_fmu_entries, model_description_xml, write_zip};

/// `count` chains of `depth` nested `<tag>` elements, one after the other.
fn chains(tag: &str, depth: usize, count: usize) -> String {
    let chain = format!("<{tag}>").repeat(depth) + &format!("</{tag}>").repeat(depth);
    chain.repeat(count)
}

/// The C test FMU's model description with `annotation` inside a `VendorAnnotations` tool entry.
fn model_description_with(annotation: &str) -> String {
    let xml = model_description_xml(&CFmuOptions::default());
    let at = xml.find("  <ModelVariables>").unwrap();
    format!(
        "{}  <VendorAnnotations><Tool name=\"hostile\">{annotation}</Tool></VendorAnnotations>\n{}",
        &xml[..at],
        &xml[at..]
    )
}

const SSD_HEAD: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="deep">"#;

/// A one-component system (the C test FMU at `resources/lin.fmu`) with `annotation` inside the SSD's
/// `Annotations` and `binding` in the system.
fn ssd_with(binding: &str, annotation: &str) -> String {
    format!(
        r#"{SSD_HEAD}<ssd:System name="root">{binding}<ssd:Elements><ssd:Component name="lin" type="application/x-fmu-sharedlibrary" source="resources/lin.fmu"/></ssd:Elements></ssd:System><ssd:DefaultExperiment startTime="0" stopTime="1"/><ssd:Annotations><ssc:Annotation type="org.example.hostile">{annotation}</ssc:Annotation></ssd:Annotations></ssd:SystemStructureDescription>"#
    )
}

fn ssv_with(inside: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?><ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="p"><ssv:Parameters><ssv:Parameter name="lin.k"><ssv:Real value="3"/></ssv:Parameter></ssv:Parameters>{inside}</ssv:ParameterSet>"#
    )
}

fn fmu_bytes(dir: &Path, model_description: Option<String>) -> Vec<u8> {
    let mut entries = c_fmu_entries(dir, &CFmuOptions::default());
    if let Some(md) = model_description {
        let slot = entries
            .iter_mut()
            .find(|(name, _)| name == "modelDescription.xml")
            .unwrap();
        slot.1 = md.into_bytes();
    }
    let path = dir.join("built.fmu");
    write_zip(&path, &entries);
    std::fs::read(path).unwrap()
}

fn assert_depth_refusal(message: &str) {
    assert!(
        message.contains("more than 256 levels deep") && message.contains("line "),
        "{message}"
    );
}

fn assert_depth_refusal_in(e: &SspError, in_file: &str) {
    assert!(
        matches!(e, SspError::XmlBound { file, .. } if file == in_file),
        "{e:?}"
    );
    assert_depth_refusal(&e.to_string());
}

#[test]
fn a_model_description_nested_past_the_limit_is_refused_naming_the_limit_and_the_place() {
    let dir = tempfile::tempdir().unwrap();
    // The issue's 50,000 levels (more than 2 minutes before).
    let md = model_description_with(&chains("a", 50_000, 1));
    let path = dir.path().join("deep.fmu");
    std::fs::write(&path, fmu_bytes(dir.path(), Some(md.clone()))).unwrap();
    let e = Fmu::open(&path).unwrap_err();
    let FmiError::XmlBound { line, column, .. } = &e else {
        panic!("expected XmlBound, got {e:?}");
    };
    // fmiModelDescription, VendorAnnotations and Tool are 3 levels: the 254th <a> is the 257th level.
    let want = md.find("<Tool").unwrap() + "<Tool name=\"hostile\">".len() + 253 * 3;
    let line_start = md[..want].rfind('\n').unwrap() + 1;
    assert_eq!(
        (*line, *column),
        (md[..want].lines().count(), want - line_start + 1)
    );
    assert_depth_refusal(&e.to_string());
    // Just inside the limit, the same FMU opens.
    let ok = dir.path().join("ok.fmu");
    let md = model_description_with(&chains("a", 253, 1));
    std::fs::write(&ok, fmu_bytes(dir.path(), Some(md))).unwrap();
    Fmu::open(&ok).unwrap();
}

#[test]
fn an_ssd_or_ssv_nested_past_the_limit_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let lin = fmu_bytes(dir.path(), None);
    let write = |name: &str, ssd: String, ssv: String| {
        let path = dir.path().join(name);
        write_zip(
            &path,
            &[
                ("SystemStructure.ssd".into(), ssd.into_bytes()),
                ("resources/lin.fmu".into(), lin.clone()),
                ("resources/p.ssv".into(), ssv.into_bytes()),
            ],
        );
        path
    };
    let binding = r#"<ssd:ParameterBindings><ssd:ParameterBinding source="resources/p.ssv"/></ssd:ParameterBindings>"#;
    // The issue's 200,000 levels in the SSD (more than a minute before).
    let e = Ssp::open(write(
        "deep-ssd.ssp",
        ssd_with(binding, &chains("x", 200_000, 1)),
        ssv_with(""),
    ))
    .unwrap_err();
    assert_depth_refusal_in(&e, "SystemStructure.ssd");
    // In a parameter set (its Annotations are where a tool would put its own XML).
    let e = Ssp::open(write(
        "deep-ssv.ssp",
        ssd_with(binding, ""),
        ssv_with(&format!(
            "<ssv:Annotations><ssc:Annotation xmlns:ssc=\"c\" type=\"t\">{}</ssc:Annotation></ssv:Annotations>",
            chains("x", 20_000, 1)
        )),
    ))
    .unwrap_err();
    assert_depth_refusal_in(&e, "resources/p.ssv");
    // The same system, shallow, opens and applies the parameter.
    let ssp = Ssp::open(write(
        "ok.ssp",
        ssd_with(binding, &chains("x", 200, 3)),
        ssv_with(""),
    ))
    .unwrap();
    assert_eq!(ssp.bound_parameters().len(), 1);
}

#[test]
fn an_element_with_more_than_256_attributes_is_refused_before_the_quadratic_duplicate_check() {
    let attributes = |n: usize| (0..n).map(|i| format!(" a{i}=\"{i}\"")).collect::<String>();
    let md = model_description_with(&format!("<wide{}/>", attributes(100_000)));
    let e = ModelDescription::parse(&md).unwrap_err();
    assert!(
        matches!(&e, FmiError::XmlBound { problem, .. } if problem.contains("<wide> has more than 256 attributes")),
        "{e}"
    );
    let ssd = ssd_with("", &format!("<wide{}/>", attributes(100_000)));
    let e = SystemStructure::parse(&ssd, "SystemStructure.ssd").unwrap_err();
    assert!(matches!(&e, SspError::XmlBound { .. }), "{e}");
    // 256 are fine.
    ModelDescription::parse(&model_description_with(&format!(
        "<wide{}/>",
        attributes(256)
    )))
    .unwrap();
}

/// Processor time of parsing `file(chains)` with 10x the nesting over the time at 1x: about 10 when parsing
/// is linear (the text is about 10 times as long), about 100 when every element costs time proportional to
/// its depth or to its offset, as before (the code before, with 100 chains and wall time: 304 for the model
/// description, 104 for the SSD and the SSV). 300 chains: 7,200 elements (50 kB) at 1x, 72,000 (500 kB) at
/// 10x.
fn nesting_ratio(label: &str, file: impl Fn(&str) -> String, parse: impl Fn(&str)) -> f64 {
    let depth = 24;
    let (small, large) = (
        file(&chains("n", depth, 300)),
        file(&chains("n", 10 * depth, 300)),
    );
    parse(&small); // warm up
    let t1 = fastest(7, || parse(&small));
    let t10 = fastest(7, || parse(&large));
    let ratio = t10.as_secs_f64() / t1.as_secs_f64();
    println!(
        "{label}: nesting {depth} -> {t1:?} ({} kB), nesting {} -> {t10:?} ({} kB): ratio {ratio:.1}",
        small.len() / 1000,
        10 * depth,
        large.len() / 1000
    );
    ratio
}

#[test]
fn opening_time_is_linear_in_the_nesting() {
    let md_ratio = nesting_ratio("modelDescription.xml", model_description_with, |text| {
        ModelDescription::parse(text).unwrap();
    });
    let ssd_ratio = nesting_ratio(
        "SystemStructure.ssd",
        |a| ssd_with("", a),
        |text| {
            SystemStructure::parse(text, "SystemStructure.ssd").unwrap();
        },
    );
    let ssv_ratio = nesting_ratio(
        ".ssv",
        |inside| {
            ssv_with(&format!(
                "<ssv:Annotations><ssc:Annotation xmlns:ssc=\"c\" type=\"t\">{inside}</ssc:Annotation></ssv:Annotations>"
            ))
        },
        |text| {
            ParameterSet::parse(text, "p.ssv").unwrap();
        },
    );
    // Linear gives at most 10 (the fixed part of the file makes it a little less); the allowance above it is
    // for caches shared with other work. The quadratic readers of before gave 100 and more.
    for (what, ratio) in [
        ("modelDescription.xml", md_ratio),
        ("SystemStructure.ssd", ssd_ratio),
        (".ssv", ssv_ratio),
    ] {
        assert!(
            ratio < 13.0,
            "{what}: 10x the nesting took {ratio:.1}x the processor time"
        );
    }
}
