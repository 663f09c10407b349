"""Shared fixtures: the project's FMUs, built once per test session from source.

Two flavours of every model exist (docs/native-fmus.md):
``fmus`` holds the pythonfmu FMUs of every model, ``native_fmus`` the C ones of
``cosim.build.native.NATIVE_MODELS``, ``native3_fmus`` their FMI 3.0 variants. A test that
takes ``flavour_fmus`` runs once per :data:`FLAVOURS` entry: with every FMU of ``fmus``, and
with the native ones in place of the Python ones.

The vehicle's FMUs (not in ``fmus`` and ``native_fmus``, which are the quarter-car loop's)
are ``vehicle_fmu`` and ``native_vehicle_fmu``, built once per session by
:func:`cosim.build.vehicle.build_vehicle_fmu` for every module that runs the vehicle; a
module that needs a ``--fmu-dir`` links them into one. ``$VEHICLE_NATIVE_FMU`` names a
native vehicle FMU to use instead of building one: the sanitizer test
(tests/fmu_vehicle/test_vehicle_native_build.py) runs the back-to-back tests once more in a
fresh process on its AddressSanitizer build.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from support.fmus import build_test_fmu, native_test_flags

from cosim.build import build_all
from cosim.build.native import build_native_all, native_supported
from cosim.build.native_fmi3 import build_native3_all
from cosim.build.vehicle import build_vehicle_fmu

#: The flavours a host test runs with (``flavour`` fixture).
FLAVOURS = ("python", "native")


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """``{model_identifier: path}`` of freshly built FMUs."""
    return build_all(tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def native_fmus(tmp_path_factory):
    """``{model_identifier: path}`` of freshly built native FMUs (every NATIVE_MODELS entry)."""
    why = native_supported()
    if why:
        pytest.skip(f"native FMUs cannot be built here: {why}")
    return build_native_all(tmp_path_factory.mktemp("native_fmus"),
                            extra_flags=native_test_flags())


@pytest.fixture(scope="session")
def native_fmu_dir(native_fmus, tmp_path_factory):
    """A ``--fmu-dir`` for ``--fmus native``: a folder whose ``native/`` holds ``native_fmus``.

    Command-level tests whose subject is not the flavour (tuning, comfort, frequency
    response) run with it: the native FMUs are the default flavour and 10-30x faster."""
    root = tmp_path_factory.mktemp("native_fmu_dir")
    (root / "native").symlink_to(next(iter(native_fmus.values())).parent, target_is_directory=True)
    return root


@pytest.fixture(scope="session")
def native3_fmus(tmp_path_factory):
    """``{model_identifier: path}`` of the FMI 3.0 variants of the native FMUs."""
    why = native_supported()
    if why:
        pytest.skip(f"native FMUs cannot be built here: {why}")
    return build_native3_all(tmp_path_factory.mktemp("native_fmi3"),
                             extra_flags=native_test_flags())


@pytest.fixture(scope="session")
def vehicle_fmu(tmp_path_factory):
    """The pythonfmu ``VehicleRidePlant.fmu``."""
    return build_vehicle_fmu(tmp_path_factory.mktemp("vehicle_fmu"))


@pytest.fixture(scope="session")
def native_vehicle_fmu(tmp_path_factory):
    """The native (C99) ``VehicleRidePlant.fmu``, or a skip with the reason."""
    if os.environ.get("VEHICLE_NATIVE_FMU"):
        return Path(os.environ["VEHICLE_NATIVE_FMU"])
    why = native_supported()
    if why:
        pytest.skip(f"the native vehicle FMU cannot be built here: {why}")
    return build_vehicle_fmu(tmp_path_factory.mktemp("native_vehicle_fmu"), flavour="native")


@pytest.fixture(scope="session", params=FLAVOURS)
def flavour(request):
    """``"python"`` or ``"native"``: which plant and controller FMUs a host test runs."""
    return request.param


@pytest.fixture(scope="session")
def flavour_fmus(flavour, fmus, request):
    """``fmus`` with the plant and the controller of ``flavour``."""
    if flavour == "python":
        return fmus
    return {**fmus, **request.getfixturevalue("native_fmus")}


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


#: Collected only by the fresh process of tests/native/test_fuzzers_in_a_fresh_process.py.
FRESH_PROCESS_FILES = ("tests/native/test_fmi_fuzzer.py", "tests/native/test_fmi3_fuzzer.py")


def pytest_collection_modifyitems(config, items):
    if os.environ.get("COSIM_FUZZ_INNER"):
        return
    moved = [i for i in items if i.nodeid.split("::")[0] in FRESH_PROCESS_FILES]
    if moved:
        items[:] = [i for i in items if i not in moved]
        config.hook.pytest_deselected(items=moved)
