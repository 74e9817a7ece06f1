//! The CPG of the gaitfmu project as an FMI 2.0 Co-Simulation FMU.
//!
//! - [`cpg`]: the oscillator network, plain Rust, no FMI.
pub mod cpg;
