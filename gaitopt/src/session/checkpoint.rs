//! The checkpoint of a session (format unchanged since version 2; version 1 is still read): what a
//! `--resume` continues from.

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use evo::cmaes::CmaesState;
use evo::ga::GaState;
use serde::{Deserialize, Serialize};

use super::progress::{EtaEstimator, duration_text};
use super::settings::Settings;
use crate::files::{SESSION_FILE_LIMIT, read_json};
use crate::gait::PARAMETERS;
use crate::method::Method;
use crate::report::{GaitSummary, GenerationRow, RunSummary};

/// A run in progress.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "StoredRun")]
pub struct CurrentRun {
    /// Method.
    pub method: Method,
    /// Run index.
    pub run: usize,
    /// The optimizer's state after the last completed generation.
    pub state: RunState,
    /// Rows so far.
    pub rows: Vec<GenerationRow>,
    /// Wall time spent on this run so far (s).
    pub elapsed_s: f64,
}

/// The state of a run's optimizer, written as the optimizer's own state (a GA run's file is what it was
/// before the other methods existed); which one a file holds follows from the run's method.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum RunState {
    /// The GA's ([`Method::Tournament`], [`Method::Repair`]).
    Ga(Box<GaState>),
    /// CMA-ES's.
    Cmaes(Box<CmaesState>),
}

impl RunState {
    /// Generations completed in the run (over all restarts, for CMA-ES).
    pub fn completed_generations(&self) -> usize {
        match self {
            RunState::Ga(s) => s.completed_generations,
            RunState::Cmaes(s) => s.completed_generations,
        }
    }

    /// Simulations (objective evaluations) of the run so far.
    pub fn evaluations(&self) -> u64 {
        match self {
            RunState::Ga(s) => s.evaluations,
            RunState::Cmaes(s) => s.evaluations,
        }
    }

    /// The GA's state, if this is a GA run.
    pub fn ga(&self) -> Option<&GaState> {
        match self {
            RunState::Ga(s) => Some(s),
            _ => None,
        }
    }
}

/// A [`CurrentRun`] as a file holds it, its state not yet read (its type follows from the method).
#[derive(Deserialize)]
struct StoredRun {
    method: Method,
    run: usize,
    state: serde_json::Value,
    rows: Vec<GenerationRow>,
    elapsed_s: f64,
}

impl TryFrom<StoredRun> for CurrentRun {
    type Error = serde_json::Error;

    fn try_from(s: StoredRun) -> Result<CurrentRun, serde_json::Error> {
        let state = match s.method {
            Method::Tournament | Method::Repair => {
                RunState::Ga(Box::new(serde_json::from_value(s.state)?))
            }
            Method::Cmaes => RunState::Cmaes(Box::new(serde_json::from_value(s.state)?)),
        };
        Ok(CurrentRun {
            method: s.method,
            run: s.run,
            state,
            rows: s.rows,
            elapsed_s: s.elapsed_s,
        })
    }
}

/// The checkpoint: `DIR/checkpoint.json` (settings, finished runs, the hand-tuned gait) and one file per
/// run in progress, `DIR/runs/METHOD-RUN.json` ([`CurrentRun`]), each written atomically by its own run
/// after every generation. Several runs can be in progress at once (`--parallel-runs`, `--mpi`); each file
/// holds a run at a generation boundary, so a kill loses at most the generations in progress.
///
/// Version 1 (one run at a time) kept the run in progress inside `checkpoint.json` as `current`; it is
/// still read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Format version.
    pub version: u32,
    /// The experiment.
    pub settings: Settings,
    /// Finished runs, in the session's order (method by method, run by run).
    pub finished: Vec<RunSummary>,
    /// The runs in progress, in the session's order (read from `runs/`, or from a version-1 file).
    #[serde(default, deserialize_with = "one_or_many", skip_serializing)]
    pub current: Vec<CurrentRun>,
    /// Metrics of the hand-tuned gait (with `seed_gait`).
    pub hand_tuned: Option<GaitSummary>,
    /// Metrics of the hand-tuned gait on the check engine (with `seed_gait` and a check).
    #[serde(default)]
    pub hand_tuned_check: Option<GaitSummary>,
    /// The session's clock and ETA estimator (absent in checkpoints from before it existed).
    #[serde(default)]
    pub progress: Option<EtaEstimator>,
}

impl CurrentRun {
    /// Checks that the GA state is one of the gait problem: every chromosome has one finite value per gait
    /// parameter (an error names the field).
    pub fn check(&self) -> Result<()> {
        let n = PARAMETERS.len();
        let n_variables = match &self.state {
            RunState::Ga(s) => s.n_variables,
            RunState::Cmaes(s) => s.n_variables,
        };
        if n_variables != n {
            bail!("field state.n_variables: {n_variables} variables, the gait problem has {n}");
        }
        let chromosome = |field: String, x: &[f64]| -> Result<()> {
            if x.len() != n || !x.iter().all(|v| v.is_finite()) {
                bail!("field {field}: {x:?} is not {n} finite numbers");
            }
            Ok(())
        };
        let s = match &self.state {
            RunState::Ga(s) => s,
            RunState::Cmaes(s) => {
                if let Some(b) = &s.best {
                    chromosome("state.best.x".into(), &b.x)?;
                }
                if let Some(c) = &s.current {
                    chromosome(
                        "state.current.distribution.mean".into(),
                        &c.distribution.mean,
                    )?;
                    let sigma = c.distribution.sigma;
                    if !(sigma.is_finite() && sigma > 0.0) {
                        bail!(
                            "field state.current.distribution.sigma: {sigma} is not a positive number"
                        );
                    }
                }
                return Ok(());
            }
        };
        for (i, x) in s.initial.iter().enumerate() {
            chromosome(format!("state.initial[{i}]"), x)?;
        }
        for (i, ind) in s.population.iter().enumerate() {
            chromosome(format!("state.population[{i}].x"), &ind.x)?;
        }
        if let Some(b) = &s.best {
            chromosome("state.best.x".into(), &b.x)?;
        }
        for (i, (x, _)) in s.evaluated.iter().enumerate() {
            chromosome(format!("state.evaluated[{i}]"), x)?;
        }
        Ok(())
    }
}

/// `current` of a version-1 checkpoint (`null` or one run) or a list.
fn one_or_many<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<CurrentRun>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum OneOrMany {
        Many(Vec<CurrentRun>),
        One(Option<Box<CurrentRun>>),
    }
    Ok(match OneOrMany::deserialize(d)? {
        OneOrMany::Many(v) => v,
        OneOrMany::One(o) => o.map(|b| vec![*b]).unwrap_or_default(),
    })
}

/// The checkpoint's main file in a session folder.
pub const CHECKPOINT: &str = "checkpoint.json";
const RUNS_DIR: &str = "runs";
/// The version this optimizer writes (it reads 1 too).
pub const CHECKPOINT_VERSION: u32 = 2;

/// Writes `path` atomically: a temporary file beside it, then renamed over it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    fs::rename(&tmp, path).with_context(|| format!("replacing {}", path.display()))?;
    Ok(())
}

/// The file of a run in progress.
pub fn run_file(dir: &Path, method: Method, run: usize) -> PathBuf {
    dir.join(RUNS_DIR)
        .join(format!("{}-{run}.json", method.name()))
}

impl Checkpoint {
    /// Changes the number of runs per method of a session, e.g. to add runs to a finished one
    /// (`optimizer --resume DIR --runs 30`); runs cannot be taken away. Runs are independent, so runs in
    /// progress carry on and the new ones join them.
    pub fn set_runs(&mut self, runs: usize) -> Result<()> {
        let old = self.settings.runs;
        if runs < old {
            bail!(
                "this session has {old} run(s) per method; --runs can raise that but not lower it (results of finished runs are kept)"
            );
        }
        self.settings.runs = runs;
        Ok(())
    }

    /// Whether run `run` of `method` is among the finished runs.
    pub fn has_finished(&self, method: Method, run: usize) -> bool {
        self.finished
            .iter()
            .any(|r| r.method == method && r.run == run)
    }

    /// A new experiment.
    pub fn new(settings: Settings) -> Checkpoint {
        Checkpoint {
            version: CHECKPOINT_VERSION,
            settings,
            finished: vec![],
            current: vec![],
            hand_tuned: None,
            hand_tuned_check: None,
            progress: None,
        }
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
        for c in &self.current {
            let done = match c.method {
                Method::Cmaes => format!("{} of {} simulations", c.state.evaluations(), s.budget()),
                _ => format!(
                    "{} of {} generations",
                    c.state.completed_generations(),
                    s.ga.generations
                ),
            };
            text.push_str(&format!(
                "; {} run {} saved with {done} done",
                c.method.name(),
                c.run + 1,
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

    /// Position of a run in the session's order (method by method, then run by run); the order of a
    /// session run one run at a time, and of every result file.
    fn order_of(&self, method: Method, run: usize) -> (usize, usize) {
        let m = self
            .settings
            .methods
            .iter()
            .position(|&x| x == method)
            .unwrap_or(usize::MAX);
        (m, run)
    }

    /// Puts the finished runs and the runs in progress in the session's order.
    pub fn sort(&mut self) {
        let mut finished = std::mem::take(&mut self.finished);
        finished.sort_by_key(|r| self.order_of(r.method, r.run));
        self.finished = finished;
        let mut current = std::mem::take(&mut self.current);
        current.sort_by_key(|c| self.order_of(c.method, c.run));
        self.current = current;
    }

    /// Reads `DIR/checkpoint.json` and the runs in progress in `DIR/runs/`, each bounded in size
    /// ([`SESSION_FILE_LIMIT`]); the settings are checked as a new session's are ([`Settings::check`]) and
    /// every run in progress must be the run its file name says, of the session's gait problem. An error
    /// names the file and the field.
    pub fn load(dir: &Path) -> Result<Checkpoint> {
        let path = dir.join(CHECKPOINT);
        if !path.is_file() {
            bail!(
                "reading {}: there is no such file; --resume needs the output folder of an earlier run",
                path.display()
            );
        }
        let mut c: Checkpoint = read_json(&path, SESSION_FILE_LIMIT, "checkpoint")?;
        if !(1..=CHECKPOINT_VERSION).contains(&c.version) {
            bail!(
                "{} has checkpoint version {}, this optimizer reads versions 1 to {CHECKPOINT_VERSION}",
                path.display(),
                c.version
            );
        }
        c.settings
            .check()
            .with_context(|| format!("{} holds settings no session can have", path.display()))?;
        if c.version >= 2 {
            c.current.clear();
            for &method in &c.settings.methods {
                for run in 0..c.settings.runs {
                    let file = run_file(dir, method, run);
                    if c.has_finished(method, run) || !file.exists() {
                        continue;
                    }
                    let cur: CurrentRun = read_json(
                        &file,
                        SESSION_FILE_LIMIT,
                        "run of this optimizer's checkpoint",
                    )?;
                    if (cur.method, cur.run) != (method, run) {
                        bail!(
                            "{} holds {} run {}, not the run its name says: the checkpoint was edited",
                            file.display(),
                            cur.method.name(),
                            cur.run
                        );
                    }
                    c.current.push(cur);
                }
            }
        }
        for cur in &c.current {
            cur.check().with_context(|| {
                format!(
                    "{} is not a run of this session",
                    run_file(dir, cur.method, cur.run).display()
                )
            })?;
        }
        c.version = CHECKPOINT_VERSION;
        c.sort();
        Ok(c)
    }

    /// Writes `checkpoint.json` (not the runs in progress: each run writes its own file).
    pub fn save_main(&self, dir: &Path) -> Result<()> {
        write_atomic(&dir.join(CHECKPOINT), &serde_json::to_vec(self)?)
    }

    /// Writes the whole checkpoint: `checkpoint.json` and every run in progress.
    pub fn save(&self, dir: &Path) -> Result<()> {
        for c in &self.current {
            save_run(dir, c)?;
        }
        self.save_main(dir)
    }

    /// Finished and partial runs in the session's order.
    pub fn all_runs(&self) -> Vec<RunSummary> {
        let mut runs = self.finished.clone();
        runs.extend(self.current.iter().map(|c| RunSummary {
            run: c.run,
            method: c.method,
            rows: c.rows.clone(),
            best_params: None,
            best: None,
            best_check: None,
        }));
        runs.sort_by_key(|r| self.order_of(r.method, r.run));
        runs
    }
}

/// Writes the file of a run in progress, `DIR/runs/METHOD-RUN.json`.
pub fn save_run(dir: &Path, c: &CurrentRun) -> Result<()> {
    let path = run_file(dir, c.method, c.run);
    fs::create_dir_all(path.parent().expect("runs/ has a parent"))
        .with_context(|| format!("creating {}", dir.join(RUNS_DIR).display()))?;
    write_atomic(&path, &serde_json::to_vec(c)?)
}

#[cfg(test)]
mod tests {
    //! Hostile and mistaken checkpoints (issue 25): each refused with the file and the field named.

    use super::*;
    use crate::gait::MetricChoice;
    use evo::ga::GaConfig;
    use serde_json::{Value, json};

    fn settings() -> Settings {
        Settings {
            fmu: "cpg.fmu".into(),
            methods: vec![Method::Tournament],
            runs: 1,
            ga: GaConfig {
                population: 4,
                generations: 2,
                ..GaConfig::default()
            },
            duration: 1.0,
            duration_source: None,
            seed_gait: false,
            bounds: vec![(0.0, 1.0); PARAMETERS.len()],
            fixed: vec![],
            rigid_abductors: false,
            per_leg_multibodies: false,
            engine: plant::Engine::Tree,
            metrics: MetricChoice::default(),
            ssp: None,
            urdf: None,
            fitness: Default::default(),
            engine_check: true,
            gait: None,
            cmaes: None,
        }
    }

    /// A session folder whose checkpoint.json is the saved checkpoint of [`settings`] edited by `edit`; the
    /// error of loading it.
    fn load_error(edit: impl FnOnce(&mut Value)) -> String {
        let dir = tempfile::tempdir().unwrap();
        Checkpoint::new(settings()).save(dir.path()).unwrap();
        let path = dir.path().join(CHECKPOINT);
        let mut v: Value = serde_json::from_slice(&fs::read(&path).unwrap()).unwrap();
        edit(&mut v);
        fs::write(&path, serde_json::to_vec(&v).unwrap()).unwrap();
        let e = format!("{:#}", Checkpoint::load(dir.path()).unwrap_err());
        assert!(e.contains("checkpoint.json"), "names the file: {e}");
        e
    }

    #[test]
    fn a_saved_checkpoint_loads() {
        let dir = tempfile::tempdir().unwrap();
        let ck = Checkpoint::new(settings());
        ck.save(dir.path()).unwrap();
        assert_eq!(Checkpoint::load(dir.path()).unwrap(), ck);
    }

    #[test]
    fn values_no_session_can_have_are_refused_naming_the_field() {
        let cases: [(&str, Value, &str); 9] = [
            ("duration", json!(-1.0), "field settings.duration"),
            ("runs", json!(0), "field settings.runs"),
            ("methods", json!([]), "field settings.methods"),
            ("bounds", json!([[1.0, 0.0]]), "field settings.bounds"),
            (
                "fixed",
                json!([["muFL", 1e308], ["", 1.0]]),
                "field settings.fixed[1]",
            ),
            (
                "duration",
                json!("12"),
                "field settings.duration: invalid type: string",
            ),
            (
                "duration",
                Value::Null,
                "field settings.duration: invalid type: null",
            ),
            ("engine_check", json!("no"), "field settings.engine_check"),
            (
                "duration_source",
                json!("guess"),
                "field settings.duration_source",
            ),
        ];
        for (field, value, needle) in cases {
            let e = load_error(|v| v["settings"][field] = value.clone());
            assert!(e.contains(needle), "{field} = {value}: {e}");
        }
        let e = load_error(|v| v["settings"]["bounds"][2] = json!([1.0, 0.0]));
        assert!(e.contains("field settings.bounds[2] (muHL): [1, 0]"), "{e}");
        let e = load_error(|v| v["settings"]["ga"]["population"] = json!(1));
        assert!(
            e.contains("field settings.ga") && e.contains("population"),
            "{e}"
        );
        let e = load_error(|v| v["settings"]["fitness"]["wsm_max"] = json!(0.0));
        assert!(
            e.contains("field settings.fitness") && e.contains("wsm_max 0"),
            "{e}"
        );
        let e = load_error(|v| v["settings"]["metrics"]["accel_window_steps"] = json!(0));
        assert!(
            e.contains("field settings.metrics: accel_window_steps"),
            "{e}"
        );
    }

    #[test]
    fn numbers_json_cannot_hold_are_refused_naming_the_field() {
        let dir = tempfile::tempdir().unwrap();
        Checkpoint::new(settings()).save(dir.path()).unwrap();
        let path = dir.path().join(CHECKPOINT);
        let text = fs::read_to_string(&path).unwrap();
        for bad in ["NaN", "Infinity", "1e999"] {
            fs::write(
                &path,
                text.replace("\"duration\":1.0", &format!("\"duration\":{bad}")),
            )
            .unwrap();
            let e = format!("{:#}", Checkpoint::load(dir.path()).unwrap_err());
            assert!(
                e.contains("checkpoint.json") && e.contains("settings.duration"),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn a_checkpoint_larger_than_any_session_writes_is_refused_before_it_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(CHECKPOINT);
        // Sparse: no disk used, and nothing read.
        fs::File::create(&path)
            .unwrap()
            .set_len(SESSION_FILE_LIMIT + 1)
            .unwrap();
        let e = format!("{:#}", Checkpoint::load(dir.path()).unwrap_err());
        assert!(
            e.contains(&format!(
                "is {} bytes, more than a checkpoint can be",
                SESSION_FILE_LIMIT + 1
            )),
            "{e}"
        );
    }

    #[test]
    fn a_run_in_progress_of_another_problem_is_refused_naming_the_field() {
        let dir = tempfile::tempdir().unwrap();
        Checkpoint::new(settings()).save(dir.path()).unwrap();
        let file = run_file(dir.path(), Method::Tournament, 0);
        let run = json!({
            "method": "Tournament",
            "run": 0,
            "state": {
                "config": serde_json::to_value(settings().ga).unwrap(),
                "n_variables": 7,
                "completed_generations": 1,
                "initial": [[1.0, 2.0]],
                "population": [],
                "evaluations": 0,
                "failed_evaluations": 0,
                "best": null,
                "history": []
            },
            "rows": [],
            "elapsed_s": 0.0
        });
        fs::create_dir_all(file.parent().unwrap()).unwrap();
        fs::write(&file, serde_json::to_vec(&run).unwrap()).unwrap();
        let e = format!("{:#}", Checkpoint::load(dir.path()).unwrap_err());
        assert!(
            e.contains("tournament-0.json") && e.contains("field state.initial[0]"),
            "{e}"
        );
    }
}
