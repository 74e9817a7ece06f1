//! The GA's evaluators for gaits: chromosomes in, fitness out, through the co-simulation master.
//!
//! The GA only ever sees an [`Evaluator`](crate::ga::Evaluator); a session also asks its evaluator how many
//! workers it has and how many simulations they ran ([`Workers`]). Two implementations:
//! - [`GaitEvaluator`] (`local.rs`): this process's threads, one FMU instance and plant per worker;
//! - `mpi::MpiEvaluator` (`mpi.rs`, cargo feature `mpi`): the threads of every MPI rank, fed by rank 0.
//!
//! Both give every chromosome the same result: an evaluation resets the FMU and the plant, so it does not
//! depend on which worker, thread or rank ran it.

mod local;
#[cfg(feature = "mpi")]
pub mod mpi;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use sim::master::{MasterConfig, resolve_parameters};
use sim::plant::PlantConfig;

pub use local::{Evaluated, GaitEvaluator, SimulationCounts, fitness_inputs, simulated_time};

use crate::ga::Evaluator;
use crate::gait::Fitness;
use crate::session::{PlantEngine, Settings, UrdfFile, gait_problem, urdf_source};

/// What a session evaluates its GA batches with: this process's threads or MPI ranks. The GA sees only
/// the [`Evaluator`] part.
pub trait Workers: Evaluator {
    /// Evaluations that can run at once (worker threads of every process).
    fn workers(&self) -> usize;
    /// Simulations run so far by all workers (on rank 0's own evaluator too: the hand-tuned gait and the
    /// re-simulation of each run's best).
    fn simulations(&self) -> u64;
    /// Simulations so far whose robot fell (all workers).
    fn falls(&self) -> u64;
    /// Plant time simulated so far (s, all workers; a fall ends a simulation early).
    fn simulated_seconds(&self) -> f64;
    /// How the work is spread, for the log and `summary.md`: "2 thread(s)", "3 MPI rank(s), 4 worker threads".
    fn describe(&self) -> String;
}

/// Everything a process needs to evaluate gaits of a session (rank 0 sends it to the other ranks).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalSetup {
    /// The CPG FMU.
    pub fmu: PathBuf,
    /// Simulated seconds per evaluation.
    pub duration: f64,
    /// FMU parameters set before every evaluation (`--set`).
    pub fixed: Vec<(String, f64)>,
    /// Plant with rigid abductors.
    pub rigid_abductors: bool,
    /// Plant with one multibody per leg.
    pub per_leg_multibodies: bool,
    /// Physics engine.
    pub engine: PlantEngine,
    /// The robot (`None`: the built-in ERS-7).
    pub urdf: Option<UrdfFile>,
    /// The fitness weights.
    pub fitness: Fitness,
}

impl EvalSetup {
    /// The evaluation settings of a session.
    pub fn of(s: &Settings) -> EvalSetup {
        EvalSetup {
            fmu: s.fmu.clone(),
            duration: s.duration,
            fixed: s.fixed.clone(),
            rigid_abductors: s.rigid_abductors,
            per_leg_multibodies: s.per_leg_multibodies,
            engine: s.engine,
            urdf: s.urdf.clone(),
            fitness: s.fitness,
        }
    }

    /// Opens the FMU and builds an evaluator with `threads` workers (0 = one per core). The robot is
    /// checked here, for the plant and for the gait constraints, so a bad `--urdf` is refused before
    /// anything runs.
    pub fn build(&self, threads: usize) -> Result<GaitEvaluator> {
        let fmu: &Path = &self.fmu;
        if !fmu.exists() {
            bail!(
                "{} does not exist: build the CPG FMU with `cargo xtask fmu` (it writes target/fmu/cpg.fmu)",
                fmu.display()
            );
        }
        let master = MasterConfig {
            duration: self.duration,
            ..MasterConfig::default()
        };
        let urdf = urdf_source(self.urdf.as_ref());
        if let Some(u) = &self.urdf {
            urdf.load().with_context(|| {
                format!(
                    "--urdf {} is not a robot this tool can use",
                    u.path.display()
                )
            })?;
            gait_problem(Some(u), vec![]).with_context(|| {
                format!(
                    "--urdf {} does not fit the gait constraints",
                    u.path.display()
                )
            })?;
        }
        let plant = PlantConfig {
            rigid_abductors: self.rigid_abductors,
            per_leg_multibodies: self.per_leg_multibodies,
            engine: self.engine.to_sim(),
            urdf,
            ..PlantConfig::default()
        };
        let ev = GaitEvaluator::new(fmu, plant, master, self.fitness, threads)?;
        let fixed = resolve_parameters(ev.fmu().model_description(), &self.fixed)?;
        Ok(ev.with_fixed(fixed))
    }
}
