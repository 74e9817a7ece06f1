//! The CPG of the gaitfmu project as an FMI 2.0 Co-Simulation FMU.
//!
//! Rooms, from the physics out to the C ABI:
//! - [`cpg`]: the oscillator network, plain Rust, no FMI;
//! - [`variables`]: the one table of FMU variables (names, value references, units, bounds, start values);
//! - [`model_description`]: `modelDescription.xml` generated from that table;
//! - [`model`]: the CPG behind value references (the only room that knows both);
//! - [`instance`]: the FMI 2.0 state machine, time, logging, snapshots, generic over a model;
//! - [`start_values`]: start values read from the shipped `modelDescription.xml`;
//! - [`fmi2`]: the 34 `extern "C"` functions, thin and `unsafe`.
#![warn(missing_docs)]

pub mod cpg;
pub mod fmi2;
pub mod instance;
pub mod model;
pub mod model_description;
pub mod start_values;
pub mod variables;
