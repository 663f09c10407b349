"""FMI 2.0 co-simulation slave ``SuspensionController``: a thin wrapper over
:class:`fmu_controller.core.AdaptiveSuspensionController`.

Timing. A ``doStep`` from t_k to t_k+1 uses the sensor inputs set for it
(x1, x2, dx2/dt at t_k, held over the step) and leaves ``actuator_force`` =
U(t_k+1), the command for the next step; the diagnostic outputs are the
values computed during the step just taken. No output depends on the inputs
set after the step (no direct feedthrough).

Delay compensation and the coupling step. The plant's acceleration output at
t_k is the result of its last step, evaluated with the force at the end of that
step. The compensator (14) therefore uses the delay
``tau_nominal + coupling_delay_steps * h``: ``coupling_delay_steps = 1``
(default) is right when the force is held over each step and the plant is read
after its step (the force commanded at t_j then appears in the measured
acceleration at t_j + tau + h); 0 when the plant receives the delayed force as a
straight line over each step, whose end value is U(t_k - tau) (the project's
master and SSP export, which set it), or when the acceleration is measured at
the instant the delayed force is applied. Inside the engine the same number is
``coupling_steps`` = ``coupling_steps_for(force_ramps)``; the table of the public and
internal names of this fact is in :mod:`cosim.engine.delay` ("One fact, its names").

The step itself is the shared outline of :class:`fmu_common.core_slave.CoreSlave`.
"""

from __future__ import annotations

import numpy as np

from fmu_common.core_slave import CoreSlave, force_limit
from fmu_common.slave import Variable
from fmu_controller.core import AdaptiveSuspensionController
from fmu_controller.errors import ControllerConfigurationError
from fmu_controller.parameters import ControllerParameters

_D = ControllerParameters()

#: Number of ``W_hat[i]`` outputs (the paper's 64 rules; a larger FLS shows its first 64).
N_WEIGHT_OUTPUTS = 64


def _csv(values) -> str:
    return ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in values)


# The interface as a table (fmu_common.slave.Variable), one variable an entry: data, whose
# repeated shape is the table's.
_PARAMETERS = (
    Variable("K", "Real", "parameter", _D.K, "Gain K of S = K e1 + de1/dt (13), > 0", "1/s",
             min=0.0),
    Variable("Lambda", "Real", "parameter", _D.Lambda,
             "Gain Lambda of r = dS/dt + Lambda S + e_u (15), > 0", "1/s", min=0.0),
    Variable("k_s", "Real", "parameter", _D.k_s,
             "Feedback gain k_s of (24), > 0 (not the spring stiffness)", "1/s", min=0.0),
    Variable("kappa", "Real", "parameter", _D.kappa, "Time constant kappa of the filters (26), > 0",
             "s", min=0.0),
    Variable("ell", "Real", "parameter", _D.ell, "Forgetting rate ell of H and G (28), > 0",
             "1/s", min=0.0),
    Variable("Gamma", "Real", "parameter", _D.Gamma, "Adaptation gain Gamma of (31), >= 0",
             "1/s2", min=0.0),
    Variable("L", "Real", "parameter", _D.L, "Finite-time leakage gain L of (32), >= 0", "1",
             min=0.0),
    Variable("m_s_nominal", "Real", "parameter", _D.m_s_nominal,
             "Nominal sprung mass in (14) and (24), > 0", "kg", min=0.0),
    Variable("tau_nominal", "Real", "parameter", _D.tau_nominal,
             "Nominal actuator input delay of the compensator (14), >= 0", "s", min=0.0),
    Variable("coupling_delay_steps", "Integer", "parameter", 1,
             "Communication steps by which the force in the acceleration input lags the delayed "
             "command, added to tau_nominal in (14): 1 when the plant holds the force over a "
             "step and is read after it, 0 when it receives the force as a line over the step "
             "(the project's master sets it), >= 0"),
    Variable("law", "String", "parameter", _D.law,
             "Adaptive law: ft (31)-(32), emod, sigma, gradient or frozen"),
    Variable("delay_compensation", "Boolean", "parameter", _D.delay_compensation,
             "Delay compensation e_u (14) on; false sets e_u = 0 in (15)"),
    Variable("nu", "Real", "parameter", _D.nu, "e-modification gain nu, >= 0", "s3/m", min=0.0),
    Variable("sigma_m", "Real", "parameter", _D.sigma_m, "sigma-modification gain, >= 0", "s",
             min=0.0),
    Variable("fls_inputs", "String", "parameter", _csv(_D.fls_inputs),
             "Comma-separated FLS inputs from x1, x2, x2dot, S, Sdot"),
    Variable("fls_centres", "String", "parameter", _csv(_D.fls_centres[0]),
             "Gaussian centres per input on the scaled input: one comma-separated list for "
             "every input, or one list per input separated by semicolons"),
    Variable("fls_width", "Real", "parameter", _D.fls_width,
             "Width sigma of the Gaussian exp(-|x - c|^2/sigma^2) of (7), > 0", "1", min=0.0),
    Variable("fls_input_scaling", "String", "parameter", _csv(_D.fls_input_scaling),
             "Comma-separated scale factor per FLS input (one value applies to all), > 0"),
    Variable("W_hat_initial", "Real", "parameter", 0.0, "Initial FLS weight of every rule",
             "m/s3"),
    Variable("W_max", "Real", "parameter", _D.W_max, "Radius of the projection ball of W_hat, > 0",
             "m/s3", min=0.0),
    Variable("O_epsilon", "Real", "parameter", _D.O_epsilon,
             "Guard of O/|O| in (32): O/max(|O|, O_epsilon), > 0", "m/s2", min=0.0),
    Variable("U_max", "Real", "parameter", 0.0,
             "Actuator force limit with anti-windup of (23); 0 switches the limit off, >= 0",
             "N", min=0.0),
    Variable("pe_check_interval", "Real", "parameter", _D.pe_check_interval,
             "Interval between evaluations of lambda_min(H) (Remark 5), > 0", "s", min=0.0),
    Variable("filter_hold", "String", "parameter", _D.filter_hold,
             "Discretisation of the filters (26): foh or zoh"),
    Variable("integrator", "String", "parameter", _D.integrator,
             "Discretisation of U (23), W_hat (31) and H, G (28): ab2 (second order) or euler "
             "(first order)"),
)

_INPUTS = (
    Variable("body_displacement", "Real", "input", 0.0, "Measured body displacement x1", "m"),
    Variable("body_velocity", "Real", "input", 0.0, "Measured body velocity x2", "m/s"),
    Variable("body_acceleration", "Real", "input", 0.0, "Measured body acceleration dx2/dt",
             "m/s2"),
)

_OUTPUTS = (
    Variable("actuator_force", "Real", "output", None,
             "Force command U (23) for the step that starts now", "N"),
    Variable("actuator_force_rate", "Real", "output", None, "dU/dt (24) of the last step", "N/s"),
    Variable("S", "Real", "output", None, "Filtered error S (13) of the last step", "m/s"),
    Variable("r", "Real", "output", None, "Error signal r (15) of the last step", "m/s2"),
    Variable("e_u", "Real", "output", None, "Delay compensator e_u (14) of the last step", "m/s2"),
    Variable("regression_target", "Real", "output", None,
             "Regression target V (28) of the last step", "m/s3"),
    Variable("W_norm", "Real", "output", None, "Norm of the FLS weight estimate W_hat", "m/s3",
             min=0.0),
    Variable("O_norm", "Real", "output", None, "Norm of O = H W_hat - G (28)", "m/s2", min=0.0),
    Variable("lambda_min_H", "Real", "output", None,
             "Smallest eigenvalue of H (28): > 0 means the regressor is persistently exciting "
             "(Remark 5); refreshed every pe_check_interval", "s"),
    *(Variable(f"W_hat[{i + 1}]", "Real", "output", None, f"FLS weight estimate of rule {i + 1}",
               "m/s3") for i in range(N_WEIGHT_OUTPUTS)),
)


def _floats(name: str, text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ControllerConfigurationError(
            [f"Parameter {name} = {text!r} is not a comma-separated list of numbers."]) from None
    if not values:
        raise ControllerConfigurationError([f"Parameter {name} = {text!r} is empty."])
    return values


class SuspensionController(CoreSlave):
    """Adaptive finite-time fuzzy active-suspension controller with input-delay compensation."""

    description = ("Adaptive finite-time fuzzy active-suspension controller with predictor-style "
                   "input-delay compensation (eqs. 12-32 of the paper)")

    VARIABLES = _PARAMETERS + _INPUTS + _OUTPUTS
    STEP_INPUTS = tuple(v.name for v in _INPUTS)  # x1, x2, dx2/dt: the core's order
    HELD = "the last force command is held"
    FIXED_STEP = ("The controller's filters are discretised for the step of its first doStep "
                  "(canHandleVariableCommunicationStepSize = false).")

    def __init__(self, **kwargs):
        self._weights = np.zeros(N_WEIGHT_OUTPUTS)
        super().__init__(**kwargs)
        self.params: ControllerParameters | None = None
        self.core: AdaptiveSuspensionController | None = None

    def custom_getter(self, var: Variable):
        if var.name.startswith("W_hat["):
            i = int(var.name[6:-1]) - 1
            return lambda: float(self._weights[i])
        return None

    # -- parameters --------------------------------------------------------------------
    def controller_parameters(self) -> ControllerParameters:
        """Parse the FMU parameters into :class:`ControllerParameters` and check them."""
        inputs = tuple(s.strip() for s in str(self.fls_inputs).split(",") if s.strip())
        n = len(inputs)
        parts = [p for p in str(self.fls_centres).split(";") if p.strip()]
        centres = tuple(_floats("fls_centres", p) for p in parts)
        if len(centres) == 1:
            centres = centres * n
        scaling = _floats("fls_input_scaling", str(self.fls_input_scaling))
        if len(scaling) == 1:
            scaling = scaling * n
        problems = []
        if not (isinstance(self.coupling_delay_steps, int) and self.coupling_delay_steps >= 0):
            problems.append(f"Parameter coupling_delay_steps = {self.coupling_delay_steps!r} is "
                            f"out of range: it must be an integer >= 0.")
        U_max, limit_problems = force_limit(self.U_max)
        problems += limit_problems
        params = ControllerParameters(
            K=self.K, Lambda=self.Lambda, k_s=self.k_s, kappa=self.kappa, ell=self.ell,
            Gamma=self.Gamma, L=self.L, m_s_nominal=self.m_s_nominal,
            tau_nominal=self.tau_nominal, law=str(self.law),
            delay_compensation=bool(self.delay_compensation), nu=self.nu, sigma_m=self.sigma_m,
            fls_inputs=inputs, fls_centres=centres, fls_width=self.fls_width,
            fls_input_scaling=scaling, W_hat_initial=self.W_hat_initial, W_max=self.W_max,
            O_epsilon=self.O_epsilon, U_max=U_max,
            pe_check_interval=self.pe_check_interval, filter_hold=str(self.filter_hold),
            integrator=str(self.integrator))
        problems += params.validate()
        if problems:
            raise ControllerConfigurationError(problems)
        return params

    # -- FMI ---------------------------------------------------------------------------
    def initialize(self) -> None:
        self.params = self.controller_parameters()
        self.core = None  # built at the first step, when the step size is known
        self._weights[:] = 0.0
        self._weights[: min(N_WEIGHT_OUTPUTS, self.params.n_rules)] = np.broadcast_to(
            np.asarray(self.params.W_hat_initial, float), (self.params.n_rules,))[:N_WEIGHT_OUTPUTS]
        self.actuator_force = 0.0
        self.W_norm = float(np.linalg.norm(np.broadcast_to(
            np.asarray(self.params.W_hat_initial, float), (self.params.n_rules,))))

    def initialize_core_only(self) -> None:
        self.params = self.controller_parameters()

    def build_core(self, step_size: float) -> None:
        compensator_delay = self.params.tau_nominal + self.coupling_delay_steps * step_size
        self.core = AdaptiveSuspensionController(
            self.params.replace(tau_nominal=compensator_delay), step_size=step_size,
            start_time=self._start_time)
        m = min(N_WEIGHT_OUTPUTS, self.core.n_rules)
        self._weights_shown, self._weights_of_core = self._weights[:m], self.core.W_hat[:m]

    def advance_core(self, inputs: tuple, step_size: float) -> None:
        self.core.step(*inputs, step_size)

    def copy_outputs(self) -> None:
        (self.actuator_force, self.actuator_force_rate, self.S, self.r, self.e_u,
         self.regression_target, self.W_norm, self.O_norm, self.lambda_min_H) = \
            self.core.diagnostics()
        np.copyto(self._weights_shown, self._weights_of_core)  # held if a later step fails

    # -- FMU state ---------------------------------------------------------------------
    def snapshot_core(self) -> dict:
        if self.core is None:
            return {"core": None}
        state = {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                 for k, v in self.core.snapshot().items()}
        return {"core": state, "weights": self._weights.tolist()}

    def restore_core(self, state: dict) -> None:
        self._weights[:] = state.get("weights", self._weights)
        core_state = state["core"]
        if core_state is None:
            self.core = None
            return
        self.build_core(float(core_state["step_size"]))
        self.core.restore({k: (np.asarray(v, float) if isinstance(v, list) else v)
                                   for k, v in core_state.items()})
