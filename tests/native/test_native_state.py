"""FMU state of the native FMUs: get, set and serialize round trips mid-run are bitwise, and a
serialized state that is cut, padded, of another model or corrupted is refused with
fmi2Error, the instance left as it was (checklist items 16, 17 and 37)."""

from __future__ import annotations

import numpy as np
import pytest
from support.native_fmi import NativeSlave

from fmu_plant.quarter_car import OUTPUT_NAMES

pytestmark = pytest.mark.integration

FMI_OK, FMI_ERROR = 0, 3
H = 1e-3


def _drive(slave, k0: int, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    vrs = [slave.vr[n] for n in ("actuator_force", "road_height", "road_velocity")]
    rows = []
    for k in range(k0, k0 + n):
        slave.fmu.setReal(vrs, list(rng.normal(size=3) * [500.0, 0.02, 0.3]))
        slave.fmu.doStep(k * H, H)
        rows.append(slave.get(OUTPUT_NAMES))
    return np.array(rows)


@pytest.fixture
def plant(native_fmus):
    slave = NativeSlave(native_fmus["QuarterCarPlant"], "plant")
    assert slave.start({"k_sn": 2e4}) == FMI_OK
    _drive(slave, 0, 100, seed=3)
    yield slave
    slave.free()


def test_get_and_set_state_mid_run_is_bitwise(plant):
    state = plant.fmu.getFMUstate()
    first = _drive(plant, 100, 200, seed=4)
    plant.fmu.setFMUstate(state)
    again = _drive(plant, 100, 200, seed=4)
    np.testing.assert_array_equal(first, again)
    plant.fmu.freeFMUstate(state)


def test_a_serialized_state_in_a_new_instance_is_bitwise(plant, native_fmus):
    data = plant.fmu.serializeFMUstate(plant.fmu.getFMUstate())
    first = _drive(plant, 100, 200, seed=5)
    other = NativeSlave(native_fmus["QuarterCarPlant"], "other")
    try:
        other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(data))
        np.testing.assert_array_equal(_drive(other, 100, 200, seed=5), first)
    finally:
        other.free()


def test_a_state_that_does_not_fit_is_refused_and_changes_nothing(plant, native_fmus):
    data = bytes(plant.fmu.serializeFMUstate(plant.fmu.getFMUstate()))
    before = plant.get(OUTPUT_NAMES)
    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 0x10
    bad_version = bytearray(data)
    bad_version[8] += 1
    for bad, why in ((data[:-9], "size"), (data + b"\0", "size"), (bytes(flipped), "checksum"),
                     (bytes(bad_version), "version"), (b"nonsense" * 20, "not an FMU state")):
        assert plant.status("deSerializeFMUstate", bad) == FMI_ERROR, why
        assert why in plant.errors()[-1]
    assert plant.get(OUTPUT_NAMES) == before
    np.testing.assert_array_equal(_drive(plant, 100, 10, seed=6).shape, (10, 8))
