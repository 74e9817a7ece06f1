//! What a new user meets first, on the `optimizer` binary (all on the fast tree engine): negative numbers as
//! values, the fall message, the duration floor, `--urdf` (a robot of one's own, refused with a message that
//! names what is missing, kept in the session), fitness weights as options, the trajectory CSV's columns,
//! runs numbered from 1 everywhere, the progress line, Ctrl-C (a real SIGINT), and a binary that runs
//! from a folder outside the checkout.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use gaitopt::session::Checkpoint;

mod common;
use common::{cpg_fmu, run, run_ok as ok, text};

/// An empty scratch folder.
fn scratch(name: &str) -> PathBuf {
    let d = common::scratch("cli_new_user", name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const BIN: &str = env!("CARGO_BIN_EXE_optimizer");

/// Runs and asserts a clean refusal (exit 1, `error:` first, no panic); returns stderr.
fn refused(args: &[&str]) -> String {
    let out = run(args);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "optimizer {args:?}:\n{err}");
    assert!(
        err.starts_with("error: ") && !err.contains("panicked"),
        "optimizer {args:?}:\n{err}"
    );
    err
}

/// `simulate` on the tree engine with extra arguments.
fn simulate(extra: &[&str]) -> Output {
    ok(&common::simulate_args(extra))
}

/// The text after `key` on the first line of `out` that starts with it (after indentation).
fn value<'a>(out: &'a str, key: &str) -> &'a str {
    out.lines()
        .map(str::trim)
        .find_map(|l| l.strip_prefix(key))
        .unwrap_or_else(|| panic!("no '{key}' line in:\n{out}"))
        .trim()
}

fn num(s: &str) -> f64 {
    s.split_whitespace()
        .next()
        .and_then(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("no number at the start of '{s}'"))
}

/// The exact fitness `simulate` printed.
fn exact_fitness(stdout: &str) -> f64 {
    let line = value(stdout, "fitness, lower is better");
    let exact = line
        .split("(exactly ")
        .nth(1)
        .and_then(|s| s.strip_suffix(')'))
        .unwrap_or_else(|| panic!("no exact fitness in '{line}'"));
    exact.parse().unwrap()
}

#[test]
fn negative_numbers_are_values() {
    let fmu = cpg_fmu();
    let fmu = fmu.to_str().unwrap();
    // Parsed as a value, then refused for what it is (clap used to say "unexpected argument '-1'").
    for cmd in [
        vec!["simulate", "--fmu", fmu, "--duration", "-1"],
        vec!["bench", "--fmu", fmu, "--duration", "-1"],
        vec!["--fmu", fmu, "--duration", "-1"],
    ] {
        let err = refused(&cmd);
        assert!(
            err.contains("--duration must be a positive number of seconds, got -1"),
            "{cmd:?}: {err}"
        );
    }
    let err = refused(&["simulate", "--fmu", fmu, "--vibration-weight", "-0.5"]);
    assert!(err.contains("--vibration-weight -0.5"), "{err}");
    let err = refused(&["--fmu", fmu, "--eta-c", "-5"]);
    assert!(!err.contains("unexpected argument"), "{err}");
    // A negative parameter value is used as given, both as `--set NAME=-V` and `--set=NAME=-V`.
    for set in [["--set", "OFL=-10"], ["--set=OFL=-12.5", "--set=OHL=-3"]] {
        let out = simulate(&[set[0], set[1], "--duration", "0.09"]);
        let stdout = text(&out.stdout);
        let expect = if set[0] == "--set" { -10.0 } else { -12.5 };
        assert_eq!(num(value(&stdout, "OFL")), expect, "{stdout}");
    }
    // Out of the FMU's range: the message gives the range.
    let err = refused(&[
        "simulate", "--fmu", fmu, "--engine", "tree", "--set", "OFL=-50",
    ]);
    assert!(err.contains("OFL") && err.contains("-40"), "{err}");
}

#[test]
fn a_fall_is_a_sentence_and_the_real_time_factor_uses_the_time_run() {
    // Full amplitude at the highest frequency tips the robot over within a second.
    let out = simulate(&[
        "--set",
        "muFL=3600",
        "--set",
        "muHL=3600",
        "--set",
        "omega_sw=12",
        "--duration",
        "5",
    ]);
    let stdout = text(&out.stdout);
    let fall = value(&stdout, "fall");
    // "fell at 0.66 s: roll 40.6 deg (limit 40 deg)"
    let rest = fall
        .strip_prefix("fell at ")
        .unwrap_or_else(|| panic!("{fall}"));
    let (time, what) = rest.split_once(" s: ").unwrap_or_else(|| panic!("{fall}"));
    let time: f64 = time.parse().unwrap_or_else(|_| panic!("{fall}"));
    assert!(time > 0.0 && time < 5.0, "{fall}");
    let (axis, angle) = what.split_once(' ').unwrap();
    assert!(axis == "roll" || axis == "pitch", "{fall}");
    let angle = num(angle);
    assert!(angle.abs() > 40.0 && angle.abs() < 90.0, "{fall}");
    assert!(what.ends_with("deg (limit 40 deg)"), "{fall}");
    assert!(
        !fall.contains("Pitch(") && !fall.contains("Roll("),
        "{fall}"
    );
    // stderr: "simulated 0.66 s (until the fall) in 0.05 s wall (13.2x real time)".
    let err = text(&out.stderr);
    let line = err
        .lines()
        .find(|l| l.starts_with("simulated "))
        .unwrap_or_else(|| panic!("{err}"));
    let words: Vec<&str> = line.split_whitespace().collect();
    let simulated: f64 = words[1].parse().unwrap();
    assert!((simulated - time).abs() < 0.006, "{line} vs {fall}");
    assert!(line.contains("(until the fall)"), "{line}");
    let wall: f64 = words[words.iter().position(|w| *w == "in").unwrap() + 1]
        .parse()
        .unwrap();
    let factor: f64 = line
        .rsplit('(')
        .next()
        .unwrap()
        .split('x')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    if wall >= 0.05 {
        // (Rounding of the printed numbers aside) the factor is the time run over the wall time, not the
        // 5 s asked for.
        let expected = simulated / wall;
        assert!(
            (factor - expected).abs() <= 0.15 * expected + 0.1,
            "{line}: {factor} vs {expected}"
        );
    }
}

#[test]
fn a_duration_below_one_sensor_period_is_refused() {
    let fmu = cpg_fmu();
    let fmu = fmu.to_str().unwrap();
    for d in ["0.029", "0.001"] {
        let err = refused(&[
            "simulate",
            "--fmu",
            fmu,
            "--engine",
            "tree",
            "--duration",
            d,
        ]);
        assert!(
            err.contains("shorter than one sensor period (0.03 s)"),
            "{err}"
        );
    }
    let err = refused(&["--fmu", fmu, "--duration", "0.02"]);
    assert!(err.contains("sensor period"), "{err}");
    let out = simulate(&["--duration", "0.03"]);
    assert!(value(&text(&out.stdout), "velocity").ends_with("m/s"));
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The built-in URDF with every link mass (and inertia) scaled by `k`.
fn heavier(k: f64) -> String {
    let mut out = String::new();
    for line in plant::ERS7_URDF.lines() {
        let l = line.trim_start();
        let scaled = if let Some(v) = l
            .strip_prefix("<mass value=\"")
            .and_then(|r| r.strip_suffix("\"/>"))
        {
            format!("<mass value=\"{}\"/>", v.parse::<f64>().unwrap() * k)
        } else if l.starts_with("<inertia ") {
            let mut s = l.to_string();
            for key in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"] {
                let pat = format!("{key}=\"");
                let i = s.find(&pat).unwrap() + pat.len();
                let j = i + s[i..].find('"').unwrap();
                let v: f64 = s[i..j].parse().unwrap();
                s = format!("{}{}{}", &s[..i], v * k, &s[j..]);
            }
            s
        } else {
            l.to_string()
        };
        out.push_str(&scaled);
        out.push('\n');
    }
    assert_eq!(out.matches("<mass value=").count(), 13);
    out
}

#[test]
fn urdf_of_ones_own_is_used_and_a_bad_one_is_refused_by_name() {
    let dir = scratch("urdf");
    let fmu = cpg_fmu();
    let fmu = fmu.to_str().unwrap();
    let base = simulate(&["--duration", "1"]);
    let base_fit = exact_fitness(&text(&base.stdout));
    let copy = write(&dir, "ers7_copy.urdf", plant::ERS7_URDF);
    let same = simulate(&["--duration", "1", "--urdf", copy.to_str().unwrap()]);
    assert_eq!(
        exact_fitness(&text(&same.stdout)),
        base_fit,
        "the same URDF from a file gives another result"
    );
    let heavy = write(&dir, "ers7_heavy.urdf", &heavier(1.5));
    let out = simulate(&["--duration", "1", "--urdf", heavy.to_str().unwrap()]);
    let fit = exact_fitness(&text(&out.stdout));
    assert!(fit.is_finite() && fit > 0.0, "{fit}");
    assert!(
        (fit - base_fit).abs() > 1e-3,
        "1.5x the mass, same fitness {fit} vs {base_fit}"
    );

    let no_hr_j3 = plant::ERS7_URDF.replace("\"HR_J3\"", "\"HR_knee\"");
    let bad = write(&dir, "no_hr_j3.urdf", &no_hr_j3);
    let never = dir.join("never");
    for cmd in ["simulate", "bench", ""] {
        let mut args: Vec<&str> = if cmd.is_empty() { vec![] } else { vec![cmd] };
        args.extend([
            "--fmu",
            fmu,
            "--engine",
            "tree",
            "--urdf",
            bad.to_str().unwrap(),
            "--out",
            never.to_str().unwrap(),
        ]);
        if cmd == "simulate" || cmd == "bench" {
            args.truncate(args.len() - 2); // no --out
        }
        let err = refused(&args);
        assert!(
            err.contains("HR_J3") && err.contains("no_hr_j3.urdf"),
            "{cmd}: {err}"
        );
    }
    assert!(!never.exists(), "a refused session left a folder");
    let err = refused(&[
        "simulate",
        "--fmu",
        fmu,
        "--urdf",
        dir.join("missing.urdf").to_str().unwrap(),
    ]);
    assert!(
        err.contains("missing.urdf") && err.contains("--urdf"),
        "{err}"
    );
}

#[test]
fn a_session_keeps_its_robot_and_fitness_weights_and_numbers_runs_from_one() {
    let dir = scratch("session");
    let out_dir = dir.join("out");
    let o = out_dir.to_str().unwrap();
    let fmu = cpg_fmu();
    let fmu = fmu.to_str().unwrap();
    let heavy = write(&dir, "heavy.urdf", &heavier(1.2));
    let args = [
        "--fmu",
        fmu,
        "--engine",
        "tree",
        "--population",
        "6",
        "--generations",
        "3",
        "--duration",
        "0.5",
        "--runs",
        "2",
        "--urdf",
        heavy.to_str().unwrap(),
        "--vibration-weight",
        "1",
        "--fall-penalty",
        "0",
        "--out",
        o,
    ];
    let first = ok(&[&args[..], &["--halt-after", "4"]].concat());
    std::fs::remove_file(&heavy).unwrap(); // the session keeps the text: no file needed to resume
    let ck = Checkpoint::load(&out_dir).unwrap();
    let urdf = ck.settings.urdf.as_ref().unwrap();
    assert_eq!(urdf.text, heavier(1.2));
    assert_eq!(ck.settings.fitness.vibration_weight, 1.0);
    assert_eq!(ck.settings.fitness.fall_penalty, 0.0);
    assert_eq!(ck.settings.fitness.wsm_weight, 0.1);
    let err = text(&first.stderr);
    assert!(
        err.contains(&format!("continue with:  {BIN} --resume {o}")),
        "{err}"
    );
    // The resume cannot change them.
    let err = refused(&["--resume", o, "--vibration-weight", "2"]);
    assert!(
        err.contains("keeps the robot, the fitness weights and every other option"),
        "{err}"
    );
    let resumed = ok(&["--resume", o]);

    // Runs are 1 and 2 in the progress lines, generations.csv, best.json and summary.md.
    let progress = format!("{}{}", text(&first.stderr), text(&resumed.stderr));
    for run in ["tournament run 1/2", "tournament run 2/2"] {
        assert!(progress.contains(run), "{run}:\n{progress}");
    }
    assert!(!progress.contains("run 0/"), "{progress}");
    let mut csv = csv::Reader::from_path(out_dir.join("generations.csv")).unwrap();
    let runs: Vec<String> = csv.records().map(|r| r.unwrap()[0].to_string()).collect();
    assert_eq!(runs, ["1", "1", "1", "2", "2", "2"]);
    let best: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("best.json")).unwrap()).unwrap();
    let best_run = best["run"].as_u64().unwrap();
    assert!(best_run == 1 || best_run == 2, "{best}");
    let md = std::fs::read_to_string(out_dir.join("summary.md")).unwrap();
    assert!(md.contains(&format!("(run {best_run})")), "{md}");
    let page = std::fs::read_to_string(out_dir.join("best.html")).unwrap();
    assert!(
        page.contains(&format!(" gait (run {best_run}, seed 0)")),
        "the replay page's header numbers runs from 1"
    );
    assert!(
        md.contains("heavy.urdf") && md.contains("changed from the defaults"),
        "{md}"
    );
    assert!(
        md.contains("= 1 x vibration (g)") && md.contains("plus 0 x (1 + share"),
        "{md}"
    );

    // The progress line: lower is better, best of run, the generation's median, the fallen share.
    let line = progress
        .lines()
        .find(|l| l.starts_with("tournament run 2/2, generation 2/2"))
        .unwrap_or_else(|| panic!("{progress}"));
    for part in [
        "fitness (lower is better): best of run ",
        ", generation median ",
        "| fallen ",
        " elapsed, ",
    ] {
        assert!(line.contains(part), "'{part}' missing from: {line}");
    }
}

#[test]
fn fitness_weights_change_the_fitness_as_the_formula_says() {
    // f = 0.63 vibration + ...: without the vibration term the fitness drops by 0.63 x vibration.
    let full = text(&simulate(&["--duration", "1"]).stdout);
    let none = text(&simulate(&["--duration", "1", "--vibration-weight", "0"]).stdout);
    let vibration = num(value(&full, "vibration"));
    let drop = exact_fitness(&full) - exact_fitness(&none);
    assert!(
        (drop - 0.63 * vibration).abs() < 0.63 * 5e-5 + 1e-12,
        "{drop} vs 0.63 x {vibration}"
    );
}

#[test]
fn trajectory_csv_has_documented_columns_paws_and_abductors() {
    let dir = scratch("csv");
    let path = dir.join("walk.csv");
    simulate(&["--duration", "0.3", "--csv", path.to_str().unwrap()]);
    let content = std::fs::read_to_string(&path).unwrap();
    let comments: Vec<&str> = content.lines().take_while(|l| l.starts_with('#')).collect();
    assert!(comments.len() >= 5, "{content}");
    let mut r = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(&path)
        .unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    // Every column is documented in the comment (by its name or its pattern).
    let doc = comments.join("\n");
    for h in &header {
        let pattern = h
            .replace("FL", "LEG")
            .replace("FR", "LEG")
            .replace("HL", "LEG")
            .replace("HR", "LEG");
        let family = pattern.split('_').next().unwrap();
        assert!(
            doc.contains(h.as_str()) || doc.contains(&pattern) || doc.contains(family),
            "column {h} is not documented"
        );
    }
    for must in [
        "target_abductor_FL",
        "angle_abductor_HR",
        "paw_FL_x",
        "paw_HR_z",
        "com_z",
        "contact_HL",
    ] {
        assert!(
            header.iter().any(|h| h == must),
            "{must} missing: {header:?}"
        );
    }
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 300);
    for row in &rows {
        assert_eq!(row.len(), header.len());
        for leg in ["FL", "FR", "HL", "HR"] {
            let z: f64 = row[col(&format!("paw_{leg}_z"))].parse().unwrap();
            let contact = &row[col(&format!("contact_{leg}"))];
            // The paw sphere (radius 17 mm) touches the ground: its centre is at most 1 mm above 17 mm.
            if contact == "1" {
                assert!((0.0155..=0.0181).contains(&z), "{leg}: z {z}");
            }
            let x: f64 = row[col(&format!("paw_{leg}_x"))].parse().unwrap();
            let fore = leg.starts_with('F');
            // Fore paws ahead of the trunk origin, hind ones behind (hips at +-0.065 m).
            assert!(if fore { x > 0.03 } else { x < -0.03 }, "{leg}: x {x}");
        }
        // Abductors are held at 0 and stay near it; angles are in degrees.
        let ab: f64 = row[col("angle_abductor_FL")].parse().unwrap();
        assert!(ab.abs() < 5.0, "{ab}");
    }
    let knee: f64 = rows[0][col("target_knee_FL")].parse().unwrap();
    assert!((knee - 30.0).abs() < 1.0, "knee target in deg: {knee}");
}

#[test]
fn ctrl_c_saves_and_prints_the_resume_command() {
    let dir = scratch("sigint");
    let out_dir = dir.join("out");
    let o = out_dir.to_str().unwrap();
    let fmu = cpg_fmu();
    let child = Command::new(BIN)
        .args([
            "--fmu",
            fmu.to_str().unwrap(),
            "--engine",
            "tree",
            "--population",
            "10",
            "--generations",
            "200",
            "--duration",
            "1",
            "--out",
            o,
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until a generation is saved, then press Ctrl-C.
    let t0 = Instant::now();
    while !out_dir.join("checkpoint.json").exists() {
        assert!(t0.elapsed() < Duration::from_secs(120), "no checkpoint");
        std::thread::sleep(Duration::from_millis(50));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("Ctrl-C: stopping after the generation"),
        "{err}"
    );
    let ck = Checkpoint::load(&out_dir).unwrap();
    let done = ck.current.first().unwrap().state.completed_generations();
    assert!((1..200).contains(&done), "{done}");
    // What was saved, exactly, and the command that continues.
    assert!(
        err.contains(&format!(
            "interrupted; saved in {o}/checkpoint.json: 0 of 1 run(s) finished; tournament run 1 saved with {done} of 200 generations done"
        )),
        "{err}"
    );
    let resume = format!("continue with:  {BIN} --resume {o}");
    assert!(err.contains(&resume), "{err}");
    // The session clock is in the checkpoint and goes on from there.
    let clock = ck.progress.as_ref().unwrap().elapsed_s;
    assert!(clock > 0.0);
    let again = run(&["--resume", o, "--halt-after", "1"]);
    assert!(again.status.success(), "{}", text(&again.stderr));
    let ck2 = Checkpoint::load(&out_dir).unwrap();
    assert_eq!(
        ck2.current.first().unwrap().state.completed_generations(),
        done + 1
    );
    assert!(ck2.progress.as_ref().unwrap().elapsed_s > clock);
}

#[test]
fn the_binary_runs_from_a_folder_outside_the_checkout() {
    // Copy the binary and the FMU to a fresh temporary folder (not under the checkout or target/) and
    // simulate there: nothing may depend on paths fixed at compile time (the URDF is built in).
    let tmp = tempfile::tempdir().unwrap();
    let checkout = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    assert!(!tmp.path().starts_with(checkout));
    let bin = tmp.path().join("optimizer");
    std::fs::copy(BIN, &bin).unwrap();
    std::fs::copy(cpg_fmu(), tmp.path().join("cpg.fmu")).unwrap();
    let out = Command::new(&bin)
        .current_dir(tmp.path())
        .args([
            "simulate",
            "--fmu",
            "cpg.fmu",
            "--engine",
            "tree",
            "--duration",
            "0.5",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(num(value(&stdout, "velocity")).is_finite(), "{stdout}");
}

#[test]
fn a_second_ctrl_c_stops_at_once_and_keeps_the_saved_checkpoint() {
    let dir = scratch("sigint_twice");
    let out_dir = dir.join("out");
    let o = out_dir.to_str().unwrap();
    let fmu = cpg_fmu();
    // Generations long enough that the second Ctrl-C arrives mid-generation: 24 gaits x 12 s on Rapier,
    // about 25 s here (the tree engine, optimized in dev builds since issue 13, takes 0.2 s a generation).
    let child = Command::new(BIN)
        .args([
            "--fmu",
            fmu.to_str().unwrap(),
            "--engine",
            "rapier",
            "--no-engine-check",
            "--population",
            "24",
            "--generations",
            "50",
            "--duration",
            "12",
            "--out",
            o,
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !out_dir.join("checkpoint.json").exists() {
        assert!(t0.elapsed() < Duration::from_secs(180), "no checkpoint");
        std::thread::sleep(Duration::from_millis(50));
    }
    let saved = Checkpoint::load(&out_dir).unwrap();
    let done = saved.current.first().unwrap().state.completed_generations();
    let int = || {
        let ok = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok);
    };
    int();
    std::thread::sleep(Duration::from_millis(300));
    int();
    let out = child.wait_with_output().unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains("press Ctrl-C again to stop now"), "{err}");
    assert!(
        err.contains(&format!("continue with:  {BIN} --resume {o}")),
        "{err}"
    );
    // The checkpoint on disk is whole and is the one the message describes.
    let ck = Checkpoint::load(&out_dir).unwrap();
    let now = ck.current.first().unwrap().state.completed_generations();
    assert!(now == done || now == done + 1, "{done} -> {now}");
    // The second press stopped it at once (mid-generation), with the same account.
    assert!(
        err.contains(&format!(
            "stopped at once (the generation in progress is lost); saved in {o}/checkpoint.json: 0 of 1 run(s) finished; tournament run 1 saved with {now} of 50 generations done"
        )),
        "{err}"
    );
}
