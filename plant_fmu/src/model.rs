//! The ERS-7 plant behind `ers7.fmu`'s variable table: the only file that knows both the table and
//! [`plant`].
//!
//! Timing, chosen to reproduce the in-process master (`cosim`) exactly: the metrics take their first
//! sample at `fmi2ExitInitializationMode` (t = 0), and every `fmi2DoStep(t, h)` runs `h / step_size` physics
//! steps, each one applying the current inputs as servo targets (abductors at 0) and then, when the step
//! count is a multiple of the sample interval (30 ms), sampling the sensors. With the CPG's outputs at `t`
//! as the inputs of the step from `t`, the metric outputs at the stop time equal the master's evaluation.
//! A fall sets `fallen` and freezes the metrics; the robot simulates on. The plant is built at
//! `fmi2ExitInitializationMode` from the parameters (and rebuilt only when they change), so `fmi2Reset` and
//! a new experiment cost a `Plant::reset`, not a URDF parse.

use std::path::Path;

use fmi_export::{Model, ModelInfo};
use plant::metrics::{ContactPhases, GaitMetrics, MetricsConfig, MetricsRecorder, PathMetrics};
use plant::{Engine, JointTargets, LEGS, Plant, PlantConfig, Sensors, ServoGains};

use crate::variables::{INFO, Locomotion, Metric, Param, Quantity, VARIABLES, Var};

/// The URDF compiled in, used when the host extracted no `resources/ers7.urdf`.
pub const EMBEDDED_URDF: &str = include_str!("../../models/ers7.urdf");

/// A margin as an output: the recorder's value, or 0 while it is undefined (NaN: no sample yet, or none with
/// a paw on the ground), as the variables' descriptions say; `samples` and `static_margin_valid` tell the
/// two apart.
fn defined(margin: f64) -> f64 {
    if margin.is_nan() { 0.0 } else { margin }
}

/// Number of parameters (value references 100..).
const N_PARAMS: usize = 12;

/// `ers7.fmu`'s model.
pub struct Ers7Model {
    urdf: String,
    /// Parameter values by `vr - 100`.
    params: [f64; N_PARAMS],
    /// Inputs (deg): hips then knees, legs in [`LEGS`] order.
    inputs: [f64; 8],
    plant: Plant,
    recorder: MetricsRecorder,
    metrics: GaitMetrics,
    path: PathMetrics,
    phases: ContactPhases,
    sensors: Sensors,
    angles: JointTargets,
    targets: JointTargets,
}

fn start_params() -> [f64; N_PARAMS] {
    let mut p = [0.0; N_PARAMS];
    for v in VARIABLES
        .iter()
        .filter(|v| matches!(v.quantity, Quantity::Param(_)))
    {
        p[(v.vr - 100) as usize] = v.start.unwrap_or(0.0);
    }
    p
}

fn start_inputs() -> [f64; 8] {
    let mut x = [0.0; 8];
    for v in VARIABLES {
        match v.quantity {
            Quantity::HipInput(leg) => x[leg] = v.start.unwrap_or(0.0),
            Quantity::KneeInput(leg) => x[4 + leg] = v.start.unwrap_or(0.0),
            _ => {}
        }
    }
    x
}

impl Ers7Model {
    fn param(&self, p: Param) -> f64 {
        let v = crate::variables::var_of(Quantity::Param(p));
        self.params[(v.vr - 100) as usize]
    }

    /// The plant configuration the parameters describe.
    pub fn plant_config(&self) -> PlantConfig {
        let gains = |kp: Param, kd: Param| ServoGains {
            kp: self.param(kp),
            kd: self.param(kd),
        };
        PlantConfig {
            engine: if self.param(Param::Engine) == 1.0 {
                Engine::Rapier
            } else {
                Engine::Tree
            },
            friction: self.param(Param::Friction),
            hip_gains: gains(Param::HipKp, Param::HipKd),
            knee_gains: gains(Param::KneeKp, Param::KneeKd),
            abductor_gains: gains(Param::AbductorKp, Param::AbductorKd),
            max_torque: self.param(Param::MaxTorque),
            initial_pose: JointTargets::standing(self.param(Param::InitialKnee).to_radians()),
            dt: self.param(Param::StepSize),
            urdf: plant::UrdfSource::File("resources/ers7.urdf".into()),
            ..PlantConfig::default()
        }
    }

    fn build(urdf: &str, cfg: PlantConfig) -> Result<Plant, String> {
        Plant::from_urdf_str(cfg, urdf).map_err(|e| format!("the plant cannot be built: {e}"))
    }

    /// The plant of the current parameters (rebuilt only when they changed) at t = 0, no samples yet, the
    /// targets from the current inputs.
    fn restart(&mut self) -> Result<(), String> {
        let cfg = self.plant_config();
        if *self.plant.config() != cfg {
            self.plant = Self::build(&self.urdf, cfg)?;
        }
        self.plant.reset();
        self.recorder.reset();
        self.update_targets();
        Ok(())
    }

    /// The servo targets of the current inputs (rad, abductors 0).
    fn update_targets(&mut self) {
        let rad = std::f64::consts::PI / 180.0;
        for leg in 0..LEGS.len() {
            self.targets.hip[leg] = rad * self.inputs[leg];
            self.targets.knee[leg] = rad * self.inputs[4 + leg];
            self.targets.abductor[leg] = 0.0;
        }
    }

    fn read_out(&mut self) {
        self.sensors = self.plant.sense();
        self.angles = self.plant.joint_angles();
        self.metrics = self.recorder.finish();
        self.path = self.recorder.path();
        self.phases = self.recorder.contact_phases();
    }

    /// A path or contact-phase output; what is not measured yet (a lag before a complete stride) reads 0.
    fn locomotion(&self, l: Locomotion) -> f64 {
        let (p, c) = (&self.path, &self.phases);
        let v = match l {
            Locomotion::Heading => p.heading.to_degrees(),
            Locomotion::YawRate => p.yaw_rate.to_degrees(),
            Locomotion::LateralDrift => p.lateral_drift,
            Locomotion::Curvature => p.curvature,
            Locomotion::Strides => c.strides as f64,
            Locomotion::StridePeriod => c.stride_period,
            Locomotion::DutyFactor(leg) => self.metrics.duty_factor[leg],
            Locomotion::PhaseLag(leg) => c.lag[leg],
        };
        if v.is_finite() { v } else { 0.0 }
    }

    /// The plant (for tests in Rust).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The metrics of the samples so far.
    pub fn metrics(&self) -> &GaitMetrics {
        &self.metrics
    }
}

impl Model for Ers7Model {
    type Quantity = Quantity;
    type State = ();
    const INFO: ModelInfo<Quantity> = INFO;

    fn new(resources: Option<&Path>) -> Result<Self, String> {
        let shipped = match resources.map(|r| r.join("ers7.urdf")) {
            Some(p) => fmi_export::start_values::read_resource(&p, plant::model::URDF_LIMIT)?,
            None => None,
        };
        let urdf = shipped.unwrap_or_else(|| EMBEDDED_URDF.to_string());
        let mut m = Ers7Model {
            params: start_params(),
            inputs: start_inputs(),
            plant: Self::build(&urdf, PlantConfig::default())?,
            urdf,
            recorder: MetricsRecorder::new(MetricsConfig::default()),
            metrics: MetricsRecorder::new(MetricsConfig::default()).finish(),
            path: MetricsRecorder::new(MetricsConfig::default()).path(),
            phases: MetricsRecorder::new(MetricsConfig::default()).contact_phases(),
            sensors: Sensors::default(),
            angles: JointTargets::default(),
            targets: JointTargets::default(),
        };
        m.reset()?;
        Ok(m)
    }

    fn reset(&mut self) -> Result<(), String> {
        self.params = start_params();
        self.inputs = start_inputs();
        self.restart()?;
        self.read_out();
        Ok(())
    }

    fn get_real(&self, var: &Var) -> f64 {
        let s = &self.sensors;
        let m = &self.metrics;
        match var.quantity {
            Quantity::HipInput(leg) => self.inputs[leg],
            Quantity::KneeInput(leg) => self.inputs[4 + leg],
            Quantity::Param(_) => self.params[(var.vr - 100) as usize],
            Quantity::Trunk(i) => s.trunk_position[i],
            Quantity::Orientation(i) => s.orientation[i].to_degrees(),
            Quantity::Com(i) => s.com[i],
            Quantity::HipAngle(leg) => self.angles.hip[leg].to_degrees(),
            Quantity::KneeAngle(leg) => self.angles.knee[leg].to_degrees(),
            Quantity::Metric(metric) => match metric {
                Metric::Velocity => m.velocity,
                Metric::Vibration => m.vibration,
                Metric::WsmMean => defined(m.wsm_mean),
                Metric::WsmMin => defined(m.wsm_min),
                Metric::StaticMarginMean => defined(m.static_margin_mean),
                Metric::StaticMarginMin => defined(m.static_margin_min),
                Metric::FallTime => m.fall.map(|f| f.time).unwrap_or(-1.0),
            },
            Quantity::Locomotion(l) => self.locomotion(l),
            // Not Reals (the layer never asks), but numbers all the same.
            Quantity::Samples => f64::from(self.get_integer(var)),
            Quantity::StaticMarginValid | Quantity::Contact(_) | Quantity::Fallen => {
                f64::from(u8::from(self.get_boolean(var)))
            }
        }
    }

    fn set_real(&mut self, var: &Var, value: f64, _initializing: bool) -> Result<(), String> {
        match var.quantity {
            Quantity::HipInput(leg) => self.inputs[leg] = value,
            Quantity::KneeInput(leg) => self.inputs[4 + leg] = value,
            Quantity::Param(_) => self.params[(var.vr - 100) as usize] = value,
            _ => return Err(format!("{} cannot be set", var.name)),
        }
        Ok(())
    }

    fn get_integer(&self, var: &Var) -> i32 {
        match var.quantity {
            Quantity::Param(Param::Engine) => self.param(Param::Engine) as i32,
            Quantity::Samples => i32::try_from(self.metrics.samples).unwrap_or(i32::MAX),
            _ => 0,
        }
    }

    fn set_integer(&mut self, var: &Var, value: i32, _initializing: bool) -> Result<(), String> {
        match var.quantity {
            Quantity::Param(Param::Engine) => {
                self.params[(var.vr - 100) as usize] = value as f64;
                Ok(())
            }
            _ => Err(format!("{} cannot be set", var.name)),
        }
    }

    fn get_boolean(&self, var: &Var) -> bool {
        match var.quantity {
            Quantity::Contact(leg) => self.sensors.paw_contact[leg],
            Quantity::Fallen => self.metrics.fall.is_some(),
            Quantity::StaticMarginValid => self.metrics.static_margin_mean.is_finite(),
            _ => false,
        }
    }

    fn initialize(&mut self) -> Result<(), String> {
        self.restart()?;
        // The first metrics sample, at t = 0 (the master's step k = 0).
        self.recorder.record(&self.plant.sense());
        self.read_out();
        Ok(())
    }

    fn internal_steps(&self, h: f64) -> f64 {
        (h / self.param(Param::StepSize)).round()
    }

    fn check_step(&self, h: f64) -> Result<(), String> {
        let dt = self.param(Param::StepSize);
        let n = (h / dt).round();
        if n < 1.0 || (n * dt - h).abs() > 1e-9 * h.max(dt) {
            return Err(format!(
                "the communication step {h} s is not a whole number of physics steps of step_size = {dt} s: \
                 use a multiple of it (the contact solver runs at a fixed step)"
            ));
        }
        Ok(())
    }

    fn do_step(&mut self, h: f64) -> Result<(), String> {
        let dt = self.param(Param::StepSize);
        let n = (h / dt).round();
        self.update_targets();
        self.plant
            .set_targets(&self.targets)
            .map_err(|e| e.to_string())?;
        for _ in 0..n as u64 {
            self.plant.step().map_err(|e| e.to_string())?;
            if self.recorder.is_due(self.plant.steps(), dt) {
                self.recorder.record(&self.plant.sense());
            }
        }
        self.read_out();
        Ok(())
    }
}
