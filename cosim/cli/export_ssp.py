"""``cosim export-ssp``: the whole closed loop as an SSP 1.0 archive."""

from __future__ import annotations

import tempfile
from pathlib import Path

from cosim import defaults
from cosim.build import FMU_SOURCES
from cosim.build.fmus import build_fmu
from cosim.build.native import NATIVE_MODELS, native_supported
from cosim.build.vehicle import build_vehicle_fmu
from cosim.cli.common import (
    EXIT_OK,
    add_experiment_options,
    check_writable,
    experiment_from,
    fmu_paths,
    subcommand_parser,
)
from cosim.cli.settings import parse_settings
from cosim.engine.controllers import CONTROLLER_PRESETS, controller_parameters, fmu_of
from cosim.engine.point import PLANT_PREFIX, RunPoint
from cosim.engine.vehicle_run import VEHICLE_FMU, vehicle_experiment
from cosim.errors import ConfigurationError
from cosim.interop.container import build_container, toolbox_missing
from cosim.interop.ssp import PARAMETER_SET, components, export_ssp, loop_spec, read_ssv
from cosim.interop.vehicle_ssp import export_vehicle_ssp, vehicle_components, vehicle_loop_spec
from cosim.roads.vehicle import CORNERS

#: Controllers an SSP can hold: those of a controller FMU (not passive).
SSP_CONTROLLERS = tuple(name for name, preset in CONTROLLER_PRESETS.items() if preset)
#: The FMUs with a native flavour.

HELP = "write the closed loop (road, controller, delay, plant) as an SSP"
DESCRIPTION = """\
Write the closed loop as an SSP 1.0 archive for any SSP-capable master.

The archive holds the road-player, controller, input-delay and plant FMUs, their
connections and parameters, so that the loop runs without the cosim master."""
EXAMPLES = """\
  cosim export-ssp                                          the paper's loop on the bump
  cosim export-ssp --controller nocomp --road iso8608-C --out nocomp.ssp
  cosim export-ssp --parameters examples/ft_tuned.ssv --out ft_tuned.ssp
  cosim export-ssp --fmus native --container build/loop.fmu  also as one FMU (fmucontainer)
  cosim export-ssp --vehicle full --road iso8608-C --out build/vehicle.ssp
                            the full vehicle: four roads, controllers and delays, one plant
  python -c "from fmpy.ssp.simulation import simulate_ssp; r = simulate_ssp('build/loop.ssp',
    stop_time=5, step_size=0.001); print(r[-1])"      run it with fmpy (or libcosim, Ecos)"""


def add_parser(subparsers):
    p = subcommand_parser(subparsers, "export-ssp", HELP, DESCRIPTION, EXAMPLES)
    p.add_argument("--out", default="build/loop.ssp", metavar="FILE",
                   help="the .ssp file (default: build/loop.ssp)")
    p.add_argument("--controller", default=defaults.CONTROLLER, choices=SSP_CONTROLLERS,
                   help=f"controller preset: {', '.join(SSP_CONTROLLERS)}; the baselines put "
                        f"the BaselineController FMU in the controller's place "
                        f"(default: {defaults.CONTROLLER})")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a controller parameter, an LQR weight lqr_* or, with plant., a plant "
                        "parameter (--set plant.x1_0=0), as for cosim run (repeatable)")
    p.add_argument("--parameters", default=None, metavar="FILE.ssv",
                   help="an SSP parameter set file of controller parameters, e.g. a Pareto "
                        "point of cosim tune (DIR/pareto/<trial>.ssv); --set values win "
                        "(default: none)")
    p.add_argument("--plant-set", action="append", default=[], metavar="NAME=VALUE",
                   help="a plant parameter, the same as --set plant.NAME=VALUE (repeatable)")
    p.add_argument("--vehicle", choices=("quarter", "full"), default="quarter",
                   help="quarter: the quarter car; full: the full-vehicle plant "
                        "(VehicleRidePlant) with a road player, the controller and an input "
                        "delay at each corner, the rear roads the front ones a wheelbase / "
                        "speed later (docs/ssp-hosts.md) (default: quarter)")
    p.add_argument("--container", default=None, metavar="FILE.fmu",
                   help="also build the SSP into one FMU with fmucontainer (pip install "
                        "fmu-manipulation-toolbox), the SSD's parameters carried as start "
                        "values (docs/fmucontainer.md) (default: none)")
    add_experiment_options(p, fmu_help="folder with prebuilt FMUs to put into the SSP; those "
                                       "it lacks are built from source into a temporary folder "
                                       "(default: all built so)",
                           fmi_help="FMI version: only 2, the SSP packs FMI 2.0 FMUs "
                                    "(fmpy.ssp loads no FMI 3.0 FMU) (default: 2)")
    return cmd_export_ssp


def ssp_fmus(fmu_dir: str | None, flavour: str | None, tmp: Path,
             models: tuple[str, ...] | None = None) -> dict[str, Path]:
    """The FMUs to pack: those of ``fmu_dir`` (the native ones -- every model of
    :data:`cosim.build.native.NATIVE_MODELS` -- from ``fmu_dir/native`` where the flavour asks
    for them), or, without it, the native ones built into ``tmp`` where the flavour asks for
    them; the SSP export builds the rest from source. ``models`` limits the natives built to
    those (the vehicle's loop needs no quarter-car plant)."""
    natives = tuple(n for n in NATIVE_MODELS if n in FMU_SOURCES
                    and (models is None or n in models))
    if fmu_dir is None:
        return {} if flavour == "python" else _native_or_none(tmp, flavour, natives)
    fmus = {n: Path(fmu_dir) / f"{n}.fmu" for n in FMU_SOURCES
            if (Path(fmu_dir) / f"{n}.fmu").is_file()}
    if flavour != "python":
        fmus.update(fmu_paths(fmu_dir, tmp, natives, flavour))
    return fmus


def _native_or_none(tmp: Path, flavour: str | None, natives) -> dict[str, Path]:
    """The native FMUs built into ``tmp``, or none where no compiler is
    found and the flavour is the default."""
    try:
        return fmu_paths(None, tmp, natives, "native")
    except ConfigurationError:
        if flavour == "native":
            raise
        return {}


def cmd_export_ssp(args) -> int:
    if args.fmi != "2":
        raise ConfigurationError(f"cosim export-ssp packs FMI 2.0 FMUs only (fmpy.ssp, its "
                                 f"SSP host here, loads FMI 1.0 and 2.0 FMUs); leave out "
                                 f"--fmi {args.fmi}.")
    settings = parse_settings(args.set)
    controller = {**(read_ssv(args.parameters) if args.parameters else {}),
                  **{k: v for k, v in settings.items() if not k.startswith(PLANT_PREFIX)}}
    plant = {**parse_settings(args.plant_set, "--plant-set"),
             **{k.removeprefix(PLANT_PREFIX): v for k, v in settings.items()
                if k.startswith(PLANT_PREFIX)}}
    check_writable(args.out, kind="file")
    if args.container is not None:
        check_writable(args.container, "--container", kind="file")
        if Path(args.container).suffix != ".fmu":
            raise ConfigurationError(f"--container {args.container}: the file name must end "
                                     f"in .fmu.")
        why = toolbox_missing()
        if why:
            raise ConfigurationError(f"--container needs {why}.")
    if args.vehicle == "full":
        return _export_vehicle(args, controller, plant)
    RunPoint(road=args.road, controller=args.controller, delay=args.delay, speed=args.speed,
             seed=args.seed, stop_time=args.stop_time, step=args.step,
             parameters=tuple(controller.items()), plant_parameters=tuple(plant.items()),
             lateral_offset=args.lateral_offset, past_end=args.road_past_end).check()
    experiment = experiment_from(args)
    parameters = controller_parameters(args.controller, args.delay, controller)
    spec = loop_spec(experiment, parameters, plant, controller_model=fmu_of(args.controller))
    with tempfile.TemporaryDirectory() as tmp:
        path = export_ssp(args.out, spec, ssp_fmus(args.fmu_dir, args.fmus, Path(tmp)))
    print(f"wrote {path}: {', '.join(f'{c} ({m})' for c, m in components(spec).items())}; "
          f"{experiment.n_steps} steps of {args.step:g} s, tau = {args.delay:g} s, "
          f"parameter set {PARAMETER_SET!r}")
    if args.container is not None:
        print(f"wrote {build_container(path, args.container)}: the SSP as one FMU "
              f"(fmucontainer)")
    return EXIT_OK


def _export_vehicle(args, controller: dict, plant: dict) -> int:
    """``--vehicle full``: the same controller, delay and parameters at every corner."""
    experiment = vehicle_experiment(args.road, plant, speed=args.speed,
                                    stop_time=args.stop_time, step=args.step, seed=args.seed,
                                    lateral_offset=args.lateral_offset,
                                    past_end=args.road_past_end)
    parameters = controller_parameters(args.controller, args.delay, controller)
    spec = vehicle_loop_spec(experiment, dict.fromkeys(CORNERS, args.delay),
                             {c: parameters for c in CORNERS}, plant,
                             controller_model=fmu_of(args.controller))
    with tempfile.TemporaryDirectory() as tmp:
        models = ("RoadPlayer", spec.controller_model, "InputDelay")
        fmus = ssp_fmus(args.fmu_dir, args.fmus, Path(tmp), models)
        fmus.update({m: build_fmu(m, Path(tmp) / "python") for m in models if m not in fmus})
        fmus[VEHICLE_FMU] = _vehicle_plant(args.fmu_dir, args.fmus, Path(tmp))
        path = export_vehicle_ssp(args.out, spec, fmus)
    names = vehicle_components(spec)
    print(f"wrote {path}: the full vehicle, {len(names)} components ({', '.join(names)}); "
          f"{experiment.n_steps} steps of {args.step:g} s, tau = {args.delay:g} s at each "
          f"corner, rear roads {experiment.road.delay:.6g} s behind the front ones, "
          f"parameter set {PARAMETER_SET!r}")
    if args.container is not None:
        print(f"wrote {build_container(path, args.container)}: the SSP as one FMU "
              f"(fmucontainer)")
    return EXIT_OK


def _vehicle_plant(fmu_dir: str | None, flavour: str | None, tmp: Path) -> Path:
    """The ``VehicleRidePlant`` FMU of ``flavour``: from ``fmu_dir`` (``fmu_dir/native`` for
    the native one; the default flavour takes it where it is), or built into ``tmp`` (the
    default flavour: native where a compiler is found)."""
    if fmu_dir is not None:
        native, python = (Path(fmu_dir) / "native" / f"{VEHICLE_FMU}.fmu",
                          Path(fmu_dir) / f"{VEHICLE_FMU}.fmu")
        found = {"native": native, "python": python}.get(
            flavour, native if native.is_file() else python)
        if not found.is_file():
            kind = "native" if found == native else "python"
            raise ConfigurationError(f"Prebuilt FMU not found: {found}; build it with "
                                     f"cosim.build.vehicle.build_vehicle_fmu('{found.parent}', "
                                     f"flavour='{kind}').")
        return found
    why = native_supported() if flavour != "python" else None
    if why and flavour == "native":
        raise ConfigurationError(f"--fmus native: {why}")
    kind = "python" if flavour == "python" or why else "native"
    return build_vehicle_fmu(tmp / kind, flavour=kind)
