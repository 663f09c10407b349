"""``cosim delay-margin``: the delay margin per controller, from the free response on a flat
road, of the quarter car (:mod:`cosim.study.margin_runs`) or, with ``--vehicle full``, of
the full vehicle with the controller at every corner
(:mod:`cosim.study.vehicle_margin_runs`)."""

from __future__ import annotations

import dataclasses
import math
import os
import sys

import numpy as np

from cosim.cli.common import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    add_quiet_option,
    add_study_options,
    check_writable,
    fmu_paths,
    positive_float,
    positive_int,
    show_progress,
    subcommand_parser,
)
from cosim.cli.run_vehicle import vehicle_fmu
from cosim.cli.settings import parse_settings
from cosim.engine.controllers import CONTROLLER_PRESETS, fmu_of
from cosim.engine.point import point_fmus
from cosim.engine.vehicle_run import VEHICLE_FMU
from cosim.errors import ConfigurationError, SettingsError
from cosim.interrupts import Interrupted
from cosim.metrics.decay import FitWindow
from cosim.study.margin_runs import (
    MARGIN_CONTROLLERS,
    MarginSettings,
    run_delay_margins,
    write_margins,
)
from cosim.study.vehicle_margin_runs import RELEASE_PARAMETERS, VehicleMarginSettings

HELP = "measure each controller's delay margin from the free response on a flat road"
DESCRIPTION = """\
Measure each controller's delay margin from its free response on a flat road.

For every delay of a grid, the quarter car is released from x1(0) on a flat road; the decay
rate of the envelopes of x1 and of the stroke (the least-squares slope of the log of the
half-cycle peaks, two by two averaged, from --fit-start to the end of the run; the larger
rate decides) says whether the loop is stable: a rate >= 0, however small, is unstable, and
so is a run that diverged. The grid's first unstable delay brackets the margin, bisection narrows
the bracket to --tolerance, and the margin is the rate's zero crossing interpolated inside.
Writes OUT/delay_margin.json (the margins, the rates on the grid) and OUT/delay_margin.csv
(every run) and prints the margin per controller.

With --vehicle full: the full vehicle (VehicleRidePlant) with the controller at every
corner, released from heave, pitch and roll at once (--heave-0, --pitch-0, --roll-0; by
default each mode displaces the corners by 0.02 m, 0.06 m at the front left corner); the
envelopes of heave, pitch, roll and the four strokes are fitted, the largest rate decides."""
EXAMPLES = """\
  cosim delay-margin                                    ft, nocomp, emod and the baselines
  cosim delay-margin --controller ft --controller nocomp --fmus native
  cosim delay-margin --controller ft --set Gamma=80 --set L=0.06 --grid 0.04:0.06:0.005
  cosim delay-margin --vehicle full --controller ft    the full vehicle, ft at every corner
  cosim delay-margin --vehicle full --controller ft --plant-set r_roll=0.7"""


def _grid(text: str) -> tuple[float, ...]:
    """``START:STOP:STEP`` (inclusive) or ``D1,D2,...`` [s]."""
    try:
        if ":" in text:
            start, stop, step = (float(v) for v in text.split(":"))
            if not step > 0 or stop < start:
                raise ValueError
            return tuple(np.round(np.arange(start, stop + step / 2, step), 9))
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ConfigurationError(f"--grid: {text!r} is neither START:STOP:STEP with STEP > 0 "
                                 f"and STOP >= START nor a comma-separated list of delays "
                                 f"[s].") from None


def add_parser(subparsers):
    p = subcommand_parser(subparsers, "delay-margin", HELP, DESCRIPTION, EXAMPLES)
    p.add_argument("--controller", action="append",
                   choices=tuple(c for c in CONTROLLER_PRESETS if c != "passive"),
                   help=f"a controller, repeatable (default: {', '.join(MARGIN_CONTROLLERS)})")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter of every controller given (repeatable)")
    p.add_argument("--plant-set", action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter of the plant (QuarterCarPlant, or VehicleRidePlant with "
                        "--vehicle full) other than the release's (repeatable)")
    p.add_argument("--grid", default="0:0.16:0.01", metavar="START:STOP:STEP",
                   help="the delays [s] scanned first, a range or D1,D2,... "
                        "(default: 0:0.16:0.01)")
    p.add_argument("--tolerance", type=positive_float, default=MarginSettings.tolerance,
                   metavar="SECONDS", help="bisection narrows the bracket to this width [s] "
                                           "(default: 0.0001)")
    p.add_argument("--stop-time", type=positive_float, default=MarginSettings.stop_time,
                   metavar="SECONDS", help="length of every run [s] (default: 10)")
    p.add_argument("--vehicle", choices=("quarter", "full"), default="quarter",
                   help="quarter: the quarter car; full: the full vehicle with the controller "
                        "at every corner (default: quarter)")
    p.add_argument("--x1-0", type=float, default=None, metavar="M",
                   help="the quarter car's release: initial body displacement [m] "
                        "(default: 0.06)")
    for name, unit, default in (("heave", "m", VehicleMarginSettings.heave_0),
                                ("pitch", "rad, nose down positive",
                                 VehicleMarginSettings.pitch_0),
                                ("roll", "rad, left side up positive",
                                 VehicleMarginSettings.roll_0)):
        p.add_argument(f"--{name}-0", type=float, default=None, metavar="VALUE",
                       help=f"--vehicle full's release: initial {name} [{unit}] "
                            f"(default: {default:.6g})")
    p.add_argument("--fit-start", type=positive_float, default=FitWindow.start,
                   metavar="SECONDS", help="the envelope is fitted from this time to the end "
                                           "of the run, after the transient (default: 2)")
    p.add_argument("--max-rounds", type=positive_int, default=MarginSettings.max_rounds,
                   metavar="N", help="at most this many bisection runs (default: 10)")
    add_study_options(p, "delay_margin")
    add_quiet_option(p)
    return cmd_delay_margin


def _release(args) -> tuple[dict, list[str]]:
    """The release options of ``args.vehicle``'s model, and the other model's given."""
    names = ("x1_0",) if args.vehicle == "quarter" else RELEASE_PARAMETERS
    release = {n: getattr(args, n) for n in names if getattr(args, n) is not None}
    wrong = [n for n in ("x1_0", *RELEASE_PARAMETERS)
             if n not in names and getattr(args, n) is not None]
    other = "full" if args.vehicle == "quarter" else "quarter"
    return release, [f"--{n.replace('_', '-')} is a release of --vehicle {other}, not of "
                     f"--vehicle {args.vehicle}." for n in wrong]


def settings_from(args) -> tuple[list[str], MarginSettings | VehicleMarginSettings]:
    """The controllers and settings of the options, checked before any FMU is built."""
    controllers = list(dict.fromkeys(args.controller or MARGIN_CONTROLLERS))
    given = tuple(sorted(parse_settings(args.set).items()))
    release, problems = _release(args)
    kind = MarginSettings if args.vehicle == "quarter" else VehicleMarginSettings
    settings = kind(
        grid=_grid(args.grid), tolerance=args.tolerance, max_rounds=args.max_rounds,
        stop_time=args.stop_time, **release,
        window=dataclasses.replace(FitWindow(), start=args.fit_start),
        parameters=tuple((c, given) for c in controllers) if given else (),
        plant_parameters=tuple(sorted(parse_settings(args.plant_set, "--plant-set").items())))
    problems += settings.problems(controllers)
    if problems:
        raise SettingsError(problems, "The margin's settings")
    return controllers, settings


def cmd_delay_margin(args) -> int:
    controllers, settings = settings_from(args)
    out = check_writable(args.out)
    if args.vehicle == "full":
        names = tuple(dict.fromkeys(n for c in controllers if (n := fmu_of(c))))
        fmus = {VEHICLE_FMU: vehicle_fmu(args.fmu_dir, out, args.fmus, args.fmi),
                **(fmu_paths(args.fmu_dir, out, names, args.fmus, args.fmi) if names else {})}
    else:
        names = tuple(dict.fromkeys(n for c in controllers for n in point_fmus(c)))
        fmus = fmu_paths(args.fmu_dir, out, names, args.fmus, args.fmi)
    done = []

    def on_done(result):
        done.append(result[0])
        if show_progress(args):
            print(f"  {result[0]} done ({len(done)} of {len(controllers)})", file=sys.stderr)
    try:
        content = run_delay_margins(out, controllers, fmus, settings,
                                    args.workers or os.cpu_count() or 1, on_done)
    except Interrupted as exc:
        finished = dict(r for r in exc.done if r is not None)
        write_margins(out, finished, settings, math.nan)
        print(f"cosim delay-margin: interrupted after {len(finished)} of {len(controllers)} "
              f"controllers; wrote {out / 'delay_margin.json'} and .csv of those",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    if not args.quiet:
        for line in content["lines"]:
            print(line)
        print(f"{len(controllers)} controllers in {content['elapsed_s']:.0f} s; wrote "
              f"{out / 'delay_margin.json'}, {out / 'delay_margin.csv'}")
    return EXIT_OK
