"""``cosim comfort``: comfort and road holding from rest on ISO 8608 roads, the controllers
side by side (:mod:`cosim.study.comfort`)."""

from __future__ import annotations

import dataclasses

from cosim.cli.comfort_vehicle import cmd_vehicle_comfort
from cosim.cli.common import (
    add_quiet_option,
    add_study_options,
    check_writable,
    comma_list,
    fmu_paths,
    non_negative_float,
    positive_float,
    report_comfort,
    show_progress,
    subcommand_parser,
)
from cosim.engine.point import POINT_FMUS
from cosim.errors import SettingsError
from cosim.interop.ssp import read_ssv
from cosim.study.comfort import ComfortSettings, comfort_runs, run_comfort

HELP = "compare the controllers' comfort and road holding from rest on ISO 8608 roads"
DESCRIPTION = """\
Compare the controllers' comfort and road holding from rest on ISO 8608 roads.

Passive, skyhook, hybrid, LQR with and without predictor and the paper's controller, each
from rest on ISO 8608 roads of several classes and speeds and seeds (default: classes B, C,
D at 10, 20, 30 m/s, 30 s, seeds 0-2, tau = 40 ms). Writes OUT/report.md (verdicts: who
beats passive on a_w, at what cost), OUT/summary.csv (mean and spread over the seeds),
OUT/runs.csv, OUT/comfort.json and OUT/figures/comfort_pareto.png.

--vehicle full: the full vehicle, the same controller at each corner (passive, skyhook, lqr,
ft, ft-tuned), beside the quarter car on the same roads, plus the Belgian block and a bump
taken by the left wheels; OUT/report.md says whether each controller keeps its quarter-car
ranking and what pitch and roll do, OUT/figures/vehicle_comfort.png draws each controller's
a_w,z, a_v, pitch and roll over passive's per road and speed (docs/vehicle-comfort.md)."""
EXAMPLES = """\
  cosim comfort --tuned examples/ft_tuned.ssv      the full study with tuned ft (189 runs)
  cosim comfort --classes C --speeds 20 --seeds 0,1 --stop-time 10 --out comfort_c
  cosim comfort --vehicle full --tuned examples/ft_tuned.ssv --out vehicle_comfort"""


def add_parser(subparsers):
    p = subcommand_parser(subparsers, "comfort", HELP, DESCRIPTION, EXAMPLES)
    p.add_argument("--classes", default="B,C,D", metavar="B,C,D",
                   help="ISO 8608 road classes, comma separated (default: B,C,D)")
    p.add_argument("--speeds", default="10,20,30", metavar="V1,V2,...",
                   help="vehicle speeds [m/s], comma separated (default: 10,20,30)")
    p.add_argument("--seeds", default="0,1,2", metavar="S1,S2,...",
                   help="road seeds, comma separated (default: 0,1,2)")
    p.add_argument("--stop-time", type=positive_float, default=30.0, metavar="SECONDS",
                   help="length of every run [s] (default: 30)")
    p.add_argument("--delay", type=non_negative_float, default=ComfortSettings.delay,
                   metavar="SECONDS", help="actuator input delay tau [s] (default: 0.04)")
    p.add_argument("--vehicle", choices=("quarter", "full"), default="quarter",
                   help="quarter: the quarter car's study; full: the full vehicle with the "
                        "same controller at each corner, on these roads, the Belgian block "
                        "and a bump on one side, beside the quarter car on the same roads "
                        "(passive, skyhook, lqr, ft, ft-tuned; docs/vehicle-comfort.md) "
                        "(default: quarter)")
    p.add_argument("--event-speed", type=positive_float, default=None, metavar="M/S",
                   help="--vehicle full: speed over the Belgian block and the bump "
                        "(default: 12.5)")
    p.add_argument("--event-stop-time", type=positive_float, default=None, metavar="SECONDS",
                   help="--vehicle full: length of the Belgian block and bump runs "
                        "(default: 5)")
    p.add_argument("--tuned", default=None, metavar="FILE.ssv",
                   help="also run the paper's controller with these gains as ft-tuned (an "
                        "SSP parameter set, e.g. examples/ft_tuned.ssv from cosim tune) "
                        "(default: none)")
    add_study_options(p, "comfort")
    add_quiet_option(p)
    return cmd_comfort


def settings_from(args) -> ComfortSettings:
    """The study's settings from the options, every run checked before any FMU is built."""
    settings = ComfortSettings(
        classes=tuple(c.strip().upper() for c in args.classes.split(",") if c.strip()),
        speeds=comma_list(float, args.speeds, "--speeds"),
        seeds=comma_list(int, args.seeds, "--seeds"),
        stop_time=args.stop_time, delay=args.delay, workers=args.workers,
        tuned=tuple(read_ssv(args.tuned).items()) if args.tuned else ())
    problems = [f"--{name}: give at least one value." for name in ("classes", "speeds", "seeds")
                if not getattr(settings, name)]
    if not problems:
        for run in comfort_runs(dataclasses.replace(settings, seeds=settings.seeds[:1])):
            problems += run.point.problems()
    if problems:
        raise SettingsError(list(dict.fromkeys(problems)), "The study's settings")
    return settings


def cmd_comfort(args) -> int:
    if args.vehicle == "full":
        return cmd_vehicle_comfort(args)
    given = [o for o, v in (("--event-speed", args.event_speed),
                            ("--event-stop-time", args.event_stop_time)) if v is not None]
    if given:
        raise SettingsError([f"{o} applies to --vehicle full only." for o in given],
                            "The study's settings")
    settings = settings_from(args)
    out = check_writable(args.out)
    fmus = fmu_paths(args.fmu_dir, out, POINT_FMUS, args.fmus, args.fmi)
    return report_comfort(
        args, out, lambda: run_comfort(out, settings, progress=show_progress(args), fmus=fmus),
        lambda: len(comfort_runs(settings)),
        lambda summary: [v["statement"] for v in summary["verdicts"]],
        "summary.csv, runs.csv, comfort.json, figures/comfort_pareto.png")
