r"""Fixed-step co-simulation master: controller -> input-delay buffer -> plant.

Coupling scheme (Jacobi, fixed step :math:`h`, :math:`t_k = t_0 + k h`)
---------------------------------------------------------------------
At every communication point :math:`t_k` the master

1. reads the plant outputs :math:`y(t_k)` and the controller's force command
   :math:`U(t_k)` (both the results of the previous step, or of the
   initialisation for :math:`k = 0`);
2. pushes :math:`U(t_k)` into the delay buffer and sets the plant's
   ``actuator_force`` to :math:`U(t_k - \tau)` and ``actuator_force_rate`` to
   the slope of the delayed command over :math:`[t_k, t_{k+1}]` (0 when
   :math:`\tau < h`, or with ``force_interpolation="hold"``: see
   :mod:`cosim.engine.delay`), its road inputs to the road over
   :math:`[t_k, t_{k+1}]` (:mod:`cosim.roads`);
3. sets the controller's sensor inputs to :math:`y(t_k)`;
4. steps both FMUs from :math:`t_k` to :math:`t_{k+1}`.

Effective loop delay
--------------------
The controller's output :math:`U` is the integral (23) of :math:`\dot U`, a
state: it does not depend on the inputs set for the coming step (the model
description declares no dependency). :math:`U(t_k)` is therefore available
at :math:`t_k` without a further step, and the plant receives exactly
:math:`U(t_k - \tau)`: the coupling adds no step of its own to the
actuator path, and the effective input delay equals :math:`\tau`. For
:math:`\tau \ge h` the buffer already holds :math:`U(t_{k+1} - \tau)`, and the
plant receives the delayed command as the straight line between the samples
(second order in :math:`h`) instead of holding it over the step (first
order). What remains is what any sampled-data controller has: the controller
sees :math:`y(t_k)` during :math:`[t_k, t_{k+1})`.

The plant's acceleration at :math:`t_k` then contains the force at the end of
the line, :math:`U(t_k - \tau)`, or with a hold that of the step before,
:math:`U(t_{k-1} - \tau)`; the master sets the controller's
``coupling_delay_steps`` to match (0 or 1, :func:`cosim.engine.delay.coupling_steps_for`)
unless the controller's parameters give it.

A controller whose force output depends directly on its inputs would need
its output read after its step, one step late; the master refuses such an
FMU rather than silently adding a step (see :func:`check_no_feedthrough`).

Recorded signals
----------------
Row :math:`k` of the result holds the plant outputs at :math:`t_k`, the road
and forces applied over :math:`[t_k, t_{k+1})` (the delayed force and its
rate), and the controller's
diagnostic outputs of that step (read after it, recorded at its start). The
last row, at the stop time, has the final plant outputs and command; the
controller's step diagnostics there are NaN (no step follows).

The loop itself, a block of points at a time, is :mod:`cosim.engine.loop`.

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
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from time import perf_counter

import numpy as np

from cosim.engine.connections import (
    COUPLING_PARAMETER,
    DELAYED_CONNECTION,
    DELAYED_RATE_INPUT,
    MASTER_DESCRIPTIONS,
    MASTER_UNITS,
    RAMPS_PARAMETER,
    ROAD_INPUTS,
    SENSOR_CONNECTIONS,
    check_no_feedthrough,
)
from cosim.engine.delay import DelayBuffer, coupling_steps_for
from cosim.engine.experiment import ControllerFMU, Experiment, ForceCommand
from cosim.engine.fmu_instance import FMUInstance
from cosim.engine.loop import BLOCK_ROWS, BlockLayout, Loop, LoopState
from cosim.engine.outputs import OutputFile
from cosim.engine.recorder import Recorder
from cosim.engine.results import SimulationResult
from cosim.engine.wired_master import _blas_libraries, _InterruptFlag
from cosim.errors import ConfigurationError, FMUStepError
from cosim.metrics import MetricsAccumulator

__all__ = ["COUPLING_PARAMETER", "DELAYED_CONNECTION", "DELAYED_RATE_INPUT", "MASTER_UNITS",
           "ROAD_INPUTS", "SENSOR_CONNECTIONS",
           "check_no_feedthrough", "run"]

logger = logging.getLogger(__name__)

def _local(name: str) -> str:
    return name.split(".", 1)[1]


def run(plant_fmu: str | Path, experiment: Experiment, *,
        controller: ControllerFMU | ForceCommand | None = None,
        plant_parameters: dict | None = None, keep_in_memory: bool = True,
        controller_outputs: list[str] | None = None,
        block_rows: int = BLOCK_ROWS, force_interpolation: str = "linear",
        outputs: Callable | None = None, progress: Callable[[float], None] | None = None,
        accumulators: Callable | None = None) -> SimulationResult:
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
    keep_in_memory : bool
        Keep the signals in the returned result (False for long drives: the
        result then holds the metrics only, and the files of ``outputs`` the data).
    controller_outputs : list of str, optional
        Controller diagnostic outputs to record (default: all of them, the 64
        ``W_hat[i]`` included; reading fewer makes each step cheaper).
    block_rows : int
        Communication points stepped per block (the result does not depend on it).
    force_interpolation : str
        How the plant receives the delayed force over a step, "linear" or "hold"
        (:data:`cosim.engine.delay.FORCE_INTERPOLATIONS`).
    outputs : callable, optional
        ``outputs(columns, units, descriptions) -> [OutputFile, ...]``: the result files
        to write while the run goes (:func:`cosim.engine.outputs.open_outputs`; one CSV
        file: :func:`cosim.engine.outputs.csv_file`).
    progress : callable, optional
        Called with the simulated time reached after every block.
    accumulators : callable, optional
        ``accumulators(columns) -> [object, ...]``: objects with ``update(time, chunk)``
        fed every block of rows, besides the metrics (e.g. an
        :class:`~cosim.engine.envelope.Envelope` for a picture of the run).

    Returns
    -------
    SimulationResult
        Never raises for a failure during the run: ``success`` and
        ``message`` say what happened, the samples so far are kept (and
        written). Configuration errors (bad settings, missing files or
        variables) raise :class:`ConfigurationError` before anything runs.
    """
    n_steps = experiment.check()
    controller = controller if controller is not None else ForceCommand.passive()
    buffer = DelayBuffer(experiment.delay, experiment.step, force_interpolation)
    instances: list[FMUInstance] = []
    # One BLAS thread while the FMUs run: the controller's matrix products round differently
    # with several (a_w in the 14th digit), and they are too small to gain from threads.
    # So a run gives the same bits in any process, on Dask's single-threaded workers too.
    blas = _blas_libraries().limit(limits=1, user_api="blas")
    try:
        plant = FMUInstance(plant_fmu, "plant")
        instances.append(plant)
        ctrl = None
        if isinstance(controller, ControllerFMU):
            ctrl = FMUInstance(controller.path, "controller")
            instances.append(ctrl)
        wiring = _Wiring(plant, ctrl, controller_outputs)
        loop = Loop(wiring.layout, experiment, n_steps, buffer, controller, ctrl is not None,
                    block_rows)
        files = list(outputs(wiring.columns, wiring.units, wiring.descriptions)) if outputs else []
        extra = list(accumulators(wiring.columns)) if accumulators else []
        return _run(wiring, loop, controller, plant_parameters or {}, keep_in_memory, files,
                    progress, extra)
    finally:
        for inst in reversed(instances):
            inst.free()
        blas.restore_original_limits()


class _Wiring:
    """The names the master connects, resolved on the FMUs, and the block layout."""

    def __init__(self, plant: FMUInstance, ctrl: FMUInstance | None,
                 controller_outputs: list[str] | None):
        self.plant, self.ctrl = plant, ctrl
        outputs = plant.names_with("output")
        sensors = [_local(s) for s, _ in SENSOR_CONNECTIONS]
        if ctrl is not None:  # each controller input is fed by the plant output so named
            wanted = ctrl.names_with("input")
            missing = [n for n in wanted if n not in outputs]
            if missing:
                raise ConfigurationError(
                    f"The controller {ctrl.path.name} has input(s) {', '.join(missing)} that "
                    f"no output of {plant.path.name} is named like; the master connects each "
                    f"controller input to the plant output of the same name.")
            sensors = [n for n in outputs if n in wanted]
        plant.value_references(sensors)  # a missing sensor output is refused here
        # The sensed outputs first (in the plant's order): the controller reads them as one
        # run of columns.
        self.plant_out_names = sensors + [n for n in outputs if n not in sensors]
        self.plant_inputs = [*map(_local, ROAD_INPUTS), _local(DELAYED_CONNECTION[1]),
                             _local(DELAYED_RATE_INPUT)]
        plant.value_references(self.plant_inputs)  # a missing variable is refused here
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
            self.ctrl_inputs = sensors
            ctrl.value_references(self.ctrl_outputs + self.ctrl_inputs)
        self.columns = [*self.plant_out_names, *MASTER_UNITS, *self.diag_names]
        self.units = {n: plant.variable(n).unit or "" for n in self.plant_out_names}
        self.units.update(MASTER_UNITS)
        self.descriptions = {n: plant.variable(n).description or ""
                             for n in self.plant_out_names}
        self.descriptions.update(MASTER_DESCRIPTIONS)
        if ctrl is not None:
            self.units.update({n: ctrl.variable(n).unit or "" for n in self.diag_names})
            self.descriptions.update({n: ctrl.variable(n).description or ""
                                      for n in self.diag_names})
        self.layout = BlockLayout(n_plant=len(self.plant_out_names),
                                  n_diagnostics=len(self.diag_names),
                                  i_x1=self.plant_out_names.index("body_displacement"),
                                  i_stroke=self.plant_out_names.index("suspension_stroke"))


def _initialise(wiring: _Wiring, loop: Loop, controller, plant_parameters: dict,
                z: np.ndarray, state: LoopState) -> None:
    """Initialise both FMUs; the plant's outputs at t0 go into the block's first row."""
    exp, plant, ctrl = loop.experiment, wiring.plant, wiring.ctrl
    h, t0 = exp.step, exp.start_time
    # The plant starts with the inputs of its first step, so its outputs at t0 are those
    # the result's first row records.
    v0 = (z[1] - z[0]) / h if loop.n_steps else 0.0
    plant.initialize(t0, exp.stop_time, plant_parameters,
                     inputs={"actuator_force": 0.0, "road_height": z[0], "road_velocity": v0})
    state.plant = plant.real_port(wiring.plant_inputs, wiring.plant_out_names, h)
    state.plant.check("getReal", state.plant.get_raw(
        state.plant.component, state.plant.vr_out, state.plant.n_out,
        ctypes.c_void_p(loop.block.ctypes.data + 8 * loop.layout.plant)), t0)
    if ctrl is not None:
        # What the controller must know of how the plant receives the force, where it has
        # the parameter (given values win).
        matched = {COUPLING_PARAMETER: coupling_steps_for(loop.buffer.force_ramps),
                   RAMPS_PARAMETER: loop.buffer.force_ramps}
        known = ctrl.names_with("parameter")
        parameters = {**{k: v for k, v in matched.items() if k in known},
                      **controller.parameters}
        ctrl.initialize(t0, exp.stop_time, parameters)
        state.ctrl = ctrl.real_port(wiring.ctrl_inputs, wiring.ctrl_outputs, h)
        state.command = state.ctrl.get(t0)[0]


def _run(wiring: _Wiring, loop: Loop, controller, plant_parameters: dict,
         keep_in_memory: bool, files: list[OutputFile], progress,
         extra_accumulators: list) -> SimulationResult:
    """Initialise, step the blocks, keep every row; the result whatever stopped the run.

    The road of the next block is computed in a second thread while a block is stepped (an
    ISO 8608 road costs about 11 µs a point, numpy releasing the GIL for it); the values are
    those a computation in turn would give."""
    exp, lay, rows, n_steps = loop.experiment, loop.layout, loop.rows, loop.n_steps
    metrics = MetricsAccumulator(wiring.columns, exp.step)
    recorder = Recorder(wiring.columns, outputs=files, keep_in_memory=keep_in_memory,
                        accumulators=[metrics, *extra_accumulators])
    status = dict(success=True, message="completed", diverged=False, diverged_time=None)
    state = LoopState(exp.start_time)
    interrupt = _InterruptFlag()
    ahead = ThreadPoolExecutor(max_workers=1, thread_name_prefix="cosim-road")
    logger.info("running %d steps of %g s (t = %g ... %g s) on %s, delay %g s", n_steps,
                exp.step, exp.start_time, exp.stop_time, exp.road.name, exp.delay)
    wall = perf_counter()
    try:
        z = loop.road(0, rows)
        _initialise(wiring, loop, controller, plant_parameters, z, state)
        next_road = None
        for k0 in range(0, n_steps + 1, rows):
            k1 = min(k0 + rows, n_steps + 1)
            if k0:
                loop.block[0, lay.plant:lay.road] = loop.block[rows, lay.plant:lay.road]
                z = next_road.result()
            if k1 <= n_steps:
                next_road = ahead.submit(loop.road, k1, min(k1 + rows, n_steps + 1))
            loop.prepare(k0, k1, z, state)
            done = loop.step_block(k0, k1 - k0, state, interrupt)
            loop.hand_on(recorder, state, status, wiring.plant_out_names)
            if progress is not None:
                progress(exp.start_time + (k1 - 1) * exp.step)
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
        ahead.shutdown(wait=True, cancel_futures=True)
        try:  # the rows of the block so far, whatever stopped the loop
            loop.hand_on(recorder, state, status, wiring.plant_out_names)
        finally:
            recorder.close()
    wall = perf_counter() - wall
    if keep_in_memory:
        time, signals = recorder.arrays()
    else:
        time, signals = np.empty(0), {name: np.empty(0) for name in wiring.columns}
    result = SimulationResult(time=time, signals=signals,
                              units={n: wiring.units.get(n, "") for n in wiring.columns},
                              **status)
    result.metrics = metrics.result(**status)
    simulated = (result.metrics["end_time"] or exp.start_time) - exp.start_time
    logger.info("%s: %d rows in %.3g s of wall time (%.3g x real time)", status["message"],
                recorder.rows_written, wall, simulated / wall if wall > 0 else math.inf)
    result.metadata.update(step=exp.step, delay=exp.delay, road=exp.road.name,
                           rows=recorder.rows_written,
                           controller=getattr(controller, "name", "fmu"))
    return result
