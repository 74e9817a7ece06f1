//! Reading and checking the robot description (URDF) before it is handed to Rapier.
//!
//! `rapier3d-urdf` indexes links by name without checking them, so a URDF whose joint names a
//! missing link would panic inside the loader. Everything the plant relies on is checked here
//! first and reported as a [`PlantError`].

use std::path::{Path, PathBuf};

use rapier3d_urdf::urdf_rs::{self, Geometry, JointType, Robot};

use super::{LEGS, PlantError};

/// Name of the root link the plant expects.
pub const TRUNK_LINK: &str = "trunk";

/// URDF joint names of one leg, `[J1, J2, J3]`, e.g. `["FL_J1", "FL_J2", "FL_J3"]`.
pub fn joint_names(leg: usize) -> [String; 3] {
    let l = LEGS[leg];
    [format!("{l}_J1"), format!("{l}_J2"), format!("{l}_J3")]
}

/// What the plant needs to know about one joint, read from the URDF.
#[derive(Clone, Debug)]
pub struct JointSpec {
    /// URDF joint name.
    pub name: String,
    /// Index of the joint in `Robot::joints`.
    pub urdf_index: usize,
    /// Lower position limit (rad).
    pub lower: f64,
    /// Upper position limit (rad).
    pub upper: f64,
    /// Maximum torque (N m), from `<limit effort>`.
    pub effort: f64,
    /// Maximum speed (rad/s), from `<limit velocity>`.
    pub velocity: f64,
    /// Name of the child link.
    pub child: String,
}

/// The paw sphere of one leg: the sphere collision of the J3 child link.
#[derive(Clone, Debug)]
pub struct PawSpec {
    /// Name of the link carrying the paw (the J3 child).
    pub link: String,
    /// Sphere centre in that link's frame (m).
    pub center: [f64; 3],
    /// Sphere radius (m).
    pub radius: f64,
}

/// The checked description: joint specs per leg (`[leg][J1, J2, J3]`) and paws.
#[derive(Clone, Debug)]
pub struct RobotSpec {
    /// The parsed URDF.
    pub robot: Robot,
    /// Joint specs indexed `[leg][joint]`, legs in [`LEGS`] order.
    pub joints: [[JointSpec; 3]; 4],
    /// Paw spheres in [`LEGS`] order.
    pub paws: [PawSpec; 4],
    /// Sum of all link masses (kg).
    pub total_mass: f64,
}

/// Reads and checks a URDF file.
pub fn load(path: &Path) -> Result<RobotSpec, PlantError> {
    let text = std::fs::read_to_string(path).map_err(|source| PlantError::UrdfRead {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, path)
}

/// Parses and checks URDF text; `path` is only used in error messages.
pub fn parse(text: &str, path: &Path) -> Result<RobotSpec, PlantError> {
    let path_buf = path.to_path_buf();
    let robot = urdf_rs::read_from_string(text).map_err(|e| PlantError::UrdfParse {
        path: path_buf.clone(),
        message: e.to_string(),
    })?;
    check(robot, path_buf)
}

fn check(robot: Robot, path: PathBuf) -> Result<RobotSpec, PlantError> {
    let has_link = |name: &str| robot.links.iter().any(|l| l.name == name);
    if !has_link(TRUNK_LINK) {
        return Err(PlantError::MissingLink {
            path,
            link: TRUNK_LINK.to_string(),
        });
    }
    // Every joint must connect existing links (the Rapier loader would panic otherwise),
    // and every link may have at most one parent.
    let mut seen_children: Vec<&str> = Vec::with_capacity(robot.joints.len());
    for j in &robot.joints {
        for link in [&j.parent.link, &j.child.link] {
            if !has_link(link) {
                return Err(PlantError::JointLinkMissing {
                    path,
                    joint: j.name.clone(),
                    link: link.clone(),
                });
            }
        }
        if j.child.link == TRUNK_LINK || seen_children.contains(&j.child.link.as_str()) {
            return Err(PlantError::NotATree {
                path,
                link: j.child.link.clone(),
            });
        }
        seen_children.push(&j.child.link);
    }
    for l in &robot.links {
        let m = l.inertial.mass.value;
        if !(m.is_finite() && m > 0.0) {
            return Err(PlantError::BadMass {
                path,
                link: l.name.clone(),
                mass: m,
            });
        }
    }

    let mut joints: Vec<[JointSpec; 3]> = Vec::with_capacity(4);
    let mut paws: Vec<PawSpec> = Vec::with_capacity(4);
    for leg in 0..4 {
        let names = joint_names(leg);
        let mut specs: Vec<JointSpec> = Vec::with_capacity(3);
        for name in names {
            let Some((idx, j)) = robot
                .joints
                .iter()
                .enumerate()
                .find(|(_, j)| j.name == name)
            else {
                return Err(PlantError::MissingJoint { path, joint: name });
            };
            if !matches!(j.joint_type, JointType::Revolute) {
                return Err(PlantError::WrongJointType {
                    path,
                    joint: name,
                    found: format!("{:?}", j.joint_type),
                });
            }
            let lim = &j.limit;
            if !(lim.lower.is_finite()
                && lim.upper.is_finite()
                && lim.lower < lim.upper
                && lim.effort.is_finite()
                && lim.effort > 0.0
                && lim.velocity.is_finite()
                && lim.velocity > 0.0)
            {
                return Err(PlantError::BadLimit {
                    path,
                    joint: name,
                    detail: format!(
                        "lower {} upper {} effort {} velocity {}",
                        lim.lower, lim.upper, lim.effort, lim.velocity
                    ),
                });
            }
            specs.push(JointSpec {
                name,
                urdf_index: idx,
                lower: lim.lower,
                upper: lim.upper,
                effort: lim.effort,
                velocity: lim.velocity,
                child: j.child.link.clone(),
            });
        }
        let j3_child = specs[2].child.clone();
        let link = robot
            .links
            .iter()
            .find(|l| l.name == j3_child)
            .expect("checked above: every joint child exists");
        let spheres: Vec<_> = link
            .collision
            .iter()
            .filter_map(|c| match c.geometry {
                Geometry::Sphere { radius } => Some((c.origin.xyz.0, radius)),
                _ => None,
            })
            .collect();
        if spheres.len() != 1 || !(spheres[0].1 > 0.0) {
            return Err(PlantError::MissingPaw {
                path,
                link: j3_child,
            });
        }
        paws.push(PawSpec {
            link: j3_child,
            center: spheres[0].0,
            radius: spheres[0].1,
        });
        let [a, b, c]: [JointSpec; 3] = specs.try_into().expect("three joints pushed");
        joints.push([a, b, c]);
    }
    let total_mass = robot.links.iter().map(|l| l.inertial.mass.value).sum();
    let joints: [[JointSpec; 3]; 4] = joints.try_into().expect("four legs pushed");
    let paws: [PawSpec; 4] = paws.try_into().expect("four paws pushed");
    Ok(RobotSpec {
        robot,
        joints,
        paws,
        total_mass,
    })
}
