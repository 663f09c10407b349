"""What every ``cosim`` subcommand shares: exit codes, option types, the FMUs it runs.

Exit codes: 0 success; 1 a failure while running (an FMU failed, a run of a sweep failed),
after writing what was computed; 2 a user mistake (bad options, files, settings), before
anything runs; 130 interrupted (Ctrl-C), after writing what was computed.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from cosim import defaults
from cosim.build import FMU_SOURCES, build_fmu
from cosim.engine.experiment import PAST_END_CHOICES, Experiment
from cosim.errors import ConfigurationError
from cosim.roads import make_road

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def positive_float(text: str) -> float:
    """An option value: a finite number > 0."""
    value = _number(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def non_negative_float(text: str) -> float:
    """An option value: a finite number >= 0."""
    value = _number(text)
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def positive_int(text: str) -> int:
    """An option value: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text}")
    return value


def add_experiment_options(p: argparse.ArgumentParser) -> None:
    """The options of one experiment -- road, speed, delay, step, stop time -- with the
    defaults of :mod:`cosim.defaults`, and where the FMUs come from."""
    p.add_argument("--road", default=defaults.ROAD,
                   help="road: flat, bump, bumpy-random, rough-lane, belgian-block, iso8608-A ... "
                        "iso8608-H, or the path of a .csv profile or an OpenCRG .crg file "
                        f"(default: {defaults.ROAD})")
    p.add_argument("--seed", type=int, default=defaults.SEED,
                   help="seed of the random roads (default: each road's documented seed)")
    p.add_argument("--lateral-offset", type=float, default=0.0,
                   help="lateral position v [m] of the long section of an OpenCRG road (default 0)")
    p.add_argument("--speed", type=positive_float, default=defaults.SPEED,
                   help="vehicle speed [m/s] for distance profiles and the bump "
                        f"(default: {defaults.SPEED:g})")
    p.add_argument("--delay", type=non_negative_float, default=defaults.DELAY,
                   help=f"actuator input delay tau [s] (default: {defaults.DELAY:g})")
    p.add_argument("--step", type=positive_float, default=defaults.STEP,
                   help=f"communication step [s] (default: {defaults.STEP:g})")
    p.add_argument("--stop-time", type=positive_float, default=defaults.STOP_TIME,
                   help=f"stop time [s] (default: {defaults.STOP_TIME:g})")
    p.add_argument("--road-past-end", choices=PAST_END_CHOICES, default="error",
                   help="a sampled road shorter than the run: error (default) or hold its last "
                        "height")
    p.add_argument("--fmu-dir", default=None,
                   help="folder with prebuilt FMUs (default: build them from source)")


def experiment_from(args) -> Experiment:
    """The experiment of the options :func:`add_experiment_options` added, checked."""
    road = make_road(args.road, speed=args.speed, duration=args.stop_time, seed=args.seed,
                     lateral_offset=args.lateral_offset)
    experiment = Experiment(road=road, stop_time=args.stop_time, step=args.step,
                            delay=args.delay, past_end=args.road_past_end)
    experiment.check()
    return experiment


def fmu_paths(fmu_dir: str | Path | None, out: Path, names=tuple(FMU_SOURCES)) -> dict[str, Path]:
    """The FMUs ``names``: prebuilt in ``fmu_dir``, or built from source into ``OUT/fmus``."""
    if fmu_dir is None:
        return {name: build_fmu(name, out / "fmus") for name in names}
    paths = {name: Path(fmu_dir) / f"{name}.fmu" for name in names}
    missing = [str(p) for p in paths.values() if not p.is_file()]
    if missing:
        raise ConfigurationError(f"Prebuilt FMU(s) not found: {', '.join(missing)}; run "
                                 f"'cosim build --out {fmu_dir}' first.")
    return paths
