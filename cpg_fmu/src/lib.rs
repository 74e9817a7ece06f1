//! The CPG of the gaitfmu project as an FMI 2.0 Co-Simulation FMU: the oscillators and their variable
//! table; the FMI glue is the shared export layer ([`fmi_export`]).
//!
//! Rooms, from the physics out:
//! - [`gaits`]: the gait family as data (lift-off delays and duty factors of walk, trot, pace, bound);
//! - [`cpg`]: the oscillator network and its commands (drive, turn), plain Rust, no FMI;
//! - [`transition`]: which gait the network is in, and the move from one gait to the next;
//! - [`variables`]: the one table of FMU variables (names, value references, units, bounds, start values);
//! - [`model_description`]: the rest of what `modelDescription.xml` says (identifier, default experiment);
//! - [`model`]: the CPG behind the table (the only room that knows both).
#![warn(missing_docs)]

pub mod cpg;
pub mod gaits;
pub mod legs;
pub mod model;
pub mod model_description;
pub mod params;
pub mod transition;
pub mod variables;

fmi_export::export_fmi2!(crate::model::CpgModel);
