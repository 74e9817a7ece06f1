//! The `optimizer` binary on bad input: each case exits non-zero with a clear `error:` message on stderr
//! naming the problem, and never panics.

use std::path::{Path, PathBuf};
use std::process::Command;

use fmi_import::Fmu;

mod common;
use common::cpg_fmu;

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir_in(env!("CARGO_TARGET_TMPDIR")).unwrap()
}

/// Runs the optimizer, asserts it failed cleanly with exit code `code`, and returns its stderr.
fn fails(args: &[&str], code: i32) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_optimizer"))
        .args(args)
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(
        out.status.code(),
        Some(code),
        "optimizer {args:?}: exit status {}, stderr:\n{stderr}",
        out.status
    );
    assert!(
        !stderr.contains("panicked"),
        "optimizer {args:?} panicked:\n{stderr}"
    );
    // An error line (simulate names its plant first; clap adds usage after it).
    assert!(
        stderr.lines().any(|l| l.starts_with("error: ")),
        "optimizer {args:?}:\n{stderr}"
    );
    stderr
}

fn assert_mentions(stderr: &str, words: &[&str]) {
    for w in words {
        assert!(stderr.contains(w), "'{w}' missing from:\n{stderr}");
    }
}

fn crc32(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in data {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// Writes a zip archive of `entries` (stored, no compression).
fn write_stored_zip(path: &Path, entries: &[(String, Vec<u8>)]) {
    let mut out: Vec<u8> = vec![];
    let mut central: Vec<u8> = vec![];
    let u16le = |v: &mut Vec<u8>, x: u16| v.extend_from_slice(&x.to_le_bytes());
    let u32le = |v: &mut Vec<u8>, x: u32| v.extend_from_slice(&x.to_le_bytes());
    for (name, data) in entries {
        let (crc, size, offset) = (crc32(data), data.len() as u32, out.len() as u32);
        u32le(&mut out, 0x0403_4b50);
        for x in [20, 0, 0, 0, 0x21] {
            u16le(&mut out, x); // version, flags, stored, time, date 1980-01-01
        }
        for x in [crc, size, size] {
            u32le(&mut out, x);
        }
        u16le(&mut out, name.len() as u16);
        u16le(&mut out, 0);
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(data);

        u32le(&mut central, 0x0201_4b50);
        for x in [20, 20, 0, 0, 0, 0x21] {
            u16le(&mut central, x);
        }
        for x in [crc, size, size] {
            u32le(&mut central, x);
        }
        for x in [name.len() as u16, 0, 0, 0, 0] {
            u16le(&mut central, x); // name, extra, comment, disk, internal attributes
        }
        u32le(&mut central, 0);
        u32le(&mut central, offset);
        central.extend_from_slice(name.as_bytes());
    }
    let (cd_offset, cd_size) = (out.len() as u32, central.len() as u32);
    out.extend_from_slice(&central);
    u32le(&mut out, 0x0605_4b50);
    for x in [0, 0, entries.len() as u16, entries.len() as u16] {
        u16le(&mut out, x);
    }
    u32le(&mut out, cd_size);
    u32le(&mut out, cd_offset);
    u16le(&mut out, 0);
    std::fs::write(path, out).unwrap();
}

fn files_under(root: &Path, dir: &Path, out: &mut Vec<(String, Vec<u8>)>) {
    let mut items: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    items.sort();
    for p in items {
        if p.is_dir() {
            files_under(root, &p, out);
        } else {
            let rel = p
                .strip_prefix(root)
                .unwrap()
                .to_str()
                .unwrap()
                .replace('\\', "/");
            out.push((rel, std::fs::read(&p).unwrap()));
        }
    }
}

/// A copy of cpg.fmu whose parameter `muFL` is called `muFL_renamed`.
fn fmu_without_mufl(dir: &Path) -> PathBuf {
    let src = Fmu::open(cpg_fmu()).unwrap();
    let mut entries = vec![];
    files_under(src.extracted_dir(), src.extracted_dir(), &mut entries);
    let md = entries
        .iter_mut()
        .find(|(n, _)| n == "modelDescription.xml")
        .expect("cpg.fmu has a modelDescription.xml");
    let xml = String::from_utf8(md.1.clone()).unwrap();
    assert_eq!(xml.matches("name=\"muFL\"").count(), 1);
    md.1 = xml
        .replace("name=\"muFL\"", "name=\"muFL_renamed\"")
        .into_bytes();
    let path = dir.join("renamed.fmu");
    write_stored_zip(&path, &entries);
    // The copy is a loadable FMU: only the parameter is missing.
    let copy = Fmu::open(&path).expect("the renamed copy opens");
    assert!(copy.model_description().variable("muFL").is_none());
    assert!(copy.model_description().variable("muFL_renamed").is_some());
    path
}

#[test]
fn missing_fmu_file() {
    let t = tmp();
    let out = t.path().join("session");
    let missing = t.path().join("no_such.fmu");
    let e = fails(
        &[
            "--fmu",
            missing.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        1,
    );
    assert_mentions(
        &e,
        &[
            missing.to_str().unwrap(),
            "does not exist",
            "cargo xtask fmu",
        ],
    );
    assert!(!out.exists(), "a failed start left an output folder");
    let e = fails(&["simulate", "--fmu", missing.to_str().unwrap()], 1);
    assert_mentions(&e, &[missing.to_str().unwrap(), "does not exist"]);
}

#[test]
fn file_that_is_not_an_fmu() {
    let t = tmp();
    let junk = t.path().join("junk.fmu");
    std::fs::write(&junk, "not a zip").unwrap();
    let e = fails(
        &[
            "--fmu",
            junk.to_str().unwrap(),
            "--out",
            t.path().join("s").to_str().unwrap(),
        ],
        1,
    );
    assert_mentions(&e, &[junk.to_str().unwrap(), "not a zip"]);
}

#[test]
fn fmu_without_the_cpg_parameters() {
    let t = tmp();
    let fmu = fmu_without_mufl(t.path());
    let out = t.path().join("session");
    let e = fails(
        &[
            "--fmu",
            fmu.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        1,
    );
    assert_mentions(
        &e,
        &[
            "renamed.fmu",
            "not a CPG FMU",
            "lacks the parameter(s) muFL ",
        ],
    );
    // Only the missing one is named as missing.
    let lacks = e.split("lacks the parameter(s)").nth(1).unwrap();
    let lacks = lacks.split('(').next().unwrap();
    assert_eq!(lacks.trim(), "muFL", "{e}");
    assert!(!out.exists(), "a failed start left an output folder");
    let e = fails(&["simulate", "--fmu", fmu.to_str().unwrap()], 1);
    assert_mentions(&e, &["not a CPG FMU", "muFL"]);
}

#[test]
fn unknown_method() {
    let fmu = cpg_fmu();
    let e = fails(&["--fmu", fmu.to_str().unwrap(), "--method", "foo"], 2);
    assert_mentions(&e, &["'foo'", "--method", "tournament", "repair", "both"]);
}

#[test]
fn population_under_two() {
    let fmu = cpg_fmu();
    let t = tmp();
    let out = t.path().join("session");
    for pop in ["1", "0"] {
        let e = fails(
            &[
                "--fmu",
                fmu.to_str().unwrap(),
                "--population",
                pop,
                "--out",
                out.to_str().unwrap(),
            ],
            1,
        );
        assert_mentions(
            &e,
            &["population", &format!("{pop} is too small"), "at least 2"],
        );
    }
    assert!(!out.exists());
}

#[test]
fn simulate_unknown_parameter_lists_the_valid_ones() {
    let fmu = cpg_fmu();
    let e = fails(
        &[
            "simulate",
            "--fmu",
            fmu.to_str().unwrap(),
            "--set",
            "foo=1",
            "--duration",
            "0.1",
        ],
        1,
    );
    assert_mentions(&e, &["'foo'", "valid parameters"]);
    for p in gaitopt::gait::PARAMETERS {
        assert!(e.contains(&format!("{p} [")), "{p} not listed in:\n{e}");
    }
}

#[test]
fn simulate_value_out_of_range() {
    let fmu = cpg_fmu();
    let src = Fmu::open(&fmu).unwrap();
    let var = src.model_description().variable("muFL").unwrap();
    let (min, max) = (var.min.unwrap(), var.max.unwrap());
    assert!(max < 5000.0);
    let e = fails(
        &[
            "simulate",
            "--fmu",
            fmu.to_str().unwrap(),
            "--set",
            "muFL=5000",
            "--duration",
            "0.1",
        ],
        1,
    );
    assert_mentions(&e, &["muFL = 5000", "outside", &format!("[{min}, {max}]")]);
    let e = fails(
        &["simulate", "--fmu", fmu.to_str().unwrap(), "--set", "muFL"],
        1,
    );
    assert_mentions(&e, &["'muFL' is not NAME=VALUE"]);
    // Issue 25: NaN is a number to Rust's parser, not to a parameter.
    for v in ["muFL=NaN", "muFL=inf"] {
        let e = fails(&["simulate", "--fmu", fmu.to_str().unwrap(), "--set", v], 1);
        assert_mentions(&e, &[&format!("'{v}'"), "is not a finite number"]);
    }
}

#[test]
fn resume_of_a_folder_without_checkpoint() {
    let t = tmp();
    let d = t.path().to_str().unwrap();
    let e = fails(&["--resume", d], 1);
    assert_mentions(
        &e,
        &[
            &format!("{d}/checkpoint.json"),
            "--resume needs the output folder",
        ],
    );
    let missing = t.path().join("nothing_here");
    let e = fails(&["--resume", missing.to_str().unwrap()], 1);
    assert_mentions(&e, &["nothing_here/checkpoint.json"]);
    std::fs::write(t.path().join("checkpoint.json"), "{\"version\": 1}").unwrap();
    let e = fails(&["--resume", d], 1);
    assert_mentions(
        &e,
        &["checkpoint.json", "is not a checkpoint of this optimizer"],
    );
}

#[test]
fn out_onto_an_existing_session() {
    let fmu = cpg_fmu();
    let t = tmp();
    let d = t.path().join("session");
    let args = [
        "--fmu",
        fmu.to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
        "--method",
        "tournament",
        "--population",
        "4",
        "--generations",
        "2",
        "--duration",
        "0.2",
        "--halt-after",
        "1",
    ];
    let out = Command::new(env!("CARGO_BIN_EXE_optimizer"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let before =
        std::fs::read(d.join("checkpoint.json")).expect("the halted run left a checkpoint");
    let mut again = args.to_vec();
    again.truncate(again.len() - 2);
    let e = fails(&again, 1);
    assert_mentions(
        &e,
        &[
            d.to_str().unwrap(),
            "already holds a session",
            &format!("--resume {}", d.display()),
        ],
    );
    assert_eq!(
        std::fs::read(d.join("checkpoint.json")).unwrap(),
        before,
        "the session was touched"
    );
}

/// `--mpi` on a build without the `mpi` feature says how to get one, and nothing runs.
#[cfg(not(feature = "mpi"))]
#[test]
fn mpi_flag_on_a_build_without_mpi_says_how_to_build_one() {
    let fmu = cpg_fmu();
    let t = tmp();
    let out = t.path().join("session");
    let e = fails(
        &[
            "--fmu",
            fmu.to_str().unwrap(),
            "--mpi",
            "--out",
            out.to_str().unwrap(),
        ],
        1,
    );
    assert_mentions(
        &e,
        &[
            "built without MPI",
            "--features mpi",
            "libopenmpi-dev openmpi-bin",
            "mpirun -n N",
            "drop --mpi",
        ],
    );
    assert!(!out.exists(), "a session was started");
}

/// Options that only make sense with `--mpi`, and `--parallel-runs 0`, are refused.
#[test]
fn mpi_options_without_mpi_and_zero_parallel_runs() {
    let fmu = cpg_fmu();
    let fmu = fmu.to_str().unwrap();
    let e = fails(&["--fmu", fmu, "--mpi-root-threads", "2"], 2);
    assert_mentions(&e, &["--mpi-root-threads", "--mpi"]);
    let e = fails(&["--fmu", fmu, "--parallel-runs", "0"], 1);
    assert_mentions(&e, &["--parallel-runs must be at least 1"]);
}

#[test]
fn replay_of_a_folder_that_is_not_a_session() {
    let d = tmp();
    let missing = d.path().join("nope");
    let e = fails(&["replay", missing.to_str().unwrap()], 1);
    assert_mentions(&e, &["is not a folder", "results folder"]);
    // A folder without checkpoint.json nor best.json says which files it needs.
    let e = fails(&["replay", d.path().to_str().unwrap()], 1);
    assert_mentions(&e, &["best.json", "checkpoint.json"]);
}

#[test]
fn simulate_replay_into_a_missing_folder() {
    let fmu = cpg_fmu();
    let d = tmp();
    let page = d.path().join("no/such/dir/page.html");
    let e = fails(
        &[
            "simulate",
            "--fmu",
            fmu.to_str().unwrap(),
            "--engine",
            "tree",
            "--duration",
            "0.2",
            "--replay",
            page.to_str().unwrap(),
        ],
        1,
    );
    assert_mentions(&e, &["page.html", "folder does not exist"]);
}

/// Issue 25: session files, best.json and generations.csv with values no session writes (a NaN, a null
/// parameter, a negative duration) are refused with the file and the field named.
#[test]
fn session_files_with_values_no_session_writes() {
    let fmu = cpg_fmu();
    let fmu = fmu.to_str().unwrap();
    let d = tmp();
    let best = d.path().join("best.json");
    let best_text = r#"{"method": "repair", "run": 1, "seed": 0, "fitness": 0.2,
        "parameters": {"muFL": null}, "fmu": "cpg.fmu", "engine": "tree",
        "metrics": {"velocity": 0.05, "vibration": 0.3, "wsm": 40.0, "static_margin": 2.0,
                    "fitness": 0.2, "fell": false}}"#;
    std::fs::write(&best, best_text).unwrap();
    let e = fails(
        &["simulate", "--fmu", fmu, "--params", best.to_str().unwrap()],
        1,
    );
    assert_mentions(
        &e,
        &[
            "best.json",
            "field parameters.muFL: null is not a finite number",
        ],
    );

    // A results folder without a checkpoint: replay reads generations.csv, whose NaN is refused.
    std::fs::write(&best, best_text.replace("null", "900")).unwrap();
    std::fs::write(
        d.path().join("summary.md"),
        "FMU `cpg.fmu`; 12 s evaluations\n",
    )
    .unwrap();
    std::fs::write(
        d.path().join("generations.csv"),
        "run,method,generation,best,mean,worst,feasible_share,simulations,wall_time_s\n\
         1,repair,0,NaN,0.3,0.4,1,4,0.1\n",
    )
    .unwrap();
    let e = fails(&["replay", d.path().to_str().unwrap()], 1);
    assert_mentions(&e, &["generations.csv line 2", "best is NaN"]);

    // A checkpoint whose duration no session can have.
    let s = d.path().join("session");
    std::fs::create_dir(&s).unwrap();
    std::fs::write(
        s.join("checkpoint.json"),
        r#"{"version": 2, "settings": {"duration": -1}}"#,
    )
    .unwrap();
    let e = fails(&["--resume", s.to_str().unwrap()], 1);
    assert_mentions(&e, &["checkpoint.json", "field settings"]);
}
