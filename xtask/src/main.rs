//! Project tasks, run as `cargo xtask <task>`:
//!
//! - `fmu`: regenerate `modelDescription/modelDescription.xml` from the CPG's variable table, build the CPG
//!   and the plant in release and write `target/fmu/cpg.fmu` and `target/fmu/ers7.fmu`, then the system of
//!   both, `target/fmu/crawl.ssp` (SSP 1.0, see `crawl_ssp.rs`);
//! - `model-description`: only regenerate `modelDescription/modelDescription.xml`.

use anyhow::{Context, Result, bail};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

mod crawl_ssp;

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

/// One row per variable of a table, for the FMU's `documentation/index.html`.
fn variable_rows<Q>(vars: &[fmi_export::Variable<Q>]) -> String {
    let mut rows = String::new();
    for v in vars {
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
    rows
}

fn documentation(title: &str, intro: &str, rows: &str) -> String {
    format!(
        r#"<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{title}</title></head>
<body>
<h1>{title}</h1>
{intro}
<table border="1" cellspacing="0" cellpadding="3">
<tr><th>name</th><th>kind</th><th>unit</th><th>start</th><th>range</th><th>description</th></tr>
{rows}</table>
<p>Built by gaitfmu {}.</p>
</body></html>
"#,
        env!("CARGO_PKG_VERSION")
    )
}

const CPG_INTRO: &str = r#"<p>Four coupled Hopf oscillators, one per hip (FL, FR, HL, HR), generate the gaits of a quadruped:
the walk (the paper's crawl, lift-off order FL, HR, FR, HL, duty factor <code>duty_factor</code>, the default),
the trot (diagonal pairs), the pace (lateral pairs) and the bound (fore and hind pairs), each a set of lift-off
delays and a duty factor; <code>gait</code> picks the one the network starts in. Each hip oscillates around its
offset O with amplitude sqrt(mu) and period 4&pi;/omega_sw (the walk at duty factor 0.75); stance
(<code>stance_XX</code> true) sweeps the paw backward. Knees are held at their stance angle K in stance and flexed
by <code>knee_swing_lift</code> at mid-swing. Outputs are joint set points of the Sony AIBO ERS-7 in degrees
(fore J1 positive swings the paw forward, hind J1 positive swings it backward), each leg's phase in its cycle,
the active gait and the progress of a gait transition.</p>
<p>Inputs command the network while it runs: <code>drive</code> (0..1) raises frequency and amplitude and
switches walk to trot at <code>drive_walk_to_trot</code> (back below it minus <code>drive_hysteresis</code>);
<code>gait_command</code> (1..4) switches gait directly; <code>turn</code> (-1..1, positive left) shortens the
strides on the inner side. Transitions move the phase relations smoothly, no set point faster than in steady
walking. With every input at its start value the outputs are the paper's open-loop crawl.</p>
<p>FMI 2.0 Co-Simulation; any communication step is accepted and subdivided into explicit Euler steps of
<code>step_size</code> (default 1 ms). The default experiment runs 12 s at 1 ms.</p>"#;

const ERS7_INTRO: &str = r#"<p>The Sony AIBO ERS-7 (URDF in <code>resources/ers7.urdf</code>, 1.63 kg, 12 servoed joints) standing on
flat ground, simulated by gaitfmu's plant: the Rapier multibody engine or gaitfmu's tree engine
(<code>engine</code>), PD position servos with the ERS-7's torque and speed limits. Inputs are the hip (J1) and
knee (J3) set points in degrees, named like the outputs of <code>cpg.fmu</code> so the two wire by name; the
abductors (J2) are held at 0. Outputs are the trunk pose, the centre of mass, the paw contacts, the joint
angles, and the running gait metrics since t = 0 (sampled every 30 ms; frozen at a fall): their values at the
stop time are the evaluation gaitfmu's optimizer scores.</p>
<p>FMI 2.0 Co-Simulation; a communication step must be a whole number of physics steps
(<code>step_size</code>, default 1 ms). The default experiment runs 12 s at 1 ms.</p>"#;

const COMMANDER_INTRO: &str = r#"<p>A small controller of the kind another tool would send commands from: <code>drive</code> is
<code>drive_from</code> until <code>ramp_start</code>, then a linear ramp to <code>drive_to</code> at
<code>ramp_end</code>; <code>turn</code> is <code>turn_value</code> from <code>turn_start</code> until
<code>turn_end</code>, 0 otherwise. In <code>transition.ssp</code> its outputs feed the inputs of the same names of
<code>cpg.fmu</code>: by default the walk turns left (0.5) from 1 to 5 s, then the drive ramps from 0.2 to 0.8
between 6 and 9 s, crossing the CPG's walk-to-trot threshold at 7.5 s.</p>
<p>FMI 2.0 Co-Simulation; any communication step. The default experiment runs 14 s.</p>"#;

/// What goes into one FMU archive.
struct FmuPackage<'a> {
    /// Cargo package to build.
    package: &'a str,
    /// Its cdylib's file stem (`lib<stem>.so`).
    lib: &'a str,
    /// The model identifier (the binary's name in the FMU).
    identifier: &'a str,
    xml: String,
    docs: String,
    /// Files under `resources/`.
    resources: Vec<(&'a str, Vec<u8>)>,
}

fn package(root: &Path, p: FmuPackage) -> Result<PathBuf> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .current_dir(root)
        .args(["build", "--release", "-p", p.package, "--lib"])
        .status()
        .context("running cargo build")?;
    if !status.success() {
        bail!("cargo build --release -p {} failed", p.package);
    }
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"));
    let so = target.join(format!("release/lib{}.so", p.lib));
    let binary = fs::read(&so).with_context(|| format!("reading {}", so.display()))?;
    let out_dir = target.join("fmu");
    fs::create_dir_all(&out_dir)?;
    let out = out_dir.join(format!("{}.fmu", p.identifier));
    let tmp = out_dir.join(format!("{}.fmu.partial", p.identifier));
    {
        let file = fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        let mut zip = zip::ZipWriter::new(file);
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .unix_permissions(0o644);
        let exe = opts.unix_permissions(0o755);
        zip.start_file("modelDescription.xml", opts)?;
        zip.write_all(p.xml.as_bytes())?;
        zip.add_directory("binaries/", opts)?;
        zip.add_directory("binaries/linux64/", opts)?;
        zip.start_file(format!("binaries/linux64/{}.so", p.identifier), exe)?;
        zip.write_all(&binary)?;
        zip.add_directory("documentation/", opts)?;
        zip.start_file("documentation/index.html", opts)?;
        zip.write_all(p.docs.as_bytes())?;
        if !p.resources.is_empty() {
            zip.add_directory("resources/", opts)?;
            for (name, bytes) in &p.resources {
                zip.start_file(format!("resources/{name}"), opts)?;
                zip.write_all(bytes)?;
            }
        }
        zip.finish()?;
    }
    fs::rename(&tmp, &out)?;
    eprintln!("wrote {}", out.display());
    Ok(out)
}

fn fmu() -> Result<()> {
    let root = root();
    let xml = write_model_description(&root)?;
    let cpg_xml = xml.clone();
    package(
        &root,
        FmuPackage {
            package: "cpg_fmu",
            lib: "cpg",
            identifier: cpg::model_description::MODEL_IDENTIFIER,
            xml,
            docs: documentation(
                "cpg.fmu: a Central Pattern Generator for quadruped gaits",
                CPG_INTRO,
                &variable_rows(cpg::variables::VARIABLES),
            ),
            resources: vec![],
        },
    )?;
    let urdf = fs::read(root.join("models/ers7.urdf")).context("reading models/ers7.urdf")?;
    let ers7_fmu = package(
        &root,
        FmuPackage {
            package: "plant_fmu",
            lib: "ers7",
            identifier: ers7::variables::INFO.model_identifier,
            xml: fmi_export::model_description::xml(&ers7::variables::INFO),
            docs: documentation(
                "ers7.fmu: the Sony AIBO ERS-7 on flat ground, with gait metrics",
                ERS7_INTRO,
                &variable_rows(ers7::variables::VARIABLES),
            ),
            resources: vec![("ers7.urdf", urdf)],
        },
    )?;
    let out_dir = ers7_fmu
        .parent()
        .context("the FMU is written into a folder")?;
    let ers7_xml = fmi_export::model_description::xml(&ers7::variables::INFO);
    crawl_ssp::write(out_dir, &cpg_xml, &ers7_xml)?;
    let commander_xml = fmi_export::model_description::xml(&commander::INFO);
    package(
        &root,
        FmuPackage {
            package: "commander_fmu",
            lib: "commander",
            identifier: commander::INFO.model_identifier,
            xml: commander_xml.clone(),
            docs: documentation(
                "commander.fmu: drive and turn commands over time, for cpg.fmu",
                COMMANDER_INTRO,
                &variable_rows(commander::VARIABLES),
            ),
            resources: vec![],
        },
    )?;
    crawl_ssp::write_transition(out_dir, &commander_xml, &cpg_xml, &ers7_xml)?;
    Ok(())
}

fn main() -> Result<()> {
    let task = std::env::args().nth(1).unwrap_or_default();
    match task.as_str() {
        "fmu" => fmu(),
        "model-description" => write_model_description(&root()).map(|_| ()),
        _ => {
            eprintln!(
                "usage: cargo xtask <task>\n\n  fmu                 build target/fmu/{{cpg,ers7,commander}}.fmu (release) and target/fmu/{{crawl,transition}}.ssp, refresh modelDescription/\n  model-description   only refresh modelDescription/modelDescription.xml"
            );
            std::process::exit(2)
        }
    }
}
