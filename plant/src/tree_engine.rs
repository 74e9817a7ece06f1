//! The tree engine ([`super::Engine::Tree`]): the checked ERS-7 URDF as a [`TreeSim`], with the
//! plant's servo law turned into joint torques and implicit damping.

// Index loops over legs and joints read better than zipped iterators here.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use super::model::{self, RobotSpec};
use super::tree::{Ground, TreeSim};
use super::{Dynamics, JointSlot, PlantConfig, PlantError};

type V = Vector3<f64>;

/// The robot as a tree of links.
pub(super) struct TreeEngine {
    sim: TreeSim,
    slots: [[JointSlot; 3]; 4],
    /// `[leg][joint]` -> index of the joint in the tree (`None` for a rigid abductor).
    index: [[Option<usize>; 3]; 4],
    paw_link: [usize; 4],
    paw_center: [V; 4],
    initial_pos: V,
    initial_rot: UnitQuaternion<f64>,
    initial_q: Vec<f64>,
    /// Joint torques of the current step (the servos' explicit spring part).
    tau: Vec<f64>,
    /// Implicit joint damping per joint: `dt kp + kd + joint_damping`, constant.
    damp: Vec<f64>,
    /// URDF link index -> tree link (`None` for a link merged into its parent).
    tree_link: Vec<Option<usize>>,
}

impl TreeEngine {
    /// Builds the tree from the checked URDF and computes the initial state: the initial pose,
    /// the trunk pitched so that the paws are level, the lowest paw `drop_height` above the
    /// ground (or the trunk fixed at `lifted_height`).
    pub(super) fn new(
        cfg: &PlantConfig,
        spec: &RobotSpec,
        slots: &[[JointSlot; 3]; 4],
    ) -> Result<Self, PlantError> {
        let robot = model::engine_robot(spec, cfg.rigid_abductors)?;
        let driven = DrivenJoints::new(cfg, spec, slots);
        let mut sim = TreeSim::from_robot(
            &robot,
            model::TRUNK_LINK,
            &driven.names,
            cfg.fixed_trunk,
            cfg.dt,
            Ground {
                friction: cfg.friction,
                restitution: cfg.restitution,
            },
            cfg.tree,
        )
        .map_err(|e| {
            PlantError::InvalidConfig(format!("the tree engine cannot use this URDF: {}", e.0))
        })?;
        let paw_link: [usize; 4] = std::array::from_fn(|leg| {
            sim.link_of_joint(driven.index[leg][2].expect("knees are always driven"))
        });
        let paw_center: [V; 4] = std::array::from_fn(|leg| V::from(spec.paws[leg].center));
        let (initial_pos, initial_rot) = if cfg.fixed_trunk {
            (
                V::new(0.0, 0.0, cfg.lifted_height),
                UnitQuaternion::identity(),
            )
        } else {
            sim.set_state(V::zeros(), UnitQuaternion::identity(), &driven.initial_q);
            let paws = std::array::from_fn(|leg| sim.point(paw_link[leg], paw_center[leg]));
            level_stance(&paws, spec, cfg.drop_height)
        };
        sim.set_state(initial_pos, initial_rot, &driven.initial_q);
        let n = driven.names.len();
        Ok(TreeEngine {
            tree_link: tree_links(spec, &driven.index, &sim),
            damp: implicit_damping(cfg, slots, &driven.index, n),
            sim,
            slots: *slots,
            index: driven.index,
            paw_link,
            paw_center,
            initial_pos,
            initial_rot,
            initial_q: driven.initial_q,
            tau: vec![0.0; n],
        })
    }
}

/// The driven joints as the tree numbers them (legs in order, hip, abductor, knee; rigid
/// abductors left out).
struct DrivenJoints {
    /// Their URDF names, in tree order.
    names: Vec<String>,
    /// `[leg][joint]` -> index in the tree (`None` for a rigid abductor).
    index: [[Option<usize>; 3]; 4],
    /// Their initial angles: the initial pose within the joints' ranges.
    initial_q: Vec<f64>,
}

impl DrivenJoints {
    /// The driven joints of `slots`.
    fn new(cfg: &PlantConfig, spec: &RobotSpec, slots: &[[JointSlot; 3]; 4]) -> DrivenJoints {
        let mut driven = DrivenJoints {
            names: Vec::new(),
            index: [[None; 3]; 4],
            initial_q: Vec::new(),
        };
        for leg in 0..4 {
            for j in 0..3 {
                let s = slots[leg][j];
                if !s.active {
                    continue;
                }
                driven.index[leg][j] = Some(driven.names.len());
                driven.names.push(spec.joints[leg][j].name.clone());
                driven
                    .initial_q
                    .push(s.within_range(cfg.initial_pose.get(leg, j)));
            }
        }
        driven
    }
}

/// The trunk pose that puts the robot, standing in its initial joint angles with the trunk at
/// the origin (paw sphere centres `paws`), on level paws: pitched about +y so that the fore-hind
/// paw line is horizontal, then raised so that the lowest paw is `drop_height` above the ground.
fn level_stance(paws: &[V; 4], spec: &RobotSpec, drop_height: f64) -> (V, UnitQuaternion<f64>) {
    let d = (paws[0] + paws[1]) * 0.5 - (paws[2] + paws[3]) * 0.5;
    // Rotating about +y by `pitch` makes the fore-hind paw line horizontal.
    let pitch = d.z.atan2(d.x);
    let rot = UnitQuaternion::from_axis_angle(&V::y_axis(), pitch);
    let min_z = (0..4)
        .map(|leg| (rot * paws[leg]).z - spec.paws[leg].radius)
        .fold(f64::INFINITY, f64::min);
    (V::new(0.0, 0.0, -min_z + drop_height), rot)
}

/// Implicit joint damping of every driven joint (tree order): the servo spring's backward-Euler
/// part `dt kp`, the servo's `kd` and the joint's own `joint_damping`.
fn implicit_damping(
    cfg: &PlantConfig,
    slots: &[[JointSlot; 3]; 4],
    index: &[[Option<usize>; 3]; 4],
    n: usize,
) -> Vec<f64> {
    let mut damp = vec![0.0; n];
    for leg in 0..4 {
        for j in 0..3 {
            if let Some(k) = index[leg][j] {
                let g = slots[leg][j].gains;
                damp[k] = cfg.dt * g.kp + g.kd + cfg.joint_damping;
            }
        }
    }
    damp
}

/// URDF link index -> tree link (`None` for a link merged into its parent). The trunk is the
/// tree's root; every other link the tree holds is moved by a joint.
fn tree_links(
    spec: &RobotSpec,
    index: &[[Option<usize>; 3]; 4],
    sim: &TreeSim,
) -> Vec<Option<usize>> {
    spec.robot
        .links
        .iter()
        .map(|l| {
            if l.name == model::TRUNK_LINK {
                return Some(0);
            }
            (0..4)
                .flat_map(|leg| (0..3).map(move |j| (leg, j)))
                .find(|&(leg, j)| spec.joints[leg][j].child == l.name)
                .and_then(|(leg, j)| index[leg][j])
                .map(|k| sim.link_of_joint(k))
        })
        .collect()
}

impl Dynamics for TreeEngine {
    fn reset(&mut self) {
        self.sim
            .set_state(self.initial_pos, self.initial_rot, &self.initial_q);
    }

    fn step(&mut self, refs: &[[f64; 3]; 4], vrefs: &[[f64; 3]; 4]) -> Result<(), &'static str> {
        for leg in 0..4 {
            for j in 0..3 {
                let Some(k) = self.index[leg][j] else {
                    continue;
                };
                let s = self.slots[leg][j];
                let e = s.spring_error(self.sim.q(k), refs[leg][j], vrefs[leg][j]);
                // kp e explicit; the spring's -kp h v+ and the damper's -kd v+ implicit
                // (`damp`, fixed at construction).
                self.tau[k] = s.gains.kp * e;
            }
        }
        if self.sim.step(&self.tau, &self.damp) {
            Ok(())
        } else {
            Err("tree state")
        }
    }

    fn joint_angle(&self, leg: usize, j: usize) -> f64 {
        self.index[leg][j].map_or(0.0, |k| self.sim.q(k))
    }

    fn joint_velocity(&self, leg: usize, j: usize) -> f64 {
        self.index[leg][j].map_or(0.0, |k| self.sim.qdot(k))
    }

    fn trunk_pose(&self) -> (Matrix3<f64>, Vector3<f64>) {
        let (r, p) = self.sim.link_pose(0);
        (*r, *p)
    }

    fn trunk_point_velocity(&self, local: [f64; 3]) -> [f64; 3] {
        self.sim.point_velocity(0, V::from(local)).into()
    }

    fn linear_momentum(&self) -> [f64; 3] {
        self.sim.momentum().0.into()
    }

    fn com(&self) -> [f64; 3] {
        self.sim.com().into()
    }

    fn link_pose(&self, link: usize) -> Option<(Matrix3<f64>, Vector3<f64>)> {
        let i = (*self.tree_link.get(link)?)?;
        let (r, p) = self.sim.link_pose(i);
        Some((*r, *p))
    }

    fn paw_position(&self, leg: usize) -> [f64; 3] {
        self.sim
            .point(self.paw_link[leg], self.paw_center[leg])
            .into()
    }
}
