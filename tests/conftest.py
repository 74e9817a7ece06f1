"""Shared fixtures for the FMU tests: the packaged FMU, its model description, and instances with a logger that
records what the FMU says."""

import ctypes
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    free,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

ROOT = Path(__file__).resolve().parent.parent
FMU_PATH = Path(os.environ.get("GAITFMU_FMU", ROOT / "target" / "fmu" / "cpg.fmu"))


@pytest.fixture(scope="session")
def fmu_path():
    if not FMU_PATH.exists():
        pytest.fail(f"{FMU_PATH} does not exist: build it with `cargo xtask fmu`")
    return str(FMU_PATH)


@pytest.fixture(scope="session")
def md(fmu_path):
    return read_model_description(fmu_path)


@pytest.fixture(scope="session")
def unzipdir(fmu_path):
    d = extract(fmu_path, unzipdir=tempfile.mkdtemp(prefix="cpgfmu-test-"))
    yield d
    shutil.rmtree(d, ignore_errors=True)


@pytest.fixture(scope="session")
def vr(md):
    return {v.name: v.valueReference for v in md.modelVariables}


class Log:
    """Collects (status, category, message) from the FMU's logger callback."""

    def __init__(self):
        self.records = []

        def logger(env, name, status, category, message):
            self.records.append(
                (status, category.decode() if category else "", message.decode() if message else "")
            )

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

    def text(self):
        return "\n".join(m for _, _, m in self.records)

    def clear(self):
        self.records.clear()


def new_slave(md, unzipdir, name="cpg", guid=None):
    """An FMU2Slave and its log; the caller instantiates."""
    slave = FMU2Slave(
        guid=guid or md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    return slave, Log()


def started(md, unzipdir, params=None, name="cpg", stop=None):
    """An instance in step mode at t = 0 with `params` (name -> value) set."""
    slave, log = new_slave(md, unzipdir, name)
    slave.instantiate(callbacks=log.callbacks)
    slave.setupExperiment(startTime=0.0, stopTime=stop)
    slave.enterInitializationMode()
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    for k, v in (params or {}).items():
        slave.setReal([vrs[k]], [v])
    slave.exitInitializationMode()
    return slave, log
