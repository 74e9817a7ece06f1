//! One module per subcommand; `main.rs` only parses and dispatches.

pub mod bench;
pub mod optimize;
pub mod replay;
pub mod simulate;

use std::path::Path;

use anyhow::Result;

use gaitopt::evaluate::{EvalSetup, GaitEvaluator};
use gaitopt::robot::UrdfFile;

/// Reads `--urdf FILE` if given.
pub fn read_urdf(path: Option<&Path>) -> Result<Option<UrdfFile>> {
    path.map(UrdfFile::read).transpose()
}

/// The hidden `__isolated-worker` subcommand: the evaluator of the settings its parent wrote (see
/// [`EvalSetup::worker_command`]), serving one chromosome per line (see [`gaitopt::evaluate::isolate`]). It
/// sends metrics, and the parent scores them.
pub fn isolated_worker(a: crate::cli::WorkerArgs) -> Result<()> {
    let ev = EvalSetup::read(&a.setup)?.build_co_simulation(1)?;
    gaitopt::evaluate::isolate::serve(|x| ev.simulate(x))
}
