r"""An independent continuous-time reference of the closed loop: the judge of the
discretisation.

The plant (3) with the forces of (56) and the controller (12)-(32) are written here once
more, from the paper's equations and not from the project's cores, as one system of delay
differential equations in the state

.. math::

    y = [x_1, x_2, x_3, x_4,\; U,\; r_f, \tilde N_f, S_f, \dot U_f,\; \Phi_f,\; \hat W,\;
         \mathcal H,\; \mathcal G,\; q_{x_1}, q_U, q_{\dot x_2}]

with the actuator force :math:`U(t - \tau)` and the compensator's :math:`U(t - \tau_n)`
taken from the solution itself (history :math:`U = 0` before :math:`t = 0`). It is
integrated by ``scipy.integrate.solve_ivp`` (DOP853, tight tolerances) with the method of
steps: segments no longer than the shortest delay, and breaks at the road's kinks, so that
on each segment the delayed force is the dense output of an earlier one. The integrals
:math:`q_s = \int_0^t s^2` give the continuous RMS values.

Continuous time has no sampling: the sensors are the plant's state and its acceleration
:math:`\dot x_2` at every instant (Remark 2), the road is the continuous bump with its exact
derivative, and the compensator sees exactly the force the plant receives
(:math:`\tau_n = \tau`, no coupling step). The rules of the FLS are enumerated in the
lattice's C order; the projection is the continuous one (the outward radial component
removed on the ball :math:`|\hat W| = W_{max}`). The force limit ``U_max`` is not modelled.
"""

from __future__ import annotations

import bisect
import itertools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from fmu_controller.parameters import ControllerParameters
from fmu_plant.quarter_car import QuarterCarParameters

#: Tolerances of the reference (DOP853).
RTOL, ATOL = 1e-10, 1e-12


@dataclass(frozen=True)
class Bump:
    """The bump of the project's default run: A/2 (1 - cos(2 pi V t / L)) on [0, L/V]."""

    amplitude: float = 0.1
    length: float = 5.0
    speed: float = 12.5

    @property
    def duration(self) -> float:
        return self.length / self.speed

    def __call__(self, t: float) -> tuple[float, float]:
        """Height [m] and its derivative [m/s] at ``t``."""
        if not 0.0 <= t <= self.duration:
            return 0.0, 0.0
        w = 2.0 * math.pi * self.speed / self.length
        half = 0.5 * self.amplitude
        return half * (1.0 - math.cos(w * t)), half * w * math.sin(w * t)

    @property
    def kinks(self) -> tuple[float, ...]:
        """Times where the road's second derivative jumps."""
        return (0.0, self.duration)


@dataclass
class ReferenceRun:
    """Samples of the continuous solution and its exact RMS values over [0, stop_time]."""

    time: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    rms: dict[str, float] = field(default_factory=dict)
    evaluations: int = 0


def _fls(params: ControllerParameters):
    """Phi(x): the normalised Gaussians (7)-(9) on the lattice of centres."""
    centres = np.array(list(itertools.product(*params.fls_centres)), dtype=float)
    scaling = np.asarray(params.fls_input_scaling, dtype=float)
    inv_width2 = 1.0 / params.fls_width ** 2

    def phi(inputs: np.ndarray) -> np.ndarray:
        d2 = np.sum((scaling * inputs - centres) ** 2, axis=1) * inv_width2
        xi = np.exp(-(d2 - d2.min()))
        return xi / xi.sum()

    return phi, len(centres)


class _Loop:
    """The right-hand side of the closed loop (see the module docstring)."""

    def __init__(self, controller: ControllerParameters | None, plant: QuarterCarParameters,
                 road, delay: float):
        self.c, self.p, self.road, self.delay = controller, plant, road, delay
        self.phi, n = _fls(controller) if controller else (None, 0)
        self.n = n
        # offsets in the state vector
        self.i_U, self.i_filters = 4, 5
        self.i_Phi_f = 9
        self.i_W = self.i_Phi_f + n
        self.i_H = self.i_W + n
        self.i_G = self.i_H + n * n
        self.i_q = self.i_G + n
        self.size = self.i_q + 3
        self.history: list = []  # (t_start, t_end, OdeSolution), in time order
        self.starts: list[float] = []
        self.U_steps: list[float] = []  # start of every solver step, in time order
        self.U_pieces: list = []  # (t_old, h, U_old, interpolation coefficients)
        if controller:
            signals = ("x1", "x2", "x2dot", "S", "Sdot")
            self.fls_index = [signals.index(s) for s in controller.fls_inputs]

    def initial_state(self) -> np.ndarray:
        y = np.zeros(self.size)
        p = self.p
        y[:4] = (p.x1_0, p.x2_0, p.x3_0, p.x4_0)
        if self.c:
            y[self.i_W:self.i_H] = np.broadcast_to(np.asarray(self.c.W_hat_initial, float),
                                                   (self.n,))
        return y

    def add_segment(self, a: float, b: float, sol) -> None:
        """Keep a solved segment: its dense output, and that of U alone for the delays."""
        self.history.append((a, b, sol.sol))
        self.starts.append(a)
        # scipy's Dop853DenseOutput, one polynomial a solver step (t_old, h, y_old, F)
        for piece in sol.sol.interpolants:
            self.U_steps.append(piece.t_old)
            self.U_pieces.append((piece.t_old, piece.h, float(piece.y_old[self.i_U]),
                                  piece.F[::-1, self.i_U].tolist()))

    def U_at(self, t: float) -> float:
        """U at an earlier time t from the history (0 before the start)."""
        if t <= 0.0:
            return 0.0
        j = bisect.bisect_right(self.U_steps, t) - 1
        t_old, h, y_old, coefficients = self.U_pieces[j]
        x = (t - t_old) / h
        if x > 1.0:  # round-off of the segment ends (t - tau for t at a break), else a bug
            if (x - 1.0) * h > 1e-9:
                raise AssertionError(f"U({t}) is not in the history yet.")
            x = 1.0
        value = 0.0  # scipy's Dop853DenseOutput evaluation, for one component
        for i, f in enumerate(coefficients):
            value = (value + f) * (x if i % 2 == 0 else 1.0 - x)
        return value + y_old

    def plant(self, t, x, force):
        p = self.p
        x1, x2, x3, x4 = x
        z, zdot = self.road(t)
        stroke = x1 - x3
        suspension = p.b_s * (x2 - x4) + p.k_s * stroke + p.k_sn * stroke ** 3
        tire = p.k_t * (x3 - z) + p.b_t * (x4 - zdot)
        return ((-suspension + force) / p.m_s, (suspension - tire - force) / p.m_u, tire)

    def rhs(self, t, y):
        c = self.c
        dy = np.zeros_like(y)
        x = y[:4]
        U = y[self.i_U]
        U_tau = self.U_at(t - self.delay) if self.delay > 0 else U
        x2dot, x4dot, _ = self.plant(t, x, U_tau if c else 0.0)
        dy[:4] = (x[1], x2dot, x[3], x4dot)
        if c:
            K, Lam, m_s, kappa = c.K, c.Lambda, c.m_s_nominal, c.kappa
            S = K * x[0] + x[1]                                   # (12)-(13)
            Sdot = K * x[1] + x2dot
            if c.delay_compensation:
                U_n = (U_tau if c.tau_nominal == self.delay
                       else self.U_at(t - c.tau_nominal) if c.tau_nominal > 0 else U)
                e_u = (U - U_n) / m_s                             # (14)
            else:
                e_u = 0.0
            r = Sdot + Lam * S + e_u                              # (15)
            N = K * x2dot + Lam * Sdot + S + r                    # (19)
            signals = (x[0], x[1], x2dot, S, Sdot)
            Phi = self.phi(np.array([signals[i] for i in self.fls_index]))
            W = y[self.i_W:self.i_H]
            Udot = -m_s * (W @ Phi + (c.k_s + 1.0) * r)           # (24)
            dy[self.i_U] = Udot                                   # (23)
            r_f, N_f, S_f, Udot_f = y[self.i_filters:self.i_filters + 4]
            dy[self.i_filters:self.i_filters + 4] = (
                np.array([r, N, S, Udot]) - y[self.i_filters:self.i_filters + 4]) / kappa  # (26)
            Phi_f = y[self.i_Phi_f:self.i_W]
            dy[self.i_Phi_f:self.i_W] = (Phi - Phi_f) / kappa
            V = (r - r_f) / kappa - N_f - Udot_f / m_s + S_f + r_f  # (28)
            n = self.n
            H = y[self.i_H:self.i_G].reshape(n, n)
            G = y[self.i_G:self.i_q]
            dy[self.i_H:self.i_G] = (-c.ell * H + np.outer(Phi_f, Phi_f)).ravel()
            dy[self.i_G:self.i_q] = -c.ell * G + Phi_f * V
            law = Phi * r
            if c.law == "ft":                                      # (31)-(32)
                O = H @ W - G  # noqa: E741 - the paper's symbol
                law = law - c.L * O - c.L * (H @ O) / max(math.sqrt(O @ O), c.O_epsilon)
            elif c.law == "emod":
                law = law - c.nu * abs(r) * W
            elif c.law == "sigma":
                law = law - c.sigma_m * W
            elif c.law == "frozen":
                law = 0.0 * law
            w2 = W @ W
            if c.law != "frozen" and w2 >= c.W_max ** 2 and W @ law > 0.0:  # Proj
                law = law - (W @ law) / w2 * W
            dy[self.i_W:self.i_H] = c.Gamma * law
            dy[self.i_q:] = (x[0] ** 2, U ** 2, x2dot ** 2)
        else:
            dy[self.i_q:] = (x[0] ** 2, 0.0, x2dot ** 2)
        return dy

    def outputs(self, t, y):
        """x1, x2, x2dot, x3, x4, stroke, tire force, U, U(t - tau) at t."""
        U = y[self.i_U] if self.c else 0.0
        U_tau = (self.U_at(t - self.delay) if self.delay > 0 else U) if self.c else 0.0
        x2dot, _, tire = self.plant(t, y[:4], U_tau)
        return (y[0], y[1], x2dot, y[2], y[3], y[0] - y[2], tire, U, U_tau)


OUTPUTS = ("body_displacement", "body_velocity", "body_acceleration", "wheel_displacement",
           "wheel_velocity", "suspension_stroke", "tire_force", "actuator_force",
           "actuator_force_delayed")


def simulate(controller: ControllerParameters | None, *, delay: float = 0.04,
             stop_time: float = 10.0, sample_step: float = 1e-3, road=None,
             plant: QuarterCarParameters | None = None, rtol: float = RTOL,
             atol: float = ATOL) -> ReferenceRun:
    """The continuous closed loop, sampled every ``sample_step`` on [0, stop_time].

    ``controller=None`` is the passive suspension. The controller's ``tau_nominal`` is
    its compensator's delay (set it to ``delay`` for the matched loop).
    """
    plant = plant or QuarterCarParameters()
    road = road or Bump()
    loop = _Loop(controller, plant, road, delay)
    delays = [d for d in (delay, controller.tau_nominal if controller else 0.0) if d > 0]
    segment = min(delays) if delays else stop_time
    breaks = {0.0, stop_time, *(k for k in road.kinks if 0.0 < k < stop_time)}
    breaks.update(j * segment for j in range(1, int(stop_time / segment) + 1)
                  if j * segment < stop_time)
    breaks = sorted(breaks)
    y = loop.initial_state()
    evaluations = 0
    for a, b in zip(breaks, breaks[1:]):
        sol = solve_ivp(loop.rhs, (a, b), y, method="DOP853", rtol=rtol, atol=atol,
                        dense_output=True)
        if not sol.success:
            raise RuntimeError(f"The reference failed on [{a}, {b}]: {sol.message}")
        evaluations += sol.nfev
        loop.add_segment(a, b, sol)
        y = sol.y[:, -1]
    n = round(stop_time / sample_step)
    time = np.arange(n + 1) * sample_step
    rows = []
    for t in time:
        j = min(bisect.bisect_right(loop.starts, t) - 1, len(loop.history) - 1)
        rows.append(loop.outputs(t, loop.history[j][2](t)))
    rows = np.array(rows)
    q = y[loop.i_q:]
    rms = {"body_displacement": math.sqrt(q[0] / stop_time),
           "actuator_force": math.sqrt(q[1] / stop_time),
           "body_acceleration": math.sqrt(q[2] / stop_time)}
    return ReferenceRun(time, {name: rows[:, i] for i, name in enumerate(OUTPUTS)}, rms,
                        evaluations)
