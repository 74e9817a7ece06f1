//! `optimizer replay RESULTS_DIR`: re-simulate the best gait of each method of a finished session and write
//! its replay pages, the figure and the results page (`index.html`) into the folder.
//!
//! With the session's `checkpoint.json` the parameters are exact. A folder without one (such as the
//! recorded experiment in `docs/experiment/`, which keeps only `best.json`, `summary.md` and
//! `generations.csv`) is read from those files: `best.json` gives its method's best gait exactly, the other
//! methods' best parameters come from summary.md's "Best parameters" lines (4 decimals), the engine and the
//! duration from summary.md's header, and the figure from generations.csv.

use std::path::Path;

use anyhow::{Context, Result, bail};

use evo::ga::GaConfig;
use gaitopt::evaluate::{DEFAULT_DURATION, check_duration};
use gaitopt::files;
use gaitopt::method::Method;
use gaitopt::report::{GaitSummary, GenerationRow, RunSummary};
use gaitopt::session::{self, BestGait, Checkpoint, Settings};
use plant::Engine;

use crate::cli::ReplayArgs;

/// Writes the replay pages, fitness.svg and index.html of a results folder.
pub fn run(a: ReplayArgs) -> Result<()> {
    let dir = &a.dir;
    if !dir.is_dir() {
        bail!(
            "{} is not a folder: give a results folder written by the optimizer (e.g. results/<time>)",
            dir.display()
        );
    }
    let mut ck = if dir.join("checkpoint.json").exists() {
        Checkpoint::load(dir)?
    } else {
        from_report_files(dir)?
    };
    if let Some(f) = &a.fmu {
        ck.settings.fmu = f.clone();
    }
    if let Some(e) = a.engine {
        ck.settings.engine = e;
    }
    if let Some(ssp) = &ck.settings.ssp {
        // The replay needs the plant's link poses, which an SSP system's plant FMU does not give.
        if a.fmu.is_none() {
            bail!(
                "{} ran the SSP system {}, whose plant FMU gives no link poses: give the gait FMU with --fmu FILE (e.g. target/fmu/cpg.fmu) to replay the best gaits on the in-process plant",
                dir.display(),
                ssp.display()
            );
        }
        ck.settings.ssp = None;
    }
    let s = &ck.settings;
    let ev = s.eval_setup(false).build_co_simulation(1).with_context(|| {
        format!(
            "the session's FMU {} (relative paths are from where the session ran; give --fmu FILE)",
            s.fmu.display()
        )
    })?;
    let written = session::write_pages(dir, &ck, &ev)?;
    for p in written {
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}

/// A checkpoint rebuilt from best.json, summary.md and generations.csv.
fn from_report_files(dir: &Path) -> Result<Checkpoint> {
    const NEEDS: &str =
        "a results folder without checkpoint.json needs best.json, summary.md and generations.csv";
    let best = BestGait::read(&dir.join("best.json")).context(NEEDS)?;
    let summary = files::read_text(
        &dir.join("summary.md"),
        files::SESSION_FILE_LIMIT,
        "summary.md",
    )
    .context(NEEDS)?;
    let mut runs = runs_of_csv(&dir.join("generations.csv"))?;
    let mut methods: Vec<Method> = vec![];
    for r in &runs {
        if !methods.contains(&r.method) {
            methods.push(r.method);
        }
    }
    add_best_gaits(&mut runs, &summary, &best);
    // The files number runs from 1 (from 0 before the runs were renumbered); a checkpoint's runs are
    // indices from 0.
    let first = if runs.iter().any(|r| r.run == 0) {
        0
    } else {
        1
    };
    for r in &mut runs {
        r.run -= first;
        for row in &mut r.rows {
            row.run -= first;
        }
    }
    let n_runs = methods
        .iter()
        .map(|&m| runs.iter().filter(|r| r.method == m).count())
        .max()
        .unwrap_or(1);
    Ok(Checkpoint {
        version: 1,
        settings: settings_of_summary(&summary, &best, methods, n_runs),
        finished: runs,
        current: vec![],
        hand_tuned: None,
        hand_tuned_check: None,
        progress: None,
    })
}

/// The runs of a generations.csv, with their rows, in the file's order.
fn runs_of_csv(path: &Path) -> Result<Vec<RunSummary>> {
    let bytes = files::read_bounded(path, files::SESSION_FILE_LIMIT, "generations.csv")?;
    let mut rdr = csv::Reader::from_reader(bytes.as_slice());
    let mut runs: Vec<RunSummary> = vec![];
    for (i, row) in rdr.deserialize::<GenerationRow>().enumerate() {
        // Line 1 is the header.
        let line = i + 2;
        let row = row.with_context(|| {
            format!(
                "{} line {line}: not a row of generations.csv",
                path.display()
            )
        })?;
        row.check()
            .with_context(|| format!("{} line {line}", path.display()))?;
        match runs
            .iter_mut()
            .find(|r| r.method == row.method && r.run == row.run)
        {
            Some(r) => r.rows.push(row),
            None => runs.push(RunSummary {
                run: row.run,
                method: row.method,
                rows: vec![row],
                best_params: None,
                best: None,
                best_check: None,
            }),
        }
    }
    Ok(runs)
}

/// Each method's best gait from summary.md's "Best parameters" lines (4 decimals) and Table 3, or from
/// best.json (exact) for the run it names (runs numbered as in the files).
fn add_best_gaits(runs: &mut [RunSummary], summary: &str, best: &BestGait) {
    for line in summary.lines() {
        let Some(BestLine {
            method,
            run,
            mut params,
        }) = best_parameters_line(line)
        else {
            continue;
        };
        let fitness = table3_fitness(summary, method).unwrap_or(f64::INFINITY);
        if best.method == method && best.run == run {
            params = best
                .parameters
                .iter()
                .filter_map(|(k, v)| Some((k.clone(), v.as_f64()?)))
                .collect();
        }
        if let Some(r) = runs.iter_mut().find(|r| r.method == method && r.run == run) {
            r.best_params = Some(params);
            r.best = Some(GaitSummary {
                fitness: if best.method == method {
                    best.fitness
                } else {
                    fitness
                },
                ..best.metrics
            });
        }
    }
}

/// A line of summary.md's "Best parameters".
struct BestLine {
    method: Method,
    /// The run, as the line numbers it.
    run: usize,
    params: Vec<(String, f64)>,
}

/// A line of summary.md's "Best parameters": "- repair (run 3): muFL = 360.1070, OFL = ...".
fn best_parameters_line(line: &str) -> Option<BestLine> {
    let rest = line.strip_prefix("- ")?;
    let (head, values) = rest.split_once("): ")?;
    let (method, run) = head.split_once(" (run ")?;
    let method = Method::from_name(method)?;
    let run = run.trim().parse::<usize>().ok()?;
    let params: Option<Vec<(String, f64)>> = values
        .split(", ")
        .map(|kv| {
            let (k, v) = kv.split_once(" = ")?;
            Some((k.trim().to_string(), v.trim().parse().ok()?))
        })
        .collect();
    Some(BestLine {
        method,
        run,
        params: params?,
    })
}

/// The session's settings as far as summary.md's header and best.json tell them; the rest is the defaults
/// (the built-in ERS-7, the default fitness weights and metric definitions).
fn settings_of_summary(
    summary: &str,
    best: &BestGait,
    methods: Vec<Method>,
    runs: usize,
) -> Settings {
    let header = summary
        .lines()
        .find(|l| l.starts_with("FMU "))
        .unwrap_or("");
    // best.json records the engine since issue 13; older folders say it in summary.md's header.
    let engine = if header.contains("tree physics engine") {
        Engine::Tree
    } else if header.contains("Rapier physics engine") {
        Engine::Rapier
    } else {
        best.engine
    };
    let duration = header
        .split("; ")
        .find_map(|p| p.strip_suffix(" s evaluations")?.trim().parse::<f64>().ok())
        .filter(|d| check_duration(*d).is_ok())
        .unwrap_or_else(|| {
            eprintln!(
                "note: summary.md names no usable duration (\"N s evaluations\" in its FMU line): replaying {DEFAULT_DURATION} s"
            );
            DEFAULT_DURATION
        });
    Settings {
        fmu: best.fmu.clone(),
        methods,
        runs,
        ga: GaConfig {
            seed: best.seed,
            ..GaConfig::default()
        },
        duration,
        duration_source: None,
        seed_gait: header.contains("seed gait yes"),
        bounds: vec![],
        fixed: vec![],
        rigid_abductors: header.contains("rigid abductors"),
        per_leg_multibodies: header.contains("per-leg multibodies"),
        engine,
        urdf: None,
        fitness: Default::default(),
        metrics: Default::default(),
        ssp: None,
        cmaes: None,
        engine_check: best.check.is_some(),
        gait: best.gait.clone(),
    }
}

/// The fitness column of `method`'s row in summary.md's Table 3.
fn table3_fitness(summary: &str, method: Method) -> Option<f64> {
    let table = summary.split("## Table 3").nth(1)?;
    let row = table
        .lines()
        .find(|l| l.starts_with(&format!("| {} |", method.name())))?;
    row.trim_matches('|').split('|').nth(5)?.trim().parse().ok()
}
