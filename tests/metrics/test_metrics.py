"""Metrics of a result, against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.engine.results import SimulationResult
from cosim.metrics import iso2631
from cosim.metrics.accumulator import compute_metrics, settling_time


def _result(n=5001, h=1e-3, **signals):
    t = np.arange(n) * h
    base = {name: np.zeros(n) for name in ("body_displacement", "body_acceleration",
                                           "suspension_stroke", "tire_load_ratio",
                                           "actuator_force")}
    base.update({k: v(t) if callable(v) else v for k, v in signals.items()})
    return SimulationResult(time=t, signals=base, units={})


def test_rms_peak_and_limits():
    r = _result(body_displacement=lambda t: 0.02 * np.sin(2 * np.pi * 1.0 * t),
                suspension_stroke=lambda t: np.where(t > 4.0, 0.2, 0.01),
                tire_load_ratio=lambda t: np.where((t >= 1.0) & (t < 1.5), 1.2, 0.3),
                actuator_force=lambda t: np.full_like(t, -300.0))
    m = compute_metrics(r)
    assert m["body_displacement_rms"] == pytest.approx(0.02 / math.sqrt(2), rel=1e-3)
    assert m["body_displacement_peak"] == pytest.approx(0.02, rel=1e-6)
    assert m["tire_load_ratio_peak"] == pytest.approx(1.2)
    assert m["tire_load_ratio_time_over_1"] == pytest.approx(500 / 5001)
    assert m["pr2_satisfied"] is False
    assert m["suspension_stroke_peak"] == pytest.approx(0.2)
    assert m["pr3_satisfied"] is False
    assert m["actuator_force_rms"] == pytest.approx(300.0)
    assert m["actuator_force_peak"] == pytest.approx(300.0)


def test_weighted_acceleration_of_a_sine_uses_the_wk_gain():
    f, amp = 4.0, 1.5
    r = _result(n=40001, body_acceleration=lambda t: amp * np.sin(2 * np.pi * f * t))
    m = compute_metrics(r)
    gain = abs(iso2631.wk_frequency_response(f))
    # The filter's start-up transient is included; over 40 s it costs well under 1 %.
    assert m["body_acceleration_wk_rms"] == pytest.approx(amp / math.sqrt(2) * gain, rel=1e-2)
    assert m["body_acceleration_rms"] == pytest.approx(amp / math.sqrt(2), rel=1e-3)
    assert m["vdv"] > 0


def test_settling_time_of_an_exponential():
    t = np.arange(0, 5.001, 1e-3)
    x = 0.06 * np.exp(-t / 0.5)
    # |x| <= 2 % of x(0) from t = 0.5 ln 50 on.
    assert settling_time(t, x) == pytest.approx(0.5 * math.log(50), abs=1e-3)
    assert math.isnan(settling_time(t, 0.06 * np.cos(t)))
    assert math.isnan(settling_time(t, np.zeros_like(t)))


def test_coarse_step_leaves_iso_metrics_undefined():
    r = _result(n=101, h=0.01, body_acceleration=lambda t: np.sin(t))
    m = compute_metrics(r)
    assert math.isnan(m["body_acceleration_wk_rms"]) and math.isnan(m["vdv"])


def test_metric_names_list_what_the_accumulator_returns():
    from cosim.metrics.accumulator import METRIC_NAMES

    assert tuple(compute_metrics(_result())) == METRIC_NAMES


def test_metric_units_are_those_of_the_documented_table():
    """METRIC_UNITS (the axis labels of sweeps) and the table of the module docstring agree."""
    from cosim.metrics import accumulator
    from cosim.metrics.accumulator import METRIC_NAMES, METRIC_UNITS, metric_label

    table = {}
    doc = accumulator.__doc__.splitlines()
    rules = [i for i, line in enumerate(doc) if line.startswith("=====")]
    for line in doc[rules[0]:rules[-1]]:  # the table, between its first and last rule
        if line.startswith("``") and line.count("``") == 2:
            name, rest = line[2:].split("``", 1)
            table[name] = rest.split()[0]
    assert len(table) >= 17
    numeric = {n: u for n, u in table.items() if u not in ("bool",)}
    assert {n: METRIC_UNITS[n] for n in numeric} == numeric
    assert set(METRIC_UNITS) <= set(METRIC_NAMES)
    assert metric_label("vdv") == "vdv [m/s^1.75]"
    assert metric_label("pr2_satisfied") == "pr2_satisfied"


@pytest.mark.parametrize("signal,low,high,stable", [
    (lambda t: 0.06 * np.exp(-0.5 * t) * np.cos(2 * np.pi * 1.2 * t), -0.55, -0.45, True),
    (lambda t: 0.06 * np.exp(0.35 * t) * np.cos(2 * np.pi * 6.0 * t), 0.33, 0.37, False),
    (lambda t: 0.01 * np.cos(2 * np.pi * 1.3 * t) * (1 + 0.2 * np.sin(2 * np.pi * 0.37 * t)),
     -0.12, 0.12, True),
    (lambda t: np.zeros_like(t), -1e-9, 1e-9, True),
    (lambda t: 1e-300 * np.cos(2 * np.pi * t), -1e-9, 1e-9, True),  # round-off reads as flat
])
def test_growth_rate_of_the_displacement_envelope(signal, low, high, stable):
    """The rate is the slope of ln(peak |stroke|), high-passed, per 0.5 s window over the
    second half; the high-pass leaves the rate of an oscillation as it is."""
    m = compute_metrics(_result(n=10001, suspension_stroke=signal))
    assert low <= m["suspension_stroke_growth_rate"] <= high
    assert m["stable"] is stable


def test_following_the_road_slowly_is_not_growth():
    """A slow drift of the stroke (0.01 t² m: the body riding the road's elevation) reads
    as flat; without the high-pass its slope of ln would be 2/t, about +0.27 1/s."""
    m = compute_metrics(_result(n=10001, suspension_stroke=lambda t: 0.01 * t * t))
    assert m["suspension_stroke_growth_rate"] < 0.1 and m["stable"] is True


def test_growth_rate_needs_four_windows_and_a_non_finite_run_grows():
    short = compute_metrics(_result(n=3001, suspension_stroke=lambda t: np.exp(t)))
    assert math.isnan(short["suspension_stroke_growth_rate"]) and short["stable"] is True
    x = np.zeros(10001)
    x[-10:] = np.nan
    m = compute_metrics(_result(n=10001, suspension_stroke=x))
    assert m["suspension_stroke_growth_rate"] == math.inf and m["stable"] is False


def test_a_diverged_run_is_not_stable():
    from cosim.engine.results import SimulationResult

    r = _result(n=10001)
    r = SimulationResult(time=r.time, signals=r.signals, units={}, diverged=True,
                         diverged_time=9.0)
    assert compute_metrics(r)["stable"] is False
