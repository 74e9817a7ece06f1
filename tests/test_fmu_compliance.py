"""The packaged FMU is FMI 2.0 compliant: fmpy's validation passes and the binary exports every fmi2 function."""

import ctypes
import subprocess
import sys
import zipfile
from pathlib import Path

from fmpy.validation import validate_fmu

FMI2_FUNCTIONS = """
fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate fmi2FreeInstance fmi2SetupExperiment
fmi2EnterInitializationMode fmi2ExitInitializationMode fmi2Terminate fmi2Reset fmi2GetReal fmi2GetInteger
fmi2GetBoolean fmi2GetString fmi2SetReal fmi2SetInteger fmi2SetBoolean fmi2SetString fmi2GetFMUstate
fmi2SetFMUstate fmi2FreeFMUstate fmi2SerializedFMUstateSize fmi2SerializeFMUstate fmi2DeSerializeFMUstate
fmi2GetDirectionalDerivative fmi2SetRealInputDerivatives fmi2GetRealOutputDerivatives fmi2DoStep fmi2CancelStep
fmi2GetStatus fmi2GetRealStatus fmi2GetIntegerStatus fmi2GetBooleanStatus fmi2GetStringStatus
""".split()


def test_fmpy_validation_finds_no_problems(fmu_path):
    assert validate_fmu(fmu_path) == []


def test_fmpy_validate_command_exits_zero(fmu_path):
    fmpy_cli = Path(sys.executable).with_name("fmpy")
    r = subprocess.run([str(fmpy_cli), "validate", fmu_path], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_all_34_functions_are_exported(unzipdir, md):
    assert len(FMI2_FUNCTIONS) == 34
    lib = ctypes.CDLL(str(Path(unzipdir) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"))
    missing = [f for f in FMI2_FUNCTIONS if not hasattr(lib, f)]
    assert missing == []
    lib.fmi2GetVersion.restype = ctypes.c_char_p
    lib.fmi2GetTypesPlatform.restype = ctypes.c_char_p
    assert lib.fmi2GetVersion() == b"2.0"
    assert lib.fmi2GetTypesPlatform() == b"default"


def test_archive_layout(fmu_path):
    names = zipfile.ZipFile(fmu_path).namelist()
    assert "modelDescription.xml" in names
    assert "binaries/linux64/cpg.so" in names
    assert "documentation/index.html" in names
    assert all("\\" not in n for n in names)


def test_interface(md):
    assert md.fmiVersion == "2.0"
    cs = md.coSimulation
    assert cs.modelIdentifier == "cpg"
    assert cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    v = {x.name: x for x in md.modelVariables}
    tuned = {"muFL": (1e-4, 3600, "deg2"), "muHL": (1e-4, 3600, "deg2"), "OFL": (-40, 20, "deg"),
             "OHL": (-20, 40, "deg"), "KFL": (-30, 127, "deg"), "KHL": (5, 127, "deg"),
             "omega_sw": (1, 12, "rad/s")}
    for name, (lo, hi, unit) in tuned.items():
        assert v[name].causality == "parameter" and v[name].variability == "tunable"
        assert (float(v[name].min), float(v[name].max)) == (lo, hi)
        assert v[name].unit == unit
        assert lo <= float(v[name].start) <= hi
    for name in ["duty_factor", "alpha0", "b0", "coupling", "knee_swing_lift", "step_size"]:
        assert v[name].causality == "parameter" and v[name].variability == "fixed"
    assert float(v["duty_factor"].start) == 0.75
    for leg in ["FL", "FR", "HL", "HR"]:
        for j in ["hip", "knee"]:
            assert v[f"{j}_{leg}"].causality == "output" and v[f"{j}_{leg}"].unit == "deg"
        assert v[f"stance_{leg}"].type == "Boolean" and v[f"stance_{leg}"].causality == "output"
    units = {u.name: u for u in md.unitDefinitions}
    assert abs(units["deg"].baseUnit.factor - 0.017453292519943295) < 1e-18
    assert units["deg"].baseUnit.rad == 1
    de = md.defaultExperiment
    assert float(de.stopTime) == 12 and float(de.stepSize) == 0.001


def test_readme_fmpy_simulate_command_writes_a_csv(fmu_path, tmp_path):
    # The README's example: `fmpy simulate target/fmu/cpg.fmu --output-file cpg.csv` (12 s by default).
    import csv

    fmpy_cli = Path(sys.executable).with_name("fmpy")
    out = tmp_path / "cpg.csv"
    r = subprocess.run([str(fmpy_cli), "simulate", fmu_path, "--output-file", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = list(csv.reader(out.open()))
    assert rows[0][:3] == ["time", "hip_FL", "hip_FR"] and "knee_HR" in rows[0] and "stance_FL" in rows[0]
    times = [float(row[0]) for row in rows[1:]]
    assert times[0] == 0.0 and abs(times[-1] - 12.0) < 1e-9
    # The hips swing: the fore-left hip covers about +-15 deg (muFL = 225 deg^2) around its -5 deg offset.
    hip = [float(row[1]) for row in rows[1:]]
    assert -21.0 < min(hip) < -19.0 and 9.0 < max(hip) < 11.0
