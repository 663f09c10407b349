r"""Road profiles fed to the plant by the master.

Every road is a function of time, :math:`z_r(t)` [m]; profiles given in
distance are driven at a constant vehicle speed :math:`V`, :math:`z_r(t) = z(x_0 + V t)`.

What the plant receives
-----------------------
Over the communication step :math:`[t_k, t_k + h)` the master sets
``road_height`` :math:`= z_r(t_k)` and ``road_velocity``
:math:`= (z_r(t_{k+1}) - z_r(t_k))/h`, and the plant integrates the straight
line between the two samples (see :mod:`fmu_plant.quarter_car`). The road the
plant sees is therefore the piecewise-linear interpolant of the road sampled
at the communication points, with its exact derivative: the road velocity is
a consistent numerical derivative, not an independent signal.

Past the end of a profile
-------------------------
A sampled profile (CSV, measured road) that ends before the stop time is an
error reported before the run starts (``past_end="error"``, the default), or,
on request, the last height is held (``past_end="hold"``). Before its first
sample a profile must not be used: it has to start at or before the start of
the run.

CSV format
----------
A header row naming two columns with their units in brackets, then one row
per sample, comma separated::

    time [s],height [m]        or        distance [m],height [m]

Recognised units: time ``s``, ``ms``; distance ``m``, ``km``; height ``m``,
``cm``, ``mm``. The abscissa must be strictly increasing, all values finite,
and there must be at least two samples.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim import defaults
from cosim.errors import ConfigurationError
from fmu_road.road_profile import bump_height

_TIME_UNITS = {"s": 1.0, "ms": 1e-3}
_DISTANCE_UNITS = {"m": 1.0, "km": 1e3}
_HEIGHT_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}
_HEADER = re.compile(r"^\s*([A-Za-z_]+)\s*\[\s*([^\]]*?)\s*\]\s*$")


class Road:
    """A road height as a function of time.

    Attributes
    ----------
    name : str
        Short description used in results and messages.
    end_time : float
        Last time [s] at which the profile is defined (``inf`` if unbounded).
    """

    name: str = "road"
    end_time: float = math.inf

    def height(self, t: np.ndarray) -> np.ndarray:
        """Road height [m] at the times ``t`` [s] (vectorised)."""
        raise NotImplementedError

    @property
    def label(self) -> str:
        """The name with the speed when the road is a distance profile driven at a speed
        (``"ISO 8608 class C (seed 0) at 20 m/s"``), for titles and summaries."""
        speed = getattr(self, "speed", None)
        if speed is None or getattr(self, "kind", "distance") != "distance" or \
                "m/s" in self.name:
            return self.name
        return f"{self.name} at {speed:g} m/s"

    def check_covers(self, start_time: float, stop_time: float, past_end: str = "error") -> None:
        """Raise :class:`ConfigurationError` if the run leaves the profile."""
        if past_end not in ("error", "hold"):
            raise ConfigurationError(f"past_end must be 'error' or 'hold', got {past_end!r}.")
        start = getattr(self, "start_time", -math.inf)
        if start_time < start - 1e-12:
            raise ConfigurationError(
                f"The road {self.name} starts at t = {start:.6g} s, after the start of the run "
                f"(t = {start_time:.6g} s).")
        if past_end == "error" and stop_time > self.end_time + 1e-9:
            raise ConfigurationError(
                f"The road {self.name} ends at t = {self.end_time:.6g} s, before the stop time "
                f"{stop_time:.6g} s; {self.past_end_advice(stop_time)}.")

    def past_end_advice(self, stop_time: float) -> str:
        """What makes a run of ``stop_time`` fit the road (for the message above)."""
        return (f"give a stop time of at most {self.end_time:.6g} s (--stop-time), or hold "
                f"the last height (--road-past-end hold)")


class FlatRoad(Road):
    """A flat road, :math:`z_r = 0`."""

    name = "flat"

    def height(self, t):
        return np.zeros_like(np.asarray(t, dtype=float))


@dataclass
class BumpRoad(Road):
    r"""The single bump of Sun, Gao & Kaynak (2013),

    .. math::  z_r(t) = \frac{A}{2}\left(1 - \cos\frac{2\pi V t}{L}\right),
               \quad 0 \le t \le L/V, \qquad z_r = 0 \text{ otherwise}.
    """

    amplitude: float = 0.1
    """Bump height A [m]."""
    length: float = 5.0
    """Bump length L [m]."""
    speed: float = defaults.SPEED
    """Vehicle speed V [m/s]."""

    def __post_init__(self):
        for name in ("length", "speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigurationError(f"The bump {name} must be > 0, got {value!r}.")
        if not math.isfinite(self.amplitude):
            raise ConfigurationError(f"The bump amplitude must be finite, got {self.amplitude!r}.")
        self.name = (f"bump (A = {self.amplitude:g} m, L = {self.length:g} m, "
                     f"V = {self.speed:g} m/s)")

    def height(self, t):
        return bump_height(t, self.amplitude, self.length, self.speed)


class SampledRoad(Road):
    """A piecewise-linear profile given in time, or in distance at a speed."""

    def __init__(self, abscissa, height, *, kind: str = "time", speed: float | None = None,
                 name: str = "profile"):
        abscissa = np.asarray(abscissa, dtype=float)
        height = np.asarray(height, dtype=float)
        if kind not in ("time", "distance"):
            raise ConfigurationError(f"kind must be 'time' or 'distance', got {kind!r}.")
        if abscissa.ndim != 1 or abscissa.shape != height.shape or abscissa.size < 2:
            raise ConfigurationError(f"The road {name} needs at least two samples of matching "
                                     f"{kind} and height; got {abscissa.size} and {height.size}.")
        if not (np.all(np.isfinite(abscissa)) and np.all(np.isfinite(height))):
            raise ConfigurationError(f"The road {name} holds a non-finite value.")
        steps = np.diff(abscissa)
        if np.any(steps <= 0):
            i = int(np.argmax(steps <= 0)) + 1
            before, after = float(abscissa[i - 1]), float(abscissa[i])
            raise ConfigurationError(f"The {kind} of road {name} is not strictly increasing at "
                                     f"sample {i + 1} ({before!r} then {after!r}).")
        if kind == "distance":
            if speed is None or not (math.isfinite(speed) and speed > 0):
                raise ConfigurationError(
                    f"A distance profile needs a speed > 0 m/s, got {speed!r}.")
            times = abscissa / speed
        else:
            times = abscissa
        self.name = name
        self.kind = kind
        self.speed = speed
        self._t = times
        self._z = height
        self.start_time = float(times[0])
        self.end_time = float(times[-1])

    def height(self, t):
        return np.interp(np.asarray(t, dtype=float), self._t, self._z)

    def past_end_advice(self, stop_time: float) -> str:
        """A profile in time lasts as long as it lasts whatever the speed; one in distance
        lasts longer at a lower speed."""
        if self.kind == "time":
            return (f"the profile is given in time, so the speed does not change its length: "
                    f"{super().past_end_advice(stop_time)}")
        length = float(self._t[-1] * self.speed)
        return (f"the profile is {length:.6g} m long: give a stop time of at most "
                f"{self.end_time:.6g} s (--stop-time), lower the speed to at most "
                f"{length / stop_time:.4g} m/s (--speed), or hold the last height "
                f"(--road-past-end hold)")


class SynthesisedRoad(Road):
    """A distance profile evaluated on demand (an ISO 8608 synthesis), driven at a speed.

    Unbounded in length and held in bounded memory: the master asks for the heights of
    one chunk of steps at a time.
    """

    start_time = 0.0

    def __init__(self, profile, speed: float, name: str):
        self.profile, self.speed, self.name = profile, speed, name

    def height(self, t):
        t = np.asarray(t, dtype=float)
        return self.profile.height(np.maximum(t, 0.0) * self.speed)


def read_csv_profile(path: str | Path, speed: float = defaults.SPEED) -> SampledRoad:
    """Read a CSV road profile (see the module docstring for the format)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigurationError(f"Road file {str(path)!r} does not exist.")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigurationError(f"Road file {str(path)!r} cannot be read as text: {exc}") from exc
    rows = [row for row in csv.reader(text.splitlines()) if row and any(c.strip() for c in row)]
    if not rows:
        raise ConfigurationError(f"Road file {str(path)!r} is empty.")
    header = rows[0]
    if len(header) != 2:
        raise ConfigurationError(
            f"{path}:1: expected two columns 'time [s],height [m]' or 'distance [m],height [m]', "
            f"got {len(header)}: {header!r}.")
    parsed = []
    for col in header:
        match = _HEADER.match(col)
        if not match:
            raise ConfigurationError(f"{path}:1: column {col.strip()!r} has no unit in brackets; "
                                     f"write e.g. 'time [s]' or 'height [m]'.")
        parsed.append((match.group(1).lower(), match.group(2)))
    (kind, x_unit), (h_name, h_unit) = parsed
    x_units = {"time": _TIME_UNITS, "distance": _DISTANCE_UNITS}.get(kind)
    if x_units is None:
        raise ConfigurationError(f"{path}:1: unknown first column {kind!r}; expected 'time' or "
                                 f"'distance'.")
    if h_name != "height":
        raise ConfigurationError(f"{path}:1: unknown second column {h_name!r}; expected 'height'.")
    if x_unit not in x_units:
        raise ConfigurationError(f"{path}:1: unknown {kind} unit {x_unit!r}; use one of "
                                 f"{', '.join(x_units)}.")
    if h_unit not in _HEIGHT_UNITS:
        raise ConfigurationError(f"{path}:1: unknown height unit {h_unit!r}; use one of "
                                 f"{', '.join(_HEIGHT_UNITS)}.")
    values = np.empty((len(rows) - 1, 2))
    for i, row in enumerate(rows[1:]):
        line = i + 2
        if len(row) != 2:
            raise ConfigurationError(f"{path}:{line}: expected 2 values, got {len(row)}: {row!r}.")
        try:
            values[i] = [float(row[0]), float(row[1])]
        except ValueError:
            raise ConfigurationError(f"{path}:{line}: not a number: {row!r}.") from None
        if not np.all(np.isfinite(values[i])):
            raise ConfigurationError(f"{path}:{line}: non-finite value {row!r}.")
        if i > 0 and values[i, 0] <= values[i - 1, 0]:
            previous = float(values[i - 1, 0])
            raise ConfigurationError(f"{path}:{line}: the {kind} {row[0].strip()} is not greater "
                                     f"than the previous {previous!r}; the profile must be "
                                     f"strictly increasing.")
    if len(values) < 2:
        raise ConfigurationError(f"Road file {str(path)!r} has {len(values)} data row(s); at least "
                                 f"two are needed.")
    x = values[:, 0] * x_units[x_unit]
    z = values[:, 1] * _HEIGHT_UNITS[h_unit]
    return SampledRoad(x, z, kind=kind, speed=speed if kind == "distance" else None,
                       name=f"{path.name}")
