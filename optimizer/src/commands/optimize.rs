//! `optimizer [--fmu FILE] ...`: a new or resumed optimization session.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};

use optimizer::ga::{GaConfig, Survival};
use optimizer::gait::PARAMETERS;
use optimizer::session::{self, Check, Checkpoint, RunControl, Settings};

use super::evaluator;
use crate::cli::{OptimizeArgs, PlantFlags, SurvivalArg, parse_assignments};

/// Runs the optimization described by the arguments (or continues `--resume DIR`).
pub fn run(a: OptimizeArgs) -> Result<()> {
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
                engine: a.plant.engine.unwrap_or_default(),
                metrics: a.metrics.choice()?,
                fitness: a.metrics.fitness()?,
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
            engine: Some(ck.settings.engine),
        },
        &ck.settings.metrics,
        ck.settings.fitness,
    )?;
    // The same gaits on the other engine, for summary.md (per-leg multibodies are a Rapier option).
    let check_engine = ck.settings.engine.other();
    let check_ev = if a.no_engine_check {
        None
    } else {
        Some(evaluator(
            &ck.settings.fmu,
            ck.settings.duration,
            a.threads,
            &ck.settings.fixed,
            PlantFlags {
                rigid_abductors: ck.settings.rigid_abductors,
                per_leg_multibodies: ck.settings.per_leg_multibodies
                    && check_engine == optimizer::session::PlantEngine::Rapier,
                engine: Some(check_engine),
            },
            &ck.settings.metrics,
            ck.settings.fitness,
        )?)
    };
    let check = check_ev.as_ref().map(|evaluator| Check {
        engine: check_engine,
        evaluator,
    });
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
    if !session::run(&dir, ck, &ev, check.as_ref(), &ctl)? {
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
