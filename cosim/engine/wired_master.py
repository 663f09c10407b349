r"""A fixed-step master for one plant and N controllers, wired by a table
(:mod:`cosim.engine.wiring`).

The coupling is that of :mod:`cosim.engine.master`, row by row of the table: at each
communication point :math:`t_k = t_0 + k h` the master

1. reads the plant outputs :math:`y(t_k)` and each controller's command :math:`U_j(t_k)`;
2. pushes :math:`U_j(t_k)` into controller :math:`j`'s own delay buffer
   (:class:`~cosim.engine.delay.DelayBuffer`) and sets the plant input the table names to
   :math:`U_j(t_k - \tau_j)`, its rate input to the slope of the delayed command over the
   step; sets each road input pair to its road's height at :math:`t_k` and slope over
   :math:`[t_k, t_{k+1}]`;
3. sets each controller's inputs to the plant outputs its sensors name;
4. steps the plant and every controller from :math:`t_k` to :math:`t_{k+1}`.

The quarter car is the table of one controller (:func:`cosim.engine.wiring.quarter_car_table`),
which :func:`cosim.engine.master.run` and :func:`cosim.engine.point.run_point` run here,
with the metrics of :class:`cosim.metrics.MetricsAccumulator`. The loop here is
plain Python over :class:`~cosim.engine.fmu_instance.RealPort`; when no FMU of the run is
a pythonfmu FMU the same loop runs in C (:mod:`cosim.engine.wired_native`), its rows the
Python loop's bit for bit (``tests/native/test_wired_native.py``); ``COSIM_NATIVE_LOOP=0``
or no C compiler keeps the Python loop. See ``docs/coupling.md`` and ``docs/speed.md``.

Row :math:`k` of the result holds ``time``, the plant outputs at :math:`t_k`, each road
pair (named after the plant inputs), and per controller (its suffix appended)
``actuator_force_delayed``, ``actuator_force_delayed_rate``, ``actuator_force`` and its
diagnostics of the step (the plant outputs the table's ``leading`` names first); the last
row's diagnostics are NaN and its road slopes 0. The roads, and the commands of an
open-loop row, are computed a block ahead in a second thread while a block is stepped
(:class:`~cosim.engine.wired_layout.Window`).

Failures
--------
Discard, Error or Fatal from any FMU, an exception, a non-finite plant output or command,
a road without a finite height or an interruption (Ctrl-C) stop the run; the rows so far
are kept (and written), with ``success = False`` and a message naming the FMU, the time
and the reason. A guarded output beyond the divergence limit stops it with
``diverged = True``.
"""

from __future__ import annotations

import logging
import math
import signal
import sys
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from time import perf_counter

import numpy as np
from threadpoolctl import ThreadpoolController

from cosim.engine.experiment import Experiment
from cosim.engine.fmu_instance import FMUInstance
from cosim.engine.recorder import Recorder
from cosim.engine.results import SimulationResult
from cosim.engine.wired_layout import Window, WiredController, WiredLayout, problems_of_plant
from cosim.engine.wired_native import WiredRows, wired_kernel
from cosim.engine.wired_python import PythonRows
from cosim.engine.wiring import WiringTable
from cosim.errors import ConfigurationError, FMUStepError

__all__ = ["BLOCK_ROWS", "run_wired"]

logger = logging.getLogger(__name__)

#: Communication points per block: the rows handed to the recorder (files, metrics,
#: progress) at once, and the points whose roads and open-loop commands are computed
#: together (the result does not depend on it, the metrics' last digits may).
BLOCK_ROWS = 8192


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


_BLAS: list = [None, -1]  # the ThreadpoolController, and len(sys.modules) when it was made


def _blas_libraries() -> ThreadpoolController:
    """threadpoolctl's view of the loaded thread pools, made again only when modules were
    imported since the last run (a new one may have brought a BLAS): looking through
    every loaded library costs a few milliseconds a run, which a sweep would feel."""
    if _BLAS[1] != len(sys.modules):
        _BLAS[0], _BLAS[1] = ThreadpoolController(), len(sys.modules)
    return _BLAS[0]


class _Handover:
    """The recorder as the loops see it: each block handed on, then ``progress``."""

    def __init__(self, recorder: Recorder, progress):
        self.recorder, self.progress = recorder, progress

    def extend(self, rows: np.ndarray) -> None:
        self.recorder.extend(rows)
        if self.progress is not None and len(rows):
            self.progress(float(rows[-1, 0]))


class _Ahead:
    """The :class:`Window` of each block, the next one computed in a second thread while
    a block is stepped (an ISO 8608 road costs about 11 µs a point, numpy releasing the
    GIL for it); the values are those a computation in turn would give."""

    def __init__(self, make, n_steps: int, rows: int):
        self.make, self.n_steps, self.rows = make, n_steps, rows
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="cosim-road")
        self.k_ahead, self.ready = -1, None
        self.current: Window | None = None
        """The last window handed out."""

    def at(self, k0: int) -> Window:
        """The window from point ``k0``; the next one starts in the thread."""
        ready = self.ready if k0 == self.k_ahead else None
        window = self.current = ready.result() if ready is not None else self.make(k0)
        self.k_ahead = k0 + self.rows
        self.ready = self.pool.submit(self.make, self.k_ahead) \
            if self.k_ahead < self.n_steps else None
        return window

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


def run_wired(table: WiringTable, experiment: Experiment, *, keep_in_memory: bool = True,
              outputs: Callable | None = None, progress: Callable[[float], None] | None = None,
              accumulators: Callable | None = None, metrics: Callable | None = None,
              block_rows: int = BLOCK_ROWS) -> SimulationResult:
    """Run the plant and the controllers of ``table`` over the time grid of
    ``experiment`` (its start, stop, step, divergence limit; its road is checked for
    covering the run, its ``delay`` is not used: each row of the table has its own).

    Parameters
    ----------
    keep_in_memory : bool
        Keep the signals in the result (False for long drives: the files of ``outputs``
        hold the data, ``result.metrics`` what ``metrics`` gives).
    outputs : callable, optional
        ``outputs(columns, units, descriptions) -> [OutputFile, ...]``: the result files
        written while the run goes (:func:`cosim.engine.outputs.open_outputs`).
    progress : callable, optional
        Called with the simulated time reached after every block.
    accumulators : callable, optional
        ``accumulators(columns) -> [object, ...]``: objects with ``update(time, chunk)``
        fed every block of rows (an :class:`~cosim.engine.envelope.Envelope`).
    metrics : callable, optional
        ``metrics(columns, step)``: an accumulator fed every block whose
        ``result(success=, message=, diverged=, diverged_time=)`` becomes
        ``result.metrics`` (:class:`cosim.metrics.MetricsAccumulator` for the quarter
        car); without it ``result.metrics`` is empty.
    block_rows : int
        Communication points per block (:data:`BLOCK_ROWS`).

    Configuration errors (of the table, of the FMUs' names, of the arguments) raise
    :class:`ConfigurationError` before the run; a failure during it is in ``success`` and
    ``message``, the rows so far kept.
    """
    if isinstance(block_rows, bool) or not (isinstance(block_rows, int) and block_rows >= 1):
        raise ConfigurationError(f"block_rows must be an integer >= 1, got {block_rows!r}.")
    n_steps = experiment.check()
    table.check()
    ctrls = [WiredController(row, experiment) for row in table.controllers]
    instances: list[FMUInstance] = []
    # One BLAS thread while the FMUs run: the controller's matrix products round differently
    # with several (a_w in the 14th digit), and they are too small to gain from threads.
    # So a run gives the same bits in any process, on Dask's single-threaded workers too.
    blas = _blas_libraries().limit(limits=1, user_api="blas")
    try:
        plant = FMUInstance(table.plant, "plant")
        instances.append(plant)
        problems = problems_of_plant(plant, table)
        for c in ctrls:
            problems += c.load(plant.names_with("output"))
        if problems:
            raise ConfigurationError(" ".join(problems))
        layout = WiredLayout(plant, table, ctrls)
        files = list(outputs(layout.columns, layout.units, layout.descriptions)) \
            if outputs else []
        accumulator = metrics(layout.columns, experiment.step) if metrics else None
        extra = list(accumulators(layout.columns)) if accumulators else []
        recorder = Recorder(layout.columns, outputs=files, keep_in_memory=keep_in_memory,
                            accumulators=[a for a in (accumulator, *extra) if a is not None])
        status = dict(success=True, message="completed", diverged=False, diverged_time=None)
        logger.info("running %d steps of %g s (t = %g ... %g s), %s", n_steps,
                    experiment.step, experiment.start_time, experiment.stop_time,
                    ", ".join(f"{c.row.name}: delay {c.row.delay:g} s" for c in ctrls))
        wall = perf_counter()
        try:
            _loop(table, experiment, n_steps, plant, ctrls, layout,
                  _Handover(recorder, progress), status, block_rows)
        finally:
            recorder.close()
        wall = perf_counter() - wall
    finally:  # every FMU loaded, also one whose names were refused
        for inst in reversed(instances + [c.fmu for c in ctrls if c.fmu is not None]):
            inst.free()
        blas.restore_original_limits()
    if keep_in_memory:
        time, signals = recorder.arrays()
    else:
        time, signals = np.empty(0), {n: np.empty(0) for n in layout.columns}
    result = SimulationResult(time=time, signals=signals,
                              units={n: layout.units.get(n, "") for n in layout.columns},
                              **status)
    result.metrics = accumulator.result(**status) if accumulator is not None else {}
    names = {c.row.name: getattr(c.row.controller, "name", "passive") for c in ctrls}
    result.metadata.update(step=experiment.step, rows=recorder.rows_written,
                           road=getattr(experiment.road, "name", ""), controllers=names,
                           delays={c.row.name: c.row.delay for c in ctrls})
    if len(ctrls) == 1:  # the quarter car's keys
        result.metadata.update(controller=names[ctrls[0].row.name], delay=ctrls[0].row.delay)
    simulated = max(recorder.rows_written - 1, 0) * experiment.step
    logger.info("%s: %d rows in %.3g s of wall time (%.3g x real time)", status["message"],
                recorder.rows_written, wall, simulated / wall if wall > 0 else math.inf)
    return result


def _finite_row(row, ctrls, lay) -> bool:
    """Whether the plant outputs and the commands of ``row`` are finite."""
    n_out = len(lay.plant_outputs)
    return all(map(math.isfinite, row[1:1 + n_out])) and \
        all(math.isfinite(row[col + 2]) for col in lay.force_col)


def _loop(table, exp, n_steps, plant, ctrls, lay, recorder, status, rows) -> None:
    """Initialise, step, and hand every row to ``recorder``; ``status`` says what stopped
    the run."""
    h, t0 = exp.step, exp.start_time
    block = np.full((rows + 1, lay.width), math.nan)
    n_out, p0 = len(lay.plant_outputs), 1
    interrupt = _InterruptFlag()
    ahead = _Ahead(lambda k0: Window(table, ctrls, exp, k0, n_steps, rows), n_steps, rows)
    i = k = kept = 0
    stop = stepper = None
    try:
        win = ahead.at(0)
        inputs = {c.row.force_input: 0.0 for c in ctrls}
        for r, zr in zip(table.roads, win.heights):
            inputs.update({r.height_input: zr[0],
                           r.velocity_input: (zr[1] - zr[0]) / h if n_steps else 0.0})
        plant.initialize(t0, exp.stop_time, table.plant_parameters, inputs=inputs)
        port = plant.real_port(
            [n for r in table.roads for n in (r.height_input, r.velocity_input)]
            + [n for c in ctrls for n in (c.row.force_input, c.row.rate_input)],
            lay.plant_outputs, h)
        block[0, p0:p0 + n_out] = port.get(t0)
        for c, u in zip(ctrls, win.commands):
            c.initialise(exp)
            if u is not None:
                c.command = float(u[0])
        first = block[0]
        first[0] = t0
        for zr, col in zip(win.heights, lay.road_col):
            first[col] = zr[0]
        for c, col in zip(ctrls, lay.force_col):
            first[col + 2] = c.command
        if not _finite_row(first, ctrls, lay):  # the initial outputs or commands
            kept, stop = 1, "non-finite"
            return
        stepper = _native_rows(exp, n_steps, plant, port, ctrls, lay) or \
            PythonRows(exp, n_steps, port, ctrls, lay)
        i, k, kept, stop = stepper.run(block, recorder, interrupt, win, ahead.at, rows)
        if stop == "non-finite":  # the row after the step, its road as every row has it
            win = ahead.current
            for zr, col in zip(win.heights, lay.road_col):
                block[i, col] = zr[k + 1 - win.k0]
    except FMUStepError as exc:
        if stepper is not None:
            i, k, kept = stepper.position
        status.update(success=False, message=f"FMU {exc.instance!r} failed at t = "
                                             f"{t0 + k * h:.6g} s: {exc.reason}")
        logger.error("%s", status["message"])
    except KeyboardInterrupt:
        if stepper is not None:
            i, k, kept = stepper.position
        status.update(success=False, message=f"interrupted at t = {t0 + k * h:.6g} s")
        logger.warning("%s", status["message"])
    finally:
        try:  # the rows so far, Ctrl-C still a flag while they are handed on
            _end(block, i, stop, exp, table, lay, ctrls, status)
            recorder.extend(block[:kept])
        finally:
            interrupt.restore()
            ahead.close()


def _native_rows(exp, n_steps, plant, port, ctrls, lay) -> WiredRows | None:
    """The C loop (:mod:`cosim.engine.wired_native`) when no FMU of the run is a
    pythonfmu FMU and it could be built, else None (the Python loop runs)."""
    if plant.is_python_fmu or any(c.fmu is not None and c.fmu.is_python_fmu for c in ctrls):
        return None
    function = wired_kernel()
    return WiredRows(function, exp, n_steps, port, ctrls, lay) if function else None


def _end(block, i, stop, exp, table, lay, ctrls, status) -> None:
    """The status and the last row of a run that stopped before its end."""
    if stop is None:
        return
    last, t = block[i], float(block[i, 0])
    roads = [r.road for r, col in zip(table.roads, lay.road_col)
             if not math.isfinite(last[col + 1])]
    bad = [n for n, v in zip(lay.plant_outputs, last[1:]) if not math.isfinite(v)]
    bad += [c.row.column("actuator_force") for c, col in zip(ctrls, lay.force_col)
            if not math.isfinite(last[col + 2])]
    for col in lay.road_col:
        last[col + 1] = math.nan
    for c, col in zip(ctrls, lay.diag_cols):
        last[col:col + len(c.diagnostics)] = math.nan
        if stop != "road":
            last[col - 3:col - 1] = math.nan  # no delayed force applied from this row
    if stop == "diverged":
        status.update(diverged=True, diverged_time=t,
                      message=f"diverged at t = {t:.6g} s: {table.guard_description} "
                              f"exceeded {exp.divergence_limit:g} m")
    elif stop == "road":
        names = list(dict.fromkeys(getattr(r, "name", repr(r)) for r in roads))
        which = f"road {names[0]} has" if len(names) == 1 else \
            f"roads {', '.join(names)} have"
        status.update(success=False, message=f"the {which} a non-finite height at t = "
                                             f"{t:.6g} s or the next step")
    else:
        status.update(success=False, diverged=True, diverged_time=t,
                      message=f"non-finite value of {', '.join(bad)} at t = {t:.6g} s")
