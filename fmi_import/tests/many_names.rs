//! Opening an SSP is linear in the number of names it resolves: a parameter set of 10x the entries, for an FMU
//! of 10x the variables, takes about 10x the processor time to open, not 100x (every entry was looked up by a
//! scan of the FMU's variables before). A ratio of processor times, no timed assertion on one size.

use fmi_import::ssp::Ssp;
use test_support::cpu_time::fastest;
use test_support::{CFmuOptions, c_fmu_entries, write_zip};

/// The linear C FMU with `extra` local Real variables `p0`, `p1`, ... (settable: they have a start) after its
/// own, and an SSP that binds a parameter set giving every one of them a value.
fn system(dir: &std::path::Path, extra: usize) -> std::path::PathBuf {
    let mut entries = c_fmu_entries(dir, &CFmuOptions::default());
    let md = entries
        .iter_mut()
        .find(|(name, _)| name == "modelDescription.xml")
        .unwrap();
    let text = String::from_utf8(md.1.clone()).unwrap();
    let locals: String = (0..extra)
        .map(|i| {
            format!(
                "    <ScalarVariable name=\"p{i}\" valueReference=\"{}\" causality=\"local\" variability=\"fixed\" initial=\"exact\"><Real start=\"0\"/></ScalarVariable>\n",
                10_000 + i
            )
        })
        .collect();
    md.1 = text
        .replace(
            "  </ModelVariables>",
            &format!("{locals}  </ModelVariables>"),
        )
        .into_bytes();
    let fmu = dir.join(format!("many-{extra}.fmu"));
    write_zip(&fmu, &entries);
    let params: String = (0..extra)
        .map(|i| {
            format!("<ssv:Parameter name=\"lin.p{i}\"><ssv:Real value=\"{i}\"/></ssv:Parameter>")
        })
        .collect();
    let ssv = format!(
        r#"<?xml version="1.0" encoding="UTF-8"?><ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="many"><ssv:Parameters>{params}</ssv:Parameters></ssv:ParameterSet>"#
    );
    let ssd = r#"<?xml version="1.0" encoding="UTF-8"?><ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="many"><ssd:System name="root"><ssd:ParameterBindings><ssd:ParameterBinding source="resources/many.ssv"/></ssd:ParameterBindings><ssd:Elements><ssd:Component name="lin" source="resources/lin.fmu"/></ssd:Elements></ssd:System></ssd:SystemStructureDescription>"#;
    let ssp = dir.join(format!("many-{extra}.ssp"));
    write_zip(
        &ssp,
        &[
            ("SystemStructure.ssd".into(), ssd.as_bytes().to_vec()),
            ("resources/lin.fmu".into(), std::fs::read(&fmu).unwrap()),
            ("resources/many.ssv".into(), ssv.into_bytes()),
        ],
    );
    ssp
}

#[test]
fn opening_time_is_linear_in_the_names_resolved() {
    let dir = tempfile::tempdir().unwrap();
    let (small, large) = (system(dir.path(), 2_000), system(dir.path(), 20_000));
    let open = |path: &std::path::Path, n: usize| {
        let ssp = Ssp::open(path).unwrap();
        assert_eq!(ssp.bound_parameters().len(), n);
    };
    open(&small, 2_000); // warm up
    let t1 = fastest(3, || open(&small, 2_000));
    let t10 = fastest(3, || open(&large, 20_000));
    let ratio = t10.as_secs_f64() / t1.as_secs_f64();
    println!("2,000 names -> {t1:?}, 20,000 -> {t10:?}: ratio {ratio:.1}");
    assert!(
        ratio < 13.0,
        "10x the names took {ratio:.1}x the processor time"
    );
}
