"""The loop of :func:`cosim.engine.wired_master.run_wired` in Python, for runs with a
pythonfmu FMU (or without the C loop: ``COSIM_NATIVE_LOOP=0``, no compiler).

:class:`PythonRows` has the interface of :class:`cosim.engine.wired_native.WiredRows` and
does what ``cosim_step_wired`` does, row by row, in the same order and with the same
arithmetic, so the rows are the C loop's bit for bit (``tests/native/test_wired_native.py``).
Its FMI calls are the raw ones of :class:`~cosim.engine.fmu_instance.RealPort`, on
addresses in the block array: the plant's inputs are read where they lie in the row when
they are adjacent columns (the quarter car's road, delayed force and its rate), each
controller's sensors likewise (the quarter car's sensed outputs come first), and a
controller writes its command and diagnostics into its row's ``actuator_force`` column and
those after it (its ``actuator_force`` value then put back). Where the columns are not
adjacent (the full vehicle) the values are copied into a small array first. The time and
the roads of a block are written for the whole block at once.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

from cosim.errors import FMUStepError

__all__ = ["PythonRows"]


class _Source:
    """Where an FMU's inputs come from in a row: adjacent columns (read in place) or a
    list of columns copied into ``values`` first."""

    def __init__(self, cols: list[int]):
        self.cols = cols
        self.offset = 8 * cols[0] if cols else 0
        self.adjacent = cols == list(range(cols[0], cols[0] + len(cols))) if cols else True
        self.values = (ctypes.c_double * max(len(cols), 1))()
        self.address = ctypes.addressof(self.values)


class PythonRows:
    """The Python loop over one wired run (the arguments of
    :class:`~cosim.engine.wired_native.WiredRows`)."""

    def __init__(self, exp, n_steps: int, port, ctrls, lay):
        self.exp, self.n_steps, self.port, self.ctrls, self.lay = exp, n_steps, port, ctrls, lay
        self.position = (0, 0, 0)
        """``(i, k, kept)`` where the run stopped: the block row, the point, the rows of
        the block to record."""

    def run(self, block: np.ndarray, recorder, interrupt, window, windows, chunk: int):
        """Step every row of the run; return ``(i, k, kept, stop)`` as
        :meth:`WiredRows.run <cosim.engine.wired_native.WiredRows.run>` does: the block
        row and the point where it stopped, the rows of the block to record, and why
        (None at the stop time, "diverged", "road" or "non-finite")."""
        n_steps = self.n_steps
        k = 0
        while True:
            if k:
                recorder.extend(block[:chunk])
                block[0] = block[chunk]
                block[1:] = math.nan
                if k < n_steps:  # the stop time's point is the last window's, as in C
                    window = windows(k)
            m = min(chunk, n_steps + 1 - k)  # the rows of this block
            road_stop = self._prepare(block, window, k, m)
            ended = self._block(block, interrupt, window, k, m, road_stop)
            if ended is not None:
                return ended
            k += m

    def _prepare(self, block, window, k0: int, m: int) -> int:
        """The time and the roads of the block's ``m`` rows from point ``k0``, as the C
        loop writes them row by row; the point of the first non-finite road slope, or -1."""
        h, lay, off = self.exp.step, self.lay, k0 - window.k0
        block[:m, 0] = self.exp.start_time + np.arange(k0, k0 + m) * h
        first = -1
        for z, col in zip(window.heights, lay.road_col):
            z = z[off:off + m + 1]
            slope = np.diff(z) / h  # one per step (none for the stop time)
            block[:m, col] = z[:m]
            block[:len(slope), col + 1] = slope
            if len(slope) < m:
                block[m - 1, col + 1] = 0.0
            bad = np.flatnonzero(~np.isfinite(slope))
            if bad.size and (first < 0 or bad[0] < first):
                first = int(bad[0])
        return k0 + first if first >= 0 else -1

    def _block(self, block, interrupt, window, k0: int, m: int, road_stop: int):
        """Step rows ``0 .. m - 1`` of the block from point ``k0``; ``(i, k, kept, stop)``
        when the run ended in it, else None."""
        exp, lay, n_steps, port = self.exp, self.lay, self.n_steps, self.port
        h, t0, limit, width = exp.step, exp.start_time, exp.divergence_limit, lay.width
        row_bytes, base = 8 * width, block.ctypes.data
        cell = (ctypes.c_double * block.size).from_buffer(block)
        p_set, p_step, p_get = port.set_raw, port.step_raw, port.get_raw
        p_comp, p_vr_in, p_n_in, p_vr_out, p_n_out = (port.component, port.vr_in, port.n_in,
                                                      port.vr_out, port.n_out)
        h_arg, true = port.step_size, port.true
        t_arg, p_in, p_out = ctypes.c_double(), ctypes.c_void_p(), ctypes.c_void_p()
        plant_in = _Source([col + d for col in lay.road_col for d in (0, 1)]
                           + [col + d for col in lay.force_col for d in (0, 1)])
        if not plant_in.adjacent:
            p_in.value = plant_in.address
        n_out, guarded, isfinite = len(lay.plant_outputs), lay.guarded, math.isfinite
        forces = [col + 2 for col in lay.force_col]  # each row's actuator_force
        delayed = lay.force_col
        pushes = [c.buffer.push_ramp if c.buffer.force_ramps else c.buffer.push_force
                  for c in self.ctrls]
        commands = [c.command for c in self.ctrls]
        n_ctrls = range(len(self.ctrls))
        opened = [(n, u[k0 - window.k0:].tolist()) for n, u in enumerate(window.commands)
                  if u is not None]
        fmus = []
        for n, (c, cols) in enumerate(zip(self.ctrls, lay.sensor_cols)):
            if c.port is None:
                continue
            q, source = c.port, _Source(cols)
            c_in = ctypes.c_void_p(None if source.adjacent else source.address)
            fmus.append((n, q, q.set_raw, q.step_raw, q.get_raw, q.component, q.vr_in, q.n_in,
                         q.vr_out, q.n_out, c_in, ctypes.c_void_p(), source, 8 * forces[n]))
        i = 0
        try:
            for i in range(m):
                k = k0 + i
                t = t0 + k * h
                j, address = i * width, base + i * row_bytes
                if interrupt.raised:
                    self.position = (i, k, i)
                    raise KeyboardInterrupt
                for n in n_ctrls:  # (a diverged row's delayed force is NaN'ed after)
                    u = commands[n]
                    cell[j + forces[n]] = u
                    cell[j + delayed[n]], cell[j + delayed[n] + 1] = pushes[n](u)
                for g in guarded:
                    if not abs(cell[j + g]) <= limit:
                        return i, k, i + 1, "diverged"
                if k == n_steps:
                    return i, k, i + 1, None
                if k == road_stop:
                    return i, k, i + 1, "road"
                t_arg.value = t
                if plant_in.adjacent:
                    p_in.value = address + plant_in.offset
                else:
                    for v, col in enumerate(plant_in.cols):
                        plant_in.values[v] = cell[j + col]
                status = p_set(p_comp, p_vr_in, p_n_in, p_in)
                if status > 1:
                    port.check("setReal", status, t)
                for _, q, c_set, _, _, comp, vr_in, n_in, _, _, c_in, _, source, _ in fmus:
                    if source.adjacent:
                        c_in.value = address + source.offset
                    else:
                        for v, col in enumerate(source.cols):
                            source.values[v] = cell[j + col]
                    status = c_set(comp, vr_in, n_in, c_in)
                    if status > 1:
                        q.check("setReal", status, t)
                status = p_step(p_comp, t_arg, h_arg, true)
                if status > 1:
                    port.check("doStep", status, t)
                for n, u in opened:
                    commands[n] = u[i + 1]
                for n, q, _, c_step, c_get, comp, _, _, vr_out, n_got, _, c_out, _, at in fmus:
                    status = c_step(comp, t_arg, h_arg, true)
                    if status > 1:
                        q.check("doStep", status, t)
                    # The command and the diagnostics into this row's actuator_force column
                    # and those after it; the column then gets back U(t_k).
                    c_out.value = address + at
                    status = c_get(comp, vr_out, n_got, c_out)
                    if status > 1:
                        q.check("getReal", status, t)
                    commands[n], cell[j + forces[n]] = cell[j + forces[n]], commands[n]
                p_out.value = address + row_bytes + 8  # the next row's plant outputs
                status = p_get(p_comp, p_vr_out, p_n_out, p_out)
                if status > 1:
                    port.check("getReal", status, t + h)
                nxt = j + width
                # A sum is finite when every term is (a finite sum beyond 1.8e308 is
                # checked term by term).
                if not (isfinite(sum(cell[nxt + 1:nxt + 1 + n_out]) + sum(commands))
                        or all(map(isfinite, cell[nxt + 1:nxt + 1 + n_out]))
                        and all(map(isfinite, commands))):
                    cell[nxt] = t + h
                    for n in n_ctrls:
                        cell[nxt + forces[n]] = commands[n]
                    return i + 1, k, i + 2, "non-finite"
        except FMUStepError:  # the row keeps its inputs, set before the call that failed
            self.position = (i, k0 + i, i + 1)
            raise
        finally:
            for c, command in zip(self.ctrls, commands):
                c.command = command
        return None
