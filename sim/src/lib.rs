//! `sim`: the Sony AIBO ERS-7 plant (a Rapier multibody with servos and sensors), the gait
//! metrics computed from its sensor samples, and (in other modules) the FMI 2.0 importer and the
//! 1 ms co-simulation master.

pub mod metrics;
pub mod plant;
