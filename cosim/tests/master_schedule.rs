//! Inputs driven over an evaluation ([`cosim::InputSchedule`]) with our `target/fmu/cpg.fmu` on the tree engine:
//! neutral commands change nothing, a turn curves the path its way, a gait command and a drive step change the
//! stepping the master sees, and a schedule that does not fit the FMU is refused with what would.

use std::sync::Arc;

use cosim::{CoSimulation, InputSchedule, MasterConfig, MasterError, Profile};
use fmi_import::Fmu;
use plant::{Engine, Plant, PlantConfig};

fn cosim(duration: f64) -> CoSimulation {
    let fmu: Arc<Fmu> = Fmu::open(test_support::cpg_fmu_path()).unwrap();
    let plant = Plant::new(PlantConfig {
        engine: Engine::Tree,
        ..PlantConfig::default()
    })
    .unwrap();
    let config = MasterConfig {
        duration,
        ..MasterConfig::default()
    };
    CoSimulation::new(&fmu, plant, config, "schedule").unwrap()
}

fn profile(s: &str) -> Profile {
    s.parse().unwrap()
}

#[test]
fn neutral_commands_are_bit_for_bit_no_commands() {
    let mut c = cosim(4.0);
    let plain = c.evaluate(&[]).unwrap();
    c.set_schedule(
        &InputSchedule::new()
            .with("drive", profile("0"))
            .with("turn", profile("0"))
            .with("gait_command", profile("0")),
    )
    .unwrap();
    let neutral = c.evaluate(&[]).unwrap();
    assert_eq!(format!("{plain:?}"), format!("{neutral:?}"));
    assert_eq!(plain.velocity.to_bits(), neutral.velocity.to_bits());
}

#[test]
fn a_turn_curves_the_path_its_way() {
    let mut c = cosim(8.0);
    let mut turns = vec![];
    for turn in ["1", "0", "-1"] {
        c.set_schedule(&InputSchedule::new().with("turn", profile(turn)))
            .unwrap();
        let m = c.evaluate(&[]).unwrap();
        assert!(m.fall.is_none(), "turn {turn}: {m:?}");
        let p = c.path_metrics();
        eprintln!("turn {turn}: {p:?}");
        turns.push(p);
    }
    let [left, straight, right] = [turns[0], turns[1], turns[2]];
    assert!(left.heading > 0.4 && left.curvature > 1.0, "{left:?}");
    assert!(right.heading < -0.4 && right.curvature < -1.0, "{right:?}");
    assert!(straight.heading.abs() < 0.05, "{straight:?}");
    assert!(left.lateral_drift > 0.05 && right.lateral_drift < -0.05);
}

/// Fraction of the steps from `from` seconds on in which FL and HR, the trot's diagonal pair, are commanded
/// alike (both in stance or both in swing).
fn diagonal_together(c: &mut CoSimulation, from: f64) -> f64 {
    let (mut same, mut n) = (0, 0);
    c.evaluate_observed(&[], &mut |f| {
        if f.time >= from {
            let s = f.stance.expect("cpg.fmu has stance outputs");
            same += usize::from(s[0] == s[3]);
            n += 1;
        }
    })
    .unwrap();
    same as f64 / n as f64
}

#[test]
fn a_gait_command_switches_the_stepping_during_the_evaluation() {
    let mut c = cosim(6.0);
    // The walk: FL and HR a quarter cycle apart, alike half the time.
    let walk = diagonal_together(&mut c, 2.0);
    c.set_schedule(&InputSchedule::new().with("gait_command", profile("0=0,2=2")))
        .unwrap();
    let trot = diagonal_together(&mut c, 3.0);
    eprintln!("FL and HR alike: walk {walk:.3}, trot from a second after the command {trot:.3}");
    assert!((walk - 0.5).abs() < 0.05, "{walk}");
    assert!(trot > 0.99, "{trot}");
}

#[test]
fn a_drive_step_shortens_the_strides_and_switches_to_the_trot() {
    let mut c = cosim(10.0);
    c.set_schedule(&InputSchedule::new().with("drive", profile("0.2:0.8@4")))
        .unwrap();
    // FL's commanded lift-offs (stance -> swing) from the observer.
    let mut lift_offs = vec![];
    let mut last = true;
    c.evaluate_observed(&[], &mut |f| {
        let s = f.stance.unwrap()[0];
        if last && !s {
            lift_offs.push(f.time);
        }
        last = s;
    })
    .unwrap();
    let period = |t0: f64, t1: f64| {
        let w: Vec<f64> = lift_offs
            .iter()
            .copied()
            .filter(|t| (t0..t1).contains(t))
            .collect();
        (w[w.len() - 1] - w[0]) / (w.len() - 1) as f64
    };
    // Walk at drive 0.2: 4 pi / (6 * 1.2) = 1.745 s; trot at drive 0.8: 2 pi / (6 * 1.8) = 0.582 s.
    let (before, after) = (period(0.0, 4.0), period(6.0, 10.0));
    eprintln!("FL stride {before:.3} s at drive 0.2, {after:.3} s at drive 0.8");
    assert!((before - 1.745).abs() < 0.02, "{before}");
    assert!((after - 0.582).abs() < 0.01, "{after}");
    let m = c.evaluate(&[]).unwrap();
    assert!(m.fall.is_none(), "{m:?}");
    let phases = c.contact_phases();
    assert!(phases.strides >= 8, "{phases:?}");
}

#[test]
fn a_schedule_that_does_not_fit_the_fmu_is_refused_with_what_would() {
    let mut c = cosim(1.0);
    let e = c
        .set_schedule(&InputSchedule::new().with("speed", profile("0.5")))
        .unwrap_err();
    match &e {
        MasterError::UnknownInput { name, valid } => {
            assert_eq!(name, "speed");
            for want in ["drive [0, 1]", "turn [-1, 1]", "gait_command [0, 4]"] {
                assert!(valid.contains(want), "{valid}");
            }
        }
        other => panic!("{other:?}"),
    }
    let e = c
        .set_schedule(&InputSchedule::new().with("drive", profile("0.2:1.5@3")))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("drive") && e.contains("1.5") && e.contains("[0, 1]"),
        "{e}"
    );
    let e = c
        .set_schedule(&InputSchedule::new().with("gait_command", profile("0=0,1=2.5")))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("gait_command") && e.contains("whole number"),
        "{e}"
    );
    // A refused schedule leaves the last good one (none) in place.
    assert!(c.evaluate(&[]).is_ok());
}
