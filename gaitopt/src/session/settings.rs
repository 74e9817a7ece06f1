//! What defines an experiment ([`Settings`]): stored in the checkpoint, so a resumed session runs with the
//! settings it started with. An option that must survive `--resume` is a field here (with a serde default
//! that reproduces sessions from before it existed).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use evo::cmaes::{CmaesConfig, default_population};
use evo::ga::GaConfig;
use plant::Engine;
use serde::{Deserialize, Serialize};

use crate::evaluate::{DurationSource, EvalSetup, check_duration};
use crate::gait::{Fitness, MetricChoice, PARAMETERS, SessionGait};
use crate::method::Method;
use crate::robot::UrdfFile;

/// What defines an experiment (stored in the checkpoint; a resumed session uses these).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// The FMU optimized.
    pub fmu: PathBuf,
    /// The methods, in order.
    pub methods: Vec<Method>,
    /// Independent runs per method.
    pub runs: usize,
    /// GA settings (method, run and seed are set per run).
    pub ga: GaConfig,
    /// Simulated seconds per evaluation.
    pub duration: f64,
    /// Where [`Settings::duration`] came from (absent in sessions from before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_source: Option<DurationSource>,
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
    /// CMA-ES settings, with [`Method::Cmaes`] among the methods (seed, run, budget and first mean are set
    /// per run): its population lambda (`--population`; `None` is the tutorial's 4 + floor(3 ln 7) = 9 for
    /// the 7 parameters) and restart scheme (`--restarts`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cmaes: Option<CmaesConfig>,
    /// Re-simulate each run's best gait (and the hand-tuned gait) on the other engine for summary.md and
    /// best.json's `check` (off with `--no-engine-check`; sessions from before it was recorded checked).
    #[serde(default = "checked_before_it_was_recorded")]
    pub engine_check: bool,
    /// The gait optimized (`--gait NAME`); `None`: the FMU's start value, the crawl (sessions from before
    /// the gait family).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gait: Option<SessionGait>,
}

/// `engine_check` of a session from before it was recorded: a resume then checked (whatever the session
/// had started with).
fn checked_before_it_was_recorded() -> bool {
    true
}

impl Settings {
    /// Checks settings read from a checkpoint as a new session's are checked: an error names the field
    /// (`settings.duration`, `settings.bounds[2]`, ...) and what is wrong with it.
    pub fn check(&self) -> Result<()> {
        if self.methods.is_empty() {
            bail!("field settings.methods: no method (give tournament, repair, both or cmaes)");
        }
        for (i, m) in self.methods.iter().enumerate() {
            if self.methods[..i].contains(m) {
                bail!("field settings.methods: {} is listed twice", m.name());
            }
        }
        if self.runs == 0 {
            bail!("field settings.runs: 0 runs per method (give at least 1)");
        }
        check_duration(self.duration).context("field settings.duration")?;
        self.ga.validate().context("field settings.ga")?;
        let n = crate::gait::PARAMETERS.len();
        if !(self.bounds.is_empty() || self.bounds.len() == n) {
            bail!(
                "field settings.bounds: {} bounds, expected one per gait parameter ({n})",
                self.bounds.len()
            );
        }
        for (i, (lo, hi)) in self.bounds.iter().enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                bail!(
                    "field settings.bounds[{i}] ({}): [{lo}, {hi}] is not a finite range with LO <= HI",
                    crate::gait::PARAMETERS[i]
                );
            }
        }
        for (i, (name, v)) in self.fixed.iter().enumerate() {
            if name.is_empty() || !v.is_finite() {
                bail!("field settings.fixed[{i}]: '{name}' = {v} needs a name and a finite value");
            }
        }
        self.metrics.check().context("field settings.metrics")?;
        self.fitness.check().context("field settings.fitness")?;
        Ok(())
    }

    /// A run's budget in simulations, the same for every method so that they compare at equal cost: the
    /// GA's population x generations (at most what a GA run simulates; its tournament method simulates fewer,
    /// as it never simulates an infeasible chromosome). CMA-ES stops at it; NSGA-II runs the GA's population
    /// and generations.
    pub fn budget(&self) -> u64 {
        (self.ga.population * self.ga.generations) as u64
    }

    /// The generations a run of `method` takes (for the progress line's estimate): the GA's and NSGA-II's
    /// `generations`; for CMA-ES the budget over its first population (restarts have larger populations, so
    /// fewer generations).
    pub fn generations_of(&self, method: Method) -> usize {
        match method {
            Method::Cmaes => (self.budget() as usize).div_ceil(self.population_of(method).max(1)),
            _ => self.ga.generations,
        }
    }

    /// The population of a generation of `method` (CMA-ES: its first run's lambda).
    pub fn population_of(&self, method: Method) -> usize {
        match method {
            Method::Cmaes => self
                .cmaes
                .as_ref()
                .and_then(|c| c.population)
                .unwrap_or_else(|| default_population(PARAMETERS.len())),
            _ => self.ga.population,
        }
    }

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
