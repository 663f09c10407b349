r"""Adaptive laws for the FLS weights, equations (28)-(32) of the paper.

Auxiliary filtered matrices (28), with :math:`\mathcal H(0) = 0`, :math:`\mathcal G(0) = 0`:

.. math::

    \dot{\mathcal H} = -\ell\mathcal H + \Phi_f\Phi_f^T, \qquad
    \dot{\mathcal G} = -\ell\mathcal G + \Phi_f\mathcal V, \qquad
    \mathcal O = \mathcal H\hat W - \mathcal G .

If :math:`\mathcal V = W^T\Phi_f + \varepsilon_f` then
:math:`\mathcal O = -\mathcal H\tilde W + \chi` (30), :math:`\tilde W = W - \hat W`.

Adaptive laws, all with the projection of :math:`\hat W` onto the ball
:math:`|\hat W| \le W_{max}` except "frozen":

* "ft" (31)-(32): :math:`\dot{\hat W} = \Gamma\,\mathrm{Proj}(\Phi r - \mathcal M)`,
  :math:`\mathcal M = L\mathcal O + L\mathcal H\mathcal O / \max(\|\mathcal O\|, \epsilon_O)`;
* "emod": :math:`\Gamma\,\mathrm{Proj}(\Phi r - \nu |r| \hat W)`;
* "sigma": :math:`\Gamma\,\mathrm{Proj}(\Phi r - \sigma_m \hat W)`;
* "gradient": :math:`\Gamma\,\mathrm{Proj}(\Phi r)`;
* "frozen": :math:`\dot{\hat W} = 0`.

Discretisation, ``integrator`` "ab2" (second order, the default): :math:`\hat W` by the
two-step Adams-Bashforth method followed by the Euclidean projection onto the ball,

.. math::

    \hat W_{k+1} = P\left(\hat W_k + h\Gamma\left(\tfrac32 g_k - \tfrac12 g_{k-1}\right)
    \right), \qquad P(w) = w \min(1, W_{max}/|w|),

with :math:`g_k` the law's bracket at :math:`t_k` (one Euler step from :math:`t_0`, where
no :math:`g_{-1}` exists), and :math:`\mathcal H, \mathcal G` by the midpoint rule: over
:math:`[t_{k-1}, t_k]` with :math:`\Phi_f` and :math:`\mathcal V` at the middle of the
step, the means of their values at its ends, in the exact weight
:math:`(1 - e^{-\ell h})/\ell` of the forgetting kernel (local error :math:`O(h^3)`).
``integrator`` "euler" (first order): :math:`\hat W_{k+1} = P(\hat W_k + h\Gamma g_k)`,
and :math:`\mathcal H, \mathcal G` exactly for :math:`\Phi_f, \mathcal V` held at their
newest value (see :mod:`fmu_controller.filters`).
For a convex set the discrete projection is the counterpart of the continuous projection
operator that removes the outward radial component on the boundary; the two agree to
:math:`O(h^2)` per step. The guard :math:`\epsilon_O` turns the unit vector
:math:`\mathcal O/\|\mathcal O\|` into :math:`\mathcal O/\epsilon_O` inside a boundary layer,
so :math:`\mathcal M` is continuous and zero at :math:`\mathcal O = 0`.

Implementation: :math:`\mathcal H` and :math:`\mathcal G` are kept as blocks of one
augmented symmetric matrix :math:`A = [[\mathcal H, \mathcal G], [\mathcal G^T, q]]`
(:math:`q = \int e^{-\ell(t-\lambda)}\mathcal V^2 d\lambda` comes for free), so that
:math:`\mathcal O = [\mathcal H, \mathcal G]\,[\hat W; -1]` is one matrix-vector product.

Scaled representation: :math:`A = s B`. Each step multiplies the scalar :math:`s` by
:math:`e^{-\ell h}` and adds one rank-one term to :math:`B`,
:math:`B \mathrel{+}= z z^T` with :math:`z = \sqrt{c/s}\,[\Phi_f; \mathcal V]`,
:math:`c = (1 - e^{-\ell h})/\ell`: the same :math:`A_k = e^{-\ell h} A_{k-1} + c\,
[\Phi_f; \mathcal V][\Phi_f; \mathcal V]^T`, without the pass that scales all of
:math:`A` (a third of the step's work on the 65 x 65 matrix). :math:`s` enters the
coefficients of (31) instead (:math:`\mathcal O = s\,O_B`, :math:`\mathcal H\mathcal O =
s^2 B_H O_B`, :math:`|\mathcal O| = s|O_B|`), and :math:`B` is renormalised
(:math:`B \leftarrow sB`, :math:`s \leftarrow 1`) when :math:`s` falls below
:data:`RENORMALISE_BELOW`, so :math:`B` stays far from overflow. Since
:math:`z_i z_j = z_j z_i` exactly, :math:`B`, and :math:`\mathcal H = s B_H`, stay bitwise
symmetric. :attr:`H`, :attr:`G` and :attr:`O` return the true values; the state holds
them and the scaled representation itself, which loading restores exactly, so a restored
run continues bitwise like the saved one and taking a state changes nothing.

For arrays of 65 elements the Python-level overhead of a numpy call is most of its cost:
products are bound ``ndarray.dot`` methods of fixed buffers (no ``__array_function__``
dispatch as in ``np.dot``), outputs are passed positionally, and the scalar coefficients go
into their buffer with one ``struct.pack_into``.
"""

from __future__ import annotations

import math
import struct

import numpy as np

from .filters import forgetting_coefficients
from .parameters import ADAPTIVE_LAWS, INTEGRATORS, ControllerParameters

__all__ = ["FiniteTimeEstimator", "RENORMALISE_BELOW"]

_PHI, _O, _HO, _W = range(4)  # rows of the stacked update operands
#: Weights of the newest and the previous bracket of the two-step Adams-Bashforth method.
AB2_NEW, AB2_OLD = 1.5, -0.5
_pack_coefficients = struct.Struct("4d").pack_into  # native doubles = float64
_pack_pair = struct.Struct("2d").pack_into

RENORMALISE_BELOW = 1e-20
"""The scale s of H = s B is folded into B when it falls below this (every 46 s of simulated
time at ell = 1 1/s): B, O_B stay within 1e20 of the true values, far from overflow."""


class FiniteTimeEstimator:
    """Weights W_hat with the auxiliary matrices H, G and one of the adaptive laws.

    Drive it with :meth:`accumulate` (H, G over one step, from Phi_f and V) and
    :meth:`update` (O, M and one Euler step of W_hat, from Phi and r). The controller does
    both every step; a test can feed a known regression directly.

    Parameters
    ----------
    n_rules : int
        Number of weights gamma.
    step_size : float
        Step h [s].
    Gamma, L, ell : float
        Gains of (31), (32) and (28).
    law : str
        One of ``ADAPTIVE_LAWS``.
    nu, sigma_m : float
        e- and sigma-modification gains (used by their laws only).
    W_max : float
        Projection radius (inf: no projection).
    O_epsilon : float
        Guard of O / |O|.
    W_initial : float or sequence of float
        W_hat(0).
    integrator : str
        One of ``INTEGRATORS``: "ab2" or "euler" (see the module docstring).
    """

    def __init__(self, n_rules: int, step_size: float, *, Gamma: float, L: float,
                 ell: float, law: str = "ft", nu: float = 0.0, sigma_m: float = 0.0,
                 W_max: float = math.inf, O_epsilon: float = 1e-6,
                 W_initial: float | np.ndarray = 0.0, integrator: str = "ab2"):
        if law not in ADAPTIVE_LAWS:
            raise ValueError(f"Unknown adaptive law {law!r}; expected one of {ADAPTIVE_LAWS}.")
        self.integrator = integrator
        self.n_rules = int(n_rules)
        self.step_size = float(step_size)
        self.Gamma, self.L, self.ell = float(Gamma), float(L), float(ell)
        self.law = law
        self.nu, self.sigma_m = float(nu), float(sigma_m)
        self.W_max, self.O_epsilon = float(W_max), float(O_epsilon)
        self._W_initial = np.broadcast_to(np.asarray(W_initial, dtype=float),
                                          (self.n_rules,)).copy()
        self._decay, self._weight = forgetting_coefficients(self.ell, self.step_size)
        self._h_Gamma = self.step_size * self.Gamma

        n = self.n_rules
        # B = [[B_H, B_G], [B_G^T, B_q]] with [[H, G], [G^T, q]] = scale * B (see above).
        self._B = np.zeros((n + 1, n + 1))
        self._B_H, self._B_G, self._B_HG = self._B[:n, :n], self._B[:n, n], self._B[:n, :]
        self._scale = 1.0
        self._z = np.zeros(n + 1)  # sqrt(c / scale) [Phi_f; V]
        self._z_head, self._z_items = self._z[:n], memoryview(self._z)
        # sqrt(c / scale) in a 0-d array: numpy converts a Python float operand every call
        self._root = np.zeros(())
        self._root_item = memoryview(self._root)
        self._z_column, self._z_row = self._z.reshape(n + 1, 1), self._z.reshape(1, n + 1)
        self._rank_one = np.zeros((n + 1, n + 1))
        # Rows [Phi, O_B, H_B O_B, W_hat] combined in one dot product; column n holds the
        # -1 of [W_hat; -1] in the W_hat row and zeros elsewhere. O = O_scale * O_B, with
        # O_scale the scale at the last compute (O_B = [B_H, B_G] [W_hat; -1]).
        self._rows = np.zeros((4, n + 1))
        self._W_augmented, self._O_B_augmented = self._rows[_W], self._rows[_O]
        self._Phi, self._O_B, self._HO_B, self._W_hat = (self._rows[i, :n]
                                                         for i in (_PHI, _O, _HO, _W))
        self._O_scale = 1.0
        self._operands = self._rows[:, :n]
        self._coefficients = np.zeros(4)
        self._coefficient_bytes = memoryview(self._coefficients).cast("B")
        self._increment = np.zeros(n)
        # Adams-Bashforth: the Euler increments h Gamma g of this and the previous step, in
        # two rows that take turns, and the weights that combine them, per turn.
        self._increments = np.zeros((2, n))
        # per turn: (the row of this step's increment, the weights' bound dot method)
        self._ab2_turns = ((self._increments[0], np.array([AB2_NEW, AB2_OLD]).dot),
                           (self._increments[1], np.array([AB2_OLD, AB2_NEW]).dot))
        # The midpoint rule's weights of the two ends of Phi_f, set per step.
        self._ends_weights = np.zeros(2)
        self._ends_weight_bytes = memoryview(self._ends_weights).cast("B")
        self._ends_dot = self._ends_weights.dot
        # Bound ndarray.dot methods (they skip the __array_function__ dispatch of np.dot).
        self._outer = self._z_column.dot  # (z_column).dot(z_row, out)
        self._B_HG_dot = self._B_HG.dot
        self._combine = self._coefficients.dot
        self.O_norm = 0.0
        self.lambda_min_H = 0.0
        self._W_hat_view = self._W_hat.view()
        self._W_hat_view.flags.writeable = False
        self.reset()

    @classmethod
    def from_parameters(cls, params: ControllerParameters,
                        step_size: float) -> FiniteTimeEstimator:
        """Build the estimator of a controller from its (valid) parameters."""
        return cls(params.n_rules, step_size, Gamma=params.Gamma, L=params.L, ell=params.ell,
                   law=params.law, nu=params.nu, sigma_m=params.sigma_m, W_max=params.W_max,
                   O_epsilon=params.O_epsilon, W_initial=np.asarray(params.W_hat_initial),
                   integrator=params.integrator)

    @property
    def integrator(self) -> str:
        """The discretisation of (31) and (28): "ab2" or "euler" (``INTEGRATORS``)."""
        return self._integrator

    @integrator.setter
    def integrator(self, value: str) -> None:
        if value not in INTEGRATORS:
            raise ValueError(f"Unknown integrator {value!r}; expected one of {INTEGRATORS}.")
        self._integrator, self._ab2 = value, value == "ab2"

    # --- read-only views -------------------------------------------------------------------
    @property
    def W_hat(self) -> np.ndarray:
        """Current weight estimate (read-only view, updated in place)."""
        return self._W_hat_view

    @property
    def H(self) -> np.ndarray:
        """Auxiliary matrix H (28) (a new array)."""
        return self._B_H * self._scale

    @property
    def G(self) -> np.ndarray:
        """Auxiliary vector G (28) (a new array)."""
        return self._B_G * self._scale

    @property
    def O(self) -> np.ndarray:  # noqa: E743 - the paper's symbol
        """O = H W_hat - G (28) as computed by the last :meth:`compute_O` (a new array)."""
        return self._O_B * self._O_scale

    @property
    def W_norm(self) -> float:
        """Euclidean norm of W_hat (the projection test of :meth:`update` computes it)."""
        if self._W_norm is None:
            self._W_norm = math.sqrt(float(self._W_hat.dot(self._W_hat)))
        return self._W_norm

    # --- the algorithm --------------------------------------------------------------------
    def reset(self) -> None:
        """Return to H = 0, G = 0, W_hat = W_hat(0)."""
        self._B.fill(0.0)
        self._scale = self._O_scale = 1.0
        self._rows.fill(0.0)
        self._W_hat[:] = self._W_initial
        self._W_norm = None
        self._W_augmented[self.n_rules] = -1.0
        self._increments.fill(0.0)
        self._updates = 0  # W_hat updates since the reset (the first one is an Euler step)
        self.O_norm = 0.0
        self.lambda_min_H = 0.0

    def accumulate(self, Phi_f: np.ndarray, V: float) -> None:
        """Advance H and G (28) over one step with Phi_f and V held at the values given (the
        "euler" integrator)."""
        scale = self._scale * self._decay  # H, G and q decay (exactly for held Phi_f, V)
        if scale < RENORMALISE_BELOW:
            np.multiply(self._B, scale, self._B)
            scale = 1.0
        self._scale = scale
        root = math.sqrt(self._weight / scale)
        self._root_item[()] = root
        np.multiply(Phi_f, self._root, self._z_head)
        self._z_items[self.n_rules] = root * V
        self._outer(self._z_row, self._rank_one)  # (c / scale) [Phi_f; V] [Phi_f; V]^T
        np.add(self._B, self._rank_one, self._B)

    def accumulate_midpoint(self, Phi_f_ends: np.ndarray, V: float, V_before: float) -> None:
        """Advance H and G (28) over one step by the midpoint rule (the "ab2" integrator):
        with the means of Phi_f at both ends of the step (the two rows of ``Phi_f_ends``, in
        either order) and of V (``V_before`` at its start, ``V`` at its end)."""
        scale = self._scale * self._decay
        if scale < RENORMALISE_BELOW:
            np.multiply(self._B, scale, self._B)
            scale = 1.0
        self._scale = scale
        half = 0.5 * math.sqrt(self._weight / scale)
        _pack_pair(self._ends_weight_bytes, 0, half, half)
        self._ends_dot(Phi_f_ends, self._z_head)  # half (Phi_f,k-1 + Phi_f,k)
        self._z_items[self.n_rules] = half * (V + V_before)
        self._outer(self._z_row, self._rank_one)
        np.add(self._B, self._rank_one, self._B)

    def _compute_O_B(self) -> None:
        """O_B = [B_H, B_G] [W_hat; -1], so that O = scale O_B (28), and |O|."""
        O_B, scale = self._O_B, self._scale
        self._B_HG_dot(self._W_augmented, O_B)
        self._O_scale = scale
        self.O_norm = scale * math.sqrt(O_B.dot(O_B))

    def compute_O(self) -> np.ndarray:
        """Compute O = H W_hat - G (28) and its norm; returns O (a new array)."""
        self._compute_O_B()
        return self.O

    def update(self, Phi: np.ndarray, r: float) -> None:
        """Compute O, then advance W_hat by one step of the selected law (31), Adams-Bashforth
        or Euler (the ``integrator``).

        Parameters
        ----------
        Phi : ndarray
            Regressor Phi(x(t_k)) (unfiltered).
        r : float
            Error signal r(t_k) (15) [m/s^2].
        """
        self._compute_O_B()
        scale, O_norm = self._scale, self.O_norm
        law = self.law
        if law == "frozen":
            return
        if Phi is not self._Phi:
            np.copyto(self._Phi, Phi)
        h_Gamma = self._h_Gamma
        c_Phi = h_Gamma * r  # the gradient term Gamma Phi r, common to all laws
        if law == "ft":  # (31)-(32): -Gamma M = -Gamma L (O + H O / |O|)
            self._B_HG_dot(self._O_B_augmented, self._HO_B)  # [B_H, B_G] [O_B; 0]
            c_O = -h_Gamma * self.L * scale  # O = scale O_B, H O = scale^2 B_H O_B
            c_HO = -h_Gamma * self.L * scale * scale / max(O_norm, self.O_epsilon)
            c_W = 0.0
        else:
            c_O = c_HO = 0.0
            if law == "emod":
                c_W = -h_Gamma * self.nu * abs(r)
            elif law == "sigma":
                c_W = -h_Gamma * self.sigma_m
            else:  # "gradient"
                c_W = 0.0
        _pack_coefficients(self._coefficient_bytes, 0, c_Phi, c_O, c_HO, c_W)
        W_hat = self._W_hat
        if not self._ab2:
            self._combine(self._operands, self._increment)
        else:  # h Gamma g_k into the row of this turn, then 3/2 of it - 1/2 of the other
            updates = self._updates
            row, weights_dot = self._ab2_turns[updates & 1]
            if updates:
                self._combine(self._operands, row)
                weights_dot(self._increments, self._increment)
            else:  # the first step: Euler
                self._combine(self._operands, self._increment)
                np.copyto(row, self._increment)
            self._updates = updates + 1
        np.add(W_hat, self._increment, W_hat)
        self._W_norm = None
        if self.W_max < math.inf:
            squared_norm = float(W_hat.dot(W_hat))
            if squared_norm > self.W_max * self.W_max:
                np.multiply(W_hat, self.W_max / math.sqrt(squared_norm), W_hat)
            else:
                self._W_norm = math.sqrt(squared_norm)

    def leakage(self) -> np.ndarray:
        """The finite-time leakage M (32) at the current O (a new array)."""
        O = self.O
        HO = self.H @ O
        return self.L * O + self.L * HO / max(self.O_norm, self.O_epsilon)

    def refresh_lambda_min(self) -> float:
        """Evaluate and hold lambda_min(H) (PE monitor of Remark 5)."""
        self.lambda_min_H = self._scale * float(np.linalg.eigvalsh(self._B_H)[0])
        return self.lambda_min_H

    # --- state ----------------------------------------------------------------------------
    def snapshot(self) -> dict:
        """Copies of H, G, the corner q of the augmented matrix, W_hat, O and held scalars
        (the true values), and the scaled representation they come from (``B``, ``scale``,
        ``O_B``, ``O_scale``), which :meth:`restore` restores exactly, so that a
        restored run continues bitwise like this one. Taking a state changes nothing."""
        n, scale = self.n_rules, self._scale
        return {"H": self._B_H * scale, "G": self._B_G * scale,
                "V_energy": float(self._B[n, n] * scale), "W_hat": self._W_hat.copy(),
                "O": self._O_B * self._O_scale, "O_norm": self.O_norm,
                "lambda_min_H": self.lambda_min_H,
                "B": self._B.copy(), "scale": scale, "O_B": self._O_B.copy(),
                "O_scale": self._O_scale, "W_hat_increments": self._increments.copy(),
                "W_hat_updates": self._updates}

    def restore(self, state: dict) -> None:
        """Restore a state saved by :meth:`snapshot` (shapes must match). Without the
        scaled representation (a state written by hand) the true values are loaded."""
        n = self.n_rules
        arrays = {}
        for key, shape in (("H", (n, n)), ("G", (n,)), ("W_hat", (n,)), ("O", (n,)),
                           ("B", (n + 1, n + 1)), ("O_B", (n,))):
            if key not in state and key in ("B", "O_B"):
                continue
            arrays[key] = np.asarray(state[key], dtype=float)
            if arrays[key].shape != shape:
                raise ValueError(f"The saved {key} has shape {arrays[key].shape}; this "
                                 f"estimator needs {shape}.")
        if "B" in arrays and "O_B" in arrays:
            self._B[...] = arrays["B"]
            self._O_B[...] = arrays["O_B"]
            self._scale, self._O_scale = float(state["scale"]), float(state["O_scale"])
        else:
            self._scale = self._O_scale = 1.0
            self._B_H[...] = arrays["H"]
            self._B_G[...] = arrays["G"]
            self._B[n, :n] = arrays["G"]
            self._B[n, n] = float(state["V_energy"])
            self._O_B[...] = arrays["O"]
        self._W_hat[...] = arrays["W_hat"]
        self._W_norm = None
        increments = np.asarray(state.get("W_hat_increments", np.zeros((2, n))), dtype=float)
        if increments.shape != (2, n):
            raise ValueError(f"The saved W_hat_increments has shape {increments.shape}; this "
                             f"estimator needs {(2, n)}.")
        self._increments[...] = increments
        self._updates = int(state.get("W_hat_updates", 0))
        self.O_norm = float(state["O_norm"])
        self.lambda_min_H = float(state["lambda_min_H"])
