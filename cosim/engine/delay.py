r"""Input-delay buffer between the controller's force command and the plant.

The master pushes the command :math:`U(t_k)` once per communication step and
applies :math:`U(t_k - \tau)` to the plant over the step :math:`[t_k, t_k + h)`.
With :math:`\tau = (d + f) h`, integer :math:`d \ge 0` and :math:`0 \le f < 1`,

.. math::  U(t_k - \tau) = (1 - f)\, U_{k-d} + f\, U_{k-d-1},

exact when :math:`\tau` is a whole number of steps (:math:`f = 0`) and the
linear interpolation of the samples otherwise; for a signal with bounded second
derivative the interpolation error is at most :math:`h^2 \max|\ddot U| / 8`.
History before :math:`t = 0` is zero force (:math:`U_{j} = 0` for :math:`j < 0`).

The line itself is :class:`fmu_common.delay_line.DelayLine`, shared with the
``InputDelay`` FMU so that both realise the same delay bit for bit.
"""

from __future__ import annotations

from cosim.errors import ConfigurationError
from fmu_common.delay_line import DelayConfigurationError, DelayLine


class DelayBuffer(DelayLine):
    r"""Delays the force command by ``delay`` seconds; zero force before t = 0.

    Parameters
    ----------
    delay : float
        The delay :math:`\tau \ge 0` [s].
    step : float
        The communication step :math:`h > 0` [s].
    """

    def __init__(self, delay: float, step: float):
        try:
            super().__init__(delay, step, initial_value=0.0)
        except DelayConfigurationError as exc:
            raise ConfigurationError(str(exc)) from None
