"""The FMU's outputs are the paper's CPG: hip amplitude sqrt(mu), mean O, period 4 pi / omega_sw, duty factor
0.75 and the crawl sequence FL, HR, FR, HL with lags of a quarter period - for the default parameters and for
other parameter sets inside the bounds, at 1 ms and 10 ms communication steps."""

import math

import numpy as np
import pytest
from fmpy import simulate_fmu

LEGS = ["FL", "FR", "HL", "HR"]
FORE = {"FL": True, "FR": True, "HL": False, "HR": False}
DELAY = {"FL": 0.0, "HR": 0.25, "FR": 0.5, "HL": 0.75}
OUTPUTS = [f"{j}_{leg}" for j in ("hip", "knee", "stance") for leg in LEGS]

PARAMETER_SETS = {
    "default": {},
    "slowest": {"omega_sw": 1.0, "muFL": 3600.0, "muHL": 100.0, "OFL": -40.0, "OHL": 40.0},
    "fastest": {"omega_sw": 12.0, "muFL": 25.0, "muHL": 400.0, "OFL": 20.0, "OHL": -20.0, "KFL": -30.0, "KHL": 127.0},
    "tiny amplitude": {"omega_sw": 3.0, "muFL": 1.0, "muHL": 2.25, "OFL": 0.0, "OHL": 10.0, "KFL": 60.0, "KHL": 5.0},
}


def start(md, name):
    return float(next(v for v in md.modelVariables if v.name == name).start)


def simulate(fmu_path, md, params, step, periods=4, stop=None):
    omega = params.get("omega_sw", start(md, "omega_sw"))
    period = 4 * math.pi / omega
    stop = stop or round(periods * period / step) * step
    r = simulate_fmu(fmu_path, stop_time=stop, output_interval=step, start_values=params, output=OUTPUTS)
    return r, period


def lift_offs(r, leg):
    s = r[f"stance_{leg}"].astype(bool)
    idx = np.nonzero(s[:-1] & ~s[1:])[0] + 1
    return r["time"][idx]


def gait_measures(r, period, md, params):
    """What an engineer would measure on the outputs: amplitude, mean, period, duty factor, lags."""
    t = r["time"]
    fl = lift_offs(r, "FL")
    assert len(fl) >= 3, "FL should lift off at least three times"
    # Analyse whole periods between the first and last FL lift-off.
    window = (t >= fl[0]) & (t < fl[-1])
    out = {"period": np.diff(fl).mean()}
    for leg in LEGS:
        hip = r[f"hip_{leg}"][window]
        out[f"amp_{leg}"] = (hip.max() - hip.min()) / 2
        out[f"mean_{leg}"] = hip.mean()
        out[f"duty_{leg}"] = r[f"stance_{leg}"][window].astype(bool).mean()
        # Independent of the stance flag: stance is when the paw moves backward (fore hip angle decreasing,
        # hind hip angle increasing).
        d = np.diff(r[f"hip_{leg}"])[window[1:]]
        backward = d < 0 if FORE[leg] else d > 0
        out[f"duty_motion_{leg}"] = backward.mean()
        lags = []
        for t0 in fl[:-1]:
            nxt = lift_offs(r, leg)
            nxt = nxt[nxt >= t0 - 1e-9]
            lags.append((nxt[0] - t0) / period)
        out[f"lag_{leg}"] = np.mean(lags)
    return out


@pytest.mark.parametrize("name", PARAMETER_SETS)
def test_gait_matches_the_cpg_equations(fmu_path, md, name):
    params = PARAMETER_SETS[name]
    r, period = simulate(fmu_path, md, params, 0.001)
    m = gait_measures(r, period, md, params)
    beta = start(md, "duty_factor")
    assert m["period"] == pytest.approx(period, rel=0.02)
    for leg in LEGS:
        girdle = "FL" if FORE[leg] else "HL"
        mu = params.get(f"mu{girdle}", start(md, f"mu{girdle}"))
        offset = params.get(f"O{girdle}", start(md, f"O{girdle}"))
        assert m[f"amp_{leg}"] == pytest.approx(math.sqrt(mu), rel=0.02), leg
        assert m[f"mean_{leg}"] == pytest.approx(offset, abs=1.0), leg
        assert m[f"duty_{leg}"] == pytest.approx(beta, abs=0.02), leg
        assert m[f"duty_motion_{leg}"] == pytest.approx(beta, abs=0.02), leg
        assert m[f"lag_{leg}"] == pytest.approx(DELAY[leg], abs=0.02), leg


def test_lift_off_order_is_fl_hr_fr_hl(fmu_path, md):
    r, period = simulate(fmu_path, md, {}, 0.001, periods=3)
    events = sorted((t, leg) for leg in LEGS for t in lift_offs(r, leg))
    order = [leg for _, leg in events]
    first = order.index("FL")
    assert order[first:first + 8] == ["FL", "HR", "FR", "HL"] * 2


def test_knees_hold_stance_angle_in_stance_and_lift_in_swing(fmu_path, md):
    r, _ = simulate(fmu_path, md, {"KFL": 40.0, "KHL": 20.0}, 0.001, periods=2)
    lift = start(md, "knee_swing_lift")
    for leg, k in [("FL", 40.0), ("FR", 40.0), ("HL", 20.0), ("HR", 20.0)]:
        knee, stance = r[f"knee_{leg}"], r[f"stance_{leg}"].astype(bool)
        assert np.allclose(knee[stance], k)
        assert knee[~stance].max() == pytest.approx(k + lift, abs=0.5)
        assert knee.min() == pytest.approx(k)


@pytest.mark.parametrize("name", ["default", "fastest"])
def test_10ms_communication_steps_give_the_1ms_result(fmu_path, md, name):
    params = PARAMETER_SETS[name]
    fine, _ = simulate(fmu_path, md, params, 0.001, stop=3.0)
    coarse, _ = simulate(fmu_path, md, params, 0.01, stop=3.0)
    assert len(coarse) == 301
    # Compare at the common communication points.
    idx = np.searchsorted(fine["time"], coarse["time"] - 1e-9)
    for name_ in OUTPUTS:
        a, b = fine[name_][idx].astype(float), coarse[name_].astype(float)
        assert np.max(np.abs(a - b)) < 1e-9, name_


def test_default_experiment_runs_with_no_options(fmu_path):
    r = simulate_fmu(fmu_path)
    assert r["time"][-1] == pytest.approx(12.0)
    assert np.ptp(r["hip_FL"]) > 1.0
