"""The native RoadPlayer against the Python road (fmu_road/road_profile.py): the same
heights and slopes at every communication point for the flat road, the bump and a table
read from the FMU's resources folder (or an absolute path), the same refusals, and its
FMU state round trip."""

from __future__ import annotations

import shutil
import zipfile

import numpy as np
import pytest
from support.native_fmi import NativeSlave

from fmu_road.road_profile import ROADS, RoadPlayerParameters, RoadProfile

pytestmark = pytest.mark.integration

OUTPUTS = ("road_height", "road_velocity")
FMI_OK, FMI_ERROR = 0, 3
TABLE = "time,height\n0.0,0.0\n0.013,0.02\n0.05,-0.01\n0.0731,0.03\n0.2,0.0\n"


@pytest.fixture(scope="module")
def road_fmu(native_fmus, tmp_path_factory):
    """The native RoadPlayer with resources/road_table.csv, as export-ssp packs it."""
    path = tmp_path_factory.mktemp("road") / "RoadPlayer.fmu"
    shutil.copy(native_fmus["RoadPlayer"], path)
    with zipfile.ZipFile(path, "a") as zf:
        zf.writestr("resources/road_table.csv", TABLE)
    return path


def _native(path, params: dict, h: float, n: int, t0: float = 0.0) -> np.ndarray:
    slave = NativeSlave(path, "road")
    try:
        assert slave.start(params, start_time=t0) == FMI_OK, slave.errors()
        rows = [slave.get(OUTPUTS)]
        for k in range(n):
            assert slave.status("doStep", t0 + k * h, h) == FMI_OK, slave.errors()
            rows.append(slave.get(OUTPUTS))
        return np.array(rows)
    finally:
        slave.free()


def _python(params: dict, h: float, n: int, resources, t0: float = 0.0) -> np.ndarray:
    road = ROADS[params.pop("road", 1)]
    profile = RoadProfile(RoadPlayerParameters(road=road, step_size=h, **params), t0,
                          resources)
    return np.array([profile.sample(k) for k in range(n + 1)])


@pytest.mark.parametrize(("params", "h", "t0"), [
    ({"road": 0}, 1e-3, 0.0), ({}, 1e-3, 0.0), ({"amplitude": 0.07, "speed": 9.0}, 2e-3, -0.05),
    ({"road": 2, "table": "road_table.csv"}, 1e-3, 0.0),
    ({"road": 2, "table": "road_table.csv"}, 3e-3, -0.01)])
def test_the_native_road_equals_the_python_road(road_fmu, tmp_path, params, h, t0):
    (tmp_path / "road_table.csv").write_text(TABLE)
    native = _native(road_fmu, {**params, "step_size": h}, h, 600, t0)
    python = _python(dict(params), h, 600, tmp_path, t0)
    np.testing.assert_array_equal(native, python)
    assert np.any(native[:, 0] != 0.0) == (params.get("road", 1) != 0)


def test_an_absolute_table_path_is_read_as_it_is(native_fmus, tmp_path):
    table = tmp_path / "my road.csv"
    table.write_text(TABLE)
    params = {"road": 2, "table": str(table)}
    np.testing.assert_array_equal(_native(native_fmus["RoadPlayer"], params, 1e-3, 100),
                                  _python(dict(params), 1e-3, 100, None))


@pytest.mark.parametrize(("params", "text"), [
    ({"road": 7}, "Parameter road = '7' is unknown; use one of flat, bump, table."),
    ({"speed": 0.0}, "Parameter speed = 0.0 is out of range: the bump speed must be a finite "
                     "number > 0."),
    ({"step_size": -1.0}, "Parameter step_size = -1.0 is out of range"),
    ({"road": 2, "table": " "}, "Parameter table is empty"),
    ({"road": 2, "table": "missing.csv"}, "cannot be read: [Errno 2]"),
])
def test_bad_parameters_are_refused_with_one_clear_message(road_fmu, params, text):
    slave = NativeSlave(road_fmu, "bad")
    try:
        assert slave.start(params) == FMI_ERROR
        assert text in slave.errors()[-1]
    finally:
        slave.free()


@pytest.mark.parametrize(("table", "text"), [
    ("time,height\n0,0\n", "needs a header row and at least two samples, it has 2 row(s)."),
    ("time,height\n0,0\n1,x\n", ":3: expected two numbers"),
    ("time,height\n0,0\n0,1\n", "are not strictly increasing."),
    ("time,height\n0,0\n1,inf\n", "holds a non-finite value.")])
def test_a_bad_table_is_refused(native_fmus, tmp_path, table, text):
    (tmp_path / "t.csv").write_text(table)
    slave = NativeSlave(native_fmus["RoadPlayer"], "bad")
    try:
        assert slave.start({"road": 2, "table": str(tmp_path / "t.csv")}) == FMI_ERROR
        assert text in slave.errors()[-1]
    finally:
        slave.free()


def test_the_first_step_adopts_the_masters_step_and_a_later_change_is_refused(road_fmu):
    h = 2e-3
    np.testing.assert_array_equal(_native(road_fmu, {}, h, 200)[1:],
                                  _python({}, h, 200, None)[1:])
    slave = NativeSlave(road_fmu, "change")
    try:
        assert slave.start({"step_size": h}) == FMI_OK
        assert slave.status("doStep", 0.0, h) == FMI_OK
        assert slave.status("doStep", h, 1e-3) == FMI_ERROR
    finally:
        slave.free()


def test_the_state_round_trips_bitwise(road_fmu):
    slave, other = NativeSlave(road_fmu, "a"), NativeSlave(road_fmu, "b")
    try:
        assert slave.start({}) == FMI_OK and other.start({}) == FMI_OK
        for k in range(40):
            slave.fmu.doStep(k * 1e-3, 1e-3)
        data = bytes(slave.fmu.serializeFMUstate(slave.fmu.getFMUstate()))
        other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(data))
        for k in range(40, 140):
            slave.fmu.doStep(k * 1e-3, 1e-3)
            other.fmu.doStep(k * 1e-3, 1e-3)
            assert slave.get(OUTPUTS) == other.get(OUTPUTS)
        assert slave.status("deSerializeFMUstate", data[:-8]) == FMI_ERROR
    finally:
        slave.free()
        other.free()
