//! What the next run of a restart scheme looks like: its regime, population size, initial step size and
//! iteration limit, from the runs before it (IPOP and BIPOP as pycma's `fmin` implements them).

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::{Restarts, StopReason};

/// The kind of a run within a restart scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Regime {
    /// The first run, with the default (or given) population.
    First,
    /// A run of the IPOP regime: population `lambda_0 * 2^k`, full initial step size.
    Large,
    /// A BIPOP run with a small population and step size: `lambda = lambda_0 (lambda_large / lambda_0)^(U^2)`,
    /// `sigma = sigma_0 * 10^(-2 U')`, and at most half the large regime's evaluations so far.
    Small,
}

/// A finished run of the restart scheme.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Index of the run (0 is the first).
    pub index: usize,
    /// Its regime.
    pub regime: Regime,
    /// Its population size.
    pub lambda: usize,
    /// Its initial step size (fraction of the bound range).
    pub sigma0: f64,
    /// Iterations it made.
    pub iterations: usize,
    /// Objective evaluations it made.
    pub evaluations: u64,
    /// Its best penalized fitness.
    pub best: Option<f64>,
    /// Why it ended.
    pub stop: Vec<StopReason>,
}

/// Settings of the next run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPlan {
    /// Its regime.
    pub regime: Regime,
    /// Population size.
    pub lambda: usize,
    /// Initial step size relative to the configured `sigma0`.
    pub sigma_factor: f64,
    /// Iteration limit.
    pub max_iterations: f64,
}

/// The scheme's inputs that do not change between runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scheme {
    /// Restart scheme.
    pub restarts: Restarts,
    /// Large-regime restarts allowed after the first run.
    pub max_restarts: usize,
    /// The first run's population before rounding (`4 + 3 ln n`, or the given population).
    pub lambda_base: f64,
    /// The first run's iteration limit, kept for the large runs.
    pub max_iterations: f64,
}

impl Scheme {
    /// pycma's default iteration limit `100 + 150 (n + 3)^2 // sqrt(lambda)` for the first run's population.
    pub fn default_max_iterations(n: usize, lambda_base: f64) -> f64 {
        100.0 + (150.0 * ((n + 3) * (n + 3)) as f64 / lambda_base.sqrt()).floor()
    }

    /// True when the runs in `done` leave no restart (pycma: runs minus small runs exceed the restarts).
    pub fn exhausted(&self, done: &[RunSummary]) -> bool {
        let small = done.iter().filter(|r| r.regime == Regime::Small).count();
        !done.is_empty()
            && (self.restarts == Restarts::None || done.len() - small > self.max_restarts)
    }

    /// The plan of the run after those in `done`, drawing BIPOP's two uniform numbers from `rng` (the step-size
    /// factor first, as pycma does).
    pub fn next<R: Rng + ?Sized>(&self, done: &[RunSummary], rng: &mut R) -> RunPlan {
        let index = done.len();
        let first = RunPlan {
            regime: Regime::First,
            lambda: self.lambda_base.floor() as usize,
            sigma_factor: 1.0,
            max_iterations: self.max_iterations,
        };
        if index == 0 || self.restarts == Restarts::None {
            return first;
        }
        let small_runs = done.iter().filter(|r| r.regime == Regime::Small).count();
        let large_evaluations: u64 = done
            .iter()
            .filter(|r| r.regime == Regime::Large)
            .map(|r| r.evaluations)
            .sum();
        let small_evaluations: u64 = done
            .iter()
            .filter(|r| r.regime != Regime::Large)
            .map(|r| r.evaluations)
            .sum();
        let large_plan = |small_runs: usize| {
            let multiplier = 2f64.powi((index - small_runs) as i32);
            RunPlan {
                regime: Regime::Large,
                lambda: (self.lambda_base * multiplier).floor() as usize,
                sigma_factor: 1.0,
                max_iterations: self.max_iterations,
            }
        };
        match self.restarts {
            Restarts::None => first,
            Restarts::Ipop => large_plan(0),
            Restarts::Bipop if small_evaluations < large_evaluations.max(1) => {
                let small_runs = small_runs + 1;
                let sigma_factor = 0.01f64.powf(rng.random::<f64>());
                let multiplier = 2f64.powi((index - small_runs) as i32);
                let u: f64 = rng.random();
                let lambda = ((self.lambda_base * multiplier.powf(u * u)).floor() as usize).max(2);
                RunPlan {
                    regime: Regime::Small,
                    lambda,
                    sigma_factor,
                    max_iterations: self
                        .max_iterations
                        .min(0.5 * large_evaluations as f64 / lambda as f64),
                }
            }
            Restarts::Bipop => large_plan(small_runs),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generation_rng;

    fn summary(regime: Regime, lambda: usize, evaluations: u64) -> RunSummary {
        RunSummary {
            index: 0,
            regime,
            lambda,
            sigma0: 0.25,
            iterations: 0,
            evaluations,
            best: None,
            stop: vec![StopReason::TolFun],
        }
    }

    /// pycma's IPOP on n = 7 runs populations 9, 19, 39, 78, 157 (the real 4 + 3 ln 7 = 9.84 doubled, then
    /// rounded down) with the first run's 4882 iterations as the limit of all.
    #[test]
    fn ipop_doubles_the_real_valued_default_population() {
        let lambda_base = super::super::parameters::default_population_real(7);
        let scheme = Scheme {
            restarts: Restarts::Ipop,
            max_restarts: 9,
            lambda_base,
            max_iterations: Scheme::default_max_iterations(7, lambda_base),
        };
        assert_eq!(scheme.max_iterations, 4882.0);
        let mut done = Vec::new();
        let mut lambdas = Vec::new();
        let mut rng = generation_rng(0, 0, 0);
        for _ in 0..5 {
            let plan = scheme.next(&done, &mut rng);
            lambdas.push(plan.lambda);
            done.push(summary(plan.regime, plan.lambda, 1000));
        }
        assert_eq!(lambdas, [9, 19, 39, 78, 157]);
        assert!(!scheme.exhausted(&done));
    }

    /// BIPOP alternates: after the first run the large regime (fewer evaluations there), then small runs
    /// until they have spent as much, each with a population between lambda_0 and the last large one.
    #[test]
    fn bipop_balances_the_two_regimes() {
        let scheme = Scheme {
            restarts: Restarts::Bipop,
            max_restarts: 3,
            lambda_base: 9.837,
            max_iterations: 4882.0,
        };
        let mut rng = generation_rng(1, 0, 0);
        let first = scheme.next(&[], &mut rng);
        assert_eq!((first.regime, first.lambda), (Regime::First, 9));
        let mut done = vec![summary(Regime::First, 9, 2800)];
        let second = scheme.next(&done, &mut rng);
        assert_eq!((second.regime, second.lambda), (Regime::Large, 19));
        done.push(summary(Regime::Large, 19, 6000));
        let third = scheme.next(&done, &mut rng);
        assert_eq!(third.regime, Regime::Small);
        assert!((9..=19).contains(&third.lambda), "{third:?}");
        assert!((0.01..=1.0).contains(&third.sigma_factor));
        assert!(third.max_iterations <= 0.5 * 6000.0 / third.lambda as f64);
        done.push(summary(Regime::Small, third.lambda, 3500));
        assert_eq!(scheme.next(&done, &mut rng).regime, Regime::Large);
        // Small runs do not count against max_restarts (3): first + 3 large runs use them up.
        done.push(summary(Regime::Large, 39, 12000));
        assert!(!scheme.exhausted(&done));
        done.push(summary(Regime::Large, 78, 24000));
        assert!(scheme.exhausted(&done));
    }
}
