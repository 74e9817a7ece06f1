//! One module per subcommand; `main.rs` only parses and dispatches.

pub mod bench;
pub mod optimize;
pub mod simulate;

use std::path::Path;

use anyhow::{Context, Result, bail};

use optimizer::backend::GaitBackend;
use optimizer::evaluate::GaitEvaluator;
use optimizer::gait::{Fitness, MetricChoice};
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
    let ev = GaitEvaluator::new(fmu, plant, master, fitness, threads)?;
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
/// in-process plant.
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
) -> Result<Box<dyn GaitBackend>> {
    match (ssp, fmu) {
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
        (None, Some(fmu)) => Ok(Box::new(evaluator(
            fmu, duration, threads, fixed, plant, metrics, fitness,
        )?)),
        (None, None) => bail!("give the FMU with --fmu FILE or the system with --ssp FILE"),
    }
}
