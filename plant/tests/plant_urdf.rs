//! The URDF model and the errors for bad input.

use std::path::PathBuf;

use plant::{ERS7_URDF, JointTargets, Plant, PlantConfig, PlantError, UrdfSource};

fn urdf_path() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/ers7.urdf"))
}

fn urdf_text() -> String {
    std::fs::read_to_string(urdf_path()).expect("models/ers7.urdf is readable")
}

#[test]
fn urdf_parses_with_expected_structure() {
    let robot = rapier3d_urdf::urdf_rs::read_from_string(&urdf_text()).expect("valid URDF");
    assert_eq!(robot.links.len(), 13);
    assert_eq!(robot.joints.len(), 12);
    assert!(
        robot
            .joints
            .iter()
            .all(|j| matches!(j.joint_type, rapier3d_urdf::urdf_rs::JointType::Revolute))
    );
    let mass: f64 = robot.links.iter().map(|l| l.inertial.mass.value).sum();
    assert!((mass - 1.628).abs() < 0.001, "total mass {mass}");

    let deg = |d: f64| d.to_radians();
    let check = |name: &str, lo: f64, hi: f64, vel: f64, axis: [f64; 3]| {
        let j = robot
            .joints
            .iter()
            .find(|j| j.name == name)
            .unwrap_or_else(|| panic!("joint {name}"));
        assert!((j.limit.lower - deg(lo)).abs() < 1e-4, "{name} lower");
        assert!((j.limit.upper - deg(hi)).abs() < 1e-4, "{name} upper");
        assert!((j.limit.effort - 5.4542).abs() < 1e-9, "{name} effort");
        assert!((j.limit.velocity - vel).abs() < 1e-9, "{name} velocity");
        assert_eq!(j.axis.xyz.0, axis, "{name} axis");
    };
    for leg in ["FL", "FR"] {
        check(&format!("{leg}_J1"), -120.0, 135.0, 2.81, [0.0, -1.0, 0.0]);
        check(&format!("{leg}_J3"), -30.0, 127.0, 2.84, [0.0, -1.0, 0.0]);
    }
    for leg in ["HL", "HR"] {
        check(&format!("{leg}_J1"), -135.0, 120.0, 2.81, [0.0, 1.0, 0.0]);
        check(&format!("{leg}_J3"), -30.0, 127.0, 2.84, [0.0, 1.0, 0.0]);
    }
    check("FL_J2", -15.0, 93.0, 2.5, [1.0, 0.0, 0.0]);
    check("HL_J2", -15.0, 93.0, 2.5, [1.0, 0.0, 0.0]);
    check("FR_J2", -15.0, 93.0, 2.5, [-1.0, 0.0, 0.0]);
    check("HR_J2", -15.0, 93.0, 2.5, [-1.0, 0.0, 0.0]);
}

#[test]
fn plant_reads_limits_and_mass() {
    let p = Plant::new(PlantConfig::default()).expect("plant builds");
    assert!((p.total_mass() - 1.628).abs() < 0.001);
    let (lo, hi) = p.joint_limits(0, 0);
    assert!((lo - (-120f64).to_radians()).abs() < 1e-4 && (hi - 135f64.to_radians()).abs() < 1e-4);
    let (lo, hi) = p.joint_limits(3, 0);
    assert!((lo - (-135f64).to_radians()).abs() < 1e-4 && (hi - 120f64.to_radians()).abs() < 1e-4);
    assert!((p.joint_max_torque(2, 2) - 5.4542).abs() < 1e-9);
}

#[test]
fn missing_urdf_is_a_read_error() {
    let cfg = PlantConfig {
        urdf: UrdfSource::File(PathBuf::from("/nonexistent/ers7.urdf")),
        ..Default::default()
    };
    let e = Plant::new(cfg).err().expect("must fail");
    assert!(matches!(e, PlantError::UrdfRead { .. }), "{e}");
    assert!(e.to_string().contains("/nonexistent/ers7.urdf"));
}

#[test]
fn a_urdf_file_past_the_size_bound_is_refused_before_it_is_read() {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("huge.urdf");
    // Sparse: no disk used.
    std::fs::File::create(&path)
        .unwrap()
        .set_len(plant::model::URDF_LIMIT + 1)
        .unwrap();
    let cfg = PlantConfig {
        urdf: UrdfSource::File(path.clone()),
        ..Default::default()
    };
    let e = Plant::new(cfg).err().expect("must fail");
    assert!(matches!(e, PlantError::UrdfTooLarge { .. }), "{e}");
    assert!(e.to_string().contains("huge.urdf"), "{e}");
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn malformed_urdf_is_a_parse_error() {
    let text = urdf_text();
    let broken = &text[..text.len() / 2];
    let e = Plant::from_urdf_str(PlantConfig::default(), broken)
        .err()
        .expect("must fail");
    assert!(matches!(e, PlantError::UrdfParse { .. }), "{e}");
    let e = Plant::from_urdf_str(PlantConfig::default(), "not xml at all")
        .err()
        .expect("must fail");
    assert!(matches!(e, PlantError::UrdfParse { .. }), "{e}");
}

/// `models/ers7.urdf` with `extra` before `</robot>`.
fn urdf_with(extra: &str) -> String {
    let text = urdf_text();
    let at = text.find("</robot>").expect("a </robot>");
    format!("{}{extra}{}", &text[..at], &text[at..])
}

fn nested(depth: usize) -> String {
    "<x>".repeat(depth) + &"</x>".repeat(depth)
}

/// Issue 25: urdf-rs reads its element tree recursively, and 10,000 nested elements overflowed the stack,
/// aborting the process (a `--urdf` file, or the `resources/ers7.urdf` of an ers7.fmu). Past 256 levels,
/// and past 256 attributes on one element, the URDF is refused before urdf-rs sees it.
#[test]
fn deeply_nested_or_wide_urdf_is_refused_before_the_parser_sees_it() {
    let e = Plant::from_urdf_str(PlantConfig::default(), &urdf_with(&nested(100_000)))
        .err()
        .expect("must fail");
    let PlantError::UrdfBound { line, problem, .. } = &e else {
        panic!("expected UrdfBound, got {e}");
    };
    assert_eq!(*line, urdf_text().lines().count(), "{e}");
    assert!(problem.contains("more than 256 levels deep"), "{e}");
    let wide: String = (0..100_000).map(|i| format!(" a{i}=\"{i}\"")).collect();
    let e = Plant::from_urdf_str(PlantConfig::default(), &urdf_with(&format!("<x{wide}/>")))
        .err()
        .expect("must fail");
    assert!(
        matches!(&e, PlantError::UrdfBound { problem, .. } if problem.contains("<x> has more than 256 attributes")),
        "{e}"
    );
    // Within the limit (the robot element is level 1) the model reads as before.
    Plant::from_urdf_str(PlantConfig::default(), &urdf_with(&nested(255))).unwrap();
}

#[test]
fn renamed_joint_is_reported_by_name() {
    let text = urdf_text().replace("\"HR_J3\"", "\"HR_knee\"");
    let e = Plant::from_urdf_str(PlantConfig::default(), &text)
        .err()
        .expect("must fail");
    match &e {
        PlantError::MissingJoint { joint, .. } => assert_eq!(joint, "HR_J3"),
        other => panic!("wrong error: {other}"),
    }
    assert!(e.to_string().contains("HR_J3"));
}

#[test]
fn the_built_in_urdf_is_models_ers7_urdf() {
    // The default plant needs no file: it uses the copy built into the library, which must be the
    // file in models/ (include_str! rebuilds when it changes).
    assert_eq!(ERS7_URDF, urdf_text());
    assert_eq!(PlantConfig::default().urdf, UrdfSource::Ers7);
}

#[test]
fn a_leg_that_is_not_a_chain_is_reported() {
    // HR_J3 hung from the shoulder instead of the upper leg: same joint names, wrong structure.
    let text = urdf_text().replacen(
        "<parent link=\"HR_upper\"/>",
        "<parent link=\"HR_shoulder\"/>",
        1,
    );
    assert_ne!(text, urdf_text());
    let e = Plant::from_urdf_str(PlantConfig::default(), &text)
        .err()
        .expect("must fail");
    match &e {
        PlantError::WrongLegChain {
            joint,
            expected,
            found,
            ..
        } => assert_eq!(
            (joint.as_str(), expected.as_str(), found.as_str()),
            ("HR_J3", "HR_upper", "HR_shoulder")
        ),
        other => panic!("wrong error: {other}"),
    }
}

#[test]
fn joint_to_unknown_link_is_an_error_not_a_panic() {
    let text = urdf_text().replace("<child link=\"FL_lower\"/>", "<child link=\"FL_shin\"/>");
    let e = Plant::from_urdf_str(PlantConfig::default(), &text)
        .err()
        .expect("must fail");
    assert!(matches!(e, PlantError::JointLinkMissing { .. }), "{e}");
}

#[test]
fn missing_paw_sphere_is_an_error() {
    let text = urdf_text().replacen(
        "<sphere radius=\"0.017\"/>",
        "<box size=\"0.02 0.02 0.02\"/>",
        1,
    );
    let e = Plant::from_urdf_str(PlantConfig::default(), &text)
        .err()
        .expect("must fail");
    assert!(matches!(e, PlantError::MissingPaw { .. }), "{e}");
}

#[test]
fn nan_targets_are_rejected_and_keep_old_targets() {
    let mut p = Plant::new(PlantConfig::default()).expect("plant builds");
    let before = p.targets();
    let mut t = JointTargets::standing(0.5);
    t.knee[2] = f64::NAN;
    let e = p.set_targets(&t).expect_err("NaN must fail");
    match &e {
        PlantError::NonFiniteTarget { joint, .. } => assert_eq!(joint, "HL_J3"),
        other => panic!("wrong error: {other}"),
    }
    assert_eq!(p.targets(), before);
    t.knee[2] = 0.5;
    t.hip[0] = f64::INFINITY;
    assert!(matches!(
        p.set_targets(&t),
        Err(PlantError::NonFiniteTarget { .. })
    ));
}

#[test]
fn bad_config_is_rejected() {
    for cfg in [
        PlantConfig {
            dt: 0.0,
            ..Default::default()
        },
        PlantConfig {
            dt: f64::NAN,
            ..Default::default()
        },
        PlantConfig {
            solver_iterations: 0,
            ..Default::default()
        },
        PlantConfig {
            friction: -1.0,
            ..Default::default()
        },
        PlantConfig {
            accel_window_steps: 0,
            ..Default::default()
        },
    ] {
        let e = Plant::new(cfg).err().expect("must fail");
        assert!(matches!(e, PlantError::InvalidConfig(_)), "{e}");
    }
    // Options of one engine asked of the other, and bad tree settings, name what to change.
    let tree = |cfg: PlantConfig| {
        Plant::new(PlantConfig {
            engine: plant::Engine::Tree,
            ..cfg
        })
        .err()
        .expect("must fail")
        .to_string()
    };
    let e = tree(PlantConfig {
        per_leg_multibodies: true,
        ..Default::default()
    });
    assert!(e.contains("per_leg_multibodies is a Rapier option"), "{e}");
    let e = tree(PlantConfig {
        servo_model: plant::ServoModel::MotorConstraint,
        ..Default::default()
    });
    assert!(e.contains("MotorConstraint is a Rapier option"), "{e}");
    let e = tree(PlantConfig {
        tree: plant::TreeConfig {
            erp: 2.0,
            ..Default::default()
        },
        ..Default::default()
    });
    assert!(e.contains("tree.erp = 2"), "{e}");
}

#[test]
fn targets_are_clamped_to_joint_range() {
    let mut p = Plant::new(PlantConfig::default()).expect("plant builds");
    let mut t = JointTargets::standing(0.5);
    t.knee[0] = 10.0;
    p.set_targets(&t).unwrap();
    assert!((p.targets().knee[0] - 127f64.to_radians()).abs() < 1e-4);
}

#[test]
fn plant_is_send() {
    fn assert_send<T: Send>() {}
    assert_send::<Plant>();
}

/// Within the depth limit urdf-rs reads in time linear in the nesting: 300 chains of 24 and of 240 nested
/// elements, 10x the nesting in about 10x the processor time (9.6 measured; a ratio, no timed assertion).
#[test]
fn urdf_reading_time_is_linear_in_the_nesting() {
    let (small, large) = (
        urdf_with(&nested(24).repeat(300)),
        urdf_with(&nested(240).repeat(300)),
    );
    let read = |text: &str| {
        plant::model::parse(text, std::path::Path::new("nested.urdf")).unwrap();
    };
    read(&small);
    let t1 = test_support::cpu_time::fastest(5, || read(&small));
    let t10 = test_support::cpu_time::fastest(5, || read(&large));
    let ratio = t10.as_secs_f64() / t1.as_secs_f64();
    println!("URDF: nesting 24 -> {t1:?}, nesting 240 -> {t10:?}: ratio {ratio:.1}");
    assert!(
        ratio < 13.0,
        "10x the nesting took {ratio:.1}x the processor time"
    );
}
