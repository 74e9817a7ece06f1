//! `sim`: everything between a CPG FMU and a gait's metrics.
//!
//! - [`plant`]: the Sony AIBO ERS-7 with position servos and sensors, simulated by Rapier (a
//!   multibody) or by our faster reduced-coordinate tree simulator ([`plant::tree`]);
//! - [`metrics`]: velocity, vibration, stability margins and falls from the plant's sensor samples;
//! - [`fmi`]: an FMI 2.0 Co-Simulation importer (safe unzip, model description, dlopen, safe instances);
//! - [`master`]: the 1 ms co-simulation loop joining an FMU instance and a plant;
//! - [`ssp`]: a generic SSP 1.0 system master (any system of FMI 2.0 Co-Simulation FMUs).
//!
//! The plant knows nothing of FMI or of the master; the importer knows nothing of robots.

pub mod fmi;
pub mod master;
pub mod metrics;
pub mod plant;
pub mod ssp;
mod xml_edit;
