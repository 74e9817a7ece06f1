//! The co-simulation in this process: the CPG FMU and the plant, stepped by [`cosim`] on this process's
//! threads.
//!
//! Each worker thread takes a [`CoSimulation`] (one FMU instance and one plant) from a pool, so no URDF is
//! re-read and no FMU re-instantiated per evaluation. Every evaluation resets both, so the result of a
//! chromosome does not depend on which worker ran it, nor on the number of threads.

use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use cosim::{CoSimulation, InputSchedule, MasterConfig, ParameterSpec, real_parameters};
use evo::EvalError;
use fmi_import::Fmu;
use plant::metrics::{ContactPhases, GaitMetrics, PathMetrics};
use plant::{Plant, PlantConfig};

use super::pool::{Instances, WorkerPool};
use super::{GaitEvaluator, GaitModel, Scene, Tally};
use crate::gait::PARAMETERS;

/// Evaluates gaits of one CPG FMU on the ERS-7 plant, in this process.
pub struct CoSimEvaluator {
    fmu: Arc<Fmu>,
    plant: PlantConfig,
    master: MasterConfig,
    /// Value references of [`PARAMETERS`], in chromosome order.
    vrs: Vec<u32>,
    /// The FMU's declared ranges of [`PARAMETERS`].
    specs: Vec<ParameterSpec>,
    /// Extra parameter values set before every evaluation (`--set`).
    fixed: Vec<(u32, f64)>,
    /// What the CPG is commanded besides its parameters (`--gait`, `--drive`, `--turn`).
    commands: GaitCommands,
    pool: WorkerPool,
    instances: Instances<CoSimulation>,
}

/// What the CPG is commanded in every evaluation besides its Real parameters: Integer (Enumeration)
/// parameters such as the gait it starts in, and its inputs over time. The default commands nothing: the
/// FMU's start values hold, as in the paper.
#[derive(Debug, Clone, Default)]
pub struct GaitCommands {
    /// Integer or Enumeration parameters (value reference, value), set after the Real ones.
    pub integers: Vec<(u32, i32)>,
    /// The inputs driven over each evaluation.
    pub schedule: InputSchedule,
}

/// Where the robot went and how its paws stepped in one evaluation (besides its [`GaitMetrics`]).
#[derive(Debug, Clone, Copy)]
pub struct Locomotion {
    /// Heading, yaw rate, drift, turning radius.
    pub path: PathMetrics,
    /// Stride period and the lift-off lags of the paws.
    pub phases: ContactPhases,
}

/// Opens the CPG FMU `fmu_path` and finds the 7 parameters [`PARAMETERS`] (with their declared ranges, in
/// chromosome order); an FMU without them is refused.
pub fn open_cpg_fmu(fmu_path: &Path) -> Result<(Arc<Fmu>, Vec<ParameterSpec>)> {
    let fmu = Fmu::open(fmu_path).with_context(|| format!("opening {}", fmu_path.display()))?;
    let all = real_parameters(fmu.model_description());
    let mut specs = vec![];
    let mut missing = vec![];
    for name in PARAMETERS {
        match all.iter().find(|s| s.name == name) {
            Some(s) => specs.push(s.clone()),
            None => missing.push(name),
        }
    }
    if !missing.is_empty() {
        bail!(
            "{} is not a CPG FMU for this optimizer: it lacks the parameter(s) {} (it needs {})",
            fmu_path.display(),
            missing.join(", "),
            PARAMETERS.join(", ")
        );
    }
    Ok((fmu, specs))
}

impl CoSimEvaluator {
    /// Opens the FMU and checks it has the 7 CPG parameters and the joint outputs. `threads = 0` uses every
    /// core.
    pub fn new(
        fmu_path: &Path,
        plant: PlantConfig,
        master: MasterConfig,
        threads: usize,
    ) -> Result<CoSimEvaluator> {
        let (fmu, specs) = open_cpg_fmu(fmu_path)?;
        let ev = CoSimEvaluator {
            vrs: specs.iter().map(|s| s.vr).collect(),
            specs,
            fmu,
            plant,
            master,
            fixed: vec![],
            commands: GaitCommands::default(),
            pool: WorkerPool::new(threads)?,
            instances: Instances::default(),
        };
        // Fail now, not in a worker thread, if the FMU or the plant cannot be set up.
        ev.instances.put(ev.new_worker()?);
        Ok(ev)
    }

    /// Sets parameters (value reference, value) applied before every evaluation, before the chromosome's.
    pub fn with_fixed(mut self, fixed: Vec<(u32, f64)>) -> Self {
        self.fixed = fixed;
        self
    }

    /// Commands `commands` in every evaluation from now on; a schedule that does not fit the FMU's inputs
    /// is refused here.
    pub fn with_commands(mut self, commands: GaitCommands) -> Result<Self> {
        self.commands = commands;
        let mut worker = self.instances.take_or(|| self.new_worker())?;
        self.command(&mut worker)?;
        self.instances.put(worker);
        Ok(self)
    }

    /// Gives a worker this evaluator's commands.
    fn command(&self, worker: &mut CoSimulation) -> Result<()> {
        worker.set_integer_parameters(self.commands.integers.clone());
        worker
            .set_schedule(&self.commands.schedule)
            .context("the commanded inputs do not fit the CPG FMU")?;
        Ok(())
    }

    /// Simulates one chromosome on the calling thread like [`GaitEvaluator::simulate_observed`], with where
    /// the robot went and how its paws stepped.
    pub fn simulate_locomotion(
        &self,
        x: &[f64],
        observer: &mut dyn FnMut(&cosim::Frame),
    ) -> Result<(GaitMetrics, Locomotion)> {
        let mut worker = self.instances.take_or(|| self.new_worker())?;
        let result = worker.evaluate_observed(&self.params_of(x), observer);
        let locomotion = Locomotion {
            path: worker.path_metrics(),
            phases: worker.contact_phases(),
        };
        self.instances.put(worker);
        Ok((result?, locomotion))
    }

    /// The FMU.
    pub fn fmu(&self) -> &Arc<Fmu> {
        &self.fmu
    }

    /// Number of threads.
    pub fn threads(&self) -> usize {
        self.pool.threads()
    }

    /// The plant settings.
    pub fn plant_config(&self) -> &PlantConfig {
        &self.plant
    }

    /// Settings of each evaluation.
    pub fn master_config(&self) -> &MasterConfig {
        &self.master
    }

    fn new_worker(&self) -> Result<CoSimulation> {
        let plant = Plant::new(self.plant.clone()).context("building the ERS-7 plant")?;
        let n = self.pool.counts().simulations();
        let name = format!(
            "cpg-worker-{}-{n}",
            rayon::current_thread_index().unwrap_or(0)
        );
        let mut worker = CoSimulation::new(&self.fmu, plant, self.master, &name)?;
        self.command(&mut worker)?;
        Ok(worker)
    }

    fn params_of(&self, x: &[f64]) -> Vec<(u32, f64)> {
        let mut p = self.fixed.clone();
        p.extend(self.vrs.iter().copied().zip(x.iter().copied()));
        p
    }

    /// The checked robot description of the plant the evaluations use (for the replay page's geometry).
    pub fn robot_spec(&self) -> Result<plant::model::RobotSpec> {
        if let Some(spec) = self.instances.with_last(|w| w.plant().spec().clone()) {
            return Ok(spec);
        }
        Ok(self.new_worker()?.plant().spec().clone())
    }

    /// Runs `f` on a pooled worker; with `count`, counts the simulation.
    fn with_worker(
        &self,
        count: bool,
        f: impl FnOnce(&mut CoSimulation) -> Result<GaitMetrics, cosim::MasterError>,
    ) -> Result<GaitMetrics> {
        let mut worker = self.instances.take_or(|| self.new_worker())?;
        let result = self
            .pool
            .counted(count, self.master.duration, || f(&mut worker));
        self.instances.put(worker);
        Ok(result?)
    }
}

impl GaitEvaluator for CoSimEvaluator {
    fn parameter_specs(&self) -> &[ParameterSpec] {
        &self.specs
    }

    fn duration(&self) -> f64 {
        self.master.duration
    }

    fn simulate(&self, x: &[f64]) -> Result<GaitMetrics> {
        self.with_worker(true, |w| w.evaluate(&self.params_of(x)))
    }

    fn simulate_batch(&self, batch: &[Vec<f64>]) -> Vec<Result<GaitMetrics, EvalError>> {
        self.pool.simulate_batch(self, batch)
    }

    fn workers(&self) -> usize {
        self.threads()
    }

    fn tally(&self) -> Tally {
        self.pool.counts().tally()
    }

    fn model(&self) -> GaitModel {
        GaitModel::Fmu(self.fmu.archive_path().to_path_buf())
    }

    fn scene(&self) -> Option<Scene> {
        let md = self.fmu.model_description();
        let units = self
            .specs
            .iter()
            .map(|p| {
                md.variable(&p.name)
                    .and_then(|var| md.unit_of(var))
                    .unwrap_or("")
                    .to_string()
            })
            .collect();
        Some(Scene {
            robot: self.robot_spec().ok()?,
            dt: self.plant.dt,
            units,
            gait_names: crate::report::gait_timeline::GaitNames::of(md),
        })
    }

    fn simulate_observed(
        &self,
        x: &[f64],
        observer: &mut dyn FnMut(&cosim::Frame),
    ) -> Result<GaitMetrics> {
        self.with_worker(false, |w| w.evaluate_observed(&self.params_of(x), observer))
    }
}
