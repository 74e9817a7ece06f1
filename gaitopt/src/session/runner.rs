//! The run loop of a session: methods x runs of the GA, several runs in progress at once (each in its own
//! thread, all evaluating through one [`GaitEvaluator`]), each generation stepped, recorded (a row, the
//! progress line) and saved (the run's checkpoint file), each run finished (its best re-simulated, the
//! result files rewritten).

use std::collections::VecDeque;
use std::fs;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{Context, Result};
use cosim::ParameterSpec;
use evo::ga::GenerationStats;
use evo::{EvalError, Evaluator};
use indicatif::{ProgressBar, ProgressStyle};

use super::checkpoint::{
    CHECKPOINT, CHECKPOINT_VERSION, Checkpoint, CurrentRun, run_file, save_run,
};
use super::progress::{EtaEstimator, ProgressLine, median, progress_line};
use super::results::{Check, best_vector, gait_summary, write_results};
use super::settings::Settings;
use super::stepper::{Start, Stepper};
use crate::evaluate::{GaitEvaluator, Scored};
use crate::gait::{GaitProblem, PARAMETERS};
use crate::method::Method;
use crate::report::{self, GenerationRow, RunSummary};
use crate::robot::gait_problem;

/// Options that do not change the result.
#[derive(Default)]
pub struct RunControl {
    /// Stop (as if interrupted) after this many generations in this invocation (over all runs); for tests.
    pub halt_after: Option<usize>,
    /// Show a progress bar (else one line per generation on stderr).
    pub progress: bool,
    /// Runs in progress at once; `None` picks [`parallel_runs`] of the workers.
    pub parallel_runs: Option<usize>,
    /// When this becomes true (Ctrl-C), stop after the generations in progress are saved.
    pub stop: Option<Arc<AtomicBool>>,
    /// Set to [`Checkpoint::describe`] after every save, while locked for the save itself, so that a
    /// handler that locks it sees a complete checkpoint.
    pub saved: Option<Arc<Mutex<String>>>,
}

impl RunControl {
    fn stop_requested(&self) -> bool {
        self.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst))
    }
}

/// Runs to keep in progress at once for `workers` evaluation workers and a population of `population`:
/// one while the workers are at most half a generation (as many as one run keeps busy, with the
/// generation's barrier), else enough for about two evaluations per worker at every moment.
pub fn parallel_runs(workers: usize, population: usize) -> usize {
    (2 * workers).div_ceil(population.max(1)).max(1)
}

/// Runs (or continues) the experiment of `ck` in `dir`: the GA evaluates through `ev` (this process's
/// threads, child processes, an SSP system or MPI ranks), which also simulates the hand-tuned gait and each
/// run's best; `check` re-simulates those on the other engine. Up to [`RunControl::parallel_runs`] runs are
/// in progress at once, each in its own thread; every run is deterministic on its own (its randomness is
/// keyed by seed and run), so the result files do not depend on how many run at once. Returns false when
/// halted.
pub fn run(
    dir: &Path,
    mut ck: Checkpoint,
    ev: &dyn GaitEvaluator,
    check: Option<&Check>,
    ctl: &RunControl,
) -> Result<bool> {
    fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let s = ck.settings.clone();
    let problem = gait_problem(s.urdf.as_ref(), s.bounds.clone())?;
    let hand: Vec<f64> = ev
        .parameter_specs()
        .iter()
        .map(ParameterSpec::start_or_middle)
        .collect();
    let (eta, done_before, saved) = catch_up(dir, &mut ck, ev, check, ctl, &hand)?;
    let todo: VecDeque<_> = s
        .methods
        .iter()
        .flat_map(|&m| (0..s.runs).map(move |r| (m, r)))
        .filter(|&(m, r)| !ck.has_finished(m, r))
        .collect();
    let threads = ctl
        .parallel_runs
        .unwrap_or_else(|| {
            let smallest = s.methods.iter().map(|&m| s.population_of(m)).min();
            parallel_runs(ev.workers(), smallest.unwrap_or(1))
        })
        .clamp(1, todo.len().max(1));
    let nothing_to_do = todo.is_empty();
    let shared = Shared {
        dir,
        pb: progress_bar(ctl.progress, eta.total_generations, done_before),
        settings: s,
        problem,
        hand,
        ev,
        check,
        ck: Mutex::new(ck),
        todo: Mutex::new(todo),
        started: AtomicUsize::new(0),
        stop: AtomicBool::new(false),
        csv_every_generation: threads == 1,
        main_saved: AtomicBool::new(saved),
        serial: Mutex::new(SerialTime::default()),
        clock: Mutex::new(Clock {
            eta,
            tick: Instant::now(),
            simulated: ev.tally().simulated_s,
        }),
        ctl,
    };
    let ends: Vec<Result<RunEnd>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| scope.spawn(|| run_thread(&shared)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    let mut halted = false;
    for end in ends {
        halted |= matches!(end?, RunEnd::Halted);
    }
    shared.end(halted, threads, nothing_to_do)
}

/// What the checkpoint lacks before its runs go on: the check engine's results, the session's clock, the
/// hand-tuned gait (simulated with `ev`). Saves the checkpoint when anything was added or the session
/// already had one (a resumed session's settings may have changed, --runs, --fmu, and a version-1
/// checkpoint becomes version 2); a new session's checkpoint appears with its first result, as it always
/// did. Returns the clock, the generations done before and whether `checkpoint.json` exists now.
fn catch_up(
    dir: &Path,
    ck: &mut Checkpoint,
    ev: &dyn GaitEvaluator,
    check: Option<&Check>,
    ctl: &RunControl,
    hand: &[f64],
) -> Result<(EtaEstimator, u64, bool)> {
    ck.version = CHECKPOINT_VERSION;
    ck.sort();
    let check_added = add_check_results(ck, check, hand)?;
    let (mut eta, done_before) = session_clock(ck);
    let mut save_now = dir.join(CHECKPOINT).exists() || check_added;
    let s = &ck.settings;
    if s.seed_gait && ck.hand_tuned.is_none() {
        let t0 = Instant::now();
        let sim0 = ev.tally().simulated_s;
        ck.hand_tuned =
            Some(gait_summary(ev, s.fitness, hand).context("simulating the hand-tuned gait")?);
        eta.add_time(t0.elapsed().as_secs_f64(), ev.tally().simulated_s - sim0);
        save_now = true;
    }
    ck.progress = Some(eta.clone());
    if save_now {
        save_described(ctl, ck, || ck.save(dir))?;
    }
    Ok((eta, done_before, save_now))
}

/// The check engine's re-simulations (summary.md's "on both engines" rows) that the checkpoint lacks: the
/// hand-tuned gait's, and those of runs finished before checks existed (or by a call without one). Returns
/// whether any was added.
fn add_check_results(ck: &mut Checkpoint, check: Option<&Check>, hand: &[f64]) -> Result<bool> {
    let Some(c) = check else {
        return Ok(false);
    };
    let (name, fitness) = (c.engine.name(), ck.settings.fitness);
    let mut added = false;
    if ck.settings.seed_gait && ck.hand_tuned_check.is_none() {
        added = true;
        ck.hand_tuned_check = Some(
            gait_summary(c.evaluator, fitness, hand)
                .with_context(|| format!("simulating the hand-tuned gait on {name}"))?,
        );
    }
    for r in ck.finished.iter_mut() {
        if r.best_check.is_none()
            && let Some(x) = best_vector(r)
        {
            added = true;
            r.best_check = Some(
                gait_summary(c.evaluator, fitness, &x)
                    .with_context(|| format!("re-simulating a best gait on {name}"))?,
            );
        }
    }
    Ok(added)
}

/// The session's clock, continued from the checkpoint (a checkpoint from before the estimator existed gives
/// its runs' wall times and starts the estimate afresh), and the generations done before.
fn session_clock(ck: &mut Checkpoint) -> (EtaEstimator, u64) {
    let s = &ck.settings;
    let total: u64 = s
        .methods
        .iter()
        .map(|&m| (s.runs * s.generations_of(m)) as u64)
        .sum();
    let done_before = ck
        .finished
        .iter()
        .map(|r| s.generations_of(r.method) as u64)
        .sum::<u64>()
        + ck.current
            .iter()
            .map(|c| c.state.completed_generations() as u64)
            .sum::<u64>();
    let generations = s.generations_of(s.methods[0]) as u64;
    let mut eta = ck.progress.take().unwrap_or_else(|| {
        let mut e = EtaEstimator::new(total, generations);
        e.done_generations = done_before;
        let runs_wall: f64 = ck.finished.iter().map(|r| r.wall_time()).sum::<f64>()
            + ck.current.iter().map(|c| c.elapsed_s).sum::<f64>();
        e.add_time(runs_wall, 0.0);
        e
    });
    eta.set_total_generations(total);
    (eta, done_before)
}

/// The progress bar of `total` generations, `done` of them done (hidden unless `shown`).
fn progress_bar(shown: bool, total: u64, done: u64) -> ProgressBar {
    let pb = if shown {
        ProgressBar::new(total)
    } else {
        ProgressBar::hidden()
    };
    pb.set_style(
        ProgressStyle::with_template("[{bar:25}] {pos}/{len} generations | {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    pb.set_position(done);
    pb
}

/// What the run threads of a session share.
struct Shared<'a> {
    dir: &'a Path,
    settings: Settings,
    problem: GaitProblem,
    /// The hand-tuned gait (the FMU's start values), seeded into every run's first population.
    hand: Vec<f64>,
    ev: &'a dyn GaitEvaluator,
    /// The second engine every run's best gait is re-simulated on.
    check: Option<&'a Check<'a>>,
    ck: Mutex<Checkpoint>,
    /// The runs still to start, in the session's order.
    todo: Mutex<VecDeque<(Method, usize)>>,
    /// Generations started in this invocation (for `halt_after`).
    started: AtomicUsize,
    /// Set when a run halts or fails: the others stop at their next generation.
    stop: AtomicBool,
    /// Rewrite generations.csv after every generation (one run at a time, as the files were always written).
    csv_every_generation: bool,
    /// `checkpoint.json` exists (a run file alone is not a checkpoint).
    main_saved: AtomicBool,
    pb: ProgressBar,
    serial: Mutex<SerialTime>,
    clock: Mutex<Clock>,
    ctl: &'a RunControl,
}

/// The session's clock: the ETA estimator, fed by every run's generations with the wall time and the
/// simulated time of the whole session since the last one (several runs may be in progress at once).
struct Clock {
    eta: EtaEstimator,
    tick: Instant,
    simulated: f64,
}

impl Clock {
    fn record_generation(&mut self, ev: &dyn GaitEvaluator) {
        let now = Instant::now();
        let simulated = ev.tally().simulated_s;
        self.eta
            .record_generation((now - self.tick).as_secs_f64(), simulated - self.simulated);
        self.tick = now;
        self.simulated = simulated;
    }

    fn add_time_since_tick(&mut self, ev: &dyn GaitEvaluator) {
        let now = Instant::now();
        let simulated = ev.tally().simulated_s;
        self.eta
            .add_time((now - self.tick).as_secs_f64(), simulated - self.simulated);
        self.tick = now;
        self.simulated = simulated;
    }
}

/// Runs `save` while holding [`RunControl::saved`], then records what the checkpoint `ck` holds.
fn save_described(
    ctl: &RunControl,
    ck: &Checkpoint,
    save: impl FnOnce() -> Result<()>,
) -> Result<()> {
    let held = ctl.saved.as_ref().map(|m| m.lock());
    save()?;
    if let Some(Ok(mut text)) = held {
        *text = ck.describe();
    }
    Ok(())
}

/// Rank 0's own work between evaluations, summed over the generations of this invocation.
#[derive(Default)]
struct SerialTime {
    generations: u64,
    /// In the GA: breeding, constraints, survival, statistics.
    ga_s: f64,
    /// Writing the run's checkpoint file (and generations.csv when one run is in progress).
    files_s: f64,
}

/// The session's evaluator, timing the evaluations of one run.
struct Timed<'a> {
    inner: &'a dyn Evaluator,
    nanos: AtomicU64,
}

impl Evaluator for Timed<'_> {
    fn evaluate(&self, batch: &[Vec<f64>]) -> Vec<Result<f64, EvalError>> {
        let t0 = Instant::now();
        let out = self.inner.evaluate(batch);
        self.nanos
            .fetch_add(t0.elapsed().as_nanos() as u64, Ordering::Relaxed);
        out
    }
}

/// How a run thread ended.
enum RunEnd {
    Finished,
    Halted,
}

/// One thread of a session: takes the next run not started, runs it to the end, and so on.
fn run_thread(sh: &Shared) -> Result<RunEnd> {
    loop {
        if sh.stop.load(Ordering::SeqCst) {
            return Ok(RunEnd::Halted);
        }
        let Some((method, run)) = sh.todo.lock().expect("not poisoned").pop_front() else {
            return Ok(RunEnd::Finished);
        };
        match run_one(sh, method, run) {
            Ok(RunEnd::Finished) => {}
            other => {
                sh.stop.store(true, Ordering::SeqCst);
                return other;
            }
        }
    }
}

/// Runs (or continues) one run of the session, generation by generation (step, record, save), and
/// finishes it.
fn run_one(sh: &Shared, method: Method, run: usize) -> Result<RunEnd> {
    let scored = Scored::new(sh.ev, sh.settings.fitness);
    let timed = Timed {
        inner: &scored,
        nanos: AtomicU64::new(0),
    };
    let mut r = sh.start(method, run, &timed)?;
    while !r.optimizer.is_done() {
        if sh.should_halt() {
            return Ok(RunEnd::Halted);
        }
        let step = r.step(sh, &timed)?;
        sh.record(&mut r, &step);
        sh.save(&r, &step)?;
    }
    sh.finish(r)?;
    Ok(RunEnd::Finished)
}

/// A run in progress in its thread.
struct Run<'a> {
    method: Method,
    run: usize,
    optimizer: Stepper<'a, Timed<'a>>,
    rows: Vec<GenerationRow>,
    /// Wall time of this run so far (s), across resumes.
    elapsed: f64,
}

/// What one generation of a run did.
struct Step {
    stats: GenerationStats,
    /// Wall time of the generation (s), and the part of it spent in evaluations.
    wall_s: f64,
    eval_s: f64,
    /// Simulations (and falls among them) of the session meanwhile (with several runs in progress, every
    /// run's; display only).
    simulations: u64,
    falls: u64,
}

impl<'a> Run<'a> {
    /// Steps the GA one generation and measures it.
    fn step(&mut self, sh: &Shared, timed: &Timed) -> Result<Step> {
        let t0 = Instant::now();
        let before = sh.ev.tally();
        let stats = self.optimizer.next_generation()?;
        let wall_s = t0.elapsed().as_secs_f64();
        let eval_s = timed.nanos.swap(0, Ordering::Relaxed) as f64 * 1e-9;
        self.elapsed += wall_s;
        let after = sh.ev.tally();
        Ok(Step {
            stats,
            wall_s,
            eval_s,
            simulations: after.simulations - before.simulations,
            falls: after.falls - before.falls,
        })
    }

    /// The run as its checkpoint file holds it.
    fn current(&self) -> CurrentRun {
        CurrentRun {
            method: self.method,
            run: self.run,
            state: self.optimizer.state(),
            rows: self.rows.clone(),
            elapsed_s: self.elapsed,
        }
    }
}

impl<'a> Shared<'a> {
    /// Whether the run loop must stop before the next generation: a stop (Ctrl-C, another run that halted
    /// or failed) or `--halt-after`'s count reached.
    fn should_halt(&self) -> bool {
        if self.stop.load(Ordering::SeqCst) || self.ctl.stop_requested() {
            return true;
        }
        self.ctl
            .halt_after
            .is_some_and(|h| self.started.fetch_add(1, Ordering::SeqCst) >= h)
    }

    /// The run `method`, `run`: resumed from the checkpoint, or new (seeded with the hand-tuned gait if
    /// the session says so).
    fn start<'r>(&'r self, method: Method, run: usize, timed: &'r Timed<'r>) -> Result<Run<'r>> {
        let resumed = {
            let ck = self.ck.lock().expect("not poisoned");
            ck.current
                .iter()
                .find(|c| c.method == method && c.run == run)
                .cloned()
        };
        let (start, rows, elapsed) = match resumed {
            Some(c) => (Start::Resumed(c.state), c.rows, c.elapsed_s),
            None => (
                Start::New(self.settings.seed_gait.then_some(self.hand.as_slice())),
                vec![],
                0.0,
            ),
        };
        let optimizer = Stepper::start(&self.settings, method, run, &self.problem, timed, start)?;
        Ok(Run {
            method,
            run,
            optimizer,
            rows,
            elapsed,
        })
    }

    /// Records a generation: its row of generations.csv, its warnings and its progress line.
    fn record(&self, r: &mut Run, step: &Step) {
        let s = &self.settings;
        let st = &step.stats;
        let values = r.optimizer.population_values();
        let msg = {
            let mut clock = self.clock.lock().expect("not poisoned");
            clock.record_generation(self.ev);
            progress_line(&ProgressLine {
                method: r.method.name(),
                run: r.run + 1,
                runs: s.runs,
                generation: st.generation,
                generations: s.generations_of(r.method),
                best_of_run: st.best_so_far,
                median: median(&values),
                fallen: (step.simulations > 0).then(|| step.falls as f64 / step.simulations as f64),
                feasible: st.feasible_share,
                simulations_per_s: step.simulations as f64 / step.wall_s.max(1e-9),
                eta: &clock.eta,
            })
        };
        for f in st.failures.iter().take(3) {
            self.pb
                .suspend(|| eprintln!("warning: evaluation failed: {}", f.message));
        }
        if self.pb.is_hidden() {
            eprintln!("{msg}");
        }
        self.pb.set_message(msg);
        self.pb.inc(1);
        r.rows.push(GenerationRow {
            run: r.run,
            method: r.method,
            generation: st.generation,
            best: st.best,
            mean: st.mean,
            worst: st.worst,
            feasible_share: st.feasible_share,
            simulations: st.evaluations_so_far,
            wall_time_s: r.elapsed,
        });
    }

    /// Saves a generation: the run's checkpoint file (and `checkpoint.json` if it does not exist yet), the
    /// run in the shared checkpoint, `generations.csv` when one run is in progress; and adds the serial
    /// time it took.
    fn save(&self, r: &Run, step: &Step) -> Result<()> {
        let current = r.current();
        let t_files = Instant::now();
        let mut ck = self.ck.lock().expect("not poisoned");
        // Held while saving, so a Ctrl-C handler that reads the description sees what is on disk.
        let saved = self.ctl.saved.as_ref().map(|m| m.lock());
        // This run's own file: no other run waits for the write (only for the lock to update the list).
        save_run(self.dir, &current)?;
        if !self.main_saved.swap(true, Ordering::SeqCst) {
            ck.save_main(self.dir)?;
        }
        match ck
            .current
            .iter_mut()
            .find(|c| c.method == r.method && c.run == r.run)
        {
            Some(c) => *c = current,
            None => {
                ck.current.push(current);
                ck.sort();
            }
        }
        if self.csv_every_generation {
            report::write_generations_csv(&self.dir.join("generations.csv"), &ck.all_runs())?;
        }
        if let Some(Ok(mut text)) = saved {
            *text = ck.describe();
        }
        drop(ck);
        let mut serial = self.serial.lock().expect("not poisoned");
        serial.generations += 1;
        serial.ga_s += (step.wall_s - step.eval_s).max(0.0);
        serial.files_s += t_files.elapsed().as_secs_f64();
        Ok(())
    }

    /// Finishes a run: its best gait re-simulated (on the check engine too), the run moved to the finished
    /// ones, and the checkpoint and every result file written while the save lock is held.
    fn finish(&self, r: Run) -> Result<()> {
        let fitness = self.settings.fitness;
        let (best_params, best, best_check) = match &r.optimizer.best() {
            Some(ind) => (
                Some(
                    PARAMETERS
                        .iter()
                        .map(|n| n.to_string())
                        .zip(ind.x.iter().copied())
                        .collect(),
                ),
                Some(
                    gait_summary(self.ev, fitness, &ind.x)
                        .context("re-simulating the best gait")?,
                ),
                match self.check {
                    Some(c) => {
                        Some(gait_summary(c.evaluator, fitness, &ind.x).with_context(|| {
                            format!("re-simulating the best gait on {}", c.engine.name())
                        })?)
                    }
                    None => None,
                },
            ),
            None => (None, None, None),
        };
        let (method, run) = (r.method, r.run);
        let mut ck = self.ck.lock().expect("not poisoned");
        ck.current.retain(|c| !(c.method == method && c.run == run));
        ck.finished.push(RunSummary {
            run,
            method,
            rows: r.rows,
            best_params,
            best,
            best_check,
        });
        ck.sort();
        {
            let mut clock = self.clock.lock().expect("not poisoned");
            clock.add_time_since_tick(self.ev);
            ck.progress = Some(clock.eta.clone());
        }
        // The result files too while the save lock is held, so an immediate stop never leaves one half written.
        save_described(self.ctl, &ck, || {
            ck.save_main(self.dir)?;
            write_results(self.dir, &ck, self.ev, self.check).map(|_| ())
        })?;
        // Finished runs live in checkpoint.json; a run file left behind by a kill here is ignored on resume.
        let _ = fs::remove_file(run_file(self.dir, method, run));
        Ok(())
    }

    /// Ends the session after its run threads: halted, saves the checkpoint and generations.csv; else
    /// reports the serial work and, when nothing was left to run (a finished session resumed), rewrites the
    /// result files. Returns false when halted.
    fn end(self, halted: bool, threads: usize, nothing_to_do: bool) -> Result<bool> {
        let mut ck = self.ck.into_inner().expect("not poisoned");
        ck.progress = Some(self.clock.into_inner().expect("not poisoned").eta);
        if halted {
            save_described(self.ctl, &ck, || ck.save_main(self.dir))?;
            self.pb.abandon();
            report::write_generations_csv(&self.dir.join("generations.csv"), &ck.all_runs())?;
            return Ok(false);
        }
        self.pb.finish_and_clear();
        let serial = self.serial.lock().expect("not poisoned");
        if serial.generations > 0 {
            let n = serial.generations as f64;
            eprintln!(
                "serial work per generation: {:.2} ms in the GA, {:.2} ms writing the checkpoint (mean of {} generations, {} run(s) at once)",
                1e3 * serial.ga_s / n,
                1e3 * serial.files_s / n,
                serial.generations,
                threads
            );
        }
        if nothing_to_do {
            // Resuming a finished session: nothing ran, so (re)write the files from the checkpoint.
            write_results(self.dir, &ck, self.ev, self.check)?;
        }
        Ok(true)
    }
}
