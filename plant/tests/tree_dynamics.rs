//! The tree simulator (`plant::tree`, the plant's `Engine::Tree`) against known physics:
//! pendulum period and energy, free fall, conservation of momentum of a floating robot moving
//! its legs in the air, Coulomb friction stopping a sliding block, joint limits.

use nalgebra::{UnitQuaternion, Vector3};
use plant::STANDARD_GRAVITY as G;
use plant::tree::{Ground, TreeConfig, TreeSim};
use rapier3d_urdf::urdf_rs;

const DT: f64 = 0.001;

/// A link of mass `m` at the end of a massless-ish rod of length `l` hanging from a fixed root,
/// swinging about y. `limit` is the joint range.
fn pendulum_urdf(m: f64, l: f64, limit: f64) -> String {
    format!(
        r#"<robot name="pendulum">
  <link name="base"><inertial><origin xyz="0 0 0"/><mass value="1"/>
    <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>
  <link name="bob"><inertial><origin xyz="0 0 -{l}"/><mass value="{m}"/>
    <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>
  <joint name="swing" type="revolute"><parent link="base"/><child link="bob"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-{limit}" upper="{limit}" effort="10" velocity="10"/></joint>
</robot>"#
    )
}

fn build(urdf: &str, joints: &[&str], fixed_root: bool, friction: f64) -> TreeSim {
    let robot = urdf_rs::read_from_string(urdf).expect("test URDF parses");
    let names: Vec<String> = joints.iter().map(|s| s.to_string()).collect();
    TreeSim::from_robot(
        &robot,
        "base",
        &names,
        fixed_root,
        DT,
        Ground {
            friction,
            restitution: 0.0,
        },
        TreeConfig::default(),
    )
    .expect("test tree builds")
}

fn pendulum(m: f64, l: f64, q0: f64) -> TreeSim {
    let mut p = build(&pendulum_urdf(m, l, 3.0), &["swing"], true, 0.0);
    p.set_state(
        Vector3::new(0.0, 0.0, 1.0),
        UnitQuaternion::identity(),
        &[q0],
    );
    p
}

#[test]
fn pendulum_swings_at_its_small_angle_period_and_keeps_its_energy() {
    let (m, l) = (0.5, 0.25);
    let mut p = pendulum(m, l, 0.05);
    // Pivot inertia m l^2 + the bob's own 1e-6.
    let period = 2.0 * std::f64::consts::PI * ((m * l * l + 1e-6) / (m * G * l)).sqrt();
    let e0 = p.kinetic_energy() + p.potential_energy();
    let mut crossings = Vec::new();
    let mut last = p.q(0);
    let mut worst_energy: f64 = 0.0;
    for k in 1..=10_000 {
        p.step(&[0.0], &[0.0]);
        let q = p.q(0);
        if last > 0.0 && q <= 0.0 {
            // Linear interpolation of the downward zero crossing.
            crossings.push((k as f64 - q / (q - last)) * DT);
        }
        last = q;
        let e = p.kinetic_energy() + p.potential_energy();
        worst_energy = worst_energy.max((e - e0).abs());
    }
    let n = crossings.len() - 1;
    let measured = (crossings[n] - crossings[0]) / n as f64;
    eprintln!(
        "pendulum: period {measured:.5} s (theory {period:.5}), energy error {worst_energy:.2e} J of {:.2e}",
        m * G * l * (1.0 - 0.05f64.cos())
    );
    assert!(n >= 9, "only {n} periods");
    assert!(
        (measured / period - 1.0).abs() < 2e-3,
        "{measured} vs {period}"
    );
    // Semi-implicit Euler keeps the energy bounded: within 2 % of the swing energy.
    assert!(worst_energy < 0.02 * m * G * l * (1.0 - 0.05f64.cos()));
}

#[test]
fn joint_limit_stops_the_pendulum() {
    // Pushed from the bottom hard enough to swing to 0.6 rad, with limits at +-0.3 rad.
    let mut p = build(&pendulum_urdf(0.5, 0.25, 0.3), &["swing"], true, 0.0);
    p.set_state(
        Vector3::new(0.0, 0.0, 1.0),
        UnitQuaternion::identity(),
        &[0.0],
    );
    let omega = (2.0 * G * (1.0 - 0.6f64.cos()) / 0.25).sqrt();
    p.set_velocities(&[omega]);
    let (mut lowest, mut highest) = (0.0f64, 0.0f64);
    for _ in 0..3000 {
        p.step(&[0.0], &[0.0]);
        lowest = lowest.min(p.q(0));
        highest = highest.max(p.q(0));
    }
    eprintln!("limited pendulum: swung between {lowest:.4} and {highest:.4} rad (limits +-0.3)");
    assert!(highest < 0.301 && lowest > -0.301, "through a limit");
    assert!(highest > 0.299, "never reached the upper limit: {highest}");
}

fn ers7(dt: f64) -> (TreeSim, Vec<String>) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/ers7.urdf");
    let text = std::fs::read_to_string(path).unwrap();
    let robot = urdf_rs::read_from_string(&text).unwrap();
    let names: Vec<String> = ["FL", "FR", "HL", "HR"]
        .iter()
        .flat_map(|l| (1..=3).map(move |j| format!("{l}_J{j}")))
        .collect();
    let sim = TreeSim::from_robot(
        &robot,
        "trunk",
        &names,
        false,
        dt,
        Ground {
            friction: 0.99,
            restitution: 0.0,
        },
        TreeConfig::default(),
    )
    .unwrap();
    (sim, names)
}

/// Throws the ERS-7 up in the air for 0.5 s while it kicks its legs (joint torques), with step
/// `dt`. Returns the errors against what gravity alone allows: the centre of mass on its
/// parabola (m), the linear momentum (kg m/s) and the angular momentum about the centre of
/// mass (kg m^2/s) unchanged by the internal torques.
fn kick(dt: f64) -> (f64, f64, f64) {
    let (mut sim, names) = ers7(dt);
    sim.set_state(
        Vector3::new(0.0, 0.0, 5.0),
        UnitQuaternion::from_euler_angles(0.2, -0.1, 0.3),
        &vec![0.3; names.len()],
    );
    // Trunk velocity (0.3, -0.2, 1) m/s, spin (1, 2, -0.5) rad/s, joints moving.
    let mut u = vec![0.3, -0.2, 1.0, 1.0, 2.0, -0.5];
    u.extend((0..names.len()).map(|k| 0.5 - 0.1 * k as f64));
    sim.set_velocities(&u);
    let (p0, l0) = sim.momentum();
    let c0 = sim.com();
    let mut tau = vec![0.0; names.len()];
    let damp = vec![0.0; names.len()];
    let steps = (0.5 / dt).round() as usize;
    for k in 0..steps {
        let t = k as f64 * dt;
        for (j, x) in tau.iter_mut().enumerate() {
            *x = 0.05 * (10.0 * t + j as f64).sin();
        }
        assert!(sim.step(&tau, &damp));
    }
    let t = steps as f64 * dt;
    let (p1, l1) = sim.momentum();
    let mass = 1.628;
    let g = Vector3::new(0.0, 0.0, -G);
    let expected = c0 + p0 / mass * t + g * (0.5 * t * t);
    (
        (sim.com() - expected).norm(),
        (p1 - p0 - g * (mass * t)).norm(),
        (l1 - l0).norm(),
    )
}

/// The floating robot kicking in the air: gravity is the only external force, so its centre of
/// mass follows the free-fall parabola and its momenta stay what gravity makes them, whatever
/// the joints do. Semi-implicit Euler is first order, so the errors must shrink about tenfold
/// with a ten times smaller step; a wrong mass matrix or Coriolis term leaves an error that
/// does not shrink.
#[test]
fn floating_robot_conserves_momentum_while_kicking() {
    let coarse = kick(1e-3);
    let fine = kick(1e-4);
    eprintln!(
        "kicking in the air for 0.5 s: errors (CoM m, momentum, angular momentum) at dt 1 ms {coarse:?}, at 0.1 ms {fine:?}"
    );
    for (c, f, what) in [
        (coarse.0, fine.0, "CoM"),
        (coarse.1, fine.1, "momentum"),
        (coarse.2, fine.2, "angular momentum"),
    ] {
        assert!(
            f < c / 5.0,
            "{what}: error {c:.2e} at 1 ms, {f:.2e} at 0.1 ms"
        );
    }
    // At 0.1 ms (measured 0.11 mm, 2.0e-3, 2.1e-4): CoM within 0.3 mm, the momenta within
    // 0.25 % and 2 % of their size (1.6 kg m/s, 0.029 kg m^2/s).
    assert!(fine.0 < 3e-4 && fine.1 < 4e-3 && fine.2 < 6e-4, "{fine:?}");
}

fn block_urdf() -> &'static str {
    r#"<robot name="block">
  <link name="base"><inertial><origin xyz="0 0 0"/><mass value="2"/>
    <inertia ixx="0.00267" ixy="0" ixz="0" iyy="0.00267" iyz="0" izz="0.00267"/></inertial>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.2 0.2 0.2"/></geometry></collision></link>
</robot>"#
}

/// A block sliding at 1 m/s on the ground stops after v^2 / (2 mu g) and then stays put.
#[test]
fn coulomb_friction_stops_a_sliding_block_at_the_known_distance() {
    let mu = 0.5;
    let mut b = build(block_urdf(), &[], false, mu);
    b.set_state(Vector3::new(0.0, 0.0, 0.1), UnitQuaternion::identity(), &[]);
    for _ in 0..200 {
        b.step(&[], &[]);
    }
    let (_, rest) = b.link_pose(0);
    let start = *rest;
    b.set_velocities(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    for _ in 0..1000 {
        b.step(&[], &[]);
    }
    let (_, p) = b.link_pose(0);
    let slid = p.x - start.x;
    // Semi-implicit Euler: v drops by mu g dt per step and x moves by the new v, so the block
    // stops after v^2 / (2 mu g) - v dt / 2.
    let expected = 1.0 / (2.0 * mu * G) - DT / 2.0;
    eprintln!(
        "block: rests at z {:.6} m, slid {slid:.5} m (theory {expected:.5}), y {:.2e}",
        start.z, p.y
    );
    assert!((start.z - 0.1).abs() < 1e-4, "rest height {}", start.z);
    assert!((slid / expected - 1.0).abs() < 1e-3, "{slid} vs {expected}");
    assert!(p.y.abs() < 1e-6 && (p.z - 0.1).abs() < 1e-4, "{p:?}");
    let after = p.x;
    for _ in 0..2000 {
        b.step(&[], &[]);
    }
    let (_, p) = b.link_pose(0);
    assert!((p.x - after).abs() < 1e-9, "crept {} m", p.x - after);
}

/// Free fall before touching the ground: z follows semi-implicit Euler's parabola exactly.
#[test]
fn block_falls_freely_then_lands_without_bouncing() {
    let mut b = build(block_urdf(), &[], false, 0.5);
    b.set_state(Vector3::new(0.0, 0.0, 0.5), UnitQuaternion::identity(), &[]);
    for _ in 0..100 {
        b.step(&[], &[]);
    }
    let (_, p) = b.link_pose(0);
    let fall = G * DT * DT * (100 * 101) as f64 / 2.0;
    assert!(
        (p.z - (0.5 - fall)).abs() < 1e-12,
        "z {} vs {}",
        p.z,
        0.5 - fall
    );
    let mut max_after_landing = f64::MIN;
    let mut landed = false;
    for _ in 0..2000 {
        b.step(&[], &[]);
        let (_, p) = b.link_pose(0);
        if p.z < 0.1005 {
            landed = true;
        }
        if landed {
            max_after_landing = max_after_landing.max(p.z);
        }
    }
    let (_, p) = b.link_pose(0);
    eprintln!(
        "block drop: final z {:.6}, highest after landing {max_after_landing:.6}",
        p.z
    );
    assert!(landed);
    assert!(max_after_landing < 0.1005, "bounced to {max_after_landing}");
    assert!((p.z - 0.1).abs() < 1e-4);
}

#[test]
fn bad_trees_are_refused_with_a_message() {
    let robot = urdf_rs::read_from_string(&pendulum_urdf(0.5, 0.25, 1.0)).unwrap();
    let make = |root: &str, joints: &[&str]| {
        TreeSim::from_robot(
            &robot,
            root,
            &joints.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
            true,
            DT,
            Ground {
                friction: 1.0,
                restitution: 0.0,
            },
            TreeConfig::default(),
        )
        .map(|_| ())
        .unwrap_err()
        .0
    };
    assert!(make("nope", &["swing"]).contains("no root link `nope`"));
    assert!(make("base", &[]).contains("`swing` is movable but not among the driven joints"));
    assert!(make("base", &["swing", "ghost"]).contains("`ghost` is not a movable joint"));
    let bad = TreeConfig {
        pgs_iterations: 0,
        ..TreeConfig::default()
    };
    assert!(bad.validate().unwrap_err().contains("pgs_iterations"));
}

#[test]
fn a_joint_near_both_of_its_limits_holds_inside_them() {
    // A range of +-0.02 rad is within the default limit_margin (0.05 rad) of both limits at
    // once: the joint gets a lower and an upper limit row in every step.
    let mut p = build(&pendulum_urdf(0.5, 0.25, 0.02), &["swing"], true, 0.0);
    p.set_state(
        Vector3::new(0.0, 0.0, 1.0),
        UnitQuaternion::identity(),
        &[0.0],
    );
    p.set_velocities(&[2.0]);
    let (mut lowest, mut highest) = (0.0f64, 0.0f64);
    for _ in 0..2000 {
        assert!(p.step(&[0.3], &[0.0]), "the state stopped being finite");
        lowest = lowest.min(p.q(0));
        highest = highest.max(p.q(0));
    }
    eprintln!("narrow joint: between {lowest:.5} and {highest:.5} rad (limits +-0.02)");
    assert!(highest < 0.0201 && lowest > -0.0201, "through a limit");
    assert!(highest > 0.019, "never reached the upper limit: {highest}");
}
