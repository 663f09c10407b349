r"""The baseline control laws, on the state :math:`\xi = [x_1 - x_3, x_2, x_3 - z_r, x_4]`
(stroke, body velocity, tire deflection, wheel velocity; measured, or predicted by
:mod:`fmu_baseline.predictor`).

=============  =====================================================================
law            force :math:`U` [N] (positive pushes the body up, the wheel down)
=============  =====================================================================
``skyhook``    :math:`-c_{sky}\, x_2`: a damper from the body to a fixed "sky"
``groundhook`` :math:`c_{ground}\, x_4`: a damper from the wheel to the ground (the
               force on the wheel is :math:`-U = -c_{ground} x_4`)
``hybrid``     :math:`\alpha(-c_{sky} x_2) + (1 - \alpha)\, c_{ground} x_4`
``lqr``        :math:`-K \xi`, :math:`K` = (``k_stroke``, ``k_body_velocity``,
               ``k_tire_deflection``, ``k_wheel_velocity``)
=============  =====================================================================

They are the fully active versions (no passivity constraint): the references an active
suspension is compared with.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .parameters import BaselineParameters

__all__ = ["groundhook", "hybrid", "law_of", "lqr", "skyhook"]


def skyhook(x: np.ndarray, c_sky: float) -> float:
    """:math:`U = -c_{sky} x_2` (``x[1]``)."""
    return -c_sky * float(x[1])


def groundhook(x: np.ndarray, c_ground: float) -> float:
    """:math:`U = c_{ground} x_4` (``x[3]``)."""
    return c_ground * float(x[3])


def hybrid(x: np.ndarray, c_sky: float, c_ground: float, alpha: float) -> float:
    """:math:`U = \\alpha(-c_{sky} x_2) + (1 - \\alpha) c_{ground} x_4`."""
    return alpha * skyhook(x, c_sky) + (1.0 - alpha) * groundhook(x, c_ground)


def lqr(x: np.ndarray, gain: np.ndarray) -> float:
    """:math:`U = -K \\xi`."""
    return -float(gain @ x)


def law_of(params: BaselineParameters) -> Callable[[np.ndarray], float]:
    """The force of ``params.law`` as a function of the state alone."""
    if params.law == "skyhook":
        return lambda x: skyhook(x, params.c_sky)
    if params.law == "groundhook":
        return lambda x: groundhook(x, params.c_ground)
    if params.law == "hybrid":
        return lambda x: hybrid(x, params.c_sky, params.c_ground, params.alpha)
    gain = np.array(params.lqr_gain, dtype=float)
    return lambda x: lqr(x, gain)
