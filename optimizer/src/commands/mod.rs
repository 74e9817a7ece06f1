//! One module per subcommand; `main.rs` only parses and dispatches.

pub mod bench;
pub mod optimize;
pub mod simulate;

use std::path::Path;

use anyhow::{Result, bail};

use optimizer::evaluate::GaitEvaluator;
use optimizer::gait::{Fitness, MetricChoice};
use sim::master::{MasterConfig, resolve_parameters};
use sim::plant::PlantConfig;

use crate::cli::PlantFlags;

/// The GA's evaluator for an FMU with the plant options and fixed parameters of a command (no engine given: the
/// default, [`optimizer::session::PlantEngine::default`]).
pub fn evaluator(
    fmu: &Path,
    duration: f64,
    threads: usize,
    fixed: &[(String, f64)],
    flags: PlantFlags,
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
    master.metrics.definition = metrics.definition;
    let defaults = PlantConfig::default();
    let plant = PlantConfig {
        rigid_abductors: flags.rigid_abductors,
        per_leg_multibodies: flags.per_leg_multibodies,
        engine: flags.engine.unwrap_or_default().to_sim(),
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
