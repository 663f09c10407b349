"""The loop of :func:`cosim.engine.wired_master.run_wired` in C, for a plant and
controllers that are not pythonfmu FMUs: ``cosim_step_wired`` of ``native/block_loop.c``,
compiled and switched as the quarter car's loop (:mod:`cosim.engine.native_loop`:
``COSIM_NATIVE_LOOP=0``, or no compiler, and the Python loop runs).

:class:`WiredRows` gives the C loop the block, each controller's delay line (its own), its
sensor columns, its open-loop commands when it has no FMU, and each road's heights; it
steps the rows in runs of :data:`~cosim.engine.native_loop.INTERRUPT_ROWS` (Ctrl-C is seen
between two), hands full blocks to the recorder, and turns a failed call into the
:class:`~cosim.errors.FMUStepError` the Python loop raises. The rows are the Python loop's
bit for bit (``tests/native/test_wired_native.py``).
"""

from __future__ import annotations

import ctypes
import functools
import math

import numpy as np

from cosim.engine.native_loop import INTERRUPT_ROWS, _Line, _Port, _port, library, line_of

__all__ = ["WiredRows", "wired_kernel"]

#: Events of ``cosim_step_wired`` (block_loop.c).
RAN, DONE, DIVERGED, ROAD, FAILED, NON_FINITE = range(6)
#: The master's name of each stop (``wired_master._end``).
STOPS = {DIVERGED: "diverged", ROAD: "road", NON_FINITE: "non-finite"}
#: The calls, in the numbering of block_loop.c: (FMI call, whose time it reports).
CALLS = {0: ("setReal", 0), 1: ("setReal", 0), 2: ("doStep", 0), 3: ("doStep", 0),
         4: ("getReal", 0), 5: ("getReal", 1)}

_long_p, _double_p = ctypes.POINTER(ctypes.c_long), ctypes.POINTER(ctypes.c_double)


class _Ctrl(ctypes.Structure):
    _fields_ = [("port", _Port), ("line", _Line), ("force_col", ctypes.c_long),
                ("diag_col", ctypes.c_long), ("sensor_cols", _long_p),
                ("n_sensors", ctypes.c_long), ("sensors", _double_p), ("got", _double_p),
                ("n_got", ctypes.c_long), ("commands", _double_p), ("command", ctypes.c_double)]


class _Wired(ctypes.Structure):
    _fields_ = [("plant", _Port), ("t0", ctypes.c_double), ("h", ctypes.c_double),
                ("limit", ctypes.c_double),
                *[(n, ctypes.c_long) for n in ("n_steps", "width", "plant_col", "n_plant_out")],
                ("guarded", _long_p), ("n_guarded", ctypes.c_long),
                ("plant_in_cols", _long_p), ("plant_in", _double_p), ("road_col", _long_p),
                ("heights", ctypes.POINTER(_double_p)), ("n_roads", ctypes.c_long),
                ("k_road", ctypes.c_long), ("ctrls", ctypes.POINTER(_Ctrl)),
                ("n_ctrls", ctypes.c_long), ("who", ctypes.c_long), ("call", ctypes.c_int),
                ("status", ctypes.c_int)]


@functools.lru_cache(maxsize=1)
def _function():
    compiled = library()
    if compiled is None:
        return None
    function = compiled.cosim_step_wired
    function.restype = ctypes.c_long
    function.argtypes = [ctypes.POINTER(_Wired), ctypes.c_void_p, ctypes.c_long, ctypes.c_long,
                         ctypes.c_long, _long_p]
    return function


def wired_kernel():
    """``cosim_step_wired`` of the compiled ``block_loop.c``, or None: switched off
    (``COSIM_NATIVE_LOOP=0``), no compiler, or the build failed."""
    return None if library() is None else _function()


def _longs(values) -> ctypes.Array:
    values = list(values)
    return (ctypes.c_long * max(len(values), 1))(*values)


class WiredRows:
    """The C loop over one wired run (see the module docstring).

    ``port`` is the plant's :class:`~cosim.engine.fmu_instance.RealPort`, ``ctrls`` the
    master's initialised controller rows, ``lay`` its layout.
    """

    def __init__(self, function, exp, n_steps: int, port, ctrls, lay):
        self.function, self.exp, self.n_steps = function, exp, n_steps
        self.port, self.ctrls = port, ctrls
        self.keep = []  # the arrays the C structures point into
        rows = (_Ctrl * max(len(ctrls), 1))()
        for c, q, force_col, diag_col, cols in zip(ctrls, rows, lay.force_col, lay.diag_cols,
                                                   lay.sensor_cols):
            line, samples = line_of(c.buffer)
            sensor_cols = _longs(cols)
            sensors = (ctypes.c_double * max(len(cols), 1))()
            got = (ctypes.c_double * (1 + len(c.diagnostics)))()
            self.keep += [samples, sensor_cols, sensors, got]
            q.line, q.force_col, q.diag_col = line, force_col, diag_col
            q.sensor_cols, q.n_sensors, q.sensors = sensor_cols, len(cols), sensors
            q.got, q.n_got, q.command = got, 1 + len(c.diagnostics), c.command
            if c.port is not None:
                q.port = _port(c.port)
        plant_in = [col + d for col in lay.road_col for d in (0, 1)] + \
            [col + d for col in lay.force_col for d in (0, 1)]
        guarded, plant_in_cols, road_col = (_longs(lay.guarded), _longs(plant_in),
                                            _longs(lay.road_col))
        values = (ctypes.c_double * max(len(plant_in), 1))()
        self.heights = (_double_p * max(len(lay.road_col), 1))()
        self.rows = rows
        self.keep += [guarded, plant_in_cols, road_col, values]
        self.w = _Wired(plant=_port(port), t0=exp.start_time, h=exp.step,
                        limit=exp.divergence_limit, n_steps=n_steps, width=lay.width,
                        plant_col=1, n_plant_out=len(lay.plant_outputs), guarded=guarded,
                        n_guarded=len(lay.guarded), plant_in_cols=plant_in_cols,
                        plant_in=values, road_col=road_col, heights=self.heights,
                        n_roads=len(lay.road_col), ctrls=rows, n_ctrls=len(ctrls))
        self.window = None
        """The :class:`~cosim.engine.wired_layout.Window` the C loop reads (kept alive)."""
        self.position = (0, 0, 0)
        """``(i, k, kept)`` where the run stopped: the block row, the point, the rows of
        the block to record."""

    def _set_window(self, window) -> None:
        """The C loop reads the roads' heights and the open-loop commands of ``window``
        (a :class:`~cosim.engine.wired_layout.Window`) by their point ``k``: each array's
        address is given as that of its point 0, ``k0`` elements before its first."""
        self.window = window
        for r, zr in enumerate(window.heights):
            self.heights[r] = zr.ctypes.data_as(_double_p)
        for q, u in zip(self.rows, window.commands):
            if u is not None:
                q.commands = ctypes.cast(u.ctypes.data - 8 * window.k0, _double_p)
        self.w.k_road = window.k0

    def run(self, block: np.ndarray, recorder, interrupt, window, windows, chunk: int):
        """Step every row of the run; return ``(i, k, kept, stop)`` as the Python loop
        leaves them. ``window`` holds the roads' heights and open-loop commands from
        point 0, ``windows(k)`` those from point ``k`` (computed ahead in a thread by the
        master); the block has ``chunk + 1`` rows."""
        w, event, cell, n_steps = self.w, ctypes.c_long(), block.ctypes.data, self.n_steps
        self._set_window(window)
        i = k = 0
        while True:
            if i == chunk:
                recorder.extend(block[:chunk])
                block[0] = block[chunk]
                block[1:] = math.nan
                i = 0
            if interrupt.raised:
                self.position = (i, k, i)
                raise KeyboardInterrupt
            if k - self.window.k0 >= self.window.size - 1 and k < n_steps:
                self._set_window(windows(k))
            k0 = k - i
            end = min(chunk, i + INTERRUPT_ROWS, i + n_steps + 1 - k)
            i = self.function(ctypes.byref(w), cell, k0, i, end, ctypes.byref(event))
            k = k0 + i
            if event.value == RAN:
                continue
            if event.value == NON_FINITE:
                return i + 1, k, i + 2, STOPS[NON_FINITE]
            self.position = (i, k, i + 1)
            if event.value == FAILED:
                self._raise(k)
            return i, k, i + 1, STOPS.get(event.value)

    def _raise(self, k: int) -> None:
        """Raise the FMUStepError of the Python loop for the failed call at point ``k``."""
        w = self.w
        what, later = CALLS[w.call]
        port = self.port if w.who < 0 else self.ctrls[w.who].port
        t = self.exp.start_time + k * self.exp.step
        port.check(what, w.status, t + self.exp.step if later else t)
