//! Gait optimizer for the ERS-7 CPG FMU.
//!
//! [`ga`] is a generic, simulation-agnostic real-coded genetic algorithm (bounded SBX crossover, bounded
//! polynomial mutation, binary tournament with Deb's constraint rules or a repair operator, elitism,
//! reproducible and checkpointable). The gait problem, the command line and the reports build on it.

pub mod backend;
pub mod best_fmu;
pub mod evaluate;
pub mod ga;
pub mod gait;
pub mod progress;
pub mod report;
pub mod session;
pub mod ssp_eval;
