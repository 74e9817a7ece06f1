//! The Rapier engine ([`super::Engine::Rapier`], the default): the URDF loaded by
//! `rapier3d-urdf` into one Rapier multibody (reduced coordinates), or one per leg with
//! [`PlantConfig::per_leg_multibodies`], on a ground half-space.
//!
//! The trunk is built with its body frame at its centre of mass (the URDF's trunk frame is 38 mm
//! from it; see [`recenter_trunk`]): Rapier 0.36 integrates a floating multibody root's free
//! joint with the root's linear velocity as the velocity of the body frame's origin, but its
//! Jacobians and the rigid body's `linvel` take it as the centre of mass's. With the two points
//! apart, a rotating trunk gained momentum from nowhere: kicking in free flight for 0.35 s, the
//! robot's centre of mass left its ballistic parabola by 4.5 mm (3.1 mm sideways). With the frame
//! at the centre of mass both readings agree and the error is gone (test
//! `plant_free_flight`). The sensors still report the URDF trunk frame.

// Index loops over legs and joints read better than zipped iterators here.
#![allow(clippy::needless_range_loop)]

use ::nalgebra::{Matrix3, Vector3};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLinkHandle, UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use super::model::{self, RobotSpec};
use super::{Dynamics, JointSlot, LEGS, PlantConfig, PlantError, STANDARD_GRAVITY, ServoModel};

/// Where a driven joint lives in Rapier.
#[derive(Clone, Copy, Debug)]
struct RapierJoint {
    /// The multibody the joint is in.
    multibody: MultibodyIndex,
    /// Link id inside that multibody.
    link: usize,
}

/// The Rapier state that `reset` restores.
#[derive(Clone)]
struct World {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibodies: MultibodyJointSet,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    ccd: CCDSolver,
    soft_bodies: SoftBodySet,
}

/// The robot in a Rapier world.
pub(super) struct RapierEngine {
    cfg: PlantConfig,
    world: World,
    initial: World,
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    gravity: Vector,
    /// The multibodies of the robot (one, or one per leg with `per_leg_multibodies`).
    multibodies: Vec<MultibodyIndex>,
    /// The trunk body (with `per_leg_multibodies`: the FL quarter, whose frame is the trunk's).
    trunk: RigidBodyHandle,
    /// Every body making up the trunk (one, or the four quarters).
    trunk_parts: Vec<RigidBodyHandle>,
    /// `[leg][joint]`, `None` exactly for the joints that are not driven (rigid abductors).
    joints: [[Option<RapierJoint>; 3]; 4],
    slots: [[JointSlot; 3]; 4],
    paw_body: [RigidBodyHandle; 4],
    paw_center: [Vector; 4],
    paw_radius: [f64; 4],
    /// (body, mass, local centre of mass) of every link, for the whole-robot CoM.
    masses: Vec<(RigidBodyHandle, f64, Vector)>,
    total_mass: f64,
    /// URDF link index -> its body (`None` for a link merged into its parent).
    link_bodies: Vec<Option<RigidBodyHandle>>,
    /// The trunk's centre of mass in the URDF trunk frame: the trunk body's frame is the URDF's
    /// shifted by this (see [`recenter_trunk`]).
    trunk_com: Vector,
}

fn v3(v: Vector) -> [f64; 3] {
    [v.x as f64, v.y as f64, v.z as f64]
}

/// A point or vector of the URDF (f64) in Rapier's precision.
fn vector(a: [f64; 3]) -> Vector {
    Vector::new(a[0] as Real, a[1] as Real, a[2] as Real)
}

/// Every driven joint `(leg, joint, where it is)`, legs in order, hip to knee.
fn driven(
    joints: &[[Option<RapierJoint>; 3]; 4],
) -> impl Iterator<Item = (usize, usize, RapierJoint)> + '_ {
    (0..4).flat_map(move |leg| (0..3).filter_map(move |j| joints[leg][j].map(|rj| (leg, j, rj))))
}

impl World {
    /// An empty world: no bodies, no contacts yet.
    fn empty() -> World {
        World {
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibodies: MultibodyJointSet::new(),
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::default(),
            narrow_phase: NarrowPhase::new(),
            ccd: CCDSolver::new(),
            soft_bodies: SoftBodySet::default(),
        }
    }

    /// Inserts the loaded robot: one multibody (self-contacts off), or with `per_leg` one per leg
    /// (see [`insert_per_leg`]). Returns the link handles in loader order.
    fn insert_robot(
        &mut self,
        urdf: UrdfRobot,
        robot: &rapier3d_urdf::urdf_rs::Robot,
        per_leg: bool,
    ) -> Vec<UrdfLinkHandle> {
        if per_leg {
            insert_per_leg(
                urdf,
                robot,
                &mut self.bodies,
                &mut self.colliders,
                &mut self.impulse_joints,
                &mut self.multibodies,
            )
        } else {
            urdf.insert_using_multibody_joints(
                &mut self.bodies,
                &mut self.colliders,
                &mut self.multibodies,
                UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
            )
            .links
        }
    }

    /// Inserts the ground: the half-space z <= 0 (collision group 2, touching everything).
    fn insert_ground(&mut self, friction: Real, restitution: Real) {
        let ground_body = self.bodies.insert(RigidBodyBuilder::fixed());
        self.colliders.insert_with_parent(
            ColliderBuilder::new(SharedShape::halfspace(Vector::Z))
                .friction(friction)
                .restitution(restitution)
                .collision_groups(InteractionGroups::new(
                    Group::GROUP_2,
                    Group::ALL,
                    InteractionTestMode::And,
                )),
            ground_body,
            &mut self.bodies,
        );
    }

    /// Multibody `mbi` of the robot.
    fn multibody_mut(&mut self, mbi: MultibodyIndex) -> &mut Multibody {
        self.multibodies
            .get_multibody_mut(mbi)
            .expect("multibody exists")
    }

    /// The multibody link of driven joint `rj`.
    fn link_mut(&mut self, rj: RapierJoint) -> &mut MultibodyLink {
        self.multibody_mut(rj.multibody)
            .link_mut(rj.link)
            .expect("link exists")
    }
}

/// How `rapier3d-urdf` loads the robot: colliders from the collision shapes with the plant's
/// friction and restitution, the URDF's masses and inertias, never-sleeping bodies, and the
/// trunk fixed with `fixed_trunk`.
fn loader_options(cfg: &PlantConfig) -> UrdfLoaderOptions {
    UrdfLoaderOptions {
        create_colliders_from_collision_shapes: true,
        create_colliders_from_visual_shapes: false,
        apply_imported_mass_props: true,
        enable_joint_collisions: false,
        make_roots_fixed: cfg.fixed_trunk,
        squeeze_empty_fixed_links: false,
        // Robot colliders touch only the ground (group 2), never each other: with
        // `per_leg_multibodies` a paw and the trunk are in different multibodies, whose
        // mutual contacts the self-contact switch would not cover.
        collider_blueprint: ColliderBuilder::default()
            .density(0.0)
            .friction(cfg.friction as Real)
            .restitution(cfg.restitution as Real)
            .collision_groups(InteractionGroups::new(
                Group::GROUP_1,
                Group::GROUP_2,
                InteractionTestMode::And,
            )),
        rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
        ..Default::default()
    }
}

/// The URDF as this engine loads it: abductors merged with `rigid_abductors`, the trunk's frame
/// moved to its centre of mass (see [`recenter_trunk`]; returned too), and the trunk split per
/// leg with `per_leg_multibodies`.
fn rapier_robot(
    cfg: &PlantConfig,
    spec: &RobotSpec,
) -> Result<(rapier3d_urdf::urdf_rs::Robot, [f64; 3]), PlantError> {
    let robot = model::engine_robot(spec, cfg.rigid_abductors)?;
    let (robot, trunk_com) = recenter_trunk(robot)?;
    let robot = if cfg.per_leg_multibodies {
        model::split_trunk(&robot, spec)?
    } else {
        robot
    };
    Ok((robot, trunk_com))
}

/// The step's solver settings from the plant's.
fn integration_parameters(cfg: &PlantConfig) -> IntegrationParameters {
    IntegrationParameters {
        dt: cfg.dt as Real,
        num_solver_iterations: cfg.solver_iterations,
        num_internal_stabilization_iterations: cfg.stabilization_iterations,
        num_internal_pgs_iterations: cfg.pgs_iterations,
        friction_in_bias_pass: cfg.friction_in_bias_pass,
        // Nothing here is fast enough to tunnel: 1 ms steps, 17 mm paws.
        max_ccd_substeps: 0,
        // Contact recycling keeps contact points until a pair moved 5 cm: too coarse for
        // paws that roll and lift every step; ball-halfspace contacts are cheap to redo.
        contact_recycling: false,
        ..Default::default()
    }
}

/// Which of the loader's links (indices into `UrdfRobot::links`, the same as into the link
/// handles the insertion returns) is which element of the robot.
struct LoaderLinks {
    /// The trunk (with `per_leg_multibodies`: the FL quarter, whose frame is the trunk's).
    trunk: usize,
    /// The child link of every joint `[leg][joint]` (0 for a rigid abductor).
    joint_child: [[usize; 3]; 4],
    /// Every part of the trunk: the trunk, or its four quarters.
    trunk_parts: Vec<usize>,
    /// (link, mass, centre of mass in the link frame) of every loaded link.
    masses: Vec<(usize, f64, [f64; 3])>,
    /// The link of every link of the checked URDF (`None` for one merged away).
    of_urdf_link: Vec<Option<usize>>,
}

impl LoaderLinks {
    /// Finds the links of `robot` (the URDF as loaded into `urdf`) and of the checked URDF
    /// `spec`; an element the loader dropped is an error.
    fn find(
        urdf: &UrdfRobot,
        robot: &rapier3d_urdf::urdf_rs::Robot,
        spec: &RobotSpec,
        cfg: &PlantConfig,
    ) -> Result<LoaderLinks, PlantError> {
        let link_index_of = |name: &str| -> Option<usize> {
            let urdf_idx = robot.links.iter().position(|l| l.name == name)?;
            urdf.links
                .iter()
                .position(|l| l.urdf_link_index == urdf_idx)
        };
        let dropped = |name: &str| PlantError::InvalidConfig(format!("loader dropped link {name}"));
        let trunk = link_index_of(model::TRUNK_LINK)
            .ok_or_else(|| PlantError::InvalidConfig("loader dropped the trunk link".into()))?;
        let mut joint_child = [[0usize; 3]; 4];
        for (leg, specs) in spec.joints.iter().enumerate() {
            for (j, js) in specs.iter().enumerate() {
                if j == 1 && cfg.rigid_abductors {
                    continue;
                }
                joint_child[leg][j] = link_index_of(&js.child).ok_or_else(|| dropped(&js.child))?;
            }
        }
        let masses = robot
            .links
            .iter()
            .filter_map(|l| {
                link_index_of(&l.name).map(|i| (i, l.inertial.mass.value, l.inertial.origin.xyz.0))
            })
            .collect();
        let of_urdf_link = spec
            .robot
            .links
            .iter()
            .map(|l| link_index_of(&l.name))
            .collect();
        let trunk_parts = if cfg.per_leg_multibodies {
            (0..4)
                .map(|leg| {
                    let name = model::trunk_part_name(leg);
                    link_index_of(&name).ok_or_else(|| dropped(&name))
                })
                .collect::<Result<_, _>>()?
        } else {
            vec![trunk]
        };
        Ok(LoaderLinks {
            trunk,
            joint_child,
            trunk_parts,
            masses,
            of_urdf_link,
        })
    }
}

/// The paws: the body of every leg's lower leg (the knee's child) and its paw sphere's centre
/// in that body's frame. The loader must have made the paw collider.
fn paws(
    handles: &[UrdfLinkHandle],
    loaded: &LoaderLinks,
    spec: &RobotSpec,
) -> Result<([RigidBodyHandle; 4], [Vector; 4]), PlantError> {
    let lower_leg = |leg: usize| &handles[loaded.joint_child[leg][2]];
    for leg in 0..4 {
        // The J3 child has exactly one collider: the paw sphere (checked in `model`).
        if lower_leg(leg).colliders.is_empty() {
            return Err(PlantError::InvalidConfig(format!(
                "the loader made no paw collider for leg {}",
                LEGS[leg]
            )));
        }
    }
    Ok((
        std::array::from_fn(|leg| lower_leg(leg).body),
        std::array::from_fn(|leg| vector(spec.paws[leg].center)),
    ))
}

/// The robot's multibodies: those holding a trunk part (one, or one per leg), in the order of
/// the parts.
fn robot_multibodies(
    multibodies: &MultibodyJointSet,
    trunk_parts: &[RigidBodyHandle],
) -> Result<Vec<MultibodyIndex>, PlantError> {
    let mut robot_multibodies = Vec::new();
    for &part in trunk_parts {
        let mb = multibodies
            .rigid_body_link(part)
            .ok_or_else(|| PlantError::InvalidConfig("the trunk is not in a multibody".into()))?
            .multibody;
        if !robot_multibodies.contains(&mb) {
            robot_multibodies.push(mb);
        }
    }
    Ok(robot_multibodies)
}

/// Where every driven joint (`slots[leg][joint].active`) is: the multibody link of its child,
/// in one of the robot's multibodies.
fn driven_joints(
    multibodies: &MultibodyJointSet,
    robot_multibodies: &[MultibodyIndex],
    handles: &[UrdfLinkHandle],
    loaded: &LoaderLinks,
    spec: &RobotSpec,
    slots: &[[JointSlot; 3]; 4],
) -> Result<[[Option<RapierJoint>; 3]; 4], PlantError> {
    let mut rjoints = [[None; 3]; 4];
    for leg in 0..4 {
        for j in 0..3 {
            if !slots[leg][j].active {
                continue;
            }
            let body = handles[loaded.joint_child[leg][j]].body;
            let mb_link = multibodies.rigid_body_link(body).ok_or_else(|| {
                PlantError::InvalidConfig(format!(
                    "joint {} is not part of a multibody",
                    spec.joints[leg][j].name
                ))
            })?;
            if !robot_multibodies.contains(&mb_link.multibody) {
                return Err(PlantError::InvalidConfig(format!(
                    "joint {} is in a multibody without a trunk part",
                    spec.joints[leg][j].name
                )));
            }
            rjoints[leg][j] = Some(RapierJoint {
                multibody: mb_link.multibody,
                link: mb_link.id,
            });
        }
    }
    Ok(rjoints)
}

impl RapierEngine {
    /// Builds the Rapier world from the checked URDF and puts the robot in its initial pose.
    pub(super) fn new(
        cfg: &PlantConfig,
        spec: &RobotSpec,
        slots: &[[JointSlot; 3]; 4],
    ) -> Result<Self, PlantError> {
        let (robot, trunk_com) = rapier_robot(cfg, spec)?;
        let mesh_dir = cfg
            .urdf
            .label()
            .parent()
            .map(|p| p.to_path_buf())
            .unwrap_or_default();
        let mut urdf = UrdfRobot::from_robot(&robot, loader_options(cfg), &mesh_dir);
        let loaded = LoaderLinks::find(&urdf, &robot, spec, cfg)?;
        if cfg.per_leg_multibodies && cfg.fixed_trunk {
            // The loader fixes only the URDF root; fix every trunk part.
            for &i in &loaded.trunk_parts {
                urdf.links[i]
                    .body
                    .set_body_type(RigidBodyType::Fixed, false);
            }
        }
        let mut world = World::empty();
        let handles = world.insert_robot(urdf, &robot, cfg.per_leg_multibodies);
        let trunk_parts: Vec<RigidBodyHandle> = loaded
            .trunk_parts
            .iter()
            .map(|&i| handles[i].body)
            .collect();
        world.insert_ground(cfg.friction as Real, cfg.restitution as Real);
        let (paw_body, paw_center) = paws(&handles, &loaded, spec)?;
        let multibodies = robot_multibodies(&world.multibodies, &trunk_parts)?;
        let joints = driven_joints(
            &world.multibodies,
            &multibodies,
            &handles,
            &loaded,
            spec,
            slots,
        )?;
        let mut engine = RapierEngine {
            initial: world.clone(),
            world,
            pipeline: PhysicsPipeline::new(),
            params: integration_parameters(cfg),
            gravity: Vector::new(0.0, 0.0, -STANDARD_GRAVITY as Real),
            multibodies,
            trunk: handles[loaded.trunk].body,
            trunk_parts,
            joints,
            slots: *slots,
            paw_body,
            paw_center,
            paw_radius: std::array::from_fn(|i| spec.paws[i].radius),
            masses: (loaded.masses.iter())
                .map(|&(i, m, c)| (handles[i].body, m, vector(c)))
                .collect(),
            total_mass: spec.total_mass,
            link_bodies: (loaded.of_urdf_link.iter())
                .map(|i| i.map(|i| handles[i].body))
                .collect(),
            trunk_com: vector(trunk_com),
            cfg: cfg.clone(),
        };
        engine.pose_initial();
        engine.initial = engine.world.clone();
        Ok(engine)
    }

    /// Puts the freshly built world in the initial pose: joint angles, trunk pitched so that
    /// the paws are level, lowest paw `drop_height` above the ground (or the trunk fixed at
    /// `lifted_height`); servo motors configured; Rapier's default multibody damping replaced
    /// by `joint_damping`.
    fn pose_initial(&mut self) {
        let refs = self.set_initial_joint_angles();
        if !self.cfg.fixed_trunk {
            // First with the trunk at the origin, to find where the paws are.
            self.place_trunk(Pose::IDENTITY);
            let stance = self.level_stance();
            self.place_trunk(stance);
        } else {
            let lifted = Vector::new(0.0, 0.0, self.cfg.lifted_height as Real);
            self.place_trunk(Pose::from_translation(lifted));
        }
        self.attach_servos(&refs);
    }

    /// Sets every driven joint to its initial angle (the initial pose within its range) and its
    /// damping (none on the roots; `joint_damping`, plus the servo's `kd` for implicit springs,
    /// on the leg joints). Returns the angles, the servos' first references.
    fn set_initial_joint_angles(&mut self) -> [[f64; 3]; 4] {
        let w = &mut self.world;
        for &mbi in &self.multibodies {
            w.multibody_mut(mbi).damping_mut().fill(0.0);
        }
        let mut refs = [[0.0f64; 3]; 4];
        let mut disp: Vec<Vec<Real>> = self
            .multibodies
            .iter()
            .map(|&mbi| vec![0.0; w.multibodies.get_multibody(mbi).expect("exists").ndofs()])
            .collect();
        for (leg, j, rj) in driven(&self.joints) {
            let slot = self.slots[leg][j];
            let k = self
                .multibodies
                .iter()
                .position(|&m| m == rj.multibody)
                .expect("slot multibody is listed");
            let mb = w.multibody_mut(rj.multibody);
            let dof = mb.link(rj.link).expect("link exists").assembly_id();
            let q = slot.within_range(self.cfg.initial_pose.get(leg, j));
            disp[k][dof] = q as Real;
            let servo_kd = match self.cfg.servo_model {
                ServoModel::MotorConstraint => 0.0,
                ServoModel::ImplicitSpring => slot.gains.kd,
            };
            mb.damping_mut()[dof] = (self.cfg.joint_damping + servo_kd) as Real;
            refs[leg][j] = q;
        }
        for (k, &mbi) in self.multibodies.iter().enumerate() {
            w.multibody_mut(mbi).apply_displacements(&disp[k]);
        }
        refs
    }

    /// Puts the URDF trunk frame of every trunk part at `pose` and the legs after it.
    fn place_trunk(&mut self, pose: Pose) {
        let body_from_frame = Pose::from_translation(self.trunk_com);
        let w = &mut self.world;
        for &part in &self.trunk_parts {
            w.bodies[part].set_position(pose * body_from_frame, true);
        }
        for &mbi in &self.multibodies {
            let mb = w
                .multibodies
                .get_multibody_mut(mbi)
                .expect("multibody exists");
            mb.forward_kinematics(&w.bodies, true);
            mb.update_rigid_bodies(&mut w.bodies, true);
        }
    }

    /// The trunk pose that puts the robot, placed at the origin, on level paws: pitched about y
    /// so that fore and hind paw centres are at the same height, then raised so that the lowest
    /// paw is `drop_height` above the ground.
    fn level_stance(&self) -> Pose {
        let bodies = &self.world.bodies;
        let paw = |leg: usize| bodies[self.paw_body[leg]].position() * self.paw_center[leg];
        let fore = (paw(0) + paw(1)) * 0.5;
        let hind = (paw(2) + paw(3)) * 0.5;
        let d = fore - hind;
        // Rotation about +y by `pitch` lowers the nose for pitch > 0; we need the paw line
        // horizontal: rotate by the angle that brings d.z to 0.
        let pitch = d.z.atan2(d.x);
        let rot = Pose::from_rotation(Rotation::from_axis_angle(Vector::Y, pitch));
        let mut min_z = Real::MAX;
        for leg in 0..4 {
            let p = rot * paw(leg);
            min_z = min_z.min(p.z - self.paw_radius[leg] as Real);
        }
        let lift = -min_z + self.cfg.drop_height as Real;
        Pose::from_translation(Vector::new(0.0, 0.0, lift)) * rot
    }

    /// The servos at their first references `refs`: implicit joint springs, or force-based
    /// joint motors limited to the joint's max torque.
    fn attach_servos(&mut self, refs: &[[f64; 3]; 4]) {
        for (leg, j, rj) in driven(&self.joints) {
            let slot = self.slots[leg][j];
            let link = self.world.link_mut(rj);
            if self.cfg.servo_model == ServoModel::ImplicitSpring {
                link.joint
                    .set_spring(3, slot.gains.kp as Real, refs[leg][j] as Real);
                continue;
            }
            let data = &mut link.joint.data;
            data.set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
            data.set_motor(
                JointAxis::AngX,
                refs[leg][j] as Real,
                0.0,
                slot.gains.kp as Real,
                slot.gains.kd as Real,
            );
            data.set_motor_max_force(JointAxis::AngX, slot.max_torque as Real);
        }
    }

    /// The servos' references of this step: the motors' targets, or the implicit springs' rest
    /// angles (see [`JointSlot::spring_error`]).
    fn drive_servos(&mut self, refs: &[[f64; 3]; 4], vrefs: &[[f64; 3]; 4]) {
        for (leg, j, rj) in driven(&self.joints) {
            let s = self.slots[leg][j];
            let link = self.world.link_mut(rj);
            match self.cfg.servo_model {
                ServoModel::MotorConstraint => {
                    link.joint.data.set_motor(
                        JointAxis::AngX,
                        refs[leg][j] as Real,
                        vrefs[leg][j] as Real,
                        s.gains.kp as Real,
                        s.gains.kd as Real,
                    );
                }
                ServoModel::ImplicitSpring => {
                    // kp (r - q) - kd v with r = q + servo_error gives
                    // kp (ref - q) + kd (vref - v), the spring part capped at max_torque.
                    let q = link.joint.coords()[3] as f64;
                    let rest = q + s.spring_error(q, refs[leg][j], vrefs[leg][j]);
                    link.joint.set_spring(3, s.gains.kp as Real, rest as Real);
                }
            }
        }
    }

    /// Linear velocity of the centre of mass and angular velocity of a robot body, from its
    /// multibody's generalized velocities. Not the rigid body's `linvel`/`angvel`: Rapier 0.36
    /// copies the multibody velocities onto the rigid bodies at the start of a step
    /// (`Multibody::update_velocities`), so after a step those hold the velocities the step
    /// started with, one step old (in free fall the momentum read from them was short by m g dt).
    fn body_velocity(&self, body: RigidBodyHandle) -> (Vector, Vector) {
        let mbs = &self.world.multibodies;
        let Some(link) = mbs.rigid_body_link(body) else {
            let b = &self.world.bodies[body];
            return (b.linvel(), b.angvel());
        };
        let mb = mbs.get_multibody(link.multibody).expect("multibody exists");
        let jac = mb.body_jacobian(link.id);
        let u = mb.generalized_velocity();
        let mut out: [Real; 6] = [0.0; 6];
        for (r, o) in out.iter_mut().enumerate() {
            for c in 0..u.len() {
                *o += jac[(r, c)] * u[c];
            }
        }
        (
            Vector::new(out[0], out[1], out[2]),
            Vector::new(out[3], out[4], out[5]),
        )
    }

    /// World pose (rotation, origin) of the URDF frame of the link that is `body`. The trunk's
    /// bodies have their frame at the trunk's centre of mass (see [`recenter_trunk`]): the URDF
    /// trunk frame's origin is at -trunk_com in it; every other body's frame is its link's.
    fn urdf_frame(&self, body: RigidBodyHandle) -> (Matrix3<f64>, Vector3<f64>) {
        let pos = self.world.bodies[body].position();
        let r = pos.rotation;
        let cols = [r * Vector::X, r * Vector::Y, r * Vector::Z];
        let t = if self.trunk_parts.contains(&body) {
            v3(*pos * (-self.trunk_com))
        } else {
            v3(pos.translation)
        };
        (
            Matrix3::from_fn(|row, col| cols[col][row] as f64),
            Vector3::new(t[0], t[1], t[2]),
        )
    }

    /// The multibody and link of leg `leg`'s joint `j` (`None` for a rigid abductor).
    fn joint(&self, leg: usize, j: usize) -> Option<(&Multibody, &MultibodyLink)> {
        let rj = self.joints[leg][j]?;
        let mb = self
            .world
            .multibodies
            .get_multibody(rj.multibody)
            .expect("multibody exists");
        Some((mb, mb.link(rj.link).expect("link exists")))
    }
}

impl Dynamics for RapierEngine {
    fn reset(&mut self) {
        self.world.clone_from(&self.initial);
        self.pipeline = PhysicsPipeline::new();
    }

    fn step(&mut self, refs: &[[f64; 3]; 4], vrefs: &[[f64; 3]; 4]) -> Result<(), &'static str> {
        self.drive_servos(refs, vrefs);
        let w = &mut self.world;
        self.pipeline.step(
            self.gravity,
            &self.params,
            &mut w.islands,
            &mut w.broad_phase,
            &mut w.narrow_phase,
            &mut w.bodies,
            &mut w.colliders,
            &mut w.impulse_joints,
            &mut w.multibodies,
            &mut w.soft_bodies,
            &mut w.ccd,
            &(),
            &(),
        );
        Ok(())
    }

    fn joint_angle(&self, leg: usize, j: usize) -> f64 {
        self.joint(leg, j)
            .map_or(0.0, |(_, link)| link.joint().coords()[3] as f64)
    }

    fn joint_velocity(&self, leg: usize, j: usize) -> f64 {
        self.joint(leg, j)
            .map_or(0.0, |(mb, link)| mb.joint_velocity(link)[0] as f64)
    }

    fn trunk_pose(&self) -> (Matrix3<f64>, Vector3<f64>) {
        self.urdf_frame(self.trunk)
    }

    fn trunk_point_velocity(&self, local: [f64; 3]) -> [f64; 3] {
        let (linvel, angvel) = self.body_velocity(self.trunk);
        // The body frame is at the trunk's centre of mass, where `linvel` applies.
        let arm =
            self.world.bodies[self.trunk].position().rotation * (vector(local) - self.trunk_com);
        v3(linvel + angvel.cross(arm))
    }

    fn linear_momentum(&self) -> [f64; 3] {
        let mut p = [0.0f64; 3];
        for &(h, m, _) in &self.masses {
            let v = v3(self.body_velocity(h).0);
            for k in 0..3 {
                p[k] += m * v[k];
            }
        }
        p
    }

    fn com(&self) -> [f64; 3] {
        let b = &self.world.bodies;
        let mut com = [0.0f64; 3];
        for &(h, m, c) in &self.masses {
            let p = v3(b[h].position() * c);
            for k in 0..3 {
                com[k] += m * p[k];
            }
        }
        com.map(|c| c / self.total_mass)
    }

    fn paw_position(&self, leg: usize) -> [f64; 3] {
        v3(self.world.bodies[self.paw_body[leg]].position() * self.paw_center[leg])
    }

    fn link_pose(&self, link: usize) -> Option<(Matrix3<f64>, Vector3<f64>)> {
        let h = (*self.link_bodies.get(link)?)?;
        Some(self.urdf_frame(h))
    }

    fn trunk_part_spread(&self) -> (f64, f64) {
        let b = &self.world.bodies;
        let p0 = b[self.trunk].position();
        let mut dist: f64 = 0.0;
        let mut angle: f64 = 0.0;
        for &part in &self.trunk_parts[1..] {
            let p = b[part].position();
            dist = dist.max((p.translation - p0.translation).length() as f64);
            angle = angle.max(p0.rotation.angle_between(p.rotation) as f64);
        }
        (dist, angle)
    }
}

/// The robot with its trunk link's frame moved onto the trunk's centre of mass (orientation
/// unchanged): the trunk's inertial origin becomes 0, and its collision and visual shapes and the
/// origins of the joints hanging from it move by minus the old inertial origin, so the robot is
/// the same. Returns it with that offset (the centre of mass in the URDF trunk frame).
///
/// Why: Rapier 0.36 treats a floating multibody root's velocity as the velocity of the body
/// frame's origin when it integrates the free joint (`Multibody::integrate`) and as the velocity
/// of the body's centre of mass everywhere else (the rigid body's `linvel`, the link Jacobians'
/// `shift02`/`shift23` lever arms, which start from the root's centre of mass). The two agree
/// only if the root's frame is at its centre of mass.
fn recenter_trunk(
    mut robot: rapier3d_urdf::urdf_rs::Robot,
) -> Result<(rapier3d_urdf::urdf_rs::Robot, [f64; 3]), PlantError> {
    let trunk = robot
        .links
        .iter_mut()
        .find(|l| l.name == model::TRUNK_LINK)
        .ok_or_else(|| PlantError::InvalidConfig("the robot has no trunk link".into()))?;
    let c = trunk.inertial.origin.xyz.0;
    let shift = |xyz: &mut [f64; 3]| {
        for k in 0..3 {
            xyz[k] -= c[k];
        }
    };
    shift(&mut trunk.inertial.origin.xyz.0);
    for col in &mut trunk.collision {
        shift(&mut col.origin.xyz.0);
    }
    for vis in &mut trunk.visual {
        shift(&mut vis.origin.xyz.0);
    }
    for joint in &mut robot.joints {
        if joint.parent.link == model::TRUNK_LINK {
            shift(&mut joint.origin.xyz.0);
        }
    }
    Ok((robot, c))
}

/// Inserts a robot whose trunk was split by [`model::split_trunk`]: the weld joints become fixed
/// impulse joints, every other joint a multibody joint (so each leg with its trunk part is one
/// multibody, self-contacts off). Returns the link handles in loader order.
fn insert_per_leg(
    urdf: UrdfRobot,
    robot: &rapier3d_urdf::urdf_rs::Robot,
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
    impulse_joints: &mut ImpulseJointSet,
    multibodies: &mut MultibodyJointSet,
) -> Vec<UrdfLinkHandle> {
    let links: Vec<UrdfLinkHandle> = urdf
        .links
        .into_iter()
        .map(|link| {
            let body = bodies.insert(link.body);
            let colliders = link
                .colliders
                .into_iter()
                .map(|co| rapier3d_urdf::UrdfColliderHandle {
                    handle: colliders.insert_with_parent(co.collider, body, bodies),
                    visual: co.visual,
                })
                .collect();
            UrdfLinkHandle { body, colliders }
        })
        .collect();
    for joint in urdf.joints {
        let b1 = links[joint.link1].body;
        let b2 = links[joint.link2].body;
        let is_weld = robot.joints[joint.source_urdf_joint_index()]
            .name
            .starts_with(model::WELD_PREFIX);
        if is_weld {
            impulse_joints.insert(b1, b2, joint.joint, true);
        } else if let Some(h) = multibodies.insert(b1, b2, joint.joint, true)
            && let Some((mb, _)) = multibodies.get_mut(h)
        {
            mb.set_self_contacts_enabled(false);
        }
    }
    links
}
