//! `plant`: the quadruped plant, by default the Sony AIBO ERS-7, and its gait [`metrics`]. It knows nothing of
//! FMI: the FMU around it is `plant_fmu`, the co-simulation loop that drives it is `cosim`.
//!
//! The plant is the URDF model on a flat ground, with a position servo on every
//! joint and the sensors the paper's robot would read, simulated by one of two engines
//! ([`Engine`]): Rapier as one multibody (reduced coordinates; the default,
//! `rapier_engine.rs`), or our reduced-coordinate tree simulator ([`tree`], `tree_engine.rs`),
//! the same physics 10-14x faster. The engines sit behind a small private `Dynamics` trait; this
//! module owns what they share: targets, the servo references and their speed limit, the servo
//! law's spring deflection, time and the sensors.
//!
//! Build a [`Plant`] once with [`Plant::new`] (this parses the URDF), then for every evaluation
//! call [`Plant::reset`], and in a loop [`Plant::set_targets`] and [`Plant::step`] (1 ms by
//! default), reading [`Plant::sense`] whenever a sample is due.
//!
//! Conventions: world frame x forward (initial heading), y left, z up, SI units. Joint angles
//! follow the URDF (= ERS-7) convention: fore J1 positive swings the paw forward, hind J1 positive
//! swings it backward, J2 positive abducts outward, J3 positive flexes the knee.
//!
//! The servo on every joint is a PD controller, kp (ref - q) + kd (vref - v), by default
//! ([`ServoModel::ImplicitSpring`]) realised as a joint spring plus joint damping that the
//! engine integrates implicitly, its spring torque capped at the joint's URDF `effort`
//! (5.4542 N m on the ERS-7). The ERS-7 speed limit (URDF `velocity`) is respected by ramping
//! the servo's internal reference towards the commanded target at most at that speed, with the
//! ramp's velocity as the servo's velocity reference. Rapier's default multibody damping is
//! removed. See `models/README.md` for the model, the choices and the known limitations.

// Index loops over legs and joints read better than zipped iterators here.
#![allow(clippy::needless_range_loop)]

pub mod metrics;
pub mod model;
mod rapier_engine;
pub mod tree;
mod tree_engine;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use model::RobotSpec;
pub use tree::TreeConfig;

/// The ERS-7 model, `models/ers7.urdf`, built into the library, so a binary needs no file at run
/// time and runs from anywhere ([`UrdfSource::Ers7`], the default).
pub const ERS7_URDF: &str = include_str!("../../models/ers7.urdf");

/// Where the plant's robot description comes from.
#[derive(Clone, PartialEq)]
pub enum UrdfSource {
    /// The built-in ERS-7 model ([`ERS7_URDF`]). The default.
    Ers7,
    /// A URDF file, read by [`Plant::new`].
    File(PathBuf),
    /// URDF text already read (e.g. stored in an optimizer session); `label` names it in
    /// messages (the file it came from).
    Text {
        /// What to call the text in messages, usually the file it was read from.
        label: PathBuf,
        /// The URDF XML.
        text: Arc<str>,
    },
}

impl UrdfSource {
    /// The name messages use for this description: the file, or `models/ers7.urdf (built in)`.
    pub fn label(&self) -> &Path {
        match self {
            UrdfSource::Ers7 => Path::new("models/ers7.urdf (built in)"),
            UrdfSource::File(p) => p,
            UrdfSource::Text { label, .. } => label,
        }
    }

    /// Reads (if a file) and checks the description.
    pub fn load(&self) -> Result<RobotSpec, PlantError> {
        match self {
            UrdfSource::Ers7 => model::parse(ERS7_URDF, self.label()),
            UrdfSource::File(p) => model::load(p),
            UrdfSource::Text { label, text } => model::parse(text, label),
        }
    }
}

impl std::fmt::Debug for UrdfSource {
    // Not the text itself: a URDF is kilobytes long.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            UrdfSource::Ers7 => write!(f, "Ers7"),
            UrdfSource::File(p) => f.debug_tuple("File").field(p).finish(),
            UrdfSource::Text { label, text } => f
                .debug_struct("Text")
                .field("label", label)
                .field("bytes", &text.len())
                .finish(),
        }
    }
}

/// Leg order everywhere: FL, FR, HL, HR.
pub const LEGS: [&str; 4] = ["FL", "FR", "HL", "HR"];

/// Standard gravity (m/s^2), used for the gravity vector and to express accelerations in g.
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Errors of the plant. Each message says what went wrong and what to do about it.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    /// The URDF file could not be read.
    #[error(
        "cannot read the URDF file {path}: {source}; check the path (the built-in ERS-7 model needs no file)"
    )]
    UrdfRead {
        /// The path that was tried.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The URDF file is larger than any robot description this plant reads ([`model::URDF_LIMIT`]).
    #[error(
        "the URDF file {path} is {bytes} bytes, more than the {limit} bytes a robot description can be (models/ers7.urdf is 7 kB; meshes are separate files)"
    )]
    UrdfTooLarge {
        /// The file.
        path: PathBuf,
        /// Its size.
        bytes: u64,
        /// The bound.
        limit: u64,
    },
    /// The URDF text is not valid URDF XML.
    #[error("the URDF file {path} is malformed: {message}; fix the XML or use models/ers7.urdf")]
    UrdfParse {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// The URDF goes past a bound of the XML reader (nesting depth, attributes per element; see the
    /// `xml_bounds` crate): refused before urdf-rs sees it (its recursive reader overflowed the stack, and
    /// aborted the process, at 10,000 levels).
    #[error("the URDF file {path} is refused at line {line}, column {column}: {problem}")]
    UrdfBound {
        /// The file.
        path: PathBuf,
        /// 1-based line of the element concerned.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Which bound, and why it is there.
        problem: String,
    },
    /// A link the plant needs is not in the URDF.
    #[error("the URDF file {path} has no link named `{link}`; the plant needs a root link `trunk`")]
    MissingLink {
        /// The file.
        path: PathBuf,
        /// The missing link.
        link: String,
    },
    /// A joint refers to a link that does not exist.
    #[error(
        "in the URDF file {path}, joint `{joint}` refers to link `{link}`, which is not defined; add the link or fix the name"
    )]
    JointLinkMissing {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// The link it names.
        link: String,
    },
    /// The links do not form a tree rooted at `trunk`.
    #[error(
        "in the URDF file {path}, link `{link}` is the child of more than one joint (or is the trunk); the links must form a tree rooted at `trunk`"
    )]
    NotATree {
        /// The file.
        path: PathBuf,
        /// The offending link.
        link: String,
    },
    /// A link has no positive mass.
    #[error(
        "in the URDF file {path}, link `{link}` has mass {mass}; every link needs an <inertial> with a positive mass"
    )]
    BadMass {
        /// The file.
        path: PathBuf,
        /// The link.
        link: String,
        /// The mass found.
        mass: f64,
    },
    /// A joint the plant drives is missing.
    #[error(
        "the URDF file {path} has no joint named `{joint}`; the plant expects revolute joints FL_J1..FL_J3, FR_J1.., HL_J1.., HR_J1..HR_J3 (see models/ers7.urdf)"
    )]
    MissingJoint {
        /// The file.
        path: PathBuf,
        /// The missing joint.
        joint: String,
    },
    /// A driven joint is not revolute.
    #[error(
        "in the URDF file {path}, joint `{joint}` is {found}, but the plant drives it as a revolute joint; make it type=\"revolute\""
    )]
    WrongJointType {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// The type found.
        found: String,
    },
    /// A driven joint has unusable limits.
    #[error(
        "in the URDF file {path}, joint `{joint}` has unusable limits ({detail}); it needs finite lower < upper and positive effort and velocity"
    )]
    BadLimit {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// The values found.
        detail: String,
    },
    /// A leg's joints are not the chain trunk -> J1 -> J2 -> J3.
    #[error(
        "in the URDF file {path}, joint `{joint}` has parent link `{found}`, but a leg must be the chain trunk -J1-> shoulder -J2-> upper leg -J3-> lower leg, so its parent must be `{expected}`"
    )]
    WrongLegChain {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// The parent link the chain needs.
        expected: String,
        /// The parent link found.
        found: String,
    },
    /// The lower-leg link has no (single) paw sphere.
    #[error(
        "in the URDF file {path}, link `{link}` (child of a J3 joint) needs exactly one <sphere> collision: the paw"
    )]
    MissingPaw {
        /// The file.
        path: PathBuf,
        /// The link.
        link: String,
    },
    /// A configuration value is out of range.
    #[error("invalid plant configuration: {0}")]
    InvalidConfig(String),
    /// A joint target is NaN or infinite.
    #[error("joint target {joint} = {value} is not a finite angle; targets must be finite, in rad")]
    NonFiniteTarget {
        /// The joint, e.g. `FL_J1`.
        joint: String,
        /// The value given.
        value: f64,
    },
    /// A caller-provided buffer has the wrong length.
    #[error(
        "{what} needs a buffer of {expected} entries, got {got}; size it with Plant::link_count()"
    )]
    BufferSize {
        /// What the buffer is for.
        what: &'static str,
        /// The length needed.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// The simulation produced a non-finite state.
    #[error(
        "the simulation diverged at t = {time} s ({what} is not finite); call reset(), and consider a smaller dt or more solver iterations"
    )]
    Diverged {
        /// Simulation time of the failure.
        time: f64,
        /// Which quantity.
        what: &'static str,
    },
}

/// Joint angles (rad) indexed by [`LEGS`]: used both as servo targets and as measured angles.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointTargets {
    /// J1 (hip pitch, "rotator"), driven by the CPG.
    pub hip: [f64; 4],
    /// J2 (abductor), held at 0 in the crawl.
    pub abductor: [f64; 4],
    /// J3 (knee).
    pub knee: [f64; 4],
}

impl JointTargets {
    /// All hips and abductors at 0 and every knee at `knee` (rad).
    pub fn standing(knee: f64) -> Self {
        Self {
            hip: [0.0; 4],
            abductor: [0.0; 4],
            knee: [knee; 4],
        }
    }

    /// Angle of leg `leg`, joint `joint` (0 = J1, 1 = J2, 2 = J3).
    pub fn get(&self, leg: usize, joint: usize) -> f64 {
        match joint {
            0 => self.hip[leg],
            1 => self.abductor[leg],
            _ => self.knee[leg],
        }
    }

    fn set(&mut self, leg: usize, joint: usize, v: f64) {
        match joint {
            0 => self.hip[leg] = v,
            1 => self.abductor[leg] = v,
            _ => self.knee[leg] = v,
        }
    }
}

/// What the robot senses at one instant. Plain arrays, world frame, SI units.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sensors {
    /// Simulation time (s).
    pub time: f64,
    /// Trunk frame origin (the body centre between the four hips) in the world (m).
    pub trunk_position: [f64; 3],
    /// Trunk orientation as roll, pitch, yaw (rad), Z-Y-X convention (R = Rz(yaw) Ry(pitch)
    /// Rx(roll)). Positive pitch is nose down; positive roll lowers the right side.
    pub orientation: [f64; 3],
    /// Where the trunk's motion sensor sits in the world (m): [`PlantConfig::imu_point`], by
    /// default the trunk link's centre of mass. [`Sensors::trunk_velocity`] is its velocity,
    /// [`Sensors::trunk_acceleration`] its (filtered) acceleration.
    pub imu_position: [f64; 3],
    /// Linear velocity (m/s) of the sensor point [`Sensors::imu_position`] (by default the
    /// trunk's centre of mass).
    pub trunk_velocity: [f64; 3],
    /// Linear acceleration (m/s^2) of the sensor point [`Sensors::imu_position`] (by default
    /// the trunk's centre of mass), world frame, gravity excluded: the mean over the last
    /// [`PlantConfig::accel_window_steps`] steps, i.e. the velocity change over that window
    /// divided by its duration (an accelerometer with a box filter; add 9.80665 m/s^2 on z for
    /// what a real accelerometer reads at rest).
    pub trunk_acceleration: [f64; 3],
    /// Whole-robot centre of mass (m).
    pub com: [f64; 3],
    /// Paw sphere centres (m), [`LEGS`] order.
    pub paw_position: [[f64; 3]; 4],
    /// Whether each paw touches the ground: the paw sphere is within
    /// [`PlantConfig::contact_distance`] of the ground plane (or penetrates it).
    pub paw_contact: [bool; 4],
}

/// The world pose of one URDF link frame (see [`Plant::link_poses`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkPose {
    /// Origin of the link frame in the world (m).
    pub position: [f64; 3],
    /// Orientation of the link frame as a unit quaternion `[x, y, z, w]` (the order three.js
    /// and glTF use).
    pub rotation: [f64; 4],
}

impl Default for LinkPose {
    fn default() -> Self {
        LinkPose {
            position: [0.0; 3],
            rotation: [0.0, 0.0, 0.0, 1.0],
        }
    }
}

/// How a link hangs from its parent, for the link poses an engine does not simulate as a body
/// (an upper leg merged into its shoulder by `rigid_abductors`).
#[derive(Clone, Copy, Debug)]
struct LinkJoint {
    /// The link (index into the URDF's links).
    link: usize,
    /// Its parent link, `None` for the trunk.
    parent: Option<usize>,
    /// The joint origin in the parent's frame.
    origin: nalgebra::Isometry3<f64>,
    /// The joint axis (unit, joint frame); zero for a fixed joint.
    axis: nalgebra::Vector3<f64>,
    /// The driven joint `(leg, j)` it is, if any.
    driven: Option<(usize, usize)>,
}

/// Servo gains of the PD position servos (implicit, torque based).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoGains {
    /// Proportional gain (N m/rad).
    pub kp: f64,
    /// Derivative gain (N m s/rad).
    pub kd: f64,
}

/// How the PD position servos are realised in Rapier.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ServoModel {
    /// Rapier's joint motor (`MotorModel::ForceBased`), a constraint solved with the contacts by
    /// the PGS solver, capped at the joint's max torque.
    MotorConstraint,
    /// A joint spring (kp) and joint damping (kd), both integrated implicitly in the multibody's
    /// generalized dynamics (backward Euler), outside the constraint solver. The torque cap is
    /// applied to the spring part by moving its rest point to at most `max_torque / kp` from the
    /// measured angle every step; the damping part is not capped.
    ImplicitSpring,
}

/// Which physics engine simulates the robot. In files (sessions, best.json, evaluation settings) it is
/// written by its lower-case [`Engine::name`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// Rapier 0.36 multibody (reduced coordinates) with Rapier's contact solver. The default.
    #[default]
    Rapier,
    /// The small reduced-coordinate simulator of [`tree`], written for this robot: the same
    /// kind of physics (floating tree, implicit joint springs, velocity-level contacts with
    /// Coulomb friction) in a fraction of the time. See models/README.md for how the two agree.
    Tree,
}

impl Engine {
    /// Both engines, in the order the command line lists them.
    pub const ALL: [Engine; 2] = [Engine::Rapier, Engine::Tree];

    /// The engine of files written before the engine was recorded (sessions, best.json): Rapier, the only
    /// engine then.
    pub fn before_the_choice() -> Engine {
        Engine::Rapier
    }

    /// The other engine (the one an optimizer checks its best gaits on).
    pub fn other(self) -> Engine {
        match self {
            Engine::Rapier => Engine::Tree,
            Engine::Tree => Engine::Rapier,
        }
    }

    /// Lower-case name, as on a command line and in files: `rapier`, `tree`.
    pub fn name(self) -> &'static str {
        match self {
            Engine::Rapier => "rapier",
            Engine::Tree => "tree",
        }
    }

    /// The engine of a lower-case name ([`Engine::name`]).
    pub fn from_name(name: &str) -> Option<Engine> {
        Engine::ALL.into_iter().find(|e| e.name() == name)
    }
}

/// Plant configuration. Every field is public; see [`PlantConfig::default`] for the values.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantConfig {
    /// The physics engine. Default [`Engine::Rapier`].
    pub engine: Engine,
    /// Settings of [`Engine::Tree`] (ignored by Rapier).
    pub tree: TreeConfig,
    /// The robot description. Default [`UrdfSource::Ers7`], the built-in `models/ers7.urdf`.
    /// Another URDF must have the same leg structure (see [`model`]).
    pub urdf: UrdfSource,
    /// Time step (s). Default 0.001.
    pub dt: f64,
    /// Rapier solver iterations per step (each is a substep). Default 1: the cost is linear in
    /// it (about 50 us per iteration on the development machine, most of it recomputing the
    /// multibody mass matrix), and the standing, drop, servo and crawl tests pass with 1.
    pub solver_iterations: usize,
    /// Projected Gauss-Seidel iterations inside each solver iteration (Rapier's
    /// `num_internal_pgs_iterations`). Cheaper than `solver_iterations`: each
    /// solver iteration is a substep that recomputes the multibody mass matrix (most of the cost),
    /// a PGS iteration only sweeps the constraints again. Default 2.
    pub pgs_iterations: usize,
    /// Internal stabilization iterations per solver iteration. Default 1 (Rapier's default).
    pub stabilization_iterations: usize,
    /// Whether Rapier also solves friction in the biased (position-correcting) pass
    /// (`IntegrationParameters::friction_in_bias_pass`). Default false, Rapier's default: with
    /// it on, the standing robot's paws crept apart exponentially (hip 0.2 deg after 12 s,
    /// 1.5 deg and 4 mm of paw travel after 24 s, doubling about every 4 s): friction reacting
    /// to bias velocities pumps a slow lean mode, as Rapier's documentation warns. With it off
    /// the paws hold to 0.01 mm over 24 s (test `standing_does_not_creep`).
    pub friction_in_bias_pass: bool,
    /// Coulomb friction coefficient between paw and ground (both colliders get it, averaged).
    /// Default 0.99, as in the Webots ERS-7 model.
    pub friction: f64,
    /// Restitution of all contacts. Default 0.0: Webots uses 0.5 but only above 0.01 m/s
    /// impact speed; Rapier has no such threshold, and a bounce at every slow footfall is not
    /// what the ERS-7 does. Set it on purpose if you want bouncing.
    pub restitution: f64,
    /// How the servos are realised. Default [`ServoModel::ImplicitSpring`] (see its docs and
    /// models/README.md for why).
    pub servo_model: ServoModel,
    /// If true, every abductor (J2) is rigid at 0 instead of servoed at 0: each upper leg is
    /// merged into its shoulder link (exact combined mass properties), which removes 4 bodies
    /// and 4 degrees of freedom and makes a step markedly cheaper. Abductor targets are then
    /// ignored (reported as 0). Default false (a servo on every joint, as the issue asks).
    pub rigid_abductors: bool,
    /// If true, the trunk is split into four coincident quarters (a quarter of its mass and
    /// inertia each, welded together by fixed impulse joints) and every leg with its quarter is
    /// its own multibody: four multibodies of 4 links and 9 degrees of freedom instead of one of
    /// 13 links and 18. The legs and servos are the same; only the trunk's rigidity comes from
    /// the constraint solver instead of reduced coordinates. A step is markedly cheaper
    /// (Rapier's multibody update grows with links x dofs^2): about 0.7x in the benchmark. The
    /// trunk then flexes a little (up to 0.09 deg between quarters while crawling; see
    /// [`Plant::trunk_part_spread`] and models/README.md). Default false.
    pub per_leg_multibodies: bool,
    /// Servo gains for J1 (hip). Default kp 10 N m/rad, kd 0.1 N m s/rad (stiffer servos made
    /// the standing robot chatter and creep with 2 solver iterations; see models/README.md).
    pub hip_gains: ServoGains,
    /// Servo gains for J2 (abductor). Default as the hip.
    pub abductor_gains: ServoGains,
    /// Servo gains for J3 (knee). Default as the hip.
    pub knee_gains: ServoGains,
    /// Cap on servo torque (N m); the smaller of this and the URDF `effort` is used.
    /// Default 5.4542 (ERS-7).
    pub max_torque: f64,
    /// Whether to respect the URDF `velocity` limit by ramping the servo reference. Default true.
    pub limit_speed: bool,
    /// Viscous damping (N m s/rad) on every leg joint, besides the servo's kd. Rapier's default
    /// multibody damping (0.1 on every rotation, the floating trunk included) is removed; this
    /// puts back only joint damping, on purpose. Default 0.
    pub joint_damping: f64,
    /// Initial joint angles (rad). Default: hips and abductors 0, knees 30 deg.
    pub initial_pose: JointTargets,
    /// Clearance (m) between the lowest paw and the ground at reset. Default 0 (paws on the
    /// ground, trunk pitched so that all four touch). Set e.g. 0.02 for a drop test.
    pub drop_height: f64,
    /// If true the trunk is fixed in the air (robot lifted), for servo tests. Default false.
    pub fixed_trunk: bool,
    /// Height (m) of the trunk origin when `fixed_trunk` is set. Default 0.3.
    pub lifted_height: f64,
    /// A paw counts as touching the ground when its sphere is at most this far above it (m).
    /// Default 0.001 (contacts are slightly soft: a loaded paw sinks about 0.1 mm).
    pub contact_distance: f64,
    /// Steps over which [`Sensors::trunk_acceleration`] is averaged. Default 30 (= the 30 ms
    /// sample interval at dt = 1 ms). Must be >= 1.
    pub accel_window_steps: usize,
    /// The point of the trunk, in the URDF trunk frame (m), whose velocity and acceleration the
    /// sensors report ([`Sensors::trunk_velocity`], [`Sensors::trunk_acceleration`],
    /// [`Sensors::imu_position`]). Default `None`: the trunk link's centre of mass (its URDF
    /// `<inertial>` origin), which the vibration metric has always used. Set e.g. the ERS-7
    /// accelerometer's position to measure vibration where the real robot does.
    pub imu_point: Option<[f64; 3]>,
}

impl Default for PlantConfig {
    fn default() -> Self {
        let gains = ServoGains { kp: 10.0, kd: 0.1 };
        Self {
            engine: Engine::Rapier,
            tree: TreeConfig::default(),
            urdf: UrdfSource::Ers7,
            dt: 0.001,
            solver_iterations: 1,
            pgs_iterations: 2,
            stabilization_iterations: 1,
            friction_in_bias_pass: false,
            friction: 0.99,
            restitution: 0.0,
            servo_model: ServoModel::ImplicitSpring,
            rigid_abductors: false,
            per_leg_multibodies: false,
            hip_gains: gains,
            abductor_gains: gains,
            knee_gains: gains,
            max_torque: 5.4542,
            limit_speed: true,
            joint_damping: 0.0,
            initial_pose: JointTargets::standing(30f64.to_radians()),
            drop_height: 0.0,
            fixed_trunk: false,
            lifted_height: 0.3,
            contact_distance: 0.001,
            accel_window_steps: 30,
            imu_point: None,
        }
    }
}

impl PlantConfig {
    fn validate(&self) -> Result<(), PlantError> {
        let bad = |m: String| Err(PlantError::InvalidConfig(m));
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.01) {
            return bad(format!(
                "dt = {} s; use a step in (0, 0.01] s, e.g. 0.001",
                self.dt
            ));
        }
        if self.solver_iterations == 0 {
            return bad("solver_iterations = 0; use at least 1".into());
        }
        if self.pgs_iterations == 0 {
            return bad("pgs_iterations = 0; use at least 1".into());
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return bad(format!("friction = {}; use a value >= 0", self.friction));
        }
        if !(self.restitution.is_finite() && (0.0..=1.0).contains(&self.restitution)) {
            return bad(format!(
                "restitution = {}; use a value in [0, 1]",
                self.restitution
            ));
        }
        for (n, g) in [
            ("hip_gains", self.hip_gains),
            ("abductor_gains", self.abductor_gains),
            ("knee_gains", self.knee_gains),
        ] {
            if !(g.kp.is_finite() && g.kd.is_finite() && g.kp >= 0.0 && g.kd >= 0.0)
                || g.kp + g.kd <= 0.0
            {
                return bad(format!(
                    "{n} = kp {} kd {}; gains must be finite, >= 0, not both 0",
                    g.kp, g.kd
                ));
            }
        }
        if !(self.max_torque.is_finite() && self.max_torque > 0.0) {
            return bad(format!(
                "max_torque = {}; use a positive torque",
                self.max_torque
            ));
        }
        if !(self.joint_damping.is_finite() && self.joint_damping >= 0.0) {
            return bad(format!(
                "joint_damping = {}; use a value >= 0",
                self.joint_damping
            ));
        }
        if !(self.drop_height.is_finite() && (0.0..=1.0).contains(&self.drop_height)) {
            return bad(format!(
                "drop_height = {} m; use [0, 1] m",
                self.drop_height
            ));
        }
        if !(self.lifted_height.is_finite() && self.lifted_height > 0.0) {
            return bad(format!(
                "lifted_height = {} m; use a positive height",
                self.lifted_height
            ));
        }
        if !(self.contact_distance.is_finite() && self.contact_distance >= 0.0) {
            return bad(format!(
                "contact_distance = {} m; use a value >= 0, e.g. 0.001",
                self.contact_distance
            ));
        }
        if self.accel_window_steps == 0 {
            return bad("accel_window_steps = 0; use at least 1".into());
        }
        if let Some(p) = self.imu_point
            && !p.iter().all(|x| x.is_finite() && x.abs() <= 1.0)
        {
            return bad(format!(
                "imu_point = {p:?} m; use a finite point of the trunk frame, within 1 m of its origin (or None for the trunk's centre of mass)"
            ));
        }
        if self.engine == Engine::Tree {
            self.tree.validate().map_err(PlantError::InvalidConfig)?;
            if self.per_leg_multibodies {
                return bad(
                    "per_leg_multibodies is a Rapier option; the tree engine always simulates one tree (set per_leg_multibodies = false or engine = Rapier)".into(),
                );
            }
            if self.servo_model != ServoModel::ImplicitSpring {
                return bad(
                    "servo_model MotorConstraint is a Rapier option; the tree engine realises the servos as implicit springs (use ServoModel::ImplicitSpring or engine = Rapier)".into(),
                );
            }
        }
        Ok(())
    }
}

/// One driven joint: its limits and servo, as the plant uses them.
#[derive(Clone, Copy, Debug)]
struct JointSlot {
    /// False for an abductor made rigid by `rigid_abductors`.
    active: bool,
    lower: f64,
    upper: f64,
    max_speed: f64,
    max_torque: f64,
    gains: ServoGains,
}

impl JointSlot {
    /// Angle `q` (rad) brought within the joint's range; 0 for a rigid abductor.
    fn within_range(&self, q: f64) -> f64 {
        if self.active {
            q.clamp(self.lower, self.upper)
        } else {
            0.0
        }
    }

    /// The servo's spring deflection `e` (rad) at angle `q` for reference `r` and reference
    /// speed `vref`: the servo torque is `kp e - kd v`, which equals `kp (r - q) + kd (vref - v)`
    /// with the spring part `kp e` capped at the joint's max torque.
    fn spring_error(&self, q: f64, r: f64, vref: f64) -> f64 {
        let kp = self.gains.kp.max(1e-9);
        let lead = self.gains.kd / kp * vref;
        let span = self.max_torque / kp;
        (r + lead - q).clamp(-span, span)
    }
}

/// What the plant needs from a physics engine. Both engines hold the same robot and servo law;
/// the plant around them does targets, the servo references, time and the sensors.
trait Dynamics: Send {
    /// Back to the initial state built at construction.
    fn reset(&mut self);
    /// One step with servo references `refs` (rad) and their speeds `vrefs` (rad/s);
    /// `Err(what)` if the state is no longer finite.
    fn step(&mut self, refs: &[[f64; 3]; 4], vrefs: &[[f64; 3]; 4]) -> Result<(), &'static str>;
    /// Measured angle (rad) of leg `leg`, joint `j` (0 for a rigid joint).
    fn joint_angle(&self, leg: usize, j: usize) -> f64;
    /// Measured speed (rad/s) of leg `leg`, joint `j` (0 for a rigid joint).
    fn joint_velocity(&self, leg: usize, j: usize) -> f64;
    /// Trunk frame: rotation (columns = trunk axes in the world) and origin.
    fn trunk_pose(&self) -> (nalgebra::Matrix3<f64>, nalgebra::Vector3<f64>);
    /// Velocity (m/s) of the trunk point `local` (URDF trunk frame, m).
    fn trunk_point_velocity(&self, local: [f64; 3]) -> [f64; 3];
    /// Linear momentum of the whole robot (kg m/s).
    fn linear_momentum(&self) -> [f64; 3];
    /// Whole-robot centre of mass (m).
    fn com(&self) -> [f64; 3];
    /// Paw sphere centre of leg `leg` (m).
    fn paw_position(&self, leg: usize) -> [f64; 3];
    /// World pose (rotation, frame origin) of URDF link `link` (index into the URDF's
    /// links), or `None` for a link the engine does not hold as a body of its own (merged
    /// into its parent); the plant then derives it from the parent.
    fn link_pose(&self, link: usize) -> Option<(nalgebra::Matrix3<f64>, nalgebra::Vector3<f64>)>;
    /// See [`Plant::trunk_part_spread`].
    fn trunk_part_spread(&self) -> (f64, f64) {
        (0.0, 0.0)
    }
}

/// The ERS-7 simulation. `Send`: use one per worker thread.
pub struct Plant {
    cfg: PlantConfig,
    spec: RobotSpec,
    engine: Box<dyn Dynamics>,
    /// `[leg][joint]`.
    joints: [[JointSlot; 3]; 4],
    paw_radius: [f64; 4],
    /// Every URDF link with its joint, parents before children.
    link_joints: Vec<LinkJoint>,
    targets: JointTargets,
    /// Servo references (rate limited towards `targets`), `[leg][joint]`.
    refs: [[f64; 3]; 4],
    /// Their speeds (rad/s).
    vrefs: [[f64; 3]; 4],
    time: f64,
    steps: u64,
    /// The sensor point in the URDF trunk frame (m): [`PlantConfig::imu_point`] or the trunk's
    /// centre of mass.
    imu_local: [f64; 3],
    /// Ring of the sensor point's velocity over the last `accel_window_steps + 1` steps.
    vel_ring: Vec<[f64; 3]>,
    ring_head: usize,
    ring_filled: usize,
}

impl Plant {
    /// Parses the URDF, builds the engine's world and puts the robot in its initial pose.
    pub fn new(cfg: PlantConfig) -> Result<Plant, PlantError> {
        cfg.validate()?;
        let spec = cfg.urdf.load()?;
        Self::from_spec(cfg, spec)
    }

    /// Like [`Plant::new`] but from URDF text; messages name it by `cfg.urdf`'s file or label, or
    /// `<urdf text>` when that is the default.
    pub fn from_urdf_str(mut cfg: PlantConfig, urdf: &str) -> Result<Plant, PlantError> {
        let label = match &cfg.urdf {
            UrdfSource::Ers7 => PathBuf::from("<urdf text>"),
            other => other.label().to_path_buf(),
        };
        cfg.urdf = UrdfSource::Text {
            label,
            text: urdf.into(),
        };
        Self::new(cfg)
    }

    fn from_spec(cfg: PlantConfig, spec: RobotSpec) -> Result<Plant, PlantError> {
        let mut joints = [[JointSlot {
            active: false,
            lower: 0.0,
            upper: 0.0,
            max_speed: 0.0,
            max_torque: 0.0,
            gains: cfg.hip_gains,
        }; 3]; 4];
        for leg in 0..4 {
            for j in 0..3 {
                if j == 1 && cfg.rigid_abductors {
                    continue;
                }
                let js = &spec.joints[leg][j];
                joints[leg][j] = JointSlot {
                    active: true,
                    lower: js.lower,
                    upper: js.upper,
                    max_speed: js.velocity,
                    max_torque: js.effort.min(cfg.max_torque),
                    gains: [cfg.hip_gains, cfg.abductor_gains, cfg.knee_gains][j],
                };
            }
        }
        let engine: Box<dyn Dynamics> = match cfg.engine {
            Engine::Rapier => Box::new(rapier_engine::RapierEngine::new(&cfg, &spec, &joints)?),
            Engine::Tree => Box::new(tree_engine::TreeEngine::new(&cfg, &spec, &joints)?),
        };
        let window = cfg.accel_window_steps;
        let imu_local = match cfg.imu_point {
            Some(p) => p,
            None => spec
                .robot
                .links
                .iter()
                .find(|l| l.name == model::TRUNK_LINK)
                .map(|l| l.inertial.origin.xyz.0)
                .ok_or_else(|| PlantError::InvalidConfig("the robot has no trunk link".into()))?,
        };
        let mut plant = Plant {
            imu_local,
            engine,
            joints,
            paw_radius: std::array::from_fn(|i| spec.paws[i].radius),
            link_joints: link_joints(&spec),
            targets: cfg.initial_pose,
            refs: [[0.0; 3]; 4],
            vrefs: [[0.0; 3]; 4],
            time: 0.0,
            steps: 0,
            vel_ring: vec![[0.0; 3]; window + 1],
            ring_head: 0,
            ring_filled: 0,
            cfg,
            spec,
        };
        plant.check_targets(&plant.cfg.initial_pose.clone())?;
        plant.reset();
        Ok(plant)
    }

    /// The initial servo reference of leg `leg`, joint `j`: the initial pose, clamped.
    fn initial_ref(&self, leg: usize, j: usize) -> f64 {
        self.joints[leg][j].within_range(self.cfg.initial_pose.get(leg, j))
    }

    /// Back to the initial pose at t = 0, all velocities zero, contacts forgotten. Does not
    /// reload the URDF. After `reset` the plant behaves bit for bit like a new one.
    pub fn reset(&mut self) {
        self.engine.reset();
        self.targets = self.cfg.initial_pose;
        for leg in 0..4 {
            for j in 0..3 {
                self.refs[leg][j] = self.initial_ref(leg, j);
            }
        }
        self.vrefs = [[0.0; 3]; 4];
        self.time = 0.0;
        self.steps = 0;
        self.vel_ring.iter_mut().for_each(|v| *v = [0.0; 3]);
        self.ring_head = 0;
        self.ring_filled = 0;
        let v = self.engine.trunk_point_velocity(self.imu_local);
        self.push_velocity(v);
    }

    fn check_targets(&self, t: &JointTargets) -> Result<(), PlantError> {
        for leg in 0..4 {
            for j in 0..3 {
                let v = t.get(leg, j);
                if !v.is_finite() {
                    return Err(PlantError::NonFiniteTarget {
                        joint: self.spec.joints[leg][j].name.clone(),
                        value: v,
                    });
                }
            }
        }
        Ok(())
    }

    /// Sets the servo targets (rad, URDF/ERS-7 convention). Targets outside a joint's range are
    /// clamped to it. A NaN or infinite target is an error and leaves the old targets in place.
    pub fn set_targets(&mut self, targets: &JointTargets) -> Result<(), PlantError> {
        self.check_targets(targets)?;
        for leg in 0..4 {
            for j in 0..3 {
                let v = self.joints[leg][j].within_range(targets.get(leg, j));
                self.targets.set(leg, j, v);
            }
        }
        Ok(())
    }

    /// The current (clamped) servo targets.
    pub fn targets(&self) -> JointTargets {
        self.targets
    }

    /// Advances the simulation by one `dt`. Returns [`PlantError::Diverged`] if the state is no
    /// longer finite (then call [`Plant::reset`]).
    pub fn step(&mut self) -> Result<(), PlantError> {
        let dt = self.cfg.dt;
        for leg in 0..4 {
            for j in 0..3 {
                let s = self.joints[leg][j];
                if !s.active {
                    continue;
                }
                let target = self.targets.get(leg, j);
                let old = self.refs[leg][j];
                let (new, vel) = if self.cfg.limit_speed {
                    let max = s.max_speed * dt;
                    let new = old + (target - old).clamp(-max, max);
                    (new, (new - old) / dt)
                } else {
                    (target, 0.0)
                };
                self.refs[leg][j] = new;
                self.vrefs[leg][j] = vel;
            }
        }
        let time = (self.steps + 1) as f64 * dt;
        self.engine
            .step(&self.refs, &self.vrefs)
            .map_err(|what| PlantError::Diverged { time, what })?;
        self.steps += 1;
        self.time = time;
        let (_, p) = self.engine.trunk_pose();
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return Err(PlantError::Diverged {
                time: self.time,
                what: "trunk position",
            });
        }
        let v = self.engine.trunk_point_velocity(self.imu_local);
        if !v.iter().all(|x| x.is_finite()) {
            return Err(PlantError::Diverged {
                time: self.time,
                what: "trunk velocity",
            });
        }
        self.push_velocity(v);
        Ok(())
    }

    fn push_velocity(&mut self, v: [f64; 3]) {
        let n = self.vel_ring.len();
        self.ring_head = (self.ring_head + 1) % n;
        self.vel_ring[self.ring_head] = v;
        self.ring_filled = (self.ring_filled + 1).min(n);
    }

    /// Simulation time (s) since the last reset.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Number of steps since the last reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The configuration this plant was built with.
    pub fn config(&self) -> &PlantConfig {
        &self.cfg
    }

    /// Linear momentum of the whole robot (kg m/s): the sum of every link's mass times the
    /// velocity of its centre of mass. Not a sensor of the real robot; for tests of the physics
    /// (in free flight only gravity changes it).
    pub fn linear_momentum(&self) -> [f64; 3] {
        self.engine.linear_momentum()
    }

    /// Total mass of the robot from the URDF (kg).
    pub fn total_mass(&self) -> f64 {
        self.spec.total_mass
    }

    fn per_joint(&self, read: impl Fn(usize, usize) -> f64) -> JointTargets {
        let mut out = JointTargets::default();
        for leg in 0..4 {
            for j in 0..3 {
                if self.joints[leg][j].active {
                    out.set(leg, j, read(leg, j));
                }
            }
        }
        out
    }

    /// Measured joint angles (rad).
    pub fn joint_angles(&self) -> JointTargets {
        self.per_joint(|leg, j| self.engine.joint_angle(leg, j))
    }

    /// Measured joint speeds (rad/s).
    pub fn joint_velocities(&self) -> JointTargets {
        self.per_joint(|leg, j| self.engine.joint_velocity(leg, j))
    }

    /// Reads all sensors.
    pub fn sense(&self) -> Sensors {
        let (r, t) = self.engine.trunk_pose();
        let (ex, ey, ez) = (r.column(0), r.column(1), r.column(2));
        let pitch = (-ex.z).clamp(-1.0, 1.0).asin();
        let roll = ey.z.atan2(ez.z);
        let yaw = ex.y.atan2(ex.x);
        let mut paw_position = [[0.0; 3]; 4];
        let mut paw_contact = [false; 4];
        for leg in 0..4 {
            paw_position[leg] = self.engine.paw_position(leg);
            // Contact is decided geometrically against the flat ground (Rapier's "active"
            // contacts include speculative ones up to 2 cm away): the sphere is within
            // `contact_distance` of it (or penetrating).
            paw_contact[leg] =
                paw_position[leg][2] - self.paw_radius[leg] <= self.cfg.contact_distance;
        }
        let n = self.vel_ring.len();
        let span = self.ring_filled.saturating_sub(1).min(n - 1);
        let mut acc = [0.0; 3];
        if span > 0 {
            let now = self.vel_ring[self.ring_head];
            let then = self.vel_ring[(self.ring_head + n - span) % n];
            let dt = span as f64 * self.cfg.dt;
            for k in 0..3 {
                acc[k] = (now[k] - then[k]) / dt;
            }
        }
        let imu = t + r * nalgebra::Vector3::from(self.imu_local);
        Sensors {
            time: self.time,
            trunk_position: [t.x, t.y, t.z],
            orientation: [roll, pitch, yaw],
            imu_position: [imu.x, imu.y, imu.z],
            trunk_velocity: self.engine.trunk_point_velocity(self.imu_local),
            trunk_acceleration: acc,
            com: self.engine.com(),
            paw_position,
            paw_contact,
        }
    }

    /// How far the trunk parts are from each other: the largest distance (m) and angle (rad)
    /// between any part and the FL part. Always (0, 0) for a single multibody and for the tree
    /// engine; with [`PlantConfig::per_leg_multibodies`] it measures how rigid the welded trunk
    /// is.
    pub fn trunk_part_spread(&self) -> (f64, f64) {
        self.engine.trunk_part_spread()
    }

    /// Servo torque limit actually used for leg `leg`, joint `joint` (N m).
    pub fn joint_max_torque(&self, leg: usize, joint: usize) -> f64 {
        self.joints[leg][joint].max_torque
    }

    /// Joint range `(lower, upper)` (rad) of leg `leg`, joint `joint`, from the URDF.
    pub fn joint_limits(&self, leg: usize, joint: usize) -> (f64, f64) {
        let s = self.joints[leg][joint];
        (s.lower, s.upper)
    }

    /// Number of links in the URDF: the length of the buffer [`Plant::link_poses`] fills.
    pub fn link_count(&self) -> usize {
        self.spec.robot.links.len()
    }

    /// Names of the URDF links, in the order of [`Plant::link_poses`].
    pub fn link_names(&self) -> impl Iterator<Item = &str> {
        self.spec.robot.links.iter().map(|l| l.name.as_str())
    }

    /// Fills `out` (one entry per URDF link, in the URDF's order, see [`Plant::link_count`])
    /// with every link frame's world pose, read from the engine's bodies; a link the engine
    /// merged into its parent (the upper legs with `rigid_abductors`) is placed from its
    /// parent through its joint. Allocation-free.
    pub fn link_poses(&self, out: &mut [LinkPose]) -> Result<(), PlantError> {
        if out.len() != self.link_count() {
            return Err(PlantError::BufferSize {
                what: "Plant::link_poses",
                expected: self.link_count(),
                got: out.len(),
            });
        }
        use nalgebra::{Isometry3, Rotation3, Translation3, Unit, UnitQuaternion};
        let iso = |p: &LinkPose| {
            let [x, y, z, w] = p.rotation;
            Isometry3::from_parts(
                Translation3::new(p.position[0], p.position[1], p.position[2]),
                UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(w, x, y, z)),
            )
        };
        for lj in &self.link_joints {
            let pose = match (self.engine.link_pose(lj.link), lj.parent) {
                (Some((r, p)), _) => Isometry3::from_parts(
                    Translation3::from(p),
                    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
                ),
                (None, Some(parent)) => {
                    let q = lj
                        .driven
                        .map_or(0.0, |(leg, j)| self.engine.joint_angle(leg, j));
                    let spin = match Unit::try_new(lj.axis, 1e-12) {
                        Some(axis) => UnitQuaternion::from_axis_angle(&axis, q),
                        None => UnitQuaternion::identity(),
                    };
                    iso(&out[parent]) * lj.origin * spin
                }
                (None, None) => Isometry3::identity(),
            };
            let t = pose.translation.vector;
            let q = pose.rotation.into_inner();
            out[lj.link] = LinkPose {
                position: [t.x, t.y, t.z],
                rotation: [q.i, q.j, q.k, q.w],
            };
        }
        Ok(())
    }

    /// The checked robot description (URDF joints, paws, total mass).
    pub fn spec(&self) -> &RobotSpec {
        &self.spec
    }
}

/// The URDF's links with their joints, parents before children (breadth first from the trunk).
fn link_joints(spec: &RobotSpec) -> Vec<LinkJoint> {
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
    let robot = &spec.robot;
    let index = |name: &str| robot.links.iter().position(|l| l.name == name);
    let mut out: Vec<LinkJoint> = Vec::with_capacity(robot.links.len());
    if let Some(root) = index(model::TRUNK_LINK) {
        out.push(LinkJoint {
            link: root,
            parent: None,
            origin: Isometry3::identity(),
            axis: Vector3::zeros(),
            driven: None,
        });
    }
    let mut head = 0;
    while head < out.len() {
        let parent = out[head].link;
        head += 1;
        for j in &robot.joints {
            if j.parent.link != robot.links[parent].name {
                continue;
            }
            let Some(child) = index(&j.child.link) else {
                continue;
            };
            if out.iter().any(|l| l.link == child) {
                continue;
            }
            let [x, y, z] = j.origin.xyz.0;
            let [r, p, yw] = j.origin.rpy.0;
            let driven = (0..4)
                .flat_map(|leg| (0..3).map(move |k| (leg, k)))
                .find(|&(leg, k)| spec.joints[leg][k].name == j.name);
            let movable = matches!(
                j.joint_type,
                rapier3d_urdf::urdf_rs::JointType::Revolute
                    | rapier3d_urdf::urdf_rs::JointType::Continuous
            );
            out.push(LinkJoint {
                link: child,
                parent: Some(parent),
                origin: Isometry3::from_parts(
                    Translation3::new(x, y, z),
                    UnitQuaternion::from_euler_angles(r, p, yw),
                ),
                axis: if movable {
                    Vector3::from(j.axis.xyz.0)
                } else {
                    Vector3::zeros()
                },
                driven,
            });
        }
    }
    out
}
