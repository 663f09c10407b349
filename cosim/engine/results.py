"""Result of a co-simulation run: named signals on a common time grid."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.engine.recorder import write_rows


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
        """Write a CSV in the FMI cross-check style: quoted header, ``time`` first, ``%.16g``."""
        columns = [self.time, *self.signals.values()]
        data = np.column_stack(columns) if len(self.time) else np.empty((0, len(columns)))
        return write_rows(path, list(self.signals), data)


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a result CSV written by :meth:`SimulationResult.to_csv` into ``name -> array``."""
    path = Path(path)
    with path.open() as fh:
        names = [n.strip().strip('"') for n in fh.readline().strip().split(",")]
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(names)}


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
