"""``cosim comfort --vehicle full``: the comfort study on the full vehicle, one controller
per corner, beside the quarter car on the same roads
(:mod:`cosim.study.vehicle_comfort`, :mod:`cosim.study.vehicle_report`).

The options of ``cosim comfort`` keep their meaning (classes, speeds, seeds, stop time,
delay, ``--tuned``, ``--out``, ``--workers``, ``--fmu-dir``, ``--fmus``, ``-q``); the
vehicle plant is native where the other FMUs are (``DIR/native/VehicleRidePlant.fmu``
with ``--fmu-dir``, else built into ``OUT/fmus/native``). ``--fmi 3`` is refused: the
vehicle plant has no FMI 3.0 variant.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from cosim.build.native import native_supported
from cosim.build.vehicle import build_vehicle_fmu
from cosim.cli.common import (
    check_writable,
    comma_list,
    fmu_paths,
    report_comfort,
    show_progress,
)
from cosim.engine.point import POINT_FMUS
from cosim.engine.vehicle_run import VEHICLE_FMU
from cosim.errors import ConfigurationError, SettingsError
from cosim.interop.ssp import read_ssv
from cosim.study.vehicle_comfort import VehicleComfortSettings, vehicle_comfort_runs
from cosim.study.vehicle_report import run_vehicle_comfort


def vehicle_settings_from(args) -> VehicleComfortSettings:
    """The study's settings from the options, every distinct run checked before any FMU
    is built; a :class:`SettingsError` lists every problem."""
    problems = []
    values = {}
    for name, kind in (("speeds", float), ("seeds", int)):
        try:
            values[name] = comma_list(kind, getattr(args, name), f"--{name}")
        except ConfigurationError as exc:
            problems.append(str(exc))
            values[name] = ()
    if args.fmi != "2":
        problems.append(f"--fmi {args.fmi}: the vehicle plant has no FMI 3.0 variant; "
                        f"--vehicle full runs FMI 2.0 FMUs.")
    event = {k: v for k, v in (("event_speed", args.event_speed),
                               ("event_stop_time", args.event_stop_time)) if v is not None}
    settings = VehicleComfortSettings(
        classes=tuple(c.strip().upper() for c in args.classes.split(",") if c.strip()),
        speeds=values["speeds"], seeds=values["seeds"], stop_time=args.stop_time,
        delay=args.delay, workers=args.workers,
        tuned=tuple(read_ssv(args.tuned).items()) if args.tuned else (), **event)
    problems += [f"--{name}: give at least one value." for name in ("classes", "speeds", "seeds")
                 if not getattr(settings, name) and f"--{name}" not in " ".join(problems)]
    if not problems:
        first = dataclasses.replace(settings, seeds=settings.seeds[:1])
        for run in vehicle_comfort_runs(first):
            problems += run.point.problems()
    if problems:
        raise SettingsError(list(dict.fromkeys(problems)), "The study's settings")
    return settings


def vehicle_fmu(fmu_dir, out: Path, flavour: str | None) -> Path:
    """The vehicle plant, native where the quarter car's FMUs are (see the module
    docstring)."""
    native = flavour != "python"
    if fmu_dir is None:
        why = native_supported() if native else None
        if why and flavour == "native":
            raise ConfigurationError(f"--fmus native: {why}")
        if native and not why:
            return build_vehicle_fmu(out / "fmus" / "native", "native")
        return build_vehicle_fmu(out / "fmus")
    found = Path(fmu_dir) / "native" / f"{VEHICLE_FMU}.fmu"
    if not (native and found.is_file()):
        if flavour == "native":
            raise ConfigurationError(f"Prebuilt FMU not found: {found}; build it with "
                                     f"cosim.build.vehicle.build_vehicle_fmu('{found.parent}', "
                                     f"'native').")
        found = Path(fmu_dir) / f"{VEHICLE_FMU}.fmu"
    if not found.is_file():
        raise ConfigurationError(f"Prebuilt FMU not found: {found}; build it with "
                                 f"cosim.build.vehicle.build_vehicle_fmu('{fmu_dir}').")
    return found


def cmd_vehicle_comfort(args) -> int:
    settings = vehicle_settings_from(args)
    out = check_writable(args.out)
    fmus = dict(fmu_paths(args.fmu_dir, out, POINT_FMUS, args.fmus, args.fmi))
    fmus[VEHICLE_FMU] = vehicle_fmu(args.fmu_dir, out, args.fmus)
    return report_comfort(
        args, out, lambda: run_vehicle_comfort(out, settings, fmus, progress=show_progress(args)),
        lambda: len(vehicle_comfort_runs(settings)),
        lambda summary: [summary["ranking"]["statement"],
                         *(v["statement"] for v in summary["verdicts"])],
        "summary.csv, runs.csv, comfort.json, figures/vehicle_comfort.png")
