//! The generational loop, its statistics and its checkpointable state.

use std::collections::HashMap;

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{
    ConstraintHandling, GaConfig, GaError, Individual, Objective, Survival, Variation,
    binary_tournament, bit_key, breed, clamp_to_bounds, deb_compare, penalized_fitness,
};
use crate::checks::{
    check_bounds, checked_initial, checked_violation, evaluate_members, same_settings,
    uniform_in_box,
};
use crate::{EvalFailure, Evaluator, Problem, generation_rng};

/// Statistics of one generation's population (after survival).
///
/// `best`, `mean` and `worst` are over the feasible, successfully evaluated members (`None` if there are none).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerationStats {
    /// Generation index; 0 is the initial population.
    pub generation: usize,
    /// Lowest objective in the population.
    pub best: Option<f64>,
    /// Mean objective of the feasible members.
    pub mean: Option<f64>,
    /// Highest objective of the feasible members.
    pub worst: Option<f64>,
    /// Mean of Deb's penalized fitness `F(x)` over all members with a fitness (failed ones excluded).
    pub mean_fitness: Option<f64>,
    /// Smallest total constraint violation in the population (0 when any member is feasible).
    pub min_violation: f64,
    /// Share of feasible members, in [0, 1].
    pub feasible_share: f64,
    /// The chromosome with objective `best`.
    pub best_x: Option<Vec<f64>>,
    /// Lowest objective found in this run so far, in any generation.
    pub best_so_far: Option<f64>,
    /// Objective evaluations made in this generation (failed ones included).
    pub evaluations: usize,
    /// Offspring of this generation that got the objective of an identical chromosome evaluated before
    /// ([`GaConfig::reuse_evaluations`]) instead of an evaluation.
    #[serde(default)]
    pub reused: usize,
    /// New chromosomes of this generation that were repaired (Repair method).
    pub repaired: usize,
    /// New chromosomes of this generation that were infeasible and therefore not evaluated (Tournament method).
    pub skipped_infeasible: usize,
    /// Objective evaluations (failed ones included) in this run up to and including this generation.
    pub evaluations_so_far: u64,
    /// Failed evaluations in this run up to and including this generation.
    pub failed_so_far: u64,
    /// The evaluations of this generation that failed, with their messages.
    pub failures: Vec<EvalFailure>,
}

/// The per-generation counters that [`GenerationStats`] reports besides the population's values.
#[derive(Debug, Default)]
pub(crate) struct GenerationCounts {
    pub evaluations: usize,
    pub reused: usize,
    pub repaired: usize,
    pub skipped_infeasible: usize,
    pub failures: Vec<EvalFailure>,
}

impl GenerationStats {
    /// The statistics of `population` (the members of generation `generation`), with the run's best so far
    /// and its `(evaluations, failed evaluations)` so far.
    pub(crate) fn summarize(
        generation: usize,
        population: &[Individual],
        best_so_far: Option<&Individual>,
        counts: GenerationCounts,
        (evaluations_so_far, failed_so_far): (u64, u64),
    ) -> Self {
        let best_member = best_member(population);
        let values: Vec<f64> = population.iter().filter_map(Individual::value).collect();
        let fitness: Vec<f64> = penalized_fitness(population)
            .into_iter()
            .flatten()
            .collect();
        let feasible = population.iter().filter(|ind| ind.is_feasible()).count();
        GenerationStats {
            generation,
            best: best_member.and_then(Individual::value),
            mean: mean(&values),
            worst: values.iter().copied().reduce(f64::max),
            mean_fitness: mean(&fitness),
            min_violation: population
                .iter()
                .map(|ind| ind.violation)
                .reduce(f64::min)
                .unwrap_or(0.0),
            feasible_share: feasible as f64 / population.len() as f64,
            best_x: best_member.map(|ind| ind.x.clone()),
            best_so_far: best_so_far.and_then(Individual::value),
            evaluations: counts.evaluations,
            reused: counts.reused,
            repaired: counts.repaired,
            skipped_infeasible: counts.skipped_infeasible,
            evaluations_so_far,
            failed_so_far,
            failures: counts.failures,
        }
    }
}

/// The best feasible, successfully evaluated member by Deb's rules (`None` if there is none).
fn best_member(population: &[Individual]) -> Option<&Individual> {
    population
        .iter()
        .filter(|ind| ind.value().is_some())
        .min_by(|a, b| deb_compare(a, b))
}

/// Replaces `best` by the population's best member if that has a lower objective (or `best` is empty).
pub(crate) fn keep_if_better(best: &mut Option<Individual>, population: &[Individual]) {
    if let Some(candidate) = best_member(population) {
        let improves = match best.as_ref().and_then(Individual::value) {
            None => true,
            Some(f) => candidate.value().is_some_and(|v| v < f),
        };
        if improves {
            *best = Some(candidate.clone());
        }
    }
}

/// Everything needed to continue a run exactly where it stopped (serialize it with serde, e.g. to JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GaState {
    /// The settings the run was started with.
    pub config: GaConfig,
    /// Number of problem variables.
    pub n_variables: usize,
    /// Number of generations completed (the next generation's index).
    pub completed_generations: usize,
    /// Chromosomes put into the initial population (clamped to the bounds).
    pub initial: Vec<Vec<f64>>,
    /// The current population (empty before the first generation).
    pub population: Vec<Individual>,
    /// Objective evaluations so far.
    pub evaluations: u64,
    /// Failed evaluations so far.
    pub failed_evaluations: u64,
    /// Best feasible, successfully evaluated individual found so far.
    pub best: Option<Individual>,
    /// Statistics of every completed generation.
    pub history: Vec<GenerationStats>,
    /// Every chromosome evaluated successfully in this run with its objective, in evaluation order (for
    /// [`GaConfig::reuse_evaluations`]).
    #[serde(default)]
    pub evaluated: Vec<(Vec<f64>, f64)>,
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GaResult {
    /// Best feasible, successfully evaluated individual found (`None` if no feasible chromosome was found).
    pub best: Option<Individual>,
    /// Statistics of every generation.
    pub history: Vec<GenerationStats>,
    /// The final population.
    pub population: Vec<Individual>,
    /// Total objective evaluations.
    pub evaluations: u64,
    /// Total failed evaluations.
    pub failed_evaluations: u64,
}

/// A genetic algorithm run over a [`Problem`] with an [`Evaluator`].
///
/// Use [`Ga::run`] for a whole run, or call [`Ga::next_generation`] repeatedly to print progress or save
/// [`Ga::state`] as a checkpoint between generations.
pub struct Ga<'a, P: Problem + ?Sized, E: Evaluator + ?Sized> {
    config: GaConfig,
    problem: &'a P,
    evaluator: &'a E,
    state: GaState,
    /// `state.evaluated` by the bits of the chromosome.
    known: HashMap<Vec<u64>, f64>,
}

impl<'a, P: Problem + ?Sized, E: Evaluator + ?Sized> Ga<'a, P, E> {
    /// A new run. Fails if a setting or the problem's bounds are unusable.
    pub fn new(config: GaConfig, problem: &'a P, evaluator: &'a E) -> Result<Self, GaError> {
        config.validate()?;
        let bounds = problem.bounds();
        check_bounds(bounds)?;
        let state = GaState {
            config: config.clone(),
            n_variables: bounds.len(),
            completed_generations: 0,
            initial: Vec::new(),
            population: Vec::new(),
            evaluations: 0,
            failed_evaluations: 0,
            best: None,
            history: Vec::new(),
            evaluated: Vec::new(),
        };
        Ok(Self {
            config,
            problem,
            evaluator,
            state,
            known: HashMap::new(),
        })
    }

    /// Puts these chromosomes into the initial population (clamped to the bounds); random ones fill the rest.
    ///
    /// Only allowed before the first generation. Fails if there are more than the population, or one has the
    /// wrong length or a non-finite gene.
    pub fn with_initial(mut self, chromosomes: Vec<Vec<f64>>) -> Result<Self, GaError> {
        if self.state.completed_generations > 0 {
            return Err(GaError::StateMismatch {
                reason: "initial chromosomes can only be given before the first generation".into(),
            });
        }
        if chromosomes.len() > self.config.population {
            return Err(GaError::TooManyInitial {
                given: chromosomes.len(),
                population: self.config.population,
            });
        }
        let initial = checked_initial(chromosomes, self.problem.bounds())?;
        self.state.initial = initial;
        Ok(self)
    }

    /// Continues a run from a checkpoint.
    ///
    /// `config` must equal the checkpoint's settings except for `generations`, which may be changed (to extend
    /// or shorten the run); the problem must have the same number of variables.
    pub fn from_state(
        config: GaConfig,
        state: GaState,
        problem: &'a P,
        evaluator: &'a E,
    ) -> Result<Self, GaError> {
        config.validate()?;
        let bounds = problem.bounds();
        check_bounds(bounds)?;
        let comparable = GaConfig {
            generations: state.config.generations,
            ..config.clone()
        };
        same_settings(&comparable, &state.config, &config)?;
        if state.n_variables != bounds.len() {
            return Err(GaError::StateMismatch {
                reason: format!(
                    "the checkpoint has {} variables but the problem has {}",
                    state.n_variables,
                    bounds.len()
                ),
            });
        }
        let expected_population = if state.completed_generations == 0 {
            0
        } else {
            config.population
        };
        if state.population.len() != expected_population
            || state.history.len() != state.completed_generations
        {
            return Err(GaError::StateMismatch {
                reason: format!(
                    "the checkpoint is inconsistent: {} generations completed, {} statistics rows, {} individuals (expected {})",
                    state.completed_generations,
                    state.history.len(),
                    state.population.len(),
                    expected_population
                ),
            });
        }
        let all_x = state
            .population
            .iter()
            .map(|ind| &ind.x)
            .chain(state.initial.iter())
            .chain(state.best.iter().map(|ind| &ind.x));
        for x in all_x {
            if x.len() != bounds.len() {
                return Err(GaError::StateMismatch {
                    reason: format!(
                        "a chromosome in the checkpoint has {} genes but the problem has {} variables",
                        x.len(),
                        bounds.len()
                    ),
                });
            }
        }
        let mut state = state;
        state.config.generations = config.generations;
        let known = state
            .evaluated
            .iter()
            .map(|(x, f)| (bit_key(x), *f))
            .collect();
        Ok(Self {
            config,
            problem,
            evaluator,
            state,
            known,
        })
    }

    /// The settings of this run.
    pub fn config(&self) -> &GaConfig {
        &self.config
    }

    /// The checkpointable state after the last completed generation.
    pub fn state(&self) -> &GaState {
        &self.state
    }

    /// Consumes the run and returns its state.
    pub fn into_state(self) -> GaState {
        self.state
    }

    /// Number of generations completed so far.
    pub fn completed_generations(&self) -> usize {
        self.state.completed_generations
    }

    /// True when [`GaConfig::generations`] generations have been completed.
    pub fn is_done(&self) -> bool {
        self.state.completed_generations >= self.config.generations
    }

    /// Computes the next generation (the initial population first) and returns its statistics.
    ///
    /// It may be called beyond [`GaConfig::generations`]; [`Ga::run`] stops there.
    pub fn next_generation(&mut self) -> Result<&GenerationStats, GaError> {
        let generation = self.state.completed_generations;
        let mut rng = generation_rng(self.config.seed, self.config.run, generation as u64);
        let candidates = if generation == 0 {
            self.initial_candidates(&mut rng)
        } else {
            self.offspring(&mut rng)
        };
        let (offspring, counts) = self.assess_and_evaluate(candidates)?;
        let population = self.survive(offspring);
        self.finish_generation(generation, population, counts);
        Ok(self
            .state
            .history
            .last()
            .expect("a generation was just recorded"))
    }

    /// Runs the remaining generations up to [`GaConfig::generations`] and returns the result.
    pub fn run(mut self) -> Result<GaResult, GaError> {
        while !self.is_done() {
            self.next_generation()?;
        }
        Ok(self.result())
    }

    /// The result so far (best individual, statistics, population, counters).
    pub fn result(&self) -> GaResult {
        GaResult {
            best: self.state.best.clone(),
            history: self.state.history.clone(),
            population: self.state.population.clone(),
            evaluations: self.state.evaluations,
            failed_evaluations: self.state.failed_evaluations,
        }
    }

    fn initial_candidates(&self, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
        let bounds = self.problem.bounds();
        let mut out = self.state.initial.clone();
        while out.len() < self.config.population {
            out.push(uniform_in_box(bounds, rng));
        }
        out
    }

    fn offspring(&self, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
        let bounds = self.problem.bounds();
        let population = &self.state.population;
        let parents: Vec<&[f64]> = population.iter().map(|ind| ind.x.as_slice()).collect();
        let variation = Variation {
            crossover_prob: self.config.crossover_prob,
            crossover_var_prob: self.config.crossover_var_prob,
            eta_c: self.config.eta_c,
            eta_m: self.config.eta_m,
            mutation_prob: self.config.mutation_prob_for(bounds.len()),
            eliminate_duplicates: self.config.eliminate_duplicates,
        };
        breed(
            &parents,
            |rng| binary_tournament(population, rng),
            self.config.offspring_per_generation(),
            bounds,
            &variation,
            rng,
        )
    }

    /// Total violation of `x`, checking that the problem returned finite constraint values.
    fn violation(&self, x: &[f64], g: &mut [f64]) -> Result<f64, GaError> {
        checked_violation(self.problem, x, g)
    }

    fn assess_and_evaluate(
        &mut self,
        candidates: Vec<Vec<f64>>,
    ) -> Result<(Vec<Individual>, Counts), GaError> {
        let bounds = self.problem.bounds();
        let mut g = vec![0.0; self.problem.n_constraints()];
        let mut counts = Counts::default();
        let mut individuals = Vec::with_capacity(candidates.len());
        for mut x in candidates {
            let mut violation = self.violation(&x, &mut g)?;
            if violation > 0.0 && self.config.method == ConstraintHandling::Repair {
                self.problem.repair(&mut x)?;
                clamp_to_bounds(&mut x, bounds);
                violation = self.violation(&x, &mut g)?;
                if violation > 0.0 {
                    return Err(GaError::RepairLeftInfeasible { violation, x });
                }
                counts.repaired += 1;
            }
            if violation > 0.0 {
                counts.skipped += 1;
            }
            individuals.push(Individual {
                x,
                violation,
                objective: Objective::NotEvaluated,
            });
        }
        let reuse = self.config.reuse_evaluations;
        // Feasible chromosomes to evaluate: all but copies of a chromosome evaluated successfully in an earlier
        // generation (mostly parents copied without crossover or mutation), which get its objective.
        let mut to_evaluate: Vec<usize> = Vec::new();
        for (i, ind) in individuals.iter_mut().enumerate() {
            if !ind.is_feasible() {
                continue;
            }
            match self.known.get(&bit_key(&ind.x)) {
                Some(&f) if reuse => {
                    ind.objective = Objective::Value(f);
                    counts.reused += 1;
                }
                _ => to_evaluate.push(i),
            }
        }
        if !to_evaluate.is_empty() {
            counts.failures = evaluate_members(self.evaluator, &mut individuals, &to_evaluate)?;
            counts.evaluations = to_evaluate.len();
            if reuse {
                for &i in &to_evaluate {
                    if let Objective::Value(f) = individuals[i].objective {
                        counts.evaluated.push((individuals[i].x.clone(), f));
                    }
                }
            }
        }
        Ok((individuals, counts))
    }

    fn survive(&self, offspring: Vec<Individual>) -> Vec<Individual> {
        let current = &self.state.population;
        if current.is_empty() {
            return offspring;
        }
        let n = self.config.population;
        match self.config.survival {
            Survival::Generational => {
                let mut order: Vec<usize> = (0..current.len()).collect();
                order.sort_by(|&a, &b| deb_compare(&current[a], &current[b]));
                let mut next: Vec<Individual> = order
                    .iter()
                    .take(self.config.elitism)
                    .map(|&i| current[i].clone())
                    .collect();
                next.extend(offspring);
                next.truncate(n);
                next
            }
            Survival::MuPlusLambda => {
                let mut pool: Vec<Individual> = current.clone();
                pool.extend(offspring);
                pool.sort_by(deb_compare);
                pool.truncate(n);
                pool
            }
        }
    }

    fn finish_generation(
        &mut self,
        generation: usize,
        population: Vec<Individual>,
        counts: Counts,
    ) {
        for (x, f) in &counts.evaluated {
            self.known.insert(bit_key(x), *f);
        }
        let state = &mut self.state;
        state.evaluated.extend(counts.evaluated);
        state.evaluations += counts.evaluations as u64;
        state.failed_evaluations += counts.failures.len() as u64;

        keep_if_better(&mut state.best, &population);
        let stats = GenerationStats::summarize(
            generation,
            &population,
            state.best.as_ref(),
            GenerationCounts {
                evaluations: counts.evaluations,
                reused: counts.reused,
                repaired: counts.repaired,
                skipped_infeasible: counts.skipped,
                failures: counts.failures,
            },
            (state.evaluations, state.failed_evaluations),
        );
        state.population = population;
        state.history.push(stats);
        state.completed_generations = generation + 1;
    }
}

fn mean(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        None
    } else {
        Some(values.iter().sum::<f64>() / values.len() as f64)
    }
}

/// Per-generation counters gathered while assessing the new chromosomes.
#[derive(Default)]
struct Counts {
    evaluations: usize,
    reused: usize,
    evaluated: Vec<(Vec<f64>, f64)>,
    repaired: usize,
    skipped: usize,
    failures: Vec<EvalFailure>,
}
