//! GA settings.

use serde::{Deserialize, Serialize};

use super::GaError;
use crate::ConstraintHandling;
use crate::checks::{population_and_generations, variation_settings};

/// With [`GaConfig::eliminate_duplicates`], breeding stops looking for unique children after this many times
/// the number of offspring wanted.
pub const MAX_MATING_ROUNDS: usize = 100;

/// How the next population is formed from the current one and the offspring.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Survival {
    /// Generational replacement with elitism: the best [`GaConfig::elitism`] members survive unchanged and
    /// `population - elitism` offspring fill the rest (the paper's scheme).
    Generational,
    /// `(mu + lambda)`: `population` offspring are generated and the best `population` of parents and
    /// offspring together survive (pymoo's GA). Inherently elitist; [`GaConfig::elitism`] is ignored.
    MuPlusLambda,
}

/// All GA settings. [`GaConfig::default`] gives the reference defaults (paper section 5); when deserialized,
/// missing fields take their default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GaConfig {
    /// Number of individuals per generation (at least 2). Default 50.
    pub population: usize,
    /// Number of generations, counting the random initial population as the first one (as pymoo does), so a run
    /// evaluates at most about `population * generations` chromosomes. Default 50.
    pub generations: usize,
    /// Probability that a pair of parents is crossed (otherwise copied). Default 0.9.
    pub crossover_prob: f64,
    /// Probability that each variable of a crossed pair is crossed. Default 0.5.
    pub crossover_var_prob: f64,
    /// SBX distribution index eta_c (larger: children closer to the parents). Default 20.
    pub eta_c: f64,
    /// Per-gene mutation probability; `None` means `1 / number of variables`. Default `None`.
    pub mutation_prob: Option<f64>,
    /// Polynomial mutation distribution index eta_m (larger: smaller steps). Default 20.
    pub eta_m: f64,
    /// Number of best members copied unchanged into the next generation ([`Survival::Generational`] only).
    /// Default 1.
    pub elitism: usize,
    /// Replacement scheme. Default [`Survival::Generational`].
    pub survival: Survival,
    /// Constraint handling method. Default [`ConstraintHandling::Tournament`].
    pub method: ConstraintHandling,
    /// Discard offspring that are exact copies of a current member or of an earlier offspring of the same
    /// generation and breed again (as pymoo's GA does), so no evaluation is spent twice on one chromosome and
    /// the population keeps its diversity. After [`MAX_MATING_ROUNDS`] rounds without enough unique children
    /// the remaining places are filled with duplicates. Default `false` (the paper's GA has no such step).
    pub eliminate_duplicates: bool,
    /// An offspring that is bit for bit a chromosome evaluated successfully in an earlier generation of this
    /// run (mostly a parent copied without crossover or mutation) gets that objective instead of a new
    /// evaluation: about 5 % of the offspring with the paper's settings. The run's result is the same either
    /// way as long as the evaluator is deterministic (ours is: same parameters, same simulation, bit for
    /// bit); only the number of evaluations drops. Failed evaluations are evaluated again. Default `true`.
    pub reuse_evaluations: bool,
    /// Seed of the random number generator. Default 0.
    pub seed: u64,
    /// Index of the independent run: runs with the same seed and different `run` use independent random
    /// streams. Default 0.
    pub run: u64,
}

impl Default for GaConfig {
    fn default() -> Self {
        Self {
            population: 50,
            generations: 50,
            crossover_prob: 0.9,
            crossover_var_prob: 0.5,
            eta_c: 20.0,
            mutation_prob: None,
            eta_m: 20.0,
            elitism: 1,
            survival: Survival::Generational,
            method: ConstraintHandling::Tournament,
            eliminate_duplicates: false,
            reuse_evaluations: true,
            seed: 0,
            run: 0,
        }
    }
}

impl GaConfig {
    /// Checks every setting; the error names the first bad one and what is accepted.
    pub fn validate(&self) -> Result<(), GaError> {
        population_and_generations(self.population, self.generations)?;
        variation_settings(
            self.crossover_prob,
            self.crossover_var_prob,
            self.mutation_prob,
            self.eta_c,
            self.eta_m,
        )?;
        if self.survival == Survival::Generational && self.elitism >= self.population {
            return Err(GaError::InvalidConfig {
                field: "elitism",
                reason: format!(
                    "{} elites leave no room for offspring in a population of {}; give fewer than the population",
                    self.elitism, self.population
                ),
            });
        }
        Ok(())
    }

    /// The per-gene mutation probability for a problem with `n_variables` variables.
    pub fn mutation_prob_for(&self, n_variables: usize) -> f64 {
        self.mutation_prob
            .unwrap_or(1.0 / n_variables.max(1) as f64)
    }

    /// Number of offspring generated per generation after the initial one.
    pub fn offspring_per_generation(&self) -> usize {
        match self.survival {
            Survival::Generational => self.population - self.elitism,
            Survival::MuPlusLambda => self.population,
        }
    }
}
