"""The ``cosim`` command line: all argument parsing, exit codes and settings parsing of the
project live here, one module per subcommand (``run``, ``reproduce``, ``sweep``, ``build``,
``export_ssp``, ``host_env``, ``crosscheck``), with ``main`` (the parser and the entry
point), ``common`` (exit codes, option types, the FMUs a command runs) and ``settings``
(``--set NAME=VALUE`` and the sweep's ``--grid``/``--zip`` values). Libraries never import
from here.
"""
