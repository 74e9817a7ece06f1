//! `evo`: generic evolutionary optimizers. They know problems, not simulators: a [`Problem`] gives the box
//! bounds, cheap analytical constraints and optionally a repair, and an [`Evaluator`] (one objective) or a
//! [`MultiEvaluator`] (several) computes the expensive objectives of a batch of chromosomes (on threads, MPI
//! ranks or child processes: the optimizer never learns which).
//!
//! - [`ga`]: a real-coded genetic algorithm (bounded SBX crossover, bounded polynomial mutation, binary
//!   tournament with Deb's constraint rules or a repair operator, elitism), reproducible and checkpointable.
//! - [`cmaes`]: CMA-ES (Hansen's tutorial defaults, active covariance update, IPOP and BIPOP restarts, pycma's
//!   bound transformation), with the same constraint handling, reproducibility and checkpoints.
//! - [`nsga2`]: NSGA-II (Deb et al. 2002) with constrained domination, crowding distance and the GA's SBX and
//!   polynomial mutation, and the hypervolume indicator ([`nsga2::hypervolume`]).
//!
//! Every optimizer draws the randomness of generation `k` from [`generation_rng`]`(seed, run, k)` on the
//! calling thread, so a run's result does not depend on how the evaluator parallelizes, and a run resumed from
//! its serialized state continues exactly as the uninterrupted run.

pub mod benchmarks;
mod checks;
pub mod cmaes;
mod error;
pub mod ga;
mod individual;
pub mod nsga2;
mod problem;
mod rng;

pub use error::OptimizerError;
pub use individual::{Individual, Objective, deb_compare};
pub use problem::{
    ConstraintHandling, EvalError, EvalFailure, Evaluator, MultiEvaluator, Problem, RepairError,
    total_violation,
};
pub use rng::generation_rng;
