//! What `--isolate` costs per evaluation: the same chromosomes evaluated in-process and in an isolated
//! worker process (one thread, the tree engine), for a very short evaluation (where the pipe round trip
//! dominates) and the optimizer's 12 s one. Also the one-time cost of starting the pool (worker start-up
//! and the calibration run). `cargo bench -p optimizer --bench isolate_overhead` (needs target/fmu/cpg.fmu).

use std::path::{Path, PathBuf};
use std::time::Instant;

use cosim::MasterConfig;
use gaitopt::evaluate::{CoSimEvaluator, EvalSetup, GaitEvaluator, IsolatedEvaluator};
use plant::{Engine, PlantConfig};

fn main() {
    let fmu = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/fmu/cpg.fmu");
    assert!(
        fmu.is_file(),
        "{} is missing: run cargo xtask fmu",
        fmu.display()
    );
    let plant = PlantConfig {
        engine: Engine::Tree,
        ..PlantConfig::default()
    };
    println!("--isolate overhead, cpg.fmu on the tree engine, 1 thread");
    for (duration, n) in [(0.01, 400), (12.0, 8)] {
        let master = MasterConfig {
            duration,
            ..MasterConfig::default()
        };
        // What `--isolate` starts: the optimizer's hidden worker subcommand with these settings.
        let worker = EvalSetup {
            isolate: true,
            ..EvalSetup::new(fmu.clone(), duration, Engine::Tree)
        }
        .worker_command(PathBuf::from(env!("CARGO_BIN_EXE_optimizer")))
        .unwrap();
        let inproc = CoSimEvaluator::new(&fmu, plant.clone(), master, 1).unwrap();
        let t0 = Instant::now();
        let iso = IsolatedEvaluator::new(&fmu, master, 1, worker).unwrap();
        let start = t0.elapsed().as_secs_f64();
        let xs: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                vec![
                    200.0 + (i % 300) as f64 * 10.0,
                    -5.0,
                    225.0,
                    5.0,
                    6.0,
                    30.0,
                    30.0,
                ]
            })
            .collect();
        // Warm up both, then alternate rounds so that load on the machine hits both alike.
        iso.simulate(&xs[0]).unwrap();
        inproc.simulate(&xs[0]).unwrap();
        let (mut t_in, mut t_iso) = (0.0, 0.0);
        for _ in 0..3 {
            let t = Instant::now();
            for x in &xs {
                inproc.simulate(x).unwrap();
            }
            t_in += t.elapsed().as_secs_f64();
            let t = Instant::now();
            for x in &xs {
                iso.simulate(x).unwrap();
            }
            t_iso += t.elapsed().as_secs_f64();
        }
        let k = 3.0 * n as f64;
        println!(
            "  {duration:>5} s evaluations: in-process {:.3} ms, isolated {:.3} ms, overhead {:+.3} ms per \
             evaluation ({:+.1} %); pool start (worker + calibration run) {:.0} ms",
            1e3 * t_in / k,
            1e3 * t_iso / k,
            1e3 * (t_iso - t_in) / k,
            100.0 * (t_iso - t_in) / t_in,
            1e3 * start
        );
    }
}
