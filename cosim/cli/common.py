"""What every ``cosim`` subcommand shares: exit codes (:mod:`cosim.cli.exits`), option types
and shared options, the check of an output path, progress bars, the FMUs it runs."""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path

from cosim import defaults
from cosim.build import FMU_SOURCES, build_fmu
from cosim.build.native import NATIVE_MODELS, build_native_fmu, native_supported
from cosim.build.native_fmi3 import build_native3_fmu
from cosim.cli.exits import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE  # noqa: F401
from cosim.engine.experiment import PAST_END_CHOICES, Experiment
from cosim.engine.outputs import FILE_NAMES
from cosim.errors import ConfigurationError
from cosim.interrupts import Interrupted, start_thread
from cosim.roads import make_road

#: The flavours of the plant and controller FMUs (``--fmus``).
FLAVOURS = ("python", "native")
#: The FMI versions of the native FMUs (``--fmi``), the folder of each under ``--fmu-dir``
#: and ``OUT/fmus``, and the function that builds one of them from source.
FMI_VERSIONS = {"2": ("native", build_native_fmu), "3": ("native-fmi3", build_native3_fmu)}
#: The help of --fmu-dir, the same in every command that runs FMUs.
PREBUILT_IN = "folder with prebuilt FMUs (default: build them from source into OUT/fmus)"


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


def comma_list(kind, text: str, what: str) -> tuple:
    """The values of a comma-separated option ``what`` (``--speeds``), each read by ``kind``
    (``float``, ``int``); empty items are skipped."""
    try:
        return tuple(kind(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ConfigurationError(f"{what}: {text!r} is not a comma-separated list of "
                                 f"{kind.__name__} values.") from None


def add_experiment_options(p: argparse.ArgumentParser, stop_time_default=defaults.STOP_TIME,
                           detect: bool = False, fmu_help: str | None = None,
                           fmi_help: str | None = None) -> None:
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
    add_fmu_options(p, fmu_help or PREBUILT_IN, fmi_help)


def add_quiet_option(p: argparse.ArgumentParser) -> None:
    """``-q/--quiet``, the same in every command: no progress bar and no summary (errors
    are still printed). ``--no-progress`` of sweep and tune, deprecated, is kept hidden
    with its former meaning: no progress bar (the summary still printed)."""
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress bar and no summary (errors are still printed)")
    p.add_argument("--no-progress", action="store_true", help=argparse.SUPPRESS)


def show_progress(args) -> bool:
    """Whether to draw a progress bar for the options ``args``: on a terminal, and neither
    ``--quiet`` nor ``--no-progress`` given (a bar redrawn with ``\\r`` into a file or a
    pipe is a heap of frames)."""
    quiet = getattr(args, "quiet", False) or getattr(args, "no_progress", False)
    return not quiet and sys.stderr.isatty()


def warm_up_plotting() -> None:
    """Import matplotlib (with its Agg backend) in a background thread while the command
    works: a command interrupted by Ctrl-C draws the figure of what it computed, and
    should not spend a second importing matplotlib then."""
    def target():
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot  # loaded for later

    start_thread(target, "cosim-import-matplotlib")


def add_worker_options(p: argparse.ArgumentParser, what: str = "runs") -> None:
    """``--workers N`` (a local Dask cluster) or ``--scheduler ADDRESS`` (an existing one),
    one of the two, for the commands that run on Dask (sweep, tune)."""
    cluster = p.add_mutually_exclusive_group()
    cluster.add_argument("--workers", type=positive_int, default=None, metavar="N",
                         help=f"worker processes of the local Dask cluster that runs the "
                              f"{what} (default: the machine's cores)")
    cluster.add_argument("--scheduler", default=None, metavar="ADDRESS",
                         help="submit to an existing Dask cluster, e.g. tcp://10.0.0.5:8786 "
                              "(its workers need this project installed)")


def check_writable(path: str | Path, option: str = "--out", kind: str = "folder") -> Path:
    """``path`` as a place to write a ``kind`` ("folder" or "file") into, checked before any
    work: the nearest existing folder on the way must be a folder in which a file can be
    made (tried, so that a read-only file system, ``/proc`` and permissions count for
    root too); the path itself, if it exists, must be of its kind. Raises
    ConfigurationError naming the option and the reason; leaves nothing behind."""
    path = Path(path)
    if path.exists():
        if kind == "folder" and not path.is_dir():
            raise ConfigurationError(f"{option} {path} is a file; give a folder (it is "
                                     f"created if missing).")
        if kind == "file" and path.is_dir():
            raise ConfigurationError(f"{option} {path} is a folder; give a file name.")
        if kind == "file" and not os.access(path, os.W_OK):
            raise ConfigurationError(f"{option} {path}: the file cannot be overwritten "
                                     f"(permission denied).")
    folder = path if kind == "folder" else path.parent
    existing = folder.absolute()
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigurationError(f"{option} {path}: {existing} is a file, so no folder can "
                                 f"be made under it.")
    try:
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as exc:
        raise ConfigurationError(f"{option} {path}: cannot write into {existing} "
                                 f"({exc.strerror or exc}).") from None
    return path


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
    add_quiet_option(p)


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


def add_study_options(p: argparse.ArgumentParser, default_out: str,
                      fmu_help: str = PREBUILT_IN) -> None:
    """What every study shares: its output folder, its parallel processes, its FMUs."""
    p.add_argument("--out", default=default_out, metavar="DIR",
                   help=f"output folder (default: {default_out})")
    p.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="parallel processes (default: the machine's cores)")
    add_fmu_options(p, fmu_help)


def experiment_from(args) -> Experiment:
    """The experiment of the options :func:`add_experiment_options` added, checked."""
    road = make_road(args.road, speed=args.speed, duration=args.stop_time, seed=args.seed,
                     lateral_offset=args.lateral_offset)
    experiment = Experiment(road=road, stop_time=args.stop_time, step=args.step,
                            delay=args.delay, past_end=args.road_past_end)
    experiment.check()
    return experiment


def add_fmu_options(p: argparse.ArgumentParser, fmu_help: str = PREBUILT_IN,
                    fmi_help: str | None = None) -> None:
    """``--fmu-dir``, ``--fmus`` and ``--fmi``, the same in every command that runs FMUs
    (``fmi_help`` where a command treats ``--fmi`` otherwise)."""
    p.add_argument("--fmu-dir", default=None, metavar="DIR", help=fmu_help)
    p.add_argument("--fmus", choices=FLAVOURS, default=None,
                   help="the flavour of the plant, controller, baseline, delay and "
                        "road-player FMUs, native (C) or python (pythonfmu) "
                        "(default: native where it is built, in DIR/native with --fmu-dir, "
                        "else where a C compiler is found; python otherwise)")
    p.add_argument("--fmi", choices=tuple(FMI_VERSIONS), default="2",
                   help=fmi_help or "FMI version of the native FMUs: 3 runs their FMI 3.0 "
                                    "variants, from DIR/native-fmi3 (needs --fmus native; the "
                                    "baseline FMUs stay Python FMI 2.0 FMUs) (default: 2)")


def fmu_paths(fmu_dir: str | Path | None, out: Path, names=tuple(FMU_SOURCES),
              flavour: str | None = None, fmi: str = "2") -> dict[str, Path]:
    """The FMUs ``names``: prebuilt in ``fmu_dir`` (the native flavour in ``fmu_dir/native``),
    or built from source into ``OUT/fmus`` (``OUT/fmus/native``). ``flavour`` ("python",
    "native", or None: native where it is built, see :func:`add_fmu_options`) chooses the
    flavour of those in NATIVE_MODELS; every other FMU is a Python FMU. ``fmi`` "3" takes
    the FMI 3.0 variants of the native FMUs (``native-fmi3`` instead of ``native``); it
    needs the flavour "native"."""
    check_fmi(flavour, fmi)
    folder, build_native = FMI_VERSIONS[fmi]
    natives = [n for n in names if n in NATIVE_MODELS] if flavour != "python" else []
    if flavour == "native" and not natives:
        raise ConfigurationError(f"--fmus native: none of {', '.join(names)} has a native "
                                 f"flavour (only {', '.join(NATIVE_MODELS)}).")
    paths: dict[str, Path] = {}
    if fmu_dir is None:
        why = native_supported() if natives else None
        if why and flavour == "native":
            raise ConfigurationError(f"--fmus native: {why}")
        if why:
            natives = []
        paths = {n: build_native(n, out / "fmus" / folder) for n in natives}
        paths.update({n: build_fmu(n, out / "fmus") for n in names if n not in paths})
        return {n: paths[n] for n in names}
    found = {n: Path(fmu_dir) / folder / f"{n}.fmu" for n in natives}
    if flavour != "native":  # the default: native where it was built
        found = {n: p for n, p in found.items() if p.is_file()}
    paths = {n: found.get(n, Path(fmu_dir) / f"{n}.fmu") for n in names}
    missing = [n for n, p in paths.items() if not p.is_file()]
    if missing:
        options = [" --fmus both" if flavour == "native" else ""]
        if fmi == "3":  # the FMI 3.0 variants, and the Python FMUs beside them
            options = [o for o, wanted in ((" --fmus native --fmi 3", set(missing) & set(natives)),
                                           (" --fmus python", set(missing) - set(natives)))
                       if wanted]
        commands = " and ".join(f"'cosim build{o} --out {fmu_dir}'" for o in options)
        raise ConfigurationError(f"Prebuilt FMU(s) not found: "
                                 f"{', '.join(str(paths[n]) for n in missing)}; run {commands} "
                                 f"first.")
    return paths


def check_fmi(flavour: str | None, fmi: str) -> None:
    """Refuse an FMI version the flavour cannot give: only the native FMUs have FMI 3.0
    variants."""
    if fmi not in FMI_VERSIONS:
        raise ConfigurationError(f"--fmi must be one of {', '.join(FMI_VERSIONS)}, got "
                                 f"{fmi!r}.")
    if fmi == "3" and flavour != "native":
        raise ConfigurationError(f"--fmi 3 needs --fmus native (got "
                                 f"{'--fmus ' + flavour if flavour else 'no --fmus'}): only "
                                 f"the native FMUs have FMI 3.0 variants.")


def report_comfort(args, out: Path, run, total, statements, files: str) -> int:
    """Run a comfort study (``run()`` returns its summary, the quarter car's or the
    vehicle's) and say what it found: on Ctrl-C, how many of the ``total()`` runs were done
    (``EXIT_INTERRUPTED``); else, without ``-q``, the lines ``statements(summary)`` and the
    files written (``OUT/report.md`` and ``files``)."""
    try:
        summary = run()
    except Interrupted as exc:
        print(f"cosim comfort: interrupted after {len(exc.done)} of {total()} runs; wrote "
              f"{out / 'runs.csv'} (the runs done, no verdict)", file=sys.stderr)
        return EXIT_INTERRUPTED
    if args.quiet:
        return EXIT_OK
    for line in statements(summary):
        print(line)
    print(f"{summary['runs']} runs in {summary['elapsed_s']:.0f} s; wrote {args.out}/report.md, "
          f"{files}")
    return EXIT_OK
