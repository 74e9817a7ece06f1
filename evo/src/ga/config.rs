//! GA settings.

use serde::{Deserialize, Serialize};

use super::GaError;

/// With [`GaConfig::eliminate_duplicates`], breeding stops looking for unique children after this many times
/// the number of offspring wanted.
pub const MAX_MATING_ROUNDS: usize = 100;

/// How infeasible chromosomes are handled. Ordered as declared (repair before tournament), which is also
/// the order of their names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum ConstraintHandling {
    /// Every infeasible new chromosome is moved into the feasible region by
    /// [`Problem::repair`](crate::Problem::repair) and then evaluated like any other.
    Repair,
    /// Deb's (2000) tournament rules: infeasible chromosomes are never evaluated; they compete through
    /// `F(x) = f_max + sum_j max(0, g_j(x))` (see [`penalized_fitness`](super::penalized_fitness)).
    Tournament,
}

impl ConstraintHandling {
    /// Both methods in the paper's order (tournament first, as in its tables and figure).
    pub const ALL: [ConstraintHandling; 2] =
        [ConstraintHandling::Tournament, ConstraintHandling::Repair];

    /// Lower-case name, as on a command line and in result files: `tournament`, `repair`.
    pub fn name(self) -> &'static str {
        match self {
            ConstraintHandling::Tournament => "tournament",
            ConstraintHandling::Repair => "repair",
        }
    }

    /// The method of a lower-case name ([`ConstraintHandling::name`]).
    pub fn from_name(name: &str) -> Option<ConstraintHandling> {
        ConstraintHandling::ALL
            .into_iter()
            .find(|m| m.name() == name)
    }
}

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

fn probability(field: &'static str, value: f64) -> Result<(), GaError> {
    if (0.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(GaError::InvalidConfig {
            field,
            reason: format!("{value} is not a probability; give a value in [0, 1]"),
        })
    }
}

fn distribution_index(field: &'static str, value: f64) -> Result<(), GaError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(GaError::InvalidConfig {
            field,
            reason: format!(
                "{value} is not a distribution index; give a finite value >= 0 (typically 2 to 100)"
            ),
        })
    }
}

impl GaConfig {
    /// Checks every setting; the error names the first bad one and what is accepted.
    pub fn validate(&self) -> Result<(), GaError> {
        if self.population < 2 {
            return Err(GaError::InvalidConfig {
                field: "population",
                reason: format!(
                    "{} is too small; a tournament needs at least 2 individuals",
                    self.population
                ),
            });
        }
        if self.generations < 1 {
            return Err(GaError::InvalidConfig {
                field: "generations",
                reason:
                    "0 generations would not even evaluate the initial population; give at least 1"
                        .into(),
            });
        }
        probability("crossover_prob", self.crossover_prob)?;
        probability("crossover_var_prob", self.crossover_var_prob)?;
        if let Some(p) = self.mutation_prob {
            probability("mutation_prob", p)?;
        }
        distribution_index("eta_c", self.eta_c)?;
        distribution_index("eta_m", self.eta_m)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn methods_have_their_file_names_and_the_papers_order() {
        assert_eq!(
            ConstraintHandling::ALL.map(ConstraintHandling::name),
            ["tournament", "repair"]
        );
        for m in ConstraintHandling::ALL {
            assert_eq!(ConstraintHandling::from_name(m.name()), Some(m));
        }
        assert_eq!(ConstraintHandling::from_name("Tournament"), None);
        assert!(ConstraintHandling::Repair < ConstraintHandling::Tournament);
    }
}
