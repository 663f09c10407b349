"""``cosim build``: the project's FMUs from source, in the Python flavour, the native one or
both."""

from __future__ import annotations

from pathlib import Path

from cosim.build import build_all
from cosim.build.native import build_native_all, native_supported
from cosim.cli.common import EXIT_OK, check_writable, subcommand_parser
from cosim.errors import ConfigurationError

HELP = "build the project's FMUs from source"
DESCRIPTION = """\
Build the project's FMUs from source: plant, controller, road player and input delay.

Each Python FMU is made a safe guest in another tool's process (its modules under a name of
its own, pythonfmu's exit handler patched; see docs/using-the-controller-fmu.md). The native
FMUs (the models in C99, needing nothing but libc and libm) go into DIR/native/ under the
same file names; they need a C compiler (cc, or the ziglang package)."""
EXAMPLES = """\
  cosim build                  into build/fmus (and build/fmus/native where cc is found)
  cosim build --fmus native    only the native FMUs, into build/fmus/native
  cosim build --out fmus && cosim run --fmu-dir fmus"""

FLAVOURS = ("python", "native", "both")


def add_parser(subparsers):
    p = subcommand_parser(subparsers, "build", HELP, DESCRIPTION, EXAMPLES)
    p.add_argument("--out", default="build/fmus", metavar="DIR",
                   help="output folder (default: build/fmus; native FMUs in DIR/native)")
    p.add_argument("--fmus", choices=FLAVOURS, default=None,
                   help="which flavour to build (default: both where a C compiler is found, "
                        "else python)")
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
    if flavour in ("python", "both"):
        for name, path in build_all(args.out).items():
            print(f"{name}: {path}")
    if flavour in ("native", "both"):
        for name, path in build_native_all(Path(args.out) / "native").items():
            print(f"{name} (native): {path}")
    return EXIT_OK
