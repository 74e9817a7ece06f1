//! The generic SSP master on systems built here from third-party C FMUs (compiled with gcc, see
//! `common`): analytic results for Jacobi and Gauss-Seidel exchange, a rad -> deg connection, parameter
//! values from an `.ssv` and from the caller, and every refusal (unit mismatch, missing connector or
//! variable, missing resource, type mismatch, algebraic loop, `../` entries, malformed SSD).

#[global_allocator]
static GLOBAL: test_support::counting::Counting = test_support::counting::Counting;

use std::path::{Path, PathBuf};

use fmi_import::ssp::{Exchange, RunConfig, Ssp, SspError};
use test_support::{AngleUnit, CFmuOptions, build_c_fmu, write_zip};

const HEAD: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="test">"#;

const UNITS: &str = r#"<ssd:Units>
  <ssc:Unit name="deg"><ssc:BaseUnit rad="1" factor="0.017453292519943295"/></ssc:Unit>
  <ssc:Unit name="rad"><ssc:BaseUnit rad="1"/></ssc:Unit>
  <ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>
</ssd:Units>"#;

/// The C FMUs, built once per test in its own folder.
struct Fmus {
    dir: tempfile::TempDir,
    linear: Vec<u8>,
    cpg_rad: Vec<u8>,
}

fn fmus() -> Fmus {
    let dir = tempfile::tempdir().unwrap();
    let linear = std::fs::read(build_c_fmu(
        &dir.path().join("lin"),
        &CFmuOptions::default(),
    ))
    .unwrap();
    let cpg_rad = std::fs::read(build_c_fmu(
        &dir.path().join("cpg"),
        &CFmuOptions::cpg(AngleUnit::Rad),
    ))
    .unwrap();
    Fmus {
        dir,
        linear,
        cpg_rad,
    }
}

/// A `<ssd:Component>` with the given connectors (`name:kind[:unit]`).
fn component(name: &str, source: &str, connectors: &[&str]) -> String {
    let mut s = format!(
        r#"<ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" source="{source}"><ssd:Connectors>"#
    );
    for c in connectors {
        let parts: Vec<&str> = c.split(':').collect();
        match parts.as_slice() {
            [n, k] => s.push_str(&format!(r#"<ssd:Connector name="{n}" kind="{k}"/>"#)),
            [n, k, "Boolean"] => s.push_str(&format!(
                r#"<ssd:Connector name="{n}" kind="{k}"><ssc:Boolean/></ssd:Connector>"#
            )),
            [n, k, u] => s.push_str(&format!(
                r#"<ssd:Connector name="{n}" kind="{k}"><ssc:Real unit="{u}"/></ssd:Connector>"#
            )),
            _ => panic!("bad connector spec {c}"),
        }
    }
    s + "</ssd:Connectors></ssd:Component>"
}

fn connection(from: &str, to: &str, extra: &str) -> String {
    let (a, b) = from.split_once('.').unwrap();
    let (c, d) = to.split_once('.').unwrap();
    format!(
        r#"<ssd:Connection startElement="{a}" startConnector="{b}" endElement="{c}" endConnector="{d}"{extra}/>"#
    )
}

fn ssd(bindings: &str, components: &[String], connections: &[String]) -> String {
    format!(
        "{HEAD}<ssd:System name=\"root\">{bindings}<ssd:Elements>{}</ssd:Elements><ssd:Connections>{}</ssd:Connections></ssd:System>{UNITS}<ssd:DefaultExperiment startTime=\"0\" stopTime=\"1\"/></ssd:SystemStructureDescription>",
        components.concat(),
        connections.concat()
    )
}

fn ssv(params: &[(&str, f64)]) -> String {
    let mut s = String::from(
        r#"<?xml version="1.0" encoding="UTF-8"?><ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="p"><ssv:Parameters>"#,
    );
    for (n, v) in params {
        s.push_str(&format!(
            r#"<ssv:Parameter name="{n}"><ssv:Real value="{v:?}"/></ssv:Parameter>"#
        ));
    }
    s + "</ssv:Parameters></ssv:ParameterSet>"
}

fn write_ssp(dir: &Path, name: &str, entries: Vec<(String, Vec<u8>)>) -> PathBuf {
    let path = dir.join(name);
    write_zip(&path, &entries);
    path
}

const BINDING: &str = r#"<ssd:ParameterBindings><ssd:ParameterBinding source="resources/p.ssv"/></ssd:ParameterBindings>"#;

/// `src.y = k_src sin(omega t)` drives `dst.u`; `dst.x' = k_dst u` from 1.
fn chain_ssp(f: &Fmus, extra: &[(String, Vec<u8>)]) -> PathBuf {
    let text = ssd(
        BINDING,
        &[
            component("src", "resources/lin.fmu", &["y:output"]),
            component("dst", "resources/lin.fmu", &["u:input", "x:output"]),
        ],
        &[connection("src.y", "dst.u", "")],
    );
    let mut entries = vec![
        ("SystemStructure.ssd".to_string(), text.into_bytes()),
        ("resources/lin.fmu".to_string(), f.linear.clone()),
        (
            "resources/p.ssv".to_string(),
            ssv(&[("dst.k", 3.0), ("src.omega", 3.0)]).into_bytes(),
        ),
    ];
    entries.extend_from_slice(extra);
    write_ssp(f.dir.path(), "chain.ssp", entries)
}

/// `sum_{i=lo}^{hi} sin(a i)` in closed form.
fn sine_sum(a: f64, lo: f64, hi: f64) -> f64 {
    let n = hi - lo + 1.0;
    (n * a / 2.0).sin() * ((lo + hi) * a / 2.0).sin() / (a / 2.0).sin()
}

fn config(stop: f64, exchange: Exchange) -> RunConfig {
    RunConfig {
        start: 0.0,
        stop,
        step: 1e-3,
        exchange,
    }
}

#[test]
fn linear_chain_gives_the_analytic_result_for_both_exchange_orders() {
    let f = fmus();
    let ssp = Ssp::open(chain_ssp(&f, &[])).unwrap();
    assert_eq!(ssp.components().len(), 2);
    assert_eq!(ssp.default_stop_time(), Some(1.0));
    // The .ssv's dst.k and src.omega apply.
    assert_eq!(ssp.bound_parameters().len(), 2);
    let k_src = 2.5;
    let set = [ssp.resolve_assignment("src.k", "2.5").unwrap()];
    let probes = [ssp.probe("dst.x").unwrap(), ssp.probe("dst.steps").unwrap()];
    let mut sys = ssp.instantiate("t-").unwrap();
    let (h, n, omega, k_dst) = (1e-3, 1000.0, 3.0, 3.0);
    for (exchange, lo, hi) in [
        // Jacobi: step i sees y(t_i), i = 0..n-1.
        (Exchange::Jacobi, 0.0, n - 1.0),
        // Gauss-Seidel: src steps first, so step i sees y(t_{i+1}).
        (Exchange::GaussSeidel, 1.0, n),
    ] {
        let out = sys
            .run(&config(1.0, exchange), &set, &probes, None, None)
            .unwrap();
        let expected = 1.0 + k_dst * h * k_src * sine_sum(omega * h, lo, hi);
        assert!(
            (out.values[0] - expected).abs() < 1e-12 * expected.abs(),
            "{exchange:?}: x(1) = {} expected {expected}",
            out.values[0]
        );
        assert_eq!(out.values[1], 1000.0, "dst made 1000 steps");
        assert!(!out.stopped_early);
        assert_eq!(out.end_time, 1.0);
    }
    // The two orders differ by a visible amount here (so the test can tell them apart).
    let a = 1.0 + k_dst * h * k_src * sine_sum(omega * h, 0.0, n - 1.0);
    let b = 1.0 + k_dst * h * k_src * sine_sum(omega * h, 1.0, n);
    assert!((a - b).abs() > 1e-4, "{a} {b}");
}

#[test]
fn run_is_repeatable_and_allocation_free_per_step() {
    let f = fmus();
    let ssp = Ssp::open(chain_ssp(&f, &[])).unwrap();
    let probes = [ssp.probe("dst.x").unwrap()];
    let mut sys = ssp.instantiate("a-").unwrap();
    let first = sys
        .run(&config(1.0, Exchange::Jacobi), &[], &probes, None, None)
        .unwrap();
    let mut counts = vec![];
    for stop in [0.5, 1.0] {
        let (out, n) = test_support::counting::count(|| {
            sys.run(&config(stop, Exchange::Jacobi), &[], &probes, None, None)
                .unwrap()
        });
        if stop == 1.0 {
            assert_eq!(out, first, "a second run gives the same result");
        }
        counts.push(n);
    }
    assert_eq!(
        counts[0], counts[1],
        "allocations must not grow with the number of steps: {counts:?}"
    );
}

#[test]
fn rad_output_to_deg_input_is_converted() {
    let f = fmus();
    let mk = |extra: &str, name: &str| {
        let text = ssd(
            "",
            &[
                component("cpg", "resources/cpg.fmu", &["hip_FL:output"]),
                component("lin", "resources/lin.fmu", &["u:input:deg", "x:output"]),
            ],
            &[connection("cpg.hip_FL", "lin.u", extra)],
        );
        let path = write_ssp(
            f.dir.path(),
            name,
            vec![
                ("SystemStructure.ssd".into(), text.into_bytes()),
                ("resources/cpg.fmu".into(), f.cpg_rad.clone()),
                ("resources/lin.fmu".into(), f.linear.clone()),
            ],
        );
        Ssp::open(path).unwrap()
    };
    let ssp = mk("", "deg.ssp");
    let c = &ssp.connections()[0];
    assert!(
        (c.factor - 180.0 / std::f64::consts::PI).abs() < 1e-12,
        "{}",
        c.factor
    );
    // hip_FL = 20 deg sin(2 pi t), emitted in rad; lin.u receives degrees; x = 1 + k h sum u.
    let (amp, k, h) = (20.0, 2.0, 1e-3);
    let run = |ssp: &Ssp| {
        let probes = [ssp.probe("lin.x").unwrap()];
        ssp.instantiate("u-")
            .unwrap()
            .run(&config(0.75, Exchange::Jacobi), &[], &probes, None, None)
            .unwrap()
            .values[0]
    };
    let expected = 1.0 + k * h * amp * sine_sum(2.0 * std::f64::consts::PI * h, 0.0, 749.0);
    let x = run(&ssp);
    assert!(
        (x - expected).abs() < 1e-9 * expected.abs(),
        "x = {x}, expected {expected}"
    );
    // With the conversion suppressed the radians arrive as they are: 57.3x smaller integral.
    let raw = run(&mk(r#" suppressUnitConversion="true""#, "raw.ssp"));
    let expected_raw = 1.0 + (expected - 1.0) * std::f64::consts::PI / 180.0;
    assert!(
        (raw - expected_raw).abs() < 1e-9,
        "raw {raw} vs {expected_raw}"
    );
}

fn open_err(f: &Fmus, name: &str, entries: Vec<(String, Vec<u8>)>) -> SspError {
    Ssp::open(write_ssp(f.dir.path(), name, entries)).unwrap_err()
}

fn two(f: &Fmus, comps: &[String], conns: &[String]) -> Vec<(String, Vec<u8>)> {
    vec![
        (
            "SystemStructure.ssd".into(),
            ssd("", comps, conns).into_bytes(),
        ),
        ("resources/cpg.fmu".into(), f.cpg_rad.clone()),
        ("resources/lin.fmu".into(), f.linear.clone()),
    ]
}

#[test]
fn bad_systems_are_refused_with_a_message_naming_the_problem() {
    let f = fmus();
    let cpg = || component("cpg", "resources/cpg.fmu", &["hip_FL:output"]);
    // Incompatible units: rad into a connector declared in metres.
    let e = open_err(
        &f,
        "units.ssp",
        two(
            &f,
            &[cpg(), component("lin", "resources/lin.fmu", &["u:input:m"])],
            &[connection("cpg.hip_FL", "lin.u", "")],
        ),
    );
    let msg = e.to_string();
    assert!(
        msg.contains("cpg.hip_FL -> lin.u") && msg.contains("incompatible units"),
        "{msg}"
    );
    // A connection to a connector the component does not declare.
    let e = open_err(
        &f,
        "conn.ssp",
        two(
            &f,
            &[cpg(), component("lin", "resources/lin.fmu", &["x:output"])],
            &[connection("cpg.hip_FL", "lin.u", "")],
        ),
    );
    let msg = e.to_string();
    assert!(
        msg.contains("cpg.hip_FL -> lin.u") && msg.contains("declares no connector 'u'"),
        "{msg}"
    );
    // A declared connector that the FMU does not have.
    let e = open_err(
        &f,
        "var.ssp",
        two(
            &f,
            &[cpg(), component("lin", "resources/lin.fmu", &["uu:input"])],
            &[],
        ),
    );
    let msg = e.to_string();
    assert!(
        msg.contains("lin.uu") && msg.contains("did you mean u"),
        "{msg}"
    );
    // Type mismatch: a Boolean output into a Real input.
    let e = open_err(
        &f,
        "type.ssp",
        two(
            &f,
            &[
                component("a", "resources/lin.fmu", &["positive:output:Boolean"]),
                component("b", "resources/lin.fmu", &["u:input"]),
            ],
            &[connection("a.positive", "b.u", "")],
        ),
    );
    let msg = e.to_string();
    assert!(
        msg.contains("a.positive -> b.u") && msg.contains("type mismatch"),
        "{msg}"
    );
    // Output to output.
    let e = open_err(
        &f,
        "dir.ssp",
        two(
            &f,
            &[cpg(), component("lin", "resources/lin.fmu", &["x:output"])],
            &[connection("cpg.hip_FL", "lin.x", "")],
        ),
    );
    assert!(e.to_string().contains("from an output to an input"), "{e}");
    // Algebraic loop: the C FMU's outputs declare no dependencies, so y depends on u (FMI 2.0 rule).
    let e = open_err(
        &f,
        "loop.ssp",
        two(
            &f,
            &[
                component("a", "resources/lin.fmu", &["u:input", "y:output"]),
                component("b", "resources/lin.fmu", &["u:input", "y:output"]),
            ],
            &[connection("a.y", "b.u", ""), connection("b.y", "a.u", "")],
        ),
    );
    assert!(matches!(e, SspError::AlgebraicLoop { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("a.y -> b.u") && msg.contains("b.y -> a.u"),
        "{msg}"
    );
    // A missing resource.
    let e = open_err(
        &f,
        "missing.ssp",
        two(&f, &[component("gone", "resources/nothere.fmu", &[])], &[]),
    );
    assert!(matches!(e, SspError::MissingResource { .. }), "{e}");
    assert!(e.to_string().contains("resources/nothere.fmu"), "{e}");
    // A source leaving the archive.
    let e = open_err(
        &f,
        "escape.ssp",
        two(&f, &[component("evil", "../lin.fmu", &[])], &[]),
    );
    assert!(matches!(e, SspError::BadSource { .. }), "{e}");
    // A malformed SSD.
    let mut entries = two(&f, &[cpg()], &[]);
    entries[0].1 = ssd("", &[cpg()], &[])
        .replace("</ssd:Elements>", "</ssd:Element>")
        .into_bytes();
    let e = open_err(&f, "malformed.ssp", entries);
    assert!(matches!(e, SspError::MalformedXml { .. }), "{e}");
    assert!(e.to_string().contains("SystemStructure.ssd at line"), "{e}");
    // No SSD at all.
    let e = open_err(
        &f,
        "nossd.ssp",
        vec![("resources/lin.fmu".into(), f.linear.clone())],
    );
    assert!(matches!(e, SspError::MissingSsd { .. }), "{e}");
}

#[test]
fn dot_dot_entries_in_the_ssp_zip_are_refused_before_anything_is_written() {
    let f = fmus();
    let outside = f.dir.path().join("escaped.txt");
    let mut entries = two(&f, &[], &[]);
    entries.push(("../escaped.txt".into(), b"gotcha".to_vec()));
    let e = open_err(&f, "slip.ssp", entries);
    assert!(matches!(e, SspError::Archive { .. }), "{e}");
    assert!(e.to_string().contains("'..'"), "{e}");
    assert!(!outside.exists());
    let e = Ssp::open(f.dir.path().join("lin").join("cfmu.c")).unwrap_err();
    assert!(e.to_string().contains("not a zip"), "{e}");
}

#[test]
fn bad_parameter_values_are_refused() {
    let f = fmus();
    let ssp = Ssp::open(chain_ssp(&f, &[])).unwrap();
    let e = ssp.resolve_assignment("src.k", "500").unwrap_err();
    assert!(e.to_string().contains("outside its range [0, 100]"), "{e}");
    let e = ssp.resolve_assignment("src.kk", "1").unwrap_err();
    assert!(e.to_string().contains("did you mean k"), "{e}");
    let e = ssp.resolve_assignment("nope.k", "1").unwrap_err();
    assert!(e.to_string().contains("src, dst"), "{e}");
    let e = ssp.resolve_assignment("src.y", "1").unwrap_err();
    assert!(e.to_string().contains("cannot be set"), "{e}");
    let e = ssp.resolve_assignment("src.k", "fast").unwrap_err();
    assert!(e.to_string().contains("not a number"), "{e}");
    // An out-of-range value in the .ssv is refused at open, naming the parameter.
    let mut entries = vec![];
    entries.push((
        "resources/p.ssv".to_string(),
        ssv(&[("dst.k", 1000.0)]).into_bytes(),
    ));
    let text = ssd(BINDING, &[component("dst", "resources/lin.fmu", &[])], &[]);
    entries.push(("SystemStructure.ssd".into(), text.into_bytes()));
    entries.push(("resources/lin.fmu".into(), f.linear.clone()));
    let e = open_err(&f, "badssv.ssp", entries);
    assert!(
        e.to_string().contains("dst.k") && e.to_string().contains("outside"),
        "{e}"
    );
}

/// The entries of a one-component system (`dst`, the linear FMU) whose SSD is `ssd_text` and whose
/// `resources/p.ssv` is `ssv_text`.
fn one_component(f: &Fmus, ssd_text: String, ssv_text: String) -> Vec<(String, Vec<u8>)> {
    vec![
        ("SystemStructure.ssd".into(), ssd_text.into_bytes()),
        ("resources/lin.fmu".into(), f.linear.clone()),
        ("resources/p.ssv".into(), ssv_text.into_bytes()),
    ]
}

/// Issue 25: an `.ssv` entry naming no variable (`cpg.noSuchParameter`, a typo of `cpg.muFL`) was ignored,
/// so the user believed a value set that never was. It is refused at open, naming the entry, where it is
/// and the closest real names.
#[test]
fn parameter_set_entries_that_name_no_variable_are_refused_with_the_closest_names() {
    let f = fmus();
    let dst = || component("dst", "resources/lin.fmu", &[]);
    let with_ssv = |name: &str, params: &[(&str, f64)]| {
        let text = ssd(BINDING, &[dst()], &[]);
        open_err(&f, name, one_component(&f, text, ssv(params))).to_string()
    };
    // A typo of dst.k, after a valid entry.
    let msg = with_ssv("typo.ssp", &[("dst.k", 3.0), ("dst.kk", 1.0)]);
    assert!(
        msg.contains("parameter dst.kk")
            && msg.contains("the parameter set 'p' in resources/p.ssv")
            && msg.contains("did you mean k"),
        "{msg}"
    );
    // A name close to nothing still gets the nearest ones.
    let msg = with_ssv("far.ssp", &[("dst.noSuchParameter", 1.0)]);
    assert!(
        msg.contains("dst.noSuchParameter") && msg.contains("the nearest names are"),
        "{msg}"
    );
    // A component that is not in the system: the components are listed.
    let msg = with_ssv("nobody.ssp", &[("nobody.k", 1.0)]);
    assert!(
        msg.contains("nobody.k") && msg.contains("a component of this system (dst)"),
        "{msg}"
    );
    // An inline set of a component (names are the component's variables).
    let inline = r#"<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="own"><ssv:Parameters><ssv:Parameter name="omegaa"><ssv:Real value="2"/></ssv:Parameter></ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings></ssd:Component>"#;
    let text = ssd("", &[dst().replace("</ssd:Component>", inline)], &[]);
    let msg = open_err(&f, "inline.ssp", one_component(&f, text, ssv(&[]))).to_string();
    assert!(
        msg.contains("parameter dst.omegaa")
            && msg.contains("the inline parameter set 'own' of component 'dst'")
            && msg.contains("did you mean omega"),
        "{msg}"
    );
}

/// Issue 25: the SSD's DefaultExperiment is read, and an impossible one (start after stop, a negative stop,
/// a time that is not a number) is refused when the SSD is read.
#[test]
fn impossible_default_experiments_are_refused() {
    let f = fmus();
    let dst = || component("dst", "resources/lin.fmu", &[]);
    let with = |name: &str, experiment: &str| {
        let text = ssd("", &[dst()], &[]).replace(
            r#"<ssd:DefaultExperiment startTime="0" stopTime="1"/>"#,
            experiment,
        );
        Ssp::open(write_ssp(
            f.dir.path(),
            name,
            one_component(&f, text, ssv(&[])),
        ))
    };
    let ssp = with(
        "ok.ssp",
        r#"<ssd:DefaultExperiment startTime="0.5" stopTime="3"/>"#,
    )
    .unwrap();
    assert_eq!(
        (ssp.default_start_time(), ssp.default_stop_time()),
        (0.5, Some(3.0))
    );
    let ssp = with("none.ssp", "").unwrap();
    assert_eq!(
        (ssp.default_start_time(), ssp.default_stop_time()),
        (0.0, None)
    );
    for (name, experiment, says) in [
        (
            "after.ssp",
            r#"startTime="5" stopTime="1""#,
            "stopTime = 1 s is not after startTime = 5 s",
        ),
        (
            "negative.ssp",
            r#"stopTime="-1""#,
            "stopTime = -1 s is not after startTime = 0 s (its value when absent)",
        ),
        ("equal.ssp", r#"startTime="2" stopTime="2""#, "not after"),
        (
            "nan.ssp",
            r#"stopTime="NaN""#,
            "stopTime = NaN is not a finite",
        ),
        (
            "inf.ssp",
            r#"startTime="-INF""#,
            "startTime = -inf is not a finite",
        ),
    ] {
        let e = with(name, &format!("<ssd:DefaultExperiment {experiment}/>")).unwrap_err();
        let msg = e.to_string();
        assert!(
            matches!(e, SspError::Invalid { .. })
                && msg.contains("SystemStructure.ssd")
                && msg.contains("<DefaultExperiment>")
                && msg.contains(says),
            "{name}: {msg}"
        );
    }
}

/// Issue 25: a unit with a zero or non-finite factor (`<ssc:BaseUnit rad="1" factor="0"/>`) was accepted
/// and turned every conversion into a division by zero. It is refused when the SSD (or the .ssv) is read,
/// naming the unit; so is a LinearTransformation that is not finite.
#[test]
fn units_with_a_zero_or_non_finite_factor_are_refused_naming_the_unit() {
    let f = fmus();
    let dst = || component("dst", "resources/lin.fmu", &[]);
    let deg = r#"<ssc:BaseUnit rad="1" factor="0.017453292519943295"/>"#;
    for bad in [
        r#"<ssc:BaseUnit rad="1" factor="0"/>"#,
        r#"<ssc:BaseUnit rad="1" factor="INF"/>"#,
        r#"<ssc:BaseUnit rad="1" factor="NaN"/>"#,
        r#"<ssc:BaseUnit rad="1" offset="NaN"/>"#,
    ] {
        let text = ssd("", &[dst()], &[]).replace(deg, bad);
        let e = open_err(&f, "unit.ssp", one_component(&f, text, ssv(&[])));
        let msg = e.to_string();
        assert!(
            matches!(e, SspError::Invalid { .. })
                && msg.contains("SystemStructure.ssd")
                && msg.contains("unit 'deg'")
                && msg.contains("not a finite"),
            "{bad}: {msg}"
        );
    }
    // The same in a parameter set's own units.
    let set = r#"<?xml version="1.0" encoding="UTF-8"?><ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="p"><ssv:Parameters><ssv:Parameter name="dst.k"><ssv:Real value="3" unit="half"/></ssv:Parameter></ssv:Parameters><ssv:Units><ssc:Unit name="half"><ssc:BaseUnit factor="0"/></ssc:Unit></ssv:Units></ssv:ParameterSet>"#;
    let text = ssd(BINDING, &[dst()], &[]);
    let e = open_err(&f, "ssvunit.ssp", one_component(&f, text, set.to_string()));
    let msg = e.to_string();
    assert!(
        msg.contains("resources/p.ssv") && msg.contains("unit 'half'"),
        "{msg}"
    );
    // A LinearTransformation with a non-finite factor.
    let text = ssd(
        "",
        &[
            component("src", "resources/lin.fmu", &["y:output"]),
            component("dst", "resources/lin.fmu", &["u:input"]),
        ],
        &[connection("src.y", "dst.u", "").replace(
            "/>",
            r#"><ssc:LinearTransformation factor="INF"/></ssd:Connection>"#,
        )],
    );
    let e = open_err(&f, "linear.ssp", one_component(&f, text, ssv(&[])));
    assert!(e.to_string().contains("both must be finite numbers"), "{e}");
}

/// Parameter bindings this master cannot apply are refused, not skipped: a parameter mapping (`.ssm`), a
/// parameter file inside the FMU (`sourceBase="component"`), another binding type.
#[test]
fn parameter_bindings_that_cannot_be_applied_are_refused() {
    let f = fmus();
    for (binding, says) in [
        (
            r#"<ssd:ParameterBinding source="resources/p.ssv"><ssd:ParameterMapping source="resources/m.ssm"/></ssd:ParameterBinding>"#,
            "parameter mappings (.ssm) are not supported",
        ),
        (
            r#"<ssd:ParameterBinding source="resources/p.ssv" sourceBase="component"/>"#,
            "sourceBase=\"component\"",
        ),
        (
            r#"<ssd:ParameterBinding type="text/csv" source="resources/p.csv"/>"#,
            "only application/x-ssp-parameter-set",
        ),
    ] {
        let bindings = format!("<ssd:ParameterBindings>{binding}</ssd:ParameterBindings>");
        let dst = component("dst", "resources/lin.fmu", &[])
            .replace("</ssd:Component>", &format!("{bindings}</ssd:Component>"));
        let text = ssd("", &[dst], &[]);
        let e = open_err(&f, "binding.ssp", one_component(&f, text, ssv(&[])));
        assert!(
            matches!(e, SspError::Invalid { .. }) && e.to_string().contains(says),
            "{binding}: {e}"
        );
    }
}

#[test]
fn stop_condition_ends_the_run_at_the_first_true_communication_point() {
    let f = fmus();
    let ssp = Ssp::open(chain_ssp(&f, &[])).unwrap();
    // src.positive = y > 0 with y = k sin(3 t): false at t = 0, true from the first step on.
    let probes = [
        ssp.probe("src.positive").unwrap(),
        ssp.probe("dst.steps").unwrap(),
    ];
    let mut sys = ssp.instantiate("s-").unwrap();
    let out = sys
        .run(&config(1.0, Exchange::Jacobi), &[], &probes, Some(0), None)
        .unwrap();
    assert!(out.stopped_early);
    assert!((out.end_time - 1e-3).abs() < 1e-15, "{}", out.end_time);
    assert_eq!(out.values, vec![1.0, 1.0]);
    // The observer sees every communication point with the probes' values.
    let mut times = vec![];
    let probes = [ssp.probe("dst.steps").unwrap()];
    sys.run(
        &config(0.01, Exchange::Jacobi),
        &[],
        &probes,
        None,
        Some(&mut |t, v| times.push((t, v[0]))),
    )
    .unwrap();
    assert_eq!(times.len(), 11);
    assert_eq!(times[10], (0.01, 10.0));
}
