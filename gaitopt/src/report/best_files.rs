//! The files carrying the best parameters: `best.fmu`, a copy of the optimized FMU whose start values are
//! the best parameters, and with an SSP system `best.ssp`, the system with that FMU and the best values in
//! its parameter sets ([`write_best_files`]).
//!
//! The start values are rewritten in `modelDescription.xml` (what every FMI tool shows and sets) and written to
//! `resources/start_values.txt` (what our CPG binary applies at instantiation, also in tools that extract only
//! `binaries/` and `resources/`, like fmpy's `simulate_fmu`). Every other entry is copied byte for byte.

use std::fs;
use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result};

use crate::evaluate::GaitModel;

/// Writes the files carrying the best parameters `params` of `model` into `dir`: `best.fmu` (the gait FMU
/// with the best start values) and, for an SSP system, `best.ssp` (the system with that FMU and the best
/// values in its parameter sets). `note` goes into the FMU's start-values resource.
pub fn write_best_files(
    dir: &Path,
    model: &GaitModel,
    params: &[(String, f64)],
    note: &str,
) -> Result<()> {
    let best_fmu = dir.join("best.fmu");
    match model {
        GaitModel::Fmu(fmu) => write_best_fmu(fmu, &best_fmu, params, note),
        GaitModel::Ssp {
            ssp,
            gait_fmu,
            gait_source,
            gait_component,
        } => {
            write_best_fmu(gait_fmu, &best_fmu, params, note)?;
            let bytes =
                fs::read(&best_fmu).with_context(|| format!("reading {}", best_fmu.display()))?;
            let values: Vec<(String, f64)> = params
                .iter()
                .map(|(k, v)| (format!("{gait_component}.{k}"), *v))
                .collect();
            fmi_import::ssp::write_with_parameters(
                ssp,
                &dir.join("best.ssp"),
                &[(gait_source.clone(), bytes)],
                &values,
            )
            .with_context(|| format!("writing {}", dir.join("best.ssp").display()))
        }
    }
}

/// Name of the resource file carrying the start values.
pub const START_VALUES_ENTRY: &str = "resources/start_values.txt";

/// Writes `dst`: `src` with the start values of `params` replaced.
pub fn write_best_fmu(src: &Path, dst: &Path, params: &[(String, f64)], note: &str) -> Result<()> {
    let starts: Vec<(&str, f64)> = params.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    let staged = dst.with_extension("fmu.partial");
    fmi_import::write_with_start_values(src, &staged, &starts)
        .with_context(|| format!("rewriting the start values of {}", src.display()))?;
    let result = (|| -> Result<()> {
        let mut archive = zip::ZipArchive::new(fs::File::open(&staged)?)?;
        let out = dst.with_extension("fmu.tmp");
        let mut w = zip::ZipWriter::new(fs::File::create(&out)?);
        for i in 0..archive.len() {
            let entry = archive.by_index_raw(i)?;
            if entry.name() != START_VALUES_ENTRY {
                w.raw_copy_file(entry)?;
            }
        }
        w.start_file(
            START_VALUES_ENTRY,
            zip::write::SimpleFileOptions::default().unix_permissions(0o644),
        )?;
        writeln!(w, "# {note}")?;
        for (k, v) in params {
            writeln!(w, "{k} = {v:?}")?;
        }
        w.finish()?;
        fs::rename(&out, dst)?;
        Ok(())
    })();
    let _ = fs::remove_file(&staged);
    result.with_context(|| format!("writing {}", dst.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;

    #[test]
    fn replaces_the_start_values_file_and_keeps_the_rest() {
        let dir = tempfile::tempdir().unwrap();
        let src = dir.path().join("src.fmu");
        {
            let mut w = zip::ZipWriter::new(fs::File::create(&src).unwrap());
            let o = zip::write::SimpleFileOptions::default();
            w.start_file("modelDescription.xml", o).unwrap();
            w.write_all(
                br#"<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0" modelName="m" guid="g"><CoSimulation modelIdentifier="m"/><ModelVariables><ScalarVariable name="muFL" valueReference="0" causality="parameter" variability="tunable"><Real start="1" min="0" max="10"/></ScalarVariable></ModelVariables><ModelStructure/></fmiModelDescription>"#,
            )
            .unwrap();
            w.start_file(START_VALUES_ENTRY, o).unwrap();
            w.write_all(b"muFL = 1\n").unwrap();
            w.start_file("binaries/linux64/m.so", o).unwrap();
            w.write_all(b"\x7fELF...").unwrap();
            w.finish().unwrap();
        }
        let dst = dir.path().join("best.fmu");
        write_best_fmu(&src, &dst, &[("muFL".into(), 2.5)], "test").unwrap();
        let mut a = zip::ZipArchive::new(fs::File::open(&dst).unwrap()).unwrap();
        let names: Vec<String> = a.file_names().map(String::from).collect();
        assert_eq!(names.iter().filter(|n| *n == START_VALUES_ENTRY).count(), 1);
        let mut txt = String::new();
        a.by_name(START_VALUES_ENTRY)
            .unwrap()
            .read_to_string(&mut txt)
            .unwrap();
        assert!(txt.contains("muFL = 2.5"), "{txt}");
        let mut xml = String::new();
        a.by_name("modelDescription.xml")
            .unwrap()
            .read_to_string(&mut xml)
            .unwrap();
        assert!(xml.contains(r#"start="2.5""#), "{xml}");
        let mut so = vec![];
        a.by_name("binaries/linux64/m.so")
            .unwrap()
            .read_to_end(&mut so)
            .unwrap();
        assert_eq!(so, b"\x7fELF...");
        assert!(!dir.path().join("best.fmu.partial").exists());
    }
}
