"""The FMI call-sequence fuzzer (tests/support/fmi_fuzzer.py; checklist items 10, 12, 36-38).

Random sequences of FMI 2.0 calls, legal or not, with any values, into the native plant and
controller running in this process (a crash ends the test run): every status is the one the
standard's state machine allows there, a refused call leaves the instance usable, and the
Python flavour, driven with the same calls, gives the same status up to the documented
differences (``PYTHON_DIFFERENCES``, docs/native-fmus.md "Statuses").
"""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, settings
from hypothesis.stateful import run_state_machine_as_test
from support.first_step import FIRST_STEPS
from support.fmi_fuzzer import (
    DISCARD,
    ERROR,
    FAILED,
    INIT,
    INSTANTIATED,
    OK,
    STEP,
    TERMINATED,
    expected,
    make_machine,
)

pytestmark = pytest.mark.integration

MODELS = ["QuarterCarPlant", "SuspensionController", "BaselineController", "InputDelay",
          "RoadPlayer"]
# derandomize: CI runs the same sequences every time (a failure reproduces); the benchmark
# benchmarks/fmi_fuzz.py explores new ones.
_FAST = settings(max_examples=60, stateful_step_count=40, deadline=None, derandomize=True,
                 suppress_health_check=list(HealthCheck))
# Python instances are slow to make: 30 sequences of <= 30 calls per FMU (about 15 s).
_PAIRED = settings(max_examples=30, stateful_step_count=30, deadline=None, derandomize=True,
                   suppress_health_check=list(HealthCheck))


def test_expected_statuses_follow_the_standard():
    # FMI 2.0.5 section 4.2.4: doStep only in stepComplete, terminate in stepComplete and
    # stepFailed, set not after a discarded step, reset everywhere.
    assert expected("doStep", INIT, True) == {ERROR}
    assert expected("doStep", STEP, True, discard=True) == {OK, DISCARD}
    assert expected("doStep", STEP, False) == {ERROR}
    assert expected("terminate", FAILED, True) == {OK}
    assert expected("terminate", TERMINATED, True) == {ERROR}
    assert expected("set", FAILED, True) == {ERROR}
    assert expected("get", INSTANTIATED, True) == {ERROR}
    assert expected("reset", TERMINATED, True) == {OK}


@pytest.mark.parametrize("name", MODELS)
def test_native_fmu_survives_random_call_sequences(native_fmus, name):
    machine = make_machine(native_fmus[name])
    run_state_machine_as_test(machine, settings=_FAST)
    found = machine.found
    assert sum(found.values()) > 1000, found
    # The sequences reached the interesting outcomes, not only refusals: steps that succeed,
    # are discarded (a non-finite input: the RoadPlayer has no input, so none reaches it)
    # and are refused; damaged serialized states refused, intact ones taken.
    discarded = [] if name == "RoadPlayer" else [("doStep", "Discard")]
    for outcome in [("doStep", "OK"), *discarded, ("doStep", "Error"),
                    ("exitInitializationMode", "OK"), ("deSerializeFMUstate none", "OK")]:
        assert found[outcome] > 0, (outcome, found)
    damaged = [f"deSerializeFMUstate {d}" for d in ("cut", "flip", "pad", "empty")]
    assert sum(found[(d, "Error")] for d in damaged) > 0, found


@pytest.mark.slow
@pytest.mark.parametrize("name", MODELS)
def test_python_flavour_gives_the_native_status(fmus, native_fmus, name):
    machine = make_machine(native_fmus[name], fmus[name])
    run_state_machine_as_test(machine, settings=_PAIRED)
    assert machine.found[("compared", "same")] > 50, machine.found


def test_a_nan_step_is_refused_not_fatal(native_fmus):
    # A fixed example of the machine: the sequence of checklist item 10 step by step.
    machine = make_machine(native_fmus["QuarterCarPlant"])()
    try:
        machine.do_step(0.0, 1e-3)                       # before initialization: Error
        machine.setup_experiment(0.0)
        machine.enter_initialization_mode()
        machine.exit_initialization_mode()
        assert machine.state == STEP
        machine.do_step(0.0, math.nan)                   # Error, still stepComplete
        machine.do_step(0.0, -1e-3)
        machine.do_step(1.0, 1e-3)                       # off the communication point
        machine.do_step(0.0, 1e-3)                       # and it still steps
        assert machine.state == STEP and machine.t == pytest.approx(1e-3)
        machine.terminate()
        machine.terminate()                              # twice: Error
        assert machine.state == TERMINATED
        assert machine.found[("doStep", "Error")] == 4
        assert machine.found[("terminate", "Error")] == 1
    finally:
        machine.teardown()


@pytest.mark.parametrize(("parameters", "h", "refused"), FIRST_STEPS)
def test_the_baselines_refused_first_step_is_predicted(native_fmus, parameters, h, refused):
    # The machine's model of the refusal (support/first_step.py) against the FMU.
    machine = make_machine(native_fmus["BaselineController"])()
    try:
        machine.setup_experiment(0.0)
        machine.enter_initialization_mode()
        slave = machine.slaves["native"]
        for name, value in parameters.items():
            vr = slave.vr[name]
            kind = "Boolean" if isinstance(value, bool) else "Real"
            assert slave.status(f"set{kind}", [vr], [value]) == OK
            (machine.booleans if kind == "Boolean" else machine.reals)[vr] = value
        machine.exit_initialization_mode()
        assert machine.state == STEP
        machine.do_step(0.0, h)  # the status the model predicts, or the test fails
        assert machine.found[("doStep", "Error" if refused else "OK")] == 1
        assert machine.found[("first doStep refused", "predicted")] == refused
        machine.do_step(0.0, 1e-3 if refused and h != 1e-3 else h)  # tried again
    finally:
        machine.teardown()
