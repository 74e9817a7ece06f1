"""Stateful fuzzer of an FMU's FMI 2.0 Co-Simulation C ABI (issue 15, item 2), with Hypothesis's
RuleBasedStateMachine over ctypes.

Random call sequences over the whole FMI 2.0 CS state machine (all 34 functions), with hostile arguments (NaN,
infinite, huge, negative and tiny times and steps, wrong value references, NULL and empty arrays, unknown log
categories and status kinds, wrong GUIDs, types and resource locations), several instances at once (also
stepping on two threads), FMU states and serialized bytes (corrupted, truncated, extended, swapped between
instances, made-up and freed handles). A shadow model of the standard's state machine checks every call:

- no crash (the machine runs in a child process: see test_fmu_fuzz.py) and every call returns within a bound
  derived from the measured cost of one internal step and the step limit in force;
- the status is legal for the state (fmi2Error where the standard forbids the call, OK where the call is
  allowed and its arguments valid, never fmi2Fatal or fmi2Pending, fmi2Discard only from the status getters);
- fmi2Error always comes with an error message through the logger, for that instance;
- fmi2Reset restores the instance bit for bit (its serialized state equals the one right after instantiation);
- every Real variable (every output) reads as a finite number wherever fmi2GetReal is allowed;
- the C heap is flat over many cases (glibc mallinfo2, checked by `main`).

Run it as `python tests/fuzz_fmi.py --fmu target/fmu/cpg.fmu --seconds 60` (what the pytest wrapper does), or
through pytest with GAITFMU_FUZZ_SECONDS=600 for a longer run. A failure prints Hypothesis's minimised call
sequence as Python; paste it into test_fmu_fuzz.py's regression tests."""

import argparse
import faulthandler
import collections
import functools
import gc
import ctypes
import math
import os
import struct
import sys
import threading
import time
from ctypes import byref, c_char_p, c_double, c_int, c_size_t, c_void_p

from hypothesis import HealthCheck, Phase, settings
from hypothesis import strategies as st
from hypothesis.stateful import (
    Bundle,
    RuleBasedStateMachine,
    consumes,
    initialize,
    multiple,
    precondition,
    rule,
    run_state_machine_as_test,
)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fmi_abi import (  # noqa: E402
    CO_SIMULATION,
    DISCARD,
    ERROR,
    LAST_SUCCESSFUL_TIME,
    OK,
    STATUS_NAMES,
    WARNING,
    Fmu,
    Instance,
    Log,
    doubles,
    heap_in_use,
    ints,
    uints,
)

INST, INIT, STEP, FAILED, TERM, ERR = "instantiated", "init", "stepComplete", "stepFailed", "terminated", "error"
ALL = frozenset([INST, INIT, STEP, FAILED, TERM, ERR])
# Where each function may be called: FMI 2.0.4, section 4.2.4, the Co-Simulation state-machine table
# (stepInProgress and stepCanceled never occur: these FMUs never return fmi2Pending).
ALLOWED = {
    "SetDebugLogging": ALL,
    "SetupExperiment": {INST},
    "EnterInitializationMode": {INST},
    "ExitInitializationMode": {INIT},
    "Terminate": {STEP, FAILED},
    "Reset": ALL,
    "Get": {INIT, STEP, FAILED, TERM, ERR},
    "Set": {INST, INIT, STEP},
    "FMUstate": ALL,
    "GetDirectionalDerivative": {INIT, STEP, FAILED, TERM, ERR},
    "SetRealInputDerivatives": {INST, INIT, STEP},
    "GetRealOutputDerivatives": {STEP, FAILED, TERM, ERR},
    "DoStep": {STEP},
    "CancelStep": set(),
    "Status": {STEP, FAILED, TERM},
}

FMU = None  # the Fmu under test, set by `main`
PHASES = [Phase.generate, Phase.shrink, Phase.explain]
CFG = {}  # per-FMU numbers measured by `calibrate`
CALLS = [0]  # fmi2 calls made
STATS = collections.Counter()  # (function, status) -> calls
# Calls that may change the instance: when one returns fmi2Error the instance must be as it was (the layer's
# contract: a refused call can be corrected by the master), except a step that failed.
MUTATING = {"SetupExperiment", "SetReal", "SetInteger", "SetBoolean", "SetString", "DoStep", "SetFMUstate",
            "EnterInitializationMode", "ExitInitializationMode", "Terminate"}
LOG = Log()
TRACE = None  # the current case's calls, one per line, for a post-mortem after a crash

NASTY = [math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, -1e-300, 5e-324, 1e-300, 1e6, 1e9, 1e15, 1e300,
         sys.float_info.max, -sys.float_info.max]
nasty_floats = st.one_of(st.sampled_from(NASTY), st.floats(allow_nan=True, allow_infinity=True))


def trace(line):
    if TRACE is not None:
        TRACE.write(line + "\n")
        TRACE.flush()


class Shadow:
    """What the standard says an instance's state is (a set, when a result leaves it open)."""

    def __init__(self, inst, logger):
        self.inst = inst
        self.logger = logger
        self.alive = True
        self.possible = {INST}
        self.time = 0.0
        self.stop = None
        self.values = {}  # variable name -> value set (for the step limit and step size)
        self.fresh = None  # serialized state right after instantiation

    @property
    def c(self):
        return self.inst.c

    def limit(self):
        return self.values.get("max_internal_steps", CFG["default_limit"])

    def dt(self):
        return self.values.get("step_size", CFG["default_dt"])

    def snapshot(self):
        return (frozenset(self.possible), self.time, self.stop, dict(self.values))

    def restore(self, snap):
        possible, self.time, self.stop, values = snap
        self.possible = set(possible)
        self.values = dict(values)


class FmuState:
    def __init__(self, owner, handle, snap):
        self.owner, self.handle, self.snap, self.alive = owner, handle, snap, True


class Blob:
    def __init__(self, data, snap):
        self.data, self.snap = data, snap


def mutate(data, kind, at, value, other):
    """A hostile variant of serialized bytes."""
    n = len(data)
    at = at % max(n, 1)
    if kind == "flip":
        b = bytearray(data)
        b[at] ^= 1 << (int(value) % 8 if isinstance(value, int) else at % 8)
        return bytes(b)
    if kind == "truncate":
        return data[:at]
    if kind == "field":
        return data[:at] + struct.pack("<d", float(value))[: max(0, n - at)] + data[at + 8:]
    if kind == "append":
        return data + bytes([at % 256]) * (1 + at % 9)
    if kind == "empty":
        return b""
    if kind == "garbage":
        return bytes((at * 131 + i * 7) % 256 for i in range(at % 300))
    if kind == "splice":  # the head of one state with the tail of another
        return data[:at] + other[at:]
    return data


mutations = st.tuples(st.sampled_from(["none", "flip", "truncate", "field", "append", "empty", "garbage",
                                       "splice"]),
                      st.integers(0, 10_000), st.one_of(st.integers(0, 64), nasty_floats))


class FmiMachine(RuleBasedStateMachine):
    instances = Bundle("instances")
    states = Bundle("states")
    blobs = Bundle("blobs")

    def __init__(self):
        super().__init__()
        self.log = LOG  # one logger for the process (ctypes callback thunks are not made per case)
        LOG.records.clear()
        self.shadows = []
        self.live_states = []
        if TRACE is not None:
            TRACE.seek(0)
            TRACE.truncate()

    # -- checking one call --------------------------------------------------------------------------------

    def call(self, sh, fname, family, *args, valid=None, discard_ok=False):
        """Calls FMU.<fname>(sh.c, *args), checks time bound, status legality and logging; returns the status.
        `valid`: True if the arguments are certainly fine, False if certainly not, None if unknown."""
        allowed = ALLOWED[family]
        trace(f"{fname}({sh.inst.env}, {', '.join(map(repr, args))})  # possible states {sorted(sh.possible)}")
        before = self.state_bytes(sh) if CFG["states"] and fname in MUTATING else None
        n = len(self.log.records)
        bound = CFG["bound"](sh)
        # A call that never returns: the watchdog prints where we are and ends the process (exit code 1), and
        # the trace file names the call.
        faulthandler.dump_traceback_later(bound + 5, exit=True)
        t0 = time.perf_counter()
        status = getattr(FMU, fname)(sh.c, *args)
        took = time.perf_counter() - t0
        faulthandler.cancel_dump_traceback_later()
        CALLS[0] += 1
        STATS[(fname, STATUS_NAMES[status] if 0 <= status < 6 else status)] += 1
        assert took < bound, f"fmi2{fname} took {took:.3f} s (bound {bound:.3f} s)"
        assert status in (OK, WARNING, DISCARD, ERROR), f"fmi2{fname} returned status {status}"
        some = sh.possible & allowed
        if not some:
            assert status == ERROR, (
                f"fmi2{fname} in state {sorted(sh.possible)} returned {STATUS_NAMES[status]}; the standard "
                f"allows it only in {sorted(allowed)}")
        elif valid is True and sh.possible <= allowed:
            assert status in (OK, WARNING) or (discard_ok and status == DISCARD), (
                f"fmi2{fname} with valid arguments in {sorted(sh.possible)} returned {STATUS_NAMES[status]}: "
                f"{self.log.records[n:]}")
        elif valid is False:
            assert status == ERROR, f"fmi2{fname} with invalid arguments returned {STATUS_NAMES[status]}"
        if status == DISCARD:
            assert discard_ok, f"fmi2{fname} returned fmi2Discard"
        if status == ERROR and sh.logger:
            errs = [r for r in self.log.since(n, sh.inst.env) if r[1] == ERROR and r[3]]
            assert errs, f"fmi2{fname} returned fmi2Error without logging an error"
        if status == ERROR and before is not None and not (fname == "DoStep" and STEP in sh.possible):
            after = self.state_bytes(sh)
            assert after == before, f"fmi2{fname} returned fmi2Error but changed the instance"
        if status in (OK, WARNING):
            sh.possible &= allowed
        trace(f"    -> {STATUS_NAMES[status]}")
        return status

    def state_bytes(self, sh):
        """The instance's complete state as bytes (to check that a refused call changed nothing)."""
        st_, h = sh.inst.get_state()
        assert st_ == OK
        st_, data = sh.inst.serialize(h)
        assert st_ == OK and sh.inst.free_state(h) == OK
        return data

    def alive(self):
        return [s for s in self.shadows if s.alive]

    def live_state(self, sh, handle):
        """The live state of `sh` with this handle, if any. (With handles that were addresses, a freed handle
        could come back as a newer state's; the layer now hands out tokens that are never reused, which
        `adopt` checks.)"""
        for s in self.live_states:
            if s.alive and s.owner is sh and s.owner.alive and s.handle == handle:
                return s
        return None

    # -- creation and destruction -------------------------------------------------------------------------

    @initialize(target=instances)
    def first_instance(self):
        return self._instantiate(b"first", "right", CO_SIMULATION, "ok", True, False)

    def _instantiate(self, name, guid_kind, fmu_type, res_kind, logger, logging_on):
        guid = {"right": FMU.guid, "wrong": b"{00000000-0000-0000-0000-000000000000}", "empty": b"",
                "null": None, "prefix": FMU.guid[:-1]}[guid_kind]
        res = {"ok": FMU.resources, "null": None, "missing": b"file:///nonexistent/resources",
               "garbage": b"\xff\xfe not a uri", "empty": b""}[res_kind]
        trace(f"Instantiate({name!r}, {fmu_type}, {guid_kind}, {res_kind}, logger={logger}, {logging_on})")
        n = len(self.log.records)
        t0 = time.perf_counter()
        if guid is None:
            # Instance() substitutes the right GUID for None: pass a real NULL through ctypes instead.
            inst = Instance.__new__(Instance)
            inst.fmu, inst.log, inst.env = FMU, self.log, Instance._next_env
            Instance._next_env += 1
            inst.callbacks = self.log.callbacks(inst.env) if logger else None
            inst.c = FMU.Instantiate(name, fmu_type, None, res, byref(inst.callbacks) if logger else None, 0,
                                     logging_on)
        else:
            inst = Instance(FMU, self.log, name=name, guid=guid, fmu_type=fmu_type, resources=res,
                            logging_on=logging_on, callbacks=logger)
        assert time.perf_counter() - t0 < CFG["bound_base"], "fmi2Instantiate took too long"
        should_work = bool(name) and guid_kind == "right" and fmu_type == CO_SIMULATION
        trace(f"    -> {'NULL' if not inst.c else 'instance %d' % inst.env}")
        if not should_work:
            assert not inst.c, f"fmi2Instantiate({name!r}, type {fmu_type}, GUID {guid_kind}) succeeded"
            if logger:
                assert [r for r in self.log.since(n, inst.env) if r[1] == ERROR], "refused without a message"
            return multiple()
        assert inst.c, f"fmi2Instantiate failed: {self.log.since(n)}"
        sh = Shadow(inst, logger)
        self.shadows.append(sh)
        if CFG["states"]:
            st_, h = inst.get_state()
            assert st_ == OK
            st_, sh.fresh = inst.serialize(h)
            assert st_ == OK and inst.free_state(h) == OK
        return sh

    @precondition(lambda self: len(self.alive()) < 4)
    @rule(target=instances, name=st.sampled_from([b"a", b"b", b"", None, "ü%s%n".encode()]),
          guid_kind=st.sampled_from(["right", "right", "right", "wrong", "empty", "null", "prefix"]),
          fmu_type=st.sampled_from([CO_SIMULATION, CO_SIMULATION, CO_SIMULATION, 0, 7, -1]),
          res_kind=st.sampled_from(["ok", "null", "missing", "garbage", "empty"]),
          logger=st.sampled_from([True, True, True, True, False]), logging_on=st.booleans())
    def instantiate(self, name, guid_kind, fmu_type, res_kind, logger, logging_on):
        return self._instantiate(name, guid_kind, fmu_type, res_kind, logger, logging_on)

    @rule(sh=consumes(instances))
    def free_instance(self, sh):
        trace(f"FreeInstance({sh.inst.env})")
        t0 = time.perf_counter()
        sh.inst.free()
        assert time.perf_counter() - t0 < CFG["bound_base"]
        sh.alive = False

    def teardown(self):
        for sh in self.shadows:
            if sh.alive:
                sh.inst.free()
                sh.alive = False

    # -- logging, experiment, initialization, termination, reset ----------------------------------------

    @rule(sh=instances, on=st.booleans(),
          cats=st.lists(st.sampled_from(["logStatusError", "logStatusWarning", "logCalls", "nonsense", ""]),
                        max_size=4),
          null_array=st.booleans())
    def set_debug_logging(self, sh, on, cats, null_array):
        if not sh.alive:
            return
        arr = None if (null_array and cats) else (c_char_p * max(len(cats), 1))(*[c.encode() for c in cats])
        valid = (not (null_array and cats)) and all(c in ("logStatusError", "logStatusWarning", "logCalls")
                                                     for c in cats)
        self.call(sh, "SetDebugLogging", "SetDebugLogging", int(on), len(cats), arr, valid=valid)

    @rule(sh=instances, tol_defined=st.booleans(), tol=nasty_floats,
          start=st.one_of(st.just(0.0), nasty_floats), stop_defined=st.booleans(),
          stop=st.one_of(st.floats(0, 100), nasty_floats))
    def setup_experiment(self, sh, tol_defined, tol, start, stop_defined, stop):
        if not sh.alive:
            return
        valid = math.isfinite(start) and (not stop_defined or (not math.isnan(stop) and stop >= start))
        s = self.call(sh, "SetupExperiment", "SetupExperiment", int(tol_defined), tol, start, int(stop_defined),
                      stop, valid=valid)
        if s == OK:
            sh.time = start
            sh.stop = stop if stop_defined else None

    @rule(sh=instances)
    def enter_initialization_mode(self, sh):
        if sh.alive and self.call(sh, "EnterInitializationMode", "EnterInitializationMode", valid=True) == OK:
            sh.possible = {INIT}

    @rule(sh=instances)
    def exit_initialization_mode(self, sh):
        # valid=None: a model may refuse a combination of parameters that are each in range (ers7.fmu: servo
        # gains kp = kd = 0); it must say so and stay in initialization mode (MUTATING checks it changed nothing).
        if sh.alive and self.call(sh, "ExitInitializationMode", "ExitInitializationMode", valid=None) == OK:
            sh.possible = {STEP}

    @rule(sh=instances)
    def terminate(self, sh):
        if sh.alive and self.call(sh, "Terminate", "Terminate", valid=True) == OK:
            sh.possible = {TERM}

    @rule(sh=instances)
    def reset(self, sh):
        if not sh.alive:
            return
        if self.call(sh, "Reset", "Reset", valid=True) == OK:
            sh.possible, sh.time, sh.stop, sh.values = {INST}, 0.0, None, {}
            if CFG["states"]:
                st_, h = sh.inst.get_state()
                assert st_ == OK
                st_, now = sh.inst.serialize(h)
                assert st_ == OK and sh.inst.free_state(h) == OK
                assert now == sh.fresh, "fmi2Reset did not restore the instance bit for bit"
            else:
                # No FMU states to compare: every value in initialization mode equals a new instance's.
                assert FMU.EnterInitializationMode(sh.c) == OK
                sh.possible = {INIT}
                assert all_values(sh.inst) == CFG["fresh_values"], "fmi2Reset did not restore every value"

    # -- variables ------------------------------------------------------------------------------------------

    def _vrs(self, data, family):
        vars_, some_vars = family_strategy(family)
        choice = data.draw(VR_KIND, label="vr kind")
        if choice == "empty":
            return [], None, True
        if choice == "null":
            return [v.vr for v in vars_[:1]] or [0], None, False  # n > 0 with NULL arrays
        picked = data.draw(some_vars, label="variables") if vars_ else []
        vrs = [v.vr for v in picked]
        if choice == "mixed" or not vars_:
            vrs.append(data.draw(BAD_VR, label="bad vr"))
            return vrs, picked, False
        return vrs, picked, True

    @rule(sh=instances, family=st.sampled_from(["Real", "Integer", "Boolean", "String"]), data=st.data())
    def get_values(self, sh, family, data):
        if not sh.alive:
            return
        vrs, picked, valid = self._vrs(data, family)
        null = picked is None and bool(vrs)
        n = len(vrs)
        arr = uints(vrs) if not null else None
        ctype = {"Real": c_double, "Integer": c_int, "Boolean": c_int, "String": c_char_p}[family]
        out = None if null else (ctype * max(n, 1))()
        s = self.call(sh, "Get" + family, "Get", arr, n, out, valid=valid)
        if s == OK and family == "Real" and picked:
            for i, v in enumerate(picked):
                if v.causality == "parameter" and v.name in sh.values:
                    assert out[i] == sh.values[v.name] or (math.isnan(out[i]) and math.isnan(sh.values[v.name]))
                assert math.isfinite(out[i]), f"{v.name} = {out[i]} in {sorted(sh.possible)}"

    @rule(sh=instances)
    def every_real_is_a_number(self, sh):
        """Every Real variable, outputs first of all, is a finite number in every state where fmi2GetReal is
        allowed (issue 25: ers7.fmu's wsm was NaN in initialization mode, before its first sample)."""
        if not sh.alive:
            return
        reals = family_strategy("Real")[0]
        out = (c_double * max(len(reals), 1))()
        if self.call(sh, "GetReal", "Get", uints([v.vr for v in reals]), len(reals), out, valid=True) == OK:
            bad = [(v.name, out[i]) for i, v in enumerate(reals) if not math.isfinite(out[i])]
            assert not bad, f"fmi2GetReal in {sorted(sh.possible)} read non-finite values: {bad}"

    @rule(sh=instances, family=st.sampled_from(["Real", "Integer", "Boolean", "String"]), data=st.data())
    def set_values(self, sh, family, data):
        if not sh.alive:
            return
        vrs, picked, valid = self._vrs(data, family)
        null = picked is None and bool(vrs)
        n = len(vrs)
        if family == "Real":
            vals = [data.draw(value_for(v), label=v.name) for v in picked or []]
            vals += [data.draw(nasty_floats)] * (n - len(vals))
            buf = None if null else doubles(vals)
        elif family == "String":
            vals = [b"x"] * n
            buf = None if null else (c_char_p * max(n, 1))(*vals)
        else:
            vals = [data.draw(INTS) for _ in range(n)]
            buf = None if null else ints(vals)
        state_ok = True
        if valid and picked:
            for v, x in zip(picked, vals):
                fine, when = settable(v, x)
                if not fine:
                    valid = False
                elif v.type == "Enumeration":
                    valid = None  # only the items' values are accepted
                state_ok = state_ok and sh.possible <= when
            if valid and not state_ok:
                valid = None  # e.g. a fixed parameter after initialization: the check depends on the state
        s = self.call(sh, "Set" + family, "Set", None if null else uints(vrs), n, buf, valid=valid)
        if s == OK and family == "Real":
            for v, x in zip(picked or [], vals):
                sh.values[v.name] = x

    # -- stepping ------------------------------------------------------------------------------------------

    @rule(sh=instances, t_kind=st.sampled_from(["now", "now", "now", "now", "other"]), t_other=nasty_floats,
          h=st.one_of(st.sampled_from([0.001, 0.001, 0.01, 0.0005, 0.25]), st.floats(1e-9, 0.5), nasty_floats),
          no_set=st.integers(-3, 3))
    def do_step(self, sh, t_kind, t_other, h, no_set):
        if not sh.alive:
            return
        t = sh.time if t_kind == "now" else t_other
        self._step(sh, t, h, no_set)

    def _step_validity(self, sh, t, h):
        """(valid, h): whether doStep(t, h) is certainly fine, certainly refused, or borderline (None). A step
        the limit allows but that would take long is replaced by a refused one (1e15 s) to keep cases fast."""
        tol = 1e-9 * max(abs(sh.time), 1.0)
        if not (math.isfinite(t) and abs(t - sh.time) <= tol * 0.5):
            return (False if not math.isfinite(t) or abs(t - sh.time) > tol * 2 else None), h
        if not (h > 0 and math.isfinite(h)):
            return False, h
        steps = h / sh.dt()
        if steps > CFG["fast_steps"] and steps <= sh.limit():
            h, steps = 1e15, 1e15 / sh.dt()
        if sh.stop is not None:
            end, lim = t + h, sh.stop + 1e-9 * max(abs(sh.stop), 1.0)
            margin = 1e-6 * max(abs(lim), 1.0)
            if end > lim + margin:
                return False, h
            if end > lim - margin:
                return None, h
        # h / dt and its ceiling are computed exactly as the FMU does (IEEE doubles on both sides).
        if not math.isfinite(steps) or math.ceil(steps) > sh.limit():
            return False, h
        return True, h

    def _step(self, sh, t, h, no_set=1):
        valid, h = self._step_validity(sh, t, h)
        before = set(sh.possible)
        s = self.call(sh, "DoStep", "DoStep", t, h, no_set, valid=None if valid else valid)
        if s == OK:
            sh.time = t + h
        elif s == ERROR and STEP in before and valid is not False:
            # Refused (the model's own rules, e.g. ers7.fmu's whole physics steps) or failed (diverged)?
            # Ask the instance: a variable settable while stepping can be set only in step mode.
            sh.possible = self.probe_step_mode(sh, before)
        return s

    def probe_step_mode(self, sh, before):
        v = CFG["probe"]
        if v is None:
            return (before - {STEP}) | {STEP, FAILED}
        vr, out = uints([v.vr]), (c_double * 1)()
        assert FMU.GetReal(sh.c, vr, 1, out) == OK
        status = FMU.SetReal(sh.c, vr, 1, out)
        trace(f"    # probe: SetReal({v.name} = {out[0]!r}) -> {STATUS_NAMES[status]}")
        return {STEP} if status == OK else {FAILED}

    @precondition(lambda self: len(self.alive()) >= 2)
    @rule(data=st.data(), h=st.sampled_from([0.001, 0.01, 0.05]))
    def step_two_on_threads(self, data, h):
        """Two instances step at the same time on two threads (ctypes releases the GIL)."""
        live = self.alive()
        i = data.draw(PAIR_INDEX, label="a") % len(live)
        j = (i + 1 + data.draw(PAIR_INDEX, label="b") % (len(live) - 1)) % len(live)
        a, b = live[i], live[j]
        results = {}

        def go(sh):
            results[sh.inst.env] = self._step(sh, sh.time, h)

        ts = [threading.Thread(target=go, args=(x,)) for x in (a, b)]
        for x in ts:
            x.start()
        for x in ts:
            x.join(CFG["bound_base"] * 4)
            assert not x.is_alive(), "fmi2DoStep on a thread did not return"
        assert len(results) == 2

    @rule(sh=instances, n=st.integers(1, 30), h=st.sampled_from([0.001, 0.001, 0.002, 0.01, 0.0007, "dt", "10dt"]))
    def steps(self, sh, n, h):
        """A run of valid steps (what a master mostly does), stopping at the first error; "dt" and "10dt" are
        one and ten of the instance's internal steps (with a large step_size, a run long enough to diverge)."""
        if isinstance(h, str):
            h = sh.dt() * (10 if h == "10dt" else 1)
        for _ in range(n):
            if not (sh.alive and STEP in sh.possible) or self._step(sh, sh.time, h) != OK:
                break

    @rule(sh=instances, data=st.data())
    def start(self, sh, data):
        """The way into step mode (setup, initialization mode, a few parameters, exit), as a master does it."""
        if not (sh.alive and INST in sh.possible):
            return
        stop = data.draw(st.none() | st.floats(0.01, 100), label="stop")
        if self.call(sh, "SetupExperiment", "SetupExperiment", 0, 0.0, 0.0, stop is not None, stop or 0.0,
                     valid=True) != OK:
            return
        sh.time, sh.stop = 0.0, stop
        if self.call(sh, "EnterInitializationMode", "EnterInitializationMode", valid=True) != OK:
            return
        sh.possible = {INIT}
        for v in data.draw(SOME_PARAMETERS, label="parameters"):
            x = data.draw(IN_RANGE[v.name], label=v.name)
            if self.call(sh, "SetReal", "Set", uints([v.vr]), 1, doubles([x]), valid=True) == OK:
                sh.values[v.name] = x
        if self.call(sh, "ExitInitializationMode", "ExitInitializationMode", valid=None) == OK:
            sh.possible = {STEP}

    @rule(sh=instances, data=st.data(), n=st.integers(0, 10), h=st.sampled_from(["dt", "10dt"]))
    def start_at_the_bounds(self, sh, data, n, h):
        """Like `start`, with every Real parameter at its declared minimum or maximum (the step limit kept small),
        then up to `n` steps of one or ten internal steps: where models are stiffest and most likely to
        diverge, so that the outputs after a failed step are read too (cpg.fmu's were infinite there)."""
        if not (sh.alive and INST in sh.possible):
            return
        if self.call(sh, "SetupExperiment", "SetupExperiment", 0, 0.0, 0.0, 0, 0.0, valid=True) != OK:
            return
        sh.time, sh.stop = 0.0, None
        if self.call(sh, "EnterInitializationMode", "EnterInitializationMode", valid=True) != OK:
            return
        sh.possible = {INIT}
        for v in BOUNDED_PARAMETERS:
            x = data.draw(IN_RANGE[v.name] if v.name == "max_internal_steps" else st.sampled_from([v.min, v.max]),
                          label=v.name)
            if self.call(sh, "SetReal", "Set", uints([v.vr]), 1, doubles([x]), valid=True) == OK:
                sh.values[v.name] = x
        if self.call(sh, "ExitInitializationMode", "ExitInitializationMode", valid=None) == OK:
            sh.possible = {STEP}
            self.steps(sh, n, h)

    @rule(s=states)
    def set_own_fmu_state(self, s):
        if s.owner.alive:
            self.set_fmu_state(s.owner, s)

    @rule(target=blobs, s=states)
    def serialize_own(self, s):
        return self.serialize(s.owner, s, False) if s.owner.alive else multiple()

    @rule(target=states, sh=instances, a=instances, b=instances, m=mutations)
    def deserialize_fresh(self, sh, a, b, m):
        """Deserializes (a hostile variant of) the state instance `a` had right after instantiation."""
        if not CFG["states"]:
            data = mutate(b"FMI2SNAP" + bytes(80), *m[:2], m[2], b"")
            arr = (ctypes.c_char * max(len(data), 1)).from_buffer_copy(data or b"\0")
            if sh.alive:
                self.call(sh, "DeSerializeFMUstate", "FMUstate", arr, len(data), byref(c_void_p()), valid=False)
            return multiple()
        fresh = (frozenset([INST]), 0.0, None, {})
        return self.deserialize(sh, Blob(a.fresh, fresh), Blob(b.fresh, fresh), m, False)

    @rule(sh=instances)
    def cancel_step(self, sh):
        if sh.alive:
            self.call(sh, "CancelStep", "CancelStep", valid=False)

    @rule(sh=instances, fname=st.sampled_from(["GetStatus", "GetRealStatus", "GetIntegerStatus",
                                                 "GetBooleanStatus", "GetStringStatus"]),
          kind=st.sampled_from([0, 1, 2, 3, -1, 99]), null=st.booleans())
    def get_status(self, sh, fname, kind, null):
        if not sh.alive:
            return
        ctype = {"GetStatus": c_int, "GetRealStatus": c_double, "GetIntegerStatus": c_int,
                 "GetBooleanStatus": c_int, "GetStringStatus": c_char_p}[fname]
        out = None if null else ctype()
        s = self.call(sh, fname, "Status", kind, None if null else byref(out), discard_ok=True)
        if s == OK and fname == "GetRealStatus" and kind == LAST_SUCCESSFUL_TIME:
            assert out.value == sh.time, (out.value, sh.time)

    @rule(sh=instances, n=st.integers(0, 3), null=st.booleans())
    def derivatives(self, sh, n, null):
        if not sh.alive:
            return
        vr = None if null and n else uints([20] * n)
        order = None if null and n else ints([1] * n)
        vals = None if null and n else doubles([0.0] * n)
        self.call(sh, "SetRealInputDerivatives", "SetRealInputDerivatives", vr, n, order, vals,
                  valid=n == 0)
        self.call(sh, "GetRealOutputDerivatives", "GetRealOutputDerivatives", vr, n, order,
                  None if null and n else doubles([0.0] * n), valid=n == 0)
        self.call(sh, "GetDirectionalDerivative", "GetDirectionalDerivative", vr, n, vr, n, vals,
                  None if null and n else doubles([0.0] * n), valid=False)

    # -- FMU states -----------------------------------------------------------------------------------------

    @rule(target=states, sh=instances)
    def get_fmu_state(self, sh):
        if not sh.alive:
            return multiple()
        h = c_void_p(None)
        if self.call(sh, "GetFMUstate", "FMUstate", byref(h), valid=CFG["states"]) != OK:
            return multiple()
        assert h.value
        return self.adopt(FmuState(sh, h.value, sh.snapshot()))

    def adopt(self, s):
        self.live_states = [x for x in self.live_states if x.alive and x.owner.alive]
        assert self.live_state(s.owner, s.handle) is None, "a live state's handle was handed out again"
        self.live_states.append(s)
        return s

    @rule(sh=instances, s=states)
    def update_fmu_state(self, sh, s):
        """fmi2GetFMUstate with *state set: updates the state in place, if it is this instance's."""
        if not sh.alive:
            return
        h = c_void_p(s.handle)
        live = self.live_state(sh, s.handle)
        if self.call(sh, "GetFMUstate", "FMUstate", byref(h), valid=live is not None and CFG["states"]) == OK:
            assert h.value == s.handle
            live.snap = sh.snapshot()

    @rule(sh=instances, s=states)
    def set_fmu_state(self, sh, s):
        if not sh.alive:
            return
        live = self.live_state(sh, s.handle)
        if self.call(sh, "SetFMUstate", "FMUstate", s.handle, valid=live is not None and CFG["states"]) == OK:
            sh.restore(live.snap)

    @rule(sh=instances, handle=st.sampled_from([0x10, 0xDEADBEEF, 2**63 - 8]), offset=st.sampled_from([0, 8]),
          s=st.none() | states)
    def made_up_state(self, sh, handle, offset, s):
        """Handles that were never handed out (or inside one that was) are refused, never dereferenced."""
        if not sh.alive:
            return
        h = (s.handle + offset) if (s is not None and offset) else handle
        if self.live_state(sh, h) is not None:
            return
        self.call(sh, "SetFMUstate", "FMUstate", h, valid=False)
        self.call(sh, "FreeFMUstate", "FMUstate", byref(c_void_p(h)), valid=False)
        self.call(sh, "SerializedFMUstateSize", "FMUstate", h, byref(c_size_t()), valid=False)

    @rule(sh=instances, s=states)
    def free_fmu_state(self, sh, s):
        if not sh.alive:
            return
        live = self.live_state(sh, s.handle)
        h = c_void_p(s.handle)
        if self.call(sh, "FreeFMUstate", "FMUstate", byref(h), valid=live is not None and CFG["states"]) == OK:
            assert h.value is None
            live.alive = False

    @rule(target=blobs, sh=instances, s=states, small_buffer=st.booleans())
    def serialize(self, sh, s, small_buffer):
        if not sh.alive:
            return multiple()
        live = self.live_state(sh, s.handle)
        n = c_size_t(0)
        if self.call(sh, "SerializedFMUstateSize", "FMUstate", s.handle, byref(n),
                     valid=live is not None and CFG["states"]) != OK:
            return multiple()
        size = n.value - 1 if small_buffer else n.value
        buf = (ctypes.c_char * max(n.value, 1))()
        if self.call(sh, "SerializeFMUstate", "FMUstate", s.handle, buf, size, valid=not small_buffer) != OK:
            return multiple()
        return Blob(bytes(buf.raw[: n.value]), live.snap)

    @rule(target=states, sh=instances, b=blobs, other=blobs, m=mutations, null=st.booleans())
    def deserialize(self, sh, b, other, m, null):
        if not sh.alive:
            return multiple()
        kind, at, value = m
        data = mutate(b.data, kind, at, value, other.data)
        # Intact bytes of any state of this FMU are valid (also another instance's); any change is not.
        valid = data in (b.data, other.data)
        snap = b.snap if data == b.data else other.snap
        h = c_void_p(None)
        arr = None if (null and data) else (ctypes.c_char * max(len(data), 1)).from_buffer_copy(data or b"\0")
        if null and data:
            valid = False
        trace(f"    # deserializing {len(data)} bytes ({kind} {at} {value!r})")
        if self.call(sh, "DeSerializeFMUstate", "FMUstate", arr, len(data), byref(h), valid=valid) != OK:
            return multiple()
        assert h.value
        return self.adopt(FmuState(sh, h.value, snap))


def all_values(inst):
    """Every Real, Integer and Boolean value of an instance in initialization mode (NaN as a string)."""
    out = []
    for fam, fn, ct in (("Real", FMU.GetReal, c_double), ("Integer", FMU.GetInteger, c_int),
                        ("Boolean", FMU.GetBoolean, c_int)):
        vs = [v for v in FMU.variables if family_of(v) == fam]
        if vs:
            buf = (ct * len(vs))()
            assert fn(inst.c, uints([v.vr for v in vs]), len(vs), buf) == OK
            out += [repr(x) for x in buf]
    return out


def family_of(v):
    return {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
            "String": "String"}[v.type]


def parameter_strategies():
    """Strategies for `start`: a few Real parameters with values in range (the step limit kept small)."""
    params = [v for v in FMU.variables if v.type == "Real" and v.causality == "parameter"
              and v.min is not None and v.max is not None]
    global SOME_PARAMETERS, BOUNDED_PARAMETERS
    SOME_PARAMETERS = st.lists(st.sampled_from(params), max_size=4) if params else st.just([])
    BOUNDED_PARAMETERS = params
    for v in params:
        IN_RANGE[v.name] = st.sampled_from([1.0, 10.0, 1000.0, float(CFG["fast_steps"])]) \
            if v.name == "max_internal_steps" else st.floats(v.min, v.max)


SOME_PARAMETERS = None
BOUNDED_PARAMETERS = []
IN_RANGE = {}
VR_KIND = st.sampled_from(["valid", "valid", "mixed", "empty", "null"])
BAD_VR = st.sampled_from([2**32 - 1, 2**31, 987_654])
INTS = st.integers(-(2**31), 2**31 - 1) | st.sampled_from([0, 1, 2])
PAIR_INDEX = st.integers(0, 3)


# Strategies are built once per variable and family: made anew on every draw they filled Hypothesis's
# strategy cache and grew the heap by about 100 kB in a minute, which the memory check would take for a leak.
@functools.cache
def family_strategy(family):
    vars_ = [v for v in FMU.variables if family_of(v) == family]
    return vars_, (st.lists(st.sampled_from(vars_), min_size=1, max_size=5) if vars_ else None)


@functools.cache
def value_for(v):
    """Values for a variable: in range (often), its bounds, just outside, and nasty ones."""
    if v.name == "max_internal_steps":
        inside = st.sampled_from([1.0, 2.0, 10.0, 1000.0, float(CFG["fast_steps"])])
    elif v.min is not None and v.max is not None:
        inside = st.floats(v.min, v.max) | st.sampled_from([v.min, v.max])
    else:
        inside = st.floats(-1e3, 1e3)
    outside = st.sampled_from([x for x in [(v.min or 0) - 1, (v.max or 0) + 1, (v.min or 0) - 1e-9] if x == x])
    return st.one_of(inside, inside, inside, outside, nasty_floats)


def settable(v, x):
    """(in range, states where setting v is allowed)."""
    fine = v.causality in ("parameter", "input") and math.isfinite(x) \
        and (v.min is None or x >= v.min) and (v.max is None or x <= v.max)
    if v.causality == "parameter" and v.variability == "fixed":
        when = {INST, INIT}
    elif v.causality in ("parameter", "input"):
        when = {INST, INIT, STEP}
    else:
        when = set()
    return fine, when


def calibrate(fmu):
    """Measures one internal step, so that the call bound is real: a call may take at most
    2 s + 20 x (steps the limit allows) x (time of one step), and the fuzzer's steps at most about 20 ms."""
    log = Log()
    inst = Instance(fmu, log, name=b"calibrate").start()
    dt = float(fmu.by_name["step_size"].start) if "step_size" in fmu.by_name \
        else float(fmu.md.defaultExperiment.stepSize)
    n = 20_000
    t0 = time.perf_counter()
    assert fmu.DoStep(inst.c, 0.0, n * dt, 1) == OK, log.records
    per_step = (time.perf_counter() - t0) / n
    inst.free()
    fresh = Instance(fmu, log, name=b"fresh")
    assert fmu.SetupExperiment(fresh.c, 0, 0.0, 0.0, 0, 0.0) == OK
    assert fmu.EnterInitializationMode(fresh.c) == OK
    CFG["fresh_values"] = all_values(fresh)
    fresh.free()
    CFG["states"] = bool(fmu.md.coSimulation.canGetAndSetFMUstate)
    CFG["probe"] = next((v for v in fmu.variables if v.type == "Real" and (
        v.causality == "input" or (v.causality == "parameter" and v.variability == "tunable"))), None)
    CFG.update(default_dt=dt, per_step=per_step, bound_base=2.0,
               default_limit=float(fmu.by_name["max_internal_steps"].start),
               fast_steps=max(10, int(0.02 / per_step)))
    CFG["bound"] = lambda sh: CFG["bound_base"] + 20 * min(sh.limit(), 2 * CFG["fast_steps"]) * per_step
    return per_step


def main():
    global FMU, TRACE
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", required=True)
    ap.add_argument("--seconds", type=float, default=60.0, help="time budget (default 60)")
    ap.add_argument("--trace", help="file for the current case's calls (read after a crash)")
    ap.add_argument("--no-shrink", action="store_true", help="report the first failing case unshrunk")
    a = ap.parse_args()
    if a.no_shrink:
        PHASES.remove(Phase.shrink)
    FMU = Fmu(a.fmu)
    import atexit
    atexit.register(FMU.close)
    per_step = calibrate(FMU)
    parameter_strategies()
    if a.trace:
        TRACE = open(a.trace, "w")
    print(f"{FMU.path.name}: one internal step {per_step * 1e6:.2f} us; fuzzer steps at most "
          f"{CFG['fast_steps']} internal steps; budget {a.seconds:.0f} s", flush=True)
    cases, heap = [0], []

    orig_teardown = FmiMachine.teardown

    def teardown(self):
        orig_teardown(self)
        cases[0] += 1

    FmiMachine.teardown = teardown
    deadline = time.monotonic() + a.seconds
    rounds = 0
    while time.monotonic() < deadline or rounds < 4:
        s = settings(max_examples=50, stateful_step_count=50, deadline=None, database=None,
                     suppress_health_check=list(HealthCheck), print_blob=True, phases=PHASES)
        run_state_machine_as_test(FmiMachine, settings=s)
        rounds += 1
        # Memory between rounds, when Hypothesis has let go of the round's data and every instance is freed.
        gc.collect()
        heap.append(heap_in_use())
    if os.environ.get("FUZZ_HEAP_DUMP"):
        open(os.environ["FUZZ_HEAP_DUMP"], "w").write("\n".join(map(str, heap)))
    # The C heap must be flat: after the first round (warm-up), its growth over the rest stays below 200 B per
    # case, what one leaked FMU state (about 400 B) in every second case would add. (Hypothesis's own data
    # grows the heap by up to about 60 kB a minute, so this cannot be tighter; test_fmu_hardening.py measures
    # the states freed with their instance exactly.) A deliberate leak of one instance in every fourth case
    # grew it by 340 B per case.
    growth = heap[-1] - heap[1] if len(heap) > 2 else 0
    later = cases[0] * (len(heap) - 2) // len(heap)
    allowed = max(128 * 1024, 200 * later)
    print(f"{FMU.path.name}: {cases[0]} cases in {rounds} rounds, {CALLS[0]} calls; C heap between rounds "
          f"{[h - heap[0] for h in heap]} B from the first; growth after the warm-up {growth:+d} B "
          f"(allowed {allowed})", flush=True)
    by_function = collections.defaultdict(dict)
    for (f, status), k in sorted(STATS.items()):
        by_function[f][status] = k
    print("calls by function and status: " + "; ".join(f"{f} {d}" for f, d in by_function.items()))
    assert growth < allowed, f"the C heap grew by {growth} B over {later} cases: a leak"
    print("OK")


if __name__ == "__main__":
    main()
