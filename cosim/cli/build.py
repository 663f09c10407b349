"""``cosim build``: the project's FMUs from source."""

from __future__ import annotations

from cosim.build import build_all
from cosim.cli.common import EXIT_OK


def add_parser(subparsers):
    p = subparsers.add_parser("build", help="build the project's FMUs from source")
    p.add_argument("--out", default="build/fmus", help="output folder (default: build/fmus)")
    return cmd_build


def cmd_build(args) -> int:
    for name, path in build_all(args.out).items():
        print(f"{name}: {path}")
    return EXIT_OK
