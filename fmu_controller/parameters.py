"""Parameters of the adaptive finite-time fuzzy suspension controller.

Defaults are the values of section IV of the paper (road condition a)):
``K = Lambda = 10``, ``k_s = 100``, ``kappa = 0.001``, ``ell = 1``, ``Gamma = 30``,
``L = 0.01``, centres ``(-4, -3, 3, 4)`` on each of three inputs (64 rules), width 80,
``W_hat(0) = 0``, nominal sprung mass 600 kg and nominal input delay 40 ms.
Values the paper does not give (e- and sigma-modification gains, projection radius,
guards, PE-check interval, FLS inputs) are chosen here and justified in the field
docstrings and in ``fmu_controller/README.md``.

Units: the error signals are ``S`` [m/s] and ``r`` [m/s^2], so ``K``, ``Lambda`` and
``k_s`` are in [1/s], ``W_hat^T Phi`` is a jerk [m/s^3] and ``Gamma`` is in [1/s^2].
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass

from fmu_common.quarter_car_constants import M_S

from .errors import ControllerConfigurationError

__all__ = ["ControllerParameters", "ADAPTIVE_LAWS", "FLS_INPUT_SIGNALS", "FILTER_HOLDS",
           "INTEGRATORS"]

ADAPTIVE_LAWS = ("ft", "emod", "sigma", "gradient", "frozen")
"""Names accepted by :attr:`ControllerParameters.law`."""

FLS_INPUT_SIGNALS = ("x1", "x2", "x2dot", "S", "Sdot")
"""Measured or directly computed signals that may feed the fuzzy basis."""

FILTER_HOLDS = ("foh", "zoh")
"""Discretisations of the kappa-filters (26), see :mod:`fmu_controller.filters`."""

INTEGRATORS = ("ab2", "euler")
"""Discretisations of the integral (23), the adaptive law (31) and H, G (28), see
:mod:`fmu_controller.core`: second-order Adams-Bashforth (with the midpoint rule for H, G)
or the first-order explicit Euler (with H, G for held inputs)."""

PAPER_CENTRES = (-4.0, -3.0, 3.0, 4.0)
"""Centres per input of section IV."""


@dataclass(frozen=True)
class ControllerParameters:
    """Every tunable number of the controller, with units and allowed ranges.

    Construct with keyword arguments, then call :meth:`validate` (list of problems) or
    :meth:`check` (raises :class:`ControllerConfigurationError` naming all problems).
    """

    K: float = 10.0
    """Gain of the filtered error ``S = K e1 + e1dot`` (13) [1/s]; finite, > 0."""
    Lambda: float = 10.0
    """Gain of ``r = Sdot + Lambda S + e_u`` (15) [1/s]; finite, > 0."""
    k_s: float = 100.0
    """Feedback gain in ``Udot = -m_s (W_hat^T Phi + (k_s + 1) r)`` (24) [1/s]; finite, > 0.
    Not the spring stiffness."""
    kappa: float = 0.001
    """Time constant of the low-pass filters (26) [s]; finite, > 0."""
    ell: float = 1.0
    """Forgetting rate of the auxiliary matrices H, G (28) [1/s]; finite, > 0."""
    Gamma: float = 30.0
    """Adaptation gain of (31), scalar times identity [1/s^2]; finite, >= 0 (0 freezes)."""
    L: float = 0.01
    """Gain of the finite-time leakage M (32) [-]; finite, >= 0 (0 gives the plain gradient
    law)."""
    m_s_nominal: float = M_S
    """Nominal sprung mass used in (14) and (24) [kg]; finite, > 0."""
    tau_nominal: float = 0.04
    """Nominal input delay of the compensator (14) [s]; finite, >= 0. It must be the delay
    between the controller output U and its appearance in the measured x2dot, including
    any transport delay of the co-simulation coupling."""
    law: str = "ft"
    """Adaptive law: "ft" (31)-(32), "emod", "sigma", "gradient" or "frozen"."""
    delay_compensation: bool = True
    """If False, ``e_u = 0`` in (15), as in the paper's Figs 9-10."""
    nu: float = 5.0e-4
    """e-modification gain, law ``Gamma (Phi r - nu |r| W_hat)`` [s^3/m]; finite, >= 0.
    Default ``1 / W_max``: the e-modification bound ``|W_hat| <= max|Phi| / nu`` with
    ``max|Phi| = 1`` then equals the projection radius."""
    sigma_m: float = 1.0 / 300.0
    """sigma-modification gain, law ``Gamma (Phi r - sigma_m W_hat)`` [s]; finite, >= 0.
    Default ``1 / (10 s * Gamma)``: with ``r = 0`` the weights leak away with a 10 s time
    constant at the default Gamma."""
    fls_inputs: tuple[str, ...] = ("x1", "x2", "x2dot")
    """Signals feeding the fuzzy basis, a subset of ``FLS_INPUT_SIGNALS`` without repeats.
    Default: the three measured signals of Remark 2."""
    fls_centres: tuple[tuple[float, ...], ...] = (PAPER_CENTRES, PAPER_CENTRES, PAPER_CENTRES)
    """Centres per input (one finite, non-empty tuple per input) [scaled input units]. The
    rules are the lattice ``itertools.product(*fls_centres)``."""
    fls_width: float = 80.0
    """Width sigma of the Gaussian (7), ``exp(-|x_scaled - c|^2 / sigma^2)`` [scaled input
    units]; finite, > 0."""
    fls_input_scaling: tuple[float, ...] = (1.0, 1.0, 1.0)
    """Factor applied to each FLS input before (7) [scaled units per signal unit]; finite,
    > 0, one per input."""
    W_hat_initial: float | tuple[float, ...] = 0.0
    """Initial weights W_hat(0) [m/s^3]: a scalar for all rules or one value per rule;
    finite, with norm <= W_max."""
    W_max: float = 2000.0
    """Radius of the projection ball ``|W_hat| <= W_max`` [m/s^3]; > 0, may be inf (off).
    Default from the paper's quarter car: ``|F| = |Fd_dot + Fs_dot| / m_s`` stays below
    about 240 m/s^3 for relative accelerations up to 50 m/s^2 and stroke velocities up to
    1 m/s, and ``|W| <= sqrt(64) * max|F|`` gives 1900, rounded up."""
    O_epsilon: float = 1.0e-6
    """Guard of the unit vector ``O / max(|O|, O_epsilon)`` in (32) [m/s^2]; finite, > 0."""
    U_max: float = math.inf
    """Actuator force limit |U| <= U_max with anti-windup of (23) [N]; > 0, inf = off."""
    pe_check_interval: float = 0.1
    """Interval between evaluations of lambda_min(H) (Remark 5) [s]; finite, > 0. One
    eigenvalue decomposition of a 64 x 64 matrix costs about 120 us; H forgets on the scale
    1/ell = 1 s, so 0.1 s resolves it and costs about 1 us per 1 ms step on average."""
    filter_hold: str = "foh"
    """Discretisation of the filters (26) of r, Ntilde, S and Phi: "foh" (exact for inputs
    linear between samples, default) or "zoh" (exact for held inputs)."""
    integrator: str = "ab2"
    """Discretisation of U (23), W_hat (31) and H, G (28): "ab2" (second order: two-step
    Adams-Bashforth for U and W_hat, the midpoint rule for H and G; default) or "euler"
    (first order: explicit Euler, H and G for Phi_f and V held at their newest value)."""

    def __post_init__(self) -> None:
        # Accept lists for the tuple fields and keep the dataclass hashable; element types
        # are checked by validate(), not here.
        for name in ("fls_inputs", "fls_input_scaling"):
            value = getattr(self, name)
            if isinstance(value, Sequence) and not isinstance(value, str | tuple):
                object.__setattr__(self, name, tuple(value))
        centres = self.fls_centres
        if isinstance(centres, Sequence) and not isinstance(centres, str):
            object.__setattr__(
                self,
                "fls_centres",
                tuple(tuple(c) if isinstance(c, Sequence) and not isinstance(c, str) else c
                      for c in centres),
            )
        if isinstance(self.W_hat_initial, Sequence) and not isinstance(
                self.W_hat_initial, str | tuple):
            object.__setattr__(self, "W_hat_initial", tuple(self.W_hat_initial))

    @property
    def n_rules(self) -> int:
        """Number of fuzzy rules, the product of the centre counts (0 if malformed)."""
        try:
            return math.prod(len(c) for c in self.fls_centres)
        except TypeError:
            return 0

    def replace(self, **changes) -> ControllerParameters:
        """Return a copy with the given fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    def validate(self) -> list[str]:
        """Collect every problem of this parameter set.

        Returns
        -------
        list of str
            One full sentence per problem, naming the parameter, its value and the
            allowed range; empty if the parameters are usable.
        """
        problems: list[str] = []
        positive = "a finite number > 0"
        non_negative = "a finite number >= 0"
        for name, meaning in (("K", "the gain of S (13) [1/s]"),
                              ("Lambda", "the gain of r (15) [1/s]"),
                              ("k_s", "the feedback gain of (24) [1/s]"),
                              ("kappa", "the filter time constant of (26) [s]"),
                              ("ell", "the forgetting rate of H and G (28) [1/s]"),
                              ("m_s_nominal", "the nominal sprung mass [kg]"),
                              ("fls_width", "the Gaussian width sigma of (7)"),
                              ("O_epsilon", "the guard of O/|O| in (32) [m/s^2]"),
                              ("pe_check_interval", "the lambda_min(H) check interval [s]")):
            _check_number(problems, name, getattr(self, name), meaning, positive,
                          lambda v: math.isfinite(v) and v > 0)
        for name, meaning in (("Gamma", "the adaptation gain of (31) [1/s^2]"),
                              ("L", "the leakage gain of (32) [-]"),
                              ("nu", "the e-modification gain [s^3/m]"),
                              ("sigma_m", "the sigma-modification gain [s]"),
                              ("tau_nominal", "the nominal input delay [s]")):
            _check_number(problems, name, getattr(self, name), meaning, non_negative,
                          lambda v: math.isfinite(v) and v >= 0)
        for name, meaning in (("W_max", "the projection radius [m/s^3]"),
                              ("U_max", "the actuator force limit [N]")):
            _check_number(problems, name, getattr(self, name), meaning,
                          "a number > 0 (inf switches it off)",
                          lambda v: not math.isnan(v) and v > 0)
        _check_choice(problems, "law", self.law, ADAPTIVE_LAWS, "the adaptive law")
        _check_choice(problems, "filter_hold", self.filter_hold, FILTER_HOLDS,
                      "the filter discretisation")
        _check_choice(problems, "integrator", self.integrator, INTEGRATORS,
                      "the discretisation of (23), (28) and (31)")
        if not isinstance(self.delay_compensation, bool):
            problems.append(f"Parameter delay_compensation = {self.delay_compensation!r} is "
                            "invalid: it must be True or False.")
        n_inputs = self._check_fls_inputs(problems)
        self._check_centres(problems, n_inputs)
        self._check_scaling(problems, n_inputs)
        self._check_initial_weights(problems)
        return problems

    def check(self) -> ControllerParameters:
        """Return ``self`` if valid, else raise with every problem in one message.

        Raises
        ------
        ControllerConfigurationError
            If :meth:`validate` finds any problem.
        """
        problems = self.validate()
        if problems:
            raise ControllerConfigurationError(problems)
        return self

    def _check_fls_inputs(self, problems: list[str]) -> int | None:
        inputs = self.fls_inputs
        allowed = ", ".join(FLS_INPUT_SIGNALS)
        if (not isinstance(inputs, tuple) or not inputs
                or not all(isinstance(s, str) for s in inputs)):
            problems.append(f"Parameter fls_inputs = {inputs!r} is invalid: it must be a "
                            f"non-empty tuple of signal names from {{{allowed}}}.")
            return None
        unknown = [s for s in inputs if s not in FLS_INPUT_SIGNALS]
        if unknown:
            problems.append(f"Parameter fls_inputs = {inputs!r} names unknown signals "
                            f"{unknown!r}: allowed names are {{{allowed}}}.")
        if len(set(inputs)) != len(inputs):
            problems.append(f"Parameter fls_inputs = {inputs!r} repeats a signal: each "
                            "signal may feed the fuzzy basis once.")
        return len(inputs)

    def _check_centres(self, problems: list[str], n_inputs: int | None) -> None:
        centres = self.fls_centres
        shape_ok = (isinstance(centres, tuple) and len(centres) > 0
                    and all(isinstance(c, tuple) and len(c) > 0 for c in centres))
        if not shape_ok:
            problems.append(f"Parameter fls_centres = {centres!r} is mis-shaped: it must be a "
                            "non-empty tuple with one non-empty tuple of centres per input.")
            return
        values = [v for c in centres for v in c]
        if not all(_is_real(v) and math.isfinite(v) for v in values):
            problems.append(f"Parameter fls_centres = {centres!r} contains non-finite or "
                            "non-numeric values: every centre must be a finite number.")
        if n_inputs is not None and len(centres) != n_inputs:
            problems.append(f"Parameter fls_centres = {centres!r} has {len(centres)} centre "
                            f"sets: it must have one per FLS input, i.e. {n_inputs}.")

    def _check_scaling(self, problems: list[str], n_inputs: int | None) -> None:
        scaling = self.fls_input_scaling
        if (not isinstance(scaling, tuple)
                or not all(_is_real(v) and math.isfinite(v) and v > 0 for v in scaling)):
            problems.append(f"Parameter fls_input_scaling = {scaling!r} is invalid: it must "
                            "be a tuple of finite numbers > 0.")
        elif n_inputs is not None and len(scaling) != n_inputs:
            problems.append(f"Parameter fls_input_scaling = {scaling!r} has {len(scaling)} "
                            f"entries: it must have one per FLS input, i.e. {n_inputs}.")

    def _check_initial_weights(self, problems: list[str]) -> None:
        w0 = self.W_hat_initial
        n_rules = self.n_rules
        if _is_real(w0):
            values = [float(w0)] * n_rules
        elif isinstance(w0, tuple) and all(_is_real(v) for v in w0):
            if len(w0) != n_rules:
                problems.append(f"Parameter W_hat_initial has {len(w0)} entries: it must be "
                                f"a scalar or have one entry per rule, i.e. {n_rules}.")
                return
            values = [float(v) for v in w0]
        else:
            problems.append(f"Parameter W_hat_initial = {w0!r} is invalid: it must be a "
                            "number or a tuple of numbers, one per rule.")
            return
        if not all(math.isfinite(v) for v in values):
            problems.append(f"Parameter W_hat_initial = {w0!r} is not finite: every initial "
                            "weight must be a finite number [m/s^3].")
            return
        norm = math.sqrt(sum(v * v for v in values))
        if _is_real(self.W_max) and norm > self.W_max:
            problems.append(f"Parameter W_hat_initial has norm {norm:.6g}: it must lie in the "
                            f"projection ball, norm <= W_max = {self.W_max!r}.")


def _is_real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _check_number(problems, name, value, meaning, allowed, is_ok) -> None:
    if not _is_real(value):
        problems.append(f"Parameter {name} = {value!r} is not a number: {meaning} must be "
                        f"{allowed}.")
    elif not is_ok(float(value)):
        problems.append(f"Parameter {name} = {value!r} is out of range: {meaning} must be "
                        f"{allowed}.")


def _check_choice(problems, name, value, choices, meaning) -> None:
    if value not in choices:
        listed = ", ".join(repr(c) for c in choices)
        problems.append(f"Parameter {name} = {value!r} is unknown: {meaning} must be one of "
                        f"{listed}.")
