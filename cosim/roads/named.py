"""Roads by name: :func:`make_road` builds any road of the project from a name in
:data:`NAMED_ROADS` or the path of a ``.csv`` profile or an OpenCRG ``.crg`` file
(see ``road_data/README.md`` for how each is made)."""

from __future__ import annotations

import math
from importlib.resources import files
from pathlib import Path

from cosim import defaults
from cosim.errors import ConfigurationError
from cosim.roads import paper
from cosim.roads.base import (
    BumpRoad,
    FlatRoad,
    Road,
    SampledRoad,
    SynthesisedRoad,
    read_csv_profile,
)
from cosim.roads.crg import read_crg_profile
from cosim.roads.iso8608 import ProfileSynthesis

#: Roads available by name (see road_data/README.md for how each is made).
NAMED_ROADS = ("flat", "bump", "bumpy-random", "rough-lane", "belgian-block",
               *(f"iso8608-{c}" for c in "ABCDEFGH"))

#: Extra length [m] synthesised beyond the end of the run for random roads.
_LENGTH_MARGIN = 5.0


def shipped_road_file(name: str) -> Path:
    """Path of a data file shipped in the ``road_data`` package."""
    return Path(str(files("road_data") / name))


def make_road(spec: str, speed: float = defaults.SPEED, *, duration: float | None = None,
              seed: int | None = None, lateral_offset: float = 0.0) -> Road:
    """Build a road from a name in :data:`NAMED_ROADS`, or the path of a CSV or OpenCRG file.

    Parameters
    ----------
    spec : str
        Road name or file path (``.csv`` profile, ``.crg`` OpenCRG surface).
    speed : float
        Vehicle speed [m/s] for every distance-domain road.
    duration : float, optional
        Length of the run [s]: random roads are synthesised long enough for it.
    seed : int, optional
        Seed of the random roads (default: each road's documented seed; 0 for ISO 8608).
    lateral_offset : float
        Lateral position v [m] of the long section read from an OpenCRG file.
    """
    if not (math.isfinite(speed) and speed > 0):
        raise ConfigurationError(f"The vehicle speed must be > 0 m/s, got {speed!r}.")
    needed = speed * duration + _LENGTH_MARGIN if duration is not None else None
    try:
        if spec == "flat":
            return FlatRoad()
        if spec == "bump":
            return BumpRoad(speed=speed)
        if spec.startswith("iso8608-") and spec in NAMED_ROADS:
            road_class = spec.rsplit("-", 1)[1]
            seed = 0 if seed is None else seed
            return SynthesisedRoad(ProfileSynthesis(road_class, seed), speed,
                                   name=f"ISO 8608 class {road_class} (seed {seed})")
        if spec in ("bumpy-random", "rough-lane"):
            make = (paper.bumpy_random_road if spec == "bumpy-random"
                    else paper.rough_straight_lane)
            kwargs = {} if seed is None else {"seed": seed}
            if needed is not None and needed > paper.PAPER_ROAD_LENGTH:
                kwargs["length"] = needed
            x, z = make(**kwargs)
            return SampledRoad(x, z, kind="distance", speed=speed, name=spec)
        path = Path(shipped_road_file("belgian_block.crg") if spec == "belgian-block" else spec)
        if path.suffix.lower() == ".crg":
            x, z = read_crg_profile(path, lateral_offset=lateral_offset)
            return SampledRoad(x, z, kind="distance", speed=speed,
                               name=f"{path.name} (v = {lateral_offset:g} m)")
        if path.suffix.lower() == ".csv" or path.exists():
            return read_csv_profile(path, speed=speed)
    except ConfigurationError:
        raise
    except (ValueError, OSError) as exc:
        raise ConfigurationError(f"Road {spec!r}: {exc}") from exc
    raise ConfigurationError(f"Unknown road {spec!r}: use one of {', '.join(NAMED_ROADS)}, or the "
                             f"path of a .csv profile or an OpenCRG .crg file.")
