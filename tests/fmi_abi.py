"""The FMI 2.0 Co-Simulation C ABI of a packaged FMU through plain ctypes, for the hardening regression tests
and the stateful fuzzer: every argument can be anything a hostile master passes (NULL, empty arrays, foreign
pointers), every status comes back as a number, and the FMU's log is recorded per instance.

fmpy is used only to extract the FMU and read its modelDescription.xml; the calls are raw ctypes (fmpy's
FMU2Slave raises on non-OK statuses and cannot pass NULL arrays)."""

import ctypes
import os
import shutil
import time
import tempfile
from ctypes import (
    CFUNCTYPE,
    POINTER,
    Structure,
    c_char,
    c_char_p,
    c_double,
    c_int,
    c_size_t,
    c_uint,
    c_void_p,
)
from pathlib import Path

from fmpy import extract, read_model_description

ROOT = Path(__file__).resolve().parent.parent
FMU_DIR = ROOT / "target" / "fmu"
# The FMUs of this project built on the fmi_export layer; those present in target/fmu are tested.
KNOWN_FMUS = ["cpg.fmu", "ers7.fmu"]

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
STATUS_NAMES = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
CO_SIMULATION = 1
MODEL_EXCHANGE = 0
# fmi2StatusKind
DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED = range(4)


def present_fmus():
    """Paths of the project's FMUs that are built (cpg.fmu must be: `cargo xtask fmu`)."""
    extra = os.environ.get("GAITFMU_FUZZ_FMUS")
    if extra:
        return [Path(p) for p in extra.split(os.pathsep) if p]
    return [FMU_DIR / n for n in KNOWN_FMUS if (FMU_DIR / n).exists() or n == "cpg.fmu"]


LOGGER = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
ALLOC = CFUNCTYPE(c_void_p, c_size_t, c_size_t)
FREE = CFUNCTYPE(None, c_void_p)
STEP_FINISHED = CFUNCTYPE(None, c_void_p, c_int)


class Callbacks(Structure):
    _fields_ = [
        ("logger", LOGGER),
        ("allocateMemory", ALLOC),
        ("freeMemory", FREE),
        ("stepFinished", STEP_FINISHED),
        ("componentEnvironment", c_void_p),
    ]


_libc = ctypes.CDLL(None)
_libc.calloc.restype = c_void_p
_libc.calloc.argtypes = [c_size_t, c_size_t]
_libc.free.argtypes = [c_void_p]


class MallInfo2(Structure):
    _fields_ = [(n, c_size_t) for n in
                ["arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks", "fordblks",
                 "keepcost"]]


try:
    _libc.mallinfo2.restype = MallInfo2
    _libc.malloc_trim.argtypes = [c_size_t]
except AttributeError:  # not glibc >= 2.33
    _libc = None


def heap_in_use():
    """Bytes of the C heap in use (glibc mallinfo2: small blocks plus mmapped blocks); the FMU's Rust code
    allocates through the same malloc."""
    if _libc is None:
        raise RuntimeError("glibc mallinfo2 is not available: these memory tests need glibc >= 2.33")
    m = _libc.mallinfo2()
    return m.uordblks + m.hblkhd


class Variable:
    def __repr__(self):
        return f"<{self.name} (vr {self.vr})>"

    def __init__(self, v):
        self.name = v.name
        self.vr = v.valueReference
        self.type = v.type  # Real, Integer, Enumeration, Boolean, String
        self.causality = v.causality
        self.variability = v.variability
        self.start = v.start
        self.min = float(v.min) if v.min is not None else None
        self.max = float(v.max) if v.max is not None else None


class Log:
    """What the FMU logged, per componentEnvironment (one per instance)."""

    def __init__(self):
        self.records = []  # (env, status, category, message)

        def logger(env, name, status, category, message):
            self.records.append((env or 0, status, (category or b"").decode(errors="replace"),
                                 (message or b"").decode(errors="replace")))

        self._logger = LOGGER(logger)
        self._alloc = ALLOC(lambda n, s: _libc.calloc(n, s) if _libc else None)
        self._free = FREE(lambda p: _libc.free(p) if _libc else None)

    def callbacks(self, env):
        """A callback struct whose logger records with `env` (kept alive by the caller)."""
        return Callbacks(self._logger, self._alloc, self._free, STEP_FINISHED(), env)

    def since(self, n, env=None):
        return [r for r in self.records[n:] if env is None or r[0] == env]


class Fmu:
    """One extracted FMU and its shared library, with typed access to the 34 functions."""

    def __init__(self, path):
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f"{self.path} does not exist: build it with `cargo xtask fmu`")
        self.md = read_model_description(str(self.path))
        self.dir = extract(str(self.path), unzipdir=tempfile.mkdtemp(prefix="fmi-abi-"))
        ident = self.md.coSimulation.modelIdentifier
        self.so = Path(self.dir) / "binaries" / "linux64" / f"{ident}.so"
        self.lib = ctypes.CDLL(str(self.so), mode=os.RTLD_LOCAL)
        self.guid = self.md.guid.encode()
        self.resources = (Path(self.dir) / "resources").as_uri().encode()
        self.variables = [Variable(v) for v in self.md.modelVariables]
        self.by_name = {v.name: v for v in self.variables}
        self._declare()

    def close(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def variable(self, name):
        return self.by_name[name]

    def _declare(self):
        P = c_void_p
        vr = POINTER(c_uint)
        sig = {
            "fmi2GetTypesPlatform": (c_char_p, []),
            "fmi2GetVersion": (c_char_p, []),
            "fmi2SetDebugLogging": (c_int, [P, c_int, c_size_t, POINTER(c_char_p)]),
            "fmi2Instantiate": (P, [c_char_p, c_int, c_char_p, c_char_p, POINTER(Callbacks), c_int, c_int]),
            "fmi2FreeInstance": (None, [P]),
            "fmi2SetupExperiment": (c_int, [P, c_int, c_double, c_double, c_int, c_double]),
            "fmi2EnterInitializationMode": (c_int, [P]),
            "fmi2ExitInitializationMode": (c_int, [P]),
            "fmi2Terminate": (c_int, [P]),
            "fmi2Reset": (c_int, [P]),
            "fmi2GetReal": (c_int, [P, vr, c_size_t, POINTER(c_double)]),
            "fmi2GetInteger": (c_int, [P, vr, c_size_t, POINTER(c_int)]),
            "fmi2GetBoolean": (c_int, [P, vr, c_size_t, POINTER(c_int)]),
            "fmi2GetString": (c_int, [P, vr, c_size_t, POINTER(c_char_p)]),
            "fmi2SetReal": (c_int, [P, vr, c_size_t, POINTER(c_double)]),
            "fmi2SetInteger": (c_int, [P, vr, c_size_t, POINTER(c_int)]),
            "fmi2SetBoolean": (c_int, [P, vr, c_size_t, POINTER(c_int)]),
            "fmi2SetString": (c_int, [P, vr, c_size_t, POINTER(c_char_p)]),
            "fmi2GetFMUstate": (c_int, [P, POINTER(c_void_p)]),
            "fmi2SetFMUstate": (c_int, [P, c_void_p]),
            "fmi2FreeFMUstate": (c_int, [P, POINTER(c_void_p)]),
            "fmi2SerializedFMUstateSize": (c_int, [P, c_void_p, POINTER(c_size_t)]),
            "fmi2SerializeFMUstate": (c_int, [P, c_void_p, POINTER(c_char), c_size_t]),
            "fmi2DeSerializeFMUstate": (c_int, [P, POINTER(c_char), c_size_t, POINTER(c_void_p)]),
            "fmi2GetDirectionalDerivative": (c_int, [P, vr, c_size_t, vr, c_size_t, POINTER(c_double),
                                                     POINTER(c_double)]),
            "fmi2SetRealInputDerivatives": (c_int, [P, vr, c_size_t, POINTER(c_int), POINTER(c_double)]),
            "fmi2GetRealOutputDerivatives": (c_int, [P, vr, c_size_t, POINTER(c_int), POINTER(c_double)]),
            "fmi2DoStep": (c_int, [P, c_double, c_double, c_int]),
            "fmi2CancelStep": (c_int, [P]),
            "fmi2GetStatus": (c_int, [P, c_int, POINTER(c_int)]),
            "fmi2GetRealStatus": (c_int, [P, c_int, POINTER(c_double)]),
            "fmi2GetIntegerStatus": (c_int, [P, c_int, POINTER(c_int)]),
            "fmi2GetBooleanStatus": (c_int, [P, c_int, POINTER(c_int)]),
            "fmi2GetStringStatus": (c_int, [P, c_int, POINTER(c_char_p)]),
        }
        for name, (res, args) in sig.items():
            f = getattr(self.lib, name)
            f.restype = res
            f.argtypes = args
            setattr(self, name[4:], f)  # self.DoStep, self.GetReal, ...


def uints(values):
    """A C array of value references (None: a NULL pointer)."""
    if values is None:
        return None
    return (c_uint * max(len(values), 1))(*[v & 0xFFFFFFFF for v in values])


def doubles(values):
    if values is None:
        return None
    return (c_double * max(len(values), 1))(*values)


def ints(values):
    if values is None:
        return None
    return (c_int * max(len(values), 1))(*[((v + 2**31) % 2**32) - 2**31 for v in values])


class Instance:
    """An instance with its own logger environment; `call(name, *args)` returns the status."""

    _next_env = 1

    def __init__(self, fmu, log, name=b"inst", guid=None, fmu_type=CO_SIMULATION, resources=None,
                 logging_on=0, callbacks=True):
        self.fmu = fmu
        self.log = log
        self.env = Instance._next_env
        Instance._next_env += 1
        self.callbacks = log.callbacks(self.env) if callbacks else None
        cb = ctypes.byref(self.callbacks) if callbacks else None
        self.c = fmu.Instantiate(name, fmu_type, fmu.guid if guid is None else guid,
                                 fmu.resources if resources is None else resources, cb, 0, logging_on)

    def __bool__(self):
        return bool(self.c)

    def free(self):
        if self.c:
            self.fmu.FreeInstance(self.c)
            self.c = None

    def errors(self, since):
        return [r for r in self.log.since(since, self.env) if r[1] == ERROR]

    # Conveniences for the regression tests.
    def start(self, params=None, stop=None):
        f, c = self.fmu, self.c
        assert f.SetupExperiment(c, 0, 0.0, 0.0, stop is not None, stop or 0.0) == OK
        assert f.EnterInitializationMode(c) == OK
        for name, v in (params or {}).items():
            var = f.variable(name)
            assert f.SetReal(c, uints([var.vr]), 1, doubles([v])) == OK, self.log.records[-1:]
        assert f.ExitInitializationMode(c) == OK, self.log.records[-1:]
        return self

    def get_state(self):
        h = c_void_p(None)
        st = self.fmu.GetFMUstate(self.c, ctypes.byref(h))
        return st, h.value

    def free_state(self, handle):
        h = c_void_p(handle)
        return self.fmu.FreeFMUstate(self.c, ctypes.byref(h))

    def serialize(self, handle):
        n = c_size_t(0)
        st = self.fmu.SerializedFMUstateSize(self.c, handle, ctypes.byref(n))
        if st != OK:
            return st, None
        buf = (c_char * max(n.value, 1))()
        st = self.fmu.SerializeFMUstate(self.c, handle, buf, n.value)
        return st, (bytes(buf.raw[: n.value]) if st == OK else None)

    def deserialize(self, data):
        h = c_void_p(None)
        buf = (c_char * max(len(data), 1)).from_buffer_copy(data or b"\0")
        st = self.fmu.DeSerializeFMUstate(self.c, buf, len(data), ctypes.byref(h))
        return st, h.value


def in_child(timeout):
    """Runs the decorated test in a forked child process, so that a crash (a segfault in the FMU) fails the
    test with the signal's name instead of killing pytest, and a call that never returns fails it after
    `timeout` seconds. Fixtures are made in the parent and inherited; assertion failures and skips are passed
    back."""
    import functools
    import select
    import signal
    import sys
    import traceback

    import pytest

    def deco(fn):
        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            r, w = os.pipe()
            sys.stdout.flush()
            sys.stderr.flush()
            pid = os.fork()
            if pid == 0:
                os.close(r)
                code, msg = 0, b""
                try:
                    fn(*args, **kwargs)
                except pytest.skip.Exception as e:
                    code, msg = 2, str(e).encode()
                except BaseException:
                    code, msg = 1, traceback.format_exc().encode()
                sys.stdout.flush()
                sys.stderr.flush()
                while msg:
                    msg = msg[os.write(w, msg):]
                os._exit(code)
            os.close(w)
            out, deadline = b"", time.monotonic() + timeout
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    os.kill(pid, signal.SIGKILL)
                    os.waitpid(pid, 0)
                    os.close(r)
                    pytest.fail(f"{fn.__name__} did not finish within {timeout} s (an FMU call hangs?)")
                ready, _, _ = select.select([r], [], [], left)
                if ready:
                    chunk = os.read(r, 65536)
                    if not chunk:
                        break
                    out += chunk
            os.close(r)
            _, status = os.waitpid(pid, 0)
            if os.WIFSIGNALED(status):
                sig = signal.Signals(os.WTERMSIG(status)).name
                pytest.fail(f"{fn.__name__} crashed the process with {sig} (the FMU crashed)")
            code = os.WEXITSTATUS(status)
            if code == 2:
                pytest.skip(out.decode())
            if code != 0:
                pytest.fail(out.decode(errors="replace"), pytrace=False)

        return wrapper

    return deco
