r"""What ``cosim tune`` searches: one table of gains per controller, and the objectives.

Every gain is drawn log-uniformly between its bounds (the gains are scale parameters: a
factor matters, not a difference). Each range is centred on the controller's default on a
log scale where that is enough, and reaches far enough down that the controller becomes as
soft as a passive suspension -- the question the tuning answers is whether the structure
can give up its stiff regulation of x1 for comfort.

The paper's controller (``ft``)
-------------------------------
With the FLS nearly constant (width 80, ``README.md``), the integral (23) of (24) is, up to
the small term :math:`\hat W^T \Phi`,

.. math::

    U \approx -m_s (k_s + 1) \left( x_2 + (K + \Lambda) x_1 + K \Lambda \int x_1\,dt
        + \int e_u\,dt \right),

a sky-hook damper :math:`c = m_s (k_s + 1)` [N s/m], a sky spring
:math:`m_s (k_s + 1)(K + \Lambda)` [N/m] and an integral term. The defaults
(:math:`K = \Lambda = 10`, :math:`k_s = 100`) give :math:`c = 60\,600` N s/m, 13 times the
sky-hook baseline's 4648, and a sky spring of 1.2 MN/m, 67 times the suspension spring:
a hard position regulator. The ranges:

* ``k_s`` 0.1-1000 [1/s]: :math:`c` from 660 N s/m (a fraction of the passive damper's
  2500) to 10 times the default; the sky-hook baseline's damping is :math:`k_s = 6.7`;
* ``K``, ``Lambda`` 0.1-100 [1/s], 100 times below to 10 times above the default: at the
  sky-hook damping the sky spring then ranges from 5 % to 50 times the suspension spring;
* ``Gamma`` 0.3-3000 [1/s^2], ``L`` 1e-4-1, ``ell`` 0.1-10 [1/s], ``kappa`` 1e-4-0.01 [s]:
  the adaptive law (31)-(32), its filters (26) and forgetting (28), a factor 100 (Gamma,
  L: 100 both ways, they are the paper's free design gains; 10 both ways for the filter
  constants) around the paper's values. They act only through :math:`\hat W`, which
  barely acts with the paper's FLS (``cosim reproduce``, C2-C6); the search tells.

Sky-hook (``skyhook``)
----------------------
``c_sky`` 46.5-46 476 N s/m: 0.01 to 10 times the default 4648 N s/m (the critical
damping rule of ``fmu_baseline/README.md``); the low end is practically passive.

LQR (``lqr``)
-------------
The weights of the design (:mod:`cosim.engine.lqr`); the gain is redesigned for every
trial. Only their ratios shape the gain (scaling all four by one factor changes nothing),
so ``lqr_q_acceleration`` is held at its Bryson default (4 s^4/m^2) and the other three,
``lqr_q_stroke``, ``lqr_q_tire`` and ``lqr_r_force``, range from 0.001 to 1000 times
theirs: every ratio of the four is reached once, without a redundant direction.
``r_force`` far up brings the gain towards zero (passive).
"""

from __future__ import annotations

from dataclasses import dataclass

from cosim.engine.lqr import LqrWeights
from cosim.metrics import METRIC_UNITS
from fmu_baseline.parameters import BaselineParameters
from fmu_controller.parameters import ControllerParameters

__all__ = ["DEFAULT_OBJECTIVES", "Gain", "SEARCH_SPACES", "TUNABLE", "objective_problems",
           "search_space"]


@dataclass(frozen=True)
class Gain:
    """One searched setting: drawn log-uniformly from ``[low, high]``."""

    name: str
    """The setting's name (a controller FMU parameter, or an LQR weight ``lqr_*``)."""
    low: float
    high: float
    default: float
    """The controller's own value (the untuned reference)."""
    unit: str


def _around(name: str, default: float, unit: str, down: float, up: float) -> Gain:
    """A gain from ``default / down`` to ``default * up``."""
    return Gain(name, default / down, default * up, default, unit)


_FT, _SKY, _LQR = ControllerParameters(), BaselineParameters(), LqrWeights()

#: The gains searched per controller (the module docstring says why these ranges).
SEARCH_SPACES: dict[str, tuple[Gain, ...]] = {
    "ft": (
        _around("K", _FT.K, "1/s", 100.0, 10.0),
        _around("Lambda", _FT.Lambda, "1/s", 100.0, 10.0),
        _around("k_s", _FT.k_s, "1/s", 1000.0, 10.0),
        _around("Gamma", _FT.Gamma, "1/s2", 100.0, 100.0),
        _around("L", _FT.L, "1", 100.0, 100.0),
        _around("ell", _FT.ell, "1/s", 10.0, 10.0),
        _around("kappa", _FT.kappa, "s", 10.0, 10.0),
    ),
    "skyhook": (_around("c_sky", _SKY.c_sky, "N.s/m", 100.0, 10.0),),
    "lqr": tuple(_around(f"lqr_{name}", getattr(_LQR, name), unit, 1000.0, 1000.0)
                 for name, unit in (("q_stroke", "1/m2"), ("q_tire", "1/m2"),
                                    ("r_force", "1/N2"))),
}

#: The controllers ``cosim tune`` can tune.
TUNABLE = tuple(SEARCH_SPACES)

#: The objectives by default: ISO 2631-1 comfort a_w and the body displacement RMS (PR1).
DEFAULT_OBJECTIVES = ("body_acceleration_wk_rms", "body_displacement_rms")


def search_space(controller: str, fixed: dict | None = None) -> tuple[Gain, ...]:
    """The gains of ``controller`` searched when the settings ``fixed`` are held (a gain
    given in ``fixed`` is not searched)."""
    return tuple(g for g in SEARCH_SPACES[controller] if g.name not in (fixed or {}))


def objective_problems(names) -> list[str]:
    """Every problem of the objective names: each must be a numeric metric of a run
    (:data:`cosim.metrics.METRIC_UNITS`), named once."""
    problems = [f"The objective {name!r} is not a numeric metric of a run; use one of "
                f"{', '.join(METRIC_UNITS)}." for name in names if name not in METRIC_UNITS]
    repeated = sorted({n for n in names if list(names).count(n) > 1})
    if repeated:
        problems.append(f"The objective(s) {', '.join(repeated)} are given more than once.")
    if not names:
        problems.append("Give at least one objective.")
    return problems
