//! The NSGA-II generation loop (pymoo's form of Deb et al. 2002), its statistics and its checkpointable state.

use rand::Rng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::cmp::Ordering;

use super::{Nsga2Config, crowding_distances, hypervolume, non_dominated_fronts, pareto_compare};
use crate::checks::{
    check_bounds, checked_initial, checked_violation, evaluator_length, same_settings,
    uniform_in_box,
};
use crate::ga::{Variation, breed, clamp_to_bounds};
use crate::{
    ConstraintHandling, EvalFailure, MultiEvaluator, OptimizerError, Problem, generation_rng,
};

/// One member of an NSGA-II population.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Member {
    /// The chromosome (inside the bounds).
    pub x: Vec<f64>,
    /// Total constraint violation; 0 means feasible.
    pub violation: f64,
    /// The objective values (minimized), if the member is feasible and was evaluated successfully.
    pub objectives: Option<Vec<f64>>,
    /// True when its evaluation failed (it then ranks after every other member).
    pub failed: bool,
    /// Index of its non-dominated front among the feasible members (0 is the Pareto front); `None` for
    /// infeasible or failed members.
    pub rank: Option<usize>,
    /// Crowding distance within its front (0 for members without a rank; infinite for a front's extremes).
    #[serde(with = "crate::checks::non_finite")]
    pub crowding: f64,
}

impl Member {
    fn new(x: Vec<f64>) -> Self {
        Self {
            x,
            violation: 0.0,
            objectives: None,
            failed: false,
            rank: None,
            crowding: 0.0,
        }
    }

    /// True when the member is feasible and has objective values.
    pub fn is_ranked_feasible(&self) -> bool {
        self.violation <= 0.0 && self.objectives.is_some()
    }

    /// Constrained-domination class: 0 feasible with objectives, 1 infeasible, 2 failed; and the violation.
    fn class(&self) -> (u8, f64) {
        if self.failed {
            (2, 0.0)
        } else if self.is_ranked_feasible() {
            (0, 0.0)
        } else {
            (1, self.violation)
        }
    }
}

/// Deb's constrained domination of two members: `Less` if `a` constrained-dominates `b`. A feasible member
/// dominates an infeasible one, of two infeasible ones the lower violation dominates, two feasible ones
/// compare by Pareto dominance; a failed evaluation is dominated by every other member.
pub fn constrained_compare(a: &Member, b: &Member) -> Ordering {
    let (ca, va) = a.class();
    let (cb, vb) = b.class();
    match (ca, cb) {
        (0, 0) => pareto_compare(
            a.objectives.as_deref().unwrap_or_default(),
            b.objectives.as_deref().unwrap_or_default(),
        ),
        _ => ca.cmp(&cb).then(va.total_cmp(&vb)),
    }
}

/// Statistics of one generation (after survival).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Nsga2Generation {
    /// Generation index; 0 is the initial population.
    pub generation: usize,
    /// Members of the Pareto front (rank 0).
    pub front_size: usize,
    /// Hypervolume of the front against [`Nsga2Config::reference_point`] (`None` without one).
    pub hypervolume: Option<f64>,
    /// The best value of every objective on the front (`None` when nothing is feasible).
    pub ideal: Option<Vec<f64>>,
    /// Share of feasible members, in [0, 1].
    pub feasible_share: f64,
    /// Smallest total violation in the population (0 when any member is feasible).
    pub min_violation: f64,
    /// Objective evaluations made in this generation (failed ones included).
    pub evaluations: usize,
    /// New chromosomes of this generation that were repaired (Repair method).
    pub repaired: usize,
    /// New chromosomes of this generation that were infeasible and not evaluated (Tournament method).
    pub skipped_infeasible: usize,
    /// Objective evaluations so far.
    pub evaluations_so_far: u64,
    /// Failed evaluations so far.
    pub failed_so_far: u64,
    /// The evaluations of this generation that failed, with their messages.
    pub failures: Vec<EvalFailure>,
}

/// Everything needed to continue a run exactly where it stopped (serialize it with serde).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Nsga2State {
    /// The settings the run was started with.
    pub config: Nsga2Config,
    /// Number of problem variables.
    pub n_variables: usize,
    /// Number of objectives.
    pub n_objectives: usize,
    /// Generations completed (the next generation's index).
    pub completed_generations: usize,
    /// Chromosomes put into the initial population (clamped to the bounds).
    #[serde(default)]
    pub initial: Vec<Vec<f64>>,
    /// The current population, ranked (empty before the first generation).
    pub population: Vec<Member>,
    /// Objective evaluations so far.
    pub evaluations: u64,
    /// Failed evaluations so far.
    pub failed_evaluations: u64,
    /// Statistics of every completed generation.
    pub history: Vec<Nsga2Generation>,
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Nsga2Result {
    /// The final population, ranked.
    pub population: Vec<Member>,
    /// Statistics of every generation.
    pub history: Vec<Nsga2Generation>,
    /// Total objective evaluations.
    pub evaluations: u64,
    /// Total failed evaluations.
    pub failed_evaluations: u64,
}

impl Nsga2Result {
    /// The final non-dominated set: the feasible members of rank 0.
    pub fn front(&self) -> impl Iterator<Item = &Member> {
        self.population.iter().filter(|m| m.rank == Some(0))
    }

    /// The objective values of the final non-dominated set.
    pub fn front_objectives(&self) -> Vec<Vec<f64>> {
        self.front().filter_map(|m| m.objectives.clone()).collect()
    }
}

/// NSGA-II over a [`Problem`] with a [`MultiEvaluator`].
pub struct Nsga2<'a, P: Problem + ?Sized, E: MultiEvaluator + ?Sized> {
    config: Nsga2Config,
    problem: &'a P,
    evaluator: &'a E,
    state: Nsga2State,
}

/// Per-generation counters gathered while assessing the new chromosomes.
#[derive(Default)]
struct Counts {
    evaluations: usize,
    repaired: usize,
    skipped: usize,
    failures: Vec<EvalFailure>,
}

impl<'a, P: Problem + ?Sized, E: MultiEvaluator + ?Sized> Nsga2<'a, P, E> {
    /// A new run. Fails if a setting or the problem's bounds are unusable.
    pub fn new(
        config: Nsga2Config,
        problem: &'a P,
        evaluator: &'a E,
    ) -> Result<Self, OptimizerError> {
        let state = Nsga2State {
            config: config.clone(),
            n_variables: problem.bounds().len(),
            n_objectives: evaluator.n_objectives(),
            completed_generations: 0,
            initial: Vec::new(),
            population: Vec::new(),
            evaluations: 0,
            failed_evaluations: 0,
            history: Vec::new(),
        };
        Self::build(config, state, problem, evaluator)
    }

    /// Puts these chromosomes into the initial population (clamped to the bounds); random ones fill the rest.
    ///
    /// Only allowed before the first generation. Fails if there are more than the population, or one has the
    /// wrong length or a non-finite gene.
    pub fn with_initial(mut self, chromosomes: Vec<Vec<f64>>) -> Result<Self, OptimizerError> {
        if self.state.completed_generations > 0 {
            return Err(OptimizerError::StateMismatch {
                reason: "initial chromosomes can only be given before the first generation".into(),
            });
        }
        if chromosomes.len() > self.config.population {
            return Err(OptimizerError::TooManyInitial {
                given: chromosomes.len(),
                population: self.config.population,
            });
        }
        self.state.initial = checked_initial(chromosomes, self.problem.bounds())?;
        Ok(self)
    }

    /// Continues a run from a checkpoint. `config` must equal the checkpoint's settings except for
    /// `generations`, which may be changed to extend or shorten the run.
    pub fn from_state(
        config: Nsga2Config,
        state: Nsga2State,
        problem: &'a P,
        evaluator: &'a E,
    ) -> Result<Self, OptimizerError> {
        let comparable = Nsga2Config {
            generations: state.config.generations,
            ..config.clone()
        };
        same_settings(&comparable, &state.config, &config)?;
        let n = problem.bounds().len();
        let expected = if state.completed_generations == 0 {
            0
        } else {
            config.population
        };
        if state.n_variables != n
            || state.n_objectives != evaluator.n_objectives()
            || state.population.len() != expected
            || state.history.len() != state.completed_generations
            || state.population.iter().any(|m| m.x.len() != n)
        {
            return Err(OptimizerError::StateMismatch {
                reason: format!(
                    "the checkpoint has {} variables, {} objectives, {} members and {} statistics rows for {} generations; the problem has {n} variables and {} objectives",
                    state.n_variables,
                    state.n_objectives,
                    state.population.len(),
                    state.history.len(),
                    state.completed_generations,
                    evaluator.n_objectives()
                ),
            });
        }
        let mut state = state;
        state.config.generations = config.generations;
        Self::build(config, state, problem, evaluator)
    }

    fn build(
        config: Nsga2Config,
        state: Nsga2State,
        problem: &'a P,
        evaluator: &'a E,
    ) -> Result<Self, OptimizerError> {
        config.validate()?;
        check_bounds(problem.bounds())?;
        if let Some(r) = &config.reference_point
            && r.len() != evaluator.n_objectives()
        {
            return Err(OptimizerError::InvalidConfig {
                field: "reference_point",
                reason: format!(
                    "it has {} coordinates but the evaluator has {} objectives; give one per objective",
                    r.len(),
                    evaluator.n_objectives()
                ),
            });
        }
        Ok(Self {
            config,
            problem,
            evaluator,
            state,
        })
    }

    /// The checkpointable state after the last completed generation.
    pub fn state(&self) -> &Nsga2State {
        &self.state
    }

    /// Consumes the run and returns its state.
    pub fn into_state(self) -> Nsga2State {
        self.state
    }

    /// True when [`Nsga2Config::generations`] generations have been completed.
    pub fn is_done(&self) -> bool {
        self.state.completed_generations >= self.config.generations
    }

    /// Runs the remaining generations and returns the result.
    pub fn run(mut self) -> Result<Nsga2Result, OptimizerError> {
        while !self.is_done() {
            self.next_generation()?;
        }
        Ok(self.result())
    }

    /// The result so far.
    pub fn result(&self) -> Nsga2Result {
        Nsga2Result {
            population: self.state.population.clone(),
            history: self.state.history.clone(),
            evaluations: self.state.evaluations,
            failed_evaluations: self.state.failed_evaluations,
        }
    }

    /// Computes the next generation (the random initial population first): offspring by binary tournament,
    /// SBX and polynomial mutation, then survival of the best `population` of parents and offspring by
    /// constrained non-dominated rank and crowding distance.
    pub fn next_generation(&mut self) -> Result<&Nsga2Generation, OptimizerError> {
        let generation = self.state.completed_generations;
        let mut rng = generation_rng(self.config.seed, self.config.run, generation as u64);
        let candidates = if generation == 0 {
            self.initial(&mut rng)
        } else {
            self.offspring(&mut rng)
        };
        let (offspring, counts) = self.assess_and_evaluate(candidates)?;
        let mut pool = std::mem::take(&mut self.state.population);
        pool.extend(offspring);
        let population = survive(pool, self.config.population);
        self.finish_generation(generation, population, counts);
        Ok(self
            .state
            .history
            .last()
            .expect("a generation was just recorded"))
    }

    fn initial(&self, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
        let bounds = self.problem.bounds();
        let random = self.config.population - self.state.initial.len();
        let mut out = self.state.initial.clone();
        out.extend((0..random).map(|_| uniform_in_box(bounds, rng)));
        out
    }

    fn offspring(&self, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
        let bounds = self.problem.bounds();
        let population = &self.state.population;
        let parents: Vec<&[f64]> = population.iter().map(|m| m.x.as_slice()).collect();
        let variation = Variation {
            crossover_prob: self.config.crossover_prob,
            crossover_var_prob: self.config.crossover_var_prob,
            eta_c: self.config.eta_c,
            eta_m: self.config.eta_m,
            mutation_prob: self.config.mutation_prob_for(bounds.len()),
            eliminate_duplicates: self.config.eliminate_duplicates,
        };
        let mut tournament = Tournament::default();
        breed(
            &parents,
            |rng| tournament.select(population, rng),
            self.config.population,
            bounds,
            &variation,
            rng,
        )
    }

    fn assess_and_evaluate(
        &self,
        candidates: Vec<Vec<f64>>,
    ) -> Result<(Vec<Member>, Counts), OptimizerError> {
        let bounds = self.problem.bounds();
        let mut g = vec![0.0; self.problem.n_constraints()];
        let mut counts = Counts::default();
        let mut members = Vec::with_capacity(candidates.len());
        for x in candidates {
            let mut member = Member::new(x);
            member.violation = checked_violation(self.problem, &member.x, &mut g)?;
            if member.violation > 0.0 && self.config.method == ConstraintHandling::Repair {
                self.problem.repair(&mut member.x)?;
                clamp_to_bounds(&mut member.x, bounds);
                member.violation = checked_violation(self.problem, &member.x, &mut g)?;
                if member.violation > 0.0 {
                    return Err(OptimizerError::RepairLeftInfeasible {
                        violation: member.violation,
                        x: member.x,
                    });
                }
                counts.repaired += 1;
            }
            if member.violation > 0.0 {
                counts.skipped += 1;
            }
            members.push(member);
        }
        let feasible: Vec<usize> = (0..members.len())
            .filter(|&i| members[i].violation <= 0.0)
            .collect();
        if !feasible.is_empty() {
            let batch: Vec<Vec<f64>> = feasible.iter().map(|&i| members[i].x.clone()).collect();
            let results = self.evaluator.evaluate_objectives(&batch);
            evaluator_length(batch.len(), results.len())?;
            counts.evaluations = batch.len();
            let expected = self.state.n_objectives;
            for (&i, result) in feasible.iter().zip(results) {
                let member = &mut members[i];
                match result {
                    Ok(f) if f.len() != expected => {
                        return Err(OptimizerError::ObjectiveCount {
                            expected,
                            got: f.len(),
                        });
                    }
                    Ok(f) if f.iter().all(|v| v.is_finite()) => member.objectives = Some(f),
                    Ok(f) => {
                        member.failed = true;
                        counts.failures.push(EvalFailure {
                            x: member.x.clone(),
                            message: format!("objectives are not all finite ({f:?})"),
                        });
                    }
                    Err(e) => {
                        member.failed = true;
                        counts.failures.push(EvalFailure {
                            x: member.x.clone(),
                            message: e.message,
                        });
                    }
                }
            }
        }
        Ok((members, counts))
    }

    fn finish_generation(&mut self, generation: usize, population: Vec<Member>, counts: Counts) {
        let state = &mut self.state;
        state.evaluations += counts.evaluations as u64;
        state.failed_evaluations += counts.failures.len() as u64;
        let front: Vec<Vec<f64>> = population
            .iter()
            .filter(|m| m.rank == Some(0))
            .filter_map(|m| m.objectives.clone())
            .collect();
        let ideal = (!front.is_empty()).then(|| {
            (0..state.n_objectives)
                .map(|k| front.iter().map(|f| f[k]).fold(f64::INFINITY, f64::min))
                .collect()
        });
        let feasible = population.iter().filter(|m| m.violation <= 0.0).count();
        let stats = Nsga2Generation {
            generation,
            front_size: front.len(),
            hypervolume: self
                .config
                .reference_point
                .as_ref()
                .map(|r| hypervolume(&front, r)),
            ideal,
            feasible_share: feasible as f64 / population.len().max(1) as f64,
            min_violation: population
                .iter()
                .map(|m| m.violation)
                .reduce(f64::min)
                .unwrap_or(0.0),
            evaluations: counts.evaluations,
            repaired: counts.repaired,
            skipped_infeasible: counts.skipped,
            evaluations_so_far: state.evaluations,
            failed_so_far: state.failed_evaluations,
            failures: counts.failures,
        };
        state.population = population;
        state.history.push(stats);
        state.completed_generations = generation + 1;
    }
}

/// Binary tournaments on candidates drawn from random permutations of the population (as pymoo's
/// `TournamentSelection` does, so every member competes about equally often).
#[derive(Default)]
struct Tournament {
    queue: Vec<usize>,
}

impl Tournament {
    /// The winner of one tournament between the next two candidates: constrained domination, then the larger
    /// crowding distance, then a coin flip (pymoo's `binary_tournament` with `comp_by_dom_and_crowding`).
    fn select(&mut self, population: &[Member], rng: &mut ChaCha8Rng) -> usize {
        let a = self.next(population.len(), rng);
        let b = self.next(population.len(), rng);
        let (ma, mb) = (&population[a], &population[b]);
        let order = if ma.is_ranked_feasible() && mb.is_ranked_feasible() {
            constrained_compare(ma, mb).then(mb.crowding.total_cmp(&ma.crowding))
        } else {
            constrained_compare(ma, mb)
        };
        match order {
            Ordering::Less => a,
            Ordering::Greater => b,
            Ordering::Equal => {
                if rng.random::<bool>() {
                    a
                } else {
                    b
                }
            }
        }
    }

    fn next(&mut self, n: usize, rng: &mut ChaCha8Rng) -> usize {
        if self.queue.is_empty() {
            self.queue = (0..n).collect();
            self.queue.shuffle(rng);
            self.queue.reverse();
        }
        self.queue.pop().expect("the queue was just refilled")
    }
}

/// The best `n` members of `pool` by constrained non-dominated rank and crowding distance (pymoo's
/// `RankAndCrowding` with infeasible members after the feasible ones), with their rank and crowding set.
fn survive(pool: Vec<Member>, n: usize) -> Vec<Member> {
    let (mut ranked, mut rest): (Vec<Member>, Vec<Member>) =
        pool.into_iter().partition(Member::is_ranked_feasible);
    let objectives: Vec<Vec<f64>> = ranked
        .iter()
        .map(|m| m.objectives.clone().expect("ranked members are evaluated"))
        .collect();
    let mut chosen: Vec<usize> = Vec::with_capacity(n);
    for (rank, front) in non_dominated_fronts(&objectives).into_iter().enumerate() {
        if chosen.len() >= n {
            break;
        }
        let points: Vec<Vec<f64>> = front.iter().map(|&i| objectives[i].clone()).collect();
        let crowding = crowding_distances(&points);
        for (&i, &c) in front.iter().zip(&crowding) {
            ranked[i].rank = Some(rank);
            ranked[i].crowding = c;
        }
        let mut order: Vec<usize> = (0..front.len()).collect();
        if chosen.len() + front.len() > n {
            order.sort_by(|&a, &b| crowding[b].total_cmp(&crowding[a]));
            order.truncate(n - chosen.len());
        }
        chosen.extend(order.into_iter().map(|k| front[k]));
    }
    let mut survivors: Vec<Member> = Vec::with_capacity(n);
    let mut taken = vec![false; ranked.len()];
    for &i in &chosen {
        taken[i] = true;
    }
    for (member, take) in ranked.into_iter().zip(taken) {
        if take {
            survivors.push(member);
        }
    }
    rest.sort_by(|a, b| {
        a.class()
            .0
            .cmp(&b.class().0)
            .then(a.class().1.total_cmp(&b.class().1))
    });
    for mut member in rest.into_iter().take(n.saturating_sub(survivors.len())) {
        member.rank = None;
        member.crowding = 0.0;
        survivors.push(member);
    }
    survivors
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feasible(objectives: [f64; 2]) -> Member {
        Member {
            objectives: Some(objectives.to_vec()),
            ..Member::new(objectives.to_vec())
        }
    }

    fn infeasible(violation: f64) -> Member {
        Member {
            violation,
            ..Member::new(vec![violation, 0.0])
        }
    }

    /// Worked by hand: front 0 = {(0,4), (1,2), (4,0)}; front 1 = {(1,5), (2,3), (5,1), (3,3.5)} where (3, 3.5)
    /// has the smallest crowding; then infeasible members by violation; a failed one last.
    #[test]
    fn survival_by_rank_crowding_then_violation() {
        let failed = Member {
            failed: true,
            ..Member::new(vec![9.0, 9.0])
        };
        let pool = || {
            vec![
                infeasible(0.5),
                feasible([1.0, 5.0]),
                feasible([0.0, 4.0]),
                failed.clone(),
                feasible([2.0, 3.0]),
                feasible([1.0, 2.0]),
                infeasible(0.1),
                feasible([5.0, 1.0]),
                feasible([4.0, 0.0]),
                feasible([3.0, 3.5]),
                infeasible(2.0),
            ]
        };
        let survivors = survive(pool(), 9);
        let xs: Vec<Vec<f64>> = survivors.iter().map(|m| m.x.clone()).collect();
        assert_eq!(survivors.len(), 9);
        assert_eq!(xs[7], vec![0.1, 0.0], "{xs:?}");
        assert_eq!(xs[8], vec![0.5, 0.0], "{xs:?}");
        assert!(survivors[..7].iter().all(Member::is_ranked_feasible));
        let front0: Vec<&Vec<f64>> = survivors
            .iter()
            .filter(|m| m.rank == Some(0))
            .map(|m| &m.x)
            .collect();
        assert_eq!(front0, [&vec![0.0, 4.0], &vec![1.0, 2.0], &vec![4.0, 0.0]]);

        // Five places: front 0 and the two of front 1 with the largest crowding distance, its extremes (1, 5)
        // and (5, 1) (infinite), kept in pool order.
        let survivors = survive(pool(), 5);
        let xs: Vec<Vec<f64>> = survivors.iter().map(|m| m.x.clone()).collect();
        assert_eq!(
            xs,
            [
                vec![1.0, 5.0],
                vec![0.0, 4.0],
                vec![1.0, 2.0],
                vec![5.0, 1.0],
                vec![4.0, 0.0]
            ]
        );
        // With everything infeasible or failed, the smallest violations survive and the failed one last.
        let survivors = survive(vec![failed.clone(), infeasible(3.0), infeasible(1.0)], 3);
        assert_eq!(survivors[0].violation, 1.0);
        assert!(survivors[2].failed);
    }

    #[test]
    fn constrained_domination() {
        assert_eq!(
            constrained_compare(&feasible([9.0, 9.0]), &infeasible(0.01)),
            Ordering::Less
        );
        assert_eq!(
            constrained_compare(&infeasible(0.2), &infeasible(0.1)),
            Ordering::Greater
        );
        assert_eq!(
            constrained_compare(&feasible([1.0, 2.0]), &feasible([2.0, 1.0])),
            Ordering::Equal
        );
        let failed = Member {
            failed: true,
            ..Member::new(vec![0.0])
        };
        assert_eq!(
            constrained_compare(&failed, &infeasible(1e9)),
            Ordering::Greater
        );
    }
}
