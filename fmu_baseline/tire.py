r"""The tire deflection :math:`\delta = x_3 - z_r`, reconstructed from the measured tire force.

The plant outputs the wheel displacement :math:`x_3`, the wheel velocity :math:`x_4` and
the dynamic tire force :math:`F = k_t (x_3 - z_r) + b_t (x_4 - \dot z_r)`, not the road.
Over a communication step the plant's road is the straight line between its samples
(``fmu_plant``), so at :math:`t_k` it reports
:math:`F_k = k_t (x_{3,k} - z_k) + b_t (x_{4,k} - v)` with the slope of the step just
taken, :math:`v = (z_k - z_{k-1})/h`. Given the previous road height this is linear in
:math:`v`:

.. math::

    v = \frac{k_t (x_{3,k} - \hat z_{k-1}) + b_t x_{4,k} - F_k}{k_t h + b_t}, \qquad
    \hat z_k = \hat z_{k-1} + h v, \qquad \delta_k = x_{3,k} - \hat z_k,

exact when the model's :math:`k_t, b_t` are the plant's. An error in :math:`\hat z`
shrinks by :math:`b_t / (b_t + k_t h)` per step (0.83 for the paper's tire at
h = 1 ms; 0 without tire damping). The first sample, with no previous height, takes
:math:`v = 0`: :math:`\hat z_0 = x_{3,0} - (F_0 - b_t x_{4,0}) / k_t`.
"""

from __future__ import annotations

__all__ = ["TireDeflection"]


class TireDeflection:
    """The reconstruction of the module docstring for a tire ``k_t`` [N/m], ``b_t``
    [N.s/m] sampled every ``step_size`` [s]."""

    def __init__(self, k_t: float, b_t: float, step_size: float):
        self.k_t, self.b_t, self.step_size = float(k_t), float(b_t), float(step_size)
        self.road: float | None = None
        """The reconstructed road height at the last sample [m], None before the first."""

    def update(self, x3: float, x4: float, tire_force: float) -> float:
        """The tire deflection at this sample [m] from x3 [m], x4 [m/s] and F [N]."""
        k_t, b_t, h = self.k_t, self.b_t, self.step_size
        if self.road is None:
            road = x3 - (tire_force - b_t * x4) / k_t
        else:
            slope = (k_t * (x3 - self.road) + b_t * x4 - tire_force) / (k_t * h + b_t)
            road = self.road + h * slope
        self.road = road
        return x3 - road
