r"""Sampled-data adaptive finite-time fuzzy suspension controller, equations (12)-(32).

With the measurements :math:`x_1, x_2, \dot x_2` taken at :math:`t_k` (Remark 2) the
controller computes

.. math::

    e_1 &= x_1 \quad (12), \qquad S = K e_1 + \dot e_1 = K x_1 + x_2 \quad (13),
    \qquad \dot S = K x_2 + \dot x_2, \\
    e_u &= (U - U_\tau)/m_s \quad (14), \qquad r = \dot S + \Lambda S + e_u \quad (15), \\
    \tilde N &= K\dot x_2 + \Lambda\dot S + S + r \quad (19), \qquad
    \dot U = -m_s\left(\hat W^T\Phi(x) + (k_s + 1) r\right) \quad (24),

:math:`U = \int_0^t \dot U` (23), the filters (26) of :math:`r, \tilde N, S, \Phi, \dot U`
with time constant :math:`\kappa`, the regression target (28)

.. math::

    \mathcal V = (r - r_f)/\kappa - \tilde N_f - \dot U_f/m_s + S_f + r_f ,

and the auxiliary matrices and adaptive law of :mod:`fmu_controller.adaptation`.

One call of :meth:`AdaptiveSuspensionController.step` advances from :math:`t_k` to
:math:`t_{k+1} = t_0 + (k+1) h`, in this order:

1. error signals (12)-(15), (19) and the regressor :math:`\Phi_k` from the measurements;
2. filters (26) from :math:`t_{k-1}` to :math:`t_k` with the samples :math:`k-1, k`
   (skipped at :math:`k = 0`, where all filters are at their initial value 0);
3. :math:`\mathcal V_k` (28), then :math:`\mathcal H, \mathcal G` from :math:`t_{k-1}` to
   :math:`t_k` (skipped at :math:`k = 0`): by the midpoint rule, with the means of
   :math:`\Phi_f, \mathcal V` at both ends of the step (``integrator = "ab2"``), or with
   :math:`\Phi_{f,k}, \mathcal V_k` held (``"euler"``);
4. :math:`\dot U_k` (24) with :math:`\hat W_k`; :math:`\mathcal O_k`, then
   :math:`\hat W_{k+1}` by one step of (31) with projection (Adams-Bashforth or Euler, see
   :mod:`fmu_controller.adaptation`);
5. :math:`U_{k+1} = U_k + h(\tfrac32\dot U_k - \tfrac12\dot U_{k-1})` (23), the two-step
   Adams-Bashforth method (``"ab2"``; an Euler step at :math:`k = 0`), or
   :math:`U_k + h\dot U_k` (``"euler"``), clipped to :math:`\pm U_{max}` (conditional
   integration: no wind-up while saturated). U is linear over the step in both.

The output after the step is :math:`U_{k+1}`, the force command for the step that starts at
:math:`t_{k+1}`; it does not depend on the measurements at :math:`t_{k+1}` (no direct
feedthrough).
"""

from __future__ import annotations

import math
import operator

import numpy as np

from fmu_common.delay_line import DelayLine

from .adaptation import AB2_NEW as _AB2_NEW
from .adaptation import AB2_OLD as _AB2_OLD
from .adaptation import FiniteTimeEstimator
from .errors import ControllerConfigurationError, ControllerDivergenceError, ControllerStepError
from .filters import lowpass_coefficients
from .fls import FuzzyBasis
from .parameters import FLS_INPUT_SIGNALS, ControllerParameters

__all__ = ["AdaptiveSuspensionController", "STEP_SIZE_RELATIVE_TOLERANCE"]

STEP_SIZE_RELATIVE_TOLERANCE = 1e-9
"""A step size within this relative tolerance of the fixed one is accepted (FMI masters
pass e.g. 0.0009999999999994458 for 1 ms)."""

_isfinite, _isclose = math.isfinite, math.isclose

_SCALAR_STATE = ("U", "r_f", "Ntilde_f", "S_f", "Udot_f", "e1", "S", "Sdot", "e_u", "U_tau",
                 "r", "Ntilde", "V", "Udot", "Udot_applied")


def _read_only(name: str, doc: str) -> property:
    """A property returning the private attribute ``_<name>``."""
    return property(operator.attrgetter("_" + name), doc=doc)


class AdaptiveSuspensionController:
    """Adaptive finite-time fuzzy controller with input-delay compensation.

    Parameters
    ----------
    params : ControllerParameters, optional
        Controller parameters (default: the paper's section IV values). They are checked;
        invalid parameters raise :class:`ControllerConfigurationError`.
    step_size : float
        Fixed communication step h [s], > 0.
    start_time : float
        Time t_0 of the first step [s].

    Notes
    -----
    After each :meth:`step` the read-only properties hold the output ``U`` for the next
    step and the signals of the step just taken (``e1, S, Sdot, e_u, U_tau, r, Ntilde, V,
    Udot``), the filter states, ``W_hat``, ``W_norm``, ``O_norm`` and ``lambda_min_H``.
    """

    def __init__(self, params: ControllerParameters | None = None, step_size: float = 1e-3,
                 start_time: float = 0.0):
        params = ControllerParameters() if params is None else params
        problems = params.validate()
        if not (isinstance(step_size, int | float) and math.isfinite(step_size)
                and step_size > 0):
            problems.append(f"Parameter step_size = {step_size!r} is out of range: the "
                            "communication step [s] must be a finite number > 0.")
        if not (isinstance(start_time, int | float) and math.isfinite(start_time)):
            problems.append(f"Parameter start_time = {start_time!r} is invalid: the start "
                            "time [s] must be a finite number.")
        if problems:
            raise ControllerConfigurationError(problems)
        self.params = params
        self.step_size = float(step_size)
        self.start_time = float(start_time)
        self.n_rules = params.n_rules

        self._K, self._Lambda = float(params.K), float(params.Lambda)
        self._m_s = float(params.m_s_nominal)
        self._inv_m_s = 1.0 / self._m_s
        self._feedback = float(params.k_s) + 1.0
        self._inv_kappa = 1.0 / float(params.kappa)
        self._compensate = params.delay_compensation
        self._U_max = float(params.U_max)
        self._ab2 = self._midpoint = params.integrator == "ab2"  # (23); (28)
        fls_index = [FLS_INPUT_SIGNALS.index(s) for s in params.fls_inputs]
        self._fls_inputs = (operator.itemgetter(*fls_index) if len(fls_index) > 1
                            else lambda signals, i=fls_index[0]: (signals[i],))
        filt = lowpass_coefficients(params.kappa, self.step_size, params.filter_hold)
        self._a, self._b0, self._b1 = filt.a, filt.b0, filt.b1
        held = lowpass_coefficients(params.kappa, self.step_size, "zoh")  # Udot is held
        self._b1_held = held.b1
        self.pe_check_steps = max(1, round(params.pe_check_interval / self.step_size))
        # the constants of step(), unpacked there in one go
        self._step_constants = (self._K, self._Lambda, self._m_s, self._inv_m_s,
                                self._feedback, self._inv_kappa, self._compensate,
                                self._U_max, self._a, self._b0, self._b1, self._b1_held)

        self._basis = FuzzyBasis(params.fls_centres, params.fls_width,
                                 params.fls_input_scaling)
        self._estimator = FiniteTimeEstimator.from_parameters(params, self.step_size)
        self._history = DelayLine(params.tau_nominal, self.step_size, initial_value=0.0)
        # Bound methods and views used by every step (no attribute lookups there).
        self._evaluate, self._delayed = self._basis.evaluate, self._history.delayed
        self._push = self._history.append
        self._accumulate, self._update = self._estimator.accumulate, self._estimator.update
        self._accumulate_midpoint = self._estimator.accumulate_midpoint
        self._refresh_lambda_min = self._estimator.refresh_lambda_min
        n = self.n_rules
        # The filter (26) of Phi is one dot product [a, b1, b0] . [Phi_f, Phi_{k-1}, Phi_k]
        # over three consecutive rows of a four-row array, written into the fourth: no
        # copies. The rows take turns with the parity of k:
        #   even k: Phi_f row 0, Phi_{k-1} row 1, Phi_k row 2 -> new Phi_f row 3;
        #   odd k:  Phi_k row 1, Phi_{k-1} row 2, Phi_f row 3 -> new Phi_f row 0.
        self._Phi_rows = np.zeros((4, n))
        rows = self._Phi_rows
        a, b0, b1 = self._a, self._b0, self._b1
        # per parity: (Phi_k, filter coefficients' bound dot method, filter inputs,
        # Phi_f before, Phi_f after)
        self._Phi_turns = ((rows[2], np.array([a, b1, b0]).dot, rows[0:3], rows[0], rows[3]),
                           (rows[1], np.array([b0, b1, a]).dot, rows[1:4], rows[3], rows[0]))
        self._Phi_f_ends = rows[::3]  # Phi_f before and after the step, in either turn
        self._W_hat_dot = self._estimator.W_hat.dot
        self.reset()

    # --- read-only quantities -------------------------------------------------------------
    # A table, one line a quantity (the repetition is the table's, not code's).
    U = _read_only("U", "Force command U(t) [N] for the step that starts now (23).")
    Udot = _read_only("Udot", "Commanded force rate (24) of the last step [N/s].")
    Udot_applied = _read_only("Udot_applied", "Force rate integrated in the last step "
                              "(differs from Udot only while saturated) [N/s].")
    saturated = _read_only("saturated", "True if the last step clipped U at +-U_max.")
    e1 = _read_only("e1", "Control error e1 = x1 (12) of the last step [m].")
    S = _read_only("S", "Filtered error S = K x1 + x2 (13) of the last step [m/s].")
    Sdot = _read_only("Sdot", "Derivative of S, K x2 + x2dot, of the last step [m/s^2].")
    e_u = _read_only("e_u", "Delay compensator e_u (14) of the last step [m/s^2].")
    U_tau = _read_only("U_tau", "U(t_k - tau_nominal) used in (14) at the last step [N].")
    r = _read_only("r", "Error signal r (15) of the last step [m/s^2].")
    Ntilde = _read_only("Ntilde", "Auxiliary function Ntilde (19) of the last step [m/s^3].")
    V = _read_only("V", "Regression target V (28) of the last step [m/s^3].")
    r_f = _read_only("r_f", "Filtered r (26) at the last step [m/s^2].")
    Ntilde_f = _read_only("Ntilde_f", "Filtered Ntilde (26) at the last step [m/s^3].")
    S_f = _read_only("S_f", "Filtered S (26) at the last step [m/s].")
    Udot_f = _read_only("Udot_f", "Filtered Udot (26) at the last step [N/s].")

    @property
    def step_count(self) -> int:
        """Number of steps taken since the start or the last reset."""
        return self._k

    @property
    def time(self) -> float:
        """Current time t_0 + k h [s] (the time at which :attr:`U` applies)."""
        return self.start_time + self._k * self.step_size

    @property
    def W_hat(self) -> np.ndarray:
        """FLS weight estimate W_hat(t) [m/s^3] (read-only view, updated in place)."""
        return self._estimator.W_hat

    @property
    def W_norm(self) -> float:
        """Euclidean norm of W_hat [m/s^3]."""
        return self._estimator.W_norm

    @property
    def O_norm(self) -> float:
        """Norm of O = H W_hat - G (28) of the last step [m/s^2]."""
        return self._estimator.O_norm

    @property
    def lambda_min_H(self) -> float:
        """Smallest eigenvalue of H [s], refreshed every ``pe_check_steps`` steps."""
        return self._estimator.lambda_min_H

    @property
    def Phi(self) -> np.ndarray:
        """Regressor Phi of the last step (internal buffer, one of two that the steps use in
        turn: copy it to keep it; do not modify)."""
        return self._Phi_turns[(self._k - 1) % 2][0]

    @property
    def Phi_f(self) -> np.ndarray:
        """Filtered regressor Phi_f (26) at the last step (internal buffer, one of two that
        the steps use in turn)."""
        return self._Phi_turns[(self._k - 1) % 2][4]

    def diagnostics(self) -> tuple[float, ...]:
        """``(U, Udot, S, r, e_u, V, W_norm, O_norm, lambda_min_H)`` of the last step, in one
        call (what the FMU copies to its outputs after every step)."""
        estimator = self._estimator
        return (self._U, self._Udot, self._S, self._r, self._e_u, self._V, estimator.W_norm,
                estimator.O_norm, estimator.lambda_min_H)

    @property
    def estimator(self) -> FiniteTimeEstimator:
        """The adaptive-law object (H, G, O, W_hat)."""
        return self._estimator

    @property
    def basis(self) -> FuzzyBasis:
        """The fuzzy basis Phi(x)."""
        return self._basis

    # --- stepping -------------------------------------------------------------------------
    def step(self, x1: float, x2: float, x2dot: float, step_size: float | None = None) -> float:
        """Advance from t_k to t_{k+1} with the measurements at t_k held.

        Parameters
        ----------
        x1, x2, x2dot : float
            Sprung-mass displacement [m], velocity [m/s] and acceleration [m/s^2] at t_k.
        step_size : float, optional
            The master's step; must equal the fixed step (relative tolerance 1e-9).

        Returns
        -------
        float
            The new output U(t_{k+1}) [N].

        Raises
        ------
        ControllerStepError
            Wrong step size or non-finite measurement (state unchanged).
        ControllerDivergenceError
            A non-finite value arose inside the step (state no longer meaningful).
        """
        h = self.step_size
        if step_size is not None and step_size != h and not _isclose(
                step_size, h, rel_tol=STEP_SIZE_RELATIVE_TOLERANCE, abs_tol=0.0):
            raise ControllerStepError(f"The step size {step_size!r} s differs from the "
                                      f"fixed step size {h!r} s given at construction.")
        # Python floats: numpy scalars (e.g. items of a measurement array) would make every
        # scalar operation below several times slower, with the same IEEE results.
        x1, x2, x2dot = float(x1), float(x2), float(x2dot)
        if not (_isfinite(x1) and _isfinite(x2) and _isfinite(x2dot)):
            raise ControllerStepError(f"Measurements must be finite; got x1 = {x1!r}, "
                                      f"x2 = {x2!r}, x2dot = {x2dot!r} at t = {self.time!r}.")
        (K, Lambda, m_s, inv_m_s, feedback, inv_kappa, compensate, U_max, a, b0, b1,
         b1_held) = self._step_constants
        U, k = self._U, self._k
        e1 = x1                                       # (12)
        S = K * e1 + x2                               # (13), e1dot = x2
        Sdot = K * x2 + x2dot
        U_tau = self._delayed()
        e_u = (U - U_tau) * inv_m_s if compensate else 0.0  # (14)
        r = Sdot + Lambda * S + e_u                   # (15)
        Ntilde = K * x2dot + Lambda * Sdot + S + r    # (19)
        Phi, Phi_filter_dot, Phi_filter_inputs, Phi_f_before, Phi_f = self._Phi_turns[k % 2]
        fls_inputs = self._fls_inputs((x1, x2, x2dot, S, Sdot))  # order of FLS_INPUT_SIGNALS
        self._evaluate(fls_inputs, Phi)               # (7)-(9)

        r_f, Ntilde_f, S_f, Udot_f = self._r_f, self._Ntilde_f, self._S_f, self._Udot_f
        if k:  # filters (26) from t_{k-1} to t_k
            r_f = a * r_f + b0 * r + b1 * self._r
            Ntilde_f = a * Ntilde_f + b0 * Ntilde + b1 * self._Ntilde
            S_f = a * S_f + b0 * S + b1 * self._S
            Udot_f = a * Udot_f + b1_held * self._Udot_applied
            Phi_filter_dot(Phi_filter_inputs, Phi_f)
        else:  # Phi_f stays (0 after reset), but moves to its row for the next step
            np.copyto(Phi_f, Phi_f_before)
        V = (r - r_f) * inv_kappa - Ntilde_f - Udot_f * inv_m_s + S_f + r_f  # (28)
        if k and self._midpoint:                      # (28), H and G to t_k: the midpoint
            self._accumulate_midpoint(self._Phi_f_ends, V, self._V)  # rule, or Phi_f,
        elif k:                                       # V held
            self._accumulate(Phi_f, V)

        Udot = -m_s * (float(self._W_hat_dot(Phi)) + feedback * r)  # (24)
        self._update(Phi, r)                          # (31)-(32), W_hat to t_{k+1}
        if k % self.pe_check_steps == 0:
            self._refresh_lambda_min()

        rate = Udot                                   # (23): Euler, exact for Udot held,
        if k and self._ab2:                           # or Adams-Bashforth (U linear over
            rate = _AB2_NEW * Udot + _AB2_OLD * self._Udot  # the step in both)
        U_next = U + h * rate
        Udot_applied, saturated = rate, False
        if U_next > U_max or U_next < -U_max:         # conditional integration
            U_next = math.copysign(U_max, U_next)
            Udot_applied, saturated = (U_next - U) / h, True

        self._r_f, self._Ntilde_f, self._S_f, self._Udot_f = r_f, Ntilde_f, S_f, Udot_f
        self._e1, self._S, self._Sdot, self._e_u, self._U_tau = e1, S, Sdot, e_u, U_tau
        self._r, self._Ntilde, self._V, self._Udot = r, Ntilde, V, Udot
        self._Udot_applied, self._saturated = Udot_applied, saturated
        self._U = U_next
        self._push(U_next)
        self._k = k + 1
        O_norm = self._estimator.O_norm
        if not (_isfinite(U_next) and _isfinite(O_norm)):
            raise ControllerDivergenceError(f"The controller produced a non-finite value at "
                                            f"t = {self.time!r}: U = {U_next!r}, "
                                            f"|O| = {O_norm!r}.")
        return U_next

    # --- state ----------------------------------------------------------------------------
    def reset(self) -> None:
        """Return to the initial state (t = t_0, U = 0, filters 0, H = G = 0, W_hat(0))."""
        self._k = 0
        for name in _SCALAR_STATE:
            setattr(self, "_" + name, 0.0)
        self._saturated = False
        self._Phi_rows.fill(0.0)
        self._estimator.reset()
        self._history.reset()

    def snapshot(self) -> dict:
        """Every internal quantity, as copies (numpy arrays, floats, ints, a bool).

        Keys: ``step``, ``step_size``, ``n_rules``, the scalars ``U, r_f, Ntilde_f, S_f,
        Udot_f, e1, S, Sdot, e_u, U_tau, r, Ntilde, V, Udot, Udot_applied``, ``saturated``,
        the arrays ``Phi_f, Phi, H, G, W_hat, O, U_history``, ``U_history_head``,
        ``O_norm`` and ``lambda_min_H``, and the estimator's scaled representation ``B,
        scale, O_B, O_scale`` (see :mod:`fmu_controller.adaptation`). ``r, Ntilde, S, Phi,
        Udot_applied`` are also the previous samples the filters need.
        """
        state = {"step": self._k, "step_size": self.step_size, "n_rules": self.n_rules}
        state.update({name: float(getattr(self, "_" + name)) for name in _SCALAR_STATE})
        state["saturated"] = bool(self._saturated)
        state["Phi_f"] = self.Phi_f.copy()
        state["Phi"] = self.Phi.copy()
        state.update(self._estimator.snapshot())
        # The samples oldest first, and the index of the newest (the ring buffer convention).
        state["U_history"] = np.array(self._history.snapshot()["samples"], dtype=float)
        state["U_history_head"] = self._history.size - 1
        return state

    def restore(self, state: dict) -> None:
        """Restore a state from :meth:`snapshot`; continuing is then bitwise identical.

        Raises
        ------
        ValueError
            If the state belongs to a controller with another step size or rule count.
        """
        if not math.isclose(float(state["step_size"]), self.step_size,
                            rel_tol=STEP_SIZE_RELATIVE_TOLERANCE, abs_tol=0.0):
            raise ValueError(f"The saved state has step size {state['step_size']!r} s; this "
                             f"controller runs at {self.step_size!r} s.")
        if int(state["n_rules"]) != self.n_rules:
            raise ValueError(f"The saved state has {state['n_rules']!r} rules; this "
                             f"controller has {self.n_rules}.")
        for key in ("Phi_f", "Phi"):
            if np.shape(state[key]) != (self.n_rules,):
                raise ValueError(f"The saved {key} has shape {np.shape(state[key])}; this "
                                 f"controller needs ({self.n_rules},).")
        self._estimator.restore(state)
        self._restore_history(state["U_history"], state["U_history_head"])
        self._k = int(state["step"])  # Phi and Phi_f go into the rows of step k - 1
        np.copyto(self.Phi_f, np.asarray(state["Phi_f"], dtype=float))
        np.copyto(self.Phi, np.asarray(state["Phi"], dtype=float))
        for name in _SCALAR_STATE:
            setattr(self, "_" + name, float(state[name]))
        self._saturated = bool(state["saturated"])

    def _restore_history(self, values, head) -> None:
        """Restore the U history from a ring buffer: ``values[head]`` is the newest sample,
        the ones before it, cyclically, are older."""
        values = np.asarray(values, dtype=float)
        size = self._history.size
        if values.shape != (size,):
            raise ValueError(f"The saved U history has shape {values.shape}; this "
                             f"controller needs ({size},).")
        if not 0 <= int(head) < size:
            raise ValueError(f"The saved history index {head!r} is outside 0..{size - 1}.")
        newest = int(head) + 1
        self._history.restore({"samples": [*values[newest:].tolist(),
                                            *values[:newest].tolist()]})
