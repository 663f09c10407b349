"""What ``cosim run`` shares between the quarter car (:mod:`cosim.cli.run`) and the full
vehicle (:mod:`cosim.cli.run_vehicle`): the options' defaults, the stop time a sampled road
gives, the check of the output formats, the progress bar, the note of a partial run's
figure, the provenance record of ``metrics.json`` and reading it back for ``--from``."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from tqdm import tqdm

from cosim import defaults, provenance
from cosim.cli.common import show_progress
from cosim.errors import ConfigurationError
from cosim.roads import make_road, shipped_road_file

#: The options of a run and their built-in defaults (None for stop_time: the road decides).
OPTION_DEFAULTS = {"controller": defaults.CONTROLLER, "road": defaults.ROAD,
                   "seed": defaults.SEED, "lateral_offset": 0.0, "speed": defaults.SPEED,
                   "delay": defaults.DELAY, "step": defaults.STEP, "stop_time": None,
                   "road_past_end": "error", "record_weights": False, "format": ["csv"],
                   "plot": True}


def default_stop_time(values: dict, sources: dict) -> None:
    """Without a stop time, a run on a sampled road lasts as long as the road at the run's
    speed (rounded down to a whole number of steps); on the other roads 5 s."""
    if values["stop_time"] is not None:
        return
    road = make_road(values["road"], speed=values["speed"], seed=values["seed"],
                     lateral_offset=values["lateral_offset"])
    stop = defaults.STOP_TIME
    if math.isfinite(road.end_time) and values["step"] > 0:
        stop = math.floor(road.end_time / values["step"] + 1e-9) * values["step"]
        sources["stop_time"] = "default: the road's duration"
    values["stop_time"] = stop


def progress_bar(args, stop_time: float):
    """A bar of simulated time on a terminal, shown once a run takes over a second."""
    bar = tqdm(total=stop_time, unit="s", desc="simulated", delay=1.0, leave=False,
               disable=not show_progress(args),
               bar_format="{desc}: {n:.1f}/{total:g} s |{bar}| {elapsed}<{remaining}")
    return bar, lambda t: bar.update(t - bar.n)


def partial_note(result, stop_time: float) -> str:
    """What a figure of a run that did not complete holds: ``"INTERRUPTED at t = 2.31 s of
    5 s"``, ``"DIVERGED at ..."`` or ``"FAILED at ...: why"``; empty for a complete run."""
    if result.success:
        return ""
    end = result.metrics.get("end_time")
    at = f"at t = {end:.4g} s of {stop_time:g} s" if end is not None else \
        f"before t = 0 of {stop_time:g} s"
    if result.diverged:
        return f"DIVERGED {at}"
    if result.message.startswith("interrupted"):
        return f"INTERRUPTED {at}"
    return f"FAILED {at}: {result.message}"


def output_problems(formats) -> list[str]:
    if "mdf4" in formats:
        try:
            import asammdf  # noqa: F401  (the optional extra)
        except ImportError:
            return ["--format mdf4 needs asammdf: pip install \".[mdf]\" (or pip install "
                    "asammdf)."]
    return []


def road_file_record(spec: str) -> dict:
    """``{"file", "sha256"}`` of the road file a run reads (a CSV or OpenCRG file given by
    its path, or the shipped Belgian block), else ``{}``."""
    path = shipped_road_file("belgian_block.crg") if spec == "belgian-block" else Path(spec)
    if path.suffix.lower() in (".csv", ".crg") and path.is_file():
        return {"file": str(path.resolve()), "sha256": provenance.file_sha256(path)}
    return {}


def run_record(values: dict, sources: dict, parameters: dict, fmus: dict, road: dict,
               started) -> dict:
    """What ``metrics.json`` holds beside the metrics, the quarter car's and the vehicle's:
    every setting with its source, the FMUs' ``parameters``, and the provenance (the
    software, each FMU of ``fmus``, the ``road`` record, the command line and the time
    ``started``; the caller adds ``wall_time_s``)."""
    return {"settings": {k: {"value": v, "source": sources[k]} for k, v in values.items()},
            "parameters": parameters,
            "provenance": {"software": provenance.software(),
                           "fmus": {n: provenance.fmu_record(p) for n, p in fmus.items()},
                           "road": road, "command": ["cosim", *sys.argv[1:]],
                           "started": started.isoformat(timespec="seconds")}}


def read_record(path: str) -> dict:
    """The ``metrics.json`` at ``path`` as written by ``cosim run`` (its ``settings`` with
    a value each, and its ``parameters``), or one error naming the file."""
    try:
        record = json.loads(Path(path).read_text())
        if not all(isinstance(v, dict) and "value" in v for v in record["settings"].values()) \
                or not isinstance(record["parameters"], dict):
            raise ValueError("its settings or parameters are not those of cosim run")
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ConfigurationError(f"--from {path}: not a metrics.json written by cosim run "
                                 f"({type(exc).__name__}: {exc}).") from None
    return record


def recorded_vehicle(path: str | None) -> str | None:
    """The model (``"quarter"`` or ``"full"``) of the run recorded at ``path``; None
    without ``--from``."""
    if path is None:
        return None
    vehicle = read_record(path)["settings"].get("vehicle", {"value": "quarter"})["value"]
    return "full" if vehicle == "full" else "quarter"


def repeats(recorded: dict, default) -> bool:
    """Whether a recorded FMU parameter (``{"value", "source"}``) is set again to repeat the
    run: every value that was set, and a default only where today's ``default`` differs
    from it. Values that follow an option (``tau_nominal`` the delay, a controller's own
    values) follow it again, so that an option given beside ``--from`` still acts."""
    if recorded["source"] in ("delay", "controller", "lqr design"):
        return False
    return recorded["source"] != "default" or default != recorded["value"]


def resolve_options(args, recorded: dict) -> tuple[dict, dict]:
    """``(values, sources)`` of every option of :data:`OPTION_DEFAULTS`: given here
    (``option``), ``recorded`` in the run of ``--from FILE`` (``--from FILE``), or the
    default (``default``)."""
    values, sources = {}, {}
    for name, default in OPTION_DEFAULTS.items():
        given = getattr(args, name, None)
        if given not in (None, []):
            values[name], sources[name] = given, "option"
        elif name in recorded:
            values[name], sources[name] = recorded[name], f"--from {args.from_file}"
        else:
            values[name], sources[name] = default, "default"
    return values, sources
