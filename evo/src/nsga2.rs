//! NSGA-II, the elitist non-dominated sorting genetic algorithm (Deb, Pratap, Agarwal & Meyarivan 2002), for
//! bound- and inequality-constrained multi-objective minimization, in pymoo's form and checked against pymoo
//! (evo/benchmarks/compare_pymoo.py).
//!
//! Each generation breeds `population` offspring by binary tournament (constrained domination, then crowding
//! distance), the GA's bounded SBX and polynomial mutation and duplicate elimination; parents and offspring
//! together are sorted into non-dominated fronts ([`non_dominated_fronts`]) under Deb's constrained domination
//! ([`constrained_compare`]: feasible before infeasible, infeasible by total violation) and the best
//! `population` survive, the last front cut by crowding distance ([`crowding_distances`]). The
//! [`hypervolume`] of the front measures progress.
//!
//! Reproducibility as in the rest of the crate: generation `k` draws from
//! [`generation_rng`](crate::generation_rng)`(seed, run, k)` on the calling thread, and [`Nsga2State`]
//! resumes a run exactly.
//!
//! ```
//! use evo::benchmarks::MultiObjective;
//! use evo::nsga2::{Nsga2, Nsga2Config, hypervolume};
//!
//! let zdt1 = MultiObjective::Zdt1.problem();
//! let config = Nsga2Config { population: 40, generations: 100, ..Nsga2Config::default() };
//! let result = Nsga2::new(config, &zdt1, &zdt1)?.run()?;
//! assert!(hypervolume(&result.front_objectives(), &[1.1, 1.1]) > 0.7); // the true front's is 0.87
//! # Ok::<(), evo::OptimizerError>(())
//! ```

#![warn(missing_docs)]

mod config;
mod engine;
mod hypervolume;
mod sorting;

pub use config::Nsga2Config;
pub use engine::{Member, Nsga2, Nsga2Generation, Nsga2Result, Nsga2State, constrained_compare};
pub use hypervolume::hypervolume;
pub use sorting::{crowding_distances, non_dominated_fronts, pareto_compare};
