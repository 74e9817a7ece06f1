//! `optimizer simulate --gait / --drive / --turn / --gait-command` (issue 21): the CPG is commanded, and the
//! summary says which gaits it ran, when it switched, the phase lags of the paws and where the robot went.

mod common;

use common::{cpg_fmu, crawl_ssp, run, run_ok, text};

/// Runs `simulate` on the tree engine for `duration` seconds with `extra` arguments: its stdout.
fn simulate(duration: &str, extra: &[&str]) -> String {
    let mut args = vec!["--duration", duration];
    args.extend(extra);
    text(&run_ok(&common::simulate_args(&args)).stdout)
}

/// The text after `key` on the summary line that starts with it (trimmed).
fn line<'a>(stdout: &'a str, key: &str) -> &'a str {
    stdout
        .lines()
        .find_map(|l| l.trim_start().strip_prefix(key))
        .unwrap_or_else(|| panic!("no line '{key}' in:\n{stdout}"))
        .trim()
}

/// The heading in degrees from the summary.
fn heading(stdout: &str) -> f64 {
    line(stdout, "heading")
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn a_commanded_gait_is_the_gait_simulated_and_reported() {
    let plain = simulate("4", &[]);
    assert!(
        !plain.contains("gaits and path"),
        "the default summary is unchanged:\n{plain}"
    );
    let trot = simulate("4", &["--gait", "trot"]);
    assert_eq!(line(&trot, "gaits  "), "trot 0.00-4.00 s", "{trot}");
    assert_eq!(line(&trot, "transitions"), "none");
    assert_ne!(
        line(&trot, "exact"),
        line(&plain, "exact"),
        "--gait trot simulated the crawl"
    );
    // By number, the same gait.
    let by_number = simulate("4", &["--gait", "2"]);
    assert_eq!(line(&by_number, "exact"), line(&trot, "exact"));
    // The walk named is the default crawl, bit for bit.
    let walk = simulate("4", &["--gait", "walk"]);
    assert_eq!(line(&walk, "exact"), line(&plain, "exact"));
    // FR half a stride behind FL, in the trot as in the walk.
    let fr: f64 = line(&trot, "phase lags")[3..8].parse().unwrap();
    assert!((0.4..0.6).contains(&fr), "{trot}");
}

#[test]
fn a_drive_step_switches_walk_to_trot_and_says_when() {
    let out = simulate("6", &["--drive", "0.2:0.8@3"]);
    assert_eq!(line(&out, "gaits  "), "walk 0.00-3.00 s, trot 3.00-6.00 s");
    assert_eq!(line(&out, "transitions"), "3.00 s walk -> trot");
    // A gait command does the same without the drive.
    let cmd = simulate("6", &["--gait-command", "0=0,2=2"]);
    assert_eq!(line(&cmd, "transitions"), "2.00 s walk -> trot", "{cmd}");
}

#[test]
fn a_turn_command_curves_the_path_its_way() {
    let left = simulate("12", &["--turn", "1"]);
    let right = simulate("12", &["--turn", "-1"]);
    assert!(heading(&left) > 20.0, "{left}");
    assert!(heading(&right) < -20.0, "{right}");
    assert!(
        line(&left, "turning radius").contains("to the left"),
        "{left}"
    );
    assert!(
        line(&right, "turning radius").contains("to the right"),
        "{right}"
    );
    let straight = simulate("12", &["--turn", "0"]);
    assert!(heading(&straight).abs() < 2.0, "{straight}");
}

#[test]
fn commands_that_cannot_be_simulated_are_refused_with_what_to_do() {
    let fmu = cpg_fmu();
    let fmu = fmu.to_str().unwrap();
    let ssp = crawl_ssp();
    for (args, words) in [
        (vec!["--fmu", fmu, "--gait", "gallop"], "walk (1), trot (2)"),
        (
            vec!["--fmu", fmu, "--drive", "1.5"],
            "outside the range [0, 1]",
        ),
        (vec!["--fmu", fmu, "--drive", "0.2:0.8@x"], "not a number"),
        (
            vec!["--fmu", fmu, "--gait-command", "0=0,1=2.5"],
            "whole number",
        ),
        (
            vec!["--fmu", fmu, "--turn", "0.5", "--isolate"],
            "without --isolate",
        ),
        (
            vec!["--ssp", ssp.to_str().unwrap(), "--gait", "trot"],
            "--set COMPONENT.gait",
        ),
    ] {
        let mut all = vec!["simulate", "--duration", "0.1"];
        all.extend(&args);
        let out = run(&all);
        let err = text(&out.stderr);
        assert!(!out.status.success(), "{args:?} ran");
        assert!(err.contains(words), "{args:?}: {err}");
    }
}

/// The JSON file `name` of a session folder.
fn json(dir: &std::path::Path, name: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join(name)).unwrap()).unwrap()
}

/// A small session (4 x 3 generations of 2 s, seed gait, tree engine) into `dir` with `extra` options,
/// halted after one generation and resumed to its end, as `--resume` must keep the options.
fn small_session(dir: &std::path::Path, extra: &[&str]) {
    let fmu = cpg_fmu();
    let d = dir.to_str().unwrap();
    let mut args = vec![
        "--fmu",
        fmu.to_str().unwrap(),
        "--engine",
        "tree",
        "--population",
        "4",
        "--generations",
        "3",
        "--duration",
        "2",
        "--seed-gait",
        "--no-engine-check",
        "--threads",
        "1",
        "--out",
        d,
        "--halt-after",
        "1",
    ];
    args.extend(extra);
    run_ok(&args);
    run_ok(&["--resume", d]);
    assert!(
        dir.join("best.json").is_file(),
        "the resumed session finished"
    );
}

#[test]
fn the_optimizer_tunes_the_gait_it_is_given_to_the_speed_asked() {
    let trot = common::scratch("cli_gaits", "trot");
    small_session(&trot, &["--gait", "trot", "--target-speed", "0.1"]);
    let walk = common::scratch("cli_gaits", "walk");
    small_session(&walk, &["--gait", "walk", "--target-speed", "0.1"]);
    let ck = json(&trot, "checkpoint.json");
    assert_eq!(ck["settings"]["gait"]["name"], "trot");
    assert_eq!(ck["settings"]["fitness"]["target_speed"]["speed"], 0.1);
    let best = json(&trot, "best.json");
    assert_eq!(best["gait"]["value"], 2);
    let summary = std::fs::read_to_string(trot.join("summary.md")).unwrap();
    assert!(summary.contains("gait trot (--gait)"), "{summary}");
    assert!(summary.contains("1 x |v - 0.1 m/s| / 0.1 m/s"), "{summary}");
    // The fitness is the target's: vibration and stability terms as the paper's, the speed error instead of
    // the velocity term.
    let m = &best["metrics"];
    let f = |k: &str| m[k].as_f64().unwrap();
    let expected =
        0.63 * f("vibration") + (f("velocity") - 0.1).abs() / 0.1 + 0.1 * (-f("wsm") / 25.0).exp();
    assert!(
        (best["fitness"].as_f64().unwrap() - expected).abs() < 1e-12,
        "{best}"
    );
    // The trot is what was simulated: another gait, other metrics from the same seed.
    assert_ne!(best["metrics"], json(&walk, "best.json")["metrics"]);
    // The same gait in the worker processes of --isolate (they get it with the evaluation settings).
    let isolated = common::scratch("cli_gaits", "trot-isolated");
    small_session(
        &isolated,
        &["--gait", "trot", "--target-speed", "0.1", "--isolate"],
    );
    assert_eq!(json(&isolated, "best.json")["metrics"], best["metrics"]);
    // best.json and best.fmu both reproduce it.
    let params = trot.join("best.json");
    let again = simulate(
        "2",
        &[
            "--params",
            params.to_str().unwrap(),
            "--target-speed",
            "0.1",
        ],
    );
    assert!(
        line(&again, "fitness, lower is better")
            .contains(&format!("{:?}", best["fitness"].as_f64().unwrap())),
        "{again}"
    );
    assert_eq!(line(&again, "gaits  "), "trot 0.00-2.00 s");
    let best_fmu = trot.join("best.fmu");
    let from_fmu = text(
        &run_ok(&[
            "simulate",
            "--fmu",
            best_fmu.to_str().unwrap(),
            "--engine",
            "tree",
            "--duration",
            "2",
        ])
        .stdout,
    );
    assert_eq!(line(&from_fmu, "exact"), line(&again, "exact"));
}

#[test]
fn gait_options_that_do_not_apply_are_refused() {
    let fmu = cpg_fmu();
    let fmu = fmu.to_str().unwrap();
    let dir = common::scratch("cli_gaits", "refused");
    let d = dir.to_str().unwrap();
    for (args, words) in [
        (
            vec!["--fmu", fmu, "--gait", "gallop", "--out", d],
            "trot (2)",
        ),
        (
            vec!["--fmu", fmu, "--target-speed", "0", "--out", d],
            "--target-speed 0",
        ),
        (
            vec!["--fmu", fmu, "--target-speed-weight", "2", "--out", d],
            "--target-speed",
        ),
    ] {
        let out = run(&args);
        assert!(!out.status.success(), "{args:?} ran");
        let err = text(&out.stderr);
        assert!(err.contains(words), "{args:?}: {err}");
    }
    let trot = common::scratch("cli_gaits", "resume-refused");
    small_session(&trot, &["--gait", "trot"]);
    let out = run(&["--resume", trot.to_str().unwrap(), "--gait", "walk"]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("--gait"),
        "{}",
        text(&out.stderr)
    );
}
