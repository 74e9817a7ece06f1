//! One module per subcommand; `main.rs` only parses and dispatches.

pub mod bench;
pub mod optimize;
pub mod simulate;

use std::path::Path;

use anyhow::{Context, Result, bail};

use optimizer::evaluate::GaitEvaluator;
use optimizer::gait::{Fitness, MetricChoice};
use optimizer::session::{PlantEngine, UrdfFile, gait_problem, urdf_source};
use sim::master::{MasterConfig, resolve_parameters};
use sim::plant::PlantConfig;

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
