"""Shared fixtures: the project's FMUs, built once per test session from source."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """``{model_identifier: path}`` of freshly built FMUs."""
    from cosim.build import build_all

    return build_all(tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def plant_fmu(fmus):
    return fmus["QuarterCarPlant"]


@pytest.fixture(scope="session")
def controller_fmu(fmus):
    return fmus["SuspensionController"]


def build_test_fmu(module_name: str, class_name: str, packages: tuple[str, ...], out_dir,
                   embed_paths: bool = True):
    """Build a test-only FMU from the slave ``class_name`` in ``tests/fault_fmus``."""
    import importlib
    import sys
    from pathlib import Path

    from cosim.build import FmuSource, build_script

    folder = Path(__file__).parent / "fault_fmus"
    sys.path.insert(0, str(folder))
    try:
        module = importlib.import_module(module_name)
    finally:
        sys.path.remove(str(folder))
    source = FmuSource(class_name, module.__name__, packages)
    return build_script(Path(module.__file__), getattr(module, class_name), source, out_dir,
                        embed_paths=embed_paths)


@pytest.fixture(scope="session")
def faulty_plant_fmu(tmp_path_factory):
    """The test-only plant with an injectable fault (tests/fault_fmus)."""
    return build_test_fmu("faulty_quarter_car_plant_slave", "FaultyQuarterCarPlant",
                          ("fmu_plant", "fmu_common"), tmp_path_factory.mktemp("faulty"))
