//! `optimizer [--fmu FILE] ...`: a new or resumed optimization session.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{Context, Result, bail};

use evo::cmaes::CmaesConfig;
use evo::ga::{GaConfig, Survival};
use gaitopt::evaluate::{CoSimEvaluator, GaitEvaluator, choose_duration};
use gaitopt::gait::{GAIT_PARAMETER, PARAMETERS, SessionGait};
use gaitopt::method::Method;
use gaitopt::session::{self, CHECKPOINT, Check, Checkpoint, RunControl, Settings};

use super::read_urdf;
use crate::cli::{
    DEFAULT_ENGINE, DEFAULT_POPULATION, MethodArg, OptimizeArgs, RestartsArg, SurvivalArg,
    option_name, parse_assignments,
};

/// Exit status of a session stopped by Ctrl-C (128 + SIGINT, as shells report it).
pub const INTERRUPTED: u8 = 130;

/// The command that continues the session in `dir`, as this program was invoked.
fn resume_command(dir: &Path) -> String {
    let program = std::env::args()
        .next()
        .unwrap_or_else(|| "optimizer".into());
    format!(
        "{} --resume {}",
        shell_quote(&program),
        shell_quote(&dir.display().to_string())
    )
}

/// Quotes a word for a POSIX shell if it needs it.
fn shell_quote(word: &str) -> String {
    let plain = !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@%".contains(c));
    if plain {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

/// Ctrl-C: the first stops the session after the generation in progress is saved; a second one stops at
/// once (losing that generation) once any save in progress is complete. Both say what was saved and how
/// to continue.
fn install_ctrl_c(dir: &Path, stop: Arc<AtomicBool>, saved: Arc<Mutex<String>>) -> Result<()> {
    let presses = AtomicUsize::new(0);
    let resume = resume_command(dir);
    let checkpoint = dir.join("checkpoint.json").display().to_string();
    ctrlc::set_handler(move || {
        if presses.fetch_add(1, Ordering::SeqCst) == 0 {
            stop.store(true, Ordering::SeqCst);
            eprintln!(
                "\nCtrl-C: stopping after the generation in progress is saved (press Ctrl-C again to stop now and lose it)"
            );
        } else {
            // Waits for a save in progress, so the checkpoint described is the one on disk.
            let text = saved.lock().map(|t| t.clone()).unwrap_or_default();
            eprintln!(
                "\nstopped at once (the generation in progress is lost); saved in {checkpoint}: {text}\ncontinue with:  {resume}"
            );
            std::process::exit(i32::from(INTERRUPTED));
        }
    })
    .context("installing the Ctrl-C handler")
}

/// Runs the optimization described by the arguments (or continues `--resume DIR`).
///
/// `given` holds the ids of the options given on the command line: a resume refuses those of the session
/// ([`refuse_session_options`]).
pub fn run(a: OptimizeArgs, given: &[String]) -> Result<ExitCode> {
    if a.parallel_runs == Some(0) {
        bail!("--parallel-runs must be at least 1");
    }
    if a.mpi {
        return run_mpi(a, given);
    }
    let (dir, ck, ev, check) = prepare(&a, given)?;
    execute(&a, &dir, ck, ev.as_ref(), check.as_ref())
}

/// `--mpi` on a build without MPI.
#[cfg(not(feature = "mpi"))]
fn run_mpi(_: OptimizeArgs, _: &[String]) -> Result<ExitCode> {
    bail!(
        "this optimizer was built without MPI, so --mpi is not available: rebuild it with \
         `cargo build --release -p optimizer --features mpi` (needs Open MPI: `scripts/setup --yes` or \
         `apt-get install libopenmpi-dev openmpi-bin`), then start it with \
         `mpirun -n N target/release/optimizer --mpi ...`; or drop --mpi to run on this machine's threads"
    )
}

/// `--mpi`: rank 0 leads the session, the other ranks evaluate.
#[cfg(feature = "mpi")]
fn run_mpi(a: OptimizeArgs, given: &[String]) -> Result<ExitCode> {
    use gaitopt::evaluate::mpi::{FaultLimits, Mpi};

    if !(a.mpi_silence_limit.is_finite() && a.mpi_silence_limit > 0.0) {
        bail!("--mpi-silence-limit must be a positive number of seconds");
    }
    let mpi = Mpi::init()?;
    if mpi.size() == 1 {
        eprintln!(
            "note: --mpi with a single rank{}: running as a plain run on this process's threads. To spread \
             the work, start it with `mpirun -n N {} --mpi ...` (or srun under Slurm; see docs/scaling.md)",
            if mpi.launched() {
                ""
            } else {
                " (not started by mpirun)"
            },
            std::env::args()
                .next()
                .unwrap_or_else(|| "optimizer".into())
        );
        let (dir, ck, ev, check) = prepare(&a, given)?;
        return execute(&a, &dir, ck, ev.as_ref(), check.as_ref());
    }
    if mpi.rank() != 0 {
        mpi.serve(a.threads)?;
        return Ok(ExitCode::SUCCESS);
    }
    let prepared = prepare(&a, given);
    let (dir, ck, ev, check) = match prepared {
        Ok(p) => p,
        Err(e) => {
            mpi.stop_workers();
            return Err(e);
        }
    };
    let limits = FaultLimits {
        silence: std::time::Duration::from_secs_f64(a.mpi_silence_limit),
        ..FaultLimits::default()
    };
    let hint = format!(
        "The checkpoint in {} holds every finished generation: continue with `optimizer --resume {}` \
         (with or without mpirun, on any number of ranks)",
        dir.display(),
        dir.display()
    );
    // Every rank evaluates with the session's settings, as rank 0 does.
    let setup = ck.settings.eval_setup(a.isolate);
    let root_threads = a.mpi_root_threads.unwrap_or(ev.workers());
    mpi.lead(&setup, ev.as_ref(), root_threads, limits, &hint, |mpi_ev| {
        execute(&a, &dir, ck, mpi_ev, check.as_ref())
    })?
}

/// What [`prepare`] makes: the session's folder and checkpoint, rank 0's evaluator, and the evaluator of the
/// check engine (`None` for a session started with `--no-engine-check` or `--ssp`).
type Prepared = (
    PathBuf,
    Checkpoint,
    Box<dyn GaitEvaluator>,
    Option<CoSimEvaluator>,
);

/// The session's folder and checkpoint (new, or read for `--resume`), rank 0's evaluator and the check
/// engine's.
fn prepare(a: &OptimizeArgs, given: &[String]) -> Result<Prepared> {
    let (dir, mut ck) = match &a.resume {
        Some(dir) => (dir.clone(), resumed_session(a, dir, given)?),
        None => new_session(a)?,
    };
    let setup = ck.settings.eval_setup(a.isolate);
    let ev = setup.build(a.threads)?;
    // The same gaits on the other engine, for summary.md. An SSP session's plant is the system's FMU: no
    // in-process check.
    let check_ev = if !ck.settings.engine_check || ck.settings.ssp.is_some() {
        None
    } else {
        Some(setup.on_other_engine().build_co_simulation(a.threads)?)
    };
    if ck.settings.bounds.is_empty() {
        ck.settings.bounds = bounds(a, ev.as_ref())?;
    }
    Ok((dir, ck, ev, check_ev))
}

/// Options of the process, not of the session: how the work is spread (`--threads`, `--parallel-runs`,
/// `--isolate`, the MPI options), where a new session goes (`--out`), which session to continue
/// (`--resume`) and when to stop (`--halt-after`). They change neither what a session computes nor what it
/// writes, so a resume takes them from its own command line.
pub const PROCESS_OPTIONS: [&str; 9] = [
    "threads",
    "parallel_runs",
    "isolate",
    "mpi",
    "mpi_root_threads",
    "mpi_silence_limit",
    "out",
    "resume",
    "halt_after",
];

/// Options a resume may change: where the FMU or the system is now (`--fmu`, `--ssp`: paths in a session
/// are relative to where it ran) and the runs per method (`--runs`, raised only). Every other option of the
/// optimization is the session's: kept in [`Settings`] and refused with `--resume`.
pub const RESUME_OPTIONS: [&str; 3] = ["fmu", "ssp", "runs"];

/// Refuses the session's options given with `--resume`: the session keeps those it started with, and
/// taking another would silently not apply it (or change a session half-way).
fn refuse_session_options(dir: &Path, given: &[String]) -> Result<()> {
    let session: Vec<String> = given
        .iter()
        .filter(|id| {
            !PROCESS_OPTIONS.contains(&id.as_str()) && !RESUME_OPTIONS.contains(&id.as_str())
        })
        .map(|id| option_name(id))
        .collect();
    if !session.is_empty() {
        bail!(
            "a session keeps the robot, the fitness weights and every other option it started with (they are in {}), so --resume cannot take {}: drop {}, or start a new session with --out for other options (a resume can change --fmu, --ssp and --runs)",
            dir.join(CHECKPOINT).display(),
            session.join(", "),
            if session.len() == 1 { "it" } else { "them" }
        );
    }
    Ok(())
}

/// The checkpoint of `--resume DIR`, with the options a resume may change ([`RESUME_OPTIONS`]).
fn resumed_session(a: &OptimizeArgs, dir: &Path, given: &[String]) -> Result<Checkpoint> {
    refuse_session_options(dir, given)?;
    let mut ck = Checkpoint::load(dir)?;
    if let Some(f) = &a.fmu {
        ck.settings.fmu = f.clone();
        ck.settings.ssp = None;
    }
    if let Some(f) = &a.ssp {
        ck.settings.fmu = f.clone();
        ck.settings.ssp = Some(f.clone());
    }
    if let Some(runs) = a.runs {
        ck.set_runs(runs)?;
    }
    Ok(ck)
}

/// A new session's folder (`--out`, default `results/<time>`) and checkpoint, from the arguments.
fn new_session(a: &OptimizeArgs) -> Result<(PathBuf, Checkpoint)> {
    let Some(fmu) = a.ssp.clone().or(a.fmu.clone()) else {
        bail!(
            "give the FMU to optimize with --fmu FILE, or a system with --ssp FILE (build ours with `cargo xtask fmu`: target/fmu/cpg.fmu, target/fmu/crawl.ssp)"
        );
    };
    let runs = a.runs.unwrap_or(1);
    if runs == 0 {
        bail!("--runs must be at least 1");
    }
    let (duration, duration_source) = choose_duration(a.duration, a.ssp.as_deref())?;
    let fitness = a.fitness.fitness()?;
    let urdf = read_urdf(a.plant.urdf.as_deref())?;
    let ga = ga_config(a);
    ga.validate()?;
    let methods = MethodArg::methods(&a.method)?;
    let cmaes = methods.contains(&Method::Cmaes).then(|| cmaes_config(a));
    if cmaes.is_none() && a.restarts.is_some() {
        bail!(
            "--restarts is CMA-ES's restart scheme: give it with --method cmaes (or a list with cmaes), or drop it"
        );
    }
    if let Some(c) = &cmaes {
        c.validate()?;
    }
    let dir = a.out.clone().unwrap_or_else(|| {
        PathBuf::from("results").join(chrono::Local::now().format("%Y-%m-%dT%H-%M-%S").to_string())
    });
    if dir.join("checkpoint.json").exists() {
        bail!(
            "{} already holds a session: continue it with --resume {} or choose another --out",
            dir.display(),
            dir.display()
        );
    }
    let gait = session_gait(a, &fmu)?;
    let settings = Settings {
        fmu,
        methods,
        runs,
        ga,
        duration,
        duration_source: Some(duration_source),
        seed_gait: a.seed_gait,
        bounds: vec![],
        fixed: parse_assignments(&a.set)?,
        rigid_abductors: a.plant.rigid_abductors,
        per_leg_multibodies: a.plant.per_leg_multibodies,
        engine: a.plant.engine.unwrap_or(DEFAULT_ENGINE),
        metrics: a.metrics.choice()?,
        urdf,
        gait,
        fitness,
        ssp: a.ssp.clone(),
        cmaes,
        engine_check: !a.no_engine_check,
    };
    Ok((dir, Checkpoint::new(settings)))
}

/// The gait of a new session (`--gait NAME`), resolved against the FMU's `gait` parameter.
fn session_gait(a: &OptimizeArgs, fmu: &Path) -> Result<Option<SessionGait>> {
    let Some(name) = &a.gait else {
        return Ok(None);
    };
    if a.ssp.is_some() {
        bail!(
            "--gait works with --fmu: in an SSP system set the CPG component's gait with --set COMPONENT.gait=NUMBER"
        );
    }
    let opened =
        fmi_import::Fmu::open(fmu).with_context(|| format!("opening {}", fmu.display()))?;
    let md = opened.model_description();
    let (_, value) = cosim::resolve_enumeration(md, GAIT_PARAMETER, name)
        .with_context(|| format!("--gait {name}"))?;
    let item = md
        .variable(GAIT_PARAMETER)
        .and_then(|v| md.enumeration_items(v).iter().find(|i| i.value == value))
        .map_or_else(|| name.clone(), |i| i.name.clone());
    Ok(Some(SessionGait { name: item, value }))
}

/// The GA settings of the arguments (method, run and seed's stream are set per run).
fn ga_config(a: &OptimizeArgs) -> GaConfig {
    GaConfig {
        population: a.population.unwrap_or(DEFAULT_POPULATION),
        generations: a.generations,
        crossover_prob: a.crossover_prob,
        eta_c: a.eta_c,
        mutation_prob: a.mutation_prob,
        eta_m: a.eta_m,
        elitism: a.elitism,
        survival: match a.survival {
            SurvivalArg::Generational => Survival::Generational,
            SurvivalArg::MuPlusLambda => Survival::MuPlusLambda,
        },
        seed: a.seed,
        ..GaConfig::default()
    }
}

/// CMA-ES's settings of the arguments (seed, run, budget and first mean are set per run): `--population` as
/// lambda when given, `--restarts`, Hansen's defaults otherwise.
fn cmaes_config(a: &OptimizeArgs) -> CmaesConfig {
    CmaesConfig {
        population: a.population,
        restarts: a.restarts.unwrap_or(RestartsArg::Bipop).restarts(),
        ..CmaesConfig::default()
    }
}

/// The parameter bounds of a new session: the FMU's declared ranges, with `--bound NAME=LO:HI` over them;
/// every bound must be finite.
fn bounds(a: &OptimizeArgs, ev: &dyn GaitEvaluator) -> Result<Vec<(f64, f64)>> {
    let mut bounds: Vec<(f64, f64)> = ev
        .parameter_specs()
        .iter()
        .map(|p| (p.min, p.max))
        .collect();
    for (name, range) in a.bound.iter().map(|b| b.split_once('=').unwrap_or((b, ""))) {
        let i = PARAMETERS
            .iter()
            .position(|p| *p == name)
            .with_context(|| format!("--bound {name}: not one of {}", PARAMETERS.join(", ")))?;
        let (lo, hi) = range
            .split_once(':')
            .and_then(|(l, h)| Some((l.parse::<f64>().ok()?, h.parse::<f64>().ok()?)))
            .with_context(|| format!("--bound {name}={range}: expected LO:HI"))?;
        if lo.is_nan() || hi.is_nan() || lo > hi {
            bail!("--bound {name}={range}: LO must not exceed HI");
        }
        bounds[i] = (lo, hi);
    }
    for (i, (lo, hi)) in bounds.iter().enumerate() {
        if !(lo.is_finite() && hi.is_finite()) {
            bail!(
                "the FMU declares no finite min/max for {}: give one with --bound {}=LO:HI",
                PARAMETERS[i],
                PARAMETERS[i]
            );
        }
    }
    Ok(bounds)
}

/// Runs the session on `ev` (this process's threads, child processes, an SSP system or MPI ranks) and
/// reports.
fn execute(
    a: &OptimizeArgs,
    dir: &Path,
    ck: Checkpoint,
    ev: &dyn GaitEvaluator,
    check_ev: Option<&CoSimEvaluator>,
) -> Result<ExitCode> {
    let check = check_ev.map(|evaluator| Check {
        engine: ck.settings.engine.other(),
        evaluator: evaluator as &dyn GaitEvaluator,
    });
    let s = &ck.settings;
    eprintln!(
        "optimizing {} with {} on {}: {} run(s) x {} x {} generations{}, {} s evaluations{} -> {}",
        s.fmu.display(),
        s.methods_label(),
        ev.describe(),
        s.runs,
        s.ga.population,
        s.ga.generations,
        if s.methods.contains(&Method::Cmaes) {
            format!(" (cmaes: {} simulations per run)", s.budget())
        } else {
            String::new()
        },
        s.duration,
        s.duration_source
            .map(|d| format!(" (duration from {})", d.text()))
            .unwrap_or_default(),
        dir.display()
    );
    let stop = Arc::new(AtomicBool::new(false));
    let saved = Arc::new(Mutex::new(if dir.join("checkpoint.json").exists() {
        ck.describe()
    } else {
        "nothing yet (the folder has no checkpoint; run the same command again)".to_string()
    }));
    install_ctrl_c(dir, stop.clone(), saved.clone())?;
    let ctl = RunControl {
        halt_after: a.halt_after,
        progress: std::io::stderr().is_terminal(),
        parallel_runs: a.parallel_runs,
        stop: Some(stop.clone()),
        saved: Some(saved.clone()),
    };
    let t0 = Instant::now();
    if !session::run(dir, ck, ev, check.as_ref(), &ctl)? {
        let text = saved.lock().map(|t| t.clone()).unwrap_or_default();
        let why = if stop.load(Ordering::SeqCst) {
            "interrupted"
        } else {
            "halted (--halt-after)"
        };
        eprintln!(
            "{why}; saved in {}: {text}\ncontinue with:  {}",
            dir.join("checkpoint.json").display(),
            resume_command(dir)
        );
        return Ok(if stop.load(Ordering::SeqCst) {
            ExitCode::from(INTERRUPTED)
        } else {
            ExitCode::SUCCESS
        });
    }
    let text = std::fs::read_to_string(dir.join("summary.md")).unwrap_or_default();
    println!("{text}");
    eprintln!(
        "done in {:.1} s ({} simulations); results in {}",
        t0.elapsed().as_secs_f64(),
        ev.tally().simulations,
        dir.display()
    );
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    //! Every option of the optimization either lives in the session (recorded in the checkpoint, the same
    //! after a resume, refused with `--resume`), or is one of [`PROCESS_OPTIONS`] or [`RESUME_OPTIONS`]. The
    //! options are walked from the clap definition, so a new one without a place fails here.

    use super::*;
    use crate::cli::{Cli, parse_from};
    use clap::CommandFactory;

    /// The CPG FMU `cargo xtask fmu` writes.
    fn cpg_fmu() -> String {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/fmu/cpg.fmu");
        assert!(
            p.is_file(),
            "{} is missing: run cargo xtask fmu",
            p.display()
        );
        p.display().to_string()
    }

    /// A value for the session option `id` that differs from its default, as command-line words.
    fn sample(id: &str) -> Option<Vec<String>> {
        let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/ers7.urdf");
        let words: &[&str] = match id {
            "method" => &["--method", "repair"],
            "population" => &["--population", "12"],
            // CMA-ES's restart scheme (it needs the method).
            "restarts" => &["--restarts", "ipop", "--method", "cmaes"],
            "generations" => &["--generations", "7"],
            "seed" => &["--seed", "5"],
            "duration" => &["--duration", "3"],
            "seed_gait" => &["--seed-gait"],
            "set" => &["--set", "knee_swing_lift=30"],
            "bound" => &["--bound", "omega_sw=2:8"],
            "crossover_prob" => &["--crossover-prob", "0.8"],
            "eta_c" => &["--eta-c", "15"],
            "mutation_prob" => &["--mutation-prob", "0.2"],
            "eta_m" => &["--eta-m", "15"],
            "elitism" => &["--elitism", "2"],
            "survival" => &["--survival", "mu-plus-lambda"],
            "urdf" => &["--urdf", urdf],
            "rigid_abductors" => &["--rigid-abductors"],
            // Rapier's option.
            "per_leg_multibodies" => &["--per-leg-multibodies", "--engine", "rapier"],
            "engine" => &["--engine", "rapier"],
            "vibration" => &["--vibration", "variance"],
            "vibration_axes" => &["--vibration-axes", "magnitude"],
            "accel_filter_steps" => &["--accel-filter-steps", "10"],
            "imu_point" => &["--imu-point", "0.01,0,0"],
            "wsm_support" => &["--wsm-support", "contact"],
            "com_shift" => &["--com-shift", "0.01"],
            "no_engine_check" => &["--no-engine-check"],
            "vibration_weight" => &["--vibration-weight", "1"],
            "velocity_weight" => &["--velocity-weight", "0.02"],
            "wsm_weight" => &["--wsm-weight", "0.2"],
            "wsm_max" => &["--wsm-max", "30"],
            "velocity_floor" => &["--velocity-floor", "0.003"],
            "backward_slope" => &["--backward-slope", "40"],
            "fall_penalty" => &["--fall-penalty", "10"],
            "min_static_margin" => &["--min-static-margin", "5"],
            "static_margin_penalty" => &["--static-margin-penalty", "0.02"],
            "gait" => &["--gait", "trot"],
            "target_speed" => &["--target-speed", "0.2"],
            // The weight of a target speed (it requires one).
            "target_speed_weight" => &["--target-speed-weight", "2", "--target-speed", "0.2"],
            _ => return None,
        };
        Some(words.iter().map(|w| w.to_string()).collect())
    }

    /// What a session prepared from `words` (after the program name) computes with: its settings and
    /// whether it checks on the other engine.
    fn prepared(words: &[String]) -> Result<(Checkpoint, bool)> {
        let mut args = vec!["optimizer".to_string(), "--threads".into(), "1".into()];
        args.extend(words.iter().cloned());
        let parsed = parse_from(&args)?;
        let (_, ck, _, check) = prepare(&parsed.cli.optimize, &parsed.given)?;
        Ok((ck, check.is_some()))
    }

    fn words(w: &[&str]) -> Vec<String> {
        w.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn every_option_survives_a_resume_or_does_not_change_results() {
        let ids: Vec<String> = Cli::command()
            .get_arguments()
            .map(|a| a.get_id().to_string())
            .filter(|id| id != "help" && id != "version")
            .collect();
        for listed in PROCESS_OPTIONS.iter().chain(&RESUME_OPTIONS) {
            assert!(
                ids.iter().any(|id| id == listed),
                "{listed} is listed but is no option"
            );
        }
        let tmp = tempfile::tempdir().unwrap();
        let fmu = cpg_fmu();
        let out = |name: &str| tmp.path().join(name).display().to_string();
        let (plain, plain_check) =
            prepared(&words(&["--fmu", &fmu, "--out", &out("plain")])).unwrap();
        let mut walked = 0;
        for id in &ids {
            if PROCESS_OPTIONS.contains(&id.as_str()) || RESUME_OPTIONS.contains(&id.as_str()) {
                continue;
            }
            let value = sample(id).unwrap_or_else(|| {
                panic!(
                    "{} is neither a session option with a sample value here, nor listed in PROCESS_OPTIONS \
                     (changes nothing a session computes or writes) or RESUME_OPTIONS: if it changes results, \
                     record it in session::Settings and give it a sample",
                    option_name(id)
                )
            });
            let dir = out(id);
            let mut first = words(&["--fmu", &fmu, "--out", &dir]);
            first.extend(value.iter().cloned());
            let (ck, check) = prepared(&first).unwrap_or_else(|e| panic!("{value:?}: {e:#}"));
            // The session without the option: a sample of more options than one (per-leg multibodies need
            // Rapier, a target speed's weight a target speed) is compared with the session of the others.
            let others: Vec<String> = value
                .iter()
                .skip(1)
                .skip_while(|w| !w.starts_with("--"))
                .cloned()
                .collect();
            let (without, without_check) = if !others.is_empty() {
                let mut w = words(&["--fmu", &fmu, "--out", &out("without")]);
                w.extend(others);
                prepared(&w).unwrap()
            } else {
                (plain.clone(), plain_check)
            };
            assert!(
                (ck.settings.clone(), check) != (without.settings, without_check),
                "{value:?} is not recorded in the session: a resume would forget it"
            );
            std::fs::create_dir_all(&dir).unwrap();
            ck.save(Path::new(&dir)).unwrap();
            let (resumed, resumed_check) = prepared(&words(&["--resume", &dir])).unwrap();
            assert_eq!(
                (resumed.settings, resumed_check),
                (ck.settings, check),
                "{value:?} after a resume"
            );
            let mut again = words(&["--resume", &dir]);
            again.extend(value.iter().cloned());
            let e = format!("{:#}", prepared(&again).expect_err("refused"));
            assert!(
                e.contains("--resume cannot take") && e.contains(&option_name(id)),
                "{value:?} with --resume: {e}"
            );
            walked += 1;
        }
        assert!(walked >= 30, "{walked} session options walked");
    }

    #[test]
    fn restarts_without_cmaes_is_refused_not_ignored() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("s").display().to_string();
        let fmu = cpg_fmu();
        let e = prepared(&words(&[
            "--fmu",
            &fmu,
            "--out",
            &dir,
            "--restarts",
            "ipop",
        ]))
        .expect_err("refused");
        assert!(format!("{e:#}").contains("with --method cmaes"), "{e:#}");
        prepared(&words(&[
            "--fmu",
            &fmu,
            "--out",
            &dir,
            "--restarts",
            "ipop",
            "--method",
            "cmaes",
        ]))
        .unwrap();
    }

    #[test]
    fn a_resume_takes_the_options_it_may_change_and_those_of_the_process() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("s").display().to_string();
        let fmu = cpg_fmu();
        let (ck, _) =
            prepared(&words(&["--fmu", &fmu, "--out", &dir, "--no-engine-check"])).unwrap();
        std::fs::create_dir_all(&dir).unwrap();
        ck.save(Path::new(&dir)).unwrap();
        let (resumed, check) = prepared(&words(&[
            "--resume",
            &dir,
            "--fmu",
            &fmu,
            "--runs",
            "3",
            "--halt-after",
            "1",
        ]))
        .unwrap();
        assert_eq!(resumed.settings.runs, 3);
        assert!(!check, "--no-engine-check survives the resume");
        assert!(!resumed.settings.engine_check);
    }
}
