"""The native QuarterCarPlant against the Python core, and its refusals the FMI way.

Back to back: the C core mirrors fmu_plant/quarter_car.py operation for operation, and with
-std=c99 (no fused multiply-adds) on one machine the two agree bitwise. The comparison still
allows 1e-12 of each signal's peak (and 1e-300 absolute): another compiler, or a target with
FMA contraction, rounds differently in the last bits, which RK4 over a few thousand steps
does not amplify beyond that.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support.native_fmi import NativeSlave

from fmu_plant.quarter_car import OUTPUT_NAMES, QuarterCar, QuarterCarParameters

pytestmark = pytest.mark.integration

INPUTS = ("actuator_force", "actuator_force_rate", "road_height", "road_velocity")
#: Relative tolerance on each output, of that output's peak over the run (module docstring).
RTOL_OF_PEAK = 1e-12
FMI_OK, FMI_DISCARD, FMI_ERROR = 0, 2, 3


@pytest.fixture
def plant(native_fmus):
    slave = NativeSlave(native_fmus["QuarterCarPlant"], "plant")
    yield slave
    slave.free()


def _random_inputs(rng, n):
    return rng.normal(size=(n, 4)) * [800.0, 2e4, 0.03, 0.6]


def _back_to_back(path, params: dict, h: float, n: int, seed: int):
    rng = np.random.default_rng(seed)
    slave = NativeSlave(path, "b2b")
    try:
        assert slave.start(params) == FMI_OK, slave.errors()
        core = QuarterCar(QuarterCarParameters(**params))
        in_vr, out_vr = [slave.vr[n] for n in INPUTS], [slave.vr[n] for n in OUTPUT_NAMES]
        native, python = [slave.fmu.getReal(out_vr)], [core.output_values()]
        for k, u in enumerate(_random_inputs(rng, n)):
            slave.fmu.setReal(in_vr, list(u))
            slave.fmu.doStep(k * h, h)
            native.append(slave.fmu.getReal(out_vr))
            core.force, core.force_rate, core.road_height, core.road_velocity = u
            core.advance(h)
            python.append(core.output_values())
    finally:
        slave.free()
    return np.array(native), np.array(python)


def _assert_close_to_peak(native, python):
    peak = np.max(np.abs(python), axis=0)
    for j, name in enumerate(OUTPUT_NAMES):
        err = np.max(np.abs(native[:, j] - python[:, j]))
        assert err <= RTOL_OF_PEAK * peak[j] + 1e-300, (name, err, peak[j])


def test_the_native_plant_equals_the_python_core_at_every_step(native_fmus):
    native, python = _back_to_back(native_fmus["QuarterCarPlant"], {}, 1e-3, 3000, seed=1)
    _assert_close_to_peak(native, python)


_POSITIVE = st.floats(1e-2, 1e6)
_PARAMS = st.fixed_dictionaries({
    "m_s": st.floats(50.0, 2000.0), "m_u": st.floats(5.0, 200.0),
    "b_s": st.floats(0.0, 1e4), "k_s": st.floats(1e3, 1e5), "k_sn": st.floats(0.0, 1e6),
    "k_t": st.floats(1e4, 1e6), "b_t": st.floats(0.0, 5e3),
    "x1_0": st.floats(-0.1, 0.1), "x3_0": st.floats(-0.05, 0.05),
    "max_internal_step": st.sampled_from([1e-4, 3e-4, 1e-3, 2e-3]),
    "gravity": st.floats(1.0, 20.0),
})


@settings(max_examples=15, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(params=_PARAMS, h=st.sampled_from([5e-4, 1e-3, 2.5e-3]), seed=st.integers(0, 2**16))
def test_under_parameters_drawn_inside_their_ranges(native_fmus, params, h, seed):
    native, python = _back_to_back(native_fmus["QuarterCarPlant"], params, h, 200, seed)
    _assert_close_to_peak(native, python)


def test_a_bad_parameter_is_fmi2error_at_exit_init_with_one_message(plant):
    assert plant.start({"m_s": -600.0, "k_t": math.nan}) == FMI_ERROR
    assert len(plant.errors()) == 1
    text = plant.errors()[0]
    assert "m_s = -600.0 is outside the allowed range (0, inf)" in text
    assert "k_t = nan is not a finite number" in text
    assert plant.status("doStep", 0.0, 1e-3) == FMI_ERROR  # refused: never initialised
    assert plant.status("reset") == FMI_OK  # and usable again after a reset
    assert plant.start() == FMI_OK


def test_illegal_call_sequences_are_fmi2error(plant):
    assert plant.status("doStep", 0.0, 1e-3) == FMI_ERROR
    assert "fmi2DoStep must not be called in phase instantiated" in plant.errors()[-1]
    assert plant.status("exitInitializationMode") == FMI_ERROR
    assert plant.start() == FMI_OK
    assert plant.status("doStep", 0.0, 0.0) == FMI_ERROR
    assert plant.status("doStep", 0.5, 1e-3) == FMI_ERROR  # not the expected point
    assert plant.status("setReal", [plant.vr["m_s"]], [1.0]) == FMI_ERROR  # fixed parameter
    assert plant.status("setReal", [plant.vr["tire_force"]], [1.0]) == FMI_ERROR  # output
    assert plant.status("setReal", [999], [1.0]) == FMI_ERROR  # no such variable
    assert plant.status("getInteger", [plant.vr["m_s"]]) == FMI_ERROR  # a Real
    assert plant.status("doStep", 0.0, 1e-3) == FMI_OK
    assert plant.status("terminate") == FMI_OK
    assert plant.status("terminate") == FMI_ERROR


def test_a_non_finite_input_is_discarded_with_the_outputs_held(plant):
    assert plant.start() == FMI_OK
    for k in range(20):
        plant.fmu.doStep(k * 1e-3, 1e-3)
    held = plant.get(OUTPUT_NAMES)
    for bad in (math.nan, math.inf, -math.inf):
        plant.set("road_height", bad)
        assert plant.status("doStep", 20e-3, 1e-3) == FMI_DISCARD
        assert plant.get(OUTPUT_NAMES) == held
        assert "non-finite input (road_height = " in plant.errors()[-1]
        assert plant.status("doStep", 20e-3, 1e-3) == FMI_ERROR  # stepFailed: no more steps
        plant.fmu.reset()
        assert plant.start() == FMI_OK
        for k in range(20):
            plant.fmu.doStep(k * 1e-3, 1e-3)
        assert plant.get(OUTPUT_NAMES) == held


@pytest.mark.parametrize("callbacks", ["no-logger", "null"])
def test_no_logger_or_no_callbacks_never_crash(native_fmus, callbacks):
    slave = NativeSlave(native_fmus["QuarterCarPlant"], "quiet", callbacks=callbacks)
    try:
        assert slave.start({"m_s": -1.0}) == FMI_ERROR
        assert slave.status("doStep", 0.0, 1e-3) == FMI_ERROR
        assert slave.status("reset") == FMI_OK and slave.start() == FMI_OK
        slave.set("actuator_force", math.nan)
        assert slave.status("doStep", 0.0, 1e-3) == FMI_DISCARD
    finally:
        slave.free()


def test_a_message_with_printf_directives_reaches_the_host_intact(plant):
    assert plant.start({"gravity": -1.0}) == FMI_ERROR
    plant.fmu.reset()
    plant.fmu.enterInitializationMode()
    assert plant.status("setString", [plant.vr["m_s"]], ["%s%n%x"]) == FMI_ERROR
    assert "is a Real, not a String" in plant.errors()[-1]
