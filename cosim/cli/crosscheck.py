"""``cosim crosscheck``: FMI cross-check artefacts of every FMU."""

from __future__ import annotations

from cosim.cli.common import EXIT_OK
from cosim.interop.crosscheck import write_crosscheck


def add_parser(subparsers):
    p = subparsers.add_parser(
        "crosscheck", help="write FMI cross-check artefacts (_in.csv, _ref.csv, _ref.opt)",
        description="Build every FMU and write, per FMU, the FMU, <Model>_in.csv, "
                    "<Model>_ref.csv and <Model>_ref.opt in the FMI cross-check format.")
    p.add_argument("--out", default="build/crosscheck",
                   help="output folder (default: build/crosscheck)")
    return cmd_crosscheck


def cmd_crosscheck(args) -> int:
    written = write_crosscheck(args.out)
    for model, d in written.items():
        print(f"{model}: {d}")
    return EXIT_OK
