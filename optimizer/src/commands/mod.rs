//! One module per subcommand; `main.rs` only parses and dispatches.

pub mod bench;
pub mod optimize;
pub mod simulate;

use std::path::Path;

use anyhow::Result;

use optimizer::evaluate::{EvalSetup, GaitEvaluator};
use optimizer::gait::Fitness;
use optimizer::session::{PlantEngine, UrdfFile};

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
    fitness: Fitness,
) -> Result<GaitEvaluator> {
    EvalSetup {
        fmu: fmu.to_path_buf(),
        duration,
        fixed: fixed.to_vec(),
        rigid_abductors: plant.rigid_abductors,
        per_leg_multibodies: plant.per_leg_multibodies,
        engine: plant.engine,
        urdf: plant.urdf.cloned(),
        fitness,
    }
    .build(threads)
}

/// Reads `--urdf FILE` if given.
pub fn read_urdf(path: Option<&Path>) -> Result<Option<UrdfFile>> {
    path.map(UrdfFile::read).transpose()
}
