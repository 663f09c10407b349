"""Accuracy of the closed loop in the communication step h (the co-simulation through the
master, both FMUs): second order with the defaults (the delayed force as a line over each
step, ``integrator = "ab2"``), first order with the scheme of before (a held force,
``integrator = "euler"``); at 1 ms every headline metric of the bump/ft case within 1 % of
the h -> 0 limit; stable at the delays the first-order scheme tolerated.

Run with ``-s`` to see the numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.engine.controllers import SCALAR_DIAGNOSTICS, make_controller
from cosim.engine.experiment import Experiment
from cosim.engine.master import run
from cosim.engine.point import RunPoint, run_point
from cosim.roads import BumpRoad
from cosim.study.sampling import HEADLINE

pytestmark = pytest.mark.integration

SIGNALS = ("body_displacement", "body_acceleration", "actuator_force")
FIRST_ORDER = {"parameters": {"integrator": "euler"}, "force_interpolation": "hold"}


def _bump_ft(fmus, step, stop_time, parameters=None, force_interpolation="linear"):
    controller = make_controller("ft", fmus["SuspensionController"], 0.04, parameters)
    result = run(fmus["QuarterCarPlant"], Experiment(road=BumpRoad(), stop_time=stop_time,
                                                    step=step, delay=0.04),
                 controller=controller, controller_outputs=[],
                 force_interpolation=force_interpolation)
    assert result.success and not result.diverged, result.message
    return result


#: The start-up of the loop: within it the steps of 2 ms do not resolve the controller's
#: fastest transient (the kappa = 1 ms filters and the first, largest, rate of U).
START_UP = 0.05


def _errors(fmus, steps, fine, stop_time, after=0.0, **scheme):
    """max |y_h - y_fine| / max |y_fine| from ``after`` on, on the grid of the coarsest step,
    per signal and step."""
    reference = _bump_ft(fmus, fine, stop_time, **scheme)
    grid = steps[0]
    out = {}
    for h in steps:
        result = _bump_ft(fmus, h, stop_time, **scheme)
        mine, theirs = round(grid / h), round(grid / fine)
        late = result.time[::mine] >= after - 1e-12
        out[h] = {s: np.max(np.abs(result[s][::mine] - reference[s][::theirs])[late])
                  / np.max(np.abs(reference[s])) for s in SIGNALS}
    return out


def _report(label, errors):
    steps = list(errors)
    for s in SIGNALS:
        ratios = [errors[a][s] / errors[b][s] for a, b in zip(steps, steps[1:])]
        print(f"{label} {s}: errors " + ", ".join(f"{errors[h][s]:.3g}" for h in steps)
              + " (h = " + ", ".join(f"{h * 1e3:g}" for h in steps) + " ms); ratios per "
              "halving " + ", ".join(f"{r:.2f}" for r in ratios))
    return {s: [errors[a][s] / errors[b][s] for a, b in zip(steps, steps[1:])] for s in SIGNALS}


def _expected_ratios(steps, fine, order):
    """The ratios an error c h^order gives, measured against a run at ``fine``."""
    e = [h ** order - fine ** order for h in steps]
    return [a / b for a, b in zip(e, e[1:])]


@pytest.mark.parametrize("order", [2, 1])
def test_the_closed_loop_converges_at_the_order_of_its_scheme(fmus, order):
    """Bump, ft, tau = 40 ms, 3 s: errors at h = 2, 1, 0.5 ms against a 0.125 ms run fall
    by about 4 per halving of h for x1, dx2/dt and U with the defaults (second order), and
    by about 2 with the first-order scheme. After the first 50 ms the ratios are those
    of a pure c h^p error measured against the 0.125 ms run (4.05, 4.2 for p = 2; 2.14,
    2.33 for p = 1) within 10 %; over the whole run the start-up, not resolved at 2 ms,
    gives the first halving a larger ratio (measured 5.2 for dx2/dt and U)."""
    steps, fine = (2e-3, 1e-3, 5e-4), 1.25e-4
    scheme = {} if order == 2 else FIRST_ORDER
    label = "second order" if order == 2 else "first order"
    whole = _report(f"\n{label}, whole run:", _errors(fmus, steps, fine, 3.0, **scheme))
    late = _report(f"{label}, after {START_UP * 1e3:g} ms:",
                   _errors(fmus, steps, fine, 3.0, after=START_UP, **scheme))
    expected = _expected_ratios(steps, fine, order)
    for s in SIGNALS:
        np.testing.assert_allclose(late[s], expected, rtol=0.1, err_msg=s)
        low, high = (3.2, 5.5) if order == 2 else (1.6, 2.6)
        assert all(low < q < high for q in whole[s]), (s, whole[s])


def test_headline_metrics_at_1_ms_are_within_1_percent_of_the_limit(fmus):
    """Bump, ft, tau = 40 ms, 10 s. The h -> 0 limit of each metric by Richardson
    extrapolation (second order) of the 0.25 and 0.125 ms runs; at 1 ms every headline
    metric is within 1 % of it (the first-order scheme is not: its body-acceleration RMS is
    about 6 % high)."""
    metrics = {h: _bump_ft(fmus, h, 10.0).metrics for h in (1e-3, 5e-4, 2.5e-4, 1.25e-4)}
    first = _bump_ft(fmus, 1e-3, 10.0, **FIRST_ORDER).metrics
    print()
    worst_first = 0.0
    for name in HEADLINE:
        limit = (4.0 * metrics[1.25e-4][name] - metrics[2.5e-4][name]) / 3.0
        deviation = {h: m[name] / limit - 1.0 for h, m in metrics.items()}
        worst_first = max(worst_first, abs(first[name] / limit - 1.0))
        print(f"{name}: limit {limit:.6g}; deviation at h = 1, 0.5, 0.25, 0.125 ms "
              + ", ".join(f"{100 * d:+.3f} %" for d in deviation.values())
              + f"; first-order scheme at 1 ms {100 * (first[name] / limit - 1.0):+.3f} %")
        assert abs(deviation[1e-3]) < 0.01, name
    assert worst_first > 0.05


@pytest.mark.parametrize("controller,delay", [("ft", 0.0525), ("nocomp", 0.0125)])
def test_stable_at_the_delays_the_first_order_scheme_tolerated(fmus, controller, delay):
    """The reproduction's robustness study (road b, Gamma = 80, L = 0.06, 10 s): the
    first-order scheme was stable up to 52.5 ms compensated and 12.5 ms uncompensated."""
    point = RunPoint(road="rough-lane", controller=controller, delay=delay, stop_time=10.0,
                     parameters=(("Gamma", 80.0), ("L", 0.06)))
    result = run_point(point, fmus, controller_outputs=SCALAR_DIAGNOSTICS[:1])
    print(f"\n{controller} at {delay * 1e3:g} ms: x1 RMS "
          f"{result.metrics['body_displacement_rms']:.4g} m, diverged "
          f"{result.metrics['diverged']}")
    assert result.success and not result.diverged
    assert math.isfinite(result.metrics["body_displacement_rms"])
