//! A real-coded genetic algorithm for bound- and inequality-constrained minimization.
//!
//! The GA knows nothing about what it optimizes: a [`Problem`](crate::Problem) gives the box bounds, cheap analytical
//! constraints and (optionally) a repair procedure; an [`Evaluator`](crate::Evaluator) computes the expensive objective for a whole
//! batch of feasible chromosomes at once, so it can spread the work over threads or machines.
//!
//! Operators: bounded SBX crossover ([`sbx_crossover`]), bounded polynomial mutation ([`polynomial_mutation`]),
//! bound projection of every new chromosome ([`clamp_to_bounds`]), binary tournament selection with Deb's rules
//! ([`binary_tournament`], [`deb_compare`]) and elitism ([`Survival`]). Constraint handling: [`ConstraintHandling`].
//!
//! Reproducibility: all randomness of generation `k` is drawn sequentially from a ChaCha8 generator positioned
//! by `(seed, run, k)` ([`generation_rng`]), on the calling thread. The result therefore does not depend on how the
//! evaluator parallelizes, and a run resumed from a [`GaState`] continues exactly as the uninterrupted run.
//!
//! ```
//! use evo::ga::{Ga, GaConfig};
//! use evo::{EvalError, Evaluator, Problem, RepairError};
//!
//! struct Sphere;
//! impl Problem for Sphere {
//!     fn bounds(&self) -> &[(f64, f64)] { &[(-5.0, 5.0), (-5.0, 5.0)] }
//!     fn n_constraints(&self) -> usize { 1 }
//!     fn constraints(&self, x: &[f64], g: &mut [f64]) { g[0] = 1.0 - x[0]; } // x0 >= 1
//!     fn repair(&self, x: &mut [f64]) -> Result<(), RepairError> { x[0] = x[0].max(1.0); Ok(()) }
//! }
//! struct Objective;
//! impl Evaluator for Objective {
//!     fn evaluate(&self, batch: &[Vec<f64>]) -> Vec<Result<f64, EvalError>> {
//!         batch.iter().map(|x| Ok(x[0] * x[0] + x[1] * x[1])).collect()
//!     }
//! }
//! let config = GaConfig { generations: 30, ..GaConfig::default() };
//! let result = Ga::new(config, &Sphere, &Objective)?.run()?;
//! let best = result.best.expect("a feasible chromosome was found");
//! assert!((best.x[0] - 1.0).abs() < 0.1);
//! # Ok::<(), evo::ga::GaError>(())
//! ```

#![warn(missing_docs)]

mod breeding;
mod config;
mod engine;
mod mutation;
mod sbx;
mod selection;

pub(crate) use breeding::{Variation, bit_key, breed};
pub use config::{GaConfig, MAX_MATING_ROUNDS, Survival};
pub use engine::{Ga, GaResult, GaState, GenerationStats};
pub(crate) use engine::{GenerationCounts, keep_if_better};
/// The GA's error is the crate's [`OptimizerError`](crate::OptimizerError).
pub type GaError = crate::OptimizerError;
pub use crate::{
    ConstraintHandling, EvalFailure, Individual, Objective, deb_compare, generation_rng,
};
pub use mutation::{clamp_to_bounds, polynomial_mutate_value, polynomial_mutation};
/// The portable, seedable generator the GA draws from (see [`generation_rng`]).
pub use rand_chacha::ChaCha8Rng;
pub use sbx::{SBX_MIN_DISTANCE, sbx_crossover, sbx_variable};
pub use selection::{binary_tournament, penalized_fitness, worst_feasible};
