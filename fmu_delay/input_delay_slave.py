"""FMI 2.0 co-simulation slave ``InputDelay``: a thin wrapper over
:class:`fmu_common.delay_line.DelayLine`.

Timing. A ``doStep`` from t_k to t_k+1 pushes the input u_k = U(t_k) set for it
and leaves the output U(t_k+1 - tau). Without direct feedthrough the output at
t_k+1 can only use inputs up to t_k -- the step that every FMU boundary costs
under a Jacobi master -- so the line delays its samples by tau - coupling_steps*h
(see :mod:`fmu_delay.compensation`), and the FMU connected to the output receives
U(t - tau) at every communication point t. With it, ``u_delayed_rate`` is the slope of
the delayed signal over the coming step, (U(t_k+1 - tau) - U(t_k - tau))/h, which the
line holds when its own delay is at least one step (tau >= (coupling_steps + 1)*h; 0
otherwise, a hold): a plant with a rate input then follows the straight line between the
delayed samples, as the project's master feeds it. Before the first step the outputs are
``initial_output`` and 0, the history before t0.

``coupling_steps`` (the public parameter) is the internal name too: the steps the master
adds at this FMU's boundary (:mod:`fmu_delay.compensation`; the names of the coupling
across the project are tabled in :mod:`cosim.engine.delay`, "One fact, its names"). The
step is the shared outline of :class:`fmu_common.core_slave.CoreSlave`.
"""

from __future__ import annotations

import math

from fmu_common.core_slave import CoreSlave
from fmu_common.delay_line import DelayConfigurationError, DelayLine
from fmu_common.errors import StepError
from fmu_common.slave import Variable
from fmu_delay.compensation import compensated_delay

# The interface as a table (fmu_common.slave.Variable), one variable an entry: data, whose
# repeated shape is the table's.
_PARAMETERS = (
    Variable("delay", "Real", "parameter", 0.04,
             "Transport delay tau from the signal's source to the FMU this output feeds, >= "
             "coupling_steps*h", "s", min=0.0),
    Variable("coupling_steps", "Integer", "parameter", 1,
             "Communication steps the master adds at this FMU's output (1 under a Jacobi "
             "master); the line itself delays by delay - coupling_steps*h, >= 0", min=0),
    Variable("initial_output", "Real", "parameter", 0.0,
             "History of the signal before the start time (zero force)", "N"),
)

_INPUTS = (
    Variable("u", "Real", "input", 0.0, "Signal to delay: the actuator force command U(t_k)",
             "N"),
)

_OUTPUTS = (
    Variable("u_delayed", "Real", "output", None,
             "Delayed signal U(t_k - tau) at the communication point t_k, for the step that "
             "starts there", "N"),
    Variable("u_delayed_rate", "Real", "output", None,
             "Slope of the delayed signal over the step that starts at t_k, (U(t_k+1 - tau) - "
             "U(t_k - tau))/h; 0 when tau < (coupling_steps + 1)*h", "N/s"),
)


class InputDelay(CoreSlave):
    """Actuator input delay tau, compensated for the communication step of its output."""

    description = ("Input delay tau of the actuator force, compensated for the communication "
                   "step a Jacobi master adds at the FMU boundary")

    VARIABLES = _PARAMETERS + _INPUTS + _OUTPUTS
    STEP_INPUTS = ("u",)
    HELD = "the outputs are held"
    FIXED_STEP = ("The delay line needs a fixed step "
                  "(canHandleVariableCommunicationStepSize = false).")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.core: DelayLine | None = None

    def initialize(self) -> None:
        self._check()
        self.core = None  # built at the first step, when the step size is known
        self.u_delayed = float(self.initial_output)
        self.u_delayed_rate = 0.0

    def initialize_core_only(self) -> None:
        self._check()

    def _check(self) -> None:
        """Parameter ranges that do not need the step size (that check is in :meth:`build_core`)."""
        problems = []
        if not (math.isfinite(self.delay) and self.delay >= 0):
            problems.append(f"Parameter delay = {self.delay!r} is out of range: it must be a "
                            f"finite number >= 0 s.")
        if not (isinstance(self.coupling_steps, int) and self.coupling_steps >= 0):
            problems.append(f"Parameter coupling_steps = {self.coupling_steps!r} is out of "
                            f"range: it must be an integer >= 0.")
        if not math.isfinite(self.initial_output):
            problems.append(f"Parameter initial_output = {self.initial_output!r} must be finite.")
        if problems:
            raise DelayConfigurationError(problems)

    def build_core(self, step_size: float) -> None:
        d = compensated_delay(float(self.delay), step_size, self.coupling_steps)
        self.core = DelayLine(d, step_size, float(self.initial_output))

    def advance_core(self, inputs: tuple, step_size: float) -> None:
        h = self.core.h
        if abs(step_size - h) > 1e-9 * h:
            raise StepError(f"doStep with step size {step_size!r} s after steps of {h!r} s.")
        self.u_delayed, self.u_delayed_rate = self.core.push_ramp(float(inputs[0]))

    def copy_outputs(self) -> None:
        pass  # advance_core sets the two outputs

    def snapshot_core(self) -> dict:
        if self.core is None:
            return {"line": None}
        return {"line": self.core.snapshot(), "step": self.core.h}

    def restore_core(self, state: dict) -> None:
        if state["line"] is None:
            self.core = None
            return
        self.build_core(float(state["step"]))
        self.core.restore(state["line"])
