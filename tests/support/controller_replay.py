"""Run the controller core open loop on recorded measurements.

This is the reference against which an FMU build of the controller can be compared: feed
both the same ``x1, x2, x2dot`` sequence and compare the outputs sample by sample. It lives
with the tests, its only users, so that the controller FMU does not carry it.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from fmu_controller.core import AdaptiveSuspensionController
from fmu_controller.errors import ControllerDivergenceError, ControllerStepError

__all__ = ["ControllerTrace", "TRACE_SIGNALS", "replay"]

logger = logging.getLogger(__name__)

TRACE_SIGNALS = ("U", "Udot", "e1", "S", "e_u", "r", "V", "W_norm", "O_norm", "lambda_min_H")
"""Controller quantities recorded after every step, in this order."""


@dataclass
class ControllerTrace:
    """Outputs of :func:`replay`, one row per step.

    ``time[k]`` is the time after step k, i.e. ``t_0 + (k + 1) h``, the instant at which an
    FMU reports the same values after ``doStep``. ``U`` [N] is the command for the step
    starting at ``time``; ``Udot`` [N/s], ``e1`` [m], ``S`` [m/s], ``e_u``, ``r`` [m/s^2],
    ``V`` [m/s^3] were computed from the measurements at ``time - h``; ``W_norm``
    [m/s^3], ``O_norm`` [m/s^2] and ``lambda_min_H`` [s] are the adaptation diagnostics.
    """

    time: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    success: bool = True
    message: str = ""

    def __getitem__(self, name: str) -> np.ndarray:
        return self.time if name == "time" else self.signals[name]


def replay(controller: AdaptiveSuspensionController, x1, x2, x2dot) -> ControllerTrace:
    """Step ``controller`` once per measurement sample and record its outputs.

    Parameters
    ----------
    controller : AdaptiveSuspensionController
        Stepped from its current state (reset it first for a run from the start).
    x1, x2, x2dot : array_like
        Measurements at the step instants ``t_0 + k h`` [m, m/s, m/s^2], equal lengths.

    Returns
    -------
    ControllerTrace
        With ``success = False`` and the rows computed so far if a step failed.
    """
    x1, x2, x2dot = (np.asarray(v, dtype=float) for v in (x1, x2, x2dot))
    if not x1.shape == x2.shape == x2dot.shape or x1.ndim != 1:
        raise ValueError(f"x1, x2, x2dot must be 1-D of equal length; got shapes {x1.shape}, "
                         f"{x2.shape}, {x2dot.shape}.")
    n = x1.size
    time = np.empty(n)
    signals = {name: np.empty(n) for name in TRACE_SIGNALS}
    done, success, message = 0, True, f"Completed {n} steps."
    for k in range(n):
        try:
            controller.step(float(x1[k]), float(x2[k]), float(x2dot[k]))
        except (ControllerStepError, ControllerDivergenceError) as error:
            success, message = False, f"Step {k} failed: {error}"
            logger.warning(message)
            break
        time[k] = controller.time
        for name, values in signals.items():
            values[k] = getattr(controller, name)
        done = k + 1
    return ControllerTrace(time=time[:done],
                           signals={name: values[:done] for name, values in signals.items()},
                           success=success, message=message)
