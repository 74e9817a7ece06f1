//! Integration tests of the `optimizer` binary on the packaged CPG FMU (`cargo xtask fmu` builds
//! `target/fmu/cpg.fmu`): the result files of a session, `best.fmu` (checked with `fmpy validate`, so `fmpy` must
//! be on PATH as `./test.sh` provides), reproducibility across thread counts, interruption (the hidden
//! `--halt-after` and a real SIGKILL) and resumption, and the evaluation counters of the tournament method.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use evo::ga::Objective;
use fmi_import::{Fmu, StartValue};
use gaitopt::gait::PARAMETERS;
use gaitopt::method::Method;
use gaitopt::session::Checkpoint;
use plant::Engine;

mod common;
use common::{
    GENERATIONS_HEADER, cpg_fmu, csv_without_wall_time, read_csv, read_json, run as optimizer,
    run_ok as optimizer_ok, text,
};

fn scratch(name: &str) -> PathBuf {
    common::scratch("cli_optimize", name)
}

fn f(s: &str) -> f64 {
    s.parse()
        .unwrap_or_else(|e| panic!("'{s}' is not a number: {e}"))
}

/// The number in `key value` on a line of `simulate`'s output.
fn simulate_value(stdout: &str, key: &str) -> String {
    stdout
        .lines()
        .map(str::trim)
        .find_map(|l| l.strip_prefix(key))
        .unwrap_or_else(|| panic!("no '{key}' line in:\n{stdout}"))
        .trim()
        .to_string()
}

/// The cells of the markdown table row starting with `| first |` after the heading `heading`.
fn table_row(md: &str, heading: &str, first: &str) -> Vec<String> {
    let start = md
        .find(heading)
        .unwrap_or_else(|| panic!("summary.md has no '{heading}':\n{md}"));
    let section = &md[start..];
    let section = &section[..section[3..]
        .find("\n## ")
        .map(|i| i + 3)
        .unwrap_or(section.len())];
    let prefix = format!("| {first} |");
    let line = section
        .lines()
        .find(|l| l.starts_with(&prefix))
        .unwrap_or_else(|| panic!("no row '{first}' under '{heading}' in:\n{section}"));
    line.trim_matches('|')
        .split('|')
        .map(|c| c.trim().to_string())
        .collect()
}

#[test]
fn end_to_end_result_files_best_fmu_and_simulate() {
    let fmu = cpg_fmu();
    let dir = scratch("end_to_end");
    let d = dir.to_str().unwrap();
    let out = optimizer_ok(&[
        "--fmu",
        fmu.to_str().unwrap(),
        "--population",
        "8",
        "--generations",
        "3",
        "--duration",
        "2",
        "--method",
        "both",
        "--seed-gait",
        "--out",
        d,
    ]);
    let stderr = text(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    for file in [
        "generations.csv",
        "best.json",
        "summary.md",
        "fitness.svg",
        "best.fmu",
        "checkpoint.json",
        "best.html",
        "best-tournament.html",
        "best-repair.html",
        "index.html",
    ] {
        assert!(dir.join(file).is_file(), "{file} missing in {d}");
    }

    // generations.csv: 2 methods x 3 generations, in order, with consistent columns.
    let (header, rows) = read_csv(&dir.join("generations.csv"));
    assert_eq!(header, GENERATIONS_HEADER);
    assert_eq!(rows.len(), 6, "{rows:?}");
    let mut final_best: BTreeMap<String, f64> = BTreeMap::new();
    for (i, r) in rows.iter().enumerate() {
        let method = if i < 3 { "tournament" } else { "repair" };
        assert_eq!(r[0], "1", "run of row {i} (runs are numbered from 1)");
        assert_eq!(r[1], method, "method of row {i}");
        assert_eq!(r[2], (i % 3).to_string(), "generation of row {i}");
        let (best, mean, worst, share) = (f(&r[3]), f(&r[4]), f(&r[5]), f(&r[6]));
        assert!(best.is_finite() && best > 0.0, "row {i}: best {best}");
        assert!(
            best <= mean && mean <= worst,
            "row {i}: {best} {mean} {worst}"
        );
        assert!(
            (0.0..=1.0).contains(&share) && share > 0.0,
            "row {i}: share {share}"
        );
        assert!(f(&r[8]) > 0.0, "row {i}: wall time");
        if i % 3 > 0 {
            let prev = &rows[i - 1];
            // Elitism: the best never gets worse; simulations only accumulate.
            assert!(
                best <= f(&prev[3]),
                "row {i}: best rose from {} to {best}",
                prev[3]
            );
            assert!(f(&r[7]) >= f(&prev[7]));
            assert!(f(&r[8]) >= f(&prev[8]));
        }
        final_best.insert(method.into(), best);
    }
    // The repair method simulates every chromosome: 8 initial, then 7 offspring per generation (1 elite),
    // except offspring identical to a chromosome simulated before (GaConfig::reuse_evaluations).
    let repair_sims: Vec<u64> = rows[3..].iter().map(|r| r[7].parse().unwrap()).collect();
    assert_eq!(repair_sims[0], 8);
    for k in 1..3 {
        let new = repair_sims[k] - repair_sims[k - 1];
        assert!((5..=7).contains(&new), "{repair_sims:?}");
    }

    // best.json: the best of both methods, with its parameters inside the FMU's ranges.
    let best = read_json(&dir.join("best.json"));
    let fitness = best["fitness"].as_f64().unwrap();
    let overall = final_best.values().cloned().fold(f64::INFINITY, f64::min);
    assert!(
        (fitness - overall).abs() <= 1e-12,
        "best.json fitness {fitness} vs generations.csv {overall}"
    );
    assert_eq!(best["metrics"]["fitness"].as_f64(), Some(fitness));
    let method = best["method"].as_str().unwrap();
    assert_eq!(
        final_best[method], overall,
        "best.json names method {method}"
    );
    assert_eq!(best["seed"], 0);
    assert_eq!(best["run"], 1);
    let params = best["parameters"].as_object().unwrap();
    let mut names: Vec<&str> = params.keys().map(String::as_str).collect();
    names.sort();
    let mut expected: Vec<&str> = PARAMETERS.to_vec();
    expected.sort();
    assert_eq!(names, expected);
    let src = Fmu::open(&fmu).unwrap();
    let src_md = src.model_description();
    for (name, v) in params {
        let v = v.as_f64().unwrap();
        let var = src_md.variable(name).unwrap();
        assert!(
            var.min.unwrap() <= v && v <= var.max.unwrap(),
            "{name} = {v} outside the FMU's range"
        );
    }

    // summary.md: Table 2 and Table 3 rows for both methods, and the comparison with the hand-tuned gait.
    let md = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    for (method, best) in &final_best {
        let t2 = table_row(&md, "## Table 2", method);
        assert_eq!(t2[1], "1", "runs of {method}: {t2:?}");
        assert_eq!(t2[2], format!("{best:.4}"), "Table 2 {method}: {t2:?}");
        let t3 = table_row(&md, "## Table 3", method);
        assert_eq!(t3.len(), 6, "{t3:?}");
        assert_eq!(t3[5], format!("{best:.4}"), "Table 3 {method}: {t3:?}");
        assert!(f(&t3[2]) > 0.0, "Table 3 {method}: velocity {t3:?}");
    }
    let hand = table_row(&md, "## Against the hand-tuned gait", "hand-tuned");
    // The hand-tuned gait is in the first population, so the best can only be better.
    assert!(
        overall <= f(&hand[5]) + 5e-5,
        "best {overall} vs hand-tuned {hand:?}"
    );
    assert!(table_row(&md, "## Against the hand-tuned gait", "best tournament").len() == 9);
    // Optimized on the default tree engine; every best gait and the hand-tuned one re-simulated on Rapier.
    let both = "## On both engines: optimized on tree, re-simulated on rapier";
    for gait in ["hand-tuned", "best tournament", "best repair"] {
        let start = md
            .find(both)
            .unwrap_or_else(|| panic!("no '{both}' in:\n{md}"));
        let rows: Vec<Vec<String>> = md[start..]
            .lines()
            .filter(|l| l.starts_with(&format!("| {gait} |")))
            .map(|l| {
                l.trim_matches('|')
                    .split('|')
                    .map(|c| c.trim().to_string())
                    .collect()
            })
            .collect();
        assert_eq!(rows.len(), 2, "{gait}: {rows:?}");
        assert_eq!(
            (rows[0][1].as_str(), rows[1][1].as_str()),
            ("tree", "rapier")
        );
        for r in &rows {
            assert!(f(&r[3]).is_finite() && f(&r[6]) > 0.0, "{r:?}");
        }
        // A different engine gives different numbers.
        assert_ne!(rows[0][6], rows[1][6], "{gait}: {rows:?}");
    }
    let best_method = best["method"].as_str().unwrap().to_string();
    let tree_row = table_row(&md, "## Table 3", &best_method);
    assert_eq!(best["engine"], "tree");
    assert_eq!(best["rigid_abductors"], false);
    assert_eq!(best["check"]["engine"], "rapier");
    assert!(best["check"]["metrics"]["fitness"].as_f64().unwrap() > 0.0);
    assert_eq!(tree_row[5], format!("{fitness:.4}"));

    let svg = std::fs::read_to_string(dir.join("fitness.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(
        svg.contains("tournament") && svg.contains("repair"),
        "fitness.svg lacks the legend"
    );

    // best.fmu: valid for fmpy, start values = best.json, everything else as in cpg.fmu.
    let v = Command::new("fmpy")
        .arg("validate")
        .arg(dir.join("best.fmu"))
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run `fmpy` ({e}): put a Python venv with fmpy on PATH (./test.sh does)")
        });
    assert!(
        v.status.success() && text(&v.stdout).contains("No problems found"),
        "fmpy validate best.fmu:\n{}{}",
        text(&v.stdout),
        text(&v.stderr)
    );
    let tuned = Fmu::open(dir.join("best.fmu")).unwrap();
    let md_best = tuned.model_description();
    assert_eq!(md_best.model_variables.len(), src_md.model_variables.len());
    for (a, b) in src_md.model_variables.iter().zip(&md_best.model_variables) {
        assert_eq!(a.name, b.name);
        match params.get(&a.name) {
            Some(p) => assert_eq!(
                b.start,
                Some(StartValue::Real(p.as_f64().unwrap())),
                "start of {} in best.fmu",
                a.name
            ),
            None => assert_eq!(a.start, b.start, "start of {} changed", a.name),
        }
    }
    let changed = src_md
        .model_variables
        .iter()
        .zip(&md_best.model_variables)
        .filter(|(a, b)| a.start != b.start)
        .count();
    assert!(changed > 0, "best.fmu has the hand-tuned start values");

    // best.html: the replay of best.json's gait, 2 s at 10 ms, with its fitness; `optimizer replay DIR`
    // writes the same page again (the re-simulation is deterministic).
    let page = std::fs::read_to_string(dir.join("best.html")).unwrap();
    let data = replay_data(&page);
    // Its header numbers the run from 1, like best.json, summary.md and the progress line.
    assert_eq!(
        data["header"]["title"],
        format!("Best {method} gait (run 1, seed 0)")
    );
    assert_eq!(data["frames"]["count"], 200);
    assert_eq!(data["links"].as_array().unwrap().len(), 13);
    let page_fitness = data["header"]["metrics"]["fitness"].as_f64().unwrap();
    assert_eq!(page_fitness, fitness, "best.html fitness vs best.json");
    assert!(page.len() < 3_000_000, "best.html is {} bytes", page.len());
    std::fs::remove_file(dir.join("best.html")).unwrap();
    optimizer_ok(&["replay", d]);
    let again = std::fs::read_to_string(dir.join("best.html")).unwrap();
    assert_eq!(
        replay_data(&again),
        data,
        "optimizer replay wrote another best.html"
    );
    let index = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert!(
        index.contains("<iframe src=\"best-tournament.html\"")
            && index.contains("<iframe src=\"best-repair.html\"")
            && index.contains("class=\"panel\""),
        "{index}"
    );

    // simulate --params best.json reproduces the fitness of best.json, on the engine recorded there.
    let sim = optimizer_ok(&[
        "simulate",
        "--fmu",
        fmu.to_str().unwrap(),
        "--params",
        dir.join("best.json").to_str().unwrap(),
        "--duration",
        "2",
    ]);
    let stdout = text(&sim.stdout);
    assert!(
        text(&sim.stderr).contains("plant: tree engine"),
        "{}",
        text(&sim.stderr)
    );
    let exact = simulate_value(&stdout, "fitness");
    let exact = exact
        .split("(exactly ")
        .nth(1)
        .and_then(|s| s.strip_suffix(')'))
        .unwrap_or_else(|| panic!("no exact fitness in '{exact}'"));
    let refit = f(exact);
    assert!(
        (refit - fitness).abs() <= 1e-9,
        "simulate gives fitness {refit}, best.json {fitness}"
    );
    let velocity = simulate_value(&stdout, "velocity");
    let velocity = f(velocity.trim_end_matches("m/s").trim());
    let expected_velocity = best["metrics"]["velocity"].as_f64().unwrap();
    assert!(
        (velocity - expected_velocity).abs() <= 1e-4,
        "{velocity} vs {expected_velocity}"
    );
    for name in PARAMETERS {
        let printed = f(&simulate_value(&stdout, name));
        assert_eq!(
            printed,
            params[name].as_f64().unwrap(),
            "simulate used {name} = {printed}"
        );
    }

    // A folder without its checkpoint (like docs/experiment) is replayed from best.json, summary.md and
    // generations.csv: best.json's gait exactly, its run numbered as in those files.
    std::fs::remove_file(dir.join("checkpoint.json")).unwrap();
    std::fs::remove_file(dir.join(format!("best-{method}.html"))).unwrap();
    optimizer_ok(&["replay", d]);
    let from_files = std::fs::read_to_string(dir.join(format!("best-{method}.html"))).unwrap();
    assert_eq!(
        replay_data(&from_files),
        data,
        "optimizer replay of the report files wrote another best-{method}.html"
    );
}

/// The JSON data embedded in a replay page.
fn replay_data(page: &str) -> serde_json::Value {
    let start = "<script type=\"application/json\" id=\"replay-data\">";
    let i = page.find(start).expect("replay data") + start.len();
    let j = i + page[i..].find("</script>").unwrap();
    serde_json::from_str(&page[i..j]).unwrap()
}

/// The settings of the reproducibility and interruption tests: both methods, so a resumed session crosses
/// from a finished run to the next.
const REPRO: [&str; 11] = [
    "--method",
    "both",
    "--population",
    "6",
    "--generations",
    "3",
    "--duration",
    "1",
    "--seed",
    "7",
    "--seed-gait",
];

fn repro_args<'a>(fmu: &'a str, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec!["--fmu", fmu, "--out", out];
    v.extend(REPRO);
    v.extend(extra);
    v
}

/// The uninterrupted 2-thread run of [`REPRO`], shared by the tests below.
fn reference() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let fmu = cpg_fmu();
        let dir = scratch("reference");
        let out = optimizer_ok(&repro_args(
            fmu.to_str().unwrap(),
            dir.to_str().unwrap(),
            &["--threads", "2"],
        ));
        assert!(
            text(&out.stderr).contains(" on 2 thread(s)"),
            "{}",
            text(&out.stderr)
        );
        dir
    })
}

fn assert_same_result(dir: &Path, what: &str) {
    let r = reference();
    let (a, b) = (csv_without_wall_time(r), csv_without_wall_time(dir));
    assert_eq!(a.len(), 6, "reference rows");
    assert_eq!(
        a, b,
        "{what}: generations.csv differs from the uninterrupted 2-thread run"
    );
    let (ja, jb) = (
        read_json(&r.join("best.json")),
        read_json(&dir.join("best.json")),
    );
    assert_eq!(
        ja, jb,
        "{what}: best.json differs from the uninterrupted 2-thread run"
    );
}

/// The simulator calls a `--resume` from checkpoint `ck` must make (read from the binary's last line):
/// the generations not yet checkpointed, one re-simulation of the best gait per run not yet finished, and
/// the hand-tuned gait if it was not simulated yet. A resume that restarted from scratch would make more.
fn expected_resume_simulations(ck: &Checkpoint, final_rows: &[Vec<String>]) -> u64 {
    let mut n = u64::from(ck.hand_tuned.is_none());
    for &method in &ck.settings.methods {
        if ck.finished.iter().any(|r| r.method == method) {
            continue;
        }
        let last: u64 = final_rows.iter().rfind(|r| r[1] == method.name()).unwrap()[7]
            .parse()
            .unwrap();
        let done = ck
            .current
            .iter()
            .find(|c| c.method == method)
            .and_then(|c| c.rows.last())
            .map(|r| r.simulations)
            .unwrap_or(0);
        n += last - done + 1;
    }
    n
}

/// The count in the binary's "done in 1.2 s (N simulations); results in DIR".
fn reported_simulations(stderr: &str) -> u64 {
    (|| {
        let i = stderr.find(" simulations)")?;
        let start = stderr[..i].rfind('(')? + 1;
        stderr[start..i].parse().ok()
    })()
    .unwrap_or_else(|| panic!("no simulation count in:\n{stderr}"))
}

#[test]
fn one_thread_and_two_threads_give_the_same_session() {
    let fmu = cpg_fmu();
    let dir = scratch("one_thread");
    let out = optimizer_ok(&repro_args(
        fmu.to_str().unwrap(),
        dir.to_str().unwrap(),
        &["--threads", "1"],
    ));
    assert!(
        text(&out.stderr).contains(" on 1 thread(s)"),
        "{}",
        text(&out.stderr)
    );
    assert_same_result(&dir, "--threads 1");
}

#[test]
fn halt_and_resume_twice_gives_the_uninterrupted_result() {
    let fmu = cpg_fmu();
    let dir = scratch("halted");
    let d = dir.to_str().unwrap();
    let out = optimizer_ok(&repro_args(
        fmu.to_str().unwrap(),
        d,
        &["--halt-after", "2"],
    ));
    assert!(
        text(&out.stderr).contains(&format!(
            "continue with:  {} --resume {d}",
            env!("CARGO_BIN_EXE_optimizer")
        )),
        "{}",
        text(&out.stderr)
    );
    let ck = Checkpoint::load(&dir).unwrap();
    assert!(ck.finished.is_empty());
    let cur = ck.current.first().expect("a run in progress");
    assert_eq!(cur.method, Method::Tournament);
    assert_eq!(cur.state.completed_generations(), 2);
    assert!(ck.hand_tuned.is_some());
    assert!(
        !dir.join("best.json").exists(),
        "best.json before any run finished"
    );

    // Resume, halting again inside the second method.
    optimizer_ok(&["--resume", d, "--halt-after", "2"]);
    let ck = Checkpoint::load(&dir).unwrap();
    assert_eq!(ck.finished.len(), 1);
    assert_eq!(ck.finished[0].method, Method::Tournament);
    let cur = ck.current.first().expect("a run in progress");
    assert_eq!(cur.method, Method::Repair);
    assert_eq!(cur.state.completed_generations(), 1);

    let out = optimizer_ok(&["--resume", d]);
    assert!(text(&out.stdout).contains("## Table 3"));
    assert_same_result(&dir, "halted twice and resumed");
    let expected = expected_resume_simulations(&ck, &csv_without_wall_time(&dir));
    assert_eq!(
        reported_simulations(&text(&out.stderr)),
        expected,
        "simulations of the last resume"
    );
}

#[test]
fn killed_run_resumes_to_the_uninterrupted_result() {
    let fmu = cpg_fmu();
    let dir = scratch("killed");
    let d = dir.to_str().unwrap();
    // A killed process cannot remove its extracted FMU: keep it inside the scratch folder, not in /tmp.
    let tmp = dir.with_extension("tmp");
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_optimizer"))
        .args(repro_args(fmu.to_str().unwrap(), d, &[]))
        .env("TMPDIR", &tmp)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        if let Ok(ck) = Checkpoint::load(&dir)
            && (ck
                .current
                .first()
                .is_some_and(|c| c.state.completed_generations() >= 1)
                || !ck.finished.is_empty())
        {
            break;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before a generation was checkpointed"
        );
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no checkpoint after 120 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(
        child.try_wait().unwrap().is_none(),
        "the run ended before it could be killed"
    );
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "killed run exited with {status}");
    let ck = Checkpoint::load(&dir).unwrap();
    assert!(
        ck.finished.len() < 2,
        "the kill came too late: both runs had finished"
    );
    let out = optimizer_ok(&["--resume", d]);
    assert!(!text(&out.stderr).contains("panicked"));
    assert_same_result(&dir, "killed and resumed");
    let expected = expected_resume_simulations(&ck, &csv_without_wall_time(&dir));
    assert_eq!(
        reported_simulations(&text(&out.stderr)),
        expected,
        "simulations of the resume"
    );
}

/// The tournament method simulates exactly the feasible new chromosomes: checked on the checkpoint's GA state
/// and against the evaluator's own count of simulations that the binary reports.
#[test]
fn tournament_simulates_only_feasible_chromosomes() {
    let fmu = cpg_fmu();
    let dir = scratch("counters");
    let d = dir.to_str().unwrap();
    let population = 8;
    let args = [
        "--fmu",
        fmu.to_str().unwrap(),
        "--out",
        d,
        "--method",
        "tournament",
        "--population",
        "8",
        "--generations",
        "3",
        "--duration",
        "1",
        "--seed",
        "3",
        "--halt-after",
        "2",
    ];
    optimizer_ok(&args);
    let ck = Checkpoint::load(&dir).unwrap();
    let cur = ck.current.first().expect("a run in progress");
    let st = cur.state.ga().expect("a GA run");
    assert_eq!(st.completed_generations, 2);
    assert_eq!(st.history.len(), 2);
    let mut skipped = 0;
    let mut total = 0u64;
    for (g, h) in st.history.iter().enumerate() {
        let new = if g == 0 { population } else { population - 1 };
        assert_eq!(
            h.evaluations + h.skipped_infeasible,
            new,
            "generation {g}: {} evaluated + {} skipped",
            h.evaluations,
            h.skipped_infeasible
        );
        assert!(h.failures.is_empty(), "generation {g}: {:?}", h.failures);
        skipped += h.skipped_infeasible;
        total += h.evaluations as u64;
        assert_eq!(h.evaluations_so_far, total);
        assert_eq!(
            cur.rows[g].simulations, total,
            "generations.csv simulations, generation {g}"
        );
    }
    assert!(
        skipped > 0,
        "no infeasible chromosome was bred: the test proves nothing"
    );
    // In the current population (1 elite + 7 evaluated-or-skipped offspring), exactly the feasible members
    // have an objective value.
    let feasible = st.population.iter().filter(|i| i.is_feasible()).count();
    for ind in &st.population {
        match ind.objective {
            Objective::Value(_) => {
                assert!(ind.is_feasible(), "an infeasible chromosome was evaluated")
            }
            Objective::NotEvaluated => {
                assert!(!ind.is_feasible(), "a feasible chromosome was skipped")
            }
            Objective::Failed => panic!("an evaluation failed"),
        }
    }
    let elite_feasible = usize::from(st.history[0].feasible_share > 0.0);
    assert_eq!(feasible, st.history[1].evaluations + elite_feasible);
    assert_eq!(
        (st.history[1].feasible_share * population as f64).round() as usize,
        feasible
    );

    // Finish the run: the binary's count of simulator calls is the generation's evaluations plus the
    // re-simulation of the best gait.
    let out = optimizer_ok(&["--resume", d]);
    let stderr = text(&out.stderr);
    let sims = reported_simulations(&stderr);
    let rows = csv_without_wall_time(&dir);
    assert_eq!(rows.len(), 3);
    let last: u64 = rows[2][7].parse().unwrap();
    assert!(last > total, "generation 2 simulated nothing");
    assert_eq!(
        sims,
        last - total + 1,
        "simulator calls vs generations.csv:\n{stderr}"
    );
}

/// `--resume DIR --runs N` adds runs to a finished session or one in the middle of a later method's
/// run, and the result is the session that asked for N runs from the start; it refuses to lower the count.
#[test]
fn resume_with_more_runs_extends_a_finished_session() {
    let fmu = cpg_fmu();
    let fmu = fmu.to_str().unwrap();
    let fresh = scratch("two_runs");
    optimizer_ok(&repro_args(fmu, fresh.to_str().unwrap(), &["--runs", "2"]));
    let grown = scratch("one_then_two_runs");
    let g = grown.to_str().unwrap();
    optimizer_ok(&repro_args(fmu, g, &[]));
    assert_eq!(Checkpoint::load(&grown).unwrap().finished.len(), 2);
    let out = optimizer_ok(&["--resume", g, "--runs", "2"]);
    let ck = Checkpoint::load(&grown).unwrap();
    assert_eq!(ck.settings.runs, 2);
    assert_eq!(ck.finished.len(), 4);
    // The same rows in the same order (method by method, run by run), whatever order the runs ran in.
    assert_eq!(
        csv_without_wall_time(&fresh),
        csv_without_wall_time(&grown),
        "1 run grown to 2 differs from 2 runs from the start"
    );
    assert_eq!(
        read_json(&fresh.join("best.json")),
        read_json(&grown.join("best.json"))
    );
    // Only the two new runs were simulated (plus one re-simulation of each run's best).
    let rows = csv_without_wall_time(&grown);
    let sims = |method: &str, run: &str| -> u64 {
        rows.iter()
            .rfind(|r| r[1] == method && r[0] == run)
            .unwrap()[7]
            .parse()
            .unwrap()
    };
    assert_eq!(
        reported_simulations(&text(&out.stderr)),
        sims("tournament", "2") + sims("repair", "2") + 2
    );

    let out = optimizer(&["--resume", g, "--runs", "1"]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("not lower"),
        "{}",
        text(&out.stderr)
    );

    // In the middle of repair run 1 of 1: runs are independent, so the new tournament run 2 and repair
    // run 2 join the repair run in progress, and the result is again the 2-run session.
    let mid = scratch("mid_repair");
    let m = mid.to_str().unwrap();
    optimizer_ok(&repro_args(fmu, m, &["--halt-after", "4"]));
    let ck = Checkpoint::load(&mid).unwrap();
    assert_eq!(ck.current.first().unwrap().method, Method::Repair);
    optimizer_ok(&["--resume", m, "--runs", "2"]);
    assert_eq!(Checkpoint::load(&mid).unwrap().settings.runs, 2);
    assert_eq!(
        csv_without_wall_time(&fresh),
        csv_without_wall_time(&mid),
        "1 run grown to 2 in the middle of the repair run differs from 2 runs from the start"
    );
    assert_eq!(
        read_json(&fresh.join("best.json")),
        read_json(&mid.join("best.json"))
    );
}

/// The default engine is the tree engine; `--engine rapier` is kept in the session: the summary names it (and
/// checks its gaits on the tree engine), a halted run resumes on it to the uninterrupted result, and the result
/// differs from the tree engine's (the engine is really used).
#[test]
fn rapier_engine_session_keeps_its_engine_across_resume() {
    let ck = Checkpoint::load(reference()).unwrap();
    assert_eq!(ck.settings.engine, Engine::Tree, "the default engine");
    let fmu = cpg_fmu();
    let fmu = fmu.to_str().unwrap();
    let full = scratch("rapier_full");
    optimizer_ok(&repro_args(
        fmu,
        full.to_str().unwrap(),
        &["--engine", "rapier"],
    ));
    let ck = Checkpoint::load(&full).unwrap();
    assert_eq!(ck.settings.engine, Engine::Rapier);
    let summary = std::fs::read_to_string(full.join("summary.md")).unwrap();
    assert!(summary.contains("Rapier physics engine"), "{summary}");
    assert!(
        summary.contains("optimized on rapier, re-simulated on tree"),
        "{summary}"
    );
    let halted = scratch("rapier_halted");
    let h = halted.to_str().unwrap();
    optimizer_ok(&repro_args(
        fmu,
        h,
        &["--engine", "rapier", "--halt-after", "2"],
    ));
    assert!(!Checkpoint::load(&halted).unwrap().current.is_empty());
    optimizer_ok(&["--resume", h]);
    assert_eq!(
        csv_without_wall_time(&full),
        csv_without_wall_time(&halted),
        "resumed Rapier session differs"
    );
    assert_ne!(
        csv_without_wall_time(&full),
        csv_without_wall_time(reference()),
        "the Rapier engine gave the tree engine's result"
    );
}

/// A checkpoint of format version 1 (one run in progress, kept inside `checkpoint.json` as `current`)
/// is still read, and resumes to the uninterrupted result.
#[test]
fn version_1_checkpoint_resumes_to_the_uninterrupted_result() {
    let fmu = cpg_fmu();
    let dir = scratch("version_1");
    let d = dir.to_str().unwrap();
    optimizer_ok(&repro_args(
        fmu.to_str().unwrap(),
        d,
        &["--halt-after", "2"],
    ));
    // Rewrite the version-2 checkpoint as version 1 wrote it.
    let run = dir.join("runs").join("tournament-0.json");
    let current = read_json(&run);
    let mut ck = read_json(&dir.join("checkpoint.json"));
    assert_eq!(ck["version"], 2);
    assert!(ck.get("current").is_none(), "version 2 keeps runs in runs/");
    ck["version"] = 1.into();
    ck["current"] = current;
    std::fs::write(dir.join("checkpoint.json"), ck.to_string()).unwrap();
    std::fs::remove_dir_all(dir.join("runs")).unwrap();
    let loaded = Checkpoint::load(&dir).unwrap();
    assert_eq!(loaded.current.len(), 1);
    assert_eq!(loaded.current[0].state.completed_generations(), 2);

    optimizer_ok(&["--resume", d]);
    assert_same_result(&dir, "resumed from a version-1 checkpoint");
    assert_eq!(read_json(&dir.join("checkpoint.json"))["version"], 2);
}

/// A checkpoint written before the engine was recorded (no `engine` field) was a Rapier session: it resumes on
/// Rapier, to the result of an uninterrupted Rapier session, not on today's default.
#[test]
fn old_checkpoint_without_engine_resumes_on_rapier() {
    let fmu = cpg_fmu();
    let fmu = fmu.to_str().unwrap();
    let old = scratch("old_checkpoint");
    let o = old.to_str().unwrap();
    optimizer_ok(&repro_args(
        fmu,
        o,
        &["--engine", "rapier", "--halt-after", "2"],
    ));
    let path = old.join("checkpoint.json");
    let mut ck: serde_json::Value = read_json(&path);
    ck["settings"]
        .as_object_mut()
        .unwrap()
        .remove("engine")
        .expect("the checkpoint records the engine");
    std::fs::write(&path, serde_json::to_vec(&ck).unwrap()).unwrap();
    assert_eq!(
        Checkpoint::load(&old).unwrap().settings.engine,
        Engine::Rapier
    );
    optimizer_ok(&["--resume", o]);
    let full = scratch("old_checkpoint_full");
    optimizer_ok(&repro_args(
        fmu,
        full.to_str().unwrap(),
        &["--engine", "rapier"],
    ));
    assert_eq!(
        csv_without_wall_time(&old),
        csv_without_wall_time(&full),
        "the old checkpoint did not resume on Rapier"
    );
}

/// `simulate --params` takes the engine from best.json (an old best.json without one means Rapier), and
/// `--engine` overrides it.
#[test]
fn simulate_params_uses_the_recorded_engine() {
    let fmu = cpg_fmu();
    let fmu = fmu.to_str().unwrap();
    let dir = scratch("params_engine");
    let best = read_json(&reference().join("best.json"));
    let run = |best: &serde_json::Value, extra: &[&str]| {
        let path = dir.join("best.json");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(&path, serde_json::to_vec(best).unwrap()).unwrap();
        let mut args = vec![
            "simulate",
            "--fmu",
            fmu,
            "--params",
            path.to_str().unwrap(),
            "--duration",
            "1",
        ];
        args.extend(extra);
        let out = optimizer_ok(&args);
        let fit = simulate_value(&text(&out.stdout), "fitness");
        (text(&out.stderr), fit)
    };
    let (err, tree) = run(&best, &[]);
    assert!(err.contains("plant: tree engine"), "{err}");
    let mut old = best.clone();
    old.as_object_mut().unwrap().remove("engine");
    let (err, rapier) = run(&old, &[]);
    assert!(err.contains("plant: rapier engine"), "{err}");
    assert_ne!(tree, rapier);
    let (err, forced) = run(&old, &["--engine", "tree"]);
    assert!(err.contains("plant: tree engine"), "{err}");
    assert_eq!(forced, tree);
    let mut bad = best.clone();
    bad["engine"] = serde_json::json!("bullet");
    let path = dir.join("best.json");
    std::fs::write(&path, serde_json::to_vec(&bad).unwrap()).unwrap();
    let out = optimizer(&["simulate", "--fmu", fmu, "--params", path.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("expected \"tree\" or \"rapier\""),
        "{}",
        text(&out.stderr)
    );
}

/// The metric definitions and the static-margin minimum: `simulate` uses them (the WSM over the contact paws is the
/// static margin), a session stores them (and names them in its summary), and bad values are refused with a
/// message.
#[test]
fn metric_definitions_are_selectable_and_kept_in_the_session() {
    let fmu = cpg_fmu();
    let fmu = fmu.to_str().unwrap();
    let sim = |extra: &[&str]| {
        let mut args = vec!["simulate", "--fmu", fmu, "--duration", "2"];
        args.extend(extra);
        text(&optimizer_ok(&args).stdout)
    };
    let plain = sim(&[]);
    let contact = sim(&["--wsm-support", "contact"]);
    let sm = simulate_value(&plain, "static margin mean / min");
    let sm_mean = sm.split('/').next().unwrap().trim().to_string();
    let wsm = simulate_value(&contact, "WSM mean / min");
    assert_eq!(wsm.split('/').next().unwrap().trim(), sm_mean, "{contact}");
    assert_eq!(
        simulate_value(&plain, "velocity"),
        simulate_value(&contact, "velocity")
    );
    let variance = sim(&["--vibration", "variance"]);
    let v = |out: &str| {
        f(simulate_value(out, "vibration")
            .trim_end_matches('g')
            .trim())
    };
    // A sum of three variances below the square of the sum of their roots, and well above zero.
    assert!(
        v(&variance) < v(&plain) * v(&plain) && v(&variance) > 0.0,
        "{} vs {}",
        v(&variance),
        v(&plain)
    );

    let dir = scratch("metric_choice");
    let d = dir.to_str().unwrap();
    optimizer_ok(&repro_args(
        fmu,
        d,
        &[
            "--vibration",
            "variance",
            "--min-static-margin",
            "5",
            "--no-engine-check",
            "--halt-after",
            "1",
        ],
    ));
    let ck = Checkpoint::load(&dir).unwrap();
    assert_eq!(
        ck.settings.metrics.definition.vibration_statistic,
        plant::metrics::VibrationStatistic::Variance
    );
    assert_eq!(ck.settings.fitness.min_static_margin, Some(5.0));
    // The session keeps --no-engine-check (and refuses it again: a resume takes no session option).
    optimizer_ok(&["--resume", d]);
    let summary = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(
        summary.contains("Variance")
            && summary.contains("plus 0.01 per mm of mean static margin below 5 mm"),
        "{summary}"
    );

    for (flag, value, message) in [
        ("--imu-point", "1,2", "three"),
        ("--accel-filter-steps", "0", "at least 1"),
        ("--static-margin-penalty", "-1", "at least 0"),
    ] {
        let out = optimizer(&["simulate", "--fmu", fmu, flag, value]);
        assert!(!out.status.success(), "{flag} {value}");
        assert!(
            text(&out.stderr).contains(message),
            "{flag} {value}: {}",
            text(&out.stderr)
        );
    }
}

/// Issue 25: `--no-engine-check` lives in the session: halted and resumed, the session still does not
/// re-simulate its best gaits on the other engine, and its best.json and summary.md are the uninterrupted
/// session's (no `check`).
#[test]
fn no_engine_check_survives_a_resume() {
    let fmu = cpg_fmu();
    let f = fmu.to_str().unwrap();
    let small = [
        "--fmu",
        f,
        "--population",
        "4",
        "--generations",
        "2",
        "--duration",
        "0.3",
        "--threads",
        "1",
        "--seed-gait",
        "--method",
        "repair",
        "--no-engine-check",
    ];
    let whole = scratch("no-check-whole");
    let mut args = small.to_vec();
    args.extend(["--out", whole.to_str().unwrap()]);
    optimizer_ok(&args);
    let halted = scratch("no-check-halted");
    let h = halted.to_str().unwrap();
    let mut args = small.to_vec();
    args.extend(["--out", h, "--halt-after", "1"]);
    optimizer_ok(&args);
    optimizer_ok(&["--resume", h]);
    let best = |d: &Path| std::fs::read_to_string(d.join("best.json")).unwrap();
    for d in [&whole, &halted] {
        let json: serde_json::Value = serde_json::from_str(&best(d)).unwrap();
        assert!(json["check"].is_null(), "{}: {json}", d.display());
    }
    assert_eq!(best(&halted), best(&whole), "best.json after a resume");
    for d in [&whole, &halted] {
        let summary = std::fs::read_to_string(d.join("summary.md")).unwrap();
        assert!(
            !summary.contains("## On both engines"),
            "{}: {summary}",
            d.display()
        );
    }
}
