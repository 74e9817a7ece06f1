#![warn(missing_docs)]
//! `gaitopt`: the gait optimization of the ERS-7 CPG FMU on the generic optimizers of `evo`.
//!
//! The modules, each depending only on those listed before it:
//! - [`files`]: reading the files a session is given or left, bounded in size, errors naming file and field;
//! - [`gait`]: the gait problem (7 CPG parameters, 8 posture constraints, repair) and the fitness;
//! - [`method`]: the methods a session runs (the GA's tournament and repair, CMA-ES);
//! - [`robot`]: the robot optimized for (the built-in ERS-7 or a `--urdf` file) and its gait problem;
//! - [`evaluate`]: the evaluation back ends (one trait, [`evaluate::GaitEvaluator`]: in-process threads,
//!   child processes, an SSP system, MPI ranks) and the fitness of their metrics;
//! - [`report`]: what results look like (`generations.csv`, `summary.md`, `fitness.svg`, replay pages,
//!   `index.html`, `best.fmu`);
//! - [`session`]: a session of methods x runs (settings, checkpoint, `best.json`, the run loop, the
//!   progress line, the result files of a session folder).

pub mod evaluate;
pub mod files;
pub mod gait;
pub mod method;
pub mod report;
pub mod robot;
pub mod session;
