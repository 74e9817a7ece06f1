//! One module per subcommand; `main.rs` only parses and dispatches.

pub mod bench;
pub mod optimize;
pub mod simulate;

use std::path::Path;

use anyhow::{Result, bail};

use optimizer::backend::GaitBackend;
use optimizer::evaluate::GaitEvaluator;
use optimizer::gait::Fitness;
use optimizer::ssp_eval::{SspEvaluator, SspSetup};
use sim::master::{MasterConfig, resolve_parameters};
use sim::plant::PlantConfig;
use sim::ssp::Exchange;

use crate::cli::PlantFlags;

/// The GA's evaluator for an FMU with the plant options and fixed parameters of a command.
pub fn evaluator(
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

/// The GA's evaluator for an SSP system (`--ssp`); `fixed` are `component.name = value` texts.
pub fn ssp_evaluator(
    ssp: &Path,
    duration: f64,
    threads: usize,
    fixed: &[(String, String)],
    flags: PlantFlags,
) -> Result<SspEvaluator> {
    ssp_evaluator_with(ssp, duration, threads, fixed, flags, None, Exchange::Jacobi)
}

/// [`ssp_evaluator`] with a chosen communication step and exchange scheme.
pub fn ssp_evaluator_with(
    ssp: &Path,
    duration: f64,
    threads: usize,
    fixed: &[(String, String)],
    flags: PlantFlags,
    step: Option<f64>,
    exchange: Exchange,
) -> Result<SspEvaluator> {
    if flags.rigid_abductors || flags.per_leg_multibodies {
        bail!(
            "--rigid-abductors and --per-leg-multibodies change the in-process plant; with --ssp the plant is the system's FMU (set its parameters with --set COMPONENT.NAME=VALUE)"
        );
    }
    SspEvaluator::new(
        &SspSetup {
            ssp: ssp.to_path_buf(),
            duration,
            fixed: fixed.to_vec(),
            engine: flags.engine,
            step,
            exchange,
        },
        Fitness::default(),
        threads,
    )
}

/// The evaluator of a command: the SSP system when given, else the FMU on the in-process plant.
pub fn backend(
    fmu: Option<&Path>,
    ssp: Option<&Path>,
    duration: f64,
    threads: usize,
    fixed: &[(String, f64)],
    flags: PlantFlags,
) -> Result<Box<dyn GaitBackend>> {
    match (ssp, fmu) {
        (Some(ssp), _) => {
            let fixed: Vec<(String, String)> = fixed
                .iter()
                .map(|(k, v)| (k.clone(), format!("{v}")))
                .collect();
            Ok(Box::new(ssp_evaluator(
                ssp, duration, threads, &fixed, flags,
            )?))
        }
        (None, Some(fmu)) => Ok(Box::new(evaluator(fmu, duration, threads, fixed, flags)?)),
        (None, None) => bail!("give the FMU with --fmu FILE or the system with --ssp FILE"),
    }
}
