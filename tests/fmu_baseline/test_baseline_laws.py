"""The baseline laws on hand-worked states, and the rules behind the default gains."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fmu_baseline import BaselineConfigurationError, BaselineCore, BaselineParameters
from fmu_plant.quarter_car import QuarterCarParameters

#: A hand-worked state: stroke 1 cm, body up at 0.2 m/s, tire compressed by 3 mm less than
#: statically (deflection -3 mm), wheel down at 0.5 m/s.
STROKE, X2, DELTA, X4 = 0.01, 0.2, -0.003, -0.5


def _force(law: str, **params) -> tuple[float, float]:
    """(command, force before the limit) of one step of the core, predictor off, on the
    hand-worked state: x3 = 0.02 m, x1 = x3 + stroke, the tire force that deflection gives
    with the nominal tire at rest on its first sample (k_t delta + b_t x4)."""
    p = BaselineParameters(law=law, predictor=False, **params)
    core = BaselineCore(p, 1e-3)
    x3 = 0.02
    tire_force = 200000.0 * DELTA + 1000.0 * X4  # -600 N - 500 N
    core.step(x3 + STROKE, X2, x3, X4, tire_force)
    np.testing.assert_allclose(core.x_used, [STROKE, X2, DELTA, X4], rtol=1e-12, atol=1e-15)
    return core.U, core.U_unlimited


def test_skyhook_pushes_against_the_body_velocity():
    assert _force("skyhook", c_sky=4000.0) == pytest.approx((-800.0, -800.0), rel=1e-12)


def test_groundhook_pulls_the_wheel_against_its_velocity():
    # The wheel moves down (x4 < 0): the force on it, -U, must point up, so U < 0.
    assert _force("groundhook", c_ground=5000.0) == pytest.approx((-2500.0, -2500.0), rel=1e-12)


def test_hybrid_blends_the_two():
    # 0.25 * (-4000 * 0.2) + 0.75 * (5000 * -0.5) = -200 - 1875
    assert _force("hybrid", c_sky=4000.0, c_ground=5000.0, alpha=0.25) == pytest.approx(
        (-2075.0, -2075.0), rel=1e-12)


def test_lqr_is_minus_the_gain_times_the_relative_state():
    # -(1000 * 0.01 + 2000 * 0.2 + 3000 * -0.003 + 4000 * -0.5) = -(10 + 400 - 9 - 2000)
    force = _force("lqr", k_stroke=1000.0, k_body_velocity=2000.0, k_tire_deflection=3000.0,
                   k_wheel_velocity=4000.0)
    assert force == pytest.approx((1599.0, 1599.0), rel=1e-12)


def test_the_force_limit_clips_the_command_only():
    assert _force("skyhook", c_sky=4000.0, U_max=500.0) == pytest.approx((-500.0, -800.0))


def test_default_skyhook_and_groundhook_gains_leave_no_resonance_peak():
    """c = 2 zeta sqrt(k m), zeta = 1/sqrt(2): the body on its spring with the sky-hook
    damper alone, and the wheel on its two springs with the ground-hook damper alone, have
    a transmissibility k / (k - m w^2 + j w c) of at most 1 at every frequency, and a
    smaller gain would give a peak above 1."""
    car, d = QuarterCarParameters(), BaselineParameters()
    w = np.linspace(0.01, 500.0, 200001)
    for k, m, c in ((car.k_s, car.m_s, d.c_sky), (car.k_s + car.k_t, car.m_u, d.c_ground)):
        peak = np.abs(k / (k - m * w**2 + 1j * w * c)).max()
        lower = np.abs(k / (k - m * w**2 + 1j * w * 0.95 * c)).max()
        assert peak <= 1.0 + 1e-12 and lower > 1.0 + 1e-4
    assert d.c_sky == pytest.approx(math.sqrt(2 * 18000.0 * 600.0), rel=1e-15)


def test_the_nominal_model_is_the_papers_quarter_car():
    car, d = QuarterCarParameters(), BaselineParameters()
    assert d.model == (car.m_s, car.m_u, car.b_s, car.k_s, car.k_t, car.b_t)


@pytest.mark.parametrize("change,fragment", [
    ({"law": "bang-bang"}, "law = 'bang-bang' is unknown"),
    ({"c_sky": -1.0}, "c_sky = -1.0 is out of range"),
    ({"alpha": 1.5}, "alpha = 1.5 is out of range"),
    ({"k_stroke": math.nan}, "k_stroke = nan is out of range"),
    ({"m_u_nominal": 0.0}, "m_u_nominal = 0.0 is out of range"),
    ({"tau_nominal": -0.01}, "tau_nominal = -0.01 is out of range"),
    ({"U_max": 0.0}, "U_max = 0.0 is out of range"),
    ({"predictor": "yes"}, "predictor = 'yes' is invalid"),
    ({"b_t_nominal": "x"}, "b_t_nominal = 'x' is not a number"),
])
def test_every_bad_parameter_is_named(change, fragment):
    with pytest.raises(BaselineConfigurationError) as info:
        dataclasses.replace(BaselineParameters(), **change).check()
    assert fragment in str(info.value)


def test_all_problems_are_reported_at_once():
    params = BaselineParameters(c_sky=-1.0, c_ground=math.inf, alpha=-0.1)
    assert len(params.validate()) == 3
