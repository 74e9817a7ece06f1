//! `optimizer simulate --gait / --drive / --turn / --gait-command` (issue 21): the CPG is commanded, and the
//! summary says which gaits it ran, when it switched, the phase lags of the paws and where the robot went.

mod common;

use common::{cpg_fmu, crawl_ssp, run, run_ok, text};

/// Runs `simulate` on the tree engine for `duration` seconds with `extra` arguments: its stdout.
fn simulate(duration: &str, extra: &[&str]) -> String {
    let fmu = cpg_fmu();
    let mut args = vec![
        "simulate",
        "--fmu",
        fmu.to_str().unwrap(),
        "--engine",
        "tree",
        "--duration",
        duration,
    ];
    args.extend(extra);
    text(&run_ok(&args).stdout)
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
