r"""The stepping loop of :func:`cosim.engine.master.run`, a block of points at a time.

The loop works a block of ``block_rows`` communication points at a time, in one float64
array whose row ``i`` is the result row of :math:`t_k`, laid out by :class:`BlockLayout`.
The FMUs read their inputs from, and write their outputs into, that array through the
raw FMI functions (:class:`~cosim.engine.fmu_instance.RealPort`): ``fmi2GetReal`` of the
plant after step ``k`` fills the plant columns of row ``i + 1``, the controller's sensor
inputs are those columns, the plant's road and delayed force (its value and its rate over
the step) are four adjacent columns of row ``i``. The road, the time column and an
open-loop command are computed for a whole block at once (:meth:`Loop.prepare`);
:meth:`Loop.step_block` is the hot loop; :meth:`Loop.hand_on` passes the finished rows to
the recorder and ends the result at the first non-finite plant output or command, exactly
where a check at every step would, or where the loop stopped (:class:`Stop`).
"""

from __future__ import annotations

import ctypes
import enum
import math
from dataclasses import dataclass

import numpy as np

from cosim.engine.experiment import Experiment
from cosim.engine.fmu_instance import RealPort
from cosim.engine.native_loop import NativeRows, kernel
from cosim.engine.recorder import Recorder
from cosim.errors import ConfigurationError, FMUStepError

#: Communication points stepped per block (one block array, one call of the recorder).
BLOCK_ROWS = 8192


@dataclass(frozen=True)
class BlockLayout:
    """Column offsets of a block row: the result's columns in order (``time`` first), and
    one more, ``next``, before the diagnostics: the controller's command read after the
    step, i.e. :math:`U(t_{k+1})`, which the row of :math:`t_{k+1}` then records as
    ``actuator_force``."""

    n_plant: int
    n_diagnostics: int
    i_x1: int
    """Index of ``body_displacement`` among the plant outputs."""
    i_stroke: int
    """Index of ``suspension_stroke`` among the plant outputs."""

    plant = 1
    """First plant output (the sensed ones first)."""

    @property
    def road(self) -> int:
        """``road_height``; ``road_velocity``, ``actuator_force_delayed`` and
        ``actuator_force_delayed_rate`` follow (the plant's four inputs)."""
        return self.plant + self.n_plant

    @property
    def delayed(self) -> int:
        return self.road + 2

    @property
    def force(self) -> int:
        return self.delayed + 2

    @property
    def next(self) -> int:
        return self.force + 1

    @property
    def width(self) -> int:
        return self.next + 1 + self.n_diagnostics

    @property
    def visible(self) -> list[int]:
        """The columns of the result (all but ``next``)."""
        return [c for c in range(self.width) if c != self.next]


class Stop(enum.Enum):
    """Why the loop stopped before the stop time (a failure of an FMU raises instead)."""

    DIVERGED = "diverged"
    """|x1| or |x1 - x3| beyond the divergence limit: a result, not an error."""
    ROAD = "road"
    """The road has no finite height at this point or the next."""
    NON_FINITE = "non-finite"
    """A plant output or the command is not finite."""

    def status(self, t: float, experiment: Experiment, bad: list[str]) -> dict:
        """The run's status fields for a stop at ``t`` (``bad``: the non-finite names)."""
        if self is Stop.NON_FINITE:
            return dict(success=False, diverged=True, diverged_time=t,
                        message=f"non-finite value of {', '.join(bad)} at t = {t:.6g} s")
        if self is Stop.DIVERGED:
            return dict(diverged=True, diverged_time=t,
                        message=f"diverged at t = {t:.6g} s: |body displacement| or "
                                f"|suspension stroke| exceeded "
                                f"{experiment.divergence_limit:g} m")
        return dict(success=False, message=f"the road {experiment.road.name} has a non-finite "
                                           f"height at t = {t:.6g} s or the next step")


class LoopState:
    """What the loop carries from block to block and leaves for error handling."""

    def __init__(self, t0: float):
        self.plant: RealPort | None = None
        self.ctrl: RealPort | None = None
        self.command = 0.0
        """U at the current point."""
        self.commands: list[float] | None = None
        """An open-loop command over the block (and the next point)."""
        self.t = t0
        """The time of the last point reached (for messages)."""
        self.rows = 0
        """Finished rows of the current block."""
        self.road_stop = -1
        """Point of the block's first non-finite road slope, or -1."""
        self.stop: Stop | None = None


class Loop:
    """The stepping loop of one run (see the module docstring)."""

    def __init__(self, layout: BlockLayout, experiment: Experiment, n_steps: int, buffer,
                 controller, closed: bool, block_rows: int = BLOCK_ROWS):
        if not (isinstance(block_rows, int) and block_rows >= 1):
            raise ConfigurationError(f"block_rows must be an integer >= 1, got {block_rows!r}.")
        self.layout, self.experiment, self.n_steps = layout, experiment, n_steps
        self.buffer, self.controller, self.closed = buffer, controller, closed
        self.rows = block_rows
        # Row `rows` of the block receives the next block's first plant outputs.
        self.block = np.full((block_rows + 1, layout.width), math.nan)
        self.cell = (ctypes.c_double * self.block.size).from_buffer(self.block)
        self.native: NativeRows | bool | None = None
        """The C loop (:mod:`cosim.engine.native_loop`) once the FMUs are known, False
        when the Python loop runs (a pythonfmu FMU, an open loop, no compiler)."""

    def block_values(self, function, k0: int, k1: int, what: str) -> np.ndarray:
        """``function`` at the communication points ``k0 .. k1 - 1`` (one block)."""
        t = self.experiment.start_time + np.arange(k0, k1) * self.experiment.step
        values = np.asarray(function(t), dtype=float)
        if values.ndim == 0:  # a constant
            values = np.full(t.shape, float(values))
        if values.shape != t.shape:
            raise ConfigurationError(f"The {what} must give one value per time; for "
                                     f"{t.size} times it gave shape {values.shape}.")
        return values

    def road(self, k0: int, k1: int) -> np.ndarray:
        """Road heights at the points ``k0 .. k1`` (the block and the point after it)."""
        return self.block_values(self.experiment.road.height, k0, min(k1, self.n_steps) + 1,
                                 "road")

    def prepare(self, k0: int, k1: int, z: np.ndarray, state: LoopState) -> None:
        """Fill the columns a block knows in advance; find where its road stops being finite."""
        exp, h, m, lay, block = self.experiment, self.experiment.step, k1 - k0, self.layout, \
            self.block
        block[:m, 0] = exp.start_time + np.arange(k0, k1) * h
        block[:m, lay.road] = z[:m]
        slope = np.diff(z) / h  # one per step of the block (none for the last point)
        block[:len(slope), lay.road + 1] = slope
        block[:m, lay.delayed:] = math.nan
        if len(slope) < m:
            block[m - 1, lay.road + 1] = 0.0  # the stop time: no step follows
        bad = np.flatnonzero(~np.isfinite(slope))
        state.road_stop = k0 + int(bad[0]) if bad.size else -1
        if not self.closed:
            state.commands = self.block_values(self.controller.function, k0,
                                               min(k1 + 1, self.n_steps + 1),
                                               "open-loop force").tolist()
            if k0 == 0:
                state.command = state.commands[0]

    def step_block(self, k0: int, m: int, state: LoopState, interrupt) -> bool:
        """Step through the ``m`` points of a block from point ``k0``; True when the run is
        complete. Per point: record the command, check divergence, push the command into
        the delay buffer, set the plant's and the controller's inputs, step both, read the
        next command and the next plant outputs. With two FMUs that are not pythonfmu FMUs
        the C loop of :mod:`cosim.engine.native_loop` does the same."""
        if self.native is None:
            function = None if not self.closed or any(
                port._instance.is_python_fmu for port in (state.plant, state.ctrl)) else kernel()
            self.native = NativeRows(function, self, state) if function else False
        if self.native:
            return self.native.step_block(k0, m, state, interrupt, Stop)
        exp, lay, cell = self.experiment, self.layout, self.cell
        h, t0, n_steps, limit = exp.step, exp.start_time, self.n_steps, exp.divergence_limit
        buffer = self.buffer
        push = buffer.push_ramp if buffer.force_ramps else buffer.push_force
        width, row_bytes, base = lay.width, 8 * lay.width, self.block.ctypes.data
        X1, STROKE = lay.plant + lay.i_x1, lay.plant + lay.i_stroke
        DELAYED, RATE, FORCE, NEXT = lay.delayed, lay.delayed + 1, lay.force, lay.next
        plant = state.plant
        p_set, p_step, p_get = plant.set_raw, plant.step_raw, plant.get_raw
        p_comp, p_vr_in, p_n_in, p_vr_out, p_n_out = (plant.component, plant.vr_in, plant.n_in,
                                                      plant.vr_out, plant.n_out)
        h_arg, true = plant.step_size, plant.true
        # ctypes arguments updated in place: the time, and addresses in the block
        t_arg, p_in, p_out = ctypes.c_double(), ctypes.c_void_p(), ctypes.c_void_p()
        road_offset, plant_offset = 8 * lay.road, 8 * lay.plant
        closed = self.closed
        if closed:
            ctrl = state.ctrl
            c_set, c_step, c_get = ctrl.set_raw, ctrl.step_raw, ctrl.get_raw
            c_comp, c_vr_in, c_n_in, c_vr_out, c_n_out = (ctrl.component, ctrl.vr_in,
                                                          ctrl.n_in, ctrl.vr_out, ctrl.n_out)
            c_in, c_out = ctypes.c_void_p(), ctypes.c_void_p()
            next_offset = 8 * NEXT
        else:
            commands = state.commands
        command, road_stop = state.command, state.road_stop
        i = 0
        try:
            for i in range(m):
                k = k0 + i
                t = t0 + k * h
                j, address = i * width, base + i * row_bytes
                if interrupt.raised:
                    state.rows, state.t = i, t
                    raise KeyboardInterrupt
                cell[j + FORCE] = command
                if not (abs(cell[j + X1]) <= limit and abs(cell[j + STROKE]) <= limit):
                    state.rows, state.stop = i + 1, Stop.DIVERGED
                    return False
                cell[j + DELAYED], cell[j + RATE] = push(command)
                if k == n_steps:
                    state.rows = i + 1
                    return True
                if k == road_stop:
                    state.rows, state.stop = i + 1, Stop.ROAD
                    return False
                # From here on a failure keeps this row: its inputs are set (except below).
                t_arg.value = t
                p_in.value = address + road_offset
                status = p_set(p_comp, p_vr_in, p_n_in, p_in)
                if status > 1:
                    plant.check("setReal", status, t)
                if closed:
                    c_in.value = address + plant_offset  # the sensed plant outputs
                    status = c_set(c_comp, c_vr_in, c_n_in, c_in)
                    if status > 1:
                        ctrl.check("setReal", status, t)
                status = p_step(p_comp, t_arg, h_arg, true)
                if status > 1:
                    plant.check("doStep", status, t)
                if closed:
                    status = c_step(c_comp, t_arg, h_arg, true)
                    if status > 1:
                        ctrl.check("doStep", status, t)
                    c_out.value = address + next_offset
                    status = c_get(c_comp, c_vr_out, c_n_out, c_out)
                    if status > 1:
                        ctrl.check("getReal", status, t)
                    command = cell[j + NEXT]
                else:
                    command = commands[i + 1]
                p_out.value = address + row_bytes + plant_offset  # the next row
                status = p_get(p_comp, p_vr_out, p_n_out, p_out)
                if status > 1:
                    plant.check("getReal", status, t + h)
        except FMUStepError:
            state.rows, state.t = i + 1, t0 + (k0 + i) * h
            raise
        state.rows, state.command = m, command
        return False

    def hand_on(self, recorder: Recorder, state: LoopState, status: dict,
                plant_names: list[str]) -> None:
        """Pass the block's finished rows to the recorder, ending the result at the first
        non-finite plant output or command, or where the loop stopped."""
        n = state.rows
        if n == 0:
            return
        lay = self.layout
        data = self.block[:n]
        checked = data[:, list(range(lay.plant, lay.road)) + [lay.force]]
        bad_rows = np.flatnonzero(~np.isfinite(checked).all(axis=1))
        stop = state.stop
        if bad_rows.size:
            n, stop = int(bad_rows[0]) + 1, Stop.NON_FINITE
        last = data[n - 1]
        if stop is not None:
            bad = [name for name, v in zip(plant_names, last[lay.plant:lay.road])
                   if not math.isfinite(v)]
            if not math.isfinite(last[lay.force]):
                bad.append("actuator_force")
            status.update(stop.status(float(last[0]), self.experiment, bad))
            state.stop = stop
            last[lay.next:] = math.nan  # no step of the controller belongs to this row
            last[lay.road + 1] = math.nan
            if stop is not Stop.ROAD:
                last[lay.delayed:lay.delayed + 2] = math.nan
        recorder.extend(data[:n, lay.visible])
        state.rows = 0
