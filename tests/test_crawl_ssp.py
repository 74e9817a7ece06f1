"""crawl.ssp, the CPG driving the ERS-7 as an SSP 1.0 system: valid against the SSP 1.0 schemas fmpy ships,
wired as documented, and walking in fmpy's own SSP runner within 5 % of our master.

fmpy's `simulate_ssp` steps every component and then copies the connections (Jacobi order, like our
master), but its connectors start at 0.0 (the plant's first 1 ms step sees hips and knees at 0 instead of
the CPG's outputs at t = 0), it ignores the SSD's parameter bindings (the FMUs' start values apply; they
are the same numbers as crawl.ssv) and it accumulates time, so it takes 12001 steps of 1 ms for 12 s."""

import os
import re
import subprocess
import zipfile

import pytest
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssd, read_ssv

from conftest import ROOT

SSP = ROOT / "target" / "fmu" / "crawl.ssp"
JOINTS = ["hip_FL", "hip_FR", "hip_HL", "hip_HR", "knee_FL", "knee_FR", "knee_HL", "knee_HR"]


@pytest.fixture(scope="module")
def ssp():
    if not SSP.exists():
        pytest.fail(f"{SSP} does not exist: build it with `cargo xtask fmu`")
    return str(SSP)


def optimizer_binary():
    """The optimizer built by `cargo test`/`cargo build` (./test.sh builds it before pytest)."""
    found = [p for p in (ROOT / "target" / "debug" / "optimizer", ROOT / "target" / "release" / "optimizer") if p.exists()]
    if not found:
        pytest.fail("no target/{debug,release}/optimizer: run `cargo build -p optimizer` first")
    return str(max(found, key=os.path.getmtime))


def test_validates_against_the_ssp_schemas(ssp):
    ssd = read_ssd(ssp, validate=True)  # raises with the schema's messages when invalid
    ssv = read_ssv(ssp, resource="resources/crawl.ssv", validate=True)
    assert ssd.name == "crawl"
    assert [c.name for c in ssd.system.elements] == ["cpg", "ers7"]
    assert [c.source for c in ssd.system.elements] == ["resources/cpg.fmu", "resources/ers7.fmu"]
    names = zipfile.ZipFile(ssp).namelist()
    for f in ["SystemStructure.ssd", "resources/cpg.fmu", "resources/ers7.fmu", "resources/crawl.ssv"]:
        assert f in names
    # The parameter set holds every parameter's start value, e.g. the gait and the engine.
    values = {p.name: p.value for p in ssv.parameters}
    assert float(values["cpg.muFL"]) == 225.0 and float(values["cpg.omega_sw"]) == 6.0
    assert values["ers7.engine"] == "tree" and float(values["ers7.friction"]) == 0.99


def test_wires_the_eight_joints_and_declares_the_plant_outputs(ssp):
    ssd = read_ssd(ssp, validate=False)
    wires = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    assert wires == {("cpg", j, "ers7", j) for j in JOINTS}
    ers7 = ssd.system.elements[1]
    outputs = {c.name for c in ers7.connectors if c.kind == "output"}
    for name in ["trunk_x", "trunk_y", "trunk_z", "velocity", "vibration", "wsm", "static_margin", "fallen"]:
        assert name in outputs
    assert {c.name for c in ers7.connectors if c.kind == "input"} == set(JOINTS)
    # fmpy does not read DefaultExperiment: look at the XML.
    from lxml import etree

    root = etree.fromstring(zipfile.ZipFile(ssp).read("SystemStructure.ssd"))
    de = root.find("{http://ssp-standard.org/SSP1/SystemStructureDescription}DefaultExperiment")
    assert float(de.get("startTime")) == 0.0 and float(de.get("stopTime")) == 12.0


def test_walks_in_fmpy_within_5_percent_of_our_master(ssp):
    r = simulate_ssp(ssp, stop_time=12.0, step_size=0.001)
    v, x = float(r["ers7.velocity"][-1]), float(r["ers7.trunk_x"][-1])
    assert not r["ers7.fallen"][-1]
    assert v >= 0.03, f"fmpy: the robot walks at {v} m/s"
    assert x > 0.3, f"fmpy: the trunk moved {x} m forward"
    # Our master on the same system and engine (the plant FMU's default, tree).
    out = subprocess.run(
        [optimizer_binary(), "simulate", "--ssp", ssp, "--engine", "tree"],
        capture_output=True, text=True, check=True,
    ).stdout
    m = re.search(r"^\s*exact\s+velocity (\S+) vibration (\S+) wsm (\S+)", out, re.M)
    assert m, out
    ours = dict(zip(["velocity", "vibration", "wsm"], map(float, m.groups())))
    assert abs(v - ours["velocity"]) <= 0.05 * ours["velocity"], (v, ours)
    # Measured: 0.1 % in velocity, 0.2 % in vibration, 0.01 % in WSM; allow 5 % each.
    assert abs(float(r["ers7.vibration"][-1]) - ours["vibration"]) <= 0.05 * ours["vibration"]
    assert abs(float(r["ers7.wsm"][-1]) - ours["wsm"]) <= 0.05 * ours["wsm"]
