//! The result files of a session folder, written from its checkpoint with the renderers of
//! [`crate::report`]: `generations.csv`, `summary.md`, `fitness.svg`, `best.json`, `best.fmu` (and
//! `best.ssp`), the replay pages and `index.html`.

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::best::{BestGait, EngineMetrics};
use super::checkpoint::{Checkpoint, write_atomic};
use super::settings::Settings;
use crate::evaluate::{GaitEvaluator, Scored};
use crate::gait::{Fitness, PARAMETERS};
use crate::method::Method;
use crate::report::{self, GaitSummary, RunSummary};

/// The second engine a session re-simulates its best gaits on, so that a gait that only works on one engine is
/// visible in `summary.md`.
pub struct Check<'a> {
    /// Which engine.
    pub engine: plant::Engine,
    /// An evaluator of the session's FMU and settings on that engine.
    pub evaluator: &'a dyn GaitEvaluator,
}

/// Metrics of a chromosome as the report shows them, simulated by `ev` and scored by `fitness`.
pub fn gait_summary(ev: &dyn GaitEvaluator, fitness: Fitness, x: &[f64]) -> Result<GaitSummary> {
    let (m, f) = Scored::new(ev, fitness).simulate(x)?;
    Ok(GaitSummary::of(&m, f))
}

/// The parameter vector ([`PARAMETERS`] order) of a run's best chromosome.
pub fn best_vector(r: &RunSummary) -> Option<Vec<f64>> {
    let p = r.best_params.as_ref()?;
    PARAMETERS
        .iter()
        .map(|n| p.iter().find(|(k, _)| k == n).map(|(_, v)| *v))
        .collect()
}

/// Writes every result file from the checkpoint (the best-parameter files of `ev`'s model, the replays
/// through `ev`'s co-simulation if it has one).
pub fn write_results(
    dir: &Path,
    ck: &Checkpoint,
    ev: &dyn GaitEvaluator,
    check: Option<&Check>,
) -> Result<Option<BestGait>> {
    let runs = ck.all_runs();
    report::write_generations_csv(&dir.join("generations.csv"), &runs)?;
    let engine_check = check.map(|c| report::EngineCheck {
        engine: ck.settings.engine.name(),
        check: c.engine.name(),
        hand_tuned: ck.hand_tuned_check.as_ref(),
    });
    let md = report::summary_markdown(
        &ck.finished,
        ck.hand_tuned.as_ref(),
        &summary_header(&ck.settings, &ev.describe()),
        engine_check.as_ref(),
    );
    fs::write(dir.join("summary.md"), md)?;
    report::fitness_svg(&dir.join("fitness.svg"), &runs)?;
    let Some((best, params)) = best_gait(ck, check) else {
        return Ok(None);
    };
    write_atomic(
        &dir.join("best.json"),
        serde_json::to_string_pretty(&best)?.as_bytes(),
    )?;
    let note = format!(
        "best gait of {} run {} (fitness {:.6}, seed {})",
        best.method.name(),
        best.run,
        best.fitness,
        best.seed
    );
    // best.fmu starts in the session's gait too (its Enumeration start value).
    let mut starts = params;
    if let Some(g) = &ck.settings.gait {
        starts.push((crate::gait::GAIT_PARAMETER.to_string(), f64::from(g.value)));
    }
    report::best_files::write_best_files(dir, &ev.model(), &starts, &note)?;
    let replays =
        write_replays(dir, ck, ev).context("writing the replay of the best gait (best.html)")?;
    write_index(dir, &replays)?;
    Ok(Some(best))
}

/// The best gait of the finished runs, as `best.json` holds it (with its metrics on the check engine), and
/// its parameters in chromosome order.
fn best_gait(ck: &Checkpoint, check: Option<&Check>) -> Option<(BestGait, Vec<(String, f64)>)> {
    let (metrics, run) = ck
        .finished
        .iter()
        .filter_map(|r| r.best.map(|b| (b, r)))
        .min_by(|a, b| a.0.fitness.total_cmp(&b.0.fitness))?;
    let params = run.best_params.clone().unwrap_or_default();
    let best = BestGait {
        method: run.method,
        run: run.run + 1,
        seed: ck.settings.ga.seed,
        fitness: metrics.fitness,
        parameters: params
            .iter()
            .map(|(k, v)| (k.clone(), serde_json::json!(v)))
            .collect(),
        metrics,
        fmu: ck.settings.fmu.clone(),
        engine: ck.settings.engine,
        rigid_abductors: ck.settings.rigid_abductors,
        per_leg_multibodies: ck.settings.per_leg_multibodies,
        check: match (check, run.best_check) {
            (Some(c), Some(m)) => Some(EngineMetrics {
                engine: c.engine,
                metrics: m,
            }),
            _ => None,
        },
        gait: ck.settings.gait.clone(),
    };
    Some((best, params))
}

/// What a replay page's subtitle says about the simulation settings.
pub fn replay_subtitle(s: &Settings, what: &str) -> String {
    format!(
        "{what}; FMU {}; {} engine; {} s at 1 ms, frames every 10 ms",
        s.fmu.display(),
        match s.engine {
            plant::Engine::Rapier => "Rapier",
            plant::Engine::Tree => "tree",
        },
        s.duration
    )
}

/// Writes `best.html` (the replay of the session's best gait) and, for a session with more than one method,
/// `best-<method>.html` for each method's best. Returns the files written: none if `ev`'s frames cannot be
/// observed (an SSP system's plant FMU, `--isolate`).
pub fn write_replays(dir: &Path, ck: &Checkpoint, ev: &dyn GaitEvaluator) -> Result<Vec<PathBuf>> {
    let s = &ck.settings;
    let mut bests: Vec<&RunSummary> = s
        .methods
        .iter()
        .filter_map(|&m| {
            ck.finished
                .iter()
                .filter(|r| r.method == m && r.best.is_some() && r.best_params.is_some())
                .min_by(|a, b| a.best.unwrap().fitness.total_cmp(&b.best.unwrap().fitness))
        })
        .collect();
    bests.sort_by(|a, b| a.best.unwrap().fitness.total_cmp(&b.best.unwrap().fitness));
    let mut written = vec![];
    for (i, r) in bests.iter().enumerate() {
        let x = best_vector(r).with_context(|| {
            format!(
                "the checkpoint's best gait of {} run {} lacks one of {}",
                r.method.name(),
                r.run + 1,
                PARAMETERS.join(", ")
            )
        })?;
        // Runs are numbered from 1, as in summary.md and the progress line.
        let title = format!(
            "Best {} gait (run {}, seed {})",
            r.method.name(),
            r.run + 1,
            s.ga.seed
        );
        let sub = replay_subtitle(s, &format!("{} run(s) per method", s.runs));
        let Some(html) = report::replay::replay_page(ev, &s.fitness, &x, &title, &sub)? else {
            return Ok(written);
        };
        let mut names = vec![];
        if i == 0 {
            names.push("best.html".to_string());
        }
        if s.methods.len() > 1 {
            names.push(format!("best-{}.html", r.method.name()));
        }
        for n in names {
            let path = dir.join(n);
            write_atomic(&path, html.as_bytes())?;
            written.push(path);
        }
    }
    Ok(written)
}

/// Writes `index.html` (summary.md, fitness.svg and the replays, see [`report::results_page`]) from the
/// files in `dir`; `replays` are the pages [`write_replays`] wrote.
pub fn write_index(dir: &Path, replays: &[PathBuf]) -> Result<PathBuf> {
    let summary = fs::read_to_string(dir.join("summary.md")).unwrap_or_default();
    let figure = fs::read_to_string(dir.join("fitness.svg")).unwrap_or_default();
    let names: Vec<String> = replays
        .iter()
        .filter_map(|p| p.file_name()?.to_str().map(String::from))
        .collect();
    // With several methods, show each method's page (best.html is a copy of one of them).
    let shown: Vec<(String, String)> = names
        .iter()
        .filter(|n| names.len() == 1 || n.as_str() != "best.html")
        .map(|n| {
            let label = match n
                .strip_prefix("best-")
                .and_then(|m| m.strip_suffix(".html"))
            {
                Some(m) => format!("best {m} gait"),
                None => "best gait".to_string(),
            };
            (label, n.clone())
        })
        .collect();
    let title = format!(
        "Gait optimization results: {}",
        dir.file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("session")
    );
    let path = dir.join("index.html");
    let page = report::results_page::results_page(&title, &summary, &figure, &shown);
    write_atomic(&path, page.as_bytes())?;
    Ok(path)
}

/// Writes the pages of a session folder: `fitness.svg`, the replays ([`write_replays`]) and `index.html`.
/// Returns the files written.
pub fn write_pages(dir: &Path, ck: &Checkpoint, ev: &dyn GaitEvaluator) -> Result<Vec<PathBuf>> {
    let svg = dir.join("fitness.svg");
    report::fitness_svg(&svg, &ck.all_runs())?;
    let mut written = vec![svg];
    let replays = write_replays(dir, ck, ev)?;
    written.push(write_index(dir, &replays)?);
    written.extend(replays);
    Ok(written)
}

/// The fitness weights as `summary.md` shows them.
pub fn fitness_text(f: &Fitness) -> String {
    format!(
        "fitness (lower is better) = {} x vibration (g) + {} + {} x (m/s below {} m/s) + {} x exp(-WSM / {} mm), plus {} x (1 + share of time missed) for a fall",
        f.vibration_weight,
        match f.target_speed {
            None => format!("{} / max(v, {} m/s)", f.velocity_weight, f.velocity_floor),
            Some(t) => format!("{} x |v - {} m/s| / {} m/s", t.weight, t.speed, t.speed),
        },
        f.backward_slope,
        f.velocity_floor,
        f.wsm_weight,
        f.wsm_max,
        f.fall_penalty
    ) + &match f.min_static_margin {
        None => String::new(),
        Some(m) => format!(
            ", plus {} per mm of mean static margin below {m} mm",
            f.static_margin_penalty
        ),
    }
}

/// The header of `summary.md`: what was optimized, on what, how; `workers` says how the work was spread
/// ("2 thread(s)").
fn summary_header(s: &Settings, workers: &str) -> String {
    let plant = match (s.rigid_abductors, s.per_leg_multibodies) {
        (false, false) => "",
        (true, false) => "; plant with rigid abductors",
        (false, true) => "; plant with per-leg multibodies",
        (true, true) => "; plant with rigid abductors and per-leg multibodies",
    };
    let engine = match s.engine {
        plant::Engine::Rapier => "; Rapier physics engine",
        plant::Engine::Tree => "; tree physics engine",
    };
    let robot = match &s.urdf {
        None => "the built-in ERS-7 (models/ers7.urdf)".to_string(),
        Some(u) => format!("`{}` (--urdf, {} bytes)", u.path.display(), u.text.len()),
    };
    let fitness = if s.fitness == Fitness::default() {
        format!(
            "Fitness: the paper's weights, {}.",
            fitness_text(&s.fitness)
        )
    } else {
        format!(
            "Fitness (changed from the defaults): {}.",
            fitness_text(&s.fitness)
        )
    };
    let metrics = if s.metrics.is_default() {
        String::new()
    } else {
        format!("; metric definitions {:?}", s.metrics)
    } + &match &s.gait {
        None => String::new(),
        Some(g) => format!("; gait {} (--gait)", g.name),
    };
    let cmaes = match &s.cmaes {
        Some(c) => format!(
            " (cmaes: population {} at first, {:?} restarts, at most {} simulations per run)",
            s.population_of(Method::Cmaes),
            c.restarts,
            s.budget()
        ),
        None => String::new(),
    };
    // A segment of its own: `optimizer replay` reads "N s evaluations" back.
    let duration_source = s
        .duration_source
        .map(|d| format!("; duration from {}", d.text()))
        .unwrap_or_default();
    format!(
        "{} `{}`; robot {robot}; methods {}; {} run(s) of population {} x {} generations{cmaes}; {} s evaluations{duration_source}; seed {}; \
         seed gait {}{plant}{engine}{metrics}; {workers}.\n\n{fitness}",
        if s.ssp.is_some() { "SSP system" } else { "FMU" },
        s.fmu.display(),
        s.methods_label(),
        s.runs,
        s.ga.population,
        s.ga.generations,
        s.duration,
        s.ga.seed,
        if s.seed_gait { "yes" } else { "no" },
    )
}
