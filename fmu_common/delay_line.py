r"""A sampled transport delay: one sample per communication step in, the delayed value out.

For a delay :math:`d = (n + f) h`, integer :math:`n \ge 0`, :math:`0 \le f < 1`,
:meth:`DelayLine.push` appends :math:`u_k` and returns

.. math::  u(t_k - d) = (1 - f)\, u_{k-n} + f\, u_{k-n-1},

exact when :math:`d` is a whole number of steps (:math:`f = 0`), the linear
interpolation of the samples otherwise (for a signal with bounded second
derivative the error is at most :math:`h^2 \max|\ddot u| / 8`). The history
before the first sample is ``initial_value``.

:meth:`DelayLine.push_ramp` returns with it the slope of the delayed signal over
the coming step,

.. math::  \frac{u(t_{k+1} - d) - u(t_k - d)}{h}, \qquad
    u(t_{k+1} - d) = (1 - f)\, u_{k-n+1} + f\, u_{k-n},

which the line already holds when :math:`d \ge h` (:math:`n \ge 1`: the newest
sample it needs is :math:`u_k`), so that a receiver can follow the straight line
between the delayed samples instead of holding one over the step; for
:math:`d < h` the end value is not known yet and the slope is 0 (a hold).

A user that reads the delayed value at another moment than it appends (the controller's
compensator (14) reads :math:`U(t_k - \tau)` at the start of its step and appends
:math:`U_{k+1}` at the end) calls :meth:`DelayLine.append` and :meth:`DelayLine.delayed`,
which give bitwise what :meth:`DelayLine.push` returns.

The one home of the delay arithmetic: :func:`split_delay` (whole steps and fraction,
with the tolerance for a whole number of steps) serves :class:`DelayLine`, used by the
co-simulation master (:class:`cosim.engine.delay.DelayBuffer`), by the ``InputDelay``
FMU (:mod:`fmu_delay`), so both realise the same delay bit for bit, and by the
controller's delay compensator (:class:`fmu_controller.core.AdaptiveSuspensionController`).
"""

from __future__ import annotations

import functools
import math
import operator
from collections import deque

from fmu_common.errors import ParameterError

__all__ = ["DelayLine", "DelayConfigurationError", "WHOLE_STEP_RTOL", "split_delay"]

#: Relative tolerance for treating d/h as a whole number of steps.
WHOLE_STEP_RTOL = 1e-9


class DelayConfigurationError(ParameterError):
    """An unrealisable delay or step; the message says which and why (``problems``)."""


def split_delay(delay: float, step: float) -> tuple[int, float]:
    r""":math:`d / h = n + f`: the whole steps :math:`n \ge 0` and the fraction
    :math:`0 \le f < 1` of a delay; within :data:`WHOLE_STEP_RTOL` of a whole number of
    steps it is that number (0.04 s / 0.001 s is 40 steps, not 39 + 0.9999999999999996).

    Raises :class:`DelayConfigurationError` for a delay that is not finite and >= 0, or a
    step that is not finite and > 0.
    """
    if not (math.isfinite(delay) and delay >= 0):
        raise DelayConfigurationError(
            f"The input delay must be a finite number >= 0 s, got {delay!r}.")
    if not (math.isfinite(step) and step > 0):
        raise DelayConfigurationError(
            f"The step size must be a finite number > 0 s, got {step!r}.")
    ratio = delay / step
    nearest = round(ratio)
    if math.isclose(ratio, nearest, rel_tol=WHOLE_STEP_RTOL, abs_tol=WHOLE_STEP_RTOL):
        return int(nearest), 0.0
    whole = int(math.floor(ratio))
    return whole, ratio - whole


class DelayLine:
    """Delays one sample per step by ``delay`` seconds.

    The newest :math:`n + 2` samples, oldest first, sit in a ``collections.deque`` of that
    maximum length: appending drops the oldest, and after the push of :math:`u_k` the
    samples :math:`u_{k-n-1}, u_{k-n}, u_{k-n+1}` are always at positions 0, 1 and 2, so no
    index arithmetic runs per step.

    Parameters
    ----------
    delay : float
        :math:`d \\ge 0` [s].
    h : float
        The step :math:`h > 0` [s].
    initial_value : float
        The history before the first sample.
    """

    def __init__(self, delay: float, h: float, initial_value: float = 0.0):
        self.whole_steps, self.fraction = split_delay(delay, h)
        self.delay, self.h, self.initial_value = delay, h, float(initial_value)
        self.size = self.whole_steps + 2
        """The number of samples held, :math:`n + 2`."""
        self._values = deque(maxlen=self.size)  # always this object (bound below)
        self._append = self._values.append
        # append is the deque's own bound method (a C call, no Python frame per step), and so
        # is delayed for a whole number of steps.
        self.append = self._append
        if self.fraction == 0.0:
            self.delayed = functools.partial(operator.getitem, self._values, 1)
        self.reset()

    def reset(self) -> None:
        """Forget all history (``initial_value`` before the first sample)."""
        self._values.clear()
        self._values.extend([self.initial_value] * self.size)

    @property
    def ramps(self) -> bool:
        """True when :meth:`push_ramp` knows the slope over the coming step (d >= h)."""
        return self.whole_steps >= 1

    def append(self, value: float) -> None:
        """Append :math:`u_k` without reading (bound to the deque's ``append`` per instance)."""
        self._append(value)

    def delayed(self) -> float:
        """:math:`u(t_k - d)` for the newest sample :math:`u_k`: what :meth:`push` of it
        returned, bitwise."""
        values = self._values
        f = self.fraction
        if f == 0.0:
            return values[1]
        return (1.0 - f) * values[1] + f * values[0]

    def push(self, value: float) -> float:
        """Append :math:`u_k` and return the delayed value :math:`u(t_k - d)`."""
        values = self._values
        self._append(value)
        f = self.fraction
        if f == 0.0:
            return values[1]
        return (1.0 - f) * values[1] + f * values[0]

    def push_ramp(self, value: float) -> tuple[float, float]:
        """Append :math:`u_k`; return :math:`u(t_k - d)` (bitwise what :meth:`push`
        returns) and the slope of the delayed signal over :math:`[t_k, t_{k+1}]`, 0 when
        :math:`d < h` (see the module docstring)."""
        values = self._values
        self._append(value)
        f, a = self.fraction, values[1]  # u_{k-n}
        if f == 0.0:
            return (a, (values[2] - a) / self.h) if self.whole_steps else (a, 0.0)
        delayed = (1.0 - f) * a + f * values[0]
        if not self.whole_steps:
            return delayed, 0.0
        return delayed, ((1.0 - f) * values[2] + f * a - delayed) / self.h

    def snapshot(self) -> dict:
        """Everything needed to continue identically: the samples, oldest first."""
        return {"samples": list(self._values)}

    def restore(self, state: dict) -> None:
        """Continue from what :meth:`snapshot` returned (for a line of the same size)."""
        samples = [float(v) for v in state["samples"]]
        if len(samples) != self.size:
            raise ValueError(f"The saved delay line holds {len(samples)} samples; this one "
                             f"needs {self.size}.")
        self._values.clear()
        self._values.extend(samples)
