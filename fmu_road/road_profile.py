r"""Road heights for the ``RoadPlayer`` FMU, free of FMI.

The player reproduces exactly what the project's master feeds the plant
(:mod:`cosim.roads`): at the communication point :math:`t_k = t_0 + k h`

.. math::

    \texttt{road\_height}_k = z_r(t_k), \qquad
    \texttt{road\_velocity}_k = \frac{z_r(t_{k+1}) - z_r(t_k)}{h},

the slope of the road over the coming step, so that a plant integrating the
straight line :math:`z_{r,k} + v_{r,k}(t - t_k)` sees the piecewise-linear
interpolant of the samples with its exact derivative.

Roads
-----
``flat``
    :math:`z_r = 0`.
``bump``
    The single bump of Sun, Gao & Kaynak (2013),
    :math:`z_r(t) = \frac{A}{2}\left(1 - \cos\frac{2\pi V t}{L}\right)` for
    :math:`0 \le t \le L/V`, zero otherwise (:func:`bump_height`, which
    :class:`cosim.roads.BumpRoad` calls too).
``table``
    A sampled profile ``time [s],height [m]`` (CSV with one header row),
    linearly interpolated; before the first sample and after the last one
    the end heights are held. Sampled at the master's communication points,
    the interpolant returns the samples themselves, bit for bit.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmu_common.errors import ParameterError

__all__ = ["ROADS", "RoadPlayerParameters", "RoadProfile", "RoadConfigurationError",
           "bump_height", "read_time_table"]

#: Road kinds the player knows.
ROADS = ("flat", "bump", "table")

#: Relative tolerance on the communication step (FMI masters pass e.g. 0.0009999999999994458).
STEP_RELATIVE_TOLERANCE = 1e-9


def bump_height(t, amplitude: float, length: float, speed: float) -> np.ndarray:
    r"""The bump of Sun, Gao & Kaynak (2013) at the times ``t`` [s] (vectorised):
    :math:`\frac{A}{2}(1 - \cos\frac{2\pi V t}{L})` for :math:`0 \le t \le L/V`, else 0.

    The one definition of the bump: the ``RoadPlayer`` FMU and the project's master
    (:class:`cosim.roads.BumpRoad`) both call it, so their heights agree bit for bit.
    """
    t = np.asarray(t, dtype=float)
    inside = (t >= 0.0) & (t <= length / speed)
    z = 0.5 * amplitude * (1.0 - np.cos(2.0 * np.pi * speed * t / length))
    return np.where(inside, z, 0.0)


class RoadConfigurationError(ParameterError):
    """Invalid road parameters; ``problems`` lists every one of them."""


@dataclass(frozen=True)
class RoadPlayerParameters:
    """Parameters of the road player."""

    road: str = "bump"
    """Road kind: flat, bump or table."""
    amplitude: float = 0.1
    """Bump height A [m]."""
    length: float = 5.0
    """Bump length L [m]."""
    speed: float = 12.5
    """Vehicle speed V [m/s] over the bump."""
    step_size: float = 0.001
    """Communication step h [s] of the master: road_velocity is the slope over one such step."""
    table: str = ""
    """For road = table: the CSV file, absolute or relative to the FMU's resources folder."""

    def validate(self) -> list[str]:
        problems = []
        if self.road not in ROADS:
            problems.append(f"Parameter road = {self.road!r} is unknown; use one of "
                            f"{', '.join(ROADS)}.")
        if not (math.isfinite(self.step_size) and self.step_size > 0):
            problems.append(f"Parameter step_size = {self.step_size!r} is out of range: it must "
                            f"be a finite number > 0 s.")
        if self.road == "bump":
            for name in ("length", "speed"):
                value = getattr(self, name)
                if not (math.isfinite(value) and value > 0):
                    problems.append(f"Parameter {name} = {value!r} is out of range: the bump "
                                    f"{name} must be a finite number > 0.")
            if not math.isfinite(self.amplitude):
                problems.append(f"Parameter amplitude = {self.amplitude!r} must be finite.")
        if self.road == "table" and not self.table.strip():
            problems.append("Parameter table is empty: road = table needs a CSV file "
                            "'time [s],height [m]'.")
        return problems


def read_time_table(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a ``time [s],height [m]`` CSV file; times strictly increasing, values finite."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise RoadConfigurationError([f"Road table {str(path)!r} cannot be read: {exc}"]) from None
    rows = [r for r in csv.reader(text.splitlines()) if r and any(c.strip() for c in r)]
    if len(rows) < 3:
        raise RoadConfigurationError([f"Road table {str(path)!r} needs a header row and at "
                                      f"least two samples, it has {len(rows)} row(s)."])
    values = np.empty((len(rows) - 1, 2))
    for i, row in enumerate(rows[1:]):
        try:
            values[i] = [float(row[0]), float(row[1])]
        except (ValueError, IndexError):
            raise RoadConfigurationError([f"{path}:{i + 2}: expected two numbers, got "
                                          f"{row!r}."]) from None
    if not np.all(np.isfinite(values)):
        raise RoadConfigurationError([f"Road table {str(path)!r} holds a non-finite value."])
    if np.any(np.diff(values[:, 0]) <= 0):
        raise RoadConfigurationError([f"The times of road table {str(path)!r} are not strictly "
                                      f"increasing."])
    return values[:, 0].copy(), values[:, 1].copy()


class RoadProfile:
    """Road height and slope at the communication points :math:`t_k = t_0 + k h`.

    Parameters
    ----------
    params : RoadPlayerParameters
        Checked on construction (:class:`RoadConfigurationError` lists every problem).
    start_time : float
        :math:`t_0` [s].
    resources : str or Path, optional
        Folder that a relative ``table`` path is resolved against.
    """

    def __init__(self, params: RoadPlayerParameters, start_time: float = 0.0,
                 resources: str | Path | None = None):
        problems = params.validate()
        if problems:
            raise RoadConfigurationError(problems)
        self.params = params
        self.start_time = float(start_time)
        self._t = self._z = None
        if params.road == "table":
            path = Path(params.table)
            if not path.is_absolute() and resources is not None:
                path = Path(resources) / path
            self._t, self._z = read_time_table(path)

    def height(self, t) -> np.ndarray:
        """Road height [m] at the times ``t`` [s] (vectorised)."""
        t = np.asarray(t, dtype=float)
        p = self.params
        if p.road == "flat":
            return np.zeros_like(t)
        if p.road == "bump":
            return bump_height(t, p.amplitude, p.length, p.speed)
        return np.interp(t, self._t, self._z)

    def time(self, k: int) -> float:
        """The communication point :math:`t_k = t_0 + k h` [s]."""
        return self.start_time + k * self.params.step_size

    def sample(self, k: int) -> tuple[float, float]:
        """``(road_height, road_velocity)`` at :math:`t_k`: the height and the slope over
        :math:`[t_k, t_{k+1}]`."""
        h = self.params.step_size
        z = self.height(np.array([self.time(k), self.time(k + 1)]))
        return float(z[0]), float((z[1] - z[0]) / h)

    def accepts_step(self, step_size: float) -> bool:
        """Whether a master's step size is the configured one (within round-off)."""
        h = self.params.step_size
        return math.isfinite(step_size) and abs(step_size - h) <= STEP_RELATIVE_TOLERANCE * h
