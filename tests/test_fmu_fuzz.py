"""The stateful fuzz test of the FMUs' C ABI (tests/fuzz_fmi.py), one child process per FMU so that a crash in
the FMU is reported as a failure with the calls that led to it, not as a dead pytest; and the call sequences it
found, kept as regression tests.

Budget: GAITFMU_FUZZ_SECONDS per FMU (default 60, what CI runs); e.g. `GAITFMU_FUZZ_SECONDS=1800 .venv/bin/pytest
-q tests/test_fmu_fuzz.py` fuzzes for half an hour per FMU. GAITFMU_FUZZ_SECONDS=0 runs the minimum (4 rounds of
50 cases)."""

import os
import signal
import subprocess
import sys
import tempfile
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
