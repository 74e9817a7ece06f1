//! Standard constrained test problems (Michalewicz/Koziel g06 and g09): the GA reaches the known optimum
//! within 1% with population 100 x 500 generations (pymoo's GA budget).

use evo::benchmarks::{G06, G09};
use evo::ga::{ConstraintHandling, Ga, GaConfig, GaResult, Survival};
use evo::{Evaluator, Problem};

/// pymoo 0.6's GA: SBX eta 15 (crossover probability 0.9, each variable 0.5), polynomial mutation eta 20 with
/// probability 1/n, duplicate elimination, (mu + lambda) survival, Deb's tournament rules.
fn pymoo_config(seed: u64) -> GaConfig {
    GaConfig {
        population: 100,
        generations: 500,
        eta_c: 15.0,
        eta_m: 20.0,
        survival: Survival::MuPlusLambda,
        eliminate_duplicates: true,
        method: ConstraintHandling::Tournament,
        seed,
        ..GaConfig::default()
    }
}

/// Relative distance of the best found to the optimum, after checking feasibility, that nothing beats the known
/// optimum and that the population's best never got worse.
fn relative_error(result: &GaResult, problem: &dyn Problem, optimum: f64) -> f64 {
    let best = result.best.as_ref().expect("a feasible solution was found");
    let mut g = vec![0.0; problem.n_constraints()];
    problem.constraints(&best.x, &mut g);
    assert!(g.iter().all(|&v| v <= 0.0), "best is infeasible: g = {g:?}");
    let f = best.value().unwrap();
    assert!(
        f >= optimum - 1e-6 * optimum.abs(),
        "best {f} is below the known optimum {optimum}: a constraint is wrong"
    );
    let bests: Vec<f64> = result.history.iter().filter_map(|s| s.best).collect();
    assert!(
        bests.windows(2).all(|w| w[1] <= w[0]),
        "the best got worse between generations"
    );
    assert_eq!(result.history.len(), 500);
    (f - optimum).abs() / optimum.abs()
}

fn run<T: Problem + Evaluator>(problem: &T, config: GaConfig, optimum: f64) -> f64 {
    let result = Ga::new(config, problem, problem).unwrap().run().unwrap();
    relative_error(&result, problem, optimum)
}

#[test]
fn g06_reaches_the_optimum_within_one_percent() {
    let e = run(&G06, pymoo_config(0), G06::OPTIMUM);
    assert!(e < 0.01, "seed 0: {:.3}% from the optimum", e * 100.0);
}

/// g06's feasible region is a thin crescent ending at the optimum: single runs scatter around 1%
/// (seeds 0..10 gave 0.55% to 1.43%), so the typical run is checked too.
#[test]
fn g06_median_of_ten_seeds_is_within_one_percent() {
    let mut errors: Vec<f64> = (0..10)
        .map(|seed| run(&G06, pymoo_config(seed), G06::OPTIMUM))
        .collect();
    errors.sort_by(f64::total_cmp);
    let median = 0.5 * (errors[4] + errors[5]);
    assert!(
        median < 0.01,
        "median {:.3}%, all {errors:?}",
        median * 100.0
    );
    assert!(errors[9] < 0.03, "worst {:.3}%", errors[9] * 100.0);
}

#[test]
fn g09_reaches_the_optimum_within_one_percent_for_ten_seeds() {
    for seed in 0..10 {
        let e = run(&G09, pymoo_config(seed), G09::OPTIMUM);
        assert!(e < 0.01, "seed {seed}: {:.3}% from the optimum", e * 100.0);
    }
}

/// The paper's scheme (generational replacement, elitism 1, SBX eta 20, no duplicate elimination) on g09.
#[test]
fn g09_with_the_generational_default_scheme() {
    let config = GaConfig {
        population: 100,
        generations: 500,
        seed: 0,
        ..GaConfig::default()
    };
    assert_eq!(config.survival, Survival::Generational);
    let e = run(&G09, config, G09::OPTIMUM);
    assert!(e < 0.01, "{:.3}% from the optimum", e * 100.0);
}
