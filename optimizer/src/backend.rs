//! What a session needs from whatever evaluates gaits: the GA's [`Evaluator`] plus the parameters'
//! specs, single simulations (the hand-tuned gait, each run's best), counters and the best-result files.
//! Implemented by the in-process [`GaitEvaluator`] (`--fmu`) and by the SSP system's
//! [`SspEvaluator`](crate::ssp_eval::SspEvaluator) (`--ssp`).

use std::path::Path;

use anyhow::Result;
use sim::master::ParameterSpec;
use sim::metrics::GaitMetrics;

use crate::evaluate::GaitEvaluator;
use crate::ga::Evaluator;
use crate::gait::Fitness;
use crate::ssp_eval::SspEvaluator;

/// A gait evaluator a session can run (see the module docs).
pub trait GaitBackend: Evaluator {
    /// The 7 parameters' declared ranges and start values, in chromosome order.
    fn parameter_specs(&self) -> &[ParameterSpec];
    /// Simulates one chromosome.
    fn simulate(&self, x: &[f64]) -> Result<GaitMetrics>;
    /// The fitness settings.
    fn fitness(&self) -> &Fitness;
    /// Simulated seconds per evaluation.
    fn duration(&self) -> f64;
    /// Evaluation threads.
    fn threads(&self) -> usize;
    /// Simulations run so far.
    fn simulations(&self) -> u64;
    /// Simulations so far whose robot fell.
    fn falls(&self) -> u64;
    /// Simulated time run so far (s), summed over the simulations (a fall ends one early).
    fn simulated_seconds(&self) -> f64;
    /// Writes the files carrying the best parameters into `dir` (`best.fmu`; with an SSP also `best.ssp`).
    fn write_best(&self, dir: &Path, params: &[(String, f64)], note: &str) -> Result<()>;
}

impl GaitBackend for GaitEvaluator {
    fn parameter_specs(&self) -> &[ParameterSpec] {
        GaitEvaluator::parameter_specs(self)
    }
    fn simulate(&self, x: &[f64]) -> Result<GaitMetrics> {
        GaitEvaluator::simulate(self, x)
    }
    fn fitness(&self) -> &Fitness {
        GaitEvaluator::fitness(self)
    }
    fn duration(&self) -> f64 {
        self.master_config().duration
    }
    fn threads(&self) -> usize {
        GaitEvaluator::threads(self)
    }
    fn simulations(&self) -> u64 {
        GaitEvaluator::simulations(self)
    }
    fn falls(&self) -> u64 {
        GaitEvaluator::falls(self)
    }
    fn simulated_seconds(&self) -> f64 {
        GaitEvaluator::simulated_seconds(self)
    }
    fn write_best(&self, dir: &Path, params: &[(String, f64)], note: &str) -> Result<()> {
        crate::best_fmu::write_best_fmu(
            self.fmu().archive_path(),
            &dir.join("best.fmu"),
            params,
            note,
        )
    }
}

impl GaitBackend for SspEvaluator {
    fn parameter_specs(&self) -> &[ParameterSpec] {
        SspEvaluator::parameter_specs(self)
    }
    fn simulate(&self, x: &[f64]) -> Result<GaitMetrics> {
        SspEvaluator::simulate(self, x)
    }
    fn fitness(&self) -> &Fitness {
        SspEvaluator::fitness(self)
    }
    fn duration(&self) -> f64 {
        SspEvaluator::duration(self)
    }
    fn threads(&self) -> usize {
        SspEvaluator::threads(self)
    }
    fn simulations(&self) -> u64 {
        SspEvaluator::simulations(self)
    }
    fn falls(&self) -> u64 {
        SspEvaluator::falls(self)
    }
    fn simulated_seconds(&self) -> f64 {
        SspEvaluator::simulated_seconds(self)
    }
    fn write_best(&self, dir: &Path, params: &[(String, f64)], note: &str) -> Result<()> {
        SspEvaluator::write_best(self, dir, params, note)
    }
}
