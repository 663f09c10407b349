"""The baseline core's step contract and state."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fmu_baseline import BaselineCore, BaselineParameters, BaselineStepError

H = 1e-3


def _drive(core, k0, n):
    out = []
    for k in range(k0, k0 + n):
        x1, x3 = 0.03 * math.sin(0.01 * k), 0.01 * math.cos(0.03 * k)
        core.step(x1, 0.2 * math.cos(0.02 * k), x3, -0.4 * math.sin(0.05 * k),
                  300.0 * math.sin(0.07 * k))
        out.append(core.diagnostics())
    return out


@pytest.mark.parametrize("params", [BaselineParameters(), BaselineParameters(
    law="skyhook", predictor=False), BaselineParameters(tau_nominal=0.0375, U_max=200.0)])
def test_a_restored_state_continues_bitwise(params):
    core = BaselineCore(params, H)
    _drive(core, 0, 57)
    saved = json.loads(json.dumps(core.snapshot()))  # what the FMU state holds
    first = _drive(core, 57, 80)
    other = BaselineCore(params, H)
    other.restore(saved)
    assert _drive(other, 57, 80) == first
    assert other.time == pytest.approx(137 * H)


def test_a_state_of_another_predictor_is_refused():
    saved = BaselineCore(BaselineParameters(tau_nominal=0.02), H).snapshot()
    with pytest.raises(ValueError, match="command window"):
        BaselineCore(BaselineParameters(), H).restore(saved)


def test_another_step_size_and_non_finite_input_are_refused_untouched():
    core = BaselineCore(BaselineParameters(), H)
    _drive(core, 0, 5)
    before = core.snapshot()
    with pytest.raises(BaselineStepError, match="differs from the controller's fixed step"):
        core.step(0.0, 0.0, 0.0, 0.0, 0.0, step_size=2e-3)
    with pytest.raises(BaselineStepError, match="Non-finite measurement"):
        core.step(0.0, math.nan, 0.0, 0.0, 0.0)
    assert core.snapshot() == before
    core.step(0.0, 0.0, 0.0, 0.0, 0.0, step_size=0.0009999999999994458)  # a master's 1 ms


def test_no_motion_no_force():
    core = BaselineCore(BaselineParameters(), H)
    for _ in range(100):
        core.step(0.0, 0.0, 0.0, 0.0, 0.0)
    assert np.abs(core.diagnostics()).max() == 0.0
