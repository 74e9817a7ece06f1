//! What the back ends of this process share: the evaluation threads and the counts ([`WorkerPool`]), the
//! reusable simulation instances ([`Instances`]), and one simulation caught so that it fails only its
//! chromosome ([`simulate_caught`]).

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{Context, Result};
use evo::EvalError;
use plant::metrics::GaitMetrics;
use rayon::prelude::*;

use super::GaitEvaluator;

/// The evaluation threads of a back end (a rayon pool) and what they simulated.
pub struct WorkerPool {
    threads: rayon::ThreadPool,
    counts: SimulationCounts,
}

impl WorkerPool {
    /// `threads` evaluation threads (0 = one per core).
    pub fn new(threads: usize) -> Result<WorkerPool> {
        let threads = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .context("starting the evaluation threads")?;
        Ok(WorkerPool {
            threads,
            counts: SimulationCounts::default(),
        })
    }

    /// Number of threads.
    pub fn threads(&self) -> usize {
        self.threads.current_num_threads()
    }

    /// What has been simulated so far.
    pub fn counts(&self) -> &SimulationCounts {
        &self.counts
    }

    /// Simulates every chromosome of `batch` with `ev` on these threads (see [`simulate_caught`]).
    pub fn simulate_batch(
        &self,
        ev: &dyn GaitEvaluator,
        batch: &[Vec<f64>],
    ) -> Vec<Result<GaitMetrics, EvalError>> {
        self.threads
            .install(|| batch.par_iter().map(|x| simulate_caught(ev, x)).collect())
    }

    /// Runs `simulation` of `duration` seconds; with `count`, counts it (started, and its fall and time if
    /// it succeeds).
    pub fn counted<E>(
        &self,
        count: bool,
        duration: f64,
        simulation: impl FnOnce() -> Result<GaitMetrics, E>,
    ) -> Result<GaitMetrics, E> {
        if count {
            self.counts.started();
        }
        let result = simulation();
        if let (true, Ok(m)) = (count, &result) {
            self.counts.finished(m, duration);
        }
        result
    }
}

/// Simulation instances (an FMU instance and a plant, or a whole SSP system) kept for reuse, so no URDF
/// is re-read and no FMU re-instantiated per evaluation: each evaluation takes one and puts it back.
pub struct Instances<W> {
    idle: Mutex<Vec<W>>,
}

impl<W> Default for Instances<W> {
    fn default() -> Self {
        Instances {
            idle: Mutex::new(vec![]),
        }
    }
}

impl<W> Instances<W> {
    /// An idle instance, or a new one from `make`.
    pub fn take_or(&self, make: impl FnOnce() -> Result<W>) -> Result<W> {
        let taken = self.idle.lock().expect("not poisoned").pop();
        match taken {
            Some(w) => Ok(w),
            None => make(),
        }
    }

    /// Puts an instance back for the next evaluation (one whose FMU failed too: the next evaluation
    /// resets it).
    pub fn put(&self, w: W) {
        self.idle.lock().expect("not poisoned").push(w);
    }

    /// Runs `f` on the most recently used idle instance, if there is one.
    pub fn with_last<R>(&self, f: impl FnOnce(&W) -> R) -> Option<R> {
        self.idle.lock().expect("not poisoned").last().map(f)
    }
}

/// Simulates `x` with `ev` on the calling thread (any thread: rayon's, or an MPI worker's). A failed or
/// panicking simulation (a bug in the plant, say) fails only this chromosome, not the run.
pub fn simulate_caught(ev: &dyn GaitEvaluator, x: &[f64]) -> Result<GaitMetrics, EvalError> {
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| ev.simulate(x)));
    match run {
        Ok(Ok(m)) => Ok(m),
        Ok(Err(e)) => Err(EvalError::new(format!("{e:#}"))),
        Err(p) => Err(EvalError::new(format!(
            "internal error: the simulation of {x:?} panicked ({}); please report this bug",
            p.downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default()
        ))),
    }
}

/// What a back end has simulated so far (see [`SimulationCounts`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Tally {
    /// Simulations started.
    pub simulations: u64,
    /// Simulations whose robot fell.
    pub falls: u64,
    /// Plant time simulated (s; a fall ends a simulation early).
    pub simulated_s: f64,
}

/// What a back end has simulated so far: simulations, falls and the plant time actually run (re-simulations
/// for reports are not counted).
#[derive(Debug, Default)]
pub struct SimulationCounts {
    simulations: AtomicU64,
    /// Simulations whose robot fell.
    falls: AtomicU64,
    /// Simulated time run so far (us): a fall ends a simulation early.
    simulated_us: AtomicU64,
}

impl SimulationCounts {
    /// Counts a simulation that starts.
    pub fn started(&self) {
        self.simulations.fetch_add(1, Ordering::Relaxed);
    }

    /// Counts what a finished simulation of `duration` seconds ran: its fall, and its time until then.
    pub fn finished(&self, m: &GaitMetrics, duration: f64) {
        if m.fall.is_some() {
            self.falls.fetch_add(1, Ordering::Relaxed);
        }
        let run = simulated_time(m, duration);
        self.simulated_us
            .fetch_add((run * 1e6).round() as u64, Ordering::Relaxed);
    }

    /// Counts a simulation that ran elsewhere (an MPI worker rank's) and has ended: `failed` if it gave no
    /// metrics, else its metrics of a `duration`-second evaluation.
    pub fn ran_elsewhere(&self, metrics: Option<&GaitMetrics>, duration: f64) {
        self.started();
        if let Some(m) = metrics {
            self.finished(m, duration);
        }
    }

    /// Simulations started so far.
    pub fn simulations(&self) -> u64 {
        self.simulations.load(Ordering::Relaxed)
    }

    /// The counts so far.
    pub fn tally(&self) -> Tally {
        Tally {
            simulations: self.simulations(),
            falls: self.falls.load(Ordering::Relaxed),
            simulated_s: self.simulated_us.load(Ordering::Relaxed) as f64 * 1e-6,
        }
    }
}

impl std::ops::Add for Tally {
    type Output = Tally;
    fn add(self, o: Tally) -> Tally {
        Tally {
            simulations: self.simulations + o.simulations,
            falls: self.falls + o.falls,
            simulated_s: self.simulated_s + o.simulated_s,
        }
    }
}

/// The simulated time a simulation actually ran (s): until its fall, or the whole `duration`.
pub fn simulated_time(m: &GaitMetrics, duration: f64) -> f64 {
    m.fall.map_or(duration, |f| f.time.min(duration))
}

#[cfg(test)]
mod tests {
    use super::*;
    use plant::metrics::{Fall, FallReason};

    fn metrics(fall_at: Option<f64>) -> GaitMetrics {
        GaitMetrics {
            duration: fall_at.unwrap_or(12.0),
            velocity: 0.05,
            vibration: 0.03,
            wsm_mean: 20.0,
            wsm_min: 10.0,
            static_margin_mean: 5.0,
            static_margin_min: -1.0,
            duty_factor: [0.75; 4],
            samples: 400,
            fall: fall_at.map(|time| Fall {
                reason: FallReason::Pitch(0.8),
                time,
            }),
        }
    }

    #[test]
    fn counts_and_tallies_add_up_here_and_elsewhere() {
        let pool = WorkerPool::new(1).unwrap();
        let ok = pool.counted(true, 12.0, || Ok::<_, ()>(metrics(None)));
        assert!(ok.is_ok());
        let fell = pool.counted(true, 12.0, || Ok::<_, ()>(metrics(Some(3.25))));
        assert!(fell.is_ok());
        // A failed simulation counts as started, with no fall and no time.
        assert!(
            pool.counted(true, 12.0, || Err::<GaitMetrics, _>(()))
                .is_err()
        );
        // A re-simulation for a report is not counted at all.
        assert!(
            pool.counted(false, 12.0, || Ok::<_, ()>(metrics(None)))
                .is_ok()
        );
        let here = pool.counts().tally();
        assert_eq!(
            here,
            Tally {
                simulations: 3,
                falls: 1,
                simulated_s: 15.25
            }
        );
        // An MPI worker rank's results: the same rules.
        let elsewhere = SimulationCounts::default();
        elsewhere.ran_elsewhere(Some(&metrics(Some(20.0))), 12.0);
        elsewhere.ran_elsewhere(None, 12.0);
        assert_eq!(
            elsewhere.tally(),
            Tally {
                simulations: 2,
                falls: 1,
                simulated_s: 12.0
            }
        );
        assert_eq!((here + elsewhere.tally()).simulations, 5);
        assert_eq!(simulated_time(&metrics(Some(3.25)), 12.0), 3.25);
    }
}
