"""An independent ERS-7 plant in MuJoCo, for cross-checking the project's two engines.

Only the robot and the control law are shared with the Rust plant (`plant`): the model is MuJoCo's own URDF
import of `models/ers7.urdf`, the physics MuJoCo's, and the metrics a port of `plant/src/metrics.rs`, written again
here from its definitions. What is set on top of the import, and why:

- a free joint on the trunk (the URDF root), standard gravity 9.80665 m/s^2, 1 ms steps, the `implicitfast`
  integrator;
- contacts only between robot and ground (contype/conaffinity), friction 0.99 on both sides (MuJoCo combines by
  maximum: 0.99), sliding friction only (condim 3, no torsional or rolling friction, as in Rapier and the tree
  engine);
- MuJoCo's stiffest recommended contact settings, as the closest match to the tree engine's rigid contacts and
  Rapier's nearly rigid ones: elliptic friction cones, the noslip solver (`NOSLIP_ITERATIONS`), contact
  solref time constant 2 dt (the documented minimum, twice the step) with critical damping, solimp (0.99, 0.999,
  0.001);
- the project's servo on every joint (`plant`, `JointSlot::spring_error`): the reference ramps towards the
  target at most at the joint's URDF `velocity`, with the ramp's speed as velocity reference; torque
  kp e - kd v with e = clamp(ref + kd / kp vref - q, +-effort / kp), kp = 10 N m/rad, kd = 0.1 N m s/rad; the
  spring part kp e is applied explicitly (qfrc_applied) and the damping kd + dt kp (the implicit part of the
  spring, as both Rust engines integrate it) as joint damping, which implicitfast integrates implicitly;
- the initial pose of the Rust plant: hips and abductors 0, knees 30 deg, the trunk pitched so that the fore and
  hind paw centres are level, the lowest paw touching the ground.
"""

import math
from pathlib import Path

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
URDF = ROOT / "models" / "ers7.urdf"
LEGS = ["FL", "FR", "HL", "HR"]
G = 9.80665
DT = 0.001
KP, KD = 10.0, 0.1
MAX_TORQUE = 5.4542
KNEE0 = math.radians(30.0)
SAMPLE_STEPS = 30
CONTACT_DISTANCE = 0.001
NOSLIP_ITERATIONS = 10
SOLREF = [2 * DT, 1.0]
SOLIMP = [0.9, 0.95, 0.001, 0.5, 2.0]
PAW_RADIUS = 0.017


def _urdf_limits():
    """(lower, upper, effort, velocity) of every joint, read from the URDF itself."""
    import xml.etree.ElementTree as ET

    out = {}
    for j in ET.parse(URDF).getroot().iter("joint"):
        lim = j.find("limit")
        if lim is not None:
            out[j.get("name")] = tuple(float(lim.get(k)) for k in ("lower", "upper", "effort", "velocity"))
    return out


class Ers7:
    """The ERS-7 on a flat ground in MuJoCo, with the project's servos and sensors."""

    def __init__(self, servo_actuators=False):
        """With `servo_actuators`, the servo's spring is a MuJoCo actuator on every joint instead of
        `qfrc_applied`: force kp (ctrl - q) within +-kp span, `ctrl` the servo's ref + kd / kp vref (`servo_ctrl`).
        That is the same law, and it lets a whole run go through `mujoco.rollout` with no Python in the loop (the
        speed benchmark, plant/benches/mujoco_step.py)."""
        self.servo_actuators = servo_actuators
        spec = mujoco.MjSpec.from_file(str(URDF))
        spec.option.timestep = DT
        spec.option.gravity = [0.0, 0.0, -G]
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        spec.option.noslip_iterations = NOSLIP_ITERATIONS
        trunk = spec.body("trunk")
        trunk.add_freejoint()
        for g in spec.geoms:
            g.contype, g.conaffinity = 2, 0
            g.condim = 3
            g.friction = [0.99, 0.0, 0.0]
            g.solref = SOLREF
            g.solimp = SOLIMP
        spec.worldbody.add_geom(
            name="ground",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[0, 0, 1],
            contype=1,
            conaffinity=2,
            condim=3,
            friction=[0.99, 0.0, 0.0],
            solref=SOLREF,
            solimp=SOLIMP,
        )
        limits = _urdf_limits()
        self.joint_names = [f"{leg}_J{j}" for leg in LEGS for j in (1, 2, 3)]
        if servo_actuators:
            for name in self.joint_names:
                span = min(limits[name][2], MAX_TORQUE) / KP
                a = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
                a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
                a.gainprm[0] = KP
                a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
                a.biasprm[1] = -KP
                a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
                a.forcerange = [-KP * span, KP * span]
        self.model = spec.compile()
        m = self.model
        self.data = mujoco.MjData(m)
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in self.joint_names]
        self.qadr = np.array([m.jnt_qposadr[i] for i in jid])
        self.dadr = np.array([m.jnt_dofadr[i] for i in jid])
        lim = np.array([limits[n] for n in self.joint_names])
        self.lower, self.upper = lim[:, 0], lim[:, 1]
        self.span = np.minimum(lim[:, 2], MAX_TORQUE) / KP
        self.max_speed = lim[:, 3]
        m.dof_damping[self.dadr] = KD + DT * KP
        m.dof_armature[self.dadr] = 0.0
        m.dof_frictionloss[self.dadr] = 0.0
        self.trunk = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "trunk")
        self.lower_legs = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{leg}_lower") for leg in LEGS]
        # The paw sphere of each lower leg (its only geom).
        self.paw_geoms = [int(np.nonzero(m.geom_bodyid == b)[0][0]) for b in self.lower_legs]
        self.free_q = m.jnt_qposadr[m.body_jntadr[self.trunk]]
        self.free_v = m.jnt_dofadr[m.body_jntadr[self.trunk]]
        # The trunk's centre of mass in the URDF trunk frame. MuJoCo's body frame for a URDF link is the link's
        # frame, with the inertial frame at body_ipos.
        self.trunk_com_local = m.body_ipos[self.trunk].copy()
        self.initial = self._initial_qpos()

    def _initial_qpos(self):
        m, d = self.model, self.data
        q = np.zeros(m.nq)
        q[self.free_q + 3] = 1.0
        init = np.zeros(12)
        init[2::3] = KNEE0
        q[self.qadr] = np.clip(init, self.lower, self.upper)
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        paws = np.array([d.geom_xpos[g] for g in self.paw_geoms])
        dvec = (paws[0] + paws[1]) / 2 - (paws[2] + paws[3]) / 2
        pitch = math.atan2(dvec[2], dvec[0])
        # Rotation about +y by pitch (quaternion w, x, y, z), about the trunk frame's origin (at the world origin).
        quat = np.array([math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0])
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, quat)
        rot = rot.reshape(3, 3)
        min_z = min((rot @ p)[2] - PAW_RADIUS for p in paws)
        q[self.free_q : self.free_q + 3] = [0.0, 0.0, -min_z]
        q[self.free_q + 3 : self.free_q + 7] = quat
        return q

    def reset(self):
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:] = self.initial
        mujoco.mj_forward(m, d)
        self.ref = d.qpos[self.qadr].copy()
        self.vref = np.zeros(12)
        self.step_count = 0
        self.vel_ring = [self.trunk_com_velocity()]

    def trunk_com_velocity(self):
        """Velocity of the trunk's centre of mass (world frame)."""
        m, d = self.model, self.data
        v = np.zeros(6)
        # flg_local = 0: (angular, linear) in the world frame at the body's centre of mass.
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, self.trunk, v, 0)
        return v[3:].copy()

    def servo_ctrl(self, targets):
        """Ramps the servo's reference one 1 ms step towards `targets` (12 joint angles, rad, FL_J1, FL_J2, FL_J3,
        FR_J1, ...) and returns the point its spring pulls to, ref + kd / kp vref."""
        target = np.clip(targets, self.lower, self.upper)
        dmax = self.max_speed * DT
        new = self.ref + np.clip(target - self.ref, -dmax, dmax)
        self.vref = (new - self.ref) / DT
        self.ref = new
        return self.ref + KD / KP * self.vref

    def step(self, targets):
        """One 1 ms step towards `targets` (12 joint angles, rad, FL_J1, FL_J2, FL_J3, FR_J1, ...)."""
        m, d = self.model, self.data
        ctrl = self.servo_ctrl(targets)
        if self.servo_actuators:
            d.ctrl[:] = ctrl
        else:
            q = d.qpos[self.qadr]
            e = np.clip(ctrl - q, -self.span, self.span)
            d.qfrc_applied[:] = 0.0
            d.qfrc_applied[self.dadr] = KP * e
        mujoco.mj_step(m, d)
        self.step_count += 1
        self.vel_ring.append(self.trunk_com_velocity())
        if len(self.vel_ring) > SAMPLE_STEPS + 1:
            self.vel_ring.pop(0)

    def sense(self):
        """The sensors of `plant::Plant::sense` that the metrics read."""
        d = self.data
        rot = d.xmat[self.trunk].reshape(3, 3)
        pos = d.xpos[self.trunk].copy()
        ex, ey, ez = rot[:, 0], rot[:, 1], rot[:, 2]
        pitch = math.asin(max(-1.0, min(1.0, -ex[2])))
        roll = math.atan2(ey[2], ez[2])
        yaw = math.atan2(ex[1], ex[0])
        span = len(self.vel_ring) - 1
        acc = (self.vel_ring[-1] - self.vel_ring[0]) / (span * DT) if span > 0 else np.zeros(3)
        paws = np.array([d.geom_xpos[g] for g in self.paw_geoms])
        return {
            "time": self.step_count * DT,
            "trunk_position": pos,
            "orientation": (roll, pitch, yaw),
            "trunk_acceleration": acc,
            "com": d.subtree_com[self.trunk].copy(),
            "paw_position": paws,
            "paw_contact": paws[:, 2] - PAW_RADIUS <= CONTACT_DISTANCE,
        }


# ---- metrics: a port of plant/src/metrics.rs ----------------------------------------------------------------------


def _cross(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _segment_distance(p, a, b):
    ab = np.subtract(b, a)
    ap = np.subtract(p, a)
    l2 = ab @ ab
    t = min(1.0, max(0.0, (ap @ ab) / l2)) if l2 > 0 else 0.0
    return float(np.hypot(*(ap - t * ab)))


def convex_hull(points):
    pts = sorted(map(tuple, points))
    if len(pts) <= 1:
        return pts
    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and _cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and _cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    hull = lower[:-1] + upper[:-1]
    return hull if len(set(hull)) > 1 else hull[:1]


def stability_margin(p, points):
    """Signed distance from p to the convex hull of points: positive inside, negative outside (or to a segment or
    point, which have no inside)."""
    hull = convex_hull(points)
    if len(hull) == 1:
        return -float(np.hypot(p[0] - hull[0][0], p[1] - hull[0][1]))
    if len(hull) == 2:
        return -_segment_distance(p, hull[0], hull[1])
    n = len(hull)
    inside = all(_cross(hull[i], hull[(i + 1) % n], p) >= 0 for i in range(n))
    dmin = min(_segment_distance(p, hull[i], hull[(i + 1) % n]) for i in range(n))
    return dmin if inside else -dmin


class Metrics:
    """Velocity along the initial heading, vibration (sum of per-axis population SDs of the trunk acceleration,
    in g), WSM over all four paws and the static margin over the paws in contact (mm), falls."""

    def __init__(self):
        self.samples = []

    def record(self, s):
        """Records a sample; returns True if it shows a fall."""
        self.samples.append(s)
        roll, pitch, _ = s["orientation"]
        return bool(s["trunk_position"][2] < 0.07 or abs(roll) > math.radians(40) or abs(pitch) > math.radians(40))

    def finish(self):
        first, last = self.samples[0], self.samples[-1]
        duration = last["time"] - first["time"]
        yaw = first["orientation"][2]
        d = last["trunk_position"] - first["trunk_position"]
        velocity = (d[0] * math.cos(yaw) + d[1] * math.sin(yaw)) / duration
        acc = np.array([s["trunk_acceleration"] for s in self.samples]) / G
        vibration = float(acc.std(axis=0).sum())
        wsm, sm = [], []
        for s in self.samples:
            com = s["com"][:2]
            paws = s["paw_position"][:, :2]
            wsm.append(stability_margin(com, paws) * 1000)
            c = s["paw_contact"]
            if c.any():
                sm.append(stability_margin(com, paws[c]) * 1000)
        return {
            "duration": duration,
            "velocity": velocity,
            "vibration": vibration,
            "wsm": float(np.mean(wsm)),
            "wsm_min": float(np.min(wsm)),
            "static_margin": float(np.mean(sm)) if sm else float("nan"),
            "duty": np.mean([s["paw_contact"] for s in self.samples], axis=0),
        }


def fitness(m, fell_missed=None):
    """`optimizer::gait::Fitness::default()` of the metrics."""
    v = max(m["velocity"], 0.002)
    backward = max(0.002 - m["velocity"], 0.0)
    f = 0.63 * m["vibration"] + 0.0115 / v + 50.0 * backward + 0.1 * math.exp(-m["wsm"] / 25.0)
    if fell_missed is not None:
        f += 20.0 * (1.0 + fell_missed)
    return f


def evaluate(robot, targets, duration=12.0):
    """Runs `targets` (an array of 12-vectors, one per 1 ms step, the set point at the start of the step) on the
    robot like `cosim::CoSimulation`: sample every 30 ms from t = 0, stop at a fall. Returns the metrics,
    with `fitness` and `fell`."""
    robot.reset()
    steps = round(duration / DT)
    rec = Metrics()
    fell = None
    for k in range(steps + 1):
        if k % SAMPLE_STEPS == 0 and rec.record(robot.sense()):
            fell = k * DT
            break
        if k == steps:
            break
        robot.step(targets[k])
    m = rec.finish()
    m["fell"] = fell is not None
    m["fitness"] = fitness(m, None if fell is None else min(1.0, max(0.0, 1.0 - fell / duration)))
    return m


def cpg_set_points(fmu_path, params, duration=12.0):
    """The FMU's joint set points (rad) at every 1 ms from t = 0, as 12-vectors in joint order (abductors 0),
    simulated by fmpy with `params` as start values."""
    from fmpy import simulate_fmu

    outputs = [f"{j}_{leg}" for j in ("hip", "knee") for leg in LEGS]
    r = simulate_fmu(
        str(fmu_path),
        stop_time=duration,
        step_size=DT,
        output_interval=DT,
        start_values=params,
        output=outputs,
    )
    n = round(duration / DT) + 1
    out = np.zeros((n, 12))
    for i, leg in enumerate(LEGS):
        out[:, 3 * i] = np.radians(r[f"hip_{leg}"][:n])
        out[:, 3 * i + 2] = np.radians(r[f"knee_{leg}"][:n])
    return out, r["time"][:n]
