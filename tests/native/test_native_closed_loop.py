"""The closed loop through the project's master with the native plant and controller equals
the loop with the Python flavour (issue 21, item 7).

Tolerance: 1e-9 of each signal's peak over the run. The plant is bitwise the Python core;
the controller core differs in the last bits (exp, the eigen solver, summation order of the
FLS), and the loop measured here stays within about 1e-15 of each peak over 2 s of every
road; 1e-9 leaves room for other machines without hiding a wrong equation (which shows at
1e-3 or more within a few steps).

lambda_min(H) gets an absolute tolerance instead: with the paper's FLS the regressor is not
persistently exciting, H is singular to working precision and its smallest eigenvalue is
round-off, about 1e-17 s, where two correct solvers agree in no digit. 1e-12 s is far below
any level at which the PE monitor (Remark 5) reports excitation.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.engine.controllers import SCALAR_DIAGNOSTICS
from cosim.engine.point import RunPoint, run_point

pytestmark = pytest.mark.integration

RTOL_OF_PEAK = 1e-9
LAMBDA_MIN_ATOL = 1e-12  # [s]
STOP = 1.0


@pytest.fixture(scope="module")
def flavours(fmus, native_fmus):
    return fmus, {**fmus, **native_fmus}


def _compare(python, native):
    assert python.success and native.success, native.message
    np.testing.assert_array_equal(python.time, native.time)
    assert python.signals.keys() == native.signals.keys()
    for name, x in python.signals.items():
        x, y = np.asarray(x), np.asarray(native.signals[name])
        np.testing.assert_array_equal(np.isnan(x), np.isnan(y), err_msg=name)
        if np.all(np.isnan(x)):
            continue
        err = np.nanmax(np.abs(x - y))
        bound = LAMBDA_MIN_ATOL if name == "lambda_min_H" else RTOL_OF_PEAK * np.nanmax(np.abs(x))
        assert err <= bound, (name, err, bound)


@pytest.mark.parametrize("road", ["bump", "rough-lane", "iso8608-C", "belgian-block"])
@pytest.mark.parametrize("delay", [0.0, 0.01, 0.04, 0.0405])
def test_the_ft_loop_on_each_road_and_delay(flavours, road, delay):
    point = RunPoint(road=road, delay=delay, stop_time=STOP, past_end="hold")
    python, native = (run_point(point, f, controller_outputs=SCALAR_DIAGNOSTICS)
                      for f in flavours)
    _compare(python, native)


@pytest.mark.parametrize("law", ["emod", "sigma", "gradient", "frozen", "nocomp"])
def test_every_law_on_the_rough_lane_at_40_ms(flavours, law):
    point = RunPoint(road="rough-lane", controller=law, delay=0.04, stop_time=STOP)
    python, native = (run_point(point, f, controller_outputs=SCALAR_DIAGNOSTICS)
                      for f in flavours)
    _compare(python, native)
