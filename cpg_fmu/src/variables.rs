//! The one table of the FMU's variables: names, value references, causality, units, bounds and start values.
//!
//! `modelDescription.xml` is generated from this table ([`crate::model_description`]), and the binary reads
//! and writes values through it, so the two cannot disagree. Adding a variable: add a row here and run
//! `cargo xtask fmu`, which rewrites `modelDescription/modelDescription.xml` (a test fails until you do).

use crate::cpg::CpgParams;
pub use fmi_export::{Kind, UnitDef, VarType};

/// Which quantity a variable is, so the binary can map value references to the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// A field of [`CpgParams`], or the internal step size.
    Param(Param),
    /// Hip set point of leg `n` (order FL, FR, HL, HR).
    Hip(usize),
    /// Knee set point of leg `n`.
    Knee(usize),
    /// Stance flag of leg `n`.
    Stance(usize),
}

/// The parameters, one per settable variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Param {
    MuFore,
    MuHind,
    OffsetFore,
    OffsetHind,
    KneeFore,
    KneeHind,
    OmegaSwing,
    DutyFactor,
    Alpha0,
    B0,
    Coupling,
    KneeSwingLift,
    /// Internal Euler step (s); not part of [`CpgParams`].
    StepSize,
    /// Bound on the internal steps of one `fmi2DoStep` (the export layer enforces it).
    MaxInternalSteps,
}

/// One row of the variable table.
pub type Variable = fmi_export::Variable<Quantity>;

const RAD: [i32; 8] = [0, 0, 0, 0, 0, 0, 0, 1];
const RAD2: [i32; 8] = [0, 0, 0, 0, 0, 0, 0, 2];
const RAD_PER_S: [i32; 8] = [0, 0, -1, 0, 0, 0, 0, 1];
const PER_S: [i32; 8] = [0, 0, -1, 0, 0, 0, 0, 0];
const S: [i32; 8] = [0, 0, 1, 0, 0, 0, 0, 0];
const DEG: f64 = std::f64::consts::PI / 180.0;

/// Every unit the variables use.
pub const UNITS: &[UnitDef] = &[
    UnitDef::new("deg", RAD, DEG),
    UnitDef::new("deg2", RAD2, DEG * DEG),
    UnitDef::new("rad/s", RAD_PER_S, 1.0),
    UnitDef::new("1/s", PER_S, 1.0),
    UnitDef::new("s", S, 1.0),
];

/// The default internal Euler step (s).
pub const DEFAULT_STEP_SIZE: f64 = 1e-3;

/// The default bound on internal steps per `fmi2DoStep`: 1e7 Euler steps take about a second here, and are
/// 10,000 s of simulated time at the default step (so no sane master meets it).
pub const DEFAULT_MAX_INTERNAL_STEPS: f64 = 1e7;

#[allow(clippy::too_many_arguments)]
const fn param(
    name: &'static str,
    vr: u32,
    kind: Kind,
    p: Param,
    unit: Option<&'static str>,
    start: f64,
    min: f64,
    max: f64,
    description: &'static str,
) -> Variable {
    Variable {
        name,
        vr,
        ty: VarType::Real,
        kind,
        quantity: Quantity::Param(p),
        unit,
        start: Some(start),
        min: Some(min),
        max: Some(max),
        description,
    }
}

const fn output(
    name: &'static str,
    vr: u32,
    ty: VarType,
    quantity: Quantity,
    unit: Option<&'static str>,
    description: &'static str,
) -> Variable {
    Variable {
        name,
        vr,
        ty,
        kind: Kind::Output,
        quantity,
        unit,
        start: None,
        min: None,
        max: None,
        description,
    }
}

const D: CpgParams = CpgParams::HAND_TUNED;

/// The variable table, in `ModelVariables` order (ModelStructure indices are positions here + 1).
#[rustfmt::skip]
pub const VARIABLES: &[Variable] = &[
    // The seven optimised parameters, bounds from Table 1 of the paper.
    param("muFL", 0, Kind::Tunable, Param::MuFore, Some("deg2"), D.mu_fore, 1e-4, 3600.0,
        "Fore hips: amplitude squared (amplitude = sqrt(muFL))"),
    param("muHL", 1, Kind::Tunable, Param::MuHind, Some("deg2"), D.mu_hind, 1e-4, 3600.0,
        "Hind hips: amplitude squared"),
    param("OFL", 2, Kind::Tunable, Param::OffsetFore, Some("deg"), D.offset_fore, -40.0, 20.0,
        "Fore hips: offset (J1 angle, positive swings the paw forward)"),
    param("OHL", 3, Kind::Tunable, Param::OffsetHind, Some("deg"), D.offset_hind, -20.0, 40.0,
        "Hind hips: offset (J1 angle, positive swings the paw backward)"),
    param("KFL", 4, Kind::Tunable, Param::KneeFore, Some("deg"), D.knee_fore, -30.0, 127.0,
        "Fore knees: stance angle (J3)"),
    param("KHL", 5, Kind::Tunable, Param::KneeHind, Some("deg"), D.knee_hind, 5.0, 127.0,
        "Hind knees: stance angle (J3)"),
    param("omega_sw", 6, Kind::Tunable, Param::OmegaSwing, Some("rad/s"), D.omega_sw, 1.0, 12.0,
        "Swing frequency; period = 4 pi / omega_sw at duty factor 0.75"),
    // Fixed parameters of the model.
    param("duty_factor", 7, Kind::Fixed, Param::DutyFactor, None, D.duty_factor, 0.05, 0.95,
        "Fraction of the period each leg is in stance"),
    param("alpha0", 8, Kind::Fixed, Param::Alpha0, Some("1/s"), D.alpha0, 0.01, 100.0,
        "Amplitude convergence rate: alpha = alpha0 / mu"),
    param("b0", 9, Kind::Fixed, Param::B0, None, D.b0, 1.0, 1000.0,
        "Steepness of the stance/swing frequency switch: b = b0 / sqrt(mu)"),
    param("coupling", 10, Kind::Fixed, Param::Coupling, Some("1/s"), D.coupling, 0.0, 50.0,
        "Strength of the coupling that locks the crawl sequence FL-HR-FR-HL"),
    param("knee_swing_lift", 11, Kind::Fixed, Param::KneeSwingLift, Some("deg"), D.knee_swing_lift, 0.0, 90.0,
        "Extra knee flexion at mid-swing"),
    param("step_size", 12, Kind::Fixed, Param::StepSize, Some("s"), DEFAULT_STEP_SIZE, 1e-6, 0.1,
        "Internal explicit Euler step; doStep subdivides each communication step into steps of this size"),
    param("max_internal_steps", 13, Kind::Fixed, Param::MaxInternalSteps, None, DEFAULT_MAX_INTERNAL_STEPS, 1.0, 1e12,
        "Largest number of internal steps one fmi2DoStep may take; a longer step is refused with an error instead of blocking the master"),
    // Outputs: joint set points in the ERS-7 joint convention.
    output("hip_FL", 20, VarType::Real, Quantity::Hip(0), Some("deg"), "Fore left hip (J1) set point"),
    output("hip_FR", 21, VarType::Real, Quantity::Hip(1), Some("deg"), "Fore right hip (J1) set point"),
    output("hip_HL", 22, VarType::Real, Quantity::Hip(2), Some("deg"), "Hind left hip (J1) set point"),
    output("hip_HR", 23, VarType::Real, Quantity::Hip(3), Some("deg"), "Hind right hip (J1) set point"),
    output("knee_FL", 24, VarType::Real, Quantity::Knee(0), Some("deg"), "Fore left knee (J3) set point"),
    output("knee_FR", 25, VarType::Real, Quantity::Knee(1), Some("deg"), "Fore right knee (J3) set point"),
    output("knee_HL", 26, VarType::Real, Quantity::Knee(2), Some("deg"), "Hind left knee (J3) set point"),
    output("knee_HR", 27, VarType::Real, Quantity::Knee(3), Some("deg"), "Hind right knee (J3) set point"),
    output("stance_FL", 30, VarType::Boolean, Quantity::Stance(0), None, "Fore left leg in stance"),
    output("stance_FR", 31, VarType::Boolean, Quantity::Stance(1), None, "Fore right leg in stance"),
    output("stance_HL", 32, VarType::Boolean, Quantity::Stance(2), None, "Hind left leg in stance"),
    output("stance_HR", 33, VarType::Boolean, Quantity::Stance(3), None, "Hind right leg in stance"),
];

/// Number of settable real parameters (value references 0..N_PARAMS).
pub const N_PARAMS: usize = 14;

/// The parameter values of the start values, indexed by value reference.
pub fn start_values() -> [f64; N_PARAMS] {
    let mut v = [0.0; N_PARAMS];
    for var in VARIABLES.iter().filter(|v| v.kind != Kind::Output) {
        v[var.vr as usize] = var.start.unwrap_or(0.0);
    }
    v
}

/// Builds the model parameters from parameter values indexed by value reference.
pub fn params_from_values(values: &[f64; N_PARAMS]) -> CpgParams {
    let get = |p: Param| {
        let var = VARIABLES
            .iter()
            .find(|v| v.quantity == Quantity::Param(p))
            .expect("every Param has a row");
        values[var.vr as usize]
    };
    CpgParams {
        mu_fore: get(Param::MuFore),
        mu_hind: get(Param::MuHind),
        offset_fore: get(Param::OffsetFore),
        offset_hind: get(Param::OffsetHind),
        knee_fore: get(Param::KneeFore),
        knee_hind: get(Param::KneeHind),
        omega_sw: get(Param::OmegaSwing),
        duty_factor: get(Param::DutyFactor),
        alpha0: get(Param::Alpha0),
        b0: get(Param::B0),
        coupling: get(Param::Coupling),
        knee_swing_lift: get(Param::KneeSwingLift),
    }
}

/// The internal step size from parameter values indexed by value reference.
pub fn step_size_from_values(values: &[f64; N_PARAMS]) -> f64 {
    values[12]
}

/// The bound on internal steps per `fmi2DoStep` from parameter values indexed by value reference.
pub fn max_internal_steps_from_values(values: &[f64; N_PARAMS]) -> f64 {
    values[13]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_references_are_unique_and_parameters_dense() {
        for (i, a) in VARIABLES.iter().enumerate() {
            for b in &VARIABLES[i + 1..] {
                assert_ne!(a.vr, b.vr, "{} and {}", a.name, b.name);
                assert_ne!(a.name, b.name);
            }
        }
        let params: Vec<_> = VARIABLES
            .iter()
            .filter(|v| v.kind != Kind::Output)
            .collect();
        assert_eq!(params.len(), N_PARAMS);
        for (i, p) in params.iter().enumerate() {
            assert_eq!(p.vr as usize, i);
        }
        let step = VARIABLES.iter().find(|v| v.name == "step_size").unwrap();
        assert_eq!(step.quantity, Quantity::Param(Param::StepSize));
        assert_eq!(step.vr, 12);
    }

    #[test]
    fn start_values_round_trip_to_the_hand_tuned_gait() {
        let v = start_values();
        assert_eq!(params_from_values(&v), CpgParams::HAND_TUNED);
        assert_eq!(step_size_from_values(&v), DEFAULT_STEP_SIZE);
        for var in VARIABLES.iter().filter(|v| v.kind != Kind::Output) {
            let s = var.start.unwrap();
            assert!(
                var.min.unwrap() <= s && s <= var.max.unwrap(),
                "{}",
                var.name
            );
        }
    }

    #[test]
    fn every_unit_is_defined() {
        for var in VARIABLES {
            if let Some(u) = var.unit {
                assert!(UNITS.iter().any(|d| d.name == u), "{u}");
            }
        }
    }
}
