//! CMA-ES, the covariance matrix adaptation evolution strategy, for bound- and inequality-constrained
//! minimization, written from Hansen's tutorial ("The CMA Evolution Strategy: A Tutorial", arXiv:1604.00772)
//! and checked against pycma (evo/benchmarks/compare_pycma.py).
//!
//! - Defaults of the tutorial for dimension n: population `lambda = 4 + floor(3 ln n)` (9 for n = 7), `mu =
//!   lambda / 2` positive log-weights, active CMA (negative weights for the worst half, scaled to keep C
//!   positive definite), the tutorial's learning rates ([`StrategyParameters`]).
//! - Restarts ([`Restarts`]): IPOP doubles the population at every restart; BIPOP interleaves such runs with
//!   runs of small population and step size (Hansen 2009), both as pycma's `fmin` schedules them
//!   ([`Scheme`]). Every restart begins at a uniformly random mean.
//! - Bounds ([`BoundTransform`]): pycma's `BoundTransform`, a smooth periodic map of the unbounded genotype
//!   into the box that is the identity away from the bounds; the strategy is updated with the sampled
//!   genotypes, so the bounds do not bias it. The genotype is scaled by the bound ranges, so `sigma0` is a
//!   fraction of every variable's range.
//! - Constraints ([`ConstraintHandling`](crate::ConstraintHandling)) as the GA handles them: Deb's rules in the
//!   ranking (the default; infeasible samples are not evaluated and rank after every feasible one by their
//!   violation) or repair (the repaired point is evaluated and injected as the sample's step).
//! - Termination of each run by pycma's criteria and tolerances ([`Tolerances`], [`StopReason`]); the
//!   optimization ends at the evaluation budget, at a target value, or when no restart is left ([`Finish`]).
//!
//! Reproducibility: all randomness of generation `k` (over all runs) is drawn from
//! [`generation_rng`](crate::generation_rng)`(seed, run, k)` on the calling thread, so the result does not depend on
//! how the evaluator parallelizes, and a run resumed from a [`CmaesState`] continues exactly as the
//! uninterrupted run.
//!
//! ```
//! use evo::cmaes::{Cmaes, CmaesConfig};
//! use evo::{EvalError, Evaluator, Problem, RepairError};
//!
//! struct Sphere;
//! impl Problem for Sphere {
//!     fn bounds(&self) -> &[(f64, f64)] { &[(-5.0, 5.0); 4] }
//!     fn n_constraints(&self) -> usize { 0 }
//!     fn constraints(&self, _x: &[f64], _g: &mut [f64]) {}
//!     fn repair(&self, _x: &mut [f64]) -> Result<(), RepairError> { Err(RepairError::Unsupported) }
//! }
//! impl Evaluator for Sphere {
//!     fn evaluate(&self, batch: &[Vec<f64>]) -> Vec<Result<f64, EvalError>> {
//!         batch.iter().map(|x| Ok(x.iter().map(|v| (v - 1.0).powi(2)).sum())).collect()
//!     }
//! }
//! let config = CmaesConfig { target: Some(1e-10), ..CmaesConfig::default() };
//! let result = Cmaes::new(config, &Sphere, &Sphere)?.run()?;
//! let best = result.best.expect("a feasible sample was found");
//! assert!((best.x[0] - 1.0).abs() < 1e-4);
//! # Ok::<(), evo::OptimizerError>(())
//! ```

#![warn(missing_docs)]

mod bounds;
mod config;
mod distribution;
mod engine;
mod parameters;
mod restarts;
mod termination;

pub use bounds::BoundTransform;
pub use config::{CmaesConfig, Restarts};
pub use distribution::{Distribution, NotPositiveDefinite};
pub use engine::{Cmaes, CmaesGeneration, CmaesResult, CmaesState, CurrentRun, Finish};
pub use parameters::{
    StrategyParameters, default_population, default_population_real, expected_normal_length,
};
pub use restarts::{Regime, RunPlan, RunSummary, Scheme};
pub use termination::{Iteration, Progress, StopReason, Tolerances};
