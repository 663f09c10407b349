"""``cosim comfort --vehicle full``: the comfort study on the full vehicle, one controller
per corner, beside the quarter car on the same roads
(:mod:`cosim.study.vehicle_comfort`, :mod:`cosim.study.vehicle_report`).

The options of ``cosim comfort`` keep their meaning (classes, speeds, seeds, stop time,
delay, ``--tuned``, ``--out``, ``--workers``, ``--fmu-dir``, ``--fmus``, ``-q``); the
vehicle plant is native where the other FMUs are (``DIR/native/VehicleRidePlant.fmu``
with ``--fmu-dir``, else built into ``OUT/fmus/native``; ``--fmi 3``: the FMI 3.0
variants, in ``DIR/native-fmi3``), :func:`cosim.cli.run_vehicle.vehicle_fmu`.
"""

from __future__ import annotations

import dataclasses

from cosim.cli.common import (
    check_fmi,
    check_writable,
    comma_list,
    fmu_paths,
    report_comfort,
    show_progress,
)
from cosim.cli.run_vehicle import vehicle_fmu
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
    try:
        check_fmi(args.fmus, args.fmi)
    except ConfigurationError as exc:
        problems.append(str(exc))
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


def cmd_vehicle_comfort(args) -> int:
    settings = vehicle_settings_from(args)
    out = check_writable(args.out)
    fmus = dict(fmu_paths(args.fmu_dir, out, POINT_FMUS, args.fmus, args.fmi))
    fmus[VEHICLE_FMU] = vehicle_fmu(args.fmu_dir, out, args.fmus, args.fmi)
    return report_comfort(
        args, out, lambda: run_vehicle_comfort(out, settings, fmus, progress=show_progress(args)),
        lambda: len(vehicle_comfort_runs(settings)),
        lambda summary: [summary["ranking"]["statement"],
                         *(v["statement"] for v in summary["verdicts"])],
        "summary.csv, runs.csv, comfort.json, figures/vehicle_comfort.png")
