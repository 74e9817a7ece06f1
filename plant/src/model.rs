//! Reading and checking the robot description (URDF) before it is handed to Rapier.
//!
//! `rapier3d-urdf` indexes links by name without checking them, so a URDF whose joint names a
//! missing link would panic inside the loader. Everything the plant relies on is checked here
//! first and reported as a [`PlantError`].

// Index loops over legs and axes read better than zipped iterators here.
#![allow(clippy::needless_range_loop)]

use std::path::{Path, PathBuf};

use rapier3d_urdf::urdf_rs::{Geometry, JointType, Robot};

/// The URDF parser the model is read with, for code that reads [`RobotSpec::robot`].
pub use rapier3d_urdf::urdf_rs;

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

/// The largest URDF file read: 16 MiB (models/ers7.urdf is 7 kB; meshes are separate files).
pub const URDF_LIMIT: u64 = 16 << 20;

/// Reads (at most [`URDF_LIMIT`] bytes) and checks a URDF file.
pub fn load(path: &Path) -> Result<RobotSpec, PlantError> {
    use std::io::Read;
    let read_error = |source| PlantError::UrdfRead {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(read_error)?;
    let bytes = file.metadata().map_err(read_error)?.len();
    let too_large = |bytes| PlantError::UrdfTooLarge {
        path: path.to_path_buf(),
        bytes,
        limit: URDF_LIMIT,
    };
    if bytes > URDF_LIMIT {
        return Err(too_large(bytes));
    }
    let mut text = String::new();
    file.take(URDF_LIMIT + 1)
        .read_to_string(&mut text)
        .map_err(read_error)?;
    if text.len() as u64 > URDF_LIMIT {
        return Err(too_large(text.len() as u64));
    }
    parse(&text, path)
}

/// Parses and checks URDF text, after the bounds of [`xml_bounds::check`]; `path` is only used in error
/// messages.
pub fn parse(text: &str, path: &Path) -> Result<RobotSpec, PlantError> {
    let path_buf = path.to_path_buf();
    xml_bounds::check(text).map_err(|e| {
        let (line, column) = e.position();
        match e {
            xml_bounds::BoundError::Malformed { message, .. } => PlantError::UrdfParse {
                path: path_buf.clone(),
                message: format!("line {line}, column {column}: {message}"),
            },
            bound => PlantError::UrdfBound {
                path: path_buf.clone(),
                line,
                column,
                problem: bound.to_string(),
            },
        }
    })?;
    let robot = urdf_rs::read_from_string(text).map_err(|e| PlantError::UrdfParse {
        path: path_buf.clone(),
        message: e.to_string(),
    })?;
    check(robot, path_buf)
}

/// Checks the parsed URDF and reads what the plant needs from it: the links form a tree under
/// the trunk with positive masses, and every leg is a chain of three revolute joints ending in a
/// paw sphere.
fn check(robot: Robot, path: PathBuf) -> Result<RobotSpec, PlantError> {
    check_tree(&robot, &path)?;
    check_masses(&robot, &path)?;
    let mut joints: Vec<[JointSpec; 3]> = Vec::with_capacity(4);
    let mut paws: Vec<PawSpec> = Vec::with_capacity(4);
    for leg in 0..4 {
        let specs = leg_joints(&robot, leg, &path)?;
        paws.push(paw(&robot, &specs[2].child, &path)?);
        joints.push(specs);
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

/// The links form a tree under the trunk: the trunk exists, every joint connects existing links
/// (the Rapier loader would panic otherwise), and no link has two parents or the trunk one.
fn check_tree(robot: &Robot, path: &Path) -> Result<(), PlantError> {
    let path = || path.to_path_buf();
    let has_link = |name: &str| robot.links.iter().any(|l| l.name == name);
    if !has_link(TRUNK_LINK) {
        return Err(PlantError::MissingLink {
            path: path(),
            link: TRUNK_LINK.to_string(),
        });
    }
    let mut seen_children: Vec<&str> = Vec::with_capacity(robot.joints.len());
    for j in &robot.joints {
        for link in [&j.parent.link, &j.child.link] {
            if !has_link(link) {
                return Err(PlantError::JointLinkMissing {
                    path: path(),
                    joint: j.name.clone(),
                    link: link.clone(),
                });
            }
        }
        if j.child.link == TRUNK_LINK || seen_children.contains(&j.child.link.as_str()) {
            return Err(PlantError::NotATree {
                path: path(),
                link: j.child.link.clone(),
            });
        }
        seen_children.push(&j.child.link);
    }
    Ok(())
}

/// Every link has a finite, positive mass.
fn check_masses(robot: &Robot, path: &Path) -> Result<(), PlantError> {
    for l in &robot.links {
        let m = l.inertial.mass.value;
        if !(m.is_finite() && m > 0.0) {
            return Err(PlantError::BadMass {
                path: path.to_path_buf(),
                link: l.name.clone(),
                mass: m,
            });
        }
    }
    Ok(())
}

/// The three joints of leg `leg`, checked: revolute with sound limits, and a chain trunk -J1->
/// shoulder -J2-> upper leg -J3-> lower leg (with the paw).
fn leg_joints(robot: &Robot, leg: usize, path: &Path) -> Result<[JointSpec; 3], PlantError> {
    let mut specs: Vec<JointSpec> = Vec::with_capacity(3);
    for name in joint_names(leg) {
        specs.push(leg_joint(robot, name, path)?);
    }
    for (k, spec) in specs.iter().enumerate() {
        let expected = if k == 0 {
            TRUNK_LINK.to_string()
        } else {
            specs[k - 1].child.clone()
        };
        let found = &robot.joints[spec.urdf_index].parent.link;
        if *found != expected {
            return Err(PlantError::WrongLegChain {
                path: path.to_path_buf(),
                joint: spec.name.clone(),
                expected,
                found: found.clone(),
            });
        }
    }
    Ok(specs.try_into().expect("three joints pushed"))
}

/// URDF joint `name`: it exists, is revolute, and has finite limits with lower < upper and a
/// positive effort and velocity.
fn leg_joint(robot: &Robot, name: String, path: &Path) -> Result<JointSpec, PlantError> {
    let path = || path.to_path_buf();
    let Some((idx, j)) = robot
        .joints
        .iter()
        .enumerate()
        .find(|(_, j)| j.name == name)
    else {
        return Err(PlantError::MissingJoint {
            path: path(),
            joint: name,
        });
    };
    if !matches!(j.joint_type, JointType::Revolute) {
        return Err(PlantError::WrongJointType {
            path: path(),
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
            path: path(),
            joint: name,
            detail: format!(
                "lower {} upper {} effort {} velocity {}",
                lim.lower, lim.upper, lim.effort, lim.velocity
            ),
        });
    }
    Ok(JointSpec {
        name,
        urdf_index: idx,
        lower: lim.lower,
        upper: lim.upper,
        effort: lim.effort,
        velocity: lim.velocity,
        child: j.child.link.clone(),
    })
}

/// The paw of a leg: the one collision sphere (of positive radius) of its lower leg `link`.
fn paw(robot: &Robot, link: &str, path: &Path) -> Result<PawSpec, PlantError> {
    let lower_leg = robot
        .links
        .iter()
        .find(|l| l.name == link)
        .expect("checked above: every joint child exists");
    let spheres: Vec<_> = lower_leg
        .collision
        .iter()
        .filter_map(|c| match c.geometry {
            Geometry::Sphere { radius } => Some((c.origin.xyz.0, radius)),
            _ => None,
        })
        .collect();
    if spheres.len() != 1 || spheres[0].1.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err(PlantError::MissingPaw {
            path: path.to_path_buf(),
            link: link.to_string(),
        });
    }
    Ok(PawSpec {
        link: link.to_string(),
        center: spheres[0].0,
        radius: spheres[0].1,
    })
}

type M3 = [[f64; 3]; 3];

fn rpy_matrix(rpy: [f64; 3]) -> M3 {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    // URDF: R = Rz(yaw) Ry(pitch) Rx(roll).
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

/// Inertia of one link about a point `about`, in its link frame, as a full matrix.
fn inertia_about(inertial: &urdf_rs::Inertial, offset: [f64; 3], about: [f64; 3]) -> M3 {
    let i = &inertial.inertia;
    let local = [
        [i.ixx, i.ixy, i.ixz],
        [i.ixy, i.iyy, i.iyz],
        [i.ixz, i.iyz, i.izz],
    ];
    let r = rpy_matrix(inertial.origin.rpy.0);
    let mut rot = [[0.0; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            for k in 0..3 {
                for l in 0..3 {
                    rot[a][b] += r[a][k] * local[k][l] * r[b][l];
                }
            }
        }
    }
    let c = inertial.origin.xyz.0;
    let d = [
        c[0] + offset[0] - about[0],
        c[1] + offset[1] - about[1],
        c[2] + offset[2] - about[2],
    ];
    let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    let m = inertial.mass.value;
    for a in 0..3 {
        for b in 0..3 {
            let delta = if a == b { d2 } else { 0.0 };
            rot[a][b] += m * (delta - d[a] * d[b]);
        }
    }
    rot
}

/// The robot as an engine builds it: the checked URDF, with the abductors merged into their
/// shoulders when `rigid_abductors` (see [`merge_abductors`]).
pub(crate) fn engine_robot(spec: &RobotSpec, rigid_abductors: bool) -> Result<Robot, PlantError> {
    if rigid_abductors {
        merge_abductors(spec)
    } else {
        Ok(spec.robot.clone())
    }
}

/// Returns a copy of the URDF in which every abductor (J2) is rigid at 0: each J2 child (the
/// upper leg) is merged into the J2 parent (the shoulder), masses, centres of mass and inertias
/// combined exactly, its collisions and visuals moved over, and J3 re-attached to the shoulder.
/// This removes 4 links and 4 degrees of freedom from the multibody (faster steps); it needs J2
/// origins without rotation (true for `models/ers7.urdf`).
pub fn merge_abductors(spec: &RobotSpec) -> Result<Robot, PlantError> {
    let mut robot = spec.robot.clone();
    for leg in 0..4 {
        let j2_name = &spec.joints[leg][1].name;
        let j3_name = &spec.joints[leg][2].name;
        let j2i = robot
            .joints
            .iter()
            .position(|j| &j.name == j2_name)
            .expect("checked J2 exists");
        let j2 = robot.joints[j2i].clone();
        if j2.origin.rpy.0 != [0.0; 3] {
            return Err(PlantError::InvalidConfig(format!(
                "rigid_abductors needs joint {j2_name} to have an origin without rotation (rpy = 0); set rigid_abductors = false"
            )));
        }
        let t = j2.origin.xyz.0;
        let si = robot
            .links
            .iter()
            .position(|l| l.name == j2.parent.link)
            .expect("checked");
        let ui = robot
            .links
            .iter()
            .position(|l| l.name == j2.child.link)
            .expect("checked");
        if robot
            .joints
            .iter()
            .any(|j| j.parent.link == robot.links[ui].name && &j.name != j3_name)
        {
            return Err(PlantError::InvalidConfig(format!(
                "rigid_abductors: link {} carries joints other than {j3_name}; set rigid_abductors = false",
                robot.links[ui].name
            )));
        }
        let s_in = robot.links[si].inertial.clone();
        let u_in = robot.links[ui].inertial.clone();
        let (ms, mu) = (s_in.mass.value, u_in.mass.value);
        let cs = s_in.origin.xyz.0;
        let cu = u_in.origin.xyz.0;
        let m = ms + mu;
        let com: [f64; 3] = std::array::from_fn(|k| (ms * cs[k] + mu * (cu[k] + t[k])) / m);
        let a = inertia_about(&s_in, [0.0; 3], com);
        let b = inertia_about(&u_in, t, com);
        let mut merged = s_in.clone();
        merged.mass.value = m;
        merged.origin.xyz.0 = com;
        merged.origin.rpy.0 = [0.0; 3];
        merged.inertia.ixx = a[0][0] + b[0][0];
        merged.inertia.iyy = a[1][1] + b[1][1];
        merged.inertia.izz = a[2][2] + b[2][2];
        merged.inertia.ixy = a[0][1] + b[0][1];
        merged.inertia.ixz = a[0][2] + b[0][2];
        merged.inertia.iyz = a[1][2] + b[1][2];
        let mut upper = robot.links[ui].clone();
        for c in &mut upper.collision {
            for k in 0..3 {
                c.origin.xyz.0[k] += t[k];
            }
        }
        for v in &mut upper.visual {
            for k in 0..3 {
                v.origin.xyz.0[k] += t[k];
            }
        }
        let shoulder = &mut robot.links[si];
        shoulder.inertial = merged;
        shoulder.collision.extend(upper.collision);
        shoulder.visual.extend(upper.visual);
        let shoulder_name = shoulder.name.clone();
        let j3 = robot
            .joints
            .iter_mut()
            .find(|j| &j.name == j3_name)
            .expect("checked J3 exists");
        j3.parent.link = shoulder_name;
        for k in 0..3 {
            j3.origin.xyz.0[k] += t[k];
        }
        robot.links.remove(ui);
        robot.joints.remove(j2i);
    }
    Ok(robot)
}

/// Name of the trunk part that carries leg `leg` when the trunk is split (see [`split_trunk`]).
/// The FL part keeps the name [`TRUNK_LINK`] (and the trunk's collision box).
pub fn trunk_part_name(leg: usize) -> String {
    if leg == 0 {
        TRUNK_LINK.to_string()
    } else {
        format!("{TRUNK_LINK}_{}", LEGS[leg])
    }
}

/// Prefix of the fixed joints that weld the trunk parts together.
pub const WELD_PREFIX: &str = "trunk_weld_";

/// Splits the trunk into four coincident parts, one per leg, each with a quarter of the trunk's
/// mass and inertia about the same centre of mass (so together they are exactly the trunk),
/// and welds parts FR, HL and HR to the FL part (which keeps the name `trunk` and the collision
/// box) with fixed joints named [`WELD_PREFIX`]`<leg>`. Leg `leg`'s J1 then hangs from part
/// `leg`. The plant makes every leg (its part, shoulder, upper and lower leg) one multibody and
/// the welds impulse joints: four small multibodies instead of one big one.
pub fn split_trunk(robot: &Robot, spec: &RobotSpec) -> Result<Robot, PlantError> {
    let mut robot = robot.clone();
    let ti = robot
        .links
        .iter()
        .position(|l| l.name == TRUNK_LINK)
        .ok_or_else(|| PlantError::InvalidConfig("split_trunk: no trunk link".into()))?;
    let mut quarter = robot.links[ti].clone();
    {
        let i = &mut quarter.inertial;
        i.mass.value *= 0.25;
        i.inertia.ixx *= 0.25;
        i.inertia.iyy *= 0.25;
        i.inertia.izz *= 0.25;
        i.inertia.ixy *= 0.25;
        i.inertia.ixz *= 0.25;
        i.inertia.iyz *= 0.25;
    }
    robot.links[ti].inertial = quarter.inertial.clone();
    quarter.collision.clear();
    quarter.visual.clear();
    let j1_name = &spec.joints[0][0].name;
    let template = robot
        .joints
        .iter()
        .find(|j| &j.name == j1_name)
        .cloned()
        .ok_or_else(|| PlantError::InvalidConfig(format!("split_trunk: no joint {j1_name}")))?;
    for leg in 1..4 {
        let name = trunk_part_name(leg);
        let mut part = quarter.clone();
        part.name = name.clone();
        robot.links.push(part);
        let mut weld = template.clone();
        weld.name = format!("{WELD_PREFIX}{}", LEGS[leg]);
        weld.joint_type = JointType::Fixed;
        weld.origin = Default::default();
        weld.parent.link = TRUNK_LINK.to_string();
        weld.child.link = name.clone();
        robot.joints.push(weld);
        let j1 = &spec.joints[leg][0].name;
        let j = robot
            .joints
            .iter_mut()
            .find(|j| &j.name == j1)
            .ok_or_else(|| PlantError::InvalidConfig(format!("split_trunk: no joint {j1}")))?;
        if j.parent.link != TRUNK_LINK {
            return Err(PlantError::InvalidConfig(format!(
                "split_trunk needs joint {j1} to hang from the trunk; set per_leg_multibodies = false"
            )));
        }
        j.parent.link = name;
    }
    Ok(robot)
}
