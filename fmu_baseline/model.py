r"""The quarter car linearised about its static equilibrium, in coordinates relative to
the road, and its exact discretisation.

State :math:`\xi = [x_1 - x_3,\ x_2,\ x_3 - z_r,\ x_4]` (suspension stroke, body velocity,
tire deflection, wheel velocity), input the applied actuator force :math:`U_\tau`
(positive pushes the body up), disturbance the road velocity :math:`\dot z_r`:

.. math::

    \dot \xi = A \xi + B U_\tau + E \dot z_r, \qquad
    A = \begin{bmatrix} 0 & 1 & 0 & -1 \\
        -k_s/m_s & -b_s/m_s & 0 & b_s/m_s \\
        0 & 0 & 0 & 1 \\
        k_s/m_u & b_s/m_u & -k_t/m_u & -(b_s + b_t)/m_u \end{bmatrix},
    \quad B = \begin{bmatrix} 0 \\ 1/m_s \\ 0 \\ -1/m_u \end{bmatrix},
    \quad E = \begin{bmatrix} 0 \\ 0 \\ -1 \\ b_t/m_u \end{bmatrix}

-- equations (3) and (56) of the paper with the cubic spring term dropped (its slope is
zero at the equilibrium). A road of constant height is the equilibrium :math:`\xi = 0`
whatever the height. Over a step of length :math:`h` with the force held and the road
level, :math:`\xi_{k+1} = \Phi \xi_k + \Gamma U`, :math:`\Phi = e^{Ah}`,
:math:`\Gamma = \int_0^h e^{As} ds\, B`, both read off one exponential of the augmented
matrix :math:`\begin{bmatrix} A & B \\ 0 & 0 \end{bmatrix} h` (Van Loan), computed here
in numpy by scaling and squaring of its Taylor series (no scipy inside an FMU).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["discretise", "expm", "linear_model"]

#: The scaled matrix of :func:`expm` has a norm at most this (2-norm bound via the 1-norm).
_SCALED_NORM = 0.5
#: Most Taylor terms summed: at norm <= 0.5 the 30th term is below 1e-40 of the first.
_MAX_TERMS = 30


def linear_model(m_s: float, m_u: float, b_s: float, k_s: float, k_t: float,
                 b_t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, E)`` of the module docstring, shapes (4, 4), (4, 1), (4, 1)."""
    A = np.array([[0.0, 1.0, 0.0, -1.0],
                  [-k_s / m_s, -b_s / m_s, 0.0, b_s / m_s],
                  [0.0, 0.0, 0.0, 1.0],
                  [k_s / m_u, b_s / m_u, -k_t / m_u, -(b_s + b_t) / m_u]])
    B = np.array([[0.0], [1.0 / m_s], [0.0], [-1.0 / m_u]])
    E = np.array([[0.0], [0.0], [-1.0], [b_t / m_u]])
    return A, B, E


def expm(M: np.ndarray) -> np.ndarray:
    r"""The matrix exponential :math:`e^M` by scaling and squaring:
    :math:`e^M = (e^{M/2^s})^{2^s}` with :math:`\|M\|_1 / 2^s \le 1/2` and
    :math:`e^{M/2^s}` summed from its Taylor series until the terms stop mattering in
    double precision (agrees with ``scipy.linalg.expm`` to round-off, tested)."""
    M = np.asarray(M, dtype=float)
    norm = float(np.abs(M).sum(axis=0).max()) if M.size else 0.0
    if not math.isfinite(norm):
        raise ValueError(f"expm: the matrix has non-finite entries (1-norm {norm!r}).")
    squarings = max(0, math.ceil(math.log2(norm / _SCALED_NORM))) if norm > 0 else 0
    X = M / 2.0 ** squarings
    result = np.eye(len(M))
    term = np.eye(len(M))
    for i in range(1, _MAX_TERMS + 1):
        term = term @ X / i
        result = result + term
        if np.abs(term).max() <= np.finfo(float).eps * np.abs(result).max() * 1e-3:
            break
    for _ in range(squarings):
        result = result @ result
    return result


def discretise(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    r"""``(Phi, Gamma)``: the exact step of length ``h`` with the input held (Van Loan)."""
    n, m = B.shape
    augmented = np.zeros((n + m, n + m))
    augmented[:n, :n], augmented[:n, n:] = A, B
    F = expm(augmented * h)
    return F[:n, :n], F[:n, n:]


def discretise_ramp(A: np.ndarray, B: np.ndarray,
                    h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""``(Phi, Gamma0, Gamma1)``: the exact step of length ``h`` of a single input that
    goes as a line from :math:`u_0` to :math:`u_1`,
    :math:`x(h) = \Phi x(0) + \Gamma_0 u_0 + \Gamma_1 (u_1 - u_0)` with
    :math:`\Gamma_1 = \int_0^h e^{A(h-s)} B\, s/h\, ds` (Van Loan: the input and its slope
    as two more states)."""
    n = len(A)
    augmented = np.zeros((n + 2, n + 2))
    augmented[:n, :n], augmented[:n, n] = A, B[:, 0]
    augmented[n, n + 1] = 1.0 / h
    F = expm(augmented * h)
    return F[:n, :n], F[:n, n:n + 1], F[:n, n + 1:n + 2]
