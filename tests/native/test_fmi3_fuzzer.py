"""The FMI 3.0 call-sequence fuzzer (tests/support/fmi3_fuzzer.py; issue 22 item 5,
checklist items 10, 12, 36-38) on the FMI 3.0 variants of the native plant and controller.

Random sequences of FMI 3.0 calls, legal or not, with any values and array sizes, in this
process (a crash ends the test run): every status is one the FMI 3.0 state machine allows
there, a refused call leaves the instance usable, and the same model's native FMI 2.0 FMU,
driven beside it with the corresponding calls, gives the same statuses and bitwise the same
values (the Python flavour has no FMI 3.0 FMU).
"""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, settings
from hypothesis.stateful import run_state_machine_as_test
from support.first_step import FIRST_STEPS
from support.fmi3_fuzzer import (
    DISCARD,
    ERROR,
    INIT,
    INSTANTIATED,
    OK,
    STEP,
    TERMINATED,
    expected,
    make_machine3,
)
from support.fmus import native_test_flags
from support.native_fmi3 import NativeSlave3

from cosim.build import native
from cosim.build.native_fmi3 import build_native3_fmu

pytestmark = pytest.mark.integration

MODELS = ["QuarterCarPlant", "SuspensionController", "BaselineController", "InputDelay",
          "RoadPlayer"]
# derandomize: CI runs the same sequences every time; benchmarks/fmi_fuzz.py explores more.
_FAST = settings(max_examples=40, stateful_step_count=30, deadline=None, derandomize=True,
                 suppress_health_check=list(HealthCheck))
# The BaselineController has 17 Real parameters, most of which refuse the negative and
# non-finite draws at exitInitializationMode, so fewer of its sequences step: twice as many.
_LONGER = {"BaselineController": settings(_FAST, max_examples=80)}


@pytest.fixture(scope="module")
def fmi3_fmus(tmp_path_factory):
    why = native.native_supported()
    if why:
        pytest.skip(f"native FMUs cannot be built here: {why}")
    out = tmp_path_factory.mktemp("fuzz_fmi3")
    return {name: build_native3_fmu(name, out, extra_flags=native_test_flags())
            for name in MODELS}


def test_expected_statuses_follow_fmi3():
    # FMI 3.0.1: doStep only in Step Mode, terminate only in the Initialized super state
    # (Step Mode here), get not before Initialization Mode, set not in Terminated, reset
    # everywhere.
    assert expected("doStep", INIT, True) == {ERROR}
    assert expected("doStep", STEP, True, discard=True) == {OK, DISCARD}
    assert expected("terminate", STEP, True) == {OK}
    assert expected("terminate", TERMINATED, True) == {ERROR}
    assert expected("get", INSTANTIATED, True) == {ERROR}
    assert expected("get", TERMINATED, True) == {OK}
    assert expected("set", TERMINATED, True) == {ERROR}
    assert expected("reset", TERMINATED, True) == {OK}


@pytest.mark.parametrize("name", MODELS)
def test_fmi3_fmu_survives_random_call_sequences_as_fmi2_does(fmi3_fmus, native_fmus, name):
    machine = make_machine3(fmi3_fmus[name], native_fmus[name])
    run_state_machine_as_test(machine, settings=_LONGER.get(name, _FAST))
    found = machine.found
    assert sum(found.values()) > 800, found
    # The sequences reached the interesting outcomes, not only refusals.
    # (the RoadPlayer has no input, so no non-finite input and no Discard reaches it)
    discarded = [] if name == "RoadPlayer" else [("doStep", "Discard")]
    for outcome in [("doStep", "OK"), *discarded, ("doStep", "Error"),
                    ("exitInitializationMode", "OK"), ("deserializeFMUState none", "OK"),
                    ("get", "OK"), ("get", "Error"), ("set", "Error")]:
        assert found[outcome] > 0, (outcome, found)
    assert found[("compared with FMI 2.0", "same")] > 300, found
    assert found[("get with time", "OK")] > 0, found
    if name == "SuspensionController":  # W_hat, a Float64[64], read whole and refused
        assert found[("get with an array", "OK")] > 0, found
        assert found[("get with an array, wrong nValues", "Error")] > 0, found


def _started(path, name="s"):
    slave = NativeSlave3(path, name)
    assert slave.status("enterInitializationMode", None, 0.0) == OK
    assert slave.status("exitInitializationMode") == OK
    return slave


def test_a_discarded_fmi3_step_leaves_the_fmu_in_step_mode(fmi3_fmus):
    # FMI 3.0.1, 4.2.1: fmi3Discard means "the FMU is in the same state as before the call
    # ... the computation may continue": other inputs may be set and the step taken again.
    slave = _started(fmi3_fmus["QuarterCarPlant"])
    force, out = slave.vr["actuator_force"], slave.vr["body_displacement"]
    try:
        assert slave.status("doStep", 0.0, 1e-3) == OK
        held = slave.fmu.getFloat64([out])
        assert slave.status("setFloat64", [force], [math.nan]) == OK
        assert slave.status("doStep", 1e-3, 1e-3) == DISCARD
        assert slave.fmu.getFloat64([out]) == held            # the outputs held
        assert slave.status("setFloat64", [force], [100.0]) == OK
        assert slave.status("doStep", 1e-3, 1e-3) == OK      # the same step, taken
        assert slave.fmu.getFloat64([slave.vr["time"]]) == [2e-3]
        assert slave.status("terminate") == OK
    finally:
        slave.free()


def test_time_reads_the_start_time_after_refused_parameters(fmi3_fmus):
    slave = NativeSlave3(fmi3_fmus["QuarterCarPlant"])
    try:
        assert slave.status("enterInitializationMode", None, 2.5) == OK
        assert slave.status("setFloat64", [slave.vr["m_s"]], [-1.0]) == OK
        assert slave.status("exitInitializationMode") == ERROR
        assert slave.fmu.getFloat64([slave.vr["time"]]) == [2.5]  # no step was taken
        assert slave.status("doStep", 2.5, 1e-3) == ERROR
        assert slave.status("reset") == OK
    finally:
        slave.free()


@pytest.mark.parametrize(("parameters", "h", "refused"), FIRST_STEPS)
def test_the_baselines_refused_first_step_is_predicted(fmi3_fmus, parameters, h, refused):
    # The machine's model of the refusal (support/first_step.py) against the FMU.
    machine = make_machine3(fmi3_fmus["BaselineController"])()
    try:
        machine.enter_initialization_mode(0.0)
        for name, value in parameters.items():
            vr = machine.slave.vr[name]
            kind = "Boolean" if isinstance(value, bool) else "Float64"
            assert machine.slave.status(f"set{kind}", [vr], [value]) == OK
            (machine.booleans if kind == "Boolean" else machine.reals)[vr] = value
        machine.parameters_set = bool(parameters)
        machine.exit_initialization_mode()
        assert machine.state == STEP
        machine.do_step(0.0, h)  # the status the model predicts, or the test fails
        assert machine.found[("doStep", "Error" if refused else "OK")] == 1
        assert machine.found[("first doStep refused", "predicted")] == refused
        machine.do_step(0.0, 1e-3 if refused and h != 1e-3 else h)
    finally:
        machine.teardown()
