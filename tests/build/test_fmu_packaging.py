"""Packaging of the built FMUs (checklist 1-4)."""

from __future__ import annotations

import zipfile

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

pytestmark = pytest.mark.integration


def test_validate_fmu_reports_no_problem(fmus):
    for name, path in fmus.items():
        assert validate_fmu(str(path)) == [], name


def test_plant_outputs_have_units_and_no_direct_feedthrough(plant_fmu):
    md = read_model_description(str(plant_fmu))
    for unknown in md.outputs:
        assert unknown.dependencies == [], unknown.variable.name
    for v in md.modelVariables:
        if v.type == "Real":
            assert v.unit, v.name
        assert v.description, v.name
    assert md.defaultExperiment.stepSize == "0.001"


def test_no_build_leftovers_in_the_archive(fmus):
    for path in fmus.values():
        names = zipfile.ZipFile(path).namelist()
        assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]


def test_plant_outputs_are_declared_in_the_order_the_core_returns_them(plant_fmu):
    """The plant slave unpacks QuarterCar.output_values() into its outputs in table order."""
    from fmu_plant.quarter_car import OUTPUT_NAMES
    from fmu_plant.quarter_car_plant_slave import QuarterCarPlant

    assert tuple(v.name for v in QuarterCarPlant.VARIABLES if v.causality == "output") == \
        OUTPUT_NAMES
    md = read_model_description(str(plant_fmu))
    assert tuple(v.name for v in md.modelVariables if v.causality == "output") == OUTPUT_NAMES


def test_an_fmu_without_units_has_a_valid_model_description(tmp_path):
    """The schema wants at least one Unit in UnitDefinitions: none is written then."""
    from support.fmus import build_test_fmu

    path = build_test_fmu("unitless_slave", "UnitlessSlave", ("fmu_common",), tmp_path,
                          embed_paths=False)
    assert validate_fmu(str(path)) == []
    assert read_model_description(str(path)).unitDefinitions == []
