"""The BaselineController FMU in the closed loop of the project's master."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from support.driver import FATAL, Driver

from cosim.engine.delay import DelayBuffer
from cosim.engine.experiment import ControllerFMU, Experiment
from cosim.engine.master import run
from cosim.errors import ConfigurationError
from cosim.roads import BumpRoad, FlatRoad, make_road
from fmu_baseline import BaselineCore, BaselineParameters
from fmu_plant.quarter_car import OUTPUT_NAMES, QuarterCar, QuarterCarParameters

pytestmark = pytest.mark.integration

H = 1e-3
I_X1, I_X2, I_X3, I_X4, I_F = (OUTPUT_NAMES.index(n) for n in (
    "body_displacement", "body_velocity", "wheel_displacement", "wheel_velocity", "tire_force"))


@pytest.fixture(scope="module")
def baseline_fmu(fmus):
    return fmus["BaselineController"]


def plain_loop(experiment: Experiment, params: BaselineParameters) -> dict:
    """The master's loop written out on the cores: plant outputs y(t_k), U(t_k) through the
    delay buffer to the plant (the delayed force and its slope over the step), the plant's
    x1, x2, x3, x4 and tire force to the controller, both stepped."""
    n, h = experiment.check(), experiment.step
    buffer = DelayBuffer(experiment.delay, h)
    # As the master does: the predictor told whether the force ramps.
    params = dataclasses.replace(params, force_ramps=buffer.force_ramps)
    car, core = QuarterCar(QuarterCarParameters()), BaselineCore(params, h)
    z = np.asarray(experiment.road.height(np.arange(n + 1) * h), dtype=float)
    car.road_height, car.road_velocity = z[0], (z[1] - z[0]) / h
    y, command, rows = car.output_values(), 0.0, []
    for k in range(n + 1):
        delayed, rate = buffer.push_force(command)
        rows.append((*y, command, delayed))
        if k == n:
            break
        car.force, car.force_rate = delayed, rate
        car.road_height, car.road_velocity = z[k], (z[k + 1] - z[k]) / h
        car.advance(h)
        command = core.step(y[I_X1], y[I_X2], y[I_X3], y[I_X4], y[I_F], h)
        y = car.output_values()
    rows = np.array(rows)
    return {name: rows[:, i] for i, name in enumerate(
        [*OUTPUT_NAMES, "actuator_force", "actuator_force_delayed"])}


@pytest.mark.parametrize("params,delay", [
    ({"law": "skyhook", "predictor": False}, 0.04),
    ({"law": "hybrid", "predictor": False, "U_max": 300.0}, 0.04),
    ({"law": "lqr", "predictor": True}, 0.04),
    ({"law": "lqr", "predictor": True}, 0.0375),  # a fractional delay
    ({"law": "lqr", "predictor": False}, 0.04),
])
def test_fmu_loop_equals_the_plain_python_loop_of_the_cores(plant_fmu, baseline_fmu, params,
                                                            delay):
    experiment = Experiment(road=make_road("bumpy-random", duration=1.0), stop_time=1.0,
                            step=H, delay=delay)
    values = {**params, "tau_nominal": delay}
    fmu = run(plant_fmu, experiment, controller=ControllerFMU(baseline_fmu, values))
    plain = plain_loop(experiment, BaselineParameters(**{
        **values, "U_max": values.get("U_max", math.inf)}))
    assert fmu.success and not fmu.diverged, fmu.message
    assert np.abs(plain["actuator_force"]).max() > 10.0
    for name in ("body_displacement", "body_acceleration", "tire_force", "actuator_force",
                 "actuator_force_delayed"):
        np.testing.assert_allclose(fmu[name], plain[name], rtol=1e-13, atol=1e-12, err_msg=name)


def test_the_fmu_predicts_the_state_the_plant_reaches(plant_fmu, baseline_fmu):
    """Linear plant (k_sn = 0), flat road, from x1(0) = 5 cm: the state the FMU's law
    acted on at t_k is the plant's state at t_k + 40 ms, where the force's ramp towards
    U(t_k+1) starts (the master sets force_ramps; to the RK4 error of the plant)."""
    experiment = Experiment(road=FlatRoad(), stop_time=1.0, step=H, delay=0.04)
    result = run(plant_fmu, experiment, controller=ControllerFMU(baseline_fmu, {}),
                 plant_parameters={"k_sn": 0.0, "x1_0": 0.05})
    assert result.success
    actual = np.column_stack([result["suspension_stroke"], result["body_velocity"],
                              result["wheel_displacement"], result["wheel_velocity"]])
    predicted = np.column_stack([result[f"predicted_{n}"] for n in (
        "suspension_stroke", "body_velocity", "tire_deflection", "wheel_velocity")])
    error = np.abs(predicted[:-41] - actual[40:-1]).max(axis=0) / np.abs(actual).max(axis=0)
    assert error.max() < 1e-6
    np.testing.assert_allclose(result["tire_deflection"][:-1], result["wheel_displacement"][:-1],
                               atol=1e-15)  # flat road: the deflection is x3


def test_the_controller_inputs_come_first_in_the_plants_order(plant_fmu, baseline_fmu):
    result = run(plant_fmu, Experiment(road=BumpRoad(), stop_time=0.01),
                 controller=ControllerFMU(baseline_fmu, {}))
    assert list(result.signals)[:8] == ["body_displacement", "body_velocity",
                                        "wheel_displacement", "wheel_velocity", "tire_force",
                                        "body_acceleration", "suspension_stroke",
                                        "tire_load_ratio"]


def test_a_controller_input_without_a_plant_output_of_its_name_is_refused(plant_fmu, fmus):
    with pytest.raises(ConfigurationError, match="the plant has no output 'u' .a sensor."):
        run(plant_fmu, Experiment(road=BumpRoad(), stop_time=0.01),
            controller=ControllerFMU(fmus["InputDelay"], {}))


@pytest.mark.parametrize("name,value,fragment", [
    ("law", "bang-bang", "law = 'bang-bang' is unknown"),
    ("c_sky", -1.0, "c_sky = -1.0 is out of range"),
    ("alpha", 2.0, "alpha = 2.0 is out of range"),
    ("k_t_nominal", 0.0, "k_t_nominal = 0.0 is out of range"),
    ("U_max", -5.0, "U_max = -5.0 is out of range"),
])
def test_bad_parameters_are_refused_at_initialisation(plant_fmu, baseline_fmu, name, value,
                                                      fragment):
    result = run(plant_fmu, Experiment(road=BumpRoad(), stop_time=0.01),
                 controller=ControllerFMU(baseline_fmu, {name: value}))
    assert not result.success
    assert "exitInitializationMode" in result.message and fragment in result.message


@pytest.fixture(scope="module")
def driver(baseline_fmu, tmp_path_factory):
    return Driver(baseline_fmu, tmp_path_factory.mktemp("baseline_unzipped"))


def _drive(driver, fmu, k0, n):
    vr_in = [driver.vr[name] for name in ("body_displacement", "body_velocity",
                                          "wheel_displacement", "wheel_velocity", "tire_force")]
    out = []
    for k in range(k0, k0 + n):
        fmu.setReal(vr_in, [0.03 * math.sin(0.01 * k), 0.2 * math.cos(0.02 * k),
                            0.01 * math.cos(0.03 * k), -0.4 * math.sin(0.05 * k),
                            300.0 * math.sin(0.07 * k)])
        fmu.doStep(k * H, H)
        out.append(fmu.getReal(driver.outputs))
    return out


def test_get_set_and_serialized_state_continue_bitwise(driver):
    fmu = driver.new()
    _drive(driver, fmu, 0, 60)
    state = fmu.getFMUstate()
    data = fmu.serializeFMUstate(state)
    first = _drive(driver, fmu, 60, 50)
    fmu.setFMUstate(state)
    assert _drive(driver, fmu, 60, 50) == first
    other = driver.new("other")
    other.setFMUstate(other.deSerializeFMUstate(data))
    assert _drive(driver, other, 60, 50) == first
    for f in (fmu, other):
        f.terminate()
        f.freeInstance()


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_non_finite_input_is_discarded_and_the_force_held(driver, bad):
    from fmpy.fmi1 import FMICallException

    fmu = driver.new()
    held = _drive(driver, fmu, 0, 20)[-1]
    fmu.setReal([driver.vr["tire_force"]], [bad])
    with pytest.raises(FMICallException) as info:
        fmu.doStep(20 * H, H)
    assert info.value.status == 2  # fmi2Discard
    assert fmu.getReal(driver.outputs) == held
    fmu.freeInstance()


def test_another_step_size_is_refused(driver):
    from fmpy.fmi1 import FMICallException

    fmu = driver.new()
    _drive(driver, fmu, 0, 3)
    with pytest.raises(FMICallException) as info:
        fmu.doStep(3 * H, 2 * H)
    assert info.value.status == FATAL
