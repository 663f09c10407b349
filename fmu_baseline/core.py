r"""Sampled-data baseline controller: a law of :mod:`fmu_baseline.laws` acting on the
measured state, or on the state predicted over the loop delay (:mod:`fmu_baseline.predictor`).

One call of :meth:`BaselineCore.step` advances from :math:`t_k` to :math:`t_{k+1}`. With
the plant's outputs at :math:`t_k` -- :math:`x_1, x_2, x_3, x_4` and the tire force
:math:`F` --

1. the state :math:`\xi_k = [x_1 - x_3, x_2, \delta, x_4]`, the tire deflection
   :math:`\delta` reconstructed from :math:`F` (:mod:`fmu_baseline.tire`);
2. :math:`\hat \xi = \hat \xi(t_k + \tau_p)` with the predictor on, :math:`\hat \xi = \xi_k`
   off;
3. :math:`U_{k+1} = \mathrm{clip}(\mathrm{law}(\hat \xi), -U_{max}, U_{max})`;
4. :math:`U_{k+1}` joins the command window of the predictor.

The output after the step is :math:`U_{k+1}`, the command for the step that starts at
:math:`t_{k+1}`; it does not depend on the measurements at :math:`t_{k+1}` (no direct
feedthrough). Before the first step the command is :math:`U_0 = 0`. Time is
:math:`t_0 + k h` from an integer counter.
"""

from __future__ import annotations

import math

import numpy as np

from fmu_common.errors import DivergenceError, StepError

from .laws import law_of
from .model import linear_model
from .parameters import BaselineParameters
from .predictor import StatePredictor
from .tire import TireDeflection

__all__ = ["BaselineCore", "BaselineDivergenceError", "BaselineStepError",
           "STEP_SIZE_RELATIVE_TOLERANCE"]

STEP_SIZE_RELATIVE_TOLERANCE = 1e-9
"""A step size within this relative tolerance of the fixed one is accepted."""


class BaselineStepError(StepError):
    """A step with another step size than the first, or non-finite measurements; the state
    is left untouched."""


class BaselineDivergenceError(DivergenceError):
    """A step gave a non-finite force (the closed loop diverged); the state is unchanged."""


class BaselineCore:
    """The baseline controller of ``params`` for the step ``step_size`` [s].

    Parameters
    ----------
    params : BaselineParameters
        Checked on construction.
    step_size : float
        The fixed communication step h [s], finite and > 0.
    start_time : float
        t0 [s].
    """

    def __init__(self, params: BaselineParameters, step_size: float, start_time: float = 0.0):
        self.params = params.check()
        if not (math.isfinite(step_size) and step_size > 0):
            raise BaselineStepError(f"The step size must be a finite number > 0 s, got "
                                    f"{step_size!r}.")
        self.step_size = float(step_size)
        self.start_time = float(start_time)
        self._law = law_of(self.params)
        self._limit = self.params.U_max
        self.tire = TireDeflection(self.params.k_t_nominal, self.params.b_t_nominal,
                                   self.step_size)
        self.predictor = None
        if self.params.predictor:
            A, B, _ = linear_model(*self.params.model)
            self.predictor = StatePredictor(A, B, self.params.tau_nominal, self.step_size,
                                            self.params.force_ramps)
        self.reset()

    def reset(self) -> None:
        """Back to the start: U = 0, no command history."""
        self.U = 0.0
        """The command U(t_k) for the step that starts now [N]."""
        self.U_unlimited = 0.0
        """The law's force before the limit, of the last step [N]."""
        self.x_used = np.zeros(4)
        """The state xi the law acted on in the last step (predicted or measured)."""
        self.tire_deflection = 0.0
        """The tire deflection reconstructed at the last step's measurements [m]."""
        self.step_count = 0
        self.tire.road = None
        if self.predictor is not None:
            self.predictor.window[:] = 0.0

    @property
    def time(self) -> float:
        """t_k = t0 + k h."""
        return self.start_time + self.step_count * self.step_size

    def step(self, x1: float, x2: float, x3: float, x4: float, tire_force: float,
             step_size: float | None = None) -> float:
        """Advance one step with the plant's outputs at t_k; return U(t_k+1)."""
        if step_size is not None and not math.isclose(
                step_size, self.step_size, rel_tol=STEP_SIZE_RELATIVE_TOLERANCE):
            raise BaselineStepError(f"The step size {step_size!r} s differs from the "
                                    f"controller's fixed step {self.step_size!r} s.")
        if not math.isfinite(x1 + x2 + x3 + x4 + tire_force):  # NaN or inf in any
            raise BaselineStepError(f"Non-finite measurement (x1, x2, x3, x4, F) = "
                                    f"{(x1, x2, x3, x4, tire_force)!r}.")
        road = self.tire.road
        delta = self.tire.update(x3, x4, tire_force)
        xi = np.array((x1 - x3, x2, delta, x4))
        x_used = self.predictor.predict(xi) if self.predictor is not None else xi
        force = self._law(x_used)
        if not math.isfinite(force):
            self.tire.road = road
            raise BaselineDivergenceError(f"The law gave a non-finite force {force!r} at "
                                          f"t = {self.time!r} s.")
        command = min(max(force, -self._limit), self._limit)
        if self.predictor is not None:
            self.predictor.push(command)
        self.U, self.U_unlimited, self.x_used = command, force, x_used
        self.tire_deflection = delta
        self.step_count += 1
        return command

    def diagnostics(self) -> tuple[float, ...]:
        """(U, U_unlimited, tire_deflection, x_used[0..3]) after the last step."""
        return (self.U, self.U_unlimited, self.tire_deflection, *self.x_used.tolist())

    # -- state ---------------------------------------------------------------------------
    def snapshot(self) -> dict:
        """Everything needed to continue identically (JSON-friendly values)."""
        return {"step": self.step_count, "step_size": self.step_size, "U": self.U,
                "U_unlimited": self.U_unlimited, "x_used": self.x_used.tolist(),
                "tire_deflection": self.tire_deflection, "road": self.tire.road,
                "window": (self.predictor.window.tolist() if self.predictor is not None
                           else None)}

    def restore(self, state: dict) -> None:
        """Restore what :meth:`snapshot` returned (for the same parameters and step)."""
        if not math.isclose(float(state["step_size"]), self.step_size,
                            rel_tol=STEP_SIZE_RELATIVE_TOLERANCE):
            raise ValueError(f"The saved state is for the step {state['step_size']!r} s; this "
                             f"controller steps {self.step_size!r} s.")
        window = state["window"]
        if (window is None) != (self.predictor is None) or (
                window is not None and len(window) != len(self.predictor.window)):
            raise ValueError("The saved command window does not fit this controller's "
                             "predictor (another delay or predictor setting).")
        self.step_count = int(state["step"])
        self.U, self.U_unlimited = float(state["U"]), float(state["U_unlimited"])
        self.x_used = np.array(state["x_used"], dtype=float)
        self.tire_deflection = float(state["tire_deflection"])
        self.tire.road = None if state["road"] is None else float(state["road"])
        if window is not None:
            self.predictor.window[:] = window
