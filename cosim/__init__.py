"""Co-simulation of the delay-robust adaptive suspension controller and the quarter-car
plant (FMI 2.0 co-simulation FMUs), with an fmpy master; ``docs/python-api.md`` shows a
single run from Python.

The names a script of single runs needs can be imported from ``cosim`` itself; each is
imported from its module on first use, so that ``import cosim`` (and ``cosim --help``)
stays instant:

======================  ==============================  ====================================
name                    from                            what it is
======================  ==============================  ====================================
``build_all``           :mod:`cosim.build`              every FMU of the project from source
``build_fmu``           :mod:`cosim.build`              one FMU from source
``make_road``           :mod:`cosim.roads`              a road by name or from a file
``make_controller``     :mod:`cosim.engine.controllers` a controller by name (ft, passive, ...)
``Experiment``          :mod:`cosim.engine.experiment`  road, time grid and delay of a run
``run``                 :mod:`cosim.engine.master`      one co-simulation
``RunPoint``            :mod:`cosim.engine.point`       one run from named settings, checked
``run_point``           :mod:`cosim.engine.point`       run a :class:`RunPoint`
``SimulationResult``    :mod:`cosim.engine.results`     the result: signals, units, metrics
``read_csv``            :mod:`cosim.engine.results`     a ``result.csv`` back, arrays by name
``result_blocks``       :mod:`cosim.engine.results`     any result file (csv, mf4, npz) in blocks
``ConfigurationError``  :mod:`cosim.errors`             a bad setting, file or parameter
======================  ==============================  ====================================
"""

from __future__ import annotations

import importlib

#: Name -> module of the names importable from ``cosim``.
_API = {
    "build_all": "cosim.build", "build_fmu": "cosim.build", "make_road": "cosim.roads",
    "make_controller": "cosim.engine.controllers", "Experiment": "cosim.engine.experiment",
    "run": "cosim.engine.master", "RunPoint": "cosim.engine.point",
    "run_point": "cosim.engine.point", "SimulationResult": "cosim.engine.results",
    "read_csv": "cosim.engine.results", "result_blocks": "cosim.engine.results",
    "ConfigurationError": "cosim.errors",
}

__all__ = list(_API)


def __getattr__(name: str):
    if name not in _API:  # a submodule (from cosim import defaults) or a mistake
        raise AttributeError(f"module 'cosim' has no attribute {name!r}")
    value = getattr(importlib.import_module(_API[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
