//! The one table of `ers7.fmu`'s variables and the rest of its model description.
//!
//! Inputs carry the CPG's output names (`hip_FL` ... `knee_HR`, deg), so the two FMUs wire by name. The
//! metric outputs are running values over the samples so far (every 30 ms, as `cosim` samples), so
//! their values at the stop time are the evaluation the optimizer scores.

use fmi_export::{DefaultExperiment, EnumType, Kind, ModelInfo, UnitDef, VarType, Variable};

/// What a variable is, for [`crate::model::Ers7Model`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Hip (J1) set point of leg `n` (FL, FR, HL, HR).
    HipInput(usize),
    /// Knee (J3) set point of leg `n`.
    KneeInput(usize),
    /// A parameter.
    Param(Param),
    /// Trunk origin position, axis `n` (x, y, z).
    Trunk(usize),
    /// Trunk roll, pitch, yaw (`n` = 0, 1, 2).
    Orientation(usize),
    /// Whole-robot centre of mass, axis `n` (x, y).
    Com(usize),
    /// Measured hip angle of leg `n`.
    HipAngle(usize),
    /// Measured knee angle of leg `n`.
    KneeAngle(usize),
    /// A gait metric.
    Metric(Metric),
    /// The number of metric samples so far: the metrics are defined from 1 on.
    Samples,
    /// Whether a sample so far had a paw on the ground: the static margins are defined from then on.
    StaticMarginValid,
    /// Paw `n` touches the ground.
    Contact(usize),
    /// The robot has fallen (trunk too low or tilted too far); the metrics stopped at the fall.
    Fallen,
    /// Where the robot went and how its paws stepped.
    Locomotion(Locomotion),
}

/// The running path and contact-phase metrics ([`plant::metrics::PathMetrics`],
/// [`plant::metrics::ContactPhases`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Locomotion {
    Heading,
    YawRate,
    LateralDrift,
    Curvature,
    Strides,
    StridePeriod,
    /// Fraction of the samples paw `n` touched the ground.
    DutyFactor(usize),
    /// Lift-off lag of leg `n` behind FL, as a fraction of the stride.
    PhaseLag(usize),
}

/// The parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Param {
    Engine,
    Friction,
    HipKp,
    HipKd,
    KneeKp,
    KneeKd,
    AbductorKp,
    AbductorKd,
    MaxTorque,
    InitialKnee,
    StepSize,
    MaxInternalSteps,
}

/// The running gait metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Metric {
    Velocity,
    Vibration,
    WsmMean,
    WsmMin,
    StaticMarginMean,
    StaticMarginMin,
    FallTime,
}

/// One row of the table.
pub type Var = Variable<Quantity>;

const M: [i32; 8] = [0, 1, 0, 0, 0, 0, 0, 0];
const RAD: [i32; 8] = [0, 0, 0, 0, 0, 0, 0, 1];
const M_PER_S: [i32; 8] = [0, 1, -1, 0, 0, 0, 0, 0];
const M_PER_S2: [i32; 8] = [0, 1, -2, 0, 0, 0, 0, 0];
const S: [i32; 8] = [0, 0, 1, 0, 0, 0, 0, 0];
const RAD_PER_S: [i32; 8] = [0, 0, -1, 0, 0, 0, 0, 1];
const PER_M: [i32; 8] = [0, -1, 0, 0, 0, 0, 0, 0];
const NM: [i32; 8] = [1, 2, -2, 0, 0, 0, 0, 0];
const NM_PER_RAD: [i32; 8] = [1, 2, -2, 0, 0, 0, 0, -1];
const NMS_PER_RAD: [i32; 8] = [1, 2, -1, 0, 0, 0, 0, -1];

/// Every unit the variables use.
pub const UNITS: &[UnitDef] = &[
    UnitDef::new("m", M, 1.0),
    UnitDef::new("mm", M, 0.001),
    UnitDef::new("deg", RAD, std::f64::consts::PI / 180.0),
    UnitDef::new("m/s", M_PER_S, 1.0),
    UnitDef::new("g", M_PER_S2, plant::STANDARD_GRAVITY),
    UnitDef::new("s", S, 1.0),
    UnitDef::new("N.m", NM, 1.0),
    UnitDef::new("N.m/rad", NM_PER_RAD, 1.0),
    UnitDef::new("N.m.s/rad", NMS_PER_RAD, 1.0),
    UnitDef::new("deg/s", RAD_PER_S, std::f64::consts::PI / 180.0),
    UnitDef::new("1/m", PER_M, 1.0),
    UnitDef::new("1", [0; 8], 1.0),
];

/// The engine enumeration: item 1 Rapier, item 2 the tree engine.
pub const ENGINES: EnumType = EnumType {
    name: "Engine",
    description: "Physics engine of the plant",
    items: &[
        (
            "rapier",
            "Rapier 0.36 multibody with Rapier's contact solver",
        ),
        (
            "tree",
            "gaitfmu's reduced-coordinate tree simulator (about 10x faster; see models/README.md)",
        ),
    ],
};

/// The default engine (item value): the tree engine, the project's default.
pub const DEFAULT_ENGINE: f64 = 2.0;

const fn input(name: &'static str, vr: u32, q: Quantity, start: f64, d: &'static str) -> Var {
    Variable {
        name,
        vr,
        ty: VarType::Real,
        kind: Kind::Input,
        quantity: q,
        unit: Some("deg"),
        start: Some(start),
        min: None,
        max: None,
        description: d,
    }
}

#[allow(clippy::too_many_arguments)]
const fn param(
    name: &'static str,
    vr: u32,
    p: Param,
    unit: Option<&'static str>,
    start: f64,
    min: f64,
    max: f64,
    d: &'static str,
) -> Var {
    Variable {
        name,
        vr,
        ty: VarType::Real,
        kind: Kind::Fixed,
        quantity: Quantity::Param(p),
        unit,
        start: Some(start),
        min: Some(min),
        max: Some(max),
        description: d,
    }
}

/// An output of type `ty`.
const fn output(
    name: &'static str,
    vr: u32,
    ty: VarType,
    q: Quantity,
    unit: Option<&'static str>,
    d: &'static str,
) -> Var {
    Variable {
        name,
        vr,
        ty,
        kind: Kind::Output,
        quantity: q,
        unit,
        start: None,
        min: None,
        max: None,
        description: d,
    }
}

const fn out(
    name: &'static str,
    vr: u32,
    q: Quantity,
    unit: Option<&'static str>,
    d: &'static str,
) -> Var {
    output(name, vr, VarType::Real, q, unit, d)
}

const fn count(name: &'static str, vr: u32, q: Quantity, d: &'static str) -> Var {
    output(name, vr, VarType::Integer, q, None, d)
}

const fn flag(name: &'static str, vr: u32, q: Quantity, d: &'static str) -> Var {
    output(name, vr, VarType::Boolean, q, None, d)
}

use Quantity::*;

/// The variable table, in `ModelVariables` order.
#[rustfmt::skip]
pub const VARIABLES: &[Var] = &[
    // Inputs: the CPG's outputs, ERS-7 joint convention (fore J1 + swings the paw forward, hind J1 + backward).
    input("hip_FL", 0, HipInput(0), 0.0, "Fore left hip (J1) set point"),
    input("hip_FR", 1, HipInput(1), 0.0, "Fore right hip (J1) set point"),
    input("hip_HL", 2, HipInput(2), 0.0, "Hind left hip (J1) set point"),
    input("hip_HR", 3, HipInput(3), 0.0, "Hind right hip (J1) set point"),
    input("knee_FL", 4, KneeInput(0), 30.0, "Fore left knee (J3) set point"),
    input("knee_FR", 5, KneeInput(1), 30.0, "Fore right knee (J3) set point"),
    input("knee_HL", 6, KneeInput(2), 30.0, "Hind left knee (J3) set point"),
    input("knee_HR", 7, KneeInput(3), 30.0, "Hind right knee (J3) set point"),
    // Parameters (fixed: the plant is built at fmi2ExitInitializationMode).
    Variable { name: "engine", vr: 100, ty: VarType::Enumeration(0), kind: Kind::Fixed, quantity: Param(Param::Engine),
        unit: None, start: Some(DEFAULT_ENGINE), min: Some(1.0), max: Some(2.0),
        description: "Physics engine: 1 = rapier (Rapier multibody), 2 = tree (gaitfmu's tree simulator)" },
    param("friction", 101, Param::Friction, None, 0.99, 0.0, 10.0,
        "Coulomb friction coefficient between paws (and trunk) and the ground"),
    param("hip_kp", 102, Param::HipKp, Some("N.m/rad"), 10.0, 0.0, 1000.0, "Hip (J1) servo stiffness"),
    param("hip_kd", 103, Param::HipKd, Some("N.m.s/rad"), 0.1, 0.0, 100.0, "Hip (J1) servo damping"),
    param("knee_kp", 104, Param::KneeKp, Some("N.m/rad"), 10.0, 0.0, 1000.0, "Knee (J3) servo stiffness"),
    param("knee_kd", 105, Param::KneeKd, Some("N.m.s/rad"), 0.1, 0.0, 100.0, "Knee (J3) servo damping"),
    param("abductor_kp", 106, Param::AbductorKp, Some("N.m/rad"), 10.0, 0.0, 1000.0,
        "Abductor (J2) servo stiffness (the abductors are held at 0)"),
    param("abductor_kd", 107, Param::AbductorKd, Some("N.m.s/rad"), 0.1, 0.0, 100.0, "Abductor (J2) servo damping"),
    param("max_torque", 108, Param::MaxTorque, Some("N.m"), 5.4542, 0.001, 100.0,
        "Servo torque cap (the smaller of this and the URDF effort is used)"),
    param("initial_knee", 109, Param::InitialKnee, Some("deg"), 30.0, -30.0, 127.0,
        "Knee angle of the standing pose the robot starts in (hips and abductors at 0)"),
    param("step_size", 110, Param::StepSize, Some("s"), 0.001, 1e-4, 0.01,
        "Physics step; a communication step must be a whole number of these"),
    param("max_internal_steps", 111, Param::MaxInternalSteps, None, 1e5, 1.0, 1e12,
        "Largest number of physics steps one fmi2DoStep may take; a longer step is refused with an error instead of blocking the master"),
    // Outputs: the robot.
    out("trunk_x", 200, Trunk(0), Some("m"), "Trunk origin, x (forward at the start)"),
    out("trunk_y", 201, Trunk(1), Some("m"), "Trunk origin, y (left)"),
    out("trunk_z", 202, Trunk(2), Some("m"), "Trunk origin, z (height above the ground)"),
    out("roll", 203, Orientation(0), Some("deg"), "Trunk roll"),
    out("pitch", 204, Orientation(1), Some("deg"), "Trunk pitch (positive nose down)"),
    out("yaw", 205, Orientation(2), Some("deg"), "Trunk yaw"),
    out("com_x", 206, Com(0), Some("m"), "Whole-robot centre of mass, x"),
    out("com_y", 207, Com(1), Some("m"), "Whole-robot centre of mass, y"),
    out("angle_hip_FL", 210, HipAngle(0), Some("deg"), "Fore left hip (J1) angle"),
    out("angle_hip_FR", 211, HipAngle(1), Some("deg"), "Fore right hip (J1) angle"),
    out("angle_hip_HL", 212, HipAngle(2), Some("deg"), "Hind left hip (J1) angle"),
    out("angle_hip_HR", 213, HipAngle(3), Some("deg"), "Hind right hip (J1) angle"),
    out("angle_knee_FL", 214, KneeAngle(0), Some("deg"), "Fore left knee (J3) angle"),
    out("angle_knee_FR", 215, KneeAngle(1), Some("deg"), "Fore right knee (J3) angle"),
    out("angle_knee_HL", 216, KneeAngle(2), Some("deg"), "Hind left knee (J3) angle"),
    out("angle_knee_HR", 217, KneeAngle(3), Some("deg"), "Hind right knee (J3) angle"),
    // Outputs: the running gait metrics (sampled every 30 ms from t = 0; frozen at a fall). Every one is a
    // number in every state: before its first sample a metric has the value its description gives.
    out("velocity", 220, Metric(Metric::Velocity), Some("m/s"),
        "Trunk displacement along its initial heading over the time sampled; 0 before the second sample"),
    out("vibration", 221, Metric(Metric::Vibration), Some("g"),
        "Sum over x, y, z of the standard deviation of the (30 ms box-filtered) trunk acceleration; 0 before the first sample"),
    out("wsm", 222, Metric(Metric::WsmMean), Some("mm"),
        "Mean wide stability margin: signed distance from the CoM projection to the polygon of all four paws; 0 before the first sample (samples = 0)"),
    out("wsm_min", 223, Metric(Metric::WsmMin), Some("mm"),
        "Smallest wide stability margin sampled; 0 before the first sample (samples = 0)"),
    out("static_margin", 224, Metric(Metric::StaticMarginMean), Some("mm"),
        "Mean static stability margin (support polygon of the paws in contact only, over the samples with one); 0 while static_margin_valid is false"),
    out("static_margin_min", 225, Metric(Metric::StaticMarginMin), Some("mm"),
        "Smallest static stability margin sampled; 0 while static_margin_valid is false"),
    out("fall_time", 226, Metric(Metric::FallTime), Some("s"), "Time of the fall, or -1 while the robot has not fallen"),
    count("samples", 0, Samples,
        "Number of metric samples so far (every 30 ms from t = 0, the first at fmi2ExitInitializationMode; they stop at a fall): 0 until then, when wsm and wsm_min are 0 by definition"),
    flag("contact_FL", 0, Contact(0), "Fore left paw touches the ground"),
    flag("contact_FR", 1, Contact(1), "Fore right paw touches the ground"),
    flag("contact_HL", 2, Contact(2), "Hind left paw touches the ground"),
    flag("contact_HR", 3, Contact(3), "Hind right paw touches the ground"),
    flag("fallen", 4, Fallen, "The robot has fallen (trunk below 0.07 m or roll/pitch beyond 40 deg); the metrics stop there"),
    flag("static_margin_valid", 5, StaticMarginValid,
        "Some sample so far had a paw on the ground, so static_margin and static_margin_min are measured (they are 0 until then)"),
    // Outputs: where the robot went (the path itself is trunk_x, trunk_y over time), and how its paws stepped,
    // from the same samples as the gait metrics (frozen at a fall).
    out("heading", 230, Locomotion(Locomotion::Heading), Some("deg"),
        "Trunk yaw change since t = 0, unwrapped (positive left, counterclockwise seen from above)"),
    out("yaw_rate", 231, Locomotion(Locomotion::YawRate), Some("deg/s"), "Mean yaw rate since t = 0: heading / time"),
    out("lateral_drift", 232, Locomotion(Locomotion::LateralDrift), Some("m"),
        "Trunk displacement to the left of its initial heading"),
    out("path_curvature", 233, Locomotion(Locomotion::Curvature), Some("1/m"),
        "Signed curvature of the circle fitted to the trunk's path since t = 0 (positive left; the turning radius is its inverse; 0 before three samples)"),
    out("strides", 234, Locomotion(Locomotion::Strides), Some("1"),
        "Complete strides of FL (between two of its lift-offs) since t = 0"),
    out("stride_period", 235, Locomotion(Locomotion::StridePeriod), Some("s"), "Mean stride period (0 before a complete stride)"),
    out("duty_factor_FL", 236, Locomotion(Locomotion::DutyFactor(0)), Some("1"), "Fraction of the samples the fore left paw touched the ground"),
    out("duty_factor_FR", 237, Locomotion(Locomotion::DutyFactor(1)), Some("1"), "Fraction of the samples the fore right paw touched the ground"),
    out("duty_factor_HL", 238, Locomotion(Locomotion::DutyFactor(2)), Some("1"), "Fraction of the samples the hind left paw touched the ground"),
    out("duty_factor_HR", 239, Locomotion(Locomotion::DutyFactor(3)), Some("1"), "Fraction of the samples the hind right paw touched the ground"),
    out("phase_lag_FR", 241, Locomotion(Locomotion::PhaseLag(1)), Some("1"),
        "Fore right paw's lift-off lag behind FL's, fraction of the stride, circular mean over the strides (0 before a complete stride)"),
    out("phase_lag_HL", 242, Locomotion(Locomotion::PhaseLag(2)), Some("1"), "Hind left paw's lift-off lag behind FL's (as phase_lag_FR)"),
    out("phase_lag_HR", 243, Locomotion(Locomotion::PhaseLag(3)), Some("1"), "Hind right paw's lift-off lag behind FL's (as phase_lag_FR)"),
];

/// `ers7.fmu`'s static description.
pub const INFO: ModelInfo<Quantity> = ModelInfo {
    model_name: "ers7",
    model_identifier: "ers7",
    description: "Sony AIBO ERS-7 quadruped on flat ground (URDF in resources/ers7.urdf), PD position servos on every \
                  joint, with its pose, contacts, joint angles and running gait metrics (velocity, vibration, \
                  stability margins) as outputs",
    generation_tool: concat!("gaitfmu plant_fmu ", env!("CARGO_PKG_VERSION")),
    version: env!("CARGO_PKG_VERSION"),
    variables: VARIABLES,
    units: UNITS,
    enumerations: &[ENGINES],
    default_experiment: DefaultExperiment {
        start_time: 0.0,
        stop_time: 12.0,
        step_size: 0.001,
    },
    // The plant's engines cannot copy their complete state (Rapier's contact caches, the tree engine's
    // warm starts are not exposed), so FMU states are not offered rather than offered inexactly.
    can_get_and_set_state: false,
    can_serialize_state: false,
    max_steps_parameter: "max_internal_steps",
    outputs_depend_on_inputs: false,
};

/// The variable of a quantity (every quantity has one row).
pub fn var_of(q: Quantity) -> &'static Var {
    VARIABLES
        .iter()
        .find(|v| v.quantity == q)
        .expect("every quantity has a row")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_consistent() {
        fmi_export::variables::check_table(&INFO).unwrap();
    }

    #[test]
    fn inputs_are_the_cpg_outputs() {
        let inputs: Vec<&str> = VARIABLES
            .iter()
            .filter(|v| v.kind == Kind::Input)
            .map(|v| v.name)
            .collect();
        assert_eq!(inputs, cosim::JOINT_OUTPUTS);
    }
}
