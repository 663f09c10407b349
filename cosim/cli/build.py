"""``cosim build``: the project's FMUs from source, in the Python flavour, the native one or
both."""

from __future__ import annotations

from pathlib import Path

from cosim.build import build_all
from cosim.build.native import (
    FMI2_PLATFORMS,
    PLATFORM,
    build_native_all,
    build_native_fmu,
    native_supported,
    select_platforms,
)
from cosim.build.native_fmi3 import (
    FMI3_PLATFORMS,
    HOST_PLATFORM3,
    build_native3_all,
    build_native3_fmu,
)
from cosim.build.vehicle import VEHICLE_NATIVE, build_vehicle_fmu
from cosim.cli.common import EXIT_OK, check_writable, subcommand_parser
from cosim.errors import ConfigurationError

HELP = "build the project's FMUs from source"
DESCRIPTION = """\
Build the project's FMUs from source.

The plant, controller, baseline controller, road player and input delay; with --vehicle
full the full-vehicle plant (VehicleRidePlant) as well. Each Python FMU is made a safe
guest in another tool's process (its modules under a name of its own, pythonfmu's exit
handler patched; see docs/using-the-controller-fmu.md). The native
FMUs (the models in C99, needing nothing but libc and libm) go into DIR/native/ under the
same file names; they need a C compiler (cc, or the ziglang package). --fmi 3 builds their
FMI 3.0 co-simulation variants into DIR/native-fmi3/ instead. --platforms all cross-builds
every platform's binary with `python -m ziglang cc` (the extra native-cross); without it
the running platform's is built and the others are named as left out."""
EXAMPLES = """\
  cosim build                  into build/fmus (and build/fmus/native where cc is found)
  cosim build --fmus native    only the native FMUs, into build/fmus/native
  cosim build --fmus native --platforms all           linux64, win64 and darwin64 binaries
  cosim build --fmus native --fmi 3 --platforms all   FMI 3.0, into build/fmus/native-fmi3
  cosim build --out fmus && cosim run --fmu-dir fmus
  cosim build --vehicle full   the full-vehicle plant too (cosim run --vehicle full)"""

FLAVOURS = ("python", "native", "both")


def add_parser(subparsers):
    p = subcommand_parser(subparsers, "build", HELP, DESCRIPTION, EXAMPLES)
    p.add_argument("--out", default="build/fmus", metavar="DIR",
                   help="output folder (default: build/fmus; native FMUs in DIR/native)")
    p.add_argument("--fmus", choices=FLAVOURS, default=None,
                   help="which flavour to build (default: both where a C compiler is found, "
                        "else python)")
    p.add_argument("--platforms", default=None, metavar="LIST",
                   help="native binaries to build: 'all' or a comma-separated list "
                        "(FMI 2.0: linux64,win64,darwin64; FMI 3.0: x86_64-linux,"
                        "aarch64-linux,x86_64-windows,x86_64-darwin,aarch64-darwin) "
                        "(default: the running platform)")
    p.add_argument("--fmi", choices=("2", "3"), default="2",
                   help="FMI version of the native FMUs; 3 writes DIR/native-fmi3 (default: 2)")
    p.add_argument("--vehicle", choices=("quarter", "full"), default="quarter",
                   help="full: build the full-vehicle plant VehicleRidePlant as well, in "
                        "each flavour, FMI version and platform asked for (default: quarter)")
    return cmd_build


def cmd_build(args) -> int:
    check_writable(args.out)
    flavour = args.fmus
    why = native_supported()
    if flavour is None:
        flavour = "both" if why is None else "python"
        if why is not None:
            print(f"cosim build: {why} Building the Python flavour only.")
    elif flavour != "python" and why is not None:
        raise ConfigurationError(f"--fmus {flavour}: {why}")
    vehicle = getattr(args, "vehicle", "quarter") == "full"
    if flavour in ("python", "both"):
        for name, path in build_all(args.out).items():
            print(f"{name}: {path}")
        if vehicle:
            print(f"VehicleRidePlant: {build_vehicle_fmu(args.out)}")
    if flavour == "python" and (args.platforms is not None or args.fmi != "2"):
        raise ConfigurationError("--platforms and --fmi concern the native FMUs; "
                                 "--fmus python builds none.")
    if flavour in ("native", "both"):
        _build_native(Path(args.out), args.fmi, args.platforms, vehicle)
    return EXIT_OK


def _build_native(out: Path, fmi: str, request: str | None, vehicle: bool) -> None:
    if fmi == "3":
        table, host, build, one, folder = FMI3_PLATFORMS, HOST_PLATFORM3, build_native3_all, \
            build_native3_fmu, "native-fmi3"
    else:
        table, host, build, one, folder = FMI2_PLATFORMS, PLATFORM, build_native_all, \
            build_native_fmu, "native"
    platforms, left_out = select_platforms(request, table, host)
    if left_out:
        print(f"cosim build: the ziglang package (extra native-cross) is not installed: "
              f"built {', '.join(platforms) or 'nothing'}, left out {', '.join(left_out)}.")
    if not platforms:
        return
    built = build(out / folder, platforms=platforms)
    if vehicle:
        built[VEHICLE_NATIVE.model_identifier] = one(VEHICLE_NATIVE, out / folder,
                                                     platforms=platforms)
    for name, path in built.items():
        print(f"{name} (native, FMI {fmi}, {', '.join(platforms)}): {path}")
