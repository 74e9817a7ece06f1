//! Helpers shared by the optimizer's CLI tests: the built FMUs, scratch folders, running the binary, and
//! reading a session's result files.
// Each test crate compiles this module and uses only some of it.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A file `cargo xtask fmu` writes to target/fmu (test.sh builds them first).
fn built(name: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../target/fmu")
        .join(name);
    assert!(
        p.is_file(),
        "{} is missing: run cargo xtask fmu",
        p.display()
    );
    p
}

/// The CPG FMU.
pub fn cpg_fmu() -> PathBuf {
    built("cpg.fmu")
}

/// The crawl system (cpg.fmu wired to ers7.fmu).
pub fn crawl_ssp() -> PathBuf {
    built("crawl.ssp")
}

/// `CARGO_TARGET_TMPDIR/group/name`, without its contents of an earlier test run; its parent exists, the
/// folder itself does not (a session's `--out` must not exist yet).
pub fn scratch(group: &str, name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(group)
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.parent().unwrap()).unwrap();
    d
}

/// Output bytes as text.
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Runs the optimizer binary with `args`.
pub fn run<S: AsRef<OsStr>>(args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_optimizer"))
        .args(args)
        .output()
        .expect("running the optimizer binary")
}

/// `out`, after asserting that `what` succeeded (its stderr in the message if not).
pub fn succeeded(out: Output, what: &str) -> Output {
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{}",
        out.status,
        text(&out.stderr)
    );
    out
}

/// The arguments of `simulate` of the CPG FMU on the tree engine, followed by `extra`.
pub fn simulate_args(extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = ["simulate", "--fmu"].map(String::from).to_vec();
    args.push(cpg_fmu().display().to_string());
    args.extend(["--engine", "tree"].map(String::from));
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

/// Runs the optimizer binary and asserts success.
pub fn run_ok<S: AsRef<OsStr> + std::fmt::Debug>(args: &[S]) -> Output {
    succeeded(run(args), &format!("optimizer {args:?}"))
}

/// The columns of `generations.csv`.
pub const GENERATIONS_HEADER: [&str; 9] = [
    "run",
    "method",
    "generation",
    "best",
    "mean",
    "worst",
    "feasible_share",
    "simulations",
    "wall_time_s",
];

/// A CSV file as (header, rows).
pub fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| rec.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

/// A session's `generations.csv` without the wall_time_s column (the one value that is not reproducible).
pub fn csv_without_wall_time(dir: &Path) -> Vec<Vec<String>> {
    let (header, rows) = read_csv(&dir.join("generations.csv"));
    assert_eq!(header, GENERATIONS_HEADER, "generations.csv header");
    rows.into_iter()
        .map(|mut r| {
            assert_eq!(r.len(), 9, "row {r:?}");
            r.remove(8);
            r
        })
        .collect()
}

/// A JSON file.
pub fn read_json(path: &Path) -> serde_json::Value {
    let s = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&s).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}
