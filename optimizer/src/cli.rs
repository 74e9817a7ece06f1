//! The command line: argument structs (clap) shared by the subcommands, and value parsing. No work is done
//! here; each subcommand's work lives in [`crate::commands`].

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::parser::ValueSource;
use clap::{Args, CommandFactory, FromArgMatches, Parser, Subcommand, ValueEnum};

use gaitopt::gait::{Fitness, MetricChoice, SpeedTarget};
use gaitopt::method::Method;
use plant::Engine;

/// The engine when `--engine` is not given: the tree engine (about 10x faster than Rapier; checked against
/// Rapier and MuJoCo).
pub const DEFAULT_ENGINE: Engine = Engine::Tree;

/// `--engine rapier|tree`: the plant's engines by name, each with its help.
fn engine_parser() -> impl TypedValueParser<Value = Engine> {
    PossibleValuesParser::new(Engine::ALL.map(|e| {
        PossibleValue::new(e.name()).help(match e {
            Engine::Rapier => {
                "Rapier 0.36 multibody (the design's plant; every session's best gaits are re-simulated on it)"
            }
            Engine::Tree => {
                "The reduced-coordinate tree simulator written for this robot (about 10x faster; the default)"
            }
        })
    }))
    .map(|name| Engine::from_name(&name).expect("one of the possible values"))
}

#[derive(Parser, Debug)]
#[command(
    name = "optimizer",
    version,
    about = "Optimize the crawl gait of a CPG FMU on a simulated Sony AIBO ERS-7",
    long_about = "Runs a genetic algorithm (SBX crossover, polynomial mutation, bound projection) over the 7 CPG \
parameters muFL, OFL, muHL, OHL, omega_sw, KFL, KHL of an FMI 2.0 Co-Simulation FMU. Every chromosome is \
co-simulated with a model of the ERS-7 (our tree simulator, or with --engine rapier Rapier) at 1 ms and scored by velocity, vibration and stability margin. \
Constraints on the posture are handled by repair or by Deb's tournament rules.\n\nExample: optimizer --fmu \
target/fmu/cpg.fmu --method both --runs 30 --seed-gait",
    args_conflicts_with_subcommands = true,
    allow_negative_numbers = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub optimize: OptimizeArgs,
}

/// The command line parsed, and the ids of the options of the top-level command (the optimization) given
/// on it rather than defaulted: a `--resume` refuses those it would not apply.
pub struct Parsed {
    /// The arguments.
    pub cli: Cli,
    /// Ids (`no_engine_check`, `population`) of the optimization's options given on the command line.
    pub given: Vec<String>,
}

/// Parses `args` (the program's name first); on a usage error clap's message (or `--help`) is returned.
pub fn parse_from<I, T>(args: I) -> Result<Parsed, clap::Error>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let matches = Cli::command().try_get_matches_from(args)?;
    let cli = Cli::from_arg_matches(&matches)?;
    let given = Cli::command()
        .get_arguments()
        .map(|a| a.get_id().to_string())
        .filter(|id| matches.value_source(id) == Some(ValueSource::CommandLine))
        .collect();
    Ok(Parsed { cli, given })
}

/// The command-line form of the optimization's option `id` (`--no-engine-check` for `no_engine_check`).
pub fn option_name(id: &str) -> String {
    Cli::command()
        .get_arguments()
        .find(|a| a.get_id() == id)
        .and_then(|a| a.get_long().map(|l| format!("--{l}")))
        .unwrap_or_else(|| id.to_string())
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Simulate one gait and print its metrics (optionally write the trajectory).
    #[command(allow_negative_numbers = true)]
    Simulate(SimulateArgs),
    /// Time one GA run per method and print the wall times.
    #[command(allow_negative_numbers = true)]
    Bench(BenchArgs),
    /// Re-simulate the best gait of each method of a finished session and write its replay pages
    /// (best.html, best-<method>.html) and the results page index.html into the session folder.
    Replay(ReplayArgs),
    /// Internal: the worker process of --isolate (reads chromosomes on stdin, writes metrics on stdout).
    #[command(name = "__isolated-worker", hide = true, allow_negative_numbers = true)]
    IsolatedWorker(WorkerArgs),
}

/// Help of `--isolate` (optimize, simulate, bench).
const ISOLATE_HELP: &str = "Run each worker's FMU instance in a child process: a crash, or an FMU call that \
does not return within 10x the longest evaluation (at least 2 s), fails that chromosome and restarts the worker";

/// The hidden worker subcommand's arguments: what makes its evaluator the same as the parent's.
#[derive(Args, Debug)]
pub struct WorkerArgs {
    /// The evaluation settings (JSON, written by the parent).
    #[arg(long, value_name = "FILE")]
    pub setup: PathBuf,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum MethodArg {
    /// The GA with Deb's tournament rules: infeasible chromosomes are never simulated.
    Tournament,
    /// The GA with repair: infeasible chromosomes are repaired (O and K moved) and simulated.
    Repair,
    /// Tournament and repair, one after the other (the paper's comparison).
    Both,
    /// CMA-ES (Hansen's defaults, active, --restarts), Deb's rules in the ranking; stops at the budget of
    /// --population x --generations simulations per run, as a GA run of the same options would at most run.
    Cmaes,
}

impl MethodArg {
    /// The methods of a `--method` list, in the order they run; an error names a method given twice.
    pub fn methods(list: &[MethodArg]) -> Result<Vec<Method>> {
        let mut methods: Vec<Method> = vec![];
        for arg in list {
            let these = match arg {
                MethodArg::Tournament => vec![Method::Tournament],
                MethodArg::Repair => vec![Method::Repair],
                MethodArg::Both => vec![Method::Tournament, Method::Repair],
                MethodArg::Cmaes => vec![Method::Cmaes],
            };
            for m in these {
                if methods.contains(&m) {
                    bail!(
                        "--method names {} twice (both = tournament,repair): give each method once",
                        m.name()
                    );
                }
                methods.push(m);
            }
        }
        Ok(methods)
    }
}

/// `--restarts`: CMA-ES's restart scheme.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum RestartsArg {
    /// One run, no restart.
    None,
    /// IPOP: every restart doubles the population, from a new random mean.
    Ipop,
    /// BIPOP: IPOP's growing populations interleaved with small-population, small-step runs (pycma's bipop).
    Bipop,
}

impl RestartsArg {
    /// The scheme.
    pub fn restarts(self) -> evo::cmaes::Restarts {
        match self {
            RestartsArg::None => evo::cmaes::Restarts::None,
            RestartsArg::Ipop => evo::cmaes::Restarts::Ipop,
            RestartsArg::Bipop => evo::cmaes::Restarts::Bipop,
        }
    }
}

/// The GA's population when `--population` is not given.
pub const DEFAULT_POPULATION: usize = 50;

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum SurvivalArg {
    /// Offspring replace the population, the best `--elitism` parents survive.
    Generational,
    /// Parents and offspring compete; the best `--population` survive (pymoo's GA).
    MuPlusLambda,
}

#[derive(Args, Debug)]
pub struct OptimizeArgs {
    /// The CPG FMU to optimize (e.g. target/fmu/cpg.fmu, built by `cargo xtask fmu`).
    #[arg(long, value_name = "FILE")]
    pub fmu: Option<PathBuf>,
    /// Optimize through an SSP system instead (e.g. target/fmu/crawl.ssp): the gait parameters of the
    /// component that has them, the metrics from the plant component's outputs; writes best.ssp too.
    #[arg(long, value_name = "FILE", conflicts_with = "fmu")]
    pub ssp: Option<PathBuf>,
    /// The methods, comma-separated, run one after the other with the same runs, seeds and budget (e.g.
    /// tournament,cmaes).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "tournament")]
    pub method: Vec<MethodArg>,
    /// Chromosomes per generation [default: 50]; for cmaes its population lambda [default: 4 + floor(3 ln 7)
    /// = 9]. A run's budget is 50 (or this) x --generations simulations, for every method.
    #[arg(long)]
    pub population: Option<usize>,
    /// Generations per run (including the initial population).
    #[arg(long, default_value_t = 50)]
    pub generations: usize,
    /// Independent runs per method [default: 1]. With --resume: raise the session's runs per
    /// method (adds runs to a finished session).
    #[arg(long)]
    pub runs: Option<usize>,
    /// Random seed: the same seed gives the same result for any thread count.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Simulated seconds per evaluation [default: 12; with --ssp the DefaultExperiment of the system's
    /// SSD (stopTime - startTime) when it gives a stopTime]. summary.md says which was used.
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    /// Put the FMU's start values (the hand-tuned gait) into the first population, as the paper does.
    #[arg(long)]
    pub seed_gait: bool,
    /// Evaluation threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Output folder (default results/<timestamp>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Continue an interrupted session in DIR with its settings.
    #[arg(long, value_name = "DIR", conflicts_with = "out")]
    pub resume: Option<PathBuf>,
    /// Set an FMU parameter before every evaluation (repeatable), e.g. --set knee_swing_lift=30.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Override a parameter's bounds (repeatable), e.g. --bound omega_sw=2:8. Default: the FMU's min/max.
    #[arg(long = "bound", value_name = "NAME=LO:HI")]
    pub bound: Vec<String>,
    /// Crossover probability per pair.
    #[arg(long, default_value_t = 0.9)]
    pub crossover_prob: f64,
    /// SBX distribution index.
    #[arg(long, default_value_t = 20.0)]
    pub eta_c: f64,
    /// Mutation probability per variable (default 1/7).
    #[arg(long)]
    pub mutation_prob: Option<f64>,
    /// Polynomial mutation distribution index.
    #[arg(long, default_value_t = 20.0)]
    pub eta_m: f64,
    /// Best parents kept each generation (generational survival).
    #[arg(long, default_value_t = 1)]
    pub elitism: usize,
    /// Survival scheme.
    #[arg(long, value_enum, default_value = "generational")]
    pub survival: SurvivalArg,
    /// CMA-ES's restart scheme (with --method cmaes; default bipop).
    #[arg(long, value_enum)]
    pub restarts: Option<RestartsArg>,
    #[command(flatten)]
    pub plant: PlantFlags,
    #[command(flatten)]
    pub metrics: MetricFlags,
    /// The gait to optimize: walk (the paper's crawl, the default), trot, pace or bound (the items of the FMU's
    /// `gait` parameter): the CPG starts every evaluation in it. Kept in the session; best.json and best.fmu
    /// carry it. The same bounds, posture constraints and fitness terms as the crawl's (see the README,
    /// "Gaits in the optimizer").
    #[arg(long, value_name = "NAME")]
    pub gait: Option<String>,
    /// Do not re-simulate each run's best gait (and the hand-tuned gait) on the other engine for summary.md.
    #[arg(long)]
    pub no_engine_check: bool,
    #[command(flatten)]
    pub fitness: FitnessFlags,
    /// Runs of the session in progress at once (each deterministic on its own: the results do not
    /// change). Default: 1 while the workers are at most half a population, else about two evaluations
    /// per worker.
    #[arg(long, value_name = "N")]
    pub parallel_runs: Option<usize>,
    /// Spread the evaluations over MPI ranks: start with `mpirun -n N optimizer --mpi ...` (needs a build
    /// with `--features mpi`). Rank 0 runs the GA and writes the files; every rank evaluates with
    /// --threads threads. See docs/scaling.md.
    #[arg(long)]
    pub mpi: bool,
    /// With --mpi: evaluation threads of rank 0 (default: --threads; 0 = rank 0 only leads).
    #[arg(long, value_name = "N", requires = "mpi")]
    pub mpi_root_threads: Option<usize>,
    /// With --mpi: seconds a worker rank may stay silent before rank 0 declares it lost (it says it
    /// is alive every second).
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 10.0,
        requires = "mpi",
        hide = true
    )]
    pub mpi_silence_limit: f64,
    #[arg(long, help = ISOLATE_HELP)]
    pub isolate: bool,
    /// For tests: stop as if interrupted after this many generations.
    #[arg(long, hide = true)]
    pub halt_after: Option<usize>,
}

#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// The CPG FMU.
    #[arg(long, value_name = "FILE", required_unless_present = "ssp")]
    pub fmu: Option<PathBuf>,
    /// Simulate an SSP system instead (e.g. target/fmu/crawl.ssp); --set then takes component.name
    /// (e.g. --set cpg.muFL=400 --set ers7.engine=tree) and the metrics are the plant FMU's outputs.
    #[arg(long, value_name = "FILE", conflicts_with = "fmu")]
    pub ssp: Option<PathBuf>,
    /// Set a parameter (repeatable), e.g. --set muFL=900 --set OFL=-10.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Take parameters from a best.json written by the optimizer (--set wins).
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Simulated seconds [default: 12; with --ssp the DefaultExperiment of the system's SSD (stopTime -
    /// startTime) when it gives a stopTime]. The output says which was used.
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    /// Write the trajectory (every 1 ms step) to this CSV file: time, joint targets and angles (deg), trunk
    /// pose, centre of mass and paw positions (m), paw contacts; the columns are explained in the file's
    /// first lines (starting with #) and in the README.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Write the replay page (the robot in 3D, gait diagram, joint and stability plots; one self-contained
    /// HTML file, frames every 10 ms) to this file.
    #[arg(long, value_name = "FILE.html", conflicts_with = "ssp")]
    pub replay: Option<PathBuf>,
    /// With --ssp: the communication step in seconds [default: the smallest stepSize the FMUs'
    /// DefaultExperiments give, else 0.001].
    #[arg(long, value_name = "SECONDS", requires = "ssp")]
    pub step: Option<f64>,
    /// With --ssp: how values move between components each step. jacobi: every consumer gets its
    /// producers' outputs at t, then all step (what the in-process master does); gauss-seidel: components
    /// step in connection order, each with the newest outputs.
    #[arg(long, value_enum, default_value_t = ExchangeArg::Jacobi, requires = "ssp")]
    pub exchange: ExchangeArg,
    #[command(flatten)]
    pub plant: PlantFlags,
    #[command(flatten)]
    pub metrics: MetricFlags,
    #[command(flatten)]
    pub fitness: FitnessFlags,
    // Boxed: four more strings would make `simulate`'s arguments the one large variant of [`Command`].
    #[command(flatten)]
    pub commands: Box<CommandFlags>,
    #[arg(long, help = ISOLATE_HELP, conflicts_with_all = ["csv", "replay"])]
    pub isolate: bool,
}

/// Help of the input profiles.
const PROFILE_FORMS: &str = "a constant 0.5, a step 0.2:0.8@6 (at 6 s), a ramp 0.2:0.8@2-8 (from 2 s to 8 s) \
or breakpoints 0=0.2,6=0.8 (time=value, linear in between)";

/// What `simulate` commands the CPG FMU besides its parameters: the gait it starts in and its inputs over
/// time (the in-process co-simulation of `--fmu`). With any of them the summary says which gaits ran, when
/// they switched, the phase lags the paws made and where the robot went.
#[derive(Args, Debug, Clone, Default)]
#[command(
    next_help_heading = "Gaits and steering (the CPG's gait and inputs; --fmu without --isolate)"
)]
pub struct CommandFlags {
    /// The gait the CPG starts in: walk (the paper's crawl, the default), trot, pace or bound (the items of
    /// the FMU's `gait` parameter, or their numbers 1-4).
    #[arg(long, value_name = "NAME")]
    pub gait: Option<String>,
    /// The `drive` input (0..1, the speed command; the CPG switches walk to trot at its thresholds) over
    /// the simulation.
    #[arg(long, value_name = "PROFILE", value_parser = profile_text, long_help = format!(
        "The `drive` input (0..1, the speed command; the CPG switches walk to trot at its thresholds) over \
         the simulation: {PROFILE_FORMS}"))]
    pub drive: Option<String>,
    /// The `turn` input (-1..1, positive left) over the simulation, in the forms of --drive.
    #[arg(long, value_name = "PROFILE", value_parser = profile_text)]
    pub turn: Option<String>,
    /// The `gait_command` input (0: the drive chooses; 1-4: walk, trot, pace, bound) over the simulation,
    /// held from breakpoint to breakpoint, e.g. 0=0,6=2 (trot from 6 s).
    #[arg(long, value_name = "PROFILE", value_parser = profile_text)]
    pub gait_command: Option<String>,
}

/// A profile given on the command line, checked and kept as text (what the evaluation settings hold).
fn profile_text(s: &str) -> Result<String, String> {
    s.parse::<cosim::Profile>()
        .map(|_| s.trim().to_string())
        .map_err(|e| e.to_string())
}

impl CommandFlags {
    /// The driven inputs: `(input name, profile text)`.
    pub fn inputs(&self) -> Vec<(String, String)> {
        [
            ("drive", &self.drive),
            ("turn", &self.turn),
            ("gait_command", &self.gait_command),
        ]
        .into_iter()
        .filter_map(|(name, p)| p.as_ref().map(|p| (name.to_string(), p.clone())))
        .collect()
    }

    /// The flags as given, for the summary: "--gait trot --drive 0.2:0.8@6".
    pub fn describe(&self) -> String {
        let mut parts = vec![];
        if let Some(g) = &self.gait {
            parts.push(format!("--gait {g}"));
        }
        for (name, p) in self.inputs() {
            parts.push(format!("--{} {p}", name.replace('_', "-")));
        }
        parts.join(" ")
    }
}

/// `--exchange` of `simulate --ssp`.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum ExchangeArg {
    /// Outputs at t to every consumer, then every component steps.
    Jacobi,
    /// Components step one after the other in connection order.
    GaussSeidel,
}

#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// A results folder written by the optimizer (it needs checkpoint.json; without it best.json and
    /// summary.md are used).
    #[arg(value_name = "RESULTS_DIR")]
    pub dir: PathBuf,
    /// The CPG FMU, if not the one the session names (paths in a session are relative to where it ran).
    #[arg(long, value_name = "FILE")]
    pub fmu: Option<PathBuf>,
    /// Re-simulate on this engine instead of the session's.
    #[arg(long, value_parser = engine_parser())]
    pub engine: Option<Engine>,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// The CPG FMU.
    #[arg(long, value_name = "FILE", required_unless_present = "ssp")]
    pub fmu: Option<PathBuf>,
    /// Time runs through an SSP system instead (e.g. target/fmu/crawl.ssp).
    #[arg(long, value_name = "FILE", conflicts_with = "fmu")]
    pub ssp: Option<PathBuf>,
    /// Methods to time, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "both")]
    pub method: Vec<MethodArg>,
    /// Chromosomes per generation.
    #[arg(long, default_value_t = 50)]
    pub population: usize,
    /// Generations.
    #[arg(long, default_value_t = 50)]
    pub generations: usize,
    /// Simulated seconds per evaluation [default: 12; with --ssp the DefaultExperiment of the system's
    /// SSD (stopTime - startTime) when it gives a stopTime].
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    /// Evaluation threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub plant: PlantFlags,
    #[command(flatten)]
    pub fitness: FitnessFlags,
    #[arg(long, help = ISOLATE_HELP)]
    pub isolate: bool,
}

/// Plant options shared by optimize, simulate and bench (the two variants make a step cheaper; see
/// plant/benches/README.md).
#[derive(Args, Debug, Clone)]
pub struct PlantFlags {
    /// The robot: a URDF with the ERS-7's leg structure (joints FL_J1..HR_J3, a paw sphere on each
    /// lower leg; see the README). Default: the ERS-7 model built into this binary (models/ers7.urdf).
    /// Kept in the session, so --resume needs no file.
    #[arg(long, value_name = "FILE")]
    pub urdf: Option<PathBuf>,
    /// Faster plant: abductors (J2) rigid at 0 instead of servoed (they are held at 0 in this gait anyway).
    #[arg(long)]
    pub rigid_abductors: bool,
    /// Faster plant (about 0.7x the cost per step): one multibody per leg, the trunk made of four welded quarters (it flexes up to 0.1 deg).
    #[arg(long)]
    pub per_leg_multibodies: bool,
    /// Physics engine [default: tree]: tree (our reduced-coordinate simulator, about 10x faster, checked against
    /// Rapier and MuJoCo; see models/README.md) or rapier (Rapier multibody). `simulate --params best.json`
    /// takes the engine and plant options recorded there unless this is given; a resumed session keeps its own.
    #[arg(long, value_parser = engine_parser())]
    pub engine: Option<Engine>,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum VibrationStatArg {
    /// Standard deviation (g), the default.
    Sd,
    /// Variance (g^2).
    Variance,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum VibrationAxesArg {
    /// Sum over x, y, z, the default.
    Axes,
    /// The acceleration's magnitude.
    Magnitude,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum WsmSupportArg {
    /// All four paws, the default.
    All,
    /// Only the paws in contact (= the static margin).
    Contact,
}

/// Metric definitions and fitness weights (optimize and simulate; a session keeps its own on resume). The
/// defaults are the project's definitions; see plant::metrics and README "Metric scale".
#[derive(Args, Debug, Clone)]
pub struct MetricFlags {
    /// Vibration statistic of the trunk acceleration.
    #[arg(long, value_enum, default_value = "sd")]
    pub vibration: VibrationStatArg,
    /// Vibration of each axis (summed) or of the magnitude.
    #[arg(long, value_enum, default_value = "axes")]
    pub vibration_axes: VibrationAxesArg,
    /// Acceleration box filter in 1 ms steps (1 = unfiltered).
    #[arg(long, default_value_t = 30)]
    pub accel_filter_steps: usize,
    /// Accelerometer position in the trunk frame, X,Y,Z in m (default: the trunk's centre of mass).
    #[arg(long, value_name = "X,Y,Z")]
    pub imu_point: Option<String>,
    /// Paws spanning the WSM polygon.
    #[arg(long, value_enum, default_value = "all")]
    pub wsm_support: WsmSupportArg,
    /// Shift the CoM along the heading by this much (m) before taking margins.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub com_shift: f64,
}

/// Three comma-separated finite numbers.
fn three(s: &str, what: &str) -> Result<[f64; 3]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{what} '{s}': expected three comma-separated numbers"))?;
    match v[..] {
        [a, b, c] if v.iter().all(|x| x.is_finite()) => Ok([a, b, c]),
        _ => bail!("{what} '{s}': expected three finite comma-separated numbers"),
    }
}

impl MetricFlags {
    /// The metric definitions these flags select.
    pub fn choice(&self) -> Result<MetricChoice> {
        use plant::metrics::{MetricDefinition, VibrationAxes, VibrationStatistic, WsmSupport};
        if self.accel_filter_steps == 0 {
            bail!("--accel-filter-steps must be at least 1 (1 = unfiltered)");
        }
        if !self.com_shift.is_finite() || self.com_shift.abs() > MetricChoice::MAX_COM_SHIFT {
            bail!(
                "--com-shift {} m: give a shift within {} m",
                self.com_shift,
                MetricChoice::MAX_COM_SHIFT
            );
        }
        Ok(MetricChoice {
            definition: MetricDefinition {
                vibration_statistic: match self.vibration {
                    VibrationStatArg::Sd => VibrationStatistic::StandardDeviation,
                    VibrationStatArg::Variance => VibrationStatistic::Variance,
                },
                vibration_axes: match self.vibration_axes {
                    VibrationAxesArg::Axes => VibrationAxes::SumOfAxes,
                    VibrationAxesArg::Magnitude => VibrationAxes::Magnitude,
                },
                wsm_support: match self.wsm_support {
                    WsmSupportArg::All => WsmSupport::AllPaws,
                    WsmSupportArg::Contact => WsmSupport::ContactPaws,
                },
                com_shift: self.com_shift,
            },
            imu_point: self
                .imu_point
                .as_deref()
                .map(|s| three(s, "--imu-point"))
                .transpose()?,
            accel_window_steps: (self.accel_filter_steps != 30).then_some(self.accel_filter_steps),
        })
    }
}

/// The fitness weights (`f = vibration weight x vibration + velocity weight / v + backward slope x (m/s
/// below the velocity floor) + WSM weight x exp(-WSM / WSM max) + a fall penalty`); each defaults to the
/// value that reproduces the paper's Table 3.
#[derive(Args, Debug, Clone, Default)]
#[command(
    next_help_heading = "Fitness (lower is better; kept in the session, shown in summary.md)"
)]
pub struct FitnessFlags {
    /// Weight of the vibration (1/g) [default: 0.63].
    #[arg(long, value_name = "W")]
    pub vibration_weight: Option<f64>,
    /// Velocity term numerator: the term is this / v (m/s) [default: 0.0115].
    #[arg(long, value_name = "W")]
    pub velocity_weight: Option<f64>,
    /// Weight of the stability term exp(-WSM / --wsm-max) [default: 0.1].
    #[arg(long, value_name = "W")]
    pub wsm_weight: Option<f64>,
    /// WSM scale of the stability term (mm) [default: 25].
    #[arg(long, value_name = "MM")]
    pub wsm_max: Option<f64>,
    /// Velocities below this (m/s) count as this in the velocity term [default: 0.002].
    #[arg(long, value_name = "M_PER_S")]
    pub velocity_floor: Option<f64>,
    /// Fitness added per m/s below the velocity floor, so walking backward scores worse than standing
    /// [default: 50].
    #[arg(long, value_name = "W")]
    pub backward_slope: Option<f64>,
    /// Added (times 1 + the share of the evaluation missed) when the robot falls [default: 20].
    #[arg(long, value_name = "W")]
    pub fall_penalty: Option<f64>,
    /// Minimum mean static margin (mm, paws in contact): a gait below it loses --static-margin-penalty per mm
    /// short [default: none].
    #[arg(long, value_name = "MM", allow_negative_numbers = true)]
    pub min_static_margin: Option<f64>,
    /// Fitness added per mm of mean static margin below --min-static-margin [default: 0.01].
    #[arg(long, value_name = "W")]
    pub static_margin_penalty: Option<f64>,
    /// Reach this speed (m/s) instead of the fastest: the velocity term becomes --target-speed-weight x
    /// |v - V| / V, so the calmest, most stable gait at that speed wins [default: none, the paper's term].
    #[arg(long, value_name = "M_PER_S")]
    pub target_speed: Option<f64>,
    /// Fitness per relative speed error with --target-speed [default: 1: 10 % off costs 0.1, about 0.16 g
    /// of vibration].
    #[arg(long, value_name = "W", requires = "target_speed")]
    pub target_speed_weight: Option<f64>,
}

impl FitnessFlags {
    /// The default fitness with the given weights, checked (an error names the option).
    pub fn fitness(&self) -> Result<Fitness> {
        let d = Fitness::default();
        let f = Fitness {
            vibration_weight: self.vibration_weight.unwrap_or(d.vibration_weight),
            velocity_weight: self.velocity_weight.unwrap_or(d.velocity_weight),
            wsm_weight: self.wsm_weight.unwrap_or(d.wsm_weight),
            wsm_max: self.wsm_max.unwrap_or(d.wsm_max),
            velocity_floor: self.velocity_floor.unwrap_or(d.velocity_floor),
            backward_slope: self.backward_slope.unwrap_or(d.backward_slope),
            fall_penalty: self.fall_penalty.unwrap_or(d.fall_penalty),
            min_static_margin: self.min_static_margin,
            static_margin_penalty: self
                .static_margin_penalty
                .unwrap_or(d.static_margin_penalty),
            target_speed: self.target_speed.map(|speed| SpeedTarget {
                speed,
                weight: self
                    .target_speed_weight
                    .unwrap_or(SpeedTarget::DEFAULT_WEIGHT),
            }),
        };
        f.check()
            .map_err(|e| anyhow::anyhow!("{} {}: {}", e.flag(), e.value, e.requirement()))?;
        Ok(f)
    }
}

/// Parses `NAME=VALUE` items (`--set`); NaN and infinities are refused.
pub fn parse_assignments(items: &[String]) -> Result<Vec<(String, f64)>> {
    items
        .iter()
        .map(|s| {
            let (k, v) = s
                .split_once('=')
                .with_context(|| format!("'{s}' is not NAME=VALUE"))?;
            let v: f64 = v
                .trim()
                .parse()
                .with_context(|| format!("'{v}' in '{s}' is not a number"))?;
            if !v.is_finite() {
                bail!("'{s}': {v} is not a finite number (a parameter takes one)");
            }
            Ok((k.trim().to_string(), v))
        })
        .collect()
}
