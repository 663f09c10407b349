"""Which first ``doStep`` the native BaselineController refuses, for the call-sequence fuzzers
(:mod:`support.fmi_fuzzer`, :mod:`support.fmi3_fuzzer`).

The BaselineController builds its predictor at the first doStep, when the step ``h`` is
known, and refuses that step with Error, changing nothing (docs/native-fmus.md, "The
native BaselineController"), when

* the command window over ``tau_nominal`` would hold more than :data:`MAX_WINDOW` commands
  (``tau_nominal / h + 2`` of them: the whole steps of the delay and two more), or
* the matrix it exponentiates, the nominal model's ``[A h, B h]`` (Van Loan, as
  ``fmu_baseline.model.discretise`` builds it), has no finite 1-norm (a nominal mass far too
  small for its stiffness).

The next doStep tries again, with its own ``h``. Without the predictor nothing is built.
A non-finite input is discarded before (the layer's check comes first), so the machines ask
this only for a step with finite inputs. The model is the Python core's
(``fmu_baseline.model.linear_model``), the specification of the C one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from fmu_baseline.model import linear_model

#: The longest command window the native predictor holds (docs/native-fmus.md).
MAX_WINDOW = 10**7
#: The nominal model's parameters, in linear_model's order (each ``<name>_nominal``).
NOMINAL = ("m_s", "m_u", "b_s", "k_s", "k_t", "b_t")
_PARAMETER_TYPES = ("Real", "Float64", "Boolean")


def parameter_starts(variables) -> dict[int, float | bool]:
    """``{value reference: start value}`` of the Real (Float64) and Boolean parameters of a
    model description's ``modelVariables``."""
    return {v.valueReference: (v.start == "true" if v.type == "Boolean" else float(v.start))
            for v in variables if v.causality == "parameter" and v.type in _PARAMETER_TYPES}


def first_step_refused(names: Mapping[int, str], values: Mapping[int, float | bool],
                       h: float) -> bool:
    """Whether the first doStep of ``h`` (finite, > 0) is refused, with the parameters
    ``values`` (``{value reference: value}``, those in effect) named by ``names``.
    False for a model without a predictor parameter (all but the BaselineController)."""
    p = {names[vr]: value for vr, value in values.items()}
    if not p.get("predictor", False):
        return False
    if not p["tau_nominal"] / h + 2.0 <= MAX_WINDOW:
        return True
    with np.errstate(all="ignore"):  # a huge over a tiny parameter: inf, which is the point
        A, B, _ = linear_model(*(np.float64(p[f"{n}_nominal"]) for n in NOMINAL))
        norm = np.abs(np.hstack([A, B]) * h).sum(axis=0).max()
    return not math.isfinite(norm)


#: Examples for the tests of the machines' model: (parameters set, h, refused), the first
#: doStep of the default BaselineController (tau_nominal = 0.04 s, m_s_nominal = 600 kg,
#: k_s_nominal = 18 000 N/m) with ``parameters`` changed.
FIRST_STEPS = [({}, 1e-9, True),                       # 0.04 s / 1e-9 s: 4e7 commands
               ({}, 1e-3, False),                      # 42 commands
               ({"predictor": False}, 1e-9, False),    # no predictor, nothing built
               ({"tau_nominal": 1e4}, 1e-3, True),     # 1e7 + 2 commands
               ({"m_s_nominal": 5e-324}, 1e-3, True),  # k_s / m_s overflows to inf
               ({"m_s_nominal": 1e-3}, 1e-3, False)]   # k_s / m_s = 1.8e7: finite
