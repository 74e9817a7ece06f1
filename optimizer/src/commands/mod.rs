//! One module per subcommand; `main.rs` only parses and dispatches.

pub mod bench;
pub mod optimize;
pub mod simulate;

use std::path::Path;

use anyhow::Result;

use optimizer::evaluate::{EvalSetup, GaitEvaluator};

use crate::cli::PlantFlags;

/// The GA's evaluator for an FMU with the plant options and fixed parameters of a command.
pub fn evaluator(
    fmu: &Path,
    duration: f64,
    threads: usize,
    fixed: &[(String, f64)],
    flags: PlantFlags,
) -> Result<GaitEvaluator> {
    EvalSetup {
        fmu: fmu.to_path_buf(),
        duration,
        fixed: fixed.to_vec(),
        rigid_abductors: flags.rigid_abductors,
        per_leg_multibodies: flags.per_leg_multibodies,
        engine: flags.engine,
    }
    .build(threads)
}
