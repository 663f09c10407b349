"""FMI 2.0 co-simulation slave ``BaselineController``: a thin wrapper over
:class:`fmu_baseline.core.BaselineCore`.

Timing, as for the ``SuspensionController``: a ``doStep`` from t_k to t_k+1 uses the
inputs set for it (the plant's x1, x2, x3, x4 and tire force at t_k) and leaves
``actuator_force`` = U(t_k+1), the command for the next step; the diagnostic outputs
belong to the step just taken. No output depends on the inputs set after the step (no
direct feedthrough). The predictor's matrices are built at the first ``doStep`` for its
step size; a later step of another size is refused (``fmi2Fatal``): the shared step
outline of :class:`fmu_common.core_slave.CoreSlave`.

The parameter ``force_ramps`` is the engine's internal name too; how it relates to the
controller's ``coupling_delay_steps`` and the master's ``force_interpolation`` is in
:mod:`cosim.engine.delay` ("One fact, its names").
"""

from __future__ import annotations

from fmu_baseline.core import BaselineCore
from fmu_baseline.parameters import GAIN_NAMES, LAWS, BaselineConfigurationError, BaselineParameters
from fmu_common.core_slave import CoreSlave, force_limit
from fmu_common.slave import Variable

_D = BaselineParameters()

# The interface as a table (fmu_common.slave.Variable), one variable an entry.
_PARAMETERS = (
    Variable("law", "String", "parameter", _D.law,
             f"Control law: {', '.join(LAWS)}"),
    Variable("c_sky", "Real", "parameter", _D.c_sky,
             "Sky-hook damping, skyhook U = -c_sky x2, >= 0", "N.s/m", min=0.0),
    Variable("c_ground", "Real", "parameter", _D.c_ground,
             "Ground-hook damping, groundhook U = c_ground x4, >= 0", "N.s/m", min=0.0),
    Variable("alpha", "Real", "parameter", _D.alpha,
             "Hybrid blend, U = -alpha c_sky x2 + (1 - alpha) c_ground x4, in [0, 1]", "1",
             min=0.0, max=1.0),
    Variable("k_stroke", "Real", "parameter", _D.k_stroke,
             "LQR gain on the stroke x1 - x3, U = -(k_stroke (x1 - x3) + k_body_velocity x2 "
             "+ k_tire_deflection (x3 - z_r) + k_wheel_velocity x4)", "N/m"),
    Variable("k_body_velocity", "Real", "parameter", _D.k_body_velocity,
             "LQR gain on the body velocity x2", "N.s/m"),
    Variable("k_tire_deflection", "Real", "parameter", _D.k_tire_deflection,
             "LQR gain on the tire deflection x3 - z_r", "N/m"),
    Variable("k_wheel_velocity", "Real", "parameter", _D.k_wheel_velocity,
             "LQR gain on the wheel velocity x4", "N.s/m"),
    Variable("predictor", "Boolean", "parameter", _D.predictor,
             "Act on the state predicted over the delay (see force_ramps) with the nominal "
             "model and the commands already issued; false acts on the measured state"),
    Variable("tau_nominal", "Real", "parameter", _D.tau_nominal,
             "Nominal actuator input delay of the predictor, >= 0", "s", min=0.0),
    Variable("force_ramps", "Boolean", "parameter", _D.force_ramps,
             "The plant receives the delayed force as a line over each step (the predictor "
             "then looks tau_nominal ahead); false: held over each step (tau_nominal + one "
             "step ahead)"),
    Variable("m_s_nominal", "Real", "parameter", _D.m_s_nominal,
             "Sprung mass of the predictor's model, > 0", "kg", min=0.0),
    Variable("m_u_nominal", "Real", "parameter", _D.m_u_nominal,
             "Unsprung mass of the predictor's model, > 0", "kg", min=0.0),
    Variable("b_s_nominal", "Real", "parameter", _D.b_s_nominal,
             "Suspension damping of the predictor's model, >= 0", "N.s/m", min=0.0),
    Variable("k_s_nominal", "Real", "parameter", _D.k_s_nominal,
             "Suspension stiffness of the predictor's model, > 0", "N/m", min=0.0),
    Variable("k_t_nominal", "Real", "parameter", _D.k_t_nominal,
             "Tire stiffness of the predictor's model, > 0", "N/m", min=0.0),
    Variable("b_t_nominal", "Real", "parameter", _D.b_t_nominal,
             "Tire damping of the predictor's model, >= 0", "N.s/m", min=0.0),
    Variable("U_max", "Real", "parameter", 0.0,
             "Actuator force limit, the command clipped to +-U_max; 0 switches it off, >= 0",
             "N", min=0.0),
)

_INPUTS = (
    Variable("body_displacement", "Real", "input", 0.0, "Measured body displacement x1", "m"),
    Variable("body_velocity", "Real", "input", 0.0, "Measured body velocity x2", "m/s"),
    Variable("wheel_displacement", "Real", "input", 0.0, "Measured wheel displacement x3", "m"),
    Variable("wheel_velocity", "Real", "input", 0.0, "Measured wheel velocity x4", "m/s"),
    Variable("tire_force", "Real", "input", 0.0,
             "Measured dynamic tire force F_t + F_b (for the tire deflection x3 - z_r)", "N"),
)

_OUTPUTS = (
    Variable("actuator_force", "Real", "output", None,
             "Force command U for the step that starts now", "N"),
    Variable("force_unlimited", "Real", "output", None,
             "The law's force before the limit U_max, of the last step", "N"),
    Variable("tire_deflection", "Real", "output", None,
             "Tire deflection x3 - z_r reconstructed from the tire force, of the last step", "m"),
    Variable("predicted_suspension_stroke", "Real", "output", None,
             "Stroke x1 - x3 the law acted on in the last step (predicted, or measured without "
             "the predictor)", "m"),
    Variable("predicted_body_velocity", "Real", "output", None,
             "Body velocity x2 the law acted on in the last step", "m/s"),
    Variable("predicted_tire_deflection", "Real", "output", None,
             "Tire deflection x3 - z_r the law acted on in the last step", "m"),
    Variable("predicted_wheel_velocity", "Real", "output", None,
             "Wheel velocity x4 the law acted on in the last step", "m/s"),
)


class BaselineController(CoreSlave):
    """Skyhook, groundhook, hybrid or LQR (with a state predictor over the input delay)."""

    description = ("Baseline active-suspension controllers: skyhook, groundhook, hybrid, and "
                   "full-state LQR with or without a state predictor over the input delay")

    VARIABLES = _PARAMETERS + _INPUTS + _OUTPUTS
    STEP_INPUTS = tuple(v.name for v in _INPUTS)  # x1, x2, x3, x4, F: the core's order
    HELD = "the last force command is held"
    FIXED_STEP = ("The predictor is discretised for the step of the first doStep "
                  "(canHandleVariableCommunicationStepSize = false).")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.params: BaselineParameters | None = None
        self.core: BaselineCore | None = None

    def baseline_parameters(self) -> BaselineParameters:
        """The FMU parameters as :class:`BaselineParameters`, checked."""
        U_max, problems = force_limit(self.U_max)
        values = {name: getattr(self, name) for name in (
            "c_sky", "c_ground", "alpha", *GAIN_NAMES, "tau_nominal", "m_s_nominal",
            "m_u_nominal", "b_s_nominal", "k_s_nominal", "k_t_nominal", "b_t_nominal")}
        params = BaselineParameters(law=str(self.law), predictor=bool(self.predictor),
                                    force_ramps=bool(self.force_ramps),
                                    U_max=U_max, **values)
        problems += params.validate()
        if problems:
            raise BaselineConfigurationError(problems)
        return params

    # -- FMI ---------------------------------------------------------------------------
    def initialize(self) -> None:
        self.initialize_core_only()
        self.actuator_force = 0.0

    def initialize_core_only(self) -> None:
        self.params = self.baseline_parameters()
        self.core = None  # built at the first step, when the step size is known

    def build_core(self, step_size: float) -> None:
        self.core = BaselineCore(self.params, step_size, self._start_time)

    def advance_core(self, inputs: tuple, step_size: float) -> None:
        self.core.step(*inputs, step_size)

    def copy_outputs(self) -> None:
        (self.actuator_force, self.force_unlimited, self.tire_deflection,
         self.predicted_suspension_stroke, self.predicted_body_velocity,
         self.predicted_tire_deflection, self.predicted_wheel_velocity) = self.core.diagnostics()

    # -- FMU state ---------------------------------------------------------------------
    def snapshot_core(self) -> dict:
        return {"core": None if self.core is None else self.core.snapshot()}

    def restore_core(self, state: dict) -> None:
        core_state = state["core"]
        if core_state is None:
            self.core = None
            return
        self.build_core(float(core_state["step_size"]))
        self.core.restore(core_state)
