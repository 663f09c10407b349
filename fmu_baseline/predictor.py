r"""State prediction over the input delay: the classical delay compensation.

The command :math:`U_{k+1}` the controller computes from the state :math:`\xi(t_k)`
measured at :math:`t_k` (:mod:`fmu_baseline.model`) leaves the FMU at :math:`t_{k+1}` (no
direct feedthrough) and reaches the plant :math:`\tau` later. With
:math:`\tau = (n + f) h` (whole steps :math:`n`, fraction :math:`0 \le f < 1`,
:func:`fmu_common.delay_line.split_delay`) the plant receives over the step
:math:`[t_j, t_{j+1})` the held force of the master's delay line

.. math::  D_j = (1 - f)\, U_{j-n} + f\, U_{j-n-1}, \qquad U_j = 0 \text{ for } j \le 0,

so :math:`U_{k+1}` first acts over :math:`[t_{k+n+1}, t_{k+n+2})`, and every force
applied before :math:`t_{k+n+1}` is one the controller has already commanded. The
predictor returns the state at that instant, horizon :math:`\tau_p = (n + 1) h`,

.. math::

    \hat \xi(t_k + \tau_p) = e^{A \tau_p} \xi(t_k)
        + \int_0^{\tau_p} e^{A(\tau_p - s)} B\, U_{applied}(t_k + s)\, ds
    = \Phi^{n+1} \xi_k + \sum_{i=0}^{n} \Phi^{n-i}\, \Gamma\, D_{k+i},

exact for the linear model of :mod:`fmu_baseline.model` while the road keeps its height
(the road ahead is unknown: the prediction takes :math:`\dot z_r = 0`). In terms of the
newest :math:`n + 2` commands :math:`w = [U_{k-n-1}, \dots, U_k]` this is
:math:`\hat \xi = P \xi_k + M w` with

.. math::

    M_{:,p} = (1 - f)\, \Phi^{n+1-p}\Gamma\,[1 \le p \le n+1]
              + f\, \Phi^{n-p}\Gamma\,[p \le n],

precomputed once for the step size; a prediction costs two small matrix products.

**The force as a line over each step** (``force_ramps``; the project's master does this for
:math:`\tau \ge h`, and an SSP with the input-delay FMU for :math:`\tau \ge 2h`): over
:math:`[t_j, t_{j+1})` the plant receives the line from :math:`D_j` to :math:`D_{j+1}`, so
:math:`U_{k+1}` starts to act at :math:`t_{k+n}`, on the ramp towards :math:`D_{k+n+1}`.
The predictor then returns the state at that instant, horizon :math:`\tau_p = n h`,

.. math::

    \hat \xi(t_k + n h) = \Phi^n \xi_k + \sum_{i=0}^{n-1} \Phi^{n-1-i}
        \left[(\Gamma_0 - \Gamma_1) D_{k+i} + \Gamma_1 D_{k+i+1}\right]

(:func:`fmu_baseline.model.discretise_ramp`), where :math:`D_{k+n}` still holds only
commands up to :math:`U_k`: again exact for the linear model, from the same window.
With :math:`\tau < h` there is no ramp to model (the master holds the force then) and
the held-force prediction applies.
"""

from __future__ import annotations

import numpy as np

from fmu_common.delay_line import split_delay

from .model import discretise, discretise_ramp

__all__ = ["StatePredictor"]


class StatePredictor:
    """Predicts the plant state over the loop delay from the controller's own commands.

    Parameters
    ----------
    A, B : ndarray
        The linear model (:func:`fmu_baseline.model.linear_model`).
    delay : float
        The actuator delay :math:`\\tau` [s], >= 0.
    step_size : float
        The communication step :math:`h` [s], > 0.
    ramps : bool
        The plant receives the delayed force as a line over each step (else held).
    """

    def __init__(self, A: np.ndarray, B: np.ndarray, delay: float, step_size: float,
                 ramps: bool = False):
        self.whole_steps, self.fraction = split_delay(delay, step_size)
        n, f = self.whole_steps, self.fraction
        self.ramps = bool(ramps) and n >= 1
        """True: the plant receives the force as a line over each step (see above)."""
        steps = n if self.ramps else n + 1
        self.horizon = steps * step_size
        """Prediction horizon tau_p [s]."""
        if self.ramps:
            Phi, Gamma0, Gamma1 = discretise_ramp(A, B, step_size)
        else:
            Phi, Gamma0 = discretise(A, B, step_size)
        powers = [np.eye(len(A))]
        for _ in range(steps):
            powers.append(powers[-1] @ Phi)
        self.free = powers[steps]
        """P = Phi^(horizon / h), the unforced part of the prediction."""

        def applied(j: int) -> dict[int, float]:
            """D_(k+j) as weights of the window's commands (index p: U_(k-n-1+p))."""
            return {j + 1: 1.0 - f, j: f} if f else {j + 1: 1.0}

        forced = np.zeros((len(A), n + 2))
        for i in range(steps):  # the step [t_(k+i), t_(k+i+1))
            if self.ramps:
                parts = [(Gamma0 - Gamma1, applied(i)), (Gamma1, applied(i + 1))]
            else:
                parts = [(Gamma0, applied(i))]
            for gamma, weights in parts:
                response = (powers[steps - 1 - i] @ gamma)[:, 0]
                for p, weight in weights.items():
                    forced[:, p] += weight * response
        self.forced = forced
        """M, the response to the command window."""
        self.window = np.zeros(n + 2)
        """The newest n + 2 commands, oldest first (zero before the start)."""

    def push(self, command: float) -> None:
        """Append the command just issued; the oldest one leaves the window."""
        window = self.window
        window[:-1] = window[1:]
        window[-1] = command

    def predict(self, x: np.ndarray) -> np.ndarray:
        """:math:`\\hat \\xi(t_k + \\tau_p)` from the state ``x`` = xi(t_k) and the window."""
        return self.free @ x + self.forced @ self.window
