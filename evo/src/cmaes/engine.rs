//! The CMA-ES generation loop with restarts, its statistics and its checkpointable state.

use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::{
    BoundTransform, CmaesConfig, Distribution, Iteration, Progress, Regime, RunSummary, Scheme,
    StopReason, StrategyParameters, default_population_real,
};
use crate::checks::{
    check_bounds, checked_initial, checked_violation, evaluate_members, same_settings,
    uniform_in_box,
};
use crate::ga::{
    GenerationCounts, GenerationStats, clamp_to_bounds, keep_if_better, penalized_fitness,
};
use crate::{
    ConstraintHandling, Evaluator, Individual, Objective, OptimizerError, Problem, deb_compare,
    generation_rng,
};

/// The run of the restart scheme in progress.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurrentRun {
    /// Index of the run (0 is the first).
    pub index: usize,
    /// Its regime.
    pub regime: Regime,
    /// Population size.
    pub lambda: usize,
    /// Iteration limit.
    pub max_iterations: f64,
    /// The search distribution.
    pub distribution: Distribution,
    /// Fitness histories for the termination tests.
    pub progress: Progress,
    /// Objective evaluations of this run.
    pub evaluations: u64,
}

/// Why the whole optimization ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Finish {
    /// [`CmaesConfig::max_evaluations`] were made.
    Budget,
    /// [`CmaesConfig::target`] was reached.
    Target,
    /// The last run ended and the restart scheme allows no more.
    Restarts,
}

/// Statistics of one generation: the GA's [`GenerationStats`] of the sampled population, and the state of the
/// search distribution after its update.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CmaesGeneration {
    /// Values, feasibility and evaluation counts of the population (as the GA reports them).
    pub stats: GenerationStats,
    /// Index of the run (restart) the generation belongs to.
    pub run_index: usize,
    /// Population size.
    pub lambda: usize,
    /// Step size after the update (fraction of the bound range).
    pub sigma: f64,
    /// Ratio of the longest to the shortest axis of C, `sqrt(cond(C))`.
    pub axis_ratio: f64,
    /// Non-empty when the run ended with this generation: why.
    pub stop: Vec<StopReason>,
}

/// Everything needed to continue an optimization exactly where it stopped (serialize it with serde).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CmaesState {
    /// The settings the optimization was started with.
    pub config: CmaesConfig,
    /// Number of problem variables.
    pub n_variables: usize,
    /// Generations completed over all runs (the next generation's index).
    pub completed_generations: usize,
    /// Objective evaluations so far.
    pub evaluations: u64,
    /// Failed evaluations so far.
    pub failed_evaluations: u64,
    /// The run in progress (`None` before the first and between runs).
    pub current: Option<CurrentRun>,
    /// Every finished run.
    pub finished_runs: Vec<RunSummary>,
    /// Best feasible, successfully evaluated individual found so far.
    pub best: Option<Individual>,
    /// Statistics of every completed generation.
    pub history: Vec<CmaesGeneration>,
    /// Set when the optimization has ended.
    pub finish: Option<Finish>,
}

/// The outcome of an optimization.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CmaesResult {
    /// Best feasible, successfully evaluated individual found (`None` if no feasible sample was found).
    pub best: Option<Individual>,
    /// Statistics of every generation.
    pub history: Vec<CmaesGeneration>,
    /// Every finished run of the restart scheme.
    pub runs: Vec<RunSummary>,
    /// The mean of the last run's distribution, in the box (CMA-ES's "favourite" solution; not evaluated).
    pub mean: Option<Vec<f64>>,
    /// Total objective evaluations.
    pub evaluations: u64,
    /// Total failed evaluations.
    pub failed_evaluations: u64,
    /// Why the optimization ended (`None` if it was stopped before).
    pub finish: Option<Finish>,
}

/// CMA-ES over a [`Problem`] with an [`Evaluator`].
///
/// Use [`Cmaes::run`] for a whole optimization, or call [`Cmaes::next_generation`] repeatedly to print
/// progress or save [`Cmaes::state`] as a checkpoint between generations.
pub struct Cmaes<'a, P: Problem + ?Sized, E: Evaluator + ?Sized> {
    config: CmaesConfig,
    problem: &'a P,
    evaluator: &'a E,
    transform: BoundTransform,
    scheme: Scheme,
    state: CmaesState,
}

/// One sampled member before ranking: its step `y` (genotype) and phenotype.
struct Sample {
    step: Vec<f64>,
    member: Individual,
}

impl<'a, P: Problem + ?Sized, E: Evaluator + ?Sized> Cmaes<'a, P, E> {
    /// A new optimization. Fails if a setting, the initial mean or the problem's bounds are unusable.
    pub fn new(
        config: CmaesConfig,
        problem: &'a P,
        evaluator: &'a E,
    ) -> Result<Self, OptimizerError> {
        let n = problem.bounds().len();
        let state = CmaesState {
            config: config.clone(),
            n_variables: n,
            completed_generations: 0,
            evaluations: 0,
            failed_evaluations: 0,
            current: None,
            finished_runs: Vec::new(),
            best: None,
            history: Vec::new(),
            finish: None,
        };
        Self::build(config, state, problem, evaluator)
    }

    /// Continues an optimization from a checkpoint.
    ///
    /// `config` must equal the checkpoint's settings except for `max_evaluations`, `target` and
    /// `max_restarts`, which may be changed to extend (or shorten) the optimization; an optimization that had
    /// finished for a reason the new settings lift goes on. (If the old budget had cut its last generation
    /// short, that generation did not update the distribution, so the extended run is not bit for bit a run
    /// started with the larger budget.)
    pub fn from_state(
        config: CmaesConfig,
        state: CmaesState,
        problem: &'a P,
        evaluator: &'a E,
    ) -> Result<Self, OptimizerError> {
        let comparable = CmaesConfig {
            max_evaluations: state.config.max_evaluations,
            target: state.config.target,
            max_restarts: state.config.max_restarts,
            ..config.clone()
        };
        same_settings(&comparable, &state.config, &config)?;
        let n = problem.bounds().len();
        let consistent = state.n_variables == n
            && state.history.len() == state.completed_generations
            && state
                .current
                .as_ref()
                .is_none_or(|run| run.distribution.dimension() == n)
            && state.best.as_ref().is_none_or(|b| b.x.len() == n);
        if !consistent {
            return Err(OptimizerError::StateMismatch {
                reason: format!(
                    "the checkpoint is for {} variables with {} generations and {} statistics rows, the problem has {n} variables",
                    state.n_variables,
                    state.completed_generations,
                    state.history.len()
                ),
            });
        }
        let mut state = state;
        state.config = config.clone();
        let mut cmaes = Self::build(config, state, problem, evaluator)?;
        cmaes.state.finish = cmaes.finish_reason();
        Ok(cmaes)
    }

    fn build(
        config: CmaesConfig,
        state: CmaesState,
        problem: &'a P,
        evaluator: &'a E,
    ) -> Result<Self, OptimizerError> {
        config.validate()?;
        let bounds = problem.bounds();
        check_bounds(bounds)?;
        let n = bounds.len();
        if let Some(mean) = &config.initial_mean {
            checked_initial(vec![mean.clone()], bounds).map_err(|e| match e {
                OptimizerError::InvalidInitial {
                    expected, reason, ..
                } => OptimizerError::InvalidInitial {
                    index: 0,
                    expected,
                    reason: format!("the initial mean: {reason}"),
                },
                other => other,
            })?;
        }
        let lambda_base = config
            .population
            .map_or_else(|| default_population_real(n), |l| l as f64);
        let scheme = Scheme {
            restarts: config.restarts,
            max_restarts: config.max_restarts,
            lambda_base,
            max_iterations: config.tolerances.max_iterations.map_or_else(
                || Scheme::default_max_iterations(n, lambda_base),
                |m| m as f64,
            ),
        };
        Ok(Self {
            transform: BoundTransform::new(bounds),
            config,
            problem,
            evaluator,
            scheme,
            state,
        })
    }

    /// The settings of this optimization.
    pub fn config(&self) -> &CmaesConfig {
        &self.config
    }

    /// The checkpointable state after the last completed generation.
    pub fn state(&self) -> &CmaesState {
        &self.state
    }

    /// Consumes the optimization and returns its state.
    pub fn into_state(self) -> CmaesState {
        self.state
    }

    /// True when the optimization has ended (budget, target, or no restart left).
    pub fn is_done(&self) -> bool {
        self.state.finish.is_some()
    }

    /// Runs generations until the optimization ends and returns the result.
    pub fn run(mut self) -> Result<CmaesResult, OptimizerError> {
        while !self.is_done() {
            self.next_generation()?;
        }
        Ok(self.result())
    }

    /// The result so far.
    pub fn result(&self) -> CmaesResult {
        CmaesResult {
            best: self.state.best.clone(),
            history: self.state.history.clone(),
            runs: self.state.finished_runs.clone(),
            mean: self
                .state
                .current
                .as_ref()
                .map(|run| self.transform.to_phenotype(&run.distribution.mean)),
            evaluations: self.state.evaluations,
            failed_evaluations: self.state.failed_evaluations,
            finish: self.state.finish,
        }
    }

    /// Samples, evaluates and ranks one generation, updates the distribution and returns the statistics.
    /// A new run (restart) begins first when the last one ended.
    ///
    /// Fails with [`OptimizerError::Finished`] when the optimization has already ended.
    pub fn next_generation(&mut self) -> Result<&CmaesGeneration, OptimizerError> {
        if let Some(finish) = self.state.finish {
            return Err(OptimizerError::Finished {
                reason: format!("{finish:?}"),
            });
        }
        let generation = self.state.completed_generations;
        let mut rng = generation_rng(self.config.seed, self.config.run, generation as u64);
        if self.state.current.is_none() {
            self.state.current = Some(self.begin_run(&mut rng));
        }
        let run = self.state.current.as_ref().expect("a run was just begun");
        let params =
            StrategyParameters::new(self.state.n_variables, run.lambda, self.config.active);
        let samples = self.sample(&run.distribution, params.lambda, &mut rng);
        let (mut samples, mut counts) = self.assess(samples, &run.distribution)?;
        let complete = self.evaluate(&mut samples, &mut counts)?;
        let mut order: Vec<usize> = (0..samples.len()).collect();
        order.sort_by(|&a, &b| deb_compare(&samples[a].member, &samples[b].member));
        let members: Vec<Individual> = order.iter().map(|&i| samples[i].member.clone()).collect();

        let mut stop = Vec::new();
        let run = self.state.current.as_mut().expect("a run is in progress");
        run.evaluations += counts.evaluations as u64;
        if complete {
            let steps: Vec<Vec<f64>> = order.iter().map(|&i| samples[i].step.clone()).collect();
            let updated = run
                .distribution
                .update(&params, &steps, self.config.max_std);
            let fitness: Vec<f64> = penalized_fitness(&members).into_iter().flatten().collect();
            let at_75 = (0.75 * members.len() as f64) as usize;
            let iteration = Iteration {
                fitness: &fitness,
                flat: deb_compare(&members[0], &members[at_75.min(members.len() - 1)]).is_eq(),
                evaluations: run.evaluations,
            };
            run.progress
                .record(&run.distribution, run.lambda, &iteration);
            stop = match updated {
                Ok(()) => run.progress.check(
                    &run.distribution,
                    run.lambda,
                    run.max_iterations,
                    &self.config.tolerances,
                    &iteration,
                ),
                Err(_) => vec![StopReason::NotPositiveDefinite],
            };
        }
        self.finish_generation(generation, members, counts, stop);
        Ok(self
            .state
            .history
            .last()
            .expect("a generation was just recorded"))
    }

    /// Plans the next run of the restart scheme and draws its initial mean.
    fn begin_run(&self, rng: &mut impl Rng) -> CurrentRun {
        let plan = self.scheme.next(&self.state.finished_runs, rng);
        let index = self.state.finished_runs.len();
        let mean = match (&self.config.initial_mean, index) {
            (Some(x0), 0) => {
                let mut x0 = x0.clone();
                clamp_to_bounds(&mut x0, self.problem.bounds());
                self.transform.to_genotype(&x0)
            }
            _ => self
                .transform
                .to_genotype(&uniform_in_box(self.problem.bounds(), rng)),
        };
        CurrentRun {
            index,
            regime: plan.regime,
            lambda: plan.lambda,
            max_iterations: plan.max_iterations,
            distribution: Distribution::new(mean, self.config.sigma0 * plan.sigma_factor),
            progress: Progress::default(),
            evaluations: 0,
        }
    }

    /// `lambda` samples `m + sigma B D z` with `z ~ N(0, I)` drawn in order, mapped into the box.
    fn sample(&self, d: &Distribution, lambda: usize, rng: &mut impl Rng) -> Vec<Sample> {
        let n = d.dimension();
        (0..lambda)
            .map(|_| {
                let z: Vec<f64> = (0..n).map(|_| rng.sample(StandardNormal)).collect();
                let step = d.step(&z);
                let genotype: Vec<f64> = d
                    .mean
                    .iter()
                    .zip(&step)
                    .map(|(m, y)| m + d.sigma * y)
                    .collect();
                Sample {
                    step,
                    member: Individual {
                        x: self.transform.to_phenotype(&genotype),
                        violation: 0.0,
                        objective: Objective::NotEvaluated,
                    },
                }
            })
            .collect()
    }

    /// Constraint violations of the samples; with [`ConstraintHandling::Repair`], infeasible samples are
    /// repaired and their step replaced by the repaired point's, clipped to the Mahalanobis length
    /// `sqrt(n) + 2n / (n + 2)` (Hansen 2011, "Injecting external solutions into CMA-ES").
    fn assess(
        &self,
        mut samples: Vec<Sample>,
        d: &Distribution,
    ) -> Result<(Vec<Sample>, GenerationCounts), OptimizerError> {
        let bounds = self.problem.bounds();
        let mut g = vec![0.0; self.problem.n_constraints()];
        let mut counts = GenerationCounts::default();
        let n = d.dimension() as f64;
        let max_length = n.sqrt() + 2.0 * n / (n + 2.0);
        for sample in &mut samples {
            let member = &mut sample.member;
            member.violation = checked_violation(self.problem, &member.x, &mut g)?;
            if member.violation > 0.0 && self.config.method == ConstraintHandling::Repair {
                self.problem.repair(&mut member.x)?;
                clamp_to_bounds(&mut member.x, bounds);
                member.violation = checked_violation(self.problem, &member.x, &mut g)?;
                if member.violation > 0.0 {
                    return Err(OptimizerError::RepairLeftInfeasible {
                        violation: member.violation,
                        x: member.x.clone(),
                    });
                }
                let genotype = self.transform.to_genotype(&member.x);
                let mut step: Vec<f64> = genotype
                    .iter()
                    .zip(&d.mean)
                    .map(|(g, m)| (g - m) / d.sigma)
                    .collect();
                let length = d.mahalanobis_length(&step);
                if length > max_length {
                    step.iter_mut().for_each(|y| *y *= max_length / length);
                }
                sample.step = step;
                counts.repaired += 1;
            }
            if member.violation > 0.0 {
                counts.skipped_infeasible += 1;
            }
        }
        Ok((samples, counts))
    }

    /// Evaluates the feasible samples, in sample order and no more than the budget allows. Returns false when
    /// the budget cut the generation short (then it is not used to update the distribution).
    fn evaluate(
        &self,
        samples: &mut [Sample],
        counts: &mut GenerationCounts,
    ) -> Result<bool, OptimizerError> {
        let feasible: Vec<usize> = (0..samples.len())
            .filter(|&i| samples[i].member.is_feasible())
            .collect();
        let allowed = self.config.max_evaluations.map_or(usize::MAX, |budget| {
            budget.saturating_sub(self.state.evaluations) as usize
        });
        let chosen = &feasible[..feasible.len().min(allowed)];
        let mut members: Vec<Individual> = samples.iter().map(|s| s.member.clone()).collect();
        counts.failures = evaluate_members(self.evaluator, &mut members, chosen)?;
        counts.evaluations = chosen.len();
        for (sample, member) in samples.iter_mut().zip(members) {
            sample.member = member;
        }
        Ok(chosen.len() == feasible.len())
    }

    fn finish_generation(
        &mut self,
        generation: usize,
        members: Vec<Individual>,
        counts: GenerationCounts,
        stop: Vec<StopReason>,
    ) {
        let state = &mut self.state;
        state.evaluations += counts.evaluations as u64;
        state.failed_evaluations += counts.failures.len() as u64;
        keep_if_better(&mut state.best, &members);
        let stats = GenerationStats::summarize(
            generation,
            &members,
            state.best.as_ref(),
            counts,
            (state.evaluations, state.failed_evaluations),
        );
        let run = state.current.as_ref().expect("a run is in progress");
        let d = &run.distribution;
        let record = CmaesGeneration {
            stats,
            run_index: run.index,
            lambda: run.lambda,
            sigma: d.sigma,
            axis_ratio: d.condition().sqrt(),
            stop: stop.clone(),
        };
        if !stop.is_empty() {
            let run = state.current.take().expect("a run is in progress");
            state.finished_runs.push(RunSummary {
                index: run.index,
                regime: run.regime,
                lambda: run.lambda,
                sigma0: run.distribution.sigma0,
                iterations: run.distribution.iteration,
                evaluations: run.evaluations,
                best: run.progress.best,
                stop,
            });
        }
        state.history.push(record);
        state.completed_generations = generation + 1;
        self.state.finish = self.finish_reason();
    }

    /// Why the optimization is over now, if it is.
    fn finish_reason(&self) -> Option<Finish> {
        let state = &self.state;
        let best = state.best.as_ref().and_then(Individual::value);
        if let (Some(target), Some(best)) = (self.config.target, best)
            && best <= target
        {
            return Some(Finish::Target);
        }
        if self
            .config
            .max_evaluations
            .is_some_and(|budget| state.evaluations >= budget)
        {
            return Some(Finish::Budget);
        }
        if state.current.is_none() && self.scheme.exhausted(&state.finished_runs) {
            return Some(Finish::Restarts);
        }
        None
    }
}
