"""Result of a co-simulation run: named signals on a common time grid."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import polars as pl

from cosim.engine.outputs import CsvOutput
from cosim.errors import ConfigurationError


@dataclass
class SimulationResult:
    """Signals sampled at the communication points ``time``.

    Attributes
    ----------
    time : ndarray
        Communication points [s], ``t0 + k*h``.
    signals : dict
        ``name -> ndarray`` of the same length as ``time``, SI units.
    units : dict
        ``name -> unit`` for every signal.
    success : bool
        False when the run stopped on an error or an interruption; the
        samples computed up to then are kept.
    message : str
        Why the run ended.
    diverged : bool
        True when the divergence guard stopped the run (the loop was unstable).
    diverged_time : float or None
        The time [s] at which it did.
    """

    time: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    success: bool = True
    message: str = "completed"
    diverged: bool = False
    diverged_time: float | None = None
    metadata: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)
    """Metrics of the whole run (:mod:`cosim.metrics`), computed while it ran."""

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        return self.signals[name]

    @property
    def names(self) -> list[str]:
        return ["time", *self.signals]

    def to_csv(self, path: str | Path) -> Path:
        """Write ``path`` in the CSV layout of :mod:`cosim.engine.outputs` (quoted header,
        ``time`` first, every float round-trip exact; units in ``result.units.json``
        beside it)."""
        columns = [self.time, *self.signals.values()]
        data = np.column_stack(columns) if len(self.time) else np.empty((0, len(columns)))
        out = CsvOutput(Path(path), list(self.signals), self.units, {})
        try:
            out.write(data)
        finally:
            out.close()
        return Path(path)


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a result CSV (:meth:`SimulationResult.to_csv`, ``cosim run``) into
    ``name -> array``; every float as written, bit for bit."""
    frame = pl.read_csv(path, infer_schema_length=0).cast(pl.Float64)
    return {name: frame[name].to_numpy() for name in frame.columns}


def result_blocks(path: str | Path, rows: int = 8192):
    """``(columns, blocks)`` of a result file (``.csv``, ``.npz``, ``.mf4``): the column
    names after ``time``, and an iterator of arrays of rows (``time`` first) of at most
    ``rows`` rows, so that a long result is read in bounded memory."""
    path = Path(path)
    if path.suffix == ".csv":
        lazy = pl.scan_csv(path, infer_schema_length=0).cast(pl.Float64)
        names = lazy.collect_schema().names()
        return names[1:], (frame.to_numpy() for frame in lazy.collect_batches(chunk_size=rows))
    if path.suffix == ".npz":
        data = np.load(path)
        names = [n for n in data.files if n not in ("units", "descriptions", "metadata")]
        table = np.column_stack([data[n] for n in names])
        return names[1:], (table[i:i + rows] for i in range(0, len(table), rows))
    if path.suffix == ".mf4":
        from asammdf import MDF  # the optional extra

        frame = MDF(path).to_dataframe(time_from_zero=False)
        table = np.column_stack([frame.index.to_numpy(), frame.to_numpy()])
        return list(frame.columns), (table[i:i + rows] for i in range(0, len(table), rows))
    raise ConfigurationError(f"{str(path)!r} is not a result file (.csv, .npz or .mf4).")


def json_ready(value):
    """``value`` (nested dicts, lists, tuples, numbers) as JSON can hold it: NaN and
    infinities become null, numpy scalars Python numbers."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
