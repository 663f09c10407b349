"""FMI 2.0 co-simulation slave ``RoadPlayer``: a thin wrapper over
:class:`fmu_road.road_profile.RoadProfile`.

Timing. After initialisation and after every ``doStep`` ending at
:math:`t_k = t_0 + k h` the outputs are ``road_height`` = z_r(t_k) and
``road_velocity`` = (z_r(t_k+1) - z_r(t_k))/h, the road for the step that
starts at t_k -- what the project's master sets on the plant. The time comes
from the step counter and the ``step_size`` parameter, never from summing
step sizes. A master that did not set ``step_size`` to its step (fmpy's
``simulate_fmu`` with its default output interval, say) is followed: when the
first ``doStep`` has another step size, the player samples the road at that
step from then on, with a logged warning (only the slope output before that
first step was over ``step_size``). A later change of the step size is refused
with ``fmi2Fatal``. The FMU has no inputs.
"""

from __future__ import annotations

import dataclasses

from fmu_common.core_slave import CoreSlave
from fmu_common.errors import StepError
from fmu_common.slave import Variable
from fmu_road.road_profile import ROADS, RoadPlayerParameters, RoadProfile

_D = RoadPlayerParameters()
#: The table file the SSP export bundles into resources/ (the default of ``table``).
DEFAULT_TABLE = "road_table.csv"

# The interface as a table (fmu_common.slave.Variable), one variable an entry: data, whose
# repeated shape is the table's.
_PARAMETERS = (
    Variable("road", "Integer", "parameter", ROADS.index(_D.road),
             "Road: 0 flat, 1 the bump of Sun, Gao and Kaynak (2013), 2 the table named by the "
             "parameter table (an Integer, so that every SSP importer can set it)", min=0,
             max=len(ROADS) - 1),
    Variable("amplitude", "Real", "parameter", _D.amplitude, "Bump height A", "m"),
    Variable("length", "Real", "parameter", _D.length, "Bump length L, > 0", "m", min=0.0),
    Variable("speed", "Real", "parameter", _D.speed, "Vehicle speed V over the bump, > 0", "m/s",
             min=0.0),
    Variable("step_size", "Real", "parameter", _D.step_size,
             "Communication step h of the master; road_velocity is the slope over one step "
             "and every doStep must use this step, > 0", "s", min=0.0),
    Variable("table", "String", "parameter", DEFAULT_TABLE,
             "For road = table: CSV file 'time [s],height [m]', absolute or relative to the "
             "FMU's resources folder"),
)

_OUTPUTS = (
    Variable("road_height", "Real", "output", None, "Road height z_r(t_k) at the current "
             "communication point", "m"),
    Variable("road_velocity", "Real", "output", None,
             "Road slope over the coming step, (z_r(t_k + h) - z_r(t_k))/h", "m/s"),
)


class RoadPlayer(CoreSlave):
    """Road height and slope for the quarter-car plant, as the project's master computes them."""

    description = ("Road player: road height and slope over the coming communication step "
                   "(flat road, the Sun-Gao-Kaynak bump, or a sampled table)")

    VARIABLES = _PARAMETERS + _OUTPUTS
    FIXED_STEP = ("The road player needs a fixed step "
                  "(canHandleVariableCommunicationStepSize = false).")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.core: RoadProfile | None = None
        self._k = 0

    def _parameters(self) -> RoadPlayerParameters:
        kind = self.road
        road = ROADS[kind] if isinstance(kind, int) and 0 <= kind < len(ROADS) else repr(kind)
        return RoadPlayerParameters(road=road, amplitude=float(self.amplitude),
                                    length=float(self.length), speed=float(self.speed),
                                    step_size=float(self.step_size), table=str(self.table))

    def initialize(self) -> None:
        self.initialize_core_only()
        self._k = 0
        self.copy_outputs()

    def initialize_core_only(self) -> None:
        self.core = RoadProfile(self._parameters(), self._start_time, self.resources)

    def copy_outputs(self) -> None:
        self.road_height, self.road_velocity = self.core.sample(self._k)

    def advance_core(self, inputs: tuple, step_size: float) -> None:
        if not self.core.accepts_step(step_size):
            if self._k:
                raise StepError(f"doStep with step size {step_size!r} s after steps of "
                                f"{self.core.params.step_size!r} s.")
            self.log_warning(f"{self.instance_name}: the first doStep has step size "
                             f"{step_size!r} s, the parameter step_size is "
                             f"{self.core.params.step_size!r} s; the road is sampled at steps of "
                             f"{step_size!r} s from now on (the slope output before this step "
                             f"was over step_size). Set step_size to the master's step to avoid "
                             f"this.")
            self._adopt_step(step_size)
        self._k += 1

    def _adopt_step(self, step_size: float) -> None:
        """Sample the road at the communication step the master actually uses."""
        self.core = RoadProfile(dataclasses.replace(self.core.params, step_size=step_size),
                                self._start_time, self.resources)

    def snapshot_core(self) -> dict:
        return {"k": self._k, "step_size": self.core.params.step_size}

    def restore_core(self, state: dict) -> None:
        self._k = int(state["k"])
        if state.get("step_size", self.core.params.step_size) != self.core.params.step_size:
            self._adopt_step(float(state["step_size"]))
