"""``cosim export-ssp``: the whole closed loop as an SSP 1.0 archive."""

from __future__ import annotations

from pathlib import Path

from cosim import defaults
from cosim.build import FMU_SOURCES
from cosim.cli.common import EXIT_OK, add_experiment_options, experiment_from
from cosim.cli.settings import parse_settings
from cosim.engine.controllers import CONTROLLER_PRESETS, controller_parameters, fmu_of
from cosim.interop.ssp import PARAMETER_SET, components, export_ssp, loop_spec

#: Controllers an SSP can hold: those of a controller FMU (not passive).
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
                   help="controller preset; the baselines put the BaselineController FMU in the "
                        f"controller's place (default: {defaults.CONTROLLER})")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a controller parameter, or an LQR weight lqr_* (repeatable)")
    p.add_argument("--plant-set", action="append", default=[], metavar="NAME=VALUE",
                   help="a plant parameter (repeatable)")
    add_experiment_options(p)
    return cmd_export_ssp


def cmd_export_ssp(args) -> int:
    experiment = experiment_from(args)
    parameters = controller_parameters(args.controller, args.delay, parse_settings(args.set))
    spec = loop_spec(experiment, parameters, parse_settings(args.plant_set, "--plant-set"),
                     controller_model=fmu_of(args.controller))
    fmus = None
    if args.fmu_dir:
        fmus = {n: Path(args.fmu_dir) / f"{n}.fmu" for n in FMU_SOURCES
                if (Path(args.fmu_dir) / f"{n}.fmu").is_file()}
    path = export_ssp(args.out, spec, fmus)
    print(f"wrote {path}: {', '.join(f'{c} ({m})' for c, m in components(spec).items())}; "
          f"{experiment.n_steps} steps of {args.step:g} s, tau = {args.delay:g} s, "
          f"parameter set {PARAMETER_SET!r}")
    return EXIT_OK
