//! The GA's evaluator for gaits: chromosomes in, fitness out, through the co-simulation master.
//!
//! Chromosomes are evaluated in parallel on a rayon pool; each worker owns one FMU instance and one plant
//! (a [`CoSimulation`]) taken from a pool, so no URDF is re-read and no FMU re-instantiated per evaluation.
//! Every evaluation resets both, so the result of a chromosome does not depend on which worker ran it, nor
//! on the number of threads.

use std::path::Path;
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{Context, Result, bail};
use rayon::prelude::*;
use sim::fmi::Fmu;
use sim::master::{CoSimulation, MasterConfig, MasterError, ParameterSpec, real_parameters};
use sim::metrics::GaitMetrics;
use sim::plant::{Plant, PlantConfig};

use crate::ga::{EvalError, Evaluator};
use crate::gait::{Fitness, FitnessInputs, PARAMETERS};

/// Evaluates gaits of one CPG FMU on the ERS-7 plant.
pub struct GaitEvaluator {
    fmu: Arc<Fmu>,
    plant: PlantConfig,
    master: MasterConfig,
    fitness: Fitness,
    /// Value references of [`PARAMETERS`], in chromosome order.
    vrs: Vec<u32>,
    /// The FMU's declared ranges of [`PARAMETERS`].
    specs: Vec<ParameterSpec>,
    /// Extra parameter values set before every evaluation (`--set`).
    fixed: Vec<(u32, f64)>,
    pool: rayon::ThreadPool,
    workers: Mutex<Vec<CoSimulation>>,
    simulations: AtomicU64,
    /// Simulations whose robot fell.
    falls: AtomicU64,
    /// Simulated plant time run so far (us): a fall ends a simulation early.
    simulated_us: AtomicU64,
}

impl GaitEvaluator {
    /// Opens the FMU and checks it has the 7 CPG parameters and the joint outputs. `threads = 0` uses every
    /// core.
    pub fn new(
        fmu_path: &Path,
        plant: PlantConfig,
        master: MasterConfig,
        fitness: Fitness,
        threads: usize,
    ) -> Result<GaitEvaluator> {
        let fmu = Fmu::open(fmu_path).with_context(|| format!("opening {}", fmu_path.display()))?;
        let all = real_parameters(fmu.model_description());
        let mut specs = vec![];
        let mut missing = vec![];
        for name in PARAMETERS {
            match all.iter().find(|s| s.name == name) {
                Some(s) => specs.push(s.clone()),
                None => missing.push(name),
            }
        }
        if !missing.is_empty() {
            bail!(
                "{} is not a CPG FMU for this optimizer: it lacks the parameter(s) {} (it needs {})",
                fmu_path.display(),
                missing.join(", "),
                PARAMETERS.join(", ")
            );
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .context("starting the evaluation threads")?;
        let ev = GaitEvaluator {
            vrs: specs.iter().map(|s| s.vr).collect(),
            specs,
            fmu,
            plant,
            master,
            fitness,
            fixed: vec![],
            pool,
            workers: Mutex::new(vec![]),
            simulations: AtomicU64::new(0),
            falls: AtomicU64::new(0),
            simulated_us: AtomicU64::new(0),
        };
        // Fail now, not in a worker thread, if the FMU or the plant cannot be set up.
        let first = ev.new_worker()?;
        ev.workers.lock().expect("not poisoned").push(first);
        Ok(ev)
    }

    /// Sets parameters (value reference, value) applied before every evaluation, before the chromosome's.
    pub fn with_fixed(mut self, fixed: Vec<(u32, f64)>) -> Self {
        self.fixed = fixed;
        self
    }

    /// The FMU.
    pub fn fmu(&self) -> &Arc<Fmu> {
        &self.fmu
    }

    /// The FMU's declared ranges of the 7 parameters, in chromosome order.
    pub fn parameter_specs(&self) -> &[ParameterSpec] {
        &self.specs
    }

    /// Number of threads.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Simulations run so far.
    pub fn simulations(&self) -> u64 {
        self.simulations.load(Ordering::Relaxed)
    }

    /// Simulations so far whose robot fell.
    pub fn falls(&self) -> u64 {
        self.falls.load(Ordering::Relaxed)
    }

    /// Simulated plant time run so far (s), summed over the simulations (a fall ends one early).
    pub fn simulated_seconds(&self) -> f64 {
        self.simulated_us.load(Ordering::Relaxed) as f64 * 1e-6
    }

    /// The plant settings.
    pub fn plant_config(&self) -> &PlantConfig {
        &self.plant
    }

    /// The fitness settings.
    pub fn fitness(&self) -> &Fitness {
        &self.fitness
    }

    /// Settings of each evaluation.
    pub fn master_config(&self) -> &MasterConfig {
        &self.master
    }

    fn new_worker(&self) -> Result<CoSimulation> {
        let plant = Plant::new(self.plant.clone()).context("building the ERS-7 plant")?;
        let n = self.simulations.load(Ordering::Relaxed);
        let name = format!(
            "cpg-worker-{}-{n}",
            rayon::current_thread_index().unwrap_or(0)
        );
        Ok(CoSimulation::new(&self.fmu, plant, self.master, &name)?)
    }

    fn params_of(&self, x: &[f64]) -> Vec<(u32, f64)> {
        let mut p = self.fixed.clone();
        p.extend(self.vrs.iter().copied().zip(x.iter().copied()));
        p
    }

    /// Simulates one chromosome (in [`PARAMETERS`] order) on a pooled worker.
    pub fn simulate(&self, x: &[f64]) -> Result<GaitMetrics> {
        self.with_worker(|w| w.evaluate(&self.params_of(x)))
    }

    /// Simulates one chromosome, calling `observer` every step (for a trajectory file).
    pub fn simulate_observed(
        &self,
        x: &[f64],
        observer: &mut dyn FnMut(&sim::master::Frame),
    ) -> Result<GaitMetrics> {
        self.with_worker(|w| w.evaluate_observed(&self.params_of(x), observer))
    }

    fn with_worker(
        &self,
        f: impl FnOnce(&mut CoSimulation) -> Result<GaitMetrics, MasterError>,
    ) -> Result<GaitMetrics> {
        let taken = self.workers.lock().expect("not poisoned").pop();
        let mut worker = match taken {
            Some(w) => w,
            None => self.new_worker()?,
        };
        self.simulations.fetch_add(1, Ordering::Relaxed);
        let result = f(&mut worker);
        if let Ok(m) = &result {
            if m.fall.is_some() {
                self.falls.fetch_add(1, Ordering::Relaxed);
            }
            let run = simulated_time(m, self.master.duration);
            self.simulated_us
                .fetch_add((run * 1e6).round() as u64, Ordering::Relaxed);
        }
        // A worker whose FMU failed is still reusable: the next evaluation resets it.
        self.workers.lock().expect("not poisoned").push(worker);
        Ok(result?)
    }

    /// The fitness of measured metrics.
    pub fn fitness_of(&self, m: &GaitMetrics) -> f64 {
        self.fitness.of(&fitness_inputs(m, self.master.duration))
    }
}

/// The simulated time a simulation actually ran (s): until its fall, or the whole `duration`.
pub fn simulated_time(m: &GaitMetrics, duration: f64) -> f64 {
    m.fall.map_or(duration, |f| f.time.min(duration))
}

/// The fitness function's view of the metrics.
pub fn fitness_inputs(m: &GaitMetrics, duration: f64) -> FitnessInputs {
    FitnessInputs {
        velocity: m.velocity,
        vibration: m.vibration,
        wsm: m.wsm_mean,
        fell: m.fall.map(|f| (1.0 - f.time / duration).clamp(0.0, 1.0)),
        static_margin: Some(m.static_margin_mean).filter(|s| s.is_finite()),
    }
}

impl Evaluator for GaitEvaluator {
    fn evaluate(&self, batch: &[Vec<f64>]) -> Vec<Result<f64, EvalError>> {
        self.pool.install(|| {
            batch
                .par_iter()
                .map(|x| {
                    // A panic in one simulation (a bug in the plant, say) fails that chromosome, not the run.
                    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.simulate(x)));
                    match run {
                        Ok(r) => r
                            .map(|m| self.fitness_of(&m))
                            .map_err(|e| EvalError::new(format!("{e:#}"))),
                        Err(p) => Err(EvalError::new(format!(
                            "internal error: the simulation of {x:?} panicked ({}); please report this bug",
                            p.downcast_ref::<&str>()
                                .map(|s| s.to_string())
                                .or_else(|| p.downcast_ref::<String>().cloned())
                                .unwrap_or_default()
                        ))),
                    }
                })
                .collect()
        })
    }
}
