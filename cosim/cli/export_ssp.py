"""``cosim export-ssp``: the whole closed loop as an SSP 1.0 archive."""

from __future__ import annotations

from pathlib import Path

from cosim import defaults
from cosim.build import FMU_SOURCES
from cosim.cli.common import EXIT_OK, non_negative_float, positive_float
from cosim.cli.settings import parse_settings
from cosim.engine.controllers import CONTROLLER_PRESETS
from cosim.engine.experiment import PAST_END_CHOICES, Experiment
from cosim.interop.ssp import COMPONENTS, PARAMETER_SET, export_ssp, loop_spec
from cosim.roads import make_road

#: Controllers an SSP can hold: those of the controller FMU (not passive).
SSP_CONTROLLERS = tuple(name for name, preset in CONTROLLER_PRESETS.items() if preset)


def add_parser(subparsers):
    p = subparsers.add_parser(
        "export-ssp", help="write the closed loop (road, controller, delay, plant) as an SSP",
        description="Write an SSP 1.0 archive with the road-player, controller, input-delay and "
                    "plant FMUs, their connections and parameters, so that an SSP-capable "
                    "master runs the closed loop without the cosim master.")
    p.add_argument("--out", default="build/loop.ssp",
                   help="the .ssp file (default: build/loop.ssp)")
    p.add_argument("--controller", default=defaults.CONTROLLER, choices=SSP_CONTROLLERS,
                   help=f"controller preset (default: {defaults.CONTROLLER})")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a controller parameter (repeatable)")
    p.add_argument("--plant-set", action="append", default=[], metavar="NAME=VALUE",
                   help="a plant parameter (repeatable)")
    p.add_argument("--road", default=defaults.ROAD,
                   help=f"road, as for cosim run (default: {defaults.ROAD})")
    p.add_argument("--speed", type=positive_float, default=defaults.SPEED,
                   help=f"vehicle speed [m/s] (default: {defaults.SPEED:g})")
    p.add_argument("--delay", type=non_negative_float, default=defaults.DELAY,
                   help=f"input delay tau [s] (default: {defaults.DELAY:g})")
    p.add_argument("--step", type=positive_float, default=defaults.STEP,
                   help=f"communication step [s] (default: {defaults.STEP:g})")
    p.add_argument("--stop-time", type=positive_float, default=defaults.STOP_TIME,
                   help=f"stop time [s] (default: {defaults.STOP_TIME:g})")
    p.add_argument("--road-past-end", choices=PAST_END_CHOICES, default="error",
                   help="a sampled road shorter than the run: error (default) or hold")
    p.add_argument("--fmu-dir", default=None, help="prebuilt FMUs (default: build from source)")
    return cmd_export_ssp


def cmd_export_ssp(args) -> int:
    road = make_road(args.road, speed=args.speed, duration=args.stop_time)
    experiment = Experiment(road=road, stop_time=args.stop_time, step=args.step,
                            delay=args.delay, past_end=args.road_past_end)
    spec = loop_spec(experiment, {**CONTROLLER_PRESETS[args.controller],
                                  **parse_settings(args.set)},
                     parse_settings(args.plant_set, "--plant-set"))
    fmus = None
    if args.fmu_dir:
        fmus = {n: Path(args.fmu_dir) / f"{n}.fmu" for n in FMU_SOURCES
                if (Path(args.fmu_dir) / f"{n}.fmu").is_file()}
    path = export_ssp(args.out, spec, fmus)
    print(f"wrote {path}: {', '.join(f'{c} ({m})' for c, m in COMPONENTS.items())}; "
          f"{experiment.n_steps} steps of {args.step:g} s, tau = {args.delay:g} s, "
          f"parameter set {PARAMETER_SET!r}")
    return EXIT_OK
