"""FMU state and instances: snapshots restore exactly, serialization round-trips, instances are independent
(also on several threads at once), reset returns to the start values."""

import threading

import pytest
from conftest import new_slave, started

HIPS_KNEES = ["hip_FL", "hip_FR", "hip_HL", "hip_HR", "knee_FL", "knee_FR", "knee_HL", "knee_HR"]


def outputs(slave, vr):
    return slave.getReal([vr[n] for n in HIPS_KNEES]) + [int(b) for b in slave.getBoolean(
        [vr[f"stance_{leg}"] for leg in ["FL", "FR", "HL", "HR"]])]


def run(slave, vr, t0, n, h=0.001):
    trace = []
    for k in range(n):
        slave.doStep(currentCommunicationPoint=t0 + k * h, communicationStepSize=h)
        trace.append(outputs(slave, vr))
    return trace


def test_get_step_set_step_is_identical(md, unzipdir, vr):
    s, _ = started(md, unzipdir)
    run(s, vr, 0.0, 300)
    state = s.getFMUstate()
    first = run(s, vr, 0.3, 500)
    s.setFMUstate(state)
    again = run(s, vr, 0.3, 500)
    assert first == again
    s.freeFMUstate(state)
    s.terminate()
    s.freeInstance()


def test_serialize_round_trip_into_another_instance(md, unzipdir, vr):
    a, _ = started(md, unzipdir, {"muFL": 900.0, "omega_sw": 8.0}, name="a")
    run(a, vr, 0.0, 700)
    blob = a.serializeFMUstate(a.getFMUstate())
    assert isinstance(blob, (bytes, bytearray)) and len(blob) > 0
    expected = run(a, vr, 0.7, 400)
    b, _ = started(md, unzipdir, name="b")
    b.setFMUstate(b.deSerializeFMUstate(blob))
    assert b.getReal([vr["muFL"], vr["omega_sw"]]) == [900.0, 8.0]
    assert run(b, vr, 0.7, 400) == expected
    for s in (a, b):
        s.terminate()
        s.freeInstance()


def test_corrupt_serialized_state_is_rejected(md, unzipdir):
    s, log = started(md, unzipdir)
    blob = bytes(s.serializeFMUstate(s.getFMUstate()))
    with pytest.raises(Exception):
        s.deSerializeFMUstate(blob[: len(blob) // 2])
    assert "serialized" in log.text()
    s.freeInstance()


def test_two_instances_in_one_process_stay_independent(md, unzipdir, vr):
    pa, pb = {"muFL": 100.0, "omega_sw": 3.0}, {"muFL": 1600.0, "omega_sw": 10.0}
    alone_a, _ = started(md, unzipdir, pa, name="alone_a")
    ref_a = run(alone_a, vr, 0.0, 1000)
    alone_b, _ = started(md, unzipdir, pb, name="alone_b")
    ref_b = run(alone_b, vr, 0.0, 1000)
    a, _ = started(md, unzipdir, pa, name="a")
    b, _ = started(md, unzipdir, pb, name="b")
    got_a, got_b = [], []
    for k in range(1000):  # interleaved
        got_a += run(a, vr, k * 0.001, 1)
        got_b += run(b, vr, k * 0.001, 1)
    assert got_a == ref_a and got_b == ref_b
    assert ref_a != ref_b


def test_instances_on_several_threads(md, unzipdir, vr):
    params = [{"muFL": 100.0 * (i + 1), "omega_sw": 2.0 + i} for i in range(4)]
    expected = []
    for i, p in enumerate(params):
        s, _ = started(md, unzipdir, p, name=f"seq{i}")
        expected.append(run(s, vr, 0.0, 2000))
    got = [None] * len(params)

    def work(i):
        s, _ = started(md, unzipdir, params[i], name=f"thr{i}")
        got[i] = run(s, vr, 0.0, 2000)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(params))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert got == expected


def test_reset_restores_start_values_and_time(md, unzipdir, vr):
    s, _ = started(md, unzipdir, {"muFL": 2500.0})
    first = run(s, vr, 0.0, 200)
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    assert s.getReal([vr["muFL"]]) == [float(next(v.start for v in md.modelVariables if v.name == "muFL"))]
    s.setReal([vr["muFL"]], [2500.0])
    s.exitInitializationMode()
    assert run(s, vr, 0.0, 200) == first


def test_tunable_parameter_changes_while_stepping(md, unzipdir, vr):
    s, _ = started(md, unzipdir, {"muFL": 400.0})
    run(s, vr, 0.0, 3000)
    s.setReal([vr["muFL"]], [1600.0])
    trace = run(s, vr, 3.0, 4000)
    hips = [o[0] for o in trace[2000:]]
    assert (max(hips) - min(hips)) / 2 == pytest.approx(40.0, rel=0.02)
