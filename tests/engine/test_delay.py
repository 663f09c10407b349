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


@pytest.mark.integration
@pytest.mark.parametrize("delay", [0.0, 0.001, 0.04])
def test_force_impulse_reaches_the_plant_exactly_tau_later(plant_fmu, delay):
    """An impulse in the command at t = 0.1 s appears in the force the plant receives at
    0.1 s + tau, and the plant's motion departs from the unforced one exactly then."""
    h, t_imp = 1e-3, 0.1
    k_imp = round(t_imp / h)

    def impulse(t):  # a function of time: the master evaluates it a chunk at a time
        return np.where(np.abs(t - t_imp) < 0.5 * h, 1000.0, 0.0)

    experiment = Experiment(road=FlatRoad(), stop_time=0.3, step=h, delay=delay)
    forced = run(plant_fmu, experiment, controller=ForceCommand(impulse))
    free = run(plant_fmu, experiment)
    assert forced.success and free.success
    k_arrive = k_imp + round(delay / h)
    received = forced["actuator_force_delayed"]
    assert np.flatnonzero(received).tolist() == [k_arrive]
    assert forced["actuator_force"][k_imp] == 1000.0
    x1_f, x1_0 = forced["body_displacement"], free["body_displacement"]
    # The force applied over [t_a, t_a + h) first moves the body at t_a + h.
    assert np.array_equal(x1_f[: k_arrive + 1], x1_0[: k_arrive + 1])
    assert x1_f[k_arrive + 1] != x1_0[k_arrive + 1]
