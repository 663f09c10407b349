r"""Parameters of the baseline controllers: skyhook, groundhook, hybrid and LQR.

Sign conventions (those of the plant, ``fmu_plant``): displacements from the static
equilibrium, positive up; the actuator force :math:`U` acts between body and wheel,
positive pushing the body up (and the wheel down).

Default gains, and how they were chosen (``fmu_baseline/README.md`` has the reasoning):

* ``c_sky`` :math:`= 2 \zeta \sqrt{k_s m_s}` with :math:`\zeta = 1/\sqrt 2`: a body on its
  suspension spring with only the sky-hook damper then has a transmissibility without a
  resonance peak, :math:`|T(j\omega)| \le 1` at every frequency;
* ``c_ground`` :math:`= 2 \zeta \sqrt{(k_s + k_t) m_u}`, the same rule for the wheel on its
  two springs (body held);
* ``alpha`` = 0.5, the even blend of the hybrid law;
* ``k_stroke`` ... ``k_wheel_velocity``: the LQR gain that
  :func:`cosim.engine.lqr.design_lqr` computes with ``control.lqr`` for the nominal model
  below and the weights of :mod:`cosim.engine.lqr` (tested to agree);
* the nominal model is the paper's quarter car (section IV), linearised about the static
  equilibrium (the cubic spring term has zero slope there).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass

from fmu_common.errors import ParameterError
from fmu_common.quarter_car_constants import B_S, B_T, K_S, K_T, M_S, M_U

__all__ = ["BaselineConfigurationError", "BaselineParameters", "GAIN_NAMES", "LAWS", "STATE_NAMES"]

LAWS = ("skyhook", "groundhook", "hybrid", "lqr")
"""Names accepted by :attr:`BaselineParameters.law`."""

STATE_NAMES = ("suspension_stroke", "body_velocity", "tire_deflection", "wheel_velocity")
"""The state xi = [x1 - x3, x2, x3 - z_r, x4] the laws act on (:mod:`fmu_baseline.model`)."""

GAIN_NAMES = ("k_stroke", "k_body_velocity", "k_tire_deflection", "k_wheel_velocity")
"""The LQR gain's parameters, one per state of :data:`STATE_NAMES`."""

#: Damping ratio of the default sky-hook and ground-hook gains.
TARGET_DAMPING_RATIO = 1.0 / math.sqrt(2.0)

# The paper's quarter car (section IV, fmu_common.quarter_car_constants) is the nominal
# model of the predictor and the LQR.

#: The LQR gain [N/m, N.s/m, N/m, N.s/m] of U = -K xi for the nominal model and the default
#: weights of cosim.engine.lqr (control.lqr; tests/engine/test_lqr_design.py).
DEFAULT_LQR_GAIN = (-12484.384136959454, -209.29891569613878, 3142.483327931853,
                    2101.1294868493633)


class BaselineConfigurationError(ParameterError):
    """One or more baseline parameters are out of range; ``problems`` lists them all."""

    subject = "The baseline controller configuration"


@dataclass(frozen=True)
class BaselineParameters:
    """Every number of the baseline controllers, with units and allowed ranges."""

    law: str = "lqr"
    """Control law: "skyhook", "groundhook", "hybrid" or "lqr"."""
    c_sky: float = 2.0 * TARGET_DAMPING_RATIO * math.sqrt(K_S * M_S)
    """Sky-hook damping coefficient [N.s/m], skyhook U = -c_sky x2; finite, >= 0."""
    c_ground: float = 2.0 * TARGET_DAMPING_RATIO * math.sqrt((K_S + K_T) * M_U)
    """Ground-hook damping coefficient [N.s/m], groundhook U = c_ground x4; finite, >= 0."""
    alpha: float = 0.5
    """Blend of the hybrid law [-], U = -alpha c_sky x2 + (1 - alpha) c_ground x4; in [0, 1]."""
    k_stroke: float = DEFAULT_LQR_GAIN[0]
    """LQR gain on the suspension stroke x1 - x3 [N/m]: U = -K xi."""
    k_body_velocity: float = DEFAULT_LQR_GAIN[1]
    """LQR gain on the body velocity x2 [N.s/m]."""
    k_tire_deflection: float = DEFAULT_LQR_GAIN[2]
    """LQR gain on the tire deflection x3 - z_r [N/m]."""
    k_wheel_velocity: float = DEFAULT_LQR_GAIN[3]
    """LQR gain on the wheel velocity x4 [N.s/m]."""
    predictor: bool = True
    """Act on the state predicted over the loop delay (:mod:`fmu_baseline.predictor`)
    instead of the measured one."""
    tau_nominal: float = 0.04
    """Nominal actuator input delay of the predictor [s]; finite, >= 0."""
    force_ramps: bool = False
    """The plant receives the delayed force as a line over each step (the project's master
    for tau >= h sets this); False: held over each step. The predictor models whichever."""
    m_s_nominal: float = M_S
    """Sprung mass of the predictor's model [kg]; finite, > 0."""
    m_u_nominal: float = M_U
    """Unsprung mass of the predictor's model [kg]; finite, > 0."""
    b_s_nominal: float = B_S
    """Suspension damping of the predictor's model [N.s/m]; finite, >= 0."""
    k_s_nominal: float = K_S
    """Suspension stiffness of the predictor's model [N/m]; finite, > 0."""
    k_t_nominal: float = K_T
    """Tire stiffness of the predictor's model [N/m]; finite, > 0."""
    b_t_nominal: float = B_T
    """Tire damping of the predictor's model [N.s/m]; finite, >= 0."""
    U_max: float = math.inf
    """Actuator force limit [N], the command clipped to +-U_max; > 0 (inf switches it off)."""

    @property
    def lqr_gain(self) -> tuple[float, ...]:
        """The gain K, in the order of :data:`STATE_NAMES`."""
        return tuple(getattr(self, name) for name in GAIN_NAMES)

    @property
    def model(self) -> tuple[float, ...]:
        """The nominal model (m_s, m_u, b_s, k_s, k_t, b_t)."""
        return (self.m_s_nominal, self.m_u_nominal, self.b_s_nominal, self.k_s_nominal,
                self.k_t_nominal, self.b_t_nominal)

    def replace(self, **changes) -> BaselineParameters:
        """A copy with the given fields changed."""
        return dataclasses.replace(self, **changes)

    def validate(self) -> list[str]:
        """Every problem of this parameter set, one sentence each naming the parameter, its
        value and the allowed range; empty if usable."""
        problems: list[str] = []
        if self.law not in LAWS:
            problems.append(f"Parameter law = {self.law!r} is unknown: the control law must be "
                            f"one of {', '.join(repr(n) for n in LAWS)}.")
        checks = (
            (("m_s_nominal", "m_u_nominal", "k_s_nominal", "k_t_nominal"),
             "a finite number > 0", lambda v: math.isfinite(v) and v > 0),
            (("c_sky", "c_ground", "b_s_nominal", "b_t_nominal", "tau_nominal"),
             "a finite number >= 0", lambda v: math.isfinite(v) and v >= 0),
            (GAIN_NAMES, "a finite number", math.isfinite),
            (("alpha",), "a number in [0, 1]", lambda v: 0.0 <= v <= 1.0),
            (("U_max",), "a number > 0 (inf switches it off)",
             lambda v: not math.isnan(v) and v > 0),
        )
        for names, allowed, is_ok in checks:
            for name in names:
                value = getattr(self, name)
                if not (isinstance(value, numbers.Real) and not isinstance(value, bool)):
                    problems.append(f"Parameter {name} = {value!r} is not a number: it must "
                                    f"be {allowed}.")
                elif not is_ok(float(value)):
                    problems.append(f"Parameter {name} = {value!r} is out of range: it must "
                                    f"be {allowed}.")
        if not isinstance(self.predictor, bool):
            problems.append(f"Parameter predictor = {self.predictor!r} is invalid: it must be "
                            f"True or False.")
        return problems

    def check(self) -> BaselineParameters:
        """``self`` if valid; else :class:`BaselineConfigurationError` with every problem."""
        problems = self.validate()
        if problems:
            raise BaselineConfigurationError(problems)
        return self
