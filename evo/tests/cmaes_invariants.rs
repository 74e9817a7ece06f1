//! Invariants of evo::cmaes: the covariance stays symmetric positive definite, step-size adaptation grows
//! sigma on a linear function, bounds hold and do not keep the search from an optimum on a bound, Deb's rules
//! never evaluate an infeasible sample, the budget is exact, IPOP's populations are pycma's, and a run is the
//! same for any evaluator thread count or batch split and when resumed from its JSON state.

use std::sync::Mutex;

use evo::benchmarks::{Function, G06, Unconstrained};
use evo::cmaes::{
    Cmaes, CmaesConfig, CmaesResult, CmaesState, Finish, Restarts, StopReason, Tolerances,
};
use evo::{ConstraintHandling, EvalError, Evaluator, OptimizerError, Problem, RepairError};
use nalgebra::{DMatrix, SymmetricEigen};
use rayon::prelude::*;

/// Runs `config` to the end, checking after every generation that C is symmetric, positive definite and
/// equal to `B D^2 B^T`.
fn run_checking_covariance<P: Problem, E: Evaluator>(
    config: CmaesConfig,
    problem: &P,
    evaluator: &E,
) -> CmaesResult {
    let mut cmaes = Cmaes::new(config, problem, evaluator).unwrap();
    let mut checked = 0;
    while !cmaes.is_done() {
        cmaes.next_generation().unwrap();
        let Some(run) = &cmaes.state().current else {
            continue;
        };
        let d = &run.distribution;
        let n = d.dimension();
        let c = DMatrix::from_row_slice(n, n, &d.covariance);
        assert_eq!(c, c.transpose(), "C is not symmetric");
        let eigen = SymmetricEigen::new(c.clone());
        let (lo, hi) = eigen
            .eigenvalues
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        assert!(lo > 0.0, "C has eigenvalue {lo} (largest {hi})");
        let b = DMatrix::from_row_slice(n, n, &d.eigenvectors);
        let d2 = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
            n,
            d.axis_lengths.iter().map(|a| a * a),
        ));
        let rebuilt = &b * d2 * b.transpose();
        assert!(
            (rebuilt - &c).abs().max() <= 1e-9 * hi,
            "B D^2 B^T differs from C"
        );
        checked += 1;
    }
    assert!(checked > 10);
    cmaes.result()
}

#[test]
fn covariance_stays_symmetric_positive_definite_on_ill_conditioned_problems() {
    for function in [Function::Ellipsoid, Function::Rosenbrock] {
        let problem = Unconstrained::new(function, 10, -5.0, 5.0);
        let config = CmaesConfig {
            restarts: Restarts::None,
            target: Some(1e-10),
            seed: 3,
            ..CmaesConfig::default()
        };
        let result = run_checking_covariance(config, &problem, &problem);
        assert_eq!(result.finish, Some(Finish::Target), "{function:?}");
        // The ellipsoid's condition 1e6 is learned: the axis ratio approaches 1e3.
        if function == Function::Ellipsoid {
            let ratio = result.history.last().unwrap().axis_ratio;
            assert!(ratio > 300.0 && ratio < 3000.0, "axis ratio {ratio}");
        }
    }
}

/// f(x) = x_0 on a box far larger than the steps: cumulative step-size adaptation must make sigma grow
/// geometrically (the evolution path is longer than expected under random selection).
#[test]
fn step_size_grows_on_a_linear_function() {
    struct Linear;
    impl Problem for Linear {
        fn bounds(&self) -> &[(f64, f64)] {
            &[(-1e6, 1e6); 5]
        }
        fn n_constraints(&self) -> usize {
            0
        }
        fn constraints(&self, _x: &[f64], _g: &mut [f64]) {}
        fn repair(&self, _x: &mut [f64]) -> Result<(), RepairError> {
            Err(RepairError::Unsupported)
        }
    }
    impl Evaluator for Linear {
        fn evaluate(&self, batch: &[Vec<f64>]) -> Vec<Result<f64, EvalError>> {
            batch.iter().map(|x| Ok(x[0])).collect()
        }
    }
    for active in [true, false] {
        let config = CmaesConfig {
            sigma0: 1e-7,
            initial_mean: Some(vec![0.0; 5]),
            restarts: Restarts::None,
            active,
            max_evaluations: Some(8 * 40),
            tolerances: Tolerances {
                fac_up_x: f64::INFINITY,
                ..Tolerances::default()
            },
            ..CmaesConfig::default()
        };
        let result = Cmaes::new(config, &Linear, &Linear).unwrap().run().unwrap();
        let sigmas: Vec<f64> = result.history.iter().map(|g| g.sigma).collect();
        assert!(
            sigmas[39] > 1e3 * 1e-7,
            "active {active}: sigma went from 1e-7 to {:e} in 40 iterations",
            sigmas[39]
        );
        let increases = sigmas.windows(2).filter(|w| w[1] > w[0]).count();
        assert!(
            increases >= 30,
            "sigma grew in only {increases} of 39 iterations"
        );
    }
}

/// (x - upper)^2 summed: the optimum is the upper corner of the box. The bound transformation must not keep
/// the search away from it, and no evaluated point may leave the box.
#[test]
fn optimum_on_the_bounds_is_reached_and_bounds_hold() {
    struct Corner {
        seen_outside: Mutex<bool>,
    }
    const BOUNDS: [(f64, f64); 4] = [(0.0, 5.0), (-2.0, 1.0), (10.0, 11.0), (-3.0, 3.0)];
    impl Problem for Corner {
        fn bounds(&self) -> &[(f64, f64)] {
            &BOUNDS
        }
        fn n_constraints(&self) -> usize {
            0
        }
        fn constraints(&self, _x: &[f64], _g: &mut [f64]) {}
        fn repair(&self, _x: &mut [f64]) -> Result<(), RepairError> {
            Err(RepairError::Unsupported)
        }
    }
    impl Evaluator for Corner {
        fn evaluate(&self, batch: &[Vec<f64>]) -> Vec<Result<f64, EvalError>> {
            for x in batch {
                if x.iter().zip(&BOUNDS).any(|(v, &(l, u))| *v < l || *v > u) {
                    *self.seen_outside.lock().unwrap() = true;
                }
            }
            batch
                .iter()
                .map(|x| Ok(x.iter().zip(&BOUNDS).map(|(v, b)| (v - b.1).powi(2)).sum()))
                .collect()
        }
    }
    let corner = Corner {
        seen_outside: Mutex::new(false),
    };
    for seed in 0..5 {
        let config = CmaesConfig {
            target: Some(1e-12),
            restarts: Restarts::None,
            seed,
            ..CmaesConfig::default()
        };
        let result = Cmaes::new(config, &corner, &corner).unwrap().run().unwrap();
        assert_eq!(result.finish, Some(Finish::Target), "seed {seed}");
    }
    assert!(!*corner.seen_outside.lock().unwrap());
}

/// g06 with Deb's rules: no infeasible chromosome reaches the evaluator, infeasible samples are counted,
/// and the optimum is reached within 1e-4.
#[test]
fn deb_rules_never_evaluate_an_infeasible_sample() {
    struct Checked;
    impl Evaluator for Checked {
        fn evaluate(&self, batch: &[Vec<f64>]) -> Vec<Result<f64, EvalError>> {
            let mut g = [0.0; 2];
            for x in batch {
                G06.constraints(x, &mut g);
                assert!(
                    g.iter().all(|&v| v <= 0.0),
                    "infeasible {x:?} was evaluated"
                );
            }
            G06.evaluate(batch)
        }
    }
    let config = CmaesConfig {
        restarts: Restarts::Ipop,
        target: Some(G06::OPTIMUM * (1.0 - 1e-4)),
        max_evaluations: Some(50_000),
        seed: 1,
        ..CmaesConfig::default()
    };
    let result = Cmaes::new(config, &G06, &Checked).unwrap().run().unwrap();
    assert_eq!(result.finish, Some(Finish::Target));
    let skipped: usize = result
        .history
        .iter()
        .map(|g| g.stats.skipped_infeasible)
        .sum();
    assert!(skipped > 0);
}

/// A disc constraint with a radial repair: with the Repair method every sample is evaluated, all of them
/// feasible, and the run converges to the constrained optimum on the circle.
#[test]
fn repair_evaluates_only_repaired_feasible_points() {
    struct Disc;
    impl Problem for Disc {
        fn bounds(&self) -> &[(f64, f64)] {
            &[(-3.0, 3.0), (-3.0, 3.0)]
        }
        fn n_constraints(&self) -> usize {
            1
        }
        fn constraints(&self, x: &[f64], g: &mut [f64]) {
            g[0] = x[0] * x[0] + x[1] * x[1] - 1.0;
        }
        fn repair(&self, x: &mut [f64]) -> Result<(), RepairError> {
            let r = (x[0] * x[0] + x[1] * x[1]).sqrt();
            x[0] /= r * (1.0 + 1e-12);
            x[1] /= r * (1.0 + 1e-12);
            Ok(())
        }
    }
    impl Evaluator for Disc {
        fn evaluate(&self, batch: &[Vec<f64>]) -> Vec<Result<f64, EvalError>> {
            batch
                .iter()
                .map(|x| {
                    assert!(x[0] * x[0] + x[1] * x[1] <= 1.0);
                    Ok((x[0] - 2.0).powi(2) + (x[1] - 2.0).powi(2))
                })
                .collect()
        }
    }
    let config = CmaesConfig {
        method: ConstraintHandling::Repair,
        restarts: Restarts::None,
        max_evaluations: Some(2000),
        seed: 2,
        ..CmaesConfig::default()
    };
    let result = Cmaes::new(config, &Disc, &Disc).unwrap().run().unwrap();
    let repaired: usize = result.history.iter().map(|g| g.stats.repaired).sum();
    let skipped: usize = result
        .history
        .iter()
        .map(|g| g.stats.skipped_infeasible)
        .sum();
    assert!(
        repaired > 100 && skipped == 0,
        "{repaired} repaired, {skipped} skipped"
    );
    let best = result.best.unwrap();
    let optimum = std::f64::consts::FRAC_1_SQRT_2;
    assert!(
        (best.x[0] - optimum).abs() < 1e-3 && (best.x[1] - optimum).abs() < 1e-3,
        "{:?}",
        best.x
    );
}

#[test]
fn the_budget_is_spent_exactly() {
    let problem = Unconstrained::new(Function::Rastrigin, 7, -5.12, 5.12);
    for budget in [1u64, 100, 2500] {
        let config = CmaesConfig {
            max_evaluations: Some(budget),
            seed: 4,
            ..CmaesConfig::default()
        };
        let result = Cmaes::new(config, &problem, &problem)
            .unwrap()
            .run()
            .unwrap();
        assert_eq!(result.evaluations, budget);
        assert_eq!(result.finish, Some(Finish::Budget));
    }
}

/// pycma's IPOP on Rastrigin in 7-D: populations 9, 19, 39, ... and every run but the last ends by a
/// convergence criterion.
#[test]
fn ipop_restarts_with_pycma_populations() {
    let problem = Unconstrained::new(Function::Rastrigin, 7, -5.12, 5.12);
    let config = CmaesConfig {
        restarts: Restarts::Ipop,
        max_restarts: 3,
        target: Some(-1.0),
        seed: 5,
        ..CmaesConfig::default()
    };
    let result = Cmaes::new(config, &problem, &problem)
        .unwrap()
        .run()
        .unwrap();
    let lambdas: Vec<usize> = result.runs.iter().map(|r| r.lambda).collect();
    assert_eq!(lambdas, [9, 19, 39, 78]);
    assert_eq!(result.finish, Some(Finish::Restarts));
    for run in &result.runs {
        assert!(
            run.stop.iter().any(|s| matches!(
                s,
                StopReason::TolFun
                    | StopReason::TolFunHist
                    | StopReason::Stagnation
                    | StopReason::TolX
            )),
            "{run:?}"
        );
    }
}

/// Evaluates a batch on a rayon pool of `threads` threads, in chunks of `chunk` (standing for MPI ranks that
/// each get a share of the batch), in reverse chunk order.
struct Spread {
    pool: rayon::ThreadPool,
    chunk: usize,
}
impl Spread {
    fn new(threads: usize, chunk: usize) -> Self {
        Self {
            pool: rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap(),
            chunk,
        }
    }
}
impl Evaluator for Spread {
    fn evaluate(&self, batch: &[Vec<f64>]) -> Vec<Result<f64, EvalError>> {
        let mut chunks: Vec<(usize, Vec<Result<f64, EvalError>>)> = self.pool.install(|| {
            batch
                .par_chunks(self.chunk)
                .enumerate()
                .rev()
                .map(|(i, xs)| (i, G06.evaluate(xs)))
                .collect()
        });
        chunks.sort_by_key(|(i, _)| *i);
        chunks.into_iter().flat_map(|(_, r)| r).collect()
    }
}

fn config_for_reproducibility() -> CmaesConfig {
    CmaesConfig {
        restarts: Restarts::Bipop,
        max_evaluations: Some(6000),
        seed: 11,
        run: 2,
        ..CmaesConfig::default()
    }
}

#[test]
fn same_result_for_any_thread_count_and_batch_split() {
    let reference = Cmaes::new(config_for_reproducibility(), &G06, &G06)
        .unwrap()
        .run()
        .unwrap();
    assert!(
        reference.runs.len() >= 2,
        "the run should restart at least once"
    );
    for (threads, chunk) in [(1, 1), (4, 3), (2, 7)] {
        let spread = Spread::new(threads, chunk);
        let result = Cmaes::new(config_for_reproducibility(), &G06, &spread)
            .unwrap()
            .run()
            .unwrap();
        assert_eq!(result, reference, "{threads} threads, chunks of {chunk}");
    }
    let other_run = CmaesConfig {
        run: 3,
        ..config_for_reproducibility()
    };
    let other = Cmaes::new(other_run, &G06, &G06).unwrap().run().unwrap();
    assert_ne!(other.best, reference.best);
}

#[test]
fn resume_from_json_equals_the_uninterrupted_run() {
    let reference = Cmaes::new(config_for_reproducibility(), &G06, &G06)
        .unwrap()
        .run()
        .unwrap();
    // Stop at several points (inside a run and right after a restart), serialize, resume.
    let restart_generation = reference
        .history
        .iter()
        .position(|g| !g.stop.is_empty())
        .unwrap()
        + 1;
    for stop_after in [1, 17, restart_generation, restart_generation + 3] {
        let mut cmaes = Cmaes::new(config_for_reproducibility(), &G06, &G06).unwrap();
        for _ in 0..stop_after {
            cmaes.next_generation().unwrap();
        }
        let json = serde_json::to_string(cmaes.state()).unwrap();
        let state: CmaesState = serde_json::from_str(&json).unwrap();
        let resumed = Cmaes::from_state(config_for_reproducibility(), state, &G06, &G06)
            .unwrap()
            .run()
            .unwrap();
        assert_eq!(resumed, reference, "resumed after {stop_after} generations");
    }
}

/// A run finished by its budget, resumed with a larger budget, goes on from where it stopped and spends the
/// new budget; a finished run cannot make another generation; other setting changes are refused.
#[test]
fn resume_extends_the_budget_and_refuses_other_changes() {
    let short = CmaesConfig {
        max_evaluations: Some(3000),
        ..config_for_reproducibility()
    };
    let mut cmaes = Cmaes::new(short.clone(), &G06, &G06).unwrap();
    while !cmaes.is_done() {
        cmaes.next_generation().unwrap();
    }
    let state = cmaes.into_state();
    assert_eq!(state.evaluations, 3000);
    let mut finished = Cmaes::from_state(short.clone(), state.clone(), &G06, &G06).unwrap();
    assert!(matches!(
        finished.next_generation(),
        Err(OptimizerError::Finished { .. })
    ));
    let extended = Cmaes::from_state(config_for_reproducibility(), state.clone(), &G06, &G06)
        .unwrap()
        .run()
        .unwrap();
    assert_eq!(extended.evaluations, 6000);
    assert_eq!(extended.finish, Some(Finish::Budget));
    assert_eq!(extended.history[..state.history.len()], state.history[..]);
    let changed = CmaesConfig {
        sigma0: 0.3,
        ..short
    };
    let err = Cmaes::from_state(changed, state, &G06, &G06).err().unwrap();
    assert!(matches!(err, OptimizerError::StateMismatch { .. }), "{err}");
}

#[test]
fn bad_settings_are_refused_with_their_name() {
    let problem = Unconstrained::new(Function::Sphere, 3, -1.0, 1.0);
    let cases = [
        (
            CmaesConfig {
                population: Some(1),
                ..CmaesConfig::default()
            },
            "population",
        ),
        (
            CmaesConfig {
                sigma0: 0.0,
                ..CmaesConfig::default()
            },
            "sigma0",
        ),
        (
            CmaesConfig {
                sigma0: f64::NAN,
                ..CmaesConfig::default()
            },
            "sigma0",
        ),
        (
            CmaesConfig {
                max_evaluations: Some(0),
                ..CmaesConfig::default()
            },
            "max_evaluations",
        ),
    ];
    for (config, field) in cases {
        let err = Cmaes::new(config, &problem, &problem).err().unwrap();
        assert!(
            matches!(err, OptimizerError::InvalidConfig { field: f, .. } if f == field),
            "{err}"
        );
    }
    let err = Cmaes::new(
        CmaesConfig {
            initial_mean: Some(vec![0.0; 2]),
            ..CmaesConfig::default()
        },
        &problem,
        &problem,
    )
    .err()
    .unwrap();
    assert!(err.to_string().contains("initial mean"), "{err}");
}
