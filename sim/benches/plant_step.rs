//! Plant step benchmark: microseconds per 1 ms step and real-time factor, standing and crawling,
//! for several solver iteration counts. Run with `cargo bench -p sim --bench plant_step`.
//! Prints one line per case; the default configuration is marked.

#![allow(clippy::needless_range_loop)]

use std::time::Instant;

use sim::plant::{JointTargets, Plant, PlantConfig};

#[path = "../tests/support/crawl.rs"]
mod crawl;
use crawl::{KNEE, crawl};

/// Simulates `secs` seconds and returns (us per step, final trunk height, final x).
fn run(p: &mut Plant, secs: f64, walk: bool) -> (f64, f64, f64) {
    p.reset();
    let steps = (secs / p.config().dt).round() as usize;
    let mut t = JointTargets::standing(KNEE);
    let start = Instant::now();
    for _ in 0..steps {
        if walk {
            crawl(p.time(), &mut t);
            p.set_targets(&t).expect("finite targets");
        }
        p.step().expect("no divergence");
    }
    let el = start.elapsed().as_secs_f64();
    let s = p.sense();
    (
        el / steps as f64 * 1e6,
        s.trunk_position[2],
        s.trunk_position[0],
    )
}

fn main() {
    let def = PlantConfig::default();
    let secs = 12.0;
    println!("plant_step: {secs} s simulated per case, dt = 1 ms, best of 2 runs after a warm-up");
    // (solver iterations, PGS iterations, rigid abductors, per-leg multibodies)
    let cases = [
        (
            def.solver_iterations,
            def.pgs_iterations,
            def.rigid_abductors,
            def.per_leg_multibodies,
        ),
        (1, 2, false, true),
        (1, 4, false, true),
        (1, 2, true, true),
        (1, 2, false, false),
        (1, 2, true, false),
    ];
    // PLANT_STEP_CASE=i runs only case i (for profiling).
    let only: Option<usize> = std::env::var("PLANT_STEP_CASE")
        .ok()
        .and_then(|v| v.parse().ok());
    for (i, (iters, pgs, rigid, per_leg)) in cases.into_iter().enumerate() {
        if only.is_some_and(|o| o != i) {
            continue;
        }
        let cfg = PlantConfig {
            solver_iterations: iters,
            pgs_iterations: pgs,
            rigid_abductors: rigid,
            per_leg_multibodies: per_leg,
            ..Default::default()
        };
        let mut p = Plant::new(cfg).expect("plant builds");
        for (name, walk) in [("standing", false), ("crawl", true)] {
            let _ = run(&mut p, 1.0, walk);
            let a = run(&mut p, secs, walk);
            let b = run(&mut p, secs, walk);
            let best = if a.0 < b.0 { a } else { b };
            println!(
                "solver {iters} pgs {pgs} rigid_abductors {rigid:5} per_leg {per_leg:5}{} {name:9}: {:7.1} us/step  real-time factor {:6.1}  (final z {:.4} m, x {:+.4} m)",
                if i == 0 { " (default)" } else { "          " },
                best.0,
                1000.0 / best.0,
                best.1,
                best.2
            );
        }
    }
}
