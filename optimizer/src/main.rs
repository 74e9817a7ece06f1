//! `optimizer`: tune a CPG FMU's crawl gait on the ERS-7 plant with a genetic algorithm.
//!
//! ```text
//! optimizer --fmu cpg.fmu [--method tournament|repair|both] [--population 50] [--generations 50] [--runs 1]
//!           [--seed N] [--duration 12] [--seed-gait] [--threads N] [--out DIR] [--resume DIR]
//! optimizer simulate --fmu cpg.fmu [--set muFL=900 ...] [--params best.json] [--duration 12] [--csv FILE]
//! optimizer bench --fmu cpg.fmu [--population 50] [--generations 50] [--duration 12]
//! ```

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand, ValueEnum};

use optimizer::evaluate::GaitEvaluator;
use optimizer::ga::{ConstraintHandling, GaConfig, Survival};
use optimizer::gait::{Fitness, PARAMETERS};
use optimizer::session::{self, Checkpoint, PlantEngine, RunControl, Settings, method_name};
use sim::master::{MasterConfig, resolve_parameters};
use sim::plant::PlantConfig;

#[derive(Parser, Debug)]
#[command(
    name = "optimizer",
    version,
    about = "Optimize the crawl gait of a CPG FMU on a simulated Sony AIBO ERS-7",
    long_about = "Runs a genetic algorithm (SBX crossover, polynomial mutation, bound projection) over the 7 CPG \
parameters muFL, OFL, muHL, OHL, omega_sw, KFL, KHL of an FMI 2.0 Co-Simulation FMU. Every chromosome is \
co-simulated with a model of the ERS-7 (Rapier, or with --engine tree our faster tree simulator) at 1 ms and scored by velocity, vibration and stability margin. \
Constraints on the posture are handled by repair or by Deb's tournament rules.\n\nExample: optimizer --fmu \
target/fmu/cpg.fmu --method both --runs 30 --seed-gait",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    optimize: OptimizeArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Simulate one gait and print its metrics (optionally write the trajectory).
    Simulate(SimulateArgs),
    /// Time one GA run per method and print the wall times.
    Bench(BenchArgs),
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
enum MethodArg {
    /// Deb's tournament rules: infeasible chromosomes are never simulated.
    Tournament,
    /// Infeasible chromosomes are repaired (O and K moved) and simulated.
    Repair,
    /// Both, one after the other (the paper's comparison).
    Both,
}

impl MethodArg {
    fn methods(self) -> Vec<ConstraintHandling> {
        match self {
            MethodArg::Tournament => vec![ConstraintHandling::Tournament],
            MethodArg::Repair => vec![ConstraintHandling::Repair],
            MethodArg::Both => vec![ConstraintHandling::Tournament, ConstraintHandling::Repair],
        }
    }
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
enum SurvivalArg {
    /// Offspring replace the population, the best `--elitism` parents survive.
    Generational,
    /// Parents and offspring compete; the best `--population` survive (pymoo's GA).
    MuPlusLambda,
}

#[derive(Args, Debug)]
struct OptimizeArgs {
    /// The CPG FMU to optimize (e.g. target/fmu/cpg.fmu, built by `cargo xtask fmu`).
    #[arg(long, value_name = "FILE")]
    fmu: Option<PathBuf>,
    /// Constraint handling.
    #[arg(long, value_enum, default_value = "tournament")]
    method: MethodArg,
    /// Chromosomes per generation.
    #[arg(long, default_value_t = 50)]
    population: usize,
    /// Generations per run (including the initial population).
    #[arg(long, default_value_t = 50)]
    generations: usize,
    /// Independent runs per method [default: 1]. With --resume: raise the session's runs per
    /// method (adds runs to a finished session).
    #[arg(long)]
    runs: Option<usize>,
    /// Random seed: the same seed gives the same result for any thread count.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Simulated seconds per evaluation.
    #[arg(long, default_value_t = 12.0)]
    duration: f64,
    /// Put the FMU's start values (the hand-tuned gait) into the first population, as the paper does.
    #[arg(long)]
    seed_gait: bool,
    /// Evaluation threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Output folder (default results/<timestamp>).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Continue an interrupted session in DIR with its settings.
    #[arg(long, value_name = "DIR", conflicts_with = "out")]
    resume: Option<PathBuf>,
    /// Set an FMU parameter before every evaluation (repeatable), e.g. --set knee_swing_lift=30.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Override a parameter's bounds (repeatable), e.g. --bound omega_sw=2:8. Default: the FMU's min/max.
    #[arg(long = "bound", value_name = "NAME=LO:HI")]
    bound: Vec<String>,
    /// Crossover probability per pair.
    #[arg(long, default_value_t = 0.9)]
    crossover_prob: f64,
    /// SBX distribution index.
    #[arg(long, default_value_t = 20.0)]
    eta_c: f64,
    /// Mutation probability per variable (default 1/7).
    #[arg(long)]
    mutation_prob: Option<f64>,
    /// Polynomial mutation distribution index.
    #[arg(long, default_value_t = 20.0)]
    eta_m: f64,
    /// Best parents kept each generation (generational survival).
    #[arg(long, default_value_t = 1)]
    elitism: usize,
    /// Survival scheme.
    #[arg(long, value_enum, default_value = "generational")]
    survival: SurvivalArg,
    #[command(flatten)]
    plant: PlantFlags,
    /// For tests: stop as if interrupted after this many generations.
    #[arg(long, hide = true)]
    halt_after: Option<usize>,
}

#[derive(Args, Debug)]
struct SimulateArgs {
    /// The CPG FMU.
    #[arg(long, value_name = "FILE")]
    fmu: PathBuf,
    /// Set a parameter (repeatable), e.g. --set muFL=900 --set OFL=-10.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Take parameters from a best.json written by the optimizer (--set wins).
    #[arg(long, value_name = "FILE")]
    params: Option<PathBuf>,
    /// Simulated seconds.
    #[arg(long, default_value_t = 12.0)]
    duration: f64,
    /// Write the trajectory (every 1 ms step) to this CSV file.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    #[command(flatten)]
    plant: PlantFlags,
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// The CPG FMU.
    #[arg(long, value_name = "FILE")]
    fmu: PathBuf,
    /// Methods to time.
    #[arg(long, value_enum, default_value = "both")]
    method: MethodArg,
    /// Chromosomes per generation.
    #[arg(long, default_value_t = 50)]
    population: usize,
    /// Generations.
    #[arg(long, default_value_t = 50)]
    generations: usize,
    /// Simulated seconds per evaluation.
    #[arg(long, default_value_t = 12.0)]
    duration: f64,
    /// Evaluation threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    plant: PlantFlags,
}

/// Plant options shared by optimize, simulate and bench (both make a step cheaper; see
/// sim/benches/README.md).
#[derive(Args, Debug, Clone, Copy)]
struct PlantFlags {
    /// Faster plant: abductors (J2) rigid at 0 instead of servoed (they are held at 0 in this gait anyway).
    #[arg(long)]
    rigid_abductors: bool,
    /// Faster plant (about 0.7x the cost per step): one multibody per leg, the trunk made of four welded quarters (it flexes up to 0.1 deg).
    #[arg(long)]
    per_leg_multibodies: bool,
    /// Physics engine: rapier (Rapier multibody) or tree (our reduced-coordinate simulator, several times faster; see models/README.md).
    #[arg(long, value_enum, default_value_t = PlantEngine::Rapier)]
    engine: PlantEngine,
}

fn parse_assignments(items: &[String]) -> Result<Vec<(String, f64)>> {
    items
        .iter()
        .map(|s| {
            let (k, v) = s
                .split_once('=')
                .with_context(|| format!("'{s}' is not NAME=VALUE"))?;
            let v: f64 = v
                .trim()
                .parse()
                .with_context(|| format!("'{v}' in '{s}' is not a number"))?;
            Ok((k.trim().to_string(), v))
        })
        .collect()
}

fn evaluator(
    fmu: &Path,
    duration: f64,
    threads: usize,
    fixed: &[(String, f64)],
    flags: PlantFlags,
) -> Result<GaitEvaluator> {
    if !fmu.exists() {
        bail!(
            "{} does not exist: build the CPG FMU with `cargo xtask fmu` (it writes target/fmu/cpg.fmu)",
            fmu.display()
        );
    }
    let master = MasterConfig {
        duration,
        ..MasterConfig::default()
    };
    let plant = PlantConfig {
        rigid_abductors: flags.rigid_abductors,
        per_leg_multibodies: flags.per_leg_multibodies,
        engine: flags.engine.to_sim(),
        ..PlantConfig::default()
    };
    let ev = GaitEvaluator::new(fmu, plant, master, Fitness::default(), threads)?;
    let fixed = resolve_parameters(ev.fmu().model_description(), fixed)?;
    Ok(ev.with_fixed(fixed))
}

fn optimize(a: OptimizeArgs) -> Result<()> {
    let (dir, ck) = if let Some(dir) = &a.resume {
        let mut ck = Checkpoint::load(dir)?;
        if let Some(f) = &a.fmu {
            ck.settings.fmu = f.clone();
        }
        if let Some(runs) = a.runs {
            ck.set_runs(runs)?;
        }
        (dir.clone(), ck)
    } else {
        let Some(fmu) = a.fmu.clone() else {
            bail!("give the FMU to optimize with --fmu FILE (build ours with `cargo xtask fmu`)");
        };
        let runs = a.runs.unwrap_or(1);
        if runs == 0 {
            bail!("--runs must be at least 1");
        }
        if a.duration.is_nan() || a.duration <= 0.0 {
            bail!(
                "--duration must be a positive number of seconds, got {}",
                a.duration
            );
        }
        let ga = GaConfig {
            population: a.population,
            generations: a.generations,
            crossover_prob: a.crossover_prob,
            eta_c: a.eta_c,
            mutation_prob: a.mutation_prob,
            eta_m: a.eta_m,
            elitism: a.elitism,
            survival: match a.survival {
                SurvivalArg::Generational => Survival::Generational,
                SurvivalArg::MuPlusLambda => Survival::MuPlusLambda,
            },
            seed: a.seed,
            ..GaConfig::default()
        };
        ga.validate()?;
        let dir = a.out.clone().unwrap_or_else(|| {
            PathBuf::from("results")
                .join(chrono::Local::now().format("%Y-%m-%dT%H-%M-%S").to_string())
        });
        if dir.join("checkpoint.json").exists() {
            bail!(
                "{} already holds a session: continue it with --resume {} or choose another --out",
                dir.display(),
                dir.display()
            );
        }
        (
            dir,
            Checkpoint::new(Settings {
                fmu,
                methods: a.method.methods(),
                runs,
                ga,
                duration: a.duration,
                seed_gait: a.seed_gait,
                bounds: vec![],
                fixed: parse_assignments(&a.set)?,
                rigid_abductors: a.plant.rigid_abductors,
                per_leg_multibodies: a.plant.per_leg_multibodies,
                engine: a.plant.engine,
            }),
        )
    };
    let mut ck = ck;
    let ev = evaluator(
        &ck.settings.fmu,
        ck.settings.duration,
        a.threads,
        &ck.settings.fixed,
        PlantFlags {
            rigid_abductors: ck.settings.rigid_abductors,
            per_leg_multibodies: ck.settings.per_leg_multibodies,
            engine: ck.settings.engine,
        },
    )?;
    if ck.settings.bounds.is_empty() {
        let mut bounds: Vec<(f64, f64)> = ev
            .parameter_specs()
            .iter()
            .map(|p| (p.min, p.max))
            .collect();
        for (name, range) in a.bound.iter().map(|b| b.split_once('=').unwrap_or((b, ""))) {
            let i = PARAMETERS
                .iter()
                .position(|p| *p == name)
                .with_context(|| format!("--bound {name}: not one of {}", PARAMETERS.join(", ")))?;
            let (lo, hi) = range
                .split_once(':')
                .and_then(|(l, h)| Some((l.parse::<f64>().ok()?, h.parse::<f64>().ok()?)))
                .with_context(|| format!("--bound {name}={range}: expected LO:HI"))?;
            if lo.is_nan() || hi.is_nan() || lo > hi {
                bail!("--bound {name}={range}: LO must not exceed HI");
            }
            bounds[i] = (lo, hi);
        }
        for (i, (lo, hi)) in bounds.iter().enumerate() {
            if !(lo.is_finite() && hi.is_finite()) {
                bail!(
                    "the FMU declares no finite min/max for {}: give one with --bound {}=LO:HI",
                    PARAMETERS[i],
                    PARAMETERS[i]
                );
            }
        }
        ck.settings.bounds = bounds;
    }
    let s = &ck.settings;
    eprintln!(
        "optimizing {} with {} on {} thread(s): {} run(s) x {} x {} generations, {} s evaluations -> {}",
        s.fmu.display(),
        s.methods_label(),
        ev.threads(),
        s.runs,
        s.ga.population,
        s.ga.generations,
        s.duration,
        dir.display()
    );
    let ctl = RunControl {
        halt_after: a.halt_after,
        progress: std::io::stderr().is_terminal(),
    };
    let t0 = Instant::now();
    if !session::run(&dir, ck, &ev, &ctl)? {
        eprintln!(
            "halted; continue with: optimizer --resume {}",
            dir.display()
        );
        return Ok(());
    }
    let text = std::fs::read_to_string(dir.join("summary.md")).unwrap_or_default();
    println!("{text}");
    eprintln!(
        "done in {:.1} s ({} simulations); results in {}",
        t0.elapsed().as_secs_f64(),
        ev.simulations(),
        dir.display()
    );
    Ok(())
}

fn simulate(a: SimulateArgs) -> Result<()> {
    let mut values: Vec<(String, f64)> = vec![];
    if let Some(p) = &a.params {
        let text =
            std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
        let best: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{} is not JSON", p.display()))?;
        let params = best
            .get("parameters")
            .and_then(|v| v.as_object())
            .with_context(|| {
                format!(
                    "{} has no \"parameters\" object (is it a best.json?)",
                    p.display()
                )
            })?;
        for (k, v) in params {
            let v = v
                .as_f64()
                .with_context(|| format!("{}: parameter {k} is not a number", p.display()))?;
            values.push((k.clone(), v));
        }
    }
    values.extend(parse_assignments(&a.set)?);
    if a.duration.is_nan() || a.duration <= 0.0 {
        bail!(
            "--duration must be a positive number of seconds, got {}",
            a.duration
        );
    }
    let ev = evaluator(&a.fmu, a.duration, 1, &values, a.plant)?;
    // The chromosome is the FMU's start values; the --set/--params values are applied before it, so put them
    // into the chromosome too.
    let x: Vec<f64> = ev
        .parameter_specs()
        .iter()
        .map(|p| {
            values
                .iter()
                .rev()
                .find(|(k, _)| *k == p.name)
                .map(|(_, v)| *v)
                .or(p.start)
                .unwrap_or(0.5 * (p.min + p.max))
        })
        .collect();
    let t0 = Instant::now();
    let metrics = match &a.csv {
        None => ev.simulate(&x)?,
        Some(path) => {
            let mut w = csv::Writer::from_path(path)
                .with_context(|| format!("creating {}", path.display()))?;
            let mut header = vec!["time".to_string()];
            for kind in ["target", "angle"] {
                for j in ["hip", "knee"] {
                    for leg in sim::plant::LEGS {
                        header.push(format!("{kind}_{j}_{leg}"));
                    }
                }
            }
            for h in [
                "trunk_x", "trunk_y", "trunk_z", "roll", "pitch", "yaw", "com_x", "com_y",
            ] {
                header.push(h.into());
            }
            for leg in sim::plant::LEGS {
                header.push(format!("contact_{leg}"));
            }
            w.write_record(&header)?;
            let mut err = None;
            let mut row: Vec<String> = Vec::with_capacity(header.len());
            let m = ev.simulate_observed(&x, &mut |f| {
                row.clear();
                row.push(format!("{:.3}", f.time));
                for j in [f.targets, f.angles] {
                    for v in j.hip.iter().chain(j.knee.iter()) {
                        row.push(format!("{:.6}", v));
                    }
                }
                let s = f.sensors;
                for v in s
                    .trunk_position
                    .iter()
                    .chain(s.orientation.iter())
                    .chain(s.com[..2].iter())
                {
                    row.push(format!("{:.6}", v));
                }
                for c in s.paw_contact {
                    row.push(if c { "1".into() } else { "0".into() });
                }
                if let Err(e) = w.write_record(&row) {
                    err.get_or_insert(e);
                }
            })?;
            if let Some(e) = err {
                return Err(e).with_context(|| format!("writing {}", path.display()));
            }
            w.flush()?;
            m
        }
    };
    let wall = t0.elapsed().as_secs_f64();
    let fitness = ev.fitness_of(&metrics);
    println!("parameters:");
    for (p, v) in ev.parameter_specs().iter().zip(&x) {
        println!("  {:<9} {v}", p.name);
    }
    println!(
        "metrics over {:.2} s (sampled every 30 ms):",
        metrics.duration
    );
    println!("  velocity           {:.4} m/s", metrics.velocity);
    println!("  vibration          {:.4} g", metrics.vibration);
    println!(
        "  WSM mean / min     {:.2} / {:.2} mm",
        metrics.wsm_mean, metrics.wsm_min
    );
    println!(
        "  static margin mean / min  {:.2} / {:.2} mm",
        metrics.static_margin_mean, metrics.static_margin_min
    );
    println!(
        "  duty factor (paw contact) FL {:.3}  FR {:.3}  HL {:.3}  HR {:.3}",
        metrics.duty_factor[0],
        metrics.duty_factor[1],
        metrics.duty_factor[2],
        metrics.duty_factor[3]
    );
    match metrics.fall {
        None => println!("  fall               no"),
        Some(f) => println!(
            "  fall               yes, at {:.2} s: {:?}",
            f.time, f.reason
        ),
    }
    // The exact value too, so a best.json can be checked against a re-simulation.
    println!("  fitness            {fitness:.4}  (exactly {fitness:?})");
    eprintln!(
        "simulated {:.1} s in {:.2} s wall ({:.1}x real time)",
        a.duration,
        wall,
        a.duration / wall
    );
    if let Some(p) = &a.csv {
        eprintln!("trajectory: {}", p.display());
    }
    Ok(())
}

fn bench(a: BenchArgs) -> Result<()> {
    let ev = evaluator(&a.fmu, a.duration, a.threads, &[], a.plant)?;
    println!(
        "GA bench: population {} x {} generations, {} s evaluations, {} thread(s)",
        a.population,
        a.generations,
        a.duration,
        ev.threads()
    );
    for method in a.method.methods() {
        let dir = tempfile::tempdir()?;
        let ck = Checkpoint::new(Settings {
            fmu: a.fmu.clone(),
            methods: vec![method],
            runs: 1,
            ga: GaConfig {
                population: a.population,
                generations: a.generations,
                seed: a.seed,
                ..GaConfig::default()
            },
            duration: a.duration,
            seed_gait: false,
            rigid_abductors: a.plant.rigid_abductors,
            per_leg_multibodies: a.plant.per_leg_multibodies,
            engine: a.plant.engine,
            bounds: ev
                .parameter_specs()
                .iter()
                .map(|p| (p.min, p.max))
                .collect(),
            fixed: vec![],
        });
        let sims0 = ev.simulations();
        let t0 = Instant::now();
        session::run(
            dir.path(),
            ck,
            &ev,
            &RunControl {
                halt_after: None,
                progress: false,
            },
        )?;
        let wall = t0.elapsed().as_secs_f64();
        let sims = ev.simulations() - sims0;
        println!(
            "{:<10} {wall:8.1} s wall, {sims} simulations, {:.3} s per simulation ({:.1} simulated s per wall s)",
            method_name(method),
            wall / sims.max(1) as f64,
            sims as f64 * a.duration / wall
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Simulate(a)) => simulate(a),
        Some(Command::Bench(a)) => bench(a),
        None => optimize(cli.optimize),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
