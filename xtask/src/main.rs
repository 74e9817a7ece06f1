//! Project tasks, run as `cargo xtask <task>`:
//!
//! - `fmu`: regenerate `modelDescription/modelDescription.xml` from the variable table, build the CPG in
//!   release and write `target/fmu/cpg.fmu`;
//! - `model-description`: only regenerate `modelDescription/modelDescription.xml`.

use anyhow::{Context, Result, bail};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the workspace")
        .to_path_buf()
}

fn write_model_description(root: &Path) -> Result<String> {
    let xml = cpg::model_description::xml();
    let path = root.join("modelDescription/modelDescription.xml");
    let old = fs::read_to_string(&path).unwrap_or_default();
    if old != xml {
        fs::create_dir_all(path.parent().expect("has a parent"))?;
        fs::write(&path, &xml).with_context(|| format!("writing {}", path.display()))?;
        eprintln!("updated {}", path.display());
    }
    Ok(xml)
}

fn documentation() -> String {
    let mut rows = String::new();
    for v in cpg::variables::VARIABLES {
        let range = match (v.min, v.max) {
            (Some(a), Some(b)) => format!("[{a}, {b}]"),
            _ => String::new(),
        };
        let start = v.start.map(|s| s.to_string()).unwrap_or_default();
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{:?}</td><td>{}</td><td>{start}</td><td>{range}</td><td>{}</td></tr>\n",
            v.name,
            v.kind,
            v.unit.unwrap_or(""),
            v.description
        ));
    }
    format!(
        r#"<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>cpg.fmu</title></head>
<body>
<h1>cpg.fmu: a Central Pattern Generator for a quadruped crawl</h1>
<p>Four coupled Hopf oscillators, one per hip (FL, FR, HL, HR), generate a crawl gait with lift-off order
FL, HR, FR, HL and duty factor <code>duty_factor</code>. Each hip oscillates around its offset O with amplitude
sqrt(mu) and period 4&pi;/omega_sw (at duty factor 0.75); stance (the slow half, <code>stance_XX</code> true)
sweeps the paw backward. Knees are held at their stance angle K in stance and flexed by
<code>knee_swing_lift</code> at mid-swing. Outputs are joint set points of the Sony AIBO ERS-7 in degrees
(fore J1 positive swings the paw forward, hind J1 positive swings it backward).</p>
<p>FMI 2.0 Co-Simulation; any communication step is accepted and subdivided into explicit Euler steps of
<code>step_size</code> (default 1 ms). The default experiment runs 12 s at 1 ms.</p>
<table border="1" cellspacing="0" cellpadding="3">
<tr><th>name</th><th>kind</th><th>unit</th><th>start</th><th>range</th><th>description</th></tr>
{rows}</table>
<p>Built by gaitfmu cpg_fmu {}.</p>
</body></html>
"#,
        env!("CARGO_PKG_VERSION")
    )
}

fn fmu() -> Result<()> {
    let root = root();
    let xml = write_model_description(&root)?;
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .current_dir(&root)
        .args(["build", "--release", "-p", "cpg_fmu", "--lib"])
        .status()
        .context("running cargo build")?;
    if !status.success() {
        bail!("cargo build --release -p cpg_fmu failed");
    }
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"));
    let so = target.join("release/libcpg.so");
    let binary = fs::read(&so).with_context(|| format!("reading {}", so.display()))?;
    let out_dir = target.join("fmu");
    fs::create_dir_all(&out_dir)?;
    let out = out_dir.join("cpg.fmu");
    let tmp = out_dir.join("cpg.fmu.partial");
    {
        let file = fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        let mut zip = zip::ZipWriter::new(file);
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .unix_permissions(0o644);
        let exe = opts.unix_permissions(0o755);
        zip.start_file("modelDescription.xml", opts)?;
        zip.write_all(xml.as_bytes())?;
        zip.add_directory("binaries/", opts)?;
        zip.add_directory("binaries/linux64/", opts)?;
        zip.start_file(
            format!(
                "binaries/linux64/{}.so",
                cpg::model_description::MODEL_IDENTIFIER
            ),
            exe,
        )?;
        zip.write_all(&binary)?;
        zip.add_directory("documentation/", opts)?;
        zip.start_file("documentation/index.html", opts)?;
        zip.write_all(documentation().as_bytes())?;
        zip.finish()?;
    }
    fs::rename(&tmp, &out)?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

fn main() -> Result<()> {
    let task = std::env::args().nth(1).unwrap_or_default();
    match task.as_str() {
        "fmu" => fmu(),
        "model-description" => write_model_description(&root()).map(|_| ()),
        _ => {
            eprintln!(
                "usage: cargo xtask <task>\n\n  fmu                 build target/fmu/cpg.fmu (release) and refresh modelDescription/\n  model-description   only refresh modelDescription/modelDescription.xml"
            );
            std::process::exit(2)
        }
    }
}
