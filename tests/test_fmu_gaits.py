"""The gait family of the packaged cpg.fmu through fmpy: the default crawl bit for bit what it was before the
gaits existed, the gait parameter, the drive / turn / gait_command inputs driven as fmpy input signals, and
the new outputs (gait_active, gait_transition, phase_XX)."""

import hashlib
import math

import numpy as np
import pytest
from fmpy import simulate_fmu

LEGS = ["FL", "FR", "HL", "HR"]
JOINTS = [f"{k}_{leg}" for k in ("hip", "knee") for leg in LEGS] + [f"stance_{leg}" for leg in LEGS]
GAITS = {"walk": 1, "trot": 2, "pace": 3, "bound": 4}
DELAYS = {"walk": [0, 0.5, 0.75, 0.25], "trot": [0, 0.5, 0.5, 0], "pace": [0, 0.5, 0, 0.5],
          "bound": [0, 0, 0.5, 0.5]}

# SHA-256 of the default experiment's outputs (12 s at 1 ms through fmpy's simulate_fmu: hip_XX, knee_XX,
# stance_XX, each column as little-endian float64, in JOINTS order) of the cpg.fmu built from commit 90144f8,
# the last one before the gait family; the same function, `outputs_hash`, on that FMU gave this value.
CRAWL_BEFORE_THE_GAITS = "d465cb579687ba1e3b5f82f2734a6485a05f65cc3bdf37ed54d724325a9f1c20"


def outputs_hash(result):
    h = hashlib.sha256()
    for name in JOINTS:
        h.update(np.ascontiguousarray(result[name], dtype="<f8").tobytes())
    return h.hexdigest()


def test_the_default_crawl_is_bit_for_bit_what_it_was_before_the_gaits(fmu_path):
    r = simulate_fmu(fmu_path, stop_time=12.0, output_interval=1e-3, output=JOINTS)
    assert len(r) == 12001
    assert outputs_hash(r) == CRAWL_BEFORE_THE_GAITS
    # And with the commands set explicitly to their neutral start values.
    inputs = np.array([(0.0, 0.0, 0.0), (12.0, 0.0, 0.0)], dtype=[("time", float), ("drive", float), ("turn", float)])
    r = simulate_fmu(fmu_path, stop_time=12.0, output_interval=1e-3, output=JOINTS, input=inputs)
    assert outputs_hash(r) == CRAWL_BEFORE_THE_GAITS


def test_the_commands_are_inputs_with_ranges_and_the_gaits_an_enumeration(md):
    v = {x.name: x for x in md.modelVariables}
    for name, lo, hi in [("drive", 0, 1), ("turn", -1, 1)]:
        assert (v[name].causality, v[name].variability, v[name].type) == ("input", "continuous", "Real")
        assert (float(v[name].min), float(v[name].max), float(v[name].start)) == (lo, hi, 0.0)
        assert v[name].unit == "1"
    g = v["gait_command"]
    assert (g.causality, g.variability, g.type, int(g.start)) == ("input", "discrete", "Integer", 0)
    assert (int(g.min), int(g.max)) == (0, 4)
    gait = v["gait"]
    assert (gait.causality, gait.variability, gait.type, int(gait.start)) == ("parameter", "fixed", "Enumeration", 1)
    items = {i.name: int(i.value) for i in gait.declaredType.items}
    assert items == GAITS
    assert v["gait_active"].declaredType.name == gait.declaredType.name
    for leg in LEGS:
        assert v[f"phase_{leg}"].unit == "rad" and v[f"phase_{leg}"].causality == "output"


def lags(r, period):
    """Each leg's lift-off lag behind FL (fraction of the period), over the last full cycles."""
    t = r["time"]
    offs = {}
    for leg in LEGS:
        s = r[f"stance_{leg}"].astype(bool)
        offs[leg] = t[np.nonzero(s[:-1] & ~s[1:])[0] + 1]
    out = []
    for leg in LEGS:
        t0 = offs["FL"][-3]
        nxt = offs[leg][offs[leg] >= t0 - 1e-9][0]
        out.append((nxt - t0) / period)
    return out


@pytest.mark.parametrize("gait", GAITS)
def test_the_gait_parameter_starts_each_gait_locked(fmu_path, gait):
    beta = {"walk": 0.75}.get(gait, 0.5)
    period = math.pi / (6.0 * (1 - beta) / beta) + math.pi / 6.0
    r = simulate_fmu(fmu_path, stop_time=4 * period, output_interval=1e-3, start_values={"gait": GAITS[gait]},
                     output=JOINTS + ["gait_active", "gait_transition"] + [f"phase_{leg}" for leg in LEGS])
    assert set(r["gait_active"]) == {GAITS[gait]}
    assert set(r["gait_transition"]) == {1.0}
    for leg, lag, want in zip(LEGS, lags(r, period), DELAYS[gait]):
        assert abs(lag - want) < 0.02, (gait, leg, lag)
        duty = r[f"stance_{leg}"].astype(bool).mean()
        assert abs(duty - beta) < 0.02, (gait, leg, duty)
        phase = r[f"phase_{leg}"]
        assert phase.min() >= 0 and phase.max() < 2 * math.pi
        # Stance (phase below 2 pi beta) exactly when the stance flag says so, but at the switch instants.
        agree = ((phase < 2 * math.pi * beta) == r[f"stance_{leg}"].astype(bool)).mean()
        assert agree > 0.99, (gait, leg, agree)


def test_a_drive_ramp_switches_walk_to_trot_and_back_with_hysteresis(fmu_path):
    # 0 -> 1 over 8 s, then back to 0 over 8 s (fmpy interpolates the input linearly).
    inputs = np.array([(0.0, 0.0), (8.0, 1.0), (16.0, 0.0)], dtype=[("time", float), ("drive", float)])
    r = simulate_fmu(fmu_path, stop_time=16.0, output_interval=1e-3, input=inputs,
                     output=["gait_active", "gait_transition", "hip_FL"])
    g = r["gait_active"]
    changes = np.nonzero(np.diff(g))[0] + 1
    assert len(changes) == 2, changes
    up, down = r["time"][changes]
    assert list(g[changes]) == [GAITS["trot"], GAITS["walk"]]
    # Up at drive 0.5 (t = 4 s), down below 0.4 (t = 8 + 0.6 * 8 = 12.8 s): one communication step late at most.
    assert 4.0 <= up <= 4.003 and 12.8 <= down <= 12.803, (up, down)
    assert r["gait_transition"][changes[0]] < 0.01
    # The drive raises the frequency: from t = 6.5 to 9.5 s the drive is 0.81 .. 1, so omega_sw = 6 (1 + drive)
    # is 11.4 rad/s on average and the trot's period 2 pi / 11.4 = 0.55 s (4 pi / 6 = 2.09 s at drive 0). FL
    # crosses its offset (hip -5 deg) upward once a period.
    hip = r["hip_FL"] + 5.0
    ups = r["time"][np.nonzero((hip[:-1] < 0) & (hip[1:] >= 0))[0]]
    late = np.diff(ups[(ups > 6.5) & (ups < 9.5)]).mean()
    assert abs(late - 2 * math.pi / 11.4) < 0.02, late


def test_gait_command_switches_directly_and_hands_back_to_the_drive(fmu_path):
    inputs = np.array([(0.0, 0), (2.0, 0), (2.0, 4), (6.0, 4), (6.0, 0), (10.0, 0)],
                      dtype=[("time", float), ("gait_command", np.int32)])
    r = simulate_fmu(fmu_path, stop_time=10.0, output_interval=1e-3, input=inputs,
                     output=["gait_active", "gait_transition"] + JOINTS)
    t, g = r["time"], r["gait_active"]
    assert set(g[t < 2.0]) == {GAITS["walk"]}
    assert set(g[(t > 2.01) & (t < 10.0)]) == {GAITS["bound"]}, "releasing the command keeps the gait"
    # The transition completes within a cycle of the bound (1.05 s at omega_sw 6).
    done = t[(t > 2.0) & (r["gait_transition"] == 1.0)][0]
    assert done - 2.0 < 1.05
    # No set point steps further than in the steady walk.
    steady = np.abs(np.diff(r["hip_FL"][t < 2.0])).max()
    for leg in LEGS:
        assert np.abs(np.diff(r[f"hip_{leg}"])).max() <= steady * (1 + 1e-4), leg


@pytest.mark.parametrize("name,value", [("drive", 1.5), ("drive", -0.1), ("turn", 2.0), ("turn", float("nan"))])
def test_a_command_outside_its_range_is_refused_with_its_name(fmu_path, name, value, capsys):
    inputs = np.array([(0.0, 0.0), (1.0, value)], dtype=[("time", float), (name, float)])
    with pytest.raises(Exception, match="fmi2SetReal failed"):
        simulate_fmu(fmu_path, stop_time=1.0, output_interval=1e-3, input=inputs, output=["hip_FL"])
    # fmpy prints what the FMU logs: the variable and its range.
    logged = capsys.readouterr().out
    assert f"fmi2SetReal: {name} = " in logged and "outside its range" in logged, logged


def test_a_turn_shortens_the_strides_on_its_side(fmu_path):
    inputs = np.array([(0.0, 0.6), (8.0, 0.6)], dtype=[("time", float), ("turn", float)])
    r = simulate_fmu(fmu_path, stop_time=8.0, output_interval=1e-3, input=inputs, output=JOINTS)
    tail = r["time"] > 4.0
    amp = {leg: np.ptp(r[f"hip_{leg}"][tail]) / 2 for leg in LEGS}
    # turn_amplitude_gain 0.5: left legs 15 * (1 - 0.3) = 10.5 deg, right legs 15 * 1.3 = 19.5 deg.
    for leg, want in [("FL", 10.5), ("HL", 10.5), ("FR", 19.5), ("HR", 19.5)]:
        assert abs(amp[leg] - want) < 0.15, (leg, amp[leg])
