"""MuJoCo's step on the same ERS-7 as the plant benchmark (`plant_step`): microseconds per 1 ms step, standing and
crawling, best of two 12 s runs after a 1 s warm-up, like `cargo bench -p plant --bench plant_step`.

The model is the cross-check's (tests/mujoco_ers7.py) with the servo's spring as a joint actuator
(`Ers7(servo_actuators=True)`: the same law; stepped the same way, 2 s of the crawl end within 2e-15 of the
cross-check's `qfrc_applied` form), so that a whole run is one `mujoco.rollout` call: the set points are
computed before the run and the 12,000 `mj_step`s run in C with no Python in the loop. "standing" holds the initial
pose; "crawl" is the crude crawl of the plant's tests (plant/tests/support/crawl.rs, ported below).

Run: `.venv/bin/python plant/benches/mujoco_step.py` (or `scripts/bench-vs-mujoco`, which runs it and the tree
engine back to back and prints the ratio).
"""

import math
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

sys.path.insert(0, str(Path(__file__).resolve().parent.parent.parent / "tests"))
import mujoco_ers7 as mj  # noqa: E402

SECONDS = 12.0
WARM_UP = 1.0


def crawl(t):
    """The crude crawl of plant/tests/support/crawl.rs at time `t`: 12 joint angles in the cross-check's order."""
    period, amp, lift = 2.0, math.radians(12.0), math.radians(25.0)
    out = np.zeros(12)
    for leg, delay in enumerate([0.0, 0.5, 0.75, 0.25]):
        s = (t / period - delay) % 1.0
        if s < 0.75:
            fwd, knee = amp * (1.0 - 2.0 * s / 0.75), mj.KNEE0
        else:
            u = (s - 0.75) / 0.25
            fwd, knee = amp * (-1.0 + 2.0 * u), mj.KNEE0 + lift * math.sin(math.pi * u)
        out[3 * leg] = fwd if leg < 2 else -fwd
        out[3 * leg + 2] = knee
    return out


def controls(robot, walk, steps):
    """The actuators' ctrl for `steps` steps from the initial state: the servo ramp towards the set points."""
    robot.reset()
    stand = robot.ref.copy()
    ctrl = np.zeros((steps, 12))
    for k in range(steps):
        ctrl[k] = robot.servo_ctrl(crawl(k * mj.DT) if walk else stand)
    return ctrl


def run(robot, ctrl):
    """Seconds per step of one rollout of `ctrl` from the initial state; the final trunk height and x."""
    m, d = robot.model, robot.data
    robot.reset()
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.zeros(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state0, spec)
    start = time.perf_counter()
    states, _ = rollout.rollout(m, d, state0[None, :], ctrl[None, :, :])
    elapsed = time.perf_counter() - start
    pos = states[0, -1, 1:4]  # FULLPHYSICS: time, then qpos (the free joint's position first)
    return elapsed / len(ctrl), pos[2], pos[0]


def main():
    robot = mj.Ers7(servo_actuators=True)
    print(f"mujoco_step: MuJoCo {mujoco.__version__}, {SECONDS} s simulated per case, dt = 1 ms, best of 2 runs after a warm-up")
    for name, walk in [("standing", False), ("crawl", True)]:
        run(robot, controls(robot, walk, round(WARM_UP / mj.DT)))
        ctrl = controls(robot, walk, round(SECONDS / mj.DT))
        a, b = run(robot, ctrl), run(robot, ctrl)
        best = min(a, b)
        print(
            f"mujoco {name:9}: {best[0] * 1e6:7.1f} us/step  real-time factor {1e-3 / best[0]:6.1f}"
            f"  (final z {best[1]:.4f} m, x {best[2]:+.4f} m)"
        )


if __name__ == "__main__":
    main()
