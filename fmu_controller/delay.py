r"""History of the controller output for the delay compensator (14).

.. math::

    e_u = \frac{1}{m_s}\left(U(t) - U(t - \tau)\right)
        = \frac{1}{m_s}\int_{t-\tau}^{t} \dot U(\lambda)\,d\lambda . \qquad (14)

The controller integrates a held :math:`\dot U` (23), so its output is linear between the
step instants and linear interpolation between stored samples is exact. With
:math:`\tau = (n + f)\,h`, :math:`0 \le f < 1`,

.. math::

    U(t_k - \tau) = (1 - f)\,U_{k-n} + f\,U_{k-n-1}, \qquad U_j = 0 \text{ for } j < 0,

i.e. the history before the start is :math:`U = U(0) = 0`, as (23) gives :math:`U(0) = 0`.
The split of :math:`\tau / h` into whole steps and a fraction, with its tolerance for a
whole number of steps, is :func:`fmu_common.delay_line.split_delay`. The buffer holds the
:math:`n + 2` newest samples, oldest first, in a ``collections.deque`` with that maximum
length: appending drops the oldest sample, :math:`U_{k-n}` and :math:`U_{k-n-1}` are always
at positions 1 and 0, and no index arithmetic runs per step. Its saved state uses the ring
buffer convention (samples and the index of the newest one).
"""

from __future__ import annotations

import functools
import operator
from collections import deque

import numpy as np

from fmu_common.delay_line import DelayConfigurationError, split_delay

__all__ = ["OutputHistory"]


class OutputHistory:
    """The newest U samples at the step instants with linearly interpolated delayed reads.

    Parameters
    ----------
    delay : float
        Delay tau [s], >= 0.
    step_size : float
        Step h [s], > 0.
    """

    def __init__(self, delay: float, step_size: float):
        try:
            self.whole_steps, self.fraction = split_delay(delay, step_size)
        except DelayConfigurationError as exc:
            raise ValueError(str(exc)) from None
        self.size = self.whole_steps + 2
        # values[-1] = U_k, values[1] = U_{k-n}, values[0] = U_{k-n-1}; always this object
        self._values = deque(maxlen=self.size)
        # Per step the controller calls push and delayed: the instance attributes replace the
        # methods below by equivalent bound C calls (no Python frame).
        self.push = self._values.append
        if self.fraction == 0.0:
            self.delayed = functools.partial(operator.getitem, self._values, 1)
        self.reset()

    def reset(self) -> None:
        """Forget the history: U = 0 at and before the current instant."""
        self._values.clear()
        self._values.extend([0.0] * self.size)

    def push(self, value: float) -> None:
        """Append the sample at the next step instant."""
        self._values.append(value)

    @property
    def newest(self) -> float:
        """The newest sample U_k."""
        return self._values[-1]

    def delayed(self) -> float:
        """U(t_k - tau) for the instant t_k of the newest sample."""
        values = self._values
        if self.fraction == 0.0:
            return values[1]
        return (1.0 - self.fraction) * values[1] + self.fraction * values[0]

    def state(self) -> tuple[np.ndarray, int]:
        """Copy of the buffer and the index of the newest sample (here the last one)."""
        return np.array(self._values, dtype=float), self.size - 1

    def load_state(self, values: np.ndarray, head: int) -> None:
        """Restore a buffer saved with :meth:`state` (any ring buffer: ``values[head]`` is
        the newest sample, the ones before it, cyclically, are older)."""
        values = np.asarray(values, dtype=float)
        if values.shape != (self.size,):
            raise ValueError(f"The saved U history has shape {values.shape}; this "
                             f"controller needs ({self.size},).")
        if not 0 <= int(head) < self.size:
            raise ValueError(f"The saved history index {head!r} is outside 0..{self.size - 1}.")
        newest = int(head) + 1
        self._values.clear()  # refill oldest first
        self._values.extend([*values[newest:].tolist(), *values[:newest].tolist()])
