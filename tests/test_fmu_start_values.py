"""An FMU whose start values were edited (as the optimizer's best.fmu: in modelDescription.xml and in
resources/start_values.txt) behaves by them in any tool, even one that does not set start values itself."""

import math
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import Log, new_slave


def with_starts(src, dst, starts, txt=None):
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        if txt is not None:
            zout.writestr("resources/start_values.txt", txt)
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                xml = data.decode()
                for name, value in starts.items():
                    pattern = rf'(<ScalarVariable name="{name}".*?<Real[^>]*?start=")[^"]*(")'
                    xml, n = re.subn(pattern, rf"\g<1>{value}\g<2>", xml, count=1, flags=re.S)
                    assert n == 1, name
                data = xml.encode()
            zout.writestr(item, data)
    return str(dst)


def test_edited_start_values_drive_the_gait(fmu_path, tmp_path):
    # simulate_fmu extracts only binaries/ and resources/: the resource file carries the values.
    edited = with_starts(fmu_path, tmp_path / "edited.fmu", {"muFL": 900, "omega_sw": 8},
                         txt="# best gait\nmuFL = 900\nomega_sw = 8\n")
    assert validate_fmu(edited) == []
    period = 4 * math.pi / 8
    r = simulate_fmu(edited, stop_time=3 * period, output_interval=0.001, output=["hip_FL", "stance_FL"])
    hip = r["hip_FL"][r["time"] > period]
    assert (hip.max() - hip.min()) / 2 == pytest.approx(30.0, rel=0.02)
    s = r["stance_FL"].astype(bool)
    lift_offs = r["time"][np.nonzero(s[:-1] & ~s[1:])[0] + 1]
    assert np.diff(lift_offs).mean() == pytest.approx(period, rel=0.02)


def test_reset_returns_to_the_shipped_start_values(fmu_path, tmp_path):
    edited = with_starts(fmu_path, tmp_path / "edited.fmu", {"muFL": 1600})
    md = read_model_description(edited)
    d = extract(edited, unzipdir=str(tmp_path / "x"))
    s, log = new_slave(md, d)
    s.instantiate(callbacks=log.callbacks)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s.setupExperiment(startTime=0)
    s.enterInitializationMode()
    assert s.getReal([vr["muFL"]]) == [1600.0]
    s.setReal([vr["muFL"]], [100.0])
    s.exitInitializationMode()
    s.reset()
    s.setupExperiment(startTime=0)
    s.enterInitializationMode()
    assert s.getReal([vr["muFL"]]) == [1600.0]
    s.freeInstance()


def test_out_of_range_start_value_refuses_to_instantiate(fmu_path, tmp_path):
    edited = with_starts(fmu_path, tmp_path / "bad.fmu", {"muFL": 5000})
    md = read_model_description(edited, validate=False)
    d = extract(edited, unzipdir=str(tmp_path / "y"))
    s, log = new_slave(md, d)
    with pytest.raises(Exception):
        s.instantiate(callbacks=log.callbacks)
    assert "muFL" in log.text() and "3600" in log.text() and "modelDescription.xml" in log.text()


def test_bad_start_values_file_refuses_to_instantiate(fmu_path, tmp_path):
    edited = with_starts(fmu_path, tmp_path / "bad.fmu", {}, txt="muFL = 900\nnoSuchParameter = 1\n")
    md = read_model_description(edited)
    d = extract(edited, unzipdir=str(tmp_path / "z"))
    s, log = new_slave(md, d)
    with pytest.raises(Exception):
        s.instantiate(callbacks=log.callbacks)
    assert "noSuchParameter" in log.text() and "start_values.txt" in log.text()


def refused_at_instantiation(fmu, tmp_path, name, prepare=None):
    """Instantiating the extracted `fmu` (after `prepare(folder)`) fails; the FMU's log text."""
    md = read_model_description(fmu, validate=False)
    d = extract(fmu, unzipdir=str(tmp_path / name))
    if prepare is not None:
        prepare(d)
    s, log = new_slave(md, d)
    with pytest.raises(Exception):
        s.instantiate(callbacks=log.callbacks)
    return log.text()


@pytest.mark.parametrize(
    "txt, needle",
    [
        ("muFL = nan\n", "not a finite number"),
        ("muFL = inf\n", "not a finite number"),
        ("muFL = 900\nOFL = 1\nmuFL = 800\n", "muFL is given again (first at line 1)"),
    ],
)
def test_start_values_file_with_non_finite_or_repeated_values_refuses_to_instantiate(
    fmu_path, tmp_path, txt, needle
):
    """Issue 25: NaN, infinities and a parameter given twice in resources/start_values.txt are refused, naming
    the file."""
    edited = with_starts(fmu_path, tmp_path / "bad.fmu", {}, txt=txt)
    text = refused_at_instantiation(edited, tmp_path, "x")
    assert needle in text and "start_values.txt" in text, text


def test_nan_start_in_model_description_refuses_to_instantiate(fmu_path, tmp_path):
    edited = with_starts(fmu_path, tmp_path / "nan.fmu", {"muFL": "NaN"})
    text = refused_at_instantiation(edited, tmp_path, "x")
    assert "muFL" in text and "not a finite number" in text and "modelDescription.xml" in text, text


def test_start_value_resources_that_cannot_be_read_are_not_ignored(fmu_path, tmp_path):
    """Issue 25: a start_values.txt that is not text, is a folder or is larger than 1 MiB refused the
    instance, naming the file, instead of silently leaving the compiled start values."""

    def txt(d):
        (Path(d) / "resources").mkdir(exist_ok=True)
        return Path(d) / "resources" / "start_values.txt"

    def not_utf8(d):
        txt(d).write_bytes(b"muFL = 9\xff00\n")

    def folder(d):
        txt(d).mkdir()

    def huge(d):
        with open(txt(d), "wb") as f:
            f.truncate((1 << 20) + 1)  # sparse: nothing written

    for prepare, needle in [(not_utf8, "not UTF-8"), (folder, "is not a file"), (huge, "bytes, more than")]:
        text = refused_at_instantiation(fmu_path, tmp_path, prepare.__name__, prepare)
        assert needle in text and "start_values.txt" in text, (prepare.__name__, text)


def with_gait_start(src, dst, value):
    """The FMU with the `gait` Enumeration's start edited in modelDescription.xml."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                xml, n = re.subn(r'(<ScalarVariable name="gait".*?<Enumeration[^>]*?start=")[^"]*(")',
                                 rf"\g<1>{value}\g<2>", data.decode(), count=1, flags=re.S)
                assert n == 1
                data = xml.encode()
            zout.writestr(item, data)
    return str(dst)


def test_an_edited_gait_start_value_starts_that_gait(fmu_path, tmp_path):
    """The gait is an Enumeration parameter: a best.fmu of a trot carries gait = 2 as its start value (in the
    XML and in start_values.txt) and trots in a tool that sets nothing."""
    for edited in [with_gait_start(fmu_path, tmp_path / "xml.fmu", 2),
                   with_starts(fmu_path, tmp_path / "txt.fmu", {}, txt="gait = 2\n")]:
        md = read_model_description(edited)
        d = extract(edited, unzipdir=str(tmp_path / "x"))
        s, log = new_slave(md, d)
        s.instantiate(callbacks=log.callbacks)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        s.setupExperiment(startTime=0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        assert s.getInteger([vr["gait_active"]]) == [2]
        # The trot's diagonal pair in step.
        for k in range(500):
            s.doStep(k * 0.001, 0.001)
            fl, hr = s.getBoolean([vr["stance_FL"], vr["stance_HR"]])
            assert fl == hr
        s.freeInstance()


@pytest.mark.parametrize("txt,words", [("gait = 7\n", ["gait", "outside its range [1, 4]"]),
                                       ("gait = 1.5\n", ["gait", "whole numbers"])])
def test_a_gait_start_value_that_is_no_gait_refuses_to_instantiate(fmu_path, tmp_path, txt, words):
    edited = with_starts(fmu_path, tmp_path / "bad.fmu", {}, txt=txt)
    md = read_model_description(edited)
    d = extract(edited, unzipdir=str(tmp_path / "z"))
    s, log = new_slave(md, d)
    with pytest.raises(Exception):
        s.instantiate(callbacks=log.callbacks)
    for w in words:
        assert w in log.text(), log.text()
