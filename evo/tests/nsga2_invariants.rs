//! Invariants of evo::nsga2: the hypervolume agrees with pymoo's, constrained domination keeps infeasible
//! chromosomes out of the evaluator and off the final front, the front is non-dominated, and a run is the
//! same for any evaluator thread count and when resumed from its JSON state.

use evo::benchmarks::MultiObjective;
use evo::nsga2::{Nsga2, Nsga2Config, Nsga2State, hypervolume, pareto_compare};
use evo::{EvalError, MultiEvaluator, OptimizerError, Problem, RepairError};
use rayon::prelude::*;

/// Random point sets (numpy seed 7, rounded to 3 decimals) and their hypervolume by pymoo 0.6.2's
/// `HV(ref_point=[1.1] * m)`.
#[test]
fn hypervolume_matches_pymoo() {
    let two: Vec<Vec<f64>> = [
        [0.076, 0.78],
        [0.438, 0.723],
        [0.978, 0.538],
        [0.501, 0.072],
        [0.268, 0.5],
        [0.679, 0.804],
        [0.381, 0.066],
        [0.288, 0.91],
        [0.213, 0.452],
        [0.931, 0.025],
        [0.601, 0.95],
        [0.23, 0.548],
        [0.909, 0.133],
        [0.523, 0.75],
        [0.669, 0.468],
        [0.205, 0.491],
        [0.372, 0.477],
        [0.366, 0.838],
        [0.769, 0.314],
        [0.573, 0.276],
        [0.453, 0.353],
        [0.657, 0.37],
        [0.459, 0.719],
        [0.413, 0.906],
        [0.18, 0.741],
        [0.422, 0.426],
        [0.634, 0.523],
        [0.415, 0.001],
        [0.092, 0.709],
        [0.524, 0.696],
    ]
    .iter()
    .map(|p| p.to_vec())
    .collect();
    assert!((hypervolume(&two, &[1.1, 1.1]) - 0.9510100000000002).abs() < 1e-12);
    let three: Vec<Vec<f64>> = [
        [0.955, 0.683, 0.053],
        [0.309, 0.593, 0.235],
        [0.965, 0.945, 0.848],
        [0.472, 0.841, 0.131],
        [0.309, 0.463, 0.742],
        [0.486, 0.137, 0.344],
        [0.324, 0.3, 0.166],
        [0.415, 0.448, 0.775],
        [0.796, 0.522, 0.461],
        [0.778, 0.887, 0.675],
        [0.8, 0.939, 0.041],
        [0.876, 0.277, 0.476],
        [0.797, 0.717, 0.147],
        [0.659, 0.069, 0.357],
        [0.813, 0.428, 0.6],
        [0.728, 0.821, 0.761],
        [0.007, 0.42, 0.463],
        [0.055, 0.541, 0.608],
        [0.828, 0.942, 0.128],
        [0.23, 0.659, 0.132],
        [0.224, 0.575, 0.17],
        [0.782, 0.857, 0.034],
        [0.533, 0.797, 0.975],
        [0.274, 0.169, 0.877],
        [0.909, 0.198, 0.442],
        [0.719, 0.845, 0.168],
        [0.665, 0.808, 0.55],
        [0.165, 0.036, 0.282],
        [0.808, 0.045, 0.008],
        [0.362, 0.064, 0.149],
        [0.023, 0.525, 0.697],
        [0.427, 0.135, 0.331],
        [0.59, 0.941, 0.993],
        [0.242, 0.011, 0.831],
        [0.927, 0.459, 0.771],
        [0.866, 0.61, 0.873],
        [0.024, 0.272, 0.277],
        [0.121, 0.911, 0.03],
        [0.673, 0.071, 0.361],
        [0.418, 0.181, 0.521],
    ]
    .iter()
    .map(|p| p.to_vec())
    .collect();
    assert!((hypervolume(&three, &[1.1, 1.1, 1.1]) - 1.1004240490000006).abs() < 1e-12);
}

/// Srinivas & Deb's SRN: two objectives, two constraints, the front partly on a constraint boundary.
struct Srn;
impl Problem for Srn {
    fn bounds(&self) -> &[(f64, f64)] {
        &[(-20.0, 20.0), (-20.0, 20.0)]
    }
    fn n_constraints(&self) -> usize {
        2
    }
    fn constraints(&self, x: &[f64], g: &mut [f64]) {
        g[0] = (x[0] * x[0] + x[1] * x[1] - 225.0) / 225.0;
        g[1] = (x[0] - 3.0 * x[1] + 10.0) / 10.0;
    }
    fn repair(&self, _x: &mut [f64]) -> Result<(), RepairError> {
        Err(RepairError::Unsupported)
    }
}
impl MultiEvaluator for Srn {
    fn n_objectives(&self) -> usize {
        2
    }
    fn evaluate_objectives(&self, batch: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalError>> {
        let mut g = [0.0; 2];
        batch
            .iter()
            .map(|x| {
                self.constraints(x, &mut g);
                assert!(
                    g.iter().all(|&v| v <= 0.0),
                    "infeasible {x:?} was evaluated"
                );
                Ok(vec![
                    2.0 + (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2),
                    9.0 * x[0] - (x[1] - 1.0).powi(2),
                ])
            })
            .collect()
    }
}

#[test]
fn constrained_domination_keeps_infeasible_points_out() {
    let config = Nsga2Config {
        population: 60,
        generations: 80,
        seed: 1,
        ..Nsga2Config::default()
    };
    let result = Nsga2::new(config, &Srn, &Srn).unwrap().run().unwrap();
    let front: Vec<_> = result.front().collect();
    assert_eq!(
        front.len(),
        60,
        "the whole population should be feasible and non-dominated"
    );
    let mut g = [0.0; 2];
    for m in &front {
        Srn.constraints(&m.x, &mut g);
        assert!(g.iter().all(|&v| v <= 0.0));
    }
    for a in &front {
        for b in &front {
            assert_ne!(
                pareto_compare(
                    a.objectives.as_ref().unwrap(),
                    b.objectives.as_ref().unwrap()
                ),
                std::cmp::Ordering::Less
            );
        }
    }
    let skipped: usize = result.history.iter().map(|h| h.skipped_infeasible).sum();
    assert!(
        skipped > 0,
        "the initial population of SRN has infeasible members"
    );
    // SRN's Pareto set is x1 = -2.5, 2.5 <= x2 <= 14.79: the front spreads along it.
    let x1_mean = front.iter().map(|m| m.x[0]).sum::<f64>() / front.len() as f64;
    let x2: Vec<f64> = front.iter().map(|m| m.x[1]).collect();
    assert!((x1_mean + 2.5).abs() < 0.5, "mean x1 {x1_mean}");
    assert!(x2.iter().cloned().fold(f64::INFINITY, f64::min) < 4.0);
    assert!(x2.iter().cloned().fold(0.0, f64::max) > 13.0);
}

/// ZDT1 evaluated on a rayon pool of `threads` threads.
struct Threaded {
    pool: rayon::ThreadPool,
}
impl MultiEvaluator for Threaded {
    fn n_objectives(&self) -> usize {
        2
    }
    fn evaluate_objectives(&self, batch: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalError>> {
        self.pool.install(|| {
            batch
                .par_iter()
                .map(|x| Ok(MultiObjective::Zdt1.values(x)))
                .collect()
        })
    }
}

fn zdt1_config() -> Nsga2Config {
    Nsga2Config {
        population: 40,
        generations: 30,
        reference_point: Some(vec![1.1, 1.1]),
        seed: 9,
        run: 1,
        ..Nsga2Config::default()
    }
}

#[test]
fn same_result_for_any_thread_count_and_after_resume() {
    let zdt1 = MultiObjective::Zdt1.problem();
    let reference = Nsga2::new(zdt1_config(), &zdt1, &zdt1)
        .unwrap()
        .run()
        .unwrap();
    for threads in [1, 3] {
        let threaded = Threaded {
            pool: rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap(),
        };
        let result = Nsga2::new(zdt1_config(), &zdt1, &threaded)
            .unwrap()
            .run()
            .unwrap();
        assert_eq!(result, reference, "{threads} threads");
    }
    for stop_after in [1, 12] {
        let mut nsga2 = Nsga2::new(zdt1_config(), &zdt1, &zdt1).unwrap();
        for _ in 0..stop_after {
            nsga2.next_generation().unwrap();
        }
        let state: Nsga2State =
            serde_json::from_str(&serde_json::to_string(nsga2.state()).unwrap()).unwrap();
        let resumed = Nsga2::from_state(zdt1_config(), state, &zdt1, &zdt1)
            .unwrap()
            .run()
            .unwrap();
        assert_eq!(resumed, reference, "resumed after {stop_after}");
    }
    let hv: Vec<f64> = reference
        .history
        .iter()
        .map(|h| h.hypervolume.unwrap())
        .collect();
    assert!(hv[29] > hv[0] + 0.1, "hypervolume {} -> {}", hv[0], hv[29]);
}

#[test]
fn a_wrong_number_of_objectives_is_an_error() {
    struct Short;
    impl MultiEvaluator for Short {
        fn n_objectives(&self) -> usize {
            3
        }
        fn evaluate_objectives(&self, batch: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalError>> {
            batch.iter().map(|_| Ok(vec![1.0, 2.0])).collect()
        }
    }
    let zdt1 = MultiObjective::Zdt1.problem();
    let err = Nsga2::new(Nsga2Config::default(), &zdt1, &Short)
        .unwrap()
        .run()
        .unwrap_err();
    assert_eq!(
        err,
        OptimizerError::ObjectiveCount {
            expected: 3,
            got: 2
        }
    );
    let err = Nsga2::new(
        Nsga2Config {
            reference_point: Some(vec![1.0]),
            ..Nsga2Config::default()
        },
        &zdt1,
        &zdt1,
    )
    .err()
    .unwrap();
    assert!(err.to_string().contains("reference_point"), "{err}");
}
