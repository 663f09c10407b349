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
from cosim.engine.outputs import FILE_NAMES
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


def add_experiment_options(p: argparse.ArgumentParser, stop_time_default=defaults.STOP_TIME,
                           detect: bool = False) -> None:
    """The options of one experiment -- road, speed, delay, step, stop time -- with the
    defaults of :mod:`cosim.defaults`, and where the FMUs come from. With ``detect`` every
    default is None, so that the command can tell an option given from one left out (the
    help still names the default)."""
    def default(value):
        return None if detect else value

    p.add_argument("--road", default=default(defaults.ROAD), metavar="ROAD",
                   help="flat, bump, bumpy-random, rough-lane, belgian-block, iso8608-A ... "
                        "iso8608-H, or the path of a .csv profile or an OpenCRG .crg file "
                        f"(default: {defaults.ROAD})")
    p.add_argument("--seed", type=int, default=default(defaults.SEED), metavar="N",
                   help="seed of the random roads (default: each road's documented seed)")
    p.add_argument("--lateral-offset", type=float, default=default(0.0), metavar="V",
                   help="lateral position v [m] of the long section of an OpenCRG road "
                        "(default: 0)")
    p.add_argument("--speed", type=positive_float, default=default(defaults.SPEED),
                   metavar="M_PER_S", help="vehicle speed [m/s] for distance profiles and the "
                                           f"bump (default: {defaults.SPEED:g})")
    p.add_argument("--delay", type=non_negative_float, default=default(defaults.DELAY),
                   metavar="SECONDS",
                   help=f"actuator input delay tau [s] (default: {defaults.DELAY:g})")
    p.add_argument("--step", type=positive_float, default=default(defaults.STEP),
                   metavar="SECONDS", help=f"communication step h [s] (default: "
                                           f"{defaults.STEP:g})")
    stop_help = (f"stop time [s] (default: {stop_time_default:g})" if stop_time_default
                 else f"stop time [s] (default: the duration of a sampled road at the run's "
                      f"speed, {defaults.STOP_TIME:g} for the others)")
    p.add_argument("--stop-time", type=positive_float, default=default(stop_time_default),
                   metavar="SECONDS", help=stop_help)
    p.add_argument("--road-past-end", choices=PAST_END_CHOICES, default=default("error"),
                   help="a sampled road shorter than the run: error, or hold its last height "
                        "(default: error)")
    p.add_argument("--fmu-dir", default=None, metavar="DIR",
                   help="folder with prebuilt FMUs (default: build them from source into "
                        "OUT/fmus)")


def add_output_options(p: argparse.ArgumentParser, default_out: str) -> None:
    """Where a run writes, in which formats, with or without its picture; how much it says."""
    p.add_argument("--out", default=default_out, metavar="DIR",
                   help=f"output folder (default: {default_out})")
    p.add_argument("--format", action="append", default=[], choices=tuple(FILE_NAMES),
                   help="result file format, repeatable: csv (result.csv, units in "
                        "result.units.json), mdf4 (result.mf4, needs pip install \".[mdf]\"), "
                        "npz (result.npz) (default: csv)")
    p.add_argument("--no-plot", dest="plot", action="store_false", default=None,
                   help="do not draw OUT/run.png")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress bar and no summary (errors are still printed)")


def subcommand_parser(subparsers, name: str, help: str, description: str,
                      examples: str) -> argparse.ArgumentParser:
    """The parser of subcommand ``name``: ``help`` in ``cosim --help``, ``description``
    (its first line says what the command does) and ``examples`` in ``cosim NAME --help``,
    with ``-v`` accepted after the subcommand as before it."""
    p = subparsers.add_parser(name, help=help, description=description,
                              epilog="examples:\n" + examples,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                   help="log FMU messages and progress (also before the subcommand)")
    return p


#: The help of --fmu-dir: studies that build their FMUs, and those that take prebuilt ones.
BUILD_INTO = "where to build the FMUs (default: OUT/fmus)"
PREBUILT_IN = "folder with prebuilt FMUs (default: build them into OUT/fmus)"


def add_study_options(p: argparse.ArgumentParser, default_out: str,
                      fmu_help: str = BUILD_INTO) -> None:
    """What every study shares: its output folder, its parallel processes, its FMUs."""
    p.add_argument("--out", default=default_out, metavar="DIR",
                   help=f"output folder (default: {default_out})")
    p.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="parallel processes (default: the machine's cores)")
    p.add_argument("--fmu-dir", default=None, metavar="DIR", help=fmu_help)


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
