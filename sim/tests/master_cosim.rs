//! The co-simulation master with our `target/fmu/cpg.fmu` and with the C fixture FMU on the ERS-7 plant:
//! the default gait walks, deg and rad FMUs drive the plant identically, evaluations are deterministic
//! across threads and across reuse of one [`CoSimulation`], and the observer sees every 1 ms step.

mod common;

use std::path::PathBuf;
use std::sync::Arc;

use common::{AngleUnit, CFmuOptions, build_c_fmu};
use sim::fmi::{Fmu, OpenOptions};
use sim::master::{CoSimulation, JOINT_OUTPUTS, MasterConfig, resolve_parameters};
use sim::metrics::GaitMetrics;
use sim::plant::{Plant, PlantConfig};

/// Our packaged CPG FMU; the tests fail with instructions when it has not been built.
fn cpg_fmu() -> Arc<Fmu> {
    let path = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../target/fmu/cpg.fmu"));
    assert!(
        path.is_file(),
        "{} is missing: run `cargo xtask fmu` first (./test.sh does)",
        path.display()
    );
    Fmu::open(&path).unwrap()
}

fn cosim(fmu: &Arc<Fmu>, duration: f64, name: &str) -> CoSimulation {
    let plant = Plant::new(PlantConfig::default()).unwrap();
    let config = MasterConfig {
        duration,
        ..MasterConfig::default()
    };
    CoSimulation::new(fmu, plant, config, name).unwrap()
}

fn params(fmu: &Fmu, values: &[(&str, f64)]) -> Vec<(u32, f64)> {
    let named: Vec<(String, f64)> = values.iter().map(|(n, v)| (n.to_string(), *v)).collect();
    resolve_parameters(fmu.model_description(), &named).unwrap()
}

/// Every number of the metrics as bits (NaN-safe exact comparison), plus the fall.
fn bits(m: &GaitMetrics) -> (Vec<u64>, String) {
    let mut v: Vec<u64> = [
        m.duration,
        m.velocity,
        m.vibration,
        m.wsm_mean,
        m.wsm_min,
        m.static_margin_mean,
        m.static_margin_min,
    ]
    .iter()
    .chain(&m.duty_factor)
    .map(|x| x.to_bits())
    .collect();
    v.push(m.samples as u64);
    let fall = match m.fall {
        Some(f) => format!("{:?} at {:x}", f.reason, f.time.to_bits()),
        None => "none".to_string(),
    };
    (v, fall)
}

fn assert_bit_identical(a: &GaitMetrics, b: &GaitMetrics, what: &str) {
    assert_eq!(bits(a), bits(b), "{what}:\n{a:?}\n{b:?}");
}

/// The hand-tuned default gait (the FMU's start values) walks: issue 4's acceptance numbers.
#[test]
fn default_gait_walks_for_12_s() {
    let fmu = cpg_fmu();
    let mut co = cosim(&fmu, 12.0, "default-gait");
    let t0 = std::time::Instant::now();
    let m = co.evaluate(&[]).unwrap();
    eprintln!("default gait, 12 s in {:?}: {m:?}", t0.elapsed());
    assert!(m.fall.is_none(), "the default gait fell: {m:?}");
    assert!((m.duration - 12.0).abs() < 1e-9, "{m:?}");
    assert_eq!(m.samples, 401, "one sample every 30 ms over 12 s, both ends");
    assert!(m.velocity >= 0.03, "velocity {} m/s < 0.03", m.velocity);
    assert!(m.velocity < 0.2, "velocity {} m/s is not a crawl", m.velocity);
    assert!(m.wsm_mean > 0.0, "mean WSM {} mm", m.wsm_mean);
    for (leg, d) in m.duty_factor.iter().enumerate() {
        assert!(*d > 0.3 && *d <= 1.0, "duty factor of leg {leg}: {d}");
    }
}
