//! One module per subcommand; `main.rs` only parses and dispatches.

pub mod bench;
pub mod optimize;
pub mod replay;
pub mod simulate;

use std::path::Path;

use anyhow::{Context, Result, bail};
use clap::ValueEnum;

use optimizer::backend::GaitBackend;
use optimizer::evaluate::GaitEvaluator;
use optimizer::gait::{Fitness, MetricChoice};
use optimizer::isolate::WorkerCommand;
use optimizer::session::{PlantEngine, UrdfFile, gait_problem, urdf_source};
use optimizer::ssp_eval::{SspEvaluator, SspSetup};
use sim::master::{MasterConfig, resolve_parameters};
use sim::plant::PlantConfig;
use sim::ssp::Exchange;

/// The plant a command simulates.
pub struct PlantSetup<'a> {
    /// J2 rigid at 0.
    pub rigid_abductors: bool,
    /// One multibody per leg.
    pub per_leg_multibodies: bool,
    /// The physics engine.
    pub engine: PlantEngine,
    /// The robot (`None`: the built-in ERS-7).
    pub urdf: Option<&'a UrdfFile>,
}

/// The GA's evaluator for an FMU with the plant, fixed parameters and fitness of a command. The robot is
/// checked here, for the plant and for the gait constraints, so a bad `--urdf` is refused before anything
/// runs.
pub fn evaluator(
    fmu: &Path,
    duration: f64,
    threads: usize,
    fixed: &[(String, f64)],
    plant: &PlantSetup,
    metrics: &MetricChoice,
    fitness: Fitness,
) -> Result<GaitEvaluator> {
    evaluator_with(
        fmu, duration, threads, fixed, plant, metrics, fitness, false,
    )
}

/// [`evaluator`], with `isolate`: each evaluation thread's FMU instance in a child process (`--isolate`),
/// this program re-run as `__isolated-worker` with the same FMU, duration, plant and `--set` values.
#[allow(clippy::too_many_arguments)]
pub fn evaluator_with(
    fmu: &Path,
    duration: f64,
    threads: usize,
    fixed: &[(String, f64)],
    plant: &PlantSetup,
    metrics: &MetricChoice,
    fitness: Fitness,
    isolate: bool,
) -> Result<GaitEvaluator> {
    if !fmu.exists() {
        bail!(
            "{} does not exist: build the CPG FMU with `cargo xtask fmu` (it writes target/fmu/cpg.fmu)",
            fmu.display()
        );
    }
    let mut master = MasterConfig {
        duration,
        ..MasterConfig::default()
    };
    let urdf = urdf_source(plant.urdf);
    if let Some(u) = plant.urdf {
        urdf.load().with_context(|| {
            format!(
                "--urdf {} is not a robot this tool can use",
                u.path.display()
            )
        })?;
        gait_problem(plant.urdf, vec![]).with_context(|| {
            format!(
                "--urdf {} does not fit the gait constraints",
                u.path.display()
            )
        })?;
    }
    let worker = if isolate {
        if !metrics.is_default() {
            bail!(
                "--isolate computes the default metric definitions in its workers: the metric options (--vibration, --wsm-support, ...) need a run without --isolate"
            );
        }
        Some(worker_command(fmu, duration, fixed, plant)?)
    } else {
        None
    };
    master.metrics.definition = metrics.definition;
    let defaults = PlantConfig::default();
    let plant = PlantConfig {
        rigid_abductors: plant.rigid_abductors,
        per_leg_multibodies: plant.per_leg_multibodies,
        engine: plant.engine.to_sim(),
        urdf,
        imu_point: metrics.imu_point,
        accel_window_steps: metrics
            .accel_window_steps
            .unwrap_or(defaults.accel_window_steps),
        ..defaults
    };
    let ev = match worker {
        Some(worker) => GaitEvaluator::new_isolated(fmu, plant, master, fitness, threads, worker)?,
        None => GaitEvaluator::new(fmu, plant, master, fitness, threads)?,
    };
    let fixed = resolve_parameters(ev.fmu().model_description(), fixed)?;
    Ok(ev.with_fixed(fixed))
}

/// Reads `--urdf FILE` if given.
pub fn read_urdf(path: Option<&Path>) -> Result<Option<UrdfFile>> {
    path.map(UrdfFile::read).transpose()
}

/// The GA's evaluator for an SSP system (`--ssp`); `setup.engine` is replaced by the plant options'.
pub fn ssp_evaluator(
    setup: SspSetup,
    plant: &PlantSetup,
    fitness: Fitness,
    threads: usize,
) -> Result<SspEvaluator> {
    if plant.rigid_abductors || plant.per_leg_multibodies || plant.urdf.is_some() {
        bail!(
            "--rigid-abductors, --per-leg-multibodies and --urdf change the in-process plant; with --ssp the plant is the system's FMU (set its parameters with --set COMPONENT.NAME=VALUE)"
        );
    }
    SspEvaluator::new(
        &SspSetup {
            engine: plant.engine,
            ..setup
        },
        fitness,
        threads,
    )
}

/// The evaluator of a command: the SSP system when given (Jacobi, the FMUs' step), else the FMU on the
/// in-process plant (with `isolate`, in worker processes).
// Each argument is one setting every command resolves on its own; a struct for one call site each would add nothing.
#[allow(clippy::too_many_arguments)]
pub fn backend(
    fmu: Option<&Path>,
    ssp: Option<&Path>,
    duration: f64,
    threads: usize,
    fixed: &[(String, f64)],
    plant: &PlantSetup,
    metrics: &MetricChoice,
    fitness: Fitness,
    isolate: bool,
) -> Result<Box<dyn GaitBackend>> {
    match (ssp, fmu) {
        (Some(_), _) if isolate => bail!(
            "--isolate works with --fmu only: the SSP system's FMUs run in this process (run the system \
             without --isolate)"
        ),
        (Some(_), _) if !metrics.is_default() => bail!(
            "--ssp takes its metrics from the plant FMU, which computes the default definitions: the metric options (--vibration, --wsm-support, ...) need --fmu"
        ),
        (Some(ssp), _) => {
            let fixed: Vec<(String, String)> = fixed
                .iter()
                .map(|(k, v)| (k.clone(), format!("{v}")))
                .collect();
            let setup = SspSetup {
                ssp: ssp.to_path_buf(),
                duration,
                fixed,
                engine: plant.engine,
                step: None,
                exchange: Exchange::Jacobi,
            };
            Ok(Box::new(ssp_evaluator(setup, plant, fitness, threads)?))
        }
        (None, Some(fmu)) => Ok(Box::new(evaluator_with(
            fmu, duration, threads, fixed, plant, metrics, fitness, isolate,
        )?)),
        (None, None) => bail!("give the FMU with --fmu FILE or the system with --ssp FILE"),
    }
}

/// How `--isolate` starts a worker: this executable with the hidden `__isolated-worker` subcommand and the
/// settings that make its evaluator the same as ours. A `--urdf` robot goes to the worker as a temporary
/// file with the session's text (the original file may have changed or gone since the session began).
fn worker_command(
    fmu: &Path,
    duration: f64,
    fixed: &[(String, f64)],
    plant: &PlantSetup,
) -> Result<WorkerCommand> {
    let program = std::env::current_exe()
        .context("--isolate: finding this program to start its worker processes")?;
    let engine = plant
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
    if plant.rigid_abductors {
        args.push("--rigid-abductors".into());
    }
    if plant.per_leg_multibodies {
        args.push("--per-leg-multibodies".into());
    }
    let mut keep = vec![];
    if let Some(u) = plant.urdf {
        let mut f = tempfile::Builder::new()
            .prefix("gaitfmu-isolate-")
            .suffix(".urdf")
            .tempfile()
            .context("--isolate: writing the robot's URDF for the workers")?;
        std::io::Write::write_all(&mut f, u.text.as_bytes())
            .context("--isolate: writing the robot's URDF for the workers")?;
        let path = f.into_temp_path();
        args.push("--urdf".into());
        args.push(path.display().to_string());
        keep.push(std::sync::Arc::new(path));
    }
    for (k, v) in fixed {
        // Debug formatting of f64 round-trips exactly.
        args.push(format!("--set={k}={v:?}"));
    }
    Ok(WorkerCommand {
        program,
        args,
        keep,
    })
}

/// The hidden `__isolated-worker` subcommand: the evaluator of the given settings, serving one chromosome
/// per line (see [`optimizer::isolate`]). Its fitness settings do not matter: it sends metrics, and the
/// parent scores them.
pub fn isolated_worker(a: crate::cli::WorkerArgs) -> Result<()> {
    let fixed = crate::cli::parse_assignments(&a.set)?;
    let urdf = read_urdf(a.plant.urdf.as_deref())?;
    let plant = PlantSetup {
        rigid_abductors: a.plant.rigid_abductors,
        per_leg_multibodies: a.plant.per_leg_multibodies,
        engine: a.plant.engine.unwrap_or_default(),
        urdf: urdf.as_ref(),
    };
    let ev = evaluator(
        &a.fmu,
        a.duration,
        1,
        &fixed,
        &plant,
        &MetricChoice::default(),
        Fitness::default(),
    )?;
    optimizer::isolate::serve(|x| ev.simulate(x))
}
