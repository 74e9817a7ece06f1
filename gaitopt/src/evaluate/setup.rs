//! [`EvalSetup`]: everything that makes a gait evaluation back end (the FMU or SSP system, the plant, the
//! metric definitions, `--isolate`), as one value. Every command builds its back end from one, and MPI
//! rank 0 sends its session's to the other ranks, so every rank evaluates exactly as rank 0 does.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use cosim::{InputSchedule, MasterConfig, Profile, resolve_enumeration, resolve_parameters};
use fmi_import::ssp::Exchange;
use plant::PlantConfig;
use serde::{Deserialize, Serialize};

use plant::Engine;

use super::isolate::{IsolatedEvaluator, WorkerCommand};
use super::{CoSimEvaluator, GaitCommands, GaitEvaluator, SspEvaluator, SspSetup};
use crate::gait::{GAIT_PARAMETER, MetricChoice};
use crate::robot::{UrdfFile, gait_problem, urdf_source};

/// Everything a process needs to evaluate gaits of a session or a command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalSetup {
    /// The CPG FMU (with `ssp`, the system file).
    pub fmu: PathBuf,
    /// The SSP system whose components are the CPG and the plant (`--ssp`); `None`: the CPG FMU on the
    /// in-process plant.
    #[serde(default)]
    pub ssp: Option<PathBuf>,
    /// Simulated seconds per evaluation.
    pub duration: f64,
    /// FMU parameters set before every evaluation (`--set`; with an SSP, `component.name`).
    pub fixed: Vec<(String, f64)>,
    /// Plant with rigid abductors.
    pub rigid_abductors: bool,
    /// Plant with one multibody per leg.
    pub per_leg_multibodies: bool,
    /// Physics engine.
    pub engine: Engine,
    /// The robot (`None`: the built-in ERS-7).
    pub urdf: Option<UrdfFile>,
    /// Metric definitions.
    #[serde(default)]
    pub metrics: MetricChoice,
    /// Each evaluation thread's FMU instance in a child process (`--isolate`).
    #[serde(default)]
    pub isolate: bool,
    /// The gait the CPG starts in (`--gait NAME`: an item of the FMU's Enumeration parameter
    /// [`GAIT_PARAMETER`], or its number); `None`: the FMU's start value (the crawl).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gait: Option<String>,
    /// Inputs of the CPG driven over every evaluation (`--drive`, `--turn`, `--gait-command`): input name
    /// and profile as text ([`cosim::Profile`]'s form: `0.5`, `0.2:0.8@6`, `0.2:0.8@2-8`, `0=0.2,6=0.8`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inputs: Vec<(String, String)>,
}

impl EvalSetup {
    /// `fmu`'s gaits for `duration` simulated seconds on the built-in ERS-7 in this process, on `engine`:
    /// nothing set, the plant and the metrics as defined by default, the FMU's own start gait and inputs.
    /// Callers change what they need with struct update syntax.
    pub fn new(fmu: PathBuf, duration: f64, engine: Engine) -> EvalSetup {
        EvalSetup {
            fmu,
            ssp: None,
            duration,
            fixed: vec![],
            rigid_abductors: false,
            per_leg_multibodies: false,
            engine,
            urdf: None,
            metrics: MetricChoice::default(),
            isolate: false,
            gait: None,
            inputs: vec![],
        }
    }

    /// The same evaluations on the other engine, in-process (the check engine of a session's summary; per-leg
    /// multibodies are a Rapier option).
    pub fn on_other_engine(&self) -> EvalSetup {
        let engine = self.engine.other();
        EvalSetup {
            ssp: None,
            engine,
            per_leg_multibodies: self.per_leg_multibodies && engine == Engine::Rapier,
            isolate: false,
            ..self.clone()
        }
    }

    /// The back end, with `threads` workers (0 = one per core): the SSP system's (Jacobi exchange, the
    /// FMUs' step) when there is one, else the FMU's on the in-process plant, in child processes with
    /// `isolate`.
    pub fn build(&self, threads: usize) -> Result<Box<dyn GaitEvaluator>> {
        Ok(match &self.ssp {
            Some(_) => Box::new(self.build_ssp(None, Exchange::Jacobi, vec![], threads)?),
            None if self.isolate => Box::new(self.build_isolated(threads)?),
            None => Box::new(self.build_co_simulation(threads)?),
        })
    }

    /// The in-process co-simulation of the CPG FMU (`self.ssp` and `self.isolate` are ignored). The robot is
    /// checked here, for the plant and for the gait constraints, so a bad `--urdf` is refused before
    /// anything runs.
    pub fn build_co_simulation(&self, threads: usize) -> Result<CoSimEvaluator> {
        let (plant, master) = self.plant_and_master()?;
        let ev = CoSimEvaluator::new(&self.fmu, plant, master, threads)?;
        let fixed = resolve_parameters(ev.fmu().model_description(), &self.fixed)?;
        let commands = self.commands(ev.fmu().model_description())?;
        ev.with_fixed(fixed).with_commands(commands)
    }

    /// Whether the CPG is commanded anything besides its parameters (a gait, inputs over time).
    pub fn commands_anything(&self) -> bool {
        self.gait.is_some() || !self.inputs.is_empty()
    }

    /// The gait and the input schedule, resolved against the FMU's model description.
    fn commands(&self, md: &fmi_import::ModelDescription) -> Result<GaitCommands> {
        let mut integers = vec![];
        if let Some(gait) = &self.gait {
            integers.push(
                resolve_enumeration(md, GAIT_PARAMETER, gait)
                    .with_context(|| format!("--gait {gait}"))?,
            );
        }
        let mut schedule = InputSchedule::new();
        for (name, text) in &self.inputs {
            let profile: Profile = text
                .parse()
                .with_context(|| format!("the profile `{text}` for the input '{name}'"))?;
            schedule = schedule.with(name, profile);
        }
        Ok(GaitCommands { integers, schedule })
    }

    /// The co-simulation of the CPG FMU in child processes (`--isolate`; `self.ssp` is ignored): each runs
    /// this program's hidden worker subcommand with this setup ([`EvalSetup::worker_command`]).
    pub fn build_isolated(&self, threads: usize) -> Result<IsolatedEvaluator> {
        let (_, master) = self.plant_and_master()?;
        let program = std::env::current_exe()
            .context("--isolate: finding this program to start its worker processes")?;
        let worker = self.worker_command(program)?;
        let ev = IsolatedEvaluator::new(&self.fmu, master, threads, worker)?;
        // The workers set the fixed parameters and the commands; they are checked here too.
        resolve_parameters(ev.fmu().model_description(), &self.fixed)?;
        self.commands(ev.fmu().model_description())?;
        Ok(ev)
    }

    /// The plant and the co-simulation settings of the in-process back ends, after checking the FMU's path
    /// and the robot.
    fn plant_and_master(&self) -> Result<(PlantConfig, MasterConfig)> {
        let fmu: &Path = &self.fmu;
        if !fmu.exists() {
            bail!(
                "{} does not exist: build the CPG FMU with `cargo xtask fmu` (it writes target/fmu/cpg.fmu)",
                fmu.display()
            );
        }
        let mut master = MasterConfig {
            duration: self.duration,
            ..MasterConfig::default()
        };
        let urdf = urdf_source(self.urdf.as_ref());
        if let Some(u) = &self.urdf {
            urdf.load().with_context(|| {
                format!(
                    "--urdf {} is not a robot this tool can use",
                    u.path.display()
                )
            })?;
            gait_problem(Some(u), vec![]).with_context(|| {
                format!(
                    "--urdf {} does not fit the gait constraints",
                    u.path.display()
                )
            })?;
        }
        master.metrics.definition = self.metrics.definition;
        let defaults = PlantConfig::default();
        let plant = PlantConfig {
            rigid_abductors: self.rigid_abductors,
            per_leg_multibodies: self.per_leg_multibodies,
            engine: self.engine,
            urdf,
            imu_point: self.metrics.imu_point,
            accel_window_steps: self
                .metrics
                .accel_window_steps
                .unwrap_or(defaults.accel_window_steps),
            ..defaults
        };
        Ok((plant, master))
    }

    /// The evaluator of the SSP system `self.ssp` (or `self.fmu` when that is `None`), with communication
    /// step `step` (`None`: the FMUs' own), `exchange`, and `sets` (`component.name`, value as text, for
    /// Boolean, Integer and String variables too) after `self.fixed`. The plant is the system's FMU, so the
    /// in-process plant's options and `--isolate` are refused; its engine is set as the plant component's
    /// `engine`.
    pub fn build_ssp(
        &self,
        step: Option<f64>,
        exchange: Exchange,
        sets: Vec<(String, String)>,
        threads: usize,
    ) -> Result<SspEvaluator> {
        if self.isolate {
            bail!(
                "--isolate works with --fmu only: the SSP system's FMUs run in this process (run the system \
                 without --isolate)"
            );
        }
        if !self.metrics.is_default() {
            bail!(
                "--ssp takes its metrics from the plant FMU, which computes the default definitions: the metric options (--vibration, --wsm-support, ...) need --fmu"
            );
        }
        if self.commands_anything() {
            bail!(
                "--gait, --drive, --turn and --gait-command command the CPG FMU of --fmu; in an SSP system set \
                 the CPG component's parameters with --set COMPONENT.gait=NUMBER, or drive its inputs with a \
                 component of the system (see transition.ssp)"
            );
        }
        if self.rigid_abductors || self.per_leg_multibodies || self.urdf.is_some() {
            bail!(
                "--rigid-abductors, --per-leg-multibodies and --urdf change the in-process plant; with --ssp the plant is the system's FMU (set its parameters with --set COMPONENT.NAME=VALUE)"
            );
        }
        let setup = SspSetup {
            ssp: self.ssp.clone().unwrap_or_else(|| self.fmu.clone()),
            duration: self.duration,
            fixed: self
                .fixed
                .iter()
                .map(|(k, v)| (k.clone(), format!("{v}")))
                .chain(sets)
                .collect(),
            engine: self.engine,
            step,
            exchange,
        };
        SspEvaluator::new(&setup, threads)
    }

    /// How `--isolate` starts a worker: `program` (this executable, for the optimizer) with the hidden
    /// `__isolated-worker` subcommand and this setup (without `isolate`) in a temporary JSON file, so its
    /// evaluator is the same as ours. A `--urdf` robot travels in the setup as the session's text (the
    /// original file may have changed or gone since the session began).
    pub fn worker_command(&self, program: PathBuf) -> Result<WorkerCommand> {
        let inner = EvalSetup {
            isolate: false,
            ssp: None,
            ..self.clone()
        };
        let mut f = tempfile::Builder::new()
            .prefix("gaitfmu-isolate-")
            .suffix(".json")
            .tempfile()
            .context("--isolate: writing the workers' settings")?;
        serde_json::to_writer(&mut f, &inner)
            .context("--isolate: writing the workers' settings")?;
        let path = f.into_temp_path();
        Ok(WorkerCommand {
            program,
            args: vec![
                "__isolated-worker".to_string(),
                "--setup".into(),
                path.display().to_string(),
            ],
            keep: vec![std::sync::Arc::new(path)],
        })
    }

    /// Reads a setup written by [`EvalSetup::worker_command`] (bounded in size, errors naming the field),
    /// checked as the command line's values are: a usable duration, finite `--set` values, a usable metric
    /// choice.
    pub fn read(path: &Path) -> Result<EvalSetup> {
        let setup: EvalSetup = crate::files::read_json(
            path,
            crate::files::EVAL_SETUP_LIMIT,
            "evaluation settings file",
        )?;
        setup.check().with_context(|| {
            format!(
                "{} holds evaluation settings no command gives",
                path.display()
            )
        })?;
        Ok(setup)
    }

    /// Checks the values a file may hold that no command line gives.
    fn check(&self) -> Result<()> {
        super::check_duration(self.duration).context("field duration")?;
        if let Some((i, (name, v))) = self
            .fixed
            .iter()
            .enumerate()
            .find(|(_, (name, v))| name.is_empty() || !v.is_finite())
        {
            bail!("field fixed[{i}]: '{name}' = {v} needs a name and a finite value");
        }
        self.metrics.check().context("field metrics")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> EvalSetup {
        EvalSetup {
            fixed: vec![("muFL".into(), 400.0)],
            per_leg_multibodies: true,
            isolate: true,
            ..EvalSetup::new("cpg.fmu".into(), 2.0, Engine::Rapier)
        }
    }

    #[test]
    fn a_setup_survives_json_bit_for_bit() {
        let mut s = setup();
        s.duration = 0.1 + 0.2;
        s.metrics.imu_point = Some([0.1, -0.0, 1e-300]);
        let back: EvalSetup = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
        assert_eq!(back.duration.to_bits(), s.duration.to_bits());
    }

    #[test]
    fn a_setup_file_with_values_no_command_gives_is_refused_naming_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("setup.json");
        let write = |s: &EvalSetup| std::fs::write(&path, serde_json::to_vec(s).unwrap()).unwrap();
        write(&setup());
        assert_eq!(EvalSetup::read(&path).unwrap(), setup());
        let cases = [
            (
                EvalSetup {
                    duration: -1.0,
                    ..setup()
                },
                "field duration",
            ),
            (
                EvalSetup {
                    fixed: vec![("muFL".into(), 1.0), (String::new(), 1.0)],
                    ..setup()
                },
                "field fixed[1]",
            ),
        ];
        for (s, needle) in cases {
            write(&s);
            let e = format!("{:#}", EvalSetup::read(&path).unwrap_err());
            assert!(e.contains("setup.json") && e.contains(needle), "{e}");
        }
        std::fs::write(&path, br#"{"fmu": "cpg.fmu", "duration": NaN}"#).unwrap();
        let e = format!("{:#}", EvalSetup::read(&path).unwrap_err());
        assert!(
            e.contains("setup.json") && e.contains("field duration"),
            "{e}"
        );
    }

    #[test]
    fn the_check_engine_is_the_other_one_in_process() {
        let s = EvalSetup {
            ssp: Some("crawl.ssp".into()),
            ..setup()
        };
        let c = s.on_other_engine();
        assert_eq!(c.engine, Engine::Tree);
        assert!(!c.per_leg_multibodies, "per-leg multibodies are Rapier's");
        assert!(!c.isolate && c.ssp.is_none());
        assert_eq!(c.on_other_engine().engine, Engine::Rapier);
    }

    #[test]
    fn an_ssp_refuses_the_in_process_plant_options() {
        for s in [
            EvalSetup {
                isolate: false,
                per_leg_multibodies: true,
                ..setup()
            },
            EvalSetup {
                per_leg_multibodies: false,
                ..setup()
            },
        ] {
            let e = s
                .build_ssp(None, Exchange::Jacobi, vec![], 1)
                .err()
                .unwrap();
            assert!(format!("{e:#}").contains("--"), "{e:#}");
        }
    }
}
