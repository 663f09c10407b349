r"""The delay the ``InputDelay`` FMU applies: the configured delay compensated for the
step a Jacobi master adds at the FMU's boundary. The delay line itself is
:class:`fmu_common.delay_line.DelayLine`, the one the project's master uses too.

The extra step of an FMU boundary
---------------------------------
The ``InputDelay`` FMU has no direct feedthrough: the output after its step
from :math:`t_k` to :math:`t_{k+1}` is computed from the input set for that
step, :math:`u_k = U(t_k)` -- under a Jacobi master each FMU boundary costs one
communication step, and the chain controller -> delay -> plant would realise
:math:`\tau + h` if the line delayed by :math:`\tau`. A Jacobi master hands
the output to the plant at :math:`t_{k+1}`; to deliver
:math:`U(t_{k+1} - \tau)` there the FMU delays its input samples by

.. math::  d = \tau - c\,h, \qquad c = \texttt{coupling\_steps} = 1,

so that controller -> delay -> plant realises exactly :math:`\tau` (the controller's
own output :math:`U(t_k)` is a state, available at :math:`t_k` without a step).
:math:`\tau < c h` cannot be realised this way (it would need direct feedthrough)
and is refused.
"""

from __future__ import annotations

import math

from fmu_common.delay_line import WHOLE_STEP_RTOL, DelayConfigurationError

__all__ = ["compensated_delay"]


def compensated_delay(tau: float, step: float, coupling_steps: int) -> float:
    """The delay :math:`d = \\tau - c h` the FMU applies (see the module docstring)."""
    if not (math.isfinite(tau) and tau >= 0):
        raise DelayConfigurationError(f"Parameter delay = {tau!r} is out of range: it must be a "
                                      f"finite number >= 0 s.")
    if not (isinstance(coupling_steps, int) and coupling_steps >= 0):
        raise DelayConfigurationError(f"Parameter coupling_steps = {coupling_steps!r} is out of "
                                      f"range: it must be an integer >= 0.")
    if not (math.isfinite(step) and step > 0):
        raise DelayConfigurationError(f"The step size must be a finite number > 0 s, got "
                                      f"{step!r}.")
    d = tau - coupling_steps * step
    if d < -WHOLE_STEP_RTOL * step:
        raise DelayConfigurationError(
            f"The delay {tau!r} s is shorter than the {coupling_steps} communication step(s) of "
            f"{step!r} s that the master adds at this FMU's boundary; it cannot be realised "
            f"without direct feedthrough (lower coupling_steps, or connect the signal directly).")
    return max(d, 0.0)
