//! One module per subcommand; `main.rs` only parses and dispatches.

pub mod bench;
pub mod optimize;
pub mod simulate;

use std::path::Path;

use anyhow::{Context, Result, bail};
use clap::ValueEnum;

use optimizer::evaluate::GaitEvaluator;
use optimizer::gait::Fitness;
use optimizer::isolate::WorkerCommand;
use sim::master::{MasterConfig, resolve_parameters};
use sim::plant::PlantConfig;

use crate::cli::PlantFlags;

/// The GA's evaluator for an FMU with the plant options and fixed parameters of a command.
pub fn evaluator(
    fmu: &Path,
    duration: f64,
    threads: usize,
    fixed: &[(String, f64)],
    flags: PlantFlags,
) -> Result<GaitEvaluator> {
    evaluator_with(fmu, duration, threads, fixed, flags, false)
}

/// [`evaluator`], with `isolate`: each evaluation thread's FMU instance in a child process (`--isolate`), this
/// program re-run as `__isolated-worker` with the same FMU, duration, plant flags and `--set` values.
pub fn evaluator_with(
    fmu: &Path,
    duration: f64,
    threads: usize,
    fixed: &[(String, f64)],
    flags: PlantFlags,
    isolate: bool,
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
    let ev = if isolate {
        let worker = worker_command(fmu, duration, fixed, flags)?;
        GaitEvaluator::new_isolated(fmu, plant, master, Fitness::default(), threads, worker)?
    } else {
        GaitEvaluator::new(fmu, plant, master, Fitness::default(), threads)?
    };
    let fixed = resolve_parameters(ev.fmu().model_description(), fixed)?;
    Ok(ev.with_fixed(fixed))
}

/// How `--isolate` starts a worker: this executable with the hidden `__isolated-worker` subcommand and the
/// settings that make its evaluator the same as ours.
fn worker_command(
    fmu: &Path,
    duration: f64,
    fixed: &[(String, f64)],
    flags: PlantFlags,
) -> Result<WorkerCommand> {
    let program = std::env::current_exe()
        .context("--isolate: finding this program to start its worker processes")?;
    let engine = flags
        .engine
        .to_possible_value()
        .map(|v| v.get_name().to_string())
        .context("engine name")?;
    let mut args = vec![
        "__isolated-worker".to_string(),
        "--fmu".into(),
        fmu.display().to_string(),
        "--duration".into(),
        format!("{duration:?}"),
        "--engine".into(),
        engine,
    ];
    if flags.rigid_abductors {
        args.push("--rigid-abductors".into());
    }
    if flags.per_leg_multibodies {
        args.push("--per-leg-multibodies".into());
    }
    for (k, v) in fixed {
        // Debug formatting of f64 round-trips exactly.
        args.push(format!("--set={k}={v:?}"));
    }
    Ok(WorkerCommand { program, args })
}

/// The hidden `__isolated-worker` subcommand: the evaluator of the given settings, serving one chromosome
/// per line (see [`optimizer::isolate`]).
pub fn isolated_worker(a: crate::cli::WorkerArgs) -> Result<()> {
    let fixed = crate::cli::parse_assignments(&a.set)?;
    let ev = evaluator(&a.fmu, a.duration, 1, &fixed, a.plant)?;
    optimizer::isolate::serve(|x| ev.simulate(x))
}
