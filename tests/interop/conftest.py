"""Fixtures of the host tests: the exported SSP of the host experiment and the project
master's result for it (support/hosts.py has the experiment).

Both are made with ``flavour_fmus`` (tests/conftest.py), so every test that takes them runs
with the Python and with the native plant and controller.
"""

from __future__ import annotations

import pytest
from support.hosts import CONTROLLER_SET, PLANT_SET, experiment, master


@pytest.fixture(scope="session")
def exported_ssp(flavour, flavour_fmus, tmp_path_factory):
    """The SSP of the host experiment with PLANT_SET and CONTROLLER_SET, holding the plant
    and controller of ``flavour`` (with the native flavour also the native road player and
    delay: every FMU of ``cosim.build.native.NATIVE_MODELS``)."""
    from cosim.interop.ssp import export_ssp, loop_spec

    path = tmp_path_factory.mktemp(f"ssp_{flavour}") / "loop.ssp"
    return export_ssp(path, loop_spec(experiment(), {"law": "ft", **CONTROLLER_SET}, PLANT_SET),
                      flavour_fmus)


@pytest.fixture(scope="session")
def master_result(flavour_fmus):
    """The project master on the same experiment, settings and FMUs as :func:`exported_ssp`."""
    return master(flavour_fmus, experiment(), PLANT_SET, CONTROLLER_SET)


@pytest.fixture(scope="session")
def python_master_result(fmus):
    """:func:`master_result` with the Python plant and controller (the flavours compared)."""
    return master(fmus, experiment(), PLANT_SET, CONTROLLER_SET)
