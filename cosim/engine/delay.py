r"""Input-delay buffer between the controller's force command and the plant.

The master pushes the command :math:`U(t_k)` once per communication step and
applies the delayed force to the plant over the step :math:`[t_k, t_k + h)`.
With :math:`\tau = (d + f) h`, integer :math:`d \ge 0` and :math:`0 \le f < 1`,

.. math::  U(t_k - \tau) = (1 - f)\, U_{k-d} + f\, U_{k-d-1},

exact when :math:`\tau` is a whole number of steps (:math:`f = 0`) and the
linear interpolation of the samples otherwise; for a signal with bounded second
derivative the interpolation error is at most :math:`h^2 \max|\ddot U| / 8`.
History before :math:`t = 0` is zero force (:math:`U_{j} = 0` for :math:`j < 0`).

Force over a step (:data:`FORCE_INTERPOLATIONS`)
------------------------------------------------
``"linear"`` (the default): when :math:`\tau \ge h` the buffer already holds the
force at the end of the step, :math:`U(t_{k+1} - \tau)`, and the plant receives
the straight line between the two (``actuator_force`` and
``actuator_force_rate``): the delayed command, piecewise linear between the
samples, with a second-order error in :math:`h`. For :math:`\tau < h` the end
value is not known yet (it needs :math:`U(t_{k+1})`, which the controller
computes during the step) and the force is held, as in ``"hold"``: the
zero-order hold of every step, first order in :math:`h`.

What the plant's measured acceleration at :math:`t_k` then contains, and so the
controller's ``coupling_delay_steps`` (:func:`coupling_steps_for`): with the
line, the force at its end point, :math:`U(t_k - \tau)` (0 steps); with the
hold, the force held over the last step, :math:`U(t_{k-1} - \tau)` (1 step).

One fact, its names
-------------------
Inside the code the fact is ``force_ramps`` (True: the plant receives the delayed force
as a line over each step) and, derived from it, ``coupling_steps`` (the communication
steps between the force reaching the plant and its appearance in the measured
acceleration, :func:`coupling_steps_for`). The public names, kept for the FMUs' users and
the command line, map onto them:

============================================  ===============================================
public name                                   internal
============================================  ===============================================
``force_interpolation`` of ``master.run``     ``DelayBuffer.force_ramps`` = ``"linear"`` and
(``"linear"``, ``"hold"``)                    :math:`\tau \ge h`
``force_ramps``, ``BaselineController`` FMU   ``force_ramps``
``coupling_delay_steps``,                     ``coupling_steps`` =
``SuspensionController`` FMU                  ``coupling_steps_for(force_ramps)``
``coupling_steps``, ``InputDelay`` FMU        the steps a Jacobi master adds at that FMU's
                                              output (:mod:`fmu_delay.compensation`)
============================================  ===============================================

The line itself is :class:`fmu_common.delay_line.DelayLine`, shared with the
``InputDelay`` FMU so that both realise the same delay bit for bit.
"""

from __future__ import annotations

from cosim.errors import ConfigurationError
from fmu_common.delay_line import DelayConfigurationError, DelayLine

#: How the plant receives the delayed force over a step (see the module docstring).
FORCE_INTERPOLATIONS = ("linear", "hold")


class DelayBuffer(DelayLine):
    r"""Delays the force command by ``delay`` seconds; zero force before t = 0.

    Parameters
    ----------
    delay : float
        The delay :math:`\tau \ge 0` [s].
    step : float
        The communication step :math:`h > 0` [s].
    interpolation : str
        One of :data:`FORCE_INTERPOLATIONS`.
    """

    def __init__(self, delay: float, step: float, interpolation: str = "linear"):
        if interpolation not in FORCE_INTERPOLATIONS:
            raise ConfigurationError(f"The force interpolation must be one of "
                                     f"{', '.join(FORCE_INTERPOLATIONS)}, got {interpolation!r}.")
        try:
            super().__init__(delay, step, initial_value=0.0)
        except DelayConfigurationError as exc:
            raise ConfigurationError(str(exc)) from None
        self.interpolation = interpolation
        #: True when the plant receives the line of every step (``"linear"`` and tau >= h).
        self.force_ramps = interpolation == "linear" and self.ramps

    def push_force(self, command: float) -> tuple[float, float]:
        """Append :math:`U(t_k)`; return the plant's ``actuator_force`` and
        ``actuator_force_rate`` for the coming step (the rate 0 when the force is held)."""
        if self.force_ramps:
            return self.push_ramp(command)
        return self.push(command), 0.0


def coupling_steps_for(force_ramps: bool) -> int:
    """The controller's ``coupling_delay_steps`` for a plant that receives the force as a
    line (0) or held (1): the steps between the force reaching the plant and its
    appearance in the plant's acceleration output (see the module docstring)."""
    return 0 if force_ramps else 1
