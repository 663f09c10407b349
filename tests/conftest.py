"""Shared fixtures: the project's FMUs, built once per test session from source."""

from __future__ import annotations

import pytest
from support.fmus import build_test_fmu

from cosim.build import build_all


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """``{model_identifier: path}`` of freshly built FMUs."""
    return build_all(tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def plant_fmu(fmus):
    return fmus["QuarterCarPlant"]


@pytest.fixture(scope="session")
def controller_fmu(fmus):
    return fmus["SuspensionController"]


@pytest.fixture(scope="session")
def faulty_plant_fmu(tmp_path_factory):
    """The test-only plant with an injectable fault (support/fault_fmus)."""
    return build_test_fmu("faulty_quarter_car_plant_slave", "FaultyQuarterCarPlant",
                          ("fmu_plant", "fmu_common"), tmp_path_factory.mktemp("faulty"))
