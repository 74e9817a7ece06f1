//! The SSP path end to end: `simulate --ssp target/fmu/crawl.ssp` gives the in-process `simulate --fmu`
//! numbers (same gait, same engine) to 1e-9; a GA run through `--ssp` finds exactly what the `--fmu`
//! run finds and writes `best.ssp`, which our master re-simulates to best.json's fitness and fmpy's
//! `simulate_ssp` runs to best.json's metrics (fmpy differs in its first step, see below). The fmpy part
//! needs python3 with fmpy on PATH (`./test.sh` puts the project's venv there).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::{cpg_fmu, crawl_ssp, run_ok as optimizer_ok};

fn scratch(name: &str) -> PathBuf {
    common::scratch("cli_ssp", name)
}

/// `(velocity, vibration, wsm, fitness)` from simulate's "exact" lines.
fn exact(out: &Output) -> [f64; 4] {
    let text = String::from_utf8_lossy(&out.stdout);
    let mut v = [f64::NAN; 4];
    for line in text.lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.first() == Some(&"exact") {
            for (i, key) in ["velocity", "vibration", "wsm"].iter().enumerate() {
                let at = words.iter().position(|w| w == key).unwrap();
                v[i] = words[at + 1].parse().unwrap();
            }
        }
        if let Some(p) = line.find("(exactly ") {
            v[3] = line[p + 9..].trim_end_matches(')').parse().unwrap();
        }
    }
    assert!(
        v.iter().all(|x| x.is_finite()),
        "no exact values in:\n{text}"
    );
    v
}

fn assert_close(a: [f64; 4], b: [f64; 4], rel: f64, what: &str) {
    for (i, name) in ["velocity", "vibration", "wsm", "fitness"]
        .iter()
        .enumerate()
    {
        let d = (a[i] - b[i]).abs() / b[i].abs().max(1e-300);
        assert!(
            d <= rel,
            "{what}: {name} {} vs {} (relative {d:e})",
            a[i],
            b[i]
        );
    }
}

#[test]
fn simulate_ssp_equals_simulate_fmu_on_both_engines() {
    let (fmu, ssp) = (cpg_fmu(), crawl_ssp());
    for (engine, duration) in [("tree", "12"), ("rapier", "3")] {
        let a = optimizer_ok(&[
            "simulate",
            "--fmu",
            fmu.to_str().unwrap(),
            "--engine",
            engine,
            "--duration",
            duration,
            "--set",
            "muFL=400",
            "--set",
            "OFL=-8",
        ]);
        let b = optimizer_ok(&[
            "simulate",
            "--ssp",
            ssp.to_str().unwrap(),
            "--engine",
            engine,
            "--duration",
            duration,
            "--set",
            "cpg.muFL=400",
            "--set",
            "cpg.OFL=-8",
        ]);
        let (fa, fb) = (exact(&a), exact(&b));
        assert_close(fb, fa, 1e-9, engine);
        assert!(fa[0] > 0.01, "{engine}: the gait walks ({})", fa[0]);
        // The duty factors come from the plant's contact outputs and match too (same printed line).
        let duty = |o: &Output| {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .find(|l| l.contains("duty factor"))
                .unwrap()
                .to_string()
        };
        assert_eq!(duty(&a), duty(&b), "{engine}");
    }
}

#[test]
fn simulate_ssp_refuses_bad_names_and_values() {
    let ssp = crawl_ssp();
    for (set, needle) in [
        ("muFL=400", "component.variable"),
        ("cpg.muFl=400", "did you mean muFL"),
        ("cpg.muFL=99999", "outside its range"),
        ("ers7.engine=warp", "rapier = 1, tree = 2"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_optimizer"))
            .args([
                "simulate",
                "--ssp",
                ssp.to_str().unwrap(),
                "--duration",
                "0.1",
                "--set",
                set,
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{set} accepted");
        assert!(err.contains(needle), "{set}: {err}");
    }
}

#[test]
fn simulate_ssp_refuses_a_step_the_plant_cannot_take() {
    let out = Command::new(env!("CARGO_BIN_EXE_optimizer"))
        .args([
            "simulate",
            "--ssp",
            crawl_ssp().to_str().unwrap(),
            "--duration",
            "0.03",
            "--step",
            "0.0015",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("component 'ers7'") && err.contains("multiple"),
        "{err}"
    );
    assert_eq!(
        err.matches("fmi2DoStep returned").count(),
        1,
        "said once: {err}"
    );
}

fn require_fmpy() {
    let out = Command::new("python3")
        .args(["-c", "import fmpy; print(fmpy.__version__)"])
        .output();
    match out {
        Ok(o) if o.status.success() => {}
        _ => panic!(
            "this test needs python3 with fmpy on PATH (./test.sh provides the venv; or `pip install fmpy==0.3.32`)"
        ),
    }
}

/// fmpy's `simulate_ssp` on a system: the last row's `ers7.velocity`, `ers7.vibration`, `ers7.wsm`.
fn fmpy_metrics(ssp: &Path, stop: f64) -> [f64; 3] {
    let script = format!(
        r#"
import sys
from fmpy.ssp.simulation import simulate_ssp
r = simulate_ssp(sys.argv[1], stop_time={stop:?}, step_size=0.001)
print(repr(float(r['ers7.velocity'][-1])), repr(float(r['ers7.vibration'][-1])), repr(float(r['ers7.wsm'][-1])))
"#
    );
    let out = Command::new("python3")
        .arg("-c")
        .arg(&script)
        .arg(ssp)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "fmpy failed on {}:\n{}",
        ssp.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Vec<f64> = text
        .split_whitespace()
        .map(|w| w.parse().unwrap())
        .collect();
    [v[0], v[1], v[2]]
}

#[test]
fn optimizer_through_ssp_matches_fmu_and_best_ssp_runs_in_fmpy() {
    require_fmpy();
    let (fmu, ssp) = (cpg_fmu(), crawl_ssp());
    let common = [
        "--population",
        "6",
        "--generations",
        "2",
        "--duration",
        "3",
        "--engine",
        "tree",
        "--seed",
        "3",
        "--seed-gait",
        "--threads",
        "2",
    ];
    let (da, db) = (scratch("fmu"), scratch("ssp"));
    let mut args = vec![
        "--fmu",
        fmu.to_str().unwrap(),
        "--out",
        da.to_str().unwrap(),
    ];
    args.extend(common);
    optimizer_ok(&args);
    let mut args = vec![
        "--ssp",
        ssp.to_str().unwrap(),
        "--out",
        db.to_str().unwrap(),
    ];
    args.extend(common);
    optimizer_ok(&args);
    let read = |d: &Path, f: &str| std::fs::read_to_string(d.join(f)).unwrap();
    let (ja, jb): (serde_json::Value, serde_json::Value) = (
        serde_json::from_str(&read(&da, "best.json")).unwrap(),
        serde_json::from_str(&read(&db, "best.json")).unwrap(),
    );
    // The same GA on the same numbers: the same best gait, bit for bit (to 1e-9 at least).
    assert_eq!(ja["parameters"], jb["parameters"]);
    let (fa, fb) = (
        ja["fitness"].as_f64().unwrap(),
        jb["fitness"].as_f64().unwrap(),
    );
    assert!((fa - fb).abs() <= 1e-9 * fa.abs(), "{fa} vs {fb}");
    assert_eq!(
        read(&da, "generations.csv").lines().count(),
        read(&db, "generations.csv").lines().count()
    );
    assert!(db.join("best.fmu").is_file() && db.join("best.ssp").is_file());
    // best.ssp in our master (its .ssv and its cpg.fmu both carry the best gait) gives best.json.
    let best_ssp = db.join("best.ssp");
    let out = optimizer_ok(&[
        "simulate",
        "--ssp",
        best_ssp.to_str().unwrap(),
        "--engine",
        "tree",
        "--duration",
        "3",
    ]);
    let m = &jb["metrics"];
    let want = [
        m["velocity"].as_f64().unwrap(),
        m["vibration"].as_f64().unwrap(),
        m["wsm"].as_f64().unwrap(),
        fb,
    ];
    assert_close(exact(&out), want, 1e-12, "best.ssp in our master");
    // fmpy uses the FMUs' start values (best.fmu inside best.ssp; ers7's default engine is tree) and
    // steps Jacobi like us, but its connections start at 0: the plant's first 1 ms step sees hips and
    // knees at 0 instead of the CPG's outputs, a small kick. Within 2 % of best.json here.
    let f = fmpy_metrics(&best_ssp, 3.0);
    for (i, name) in ["velocity", "vibration", "wsm"].iter().enumerate() {
        let d = (f[i] - want[i]).abs() / want[i].abs();
        assert!(
            d < 0.02,
            "fmpy {name} {} vs best.json {} ({:.2} %)",
            f[i],
            want[i],
            100.0 * d
        );
    }
}

/// crawl.ssp with its SSD's DefaultExperiment replaced by `experiment` (the element, or "" for none),
/// written to the scratch folder as `name`.
fn crawl_with_experiment(name: &str, experiment: &str) -> PathBuf {
    let mut entries = test_support::read_zip(&crawl_ssp());
    let ssd = entries
        .iter_mut()
        .find(|(n, _)| n == "SystemStructure.ssd")
        .expect("crawl.ssp has a SystemStructure.ssd");
    let text = String::from_utf8(ssd.1.clone()).unwrap();
    let old = r#"<ssd:DefaultExperiment startTime="0.0" stopTime="12.0"/>"#;
    assert!(text.contains(old), "crawl.ssp's DefaultExperiment changed");
    ssd.1 = text.replace(old, experiment).into_bytes();
    let path = scratch(name);
    test_support::write_zip(&path, &entries);
    path
}

/// The lines of `out`'s stdout and stderr.
fn said(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Issue 25: `simulate --ssp` simulates the SSD's DefaultExperiment (stopTime - startTime) unless
/// `--duration` is given, and says which it used; an SSD whose experiment cannot be a duration is refused
/// with the file and the way out named.
#[test]
fn simulate_ssp_takes_its_duration_from_the_ssd_unless_told() {
    let ssp = crawl_with_experiment(
        "experiment-0.6.ssp",
        r#"<ssd:DefaultExperiment startTime="1" stopTime="1.6"/>"#,
    );
    let s = ssp.to_str().unwrap();
    let out = said(&optimizer_ok(&["simulate", "--ssp", s]));
    assert!(
        out.contains("duration 0.6 s (from the SSD's DefaultExperiment)"),
        "{out}"
    );
    assert!(out.contains("metrics over 0.60 s"), "{out}");
    let out = said(&optimizer_ok(&[
        "simulate",
        "--ssp",
        s,
        "--duration",
        "0.3",
    ]));
    assert!(out.contains("duration 0.3 s (from --duration)"), "{out}");
    assert!(out.contains("metrics over 0.30 s"), "{out}");

    // stopTime - startTime shorter than one sensor period: not a duration the metrics can use.
    let short = crawl_with_experiment(
        "experiment-0.01.ssp",
        r#"<ssd:DefaultExperiment startTime="2" stopTime="2.01"/>"#,
    );
    let out = common::run(&["simulate", "--ssp", short.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "accepted: {err}");
    assert!(
        err.contains("experiment-0.01.ssp")
            && err.contains("DefaultExperiment")
            && err.contains("give one with --duration"),
        "{err}"
    );
    // Told a duration, the command does not need the SSD's.
    optimizer_ok(&[
        "simulate",
        "--ssp",
        short.to_str().unwrap(),
        "--duration",
        "0.06",
    ]);
}

/// Issue 25: the optimizer's `--ssp` (and `bench --ssp`) takes the SSD's DefaultExperiment as the
/// evaluations' duration (summary.md says so), `--duration` wins, and a resume keeps the session's.
#[test]
fn optimizer_ssp_takes_its_duration_from_the_ssd_unless_told() {
    let ssp = crawl_with_experiment(
        "experiment-0.3.ssp",
        r#"<ssd:DefaultExperiment stopTime="0.3"/>"#,
    );
    let s = ssp.to_str().unwrap();
    let small = ["--population", "2", "--generations", "2", "--threads", "1"];
    let dir = scratch("ssd-duration");
    let d = dir.to_str().unwrap();
    let mut args = vec!["--ssp", s, "--out", d, "--halt-after", "1"];
    args.extend(small);
    let out = said(&optimizer_ok(&args));
    assert!(
        out.contains("0.3 s evaluations (duration from the SSD's DefaultExperiment)"),
        "{out}"
    );
    optimizer_ok(&["--resume", d]);
    let summary = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(
        summary.contains("0.3 s evaluations; duration from the SSD's DefaultExperiment;"),
        "{summary}"
    );

    // bench times evaluations of the same duration.
    let out = said(&optimizer_ok(&[
        "bench",
        "--ssp",
        s,
        "--method",
        "repair",
        "--population",
        "2",
        "--generations",
        "1",
        "--threads",
        "1",
    ]));
    assert!(
        out.contains("0.3 s evaluations (duration from the SSD's DefaultExperiment)"),
        "{out}"
    );

    let told = scratch("ssd-duration-told");
    let t = told.to_str().unwrap();
    let mut args = vec!["--ssp", s, "--out", t, "--duration", "0.09"];
    args.extend(small);
    optimizer_ok(&args);
    let summary = std::fs::read_to_string(told.join("summary.md")).unwrap();
    assert!(
        summary.contains("0.09 s evaluations; duration from --duration;"),
        "{summary}"
    );
}
