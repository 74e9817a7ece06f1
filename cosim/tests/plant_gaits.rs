//! The gait family on the plant (issue 21's plant checks): seeded random drive profiles that cross the walk/trot
//! threshold, and the turn command against its calibration, on both engines.

use std::sync::Arc;

use cosim::{CoSimulation, InputSchedule, MasterConfig, Profile};
use fmi_import::Fmu;
use plant::{Engine, Plant, PlantConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn cosim(engine: Engine, duration: f64) -> CoSimulation {
    let fmu: Arc<Fmu> = Fmu::open(test_support::cpg_fmu_path()).unwrap();
    let plant = Plant::new(PlantConfig {
        engine,
        ..PlantConfig::default()
    })
    .unwrap();
    let config = MasterConfig {
        duration,
        ..MasterConfig::default()
    };
    CoSimulation::new(&fmu, plant, config, "plant-gaits").unwrap()
}

/// A drive profile that starts in the walk (below 0.35), rises through the walk-to-trot threshold (0.5) to 0.55-0.95
/// by a ramp of 0-3 s (0: a step) somewhere in the first half, and in half of the profiles falls back below the
/// trot-to-walk threshold (0.4) later on.
fn random_drive(rng: &mut ChaCha8Rng, duration: f64) -> Profile {
    let low = rng.random_range(0.0..0.35);
    let high = rng.random_range(0.55..0.95);
    let up = rng.random_range(1.0..duration / 2.0);
    let ramp = if rng.random_bool(0.3) {
        0.0
    } else {
        rng.random_range(0.2..3.0)
    };
    let mut points = vec![(up, low), (up + ramp, high)];
    if rng.random_bool(0.5) {
        let down = rng.random_range(up + ramp + 1.0..duration - 1.0);
        let back = rng.random_range(0.0..0.35);
        points.push((down, high));
        points.push((down + rng.random_range(0.0..1.0), back));
    }
    Profile::from_points(points).unwrap()
}

fn no_fall_over_random_drive_profiles(engine: Engine, n: usize) {
    let duration = 10.0;
    let mut c = cosim(engine, duration);
    let mut rng = ChaCha8Rng::seed_from_u64(2121);
    let mut slowest: f64 = f64::INFINITY;
    for k in 0..n {
        let drive = random_drive(&mut rng, duration);
        c.set_schedule(&InputSchedule::new().with("drive", drive.clone()))
            .unwrap();
        let m = c.evaluate(&[]).unwrap();
        assert!(
            m.fall.is_none(),
            "{engine:?} profile {k} ({:?}): fell, {m:?}",
            drive.points()
        );
        slowest = slowest.min(m.velocity);
    }
    eprintln!(
        "{engine:?}: {n} random drive profiles, no fall; slowest mean velocity {slowest:.4} m/s"
    );
}

#[test]
fn fifty_random_drive_profiles_across_the_walk_trot_threshold_and_no_fall_tree() {
    no_fall_over_random_drive_profiles(Engine::Tree, 50);
}

/// On Rapier (ten times slower) the suite runs the first 10 of the 50 profiles;
/// `GAITFMU_RAPIER_PROFILES=50 cargo test -p cosim --test plant_gaits` runs them all (no fall in 50 on
/// 2026-12-22, 150 s on the loaded 2-core machine).
#[test]
fn random_drive_profiles_across_the_walk_trot_threshold_and_no_fall_rapier() {
    let n = std::env::var("GAITFMU_RAPIER_PROFILES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10);
    no_fall_over_random_drive_profiles(Engine::Rapier, n);
}

/// The path's curvature (1/m) of the default crawl turning at `turn` for 12 s.
fn curvature(c: &mut CoSimulation, turn: f64) -> f64 {
    c.set_schedule(&InputSchedule::new().with("turn", Profile::constant(turn).unwrap()))
        .unwrap();
    let m = c.evaluate(&[]).unwrap();
    assert!(m.fall.is_none(), "turn {turn}: {m:?}");
    c.path_metrics().curvature
}

/// The turn command's calibration on one engine: the curvature measured at turn 0.5 and 1 (and -0.5, -1)
/// predicts, by linear interpolation, the radius of a turn of 0.75 (and -0.75): the measured radius is within
/// 20 % of the prediction.
fn turn_follows_its_calibration(engine: Engine) {
    let mut c = cosim(engine, 12.0);
    for side in [1.0, -1.0] {
        let (half, full) = (curvature(&mut c, 0.5 * side), curvature(&mut c, side));
        let predicted = 1.0 / (0.5 * (half + full)).abs();
        let measured = 1.0 / curvature(&mut c, 0.75 * side).abs();
        let off = measured / predicted - 1.0;
        eprintln!(
            "{engine:?}: curvature {half:.3} at turn {:.1}, {full:.3} at {side:.0}; turn {:.2}: radius {measured:.3} m \
             against {predicted:.3} m predicted ({:+.1} %)",
            0.5 * side,
            0.75 * side,
            100.0 * off
        );
        assert!(
            half * side > 0.3 && full * side > half * side,
            "{engine:?}: {half} {full}"
        );
        assert!(off.abs() < 0.2, "{engine:?} turn {}: {off}", 0.75 * side);
    }
}

#[test]
fn a_commanded_turn_follows_the_calibration_tree() {
    turn_follows_its_calibration(Engine::Tree);
}

#[test]
fn a_commanded_turn_follows_the_calibration_rapier() {
    turn_follows_its_calibration(Engine::Rapier);
}
