"""A bounded view of a run for its picture: every signal's minimum and maximum over buckets
of rows, plus the ISO 2631-1 W_k-weighted body acceleration.

An hour at 1 kHz is 3.6 million rows; a figure needs a few thousand points. The envelope
takes the rows as the recorder hands them on (an accumulator of
:class:`cosim.engine.recorder.Recorder`), or as a result file is read back, and keeps for
each bucket of ``stride`` rows the bucket's first time and every column's minimum and
maximum: a plot of the band shows every excursion, which taking every n-th row would not.
``stride`` is a power of two, so buckets never straddle the master's blocks of 8192 rows
(with ``stride = 1`` the envelope is the signal itself). The weighted acceleration is
filtered at the full rate (its state carried from chunk to chunk), then enveloped.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import sosfilt

from cosim.metrics import iso2631
from cosim.metrics.accumulator import MIN_WK_SAMPLING_RATE

#: About as many buckets as a figure needs.
TARGET_POINTS = 10000
#: Name of the W_k-weighted acceleration in the envelope.
WEIGHTED = "body_acceleration_wk"


def stride_for(rows: int, target: int = TARGET_POINTS) -> int:
    """The smallest power of two that brings ``rows`` down to at most ``target`` buckets."""
    return 1 << max(0, math.ceil(math.log2(max(1.0, rows / target))))


class Envelope:
    """Minimum and maximum of every column over buckets of ``stride`` rows.

    Parameters
    ----------
    columns : list of str
        Names of the chunk's columns (the time is passed separately).
    stride : int
        Rows per bucket (a power of two, see :func:`stride_for`).
    step : float
        The sampling interval [s]; with a rate above 200 Hz the W_k-weighted body
        acceleration is added as :data:`WEIGHTED`.
    """

    def __init__(self, columns, stride: int, step: float):
        self.columns = list(columns)
        self.stride = int(stride)
        self._times: list[np.ndarray] = []
        self._low: list[np.ndarray] = []
        self._high: list[np.ndarray] = []
        self._acc = self.columns.index("body_acceleration") \
            if "body_acceleration" in self.columns else None
        self.weighted = self._acc is not None and 1.0 / step > MIN_WK_SAMPLING_RATE
        if self.weighted:
            self._sos = iso2631.wk_sos(1.0 / step)
            self._zi = np.zeros((self._sos.shape[0], 2))

    @property
    def names(self) -> list[str]:
        return self.columns + ([WEIGHTED] if self.weighted else [])

    def update(self, time: np.ndarray, chunk: np.ndarray) -> None:
        if len(time) == 0:
            return
        if self.weighted:
            acc = chunk[:, self._acc]
            if np.all(np.isfinite(acc)):
                a_w, self._zi = sosfilt(self._sos, acc, zi=self._zi)
            else:
                a_w = np.full(len(acc), np.nan)
            chunk = np.column_stack([chunk, a_w])
        starts = np.arange(0, len(time), self.stride)
        self._times.append(time[starts])
        self._low.append(np.minimum.reduceat(chunk, starts, axis=0))
        self._high.append(np.maximum.reduceat(chunk, starts, axis=0))

    def arrays(self) -> tuple[np.ndarray, dict[str, tuple[np.ndarray, np.ndarray]]]:
        """``(time, {name: (minimum, maximum)})`` over the buckets so far."""
        width = len(self.names)
        if not self._times:
            empty = np.empty(0)
            return empty, {n: (empty, empty) for n in self.names}
        time = np.concatenate(self._times)
        low = np.concatenate(self._low).reshape(-1, width)
        high = np.concatenate(self._high).reshape(-1, width)
        return time, {n: (low[:, i], high[:, i]) for i, n in enumerate(self.names)}
