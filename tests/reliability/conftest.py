"""The FMUs of the reliability tests, extracted once per module into a temporary folder."""

from __future__ import annotations

import pytest
from support.driver import Driver


@pytest.fixture(scope="module")
def plant(plant_fmu, tmp_path_factory):
    return Driver(plant_fmu, tmp_path_factory.mktemp("plant_unzipped"))


@pytest.fixture(scope="module")
def controller(controller_fmu, tmp_path_factory):
    return Driver(controller_fmu, tmp_path_factory.mktemp("controller_unzipped"))
