"""Input-delay buffer: unit tests and end to end through the plant FMU (checklist 23)."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.engine.delay import DelayBuffer
from cosim.engine.experiment import Experiment, ForceCommand
from cosim.engine.master import run
from cosim.errors import ConfigurationError
from cosim.roads import FlatRoad


def _delayed(buffer: DelayBuffer, signal) -> np.ndarray:
    return np.array([buffer.push(float(u)) for u in signal])


@pytest.mark.parametrize("steps", [0, 1, 7, 40])
def test_impulse_arrives_exactly_whole_steps_later(steps):
    h = 1e-3
    signal = np.zeros(100)
    signal[10] = 1.0
    out = _delayed(DelayBuffer(steps * h, h), signal)
    expected = np.zeros(100)
    expected[10 + steps] = 1.0
    assert np.array_equal(out, expected)


def test_history_before_zero_is_zero_force():
    out = _delayed(DelayBuffer(0.005, 0.001), np.full(10, 3.0))
    assert np.array_equal(out[:5], np.zeros(5))
    assert np.array_equal(out[5:], np.full(5, 3.0))


def test_fractional_delay_interpolates_linearly_within_the_stated_bound():
    """U(t - tau) of a smooth signal: error <= h^2 max|U''| / 8 (linear interpolation)."""
    h, tau, w = 1e-3, 0.0125 + 0.37e-3, 2 * np.pi * 3.0
    t = np.arange(2000) * h
    u = np.sin(w * t)
    out = _delayed(DelayBuffer(tau, h), u)
    exact = np.where(t - tau >= 0, np.sin(w * (t - tau)), 0.0)
    valid = t - tau >= h  # both interpolation samples lie in the signal's own history
    bound = h**2 * w**2 / 8
    assert np.max(np.abs(out[valid] - exact[valid])) <= bound
    # A linear signal is interpolated exactly.
    ramp = _delayed(DelayBuffer(2.5e-3, 1e-3), np.arange(20.0))
    np.testing.assert_allclose(ramp[3:], np.arange(20.0)[3:] - 2.5, rtol=0, atol=1e-12)


@pytest.mark.parametrize("delay,step", [(-0.01, 1e-3), (float("nan"), 1e-3), (0.01, 0.0),
                                        (0.01, -1e-3)])
def test_bad_delay_or_step_is_refused(delay, step):
    with pytest.raises(ConfigurationError):
        DelayBuffer(delay, step)


def test_push_ramp_gives_the_delayed_value_of_push_and_the_slope_over_the_next_step():
    """For d >= h the line holds u(t_k+1 - d) already: the slope of a linear signal is exact
    (whole and fractional delays); for d < h it is 0 (the force is held)."""
    h = 1e-3
    u = 3.0 + 250.0 * np.arange(60)  # 250 per step
    for delay in (1e-3, 2.5e-3, 0.04, 0.0403):
        plain, ramped = DelayBuffer(delay, h), DelayBuffer(delay, h)
        assert ramped.force_ramps
        pairs = [ramped.push_force(float(v)) for v in u]
        assert [p[0] for p in pairs] == [plain.push(float(v)) for v in u]  # bitwise
        settled = int(np.ceil(delay / h)) + 1  # both ends after the zero history
        np.testing.assert_allclose([p[1] for p in pairs[settled:]], 250.0 / h, rtol=1e-9)
    for delay, interpolation in ((0.0, "linear"), (0.4e-3, "linear"), (0.04, "hold")):
        buffer = DelayBuffer(delay, h, interpolation)
        assert not buffer.force_ramps
        assert all(buffer.push_force(float(v))[1] == 0.0 for v in u)
    with pytest.raises(ConfigurationError, match="linear, hold"):
        DelayBuffer(0.04, h, "cubic")


@pytest.mark.integration
@pytest.mark.parametrize("delay,interpolation", [(0.0, "linear"), (0.001, "hold"),
                                                 (0.04, "hold"), (0.001, "linear"),
                                                 (0.04, "linear")])
def test_force_impulse_reaches_the_plant_exactly_tau_later(plant_fmu, delay, interpolation):
    """An impulse in the command at t = 0.1 s appears in the force the plant receives at
    0.1 s + tau. Held over a step, it moves the body from the step after; as a line
    (tau >= h), the force is the delayed hat between the samples around it, rising over the
    step before (rate +1000 N/h) and falling over the step after, so the body departs from
    the unforced motion one step earlier."""
    h, t_imp = 1e-3, 0.1
    k_imp = round(t_imp / h)

    def impulse(t):  # a function of time: the master evaluates it a chunk at a time
        return np.where(np.abs(t - t_imp) < 0.5 * h, 1000.0, 0.0)

    experiment = Experiment(road=FlatRoad(), stop_time=0.3, step=h, delay=delay)
    forced = run(plant_fmu, experiment, controller=ForceCommand(impulse),
                 force_interpolation=interpolation)
    free = run(plant_fmu, experiment)
    assert forced.success and free.success
    k_arrive = k_imp + round(delay / h)
    received = forced["actuator_force_delayed"]
    assert np.flatnonzero(received).tolist() == [k_arrive]
    assert forced["actuator_force"][k_imp] == 1000.0
    rate = forced["actuator_force_delayed_rate"]
    linear = interpolation == "linear" and delay >= h
    if linear:
        assert np.flatnonzero(rate).tolist() == [k_arrive - 1, k_arrive]
        np.testing.assert_allclose(rate[[k_arrive - 1, k_arrive]], [1e6, -1e6], rtol=1e-12)
    else:
        assert not rate.any()
    first = k_arrive if linear else k_arrive + 1  # the first row the force has moved
    x1_f, x1_0 = forced["body_displacement"], free["body_displacement"]
    assert np.array_equal(x1_f[:first], x1_0[:first])
    assert x1_f[first] != x1_0[first]
