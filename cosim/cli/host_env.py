"""``cosim host-env FMU``: what a non-Python FMI host needs to run the FMU here."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

from cosim.cli.common import EXIT_FAILED, EXIT_OK, subcommand_parser
from cosim.errors import ConfigurationError
from cosim.interop.host_support import host_env

HELP = "print what a non-Python FMI host needs to run an FMU here"
DESCRIPTION = """\
Print the environment a C/C++ FMI host needs to run one of our FMUs with this Python.

The lines (LD_PRELOAD, and PYTHONPATH where the FMU does not record its package paths)
are for a shell: eval "$(cosim host-env FMU)"."""
EXAMPLES = """\
  eval "$(cosim host-env build/fmus/SuspensionController.fmu)" && my-fmi-host ...
  cosim host-env build/fmus/SuspensionController.fmu --json"""


def add_parser(subparsers):
    p = subcommand_parser(subparsers, "host-env", HELP, DESCRIPTION, EXAMPLES)
    p.add_argument("fmu", metavar="FMU", help="the .fmu file")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    return cmd_host_env


def check_fmu(path: str | Path) -> Path:
    """``path`` if it is an FMU (a zip archive with a modelDescription.xml); otherwise
    ConfigurationError saying what it is instead."""
    path = Path(path)
    if not path.is_file():
        raise ConfigurationError(f"FMU file {str(path)!r} does not exist.")
    if not zipfile.is_zipfile(path):
        raise ConfigurationError(f"{path} is not an FMU: an FMU is a zip archive, and this "
                                 f"file is not one.")
    with zipfile.ZipFile(path) as archive:
        names = set(archive.namelist())
    if "modelDescription.xml" not in names:
        what = ("an SSP (it holds SystemStructure.ssd): give one of the FMUs in its "
                "resources/ folder" if "SystemStructure.ssd" in names else
                "a zip archive without modelDescription.xml")
        raise ConfigurationError(f"{path} is not an FMU but {what}.")
    return path


def cmd_host_env(args) -> int:
    env = host_env(check_fmu(args.fmu))
    if args.json:
        print(json.dumps({"fmu": str(env.fmu), "model_identifier": env.model_identifier,
                          "python": env.python, "python_version": env.python_version,
                          "libpython": str(env.libpython) if env.libpython else None,
                          "third_party": env.third_party, "environment": env.variables(),
                          "standalone": env.standalone, "problems": env.problems}, indent=2))
    else:
        print(env.text(), end="")
    return EXIT_FAILED if env.problems else EXIT_OK
