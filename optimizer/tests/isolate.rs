//! `--isolate`: a third-party FMU that segfaults or hangs for some parameter values fails those chromosomes
//! (the message names the FMU call), its worker process is restarted and the run goes on; every other
//! chromosome scores exactly what it scores in-process; on the well-behaved cpg.fmu a whole session is the
//! same with and without --isolate.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use cosim::MasterConfig;
use evo::Evaluator;
use gaitopt::evaluate::isolate::WorkerCommand;
use gaitopt::evaluate::{CoSimEvaluator, EvalSetup, IsolatedEvaluator, Scored};
use gaitopt::gait::Fitness;
use plant::{Engine, PlantConfig};
use test_support::bad_fmu;

mod common;

const DURATION: f64 = 0.3;

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("isolate")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn plant() -> PlantConfig {
    PlantConfig {
        engine: Engine::Tree,
        ..PlantConfig::default()
    }
}

fn master() -> MasterConfig {
    MasterConfig {
        duration: DURATION,
        ..MasterConfig::default()
    }
}

fn worker(fmu: &Path) -> WorkerCommand {
    // What `--isolate` starts: the optimizer's hidden worker subcommand with these settings.
    EvalSetup {
        isolate: true,
        ..EvalSetup::new(fmu.to_path_buf(), DURATION, Engine::Tree)
    }
    .worker_command(PathBuf::from(env!("CARGO_BIN_EXE_optimizer")))
    .unwrap()
}

/// A chromosome (muFL, OFL, muHL, OHL, omega_sw, KFL, KHL) with the given muFL.
fn chromosome(mu_fl: f64) -> Vec<f64> {
    vec![mu_fl, -5.0, 300.0, 5.0, 6.0, 30.0, 30.0]
}

#[test]
fn crashing_and_hanging_chromosomes_fail_the_others_are_unchanged() {
    let dir = scratch("evaluator");
    let bad = bad_fmu::build(&dir.join("bad"), true);
    let good = bad_fmu::build(&dir.join("good"), false);
    let isolated_ev = IsolatedEvaluator::new(&bad, master(), 2, worker(&bad)).unwrap();
    let pool = isolated_ev.isolated();
    assert!(pool.limit() >= gaitopt::evaluate::isolate::MIN_LIMIT);
    let in_process_ev = CoSimEvaluator::new(&good, plant(), master(), 2).unwrap();
    // The GA's view of both: the default fitness of their metrics.
    let isolated = Scored::new(&isolated_ev, Fitness::default());
    let in_process = Scored::new(&in_process_ev, Fitness::default());
    // Two crash, two hang, three are fine; in an order that mixes them over both workers.
    let mus = [400.0, 3500.0, 50.0, 900.0, 3200.0, 20.0, 1600.0];
    let batch: Vec<Vec<f64>> = mus.iter().map(|&m| chromosome(m)).collect();
    let t0 = Instant::now();
    let got = isolated.evaluate(&batch);
    let took = t0.elapsed().as_secs_f64();
    let want = in_process.evaluate(&batch);
    for ((mu, g), w) in mus.iter().zip(&got).zip(&want) {
        let w = w.as_ref().expect("the good FMU evaluates everything");
        if *mu > bad_fmu::CRASH_ABOVE {
            let e = g.as_ref().unwrap_err().message.clone();
            assert!(
                e.contains("crashed") && e.contains("SIGSEGV") && e.contains("in fmi2DoStep"),
                "muFL = {mu}: {e}"
            );
            assert!(e.contains("restarted"), "{e}");
        } else if *mu < bad_fmu::SLEEP_BELOW {
            let e = g.as_ref().unwrap_err().message.clone();
            assert!(
                e.contains("fmi2DoStep") && e.contains("did not return within"),
                "muFL = {mu}: {e}"
            );
        } else {
            let g = g.as_ref().unwrap_or_else(|e| panic!("muFL = {mu}: {e}"));
            assert_eq!(
                g.to_bits(),
                w.to_bits(),
                "muFL = {mu}: {g} vs {w} in-process"
            );
        }
    }
    assert_eq!(pool.restarts(), 4);
    // Two hangs at the limit (2 s), on two workers in parallel, plus restarts: well below a minute.
    assert!(took < 30.0, "{took} s");
    // The restarted workers go on evaluating.
    let again = isolated.evaluate(&[chromosome(400.0), chromosome(900.0)]);
    assert_eq!(
        again[0].as_ref().unwrap().to_bits(),
        want[0].as_ref().unwrap().to_bits()
    );
    assert_eq!(
        again[1].as_ref().unwrap().to_bits(),
        want[3].as_ref().unwrap().to_bits()
    );
}

fn optimizer_ok(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_optimizer"))
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "optimizer {args:?} failed:\n{err}");
    err
}

#[test]
fn a_session_with_the_crashing_and_hanging_fmu_finishes() {
    let dir = scratch("session");
    let bad = bad_fmu::build(&dir.join("fmu"), true);
    let out = dir.join("out");
    // muFL in [1, 3600]: about 17 % of the chromosomes crash, about 3 % hang.
    let stderr = optimizer_ok(&[
        "--fmu",
        bad.to_str().unwrap(),
        "--isolate",
        "--engine",
        "tree",
        "--population",
        "12",
        "--generations",
        "3",
        "--duration",
        "0.3",
        "--threads",
        "2",
        "--seed",
        "5",
        "--bound",
        "muFL=1:3600",
        "--out",
        out.to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(out.join("generations.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3, "{csv}");
    assert!(out.join("best.json").is_file());
    assert!(
        stderr.contains("crashed its isolated worker") && stderr.contains("in fmi2DoStep"),
        "no crash reported:\n{stderr}"
    );
}

#[test]
fn on_a_well_behaved_fmu_a_session_is_the_same_with_and_without_isolate() {
    let fmu = common::cpg_fmu();
    let mut results = vec![];
    for isolate in [false, true] {
        let out = scratch(if isolate { "cpg-isolated" } else { "cpg" });
        let mut args = vec![
            "--fmu",
            fmu.to_str().unwrap(),
            "--engine",
            "tree",
            "--population",
            "8",
            "--generations",
            "2",
            "--duration",
            "0.5",
            "--threads",
            "2",
            "--seed",
            "9",
            "--out",
            out.to_str().unwrap(),
        ];
        if isolate {
            args.push("--isolate");
        }
        optimizer_ok(&args);
        let best = std::fs::read_to_string(out.join("best.json")).unwrap();
        let csv = std::fs::read_to_string(out.join("generations.csv")).unwrap();
        // Everything but the wall-time column.
        let rows: Vec<String> = csv
            .lines()
            .map(|l| {
                let mut f: Vec<&str> = l.split(',').collect();
                f.pop();
                f.join(",")
            })
            .collect();
        let best: serde_json::Value = serde_json::from_str(&best).unwrap();
        results.push((rows, best["parameters"].clone(), best["fitness"].clone()));
    }
    assert_eq!(results[0], results[1]);
}
