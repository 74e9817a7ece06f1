//! The one table of the FMU's variables: names, value references, causality, units, bounds and start values.
//!
//! `modelDescription.xml` is generated from this table ([`crate::model_description`]), and the binary reads
//! and writes values through it, so the two cannot disagree. Adding a variable: add a row here and run
//! `cargo xtask fmu`, which rewrites `modelDescription/modelDescription.xml` (a test fails until you do).
//! Adding an input: a row with [`Quantity::Input`], a field of [`crate::params::CpgInputs`] and its arm in
//! [`set_input`] / [`input_value`].

use crate::gaits::{GAIT_ITEMS, Gait};
use crate::params::{CpgInputs, CpgParams, DriveParams, TurnParams};
pub use fmi_export::{EnumType, Kind, UnitDef, VarType};

/// Which quantity a variable is, so the binary can map value references to the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// A field of [`CpgParams`], or the internal step size.
    Param(Param),
    /// A command ([`CpgInputs`]).
    Input(Input),
    /// Hip set point of leg `n` (order FL, FR, HL, HR).
    Hip(usize),
    /// Knee set point of leg `n`.
    Knee(usize),
    /// Stance flag of leg `n`.
    Stance(usize),
    /// Phase of leg `n` in its gait cycle.
    Phase(usize),
    /// The gait the network is in or moving to.
    GaitActive,
    /// Progress of the latest gait transition.
    GaitTransition,
}

/// The parameters, one per settable variable. Their order is that of the model's value array
/// ([`Param::index`]) and of serialized FMU states.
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
    /// The walk's duty factor (the paper's).
    DutyFactor,
    Alpha0,
    B0,
    Coupling,
    KneeSwingLift,
    /// Internal Euler step (s); not part of [`CpgParams`].
    StepSize,
    /// Bound on the internal steps of one `fmi2DoStep` (the export layer enforces it).
    MaxInternalSteps,
    DutyFactorTrot,
    DutyFactorPace,
    DutyFactorBound,
    TransitionCycles,
    TransitionCoupling,
    DriveFrequencyGain,
    DriveAmplitudeGain,
    DriveWalkToTrot,
    DriveHysteresis,
    TurnAmplitudeGain,
    TurnOffsetGain,
    /// The starting gait (an Enumeration, stored as its value).
    Gait,
}

/// Number of parameters ([`Param`] variants).
pub const N_PARAMS: usize = 26;

impl Param {
    /// Position in the model's value array.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// The commands, one per input variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Input {
    Drive,
    Turn,
    GaitCommand,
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
    UnitDef::new("rad", RAD, 1.0),
    UnitDef::new("1", [0; 8], 1.0),
];

/// The enumeration types: the gaits, from [`crate::gaits::GAITS`].
pub const ENUMERATIONS: &[EnumType] = &[EnumType {
    name: "Gait",
    description: "The gaits of the CPG: each a set of lift-off delays and a duty factor",
    items: &GAIT_ITEMS,
}];

/// The default internal Euler step (s).
pub const DEFAULT_STEP_SIZE: f64 = 1e-3;

/// The default bound on internal steps per `fmi2DoStep`: 1e7 Euler steps are 10,000 s of simulated time at
/// the default step (so no sane master meets it) and take 5-12 s on the 2-core build machine under load
/// (0.5-1.2 us per step, measured by tests/fuzz_fmi.py).
pub const DEFAULT_MAX_INTERNAL_STEPS: f64 = 1e7;

/// A settable variable (parameter or input) with a start value and a range.
#[allow(clippy::too_many_arguments)]
const fn ranged(
    name: &'static str,
    vr: u32,
    ty: VarType,
    kind: Kind,
    quantity: Quantity,
    unit: Option<&'static str>,
    start: f64,
    (min, max): (f64, f64),
    description: &'static str,
) -> Variable {
    Variable {
        name,
        vr,
        ty,
        kind,
        quantity,
        unit,
        start: Some(start),
        min: Some(min),
        max: Some(max),
        description,
    }
}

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
    let q = Quantity::Param(p);
    ranged(
        name,
        vr,
        VarType::Real,
        kind,
        q,
        unit,
        start,
        (min, max),
        description,
    )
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
const N: CpgInputs = CpgInputs::NEUTRAL;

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
        "Swing frequency at zero drive; period = 4 pi / omega_sw at duty factor 0.75"),
    // Fixed parameters of the model.
    param("duty_factor", 7, Kind::Fixed, Param::DutyFactor, None, D.duty_factors[0], 0.05, 0.95,
        "Fraction of the period each leg is in stance in the walk (the crawl)"),
    param("alpha0", 8, Kind::Fixed, Param::Alpha0, Some("1/s"), D.alpha0, 0.01, 100.0,
        "Amplitude convergence rate: alpha = alpha0 / mu"),
    param("b0", 9, Kind::Fixed, Param::B0, None, D.b0, 1.0, 1000.0,
        "Steepness of the stance/swing frequency switch: b = b0 / sqrt(mu)"),
    param("coupling", 10, Kind::Fixed, Param::Coupling, Some("1/s"), D.coupling, 0.0, 50.0,
        "Strength of the coupling that locks the gait's phase relations (at zero drive; it scales with the drive's frequency factor)"),
    param("knee_swing_lift", 11, Kind::Fixed, Param::KneeSwingLift, Some("deg"), D.knee_swing_lift, 0.0, 90.0,
        "Extra knee flexion at mid-swing"),
    param("step_size", 12, Kind::Fixed, Param::StepSize, Some("s"), DEFAULT_STEP_SIZE, 1e-6, 0.1,
        "Internal explicit Euler step; doStep subdivides each communication step into steps of this size"),
    param("max_internal_steps", 13, Kind::Fixed, Param::MaxInternalSteps, None, DEFAULT_MAX_INTERNAL_STEPS, 1.0, 1e12,
        "Largest number of internal steps one fmi2DoStep may take; a longer step is refused with an error instead of blocking the master"),
    // The gait family, the drive and the turn command.
    Variable { name: "gait", vr: 39, ty: VarType::Enumeration(0), kind: Kind::Fixed, quantity: Quantity::Param(Param::Gait),
        unit: None, start: Some(1.0), min: Some(1.0), max: Some(4.0),
        description: "The gait the network starts in, locked: 1 = walk (the crawl), 2 = trot, 3 = pace, 4 = bound" },
    param("duty_factor_trot", 40, Kind::Fixed, Param::DutyFactorTrot, None, D.duty_factors[1], 0.05, 0.95,
        "Fraction of the period each leg is in stance in the trot"),
    param("duty_factor_pace", 41, Kind::Fixed, Param::DutyFactorPace, None, D.duty_factors[2], 0.05, 0.95,
        "Fraction of the period each leg is in stance in the pace"),
    param("duty_factor_bound", 42, Kind::Fixed, Param::DutyFactorBound, None, D.duty_factors[3], 0.05, 0.95,
        "Fraction of the period each leg is in stance in the bound"),
    param("transition_cycles", 43, Kind::Fixed, Param::TransitionCycles, None, D.transition_cycles, 0.0, 10.0,
        "Gait cycles over which a gait switch moves the phase relations and the duty factor to the new gait's (0: at once, the coupling alone)"),
    param("transition_coupling", 44, Kind::Fixed, Param::TransitionCoupling, None, D.transition_coupling, 0.0, 50.0,
        "Coupling during a gait transition, per gait cycle: k = max(coupling, transition_coupling / period) until the legs settle to the new gait"),
    param("drive_frequency_gain", 45, Kind::Fixed, Param::DriveFrequencyGain, None, D.drive.frequency_gain, 0.0, 3.0,
        "Relative increase of the swing frequency (and the coupling) per unit drive: omega = omega_sw (1 + gain drive)"),
    param("drive_amplitude_gain", 46, Kind::Fixed, Param::DriveAmplitudeGain, None, D.drive.amplitude_gain, 0.0, 3.0,
        "Relative increase of the hip amplitudes per unit drive: amplitude = sqrt(mu) (1 + gain drive)"),
    param("drive_walk_to_trot", 47, Kind::Fixed, Param::DriveWalkToTrot, None, D.drive.walk_to_trot, 0.0, 1.0,
        "The walk switches to a trot when the drive rises to this value"),
    param("drive_hysteresis", 48, Kind::Fixed, Param::DriveHysteresis, None, D.drive.hysteresis, 0.0, 1.0,
        "The trot switches back to a walk when the drive falls below drive_walk_to_trot - drive_hysteresis"),
    param("turn_amplitude_gain", 49, Kind::Fixed, Param::TurnAmplitudeGain, None, D.turn.amplitude_gain, 0.0, 0.95,
        "Hip amplitude asymmetry per unit turn: left legs times (1 - gain turn), right legs times (1 + gain turn)"),
    param("turn_offset_gain", 50, Kind::Fixed, Param::TurnOffsetGain, Some("deg"), D.turn.offset_gain, -30.0, 30.0,
        "Hip offset shift per unit turn: the left paws' strokes move forward, the right ones' backward, by gain turn"),
    // Inputs: the commands, any time (continuous Reals, with units, for an SSP connection or another FMU).
    ranged("drive", 60, VarType::Real, Kind::Input, Quantity::Input(Input::Drive), Some("1"), N.drive, (0.0, 1.0),
        "Speed command (brainstem-like drive): raises frequency and amplitude, switches walk -> trot at drive_walk_to_trot and back below drive_walk_to_trot - drive_hysteresis"),
    ranged("turn", 61, VarType::Real, Kind::Input, Quantity::Input(Input::Turn), Some("1"), N.turn, (-1.0, 1.0),
        "Steering command: positive turns left (counterclockwise seen from above), negative right"),
    ranged("gait_command", 62, VarType::Integer, Kind::Input, Quantity::Input(Input::GaitCommand), None, N.gait_command as f64, (0.0, 4.0),
        "0: the drive chooses the gait; 1..4 (walk, trot, pace, bound): switch to that gait and hold it"),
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
    // Outputs: the gait.
    output("phase_FL", 70, VarType::Real, Quantity::Phase(0), Some("rad"),
        "Fore left leg's phase in its gait cycle: 0 at touch-down, 2 pi duty factor at lift-off, 2 pi at the next touch-down"),
    output("phase_FR", 71, VarType::Real, Quantity::Phase(1), Some("rad"), "Fore right leg's phase in its gait cycle"),
    output("phase_HL", 72, VarType::Real, Quantity::Phase(2), Some("rad"), "Hind left leg's phase in its gait cycle"),
    output("phase_HR", 73, VarType::Real, Quantity::Phase(3), Some("rad"), "Hind right leg's phase in its gait cycle"),
    output("gait_transition", 74, VarType::Real, Quantity::GaitTransition, None,
        "Progress of the latest gait transition: 0 when it is commanded, 1 once the relations are the new gait's (1 too before any)"),
    output("gait_active", 75, VarType::Enumeration(0), Quantity::GaitActive, None,
        "The gait the network is in, or moving to since the last switch"),
];

/// The parameter values of the start values, indexed by [`Param::index`].
pub fn start_values() -> [f64; N_PARAMS] {
    let mut v = [0.0; N_PARAMS];
    for var in VARIABLES {
        if let Quantity::Param(p) = var.quantity {
            v[p.index()] = var.start.unwrap_or(0.0);
        }
    }
    v
}

/// The commands' start values.
pub fn start_inputs() -> CpgInputs {
    let mut c = CpgInputs::NEUTRAL;
    for var in VARIABLES {
        if let Quantity::Input(i) = var.quantity {
            set_input(&mut c, i, var.start.unwrap_or(0.0));
        }
    }
    c
}

/// Stores a command's value (already range-checked against the table).
pub fn set_input(c: &mut CpgInputs, input: Input, value: f64) {
    match input {
        Input::Drive => c.drive = value,
        Input::Turn => c.turn = value,
        Input::GaitCommand => c.gait_command = value as i32,
    }
}

/// A command's value.
pub fn input_value(c: &CpgInputs, input: Input) -> f64 {
    match input {
        Input::Drive => c.drive,
        Input::Turn => c.turn,
        Input::GaitCommand => f64::from(c.gait_command),
    }
}

/// Builds the model parameters from parameter values indexed by [`Param::index`] (checked against the table's
/// ranges, so the gait's value is one of its items).
pub fn params_from_values(values: &[f64; N_PARAMS]) -> CpgParams {
    let get = |p: Param| values[p.index()];
    CpgParams {
        mu_fore: get(Param::MuFore),
        mu_hind: get(Param::MuHind),
        offset_fore: get(Param::OffsetFore),
        offset_hind: get(Param::OffsetHind),
        knee_fore: get(Param::KneeFore),
        knee_hind: get(Param::KneeHind),
        omega_sw: get(Param::OmegaSwing),
        duty_factors: [
            get(Param::DutyFactor),
            get(Param::DutyFactorTrot),
            get(Param::DutyFactorPace),
            get(Param::DutyFactorBound),
        ],
        alpha0: get(Param::Alpha0),
        b0: get(Param::B0),
        coupling: get(Param::Coupling),
        knee_swing_lift: get(Param::KneeSwingLift),
        gait: Gait::from_value(get(Param::Gait) as i32).unwrap_or(Gait::Walk),
        transition_cycles: get(Param::TransitionCycles),
        transition_coupling: get(Param::TransitionCoupling),
        drive: DriveParams {
            frequency_gain: get(Param::DriveFrequencyGain),
            amplitude_gain: get(Param::DriveAmplitudeGain),
            walk_to_trot: get(Param::DriveWalkToTrot),
            hysteresis: get(Param::DriveHysteresis),
        },
        turn: TurnParams {
            amplitude_gain: get(Param::TurnAmplitudeGain),
            offset_gain: get(Param::TurnOffsetGain),
        },
    }
}

/// The internal step size from parameter values indexed by [`Param::index`].
pub fn step_size_from_values(values: &[f64; N_PARAMS]) -> f64 {
    values[Param::StepSize.index()]
}

/// The bound on internal steps per `fmi2DoStep` from parameter values indexed by [`Param::index`].
pub fn max_internal_steps_from_values(values: &[f64; N_PARAMS]) -> f64 {
    values[Param::MaxInternalSteps.index()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_references_are_unique_and_every_parameter_has_one_row() {
        for (i, a) in VARIABLES.iter().enumerate() {
            for b in &VARIABLES[i + 1..] {
                assert_ne!(a.vr, b.vr, "{} and {}", a.name, b.name);
                assert_ne!(a.name, b.name);
            }
        }
        let mut seen = [0; N_PARAMS];
        for var in VARIABLES {
            if let Quantity::Param(p) = var.quantity {
                seen[p.index()] += 1;
            }
        }
        assert_eq!(seen, [1; N_PARAMS]);
        assert_eq!(Param::Gait.index(), N_PARAMS - 1);
        // The paper's parameters keep the value references they always had.
        let step = VARIABLES.iter().find(|v| v.name == "step_size").unwrap();
        assert_eq!(step.quantity, Quantity::Param(Param::StepSize));
        assert_eq!(step.vr, 12);
        for (k, p) in VARIABLES[..14].iter().enumerate() {
            assert_eq!(
                (p.vr as usize, p.quantity),
                (k, Quantity::Param(param_at(k)))
            );
        }
    }

    fn param_at(k: usize) -> Param {
        [
            Param::MuFore,
            Param::MuHind,
            Param::OffsetFore,
            Param::OffsetHind,
            Param::KneeFore,
            Param::KneeHind,
            Param::OmegaSwing,
            Param::DutyFactor,
            Param::Alpha0,
            Param::B0,
            Param::Coupling,
            Param::KneeSwingLift,
            Param::StepSize,
            Param::MaxInternalSteps,
        ][k]
    }

    #[test]
    fn start_values_round_trip_to_the_hand_tuned_gait() {
        let v = start_values();
        assert_eq!(params_from_values(&v), CpgParams::HAND_TUNED);
        assert_eq!(step_size_from_values(&v), DEFAULT_STEP_SIZE);
        assert_eq!(start_inputs(), CpgInputs::NEUTRAL);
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

    #[test]
    fn inputs_round_trip() {
        let mut c = CpgInputs::NEUTRAL;
        for (i, v) in [
            (Input::Drive, 0.7),
            (Input::Turn, -0.3),
            (Input::GaitCommand, 3.0),
        ] {
            set_input(&mut c, i, v);
            assert_eq!(input_value(&c, i), v);
        }
    }
}
