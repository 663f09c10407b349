"""``cosim build``: the project's FMUs from source."""

from __future__ import annotations

from cosim.build import build_all
from cosim.cli.common import EXIT_OK, check_writable, subcommand_parser

HELP = "build the project's FMUs from source"
DESCRIPTION = """\
Build the project's FMUs from source: plant, controller, road player and input delay.

Each FMU is made a safe guest in another tool's process (its modules under a name of its
own, pythonfmu's exit handler patched; see docs/using-the-controller-fmu.md)."""
EXAMPLES = """\
  cosim build                  into build/fmus
  cosim build --out fmus && cosim run --fmu-dir fmus"""


def add_parser(subparsers):
    p = subcommand_parser(subparsers, "build", HELP, DESCRIPTION, EXAMPLES)
    p.add_argument("--out", default="build/fmus", metavar="DIR",
                   help="output folder (default: build/fmus)")
    return cmd_build


def cmd_build(args) -> int:
    check_writable(args.out)
    for name, path in build_all(args.out).items():
        print(f"{name}: {path}")
    return EXIT_OK
