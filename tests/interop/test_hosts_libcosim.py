"""Host: libcosim (``libcosimpy``, the Open Simulation Platform's engine) running the SSP.

libcosim's fixed-step algorithm is a Jacobi scheme with time in integer nanoseconds; it
initialises the FMUs (propagating initial outputs) inside its first step, so the values
it observes start at t_1. Measured here (1 s, h = 1 ms, bump, tau = 40 ms, x1(0) = 0.05 m
and Gamma = 60 from the SSP's parameter set): the closed loop agrees with the project's
master to a relative 3e-15 (the step size and times reach the FMUs as doubles converted
from nanoseconds). Both flavours (``flavour``), measured: the SSP with the native plant and
controller agrees with the master running the same FMUs, and with the Python flavour's
master, to the same relative 3e-15 (asserted: 1e-12, and NATIVE_VS_PYTHON of the peak).
"""

from __future__ import annotations

import numpy as np
import pytest
from support.hosts import NATIVE_VS_PYTHON, STEP, STOP, rel_error

pytestmark = pytest.mark.integration

COMPARED = ("plant.body_displacement", "plant.body_velocity", "plant.body_acceleration",
            "plant.suspension_stroke", "plant.tire_force", "controller.actuator_force")


@pytest.fixture(scope="module")
def libcosim_result(exported_ssp):
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed (pip install libcosimpy)")
    from cosim.interop.ssp_hosts import run_libcosim_ssp

    return run_libcosim_ssp(exported_ssp, STOP, STEP)


def test_libcosim_runs_the_closed_loop_and_agrees_with_the_master(flavour, libcosim_result,
                                                                  master_result,
                                                                  python_master_result):
    np.testing.assert_allclose(libcosim_result["time"], master_result.time[1:], atol=1e-12)
    for name in COMPARED:
        column = name.split(".", 1)[1]
        assert rel_error(libcosim_result[name], master_result.signals[column][1:]) < 1e-12, name
        if flavour == "native":
            assert rel_error(libcosim_result[name],
                             python_master_result.signals[column][1:]) < NATIVE_VS_PYTHON, name
    assert np.abs(libcosim_result["controller.actuator_force"]).max() > 100.0
    # x1 after one step from the SSP's x1(0) = 0.05 m (the FMU default is 0.06 m)
    assert abs(libcosim_result["plant.body_displacement"][0] - 0.05) < 1e-4
