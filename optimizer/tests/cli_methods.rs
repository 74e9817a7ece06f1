//! Integration tests of the optimizer's methods beside the paper's GA (`--method cmaes`, and lists such as
//! `tournament,cmaes`) on the packaged CPG FMU: each method runs as itself, within the session's budget of
//! simulations per run, with `--population` as CMA-ES's lambda, and resumes to the uninterrupted result.

use std::path::{Path, PathBuf};

use gaitopt::method::Method;
use gaitopt::session::{Checkpoint, RunState};

mod common;
use common::{
    cpg_fmu, csv_without_wall_time, read_json, run as optimizer, run_ok as optimizer_ok, text,
};

fn scratch(name: &str) -> PathBuf {
    common::scratch("cli_methods", name)
}

/// A short session of tournament and CMA-ES: population (and lambda) 6, 4 generations, so a run's budget is
/// 24 simulations of 1 s.
fn args<'a>(fmu: &'a str, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "--fmu",
        fmu,
        "--out",
        out,
        "--method",
        "tournament,cmaes",
        "--population",
        "6",
        "--generations",
        "4",
        "--duration",
        "1",
        "--seed",
        "5",
        "--seed-gait",
        "--no-engine-check",
    ];
    v.extend(extra);
    v
}

/// The generations.csv rows (wall time aside) of `method`.
fn rows_of(dir: &Path, method: &str) -> Vec<Vec<String>> {
    csv_without_wall_time(dir)
        .into_iter()
        .filter(|r| r[1] == method)
        .collect()
}

/// The simulations of a method's run at its last row.
fn final_simulations(dir: &Path, method: &str) -> u64 {
    rows_of(dir, method).last().expect("rows of the method")[7]
        .parse()
        .unwrap()
}

#[test]
fn cmaes_runs_as_cmaes_with_lambda_from_population_within_the_budget() {
    let fmu = cpg_fmu();
    let dir = scratch("halted");
    let d = dir.to_str().unwrap();
    // Halt inside CMA-ES's run (the tournament run takes 4 generations) to see its saved state.
    optimizer_ok(&args(fmu.to_str().unwrap(), d, &["--halt-after", "6"]));
    let ck = Checkpoint::load(&dir).unwrap();
    assert_eq!(ck.settings.methods, [Method::Tournament, Method::Cmaes]);
    assert_eq!(ck.finished.len(), 1);
    assert_eq!(ck.finished[0].method, Method::Tournament);
    let cur = ck.current.first().expect("the CMA-ES run in progress");
    assert_eq!(cur.method, Method::Cmaes);
    let RunState::Cmaes(state) = &cur.state else {
        panic!("the cmaes run saved a {:?}", cur.state)
    };
    assert_eq!(state.completed_generations, 2);
    let run = state.current.as_ref().expect("a CMA-ES run in progress");
    assert_eq!(run.lambda, 6, "--population sets lambda");
    assert_eq!(state.config.max_evaluations, Some(24));
    // The hand-tuned gait is the first mean.
    assert_eq!(
        state.config.initial_mean.as_ref().map(Vec::len),
        Some(7),
        "--seed-gait starts CMA-ES at the hand-tuned gait"
    );

    optimizer_ok(&["--resume", d]);
    let ck = Checkpoint::load(&dir).unwrap();
    assert_eq!(ck.finished.len(), 2);
    assert!(ck.current.is_empty());
    // The same budget: CMA-ES spends exactly 24 simulations (infeasible samples are not simulated, so it
    // takes more generations of 6 than the GA); the tournament GA at most 24.
    assert_eq!(final_simulations(&dir, "cmaes"), 24);
    assert!(final_simulations(&dir, "tournament") <= 24);
    assert!(
        rows_of(&dir, "cmaes").len() > 4,
        "{:?}",
        rows_of(&dir, "cmaes")
    );
    let summary = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(summary.contains("| cmaes | 1 |"), "{summary}");
    assert!(
        summary.contains("at most 24 simulations per run"),
        "{summary}"
    );
    assert!(dir.join("best-cmaes.html").exists());

    // Resumed twice over (a halt in CMA-ES's run) is the uninterrupted session, file for file.
    let whole = scratch("uninterrupted");
    optimizer_ok(&args(fmu.to_str().unwrap(), whole.to_str().unwrap(), &[]));
    assert_eq!(csv_without_wall_time(&whole), csv_without_wall_time(&dir));
    assert_eq!(
        read_json(&whole.join("best.json")),
        read_json(&dir.join("best.json"))
    );
}

#[test]
fn cmaes_alone_differs_from_the_ga_and_depends_on_its_seed_only() {
    let fmu = cpg_fmu();
    let fmu = fmu.to_str().unwrap();
    let run = |name: &str, method: &str, threads: &str, seed: &str| {
        let dir = scratch(name);
        optimizer_ok(&[
            "--fmu",
            fmu,
            "--out",
            dir.to_str().unwrap(),
            "--method",
            method,
            "--generations",
            "2",
            "--population",
            "5",
            "--duration",
            "1",
            "--seed",
            seed,
            "--threads",
            threads,
            "--no-engine-check",
        ]);
        dir
    };
    let one = run("cmaes-1-thread", "cmaes", "1", "1");
    let two = run("cmaes-2-threads", "cmaes", "2", "1");
    assert_eq!(csv_without_wall_time(&one), csv_without_wall_time(&two));
    let other_seed = run("cmaes-seed-2", "cmaes", "2", "2");
    assert_ne!(
        csv_without_wall_time(&one),
        csv_without_wall_time(&other_seed)
    );
    let ga = run("tournament", "tournament", "2", "1");
    assert_eq!(rows_of(&ga, "tournament").len(), 2);
    assert!(rows_of(&ga, "cmaes").is_empty());
    assert!(rows_of(&one, "tournament").is_empty());
    assert_eq!(final_simulations(&one, "cmaes"), 10);
    assert_eq!(read_json(&one.join("best.json"))["method"], "cmaes");
}

#[test]
fn a_method_given_twice_is_refused_with_its_name() {
    let fmu = cpg_fmu();
    let dir = scratch("twice");
    let out = optimizer(&[
        "--fmu",
        fmu.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--method",
        "both,tournament",
    ]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(err.contains("--method names tournament twice"), "{err}");
}
