"""transition.ssp: a commander FMU ramps `drive` and steps `turn` into cpg.fmu, which drives ers7.fmu. Valid
against the SSP 1.0 schemas, wired by name, and in fmpy's `simulate_ssp` the CPG changes from the walk to the
trot when the drive crosses 0.5 and the robot turns left after the turn command, without falling; our master
runs the same system to the same place within 5 % (fmpy's connectors start at 0.0 and it ignores the SSD's
parameter bindings, see test_crawl_ssp.py). A third-party commander (pythonfmu) in its place runs in both too."""

import os
import re
import subprocess
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssd, read_ssv

from conftest import ROOT
from test_crawl_ssp import JOINTS, optimizer_binary

SSP = ROOT / "target" / "fmu" / "transition.ssp"


@pytest.fixture(scope="module")
def ssp():
    if not SSP.exists():
        pytest.fail(f"{SSP} does not exist: build it with `cargo xtask fmu`")
    return str(SSP)


@pytest.fixture(scope="module")
def fmpy_run(ssp):
    return simulate_ssp(ssp, stop_time=14.0, step_size=0.001)


def test_validates_and_wires_commander_cpg_and_plant(ssp):
    ssd = read_ssd(ssp, validate=True)
    read_ssv(ssp, resource="resources/transition.ssv", validate=True)
    assert [c.name for c in ssd.system.elements] == ["commander", "cpg", "ers7"]
    wires = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    assert wires == {("commander", "drive", "cpg", "drive"), ("commander", "turn", "cpg", "turn")} | {
        ("cpg", j, "ers7", j) for j in JOINTS}
    assert "resources/commander.fmu" in zipfile.ZipFile(ssp).namelist()


def test_in_fmpy_the_walk_turns_left_then_the_drive_ramp_switches_to_the_trot(fmpy_run):
    r = fmpy_run
    t = r["time"]

    def at(tt):
        return np.searchsorted(t, tt)

    drive, turn = r["commander.drive"], r["commander.turn"]
    assert abs(drive[t < 5.99].max() - 0.2) < 1e-12 and abs(drive[-1] - 0.8) < 1e-12
    assert set(turn[(t > 1.01) & (t < 4.99)]) == {0.5} and turn[t > 5.01].max() == 0.0
    # The walk turns left while commanded.
    heading = r["ers7.heading"]
    assert heading[at(5.0)] - heading[at(1.0)] > 5, heading[at(5.0)]
    # The CPG's gait transition starts when the drive reaches 0.5 (t = 7.5 s; fmpy's connections lag a step).
    start = t[np.argmax(r["cpg.gait_transition"] < 1.0)]
    assert 7.5 <= start <= 7.503, start
    # A trot a second later: FL and HR, the diagonal pair, at the same phase of their cycles.
    gap = np.abs(np.angle(np.exp(1j * (r["cpg.phase_FL"] - r["cpg.phase_HR"]))))
    assert gap[t > 8.5].max() < 0.05, gap[t > 8.5].max()
    assert not r["ers7.fallen"][-1]


def test_our_master_runs_the_system_to_the_same_place(ssp, fmpy_run):
    out = subprocess.run([optimizer_binary(), "simulate", "--ssp", ssp, "--duration", "14"],
                         capture_output=True, text=True, check=True).stdout
    v = float(re.search(r"exact\s+velocity (\S+)", out).group(1))
    fmpy_v = float(fmpy_run["ers7.velocity"][-1])
    assert "fall               no" in out
    assert abs(v / fmpy_v - 1) < 0.05, (v, fmpy_v)


@pytest.fixture(scope="module")
def third_party_ssp(ssp, tmp_path_factory):
    """transition.ssp with the commander replaced by a pythonfmu build of tests/fixtures/commander/commander.py
    (same parameters, same outputs): an FMU from another toolchain in our system."""
    d = tmp_path_factory.mktemp("third-party")
    subprocess.run([str(ROOT / ".venv" / "bin" / "pythonfmu"), "build", "-f",
                    str(ROOT / "tests" / "fixtures" / "commander" / "commander.py"), "-d", str(d)],
                   check=True, capture_output=True)
    fmu = (d / "commander.fmu").read_bytes()
    out = d / "third-party.ssp"
    with zipfile.ZipFile(ssp) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            zout.writestr(item.filename, fmu if item.filename == "resources/commander.fmu" else zin.read(item))
    return str(out)


def test_a_third_party_commander_runs_in_fmpy_and_in_our_master(third_party_ssp, fmpy_run):
    r = simulate_ssp(third_party_ssp, stop_time=14.0, step_size=0.001)
    assert not r["ers7.fallen"][-1]
    ours = float(fmpy_run["ers7.velocity"][-1])
    assert abs(float(r["ers7.velocity"][-1]) / ours - 1) < 0.01, (r["ers7.velocity"][-1], ours)
    # pythonfmu's binary needs libpython in the process: fmpy has it; a Rust host gets it preloaded.
    libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    out = subprocess.run([optimizer_binary(), "simulate", "--ssp", third_party_ssp, "--duration", "14"],
                         capture_output=True, text=True, check=True,
                         env={**os.environ, "LD_PRELOAD": str(libpython)}).stdout
    v = float(re.search(r"exact\s+velocity (\S+)", out).group(1))
    assert "fall               no" in out
    assert abs(v / ours - 1) < 0.05, (v, ours)
