"""cosim.engine.fmu_instance.RealPort: the raw FMI calls of the stepping loop."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from cosim.engine.fmu_instance import FMUInstance
from cosim.errors import FMUStepError

pytestmark = pytest.mark.integration

INPUTS = ["road_height", "road_velocity", "actuator_force"]
OUTPUTS = ["body_displacement", "body_velocity", "suspension_stroke"]


def _trajectory(plant_fmu, python_fmu: bool, into_array: bool):
    with FMUInstance(plant_fmu, "plant") as plant:
        plant.is_python_fmu = python_fmu  # False: the calls release the GIL, as for C FMUs
        plant.initialize(0.0, 1.0, {"x1_0": 0.05})
        port = plant.real_port(INPUTS, OUTPUTS)
        values = np.array([0.01, 0.0, 50.0])
        out = np.zeros((100, 3))
        for k in range(100):
            if into_array:
                port.check("setReal", port.set_raw(port.component, port.vr_in, port.n_in,
                                                   ctypes.c_void_p(values.ctypes.data)), 0.0)
            else:
                port.set(values)
            port.step(k * 1e-3, 1e-3)
            if into_array:
                port.check("getReal", port.get_raw(port.component, port.vr_out, port.n_out,
                                                   ctypes.c_void_p(out[k].ctypes.data)), 0.0)
            else:
                out[k] = port.get()
        return out


def test_raw_calls_into_arrays_equal_the_port_methods_with_and_without_the_gil(plant_fmu):
    reference = _trajectory(plant_fmu, True, False)
    assert np.abs(reference[:, 0]).max() > 0.01
    for python_fmu in (True, False):
        np.testing.assert_array_equal(_trajectory(plant_fmu, python_fmu, True), reference)
    np.testing.assert_array_equal(_trajectory(plant_fmu, False, False), reference)


def test_a_refused_step_raises_with_the_fmu_message(plant_fmu):
    with FMUInstance(plant_fmu, "plant") as plant:
        plant.initialize(0.0, 1.0, {})
        port = plant.real_port(INPUTS, OUTPUTS)
        with pytest.raises(FMUStepError, match=r"doStep returned Fatal.*expected 0\.0 s"):
            port.step(0.5, 1e-3)  # not the communication point the plant is at
