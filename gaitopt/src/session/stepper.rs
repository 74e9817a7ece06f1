//! The optimizer of one run of a session ([`Stepper`]), whichever the method: the session steps it one
//! generation at a time, records what the generation did and saves its state, the same for every method.

use anyhow::{Result, bail};
use evo::cmaes::{Cmaes, CmaesConfig};
use evo::ga::{Ga, GaConfig, GenerationStats};
use evo::{Evaluator, Individual};

use super::checkpoint::RunState;
use super::settings::Settings;
use crate::gait::GaitProblem;
use crate::method::Method;

/// The optimizer of one run.
pub(super) enum Stepper<'a, E: Evaluator> {
    /// The GA ([`Method::Tournament`], [`Method::Repair`]).
    Ga(Box<Ga<'a, GaitProblem, E>>),
    /// CMA-ES ([`Method::Cmaes`]).
    Cmaes(Box<Cmaes<'a, GaitProblem, E>>),
}

/// How a run begins: continued from its saved state, or new (seeded with the hand-tuned gait when the
/// session says so).
pub(super) enum Start<'h> {
    /// From the state its checkpoint file holds.
    Resumed(RunState),
    /// New; `Some` puts this chromosome (the hand-tuned gait) into the first population (the GA) or makes it
    /// the first mean (CMA-ES).
    New(Option<&'h [f64]>),
}

impl<'a, E: Evaluator> Stepper<'a, E> {
    /// The optimizer of run `run` of `method` in a session of settings `s`, on `problem` and `evaluator`.
    pub(super) fn start(
        s: &Settings,
        method: Method,
        run: usize,
        problem: &'a GaitProblem,
        evaluator: &'a E,
        start: Start,
    ) -> Result<Self> {
        match method {
            Method::Tournament | Method::Repair => {
                let config = GaConfig {
                    method: method.constraint_handling(),
                    run: run as u64,
                    ..s.ga.clone()
                };
                Ok(Stepper::Ga(Box::new(match start {
                    Start::Resumed(RunState::Ga(state)) => {
                        Ga::from_state(config, *state, problem, evaluator)?
                    }
                    Start::Resumed(_) => bail!(wrong_state(method, run)),
                    Start::New(hand) => {
                        let ga = Ga::new(config, problem, evaluator)?;
                        match hand {
                            Some(x) => ga.with_initial(vec![x.to_vec()])?,
                            None => ga,
                        }
                    }
                })))
            }
            Method::Cmaes => {
                let mut config = cmaes_config(s, run);
                Ok(Stepper::Cmaes(Box::new(match start {
                    Start::Resumed(RunState::Cmaes(state)) => {
                        config.initial_mean = state.config.initial_mean.clone();
                        Cmaes::from_state(config, *state, problem, evaluator)?
                    }
                    Start::Resumed(_) => bail!(wrong_state(method, run)),
                    Start::New(hand) => {
                        config.initial_mean = hand.map(<[f64]>::to_vec);
                        Cmaes::new(config, problem, evaluator)?
                    }
                })))
            }
        }
    }

    /// Whether the run has ended (its generations done, or, for CMA-ES, its budget spent or no restart left).
    pub(super) fn is_done(&self) -> bool {
        match self {
            Stepper::Ga(ga) => ga.is_done(),
            Stepper::Cmaes(es) => es.is_done(),
        }
    }

    /// Runs one generation; its statistics.
    pub(super) fn next_generation(&mut self) -> Result<GenerationStats> {
        Ok(match self {
            Stepper::Ga(ga) => ga.next_generation()?.clone(),
            Stepper::Cmaes(es) => es.next_generation()?.stats.clone(),
        })
    }

    /// The state to save after a generation.
    pub(super) fn state(&self) -> RunState {
        match self {
            Stepper::Ga(ga) => RunState::Ga(Box::new(ga.state().clone())),
            Stepper::Cmaes(es) => RunState::Cmaes(Box::new(es.state().clone())),
        }
    }

    /// The fitness values of the current population (the GA's population; CMA-ES's last generation, whose
    /// samples it does not keep, gives none).
    pub(super) fn population_values(&self) -> Vec<f64> {
        match self {
            Stepper::Ga(ga) => ga
                .state()
                .population
                .iter()
                .filter_map(|i| i.value())
                .collect(),
            Stepper::Cmaes(_) => vec![],
        }
    }

    /// The best feasible chromosome found so far.
    pub(super) fn best(&self) -> Option<Individual> {
        match self {
            Stepper::Ga(ga) => ga.result().best,
            Stepper::Cmaes(es) => es.state().best.clone(),
        }
    }
}

/// CMA-ES's settings for run `run` of a session: the session's (population, restarts), its seed, this run's
/// random stream and the session's budget in simulations.
fn cmaes_config(s: &Settings, run: usize) -> CmaesConfig {
    CmaesConfig {
        seed: s.ga.seed,
        run: run as u64,
        max_evaluations: Some(s.budget()),
        ..s.cmaes.clone().unwrap_or_default()
    }
}

/// The error of a run file whose state is of another method than the run's.
fn wrong_state(method: Method, run: usize) -> String {
    format!(
        "the saved state of {} run {} is not a {} state: the checkpoint was edited; remove runs/{}-{run}.json to start that run afresh",
        method.name(),
        run + 1,
        method.name(),
        method.name()
    )
}
