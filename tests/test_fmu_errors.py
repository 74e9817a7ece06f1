"""Bad calls return fmi2Error with a logged message naming the problem, and never crash the host; the instance
stays usable afterwards."""

import pytest
from conftest import new_slave, started

FMI2_ERROR = 3


def error_of(call):
    with pytest.raises(Exception) as e:
        call()
    status = getattr(e.value, "status", None)
    assert status in (None, 2, FMI2_ERROR), e.value
    return e.value


def still_steps(slave, t):
    slave.doStep(currentCommunicationPoint=t, communicationStepSize=0.001)


def test_wrong_guid_is_refused_with_a_message(md, unzipdir):
    s, log = new_slave(md, unzipdir, guid="{00000000-0000-0000-0000-000000000000}")
    with pytest.raises(Exception, match="instantiate"):
        s.instantiate(callbacks=log.callbacks)
    assert "GUID" in log.text() and md.guid in log.text()


def test_do_step_at_the_wrong_time(md, unzipdir):
    s, log = started(md, unzipdir)
    error_of(lambda: s.doStep(currentCommunicationPoint=1.0, communicationStepSize=0.001))
    assert "does not match" in log.text() and "1" in log.text()
    still_steps(s, 0.0)


@pytest.mark.parametrize("h", [-0.001, 0.0])
def test_do_step_with_a_non_positive_step(md, unzipdir, h):
    s, log = started(md, unzipdir)
    error_of(lambda: s.doStep(currentCommunicationPoint=0.0, communicationStepSize=h))
    assert "positive" in log.text()
    still_steps(s, 0.0)


def test_do_step_past_the_stop_time(md, unzipdir):
    s, log = started(md, unzipdir, stop=0.5)
    error_of(lambda: s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.6))
    assert "stop time" in log.text()
    s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.5)


def test_set_real_on_an_output(md, unzipdir, vr):
    s, log = started(md, unzipdir)
    error_of(lambda: s.setReal([vr["hip_FL"]], [3.0]))
    assert "hip_FL" in log.text() and "output" in log.text()


@pytest.mark.parametrize("name,value", [("muFL", 3600.5), ("OFL", -41.0), ("KHL", 4.0), ("omega_sw", 0.5),
                                        ("omega_sw", float("nan"))])
def test_set_real_out_of_range_names_variable_and_range(md, unzipdir, vr, name, value):
    s, log = new_slave(md, unzipdir)
    s.instantiate(callbacks=log.callbacks)
    var = next(v for v in md.modelVariables if v.name == name)
    error_of(lambda: s.setReal([vr[name]], [value]))
    text = log.text()
    assert name in text and str(var.min) in text and str(var.max) in text, text
    # The value was not taken.
    s.enterInitializationMode()
    assert s.getReal([vr[name]]) == [float(var.start)]


def test_fixed_parameter_after_initialization(md, unzipdir, vr):
    s, log = started(md, unzipdir)
    error_of(lambda: s.setReal([vr["duty_factor"]], [0.6]))
    assert "duty_factor" in log.text() and "fixed" in log.text()


def test_unknown_value_reference(md, unzipdir):
    s, log = started(md, unzipdir)
    error_of(lambda: s.getReal([9999]))
    assert "9999" in log.text()


@pytest.mark.parametrize("call", ["doStep before initialization", "getReal before initialization",
                                  "exitInitializationMode twice", "setupExperiment after initialization",
                                  "doStep after terminate"])
def test_calls_in_the_wrong_state(md, unzipdir, vr, call):
    s, log = new_slave(md, unzipdir)
    s.instantiate(callbacks=log.callbacks)
    if call == "doStep before initialization":
        error_of(lambda: s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001))
    elif call == "getReal before initialization":
        error_of(lambda: s.getReal([vr["hip_FL"]]))
    else:
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        if call == "exitInitializationMode twice":
            error_of(lambda: s.exitInitializationMode())
        elif call == "setupExperiment after initialization":
            error_of(lambda: s.setupExperiment(startTime=0.0))
        else:
            s.terminate()
            error_of(lambda: s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001))
    assert "may not be called in state" in log.text()


def test_unknown_log_category(md, unzipdir):
    s, log = new_slave(md, unzipdir)
    s.instantiate(callbacks=log.callbacks)
    error_of(lambda: s.setDebugLogging(True, ["noSuchCategory"]))
    assert "noSuchCategory" in log.text()
    s.setDebugLogging(True, ["logCalls"])
    log.clear()
    s.setupExperiment(startTime=0.0)
    assert any(cat == "logCalls" for _, cat, _ in log.records)


def test_model_exchange_is_refused(md, unzipdir):
    import ctypes
    from fmpy.fmi2 import fmi2ModelExchange
    s, log = new_slave(md, unzipdir)
    c = s.fmi2Instantiate(b"me", fmi2ModelExchange, md.guid.encode(), b"file:///nowhere", ctypes.byref(log.callbacks), 0, 0)
    assert c is None
    assert "Model Exchange" in log.text()
