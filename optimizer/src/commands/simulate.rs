//! `optimizer simulate`: one gait on the plant, its metrics, optionally its trajectory as CSV and its replay
//! page (`--replay FILE.html`), both from the same observed frames.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, bail};

use cosim::{Frame, MasterConfig};
use fmi_import::ssp::Exchange;
use gaitopt::evaluate::{
    CoSimEvaluator, DurationSource, EvalSetup, GaitEvaluator, Locomotion, Scene, Scored,
    SspEvaluator, choose_duration, simulated_time,
};
use gaitopt::report::fall_text;
use gaitopt::report::gait_timeline::{GaitNames, GaitTimeline};
use gaitopt::report::replay::{ReplayRecorder, replay_header};
use gaitopt::session::BestGait;
use plant::Engine;
use plant::metrics::GaitMetrics;

use super::read_urdf;
use crate::cli::{DEFAULT_ENGINE, ExchangeArg, SimulateArgs, parse_assignments};

/// What a `--params` best.json gives (nothing without it): its `parameters`, and the plant it was optimized
/// on where the command line does not say otherwise.
struct FromBest {
    /// The parameters, by FMU variable name.
    values: Vec<(String, f64)>,
    /// The engine: `--engine`, else best.json's.
    engine: Option<Engine>,
    /// `--rigid-abductors`, or best.json's.
    rigid_abductors: bool,
    /// `--per-leg-multibodies`, or best.json's.
    per_leg_multibodies: bool,
    /// `--gait`, or best.json's.
    gait: Option<String>,
}

/// The `parameters` and plant of a `--params` best.json (see [`FromBest`]).
fn best_json_parameters(a: &SimulateArgs) -> Result<FromBest> {
    let mut from = FromBest {
        values: vec![],
        engine: a.plant.engine,
        rigid_abductors: a.plant.rigid_abductors,
        per_leg_multibodies: a.plant.per_leg_multibodies,
        gait: a.commands.gait.clone(),
    };
    if let Some(p) = &a.params {
        let best = BestGait::read(p)?;
        from.values = best
            .parameter_values()
            .with_context(|| p.display().to_string())?;
        // The plant the gait was optimized on, unless the command line says otherwise (a best.json without an
        // engine is from before it was recorded, when every session ran on Rapier).
        from.engine.get_or_insert(best.engine);
        from.rigid_abductors |= best.rigid_abductors;
        from.per_leg_multibodies |= best.per_leg_multibodies;
        if from.gait.is_none() {
            from.gait = best.gait.map(|g| g.name);
        }
    }
    Ok(from)
}

/// What `ev`'s frames show: a trajectory or a replay page is recorded from them.
fn scene_of(ev: &dyn GaitEvaluator) -> Result<Scene> {
    ev.scene().context(
        "a trajectory (--csv, --replay) cannot be recorded with --isolate: the simulation runs in \
         another process; run without --isolate to write it",
    )
}

/// The simulated time of a `simulate` and where it came from.
#[derive(Debug, Clone, Copy)]
struct Duration {
    /// Seconds.
    seconds: f64,
    /// `--duration`, the SSD's DefaultExperiment or the default.
    source: DurationSource,
}

impl Duration {
    /// `--duration`, else with `--ssp` the SSD's DefaultExperiment, else the default.
    fn of(a: &SimulateArgs) -> Result<Duration> {
        let (seconds, source) = choose_duration(a.duration, a.ssp.as_deref())?;
        Ok(Duration { seconds, source })
    }
}

/// Simulates the gait the arguments describe and prints its metrics.
pub fn run(a: SimulateArgs) -> Result<()> {
    if a.ssp.is_some() && a.isolate {
        bail!("--isolate works with --fmu only: run the SSP system without --isolate");
    }
    let duration = Duration::of(&a)?;
    if let Some(ssp) = a.ssp.clone() {
        return run_ssp(&a, &ssp, duration);
    }
    let fmu = a
        .fmu
        .clone()
        .context("give the FMU with --fmu FILE or the system with --ssp FILE")?;
    let (plant, values) = fmu_setup(&a, &fmu, duration.seconds)?;
    let fitness = a.fitness.fitness()?;
    // A commanded CPG (a gait, a drive, a turn) is simulated on the in-process co-simulation itself: the
    // summary needs where the robot went and the gaits the CPG reported.
    let local = match (plant.commands_anything(), a.isolate) {
        (false, _) => None,
        (true, false) => Some(plant.build_co_simulation(1)?),
        (true, true) => bail!(
            "--gait, --drive, --turn and --gait-command are simulated in this process (the summary reads the \
             path and the gaits from the co-simulation): run without --isolate"
        ),
    };
    let built;
    let ev: &dyn GaitEvaluator = match &local {
        Some(l) => l,
        None => {
            built = plant.build(1)?;
            built.as_ref()
        }
    };
    eprintln!("plant: {}", plant_text(&plant));
    let x = chromosome(ev.parameter_specs(), &values);
    check_replay_folder(&a)?;
    let scene = match (&a.csv, &a.replay) {
        (None, None) => None,
        _ => Some(scene_of(ev)?),
    };
    let mut replay = match (&a.replay, &scene) {
        (Some(_), Some(scene)) => Some(ReplayRecorder::new(
            &scene.robot,
            scene.dt,
            duration.seconds,
        )),
        _ => None,
    };
    let t0 = Instant::now();
    let (metrics, commanded) = match (&a.csv, &replay, &local) {
        (None, None, None) => (ev.simulate(&x)?, None),
        _ => simulate_observed(ev, local.as_ref(), &x, a.csv.as_deref(), replay.as_mut())?,
    };
    let wall = t0.elapsed().as_secs_f64();
    let names: Vec<&str> = ev
        .parameter_specs()
        .iter()
        .map(|p| p.name.as_str())
        .collect();
    let fitness_value = Scored::new(ev, fitness).score(&metrics);
    report(&a, duration, &names, &x, &metrics, fitness_value, wall);
    if let (Some(c), Some(l)) = (&commanded, &local) {
        print_commanded(&a, c, &GaitNames::of(l.fmu().model_description()));
    }
    if let (Some(rec), Some(path), Some(scene)) = (replay, &a.replay, &scene) {
        let header = replay_header(
            ev,
            scene,
            &x,
            &metrics,
            fitness_value,
            &format!("Gait replay: {}", fmu.display()),
            &replay_subtitle(&a, &plant, duration.seconds),
        );
        rec.write_html(path, &header)?;
        eprintln!("replay page: {}", path.display());
    }
    Ok(())
}

/// The evaluation settings of `simulate --fmu` and the parameter values it sets (best.json's, then
/// `--set`'s, which win).
fn fmu_setup(
    a: &SimulateArgs,
    fmu: &Path,
    duration: f64,
) -> Result<(EvalSetup, Vec<(String, f64)>)> {
    let best = best_json_parameters(a)?;
    let mut values = best.values;
    values.extend(parse_assignments(&a.set)?);
    let urdf = read_urdf(a.plant.urdf.as_deref())?;
    let setup = EvalSetup {
        fmu: fmu.to_path_buf(),
        ssp: None,
        duration,
        fixed: values.clone(),
        rigid_abductors: best.rigid_abductors,
        per_leg_multibodies: best.per_leg_multibodies,
        engine: best.engine.unwrap_or(DEFAULT_ENGINE),
        urdf,
        metrics: a.metrics.choice()?,
        isolate: a.isolate,
        gait: best.gait,
        inputs: a.commands.inputs(),
    };
    Ok((setup, values))
}

/// The plant as the log line names it: "tree engine, rigid abductors".
fn plant_text(plant: &EvalSetup) -> String {
    format!(
        "{} engine{}{}",
        plant.engine.name(),
        if plant.rigid_abductors {
            ", rigid abductors"
        } else {
            ""
        },
        if plant.per_leg_multibodies {
            ", per-leg multibodies"
        } else {
            ""
        }
    )
}

/// The chromosome: the FMU's start values, with `values` (the --set/--params values, applied before the
/// chromosome) put into it too; the last value of a name wins.
fn chromosome(specs: &[cosim::ParameterSpec], values: &[(String, f64)]) -> Vec<f64> {
    specs
        .iter()
        .map(|p| {
            values
                .iter()
                .rev()
                .find(|(k, _)| *k == p.name)
                .map(|(_, v)| *v)
                .unwrap_or_else(|| p.start_or_middle())
        })
        .collect()
}

/// Refuses a `--replay` file whose folder does not exist, before the simulation rather than after it.
fn check_replay_folder(a: &SimulateArgs) -> Result<()> {
    if let Some(p) = &a.replay {
        let parent = p.parent().filter(|d| !d.as_os_str().is_empty());
        if parent.is_some_and(|d| !d.is_dir()) {
            bail!(
                "cannot write the replay page {}: its folder does not exist (create it or choose another --replay FILE.html)",
                p.display()
            );
        }
    }
    Ok(())
}

/// The replay page's subtitle: where the parameters come from, the engine, the duration.
fn replay_subtitle(a: &SimulateArgs, plant: &EvalSetup, duration: f64) -> String {
    let source = match (&a.params, a.set.is_empty()) {
        (Some(p), _) => format!("parameters from {}", p.display()),
        (None, false) => "the FMU's start values with --set".to_string(),
        (None, true) => "the FMU's start values".to_string(),
    };
    format!(
        "{source}; {} engine; {} s at 1 ms, frames every 10 ms",
        plant.engine.name(),
        duration
    )
}

/// Prints the parameters and metrics (the same for `--fmu` and `--ssp`).
fn report(
    a: &SimulateArgs,
    duration: Duration,
    names: &[&str],
    x: &[f64],
    metrics: &GaitMetrics,
    fitness: f64,
    wall: f64,
) {
    let fall = MasterConfig::default().metrics.fall;
    println!("parameters:");
    for (p, v) in names.iter().zip(x) {
        println!("  {p:<9} {v}");
    }
    println!(
        "duration {} s (from {})",
        duration.seconds,
        duration.source.text()
    );
    println!(
        "metrics over {:.2} s (sampled every 30 ms):",
        metrics.duration
    );
    println!("  velocity           {:.4} m/s", metrics.velocity);
    println!("  vibration          {:.4} g", metrics.vibration);
    println!(
        "  WSM mean / min     {:.2} / {:.2} mm",
        metrics.wsm_mean, metrics.wsm_min
    );
    println!(
        "  static margin mean / min  {:.2} / {:.2} mm",
        metrics.static_margin_mean, metrics.static_margin_min
    );
    if metrics.duty_factor.iter().all(|d| d.is_finite()) {
        println!(
            "  duty factor (paw contact) FL {:.3}  FR {:.3}  HL {:.3}  HR {:.3}",
            metrics.duty_factor[0],
            metrics.duty_factor[1],
            metrics.duty_factor[2],
            metrics.duty_factor[3]
        );
    } else {
        println!("  duty factor (paw contact) n/a (the plant has no contact_XX outputs)");
    }
    match metrics.fall {
        None => println!("  fall               no"),
        Some(f) => println!("  fall               {}", fall_text(&f, &fall)),
    }
    // The exact values too, so a best.json (and the --ssp path) can be checked against a re-simulation.
    println!("  fitness, lower is better  {fitness:.4}  (exactly {fitness:?})");
    println!(
        "  exact              velocity {:?} vibration {:?} wsm {:?}",
        metrics.velocity, metrics.vibration, metrics.wsm_mean
    );
    // Real time: the simulated time actually run (a fall ends the simulation early).
    let simulated = simulated_time(metrics, duration.seconds);
    eprintln!(
        "simulated {simulated:.2} s{} in {wall:.2} s wall ({:.1}x real time)",
        if metrics.fall.is_some() {
            " (until the fall)"
        } else {
            ""
        },
        simulated / wall.max(1e-9)
    );
    if let Some(p) = &a.csv {
        eprintln!("trajectory: {}", p.display());
    }
}

/// `simulate --ssp`: the system's gait component gets the gait parameters (from `--params`, `--set
/// COMPONENT.NAME=VALUE` or its start values), the other `--set` values go to their components, and the
/// metrics are the plant component's outputs. The CSV has every output connector the SSD declares.
fn run_ssp(a: &SimulateArgs, path: &Path, duration: Duration) -> Result<()> {
    let json = best_json_parameters(a)?.values;
    let sets = component_assignments(&a.set)?;
    let exchange = match a.exchange {
        ExchangeArg::Jacobi => Exchange::Jacobi,
        ExchangeArg::GaussSeidel => Exchange::GaussSeidel,
    };
    let urdf = read_urdf(a.plant.urdf.as_deref())?;
    let plant = EvalSetup {
        fmu: path.to_path_buf(),
        ssp: Some(path.to_path_buf()),
        duration: duration.seconds,
        fixed: vec![],
        rigid_abductors: a.plant.rigid_abductors,
        per_leg_multibodies: a.plant.per_leg_multibodies,
        engine: a.plant.engine.unwrap_or(DEFAULT_ENGINE),
        urdf,
        metrics: a.metrics.choice()?,
        isolate: false,
        gait: a.commands.gait.clone(),
        inputs: a.commands.inputs(),
    };
    let fitness = a.fitness.fitness()?;
    // Which component holds the gait parameters: open once without the --set values to find out.
    let probe = plant.build_ssp(a.step, exchange, vec![], 1)?;
    let gait = probe.gait_component().to_string();
    let specs = probe.parameter_specs().to_vec();
    drop(probe);
    let x = ssp_chromosome(&gait, &specs, &sets, &json)?;
    let gait_names: Vec<String> = specs.iter().map(|p| format!("{gait}.{}", p.name)).collect();
    let mut fixed: Vec<(String, String)> = json
        .iter()
        .filter(|(k, _)| k.contains('.') && !gait_names.contains(k))
        .map(|(k, v)| (k.clone(), format!("{v}")))
        .collect();
    fixed.extend(sets.into_iter().filter(|(k, _)| !gait_names.contains(k)));
    let ev = plant.build_ssp(a.step, exchange, fixed, 1)?;
    eprintln!(
        "system {}: gait parameters of '{}', metrics from '{}', {} s steps, {:?} exchange",
        path.display(),
        ev.gait_component(),
        ev.plant_component(),
        ev.step(),
        exchange
    );
    let t0 = Instant::now();
    let metrics = match &a.csv {
        None => ev.simulate_with_duty_factors(&x)?,
        Some(csv_path) => write_ssp_outputs(&ev, &x, csv_path)?,
    };
    let wall = t0.elapsed().as_secs_f64();
    let names: Vec<&str> = specs.iter().map(|p| p.name.as_str()).collect();
    let fitness_value = Scored::new(&ev, fitness).score(&metrics);
    report(a, duration, &names, &x, &metrics, fitness_value, wall);
    Ok(())
}

/// `--set COMPONENT.NAME=VALUE` items of `simulate --ssp`, values as text (for Boolean, Integer and String
/// variables too).
fn component_assignments(items: &[String]) -> Result<Vec<(String, String)>> {
    items
        .iter()
        .map(|s| {
            let (k, v) = s
                .split_once('=')
                .with_context(|| format!("'{s}' is not COMPONENT.NAME=VALUE"))?;
            Ok((k.trim().to_string(), v.trim().to_string()))
        })
        .collect()
}

/// The chromosome of `simulate --ssp`: each of the gait component's parameters from `--set gait.NAME=V`,
/// else from best.json (`NAME` or `gait.NAME`), else its start value.
fn ssp_chromosome(
    gait: &str,
    specs: &[cosim::ParameterSpec],
    sets: &[(String, String)],
    json: &[(String, f64)],
) -> Result<Vec<f64>> {
    specs
        .iter()
        .map(|p| {
            let full = format!("{gait}.{}", p.name);
            if let Some((_, v)) = sets.iter().rev().find(|(k, _)| *k == full) {
                return v
                    .parse::<f64>()
                    .with_context(|| format!("--set {full}={v}: not a number"));
            }
            Ok(json
                .iter()
                .rev()
                .find(|(k, _)| *k == p.name || *k == full)
                .map(|(_, v)| *v)
                .unwrap_or_else(|| p.start_or_middle()))
        })
        .collect()
}

/// Simulates `x` through the system, writing the time and every declared output connector at every
/// communication point to the CSV file `path`.
fn write_ssp_outputs(ev: &SspEvaluator, x: &[f64], path: &Path) -> Result<GaitMetrics> {
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
    let mut header = vec!["time".to_string()];
    header.extend(ev.recorded());
    w.write_record(&header)?;
    let mut err = None;
    let mut row: Vec<String> = Vec::with_capacity(header.len());
    let m = ev.simulate_recorded(x, &mut |t, v| {
        row.clear();
        row.push(format!("{t:.3}"));
        for x in v {
            row.push(format!("{x:.6}"));
        }
        if let Err(e) = w.write_record(&row) {
            err.get_or_insert(e);
        }
    })?;
    if let Some(e) = err {
        return Err(e).with_context(|| format!("writing {}", path.display()));
    }
    w.flush()?;
    Ok(m)
}

/// What `--csv` writes: the comment lines at the top of the file, then one column per entry of
/// [`csv_header`].
const CSV_COMMENT: &str = "\
# gaitfmu trajectory (optimizer simulate --csv): one row per 1 ms co-simulation step, the state at the start of the step.
# Read it with e.g. pandas.read_csv(path, comment='#') or numpy.genfromtxt(path, delimiter=',', names=True).
# Legs FL FR HL HR (fore/hind, left/right); joints hip = J1, abductor = J2, knee = J3, in the ERS-7 convention
# (fore hip + swings the paw forward, hind hip + backward, abductor + outward, knee + flexes).
# time            s    simulation time
# target_J_LEG    deg  servo set point the CPG FMU sent (the abductor is held at 0)
# angle_J_LEG     deg  measured joint angle
# trunk_x/_y/_z   m    trunk frame origin (between the four hips); world frame: x forward (initial heading), y left, z up
# roll/pitch/yaw  deg  trunk orientation, R = Rz(yaw) Ry(pitch) Rx(roll); + pitch is nose down, + roll lowers the right side
# com_x/_y/_z     m    whole-robot centre of mass
# paw_LEG_x/_y/_z m    paw sphere centre (the stick figure: hips from the trunk pose, paws here, knees from the angles)
# contact_LEG     1/0  the paw touches the ground (within 1 mm)
";

/// The trajectory file's column names.
pub fn csv_header() -> Vec<String> {
    let mut header = vec!["time".to_string()];
    for kind in ["target", "angle"] {
        for j in ["hip", "abductor", "knee"] {
            for leg in plant::LEGS {
                header.push(format!("{kind}_{j}_{leg}"));
            }
        }
    }
    for h in [
        "trunk_x", "trunk_y", "trunk_z", "roll", "pitch", "yaw", "com_x", "com_y", "com_z",
    ] {
        header.push(h.into());
    }
    for leg in plant::LEGS {
        for axis in ["x", "y", "z"] {
            header.push(format!("paw_{leg}_{axis}"));
        }
    }
    for leg in plant::LEGS {
        header.push(format!("contact_{leg}"));
    }
    header
}

/// What a commanded simulation measured besides the metrics: where the robot went, how its paws stepped,
/// and the gaits the CPG reported.
struct Commanded {
    locomotion: Locomotion,
    timeline: GaitTimeline,
}

/// Simulates `x` with an observer: every frame goes to the trajectory file `csv` and the replay page
/// `replay` when asked for; with `local` (a commanded CPG), where the robot went and the gaits it used too.
fn simulate_observed(
    ev: &dyn GaitEvaluator,
    local: Option<&CoSimEvaluator>,
    x: &[f64],
    csv: Option<&Path>,
    mut replay: Option<&mut ReplayRecorder>,
) -> Result<(GaitMetrics, Option<Commanded>)> {
    let mut csv = csv.map(TrajectoryWriter::create).transpose()?;
    let mut timeline = GaitTimeline::default();
    let mut observer = |f: &Frame| {
        if let Some(w) = csv.as_mut() {
            w.row(f);
        }
        if let Some(r) = replay.as_deref_mut() {
            r.observe(f);
        }
        timeline.observe(f);
    };
    let (metrics, locomotion) = match local {
        Some(l) => {
            let (m, loc) = l.simulate_locomotion(x, &mut observer)?;
            (m, Some(loc))
        }
        None => (ev.simulate_observed(x, &mut observer)?, None),
    };
    if let Some(w) = csv {
        w.finish()?;
    }
    Ok((
        metrics,
        locomotion.map(|locomotion| Commanded {
            locomotion,
            timeline,
        }),
    ))
}

/// The trajectory file (`--csv`): the comment lines, the header, then one row per frame.
struct TrajectoryWriter {
    path: std::path::PathBuf,
    w: csv::Writer<BufWriter<File>>,
    /// The row being written (reused).
    row: Vec<String>,
    /// The first write that failed.
    err: Option<csv::Error>,
}

impl TrajectoryWriter {
    /// Creates the file and writes its comment lines and header.
    fn create(path: &Path) -> Result<TrajectoryWriter> {
        let mut file =
            File::create(path).with_context(|| format!("creating {}", path.display()))?;
        file.write_all(CSV_COMMENT.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        let mut w = csv::Writer::from_writer(BufWriter::new(file));
        let header = csv_header();
        w.write_record(&header)?;
        Ok(TrajectoryWriter {
            path: path.to_path_buf(),
            w,
            row: Vec::with_capacity(header.len()),
            err: None,
        })
    }

    /// Writes the row of frame `f` (a failure is kept for [`TrajectoryWriter::finish`]).
    fn row(&mut self, f: &Frame) {
        let row = &mut self.row;
        row.clear();
        row.push(format!("{:.3}", f.time));
        for j in [f.targets, f.angles] {
            for v in j.hip.iter().chain(j.abductor.iter()).chain(j.knee.iter()) {
                row.push(format!("{:.4}", v.to_degrees()));
            }
        }
        let s = f.sensors;
        for v in &s.trunk_position {
            row.push(format!("{v:.6}"));
        }
        for v in &s.orientation {
            row.push(format!("{:.4}", v.to_degrees()));
        }
        for v in s.com.iter().chain(s.paw_position.iter().flatten()) {
            row.push(format!("{v:.6}"));
        }
        for c in s.paw_contact {
            row.push(if c { "1".into() } else { "0".into() });
        }
        if let Err(e) = self.w.write_record(&*row) {
            self.err.get_or_insert(e);
        }
    }

    /// Flushes the file, or says which write failed.
    fn finish(mut self) -> Result<()> {
        let path = self.path.display().to_string();
        if let Some(e) = self.err {
            return Err(e).with_context(|| format!("writing {path}"));
        }
        self.w.flush().with_context(|| format!("writing {path}"))
    }
}

/// A path's turn as people read it: "0.56 m, to the left", or why there is none.
fn radius_text(curvature: f64, radius: f64) -> String {
    /// Beyond this radius (m) a 12 s walk of a few decimetres is straight ahead.
    const STRAIGHT: f64 = 100.0;
    if curvature == 0.0 {
        "none measured: fewer than three strides to fit a circle to".to_string()
    } else if radius > STRAIGHT {
        format!("none: straight ahead (the fitted circle's radius is {radius:.0} m)")
    } else {
        let side = if curvature > 0.0 { "left" } else { "right" };
        format!("{radius:.3} m, to the {side} (the circle fitted to the stride-averaged path)")
    }
}

/// Prints what a commanded simulation did: the gaits and their switches (the CPG's `gait_active`), the
/// phase lags the paws made, heading, yaw rate, drift and the path's turning radius.
fn print_commanded(a: &SimulateArgs, c: &Commanded, names: &GaitNames) {
    println!("gaits and path ({}):", a.commands.describe());
    let segments: Vec<String> = c
        .timeline
        .segments()
        .iter()
        .map(|&(start, end, g)| format!("{} {start:.2}-{end:.2} s", names.name(g)))
        .collect();
    if segments.is_empty() {
        println!("  gaits              n/a (the FMU has no gait_active output)");
    } else {
        println!("  gaits              {}", segments.join(", "));
    }
    let switches: Vec<String> = c
        .timeline
        .transitions()
        .iter()
        .map(|&(t, from, to)| format!("{t:.2} s {} -> {}", names.name(from), names.name(to)))
        .collect();
    println!(
        "  transitions        {}",
        if switches.is_empty() {
            "none".to_string()
        } else {
            switches.join(", ")
        }
    );
    let ph = &c.locomotion.phases;
    if ph.strides == 0 {
        println!("  phase lags         n/a (no complete stride of FL)");
    } else {
        println!(
            "  phase lags         FR {:.3}  HL {:.3}  HR {:.3} of the stride behind FL (coherence {:.2} / {:.2} / {:.2}; {} strides of {:.3} s)",
            ph.lag[1],
            ph.lag[2],
            ph.lag[3],
            ph.lag_coherence[1],
            ph.lag_coherence[2],
            ph.lag_coherence[3],
            ph.strides,
            ph.stride_period
        );
    }
    let p = &c.locomotion.path;
    println!(
        "  heading            {:.2} deg, yaw rate {:.3} deg/s, lateral drift {:.4} m",
        p.heading.to_degrees(),
        p.yaw_rate.to_degrees(),
        p.lateral_drift
    );
    println!(
        "  turning radius     {}",
        radius_text(p.curvature, p.turning_radius)
    );
    // The arc through the end points with the heading change, for a check of the fit: chord = 2 R sin(h / 2).
    let chord = p.forward.hypot(p.lateral_drift);
    let half = (p.heading / 2.0).sin().abs();
    if half > 1e-9 {
        println!(
            "  arc radius         {:.3} m (the arc from start to end point turning by the heading change)",
            chord / (2.0 * half)
        );
    }
}
