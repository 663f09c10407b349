"""The pieces of a run of :func:`cosim.engine.wired_master.run_wired`: each row of the
wiring table while the run goes (:class:`WiredController`: its delay buffer, FMU, port
and columns), the result's columns and where each piece of a row goes
(:class:`WiredLayout`), and the values computed a block ahead (:class:`Window`: each
road's heights, each open-loop row's commands).
"""

from __future__ import annotations

import numpy as np

from cosim.engine.connections import (
    COUPLING_PARAMETER,
    MASTER_DESCRIPTIONS,
    MASTER_UNITS,
    RAMPS_PARAMETER,
    check_no_feedthrough,
)
from cosim.engine.delay import DelayBuffer, coupling_steps_for
from cosim.engine.experiment import Experiment
from cosim.engine.fmu_instance import FMUInstance
from cosim.engine.wiring import ControllerWiring, WiringTable
from cosim.errors import ConfigurationError

__all__ = ["FORCE_COLUMNS", "Window", "WiredController", "WiredLayout", "problems_of_plant"]

#: The master's columns of a controller row (before its suffix), in the result's order.
FORCE_COLUMNS = ("actuator_force_delayed", "actuator_force_delayed_rate", "actuator_force")


class WiredController:
    """One row of the table while the run goes: its buffer, FMU, port and columns."""

    def __init__(self, row: ControllerWiring, experiment: Experiment):
        self.row = row
        self.buffer = DelayBuffer(row.delay, experiment.step, row.force_interpolation)
        self.fmu: FMUInstance | None = None
        self.port = None
        self.diagnostics: list[str] = []
        self.command = 0.0
        """U at the current point."""

    def load(self, plant_outputs: list[str]) -> list[str]:
        """Load the FMU and resolve its names; the problems found."""
        row = self.row
        if not row.is_fmu:
            return []
        self.fmu = FMUInstance(row.controller.path, row.name)
        problems = []
        inputs = self.fmu.names_with("input")
        fed = [i for _, i in row.sensors]
        problems += [f"Controller {row.name!r}: its input {i!r} is fed by no sensor of the "
                     f"wiring table." for i in inputs if i not in fed]
        problems += [f"Controller {row.name!r}: {self.fmu.path.name} has no input {i!r}."
                     for i in fed if i not in inputs]
        problems += [f"Controller {row.name!r}: the plant has no output {o!r} (a sensor)."
                     for o, _ in row.sensors if o not in plant_outputs]
        try:
            check_no_feedthrough(self.fmu, row.force_output)
        except ConfigurationError as exc:
            problems.append(str(exc))
        available = [n for n in self.fmu.names_with("output") if n != row.force_output]
        if row.diagnostics is None:
            self.diagnostics = available
        else:
            unknown = [n for n in row.diagnostics if n not in available]
            problems += [f"Controller {row.name!r} has no diagnostic output {n!r}; it has "
                         f"{', '.join(available)}." for n in unknown]
            self.diagnostics = [n for n in available if n in row.diagnostics]
        return problems

    def initialise(self, experiment: Experiment) -> None:
        if self.fmu is None:
            return
        matched = {COUPLING_PARAMETER: coupling_steps_for(self.buffer.force_ramps),
                   RAMPS_PARAMETER: self.buffer.force_ramps}
        known = self.fmu.names_with("parameter")
        parameters = {**{k: v for k, v in matched.items() if k in known},
                      **self.row.controller.parameters}
        self.fmu.initialize(experiment.start_time, experiment.stop_time, parameters)
        self.port = self.fmu.real_port([i for _, i in self.row.sensors],
                                       [self.row.force_output, *self.diagnostics],
                                       experiment.step)
        self.command = self.port.get(experiment.start_time)[0]


class WiredLayout:
    """The result's columns and where each piece of a row goes."""

    def __init__(self, plant: FMUInstance, table: WiringTable, ctrls: list[WiredController]):
        outputs = plant.names_with("output")
        first = [n for n in outputs if n in table.leading]  # the quarter car's sensed ones
        self.plant_outputs = first + [n for n in outputs if n not in first]
        self.columns = list(self.plant_outputs)
        self.units = {n: plant.variable(n).unit or "" for n in self.plant_outputs}
        self.descriptions = {n: plant.variable(n).description or ""
                             for n in self.plant_outputs}
        for r in table.roads:
            self.columns += [r.height_input, r.velocity_input]
            for name, master in ((r.height_input, "road_height"),
                                 (r.velocity_input, "road_velocity")):
                self.units[name] = MASTER_UNITS[master]
                self.descriptions[name] = MASTER_DESCRIPTIONS[master]
        self.force_col, self.diag_cols = [], []
        for c in ctrls:
            first = 1 + len(self.columns)
            for base in FORCE_COLUMNS:
                self.columns.append(c.row.column(base))
                self.units[c.row.column(base)] = MASTER_UNITS[base]
                self.descriptions[c.row.column(base)] = MASTER_DESCRIPTIONS[base]
            self.force_col.append(first)
            self.diag_cols.append(1 + len(self.columns))
            for n in c.diagnostics:
                self.columns.append(c.row.column(n))
                if c.fmu is not None:
                    self.units[c.row.column(n)] = c.fmu.variable(n).unit or ""
                    self.descriptions[c.row.column(n)] = c.fmu.variable(n).description or ""
        index = {n: 1 + i for i, n in enumerate(self.columns)}
        self.guarded = [index[n] for n in table.guarded]
        self.sensor_cols = [[index[o] for o, _ in c.row.sensors] for c in ctrls]
        self.road_col = [index[r.height_input] for r in table.roads]
        self.width = 1 + len(self.columns)


def problems_of_plant(plant: FMUInstance, table: WiringTable) -> list[str]:
    outputs, inputs = plant.names_with("output"), plant.names_with("input")
    driven = [i for r in table.roads for i in (r.height_input, r.velocity_input)] + \
        [i for c in table.controllers for i in (c.force_input, c.rate_input)]
    problems = [f"The plant {plant.path.name} has no input {i!r} (in the wiring table)."
                for i in driven if i not in inputs]
    problems += [f"The plant input {i!r} of {plant.path.name} is wired to nothing."
                 for i in inputs if i not in driven]
    problems += [f"The plant {plant.path.name} has no output {o!r} (guarded in the wiring "
                 f"table)." for o in table.guarded if o not in outputs]
    problems += [f"The plant {plant.path.name} has no output {o!r} (first among the "
                 f"columns in the wiring table)." for o in table.leading if o not in outputs]
    return problems


def _values(function, t: np.ndarray, what: str) -> np.ndarray:
    """``function(t)`` as one float per time (a constant repeated)."""
    values = np.asarray(function(t), dtype=float)
    if values.ndim == 0:
        values = np.full(t.shape, float(values))
    values = np.ascontiguousarray(values)  # the C loop reads it by address
    if values.shape != t.shape:
        raise ConfigurationError(f"The {what} must give one value per time; for {t.size} "
                                 f"times it gave shape {values.shape}.")
    return values


class Window:
    """What the master computes ahead for the points ``k0 .. k0 + size - 1`` (a block of
    ``rows`` points and the one after it, at most to the stop time): each road's heights
    and each open-loop row's commands (None for a row with an FMU), a block at a time as
    the quarter car's master did, so a long drive's memory stays flat."""

    def __init__(self, table: WiringTable, ctrls: list[WiredController], exp: Experiment,
                 k0: int, n_steps: int, rows: int):
        k1 = min(k0 + rows, n_steps) + 1
        t = exp.start_time + np.arange(k0, k1) * exp.step
        self.k0, self.size = k0, k1 - k0
        self.heights = [_values(r.road.height, t, "road") for r in table.roads]
        self.commands = [None if c.fmu is not None else
                         _values(c.row.command().function, t, "open-loop force")
                         for c in ctrls]
