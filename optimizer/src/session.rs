//! An optimization session: methods x runs of the GA on the gait problem, with a checkpoint after every
//! generation, a progress bar, and the result files of [`crate::report`].
//!
//! Files in the output folder:
//! - `checkpoint.json`: everything needed to continue (`--resume DIR`), written atomically after every
//!   generation, so a Ctrl-C or a kill loses at most the generation in progress;
//! - `generations.csv`, `summary.md`, `fitness.svg`, `best.json`, `best.fmu` (and with `--ssp` `best.ssp`;
//!   rewritten as runs finish).

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

use sim::plant::UrdfSource;

use crate::backend::GaitBackend;
use crate::evaluate::fitness_inputs;
use crate::ga::{ConstraintHandling, Ga, GaConfig, GaState};
use crate::gait::{Fitness, GaitProblem, MetricChoice, PARAMETERS};
use crate::progress::{EtaEstimator, duration_text, median};
use crate::report::{self, GaitSummary, GenerationRow, RunSummary};

/// What defines an experiment (stored in the checkpoint; a resumed session uses these).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// The FMU optimized.
    pub fmu: PathBuf,
    /// Constraint-handling methods, in order.
    pub methods: Vec<ConstraintHandling>,
    /// Independent runs per method.
    pub runs: usize,
    /// GA settings (method, run and seed are set per run).
    pub ga: GaConfig,
    /// Simulated seconds per evaluation.
    pub duration: f64,
    /// Put the FMU's start values (the hand-tuned gait) into the first population.
    pub seed_gait: bool,
    /// Parameter bounds in [`PARAMETERS`] order.
    pub bounds: Vec<(f64, f64)>,
    /// Extra FMU parameters set before every evaluation.
    pub fixed: Vec<(String, f64)>,
    /// Plant with rigid abductors (J2 fixed at 0 instead of servoed): about 0.6-0.75x the cost per step.
    #[serde(default)]
    pub rigid_abductors: bool,
    /// Plant with one multibody per leg (trunk quarters welded): about 0.7x the cost per step.
    #[serde(default)]
    pub per_leg_multibodies: bool,
    /// The physics engine of the plant. A checkpoint without the field is from before the choice existed, when
    /// every session ran on Rapier: it reads as Rapier (not as today's default), so it resumes exactly.
    #[serde(default = "PlantEngine::before_the_choice")]
    pub engine: PlantEngine,
    /// The metric definitions (`--vibration` ...; sessions from before the choice used today's).
    #[serde(default)]
    pub metrics: MetricChoice,
    /// Evaluate through this SSP system (`--ssp`) instead of `fmu` on the in-process plant; `fmu` then
    /// holds the same path.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ssp: Option<PathBuf>,
    /// The robot (`--urdf FILE`), kept whole in the session so a resume does not need the file;
    /// `None` is the built-in ERS-7 model.
    #[serde(default)]
    pub urdf: Option<UrdfFile>,
    /// The fitness weights (`--vibration-weight` ...; sessions from before they were options used the
    /// defaults).
    #[serde(default)]
    pub fitness: Fitness,
}

/// A robot description given with `--urdf`: where it was read from, and its text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UrdfFile {
    /// The file it was read from (for people: the text below is what is used).
    pub path: PathBuf,
    /// The URDF XML.
    pub text: String,
}

impl UrdfFile {
    /// Reads a URDF file (checked later, when the plant is built).
    pub fn read(path: &Path) -> Result<UrdfFile> {
        let text = fs::read_to_string(path)
            .with_context(|| format!("reading the URDF {} (--urdf)", path.display()))?;
        Ok(UrdfFile {
            path: path.to_path_buf(),
            text,
        })
    }
}

/// The plant's robot description for an optional `--urdf` file (`None`: the built-in ERS-7).
pub fn urdf_source(urdf: Option<&UrdfFile>) -> UrdfSource {
    match urdf {
        None => UrdfSource::Ers7,
        Some(u) => UrdfSource::Text {
            label: u.path.clone(),
            text: u.text.as_str().into(),
        },
    }
}

/// The gait problem (constraint geometry from the robot's URDF) with the given bounds.
pub fn gait_problem(urdf: Option<&UrdfFile>, bounds: Vec<(f64, f64)>) -> Result<GaitProblem> {
    let source = urdf_source(urdf);
    let mut problem = match urdf {
        None => GaitProblem::default(),
        Some(_) => {
            let spec = source.load()?;
            GaitProblem::for_robot(&spec, &source.label().display().to_string())?
        }
    };
    if !bounds.is_empty() {
        problem.bounds = bounds;
    }
    Ok(problem)
}

/// The plant's physics engine, as chosen on the command line (`--engine`) and stored in a
/// session (see [`sim::plant::Engine`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum PlantEngine {
    /// Rapier 0.36 multibody (the design's plant; every session's best gaits are re-simulated on it).
    Rapier,
    /// The reduced-coordinate tree simulator written for this robot (about 10x faster; the default).
    #[default]
    Tree,
}

impl PlantEngine {
    /// The engine of sessions and best.json files written before the engine was recorded: Rapier.
    pub fn before_the_choice() -> PlantEngine {
        PlantEngine::Rapier
    }

    /// The other engine: the one a session's best gaits are checked on.
    pub fn other(self) -> PlantEngine {
        match self {
            PlantEngine::Rapier => PlantEngine::Tree,
            PlantEngine::Tree => PlantEngine::Rapier,
        }
    }

    /// Lower-case name, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PlantEngine::Rapier => "rapier",
            PlantEngine::Tree => "tree",
        }
    }

    /// The plant's engine setting.
    pub fn to_sim(self) -> sim::plant::Engine {
        match self {
            PlantEngine::Rapier => sim::plant::Engine::Rapier,
            PlantEngine::Tree => sim::plant::Engine::Tree,
        }
    }
}

impl Settings {
    /// The methods as people read them: "tournament and repair".
    pub fn methods_label(&self) -> String {
        self.methods
            .iter()
            .map(|m| method_name(*m))
            .collect::<Vec<_>>()
            .join(" and ")
    }
}

/// The run in progress.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurrentRun {
    /// Method.
    pub method: ConstraintHandling,
    /// Run index.
    pub run: usize,
    /// The GA state after the last completed generation.
    pub state: GaState,
    /// Rows so far.
    pub rows: Vec<GenerationRow>,
    /// Wall time spent on this run so far (s).
    pub elapsed_s: f64,
}

/// The checkpoint file's content.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Format version.
    pub version: u32,
    /// The experiment.
    pub settings: Settings,
    /// Finished runs.
    pub finished: Vec<RunSummary>,
    /// The run in progress, if any.
    pub current: Option<CurrentRun>,
    /// Metrics of the hand-tuned gait (with `seed_gait`).
    pub hand_tuned: Option<GaitSummary>,
    /// Metrics of the hand-tuned gait on the check engine (with `seed_gait` and a check).
    #[serde(default)]
    pub hand_tuned_check: Option<GaitSummary>,
    /// The session's clock and ETA estimator (absent in checkpoints from before it existed).
    #[serde(default)]
    pub progress: Option<EtaEstimator>,
}

const CHECKPOINT: &str = "checkpoint.json";
const CHECKPOINT_VERSION: u32 = 1;

/// Lower-case name of a method as used on the command line and in files.
pub fn method_name(m: ConstraintHandling) -> &'static str {
    match m {
        ConstraintHandling::Tournament => "tournament",
        ConstraintHandling::Repair => "repair",
    }
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    fs::rename(&tmp, path).with_context(|| format!("replacing {}", path.display()))?;
    Ok(())
}

impl Checkpoint {
    /// Changes the number of runs per method of a session, e.g. to add runs to a finished one
    /// (`optimizer --resume DIR --runs 30`). Runs go method by method, so a session whose run in
    /// progress is not the next one under the new count must be finished first; and runs cannot
    /// be taken away.
    pub fn set_runs(&mut self, runs: usize) -> Result<()> {
        let old = self.settings.runs;
        if runs < old {
            bail!(
                "this session has {old} run(s) per method; --runs can raise that but not lower it (results of finished runs are kept)"
            );
        }
        if runs == old {
            return Ok(());
        }
        if let Some(c) = &self.current {
            let next = self.settings.methods.iter().find_map(|&m| {
                (0..runs)
                    .find(|&r| !self.has_finished(m, r))
                    .map(|r| (m, r))
            });
            if next != Some((c.method, c.run)) {
                bail!(
                    "this session is in the middle of {} run {}, and runs go method by method: finish it first with `optimizer --resume DIR`, then add runs with `optimizer --resume DIR --runs {runs}`",
                    method_name(c.method),
                    c.run + 1
                );
            }
        }
        self.settings.runs = runs;
        Ok(())
    }

    /// Whether run `run` of `method` is among the finished runs.
    pub fn has_finished(&self, method: ConstraintHandling, run: usize) -> bool {
        let name = method_name(method);
        self.finished
            .iter()
            .any(|r| r.method == name && r.run == run)
    }

    /// A new experiment.
    pub fn new(settings: Settings) -> Checkpoint {
        Checkpoint {
            version: CHECKPOINT_VERSION,
            settings,
            finished: vec![],
            current: None,
            hand_tuned: None,
            hand_tuned_check: None,
            progress: None,
        }
    }

    /// Reads `DIR/checkpoint.json`.
    pub fn load(dir: &Path) -> Result<Checkpoint> {
        let path = dir.join(CHECKPOINT);
        let text = fs::read_to_string(&path).with_context(|| {
            format!(
                "reading {}: --resume needs the output folder of an earlier run",
                path.display()
            )
        })?;
        let c: Checkpoint = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a checkpoint of this optimizer", path.display()))?;
        if c.version != CHECKPOINT_VERSION {
            bail!(
                "{} has checkpoint version {}, this optimizer reads version {CHECKPOINT_VERSION}",
                path.display(),
                c.version
            );
        }
        Ok(c)
    }

    /// What the checkpoint holds, for people: "1 of 2 run(s) finished; repair run 1 saved with 12 of 50
    /// generations done".
    pub fn describe(&self) -> String {
        let s = &self.settings;
        let mut text = format!(
            "{} of {} run(s) finished",
            self.finished.len(),
            s.methods.len() * s.runs
        );
        if let Some(c) = &self.current {
            text.push_str(&format!(
                "; {} run {} saved with {} of {} generations done",
                method_name(c.method),
                c.run + 1,
                c.state.completed_generations,
                s.ga.generations
            ));
        }
        if let Some(p) = &self.progress {
            text.push_str(&format!(
                " ({} of the session's time so far)",
                duration_text(p.elapsed_s)
            ));
        }
        text
    }

    fn save(&self, dir: &Path) -> Result<()> {
        write_atomic(&dir.join(CHECKPOINT), &serde_json::to_vec(self)?)
    }

    fn all_runs(&self) -> Vec<RunSummary> {
        let mut runs = self.finished.clone();
        if let Some(c) = &self.current {
            runs.push(RunSummary {
                run: c.run,
                method: method_name(c.method).into(),
                rows: c.rows.clone(),
                best_params: None,
                best: None,
                best_check: None,
            });
        }
        runs
    }
}

/// The best gait of a session, as written to `best.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BestGait {
    /// Constraint-handling method that found it.
    pub method: String,
    /// Run number, counted from 1 as in every output (progress, `summary.md`, `generations.csv`).
    pub run: usize,
    /// The session's seed.
    pub seed: u64,
    /// Fitness (lower is better).
    pub fitness: f64,
    /// Parameter values by FMU variable name.
    pub parameters: serde_json::Map<String, serde_json::Value>,
    /// Metrics of the gait.
    pub metrics: GaitSummary,
    /// The FMU optimized.
    pub fmu: PathBuf,
    /// The physics engine the metrics are from (`optimizer simulate --params` uses it). A best.json without it
    /// is from before the engine was recorded: Rapier.
    #[serde(default = "PlantEngine::before_the_choice")]
    pub engine: PlantEngine,
    /// Plant with rigid abductors.
    #[serde(default)]
    pub rigid_abductors: bool,
    /// Plant with one multibody per leg (Rapier only).
    #[serde(default)]
    pub per_leg_multibodies: bool,
    /// Its metrics re-simulated on the other engine, if the session checked them.
    #[serde(default)]
    pub check: Option<EngineMetrics>,
}

/// Metrics of a gait on a named engine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EngineMetrics {
    /// The engine.
    pub engine: PlantEngine,
    /// The metrics.
    pub metrics: GaitSummary,
}

/// The second engine a session re-simulates its best gaits on, so that a gait that only works on one engine is
/// visible in `summary.md`.
pub struct Check<'a> {
    /// Which engine.
    pub engine: PlantEngine,
    /// An evaluator of the session's FMU and settings on that engine.
    pub evaluator: &'a dyn GaitBackend,
}

/// Options that do not change the result.
#[derive(Default)]
pub struct RunControl {
    /// Stop (as if interrupted) after this many generations in this invocation; for tests.
    pub halt_after: Option<usize>,
    /// Show a progress bar (else one line per generation on stderr).
    pub progress: bool,
    /// When this becomes true (Ctrl-C), stop after the generation in progress is saved.
    pub stop: Option<Arc<AtomicBool>>,
    /// Set to [`Checkpoint::describe`] after every save, while locked for the save itself, so that a
    /// handler that locks it sees a complete checkpoint.
    pub saved: Option<Arc<Mutex<String>>>,
}

impl RunControl {
    fn stop_requested(&self) -> bool {
        self.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst))
    }

    /// Saves the checkpoint, records what it holds, and writes the result files `then` writes, all while
    /// holding [`RunControl::saved`], so an immediate stop never leaves a file half written.
    fn save(&self, ck: &Checkpoint, dir: &Path, then: impl FnOnce() -> Result<()>) -> Result<()> {
        let held = self.saved.as_ref().map(|m| m.lock());
        ck.save(dir)?;
        if let Some(Ok(mut text)) = held {
            *text = ck.describe();
            return then();
        }
        then()
    }
}

/// Metrics of a chromosome as the report shows them.
pub fn gait_summary(ev: &dyn GaitBackend, x: &[f64]) -> Result<GaitSummary> {
    let m = ev.simulate(x)?;
    let fitness = ev.fitness().of(&fitness_inputs(&m, ev.duration()));
    Ok(GaitSummary {
        velocity: m.velocity,
        vibration: m.vibration,
        wsm: m.wsm_mean,
        static_margin: m.static_margin_mean,
        fitness,
        fell: m.fall.is_some(),
    })
}

/// The fitness weights as `summary.md` shows them.
pub fn fitness_text(f: &Fitness) -> String {
    format!(
        "fitness (lower is better) = {} x vibration (g) + {} / max(v, {} m/s) + {} x (m/s below {} m/s) + {} x exp(-WSM / {} mm), plus {} x (1 + share of time missed) for a fall",
        f.vibration_weight,
        f.velocity_weight,
        f.velocity_floor,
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

fn header(s: &Settings, threads: usize) -> String {
    let plant = match (s.rigid_abductors, s.per_leg_multibodies) {
        (false, false) => "",
        (true, false) => "; plant with rigid abductors",
        (false, true) => "; plant with per-leg multibodies",
        (true, true) => "; plant with rigid abductors and per-leg multibodies",
    };
    let engine = match s.engine {
        PlantEngine::Rapier => "; Rapier physics engine",
        PlantEngine::Tree => "; tree physics engine",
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
    };
    format!(
        "{} `{}`; robot {robot}; methods {}; {} run(s) of population {} x {} generations; {} s evaluations; seed {}; \
         seed gait {}{plant}{engine}{metrics}; {} thread(s).\n\n{fitness}",
        if s.ssp.is_some() { "SSP system" } else { "FMU" },
        s.fmu.display(),
        s.methods_label(),
        s.runs,
        s.ga.population,
        s.ga.generations,
        s.duration,
        s.ga.seed,
        if s.seed_gait { "yes" } else { "no" },
        threads
    )
}

/// Writes every result file from the checkpoint.
pub fn write_results(
    dir: &Path,
    ck: &Checkpoint,
    ev: &dyn GaitBackend,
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
        &header(&ck.settings, ev.threads()),
        engine_check.as_ref(),
    );
    fs::write(dir.join("summary.md"), md)?;
    report::fitness_svg(&dir.join("fitness.svg"), &runs)?;
    let best = ck
        .finished
        .iter()
        .filter_map(|r| r.best.map(|b| (b, r)))
        .min_by(|a, b| a.0.fitness.total_cmp(&b.0.fitness));
    let Some((metrics, run)) = best else {
        return Ok(None);
    };
    let params = run.best_params.clone().unwrap_or_default();
    let best = BestGait {
        method: run.method.clone(),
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
    };
    write_atomic(
        &dir.join("best.json"),
        serde_json::to_string_pretty(&best)?.as_bytes(),
    )?;
    let note = format!(
        "best gait of {} run {} (fitness {:.6}, seed {})",
        best.method, best.run, best.fitness, best.seed
    );
    ev.write_best(dir, &params, &note)?;
    Ok(Some(best))
}

/// The parameter vector ([`PARAMETERS`] order) of a run's best chromosome.
fn best_vector(r: &RunSummary) -> Option<Vec<f64>> {
    let p = r.best_params.as_ref()?;
    PARAMETERS
        .iter()
        .map(|n| p.iter().find(|(k, _)| k == n).map(|(_, v)| *v))
        .collect()
}

/// Runs (or continues) the experiment of `ck` in `dir`; with `check`, re-simulates every run's best gait (and the
/// hand-tuned gait) on the check engine for `summary.md`. Returns `false` if it stopped early (`halt_after` or
/// `stop`), with everything up to the last finished generation saved.
pub fn run(
    dir: &Path,
    mut ck: Checkpoint,
    ev: &dyn GaitBackend,
    check: Option<&Check>,
    ctl: &RunControl,
) -> Result<bool> {
    fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let s = ck.settings.clone();
    let problem = gait_problem(s.urdf.as_ref(), s.bounds.clone())?;
    let hand: Vec<f64> = ev
        .parameter_specs()
        .iter()
        .map(|p| p.start.unwrap_or(0.5 * (p.min + p.max)))
        .collect();
    if let Some(c) = check {
        let name = c.engine.name();
        let mut changed = false;
        if s.seed_gait && ck.hand_tuned_check.is_none() {
            changed = true;
            ck.hand_tuned_check = Some(
                gait_summary(c.evaluator, &hand)
                    .with_context(|| format!("simulating the hand-tuned gait on {name}"))?,
            );
        }
        // Runs finished before checks existed (or by a call without one).
        for r in ck.finished.iter_mut() {
            if r.best_check.is_none()
                && let Some(x) = best_vector(r)
            {
                changed = true;
                r.best_check = Some(
                    gait_summary(c.evaluator, &x)
                        .with_context(|| format!("re-simulating a best gait on {name}"))?,
                );
            }
        }
        // Only when something was added: the first checkpoint of a new session should hold its first
        // generation.
        if changed {
            ctl.save(&ck, dir, || Ok(()))?;
        }
    }
    let total = (s.methods.len() * s.runs * s.ga.generations) as u64;
    let done_before = (ck.finished.len() * s.ga.generations) as u64
        + ck.current
            .as_ref()
            .map(|c| c.state.completed_generations as u64)
            .unwrap_or(0);
    // The session's clock continues from the checkpoint (a checkpoint from before the estimator existed
    // gives its runs' wall times and starts the estimate afresh).
    let mut eta = ck.progress.take().unwrap_or_else(|| {
        let mut e = EtaEstimator::new(total, s.ga.generations as u64);
        e.done_generations = done_before;
        let runs_wall: f64 = ck.finished.iter().map(|r| r.wall_time()).sum::<f64>()
            + ck.current.as_ref().map_or(0.0, |c| c.elapsed_s);
        e.add_time(runs_wall, 0.0);
        e
    });
    eta.set_total_generations(total);
    if s.seed_gait && ck.hand_tuned.is_none() {
        let t0 = Instant::now();
        let sim0 = ev.simulated_seconds();
        ck.hand_tuned = Some(gait_summary(ev, &hand).context("simulating the hand-tuned gait")?);
        eta.add_time(t0.elapsed().as_secs_f64(), ev.simulated_seconds() - sim0);
        ck.progress = Some(eta.clone());
        ctl.save(&ck, dir, || Ok(()))?;
    }
    let pb = if ctl.progress {
        ProgressBar::new(total)
    } else {
        ProgressBar::hidden()
    };
    pb.set_style(
        ProgressStyle::with_template("[{bar:25}] {pos}/{len} generations | {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    pb.set_position(done_before);
    let mut generations_this_call = 0usize;
    let mut wrote_results = false;
    for &method in &s.methods {
        for run in 0..s.runs {
            let name = method_name(method);
            if ck.has_finished(method, run) {
                continue;
            }
            let config = GaConfig {
                method,
                run: run as u64,
                ..s.ga.clone()
            };
            let (mut ga, mut rows, mut elapsed) = match ck.current.take() {
                Some(c) if c.method == method && c.run == run => (
                    Ga::from_state(config, c.state, &problem, ev)?,
                    c.rows,
                    c.elapsed_s,
                ),
                Some(c) => bail!(
                    "the checkpoint's run in progress ({} run {}) does not match the next run ({name} run {})",
                    method_name(c.method),
                    c.run + 1,
                    run + 1
                ),
                None => {
                    let ga = Ga::new(config, &problem, ev)?;
                    let ga = if s.seed_gait {
                        ga.with_initial(vec![hand.clone()])?
                    } else {
                        ga
                    };
                    (ga, vec![], 0.0)
                }
            };
            while !ga.is_done() {
                if ctl.halt_after == Some(generations_this_call) || ctl.stop_requested() {
                    pb.abandon();
                    return Ok(false);
                }
                let t0 = Instant::now();
                let (sims0, falls0, sim_s0) =
                    (ev.simulations(), ev.falls(), ev.simulated_seconds());
                let st = ga.next_generation()?.clone();
                let dt = t0.elapsed().as_secs_f64();
                elapsed += dt;
                generations_this_call += 1;
                let (sims, falls) = (ev.simulations() - sims0, ev.falls() - falls0);
                eta.record_generation(dt, ev.simulated_seconds() - sim_s0);
                let row = GenerationRow {
                    run,
                    method: name.into(),
                    generation: st.generation,
                    best: st.best,
                    mean: st.mean,
                    worst: st.worst,
                    feasible_share: st.feasible_share,
                    simulations: st.evaluations_so_far,
                    wall_time_s: elapsed,
                };
                let values: Vec<f64> = ga
                    .state()
                    .population
                    .iter()
                    .filter_map(|i| i.value())
                    .collect();
                let msg = progress_line(&ProgressLine {
                    method: name,
                    run: run + 1,
                    runs: s.runs,
                    generation: st.generation,
                    generations: s.ga.generations,
                    best_of_run: st.best_so_far,
                    median: median(&values),
                    fallen: (sims > 0).then(|| falls as f64 / sims as f64),
                    feasible: st.feasible_share,
                    simulations_per_s: sims as f64 / dt.max(1e-9),
                    eta: &eta,
                });
                for f in st.failures.iter().take(3) {
                    pb.suspend(|| eprintln!("warning: evaluation failed: {}", f.message));
                }
                if pb.is_hidden() {
                    eprintln!("{msg}");
                }
                pb.set_message(msg);
                pb.inc(1);
                rows.push(row);
                ck.current = Some(CurrentRun {
                    method,
                    run,
                    state: ga.state().clone(),
                    rows: rows.clone(),
                    elapsed_s: elapsed,
                });
                ck.progress = Some(eta.clone());
                ctl.save(&ck, dir, || {
                    report::write_generations_csv(&dir.join("generations.csv"), &ck.all_runs())
                })?;
            }
            let result = ga.result();
            let t0 = Instant::now();
            let sim0 = ev.simulated_seconds();
            let (best_params, best, best_check) = match &result.best {
                Some(ind) => (
                    Some(
                        PARAMETERS
                            .iter()
                            .map(|n| n.to_string())
                            .zip(ind.x.iter().copied())
                            .collect(),
                    ),
                    Some(gait_summary(ev, &ind.x).context("re-simulating the best gait")?),
                    match check {
                        Some(c) => Some(gait_summary(c.evaluator, &ind.x).with_context(|| {
                            format!("re-simulating the best gait on {}", c.engine.name())
                        })?),
                        None => None,
                    },
                ),
                None => (None, None, None),
            };
            eta.add_time(t0.elapsed().as_secs_f64(), ev.simulated_seconds() - sim0);
            ck.current = None;
            ck.finished.push(RunSummary {
                run,
                method: name.into(),
                rows,
                best_params,
                best,
                best_check,
            });
            ck.progress = Some(eta.clone());
            ctl.save(&ck, dir, || write_results(dir, &ck, ev, check).map(|_| ()))?;
            wrote_results = true;
        }
    }
    pb.finish_and_clear();
    if !wrote_results {
        // Resuming a finished session: nothing ran, so (re)write the files from the checkpoint.
        write_results(dir, &ck, ev, check)?;
    }
    Ok(true)
}

/// What one progress line shows (see [`progress_line`]).
pub struct ProgressLine<'a> {
    /// Method name.
    pub method: &'a str,
    /// Run number (from 1).
    pub run: usize,
    /// Runs per method.
    pub runs: usize,
    /// Generation index (0 = initial population).
    pub generation: usize,
    /// Generations per run.
    pub generations: usize,
    /// Lowest fitness of the run so far.
    pub best_of_run: Option<f64>,
    /// Median fitness of the generation's feasible members.
    pub median: Option<f64>,
    /// Share of this generation's simulations in which the robot fell (`None`: none simulated).
    pub fallen: Option<f64>,
    /// Share of feasible members.
    pub feasible: f64,
    /// Simulations per wall second in this generation.
    pub simulations_per_s: f64,
    /// The session's clock and estimate.
    pub eta: &'a EtaEstimator,
}

/// One progress line (generations counted from 0, the initial population, as in `generations.csv`; runs
/// from 1): "tournament run 1/3, generation 12/49 | fitness (lower is better): best of run
/// 0.3412, generation median 0.3901 | fallen 4 % | feasible 100 % | 31.2 sim/s | 1m 05s, about 3m 20s left".
pub fn progress_line(p: &ProgressLine) -> String {
    let f = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.4}"));
    format!(
        "{} run {}/{}, generation {}/{} | fitness (lower is better): best of run {}, generation median {} | fallen {} | feasible {:.0} % | {:.1} sim/s | {} elapsed, {}",
        p.method,
        p.run,
        p.runs,
        p.generation,
        p.generations.saturating_sub(1),
        f(p.best_of_run),
        f(p.median),
        p.fallen
            .map_or("-".into(), |v| format!("{:.0} %", 100.0 * v)),
        100.0 * p.feasible,
        p.simulations_per_s,
        duration_text(p.eta.elapsed_s),
        p.eta.remaining_text()
    )
}
