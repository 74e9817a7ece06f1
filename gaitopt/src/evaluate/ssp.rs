//! The back end of an SSP system (`--ssp FILE`): chromosomes in, metrics out, through the generic SSP
//! master ([`fmi_import::ssp`]) instead of the in-process plant.
//!
//! The seven gait parameters are those of the component that has them all (`cpg` in `crawl.ssp`; bounds
//! from its FMU); the metrics are the outputs of the component that has the gait metric outputs
//! (`velocity`, `vibration`, `wsm`, `fallen`; `ers7` in `crawl.ssp`), read by name ([`PlantOutputs`]) at
//! the stop time, or at the first communication point where `fallen` is true (the evaluation ends there,
//! as the in-process master ends at a fall). With a 1 ms step and Jacobi exchange this is the in-process
//! evaluation, number for number (the plant FMU samples its metrics like [`cosim`]).
//!
//! Like [`super::CoSimEvaluator`], chromosomes run in parallel on the shared [`WorkerPool`], each worker
//! owning one instance of the whole system, reset for every evaluation.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use cosim::{MasterConfig, ParameterSpec, real_parameters};
use evo::EvalError;
use fmi_import::ssp::{
    Exchange, Observer, Probe, ResolvedParameter, RunConfig, RunOutcome, Ssp, SspError,
    SystemInstance,
};
use fmi_import::{Causality, VariableType};
use plant::Engine;
use plant::metrics::{Fall, FallReason, GaitMetrics};

use super::pool::{Instances, WorkerPool};
use super::{GaitEvaluator, GaitModel, Tally};
use crate::gait::PARAMETERS;

/// The plant outputs a component must have to be the plant (with the Boolean `fallen`).
const REQUIRED_METRICS: [&str; 3] = ["velocity", "vibration", "wsm"];
const CONTACTS: [&str; 4] = ["contact_FL", "contact_FR", "contact_HL", "contact_HR"];

/// What an SSP evaluation needs besides the file.
#[derive(Debug, Clone, PartialEq)]
pub struct SspSetup {
    /// The `.ssp`.
    pub ssp: PathBuf,
    /// Simulated seconds.
    pub duration: f64,
    /// `component.variable = value` set before every evaluation (after the SSD's parameter sets).
    pub fixed: Vec<(String, String)>,
    /// The plant's engine, set as the plant component's `engine` parameter when it has one.
    pub engine: Engine,
    /// Communication step (s); `None` = the smallest DefaultExperiment stepSize of the FMUs, else 1 ms.
    pub step: Option<f64>,
    /// Exchange scheme (Jacobi reproduces the in-process master).
    pub exchange: Exchange,
}

/// The plant component's outputs that become the metrics, by name: where each is among the probes of a
/// run, `None` for an optional output the plant FMU lacks (its metric is then NaN).
#[derive(Debug, Clone)]
struct PlantOutputs {
    velocity: Option<usize>,
    vibration: Option<usize>,
    wsm: Option<usize>,
    wsm_min: Option<usize>,
    static_margin: Option<usize>,
    static_margin_min: Option<usize>,
    /// When the plant detected the fall (s; negative before one).
    fall_time: Option<usize>,
    trunk_z: Option<usize>,
    /// Trunk roll and pitch (deg).
    roll: Option<usize>,
    pitch: Option<usize>,
    /// The Boolean `fallen`, which ends a run.
    fallen: usize,
    /// The paws' Boolean contact outputs found, FL FR HL HR.
    contacts: Vec<usize>,
}

impl PlantOutputs {
    /// Probes of component `plant`'s outputs (pushed onto `probes`, in the order of the fields).
    fn probe(ssp: &Ssp, plant: usize, probes: &mut Vec<Probe>) -> Result<PlantOutputs> {
        let name = &ssp.components()[plant].ssd.name;
        let mut output = |var: &str, ty: VariableType| -> Result<Option<usize>> {
            if !has_output(ssp, plant, var, ty) {
                return Ok(None);
            }
            probes.push(ssp.probe(&format!("{name}.{var}"))?);
            Ok(Some(probes.len() - 1))
        };
        let real = VariableType::Real;
        let mut outputs = PlantOutputs {
            velocity: output("velocity", real)?,
            vibration: output("vibration", real)?,
            wsm: output("wsm", real)?,
            wsm_min: output("wsm_min", real)?,
            static_margin: output("static_margin", real)?,
            static_margin_min: output("static_margin_min", real)?,
            fall_time: output("fall_time", real)?,
            trunk_z: output("trunk_z", real)?,
            roll: output("roll", real)?,
            pitch: output("pitch", real)?,
            fallen: 0,
            contacts: vec![],
        };
        outputs.fallen = output("fallen", VariableType::Boolean)?.with_context(|| {
            format!("the plant component '{name}' has no Boolean output fallen")
        })?;
        for c in CONTACTS {
            outputs.contacts.extend(output(c, VariableType::Boolean)?);
        }
        Ok(outputs)
    }
}

/// Evaluates gaits through an SSP system.
pub struct SspEvaluator {
    ssp: Ssp,
    gait: usize,
    plant: usize,
    specs: Vec<ParameterSpec>,
    fixed: Vec<ResolvedParameter>,
    /// The plant's outputs read at the end of a run (see [`PlantOutputs`]).
    probes: Vec<Probe>,
    outputs: PlantOutputs,
    config: RunConfig,
    master: MasterConfig,
    pool: WorkerPool,
    instances: Instances<SystemInstance>,
}

fn has_output(ssp: &Ssp, c: usize, name: &str, ty: VariableType) -> bool {
    ssp.components()[c]
        .fmu
        .model_description()
        .variable(name)
        .is_some_and(|v| v.causality == Causality::Output && v.var_type == ty)
}

/// Checks the file and the duration of `setup` before anything is opened.
fn check_setup(setup: &SspSetup) -> Result<()> {
    if !setup.ssp.exists() {
        bail!(
            "{} does not exist: `cargo xtask fmu` writes the crawl system to target/fmu/crawl.ssp",
            setup.ssp.display()
        );
    }
    if !(setup.duration > 0.0 && setup.duration.is_finite()) {
        bail!(
            "--duration must be a positive number of seconds, got {}",
            setup.duration
        );
    }
    Ok(())
}

/// The gait component (the first with every parameter of [`PARAMETERS`]) and the plant component (the
/// first with the metric outputs and `fallen`) of the system at `path`.
fn find_components(ssp: &Ssp, path: &std::path::Path) -> Result<(usize, usize)> {
    let which = |f: &dyn Fn(usize) -> bool| -> Vec<usize> {
        (0..ssp.components().len()).filter(|&c| f(c)).collect()
    };
    let gaits = which(&|c| {
        let all = real_parameters(ssp.components()[c].fmu.model_description());
        PARAMETERS.iter().all(|p| all.iter().any(|s| s.name == *p))
    });
    let Some(&gait) = gaits.first() else {
        bail!(
            "no component of {} has the gait parameters {} (the CPG FMU)",
            path.display(),
            PARAMETERS.join(", ")
        );
    };
    let plants = which(&|c| {
        REQUIRED_METRICS
            .iter()
            .all(|m| has_output(ssp, c, m, VariableType::Real))
            && has_output(ssp, c, "fallen", VariableType::Boolean)
    });
    let Some(&plant) = plants.first() else {
        bail!(
            "no component of {} has the gait metric outputs {} and the Boolean output fallen (the plant FMU, e.g. ers7.fmu)",
            path.display(),
            REQUIRED_METRICS.join(", ")
        );
    };
    if gaits.len() > 1 || plants.len() > 1 {
        log::warn!(
            "several components qualify; using '{}' for the gait and '{}' for the plant",
            ssp.components()[gait].ssd.name,
            ssp.components()[plant].ssd.name
        );
    }
    Ok((gait, plant))
}

/// What every run sets before the chromosome: the plant component's `engine` (when it has that parameter),
/// then `setup.fixed`.
fn fixed_parameters(ssp: &Ssp, plant: usize, setup: &SspSetup) -> Result<Vec<ResolvedParameter>> {
    let plant_name = &ssp.components()[plant].ssd.name;
    let mut fixed = vec![];
    let has_engine = ssp.components()[plant]
        .fmu
        .model_description()
        .variable("engine")
        .is_some_and(|v| v.causality == Causality::Parameter);
    if has_engine {
        fixed.push(ssp.resolve_assignment(&format!("{plant_name}.engine"), setup.engine.name())?);
    }
    for (name, value) in &setup.fixed {
        fixed.push(ssp.resolve_assignment(name, value)?);
    }
    Ok(fixed)
}

/// The run settings: from 0 to the duration with `setup.step` (or the FMUs' step).
fn run_config(ssp: &Ssp, setup: &SspSetup) -> Result<RunConfig> {
    let step = match setup.step {
        Some(h) if h > 0.0 && h.is_finite() => h,
        Some(h) => bail!("--step must be a positive number of seconds, got {h}"),
        None => ssp.default_step_size().unwrap_or(1e-3),
    };
    Ok(RunConfig {
        start: 0.0,
        stop: setup.duration,
        step,
        exchange: setup.exchange,
    })
}

impl SspEvaluator {
    /// Opens the system and finds its gait and plant components. `threads = 0` uses every core.
    pub fn new(setup: &SspSetup, threads: usize) -> Result<SspEvaluator> {
        check_setup(setup)?;
        let path = &setup.ssp;
        let ssp = Ssp::open(path).with_context(|| format!("opening {}", path.display()))?;
        let (gait, plant) = find_components(&ssp, path)?;
        let all = real_parameters(ssp.components()[gait].fmu.model_description());
        let specs: Vec<ParameterSpec> = PARAMETERS
            .iter()
            .map(|p| {
                all.iter()
                    .find(|s| s.name == *p)
                    .cloned()
                    .expect("checked above")
            })
            .collect();
        let mut probes = vec![];
        let outputs = PlantOutputs::probe(&ssp, plant, &mut probes)?;
        let ev = SspEvaluator {
            gait,
            plant,
            specs,
            fixed: fixed_parameters(&ssp, plant, setup)?,
            probes,
            outputs,
            config: run_config(&ssp, setup)?,
            master: MasterConfig {
                duration: setup.duration,
                ..MasterConfig::default()
            },
            pool: WorkerPool::new(threads)?,
            instances: Instances::default(),
            ssp,
        };
        // Fail now, not in a worker thread, if the system cannot be instantiated.
        ev.instances.put(ev.ssp.instantiate("worker-0-")?);
        Ok(ev)
    }

    /// The opened system.
    pub fn ssp(&self) -> &Ssp {
        &self.ssp
    }

    /// Name of the component whose parameters are optimized.
    pub fn gait_component(&self) -> &str {
        &self.ssp.components()[self.gait].ssd.name
    }

    /// Name of the component whose outputs are the metrics.
    pub fn plant_component(&self) -> &str {
        &self.ssp.components()[self.plant].ssd.name
    }

    /// Number of threads.
    pub fn threads(&self) -> usize {
        self.pool.threads()
    }

    /// The communication step (the smallest DefaultExperiment stepSize of the FMUs, else 1 ms).
    pub fn step(&self) -> f64 {
        self.config.step
    }

    fn params_of(&self, x: &[f64]) -> Result<Vec<ResolvedParameter>> {
        let gait = self.gait_component();
        let mut p = self.fixed.clone();
        for (spec, v) in self.specs.iter().zip(x) {
            p.push(
                self.ssp
                    .resolve_real(&format!("{gait}.{}", spec.name), *v)?,
            );
        }
        Ok(p)
    }

    /// Simulates one chromosome, calling `observer` with the time and the value of every output
    /// connector the SSD declares (see [`SspEvaluator::recorded`]) at every communication point; the
    /// duty factors are then counted from the plant's contact outputs at the metric samples (every
    /// 30 ms from 0).
    pub fn simulate_recorded(
        &self,
        x: &[f64],
        observer: &mut dyn FnMut(f64, &[f64]),
    ) -> Result<GaitMetrics> {
        self.run(x, Some((true, observer)))
    }

    /// Simulates one chromosome and counts the duty factors from the plant's contact outputs (read at
    /// every communication point, which costs a little; [`GaitEvaluator::simulate`] leaves them NaN).
    pub fn simulate_with_duty_factors(&self, x: &[f64]) -> Result<GaitMetrics> {
        self.run(x, Some((false, &mut |_, _| {})))
    }

    /// `component.connector` of every output connector the SSD declares: what
    /// [`SspEvaluator::simulate_recorded`] reports.
    pub fn recorded(&self) -> Vec<String> {
        self.ssp
            .components()
            .iter()
            .flat_map(|c| {
                c.ssd
                    .connectors
                    .iter()
                    .filter(|k| k.kind == fmi_import::ssp::ConnectorKind::Output)
                    .map(move |k| format!("{}.{}", c.ssd.name, k.name))
            })
            .collect()
    }

    /// One counted run of `x` on a pooled system instance (with `observer`: every communication point
    /// observed, and the duty factors counted).
    fn run(&self, x: &[f64], observer: Option<(bool, &mut Observer<'_>)>) -> Result<GaitMetrics> {
        let params = self.params_of(x)?;
        let mut worker = self.instances.take_or(|| {
            let n = self.pool.counts().simulations();
            let prefix = format!("worker-{}-{n}-", rayon::current_thread_index().unwrap_or(0));
            Ok(self.ssp.instantiate(&prefix)?)
        })?;
        let result = self.pool.counted(true, self.master.duration, || {
            let (outcome, duty) = match observer {
                None => worker
                    .run(
                        &self.config,
                        &params,
                        &self.probes,
                        Some(self.outputs.fallen),
                        None,
                    )
                    .map(|o| (o, None)),
                Some((record, obs)) => self.run_observed(&mut worker, &params, record, obs),
            }?;
            Ok::<_, SspError>(self.metrics(&outcome.values, outcome.end_time, duty))
        });
        // A worker whose FMUs failed is still reusable: the next evaluation resets it.
        self.instances.put(worker);
        Ok(result?)
    }

    fn run_observed(
        &self,
        worker: &mut SystemInstance,
        params: &[ResolvedParameter],
        record: bool,
        obs: &mut dyn FnMut(f64, &[f64]),
    ) -> Result<(RunOutcome, Option<[f64; 4]>), SspError> {
        let mut probes = self.probes.clone();
        let first_recorded = probes.len();
        if record {
            for name in self.recorded() {
                probes.push(self.ssp.probe(&name)?);
            }
        }
        let every = (self.master.metrics.sample_interval / self.config.step).round() as u64;
        let (mut samples, mut contact) = (0u64, [0u64; 4]);
        let contacts = &self.outputs.contacts;
        let step = self.config.step;
        let out = worker.run(
            &self.config,
            params,
            &probes,
            Some(self.outputs.fallen),
            Some(&mut |t, v: &[f64]| {
                let k = ((t - self.config.start) / step).round() as u64;
                if every > 0 && k.is_multiple_of(every) {
                    samples += 1;
                    for (i, &c) in contacts.iter().enumerate() {
                        contact[i] += u64::from(v[c] != 0.0);
                    }
                }
                obs(t, &v[first_recorded..]);
            }),
        )?;
        let duty = (contacts.len() == 4 && samples > 0).then(|| {
            let mut d = [0.0; 4];
            for i in 0..4 {
                d[i] = contact[i] as f64 / samples as f64;
            }
            d
        });
        Ok((out, duty))
    }

    /// The metrics from the plant's outputs `v` (the probes' values) at the end of a run.
    fn metrics(&self, v: &[f64], end_time: f64, duty: Option<[f64; 4]>) -> GaitMetrics {
        let o = &self.outputs;
        let get = |p: Option<usize>| p.map(|i| v[i]).unwrap_or(f64::NAN);
        let fell = v[o.fallen] != 0.0;
        let fall = fell.then(|| {
            let fd = &self.master.metrics.fall;
            let (z, roll, pitch) = (
                get(o.trunk_z),
                get(o.roll).to_radians(),
                get(o.pitch).to_radians(),
            );
            let reason = if z < fd.min_trunk_height {
                FallReason::TrunkTooLow(z)
            } else if roll.abs() > fd.max_roll {
                FallReason::Roll(roll)
            } else {
                FallReason::Pitch(pitch)
            };
            let t = get(o.fall_time);
            Fall {
                reason,
                time: if t >= 0.0 { t } else { end_time },
            }
        });
        let duration = fall.map(|f| f.time).unwrap_or(end_time);
        let interval = self.master.metrics.sample_interval;
        GaitMetrics {
            duration,
            velocity: get(o.velocity),
            vibration: get(o.vibration),
            wsm_mean: get(o.wsm),
            wsm_min: get(o.wsm_min),
            static_margin_mean: get(o.static_margin),
            static_margin_min: get(o.static_margin_min),
            duty_factor: duty.unwrap_or([f64::NAN; 4]),
            samples: (duration / interval + 1e-9).floor() as usize + 1,
            fall,
        }
    }
}

impl GaitEvaluator for SspEvaluator {
    fn parameter_specs(&self) -> &[ParameterSpec] {
        &self.specs
    }

    fn duration(&self) -> f64 {
        self.master.duration
    }

    fn simulate(&self, x: &[f64]) -> Result<GaitMetrics> {
        self.run(x, None)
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
        let gait = &self.ssp.components()[self.gait];
        GaitModel::Ssp {
            ssp: self.ssp.path().to_path_buf(),
            gait_fmu: self.ssp.extracted_dir().join(&gait.ssd.source),
            gait_source: gait.ssd.source.trim_start_matches("./").to_string(),
            gait_component: gait.ssd.name.clone(),
        }
    }
}
