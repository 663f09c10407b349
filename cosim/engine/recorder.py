"""Row-by-row recording of a run: in memory, streamed to result files in chunks, or both.

A long drive (one hour at 1 kHz is 3.6 million rows) must not accumulate in
memory: with ``keep_in_memory=False`` the recorder holds one chunk of rows,
hands each full chunk to the result files (:mod:`cosim.engine.outputs`) and to
the streaming metrics (:class:`cosim.metrics.MetricsAccumulator`), so memory
stays bounded whatever the length of the run. The files are finished on every
exit path, so an error or an interruption leaves a complete, readable file of
every row computed.
"""

from __future__ import annotations

import numpy as np

from cosim.engine.outputs import OutputFile

#: Rows per chunk.
CHUNK_ROWS = 8192


class Recorder:
    """Collects rows of ``len(columns)`` floats.

    Parameters
    ----------
    columns : list of str
        Signal names (without ``time``, which is the first value of each row).
    outputs : list of OutputFile
        Result files the rows are written to as they come.
    keep_in_memory : bool
        Also keep every row, for :meth:`arrays`.
    accumulators : list
        Objects with ``update(time, chunk)`` called with every flushed chunk.
    """

    def __init__(self, columns, *, outputs: list[OutputFile] = (), keep_in_memory: bool = True,
                 accumulators=(), chunk_rows: int = CHUNK_ROWS):
        self.columns = list(columns)
        self.keep_in_memory = keep_in_memory
        self.accumulators = list(accumulators)
        self._chunk = np.full((chunk_rows, 1 + len(self.columns)), np.nan)
        self._n = 0
        self._kept: list[np.ndarray] = []
        self.rows_written = 0
        self.outputs = list(outputs)

    def append(self, time: float, values) -> None:
        """Add one row: ``time`` and the values of the columns in order."""
        row = self._chunk[self._n]
        row[0] = time
        row[1:] = values
        self._n += 1
        if self._n == len(self._chunk):
            self.flush()

    def extend(self, block: np.ndarray) -> None:
        """Add whole rows at once: ``block`` has ``time`` and the columns in order.

        The rows are handed on at once (files, accumulators, memory) and copied where
        kept, so the caller may reuse ``block``.
        """
        block = np.asarray(block, dtype=float)
        if block.ndim != 2 or block.shape[1] != 1 + len(self.columns):
            raise ValueError(f"A block of rows needs {1 + len(self.columns)} columns (time and "
                             f"{len(self.columns)} signals); got shape {block.shape}.")
        self.flush()
        self._hand_on(block)

    def flush(self) -> None:
        """Hand the rows collected so far to the files, the accumulators and memory."""
        if self._n == 0:
            return
        self._hand_on(self._chunk[: self._n])
        self._n = 0  # every row is written whole before it is read again: no reset needed

    def _hand_on(self, block: np.ndarray) -> None:
        if len(block) == 0:
            return
        for output in self.outputs:
            output.write(block)
        for acc in self.accumulators:
            acc.update(block[:, 0], block[:, 1:])
        if self.keep_in_memory:  # by column: arrays() then hands out contiguous rows
            self._kept.append(np.array(block.T, order="C"))  # a copy, also of one row
        self.rows_written += len(block)

    def close(self) -> None:
        """Flush and finish every file (safe to call twice); the first error is raised
        after all files are finished."""
        try:
            self.flush()
        finally:
            errors = []
            for output in self.outputs:
                try:
                    output.close()
                except Exception as exc:  # finish the other files first
                    errors.append(exc)
            if errors:
                raise errors[0]

    def arrays(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """``(time, {name: values})`` of every row kept in memory."""
        if not self.keep_in_memory:
            raise RuntimeError("The recorder did not keep the rows in memory.")
        self.flush()
        if len(self._kept) == 1:
            data = self._kept[0]
        elif self._kept:
            data = self._kept[0] = np.concatenate(self._kept, axis=1)
            del self._kept[1:]
        else:
            data = np.empty((1 + len(self.columns), 0))
        # rows of one array, each contiguous and apart from the others
        return data[0], {n: data[i + 1] for i, n in enumerate(self.columns)}
