//! NSGA-II settings.

use serde::{Deserialize, Serialize};

use crate::checks::{population_and_generations, variation_settings};
use crate::{ConstraintHandling, OptimizerError};

/// All NSGA-II settings. [`Nsga2Config::default`] gives pymoo's defaults (which are Deb's, with SBX eta 15);
/// when deserialized, missing fields take their default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Nsga2Config {
    /// Population size N (also the number of offspring per generation). Default 100.
    pub population: usize,
    /// Number of generations, counting the random initial population as the first (as pymoo's `n_gen`).
    /// Default 100.
    pub generations: usize,
    /// Probability that a pair of parents is crossed by SBX (otherwise copied). Default 0.9.
    pub crossover_prob: f64,
    /// Probability that each variable of a crossed pair is crossed. Default 0.5.
    pub crossover_var_prob: f64,
    /// SBX distribution index eta_c. Default 15.
    pub eta_c: f64,
    /// Per-gene mutation probability; `None` means `1 / number of variables`. Default `None`.
    pub mutation_prob: Option<f64>,
    /// Polynomial mutation distribution index eta_m. Default 20.
    pub eta_m: f64,
    /// Breed again instead of keeping an offspring that is bit for bit a member of the population or an
    /// earlier offspring of the generation (pymoo's `eliminate_duplicates`). Default `true`.
    pub eliminate_duplicates: bool,
    /// How the problem's constraints are handled. Default [`ConstraintHandling::Tournament`]: Deb's
    /// constrained domination (feasible before infeasible, infeasible by total violation; infeasible
    /// offspring are not evaluated).
    pub method: ConstraintHandling,
    /// Point the hypervolume of every generation's front is measured against (minimized objectives);
    /// `None`: no hypervolume in the statistics. Default `None`.
    pub reference_point: Option<Vec<f64>>,
    /// Seed of the random number generator. Default 0.
    pub seed: u64,
    /// Index of the independent run. Default 0.
    pub run: u64,
}

impl Default for Nsga2Config {
    fn default() -> Self {
        Self {
            population: 100,
            generations: 100,
            crossover_prob: 0.9,
            crossover_var_prob: 0.5,
            eta_c: 15.0,
            mutation_prob: None,
            eta_m: 20.0,
            eliminate_duplicates: true,
            method: ConstraintHandling::Tournament,
            reference_point: None,
            seed: 0,
            run: 0,
        }
    }
}

impl Nsga2Config {
    /// Checks every setting; the error names the first bad one and what is accepted.
    pub fn validate(&self) -> Result<(), OptimizerError> {
        population_and_generations(self.population, self.generations)?;
        variation_settings(
            self.crossover_prob,
            self.crossover_var_prob,
            self.mutation_prob,
            self.eta_c,
            self.eta_m,
        )?;
        if let Some(r) = &self.reference_point
            && r.iter().any(|v| !v.is_finite())
        {
            return Err(OptimizerError::InvalidConfig {
                field: "reference_point",
                reason: format!("{r:?} has a non-finite coordinate; give finite values"),
            });
        }
        Ok(())
    }

    /// The per-gene mutation probability for a problem with `n_variables` variables.
    pub fn mutation_prob_for(&self, n_variables: usize) -> f64 {
        self.mutation_prob
            .unwrap_or(1.0 / n_variables.max(1) as f64)
    }
}
