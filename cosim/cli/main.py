"""The ``cosim`` command: one subcommand per module of :mod:`cosim.cli`.

Each subcommand maps onto library functions. The subcommand modules, and with them the
libraries, are imported only when a subcommand runs, so that ``cosim --help`` is instant.
User mistakes (bad options, files, parameters) print one clear message and exit with
status 2; an FMU failure during a run exits with 1 after writing what was computed; an
interrupted run exits with 130 (:mod:`cosim.cli.common`).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from importlib import metadata

from cosim.cli.common import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_USAGE
from cosim.errors import ConfigurationError, CosimError

#: Subcommand -> (module of cosim.cli, one-line help). The module's ``add_parser`` adds the
#: options and returns the handler.
SUBCOMMANDS = {
    "run": ("run", "run one co-simulation and write result.csv and metrics.json"),
    "reproduce": ("reproduce", "run the paper's section IV comparison and write the figures, "
                               "tables and report"),
    "sweep": ("sweep", "run many co-simulations over a grid or list of settings (Dask)"),
    "plot": ("plot", "overlay the runs of several cosim run folders in one figure"),
    "comfort": ("comfort", "compare the controllers' comfort and road holding from rest on "
                           "ISO 8608 roads"),
    "build": ("build", "build the project's FMUs from source"),
    "export-ssp": ("export_ssp", "write the closed loop (road, controller, delay, plant) as an "
                                 "SSP"),
    "host-env": ("host_env", "print what a non-Python FMI host needs to run an FMU here"),
    "crosscheck": ("crosscheck", "write FMI cross-check artefacts (_in.csv, _ref.csv, "
                                 "_ref.opt)"),
    "frequency-response": ("frequency_response", "measure the transmissibility through the FMUs"),
    "tune": ("tune", "search a controller's gains for stated objectives (Optuna, on Dask)"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; with ``command``, that subcommand's options are added (its module
    imported), the others are listed by name and help only."""
    parser = argparse.ArgumentParser(
        prog="cosim",
        description="Co-simulate the delay-robust adaptive suspension controller and the "
                    "quarter-car plant (FMI 2.0 co-simulation FMUs).")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="log FMU messages and progress")
    parser.add_argument("--version", action="version", version=f"cosim {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module, help_text) in SUBCOMMANDS.items():
        if name == command:
            handler = importlib.import_module(f"cosim.cli.{module}").add_parser(sub)
            sub.choices[name].set_defaults(handler=handler)
        else:
            sub.add_parser(name, help=help_text, add_help=False)
    return parser


def _version() -> str:
    try:
        return metadata.version("ft-suspension-cosim")
    except metadata.PackageNotFoundError:
        return "unknown (not installed)"


def _command(argv: list[str]) -> str | None:
    """The subcommand named in ``argv`` (the first word that is one)."""
    return next((a for a in argv if a in SUBCOMMANDS), None)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(_command(argv)).parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.handler(args)
    except ConfigurationError as exc:
        print(f"cosim {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except CosimError as exc:
        print(f"cosim {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print(f"cosim {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
