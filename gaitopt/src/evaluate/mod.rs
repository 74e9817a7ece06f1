//! Evaluating gaits: chromosomes in, metrics out, through a co-simulation of the CPG and the plant.
//!
//! One trait, [`GaitEvaluator`], is what every back end is: "simulate these chromosomes, simulate this
//! one, count what was simulated". The back ends:
//! - [`CoSimEvaluator`] (`local.rs`): this process's threads, one FMU instance and plant per worker
//!   (`--fmu`); the only one whose frames can be observed ([`GaitEvaluator::simulate_observed`], for
//!   trajectory files and replay pages);
//! - [`IsolatedEvaluator`] (`isolate.rs`, `--isolate`): the same co-simulation in child processes, so a
//!   crashing or hanging FMU fails one chromosome;
//! - [`SspEvaluator`] (`ssp.rs`, `--ssp`): an SSP system of the CPG FMU and a plant FMU;
//! - `mpi::MpiEvaluator` (`mpi.rs`, cargo feature `mpi`, `--mpi`): the threads of every MPI rank, fed by
//!   rank 0.
//!
//! What they share lives once: the thread pool and the counts ([`pool`]), and the fitness, which no back
//! end computes: [`Scored`] turns a back end's metrics into the GA's [`evo::Evaluator`] with the session's
//! [`Fitness`]. Every back end gives every chromosome the same metrics (an evaluation resets the FMU and
//! the plant), so a result does not depend on which worker, thread, process or rank ran it.
//!
//! [`EvalSetup`] (`setup.rs`) is the value every command and every MPI rank builds its back end from.
//!
//! Where later work goes: a multi-objective optimizer reads the same [`GaitMetrics`] (velocity, vibration,
//! stability margins) through an adapter beside [`Scored`]; a list of scenarios (terrains) is one back end
//! per scenario, or scenario-aware tasks in [`GaitEvaluator::simulate_batch`]; a new back end implements
//! [`GaitEvaluator`] and gets a case in [`EvalSetup::build`].

mod duration;
pub mod isolate;
mod local;
mod metrics_codec;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod pool;
mod setup;
mod ssp;

use std::path::PathBuf;

use anyhow::{Result, bail};
use cosim::{Frame, ParameterSpec};
use evo::{EvalError, Evaluator};
use plant::metrics::GaitMetrics;
use plant::model::RobotSpec;

use crate::gait::Fitness;

pub use duration::{
    DEFAULT_DURATION, DurationSource, check_duration, choose_duration, system_duration,
};
pub use isolate::IsolatedEvaluator;
pub use local::{CoSimEvaluator, GaitCommands, Locomotion};
pub use pool::{SimulationCounts, Tally, simulate_caught, simulated_time};
pub use setup::EvalSetup;
pub use ssp::{SspEvaluator, SspSetup};

/// A gait evaluation back end (see the module docs): simulates chromosomes (the CPG parameters in
/// [`crate::gait::PARAMETERS`] order) into their metrics and counts what it simulated.
pub trait GaitEvaluator: Send + Sync {
    /// The parameters' declared ranges and start values, in chromosome order.
    fn parameter_specs(&self) -> &[ParameterSpec];
    /// Simulated seconds per evaluation.
    fn duration(&self) -> f64;
    /// Simulates one chromosome on the calling thread (counted in [`GaitEvaluator::tally`]).
    fn simulate(&self, x: &[f64]) -> Result<GaitMetrics>;
    /// Simulates every chromosome of `batch` on this back end's workers: one result per chromosome, in
    /// order; a failed or panicking simulation fails only its chromosome.
    fn simulate_batch(&self, batch: &[Vec<f64>]) -> Vec<Result<GaitMetrics, EvalError>>;
    /// Evaluations that can run at once (worker threads of every process).
    fn workers(&self) -> usize;
    /// What has been simulated so far by all workers (re-simulations for reports are not counted).
    fn tally(&self) -> Tally;
    /// How the work is spread, for the log and `summary.md`: "2 thread(s)" (the default, from
    /// [`GaitEvaluator::workers`]), "3 MPI rank(s), 4 worker thread(s)".
    fn describe(&self) -> String {
        format!("{} thread(s)", self.workers())
    }
    /// The files the chromosomes are parameters of (what `best.fmu` and `best.ssp` are made from).
    fn model(&self) -> GaitModel;
    /// What this back end's frames show, if they can be observed (see
    /// [`GaitEvaluator::simulate_observed`]); `None` for an SSP system (its plant is an FMU without link
    /// poses) and `--isolate` (the frames are in another process).
    fn scene(&self) -> Option<Scene> {
        None
    }
    /// Simulates one chromosome on the calling thread, calling `observer` with every co-simulation frame
    /// (for a trajectory file or a replay page); not counted in [`GaitEvaluator::tally`]. An error if this
    /// back end has no [`GaitEvaluator::scene`].
    fn simulate_observed(
        &self,
        x: &[f64],
        observer: &mut dyn FnMut(&Frame),
    ) -> Result<GaitMetrics> {
        let _ = (x, observer);
        bail!(
            "a trajectory or a replay page needs the frames of the in-process co-simulation (--fmu without \
             --isolate): these simulations run in another process or through an SSP system's plant FMU"
        )
    }
}

/// What the frames of a back end show (see [`GaitEvaluator::scene`]): the robot, the plant's time step and
/// the parameters' units.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The checked robot description of the plant.
    pub robot: RobotSpec,
    /// The plant's time step (s).
    pub dt: f64,
    /// The FMU's unit of each parameter, in chromosome order ("" where it declares none).
    pub units: Vec<String>,
    /// The names of the gaits the CPG reports in its `gait_active` output (none if it has no such output).
    pub gait_names: crate::report::gait_timeline::GaitNames,
}

/// The files a back end's chromosomes are parameters of.
#[derive(Debug, Clone, PartialEq)]
pub enum GaitModel {
    /// A CPG FMU (its archive) on the in-process plant.
    Fmu(PathBuf),
    /// An SSP system.
    Ssp {
        /// The `.ssp` file.
        ssp: PathBuf,
        /// The gait component's FMU as extracted from the system.
        gait_fmu: PathBuf,
        /// That FMU's path inside the system (the SSD's `source`, without a leading `./`).
        gait_source: String,
        /// The gait component's name.
        gait_component: String,
    },
}

/// The GA's evaluator: a back end's metrics scored by a [`Fitness`] (lower is better). The fitness of a
/// gait is computed here and nowhere else.
#[derive(Clone, Copy)]
pub struct Scored<'a> {
    /// The back end.
    pub evaluator: &'a dyn GaitEvaluator,
    /// The fitness weights.
    pub fitness: Fitness,
}

impl<'a> Scored<'a> {
    /// `evaluator`'s metrics scored by `fitness`.
    pub fn new(evaluator: &'a dyn GaitEvaluator, fitness: Fitness) -> Scored<'a> {
        Scored { evaluator, fitness }
    }

    /// The fitness of metrics measured by this evaluator.
    pub fn score(&self, m: &GaitMetrics) -> f64 {
        self.fitness.of_metrics(m, self.evaluator.duration())
    }

    /// Simulates one chromosome on the calling thread: its metrics and their fitness.
    pub fn simulate(&self, x: &[f64]) -> Result<(GaitMetrics, f64)> {
        let m = self.evaluator.simulate(x)?;
        Ok((m, self.score(&m)))
    }
}

impl Evaluator for Scored<'_> {
    fn evaluate(&self, batch: &[Vec<f64>]) -> Vec<Result<f64, EvalError>> {
        self.evaluator
            .simulate_batch(batch)
            .into_iter()
            .map(|r| r.map(|m| self.score(&m)))
            .collect()
    }
}
