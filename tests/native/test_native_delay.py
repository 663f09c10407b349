"""The native InputDelay against the Python one: bitwise the same outputs (the C line is
fmu_common/delay_line.py's arithmetic in the same order), the same refusals, and its FMU
state round trip."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import extract, instantiate_fmu, read_model_description
from support.native_fmi import NativeSlave

from fmu_common.delay_line import DelayLine
from fmu_delay.compensation import compensated_delay

pytestmark = pytest.mark.integration

OUTPUTS = ("u_delayed", "u_delayed_rate")
FMI_OK, FMI_ERROR = 0, 3


def _native_run(path, params: dict, h: float, inputs) -> np.ndarray:
    slave = NativeSlave(path, "delay")
    try:
        assert slave.start(params) == FMI_OK, slave.errors()
        rows = [slave.get(OUTPUTS)]
        for k, u in enumerate(inputs):
            slave.fmu.setReal([slave.vr["u"]], [float(u)])
            assert slave.status("doStep", k * h, h) == FMI_OK, slave.errors()
            rows.append(slave.get(OUTPUTS))
        return np.array(rows)
    finally:
        slave.free()


def _core_run(params: dict, h: float, inputs) -> np.ndarray:
    tau, c = params.get("delay", 0.04), params.get("coupling_steps", 1)
    x0 = params.get("initial_output", 0.0)
    line = DelayLine(compensated_delay(tau, h, c), h, x0)
    return np.array([(x0, 0.0)] + [line.push_ramp(float(u)) for u in inputs])


# Whole steps, a fraction of a step, no line (d = 0), less than a step, no coupling.
CASES = [({}, 1e-3), ({"delay": 0.0123, "initial_output": 5.0}, 1e-3),
         ({"delay": 0.001}, 1e-3), ({"delay": 0.0015}, 1e-3),
         ({"delay": 0.0207, "coupling_steps": 0}, 2e-3), ({"delay": 0.3, "coupling_steps": 3},
                                                          0.01)]


@pytest.mark.parametrize(("params", "h"), CASES)
def test_the_native_delay_equals_the_python_line_bitwise(native_fmus, params, h):
    inputs = np.random.default_rng(3).normal(size=500) * 700.0
    native = _native_run(native_fmus["InputDelay"], params, h, inputs)
    np.testing.assert_array_equal(native, _core_run(params, h, inputs))
    assert np.any(native[:, 1] != 0.0) == (params.get("delay", 0.04)
                                           - params.get("coupling_steps", 1) * h >= h)


def test_the_native_delay_equals_the_python_fmu(native_fmus, fmus, tmp_path):
    h, params = 1e-3, {"delay": 0.0123, "initial_output": 2.0}
    inputs = np.random.default_rng(4).normal(size=60) * 300.0
    md = read_model_description(str(fmus["InputDelay"]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    py = instantiate_fmu(extract(str(fmus["InputDelay"]), unzipdir=str(tmp_path)), md,
                     fmi_type="CoSimulation")
    try:
        py.setupExperiment(startTime=0.0)
        py.enterInitializationMode()
        py.setReal([vr["delay"], vr["initial_output"]], [params["delay"], 2.0])
        py.exitInitializationMode()
        rows = [py.getReal([vr[n] for n in OUTPUTS])]
        for k, u in enumerate(inputs):
            py.setReal([vr["u"]], [float(u)])
            py.doStep(k * h, h)
            rows.append(py.getReal([vr[n] for n in OUTPUTS]))
    finally:
        py.terminate()
        py.freeInstance()
    np.testing.assert_array_equal(_native_run(native_fmus["InputDelay"], params, h, inputs),
                                  np.array(rows))


@pytest.mark.parametrize(("name", "value", "text"), [
    ("delay", -0.5, "Parameter delay = -0.5 is out of range: it must be a finite number >= 0 s."),
    ("delay", float("inf"), "Parameter delay = inf is out of range"),
    ("coupling_steps", -1, "Parameter coupling_steps = -1 is out of range: it must be an "
                           "integer >= 0."),
    ("initial_output", float("nan"), "Parameter initial_output = nan must be finite.")])
def test_bad_parameters_are_refused_naming_the_parameter(native_fmus, name, value, text):
    slave = NativeSlave(native_fmus["InputDelay"], "bad")
    try:
        assert slave.start({name: value}) == FMI_ERROR
        assert text in slave.errors()[-1]
    finally:
        slave.free()


def test_a_delay_shorter_than_the_coupling_is_refused_at_the_first_step(native_fmus):
    slave = NativeSlave(native_fmus["InputDelay"], "short")
    try:
        assert slave.start({"delay": 0.0005}) == FMI_OK
        assert slave.status("doStep", 0.0, 1e-3) == FMI_ERROR
        assert ("The delay 0.0005 s is shorter than the 1 communication step(s) of 0.001 s"
                in slave.errors()[-1])
        assert slave.get(OUTPUTS) == [0.0, 0.0]
    finally:
        slave.free()


def _drive(slave, k0, n, seed):
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(k0, k0 + n):
        slave.fmu.setReal([slave.vr["u"]], [float(rng.normal())])
        slave.fmu.doStep(k * 1e-3, 1e-3)
        rows.append(slave.get(OUTPUTS))
    return np.array(rows)


def test_the_state_round_trips_bitwise_and_a_cut_one_is_refused(native_fmus):
    path = native_fmus["InputDelay"]
    slave = NativeSlave(path, "a")
    other = NativeSlave(path, "b")
    unbuilt = NativeSlave(path, "c")
    try:
        assert slave.start({"delay": 0.0123}) == FMI_OK
        assert unbuilt.start({"delay": 0.0123}) == FMI_OK
        fresh = bytes(unbuilt.fmu.serializeFMUstate(unbuilt.fmu.getFMUstate()))
        _drive(slave, 0, 50, seed=1)
        data = bytes(slave.fmu.serializeFMUstate(slave.fmu.getFMUstate()))
        first = _drive(slave, 50, 80, seed=2)
        assert other.start({"delay": 0.0123}) == FMI_OK
        other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(data))
        np.testing.assert_array_equal(_drive(other, 50, 80, seed=2), first)
        # Back to before the first step: the line is built again at the next one.
        slave.fmu.setFMUstate(slave.fmu.deSerializeFMUstate(fresh))
        again = _drive(slave, 0, 50, seed=1)
        np.testing.assert_array_equal(again, _drive(unbuilt, 0, 50, seed=1))
        assert not again[:10].any() and again[10, 1] != 0.0  # d = 11.3 steps
        before = slave.get(OUTPUTS)
        assert slave.status("deSerializeFMUstate", data[:-8]) == FMI_ERROR
        assert slave.get(OUTPUTS) == before
    finally:
        for s in (slave, other, unbuilt):
            s.free()
