r"""Fixed-step co-simulation master: controller -> input-delay buffer -> plant.

Coupling scheme (Jacobi, fixed step :math:`h`, :math:`t_k = t_0 + k h`)
---------------------------------------------------------------------
At every communication point :math:`t_k` the master

1. reads the plant outputs :math:`y(t_k)` and the controller's force command
   :math:`U(t_k)` (both the results of the previous step, or of the
   initialisation for :math:`k = 0`);
2. pushes :math:`U(t_k)` into the delay buffer and sets the plant's
   ``actuator_force`` to :math:`U(t_k - \tau)`, its road inputs to the road
   over :math:`[t_k, t_{k+1}]` (:mod:`cosim.roads`);
3. sets the controller's sensor inputs to :math:`y(t_k)`;
4. steps both FMUs from :math:`t_k` to :math:`t_{k+1}`.

Effective loop delay
--------------------
The controller's output :math:`U` is the integral (23) of :math:`\dot U`, a
state: it does not depend on the inputs set for the coming step (the model
description declares no dependency). :math:`U(t_k)` is therefore available
at :math:`t_k` without a further step, and the plant receives exactly
:math:`U(t_k - \tau)`: the coupling adds no step of its own to the
actuator path, and the effective input delay equals :math:`\tau`. What
remains is what any sampled-data controller has: inputs are held over a step
(zero-order hold), the controller sees :math:`y(t_k)` during
:math:`[t_k, t_{k+1})`.

A controller whose force output depends directly on its inputs would need
its output read after its step, one step late; the master refuses such an
FMU rather than silently adding a step (see :func:`check_no_feedthrough`).

Recorded signals
----------------
Row :math:`k` of the result holds the plant outputs at :math:`t_k`, the road
and forces applied over :math:`[t_k, t_{k+1})`, and the controller's
diagnostic outputs of that step (read after it, recorded at its start). The
last row, at the stop time, has the final plant outputs and command; the
controller's step diagnostics there are NaN (no step follows).

Failures
--------
Discard, Error or Fatal from any FMU, an exception, a non-finite value or an
interruption (Ctrl-C) stop the run; the samples computed so far are kept in
the result, with ``success = False`` and a message naming the FMU, the time
and the reason. A state beyond the divergence limit stops it with
``diverged = True``.
"""

from __future__ import annotations

import ctypes
import logging
import math
import signal
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .delay import DelayBuffer
from .errors import ConfigurationError, FMUStepError
from .fmu_instance import FMUInstance
from .metrics import MetricsAccumulator
from .recorder import CHUNK_ROWS, Recorder
from .results import SimulationResult
from .roads import Road

logger = logging.getLogger(__name__)

#: Plant outputs the controller senses (Remark 2 of the paper: x1, x2 and dx2/dt).
SENSOR_CONNECTIONS = (
    ("plant.body_displacement", "controller.body_displacement"),
    ("plant.body_velocity", "controller.body_velocity"),
    ("plant.body_acceleration", "controller.body_acceleration"),
)
#: The delayed connection: controller command -> delay buffer -> plant.
DELAYED_CONNECTION = ("controller.actuator_force", "plant.actuator_force")
#: Plant inputs written from the road.
ROAD_INPUTS = ("plant.road_height", "plant.road_velocity")

#: Units of the master's own columns.
MASTER_UNITS = {"road_height": "m", "road_velocity": "m/s", "actuator_force_delayed": "N",
                "actuator_force": "N"}


@dataclass
class Experiment:
    """Time grid, input delay and road of a run."""

    road: Road
    stop_time: float = 5.0
    step: float = 0.001
    delay: float = 0.04
    start_time: float = 0.0
    past_end: str = "error"
    """What happens past the end of a sampled road: 'error' or 'hold'."""
    divergence_limit: float = 1.0
    """|body displacement| or |suspension stroke| beyond this [m] stops the run as diverged."""

    def validate(self) -> list[str]:
        problems = []
        if not (math.isfinite(self.step) and self.step > 0):
            problems.append(f"The step size must be a finite number > 0 s, got {self.step!r}.")
        if not (math.isfinite(self.delay) and self.delay >= 0):
            problems.append(f"The input delay must be a finite number >= 0 s, got {self.delay!r}.")
        if not math.isfinite(self.start_time):
            problems.append(f"The start time must be finite, got {self.start_time!r}.")
        if not (math.isfinite(self.stop_time) and self.stop_time > self.start_time):
            problems.append(f"The stop time must be finite and after the start time "
                            f"{self.start_time!r} s, got {self.stop_time!r}.")
        if not (self.divergence_limit > 0):
            problems.append(f"The divergence limit must be > 0 m, got {self.divergence_limit!r}.")
        return problems

    @property
    def n_steps(self) -> int:
        n = round((self.stop_time - self.start_time) / self.step)
        if not math.isclose(self.start_time + n * self.step, self.stop_time, rel_tol=1e-9,
                            abs_tol=1e-12):
            raise ConfigurationError(
                f"The run from {self.start_time!r} s to {self.stop_time!r} s is not a whole number "
                f"of steps of {self.step!r} s.")
        return n


@dataclass
class ForceCommand:
    """An open-loop force command :math:`U(t)` computed by the master (no controller FMU).

    ``function`` maps an array of times [s] to forces [N]; ``passive`` is
    :math:`U \\equiv 0`.
    """

    function: Callable[[np.ndarray], np.ndarray]
    name: str = "open-loop"

    @classmethod
    def passive(cls) -> "ForceCommand":
        return cls(lambda t: np.zeros_like(t), name="passive")


@dataclass
class ControllerFMU:
    """A controller FMU with its parameters."""

    path: Path
    parameters: dict = field(default_factory=dict)
    name: str = "controller"


def check_no_feedthrough(instance: FMUInstance, output: str) -> None:
    """Refuse a controller whose force output depends on its inputs within a step."""
    md = instance.model_description
    for unknown in md.outputs:
        if unknown.variable.name == output:
            deps = unknown.dependencies
            if deps is None or any(d.causality == "input" for d in deps):
                raise ConfigurationError(
                    f"The controller output {output!r} of {instance.path.name} declares a direct "
                    f"dependency on its inputs (or no dependency list); the master requires a "
                    f"force command without direct feedthrough so that the loop delay is exactly "
                    f"the configured one.")
            return
    raise ConfigurationError(f"{instance.path.name} has no output {output!r}.")


def _local(name: str) -> str:
    return name.split(".", 1)[1]


def run(plant_fmu: str | Path, experiment: Experiment, *,
        controller: ControllerFMU | ForceCommand | None = None,
        plant_parameters: dict | None = None, csv_path: str | Path | None = None,
        keep_in_memory: bool = True,
        controller_outputs: list[str] | None = None) -> SimulationResult:
    """Run one closed-loop (or open-loop) co-simulation.

    Parameters
    ----------
    plant_fmu : path
        The ``QuarterCarPlant`` FMU.
    experiment : Experiment
        Time grid, delay and road.
    controller : ControllerFMU, ForceCommand or None
        The controller FMU, an open-loop command, or None for passive (U = 0).
    plant_parameters : dict
        Parameter values of the plant FMU, by name.
    csv_path : path, optional
        Stream the result to this CSV file while running (chunk by chunk).
    keep_in_memory : bool
        Keep the signals in the returned result (False for long drives: the
        result then holds the metrics only, and the CSV file the data).
    controller_outputs : list of str, optional
        Controller diagnostic outputs to record (default: all of them, the 64
        ``W_hat[i]`` included; reading fewer makes each step cheaper).

    Returns
    -------
    SimulationResult
        Never raises for a failure during the run: ``success`` and
        ``message`` say what happened, the samples so far are kept (and
        written). Configuration errors (bad settings, missing files or
        variables) raise :class:`ConfigurationError` before anything runs.
    """
    problems = experiment.validate()
    if problems:
        raise ConfigurationError(" ".join(problems))
    n_steps = experiment.n_steps
    controller = controller if controller is not None else ForceCommand.passive()
    experiment.road.check_covers(experiment.start_time, experiment.stop_time, experiment.past_end)
    buffer = DelayBuffer(experiment.delay, experiment.step)

    instances: list[FMUInstance] = []
    try:
        plant = FMUInstance(plant_fmu, "plant")
        instances.append(plant)
        ctrl = None
        if isinstance(controller, ControllerFMU):
            ctrl = FMUInstance(controller.path, "controller")
            instances.append(ctrl)
        loop = _Loop(plant, ctrl, controller, experiment, n_steps, buffer, controller_outputs)
        return loop.run(plant_parameters or {}, csv_path, keep_in_memory)
    finally:
        for inst in reversed(instances):
            inst.free()


class _InterruptFlag:
    """Turns Ctrl-C into a flag the loop checks between steps.

    A KeyboardInterrupt raised by Python's default handler would surface inside
    whatever Python code runs at that moment, usually an FMU's slave, which then
    reports fmi2Fatal. With this handler the run stops between two steps instead.
    Only the main thread can install it; elsewhere the default behaviour stays.
    """

    def __init__(self):
        self.raised = False
        self._previous = None
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)

    def _handle(self, signum, frame):
        self.raised = True

    def restore(self):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None


class _Loop:
    """The stepping loop of :func:`run` (see the module docstring for the scheme).

    The loop works a block of :data:`~cosim.recorder.CHUNK_ROWS` communication points at
    a time, in one float64 array whose row ``i`` is the result row of ``t_k``. The FMUs
    read their inputs from, and write their outputs into, that array through the raw
    FMI functions (:class:`~cosim.fmu_instance.RealPort`): ``fmi2GetReal`` of the plant
    after step ``k`` fills the plant columns of row ``i + 1``, the controller's sensor
    inputs are those columns, the plant's road and delayed force are three adjacent
    columns of row ``i``. The road, the time column and an open-loop command are
    computed for the whole block at once; the non-finite check of the plant outputs and
    the command runs on the block (the first non-finite row ends the result exactly as a
    check at every step would), the divergence check runs at every step.
    """

    def __init__(self, plant: FMUInstance, ctrl: FMUInstance | None, controller,
                 experiment: Experiment, n_steps: int, buffer: DelayBuffer,
                 controller_outputs: list[str] | None = None):
        self.plant, self.ctrl, self.controller = plant, ctrl, controller
        self.experiment, self.n_steps, self.buffer = experiment, n_steps, buffer
        sensors = [_local(s) for s, _ in SENSOR_CONNECTIONS]
        plant.value_references(sensors)  # a missing sensor output is refused here
        # The sensed outputs first: the controller reads them as one run of columns.
        self.plant_out_names = sensors + [n for n in plant.names_with("output")
                                          if n not in sensors]
        self.plant_inputs = [*map(_local, ROAD_INPUTS), _local(DELAYED_CONNECTION[1])]
        plant.value_references(self.plant_inputs)  # a missing variable is refused here
        self.i_x1 = self.plant_out_names.index("body_displacement")
        self.i_stroke = self.plant_out_names.index("suspension_stroke")
        self.diag_names: list[str] = []
        if ctrl is not None:
            force_name = _local(DELAYED_CONNECTION[0])
            check_no_feedthrough(ctrl, force_name)
            available = [n for n in ctrl.names_with("output") if n != force_name]
            if controller_outputs is None:
                self.diag_names = available
            else:
                unknown = sorted(set(controller_outputs) - set(available))
                if unknown:
                    raise ConfigurationError(f"The controller has no diagnostic output(s) "
                                             f"{unknown}; it has {', '.join(available)}.")
                self.diag_names = [n for n in available if n in controller_outputs]
            self.ctrl_outputs = [force_name, *self.diag_names]
            self.ctrl_inputs = [_local(d) for _, d in SENSOR_CONNECTIONS]
            ctrl.value_references(self.ctrl_outputs + self.ctrl_inputs)
        self.columns = [*self.plant_out_names, *MASTER_UNITS, *self.diag_names]
        self.units = {n: plant.variable(n).unit or "" for n in self.plant_out_names}
        self.units.update(MASTER_UNITS)
        if ctrl is not None:
            self.units.update({n: ctrl.variable(n).unit or "" for n in self.diag_names})

        # Columns of a block row: the result's columns in order (time first), with one more,
        # NEXT, before the diagnostics: the controller's command read after the step, i.e.
        # U(t_{k+1}), which the row of t_{k+1} then records as actuator_force.
        n_plant = len(self.plant_out_names)
        self.PLANT = 1
        self.ROAD = 1 + n_plant                  # road_height, road_velocity, then DELAYED
        self.DELAYED = self.ROAD + 2
        self.FORCE = self.DELAYED + 1
        self.NEXT = self.FORCE + 1
        self.width = self.NEXT + 1 + len(self.diag_names)
        self.visible = [c for c in range(self.width) if c != self.NEXT]

    def _block_values(self, function, k0: int, k1: int, what: str) -> np.ndarray:
        """``function`` at the communication points ``k0 .. k1 - 1`` (one block)."""
        t = self.experiment.start_time + np.arange(k0, k1) * self.experiment.step
        values = np.asarray(function(t), dtype=float)
        if values.ndim == 0:  # a constant
            values = np.full(t.shape, float(values))
        if values.shape != t.shape:
            raise ConfigurationError(f"The {what} must give one value per time; for "
                                     f"{t.size} times it gave shape {values.shape}.")
        return values

    def run(self, plant_parameters: dict, csv_path, keep_in_memory: bool) -> SimulationResult:
        exp, plant, ctrl = self.experiment, self.plant, self.ctrl
        h, t0, n_steps = exp.step, exp.start_time, self.n_steps
        metrics = MetricsAccumulator(self.columns, h)
        recorder = Recorder(self.columns, csv_path=csv_path, keep_in_memory=keep_in_memory,
                            accumulators=[metrics])
        status = dict(success=True, message="completed", diverged=False, diverged_time=None)
        rows = CHUNK_ROWS
        block = np.full((rows + 1, self.width), math.nan)  # row `rows` receives the next block's
        cell = (ctypes.c_double * block.size).from_buffer(block)  # first plant outputs
        state = _LoopState()
        state.t = t0
        interrupt = _InterruptFlag()
        try:
            z = self._block_values(exp.road.height, 0, min(rows, n_steps) + 1, "road")
            # The plant starts with the inputs of its first step, so its outputs at t0 are
            # those the result's first row records.
            v0 = (z[1] - z[0]) / h if n_steps else 0.0
            plant.initialize(t0, exp.stop_time, plant_parameters,
                             inputs={"actuator_force": 0.0, "road_height": z[0],
                                     "road_velocity": v0})
            state.plant = plant.real_port(self.plant_inputs, self.plant_out_names, h)
            state.plant.check("getReal", state.plant.get_raw(
                state.plant.component, state.plant.vr_out, state.plant.n_out,
                ctypes.c_void_p(block.ctypes.data + 8 * self.PLANT)), t0)
            if ctrl is not None:
                ctrl.initialize(t0, exp.stop_time, self.controller.parameters)
                state.ctrl = ctrl.real_port(self.ctrl_inputs, self.ctrl_outputs, h)
                state.command = state.ctrl.get(t0)[0]
            for k0 in range(0, n_steps + 1, rows):
                k1 = min(k0 + rows, n_steps + 1)
                if k0:
                    block[0, self.PLANT:self.ROAD] = block[rows, self.PLANT:self.ROAD]
                    z = self._block_values(exp.road.height, k0, min(k1, n_steps) + 1, "road")
                m = k1 - k0
                self._prepare(block, k0, k1, z, state)
                done = self._step_block(block, cell, k0, m, state, interrupt)
                self._hand_on(block, recorder, state, status)
                if done or state.stop is not None:
                    break
        except FMUStepError as exc:
            message = f"FMU {exc.instance!r} failed at t = {state.t:.6g} s: {exc.reason}"
            status.update(success=False, message=message)
            logger.error("%s", message)
        except KeyboardInterrupt:
            status.update(success=False, message=f"interrupted at t = {state.t:.6g} s")
            logger.warning("run interrupted at t = %.6g s", state.t)
        finally:
            interrupt.restore()
            try:  # the rows of the block so far, whatever stopped the loop
                self._hand_on(block, recorder, state, status)
            finally:
                recorder.close()
        if keep_in_memory:
            time, signals = recorder.arrays()
        else:
            time, signals = np.empty(0), {name: np.empty(0) for name in self.columns}
        result = SimulationResult(time=time, signals=signals,
                                  units={n: self.units.get(n, "") for n in self.columns}, **status)
        result.metrics = metrics.result(**status)
        result.metadata.update(step=h, delay=exp.delay, road=exp.road.name,
                               rows=recorder.rows_written,
                               controller=getattr(self.controller, "name", "fmu"))
        return result

    def _prepare(self, block, k0: int, k1: int, z: np.ndarray, state: "_LoopState") -> None:
        """Fill the columns a block knows in advance; find where its road stops being finite."""
        exp, h, m = self.experiment, self.experiment.step, k1 - k0
        block[:m, 0] = exp.start_time + np.arange(k0, k1) * h
        block[:m, self.ROAD] = z[:m]
        slope = np.diff(z) / h  # one per step of the block (none for the last point)
        block[:len(slope), self.ROAD + 1] = slope
        block[:m, self.DELAYED:] = math.nan
        if len(slope) < m:
            block[m - 1, self.ROAD + 1] = 0.0  # the stop time: no step follows
        bad = np.flatnonzero(~np.isfinite(slope))
        state.road_stop = k0 + int(bad[0]) if bad.size else -1
        if self.ctrl is None:
            state.commands = self._block_values(self.controller.function, k0,
                                                min(k1 + 1, self.n_steps + 1),
                                                "open-loop force").tolist()
            if k0 == 0:
                state.command = state.commands[0]

    def _step_block(self, block, cell, k0: int, m: int, state: "_LoopState",
                    interrupt: "_InterruptFlag") -> bool:
        """Step through the ``m`` points of a block; True when the run is complete."""
        h, t0, n_steps = self.experiment.step, self.experiment.start_time, self.n_steps
        limit = self.experiment.divergence_limit
        push = self.buffer.push
        width, row_bytes, base = self.width, 8 * self.width, block.ctypes.data
        X1, STROKE = self.PLANT + self.i_x1, self.PLANT + self.i_stroke
        DELAYED, FORCE, NEXT, PLANT = self.DELAYED, self.FORCE, self.NEXT, self.PLANT
        plant = state.plant
        p_set, p_step, p_get = plant.set_raw, plant.step_raw, plant.get_raw
        p_comp, p_vr_in, p_n_in, p_vr_out, p_n_out = (plant.component, plant.vr_in, plant.n_in,
                                                      plant.vr_out, plant.n_out)
        h_arg, true = plant.step_size, plant.true
        # ctypes arguments updated in place: time, and the addresses in the block
        t_arg, p_in, p_out = ctypes.c_double(), ctypes.c_void_p(), ctypes.c_void_p()
        road_offset = 8 * self.ROAD
        plant_offset = 8 * PLANT
        closed = state.ctrl is not None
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
                    state.rows, state.stop = i + 1, "diverged"
                    return False
                delayed = push(command)
                cell[j + DELAYED] = delayed
                if k == n_steps:
                    state.rows = i + 1
                    return True
                if k == road_stop:
                    state.rows, state.stop = i + 1, "road"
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

    def _hand_on(self, block, recorder: Recorder, state: "_LoopState", status: dict) -> None:
        """Pass the block's finished rows to the recorder, ending the result at the first
        non-finite plant output or command, or where the loop stopped."""
        n = state.rows
        if n == 0:
            return
        data = block[:n]
        checked = data[:, list(range(self.PLANT, self.ROAD)) + [self.FORCE]]
        bad_rows = np.flatnonzero(~np.isfinite(checked).all(axis=1))
        stop = state.stop
        if bad_rows.size:
            n, stop = int(bad_rows[0]) + 1, "non-finite"
        last = data[n - 1]
        t = float(last[0])
        if stop == "non-finite":
            bad = [name for name, v in zip(self.plant_out_names, last[self.PLANT:self.ROAD])
                   if not math.isfinite(v)]
            if not math.isfinite(last[self.FORCE]):
                bad.append("actuator_force")
            status.update(success=False, diverged=True, diverged_time=t,
                          message=f"non-finite value of {', '.join(bad)} at t = {t:.6g} s")
        elif stop == "diverged":
            status.update(diverged=True, diverged_time=t,
                          message=f"diverged at t = {t:.6g} s: |body displacement| or "
                                  f"|suspension stroke| exceeded "
                                  f"{self.experiment.divergence_limit:g} m")
        elif stop == "road":
            status.update(success=False, message=f"the road {self.experiment.road.name} has a "
                                                 f"non-finite height at t = {t:.6g} s or the "
                                                 f"next step")
        if stop is not None:
            state.stop = stop
            last[self.NEXT:] = math.nan  # no step of the controller belongs to this row
            last[self.ROAD + 1] = math.nan
            if stop != "road":
                last[self.DELAYED] = math.nan
        recorder.extend(data[:n, self.visible])
        state.rows = 0


class _LoopState:
    """What the stepping loop carries from block to block and leaves for error handling."""

    def __init__(self):
        self.plant = self.ctrl = None
        self.command = 0.0
        self.commands = None
        self.t = 0.0
        self.rows = 0
        self.road_stop = -1
        self.stop: str | None = None
