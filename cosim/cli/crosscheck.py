"""``cosim crosscheck``: FMI cross-check artefacts of every FMU."""

from __future__ import annotations

from cosim.cli.common import EXIT_OK, check_writable, subcommand_parser
from cosim.interop.crosscheck import write_crosscheck

HELP = "write FMI cross-check artefacts (_in.csv, _ref.csv, _ref.opt)"
DESCRIPTION = """\
Write the FMI cross-check artefacts of every FMU.

Builds every FMU and writes, per FMU, the FMU, <Model>_in.csv, <Model>_ref.csv and
<Model>_ref.opt in the layout of the FMI cross-check repository."""
EXAMPLES = """\
  cosim crosscheck                      into build/crosscheck
  cosim crosscheck --out /tmp/xc"""


def add_parser(subparsers):
    p = subcommand_parser(subparsers, "crosscheck", HELP, DESCRIPTION, EXAMPLES)
    p.add_argument("--out", default="build/crosscheck", metavar="DIR",
                   help="output folder (default: build/crosscheck)")
    return cmd_crosscheck


def cmd_crosscheck(args) -> int:
    check_writable(args.out)
    written = write_crosscheck(args.out)
    for model, d in written.items():
        print(f"{model}: {d}")
    return EXIT_OK
