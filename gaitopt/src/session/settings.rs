//! What defines an experiment ([`Settings`]): stored in the checkpoint, so a resumed session runs with the
//! settings it started with. An option that must survive `--resume` is a field here (with a serde default
//! that reproduces sessions from before it existed).

use std::path::PathBuf;

use evo::ga::{ConstraintHandling, GaConfig};
use plant::Engine;
use serde::{Deserialize, Serialize};

use crate::evaluate::EvalSetup;
use crate::gait::{Fitness, MetricChoice, SessionGait};
use crate::robot::UrdfFile;

/// What defines an experiment (stored in the checkpoint; a resumed session uses these).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// The FMU optimized.
    pub fmu: PathBuf,
    /// Constraint-handling methods, in order.
    pub methods: Vec<ConstraintHandling>,
    /// Independent runs per method.
    pub runs: usize,
    /// GA settings (method, run and seed are set per run).
    pub ga: GaConfig,
    /// Simulated seconds per evaluation.
    pub duration: f64,
    /// Put the FMU's start values (the hand-tuned gait) into the first population.
    pub seed_gait: bool,
    /// Parameter bounds in [`PARAMETERS`](crate::gait::PARAMETERS) order.
    pub bounds: Vec<(f64, f64)>,
    /// Extra FMU parameters set before every evaluation.
    pub fixed: Vec<(String, f64)>,
    /// Plant with rigid abductors (J2 fixed at 0 instead of servoed): about 0.6-0.75x the cost per step.
    #[serde(default)]
    pub rigid_abductors: bool,
    /// Plant with one multibody per leg (trunk quarters welded): about 0.7x the cost per step.
    #[serde(default)]
    pub per_leg_multibodies: bool,
    /// The physics engine of the plant. A checkpoint without the field is from before the choice existed, when
    /// every session ran on Rapier: it reads as Rapier (not as today's default), so it resumes exactly.
    #[serde(default = "Engine::before_the_choice")]
    pub engine: Engine,
    /// The metric definitions (`--vibration` ...; sessions from before the choice used today's).
    #[serde(default)]
    pub metrics: MetricChoice,
    /// Evaluate through this SSP system (`--ssp`) instead of `fmu` on the in-process plant; `fmu` then
    /// holds the same path.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ssp: Option<PathBuf>,
    /// The robot (`--urdf FILE`), kept whole in the session so a resume does not need the file;
    /// `None` is the built-in ERS-7 model.
    #[serde(default)]
    pub urdf: Option<UrdfFile>,
    /// The fitness weights (`--vibration-weight` ...; sessions from before they were options used the
    /// defaults).
    #[serde(default)]
    pub fitness: Fitness,
    /// The gait optimized (`--gait NAME`); `None`: the FMU's start value, the crawl (sessions from before
    /// the gait family).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gait: Option<SessionGait>,
}

impl Settings {
    /// The methods as people read them: "tournament and repair".
    pub fn methods_label(&self) -> String {
        self.methods
            .iter()
            .map(|m| m.name())
            .collect::<Vec<_>>()
            .join(" and ")
    }

    /// The evaluation settings of this session (`isolate` is a setting of the process, not of the session).
    pub fn eval_setup(&self, isolate: bool) -> EvalSetup {
        EvalSetup {
            fmu: self.fmu.clone(),
            ssp: self.ssp.clone(),
            duration: self.duration,
            fixed: self.fixed.clone(),
            rigid_abductors: self.rigid_abductors,
            per_leg_multibodies: self.per_leg_multibodies,
            engine: self.engine,
            urdf: self.urdf.clone(),
            metrics: self.metrics,
            isolate,
            gait: self.gait.as_ref().map(|g| g.name.clone()),
            inputs: vec![],
        }
    }
}
