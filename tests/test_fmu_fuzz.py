"""The stateful fuzz test of the FMUs' C ABI (tests/fuzz_fmi.py), one child process per FMU so that a crash in
the FMU is reported as a failure with the calls that led to it, not as a dead pytest; and the call sequences it
found, kept as regression tests.

Budget: GAITFMU_FUZZ_SECONDS per FMU (default 60, what CI runs); e.g. `GAITFMU_FUZZ_SECONDS=1800 .venv/bin/pytest
-q tests/test_fmu_fuzz.py` fuzzes for half an hour per FMU. GAITFMU_FUZZ_SECONDS=0 runs the minimum (4 rounds of
50 cases)."""

import math
import os
import signal
import subprocess
import sys
import tempfile
from ctypes import c_double
from pathlib import Path

import pytest
from fmi_abi import ERROR, OK, Fmu, Instance, Log, doubles, in_child, present_fmus, uints

HERE = Path(__file__).resolve().parent
FMUS = present_fmus()
SECONDS = float(os.environ.get("GAITFMU_FUZZ_SECONDS", "60"))


@pytest.mark.parametrize("path", FMUS, ids=[p.name for p in FMUS])
def test_random_call_sequences_through_the_c_abi(path):
    if not path.exists():
        pytest.fail(f"{path} does not exist: build it with `cargo xtask fmu`")
    with tempfile.NamedTemporaryFile("r", prefix="fuzz-trace-", suffix=".txt") as trace:
        cmd = [sys.executable, str(HERE / "fuzz_fmi.py"), "--fmu", str(path), "--seconds", str(SECONDS),
               "--trace", trace.name]
        # Generous: the budget, plus Hypothesis's shrinking of a failure (at most 5 minutes), plus start-up.
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=SECONDS + 420)
        except subprocess.TimeoutExpired as e:
            pytest.fail(f"the fuzzer did not finish: a call hangs?\n{e.stdout}\n{e.stderr}\n"
                        f"last case's calls:\n{Path(trace.name).read_text()[-4000:]}")
        print(p.stdout)
        if p.returncode < 0:
            pytest.fail(f"the FMU crashed the fuzzer with {signal.Signals(-p.returncode).name}; the calls of the "
                        f"case that crashed:\n{Path(trace.name).read_text()[-6000:]}\n{p.stderr[-4000:]}")
        assert p.returncode == 0, f"{p.stdout[-3000:]}\n{p.stderr[-12000:]}"
        assert "OK" in p.stdout.splitlines()[-1]


# -- Sequences the fuzzer found, minimised by Hypothesis, kept as regression tests --------------------------

@pytest.fixture(scope="module", params=FMUS, ids=[p.name for p in FMUS])
def fmu(request):
    f = Fmu(request.param)
    yield f
    f.close()


def state_bytes(inst):
    st, h = inst.get_state()
    st, data = inst.serialize(h)
    assert inst.free_state(h) == OK
    return data


@in_child(60)
def test_found_a_refused_set_real_stored_its_first_values(fmu):
    """Found by the fuzzer (2026-12-15), minimised:

        state = FmiMachine()
        instances_0 = state.first_instance()
        state.set_values(family='Real', sh=instances_0)   # draws: muFL twice, values 1.0 and -0.9999
        -> AssertionError: fmi2SetReal returned fmi2Error but changed the instance

    fmi2SetReal([muFL, muFL], [1.0, -0.9999]) stored muFL = 1.0 and then refused -0.9999 (below muFL's minimum):
    a refused call must change nothing. The same with an unknown value reference after a valid one."""
    log = Log()
    inst = Instance(fmu, log)
    first = next(v for v in fmu.variables if v.causality == "parameter" and v.type == "Real"
                 and v.min is not None and v.min > -1)
    inside = first.min + 0.5 * ((first.max or first.min + 2) - first.min)
    for vrs, vals in [([first.vr, first.vr], [inside, first.min - 1.0]), ([first.vr, 987_654], [inside, 1.0])]:
        before = state_bytes(inst)
        assert fmu.SetReal(inst.c, uints(vrs), 2, doubles(vals)) == ERROR
        assert state_bytes(inst) == before, f"fmi2SetReal({vrs}, {vals}) was refused but changed the instance"
    inst.free()


def real_values(fmu, inst):
    reals = [v for v in fmu.variables if v.type == "Real"]
    out = (c_double * len(reals))()
    status = fmu.GetReal(inst.c, uints([v.vr for v in reals]), len(reals), out)
    return status, {v.name: out[i] for i, v in enumerate(reals)}


@in_child(60)
def test_found_every_real_is_a_number_in_initialization_mode(fmu):
    """Found by the fuzzer (issue 25, 2026-12-22), minimised:

        instances_0 = state.first_instance()
        state.enter_initialization_mode(sh=instances_0)
        state.every_real_is_a_number(sh=instances_0)
        -> fmi2GetReal in ['init'] read non-finite values: [('wsm', nan), ('wsm_min', nan), ('static_margin', nan),
           ('static_margin_min', nan)]

    ers7.fmu's margins were NaN before the metrics' first sample (at fmi2ExitInitializationMode); they are 0
    until measured (see their descriptions, and the `samples` and `static_margin_valid` outputs)."""
    log = Log()
    inst = Instance(fmu, log)
    assert fmu.SetupExperiment(inst.c, 0, 0.0, 0.0, 0, 0.0) == OK
    assert fmu.EnterInitializationMode(inst.c) == OK
    status, values = real_values(fmu, inst)
    assert status == OK and all(math.isfinite(x) for x in values.values()), values
    inst.free()


@in_child(60)
def test_found_a_step_that_diverged_leaves_finite_outputs(fmu):
    """Found by the fuzzer (issue 25, 2026-12-22), minimised: cpg.fmu with its parameters at the bounds below
    and step_size = 0.1 s diverges within nine steps of 0.1 s (fmi2Error, 'the oscillator state became
    non-finite'); the outputs read in that state were -inf, inf and NaN. They stay those of the last good
    communication point."""
    if "muFL" not in fmu.by_name:
        pytest.skip("the case is cpg.fmu's (its parameters)")
    log = Log()
    bounds = {"muFL": 1e-4, "muHL": 1e-4, "OFL": -40.0, "OHL": -20.0, "KFL": -30.0, "KHL": 5.0, "omega_sw": 1.0,
              "duty_factor": 0.05, "alpha0": 0.01, "b0": 1.0, "coupling": 50.0, "knee_swing_lift": 0.0,
              "step_size": 0.1}
    inst = Instance(fmu, log).start(params=bounds)
    t, last_good = 0.0, None
    for _ in range(9):
        if fmu.DoStep(inst.c, t, 0.1, 1) != OK:
            break
        t += 0.1
        last_good = real_values(fmu, inst)[1]
    else:
        pytest.fail("the case no longer diverges: update it")
    assert "non-finite" in log.records[-1][3], log.records[-1]
    status, after = real_values(fmu, inst)
    assert status == OK and all(math.isfinite(x) for x in after.values()), after
    assert last_good is None or after == last_good
    # Found by the fuzzer again (2026-12-22): a state got after the failed step held the diverged network's
    # -inf, so fmi2DeSerializeFMUstate refused the FMU's own bytes. The network stays at the last good point.
    st, h = inst.get_state()
    assert st == OK, log.records[-1:]
    st, data = inst.serialize(h)
    assert st == OK, log.records[-1:]
    st, h2 = inst.deserialize(data)
    assert st == OK, log.records[-1:]
    assert inst.free_state(h) == OK and inst.free_state(h2) == OK
    inst.free()
