"""The pieces fmu_common gives every FMU package: the error hierarchy, the quarter-car
constants, and the delay line's split append/read."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fmu_baseline import BaselineConfigurationError, BaselineParameters, BaselineStepError
from fmu_common.delay_line import DelayConfigurationError, DelayLine
from fmu_common.errors import DivergenceError, ParameterError, StepError
from fmu_controller import (
    ControllerConfigurationError,
    ControllerDivergenceError,
    ControllerParameters,
    ControllerStepError,
)
from fmu_plant.quarter_car import PlantConfigurationError, QuarterCar, QuarterCarParameters
from fmu_road.road_profile import RoadConfigurationError


def test_a_parameter_error_lists_every_problem_after_its_subject():
    err = ControllerConfigurationError(["K = -1 is out of range.", "kappa = 0 is out of range."])
    assert err.problems == ["K = -1 is out of range.", "kappa = 0 is out of range."]
    assert str(err) == ("The controller configuration has 2 problems: K = -1 is out of range. "
                        "kappa = 0 is out of range.")
    assert str(PlantConfigurationError(["m_s = 0.0 is outside (0, inf)."])) == (
        "The quarter-car configuration has 1 problem: m_s = 0.0 is outside (0, inf).")
    # Without a subject the message is the problems; one string is one problem.
    assert str(DelayConfigurationError("The delay is negative.")) == "The delay is negative."
    assert DelayConfigurationError("The delay is negative.").problems == ["The delay is negative."]
    with pytest.raises(ValueError, match="at least one problem"):
        ParameterError([])


@pytest.mark.parametrize("cls", [ControllerConfigurationError, BaselineConfigurationError,
                                 PlantConfigurationError, RoadConfigurationError,
                                 DelayConfigurationError])
def test_every_packages_parameter_error_is_the_shared_one(cls):
    assert issubclass(cls, ParameterError) and issubclass(cls, ValueError)


def test_the_step_and_divergence_errors_are_the_shared_ones():
    assert issubclass(ControllerStepError, StepError) and issubclass(BaselineStepError, StepError)
    assert issubclass(ControllerDivergenceError, DivergenceError)
    assert issubclass(DivergenceError, ArithmeticError) and issubclass(StepError, ValueError)


def test_the_plant_refuses_bad_parameters_with_every_problem():
    with pytest.raises(PlantConfigurationError) as info:
        QuarterCar(QuarterCarParameters(m_s=0.0, k_t=-1.0))
    assert len(info.value.problems) == 2


def test_plant_and_nominal_models_are_the_papers_quarter_car():
    """Section IV of the paper: m_s = 600 kg, m_u = 60 kg, b_s = 2500 N.s/m, k_s = 18000 N/m,
    k_t = 200000 N/m, b_t = 1000 N.s/m."""
    paper = (600.0, 60.0, 2500.0, 18000.0, 200000.0, 1000.0)
    plant = QuarterCarParameters()
    assert (plant.m_s, plant.m_u, plant.b_s, plant.k_s, plant.k_t, plant.b_t) == paper
    assert BaselineParameters().model == paper
    assert ControllerParameters().m_s_nominal == paper[0]


def test_the_quarter_car_snapshot_continues_bitwise():
    car, other = QuarterCar(), QuarterCar(QuarterCarParameters(x1_0=0.0))
    car.force, car.road_velocity = 150.0, 0.02
    for _ in range(5):
        car.advance(1e-3)
    other.restore(json.loads(json.dumps(car.snapshot())))
    for c in (car, other):
        c.advance(1e-3)
    assert car.snapshot() == other.snapshot()


@settings(max_examples=60, deadline=None)
@given(delay_steps=st.floats(0.0, 6.0), samples=st.lists(st.floats(-1e3, 1e3), max_size=20))
def test_append_then_delayed_is_bitwise_push(delay_steps, samples):
    h = 1e-3
    pushed, split = DelayLine(delay_steps * h, h, 0.0), DelayLine(delay_steps * h, h, 0.0)
    for value in samples:
        split.append(value)
        assert split.delayed() == pushed.push(value)
    assert split.snapshot() == pushed.snapshot()
