"""What every ``cosim`` subcommand shares: exit codes, option types, the FMUs it runs.

Exit codes: 0 success; 1 a failure while running (an FMU failed, a run of a sweep failed),
after writing what was computed; 2 a user mistake (bad options, files, settings), before
anything runs; 130 interrupted (Ctrl-C), after writing what was computed.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from cosim.build import FMU_SOURCES, build_fmu
from cosim.errors import ConfigurationError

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
