"""Regression tests of issue 15's findings, through the C ABI (ctypes) of every FMU built on the fmi_export
layer that is present in target/fmu (cpg.fmu; ers7.fmu joins when it is built): a huge fmi2DoStep is refused at
once; corrupted, truncated, wrong-version, wrong-GUID, out-of-range, foreign-instance and freed FMU states are
refused with a logged message; fmi2FreeInstance frees the states the host did not (measured with glibc's
mallinfo2). Each test runs in a forked child with a timeout (fmi_abi.in_child), so a crash or a hang
fails the test instead of killing pytest."""

import ctypes
import struct
import time

import pytest
from fmi_abi import ERROR, OK, Fmu, Instance, Log, heap_in_use, in_child, present_fmus, uints

TIMEOUT = 120  # s per test; the slowest takes about 1 s

FMUS = present_fmus()
HUGE_STEPS = [1e6, 1e9, 1e15, 1e300, 1.7976931348623157e308]


@pytest.fixture(scope="module", params=FMUS, ids=[p.name for p in FMUS])
def fmu(request):
    f = Fmu(request.param)
    yield f
    f.close()


def has_states(fmu):
    return bool(fmu.md.coSimulation.canGetAndSetFMUstate)


def need_states(fmu):
    if not has_states(fmu):
        pytest.skip(f"{fmu.path.name} declares canGetAndSetFMUstate=false (test_states_are_refused_* covers it)")


def fnv1a64(data):
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def reseal(body):
    """`body` (a serialized state without its checksum) with a correct FNV-1a checksum appended: what a
    forger, or an older or other build writing a well-formed buffer, would produce."""
    return body + struct.pack("<Q", fnv1a64(body))


def stepping(fmu, log, name=b"a", params=None):
    inst = Instance(fmu, log, name=name)
    assert inst, log.records
    return inst.start(params)


def step_size(fmu):
    """The FMU's internal step (its `step_size` parameter), else its default communication step."""
    v = fmu.by_name.get("step_size")
    if v is not None:
        return float(v.start)
    return float(fmu.md.defaultExperiment.stepSize)


def last_error(inst, since):
    errs = inst.errors(since)
    assert errs, f"fmi2Error returned but nothing was logged: {inst.log.records[since:]}"
    return errs[-1][3]


@in_child(TIMEOUT)
def test_a_huge_step_is_refused_at_once_and_the_instance_steps_on(fmu):
    log = Log()
    inst = stepping(fmu, log)
    for h in HUGE_STEPS:
        n = len(log.records)
        t0 = time.perf_counter()
        assert fmu.DoStep(inst.c, 0.0, h, 1) == ERROR, h
        took = time.perf_counter() - t0
        assert took < 0.05, f"doStep(0, {h}) took {took:.3f} s to be refused"
        msg = last_error(inst, n)
        # ers7.fmu refuses the largest double first because it is no whole number of its physics steps.
        if h <= 1e15 or "whole number" not in msg:
            assert "max_internal_steps" in msg and "smaller" in msg, msg
    # The minimal sequence of the issue, on a fresh instance, then a normal step still works.
    assert fmu.DoStep(inst.c, 0.0, step_size(fmu), 1) == OK
    inst.free()


@in_child(TIMEOUT)
def test_the_step_limit_is_a_fixed_parameter_named_in_the_message(fmu):
    log = Log()
    limit = fmu.variable("max_internal_steps")
    assert limit.causality == "parameter" and limit.variability == "fixed"
    inst = stepping(fmu, log, params={"max_internal_steps": 100.0})
    dt = step_size(fmu)
    assert fmu.DoStep(inst.c, 0.0, 100 * dt, 1) == OK
    n = len(log.records)
    assert fmu.DoStep(inst.c, 100 * dt, 102 * dt, 1) == ERROR
    assert "max_internal_steps = 100" in last_error(inst, n)
    # After initialization the limit can no longer be raised.
    n = len(log.records)
    assert fmu.SetReal(inst.c, uints([limit.vr]), 1, (ctypes.c_double * 1)(1e9)) == ERROR
    assert "fixed" in last_error(inst, n)
    inst.free()


@pytest.fixture
def saved(fmu):
    """An instance that stepped a little, one of its states and that state's bytes."""
    need_states(fmu)
    log = Log()
    inst = stepping(fmu, log)
    for k in range(50):
        assert fmu.DoStep(inst.c, k * step_size(fmu), step_size(fmu), 1) == OK
    st, h = inst.get_state()
    assert st == OK
    st, data = inst.serialize(h)
    assert st == OK and len(data) > 40
    yield inst, h, data
    inst.free()


@in_child(TIMEOUT)
def test_the_untouched_bytes_come_back(fmu, saved):
    inst, _, data = saved
    st, h = inst.deserialize(data)
    assert st == OK and h
    assert fmu.SetFMUstate(inst.c, h) == OK
    st, again = inst.serialize(h)
    assert again == data


@in_child(TIMEOUT)
def test_every_corrupted_byte_is_refused_by_the_checksum(fmu, saved):
    inst, _, data = saved
    for at in range(len(data)):
        for flip in (0x01, 0x80):
            bad = bytearray(data)
            bad[at] ^= flip
            n = len(inst.log.records)
            st, h = inst.deserialize(bytes(bad))
            assert st == ERROR and h is None, f"byte {at} ^ {flip:#x} accepted"
            assert last_error(inst, n)


@in_child(TIMEOUT)
def test_overwritten_fields_are_refused(fmu, saved):
    """The issue's finding: 8-byte fields overwritten with 0, 2.2e-308, NaN, -1, 1e300 (80 of 3000 accepted
    before)."""
    inst, _, data = saved
    refused = 0
    for at in range(0, len(data) - 8, 4):
        for v in (0.0, 2.2e-308, float("nan"), -1.0, 1e300):
            bad = data[:at] + struct.pack("<d", v) + data[at + 8:]
            if bad == data:
                continue
            n = len(inst.log.records)
            assert inst.deserialize(bad)[0] == ERROR, f"field at {at} = {v} accepted"
            assert last_error(inst, n)
            refused += 1
    assert refused > 50


@pytest.mark.parametrize("keep", [0, 1, 7, 8, 12, 16, 0.5, -9, -8, -1])
@in_child(TIMEOUT)
def test_truncated_states_are_refused(fmu, saved, keep):
    inst, _, data = saved
    n_keep = int(len(data) * keep) if isinstance(keep, float) else (keep if keep >= 0 else len(data) + keep)
    n = len(inst.log.records)
    assert inst.deserialize(data[:n_keep])[0] == ERROR
    msg = last_error(inst, n)
    assert "serialized FMU state" in msg or "truncated" in msg, msg
    # Also with a valid checksum over the truncated body: still refused (lengths are checked, not only sums).
    if n_keep > 16:
        assert inst.deserialize(reseal(data[:n_keep - 8]))[0] == ERROR


@in_child(TIMEOUT)
def test_bytes_appended_are_refused(fmu, saved):
    inst, _, data = saved
    assert inst.deserialize(data + b"\0")[0] == ERROR
    n = len(inst.log.records)
    assert inst.deserialize(reseal(data[:-8] + b"\0" * 8))[0] == ERROR
    assert "after its end" in last_error(inst, n) or "not a serialized state" in last_error(inst, n)


@pytest.mark.parametrize("version", [0, 1, 3, 0xFFFFFFFF])
@in_child(TIMEOUT)
def test_a_wrong_format_version_is_refused_and_named(fmu, saved, version):
    inst, _, data = saved
    body = data[:8] + struct.pack("<I", version) + data[12:-8]
    n = len(inst.log.records)
    assert inst.deserialize(reseal(body))[0] == ERROR
    msg = last_error(inst, n)
    assert f"format version {version}" in msg and "version 2" in msg, msg


@in_child(TIMEOUT)
def test_a_state_of_another_guid_is_refused_and_named(fmu, saved):
    inst, _, data = saved
    glen = struct.unpack("<I", data[12:16])[0]
    guid = data[16:16 + glen]
    assert guid == fmu.guid
    other = bytes(b ^ 1 if i == 3 else b for i, b in enumerate(guid))
    n = len(inst.log.records)
    assert inst.deserialize(reseal(data[:16] + other + data[16 + glen:-8]))[0] == ERROR
    assert "GUID" in last_error(inst, n)


@in_child(TIMEOUT)
def test_well_sealed_states_with_values_out_of_range_are_refused(fmu):
    """A well-formed, checksummed buffer whose parameter lies outside its declared range (muFL = 2.2e-308,
    step_size = 0 in the issue: the next doStep never returned) is refused, naming the variable: states are
    validated like fmi2SetReal input. Each Real parameter is set to a distinctive in-range value, found in the
    bytes and overwritten."""
    need_states(fmu)
    log = Log()
    checked = 0
    for var in fmu.variables:
        if var.type != "Real" or var.causality != "parameter" or var.min is None or var.max is None:
            continue
        distinct = var.min + (var.max - var.min) * 0.3183098861837907
        inst = stepping(fmu, log, params={var.name: distinct})
        st, h = inst.get_state()
        st, data = inst.serialize(h)
        pattern = struct.pack("<d", distinct)
        at = data.find(pattern)
        assert at > 0 and data.find(pattern, at + 1) < 0, f"{var.name} not found once in the state's bytes"
        for bad in (var.min - abs(var.min) - 1.0, var.max + abs(var.max) + 1.0, float("nan"), float("inf")):
            forged = reseal(data[:at] + struct.pack("<d", bad) + data[at + 8:-8])
            n = len(log.records)
            assert inst.deserialize(forged)[0] == ERROR, f"{var.name} = {bad} accepted"
            assert var.name in last_error(inst, n), last_error(inst, n)
            checked += 1
        inst.free()
    assert checked >= 4 * 4


@in_child(TIMEOUT)
def test_foreign_freed_and_made_up_states_are_refused_never_dereferenced(fmu, saved):
    inst, mine, data = saved
    log = inst.log
    other = stepping(fmu, log, name=b"b")
    st, theirs = other.get_state()
    assert st == OK
    for handle in (theirs, 0x10, 0xDEADBEEF, mine + 8, other.c, inst.c):
        n = len(log.records)
        assert fmu.SetFMUstate(inst.c, handle) == ERROR, hex(handle)
        assert "not handed out by this instance" in last_error(inst, n)
        n = len(log.records)
        assert inst.free_state(handle) == ERROR
        assert last_error(inst, n)
        assert inst.serialize(handle)[0] == ERROR
        assert fmu.GetFMUstate(inst.c, ctypes.byref(ctypes.c_void_p(handle))) == ERROR
    # A freed state is refused (no use after free), and a double free is an error, not a crash.
    assert inst.free_state(mine) == OK
    assert fmu.SetFMUstate(inst.c, mine) == ERROR
    assert inst.free_state(mine) == ERROR
    # The bytes of another instance's state do move (serialization is the way to share states).
    st, their_bytes = other.serialize(theirs)
    st, moved = inst.deserialize(their_bytes)
    assert st == OK and fmu.SetFMUstate(inst.c, moved) == OK
    other.free()  # frees `theirs`; the handle is now simply unknown to everyone
    assert fmu.SetFMUstate(inst.c, theirs) == ERROR


@in_child(TIMEOUT)
def test_a_freed_state_stays_refused_after_new_states_are_made(fmu):
    """Found by the fuzzer: with handles that were addresses, the next state got the freed one's address, so a
    stale fmi2SetFMUstate or a double free hit the new state. Handles are now never reused."""
    need_states(fmu)
    log = Log()
    inst = stepping(fmu, log)
    st, old = inst.get_state()
    assert st == OK and inst.free_state(old) == OK
    newer = [inst.get_state()[1] for _ in range(100)]
    assert old not in newer and len(set(newer)) == 100
    n = len(log.records)
    assert fmu.SetFMUstate(inst.c, old) == ERROR
    assert "freed already" in last_error(inst, n)
    assert inst.free_state(old) == ERROR
    for h in newer:
        assert fmu.SetFMUstate(inst.c, h) == OK
    inst.free()


@in_child(TIMEOUT)
def test_a_state_of_another_fmu_is_refused():
    if len(FMUS) < 2:
        pytest.skip("needs two FMUs in target/fmu (cpg.fmu and ers7.fmu)")
    a, b = Fmu(FMUS[0]), Fmu(FMUS[1])
    try:
        check_cross_fmu_states(a, b)
    finally:  # (this runs in a forked child, which atexit handlers do not reach)
        a.close()
        b.close()


def check_cross_fmu_states(a, b):
    log = Log()
    ia, ib = stepping(a, log, b"a"), stepping(b, log, b"b")
    st, ha = ia.get_state()
    assert st == OK, "the first FMU (cpg.fmu) has states"
    _, bytes_a = ia.serialize(ha)
    n = len(log.records)
    assert b.SetFMUstate(ib.c, ha) == ERROR
    assert last_error(ib, n)
    n = len(log.records)
    assert ib.deserialize(bytes_a)[0] == ERROR
    msg = last_error(ib, n)
    if has_states(b):
        assert "GUID" in msg, msg
        _, hb = ib.get_state()
        assert a.SetFMUstate(ia.c, hb) == ERROR


@in_child(TIMEOUT)
def test_states_are_refused_with_a_message_by_an_fmu_without_them(fmu):
    if has_states(fmu):
        pytest.skip(f"{fmu.path.name} has FMU states")
    log = Log()
    inst = stepping(fmu, log)
    for call in (lambda: inst.get_state()[0], lambda: fmu.SetFMUstate(inst.c, 0x10),
                 lambda: inst.free_state(0x10), lambda: inst.serialize(0x10)[0],
                 lambda: inst.deserialize(b"FMI2SNAP" + b"\0" * 64)[0]):
        n = len(log.records)
        assert call() == ERROR
        assert "canGetAndSetFMUstate" in last_error(inst, n) or last_error(inst, n)
    assert fmu.DoStep(inst.c, 0.0, step_size(fmu), 1) == OK
    inst.free()


def cycle(fmu, log, n_states, free_instance=True):
    inst = stepping(fmu, log)
    if not has_states(fmu):
        n_states = 0
        for k in range(20):
            assert fmu.DoStep(inst.c, k * step_size(fmu), step_size(fmu), 1) == OK
    data = None
    for _ in range(n_states):
        st, h = inst.get_state()
        assert st == OK
        if data is None:
            data = inst.serialize(h)[1]
        else:
            assert inst.deserialize(data)[0] == OK
    if free_instance:
        inst.free()
    return inst


@in_child(TIMEOUT)
def test_outstanding_states_are_freed_with_the_instance(fmu):
    """1000 states per instance (500 got, 500 deserialized) left to fmi2FreeInstance, 40 times: the C heap
    stays flat; the same states kept alive grow it by about their size (the measure sees a leak). For an FMU
    without states: instances that stepped, 40 times."""
    log = Log()
    n_states = 500 if has_states(fmu) else 0
    for _ in range(5):  # warm up the allocator and Python's own buffers
        cycle(fmu, log, n_states)
    log.records.clear()
    base = heap_in_use()
    samples = []
    for _ in range(40):
        cycle(fmu, log, n_states)
        log.records.clear()
        samples.append(heap_in_use() - base)
    growth = samples[-1] - samples[9]
    # Control: the same states not freed (instances alive) cost this much per cycle.
    kept = [cycle(fmu, log, n_states, free_instance=False) for _ in range(3)]
    log.records.clear()
    per_cycle_alive = (heap_in_use() - base - samples[-1]) / 3
    for k in kept:
        k.free()
    print(f"{fmu.path.name}: heap after 40 freed cycles {samples[-1]:+d} B (last 30: {growth:+d} B); "
          f"one cycle kept alive {per_cycle_alive:.0f} B")
    assert per_cycle_alive > max(2 * n_states * 100, 1000), "the control saw nothing: the measure is broken"
    # A leak of even 1 % of the states would be 30 cycles x 10 states x >= 100 B = 30 kB. Without states, a
    # leaked instance would be the control's size per cycle; ers7.fmu's heap rises by about 76 kB over its
    # first 500 instances and is flat from then on (measured over 1000), hence the looser bound there.
    bound = 16 * 1024 if has_states(fmu) else 30 * 2048
    assert growth < bound, (growth, samples)
