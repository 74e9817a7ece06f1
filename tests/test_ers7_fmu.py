"""ers7.fmu, the ERS-7 plant as an FMU: compliance (fmpy's validation), standing and walking behaviour
against the project's own numbers, independence of instances, and bad input refused with a message."""

import math
import shutil
import tempfile
import zipfile
from pathlib import Path

import fmpy
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from conftest import ROOT, Log

ERS7 = ROOT / "target" / "fmu" / "ers7.fmu"
CPG = ROOT / "target" / "fmu" / "cpg.fmu"
JOINTS = ["hip_FL", "hip_FR", "hip_HL", "hip_HR", "knee_FL", "knee_FR", "knee_HL", "knee_HR"]


@pytest.fixture(scope="module")
def ers7():
    if not ERS7.exists():
        pytest.fail(f"{ERS7} does not exist: build it with `cargo xtask fmu`")
    md = read_model_description(str(ERS7))
    d = extract(str(ERS7), unzipdir=tempfile.mkdtemp(prefix="ers7-test-"))
    yield md, d
    shutil.rmtree(d, ignore_errors=True)


def slave(md, d, name="ers7", params=None, ints=None):
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="ers7", instanceName=name)
    log = Log()
    s.instantiate(callbacks=log.callbacks)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    for k, v in (params or {}).items():
        s.setReal([vr[k]], [v])
    for k, v in (ints or {}).items():
        s.setInteger([vr[k]], [v])
    s.exitInitializationMode()
    return s, log, vr


def test_validates_and_packs_the_urdf():
    assert validate_fmu(str(ERS7)) == []
    names = zipfile.ZipFile(ERS7).namelist()
    assert "resources/ers7.urdf" in names and "binaries/linux64/ers7.so" in names
    urdf = zipfile.ZipFile(ERS7).read("resources/ers7.urdf")
    assert urdf == (ROOT / "models" / "ers7.urdf").read_bytes()


def test_declares_units_causality_and_the_engine_enumeration(ers7):
    md, _ = ers7
    v = {x.name: x for x in md.modelVariables}
    for j in JOINTS:
        assert v[j].causality == "input" and v[j].unit == "deg"
    assert float(v["knee_FL"].start) == 30.0 and float(v["hip_FL"].start) == 0.0
    assert v["engine"].type == "Enumeration" and v["engine"].causality == "parameter"
    items = [i.name for i in md.typeDefinitions[0].items]
    assert items == ["rapier", "tree"]
    for name, unit in [("trunk_z", "m"), ("pitch", "deg"), ("velocity", "m/s"), ("vibration", "g"),
                       ("wsm", "mm"), ("static_margin", "mm")]:
        assert v[name].causality == "output" and v[name].unit == unit, name
    assert v["fallen"].type == "Boolean" and v["contact_HR"].type == "Boolean"
    assert not md.coSimulation.canGetAndSetFMUstate
    assert md.defaultExperiment.stopTime == "12" and md.defaultExperiment.stepSize == "0.001"


@pytest.mark.parametrize("engine", [1, 2])
def test_stands_at_the_plants_height(engine):
    r = fmpy.simulate_fmu(str(ERS7), stop_time=2.0, output_interval=0.001, start_values={"engine": engine},
                          output=["trunk_z", "pitch", "fallen", "contact_FL", "contact_HR"])
    last = r[-1]
    assert abs(last["trunk_z"] - 0.144) < 0.002, last
    # The plant's own test: pitched 2.85 deg nose down (Webots 2.9), all four paws down, not fallen.
    assert 2.5 < last["pitch"] < 3.2, last
    assert last["contact_FL"] and last["contact_HR"] and not last["fallen"]


def real_outputs(md, s):
    outs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    return dict(zip((v.name for v in outs), s.getReal([v.valueReference for v in outs])))


def test_every_output_is_a_number_before_the_first_sample_and_after(ers7):
    """Issue 25: wsm (and the other margins) was NaN in initialization mode, before the metrics' first sample
    (found by random FMI call sequences). Every output is a number wherever it can be read: the margins are 0
    until they are measured, as their descriptions say, and `samples` / `static_margin_valid` tell a defined
    value from a measured one."""
    md, d = ers7
    v = {x.name: x for x in md.modelVariables}
    assert "0 before the first sample" in v["wsm"].description
    assert "0 while static_margin_valid is false" in v["static_margin"].description
    assert v["samples"].type == "Integer" and v["static_margin_valid"].type == "Boolean"
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="ers7", instanceName="early")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    early = real_outputs(md, s)
    assert all(math.isfinite(x) for x in early.values()), early
    assert early["wsm"] == early["wsm_min"] == early["static_margin"] == early["static_margin_min"] == 0.0
    assert early["velocity"] == early["vibration"] == 0.0 and early["fall_time"] == -1.0
    assert s.getInteger([v["samples"].valueReference]) == [0]
    assert s.getBoolean([v["static_margin_valid"].valueReference]) == [False]
    s.exitInitializationMode()
    # The first sample is taken at t = 0: the margins are measured from here on (all four paws are down).
    first = real_outputs(md, s)
    assert all(math.isfinite(x) for x in first.values()), first
    assert s.getInteger([v["samples"].valueReference]) == [1]
    assert s.getBoolean([v["static_margin_valid"].valueReference]) == [True]
    assert first["wsm"] == first["wsm_min"] > 10.0, first
    for k in range(90):
        s.doStep(k * 0.001, 0.001)
    assert s.getInteger([v["samples"].valueReference]) == [4]  # t = 0, 30, 60, 90 ms
    assert all(math.isfinite(x) for x in real_outputs(md, s).values())
    s.terminate()
    s.freeInstance()


def test_two_instances_are_independent(ers7):
    md, d = ers7
    a, _, vr = slave(md, d, "a")
    b, _, _ = slave(md, d, "b")
    hips = [vr[j] for j in JOINTS[:4]]
    for k in range(500):
        a.setReal(hips, [20.0, 20.0, -20.0, -20.0])
        a.doStep(k * 0.001, 0.001)
        b.doStep(k * 0.001, 0.001)
    c, _, _ = slave(md, d, "c")
    for k in range(500):
        c.doStep(k * 0.001, 0.001)
    za, zb, zc = (s.getReal([vr["angle_hip_FL"]])[0] for s in (a, b, c))
    assert za > 15.0, za
    assert zb == zc and abs(zb) < 0.5, (zb, zc)


def test_driven_by_cpg_fmu_it_walks_like_the_projects_master(ers7):
    """The two FMUs wired by name in fmpy, the CPG's outputs at t feeding the step from t (the in-process
    master's order): the tree engine's numbers of the default gait (README: 0.0382 m/s, 0.297 g, 60.7 mm)."""
    md, d = ers7
    cmd = read_model_description(str(CPG))
    cd = extract(str(CPG), unzipdir=tempfile.mkdtemp(prefix="cpg-test-"))
    cpg = FMU2Slave(guid=cmd.guid, unzipDirectory=cd, modelIdentifier="cpg", instanceName="cpg")
    cpg.instantiate()
    cpg.setupExperiment(startTime=0.0)
    cpg.enterInitializationMode()
    cpg.exitInitializationMode()
    cvr = {v.name: v.valueReference for v in cmd.modelVariables}
    ers, _, vr = slave(md, d)
    src = [cvr[j] for j in JOINTS]
    dst = [vr[j] for j in JOINTS]
    for k in range(12000):
        ers.setReal(dst, cpg.getReal(src))
        ers.doStep(k * 0.001, 0.001)
        cpg.doStep(k * 0.001, 0.001)
    v, vib, wsm = ers.getReal([vr["velocity"], vr["vibration"], vr["wsm"]])
    assert abs(v - 0.0382) < 0.0005 and abs(vib - 0.297) < 0.002 and abs(wsm - 60.7) < 0.1, (v, vib, wsm)
    assert not ers.getBoolean([vr["fallen"]])[0]
    shutil.rmtree(cd, ignore_errors=True)


def test_a_fall_is_an_output_not_an_error(ers7):
    md, d = ers7
    s, _, vr = slave(md, d)
    # Fore knees folded fully and hind hips thrown back: the robot tips over.
    for k in range(3000):
        s.setReal([vr["knee_FL"], vr["knee_FR"], vr["hip_HL"], vr["hip_HR"]], [127.0, 127.0, 90.0, 90.0])
        s.doStep(k * 0.001, 0.001)
        if s.getBoolean([vr["fallen"]])[0]:
            break
    assert s.getBoolean([vr["fallen"]])[0]
    t_fall = s.getReal([vr["fall_time"]])[0]
    assert 0.0 < t_fall <= 3.0
    v = s.getReal([vr["velocity"]])[0]
    s.doStep((k + 1) * 0.001, 0.1)
    assert s.getReal([vr["velocity"]])[0] == v, "the metrics stop at the fall"


def error_of(call, log, *words):
    log.clear()
    with pytest.raises(Exception):
        call()
    for w in words:
        assert w in log.text(), (w, log.text())


def test_bad_input_is_refused_and_the_instance_stays_usable(ers7):
    md, d = ers7
    s, log, vr = slave(md, d)
    error_of(lambda: s.setReal([vr["hip_FL"]], [float("nan")]), log, "hip_FL", "finite")
    error_of(lambda: s.setReal([vr["knee_HR"]], [float("inf")]), log, "knee_HR", "finite")
    error_of(lambda: s.setReal([vr["friction"]], [0.5]), log, "friction", "fixed")
    error_of(lambda: s.setReal([vr["trunk_z"]], [0.5]), log, "trunk_z", "output")
    error_of(lambda: s.doStep(0.0, 0.0015), log, "whole number", "step_size")
    error_of(lambda: s.doStep(0.0, 1e6), log, "max_internal_steps")
    error_of(lambda: s.getFMUstate(), log, "FMU states")
    s.doStep(0.0, 0.001)
    assert s.getReal([vr["trunk_z"]])[0] > 0.13

    t, log2, vr = slave(md, d, "t")
    u = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="ers7", instanceName="u")
    ulog = Log()
    u.instantiate(callbacks=ulog.callbacks)
    error_of(lambda: u.setInteger([vr["engine"]], [3]), ulog, "engine", "3")
    error_of(lambda: u.setReal([vr["friction"]], [-1.0]), ulog, "friction", "range")
    error_of(lambda: u.doStep(0.0, 0.001), ulog, "may not be called")


def test_a_shipped_urdf_that_cannot_be_read_refuses_the_instance(tmp_path):
    """Issue 25: resources/ers7.urdf that is not UTF-8 text, or a folder, is refused with its name instead of
    the compiled-in URDF silently standing in for it."""
    md = read_model_description(str(ERS7))
    for name, spoil in [
        ("not-utf8", lambda p: p.write_bytes(b"<robot name=\"\xff\"/>")),
        ("folder", lambda p: (p.unlink(), p.mkdir())),
    ]:
        d = extract(str(ERS7), unzipdir=str(tmp_path / name))
        spoil(Path(d) / "resources" / "ers7.urdf")
        s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="ers7", instanceName=name)
        log = Log()
        with pytest.raises(Exception):
            s.instantiate(callbacks=log.callbacks)
        assert "ers7.urdf" in log.text(), (name, log.text())


def walk_wired(ers7, cpg_inputs=None, seconds=12.0):
    """cpg.fmu driving ers7.fmu in fmpy (the in-process master's order), the CPG's inputs held constant."""
    md, d = ers7
    cmd = read_model_description(str(CPG))
    cd = extract(str(CPG), unzipdir=tempfile.mkdtemp(prefix="cpg-test-"))
    cpg = FMU2Slave(guid=cmd.guid, unzipDirectory=cd, modelIdentifier="cpg", instanceName="cpg")
    cpg.instantiate()
    cpg.setupExperiment(startTime=0.0)
    cpg.enterInitializationMode()
    cvr = {v.name: v.valueReference for v in cmd.modelVariables}
    for k, v in (cpg_inputs or {}).items():
        cpg.setReal([cvr[k]], [v])
    cpg.exitInitializationMode()
    ers, _, vr = slave(md, d)
    src = [cvr[j] for j in JOINTS]
    dst = [vr[j] for j in JOINTS]
    for k in range(round(seconds / 0.001)):
        ers.setReal(dst, cpg.getReal(src))
        ers.doStep(k * 0.001, 0.001)
        cpg.doStep(k * 0.001, 0.001)
    names = ["heading", "yaw_rate", "lateral_drift", "path_curvature", "strides", "stride_period",
             "phase_lag_FR", "phase_lag_HL", "phase_lag_HR", "velocity", "trunk_x", "trunk_y"]
    out = dict(zip(names, ers.getReal([vr[n] for n in names])))
    out.update({f"duty_{leg}": v for leg, v in zip(["FL", "FR", "HL", "HR"], ers.getReal(
        [vr[f"duty_factor_{leg}"] for leg in ["FL", "FR", "HL", "HR"]]))})
    shutil.rmtree(cd, ignore_errors=True)
    return out


def test_the_crawls_contacts_give_its_phase_relations_and_a_straight_path(ers7):
    """The default gait on the tree engine: the paws step in the CPG's sequence (lags 0.5, 0.75, 0.25 of the
    stride behind FL, measured 0.500, 0.715, 0.245) at its period (2.09 s; measured over five strides, the
    first from the standing start, 2.06 s), with the duty factors of `optimizer simulate` (0.641 0.641 0.786
    0.711) and hardly a turn."""
    m = walk_wired(ers7)
    assert m["strides"] == 5 and abs(m["stride_period"] - 4 * math.pi / 6) < 0.05, m
    for leg, want in [("FR", 0.5), ("HL", 0.75), ("HR", 0.25)]:
        assert abs(m[f"phase_lag_{leg}"] - want) < 0.05, (leg, m)
    for leg, want in [("FL", 0.641), ("FR", 0.641), ("HL", 0.786), ("HR", 0.711)]:
        assert abs(m[f"duty_{leg}"] - want) < 0.001, (leg, m)
    assert abs(m["heading"]) < 3 and abs(m["yaw_rate"]) < 0.3 and abs(m["lateral_drift"]) < 0.05, m


def test_a_commanded_left_turn_curves_the_path_left(ers7):
    """turn = 1 into cpg.fmu: measured 53 deg of heading in 12 s (4.4 deg/s), a path of radius 0.64 m."""
    m = walk_wired(ers7, {"turn": 1.0})
    assert 40 < m["heading"] < 70 and abs(m["yaw_rate"] - m["heading"] / 12.0) < 0.1, m
    assert 1.2 < m["path_curvature"] < 2.5 and m["lateral_drift"] > 0.1, m
    # The fitted circle's radius against the chord and heading change of the path (a circular arc).
    chord = math.hypot(m["trunk_x"], m["trunk_y"])
    arc_radius = chord / (2 * math.sin(math.radians(m["heading"]) / 2))
    assert abs(1 / m["path_curvature"] / arc_radius - 1) < 0.2, (arc_radius, m)
