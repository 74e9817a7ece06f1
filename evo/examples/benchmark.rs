//! Runs the crate's CMA-ES or NSGA-II on the standard test problems of [`evo::benchmarks`] for a range of
//! seeds and prints one JSON line per seed: what evo/benchmarks/compare_pycma.py and compare_pymoo.py compare
//! with pycma and pymoo.
//!
//! ```text
//! cargo run --release -p evo --example benchmark -- cmaes FUNCTION DIM RESTARTS SEEDS [MAX_EVALUATIONS]
//! cargo run --release -p evo --example benchmark -- cmaes-constrained g06|g09 SEEDS
//! cargo run --release -p evo --example benchmark -- nsga2 zdt1|zdt2|zdt3|dtlz2 POPULATION GENERATIONS SEEDS
//! ```
//!
//! FUNCTION is sphere, ellipsoid, rosenbrock or rastrigin (on [-5, 5]^DIM, Rastrigin on [-5.12, 5.12]^DIM),
//! RESTARTS none, ipop or bipop, SEEDS a range `FIRST..END` (end excluded). CMA-ES runs stop at the target
//! (1e-8 for the functions, the optimum within 1e-4 relative for g06 and g09) and report the evaluations they
//! made; NSGA-II runs report the final hypervolume against the reference point 1.1 in every objective.

use std::ops::Range;
use std::process::ExitCode;

use evo::benchmarks::{Function, G06, G09, MultiObjective, Unconstrained};
use evo::cmaes::{Cmaes, CmaesConfig, CmaesResult, Restarts};
use evo::nsga2::{Nsga2, Nsga2Config, hypervolume};
use evo::{Evaluator, OptimizerError, Problem};

/// Target of the unconstrained functions (their minimum is 0).
const TARGET: f64 = 1e-8;
/// Relative distance to the known optimum that counts as reaching it on g06 and g09.
const CONSTRAINED_TOLERANCE: f64 = 1e-4;
/// Hypervolume reference point coordinate (every objective).
const REFERENCE: f64 = 1.1;

fn seeds(arg: &str) -> Result<Range<u64>, String> {
    let (a, b) = arg
        .split_once("..")
        .ok_or_else(|| format!("seeds `{arg}` are not a range FIRST..END"))?;
    let parse = |s: &str| {
        s.parse::<u64>()
            .map_err(|e| format!("seed `{s}` is not a number: {e}"))
    };
    Ok(parse(a)?..parse(b)?)
}

fn restarts(arg: &str) -> Result<Restarts, String> {
    match arg {
        "none" => Ok(Restarts::None),
        "ipop" => Ok(Restarts::Ipop),
        "bipop" => Ok(Restarts::Bipop),
        _ => Err(format!("restarts `{arg}` is not none, ipop or bipop")),
    }
}

fn cmaes_line<T: Problem + Evaluator>(
    problem: &T,
    config: CmaesConfig,
) -> Result<String, OptimizerError> {
    let seed = config.seed;
    let target = config.target.expect("benchmark runs have a target");
    let result: CmaesResult = Cmaes::new(config, problem, problem)?.run()?;
    let best = result.best.as_ref().and_then(|b| b.value());
    let reached = best.is_some_and(|f| f <= target);
    let lambdas: Vec<usize> = result
        .runs
        .iter()
        .map(|r| r.lambda)
        .chain(result.history.last().map(|g| g.lambda))
        .collect();
    Ok(format!(
        "{{\"seed\": {seed}, \"evaluations\": {}, \"reached\": {reached}, \"best\": {}, \"runs\": {}, \"lambdas\": {lambdas:?}}}",
        result.evaluations,
        best.map_or("null".to_string(), |f| format!("{f:e}")),
        result.runs.len() + usize::from(result.finish != Some(evo::cmaes::Finish::Restarts)),
    ))
}

fn run(args: &[String]) -> Result<(), String> {
    let fail = |e: OptimizerError| e.to_string();
    match args.first().map(String::as_str) {
        Some("cmaes") if args.len() >= 5 => {
            let function = Function::from_name(&args[1])
                .ok_or_else(|| format!("unknown function `{}`", args[1]))?;
            let dim: usize = args[2].parse().map_err(|e| format!("DIM: {e}"))?;
            let half = if function == Function::Rastrigin {
                5.12
            } else {
                5.0
            };
            let problem = Unconstrained::new(function, dim, -half, half);
            let max_evaluations = args
                .get(5)
                .map(|s| {
                    s.parse::<u64>()
                        .map_err(|e| format!("MAX_EVALUATIONS: {e}"))
                })
                .transpose()?;
            for seed in seeds(&args[4])? {
                let config = CmaesConfig {
                    restarts: restarts(&args[3])?,
                    target: Some(TARGET),
                    max_evaluations,
                    seed,
                    ..CmaesConfig::default()
                };
                println!("{}", cmaes_line(&problem, config).map_err(fail)?);
            }
        }
        Some("cmaes-constrained") if args.len() >= 3 => {
            for seed in seeds(&args[2])? {
                let line = match args[1].as_str() {
                    "g06" => cmaes_line(&G06, constrained_config(G06::OPTIMUM, seed)),
                    "g09" => cmaes_line(&G09, constrained_config(G09::OPTIMUM, seed)),
                    other => return Err(format!("unknown constrained problem `{other}`")),
                };
                println!("{}", line.map_err(fail)?);
            }
        }
        Some("nsga2") if args.len() >= 5 => {
            let kind = MultiObjective::from_name(&args[1])
                .ok_or_else(|| format!("unknown problem `{}`", args[1]))?;
            let population: usize = args[2].parse().map_err(|e| format!("POPULATION: {e}"))?;
            let generations: usize = args[3].parse().map_err(|e| format!("GENERATIONS: {e}"))?;
            let problem = kind.problem();
            let reference = vec![REFERENCE; kind.objectives()];
            for seed in seeds(&args[4])? {
                let config = Nsga2Config {
                    population,
                    generations,
                    seed,
                    ..Nsga2Config::default()
                };
                let result = Nsga2::new(config, &problem, &problem)
                    .map_err(fail)?
                    .run()
                    .map_err(fail)?;
                let front = result.front_objectives();
                println!(
                    "{{\"seed\": {seed}, \"hypervolume\": {:e}, \"front\": {}, \"evaluations\": {}}}",
                    hypervolume(&front, &reference),
                    front.len(),
                    result.evaluations
                );
            }
        }
        _ => return Err("usage: see the top of evo/examples/benchmark.rs".into()),
    }
    Ok(())
}

/// Deb's rules in the ranking, IPOP restarts, stop at the optimum within 1e-4.
fn constrained_config(optimum: f64, seed: u64) -> CmaesConfig {
    CmaesConfig {
        restarts: Restarts::Ipop,
        target: Some(optimum + CONSTRAINED_TOLERANCE * optimum.abs()),
        max_evaluations: Some(200_000),
        seed,
        ..CmaesConfig::default()
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("benchmark: {e}");
            ExitCode::FAILURE
        }
    }
}
