//! Standing, dropping, servo tracking, determinism and the joint sign convention.
#![allow(clippy::needless_range_loop)]

use plant::metrics::{MetricsConfig, evaluate};
use plant::{Engine, JointTargets, Plant, PlantConfig, Sensors};

#[path = "support/crawl.rs"]
mod crawl;
use crawl::{KNEE, crawl};

/// The default configuration on `engine`.
fn base(engine: Engine) -> PlantConfig {
    PlantConfig {
        engine,
        ..Default::default()
    }
}

fn lifted(engine: Engine) -> Plant {
    Plant::new(PlantConfig {
        fixed_trunk: true,
        ..base(engine)
    })
    .expect("plant builds")
}

/// A fresh plant of `cfg` left standing at its initial pose for 12 s: its sensors then.
fn stand_12_s(cfg: PlantConfig) -> Sensors {
    let mut p = Plant::new(cfg).unwrap();
    for _ in 0..12_000 {
        p.step().unwrap();
    }
    p.sense()
}

/// Two plants that stood for 12 s (`what`: "a / b", for the message) stand alike: trunk height
/// within 0.5 mm, pitch within 0.1 deg.
fn assert_same_stance(a: &Sensors, b: &Sensors, what: &str) {
    eprintln!(
        "standing z {:.5} / {:.5} m, pitch {:.3} / {:.3} deg ({what})",
        a.trunk_position[2],
        b.trunk_position[2],
        a.orientation[1].to_degrees(),
        b.orientation[1].to_degrees()
    );
    assert!((a.trunk_position[2] - b.trunk_position[2]).abs() < 5e-4);
    assert!((a.orientation[1] - b.orientation[1]).abs().to_degrees() < 0.1);
}

/// The metrics of the crude crawl on a fresh plant of `cfg` over 12 s.
fn crawl_12_s(cfg: PlantConfig) -> plant::metrics::GaitMetrics {
    let mut p = Plant::new(cfg).unwrap();
    evaluate(&mut p, 12.0, &MetricsConfig::default(), crawl).unwrap()
}

/// Runs each listed test once per engine: `rapier::name` and `tree::name`.
macro_rules! on_both_engines {
    ($($name:ident),* $(,)?) => {
        mod rapier {
            $(#[test]
            fn $name() {
                super::$name(plant::Engine::Rapier)
            })*
        }
        mod tree {
            $(#[test]
            fn $name() {
                super::$name(plant::Engine::Tree)
            })*
        }
    };
}

on_both_engines!(
    forward_kinematics_matches_the_ers7_geometry,
    joint_signs_follow_the_ers7_convention,
    stands_for_12_s_at_the_webots_height_and_pitch,
    standing_does_not_creep,
    dropped_from_2_cm_it_settles,
    hip_servo_tracks_a_sine_lifted,
    hip_servo_tracks_a_sine_on_the_ground,
    crude_crawl_walks_forward_and_stays_up,
    deterministic_across_runs_and_resets,
    rigid_abductors_keep_mass_and_centre_of_mass,
    rigid_abductors_stand_and_crawl,
    servo_respects_the_speed_limit,
    collapsing_robot_is_reported_as_a_fall,
);

fn forward_kinematics_matches_the_ers7_geometry(engine: Engine) {
    let p = lifted(engine);
    let s = p.sense();
    // FL paw: hip (0.065, 0.0625, 0) + knee (0.009, 0.0047, -0.0695) + the paw offset
    // (-0.0019, 0, -0.060) turned by J3 = 30 deg about (0, -1, 0).
    let (c, sn) = (KNEE.cos(), KNEE.sin());
    let fl = [
        0.065 + 0.009 + (-0.0019 * c + 0.060 * sn),
        0.0625 + 0.0047,
        0.3 - 0.0695 + (-0.0019 * sn - 0.060 * c),
    ];
    // HR paw: hip (-0.065, -0.0625, 0) + knee (-0.009, -0.0047, -0.0695) + (0.013, 0, -0.0645)
    // turned by 30 deg about (0, 1, 0).
    let hr = [
        -0.065 - 0.009 + (0.013 * c - 0.0645 * sn),
        -0.0625 - 0.0047,
        0.3 - 0.0695 + (-0.013 * sn - 0.0645 * c),
    ];
    for k in 0..3 {
        assert!(
            (s.paw_position[0][k] - fl[k]).abs() < 1e-5,
            "FL {k}: {:?} vs {fl:?}",
            s.paw_position[0]
        );
        assert!(
            (s.paw_position[3][k] - hr[k]).abs() < 1e-5,
            "HR {k}: {:?} vs {hr:?}",
            s.paw_position[3]
        );
    }
}

/// Runs the lifted plant to a steady pose with `t` as targets and returns the sensors.
fn hold(p: &mut Plant, t: &JointTargets, secs: f64) -> Sensors {
    p.set_targets(t).unwrap();
    for _ in 0..(secs / p.config().dt) as usize {
        p.step().unwrap();
    }
    p.sense()
}

fn joint_signs_follow_the_ers7_convention(engine: Engine) {
    let mut p = lifted(engine);
    let rest = p.sense();
    let mut t = JointTargets::standing(KNEE);
    t.hip = [0.4; 4];
    t.abductor = [0.2; 4];
    let s = hold(&mut p, &t, 1.0);
    let dx = |leg: usize| s.paw_position[leg][0] - rest.paw_position[leg][0];
    let dy = |leg: usize| s.paw_position[leg][1] - rest.paw_position[leg][1];
    // Fore J1 + swings the paw forward, hind J1 + swings it backward.
    assert!(dx(0) > 0.03 && dx(1) > 0.03, "fore dx {} {}", dx(0), dx(1));
    assert!(
        dx(2) < -0.03 && dx(3) < -0.03,
        "hind dx {} {}",
        dx(2),
        dx(3)
    );
    // J2 + abducts outward: left paws to +y, right paws to -y.
    assert!(dy(0) > 0.01 && dy(2) > 0.01, "left dy {} {}", dy(0), dy(2));
    assert!(
        dy(1) < -0.01 && dy(3) < -0.01,
        "right dy {} {}",
        dy(1),
        dy(3)
    );
    let q = p.joint_angles();
    for leg in 0..4 {
        assert!((q.hip[leg] - 0.4).abs() < 0.02, "hip {leg} {}", q.hip[leg]);
        assert!(
            (q.abductor[leg] - 0.2).abs() < 0.02,
            "abd {leg} {}",
            q.abductor[leg]
        );
    }
}

fn stands_for_12_s_at_the_webots_height_and_pitch(engine: Engine) {
    let mut p = Plant::new(base(engine)).unwrap();
    let s0 = p.sense();
    let mut min_z = f64::MAX;
    let mut max_z = f64::MIN;
    for _ in 0..12_000 {
        p.step().unwrap();
        let z = p.sense().trunk_position[2];
        min_z = min_z.min(z);
        max_z = max_z.max(z);
    }
    let s = p.sense();
    let drift = ((s.trunk_position[0] - s0.trunk_position[0]).powi(2)
        + (s.trunk_position[1] - s0.trunk_position[1]).powi(2))
    .sqrt();
    let pitch = s.orientation[1].to_degrees();
    eprintln!(
        "standing: z {:.5} m (range {:.5}..{:.5}), pitch {:.3} deg, roll {:.3} deg, drift {:.3} mm, contacts {:?}",
        s.trunk_position[2],
        min_z,
        max_z,
        pitch,
        s.orientation[0].to_degrees(),
        drift * 1000.0,
        s.paw_contact
    );
    assert!((s.trunk_position[2] - 0.144).abs() < 0.005);
    assert!((min_z - 0.144).abs() < 0.005 && (max_z - 0.144).abs() < 0.005);
    assert!((pitch - 2.9).abs() < 1.0, "pitch {pitch}");
    assert!(drift < 0.001, "drift {} mm", drift * 1000.0);
    assert_eq!(s.paw_contact, [true; 4]);
    assert!(s.orientation[0].abs() < 0.2f64.to_radians());
}

/// Standing still for 30 s: after settling (2 s), no paw moves more than 0.05 mm (0.15 mm with
/// per-leg multibodies) and no joint more than 0.05 deg. Catches slow creep modes that a 12 s drift check misses: with Rapier's
/// `friction_in_bias_pass` on, the paws crept apart exponentially (4 mm and 1.5 deg of hip by
/// 24 s, doubling every ~4 s).
fn standing_does_not_creep(engine: Engine) {
    // (configuration, bound on paw travel in m). The welded trunk quarters of
    // `per_leg_multibodies` give a little: 0.075 mm measured.
    for (cfg, paw_bound) in [
        (base(engine), 5e-5),
        (
            PlantConfig {
                rigid_abductors: true,
                ..base(engine)
            },
            5e-5,
        ),
        (
            PlantConfig {
                per_leg_multibodies: true,
                ..base(engine)
            },
            1.5e-4,
        ),
    ] {
        if cfg.per_leg_multibodies && engine == Engine::Tree {
            continue; // a Rapier option
        }
        let mut p = Plant::new(cfg.clone()).unwrap();
        p.set_targets(&JointTargets::standing(30f64.to_radians()))
            .unwrap();
        for _ in 0..2000 {
            p.step().unwrap();
        }
        let paws0 = p.sense().paw_position;
        let q0 = p.joint_angles();
        let mut worst_paw: f64 = 0.0;
        let mut worst_joint: f64 = 0.0;
        for k in 0..28_000 {
            p.step().unwrap();
            if k % 1000 == 999 {
                let s = p.sense();
                let q = p.joint_angles();
                for leg in 0..4 {
                    let d = (0..3)
                        .map(|i| (s.paw_position[leg][i] - paws0[leg][i]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    worst_paw = worst_paw.max(d);
                    for j in 0..3 {
                        worst_joint = worst_joint.max((q.get(leg, j) - q0.get(leg, j)).abs());
                    }
                }
            }
        }
        eprintln!(
            "creep over 28 s ({engine:?}, rigid_abductors {}, per_leg_multibodies {}): paw {:.4} mm, joint {:.4} deg",
            cfg.rigid_abductors,
            cfg.per_leg_multibodies,
            worst_paw * 1000.0,
            worst_joint.to_degrees()
        );
        assert!(worst_paw < paw_bound, "paw moved {} mm", worst_paw * 1000.0);
        assert!(
            worst_joint.to_degrees() < 0.05,
            "joint moved {} deg",
            worst_joint.to_degrees()
        );
    }
}

fn dropped_from_2_cm_it_settles(engine: Engine) {
    let mut p = Plant::new(PlantConfig {
        drop_height: 0.02,
        ..base(engine)
    })
    .unwrap();
    let z0 = p.sense().trunk_position[2];
    let mut max_z = z0;
    let mut speeds = Vec::new();
    for _ in 0..3000 {
        p.step().unwrap();
        let s = p.sense();
        max_z = max_z.max(s.trunk_position[2]);
        speeds.push(s.trunk_velocity.iter().map(|v| v * v).sum::<f64>().sqrt());
    }
    let s = p.sense();
    eprintln!(
        "drop: start z {z0:.4}, max z {max_z:.4}, final z {:.4}",
        s.trunk_position[2]
    );
    // Never rises above the release height (no bounce away, no explosion).
    assert!(max_z <= z0 + 1e-4, "max z {max_z} > start {z0}");
    // Settles at the standing height, at rest, on four paws.
    assert!(
        (s.trunk_position[2] - 0.144).abs() < 0.005,
        "{}",
        s.trunk_position[2]
    );
    let late_max = speeds[2000..].iter().copied().fold(0.0, f64::max);
    assert!(late_max < 0.01, "still moving at {late_max} m/s after 2 s");
    assert_eq!(s.paw_contact, [true; 4]);
}

fn sine_rms(p: &mut Plant) -> [f64; 4] {
    let dt = p.config().dt;
    let amp = 20f64.to_radians();
    let mut sq = [0.0; 4];
    let mut n = 0;
    let mut t = JointTargets::standing(KNEE);
    for k in 0..6000 {
        let time = k as f64 * dt;
        let cmd = amp * (2.0 * std::f64::consts::PI * 0.5 * time).sin();
        t.hip = [cmd; 4];
        p.set_targets(&t).unwrap();
        p.step().unwrap();
        if time >= 2.0 {
            let q = p.joint_angles();
            let now = amp * (2.0 * std::f64::consts::PI * 0.5 * p.time()).sin();
            for leg in 0..4 {
                sq[leg] += (q.hip[leg] - now).powi(2);
            }
            n += 1;
        }
    }
    sq.map(|s| (s / n as f64).sqrt().to_degrees())
}

fn hip_servo_tracks_a_sine_lifted(engine: Engine) {
    let mut p = lifted(engine);
    let rms = sine_rms(&mut p);
    eprintln!("lifted hip tracking RMS error (deg): {rms:?}");
    for r in rms {
        assert!(r < 2.0, "{rms:?}");
    }
}

fn hip_servo_tracks_a_sine_on_the_ground(engine: Engine) {
    let mut p = Plant::new(base(engine)).unwrap();
    let rms = sine_rms(&mut p);
    eprintln!("ground hip tracking RMS error (deg): {rms:?}");
    for r in rms {
        assert!(r < 3.0, "{rms:?}");
    }
    assert!(p.sense().trunk_position[2] > 0.1, "robot fell");
}

fn crude_crawl_walks_forward_and_stays_up(engine: Engine) {
    let mut p = Plant::new(base(engine)).unwrap();
    let m = evaluate(&mut p, 12.0, &MetricsConfig::default(), crawl).unwrap();
    eprintln!("crawl: {m:?}");
    assert!(m.fall.is_none(), "fell: {:?}", m.fall);
    assert!(m.velocity > 0.005, "velocity {}", m.velocity);
}

fn trace(p: &mut Plant) -> Vec<u64> {
    p.reset();
    let mut t = JointTargets::default();
    let mut out = Vec::new();
    for _ in 0..3000 {
        crawl(p.time(), &mut t);
        p.set_targets(&t).unwrap();
        p.step().unwrap();
        let s = p.sense();
        out.extend(
            s.trunk_position
                .iter()
                .chain(&s.orientation)
                .chain(&s.trunk_acceleration)
                .map(|v| v.to_bits()),
        );
        out.extend(p.joint_angles().hip.iter().map(|v| v.to_bits()));
    }
    out
}

fn deterministic_across_runs_and_resets(engine: Engine) {
    let mut a = Plant::new(base(engine)).unwrap();
    let mut b = Plant::new(base(engine)).unwrap();
    let ta = trace(&mut a);
    let tb = trace(&mut b);
    assert!(ta == tb, "two plants differ");
    let ta2 = trace(&mut a);
    assert!(ta == ta2, "reset plant differs from its first run");
}

fn rigid_abductors_keep_mass_and_centre_of_mass(engine: Engine) {
    let servoed = lifted(engine);
    let rigid = Plant::new(PlantConfig {
        fixed_trunk: true,
        rigid_abductors: true,
        ..base(engine)
    })
    .unwrap();
    assert!((rigid.total_mass() - 1.628).abs() < 1e-9);
    let (a, b) = (servoed.sense(), rigid.sense());
    for k in 0..3 {
        assert!(
            (a.com[k] - b.com[k]).abs() < 1e-6,
            "com {:?} vs {:?}",
            a.com,
            b.com
        );
        for leg in 0..4 {
            assert!((a.paw_position[leg][k] - b.paw_position[leg][k]).abs() < 1e-6);
        }
    }
    assert_eq!(rigid.joint_angles().abductor, [0.0; 4]);
}

fn rigid_abductors_stand_and_crawl(engine: Engine) {
    let mut p = Plant::new(PlantConfig {
        rigid_abductors: true,
        ..base(engine)
    })
    .unwrap();
    let s0 = p.sense();
    for _ in 0..12_000 {
        p.step().unwrap();
    }
    let s = p.sense();
    let drift = (s.trunk_position[0] - s0.trunk_position[0])
        .hypot(s.trunk_position[1] - s0.trunk_position[1]);
    eprintln!(
        "rigid abductors standing: z {:.5} pitch {:.3} deg drift {:.3} mm",
        s.trunk_position[2],
        s.orientation[1].to_degrees(),
        drift * 1000.0
    );
    assert!((s.trunk_position[2] - 0.144).abs() < 0.005);
    assert!((s.orientation[1].to_degrees() - 2.9).abs() < 1.0);
    assert!(drift < 0.001);
    let m = evaluate(&mut p, 12.0, &MetricsConfig::default(), crawl).unwrap();
    eprintln!("rigid abductors crawl: {m:?}");
    assert!(m.fall.is_none());
    assert!(m.velocity > 0.005);
}

/// The trunk split into four welded quarters (one multibody per leg) behaves like the single
/// multibody: same standing pose, same crawl within a few percent, a rigid trunk (the quarters
/// stay together), bit-identical repeat runs.
#[test]
fn per_leg_multibodies_behave_like_one_multibody() {
    let single = PlantConfig::default();
    let split = PlantConfig {
        per_leg_multibodies: true,
        ..Default::default()
    };
    let (a, b) = (stand_12_s(single.clone()), stand_12_s(split.clone()));
    assert_same_stance(&a, &b, "single / per leg");
    assert_eq!(b.paw_contact, [true; 4]);

    let (ma, mb) = (crawl_12_s(single.clone()), crawl_12_s(split.clone()));
    eprintln!("crawl single: {ma:?}\ncrawl per leg: {mb:?}");
    assert!(mb.fall.is_none());
    assert!(
        (mb.velocity / ma.velocity - 1.0).abs() < 0.05,
        "velocity {} vs {}",
        mb.velocity,
        ma.velocity
    );
    assert!(
        (mb.vibration / ma.vibration - 1.0).abs() < 0.15,
        "vibration {} vs {}",
        mb.vibration,
        ma.vibration
    );
    assert!(
        (mb.wsm_mean - ma.wsm_mean).abs() < 2.0,
        "WSM {} vs {}",
        mb.wsm_mean,
        ma.wsm_mean
    );

    // The welds hold while the legs push and lift.
    let mut p = Plant::new(split.clone()).unwrap();
    let mut t = JointTargets::default();
    let (mut dist, mut angle): (f64, f64) = (0.0, 0.0);
    for _ in 0..6000 {
        crawl(p.time(), &mut t);
        p.set_targets(&t).unwrap();
        p.step().unwrap();
        let (d, a) = p.trunk_part_spread();
        dist = dist.max(d);
        angle = angle.max(a);
    }
    eprintln!(
        "trunk part spread while crawling: {:.4} mm, {:.4} deg",
        dist * 1000.0,
        angle.to_degrees()
    );
    assert!(dist < 1e-4, "trunk parts {} mm apart", dist * 1000.0);
    // Measured 0.047 mm and 0.089 deg.
    assert!(
        angle.to_degrees() < 0.15,
        "trunk parts {} deg apart",
        angle.to_degrees()
    );
    assert_eq!(Plant::new(single).unwrap().trunk_part_spread(), (0.0, 0.0));

    let mut q = Plant::new(split).unwrap();
    let (t1, t2) = (trace(&mut p), trace(&mut q));
    assert!(t1 == t2, "two per-leg plants differ");
}

fn servo_respects_the_speed_limit(engine: Engine) {
    // A 70 deg knee step and a 57 deg hip step on the lifted robot. The servo reference ramps
    // at the URDF speed limit, so the joints cannot arrive sooner than distance / max speed.
    let mut p = lifted(engine);
    let mut t = JointTargets::standing(KNEE);
    let knee_goal = 100f64.to_radians();
    t.knee = [knee_goal; 4];
    t.hip = [1.0, 1.0, -1.0, -1.0];
    p.set_targets(&t).unwrap();
    let knee_dist = knee_goal - KNEE;
    let knee_time = knee_dist / 2.84;
    let hip_time = 1.0 / 2.81;
    let mut max_knee = 0.0f64;
    let mut max_hip = 0.0f64;
    for k in 1..=1500 {
        p.step().unwrap();
        let v = p.joint_velocities();
        let q = p.joint_angles();
        for leg in 0..4 {
            max_knee = max_knee.max(v.knee[leg].abs());
            max_hip = max_hip.max(v.hip[leg].abs());
        }
        let time = k as f64 * 0.001;
        if (time - 0.5 * knee_time).abs() < 0.0005 {
            for leg in 0..4 {
                let frac = (q.knee[leg] - KNEE) / knee_dist;
                assert!(
                    frac < 0.55,
                    "knee {leg} covered {frac} at half the minimum time"
                );
            }
        }
        if (time - 0.5 * hip_time).abs() < 0.0005 {
            for leg in 0..4 {
                let frac = q.hip[leg].abs();
                assert!(
                    frac < 0.55,
                    "hip {leg} covered {frac} at half the minimum time"
                );
            }
        }
    }
    eprintln!(
        "peak joint speeds in the step: hip {max_hip:.3} rad/s (limit 2.81), knee {max_knee:.3} rad/s (limit 2.84)"
    );
    let q = p.joint_angles();
    for leg in 0..4 {
        assert!(
            (q.knee[leg] - knee_goal).abs() < 0.02,
            "knee {leg} {}",
            q.knee[leg]
        );
        assert!(
            (q.hip[leg].abs() - 1.0).abs() < 0.02,
            "hip {leg} {}",
            q.hip[leg]
        );
    }
}

fn collapsing_robot_is_reported_as_a_fall(engine: Engine) {
    let mut p = Plant::new(base(engine)).unwrap();
    let m = evaluate(&mut p, 12.0, &MetricsConfig::default(), |_, t| {
        // Knees fully flexed: the trunk sinks onto the ground.
        t.knee = [127f64.to_radians(); 4];
    })
    .unwrap();
    eprintln!("collapse: {:?}", m.fall);
    let fall = m.fall.expect("a fall");
    assert!(
        matches!(fall.reason, plant::metrics::FallReason::TrunkTooLow(_)),
        "{fall:?}"
    );
    assert!(fall.time < 3.0, "{fall:?}");
    assert!(m.duration < 3.0);
}

#[test]
fn motor_constraint_servo_also_stands_and_tracks() {
    let mut p = Plant::new(PlantConfig {
        servo_model: plant::ServoModel::MotorConstraint,
        ..Default::default()
    })
    .unwrap();
    for _ in 0..3000 {
        p.step().unwrap();
    }
    let s = p.sense();
    eprintln!(
        "motor constraint standing 3 s: z {:.5} pitch {:.3}",
        s.trunk_position[2],
        s.orientation[1].to_degrees()
    );
    assert!((s.trunk_position[2] - 0.144).abs() < 0.005);
    assert!((s.orientation[1].to_degrees() - 2.9).abs() < 1.0);
    let mut lifted = Plant::new(PlantConfig {
        servo_model: plant::ServoModel::MotorConstraint,
        fixed_trunk: true,
        ..Default::default()
    })
    .unwrap();
    let rms = sine_rms(&mut lifted);
    eprintln!("motor constraint lifted RMS (deg): {rms:?}");
    assert!(rms.iter().all(|&r| r < 2.0), "{rms:?}");
}

/// The tree engine against Rapier on the same robot and commands: the same standing pose, and
/// the crude crawl's velocity, vibration and WSM close (the contact models differ: Rapier's
/// contacts are slightly soft, a loaded paw sinks about 0.1 mm, the tree's are rigid).
#[test]
fn tree_engine_agrees_with_rapier() {
    let (r, t) = (
        stand_12_s(base(Engine::Rapier)),
        stand_12_s(base(Engine::Tree)),
    );
    assert_same_stance(&r, &t, "Rapier / tree");
    for leg in 0..4 {
        for k in 0..2 {
            assert!((r.paw_position[leg][k] - t.paw_position[leg][k]).abs() < 5e-4);
        }
    }
    let (mr, mt) = (
        crawl_12_s(base(Engine::Rapier)),
        crawl_12_s(base(Engine::Tree)),
    );
    eprintln!("crawl Rapier: {mr:?}\ncrawl tree: {mt:?}");
    assert!(mt.fall.is_none());
    let rel = |a: f64, b: f64| (a / b - 1.0).abs();
    // Measured: velocity -0.15 %, vibration +3.5 %, WSM +0.13 mm (before the Rapier trunk-frame
    // fix of rapier_engine.rs: +3.3 %, +8 %, +0.3 mm).
    assert!(
        rel(mt.velocity, mr.velocity) < 0.03,
        "velocity {} vs {}",
        mt.velocity,
        mr.velocity
    );
    assert!(
        rel(mt.vibration, mr.vibration) < 0.1,
        "vibration {} vs {}",
        mt.vibration,
        mr.vibration
    );
    assert!(
        (mt.wsm_mean - mr.wsm_mean).abs() < 1.0,
        "WSM {} vs {}",
        mt.wsm_mean,
        mr.wsm_mean
    );
}
