//! A small reduced-coordinate simulator for a floating tree of rigid links on flat ground,
//! written for this robot: the alternative to Rapier that [`super::Engine::Tree`] selects.
//!
//! Why: Rapier's multibody recomputes a dense mass matrix over all 18 degrees of freedom for every
//! one of the 13 links each step (about 60 % of a 50 us step), although a leg link moves with only
//! 9 of them (the floating trunk's 6 and its own leg's 3). The ERS-7 on flat ground needs only
//! a handful of contact points (four paw spheres, the trunk box's corners), so the whole step can
//! be written out directly and costs a few microseconds. The physics is the same kind Rapier
//! uses for a multibody: reduced coordinates, velocity-level contacts with Coulomb friction,
//! implicit joint springs, semi-implicit Euler.
//!
//! One step of `dt = h`, in generalized velocities `u = [v, w, qdot]` (the trunk frame origin's
//! world velocity, the trunk's world angular velocity, the joint speeds):
//! 1. Kinematics of every link in the world frame, and the velocity-product ("bias")
//!    accelerations `a_c`, `alpha` a link would have with `du/dt = 0`.
//! 2. Mass matrix and bias forces by composite rigid bodies: each link's spatial inertia and bias
//!    wrench summed over its subtree (`IC_j`), then `M_jk = S_k' IC_j S_j` and `b_j = S_j' (composite
//!    bias wrench)` for joint axes `S` (sparse: a column touches only the trunk's columns and its own
//!    chain of joints). It equals `M = sum J_v' m J_v + J_w' I J_w`,
//!    `b = sum J_v' m (a_c - g) + J_w' (I alpha + w x I w)` over the link Jacobians.
//! 3. `(M + h D) u+ = M u + h (tau - b) + J_c' lambda`: joint torques `tau` explicit, joint
//!    damping `D` implicit in the new velocity (the servo's spring `kp` enters `D` as `h kp`,
//!    which is backward Euler on the spring, as Rapier does for its joint springs).
//! 4. Contact and joint-limit constraints as velocity-level complementarity rows: a contact may
//!    not close its gap within the step (Baumgarte correction of penetration), its friction
//!    impulse lies in the Coulomb cone, a joint stays inside its range. Solved by projected
//!    Gauss-Seidel on the Delassus matrix `W = J A^-1 J'`, warm started from the previous step.
//!    Friction has no bias term, so a standing robot does not creep.
//! 5. Positions from the new velocities.
//!
//! The module knows nothing about servos or the ERS-7: it takes joint torques and damping
//! coefficients and returns kinematics.

// Index loops over dofs, rows and links read better than zipped iterators here.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Matrix3, Matrix6, Rotation3, Unit, UnitQuaternion, Vector3, Vector6};
use rapier3d_urdf::urdf_rs::{self, Geometry, JointType, Robot};

mod ltl;
use ltl::{Ancestors, NONE, ltl_factor, ltl_solve_l, ltl_solve_lt};

type V = Vector3<f64>;
type M = Matrix3<f64>;
type M6 = Matrix6<f64>;
type V6 = Vector6<f64>;

/// Settings of the tree simulator (part of [`super::PlantConfig`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TreeConfig {
    /// Projected Gauss-Seidel sweeps over the contact and limit rows per step. Default 10.
    /// Warm started from the previous step, so few are needed: on the crude crawl, 3, 5, 10,
    /// 20 and 40 sweeps give velocities within 0.4 % and vibrations within 1.2 % of each other;
    /// each sweep costs about 0.1 us.
    pub pgs_iterations: usize,
    /// Fraction of a contact's penetration (or a joint's limit violation) corrected per step
    /// (Baumgarte). Default 0.2.
    pub erp: f64,
    /// Contact points closer to the ground than this (m) become constraint rows (speculative:
    /// a row only stops the gap from closing). Default 0.005.
    pub contact_margin: f64,
    /// Joints closer to a limit than this (rad) get a limit row. Default 0.05.
    pub limit_margin: f64,
}

impl Default for TreeConfig {
    fn default() -> Self {
        Self {
            pgs_iterations: 10,
            erp: 0.2,
            contact_margin: 0.005,
            limit_margin: 0.05,
        }
    }
}

impl TreeConfig {
    /// Checks the values; the message names the bad field.
    pub fn validate(&self) -> Result<(), String> {
        if self.pgs_iterations == 0 {
            return Err("tree.pgs_iterations = 0; use at least 1, e.g. 20".into());
        }
        if !(self.erp.is_finite() && (0.0..=1.0).contains(&self.erp)) {
            return Err(format!("tree.erp = {}; use a value in [0, 1]", self.erp));
        }
        if !(self.contact_margin.is_finite() && self.contact_margin >= 0.0) {
            return Err(format!(
                "tree.contact_margin = {} m; use a value >= 0",
                self.contact_margin
            ));
        }
        if !(self.limit_margin.is_finite() && self.limit_margin >= 0.0) {
            return Err(format!(
                "tree.limit_margin = {} rad; use a value >= 0",
                self.limit_margin
            ));
        }
        Ok(())
    }
}

/// One rigid link of the tree.
#[derive(Clone, Debug)]
struct Link {
    /// Parent link (`None` for the root).
    parent: Option<usize>,
    /// Joint frame relative to the parent's frame.
    origin_rot: M,
    origin_pos: V,
    /// Joint axis (unit) in the link frame; zero for a fixed joint.
    axis: V,
    /// Index of the joint in `q` (`None` for the root and fixed joints).
    joint: Option<usize>,
    mass: f64,
    /// Centre of mass in the link frame.
    com: V,
    /// Inertia about the centre of mass, link frame.
    inertia: M,
    /// `(column of u, link)` of every joint from the root down to this link.
    chain: Vec<(usize, usize)>,
}

/// A point that can touch the ground: a sphere (radius > 0) or a corner (radius 0).
#[derive(Clone, Copy, Debug)]
struct ContactPoint {
    link: usize,
    local: V,
    radius: f64,
}

/// How a constraint row's impulse is bounded.
#[derive(Clone, Copy, Debug)]
enum RowKind {
    /// `lambda >= 0`.
    Unilateral,
    /// First of a friction pair: `|(lambda, lambda_next)| <= mu lambda[normal]`.
    Friction { normal: usize, mu: f64 },
    /// Second of a friction pair (handled with the first).
    FrictionSecond,
}

/// Where a row's warm-start impulse is kept.
#[derive(Clone, Copy, Debug)]
enum RowSource {
    Contact { point: usize, k: usize },
    Limit { joint: usize, upper: bool },
}

/// The ground plane z = 0: its contact coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ground {
    /// Coulomb friction coefficient.
    pub friction: f64,
    /// Restitution (applied to impacts faster than 0.01 m/s).
    pub restitution: f64,
}

/// Errors building the tree from a URDF (the plant wraps them).
#[derive(Debug, Clone, PartialEq)]
pub struct TreeError(pub String);

/// The simulator. Build it with [`TreeSim::from_robot`], set the initial state, then call
/// [`TreeSim::step`].
#[derive(Clone, Debug)]
pub struct TreeSim {
    links: Vec<Link>,
    points: Vec<ContactPoint>,
    limits: Vec<(f64, f64)>,
    /// Columns of `u` for the floating trunk: 6, or 0 when it is fixed.
    nb: usize,
    /// Size of `u`.
    n: usize,
    /// For each column of `u`, the columns it hangs from in the tree, nearest first: the
    /// trunk's six form a chain, a joint hangs from the joint above it or the trunk's last.
    ancestors: Ancestors,
    dt: f64,
    gravity: V,
    friction: f64,
    restitution: f64,
    cfg: TreeConfig,
    // State.
    base_pos: V,
    base_rot: UnitQuaternion<f64>,
    q: Vec<f64>,
    u: Vec<f64>,
    // Kinematics of the current state.
    rot: Vec<M>,
    pos: Vec<V>,
    axis_w: Vec<V>,
    omega: Vec<V>,
    vel: Vec<V>,
    // Per-step scratch, allocated once.
    alpha_b: Vec<V>,
    acc_b: Vec<V>,
    cols: Vec<(usize, V, V)>,
    /// Composite spatial inertias and bias wrenches, per link.
    ic: Vec<M6>,
    wc: Vec<V6>,
    /// Motion subspace (spatial axis) of each column of u.
    motion: Vec<V6>,
    /// The link each column of u moves (the root for the trunk's six).
    dof_link: Vec<usize>,
    /// Mass matrix plus implicit damping, factorized in place (`L' L`).
    chol: Vec<f64>,
    bias: Vec<f64>,
    rhs: Vec<f64>,
    u_free: Vec<f64>,
    /// The contact and joint-limit rows of the step and their solver's storage.
    constraints: Constraints,
}

/// The contact and joint-limit rows of one step and the storage of their projected Gauss-Seidel
/// solve, sized once for the most rows the tree can have (every contact point near the ground,
/// every joint near both limits), so that a step allocates nothing.
#[derive(Clone, Debug)]
struct Constraints {
    /// Jacobian rows `J_r`, `n` entries each.
    jrows: Vec<f64>,
    /// `z_r = L^-T J_r'` per row, `n` entries each, so that `W = Z' Z`.
    y: Vec<f64>,
    /// The same transposed: `z_rc` at `c * rows + r`, so that a column `c` of all rows is
    /// contiguous.
    yt: Vec<f64>,
    /// Per row, the indices of the non-zeros of its `y` (`zlen` of them).
    zpat: Vec<usize>,
    zlen: Vec<usize>,
    /// The Delassus matrix `W = J A^-1 J'`, `rows x rows`.
    w: Vec<f64>,
    /// The velocity each row aims for.
    target: Vec<f64>,
    kind: Vec<RowKind>,
    source: Vec<RowSource>,
    /// The impulse of each row.
    lambda: Vec<f64>,
    /// The Gauss-Seidel step scale of each friction pair, at its first row.
    top: Vec<f64>,
    /// The velocity of each row: its free velocity plus `W lambda`.
    vrow: Vec<f64>,
    /// Warm-start impulses of every contact point (normal, friction x, friction y) and of every
    /// joint's limits (lower, upper), from the previous step.
    warm_contact: Vec<[f64; 3]>,
    warm_limit: Vec<[f64; 2]>,
}

fn rpy(r: [f64; 3]) -> M {
    *Rotation3::from_euler_angles(r[0], r[1], r[2]).matrix()
}

fn v(a: [f64; 3]) -> V {
    V::new(a[0], a[1], a[2])
}

/// The URDF's link `name`, by index.
fn link_index(robot: &Robot, name: &str) -> Option<usize> {
    robot.links.iter().position(|l| l.name == name)
}

impl Link {
    /// URDF link `l` as a rigid body of its own, not yet hung from a parent: mass, centre of mass
    /// and inertia (rotated into the link frame). A link needs a positive mass.
    fn rigid(l: &urdf_rs::Link) -> Result<Link, TreeError> {
        let inertial = &l.inertial;
        let ir = rpy(inertial.origin.rpy.0);
        let i = &inertial.inertia;
        let local = M::new(
            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
        );
        let link = Link {
            parent: None,
            origin_rot: M::identity(),
            origin_pos: V::zeros(),
            axis: V::zeros(),
            joint: None,
            mass: inertial.mass.value,
            com: v(inertial.origin.xyz.0),
            inertia: ir * local * ir.transpose(),
            chain: Vec::new(),
        };
        if !(link.mass.is_finite() && link.mass > 0.0) {
            return Err(TreeError(format!(
                "link `{}` has mass {}; every link needs a positive mass",
                l.name, link.mass
            )));
        }
        Ok(link)
    }
}

/// The links of a URDF as a tree, breadth first from the root so that parents come before
/// children, with the ranges of the movable joints.
struct LinkTree {
    links: Vec<Link>,
    /// Range (rad) of every movable joint, indexed like `joint_order`.
    limits: Vec<(f64, f64)>,
    /// URDF link index -> tree link (`usize::MAX` for a link not under the root).
    urdf_to_tree: Vec<usize>,
}

impl LinkTree {
    /// Walks the URDF breadth first from `root`, hanging each link from the joint that leads to
    /// it. The links must form a tree, and every joint of `joint_order` must be a movable joint
    /// under the root; `nb` is the number of the root's columns of `u` (6, or 0 when fixed).
    fn walk(
        robot: &Robot,
        root: &str,
        joint_order: &[String],
        nb: usize,
    ) -> Result<LinkTree, TreeError> {
        let root_i = link_index(robot, root)
            .ok_or_else(|| TreeError(format!("the URDF has no root link `{root}`")))?;
        let mut tree = LinkTree {
            links: Vec::new(),
            limits: vec![(0.0, 0.0); joint_order.len()],
            urdf_to_tree: vec![usize::MAX; robot.links.len()],
        };
        let mut seen_joint = vec![false; joint_order.len()];
        // (URDF link, the URDF joint it hangs from), in visiting order.
        let mut order: Vec<(usize, Option<usize>)> = vec![(root_i, None)];
        let mut head = 0;
        while head < order.len() {
            let (li, via) = order[head];
            head += 1;
            let mut link = Link::rigid(&robot.links[li])?;
            if let Some(ji) = via
                && let Some(k) = tree.hang(&mut link, robot, &robot.joints[ji], joint_order, nb)?
            {
                seen_joint[k] = true;
            }
            tree.urdf_to_tree[li] = tree.links.len();
            tree.links.push(link);
            tree.queue_children(robot, li, &mut order)?;
        }
        if let Some(k) = seen_joint.iter().position(|s| !s) {
            return Err(TreeError(format!(
                "joint `{}` is not a movable joint under `{root}`",
                joint_order[k]
            )));
        }
        Ok(tree)
    }

    /// Hangs `link` (the next to be pushed) from its parent through URDF joint `j`: the joint
    /// frame and the parent's chain of joints, and for a movable joint its axis, its range and
    /// its column of `u`. Returns the joint's index in `joint_order` (`None` for a fixed joint).
    fn hang(
        &mut self,
        link: &mut Link,
        robot: &Robot,
        j: &urdf_rs::Joint,
        joint_order: &[String],
        nb: usize,
    ) -> Result<Option<usize>, TreeError> {
        let parent = self.urdf_to_tree[link_index(robot, &j.parent.link).expect("joint parent")];
        link.parent = Some(parent);
        link.origin_rot = rpy(j.origin.rpy.0);
        link.origin_pos = v(j.origin.xyz.0);
        link.chain = self.links[parent].chain.clone();
        match j.joint_type {
            JointType::Fixed => Ok(None),
            JointType::Revolute | JointType::Continuous => {
                let k = joint_order
                    .iter()
                    .position(|n| n == &j.name)
                    .ok_or_else(|| {
                        TreeError(format!(
                            "joint `{}` is movable but not among the driven joints",
                            j.name
                        ))
                    })?;
                let axis = v(j.axis.xyz.0);
                let norm = axis.norm();
                if !(norm.is_finite() && norm > 1e-9) {
                    return Err(TreeError(format!("joint `{}` has a zero axis", j.name)));
                }
                link.axis = axis / norm;
                link.joint = Some(k);
                self.limits[k] = if j.joint_type == JointType::Continuous {
                    (f64::NEG_INFINITY, f64::INFINITY)
                } else {
                    (j.limit.lower, j.limit.upper)
                };
                link.chain.push((nb + k, self.links.len()));
                Ok(Some(k))
            }
            ref other => Err(TreeError(format!(
                "joint `{}` is {other:?}; the tree simulator handles revolute, continuous and fixed joints",
                j.name
            ))),
        }
    }

    /// Queues the links hanging from URDF link `li` (just placed in the tree) for the walk; a
    /// link reached twice means the links do not form a tree.
    fn queue_children(
        &self,
        robot: &Robot,
        li: usize,
        order: &mut Vec<(usize, Option<usize>)>,
    ) -> Result<(), TreeError> {
        let name = &robot.links[li].name;
        for (ji, j) in robot.joints.iter().enumerate() {
            if j.parent.link == *name {
                let ci = link_index(robot, &j.child.link).ok_or_else(|| {
                    TreeError(format!(
                        "joint `{}` names a missing link `{}`",
                        j.name, j.child.link
                    ))
                })?;
                if self.urdf_to_tree[ci] != usize::MAX || order.iter().any(|&(o, _)| o == ci) {
                    return Err(TreeError(format!(
                        "link `{}` is reached twice; the links must form a tree",
                        j.child.link
                    )));
                }
                order.push((ci, Some(ji)));
            }
        }
        Ok(())
    }
}

/// The points of the tree's links that can touch the ground: the centre of every sphere
/// collision, and the eight corners of every box collision.
fn contact_points(robot: &Robot, urdf_to_tree: &[usize]) -> Result<Vec<ContactPoint>, TreeError> {
    let mut points = Vec::new();
    for (li, l) in robot.links.iter().enumerate() {
        let ti = urdf_to_tree[li];
        if ti == usize::MAX {
            continue;
        }
        for c in &l.collision {
            let r = rpy(c.origin.rpy.0);
            let o = v(c.origin.xyz.0);
            match &c.geometry {
                Geometry::Sphere { radius } => points.push(ContactPoint {
                    link: ti,
                    local: o,
                    radius: *radius,
                }),
                Geometry::Box { size } => {
                    let h = v(size.0) * 0.5;
                    for corner in 0..8 {
                        let s = |bit: usize| if corner >> bit & 1 == 1 { 1.0 } else { -1.0 };
                        let p = V::new(s(0) * h.x, s(1) * h.y, s(2) * h.z);
                        points.push(ContactPoint {
                            link: ti,
                            local: o + r * p,
                            radius: 0.0,
                        });
                    }
                }
                _ => {
                    return Err(TreeError(format!(
                        "link `{}` has a collision shape other than a sphere or box; the tree simulator supports only those",
                        l.name
                    )));
                }
            }
        }
    }
    Ok(points)
}

/// The tree of the degrees of freedom (the columns of `u`), which gives the mass matrix its
/// sparsity.
struct DofTree {
    /// Columns of `u` for the floating trunk: 6, or 0 when it is fixed.
    nb: usize,
    /// For each column, the column it hangs from (`NONE` for the first): the trunk's six form a
    /// chain, a joint hangs from the joint above it or the trunk's last.
    parent: Vec<usize>,
    /// The link each column moves (the root for the trunk's six).
    link: Vec<usize>,
}

impl DofTree {
    /// The degrees of freedom of `links` (`nb` of the root, then the joints of `joint_order`).
    /// A column must come after the one it hangs from: the driven joints listed parents first.
    fn of_links(links: &[Link], nb: usize, joint_order: &[String]) -> Result<DofTree, TreeError> {
        let n = nb + joint_order.len();
        let mut dof_parent = vec![NONE; n];
        let mut dof_link = vec![0; n];
        for (i, l) in links.iter().enumerate() {
            if let Some(k) = l.joint {
                dof_link[nb + k] = i;
            }
        }
        for k in 1..nb {
            dof_parent[k] = k - 1;
        }
        for l in links {
            if l.joint.is_some() {
                let m = l.chain.len();
                let (col, _) = l.chain[m - 1];
                dof_parent[col] = if m >= 2 {
                    l.chain[m - 2].0
                } else if nb > 0 {
                    nb - 1
                } else {
                    NONE
                };
                if dof_parent[col] != NONE && dof_parent[col] > col {
                    return Err(TreeError(format!(
                        "joint `{}` is listed before the joint it hangs from; list the driven joints parents first",
                        joint_order[col - nb]
                    )));
                }
            }
        }
        Ok(DofTree {
            nb,
            parent: dof_parent,
            link: dof_link,
        })
    }
}

/// The one question the tree engine asks about the ground's shape: for a sphere of `radius`
/// centred at `center` (a corner: radius 0), its gap to the ground along the ground's normal and
/// the point where it would touch. The ground is the plane z = 0 with normal +z; the contact
/// rows ([`Constraints::contact_jacobian`]) take that frame (normal z, friction along x and y),
/// so a ground of another shape answers here and gives its normal there.
fn ground_contact(center: V, radius: f64) -> (f64, V) {
    (center.z - radius, center - V::new(0.0, 0.0, radius))
}

/// The velocity a contact or limit row aims for at distance `gap` from its surface (negative:
/// penetration): close no more than the gap within the step `h`, or push out the fraction `erp`
/// of a penetration per step (Baumgarte).
fn approach_target(gap: f64, h: f64, erp: f64) -> f64 {
    if gap >= 0.0 {
        -gap / h
    } else {
        erp * (-gap) / h
    }
}

impl Constraints {
    /// Storage for up to `max_rows` rows over `n` columns of `u`, with warm starts for
    /// `n_points` contact points and `n_joints` joints.
    fn with_capacity(max_rows: usize, n: usize, n_points: usize, n_joints: usize) -> Constraints {
        Constraints {
            jrows: vec![0.0; max_rows * n],
            y: vec![0.0; max_rows * n],
            yt: vec![0.0; max_rows * n],
            zpat: vec![0; max_rows * n],
            zlen: vec![0; max_rows],
            w: vec![0.0; max_rows * max_rows],
            target: vec![0.0; max_rows],
            kind: Vec::with_capacity(max_rows),
            source: Vec::with_capacity(max_rows),
            lambda: vec![0.0; max_rows],
            top: vec![0.0; max_rows],
            vrow: vec![0.0; max_rows],
            warm_contact: vec![[0.0; 3]; n_points],
            warm_limit: vec![[0.0; 2]; n_joints],
        }
    }

    /// Forgets the warm start.
    fn forget_warm_start(&mut self) {
        self.warm_contact.iter_mut().for_each(|x| *x = [0.0; 3]);
        self.warm_limit.iter_mut().for_each(|x| *x = [0.0; 2]);
    }

    /// Writes the Jacobian rows of a contact starting at row `r` (normal along z, friction along
    /// x and y) from the contact point's Jacobian columns `cols`; returns the point's normal
    /// velocity under `u`.
    fn contact_jacobian(&mut self, r: usize, n: usize, cols: &[(usize, V, V)], u: &[f64]) -> f64 {
        for k in 0..3 {
            let row = &mut self.jrows[(r + k) * n..(r + k + 1) * n];
            row.iter_mut().for_each(|e| *e = 0.0);
        }
        let mut vn = 0.0;
        for &(c, lin, _) in cols {
            // Rows: normal (z), friction along x, friction along y.
            self.jrows[r * n + c] = lin.z;
            self.jrows[(r + 1) * n + c] = lin.x;
            self.jrows[(r + 2) * n + c] = lin.y;
            vn += lin.z * u[c];
        }
        vn
    }

    /// Makes rows `r..r + 3` contact point `point`'s normal row (aiming at `target`) and its
    /// friction pair (coefficient `mu`), warm started.
    fn push_contact(&mut self, r: usize, point: usize, target: f64, mu: f64) {
        self.target[r] = target;
        self.target[r + 1] = 0.0;
        self.target[r + 2] = 0.0;
        self.kind.push(RowKind::Unilateral);
        self.kind.push(RowKind::Friction { normal: r, mu });
        self.kind.push(RowKind::FrictionSecond);
        for k in 0..3 {
            self.source.push(RowSource::Contact { point, k });
            self.lambda[r + k] = self.warm_contact[point][k];
        }
    }

    /// Makes row `r` the limit row of joint `joint` (column `col` of `u`, `n` columns), for its
    /// upper or lower limit, aiming at `target`, warm started.
    fn push_limit(
        &mut self,
        r: usize,
        n: usize,
        col: usize,
        joint: usize,
        upper: bool,
        target: f64,
    ) {
        let row = &mut self.jrows[r * n..(r + 1) * n];
        row.iter_mut().for_each(|e| *e = 0.0);
        row[col] = if upper { -1.0 } else { 1.0 };
        self.target[r] = target;
        self.kind.push(RowKind::Unilateral);
        self.source.push(RowSource::Limit { joint, upper });
        self.lambda[r] = self.warm_limit[joint][upper as usize];
    }

    /// `z_r = L^-T J_r'` of every row (into `y`, with the indices of its non-zeros), for the
    /// factor `chol` (`L' L`) of the `n x n` matrix `A = M + h D` over the tree `ancestors`.
    /// `z_r` is non-zero only on the trunk's columns and the row's own chain of joints.
    fn project_rows(&mut self, rows: usize, n: usize, chol: &[f64], ancestors: &Ancestors) {
        for r in 0..rows {
            let y = &mut self.y[r * n..(r + 1) * n];
            y.copy_from_slice(&self.jrows[r * n..(r + 1) * n]);
            ltl_solve_lt(chol, ancestors, y);
            let pat = &mut self.zpat[r * n..(r + 1) * n];
            let mut len = 0;
            for c in 0..n {
                self.yt[c * rows + r] = y[c];
                if y[c] != 0.0 {
                    pat[len] = c;
                    len += 1;
                }
            }
            self.zlen[r] = len;
        }
    }

    /// The Delassus matrix `W = Z' Z` and every row's velocity under the free velocity
    /// `u_free`. The products skip the exact zeros of `z_r` (which leaves every sum bit for bit
    /// what the dense loop gives).
    fn delassus(&mut self, rows: usize, n: usize, u_free: &[f64]) {
        for r in 0..rows {
            let jr = &self.jrows[r * n..(r + 1) * n];
            let mut vf = 0.0;
            for c in 0..n {
                vf += jr[c] * u_free[c];
            }
            self.vrow[r] = vf;
            // Row r up to the diagonal, `W_rs = sum over the non-zeros c of z_r of z_rc z_sc`,
            // all s at once, each sum in the order of c.
            let wr = &mut self.w[r * rows..r * rows + r + 1];
            wr.iter_mut().for_each(|e| *e = 0.0);
            for &c in &self.zpat[r * n..r * n + self.zlen[r]] {
                let yrc = self.y[r * n + c];
                let ysc = &self.yt[c * rows..c * rows + r + 1];
                for (e, y) in wr.iter_mut().zip(ysc) {
                    *e += yrc * y;
                }
            }
            for s in 0..r {
                self.w[s * rows + r] = self.w[r * rows + s];
            }
        }
    }

    /// Starts from the warm impulses: `v = v_free + W lambda`, one column of `W` at a time (each
    /// row's sum keeps its order, `c = 0, 1, ...`).
    fn warm_start(&mut self, rows: usize) {
        for c in 0..rows {
            self.apply(rows, c, self.lambda[c]);
        }
    }

    /// Adds the effect of a change `d` of row `col`'s impulse to every row's velocity. Reads
    /// column `col` of `W` as its row `col` (contiguous; `W` is stored exactly symmetric).
    fn apply(&mut self, rows: usize, col: usize, d: f64) {
        let w_col = &self.w[col * rows..(col + 1) * rows];
        for (v, w) in self.vrow[..rows].iter_mut().zip(w_col) {
            *v += w * d;
        }
    }

    /// The largest eigenvalue of every friction pair's 2x2 block of `W`, into `top` at the
    /// pair's first row: the scale of its Gauss-Seidel step, the same in every sweep.
    fn friction_steps(&mut self, rows: usize) {
        for r in 0..rows {
            if let RowKind::Friction { .. } = self.kind[r] {
                let (a, b) = (r, r + 1);
                let (w11, w12, w22) = (
                    self.w[a * rows + a],
                    self.w[a * rows + b],
                    self.w[b * rows + b],
                );
                let half = 0.5 * (w11 + w22);
                self.top[r] = half + (0.25 * (w11 - w22).powi(2) + w12 * w12).sqrt();
            }
        }
    }

    /// One projected Gauss-Seidel sweep over the rows.
    fn pgs_sweep(&mut self, rows: usize) {
        for r in 0..rows {
            match self.kind[r] {
                RowKind::Unilateral => self.project_unilateral(rows, r),
                RowKind::Friction { normal, mu } => self.project_friction(rows, r, normal, mu),
                RowKind::FrictionSecond => {}
            }
        }
    }

    /// Gauss-Seidel update of unilateral row `r`, projected onto `lambda >= 0`.
    fn project_unilateral(&mut self, rows: usize, r: usize) {
        let wrr = self.w[r * rows + r];
        if wrr <= 0.0 {
            return;
        }
        let new = (self.lambda[r] - (self.vrow[r] - self.target[r]) / wrr).max(0.0);
        let d = new - self.lambda[r];
        if d != 0.0 {
            self.lambda[r] = new;
            self.apply(rows, r, d);
        }
    }

    /// Update of the friction pair `r, r + 1` of the contact whose normal row is `normal`,
    /// projected onto the Coulomb disk of radius `mu lambda[normal]`.
    fn project_friction(&mut self, rows: usize, r: usize, normal: usize, mu: f64) {
        let (a, b) = (r, r + 1);
        let limit = mu * self.lambda[normal];
        // One scalar step for both directions (1 / the largest eigenvalue of the 2x2 block,
        // `top`), then the projection onto the friction disk: its fixed points are Coulomb's
        // law, a sliding contact's impulse opposing its slip. (A 2x2 block solve before the
        // projection would rotate the impulse away from the slip whenever the block is not
        // isotropic.)
        let top = self.top[r];
        if top <= 0.0 {
            return;
        }
        let (v1, v2) = (self.vrow[a], self.vrow[b]);
        let mut l1 = self.lambda[a] - v1 / top;
        let mut l2 = self.lambda[b] - v2 / top;
        let norm = (l1 * l1 + l2 * l2).sqrt();
        if norm > limit {
            let s = if norm > 0.0 { limit / norm } else { 0.0 };
            l1 *= s;
            l2 *= s;
        }
        let (d1, d2) = (l1 - self.lambda[a], l2 - self.lambda[b]);
        self.lambda[a] = l1;
        self.lambda[b] = l2;
        if d1 != 0.0 {
            self.apply(rows, a, d1);
        }
        if d2 != 0.0 {
            self.apply(rows, b, d2);
        }
    }

    /// Keeps the impulses of the solved rows as the next step's warm start.
    fn keep_warm_start(&mut self, rows: usize) {
        for r in 0..rows {
            let l = self.lambda[r];
            match self.source[r] {
                RowSource::Contact { point, k } => self.warm_contact[point][k] = l,
                RowSource::Limit { joint, upper } => self.warm_limit[joint][upper as usize] = l,
            }
        }
    }
}

impl TreeSim {
    /// Builds the tree from a URDF rooted at `root`. Revolute (and continuous) joints become
    /// degrees of freedom in the order of `joint_order` (URDF joint names; every movable joint
    /// must be listed); fixed joints weld their child to the parent. Contact points: every sphere
    /// collision, and the eight corners of every box collision. `fixed_root` pins the root; `dt` is
    /// the step (s).
    pub fn from_robot(
        robot: &Robot,
        root: &str,
        joint_order: &[String],
        fixed_root: bool,
        dt: f64,
        ground: Ground,
        cfg: TreeConfig,
    ) -> Result<TreeSim, TreeError> {
        cfg.validate().map_err(TreeError)?;
        let nb = if fixed_root { 0 } else { 6 };
        let tree = LinkTree::walk(robot, root, joint_order, nb)?;
        let points = contact_points(robot, &tree.urdf_to_tree)?;
        let dofs = DofTree::of_links(&tree.links, nb, joint_order)?;
        let mut sim = TreeSim::at_rest(tree, points, dofs, dt, ground, cfg);
        sim.update_kinematics();
        Ok(sim)
    }

    /// The simulator of `tree` at rest with the root at the origin and every joint at 0
    /// (kinematics not yet computed), with every buffer a step needs allocated.
    fn at_rest(
        tree: LinkTree,
        points: Vec<ContactPoint>,
        dofs: DofTree,
        dt: f64,
        ground: Ground,
        cfg: TreeConfig,
    ) -> TreeSim {
        let LinkTree { links, limits, .. } = tree;
        let DofTree { nb, parent, link } = dofs;
        let nl = links.len();
        let nj = limits.len();
        let n = nb + nj;
        // Three rows per contact point, and two per joint: a joint whose range is narrower than
        // twice `limit_margin` is near both of its limits at once.
        let max_rows = 3 * points.len() + 2 * nj;
        let max_chain = links.iter().map(|l| l.chain.len()).max().unwrap_or(0);
        TreeSim {
            links,
            limits,
            nb,
            n,
            ancestors: Ancestors::of_parents(&parent),
            dt,
            gravity: V::new(0.0, 0.0, -super::STANDARD_GRAVITY),
            friction: ground.friction,
            restitution: ground.restitution,
            cfg,
            base_pos: V::zeros(),
            base_rot: UnitQuaternion::identity(),
            q: vec![0.0; nj],
            u: vec![0.0; n],
            rot: vec![M::identity(); nl],
            pos: vec![V::zeros(); nl],
            axis_w: vec![V::zeros(); nl],
            omega: vec![V::zeros(); nl],
            vel: vec![V::zeros(); nl],
            alpha_b: vec![V::zeros(); nl],
            acc_b: vec![V::zeros(); nl],
            cols: Vec::with_capacity(nb + max_chain),
            ic: vec![M6::zeros(); nl],
            wc: vec![V6::zeros(); nl],
            motion: vec![V6::zeros(); n],
            dof_link: link,
            chol: vec![0.0; n * n],
            bias: vec![0.0; n],
            rhs: vec![0.0; n],
            u_free: vec![0.0; n],
            constraints: Constraints::with_capacity(max_rows, n, points.len(), nj),
            points,
        }
    }

    /// Puts the tree at rest in a state: root pose and joint angles; forgets the warm start.
    pub fn set_state(&mut self, base_pos: V, base_rot: UnitQuaternion<f64>, q: &[f64]) {
        self.base_pos = base_pos;
        self.base_rot = base_rot;
        self.q.copy_from_slice(q);
        self.u.iter_mut().for_each(|x| *x = 0.0);
        self.constraints.forget_warm_start();
        self.update_kinematics();
    }

    /// Forward kinematics and link velocities of the current state.
    fn update_kinematics(&mut self) {
        let nb = self.nb;
        for i in 0..self.links.len() {
            let l = &self.links[i];
            match l.parent {
                None => {
                    self.rot[i] = *self.base_rot.to_rotation_matrix().matrix();
                    self.pos[i] = self.base_pos;
                    if nb == 6 {
                        self.vel[i] = V::new(self.u[0], self.u[1], self.u[2]);
                        self.omega[i] = V::new(self.u[3], self.u[4], self.u[5]);
                    } else {
                        self.vel[i] = V::zeros();
                        self.omega[i] = V::zeros();
                    }
                    self.axis_w[i] = V::zeros();
                }
                Some(p) => {
                    let frame = self.rot[p] * l.origin_rot;
                    self.pos[i] = self.pos[p] + self.rot[p] * l.origin_pos;
                    let d = self.pos[i] - self.pos[p];
                    self.vel[i] = self.vel[p] + self.omega[p].cross(&d);
                    match l.joint {
                        Some(k) => {
                            let s = frame * l.axis;
                            let qd = self.u[nb + k];
                            let r =
                                Rotation3::from_axis_angle(&Unit::new_unchecked(l.axis), self.q[k]);
                            self.rot[i] = frame * r.matrix();
                            self.axis_w[i] = s;
                            self.omega[i] = self.omega[p] + s * qd;
                        }
                        None => {
                            self.rot[i] = frame;
                            self.axis_w[i] = V::zeros();
                            self.omega[i] = self.omega[p];
                        }
                    }
                }
            }
        }
    }

    /// Jacobian columns `(index in u, linear, angular)` of a point `x` on link `i`, into `cols`.
    fn fill_cols(&mut self, i: usize, x: V) {
        self.cols.clear();
        if self.nb == 6 {
            let r = x - self.base_pos;
            for k in 0..3 {
                let mut e = V::zeros();
                e[k] = 1.0;
                self.cols.push((k, e, V::zeros()));
            }
            for k in 0..3 {
                let mut e = V::zeros();
                e[k] = 1.0;
                self.cols.push((3 + k, e.cross(&r), e));
            }
        }
        for &(col, j) in &self.links[i].chain {
            let s = self.axis_w[j];
            self.cols.push((col, s.cross(&(x - self.pos[j])), s));
        }
    }

    /// Advances one step with joint torques `tau` (N m, explicit) and joint damping `damp`
    /// (N m s/rad, implicit in the new velocity), both indexed like `joint_order`. Returns
    /// false if the state stopped being finite or the mass matrix lost positive definiteness.
    /// The steps are those of the module documentation.
    pub fn step(&mut self, tau: &[f64], damp: &[f64]) -> bool {
        self.bias_accelerations();
        self.composite_inertias();
        self.motion_subspaces();
        self.mass_matrix();
        if !self.free_velocity(tau, damp) {
            return false;
        }
        let rows = self.build_rows();
        self.solve_rows(rows);
        self.apply_impulses(rows);
        self.constraints.keep_warm_start(rows);
        self.integrate_positions();
        self.update_kinematics();
        self.u.iter().all(|x| x.is_finite()) && self.base_pos.iter().all(|x| x.is_finite())
    }

    /// Bias accelerations (`du/dt = 0`) of each link's frame origin: `acc_b`, `alpha_b`.
    fn bias_accelerations(&mut self) {
        let nb = self.nb;
        for i in 0..self.links.len() {
            match self.links[i].parent {
                None => {
                    self.alpha_b[i] = V::zeros();
                    self.acc_b[i] = V::zeros();
                }
                Some(p) => {
                    let d = self.pos[i] - self.pos[p];
                    let wp = self.omega[p];
                    let spin = match self.links[i].joint {
                        Some(k) => self.axis_w[i] * self.u[nb + k],
                        None => V::zeros(),
                    };
                    self.alpha_b[i] = self.alpha_b[p] + wp.cross(&spin);
                    self.acc_b[i] =
                        self.acc_b[p] + self.alpha_b[p].cross(&d) + wp.cross(&wp.cross(&d));
                }
            }
        }
    }

    /// Spatial inertia (about the world origin, world axes, angular part first) and bias wrench
    /// of every link, then summed over subtrees (composite rigid bodies): `ic`, `wc`.
    fn composite_inertias(&mut self) {
        for i in 0..self.links.len() {
            let (m, com, inertia) = {
                let l = &self.links[i];
                (l.mass, l.com, l.inertia)
            };
            let rot = self.rot[i];
            let r = rot * com;
            let c = self.pos[i] + r;
            let iw = rot * inertia * rot.transpose();
            let w = self.omega[i];
            let a_c = self.acc_b[i] + self.alpha_b[i].cross(&r) + w.cross(&w.cross(&r));
            let force = (a_c - self.gravity) * m;
            let torque = iw * self.alpha_b[i] + w.cross(&(iw * w));
            let cx = c.cross_matrix();
            let ic = &mut self.ic[i];
            ic.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(iw - cx * cx * m));
            ic.fixed_view_mut::<3, 3>(0, 3).copy_from(&(cx * m));
            ic.fixed_view_mut::<3, 3>(3, 0)
                .copy_from(&(cx.transpose() * m));
            ic.fixed_view_mut::<3, 3>(3, 3)
                .copy_from(&(M::identity() * m));
            let wc = &mut self.wc[i];
            wc.fixed_rows_mut::<3>(0)
                .copy_from(&(torque + c.cross(&force)));
            wc.fixed_rows_mut::<3>(3).copy_from(&force);
        }
        for i in (1..self.links.len()).rev() {
            let p = self.links[i].parent.expect("only the root has no parent");
            let (ici, wci) = (self.ic[i], self.wc[i]);
            self.ic[p] += ici;
            self.wc[p] += wci;
        }
    }

    /// Motion subspace of every column of u: (angular; linear velocity of the body point at the
    /// world origin).
    fn motion_subspaces(&mut self) {
        let nb = self.nb;
        for j in 0..self.n {
            self.motion[j] = if j < nb {
                let mut e = V::zeros();
                e[j % 3] = 1.0;
                if j < 3 {
                    V6::new(0.0, 0.0, 0.0, e.x, e.y, e.z)
                } else {
                    let l = self.base_pos.cross(&e);
                    V6::new(e.x, e.y, e.z, l.x, l.y, l.z)
                }
            } else {
                let li = self.dof_link[j];
                let s = self.axis_w[li];
                let l = self.pos[li].cross(&s);
                V6::new(s.x, s.y, s.z, l.x, l.y, l.z)
            };
        }
    }

    /// Mass matrix entries between each column and its ancestors (the lower triangle, all the
    /// LTL factorization reads), into `chol`: `M_jk = S_k' IC_j S_j`, `IC_j` the composite inertia below column
    /// `j`; bias forces `b_j = S_j' (composite bias wrench)`, into `bias`.
    fn mass_matrix(&mut self) {
        let n = self.n;
        for j in 0..n {
            let li = self.dof_link[j];
            let f = self.ic[li] * self.motion[j];
            self.bias[j] = self.motion[j].dot(&self.wc[li]);
            self.chol[j * n + j] = self.motion[j].dot(&f);
            for &k in self.ancestors.of(j) {
                self.chol[j * n + k] = self.motion[k].dot(&f);
            }
        }
    }

    /// The free velocity `u_free`, without constraints: `(M + h D) (u_free - u) = h (tau - b) -
    /// h D u`, leaving `M + h D` factorized in `chol`. False if it is not positive definite.
    fn free_velocity(&mut self, tau: &[f64], damp: &[f64]) -> bool {
        let (n, nb, h) = (self.n, self.nb, self.dt);
        for r in 0..n {
            self.rhs[r] = if r >= nb {
                let k = r - nb;
                h * (tau[k] - self.bias[r] - damp[k] * self.u[r])
            } else {
                -h * self.bias[r]
            };
        }
        for k in 0..self.q.len() {
            self.chol[(nb + k) * n + nb + k] += h * damp[k];
        }
        if !ltl_factor(&mut self.chol, &self.ancestors) {
            return false;
        }
        ltl_solve_lt(&self.chol, &self.ancestors, &mut self.rhs);
        ltl_solve_l(&self.chol, &self.ancestors, &mut self.rhs);
        for c in 0..n {
            self.u_free[c] = self.u[c] + self.rhs[c];
        }
        true
    }

    /// The new velocity with the rows' impulses: `u+ = u_free + A^-1 J' lambda = u_free + L^-1
    /// (sum of z_r lambda_r)`.
    fn apply_impulses(&mut self, rows: usize) {
        let n = self.n;
        let c = &self.constraints;
        self.rhs.iter_mut().for_each(|x| *x = 0.0);
        for r in 0..rows {
            let l = c.lambda[r];
            if l != 0.0 {
                for &col in &c.zpat[r * n..r * n + c.zlen[r]] {
                    self.rhs[col] += c.y[r * n + col] * l;
                }
            }
        }
        ltl_solve_l(&self.chol, &self.ancestors, &mut self.rhs);
        for col in 0..n {
            self.u[col] = self.u_free[col] + self.rhs[col];
        }
    }

    /// Positions from the new velocities (semi-implicit Euler): the root's pose, the joint angles.
    fn integrate_positions(&mut self) {
        let (nb, h) = (self.nb, self.dt);
        if nb == 6 {
            self.base_pos += V::new(self.u[0], self.u[1], self.u[2]) * h;
            let w = V::new(self.u[3], self.u[4], self.u[5]);
            self.base_rot = UnitQuaternion::from_scaled_axis(w * h) * self.base_rot;
            self.base_rot.renormalize();
        }
        for k in 0..self.q.len() {
            self.q[k] += self.u[nb + k] * h;
        }
    }

    /// Builds the constraint rows (Jacobian rows, targets, kinds) for the current state: contacts
    /// first, then joint limits; returns their number.
    fn build_rows(&mut self) -> usize {
        self.constraints.kind.clear();
        self.constraints.source.clear();
        let rows = self.contact_rows();
        self.limit_rows(rows)
    }

    /// Three rows (normal, two friction) for every contact point within `contact_margin` of the
    /// ground; the others forget their warm start. Returns the number of rows.
    fn contact_rows(&mut self) -> usize {
        let (n, h) = (self.n, self.dt);
        let mut rows = 0;
        for p in 0..self.points.len() {
            let cp = self.points[p];
            let center = self.pos[cp.link] + self.rot[cp.link] * cp.local;
            let (gap, x) = ground_contact(center, cp.radius);
            if gap > self.cfg.contact_margin {
                self.constraints.warm_contact[p] = [0.0; 3];
                continue;
            }
            self.fill_cols(cp.link, x);
            let vn = self
                .constraints
                .contact_jacobian(rows, n, &self.cols, &self.u);
            let mut target = approach_target(gap, h, self.cfg.erp);
            if self.restitution > 0.0 && vn < -0.01 {
                target = target.max(-self.restitution * vn);
            }
            self.constraints
                .push_contact(rows, p, target, self.friction);
            rows += 3;
        }
        rows
    }

    /// After the first `rows` rows, one row for every joint limit within `limit_margin`; the
    /// others forget their warm start. Returns the number of rows.
    fn limit_rows(&mut self, mut rows: usize) -> usize {
        let (n, nb, h) = (self.n, self.nb, self.dt);
        for k in 0..self.q.len() {
            let (lo, hi) = self.limits[k];
            let q = self.q[k];
            for upper in [false, true] {
                // Distance to the limit, positive inside the range.
                let dist = if upper { hi - q } else { q - lo };
                if dist > self.cfg.limit_margin {
                    self.constraints.warm_limit[k][upper as usize] = 0.0;
                    continue;
                }
                let target = approach_target(dist, h, self.cfg.erp);
                self.constraints
                    .push_limit(rows, n, nb + k, k, upper, target);
                rows += 1;
            }
        }
        rows
    }

    /// Projected Gauss-Seidel on the rows, on the Delassus matrix of the factor left by
    /// [`TreeSim::free_velocity`]: fills `lambda`.
    fn solve_rows(&mut self, rows: usize) {
        if rows == 0 {
            return;
        }
        let c = &mut self.constraints;
        c.project_rows(rows, self.n, &self.chol, &self.ancestors);
        c.delassus(rows, self.n, &self.u_free);
        c.warm_start(rows);
        c.friction_steps(rows);
        for _ in 0..self.cfg.pgs_iterations {
            c.pgs_sweep(rows);
        }
    }

    /// Joint angle `k` (rad).
    pub fn q(&self, k: usize) -> f64 {
        self.q[k]
    }

    /// Joint speed `k` (rad/s).
    pub fn qdot(&self, k: usize) -> f64 {
        self.u[self.nb + k]
    }

    /// Pose of link `i` (tree order; 0 is the root): rotation and frame origin.
    pub fn link_pose(&self, i: usize) -> (&M, &V) {
        (&self.rot[i], &self.pos[i])
    }

    /// World position of a point given in link `i`'s frame.
    pub fn point(&self, i: usize, local: V) -> V {
        self.pos[i] + self.rot[i] * local
    }

    /// Velocity of the root's centre of mass (m/s).
    pub fn root_com_velocity(&self) -> V {
        self.point_velocity(0, self.links[0].com)
    }

    /// Velocity (m/s) of a point given in link `i`'s frame.
    pub fn point_velocity(&self, i: usize, local: V) -> V {
        let r = self.rot[i] * local;
        self.vel[i] + self.omega[i].cross(&r)
    }

    /// Whole-tree centre of mass (m).
    pub fn com(&self) -> V {
        let mut s = V::zeros();
        let mut m = 0.0;
        for (i, l) in self.links.iter().enumerate() {
            s += (self.pos[i] + self.rot[i] * l.com) * l.mass;
            m += l.mass;
        }
        s / m
    }

    /// Tree index of the link moved by joint `k`.
    pub fn link_of_joint(&self, k: usize) -> usize {
        self.links
            .iter()
            .position(|l| l.joint == Some(k))
            .expect("every joint has a link")
    }

    /// Kinetic energy (J), for tests.
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for (i, l) in self.links.iter().enumerate() {
            let r = self.rot[i] * l.com;
            let vc = self.vel[i] + self.omega[i].cross(&r);
            let iw = self.rot[i] * l.inertia * self.rot[i].transpose();
            e += 0.5 * l.mass * vc.norm_squared() + 0.5 * self.omega[i].dot(&(iw * self.omega[i]));
        }
        e
    }

    /// Linear momentum (kg m/s) and angular momentum about the centre of mass (kg m^2/s).
    pub fn momentum(&self) -> (V, V) {
        let c = self.com();
        let (mut p, mut l) = (V::zeros(), V::zeros());
        for (i, link) in self.links.iter().enumerate() {
            let r = self.rot[i] * link.com;
            let vc = self.vel[i] + self.omega[i].cross(&r);
            let iw = self.rot[i] * link.inertia * self.rot[i].transpose();
            p += vc * link.mass;
            l += (self.pos[i] + r - c).cross(&(vc * link.mass)) + iw * self.omega[i];
        }
        (p, l)
    }

    /// Potential energy in gravity (J), for tests.
    pub fn potential_energy(&self) -> f64 {
        -self.com().dot(&self.gravity) * self.links.iter().map(|l| l.mass).sum::<f64>()
    }

    /// Sets all generalized velocities (for tests): `[v, w, qdot]`, or `qdot` with a fixed root.
    pub fn set_velocities(&mut self, u: &[f64]) {
        self.u.copy_from_slice(u);
        self.update_kinematics();
    }
}
